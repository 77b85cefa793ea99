"""Statistics for the study's page, from scipy.stats.

Spearman's rank correlation with its interval, ranks, relative differences (t quantiles: :mod:`tmo.stats`).

scipy comes with the ``study`` and ``viz`` extras (``pip install 'tmo[study]'``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from tmo.errors import InputError
from tmo.stats import scipy_stats as _sps

__all__ = [
    "SPEARMAN_SE_FACTOR",
    "fisher_interval",
    "pct_diff",
    "rankdata",
    "spearman",
    "spearman_interval",
]


#: Standard error factor of Fisher's z of a *Spearman* correlation: ``1.06 / sqrt(n - 3)`` (Fieller, Hartley
#: and Pearson, 1957); Pearson's ``1 / sqrt(n - 3)`` is too narrow for ranks.
SPEARMAN_SE_FACTOR = 1.06


def rankdata(x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Ranks 1..n of ``x``, ties given the mean of their ranks (``scipy.stats.rankdata``).

    Args:
        x: ``[n]`` numbers.

    Returns:
        ``[n]`` float ranks.
    """
    return np.asarray(_sps().rankdata(np.asarray(x, dtype=np.float64).ravel()), dtype=np.float64)


def spearman(x: npt.ArrayLike, y: npt.ArrayLike) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` (``scipy.stats.spearmanr``).

    Args:
        x: ``[n]`` numbers.
        y: ``[n]`` numbers.

    Returns:
        rho in [-1, 1]; NaN when n < 3 or either variable is constant.

    Raises:
        ValueError: If ``x`` and ``y`` differ in length.
    """
    a = np.asarray(x, dtype=np.float64).ravel()
    b = np.asarray(y, dtype=np.float64).ravel()
    if a.size != b.size:
        raise InputError(f"x and y must have the same length, got {a.size} and {b.size}")
    if a.size < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return math.nan
    return float(_sps().spearmanr(a, b).statistic)


def spearman_interval(rho: float, n: int, level: float = 0.95) -> tuple[float, float]:
    """Interval of a Spearman correlation: Fisher's z with standard error ``1.06 / sqrt(n - 3)``.

    Args:
        rho: The correlation.
        n: The number of pairs.
        level: The confidence level.

    Returns:
        ``(low, high)``; ``(nan, nan)`` when ``n <= 3`` or ``rho`` is NaN.
    """
    if n <= 3 or not math.isfinite(rho):
        return math.nan, math.nan
    z = math.atanh(max(-0.999999, min(0.999999, rho)))
    half = float(_sps().norm.ppf(0.5 + level / 2)) * SPEARMAN_SE_FACTOR / math.sqrt(n - 3)
    return math.tanh(z - half), math.tanh(z + half)


def fisher_interval(rho: float, n: int) -> tuple[float, float]:
    """The 95% :func:`spearman_interval` (the name the study's page has used)."""
    return spearman_interval(rho, n)


def pct_diff(ours: float, theirs: float) -> float:
    """``100 * (ours - theirs) / theirs``: tmo's value relative to the study's, in percent."""
    return 100.0 * (ours - theirs) / theirs
