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
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.mapping import Mapping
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
from tmo.optim.session import Session, resume_config
from tmo.optim.space import SearchSpace

__all__ = ["KIND", "EAConfig", "run_ea"]

#: The run folder kind of EA runs.
KIND = "ea"
#: Keys of the EA's checkpoint state.
_STATE_KEYS = ("best_theta", "best_throughput", "rng_state", "n_evals", "elapsed_s")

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


class _EA:
    """The EA's state between iterations: the incumbent, the generator and the evaluations so far."""

    def __init__(self, problem: Problem, config: EAConfig, session: Session, space: SearchSpace) -> None:
        self.problem, self.config, self.session, self.space = problem, config, session, space
        self.rng = np.random.default_rng(config.seed)
        self.done, self.best_tp = 0, -math.inf
        self.best_theta: IntArray = np.zeros(problem.n_chutes, dtype=np.int64)
        if session.state is not None:
            state = session.state
            self.rng.bit_generator.state = state["rng_state"]
            self.done, self.best_tp = int(state["n_evals"]), float(state["best_throughput"])
            self.best_theta = np.asarray(state["best_theta"], dtype=np.int64)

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

    def iterate(self) -> tuple[int, bool]:
        """One iteration, evaluated and checkpointed; the mappings it evaluated and whether it improved."""
        cfg = self.config
        t0 = self.session.elapsed()
        thetas = self.batch()
        t_sim = self.session.elapsed()
        res = self.session.evaluate(
            thetas,
            self.problem,
            n_sims=cfg.n_sims,
            seed=cfg.seed,
            index_offset=self.done,
            objective=cfg.objective,
        )
        tp = res.mean("throughput")
        t_sim = self.session.elapsed() - t_sim
        self.done += len(thetas)
        i = int(np.argmax(tp))
        improved = bool(tp[i] > self.best_tp)  # strictly better; the first best child on ties
        if improved:
            self.best_theta, self.best_tp = thetas[i].copy(), float(tp[i])
        now = self.session.elapsed()
        self.session.history.append(
            {
                "iteration": len(self.session.history),
                "evaluations": self.done,
                "best": self.best_tp,
                "mean": float(tp.mean()),
                "evals_per_s": len(thetas) / max(now - t0, 1e-9),
                "elapsed_s": now,
                "sim_s": t_sim,
                "iteration_s": now - t0,
            }
        )
        self.session.checkpoint(
            {
                "best_theta": [int(x) for x in self.best_theta],
                "best_throughput": self.best_tp,
                "rng_state": self.rng.bit_generator.state,
                "n_evals": self.done,
            }
        )
        return len(thetas), improved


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
    config = resume_config(config, resume, kind=KIND)
    space = SearchSpace.for_config(problem, config)  # refuses an infeasible budget before any folder exists
    with Session.start(
        KIND, config, problem, out=out, resume=resume, state_keys=_STATE_KEYS, executor=executor
    ) as session:
        ea = _EA(problem, config, session, space)
        desc = "EA" + (" (greedy init)" if config.greedy_init else "")
        with session.progress(config.n_evals, ea.done, unit="eval", desc=desc, enabled=progress) as bar:
            while ea.done < config.n_evals:
                size, improved = ea.iterate()
                if improved:
                    session.folder.write_best(Mapping(ea.best_theta, problem), ea.best_tp)
                bar.update(size)
                bar.set_postfix(best=f"{ea.best_tp:.4f}", refresh=False)
        best = Mapping(ea.best_theta, problem)
        session.folder.write_best(best, ea.best_tp)
    return OptimResult(
        best=best,
        best_throughput=ea.best_tp,
        n_evals=ea.done,
        history=session.history,
        run_dir=session.folder.path,
    )
