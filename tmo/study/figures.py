"""The study page's figures: throughput against robots, MAP-Elites archives beside their best mapping.

The sweep figure draws the cached sweep points the way :func:`tmo.plots.plot_throughput_vs_robots` draws them
(mean and 95% t-interval per robot count, one line per mapping, the same random streams), without simulating
again. Figures render on matplotlib's Agg backend and are written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping as MappingABC
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tmo.mapping import Mapping
from tmo.study.budgets import Budget
from tmo.study.published import METHOD_LABELS
from tmo.study.setups import Setup

__all__ = ["draw_sweep", "write_figures"]


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    fig.savefig(tmp, format="png", dpi=110)
    os.replace(tmp, path)
    return path


def draw_sweep(ax: Any, points: MappingABC[str, Sequence[MappingABC[str, Any]]], title: str) -> Any:
    """Draws mean throughput and its 95% t-interval against robots, one line per mapping.

    Args:
        ax: The Axes.
        points: ``{method: [{"robots", "throughput", "throughput_se", "n_sims"}, ...]}``.
        title: The title.

    Returns:
        The Axes.
    """
    from tmo.plots import t_quantile_975

    for method, pts in points.items():
        ks = [int(p["robots"]) for p in pts]
        mu = np.array([float(p["throughput"]) for p in pts])
        se = np.array([float(p["throughput_se"]) for p in pts])
        n = int(pts[0]["n_sims"]) if pts else 1
        half = t_quantile_975(n - 1) if n > 1 else 0.0
        (line,) = ax.plot(ks, mu, marker="o", markersize=4, label=METHOD_LABELS.get(method, method))
        ax.fill_between(ks, mu - half * se, mu + half * se, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel("robots")
    ax.set_ylabel("throughput (tasks / step)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def write_figures(
    results: MappingABC[str, MappingABC[str, Any]], setups: Sequence[Setup], folder: Path, budget: Budget
) -> list[Path]:
    """Writes ``sweep-<setup>.png`` for every setup and ``qd-<setup>.png`` where MAP-Elites ran.

    Args:
        results: Per setup key, :func:`tmo.study.runner.collect_setup`'s data.
        setups: The setups, in page order.
        folder: Where the PNGs go (created).
        budget: The budget (named in the titles).

    Returns:
        The files written.
    """
    from matplotlib.figure import Figure

    from tmo.plots import plot_archive, plot_mapping

    written = []
    for setup in setups:
        res = results[setup.key]
        prob = res["problem"]
        n = res["sweep"][next(iter(res["sweep"]))][0]["n_sims"]
        fig = Figure(figsize=(6.4, 4.6), layout="constrained")
        draw_sweep(
            fig.add_subplot(),
            res["sweep"],
            f"{setup.label} ({prob['floor']}), T = {prob['horizon']}, preset published\n"
            f"mean and 95% interval of {n} simulations, {budget.name} budget",
        )
        written.append(_save(fig, folder / f"sweep-{setup.folder}.png"))
        qd = res.get("qd")
        if qd is None:
            continue
        problem = setup.problem("published", budget.horizon)
        best = Mapping(np.asarray(qd["theta"]), problem)
        fig = Figure(figsize=(15.0, 5.0), layout="constrained")
        ax_a, ax_m = fig.subplots(1, 2, width_ratios=(1.0, 1.6))
        plot_archive(Path(qd["run_dir"]), ax=ax_a)
        ax_a.set_title(
            f"{setup.label}: MAP-Elites archive, {qd['archive_size']} cells, {qd['n_evals']} evaluations"
        )
        plot_mapping(best, ax=ax_m)
        ax_m.set_title(f"{setup.label}: the archive's best mapping ({qd['best_throughput']:.2f} in the run)")
        written.append(_save(fig, folder / f"qd-{setup.folder}.png"))
    return written
