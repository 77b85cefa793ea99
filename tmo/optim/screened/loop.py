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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, cast

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.evaluate import BatchResult
from tmo.mapping import Mapping
from tmo.optim.asktell import Best, Iteration, Optimizer, OptimizerState, Request, Told
from tmo.optim.mutation import initial_population
from tmo.optim.result import OptimResult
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
from tmo.optim.screened.controls import ControlVariate, noise_controls
from tmo.optim.screened.operators import OPERATORS, Operators
from tmo.optim.space import SearchSpace
from tmo.problem.objective import Objective
from tmo.runs import RunFolder

__all__ = ["KIND", "ScreenedEA", "ScreenedResult", "Simulations", "incumbents_csv", "run_screened_ea"]

#: The run folder kind of screened-EA runs.
KIND = "screened-ea"
_STATE_KEYS = (
    "incumbent",
    "incumbent_sims",
    "rng_state",
    "next_index",
    "timesteps",
    "n_evals",
    "incumbents",
)
#: Tries to draw a child that differs from the parent and its siblings.
_REDRAWS = 20

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, repr=False)
class ScreenedResult(OptimResult):
    """The result of :func:`run_screened_ea`: an :class:`tmo.optim.OptimResult` with the budget spent.

    ``best_throughput`` is the incumbent's estimate: the mean of all full-horizon simulations it got, every
    one from a fresh stream. ``n_evals`` counts the mappings screened (start population included).

    Attributes:
        timesteps: Simulated timesteps spent (never more than the configured budget).
        incumbents: ``(timesteps, evaluations, theta)`` each time the incumbent changed (the first entry is
            the start's incumbent): the incumbent after ``timesteps`` spent is the last entry at or below it.
    """

    timesteps: int = 0
    incumbents: tuple[tuple[int, int, IntArray], ...] = ()


class Simulations:
    """Asks for batches of simulations on fresh streams, counts their timesteps, applies the controls.

    Args:
        problem: The problem.
        config: A configuration with ``control_variates``, ``objective`` and ``seed``.
        state: The optimiser's state (``next_index``, ``timesteps``, ``controls``; empty for a new run).
    """

    def __init__(self, problem: Problem, config: Any, state: dict[str, Any]) -> None:
        self.problem, self.config = problem, config
        self.next_index, self.timesteps = int(state.get("next_index", 0)), int(state.get("timesteps", 0))
        # without closure noise the controls are all 0: nothing to record or adjust
        noisy = problem.config.closed_noise_mean > 0
        # the controls have mean 0 under a fixed combination of scenarios only (the mean objective)
        fixed = not problem.scenarios or Objective.parse(config.objective).kind == "mean"
        self.cv = ControlVariate() if config.control_variates and noisy and fixed else None
        self.per_eval = max(1, len(problem.scenarios))
        if self.cv is not None and state.get("controls") is not None:
            self.cv.load(state["controls"])

    def receive(self, result: BatchResult, request: Request) -> Told:
        """A told batch's per-simulation throughputs, and its noise controls where the method uses them."""
        tp = np.asarray(result.throughput, dtype=np.float64)
        if self.cv is None:
            return Told(tp)
        if result.chute_noise_excess is None or result.chute_noise_excess_late is None:
            return Told(tp)  # evaluated without record_usage: no controls to use
        x = noise_controls(
            self.problem, request.thetas, result.chute_noise_excess, result.chute_noise_excess_late
        )
        return Told(tp, x)

    def run(self, thetas: IntArray, n_sims: int) -> Generator[Request, Told, FloatArray]:
        """Asks for ``n_sims`` simulations of each of ``thetas``; returns their ``[B, S]`` values.

        The values are control-variate adjusted when the method uses the controls and they were told.
        """
        told = yield Request(thetas, n_sims, self.next_index, record_usage=self.cv is not None)
        self.next_index += len(thetas)
        self.timesteps += len(thetas) * n_sims * self.problem.horizon * self.per_eval
        if self.cv is None or told.controls is None:
            return told.values
        adjusted = self.cv.adjust(
            told.values, told.controls
        )  # with the coefficients fitted before this batch
        self.cv.update(told.values, told.controls)
        return adjusted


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


def incumbents_csv(incumbents: list[tuple[int, int, IntArray]]) -> str:
    """``incumbents.csv``: the timesteps, evaluations and mapping of each incumbent."""
    lines = ["timesteps,evaluations,theta"]
    lines += [f"{t},{e},{' '.join(str(int(x)) for x in th)}" for t, e, th in incumbents]
    return "\n".join(lines) + "\n"


class ScreenedEA(Optimizer[ScreenedEAConfig]):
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
    STATE_KEYS: ClassVar[tuple[str, ...]] = _STATE_KEYS
    UNIT: ClassVar[str] = "step"

    def __init__(
        self,
        problem: Problem,
        config: ScreenedEAConfig = ScreenedEAConfig(),
        *,
        state: OptimizerState | None = None,
        space: SearchSpace | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        self.sims = Simulations(problem, config, {} if state is None else state.data)
        self.rng = np.random.default_rng(config.seed)
        self.inc: IntArray = np.zeros(problem.n_chutes, dtype=np.int64)
        self.inc_sims: list[float] = []
        self.incumbents: list[tuple[int, int, IntArray]] = []
        self.done = 0
        self.accepted = False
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

    def _load(self, state: OptimizerState) -> None:
        data = state.data
        self.rng.bit_generator.state = data["rng_state"]
        self.inc = np.asarray(data["incumbent"], dtype=np.int64)
        self.inc_sims = [float(x) for x in data["incumbent_sims"]]
        self.done = int(data["n_evals"])
        self.incumbents = [
            (int(t), int(e), np.asarray(th, dtype=np.int64)) for t, e, th in data["incumbents"]
        ]

    def _state(self) -> OptimizerState:
        return OptimizerState(
            {
                "incumbent": [int(x) for x in self.inc],
                "incumbent_sims": list(self.inc_sims),
                "rng_state": self.rng.bit_generator.state,
                "next_index": self.sims.next_index,
                "timesteps": self.sims.timesteps,
                "n_evals": self.done,
                "incumbents": [(t, e, [int(x) for x in th]) for t, e, th in self.incumbents],
                "controls": None if self.sims.cv is None else self.sims.cv.state(),
            }
        )

    def _receive(self, result: BatchResult, request: Request) -> Told:
        return self.sims.receive(result, request)

    def _out_of_budget(self) -> bool:
        """Whether the next iteration's worst-case cost no longer fits into the budget."""
        first = not self.inc_sims
        return self.sims.timesteps + _worst_cost(self.problem, self.config, first) > self.config.budget

    @property
    def spent(self) -> int:
        """Simulated timesteps spent."""
        return self.sims.timesteps

    @property
    def total(self) -> int:
        """The budget in simulated timesteps."""
        return self.config.budget

    @property
    def evaluated(self) -> int:
        """Mappings screened (start population included)."""
        return self.done

    def estimate(self) -> float:
        """The incumbent's estimate: the mean of its simulations (-inf before the start)."""
        return float(np.mean(self.inc_sims)) if self.inc_sims else -math.inf

    @property
    def best(self) -> Best:
        """The incumbent and its estimate."""
        return Best(Mapping(self.inc, self.problem), self.estimate())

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

    def write_outputs(self, folder: RunFolder, final: bool) -> None:
        """Writes the incumbent (every iteration) and ``incumbents.csv`` (when it changed, and at the end)."""
        if self.accepted or final:
            folder.write_text("incumbents.csv", incumbents_csv(self.incumbents))
        folder.write_best(self.best.mapping, self.estimate())

    def result(self, run_dir: Path, history: list[dict[str, Any]]) -> ScreenedResult:
        """The run's :class:`ScreenedResult`."""
        return ScreenedResult(
            best=self.best.mapping,
            best_throughput=self.estimate(),
            n_evals=self.done,
            history=history,
            run_dir=run_dir,
            timesteps=self.sims.timesteps,
            incumbents=tuple(self.incumbents),
        )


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
