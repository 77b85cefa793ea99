"""Statistics every layer may use: scipy.stats on first use, and Student's t quantiles.

scipy comes with the ``ops``, ``viz`` and ``study`` extras (``pip install 'tmo[viz]'``); the pictures draw
their intervals with :func:`t_quantile`, the study (:mod:`tmo.study.stats`) builds on both.
"""

from __future__ import annotations

from typing import Any

from tmo.errors import InputError
from tmo.extras import require

__all__ = ["scipy_stats", "t_quantile"]


def scipy_stats() -> Any:
    """``scipy.stats``, imported on first use.

    Raises:
        MissingExtraError: If scipy is not installed (the message names the extra that brings it).
    """
    require("scipy", "tmo's statistics")
    from scipy import stats

    return stats


def t_quantile(q: float, df: int) -> float:
    """The ``q`` quantile of Student's t with ``df`` degrees of freedom (``scipy.stats.t.ppf``).

    Args:
        q: The probability, in (0, 1) (0.975 for a two-sided 95% interval).
        df: Degrees of freedom, at least 1.

    Returns:
        The quantile.

    Raises:
        InputError: If ``df < 1`` or ``q`` is not in (0, 1).
        MissingExtraError: If scipy is not installed.
    """
    if df < 1:
        raise InputError(f"degrees of freedom must be at least 1, got {df}")
    if not 0.0 < q < 1.0:
        raise InputError(f"q must be in (0, 1), got {q}")
    return float(scipy_stats().t.ppf(q, df))
