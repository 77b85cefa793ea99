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

Every iteration writes its run folder (:class:`tmo.runs.RunFolder`, through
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
import sys
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError, InputError, InternalError
from tmo.evaluate import BatchResult
from tmo.extras import installed
from tmo.mapping.core import Mapping
from tmo.mapping.measures import DEFAULT_TOP_SHARE, amdw_acd, chute_workstation_distance, top_destinations
from tmo.mapping.validity import DEFAULT_DELTA
from tmo.optim.asktell import Best, Iteration, Optimizer, OptimizerState, Request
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
from tmo.optim.mutation import initial_population
from tmo.optim.result import OptimResult
from tmo.optim.runner import run
from tmo.optim.space import SearchSpace
from tmo.runs import RunFolder

if TYPE_CHECKING:
    from ribs.archives import GridArchive
    from ribs.schedulers import Scheduler

__all__ = [
    "HISTORY_COLUMNS",
    "KIND",
    "MapElites",
    "MapElitesConfig",
    "QDResult",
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
_STATE_KEYS = ("format", "n_evals", "archive", "emitter_rng", "initialised")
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


def _write_heatmap(folder: RunFolder) -> None:
    """Writes ``archive.png`` (:func:`tmo.viz.plots.plot_archive`) atomically into the run folder.

    Without matplotlib (the ``viz`` extra) the picture is skipped with one line on stderr: the run and its
    ``archive.csv`` are complete, and ``tmo plot`` draws the picture later.
    """
    if not installed("matplotlib"):
        print(
            f"archive.png not drawn: matplotlib is not installed (pip install 'tmo[viz]', then "
            f"tmo plot {folder.path})",
            file=sys.stderr,
        )
        return
    from matplotlib.figure import Figure

    from tmo.viz.plots import plot_archive

    fig = Figure(figsize=(6.4, 5.2), layout="constrained")
    plot_archive(folder.path, ax=fig.add_subplot())
    tmp = folder.path / "archive.png.tmp"
    fig.savefig(tmp, format="png", dpi=110)
    os.replace(tmp, folder.path / "archive.png")


class MapElites(Optimizer[MapElitesConfig]):
    """MAP-Elites as an ask/tell optimiser (:mod:`tmo.optim.asktell`; needs the ``qd`` extra).

    Each :meth:`ask` is one batch of the study's emitter (the initial population, then ``lam`` repaired
    mutants of elites; the last batch cut to the budget), each wanting ``n_sims`` simulations. A mapping's
    objective is the mean of its told values; :meth:`tell` takes its measures too (default: its AMDW and ACD,
    :func:`tmo.mapping.measures.amdw_acd`). Its state is the archive, the emitter's generator and the count.

    Args:
        problem: The problem.
        config: The parameters (``ranges`` None: :func:`default_ranges`).
        state: A :meth:`state` to continue from (None: a new run).
        space: The search space (None: the one of ``problem`` and ``config``).
        clock: Seconds since the run began (None: since this object was made).
    """

    KIND: ClassVar[str] = KIND
    STATE_KEYS: ClassVar[tuple[str, ...]] = _STATE_KEYS

    def __init__(
        self,
        problem: Problem,
        config: MapElitesConfig = MapElitesConfig(),
        *,
        state: OptimizerState | None = None,
        space: SearchSpace | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        from tmo.optim.emitter import make_scheduler

        config = config.resolved(problem)
        assert config.ranges is not None
        space = SearchSpace.for_config(problem, config) if space is None else space
        self.scheduler: Scheduler = make_scheduler(problem, config, config.ranges, space)
        self.done = 0
        self._measures: npt.NDArray[np.float64] | None = None
        super().__init__(problem, config, state=state, space=space, clock=clock)

    @classmethod
    def prepare(cls, problem: Problem, config: MapElitesConfig) -> MapElitesConfig:
        """``config`` with its archive ranges filled in (what the run folder records)."""
        return config.resolved(problem)

    @property
    def archive(self) -> GridArchive:
        """The pyribs archive."""
        return cast("GridArchive", self.scheduler.archive)

    @property
    def _emitter(self) -> Any:
        return self.scheduler.emitters[0]

    def _load(self, state: OptimizerState) -> None:
        from tmo.optim.archive_state import restore_archive

        data = state.data
        if data["format"] != _CHECKPOINT_FORMAT:
            raise ConfigError(
                f"the checkpoint has MAP-Elites state format {data['format']!r}; "
                f"this tmo reads format {_CHECKPOINT_FORMAT}"
            )
        restore_archive(self.archive, data["archive"], state.arrays)
        self._emitter.rng.bit_generator.state = data["emitter_rng"]
        self._emitter.initialised = bool(data["initialised"])
        self.done = int(data["n_evals"])

    def _state(self) -> OptimizerState:
        from tmo.optim.archive_state import archive_state

        archive_data, arrays = archive_state(self.archive)
        data = {
            "format": _CHECKPOINT_FORMAT,
            "n_evals": self.done,
            "archive": archive_data,
            "emitter_rng": self._emitter.rng.bit_generator.state,
            "initialised": self._emitter.initialised,
        }
        return OptimizerState(data, {k: np.array(v) for k, v in arrays.items()})

    def _out_of_budget(self) -> bool:
        """Whether ``n_evals`` mappings are evaluated."""
        return self.done >= self.config.n_evals

    @property
    def spent(self) -> int:
        """Mappings evaluated."""
        return self.done

    @property
    def total(self) -> int:
        """``n_evals``."""
        return self.config.n_evals

    @property
    def best(self) -> Best:
        """The archive's best elite and its objective (``-inf`` and the zero mapping while it is empty)."""
        from tmo.optim.emitter import archive_best

        if self.archive.empty:
            return Best(Mapping(np.zeros(self.problem.n_chutes, dtype=np.int64), self.problem), -math.inf)
        mapping, objective = archive_best(self.archive, self.problem)
        return Best(mapping, objective)

    def tell(self, values: BatchResult | npt.ArrayLike, measures: npt.ArrayLike | None = None) -> None:
        """Gives the batch's values (see :meth:`tmo.optim.asktell.Optimizer.tell`) and, optionally, measures.

        Args:
            values: The batch's :class:`tmo.BatchResult`, or values ``[B]`` or ``[B, S]``.
            measures: ``[B, 2]`` measures of the batch's mappings (None: their AMDW and ACD).

        Raises:
            InputError: If no batch is pending or the values or measures do not fit it.
        """
        self._measures = None if measures is None else _checked_measures(measures, self.request)
        super().tell(values)

    def _iteration(self) -> Iteration:
        """One batch: ask the scheduler, receive the values, tell the archive; returns its history row."""
        cfg = self.config
        self._emitter.batch_size = min(cfg.lam, cfg.n_evals - self.done)
        thetas = np.asarray(self.scheduler.ask(), dtype=np.int64)
        told = yield Request(thetas, cfg.n_sims, self.done)
        objective = told.values.mean(axis=1)
        measures = self._measures
        if measures is None:
            measures = amdw_acd(thetas, self.problem, top_share=cfg.top_share)
        self.scheduler.tell(objective, measures)
        self.done += len(thetas)
        stats = self.archive.stats
        return {
            "evaluations": self.done,
            "best": float(cast(float, stats.obj_max)),
            "mean": float(objective.mean()),
            "evals_per_s": len(thetas),
            "elapsed_s": None,
            "archive_size": int(stats.num_elites),
            "coverage": float(stats.coverage),
            "qd_score": float(stats.qd_score),
        }

    def describe(self) -> str:
        """The progress bar's label."""
        return "map-elites"

    def postfix(self) -> dict[str, str]:
        """The best objective and the archive's occupied cells."""
        return {"best": f"{self.best.estimate:.4f}", "cells": str(len(self.archive))}

    def write_outputs(self, folder: RunFolder, final: bool) -> None:
        """Writes ``archive.csv`` and the best mapping; at the end also ``archive.png``."""
        from tmo.optim.emitter import archive_csv

        if final:
            _write_heatmap(folder)
            return
        folder.write_text("archive.csv", archive_csv(self.archive))
        best = self.best
        folder.write_best(best.mapping, best.estimate)

    def result(self, run_dir: Path, history: list[dict[str, Any]]) -> QDResult:
        """The run's :class:`QDResult`.

        Raises:
            InternalError: If the archive is empty.
        """
        if self.archive.empty:  # pragma: no cover - n_evals >= 1 and every first mapping of a cell is kept
            raise InternalError("MAP-Elites ended with an empty archive")
        best, stats = self.best, self.archive.stats
        return QDResult(
            best=best.mapping,
            best_throughput=best.estimate,
            n_evals=self.done,
            archive_size=int(stats.num_elites),
            coverage=float(stats.coverage),
            history=history,
            run_dir=run_dir,
        )


def _checked_measures(measures: npt.ArrayLike, request: Request | None) -> npt.NDArray[np.float64]:
    rows = 0 if request is None else len(request.thetas)
    try:
        x = np.asarray(measures, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"MAP-Elites tell() needs [B, 2] numeric measures; got {measures!r}") from None
    if x.shape != (rows, 2) or not np.isfinite(x).all():
        raise InputError(f"MAP-Elites tell() needs finite measures of shape ({rows}, 2); got {x.shape}")
    return x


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
    result = run(MapElites, problem, config, out=out, resume=resume, progress=progress, executor=executor)
    return cast(QDResult, result)
