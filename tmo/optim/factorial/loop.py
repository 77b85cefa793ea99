"""Factorial move screening: many moves judged at once from children that each hold a random half of them.

Near a good mapping almost every random change is worth a few hundredths of a task per timestep at most,
about a tenth of one simulation's noise, so a method that judges one child at a time spends most of its
simulations on noise. Factorial move screening pools every simulation's evidence across moves instead
(:mod:`tmo.optim.factorial.design` has the statistics and their sources):

1. **Start**: as the screened EA (:mod:`tmo.optim.screened.loop`): the min-dist and cluster greedy mappings
   plus sampled ones, ``n_start`` in all, one simulation each; the two best get ``n_sims`` fresh ones; the
   best of these is the incumbent.
2. **Moves**: ``K = n_moves`` elementary moves around the incumbent on disjoint chutes, every subset of which
   is a valid mapping (:func:`~tmo.optim.factorial.design.draw_moves`).
3. **Design**: ``children * K`` children, each holding each move with probability ``p_include`` (every move
   in the same number of children), one simulation each.
4. **Fit**: the additive model of the children's and the incumbent's simulations, with a shrinkage prior on
   the move effects fitted by empirical Bayes; each move's posterior probability of helping.
5. **Candidates**: the incumbent with every move above ``accept``, and with those above the two levels
   halfway from it to 1 (distinct, non-empty sets only).
6. **Re-evaluation**: each candidate gets ``n_sims`` fresh simulations, then ``rescore`` more per candidate
   go, ``n_sims`` at a time, to the candidate or incumbent that the optimal computing budget allocation
   (OCBA) names; the incumbent's earlier simulations count.
7. **Acceptance**: the best candidate replaces the incumbent if its mean is higher with posterior
   probability at least ``accept`` (a normal approximation on the simulations' pooled spread); its
   simulations become the incumbent's. The incumbent keeps at most its last :data:`MAX_INCUMBENT_SIMS`.
8. **Budget**: every simulation costs its horizon in simulated timesteps; a round starts only if its
   worst case fits into what is left.

Seeds: one ``np.random.default_rng(seed)`` draws the start, the moves and the designs; every batch uses a
fresh range of stream indices. The state is checkpointed after every round and a resumed run ends with
exactly the result of an uninterrupted one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from concurrent.futures import Executor
from pathlib import Path
from typing import Any, ClassVar, cast

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.mapping.validity import volume_bounds
from tmo.optim.asktell import Iteration, OptimizerState, Request, Told
from tmo.optim.factorial.config import FactorialConfig
from tmo.optim.factorial.design import (
    apply_moves,
    balanced_design,
    draw_moves,
    fit_additive,
    holds,
    ocba_next,
)
from tmo.optim.incumbent import IncumbentSearch, ScreenedResult
from tmo.optim.mutation import initial_population
from tmo.optim.runner import run
from tmo.optim.screened.config import NEIGHBOURS, SCREEN_SIMS
from tmo.optim.screened.operators import Operators
from tmo.optim.space import SearchSpace

__all__ = ["KIND", "MAX_INCUMBENT_SIMS", "FactorialScreening", "run_factorial"]

#: The run folder kind of factorial-screening runs.
KIND = "factorial"
#: The incumbent's simulations kept for its estimate (the most recent).
MAX_INCUMBENT_SIMS = 200
#: Start mappings promoted from the start's screening.
_PROMOTE = 2

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


def _worst_cost(problem: Problem, config: FactorialConfig, first: bool) -> int:
    """The most timesteps one round (``first``: the start) can spend."""
    if first:
        sims = config.n_start * SCREEN_SIMS + _PROMOTE * config.n_sims
    else:
        sims = config.n_children + 3 * (config.n_sims + config.rescore) + config.n_sims
    return sims * problem.horizon * max(1, len(problem.scenarios))


def _levels(accept: float) -> tuple[float, float, float]:
    """The candidates' thresholds: ``accept`` and the two levels halfway from it to 1."""
    mid = (1.0 + accept) / 2.0
    return (accept, mid, (1.0 + mid) / 2.0)


class FactorialScreening(IncumbentSearch[FactorialConfig]):
    """Factorial move screening as an ask/tell optimiser (:mod:`tmo.optim.asktell`), steps as above.

    A round asks for the children's batch (one simulation each), the candidates' first simulations and
    then OCBA's re-evaluations, ``n_sims`` at a time. Tell per-simulation values ``[B, S]``.

    Args:
        problem: The problem.
        config: The method's parameters.
        state: A :meth:`state` to continue from (None: a new run).
        space: The search space (None: the one of ``problem`` and ``config``).
        clock: Seconds since the run began (None: since this object was made).
    """

    KIND: ClassVar[str] = KIND

    def __init__(
        self,
        problem: Problem,
        config: FactorialConfig = FactorialConfig(),
        *,
        state: OptimizerState | None = None,
        space: SearchSpace | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        space = SearchSpace.for_config(problem, config) if space is None else space
        self.ops = Operators(problem, neighbours=NEIGHBOURS, p=1.0, free=space.free)
        self.bounds = volume_bounds(problem, config.delta)
        super().__init__(problem, config, state=state, space=space, clock=clock)

    @classmethod
    def prepare(cls, problem: Problem, config: FactorialConfig) -> FactorialConfig:
        """``config``, once its budget is checked to cover the start.

        Raises:
            ConfigError: If the start alone may cost more than the budget.
        """
        from tmo.errors import ConfigError

        first = _worst_cost(problem, config, first=True)
        if first > config.budget:
            raise ConfigError(
                f"invalid factorial parameter budget = {config.budget}: the start alone may cost {first} "
                "simulated timesteps; raise the budget or lower n_start or n_sims"
            )
        return config

    def worst_cost(self, first: bool) -> int:
        """The most timesteps the next round (``first``: the start) can spend."""
        return _worst_cost(self.problem, self.config, first)

    def _start(self) -> Generator[Request, Told, tuple[int, float]]:
        """Step 1; returns the start's mappings simulated and their screening mean."""
        cfg = self.config
        thetas = initial_population(
            self.problem,
            cfg.n_start,
            greedy_init=cfg.greedy_init,
            rng=self.rng,
            delta=cfg.delta,
            n_threads=cfg.n_threads,
            space=self.space,
        )
        screen = yield from self.sims.run(thetas, SCREEN_SIMS)
        order = np.argsort(-screen.mean(axis=1), kind="stable")[:_PROMOTE]
        more = yield from self.sims.run(thetas[order], cfg.n_sims)
        c = int(np.argmax(more.mean(axis=1)))
        self.inc, self.inc_sims = thetas[order[c]].copy(), [float(x) for x in more[c]]
        self.incumbents.append((self.sims.timesteps, self.done + len(thetas), self.inc.copy()))
        return len(thetas), float(screen.mean())

    def _candidates(self, moves: list[Any], z: npt.NDArray[np.bool_], y: FloatArray) -> list[IntArray]:
        """Steps 4-5: the candidates (distinct, non-empty move sets above each level), best-supported last."""
        inc_rows = np.zeros((len(self.inc_sims), len(moves)), dtype=bool)
        fit = fit_additive(np.vstack([z, inc_rows]), np.concatenate([y, self.inc_sims]))
        prob = fit.p_positive()
        out: list[IntArray] = []
        seen: set[bytes] = set()
        for level in _levels(self.config.accept):
            keep = np.flatnonzero((prob > level) & (fit.mean > 0))
            if keep.size == 0:
                continue
            sel = np.zeros((1, len(moves)), dtype=bool)
            sel[0, keep] = True
            cand = self.space.repair(apply_moves(self.inc, moves, sel))[0]
            if cand.tobytes() not in seen and not np.array_equal(cand, self.inc):
                seen.add(cand.tobytes())
                out.append(cand)
        return out

    def _rescore(self, cands: list[IntArray]) -> Generator[Request, Told, tuple[int, list[list[float]]]]:
        """Steps 6-7: the candidates' simulations by OCBA; the accepted one's index (-1: none) and runs."""
        cfg = self.config
        first = yield from self.sims.run(np.stack(cands), cfg.n_sims)
        runs = [[float(x) for x in row] for row in first]
        alts = [self.inc_sims, *runs]  # alternative 0 is the incumbent
        for _ in range((cfg.rescore * len(cands)) // cfg.n_sims):
            means = np.array([np.mean(a) for a in alts])
            sd = float(np.std(np.concatenate([np.asarray(a) - np.mean(a) for a in alts]), ddof=1))
            i = ocba_next(means, np.array([len(a) for a in alts], dtype=np.int64), sd)
            theta = self.inc if i == 0 else cands[i - 1]
            more = yield from self.sims.run(theta[None, :], cfg.n_sims)
            alts[i].extend(float(x) for x in more[0])
        means = np.array([np.mean(a) for a in alts[1:]])
        c = int(np.argmax(means))
        pooled = np.concatenate([np.asarray(a) - np.mean(a) for a in alts])
        sd = float(np.std(pooled, ddof=1))
        se = sd * math.sqrt(1.0 / len(alts[c + 1]) + 1.0 / len(alts[0]))
        lead = float(means[c] - np.mean(alts[0]))
        prob = 0.5 * math.erfc(-lead / max(se, 1e-12) / math.sqrt(2.0))
        return (c if lead > 0 and prob >= cfg.accept else -1), runs

    def _iteration(self) -> Iteration:
        """Steps 1 or 2-7: one round; returns its history row."""
        cfg = self.config
        if not self.inc_sims:
            started, children_mean = yield from self._start()
            self.done += started
            kept, moved = 1, 0
        else:
            moves = draw_moves(self.inc, cfg.n_moves, self.ops, cfg.operator_weights, self.bounds, self.rng)
            z = balanced_design(cfg.n_children, len(moves), cfg.p_include, self.rng)
            children = self.space.repair(apply_moves(self.inc, moves, z))
            y = (yield from self.sims.run(children, 1))[:, 0]
            self.done += len(children)
            children_mean, moved = float(y.mean()), len(moves)
            cands = self._candidates(moves, holds(children, moves), y)
            kept = 0
            if cands:
                self.done += len(cands)
                c, runs = yield from self._rescore(cands)
                if c >= 0:
                    self.inc, self.inc_sims = cands[c].copy(), runs[c]
                    self.incumbents.append((self.sims.timesteps, self.done, self.inc.copy()))
                    kept = int((holds(self.inc[None, :], moves)).sum())
        self.inc_sims = self.inc_sims[-MAX_INCUMBENT_SIMS:]
        self.accepted = kept > 0
        return {
            "evaluations": self.done,
            "best": self.estimate(),
            "mean": children_mean,
            "evals_per_s": cfg.n_children,
            "elapsed_s": None,
            "timesteps": self.sims.timesteps,
            "incumbent_sims": len(self.inc_sims),
            "moves": moved,
            "accepted_moves": kept,
            "sim_s": None,
            "iteration_s": None,
        }

    def describe(self) -> str:
        """The progress bar's label."""
        return "factorial"


def run_factorial(
    problem: Problem,
    config: FactorialConfig = FactorialConfig(),
    *,
    out: Path | str | None = None,
    resume: Path | str | None = None,
    progress: bool = True,
    executor: Executor | None = None,
) -> ScreenedResult:
    """Runs factorial move screening within ``config.budget`` simulated timesteps, checkpointing each round.

    Args:
        problem: The problem.
        config: The method's parameters.
        out: The run folder to create (None: ``runs/factorial-<floor>-<UTC time>``).
        resume: An existing run folder to continue from its last checkpoint (kind, configuration except
            ``n_threads``, seed and problem must match; with the default ``config`` the run's own is used).
            A resumed run ends with exactly the result of an uninterrupted one.
        progress: Show a tqdm bar over the budget (in timesteps) on stderr.
        executor: Run each batch in chunks on this executor (see :mod:`tmo.parallel`); None runs them here.

    Returns:
        The incumbent, its estimate, the mappings simulated, the history, the run folder, the timesteps
        spent and the incumbents over time (also in the run folder's ``incumbents.csv``).

    Raises:
        ConfigError: If the repair is infeasible, the budget does not cover the start, or the run folder
            arguments are wrong.
        ClusterError: If ``executor`` cannot run a batch; the message names the run folder to resume.
        TmoIOError: If the run folder cannot be read or written.
    """
    res = run(
        FactorialScreening, problem, config, out=out, resume=resume, progress=progress, executor=executor
    )
    return cast(ScreenedResult, res)
