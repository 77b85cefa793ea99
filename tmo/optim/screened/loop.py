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
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.mapping import Mapping
from tmo.operations.objective import Objective
from tmo.optim.mutation import initial_population
from tmo.optim.result import OptimResult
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
from tmo.optim.session import Session, resume_config
from tmo.optim.space import SearchSpace

__all__ = ["KIND", "ScreenedResult", "run_screened_ea"]

#: The run folder kind of screened-EA runs.
KIND = "screened-ea"
_STATE_KEYS = (
    "incumbent",
    "incumbent_sims",
    "rng_state",
    "next_index",
    "timesteps",
    "n_evals",
    "elapsed_s",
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


class _Sims:
    """Runs batches of simulations on fresh streams, counts the timesteps they cost, applies the controls."""

    def __init__(self, problem: Problem, config: ScreenedEAConfig, session: Session) -> None:
        self.problem, self.config, self.session = problem, config, session
        state = session.state or {}
        self.next_index, self.timesteps = int(state.get("next_index", 0)), int(state.get("timesteps", 0))
        self.sim_s = 0.0
        # without closure noise the controls are all 0: nothing to record or adjust
        noisy = problem.config.closed_noise_mean > 0
        # the controls have mean 0 under a fixed combination of scenarios only (the mean objective)
        fixed = not problem.scenarios or Objective.parse(config.objective).kind == "mean"
        self.cv = ControlVariate() if config.control_variates and noisy and fixed else None
        self.per_eval = max(1, len(problem.scenarios))
        if self.cv is not None and state.get("controls") is not None:
            self.cv.load(state["controls"])

    def run(self, thetas: IntArray, n_sims: int) -> FloatArray:
        """``[B, n_sims]`` throughputs of ``thetas`` (control-variate adjusted when configured)."""
        t0 = self.session.elapsed()
        res = self.session.evaluate(
            thetas,
            self.problem,
            n_sims=n_sims,
            seed=self.config.seed,
            index_offset=self.next_index,
            record_usage=self.cv is not None,
            objective=self.config.objective,
        )
        self.sim_s += self.session.elapsed() - t0
        self.next_index += len(thetas)
        self.timesteps += len(thetas) * n_sims * self.problem.horizon * self.per_eval
        tp = np.asarray(res.throughput, dtype=np.float64)
        if self.cv is None:
            return tp
        assert res.chute_noise_excess is not None
        assert res.chute_noise_excess_late is not None
        x = noise_controls(self.problem, thetas, res.chute_noise_excess, res.chute_noise_excess_late)
        adjusted = self.cv.adjust(tp, x)  # with the coefficients fitted before this batch
        self.cv.update(tp, x)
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


def _incumbents_csv(incumbents: list[tuple[int, int, IntArray]]) -> str:
    lines = ["timesteps,evaluations,theta"]
    lines += [f"{t},{e},{' '.join(str(int(x)) for x in th)}" for t, e, th in incumbents]
    return "\n".join(lines) + "\n"


class _Search:
    """The screened EA's state between iterations, and one method per step of the module docstring."""

    def __init__(
        self, problem: Problem, config: ScreenedEAConfig, session: Session, space: SearchSpace
    ) -> None:
        self.problem, self.config, self.session, self.space = problem, config, session, space
        self.ops = Operators(problem, neighbours=NEIGHBOURS, p=config.p_mutation, free=self.space.free)
        self.rng = np.random.default_rng(config.seed)
        self.sims = _Sims(problem, config, session)
        self.inc: IntArray = np.zeros(problem.n_chutes, dtype=np.int64)
        self.inc_sims: list[float] = []
        self.incumbents: list[tuple[int, int, IntArray]] = []
        self.done = 0
        state = session.state
        if state is not None:
            self.rng.bit_generator.state = state["rng_state"]
            self.inc = np.asarray(state["incumbent"], dtype=np.int64)
            self.inc_sims = [float(x) for x in state["incumbent_sims"]]
            self.done = int(state["n_evals"])
            self.incumbents = [
                (int(t), int(e), np.asarray(th, dtype=np.int64)) for t, e, th in state["incumbents"]
            ]

    def estimate(self) -> float:
        """The incumbent's estimate: the mean of its simulations (-inf before the start)."""
        return float(np.mean(self.inc_sims)) if self.inc_sims else -math.inf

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

    def promote(
        self, thetas: IntArray, screen: FloatArray
    ) -> tuple[npt.NDArray[np.int64], list[list[float]]]:
        """Step 4: the promoted rows (best screening means first) and their fresh simulations."""
        order = _ranked(screen)[: self.config.n_promote]
        more = self.sims.run(thetas[order], self.config.n_sims)
        return order, [[float(x) for x in row] for row in more]

    def reevaluate(self) -> None:
        """Step 5: fresh simulations of the incumbent, up to its cap."""
        if len(self.inc_sims) < MAX_INCUMBENT_SIMS:
            self.inc_sims.extend(float(x) for x in self.sims.run(self.inc[None, :], INCUMBENT_SIMS)[0])

    def challenge(self, cand: IntArray, runs: list[list[float]], c: int) -> bool:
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
                runs[c].extend(float(x) for x in self.sims.run(cand[None, :], CLOSE_SIMS)[0])
                lead = float(np.mean(runs[c])) - inc_mean
        return lead > 0

    def iterate(self) -> dict[str, float | int]:
        """Steps 1 or 2-6: one iteration; returns its history row."""
        t0, sim_s0 = self.session.elapsed(), self.sims.sim_s
        first = not self.session.history
        thetas, ops_used = (self.start(), [-1] * self.config.start_size) if first else self.children()
        screen = self.sims.run(thetas, SCREEN_SIMS)
        self.done += len(thetas)
        order, runs = self.promote(thetas, screen)
        if not first:
            self.reevaluate()
        c = int(np.argmax([float(np.mean(r)) for r in runs]))
        accepted = first or self.challenge(thetas[order[c]], runs, c)
        if accepted:
            self.inc, self.inc_sims = thetas[order[c]].copy(), runs[c]
            self.incumbents.append((self.sims.timesteps, self.done, self.inc.copy()))
        now = self.session.elapsed()
        return {
            "iteration": len(self.session.history),
            "evaluations": self.done,
            "best": self.estimate(),
            "mean": float(screen.mean()),
            "evals_per_s": len(thetas) / max(now - t0, 1e-9),
            "elapsed_s": now,
            "timesteps": self.sims.timesteps,
            "incumbent_sims": len(self.inc_sims),
            "accepted": int(accepted),
            "operator": ops_used[int(order[c])] if accepted and not first else -1,
            "sim_s": self.sims.sim_s - sim_s0,
            "iteration_s": now - t0,
        }

    def state(self) -> dict[str, Any]:
        """The checkpoint state (plain data)."""
        return {
            "incumbent": [int(x) for x in self.inc],
            "incumbent_sims": list(self.inc_sims),
            "rng_state": self.rng.bit_generator.state,
            "next_index": self.sims.next_index,
            "timesteps": self.sims.timesteps,
            "n_evals": self.done,
            "incumbents": [(t, e, [int(x) for x in th]) for t, e, th in self.incumbents],
            "controls": None if self.sims.cv is None else self.sims.cv.state(),
        }


def _check_budget(problem: Problem, config: ScreenedEAConfig) -> None:
    first_cost = _worst_cost(problem, config, first=True)
    if first_cost > config.budget:
        raise ConfigError(
            f"invalid screened-EA parameter budget = {config.budget}: the start population alone may cost "
            f"{first_cost} simulated timesteps; raise the budget or lower lam, n_sims or n_promote"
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
    config = resume_config(config, resume, kind=KIND)
    space = SearchSpace.for_config(problem, config)  # refuses an infeasible budget before any folder exists
    _check_budget(problem, config)
    with Session.start(
        KIND, config, problem, out=out, resume=resume, state_keys=_STATE_KEYS, executor=executor
    ) as session:
        search = _Search(problem, config, session, space)
        folder = session.folder
        total, spent = config.budget, search.sims.timesteps
        with session.progress(total, spent, unit="step", desc="screened EA", enabled=progress) as bar:
            while search.sims.timesteps + _worst_cost(problem, config, not session.history) <= config.budget:
                ts0 = search.sims.timesteps
                row = search.iterate()
                session.history.append(row)
                session.checkpoint(search.state())
                if row["accepted"]:
                    folder.write_text("incumbents.csv", _incumbents_csv(search.incumbents))
                folder.write_best(Mapping(search.inc, problem), search.estimate())
                bar.update(search.sims.timesteps - ts0)
                bar.set_postfix(best=f"{search.estimate():.4f}", refresh=False)
        best = Mapping(search.inc, problem)
        folder.write_best(best, search.estimate())
        folder.write_text("incumbents.csv", _incumbents_csv(search.incumbents))
    return ScreenedResult(
        best=best,
        best_throughput=search.estimate(),
        n_evals=search.done,
        history=session.history,
        run_dir=folder.path,
        timesteps=search.sims.timesteps,
        incumbents=tuple(search.incumbents),
    )
