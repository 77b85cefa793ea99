"""The study page's figures: throughput against robots, MAP-Elites archives beside their best mapping.

The sweep figure draws the cached sweep points the way :func:`tmo.viz.plots.plot_throughput_vs_robots` draws
them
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
from matplotlib.lines import Line2D

from tmo.mapping import Mapping
from tmo.study.budgets import Budget
from tmo.study.published import METHOD_LABELS, METHODS, TABLE_II
from tmo.study.setups import CONFIG_LABELS, CONFIGS, Setup

__all__ = ["draw_sweep", "draw_table_scatter", "write_figures"]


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
    from tmo.viz.legend import place_legend
    from tmo.viz.plots import t_quantile_975
    from tmo.viz.words import THROUGHPUT_LABEL

    for method, pts in points.items():
        ks = [int(p["robots"]) for p in pts]
        mu = np.array([float(p["throughput"]) for p in pts])
        se = np.array([float(p["throughput_se"]) for p in pts])
        n = int(pts[0]["n_sims"]) if pts else 1
        half = t_quantile_975(n - 1) if n > 1 else 0.0
        (line,) = ax.plot(ks, mu, marker="o", markersize=4, label=METHOD_LABELS.get(method, method))
        ax.fill_between(ks, mu - half * se, mu + half * se, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel("robots")
    ax.set_ylabel(THROUGHPUT_LABEL)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    place_legend(ax)
    return ax


def draw_table_scatter(
    fig: Any, results: MappingABC[str, MappingABC[str, Any]], setups: Sequence[Setup]
) -> Any:
    """Draws tmo's Table II throughputs against the study's, a panel per configuration, 5% and 10% bands.

    Args:
        fig: A matplotlib Figure.
        results: Per setup key, :func:`tmo.study.runner.collect_setup`'s data.
        setups: The setups (those with published figures are drawn).

    Returns:
        The Axes, one per configuration.
    """
    axes = fig.subplots(1, len(CONFIGS), sharex=True, sharey=True)
    published = [s for s in setups if s.number is not None]
    lo = min(TABLE_II[s.number][m].throughput for s in published for m in METHODS)  # type: ignore[index]
    hi = max(TABLE_II[s.number][m].throughput for s in published for m in METHODS)  # type: ignore[index]
    line = np.array([0.9 * lo, 1.1 * hi])
    markers = dict(zip(METHODS, ("o", "s", "^", "D"), strict=True))
    for ax, config in zip(axes, CONFIGS, strict=True):
        ax.plot(line, line, color="black", linewidth=0.8)
        for f, alpha in ((0.10, 0.08), (0.05, 0.15)):
            ax.fill_between(line, line * (1 - f), line * (1 + f), color="grey", alpha=alpha, linewidth=0)
        for s in published:
            for m in METHODS:
                c = results[s.key]["table"][config][m]
                ax.errorbar(
                    TABLE_II[s.number][m].throughput,  # type: ignore[index]
                    c["throughput"],
                    yerr=c["throughput_se"],
                    marker=markers[m],
                    color=f"C{(s.number or 1) - 1}",
                    linestyle="none",
                    markersize=5,
                )
        ax.set_title(CONFIG_LABELS[config], fontsize="medium")
        ax.set_xlabel("study's throughput")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("tmo's throughput")
    handles = [
        Line2D([], [], marker=markers[m], color="grey", linestyle="none", label=METHOD_LABELS[m])
        for m in METHODS
    ] + [
        Line2D([], [], marker="o", color=f"C{(s.number or 1) - 1}", linestyle="none", label=s.label)
        for s in published
    ]
    fig.legend(handles=handles, fontsize="small", loc="outside right upper")
    return axes


def write_figures(
    results: MappingABC[str, MappingABC[str, Any]], setups: Sequence[Setup], folder: Path, budget: Budget
) -> list[Path]:
    """Writes ``table2.png``, ``sweep-<setup>.png`` per setup and ``qd-<setup>.png`` where MAP-Elites ran.

    Args:
        results: Per setup key, :func:`tmo.study.runner.collect_setup`'s data.
        setups: The setups, in page order.
        folder: Where the PNGs go (created).
        budget: The budget (named in the titles).

    Returns:
        The files written.
    """
    from matplotlib.figure import Figure

    from tmo.viz.plots import plot_archive, plot_mapping

    written = []
    if any(s.number is not None for s in setups):
        fig = Figure(figsize=(15.0, 5.0), layout="constrained")
        draw_table_scatter(fig, results, setups)
        written.append(_save(fig, folder / "table2.png"))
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
