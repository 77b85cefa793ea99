"""What the optimisers that keep one incumbent share: its simulations, a timestep budget, the run's files.

The screened EA (:mod:`tmo.optim.screened`) and factorial move screening (:mod:`tmo.optim.factorial`) both
keep one incumbent with the fresh simulations it got, spend a budget of simulated timesteps through
:class:`Simulations` (fresh streams, control variates), and write ``incumbents.csv``. :class:`IncumbentSearch`
is that part of both; each defines its iterations and the worst-case cost of the next one.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Callable, Generator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.evaluate import BatchResult
from tmo.mapping import Mapping
from tmo.optim.asktell import Best, Optimizer, OptimizerState, Request, Told
from tmo.optim.config import OptimConfig
from tmo.optim.result import OptimResult
from tmo.optim.screened.controls import ControlVariate, noise_controls
from tmo.optim.space import SearchSpace
from tmo.problem.objective import Objective
from tmo.runs import RunFolder

__all__ = ["IncumbentSearch", "ScreenedResult", "Simulations"]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
_C = TypeVar("_C", bound=OptimConfig)

#: The keys of an incumbent search's state.
STATE_KEYS = ("incumbent", "incumbent_sims", "rng_state", "next_index", "timesteps", "n_evals", "incumbents")


@dataclass(frozen=True, repr=False)
class ScreenedResult(OptimResult):
    """The result of an incumbent search: an :class:`tmo.optim.OptimResult` with the budget spent.

    ``best_throughput`` is the incumbent's estimate: the mean of the full-horizon simulations it keeps, every
    one from a fresh stream. ``n_evals`` counts the mappings simulated (start population included).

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


_CSV_HEADER = "timesteps,evaluations,theta\n"


def _csv_row(t: int, e: int, theta: IntArray) -> str:
    """One incumbent's line of ``incumbents.csv``."""
    return f"{t},{e},{' '.join(str(int(x)) for x in theta)}\n"


class _Incumbents:
    """The incumbents in the two forms a run writes, each entry converted once (the list only grows).

    A run writes its incumbents at every checkpoint and ``incumbents.csv`` whenever the incumbent changes:
    converting the whole list each time would make both cost more the longer the run.
    """

    def __init__(self) -> None:
        self.data: list[tuple[int, int, list[int]]] = []
        self.rows: list[str] = []

    def state(self, incumbents: list[tuple[int, int, IntArray]]) -> list[tuple[int, int, list[int]]]:
        """``incumbents`` as plain data, a new list (its entries are never changed)."""
        self.data += [(int(t), int(e), [int(x) for x in th]) for t, e, th in incumbents[len(self.data) :]]
        return self.data[: len(incumbents)]

    def csv(self, incumbents: list[tuple[int, int, IntArray]]) -> str:
        """``incumbents.csv``: the timesteps, evaluations and mapping of each incumbent."""
        self.rows += [_csv_row(t, e, th) for t, e, th in incumbents[len(self.rows) :]]
        return _CSV_HEADER + "".join(self.rows[: len(incumbents)])


class IncumbentSearch(Optimizer[_C]):
    """An optimiser that keeps one incumbent and its simulations, within a budget of simulated timesteps.

    Subclasses set :attr:`inc`, :attr:`inc_sims`, :attr:`incumbents` and :attr:`accepted` in their
    iterations and define :meth:`worst_cost`.

    Attributes:
        sims: The simulations (fresh streams, the timesteps spent, the control variates).
        rng: The generator of every random draw.
        inc: ``[M]`` the incumbent.
        inc_sims: Its simulations' values (its estimate is their mean).
        incumbents: ``(timesteps, evaluations, theta)`` each time the incumbent changed.
        done: Mappings simulated.
        accepted: Whether the last iteration changed the incumbent.
    """

    STATE_KEYS: ClassVar[tuple[str, ...]] = STATE_KEYS
    UNIT: ClassVar[str] = "step"

    def __init__(
        self,
        problem: Problem,
        config: _C,
        *,
        state: OptimizerState | None = None,
        space: SearchSpace | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        self.sims = Simulations(problem, config, {} if state is None else state.data)
        self.rng = np.random.default_rng(int(config.seed))  # type: ignore[attr-defined]
        self.inc: IntArray = np.zeros(problem.n_chutes, dtype=np.int64)
        self.inc_sims: list[float] = []
        self.incumbents: list[tuple[int, int, IntArray]] = []
        self.done = 0
        self.accepted = False
        self._converted = _Incumbents()
        super().__init__(problem, config, state=state, space=space, clock=clock)

    @abstractmethod
    def worst_cost(self, first: bool) -> int:
        """The most timesteps the next iteration (``first``: the start) can spend."""

    def _load(self, state: OptimizerState) -> None:
        data = state.data
        self.rng.bit_generator.state = data["rng_state"]
        self.inc = np.asarray(data["incumbent"], dtype=np.int64)
        self.inc_sims = [float(x) for x in data["incumbent_sims"]]
        self.done = int(data["n_evals"])
        self.incumbents = [
            (int(t), int(e), np.asarray(th, dtype=np.int64)) for t, e, th in data["incumbents"]
        ]
        self._converted = _Incumbents()

    def _state(self) -> OptimizerState:
        return OptimizerState(
            {
                "incumbent": [int(x) for x in self.inc],
                "incumbent_sims": list(self.inc_sims),
                "rng_state": self.rng.bit_generator.state,
                "next_index": self.sims.next_index,
                "timesteps": self.sims.timesteps,
                "n_evals": self.done,
                "incumbents": self._converted.state(self.incumbents),
                "controls": None if self.sims.cv is None else self.sims.cv.state(),
            }
        )

    def _receive(self, result: BatchResult, request: Request) -> Told:
        return self.sims.receive(result, request)

    def _out_of_budget(self) -> bool:
        """Whether the next iteration's worst-case cost no longer fits into the budget."""
        budget = int(self.config.budget)  # type: ignore[attr-defined]
        return self.sims.timesteps + self.worst_cost(not self.inc_sims) > budget

    @property
    def spent(self) -> int:
        """Simulated timesteps spent."""
        return self.sims.timesteps

    @property
    def total(self) -> int:
        """The budget in simulated timesteps."""
        return int(self.config.budget)  # type: ignore[attr-defined]

    @property
    def evaluated(self) -> int:
        """Mappings simulated (start population included)."""
        return self.done

    def estimate(self) -> float:
        """The incumbent's estimate: the mean of its simulations (-inf before the start)."""
        return float(np.mean(self.inc_sims)) if self.inc_sims else -math.inf

    @property
    def best(self) -> Best:
        """The incumbent and its estimate."""
        return Best(Mapping(self.inc, self.problem), self.estimate())

    def write_outputs(self, folder: RunFolder, final: bool) -> None:
        """Writes the incumbent (every iteration) and ``incumbents.csv`` (when it changed, and at the end)."""
        if self.accepted or final:
            folder.write_text("incumbents.csv", self._converted.csv(self.incumbents))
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
