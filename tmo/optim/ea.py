"""The study's (1 + lambda) evolutionary algorithm, with resumable run folders.

Zhang, Barbosa, Pecora, Li, "Destination-to-Chutes Task Mapping Optimization for Multi-Robot Coordination in
Robotic Sorting Systems", MRS 2025: the "EA" and "EA w/ Greedy Initialization" baselines.

1. Initial population of lambda mappings (:func:`tmo.optim.mutation.initial_population`): all sampled, or
   lambda - 2 sampled plus the min-dist and cluster greedy mappings; each evaluated with N_e simulations; the
   best (highest mean throughput, first on ties) is the incumbent.
2. Each iteration: lambda children of the incumbent by :func:`tmo.optim.mutation.geometric_mutation`, every
child
   repaired (:func:`tmo.mapping.repair_array`), evaluated with N_e simulations; the incumbent is replaced only
   by a *strictly* better child (the first best child on ties).
3. Stop after N_eval evaluated mappings; the last batch is cut so that exactly N_eval are evaluated.

Seeds: one ``np.random.default_rng(seed)`` draws the initial population and every mutation, in that order;
evaluation uses master seed ``seed`` with ``index_offset`` = the number of mappings evaluated before the
batch, so the i-th evaluated mapping (0-based, over the whole run) always gets simulation streams
``(seed, i, s)``. The generator's state is checkpointed after every iteration, so a resumed run continues the
same streams and ends with exactly the result of an uninterrupted run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.mapping import Mapping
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
from tmo.optim.mutation import geometric_mutation, initial_population
from tmo.optim.result import OptimResult
from tmo.optim.runner import run
from tmo.optim.space import SearchSpace
from tmo.runs import RunFolder

__all__ = ["EA", "KIND", "EAConfig", "run_ea"]

#: The run folder kind of EA runs.
KIND = "ea"
#: Keys of the EA's checkpoint state.
_STATE_KEYS = ("best_theta", "best_throughput", "rng_state", "n_evals")

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True, kw_only=True)
class EAConfig(OptimConfig, OperationsFields):
    """Parameters of the (1 + lambda) EA, with the study's defaults.

    Attributes:
        lam: lambda, children per iteration (and the size of the initial population).
        n_sims: N_e, simulations per evaluated mapping; its objective is their mean throughput.
        n_evals: N_eval, mappings evaluated in all (initial population included).
        greedy_init: Put the min-dist and cluster greedy mappings into the initial population ("EA w/ Greedy
            Initialization"; needs ``lam >= 2``).
        seed: Master seed of the initialisation, the mutations and the simulations.
        p_mutation: p of the geometric number of mutated chutes (mean ``1 / p``).
        delta: Slack factor of the repair's volume bounds ``U_j``.
        n_threads: Threads for simulation and repair (None = all cores); results do not depend on it.
        start, max_changes, objective: The mapping in use today, the change budget around it and the
            objective over volume scenarios (:class:`tmo.optim.config.OperationsFields`; off by default).

    Raises:
        ConfigError: If a value is out of range (the message names it and the fix).
    """

    OWNER: ClassVar[str] = "EA"

    lam: int = 100
    n_sims: int = 5
    n_evals: int = 10_000
    greedy_init: bool = False
    seed: int = 0
    p_mutation: float = 0.5
    delta: float = 1.5
    n_threads: int | None = None

    def __post_init__(self) -> None:
        check_bool("EA", "greedy_init", self.greedy_init)
        lam_fix = (
            "use lam >= 2 with greedy_init (the population holds the two greedy mappings)"
            if self.greedy_init
            else "use lam >= 1 (the study's lambda is 100)"
        )
        check_int("EA", "lam", self.lam, 2 if self.greedy_init else 1, lam_fix)
        check_int(
            "EA", "n_sims", self.n_sims, 1, "use at least 1 simulation per mapping (the study's N_e is 5)"
        )
        check_int("EA", "n_evals", self.n_evals, 1, "use a positive number of evaluations")
        if self.n_evals < self.lam:
            raise invalid(
                "EA",
                "n_evals",
                self.n_evals,
                f"the initial population alone evaluates lam = {self.lam} mappings; use n_evals >= lam",
            )
        check_seed("EA", self.seed)
        check_real(
            "EA",
            "p_mutation",
            self.p_mutation,
            0.0,
            "use 0 < p_mutation <= 1 (the study's is 0.5: 2 chutes mutated on average)",
            strict=True,
            high=1.0,
        )
        check_real("EA", "delta", self.delta, 0.0, "use a finite delta > 0 (default 1.5)", strict=True)
        check_threads("EA", self.n_threads)
        self.check_operations("EA")


class EA(Optimizer[EAConfig]):
    """The (1 + lambda) EA as an ask/tell optimiser (:mod:`tmo.optim.asktell`).

    Each :meth:`ask` is one iteration's batch: the initial population first, then ``lam`` repaired children
    of the incumbent (the last batch cut to the budget); each wants ``n_sims`` simulations per mapping. A told
    mapping's value is the mean of its values. Its state is the incumbent, the generator and the count.

    Args:
        problem: The problem.
        config: The EA's parameters.
        state: A :meth:`state` to continue from (None: a new run).
        space: The search space (None: the one of ``problem`` and ``config``).
        clock: Seconds since the run began (None: since this object was made).
    """

    KIND: ClassVar[str] = KIND
    STATE_KEYS: ClassVar[tuple[str, ...]] = _STATE_KEYS

    def __init__(
        self,
        problem: Problem,
        config: EAConfig = EAConfig(),
        *,
        state: OptimizerState | None = None,
        space: SearchSpace | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        self.rng = np.random.default_rng(config.seed)
        self.done, self.best_tp = 0, -math.inf
        self.best_theta: IntArray = np.zeros(problem.n_chutes, dtype=np.int64)
        self.improved = False
        super().__init__(problem, config, state=state, space=space, clock=clock)

    def _load(self, state: OptimizerState) -> None:
        data = state.data
        self.rng.bit_generator.state = data["rng_state"]
        self.done, self.best_tp = int(data["n_evals"]), float(data["best_throughput"])
        self.best_theta = np.asarray(data["best_theta"], dtype=np.int64)

    def _state(self) -> OptimizerState:
        return OptimizerState(
            {
                "best_theta": [int(x) for x in self.best_theta],
                "best_throughput": self.best_tp,
                "rng_state": self.rng.bit_generator.state,
                "n_evals": self.done,
            }
        )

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
        """The incumbent and its mean value (``-inf`` before the first batch is told)."""
        return Best(Mapping(self.best_theta, self.problem), self.best_tp)

    def batch(self) -> IntArray:
        """Step 1 (the initial population) or 2 (lambda repaired children of the incumbent)."""
        cfg, problem = self.config, self.problem
        if self.done == 0:
            return initial_population(
                problem,
                cfg.lam,
                greedy_init=cfg.greedy_init,
                rng=self.rng,
                delta=cfg.delta,
                n_threads=cfg.n_threads,
                space=self.space,
            )
        size = min(cfg.lam, cfg.n_evals - self.done)  # step 3: the last batch is cut
        n, free = problem.n_destinations, self.space.free
        children = np.stack(
            [geometric_mutation(self.best_theta, n, self.rng, cfg.p_mutation, free) for _ in range(size)]
        )
        return self.space.repair(children)

    def _iteration(self) -> Iteration:
        """One iteration: its batch, its values, the incumbent's replacement; returns its history row."""
        thetas = self.batch()
        told = yield Request(thetas, self.config.n_sims, self.done)
        tp = told.values.mean(axis=1)
        self.done += len(thetas)
        i = int(np.argmax(tp))
        self.improved = bool(tp[i] > self.best_tp)  # strictly better; the first best child on ties
        if self.improved:
            self.best_theta, self.best_tp = thetas[i].copy(), float(tp[i])
        return {
            "evaluations": self.done,
            "best": self.best_tp,
            "mean": float(tp.mean()),
            "evals_per_s": len(thetas),
            "elapsed_s": None,
            "sim_s": None,
            "iteration_s": None,
        }

    def write_outputs(self, folder: RunFolder, final: bool) -> None:
        """Writes the best mapping into the run folder when it changed (and at the end)."""
        if self.improved or final:
            folder.write_best(self.best.mapping, self.best_tp)

    def describe(self) -> str:
        """The progress bar's label."""
        return "EA" + (" (greedy init)" if self.config.greedy_init else "")


def run_ea(
    problem: Problem,
    config: EAConfig = EAConfig(),
    *,
    out: Path | str | None = None,
    resume: Path | str | None = None,
    progress: bool = True,
    executor: Executor | None = None,
) -> OptimResult:
    """Runs the (1 + lambda) EA, checkpointing into a run folder after every iteration.

    Args:
        problem: The problem (floor, N, N_a, T, weights, simulator configuration).
        config: The EA's parameters.
        out: The run folder to create (None: ``runs/ea-<floor>-<UTC time>`` under the current directory).
        resume: An existing run folder to continue (from its last checkpoint; a folder with no checkpoint yet
            starts over). Its kind, configuration (except ``n_threads``), seed and problem must be the ones
            given; with the default ``config`` (any ``n_threads``) the run's own configuration is used. A
            resumed run ends with exactly the result of an uninterrupted one.
        progress: Show a tqdm bar over evaluations (evaluations/s, ETA) on stderr.
        executor: Evaluate each batch in chunks on this executor (e.g. a Dask ``Client.get_executor()``; see
            :mod:`tmo.parallel`); None evaluates here. The result does not depend on it.

    Returns:
        The best mapping, its mean throughput, the number of evaluations, the history and the run folder.

    Raises:
        ConfigError: If the repair is infeasible for ``problem``, ``out`` already holds a run, ``resume``
            holds a different run, or both ``out`` and ``resume`` are given (and differ).
        ClusterError: If ``executor`` cannot run a batch (a lost scheduler, a broken pool); the message names
            the run folder and how to resume from its last checkpoint.
        TmoIOError: If the run folder cannot be read or written.
    """
    return run(EA, problem, config, out=out, resume=resume, progress=progress, executor=executor)
