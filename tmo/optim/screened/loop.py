"""The screened EA: a (1 + lambda) EA with screening, honest re-evaluation and a timestep budget.

An improvement on the study's EA (Zhang, Barbosa, Pecora, Li, MRS 2025; :mod:`tmo.optim.ea`), built from
standard ideas for noisy evolutionary search: re-evaluating the incumbent so that its estimate is not the
maximum of noisy draws (Arnold and Beyer, "A general noise model and its effects on evolution strategy
performance", IEEE TEC 2006), racing, i.e. spending few simulations on every child and more only on promising
ones (Heidrich-Meisner and Igel, "Hoeffding and Bernstein races for selecting policies in evolutionary direct
policy search", ICML 2009), and control variates: with ``control_variates`` every throughput has the part
explained by the closed-time noise its simulation drew taken out (:mod:`tmo.optim.screened.controls`;
Glasserman, "Monte Carlo Methods in Financial Engineering", Springer 2004, ch. 4.1), so every step below
works on estimates with less variance and no bias. The constants named below are in
:mod:`tmo.optim.screened.config`.

1. **Start**: the min-dist and cluster greedy mappings (``greedy_init``) plus sampled ones, ``n_start`` in
   all, go through steps 3-4 below; the best promoted one is the incumbent.
2. **Children**: ``lam`` children of the incumbent, each by one operator of
   :mod:`tmo.optim.screened.operators` drawn with probabilities ``operator_weights``, repaired; a child equal
   to the parent or to a sibling is drawn again (up to 20 times).
3. **Screening**: every child gets :data:`SCREEN_SIMS` full-horizon simulation(s).
4. **Promotion**: the ``n_promote`` best by screening mean get ``n_sims`` fresh simulations; their
   estimates are the means of these only (the screening selected them, so its draws are biased upwards).
5. **Incumbent**: gets :data:`INCUMBENT_SIMS` fresh simulations each iteration while it has fewer than
   :data:`MAX_INCUMBENT_SIMS`; its estimate is the mean of all of them.
6. **Replacement**: the best promoted child replaces the incumbent if its mean is higher; when the lead is
   below :data:`CLOSE_Z` standard errors, the child first gets :data:`CLOSE_SIMS` more simulations and must
   still lead.
7. **Budget**: every simulation costs its horizon in *simulated timesteps*; an iteration starts only if its
   worst-case cost fits into what is left of ``budget``.

Seeds: one ``np.random.default_rng(seed)`` draws the population, operators and mutations; every call of
:func:`tmo.evaluate_batch` uses master seed ``seed`` and a fresh range of mapping indices (``index_offset``
= rows simulated before), so no random stream is ever used twice. The state is checkpointed after every
iteration and a resumed run ends with exactly the result of an uninterrupted one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from concurrent.futures import Executor
from pathlib import Path
from typing import ClassVar, cast

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.optim.asktell import Iteration, OptimizerState, Request, Told
from tmo.optim.incumbent import IncumbentSearch, ScreenedResult
from tmo.optim.mutation import initial_population
from tmo.optim.runner import run
from tmo.optim.screened.config import (
    CLOSE_SIMS,
    CLOSE_Z,
    INCUMBENT_SIMS,
    MAX_INCUMBENT_SIMS,
    NEIGHBOURS,
    SCREEN_SIMS,
    ScreenedEAConfig,
)
from tmo.optim.screened.operators import OPERATORS, Operators
from tmo.optim.space import SearchSpace

__all__ = ["KIND", "ScreenedEA", "ScreenedResult", "run_screened_ea"]

#: The run folder kind of screened-EA runs.
KIND = "screened-ea"
#: Tries to draw a child that differs from the parent and its siblings.
_REDRAWS = 20

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


def _worst_cost(problem: Problem, config: ScreenedEAConfig, first: bool) -> int:
    """The most timesteps one iteration (``first``: the start) can spend."""
    rows = config.start_size if first else config.lam
    sims = rows * SCREEN_SIMS + config.n_promote * config.n_sims
    if not first:
        sims += INCUMBENT_SIMS + CLOSE_SIMS
    return sims * problem.horizon * max(1, len(problem.scenarios))


def _ranked(screen: FloatArray) -> npt.NDArray[np.int64]:
    """Row indices by screening mean, best first (ties in row order)."""
    return np.argsort(-screen.mean(axis=1), kind="stable")


class ScreenedEA(IncumbentSearch[ScreenedEAConfig]):
    """The screened EA as an ask/tell optimiser (:mod:`tmo.optim.asktell`), one method per step above.

    An iteration asks for up to four batches: the children's screening (:data:`SCREEN_SIMS` simulations
    each), the promoted children (``n_sims`` each), the incumbent's re-evaluation and, when a challenger's
    lead is close, the challenger again. Each :attr:`request` names its simulations; its budget counts them.
    Tell per-simulation values ``[B, S]`` (a told :class:`tmo.BatchResult` also gives the noise controls).

    Args:
        problem: The problem (its horizon T is the full horizon).
        config: The method's parameters.
        state: A :meth:`state` to continue from (None: a new run).
        space: The search space (None: the one of ``problem`` and ``config``).
        clock: Seconds since the run began (None: since this object was made).
    """

    KIND: ClassVar[str] = KIND

    def __init__(
        self,
        problem: Problem,
        config: ScreenedEAConfig = ScreenedEAConfig(),
        *,
        state: OptimizerState | None = None,
        space: SearchSpace | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        space = SearchSpace.for_config(problem, config) if space is None else space
        self.ops = Operators(problem, neighbours=NEIGHBOURS, p=config.p_mutation, free=space.free)
        super().__init__(problem, config, state=state, space=space, clock=clock)

    @classmethod
    def prepare(cls, problem: Problem, config: ScreenedEAConfig) -> ScreenedEAConfig:
        """``config``, once its budget is checked to cover the start population.

        Raises:
            ConfigError: If the start population alone may cost more than the budget.
        """
        first_cost = _worst_cost(problem, config, first=True)
        if first_cost > config.budget:
            raise ConfigError(
                f"invalid screened-EA parameter budget = {config.budget}: the start population alone may "
                f"cost {first_cost} simulated timesteps; raise the budget or lower lam, n_sims or n_promote"
            )
        return config

    def worst_cost(self, first: bool) -> int:
        """The most timesteps the next iteration (``first``: the start) can spend."""
        return _worst_cost(self.problem, self.config, first)

    def start(self) -> IntArray:
        """Step 1: the start population."""
        cfg = self.config
        return initial_population(
            self.problem,
            cfg.start_size,
            greedy_init=cfg.greedy_init,
            rng=self.rng,
            delta=cfg.delta,
            n_threads=cfg.n_threads,
            space=self.space,
        )

    def children(self) -> tuple[IntArray, list[int]]:
        """Step 2: ``lam`` distinct repaired children of the incumbent and their operators."""
        cfg, parent = self.config, self.inc
        seen = {parent.tobytes()}
        kids: list[IntArray] = []
        used: list[int] = []
        weights = list(cfg.operator_weights)
        for _ in range(cfg.lam):
            for _try in range(_REDRAWS):
                op = self.ops.choose(weights, self.rng)
                child = self.ops.mutate(parent, OPERATORS[op], self.rng)
                child = self.space.repair(child[None, :])[0]
                if child.tobytes() not in seen:
                    seen.add(child.tobytes())
                    kids.append(child)
                    used.append(op)
                    break
        if not kids:
            kids, used = [parent.copy()], [0]
        return np.stack(kids).astype(np.int64), used

    def challenge(self, cand: IntArray, runs: list[list[float]], c: int) -> Generator[Request, Told, bool]:
        """Step 6: whether promoted candidate ``c`` (simulations ``runs[c]``, extended if close) leads."""
        inc_mean = self.estimate()
        lead = float(np.mean(runs[c])) - inc_mean
        if lead > 0:
            pooled = [x - np.mean(r) for r in (*runs, self.inc_sims) for x in r]
            var = float(np.var(pooled, ddof=1)) if len(pooled) > 1 else 0.0
            se = math.hypot(
                math.sqrt(var / max(len(runs[c]), 1)), math.sqrt(var / max(len(self.inc_sims), 1))
            )
            if lead < CLOSE_Z * se:
                more = yield from self.sims.run(cand[None, :], CLOSE_SIMS)
                runs[c].extend(float(x) for x in more[0])
                lead = float(np.mean(runs[c])) - inc_mean
        return lead > 0

    def _iteration(self) -> Iteration:
        """Steps 1 or 2-6: one iteration; returns its history row."""
        first = not self.inc_sims
        thetas, ops_used = (self.start(), [-1] * self.config.start_size) if first else self.children()
        screen = yield from self.sims.run(thetas, SCREEN_SIMS)  # step 3
        self.done += len(thetas)
        order = _ranked(screen)[: self.config.n_promote]  # step 4
        more = yield from self.sims.run(thetas[order], self.config.n_sims)
        runs = [[float(x) for x in row] for row in more]
        if not first and len(self.inc_sims) < MAX_INCUMBENT_SIMS:  # step 5
            again = yield from self.sims.run(self.inc[None, :], INCUMBENT_SIMS)
            self.inc_sims.extend(float(x) for x in again[0])
        c = int(np.argmax([float(np.mean(r)) for r in runs]))
        self.accepted = first or (yield from self.challenge(thetas[order[c]], runs, c))
        if self.accepted:
            self.inc, self.inc_sims = thetas[order[c]].copy(), runs[c]
            self.incumbents.append((self.sims.timesteps, self.done, self.inc.copy()))
        return {
            "evaluations": self.done,
            "best": self.estimate(),
            "mean": float(screen.mean()),
            "evals_per_s": len(thetas),
            "elapsed_s": None,
            "timesteps": self.sims.timesteps,
            "incumbent_sims": len(self.inc_sims),
            "accepted": int(self.accepted),
            "operator": ops_used[int(order[c])] if self.accepted and not first else -1,
            "sim_s": None,
            "iteration_s": None,
        }

    def describe(self) -> str:
        """The progress bar's label."""
        return "screened EA"


def run_screened_ea(
    problem: Problem,
    config: ScreenedEAConfig = ScreenedEAConfig(),
    *,
    out: Path | str | None = None,
    resume: Path | str | None = None,
    progress: bool = True,
    executor: Executor | None = None,
) -> ScreenedResult:
    """Runs the screened EA within ``config.budget`` simulated timesteps, checkpointing every iteration.

    Args:
        problem: The problem (its horizon T is the full horizon).
        config: The method's parameters.
        out: The run folder to create (None: ``runs/screened-ea-<floor>-<UTC time>``).
        resume: An existing run folder to continue from its last checkpoint (kind, configuration except
            ``n_threads``, seed and problem must match; with the default ``config`` the run's own is used).
            A resumed run ends with exactly the result of an uninterrupted one.
        progress: Show a tqdm bar over the budget (in timesteps) on stderr.
        executor: Run each batch of simulations in chunks on this executor (e.g. a Dask
            ``Client.get_executor()``; see :mod:`tmo.parallel`); None runs them here. The result does not
            depend on it.

    Returns:
        The incumbent, its estimate, the mappings screened, the history, the run folder, the timesteps
        spent and the incumbents over time. The run folder also gets ``incumbents.csv``.

    Raises:
        ConfigError: If the repair is infeasible, the budget does not cover the start population, or the run
            folder arguments are wrong (see :func:`tmo.optim.ea.run_ea`).
        ClusterError: If ``executor`` cannot run a batch; the message names the run folder to resume.
        TmoIOError: If the run folder cannot be read or written.
    """
    result = run(ScreenedEA, problem, config, out=out, resume=resume, progress=progress, executor=executor)
    return cast(ScreenedResult, result)
