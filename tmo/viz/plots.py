"""Pictures of mappings, optimisation runs, robot counts and change budgets (matplotlib).

Every plot function takes ``ax=None`` (a new figure is made when it is ``None``), draws into that Axes and
returns it; none calls ``plt.show()`` or saves a file, so the caller decides what happens to the figure.
Titles name the method, the run and the throughput where they apply, axes say throughput in tasks per
timestep (:mod:`tmo.viz.words`), and legends are placed clear of the data (:mod:`tmo.viz.legend`). The
pictures of a run folder's history and archive live in :mod:`tmo.viz.runplots` and are re-exported here.

Example:
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import tmo, tmo.viz.plots
    >>> problem = tmo.Problem(tmo.Floor.small(), 6, 20, 100)
    >>> ax = tmo.viz.plots.plot_mapping(tmo.mapping.min_dist(problem))
    >>> ax.figure.savefig("mapping.png")  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Mapping as MappingABC
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tmo.errors import InputError
from tmo.extras import require
from tmo.viz.colors import CELL_COLORS, DISABLED_COLOR, RECIRCULATION_COLOR, TOP_COLORS_HEX, top_destinations
from tmo.viz.colors import GREYS as _GREYS

try:
    import matplotlib.pyplot as plt
except ImportError:  # pragma: no cover - only without the viz extra
    require("matplotlib", "tmo.viz.plots")
    raise
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.colors import to_rgba
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from tmo._core import Floor, Problem
from tmo.evaluate import evaluate_batch
from tmo.mapping import Mapping
from tmo.problem.codes import destination_label
from tmo.runs import RunFolder
from tmo.textfile import read_json
from tmo.viz.legend import place_legend
from tmo.viz.runplots import new_axes as _new_ax
from tmo.viz.runplots import plot_archive, plot_progress, t_quantile_975
from tmo.viz.words import THROUGHPUT_LABEL, THROUGHPUT_UNIT, RunContext, headline, method_label, problem_words

__all__ = [
    "chute_colors",
    "floor_image",
    "plot_archive",
    "plot_best",
    "plot_floor",
    "plot_mapping",
    "plot_progress",
    "plot_throughput_vs_robots",
    "plot_tradeoff",
    "t_quantile_975",
    "top_destinations",
]

RGBA = npt.NDArray[np.float64]

#: Distinct colours of the top destinations (:data:`tmo.viz.colors.TOP_COLORS_HEX`) as RGBA.
TOP_COLORS = tuple(to_rgba(c) for c in TOP_COLORS_HEX)


def chute_colors(mapping: Mapping, *, top: int = 10) -> RGBA:
    """The RGBA colour of every chute as :func:`plot_mapping` draws it.

    Chutes of the ``top`` heaviest destinations get one distinct colour per destination (tab10 for up to
    10, a wider qualitative map beyond), chutes of other package destinations a grey (by destination index),
    recirculation chutes black, chutes out of service (entry -1) a pale red.

    Args:
        mapping: The mapping.
        top: How many destinations to distinguish.

    Returns:
        ``[M, 4]`` colours in chute order.
    """
    problem = mapping.problem
    n = problem.n_destinations
    tops = top_destinations(problem, top)
    palette = TOP_COLORS if tops.size <= len(TOP_COLORS) else _wide_palette(tops.size)
    by_dest = np.empty((n + 1, 4))  # row n: out of service (theta = -1 indexes the last row)
    for d in range(n - 1):
        g = _GREYS[d % _GREYS.size]
        by_dest[d] = (g, g, g, 1.0)
    for rank, d in enumerate(tops):
        by_dest[d] = palette[rank]
    by_dest[n - 1] = to_rgba(RECIRCULATION_COLOR)
    by_dest[n] = to_rgba(DISABLED_COLOR)
    return np.asarray(by_dest[mapping.theta], dtype=np.float64)


def _wide_palette(k: int) -> tuple[tuple[float, float, float, float], ...]:
    cmap = plt.get_cmap("tab20") if k <= 20 else plt.get_cmap("hsv")
    if k <= 20:
        return tuple(cmap(i) for i in range(k))
    return tuple(cmap(i / k) for i in range(k))


def floor_image(floor: Floor, colors: RGBA | None = None) -> RGBA:
    """An RGBA image ``[rows, cols, 4]`` of the floor, row 0 first.

    Args:
        floor: The floor.
        colors: Optional ``[M, 4]`` chute colours (e.g. :func:`chute_colors`); unmapped chutes are grey.

    Returns:
        The image, ready for ``ax.imshow``.

    Raises:
        InputError: If ``colors`` is not ``[M, 4]`` for this floor.
    """
    lut = {ch: to_rgba(c) for ch, c in CELL_COLORS.items()}
    img = np.array([[lut.get(ch, lut["."]) for ch in row] for row in floor.layout], dtype=np.float64)
    if colors is not None:
        cells = floor.chutes
        if colors.shape != (cells.size, 4):
            raise InputError(f"colors must have shape ({cells.size}, 4) for this floor, got {colors.shape}")
        img.reshape(-1, 4)[cells] = colors
    return img


def _draw_floor(ax: Axes, floor: Floor, colors: RGBA | None, recirculation: npt.NDArray[np.int64]) -> None:
    """Draws the floor image with the cell centre of (row r, column c) at (c, r), row 0 at the top."""
    ax.imshow(floor_image(floor, colors), origin="upper", interpolation="nearest", aspect="equal")
    if recirculation.size:
        rc = np.array([floor.coords(int(c)) for c in recirculation])
        ax.scatter(rc[:, 1], rc[:, 0], marker="x", s=12, c="white", linewidths=0.8, zorder=3)
    ax.set_xticks([])
    ax.set_yticks([])


def plot_floor(floor: Floor, *, ax: Axes | None = None, legend: bool = True) -> Axes:
    """Draws a floor without a mapping: chutes grey, the other cells as :func:`plot_mapping` draws them.

    Args:
        floor: The floor.
        ax: Axes to draw into; a new figure when ``None``.
        legend: Whether to add a legend of the cell kinds.

    Returns:
        The Axes.
    """
    ax = _new_ax(ax, (max(4.0, 0.16 * floor.cols + 3.0), max(3.0, 0.16 * floor.rows)))
    _draw_floor(ax, floor, None, np.zeros(0, dtype=np.int64))
    ax.set_title(f"{floor.name}: {floor.n_chutes} chutes")
    if legend:
        handles = [
            Patch(facecolor=CELL_COLORS[k], edgecolor="#b0b8c0", label=name)
            for k, name in (("@", "chute"), ("w", "workstation"), ("e", "endpoint"), ("T", "obstacle"))
        ]
        ax.legend(
            handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False
        )
    return ax


def plot_mapping(
    mapping: Mapping,
    *,
    ax: Axes | None = None,
    top: int = 10,
    legend: bool = True,
    method: str | None = None,
    run: str | None = None,
    throughput: float | None = None,
) -> Axes:
    """Draws a mapping on its floor, like the study's figures.

    Obstacles are dark, floor cells light, endpoints faint blue, workstations amber; each chute is coloured
    by its destination: the ``top`` heaviest destinations each with a distinct colour (named in the legend
    with their share of the volume), the other package destinations in greys, recirculation chutes black
    with a white cross. Row 0 is at the top; cells are square. The title names the floor and the problem,
    and above them the method, the run and the throughput where they are given.

    Args:
        mapping: The mapping to draw.
        ax: Axes to draw into; a new figure when ``None``.
        top: How many destinations to distinguish.
        legend: Whether to add the legend (outside the floor, on the right).
        method: The method that made the mapping, for the title (e.g. ``"min-dist"``).
        run: The run folder's name it comes from, for the title.
        throughput: Its throughput, for the title.

    Returns:
        The Axes.
    """
    problem = mapping.problem
    floor = problem.floor
    ax = _new_ax(ax, (max(4.0, 0.16 * floor.cols + 3.0), max(3.0, 0.16 * floor.rows)))
    colors = chute_colors(mapping, top=top)
    recirc = floor.chutes[mapping.theta == problem.n_destinations - 1]
    _draw_floor(ax, floor, colors, np.asarray(recirc, dtype=np.int64))
    ax.set_title(_mapping_title(problem, method, run, throughput), fontsize="medium")
    if legend:
        tops = top_destinations(problem, top)
        palette = TOP_COLORS if tops.size <= len(TOP_COLORS) else _wide_palette(tops.size)
        handles: list[Any] = [
            Patch(
                facecolor=palette[rank],
                label=f"{destination_label(problem, int(d))} ({100 * problem.weights[d]:.1f}%)",
            )
            for rank, d in enumerate(tops)
        ]
        if problem.n_destinations - 1 > tops.size:
            handles.append(Patch(facecolor=str(_GREYS[2]), label="other destinations"))
        if problem.disabled:
            handles.append(Patch(facecolor=DISABLED_COLOR, label="out of service"))
        square = Line2D([], [], marker="s", markersize=8, color=RECIRCULATION_COLOR, linestyle="none")
        cross = Line2D([], [], marker="x", markersize=5, color="white", linestyle="none")
        handles += [
            (square, cross),
            Patch(facecolor=CELL_COLORS["w"], label="workstation"),
            Patch(facecolor=CELL_COLORS["e"], edgecolor="#b0b8c0", label="endpoint"),
            Patch(facecolor=CELL_COLORS["T"], label="obstacle"),
        ]
        last = problem.n_destinations - 1  # named by its code where the destinations have codes
        coded = problem.destination_codes is not None
        recirculation = f"recirculation ({destination_label(problem, last)})" if coded else "recirculation"
        labels = [h.get_label() if not isinstance(h, tuple) else recirculation for h in handles]
        ax.legend(
            handles=handles,
            labels=labels,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize="small",
            frameon=False,
        )
    return ax


def _mapping_title(problem: Problem, method: str | None, run: str | None, throughput: float | None) -> str:
    floor = problem.floor
    base = (
        f"{floor.name}: {problem.n_destinations} destinations on {problem.n_chutes} chutes, "
        f"{problem.n_agents} robots, T = {problem.horizon}"
    )
    first = headline(f"{method} mapping" if method else None, run, throughput, what="")
    return f"{first}\n{base}" if first else base


def plot_best(run: str | Path, *, ax: Axes | None = None, top: int = 10, legend: bool = True) -> Axes:
    """Draws the best mapping of a run folder (:meth:`tmo.runs.RunFolder.best`) with :func:`plot_mapping`.

    The title names the run's method, its folder and the best throughput of its history (the screened EA's:
    its incumbent's estimate).

    Args:
        run: The run folder.
        ax: Axes to draw into; a new figure when ``None``.
        top: How many destinations to distinguish.
        legend: Whether to add the legend.

    Returns:
        The Axes.

    Raises:
        TmoIOError: If ``run`` is not a run folder, holds no best mapping yet, or a file is damaged.
        MappingError: If its best mapping is not one of the run's problem.
    """
    folder = RunFolder.open(Path(run))
    ctx = RunContext.of(folder)
    return plot_mapping(folder.best(), ax=ax, top=top, legend=legend, method=f"{ctx.method}'s best",
                        run=ctx.run, throughput=ctx.best)  # fmt: skip


def plot_throughput_vs_robots(
    problem: Problem,
    mappings: MappingABC[str, Mapping],
    robots: Sequence[int],
    *,
    n_sims: int = 10,
    seed: int = 0,
    ax: Axes | None = None,
) -> Axes:
    """Throughput of several mappings against the number of robots: mean and 95% t-interval.

    Each mapping is simulated ``n_sims`` times at every robot count ``k`` on ``problem.replace(n_agents=k)``.
    All mappings use the same random streams (common random numbers), so their curves differ by the
    mapping, not by the draw.

    Args:
        problem: The problem (its floor, N, weights, horizon and configuration are kept).
        mappings: ``{label: mapping}`` of mappings of ``problem``'s floor.
        robots: Robot counts to simulate.
        n_sims: Simulations per mapping and robot count (at least 2 for an interval).
        seed: Master seed.
        ax: Axes to draw into; a new figure when ``None``.

    Returns:
        The Axes.

    Raises:
        InputError: If ``mappings`` or ``robots`` is empty.
    """
    if not mappings or not robots:
        raise InputError("pass at least one mapping and one robot count")
    ks = [int(k) for k in robots]
    half = t_quantile_975(n_sims - 1) if n_sims > 1 else 0.0
    ax = _new_ax(ax)
    for label, m in mappings.items():
        means, lo, hi = [], [], []
        for k in ks:
            p = problem.replace(n_agents=k)
            res = evaluate_batch([Mapping(m.theta, p)], p, n_sims=n_sims, seed=seed)
            mu, se = float(res.mean()[0]), float(res.sem()[0])
            means.append(mu)
            lo.append(mu - half * se)
            hi.append(mu + half * se)
        (line,) = ax.plot(ks, means, marker="o", markersize=4, label=label)
        ax.fill_between(ks, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel("robots")
    ax.set_ylabel(THROUGHPUT_LABEL)
    ax.set_title(
        f"{problem.floor.name}, N = {problem.n_destinations}, T = {problem.horizon}: mean and 95% interval "
        f"of {n_sims} simulations per robot count",
        fontsize="medium",
    )
    ax.grid(alpha=0.3)
    place_legend(ax)
    return ax


_POINT_FIELDS = ("max_changes", "changed_chutes", "throughput", "gain", "gain_low", "gain_high")


def _tradeoff_record(record: MappingABC[str, Any] | str | Path) -> MappingABC[str, Any]:
    """The record of ``tmo tradeoff --json``, read from a file where it is one, with its points checked."""
    where = str(record) if isinstance(record, (str, Path)) else "the trade-off record"
    found: Any = (
        read_json(record, "trade-off (tmo tradeoff --json)") if isinstance(record, (str, Path)) else record
    )
    points = found.get("points") if isinstance(found, MappingABC) else None
    if not isinstance(found, MappingABC) or not isinstance(points, list) or not points:
        raise InputError(f"{where} is not what tmo tradeoff --json prints: it needs a non-empty 'points'")
    for k, p in enumerate(points):
        missing = [f for f in _POINT_FIELDS if not isinstance(p, MappingABC) or f not in p]
        if missing:
            raise InputError(f"{where}: point {k} lacks {missing[0]!r}; pass tmo tradeoff --json's output")
    return found


def _tradeoff_title(record: MappingABC[str, Any]) -> str:
    """The method, the run folders and the best point; today's mapping and the problem; the re-scoring."""
    points = record["points"]
    base = float(points[0]["throughput"]) - float(points[0]["gain"])
    best = max(points, key=lambda p: float(p["throughput"]))
    dirs = [Path(str(p["run_dir"])) for p in points if p.get("run_dir")]
    parents = {d.parent.name for d in dirs}
    runs = None
    if len(dirs) == 1:
        runs = f"run {dirs[0].name}"
    elif dirs and len(parents) == 1:
        runs = f"runs in {parents.pop()}"
    name = ", ".join(
        p for p in (method_label(str(record["method"])) if record.get("method") else None, runs) if p
    )
    first = (
        f"best {float(best['throughput']):.3f} {THROUGHPUT_UNIT} ({best['changed_chutes']} chutes changed)"
    )
    second = [f"today's mapping {base:.3f}"]
    problem = record.get("problem")
    if isinstance(problem, MappingABC) and {"floor", "n_destinations", "n_agents", "horizon"} <= set(problem):
        second.append(problem_words(problem))
    lines = [f"{name}: {first}" if name else first, "; ".join(second)]
    if record.get("rescore_sims"):
        lines.append(f"each point re-scored with {record['rescore_sims']} simulations")
    return "\n".join(lines)


def plot_tradeoff(record: MappingABC[str, Any] | str | Path, *, ax: Axes | None = None) -> Axes:
    """Throughput against the chutes changed from today's mapping, with the 95% interval of each gain.

    Draws what ``tmo tradeoff --json`` prints: one point per change budget K (and the full run), today's
    mapping as a dashed line. The title names the method, the run folders, today's and the best
    throughput, and the problem.

    Args:
        record: The object ``tmo tradeoff --json`` prints (``points``, and ``problem``, ``method``,
            ``rescore_sims`` for the title), or a JSON file holding it.
        ax: Axes to draw into; a new figure when ``None``.

    Returns:
        The Axes.

    Raises:
        InputError: If the record has no points or a point lacks a field.
        TmoIOError: If the file cannot be read.
    """
    record = _tradeoff_record(record)
    points = record["points"]
    ax = _new_ax(ax, (6.4, 4.4))
    xs = [int(p["changed_chutes"]) for p in points]
    ys = [float(p["throughput"]) for p in points]
    base = ys[0] - float(points[0]["gain"])
    err = [[float(p["gain"]) - float(p["gain_low"]) for p in points],
           [float(p["gain_high"]) - float(p["gain"]) for p in points]]  # fmt: skip
    ax.errorbar(xs, ys, yerr=err, fmt="o-", capsize=3, label="re-optimised (95% interval of the gain)")
    ax.axhline(base, color="grey", ls="--", lw=1, label="today's mapping")
    right = max(xs)
    for p, x, y in zip(points, xs, ys, strict=True):
        text = "full" if p["max_changes"] is None else f"K={p['max_changes']}"
        last = x == right and x > 0
        ax.annotate(text, (x, y), textcoords="offset points", xytext=(-4 if last else 4, -12),
                    ha="right" if last else "left", fontsize=8)  # fmt: skip
    ax.set_xlabel("chutes changed from today's mapping")
    ax.set_ylabel(THROUGHPUT_LABEL)
    ax.set_title(_tradeoff_title(record), fontsize="medium")
    ax.grid(alpha=0.3)
    place_legend(ax, fontsize=8)
    return ax
