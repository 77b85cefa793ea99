"""Small statistics for the study's page, in numpy only: Spearman's rank correlation, relative differences."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = ["fisher_interval", "pct_diff", "rankdata", "spearman"]


def rankdata(x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Ranks 1..n of ``x``, ties given the mean of their ranks (as ``scipy.stats.rankdata``).

    Args:
        x: ``[n]`` numbers.

    Returns:
        ``[n]`` float ranks.
    """
    a = np.asarray(x, dtype=np.float64).ravel()
    sorter = np.argsort(a, kind="mergesort")
    inv = np.empty_like(sorter)
    inv[sorter] = np.arange(a.size)
    s = a[sorter]
    first = np.r_[True, s[1:] != s[:-1]] if a.size else np.zeros(0, dtype=bool)
    dense = np.cumsum(first)[inv]
    bounds = np.r_[np.nonzero(first)[0], a.size]
    return np.asarray(0.5 * (bounds[dense] + bounds[dense - 1] + 1), dtype=np.float64)


def spearman(x: npt.ArrayLike, y: npt.ArrayLike) -> float:
    """Spearman's rank correlation of ``x`` and ``y``: Pearson's correlation of their (tie-averaged) ranks.

    Args:
        x: ``[n]`` numbers.
        y: ``[n]`` numbers.

    Returns:
        rho in [-1, 1]; NaN when n < 3 or either variable is constant.

    Raises:
        ValueError: If ``x`` and ``y`` differ in length.
    """
    rx, ry = rankdata(x), rankdata(y)
    if rx.size != ry.size:
        raise ValueError(f"x and y must have the same length, got {rx.size} and {ry.size}")
    if rx.size < 3:
        return math.nan
    dx, dy = rx - rx.mean(), ry - ry.mean()
    den = math.sqrt(float((dx * dx).sum()) * float((dy * dy).sum()))
    if den == 0.0:
        return math.nan
    return float((dx * dy).sum()) / den


def fisher_interval(rho: float, n: int) -> tuple[float, float]:
    """Approximate 95% interval of a rank correlation (Fisher's z with standard error ``1 / sqrt(n - 3)``).

    Args:
        rho: The correlation.
        n: The number of pairs.

    Returns:
        ``(low, high)``; ``(nan, nan)`` when ``n <= 3`` or ``rho`` is NaN.
    """
    if n <= 3 or not math.isfinite(rho):
        return math.nan, math.nan
    z = math.atanh(max(-0.999999, min(0.999999, rho)))
    half = 1.96 / math.sqrt(n - 3)
    return math.tanh(z - half), math.tanh(z + half)


def pct_diff(ours: float, theirs: float) -> float:
    """``100 * (ours - theirs) / theirs``: tmo's value relative to the study's, in percent."""
    return 100.0 * (ours - theirs) / theirs
