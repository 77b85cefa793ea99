"""MAP-Elites' pyribs parts: the study's emitter, the scheduler, and the archive as text.

Kept apart from :mod:`tmo.optim.map_elites` so that the optimiser's configuration and table entry import
without pyribs (the ``qd`` extra), which this module needs and loads (about 1.7 s).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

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
from tmo.mapping.core import Mapping
from tmo.optim.mutation import geometric_mutation, initial_population
from tmo.optim.space import SearchSpace
from tmo.runs.archive import ARCHIVE_COLUMNS

if TYPE_CHECKING:
    from tmo.optim.map_elites import MapElitesConfig, Ranges

__all__ = ["StudyEmitter", "archive_best", "archive_csv", "make_scheduler"]

IntArray = npt.NDArray[np.int64]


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


def make_scheduler(
    problem: Problem, config: MapElitesConfig, ranges: Ranges, space: SearchSpace | None = None
) -> Scheduler:
    """A pyribs scheduler of one :class:`ribs.archives.GridArchive` and one :class:`StudyEmitter`.

    The archive's and the emitter's generators are both spawned from ``config.seed``.
    """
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


def archive_csv(archive: GridArchive) -> str:
    """The archive as ``archive.csv`` text (:data:`tmo.runs.archive.ARCHIVE_COLUMNS`), in cell order."""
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


def archive_best(archive: GridArchive, problem: Problem) -> tuple[Mapping, float]:
    """The archive's best elite as a mapping of ``problem``, and its objective."""
    elite = archive.best_elite
    return Mapping(np.asarray(elite["solution"], dtype=np.int64), problem), float(elite["objective"])
