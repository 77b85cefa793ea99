"""Short reprs and notebook (HTML) summaries of results: batch results and the optimisers' results.

The result classes keep their data; these functions say what a person wants to see first. To hook them in, a
frozen dataclass sets ``repr=False`` and inherits :class:`SummaryMixin`, which gives ``__repr__`` (one line)
and ``_repr_html_`` (a small table Jupyter shows) from :func:`summary_rows`.
"""

from __future__ import annotations

import html
from typing import Any

import numpy as np

__all__ = ["SummaryMixin", "summary_html", "summary_line", "summary_rows"]


def _mean_sem(x: Any) -> tuple[float, float]:
    a = np.asarray(x, dtype=np.float64)
    a = a.reshape(a.shape[0], -1) if a.ndim > 1 else a.reshape(1, -1)
    mean = float(a.mean())
    sem = float(a.std(ddof=1) / np.sqrt(a.size)) if a.size > 1 else 0.0
    return mean, sem


def summary_rows(result: Any) -> list[tuple[str, str]]:
    """``(name, value)`` rows that summarise a result: shapes and means, never whole arrays.

    Works on any object with ``throughput`` ``[B, n_sims]`` (a batch result) or ``best_throughput`` (an
    optimiser's result); other public scalar attributes are listed as they are.

    Args:
        result: The result.

    Returns:
        The rows, most telling first.
    """
    rows: list[tuple[str, str]] = [("type", type(result).__name__)]
    tp = getattr(result, "throughput", None)
    if tp is not None and np.ndim(tp) == 2:
        b, s = np.shape(tp)
        rows.append(("mappings x simulations", f"{b} x {s}"))
        per_mapping = np.asarray(tp, dtype=np.float64).mean(axis=1)
        rows.append(
            (
                "throughput (tasks per timestep)",
                f"mean {per_mapping.mean():.3f}, best {per_mapping.max():.3f}",
            )
        )
        rr = getattr(result, "recirculation_rate", None)
        if rr is not None:
            m, _ = _mean_sem(rr)
            rows.append(("recirculation rate", f"{100 * m:.2f}%"))
    best = getattr(result, "best_throughput", None)
    if best is not None:
        rows.append(("best throughput (tasks per timestep)", f"{float(best):.4f}"))
    for name in ("n_evals", "timesteps", "horizon", "seed", "elapsed_s", "coverage"):
        v = getattr(result, name, None)
        if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool):
            rows.append((name, f"{v:.3g}" if isinstance(v, (float, np.floating)) else str(int(v))))
    for name in ("positions", "visits", "chute_drops"):
        v = getattr(result, name, None)
        if v is not None:
            rows.append((name, f"array {tuple(np.shape(v))}"))
    return rows


def summary_line(result: Any) -> str:
    """One line: ``Type(name=value, ...)`` from :func:`summary_rows`."""
    rows = summary_rows(result)
    return f"{rows[0][1]}(" + ", ".join(f"{k}: {v}" for k, v in rows[1:]) + ")"


def summary_html(result: Any) -> str:
    """A small HTML table of :func:`summary_rows` (what Jupyter shows for ``_repr_html_``)."""
    rows = summary_rows(result)
    body = "".join(
        f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>"
        for k, v in rows[1:]
    )
    return f"<table><caption><b>{html.escape(rows[0][1])}</b></caption>{body}</table>"


class SummaryMixin:
    """``__repr__`` and ``_repr_html_`` from :func:`summary_rows` (use with ``@dataclass(repr=False)``)."""

    def __repr__(self) -> str:
        return summary_line(self)

    def _repr_html_(self) -> str:
        return summary_html(self)
