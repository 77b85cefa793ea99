"""Pictures of optimisation runs: progress against the budget spent, and MAP-Elites' archive (matplotlib).

Both read a run folder through :class:`tmo.runs.RunFolder` (its history, archive and problem), and their
titles name the method, the run folder and the best throughput (:class:`tmo.viz.words.RunContext`). They are
part of :mod:`tmo.viz.plots`, which re-exports them; like every plot function there they take ``ax=None``
and return the Axes.
"""

from __future__ import annotations

from collections.abc import Mapping as MappingABC
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from weakref import WeakKeyDictionary

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.lines import Line2D

from tmo.errors import InputError, TmoError, TmoIOError
from tmo.extras import require
from tmo.runs import RunFolder
from tmo.runs.archive import ARCHIVE, Archive, read_archive_csv
from tmo.runs.history import HISTORY, read_history_columns
from tmo.viz.legend import place_legend
from tmo.viz.words import THROUGHPUT_LABEL, TIMESTEPS_LABEL, RunContext, headline, problem_words

__all__ = ["plot_archive", "plot_progress", "t_quantile_975"]

Columns = dict[str, npt.NDArray[np.generic]]
History = str | Path | Sequence[MappingABC[str, float]]
_NEEDED = ("evaluations", "best", "mean")


@dataclass(frozen=True)
class _Drawn:
    """One run drawn by :func:`plot_progress`, for the title of the Axes it shares."""

    name: str | None
    run: str | None
    best: float | None
    problem: str | None


#: The runs drawn on an Axes, by the line of their best (a line removed from the Axes drops its run).
_DRAWN: WeakKeyDictionary[Line2D, _Drawn] = WeakKeyDictionary()


def t_quantile_975(df: int) -> float:
    """The 97.5% quantile of Student's t with ``df`` degrees of freedom (``scipy.stats.t.ppf``).

    Raises:
        InputError: If ``df < 1``.
        MissingExtraError: If scipy is missing (install ``tmo[viz]``).
    """
    require("scipy", "the t-interval of a plot")
    from tmo.stats import t_quantile

    return t_quantile(0.975, df)


def new_axes(ax: Axes | None, figsize: tuple[float, float] = (6.4, 4.8)) -> Axes:
    """``ax``, or the Axes of a new figure of ``figsize`` inches when it is None."""
    if ax is not None:
        return ax
    _, new = plt.subplots(figsize=figsize)
    return new


def run_folder_of(folder: Path) -> RunFolder | None:
    """The run folder at ``folder`` when it is one (it has a ``config.json``), else None.

    Raises:
        TmoIOError: If its ``config.json`` is damaged.
        ConfigError: If its ``config.json`` is not a run configuration written by tmo.
    """
    return RunFolder.open(folder) if (folder / "config.json").is_file() else None


def _rows_columns(rows: Sequence[MappingABC[str, float]]) -> Columns:
    """The columns of history rows given as dicts (the keys of the first row)."""
    if not rows:
        return {}
    try:
        return {k: np.array([float(r[k]) for r in rows], dtype=np.float64) for k in rows[0]}
    except KeyError as e:
        raise InputError(f"every history row needs the columns of the first; a row lacks {e}") from None
    except (TypeError, ValueError) as e:
        raise InputError(f"the history rows hold a value that is not a number ({e})") from None


def _history(history: History) -> tuple[Columns, RunFolder | None]:
    """The history's columns, and its run folder when it is one's (read through the run folder's readers)."""
    if not isinstance(history, (str, Path)):
        columns, folder = _rows_columns(history), None
    else:
        path = Path(history)
        file = path / HISTORY if path.is_dir() else path
        if not file.is_file():
            raise TmoIOError(f"no history at {file}: pass a run folder or its {HISTORY}")
        folder = run_folder_of(file.parent) if file.name == HISTORY else None
        columns = folder.history_columns() if folder is not None else read_history_columns(file)
    if columns:
        missing = [k for k in _NEEDED if k not in columns]
        if missing:
            raise InputError(f"the history needs the column {missing[0]!r}; it has {sorted(columns)}")
    return columns, folder


def _timesteps(columns: Columns, folder: RunFolder | None, ctx: RunContext | None) -> npt.NDArray[np.float64]:
    """Simulated timesteps spent by each row.

    The history's own column (screened EA, factorial screening), else evaluations x n_sims x T from the run
    folder (EA, MAP-Elites).
    """
    if "timesteps" in columns:
        return np.asarray(columns["timesteps"], dtype=np.float64)
    inner = folder.config.get("config") if folder is not None else None
    n_sims = inner.get("n_sims") if isinstance(inner, MappingABC) else None
    if n_sims is None or ctx is None:
        raise InputError(
            "cannot tell the timesteps spent: pass a run folder (it records n_sims and T), rows with a "
            "'timesteps' column, or x='evaluations'"
        )
    evals = np.asarray(columns.get("evaluations", np.zeros(0)), dtype=np.float64)
    return evals * float(n_sims) * float(ctx.problem.horizon)


def _incumbent_sd(folder: RunFolder | None) -> float | None:
    """Standard deviation of the final incumbent's simulations (the checkpoint's), if there is one."""
    if folder is None or not (folder.path / "checkpoint.npz").is_file():
        return None
    try:
        loaded = folder.load_checkpoint(history=False)
    except TmoError:
        return None  # a folder of an earlier tmo, or damaged: draw without the band
    sims = loaded.state.get("incumbent_sims") if loaded is not None else None
    if not isinstance(sims, list) or len(sims) < 2:
        return None
    return float(np.std(np.asarray(sims, dtype=np.float64), ddof=1))


def _progress_title(ax: Axes) -> str:
    """The title of every run drawn on ``ax``: the problem once, then each run's method, folder and best."""
    drawn = [_DRAWN[line] for line in ax.get_lines() if line in _DRAWN]
    runs = [headline(d.name, d.run, d.best) or "best so far" for d in drawn]
    problems = {d.problem for d in drawn}
    if len(problems) != 1 or None in problems:
        return "\n".join(runs)
    problem = str(next(iter(problems)))
    # one run: its method, folder and best first, the problem below; several: the problem, then each run
    return "\n".join([*runs, problem] if len(runs) == 1 else [problem, *runs])


def plot_progress(
    history: History,
    *,
    ax: Axes | None = None,
    label: str | None = None,
    x: str = "timesteps",
) -> Axes:
    """Best-so-far and per-iteration mean throughput against the simulated timesteps spent.

    Every optimiser is drawn on the budget it spends: simulated timesteps (the screened EA and factorial
    screening record them; the EA and MAP-Elites spend evaluations x N_e x T, read from the run folder), so
    runs with different numbers of simulations per mapping compare fairly. The screened EA's best is its
    incumbent's estimate, the mean of ``incumbent_sims`` simulations; its band is the 95% t-interval of that
    mean, with the standard deviation of the final incumbent's simulations (from the checkpoint) standing in
    for each row's. The title names each run drawn on the Axes (method, run folder, best throughput) and
    their problem; the legend is placed clear of the lines (:func:`tmo.viz.legend.place_legend`).

    Args:
        history: A run folder, its ``history.csv``, or the rows themselves (dicts with at least
            ``evaluations``, ``best`` and ``mean``; ``timesteps`` for ``x="timesteps"`` without a folder).
        ax: Axes to draw into; a new figure when ``None``.
        label: Name of the run in the legend and the title (default: its method, for a run folder);
            several runs can share one Axes.
        x: ``"timesteps"`` (simulated timesteps) or ``"evaluations"`` (evaluated mappings).

    Returns:
        The Axes.

    Raises:
        InputError: If ``x`` is unknown, the rows lack a column, or the timesteps cannot be told.
        TmoIOError: If ``history`` names no history file or a damaged one.
    """
    if x not in ("timesteps", "evaluations"):
        raise InputError(f"x must be 'timesteps' or 'evaluations', got {x!r}")
    columns, folder = _history(history)
    ctx = RunContext.of(folder) if folder is not None else None
    name = label if label is not None else (ctx.method if ctx is not None else None)
    ax = new_axes(ax)
    empty = np.zeros(0, dtype=np.float64)
    xs = _timesteps(columns, folder, ctx) if x == "timesteps" else columns.get("evaluations", empty)
    prefix = f"{name}: " if name else ""
    best = np.asarray(columns.get("best", empty), dtype=np.float64)
    screened = "incumbent_sims" in columns  # the screened EA re-estimates its incumbent
    what = "incumbent's estimate" if screened else "best so far"
    (line,) = ax.plot(xs, best, label=f"{prefix}{what}")
    sd = _incumbent_sd(folder) if screened else None
    if sd is not None:
        n = np.maximum(2.0, np.asarray(columns["incumbent_sims"], dtype=np.float64))
        half = np.array([t_quantile_975(int(k) - 1) for k in n]) * sd / np.sqrt(n)
        ax.fill_between(xs, best - half, best + half, color=line.get_color(), alpha=0.2, linewidth=0,
                        label=f"{prefix}95% interval of the incumbent")  # fmt: skip
    ax.plot(xs, columns.get("mean", empty), linestyle=":", color=line.get_color(), alpha=0.8,
            label=f"{prefix}mean of iteration")  # fmt: skip
    _DRAWN[line] = _Drawn(
        name=name,
        run=ctx.run if ctx is not None else None,
        best=float(best[-1]) if best.size else None,
        problem=problem_words(ctx.problem) if ctx is not None else None,
    )
    ax.set_xlabel(TIMESTEPS_LABEL if x == "timesteps" else "evaluated mappings")
    ax.set_ylabel(THROUGHPUT_LABEL)
    ax.set_title(_progress_title(ax), fontsize="medium")
    ax.grid(alpha=0.3)
    place_legend(ax)
    return ax


def _archive(archive: str | Path) -> tuple[Archive, RunFolder | None]:
    """The archive of a run folder or an ``archive.csv`` (through the run folder's reader when in one)."""
    path = Path(archive)
    file = path / ARCHIVE if path.is_dir() else path
    if not file.is_file():
        raise TmoIOError(f"no archive at {file}: pass a MAP-Elites run folder or its {ARCHIVE}")
    folder = run_folder_of(file.parent) if file.name == ARCHIVE else None
    return (folder.archive() if folder is not None else read_archive_csv(file)), folder


def plot_archive(archive: str | Path, *, ax: Axes | None = None, dims: tuple[int, int] | None = None) -> Axes:
    """Heatmap of a MAP-Elites archive: each cell's elite throughput, empty cells blank.

    Args:
        archive: A run folder or its ``archive.csv`` (columns ``index_0, index_1, amdw, acd, throughput,
            theta``). When the run folder records the archive's ``dims`` and ``ranges`` (as
            :func:`tmo.optim.map_elites.run_map_elites` does), the axes show AMDW and ACD values; otherwise
            cell indices. The title names the method, the run folder, the best elite's throughput, the cells
            filled and the problem.
        ax: Axes to draw into; a new figure when ``None``.
        dims: Cells along AMDW and ACD; when ``None``, those the run folder records, else inferred from the
            largest indices.

    Returns:
        The Axes (a colour bar is added beside it).

    Raises:
        TmoIOError: If ``archive`` names no archive file or a damaged one.
        ConfigError: If the folder is a run of another method.
        InputError: If the archive's indices exceed ``dims``.
    """
    arch, folder = _archive(archive)
    i0, i1 = arch.cells[:, 0], arch.cells[:, 1]
    if dims is None:
        dims = arch.dims or (int(i0.max()) + 1 if i0.size else 1, int(i1.max()) + 1 if i1.size else 1)
    if i0.size and (i0.max() >= dims[0] or i1.max() >= dims[1] or min(i0.min(), i1.min()) < 0):
        raise InputError(f"archive indices exceed dims {dims}: pass the archive's dims or None")
    grid = np.full((dims[1], dims[0]), np.nan)
    grid[i1, i0] = arch.objectives
    ax = new_axes(ax)
    ranges = arch.ranges
    if ranges is not None and tuple(dims) == arch.dims:
        extent = (ranges[0][0], ranges[0][1], ranges[1][0], ranges[1][1])
        ax.set_xlabel("AMDW")
        ax.set_ylabel("ACD")
    else:
        extent = (-0.5, dims[0] - 0.5, -0.5, dims[1] - 0.5)
        ax.set_xlabel("AMDW (archive cell)")
        ax.set_ylabel("ACD (archive cell)")
    cmap = plt.get_cmap("viridis").with_extremes(bad=(1.0, 1.0, 1.0, 0.0))
    im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", cmap=cmap, interpolation="nearest",
                   aspect="auto", extent=extent)  # fmt: skip
    ax.figure.colorbar(im, ax=ax, label=THROUGHPUT_LABEL)
    filled = f"{int(np.isfinite(grid).sum())} of {dims[0] * dims[1]} archive cells filled"
    best = float(arch.objectives.max()) if len(arch) else None
    if folder is not None:
        title = RunContext.of(folder).title(throughput=best, detail=filled)
    else:
        title = f"{headline('MAP-Elites archive', None, best)}\n{filled}"
    ax.set_title(title, fontsize="medium")
    return ax
