"""Pictures of mappings, optimisation runs and robot counts (matplotlib).

Every plot function takes ``ax=None`` (a new figure is made when it is ``None``), draws into that Axes and
returns it; none calls ``plt.show()`` or saves a file, so the caller decides what happens to the figure.

Example:
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> import tmo, tmo.viz.plots
    >>> problem = tmo.Problem(tmo.Floor.small(), 6, 20, 100)
    >>> ax = tmo.viz.plots.plot_mapping(tmo.mapping.min_dist(problem))
    >>> ax.figure.savefig("mapping.png")  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping as MappingABC
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tmo.errors import InputError, TmoIOError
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

__all__ = [
    "chute_colors",
    "floor_image",
    "plot_archive",
    "plot_floor",
    "plot_mapping",
    "plot_progress",
    "plot_throughput_vs_robots",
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


def _new_ax(ax: Axes | None, figsize: tuple[float, float] = (6.4, 4.8)) -> Axes:
    if ax is not None:
        return ax
    _, new = plt.subplots(figsize=figsize)
    return new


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


def plot_mapping(mapping: Mapping, *, ax: Axes | None = None, top: int = 10, legend: bool = True) -> Axes:
    """Draws a mapping on its floor, like the study's figures.

    Obstacles are dark, floor cells light, endpoints faint blue, workstations amber; each chute is coloured
    by its destination: the ``top`` heaviest destinations each with a distinct colour (named in the legend
    with their share of the volume), the other package destinations in greys, recirculation chutes black
    with a white cross. Row 0 is at the top; cells are square.

    Args:
        mapping: The mapping to draw.
        ax: Axes to draw into; a new figure when ``None``.
        top: How many destinations to distinguish.
        legend: Whether to add the legend (outside the floor, on the right).

    Returns:
        The Axes.
    """
    problem = mapping.problem
    floor = problem.floor
    ax = _new_ax(ax, (max(4.0, 0.16 * floor.cols + 3.0), max(3.0, 0.16 * floor.rows)))
    colors = chute_colors(mapping, top=top)
    recirc = floor.chutes[mapping.theta == problem.n_destinations - 1]
    _draw_floor(ax, floor, colors, np.asarray(recirc, dtype=np.int64))
    ax.set_title(f"{floor.name}: {problem.n_destinations} destinations on {problem.n_chutes} chutes")
    if legend:
        tops = top_destinations(problem, top)
        palette = TOP_COLORS if tops.size <= len(TOP_COLORS) else _wide_palette(tops.size)
        handles: list[Any] = [
            Patch(
                facecolor=palette[rank],
                label=f"destination {d} ({100 * problem.weights[d]:.1f}%)",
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
        labels = [h.get_label() if not isinstance(h, tuple) else "recirculation" for h in handles]
        ax.legend(
            handles=handles,
            labels=labels,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize="small",
            frameon=False,
        )
    return ax


def _read_csv(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV file the optimisers wrote; a damaged file is a :class:`tmo.TmoIOError`."""
    try:
        with path.open(newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except (UnicodeDecodeError, csv.Error) as e:
        raise TmoIOError(f"{path} is damaged ({e}); a resumed run rewrites it from its checkpoint") from None
    except OSError as e:
        raise TmoIOError(f"cannot read {path}: {e}") from e


def _history_rows(history: str | Path | Sequence[MappingABC[str, float]]) -> list[dict[str, float]]:
    if isinstance(history, (str, Path)):
        path = Path(history)
        if path.is_dir():
            path = path / "history.csv"
        if not path.is_file():
            raise TmoIOError(f"no history at {path}: pass a run folder or its history.csv")
        raw: Sequence[MappingABC[str, Any]] = _read_csv(path)
    else:
        raw = history
    try:
        rows = [{k: float(v) for k, v in row.items() if v not in ("", None)} for row in raw]
    except (TypeError, ValueError) as e:
        raise TmoIOError(f"the history holds a value that is not a number ({e}); is it damaged?") from None
    for key in ("evaluations", "best", "mean"):
        if rows and key not in rows[0]:
            raise InputError(f"history rows need the column {key!r}; got {sorted(rows[0])}")
    return rows


def _run_folder(history: str | Path | Sequence[MappingABC[str, float]]) -> Path | None:
    if not isinstance(history, (str, Path)):
        return None
    path = Path(history)
    return path if path.is_dir() else path.parent


def _timesteps(rows: list[dict[str, float]], folder: Path | None) -> npt.NDArray[np.float64]:
    """Simulated timesteps spent by each row.

    The history's own column (screened EA), else evaluations x n_sims x T from config.json (EA, MAP-Elites).
    """
    if rows and "timesteps" in rows[0]:
        return np.array([r["timesteps"] for r in rows], dtype=np.float64)
    cfg: dict[str, Any] = {}
    if folder is not None and (folder / "config.json").is_file():
        cfg = json.loads((folder / "config.json").read_text())
    n_sims = cfg.get("config", {}).get("n_sims")
    horizon = cfg.get("problem", {}).get("horizon")
    if n_sims is None or horizon is None:
        raise InputError(
            "cannot tell the timesteps spent: pass a run folder (its config.json has n_sims and T), rows "
            "with a 'timesteps' column, or x='evaluations'"
        )
    return np.array([r["evaluations"] * float(n_sims) * float(horizon) for r in rows], dtype=np.float64)


def _incumbent_sd(folder: Path | None) -> float | None:
    """Standard deviation of the final incumbent's simulations (screened EA checkpoint), if there is one."""
    if folder is None or not (folder / "checkpoint.npz").is_file():
        return None
    from tmo.errors import TmoError
    from tmo.runs import RunFolder

    try:
        loaded = RunFolder.open(folder).load_checkpoint()
    except TmoError:
        return None  # a folder of an earlier tmo, or damaged: draw without the band
    sims = loaded.state.get("incumbent_sims") if loaded is not None else None
    if not isinstance(sims, list) or len(sims) < 2:
        return None
    return float(np.std(np.asarray(sims, dtype=np.float64), ddof=1))


def plot_progress(
    history: str | Path | Sequence[MappingABC[str, float]],
    *,
    ax: Axes | None = None,
    label: str | None = None,
    x: str = "timesteps",
) -> Axes:
    """Best-so-far and per-iteration mean throughput against the simulated timesteps spent.

    Every optimiser is drawn on the budget it spends: simulated timesteps (the screened EA records them; the
    EA and MAP-Elites spend evaluations x N_e x T, read from the run folder's ``config.json``), so runs with
    different numbers of simulations per mapping compare fairly. The screened EA's best is its incumbent's
    estimate, the mean of ``incumbent_sims`` simulations; its band is the 95% t-interval of that mean, with
    the standard deviation of the final incumbent's simulations (from the checkpoint) standing in for each
    row's.

    Args:
        history: A run folder, its ``history.csv``, or the rows themselves (dicts with at least
            ``evaluations``, ``best`` and ``mean``; ``timesteps`` for ``x="timesteps"`` without a folder).
        ax: Axes to draw into; a new figure when ``None``.
        label: Name of the run in the legend (e.g. the method); several runs can share one Axes.
        x: ``"timesteps"`` (simulated timesteps) or ``"evaluations"`` (evaluated mappings).

    Returns:
        The Axes.

    Raises:
        InputError: If ``x`` is unknown, the rows lack a column, or the timesteps cannot be told.
        TmoIOError: If ``history`` names no history file or a damaged one.
    """
    if x not in ("timesteps", "evaluations"):
        raise InputError(f"x must be 'timesteps' or 'evaluations', got {x!r}")
    rows = _history_rows(history)
    folder = _run_folder(history)
    ax = _new_ax(ax)
    xs = _timesteps(rows, folder) if x == "timesteps" else np.array([r["evaluations"] for r in rows])
    prefix = f"{label}: " if label else ""
    best = np.array([r["best"] for r in rows])
    screened = bool(rows) and "incumbent_sims" in rows[0]  # the screened EA re-estimates its incumbent
    what = "incumbent's estimate" if screened else "best so far"
    (line,) = ax.plot(xs, best, label=f"{prefix}{what}")
    sd = _incumbent_sd(folder) if screened else None
    if sd is not None:
        n = np.array([max(2.0, r["incumbent_sims"]) for r in rows])
        half = np.array([t_quantile_975(int(k) - 1) for k in n]) * sd / np.sqrt(n)
        ax.fill_between(xs, best - half, best + half, color=line.get_color(), alpha=0.2, linewidth=0,
                        label=f"{prefix}95% interval of the incumbent")  # fmt: skip
    ax.plot(
        xs,
        [r["mean"] for r in rows],
        linestyle=":",
        color=line.get_color(),
        alpha=0.8,
        label=f"{prefix}mean of iteration",
    )
    ax.set_xlabel("simulated timesteps" if x == "timesteps" else "evaluated mappings")
    ax.set_ylabel("throughput (tasks per step)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def _archive_config(
    run_dir: Path,
) -> tuple[tuple[int, int] | None, tuple[tuple[float, float], tuple[float, float]] | None]:
    """The archive's dims and (AMDW, ACD) ranges from a run folder's config.json, where it records them."""
    path = run_dir / "config.json"
    try:
        cfg = json.loads(path.read_text()) if path.is_file() else {}
    except (OSError, ValueError):
        return None, None
    inner = cfg.get("config", {}) if isinstance(cfg, dict) else {}
    dims, ranges = inner.get("dims"), inner.get("ranges")
    try:
        d = (int(dims[0]), int(dims[1])) if dims is not None and len(dims) == 2 else None
        r = (
            ((float(ranges[0][0]), float(ranges[0][1])), (float(ranges[1][0]), float(ranges[1][1])))
            if ranges is not None and len(ranges) == 2
            else None
        )
    except (TypeError, ValueError, IndexError):
        return None, None
    return d, r


def plot_archive(archive: str | Path, *, ax: Axes | None = None, dims: tuple[int, int] | None = None) -> Axes:
    """Heatmap of a MAP-Elites archive: each cell's elite throughput, empty cells blank.

    Args:
        archive: A run folder or its ``archive.csv`` (columns ``index_0, index_1, amdw, acd, throughput,
            theta``). When the folder's ``config.json`` records the archive's ``dims`` and ``ranges`` (as
            :func:`tmo.optim.map_elites.run_map_elites` does), the axes show AMDW and ACD values; otherwise
            cell indices.
        ax: Axes to draw into; a new figure when ``None``.
        dims: Cells along AMDW and ACD; when ``None``, those of ``config.json``, else inferred from the
            largest indices.

    Returns:
        The Axes (a colour bar is added beside it).

    Raises:
        TmoIOError: If ``archive`` names no archive file or a damaged one.
        InputError: If the archive's indices exceed ``dims``.
    """
    path = Path(archive)
    run_dir = path if path.is_dir() else path.parent
    if path.is_dir():
        path = path / "archive.csv"
    if not path.is_file():
        raise TmoIOError(f"no archive at {path}: pass a MAP-Elites run folder or its archive.csv")
    rows = _read_csv(path)
    i0 = np.array([int(r["index_0"]) for r in rows], dtype=np.int64)
    i1 = np.array([int(r["index_1"]) for r in rows], dtype=np.int64)
    tp = np.array([float(r["throughput"]) for r in rows])
    cfg_dims, ranges = _archive_config(run_dir)
    if dims is None:
        dims = cfg_dims or (int(i0.max()) + 1 if i0.size else 1, int(i1.max()) + 1 if i1.size else 1)
    if i0.size and (i0.max() >= dims[0] or i1.max() >= dims[1] or min(i0.min(), i1.min()) < 0):
        raise InputError(f"archive indices exceed dims {dims}: pass the archive's dims or None")
    grid = np.full((dims[1], dims[0]), np.nan)
    grid[i1, i0] = tp
    ax = _new_ax(ax)
    if ranges is not None and tuple(dims) == cfg_dims:
        extent = (ranges[0][0], ranges[0][1], ranges[1][0], ranges[1][1])
        ax.set_xlabel("AMDW")
        ax.set_ylabel("ACD")
    else:
        extent = (-0.5, dims[0] - 0.5, -0.5, dims[1] - 0.5)
        ax.set_xlabel("AMDW (archive cell)")
        ax.set_ylabel("ACD (archive cell)")
    cmap = plt.get_cmap("viridis").with_extremes(bad=(1.0, 1.0, 1.0, 0.0))
    im = ax.imshow(
        np.ma.masked_invalid(grid),
        origin="lower",
        cmap=cmap,
        interpolation="nearest",
        aspect="auto",
        extent=extent,
    )
    ax.figure.colorbar(im, ax=ax, label="throughput (tasks per step)")
    ax.set_title(f"archive: {int(np.isfinite(grid).sum())} of {dims[0] * dims[1]} cells filled")
    return ax


def t_quantile_975(df: int) -> float:
    """The 97.5% quantile of Student's t with ``df`` degrees of freedom (``scipy.stats.t.ppf``).

    Raises:
        InputError: If ``df < 1``.
        MissingExtraError: If scipy is missing (install ``tmo[viz]``).
    """
    require("scipy", "the t-interval of a plot")
    from tmo.stats import t_quantile

    return t_quantile(0.975, df)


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
    ax.set_ylabel("throughput (tasks per step)")
    ax.set_title(f"{problem.floor.name}, T = {problem.horizon}: mean and 95% interval of {n_sims} runs")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax
