"""MAP-Elites over (AMDW, ACD) with pyribs: the study's quality-diversity optimiser.

Mouret and Clune, "Illuminating search spaces by mapping elites" (2015), as the study applies it to
destination-to-chute task mappings: a :class:`ribs.archives.GridArchive` (default 25 x 25) over the two
measures of :func:`tmo.mapping.measures.amdw_acd` keeps the best mapping per cell. The first batch is the
study's
initial population (:func:`tmo.optim.mutation.initial_population`: sampled mappings, plus the min-dist and
cluster
greedy mappings when ``greedy_init``); each later batch draws ``lam`` parents uniformly from the archive's
elites, mutates each with :func:`tmo.optim.mutation.geometric_mutation` and repairs it with
:func:`tmo.mapping.repair_array`. The objective is the mean throughput over ``n_sims`` simulations
(:func:`tmo.evaluate_batch`, mapping ``i`` of the run using the random streams of index ``i``).

Every iteration writes its run folder (:class:`tmo.optim.folder.RunFolder`, through
:class:`tmo.optim.session.Session`): the checkpoint (pyribs scheduler with its
archive and emitter, every random generator state, the evaluation count and the history), ``history.csv``,
``archive.csv`` and the best mapping. ``resume=DIR`` continues a run and ends with exactly the result of an
uninterrupted run with the same configuration.

Example:
    >>> import tmo
    >>> from tmo.optim.map_elites import MapElitesConfig, run_map_elites
    >>> import pathlib, tempfile
    >>> problem = tmo.Problem(tmo.Floor.small(), 6, 20, 200)
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> res = run_map_elites(problem, MapElitesConfig(lam=8, n_evals=40, n_sims=2), out=out, progress=False)
    >>> res.n_evals, res.archive_size > 1, sorted(p.name for p in out.iterdir())[:3]
    (40, True, ['archive.csv', 'archive.png', 'best.json'])
"""

from __future__ import annotations

import dataclasses
import math
import os
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, cast

import numpy as np
import numpy.typing as npt

from tmo.extras import require

try:
    from ribs.archives import GridArchive
    from ribs.emitters import EmitterBase
    from ribs.schedulers import Scheduler
except ImportError:  # pragma: no cover - only without the qd extra
    require("ribs", "MAP-Elites")
    raise

from tmo._core import Problem
from tmo.errors import ConfigError, InternalError
from tmo.mapping.core import Mapping
from tmo.mapping.measures import DEFAULT_TOP_SHARE, amdw_acd, chute_workstation_distance, top_destinations
from tmo.mapping.validity import DEFAULT_DELTA
from tmo.optim.archive_state import archive_state, restore_archive
from tmo.optim.config import (
    OperationsFields,
    OptimConfig,
    check_bool,
    check_int,
    check_real,
    check_seed,
    check_threads,
    invalid,
)
from tmo.optim.folder import RunFolder
from tmo.optim.mutation import geometric_mutation, initial_population
from tmo.optim.result import OptimResult
from tmo.optim.session import Session, resume_config
from tmo.optim.space import SearchSpace

__all__ = [
    "ARCHIVE_COLUMNS",
    "HISTORY_COLUMNS",
    "KIND",
    "MapElitesConfig",
    "QDResult",
    "StudyEmitter",
    "default_ranges",
    "floor_bounds",
    "run_map_elites",
]

IntArray = npt.NDArray[np.int64]
Ranges = tuple[tuple[float, float], tuple[float, float]]

#: The run folder kind of MAP-Elites runs.
KIND = "map-elites"
#: Layout version of the MAP-Elites state in the checkpoint.
_CHECKPOINT_FORMAT = 2
_STATE_KEYS = ("format", "n_evals", "elapsed_s", "archive", "emitter_rng", "initialised")
#: The most archive cells (``dims[0] * dims[1]``): the archive stores a mapping per cell.
MAX_CELLS = 100_000
#: History columns of a MAP-Elites run, in order.
HISTORY_COLUMNS = (
    "iteration",
    "evaluations",
    "best",
    "mean",
    "evals_per_s",
    "elapsed_s",
    "archive_size",
    "coverage",
    "qd_score",
)
#: archive.csv columns, in order.
ARCHIVE_COLUMNS = ("index_0", "index_1", "amdw", "acd", "throughput", "theta")


@dataclass(frozen=True, kw_only=True)
class MapElitesConfig(OptimConfig, OperationsFields):
    """Parameters of a MAP-Elites run (the study's defaults, but a 100,000-evaluation budget).

    Attributes:
        lam: Mappings per batch (lambda): the initial population and each later batch of mutants.
        n_sims: Simulations per mapping (N_e); the objective is their mean throughput.
        n_evals: Evaluated mappings after which the run stops (N_eval; the study used 100,000 for setups 1
            and 2, 200,000 for setups 3 and 4). The last batch is cut to fit.
        greedy_init: Replace the last two initial mappings by the min-dist and cluster greedy mappings.
        seed: Master seed of the whole run: simulations, initialisation, mutation and parent choice.
        p_mutation: Parameter p of the geometric number of mutated chutes (mean 1/p).
        delta: Slack factor of the volume bounds ``U_j`` that repair enforces.
        dims: Archive cells along AMDW and ACD.
        ranges: ``((amdw_lo, amdw_hi), (acd_lo, acd_hi))`` archive bounds; None derives them from the floor
            with :func:`default_ranges`. Mappings outside fall into the edge cells (pyribs clips the cell
            index; the stored measures are the true values).
        top_share: Share of high-volume destinations the measures are taken over.
        n_threads: Threads for simulation and repair (None = all cores); never changes results.
        start, max_changes, objective: The mapping in use today, the change budget around it and the
            objective over volume scenarios (:class:`tmo.optim.config.OperationsFields`; off by default).
    """

    OWNER: ClassVar[str] = "MAP-Elites"

    lam: int = 100
    n_sims: int = 5
    n_evals: int = 100_000
    greedy_init: bool = False
    seed: int = 0
    p_mutation: float = 0.5
    delta: float = DEFAULT_DELTA
    dims: tuple[int, int] = (25, 25)
    ranges: Ranges | None = None
    top_share: float = DEFAULT_TOP_SHARE
    n_threads: int | None = None

    def __post_init__(self) -> None:
        owner = self.OWNER
        for name in ("lam", "n_sims", "n_evals"):
            check_int(owner, name, getattr(self, name), 1, "use an integer >= 1")
        check_seed(owner, self.seed)
        for name in ("lam", "n_sims", "n_evals", "seed"):
            object.__setattr__(self, name, int(getattr(self, name)))
        check_bool(owner, "greedy_init", self.greedy_init)
        if self.greedy_init and min(self.lam, self.n_evals) < 2:
            raise invalid(
                owner,
                "lam",
                self.lam,
                "greedy_init puts the two greedy mappings into the initial population: "
                f"use lam >= 2 and n_evals >= 2 (n_evals = {self.n_evals})",
            )
        check_real(
            owner,
            "p_mutation",
            self.p_mutation,
            0.0,
            "use 0 < p_mutation <= 1 (the study uses 0.5)",
            strict=True,
            high=1.0,
        )
        check_real(owner, "delta", self.delta, 0.0, "use a finite delta > 0 (default 1.5)", strict=True)
        check_real(owner, "top_share", self.top_share, 0.0, "use 0 < top_share <= 1", strict=True, high=1.0)
        dims = tuple(self.dims)
        if len(dims) != 2 or not all(isinstance(d, int) and not isinstance(d, bool) and d >= 1 for d in dims):
            raise invalid(owner, "dims", self.dims, "give two integers >= 1 (cells along AMDW, ACD)")
        if dims[0] * dims[1] > MAX_CELLS:
            raise invalid(owner, "dims", self.dims, f"use at most {MAX_CELLS:,} archive cells in all")
        object.__setattr__(self, "dims", (int(dims[0]), int(dims[1])))
        if self.ranges is not None:
            object.__setattr__(self, "ranges", _check_ranges(self.ranges))
        check_threads(owner, self.n_threads)
        self.check_operations(owner)

    def resolved(self, problem: Problem) -> MapElitesConfig:
        """This configuration with its archive ranges filled in (what the run folder records)."""
        if self.ranges is not None:
            return self
        return dataclasses.replace(self, ranges=default_ranges(problem, self.top_share))


def _check_ranges(ranges: Any) -> Ranges:
    try:
        (a_lo, a_hi), (c_lo, c_hi) = ranges
        out = ((float(a_lo), float(a_hi)), (float(c_lo), float(c_hi)))
    except (TypeError, ValueError):
        raise invalid("MAP-Elites", "ranges", ranges, "give ((amdw_lo, amdw_hi), (acd_lo, acd_hi))") from None
    for name, (lo, hi) in zip(("AMDW", "ACD"), out, strict=True):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise invalid("MAP-Elites", "ranges", ranges, f"the {name} range must be finite with lo < hi")
    return out


@dataclass(frozen=True, repr=False)
class QDResult(OptimResult):
    """Outcome of :func:`run_map_elites`: an :class:`tmo.optim.OptimResult` with the archive's size.

    ``best`` is the archive's best mapping, ``best_throughput`` its mean over ``n_sims`` simulations and
    ``history`` has the columns :data:`HISTORY_COLUMNS`.

    Attributes:
        archive_size: Occupied archive cells.
        coverage: ``archive_size`` / number of cells.
    """

    archive_size: int = 0
    coverage: float = 0.0


#: Sampled mappings whose measures place the default archive ranges, and the seed they are drawn with.
RANGE_SAMPLES, RANGE_SEED = 200, 0
#: How far the default ranges reach beyond the sampled mappings' span, as a share of it, on each side.
RANGE_MARGIN = 0.5


def floor_bounds(problem: Problem) -> Ranges:
    """Bounds that hold every possible mapping of the floor (the widest sensible archive).

    - **AMDW**: ``[min d, max d]`` over the chutes' workstation distances ``d``
      (:func:`tmo.mapping.measures.chute_workstation_distance`): a mean of some of them lies in between.
    - **ACD**: ``[0, half the diagonal of the chute block]``. For one destination, the mean distance of its
      chutes to their centroid is at most the root mean square distance, whose square is the variance of the
      chute coordinates, at most ``(w**2 + h**2) / 4`` for a block of ``w`` x ``h`` cells (Popoviciu); the ACD
      is an average of such means, so the same bound holds.

    A degenerate range (all chutes at the same distance, or a single chute position) is widened to one cell.
    """
    floor = problem.floor
    d = chute_workstation_distance(floor)
    a_lo, a_hi = float(d.min()), float(d.max())
    coords = np.array([floor.coords(int(c)) for c in floor.chutes], dtype=np.float64)
    extent = coords.max(axis=0) - coords.min(axis=0)
    c_hi = 0.5 * float(np.hypot(extent[0], extent[1]))
    if a_hi <= a_lo:
        a_hi = a_lo + 1.0
    if c_hi <= 0.0:
        c_hi = 1.0
    return (a_lo, a_hi), (0.0, c_hi)


def default_ranges(problem: Problem, top_share: float = DEFAULT_TOP_SHARE) -> Ranges:
    """Archive bounds where the elites of a run fall: around the measures of the study's sampled mappings.

    The mutations change a few chutes at a time, so a run's elites stay close to where its sampled start
    mappings are (on the study's setups 1 and 2, 20,000 evaluations kept them within the span of 200 sampled
    mappings; ``experiments/map_elites_ranges.py``). The ranges are that span over :data:`RANGE_SAMPLES`
    sampled mappings (drawn with seed :data:`RANGE_SEED`, the same for every run), widened by
    :data:`RANGE_MARGIN` of it on each side and clipped to :func:`floor_bounds`. Mappings outside (the greedy
    ones, for instance) fall into the edge cells.

    Args:
        problem: The problem (its floor and weights).
        top_share: Share of high-volume destinations the measures are taken over.

    Returns:
        ``((amdw_lo, amdw_hi), (acd_lo, acd_hi))``.

    Raises:
        ConfigError: If ``top_share`` is not in ``(0, 1]`` or the repair is infeasible for ``problem``.
    """
    top_destinations(problem, top_share)  # validates top_share
    bounds = floor_bounds(problem)
    rng = np.random.default_rng(RANGE_SEED)
    sampled = initial_population(problem, RANGE_SAMPLES, greedy_init=False, rng=rng)
    measures = amdw_acd(sampled, problem, top_share=top_share)
    out = []
    for axis, (lo_bound, hi_bound) in enumerate(bounds):
        lo, hi = float(measures[:, axis].min()), float(measures[:, axis].max())
        pad = max(RANGE_MARGIN * (hi - lo), 0.5)
        lo, hi = max(lo - pad, lo_bound), min(hi + pad, hi_bound)
        if hi <= lo:
            lo, hi = lo_bound, hi_bound
        out.append((lo, hi))
    return (out[0][0], out[0][1]), (out[1][0], out[1][1])


class StudyEmitter(EmitterBase):
    """The study's initialisation and mutation as a pyribs emitter (integer solutions).

    The first :meth:`ask` returns the initial population; each later one draws ``batch_size`` parents
    uniformly (with replacement) from the archive's elites, mutates each and repairs every child.

    Args:
        archive: The archive (its solutions are int64 mappings ``[M]``).
        problem: The problem.
        config: The run's parameters.
        rng: The emitter's generator (initialisation and mutation); the archive's own generator chooses
            parents.
        space: The run's search space (None: the one of ``problem`` and ``config``).
    """

    def __init__(
        self,
        archive: GridArchive,
        problem: Problem,
        config: MapElitesConfig,
        rng: np.random.Generator,
        space: SearchSpace | None = None,
    ) -> None:
        m = problem.n_chutes
        super().__init__(
            archive,
            solution_dim=m,
            bounds=None,
            lower_bounds=np.full(m, -1 if problem.disabled else 0, dtype=np.int64),
            upper_bounds=np.full(m, problem.n_destinations - 1, dtype=np.int64),
        )
        self.problem = problem
        self.config = config
        self.space = SearchSpace.for_config(problem, config) if space is None else space
        self.rng = rng
        self.initialised = False
        #: Solutions the next ask returns (the run cuts the last batch to the remaining budget).
        self.batch_size = config.lam

    def ask(self) -> IntArray:
        """``[batch_size, M]`` int64 valid mappings to evaluate."""
        cfg, problem = self.config, self.problem
        if not self.initialised:
            self.initialised = True
            pop = initial_population(
                problem,
                self.batch_size,
                greedy_init=cfg.greedy_init,
                rng=self.rng,
                delta=cfg.delta,
                n_threads=cfg.n_threads,
                space=self.space,
            )
            return np.ascontiguousarray(pop, dtype=np.int64)
        parents = np.asarray(self.archive.sample_elites(self.batch_size)["solution"], dtype=np.int64)
        n, free = problem.n_destinations, self.space.free
        children = np.stack(
            [geometric_mutation(parent, n, self.rng, p=cfg.p_mutation, free=free) for parent in parents]
        ).astype(np.int64)
        return self.space.repair(children)


def _make_scheduler(
    problem: Problem, config: MapElitesConfig, ranges: Ranges, space: SearchSpace | None = None
) -> Scheduler:
    archive_seq, emitter_seq = np.random.SeedSequence(config.seed).spawn(2)
    archive = GridArchive(
        solution_dim=problem.n_chutes,
        dims=config.dims,
        ranges=ranges,
        seed=int(archive_seq.generate_state(1, np.uint64)[0]),
        solution_dtype=np.int64,
        objective_dtype=np.float64,
        measures_dtype=np.float64,
    )
    emitter = StudyEmitter(archive, problem, config, np.random.default_rng(emitter_seq), space)
    return Scheduler(archive, [emitter])


def _archive_csv(archive: GridArchive) -> str:
    data = archive.data(["index", "measures", "objective", "solution"])
    order = np.argsort(data["index"], kind="stable")
    grid = archive.int_to_grid_index(data["index"][order]) if len(order) else np.empty((0, 2), np.int32)
    lines = [",".join(ARCHIVE_COLUMNS)]
    for row, k in enumerate(order):
        amdw, acd = (float(x) for x in data["measures"][k])
        theta = " ".join(str(int(x)) for x in data["solution"][k])
        lines.append(
            f"{int(grid[row][0])},{int(grid[row][1])},{amdw!r},{acd!r},{float(data['objective'][k])!r},{theta}"
        )
    return "\n".join(lines) + "\n"


def _best(archive: GridArchive, problem: Problem) -> tuple[Mapping, float]:
    elite = archive.best_elite
    return Mapping(np.asarray(elite["solution"], dtype=np.int64), problem), float(elite["objective"])


def _write_heatmap(folder: RunFolder) -> None:
    """Writes ``archive.png`` (:func:`tmo.viz.plots.plot_archive`) atomically into the run folder."""
    from matplotlib.figure import Figure

    from tmo.viz.plots import plot_archive

    fig = Figure(figsize=(6.4, 5.2), layout="constrained")
    plot_archive(folder.path, ax=fig.add_subplot())
    tmp = folder.path / "archive.png.tmp"
    fig.savefig(tmp, format="png", dpi=110)
    os.replace(tmp, folder.path / "archive.png")


def _restore(
    session: Session, problem: Problem, config: MapElitesConfig, space: SearchSpace
) -> tuple[Scheduler, int]:
    """The scheduler and evaluation count to continue from: rebuilt from the checkpoint, or new ones."""
    assert config.ranges is not None
    scheduler = _make_scheduler(problem, config, config.ranges, space)
    state = session.state
    if state is None:
        return scheduler, 0
    if state["format"] != _CHECKPOINT_FORMAT:
        raise ConfigError(
            f"the checkpoint in {session.folder.path} has MAP-Elites state format {state['format']!r}; "
            f"this tmo reads format {_CHECKPOINT_FORMAT}"
        )
    restore_archive(cast(GridArchive, scheduler.archive), state["archive"], session.arrays)
    emitter = cast(StudyEmitter, scheduler.emitters[0])
    emitter.rng.bit_generator.state = state["emitter_rng"]
    emitter.initialised = bool(state["initialised"])
    return scheduler, int(state["n_evals"])


def _checkpoint(session: Session, scheduler: Scheduler, done: int) -> None:
    archive_data, arrays = archive_state(cast(GridArchive, scheduler.archive))
    emitter = cast(StudyEmitter, scheduler.emitters[0])
    state = {
        "format": _CHECKPOINT_FORMAT,
        "n_evals": done,
        "archive": archive_data,
        "emitter_rng": emitter.rng.bit_generator.state,
        "initialised": emitter.initialised,
    }
    session.checkpoint(state, arrays)


def _iterate(
    session: Session, scheduler: Scheduler, problem: Problem, config: MapElitesConfig, done: int
) -> int:
    """One batch: ask, evaluate, measure, tell; the history row and the folder's files. Returns its size."""
    t0 = session.elapsed()
    archive = cast(GridArchive, scheduler.archive)
    cast(StudyEmitter, scheduler.emitters[0]).batch_size = min(config.lam, config.n_evals - done)
    thetas = np.asarray(scheduler.ask(), dtype=np.int64)
    res = session.evaluate(
        thetas, problem, n_sims=config.n_sims, seed=config.seed, index_offset=done, objective=config.objective
    )
    objective = res.mean("throughput")
    scheduler.tell(objective, amdw_acd(thetas, problem, top_share=config.top_share))
    now, stats = session.elapsed(), archive.stats
    session.history.append(
        {
            "iteration": len(session.history),
            "evaluations": done + len(thetas),
            "best": float(cast(float, stats.obj_max)),
            "mean": float(objective.mean()),
            "evals_per_s": len(thetas) / max(now - t0, 1e-9),
            "elapsed_s": now,
            "archive_size": int(stats.num_elites),
            "coverage": float(stats.coverage),
            "qd_score": float(stats.qd_score),
        }
    )
    session.folder.write_text("archive.csv", _archive_csv(archive))
    session.folder.write_best(*_best(archive, problem))
    _checkpoint(session, scheduler, done + len(thetas))
    return len(thetas)


def run_map_elites(
    problem: Problem,
    config: MapElitesConfig = MapElitesConfig(),
    *,
    out: Path | str | None = None,
    resume: Path | str | None = None,
    progress: bool = True,
    executor: Executor | None = None,
) -> QDResult:
    """Runs MAP-Elites until ``config.n_evals`` mappings are evaluated.

    Args:
        problem: The problem.
        config: The parameters. With ``resume``: the default means the run's own config; any other must
            match the run's (``n_threads`` may differ).
        out: Run folder to create (None: ``runs/map-elites-<floor>-<UTC time>``).
        resume: An existing MAP-Elites run folder to continue from its last checkpoint (a folder with no
            checkpoint yet starts over; a finished run returns its result without evaluating). ``out``, if
            given too, must be the same folder.
        progress: Show a tqdm bar over evaluations on stderr.
        executor: Evaluate each batch in chunks on this executor (e.g. a Dask ``Client.get_executor()``; see
            :mod:`tmo.parallel`); None evaluates here. The result does not depend on it.

    Returns:
        The :class:`QDResult`; the run folder holds ``config.json``, ``checkpoint.npz``, ``history.csv``,
        ``archive.csv``, ``best.json`` and ``best.npy``, and at the end ``archive.png`` (the archive heatmap).

    Raises:
        ConfigError: If the repair is infeasible for ``problem`` (``M < N`` or ``M > sum U_j``), ``out``
            already holds a run, ``resume`` holds a different run (kind, config, seed or problem), or ``out``
            and ``resume`` differ.
        ClusterError: If ``executor`` cannot run a batch; the message names the run folder to resume.
        TmoIOError: If the run folder cannot be read or written, or its checkpoint is not a MAP-Elites one.
    """
    config = resume_config(config, resume, kind=KIND).resolved(problem)
    space = SearchSpace.for_config(problem, config)  # refuses an infeasible budget before any folder exists
    with Session.start(
        KIND, config, problem, out=out, resume=resume, state_keys=_STATE_KEYS, executor=executor
    ) as session:
        scheduler, done = _restore(session, problem, config, space)
        archive = cast(GridArchive, scheduler.archive)
        with session.progress(config.n_evals, done, unit="eval", desc="map-elites", enabled=progress) as bar:
            while done < config.n_evals:
                size = _iterate(session, scheduler, problem, config, done)
                done += size
                bar.update(size)
                bar.set_postfix(best=f"{_best(archive, problem)[1]:.4f}", cells=len(archive), refresh=False)
        if archive.empty:  # pragma: no cover - n_evals >= 1 and every first mapping of a cell is kept
            raise InternalError("MAP-Elites ended with an empty archive")
        _write_heatmap(session.folder)
        best, best_tp = _best(archive, problem)
        stats = archive.stats
    return QDResult(
        best=best,
        best_throughput=best_tp,
        n_evals=done,
        archive_size=int(stats.num_elites),
        coverage=float(stats.coverage),
        history=session.history,
        run_dir=session.folder.path,
    )
