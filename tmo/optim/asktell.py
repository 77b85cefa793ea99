"""Ask/tell: every optimiser as an object that proposes mappings and learns from their values.

An :class:`Optimizer` proposes a batch of valid mappings with :meth:`Optimizer.ask` and learns their values
from :meth:`Optimizer.tell`; between any two calls its :meth:`Optimizer.state` is plain data that restores an
equal optimiser. The values may come from anywhere: tmo's simulator (tell the :class:`tmo.BatchResult` of
the batch, evaluated as :attr:`Optimizer.request` says), another simulator, or an objective of your own::

    opt = tmo.optim.optimizer("screened-ea", problem, seed=0)
    while not opt.finished:
        thetas = opt.ask()                              # [B, M] int64, every row a valid mapping
        opt.tell(my_objective(thetas))                  # [B] or [B, S] values (S simulations each)
    print(opt.best.estimate, opt.best.mapping)

tmo's ``run_*`` functions are this loop over tmo's simulator, with a run folder, progress and resume
(:func:`tmo.optim.runner.run`), and give exactly the same results as the loop above with
``opt.tell(tmo.evaluate_batch(thetas, problem, n_sims=opt.request.n_sims, seed=opt.config.seed,
index_offset=opt.request.index_offset))``.

Each optimiser writes one iteration as a generator that yields a :class:`Request` per batch it needs and
receives the batch's :class:`Told` values; :class:`Optimizer` turns it into ask/tell. Its state is the state
at the start of the iteration plus the values told since, so a state taken in the middle of an iteration
(the screened EA asks several batches per iteration) restores by replaying those values.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Generic, NamedTuple, TypeVar

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import InputError, TmoIOError
from tmo.evaluate import BatchResult
from tmo.mapping import Mapping
from tmo.optim.config import OptimConfig
from tmo.optim.result import OptimResult
from tmo.optim.space import SearchSpace
from tmo.runs import RunFolder

__all__ = ["Best", "Iteration", "Optimizer", "OptimizerState", "Request", "Told"]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
_C = TypeVar("_C", bound=OptimConfig)


@dataclass(frozen=True)
class Request:
    """The batch an optimiser waits for, and how tmo's simulator would evaluate it.

    Attributes:
        thetas: ``[B, M]`` int64 valid mappings (what :meth:`Optimizer.ask` returned).
        n_sims: Simulations per mapping the optimiser wants; tmo's run loop gives it exactly these.
        index_offset: Simulation stream index of the first row: tmo's run loop calls
            :func:`tmo.evaluate_batch` with ``seed=config.seed`` and this ``index_offset``, so that no
            stream is used twice in a run.
        record_usage: Whether the optimiser uses the noise controls of a :class:`tmo.BatchResult` (evaluate
            with ``record_usage=True`` and tell the result to use them).
    """

    thetas: IntArray = field(repr=False)
    n_sims: int
    index_offset: int
    record_usage: bool = False


class Told(NamedTuple):
    """The values told for one batch, as the optimiser's iteration receives them.

    Attributes:
        values: ``[B, S]`` float64: S values per mapping (one per simulation; S = 1 for one value each).
        controls: The optimiser's own side information derived from a told :class:`tmo.BatchResult` (the
            screened EA's noise controls), or None.
    """

    values: FloatArray
    controls: FloatArray | None = None


@dataclass(frozen=True)
class Best:
    """The optimiser's best mapping so far and its estimate (``-inf`` before the first iteration ends).

    Attributes:
        mapping: The mapping.
        estimate: The optimiser's own estimate of its objective (for the run functions: the mean throughput
            of the simulations it was evaluated with).
    """

    mapping: Mapping
    estimate: float


@dataclass(frozen=True)
class OptimizerState:
    """An optimiser's state between two calls: plain data (JSON-ready) and numpy arrays.

    Attributes:
        data: JSON-ready values (what a run folder's ``checkpoint.json`` holds).
        arrays: Named arrays (what its ``checkpoint.npz`` holds; empty for most optimisers).
    """

    data: dict[str, Any]
    arrays: dict[str, Any] = field(default_factory=dict)


#: What an iteration generator yields, receives and returns: its history row, without ``iteration``, with
#: ``evals_per_s`` holding the mappings it evaluated and placeholders for the timing columns it records
#: (``elapsed_s``, ``sim_s``, ``iteration_s``), which :class:`Optimizer` fills in.
Iteration = Generator[Request, Told, dict[str, Any]]
#: The key of a state taken in the middle of an iteration: the values told since the iteration began.
_TOLD = "told"


def _told_to_data(told: Told) -> dict[str, Any]:
    return {
        "values": told.values.tolist(),
        "controls": None if told.controls is None else told.controls.tolist(),
    }


def _told_from_data(data: Any) -> Told:
    try:
        values = np.asarray(data["values"], dtype=np.float64)
        controls = data["controls"]
        return Told(values, None if controls is None else np.asarray(controls, dtype=np.float64))
    except (KeyError, TypeError, ValueError) as e:
        raise TmoIOError(f"the optimiser state's told values cannot be read back: {e}") from None


class Optimizer(ABC, Generic[_C]):
    """An optimiser as an ask/tell object (subclasses: the EA, MAP-Elites, the screened EA).

    Args:
        problem: The problem.
        config: The optimiser's configuration.
        state: A :meth:`state` to continue from (None: a new run).
        space: The search space (None: the one of ``problem`` and ``config``).
        clock: Seconds since the run began, for the history's timing columns (None: since this object was
            made).

    Raises:
        ConfigError: If the repair is infeasible for ``problem`` under ``config``.
        TmoIOError: If ``state`` is not this optimiser's.

    Class attributes:
        KIND: The optimiser's run folder kind.
        STATE_KEYS: Keys its state must have.
        UNIT: What its budget counts (``"eval"``: evaluated mappings; ``"step"``: simulated timesteps).
    """

    KIND: ClassVar[str]
    STATE_KEYS: ClassVar[tuple[str, ...]]
    UNIT: ClassVar[str] = "eval"

    def __init__(
        self,
        problem: Problem,
        config: _C,
        *,
        state: OptimizerState | None = None,
        space: SearchSpace | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        self.problem, self.config = problem, config
        self.space = SearchSpace.for_config(problem, config) if space is None else space
        self.clock: Callable[[], float] = _Since(time.monotonic()) if clock is None else clock
        self._gen: Iteration | None = None
        self._pending: Request | None = None
        self._told: list[Told] = []
        self._t0 = self._asked_at = 0.0
        self._sim_s = 0.0
        #: The history row of the last iteration that ended (None before the first).
        self.last_row: dict[str, Any] | None = None
        if state is not None:
            missing = [k for k in self.STATE_KEYS if k not in state.data]
            if missing:
                raise TmoIOError(
                    f"this is not a state of the {config.OWNER} optimiser: it lacks {', '.join(missing)}"
                )
            self._load(state)
        self._snapshot = self._state()
        if state is not None and state.data.get(_TOLD):
            for told in (_told_from_data(t) for t in state.data[_TOLD]):
                self.ask()
                self._send(told)

    # --- what each optimiser defines ---------------------------------------------------------------------

    @abstractmethod
    def _iteration(self) -> Iteration:
        """One iteration: yields a :class:`Request` per batch, receives its :class:`Told`, returns its row."""

    @abstractmethod
    def _state(self) -> OptimizerState:
        """The state between iterations (plain data and arrays), built anew: nothing in it is changed later.

        A run may hold a checkpoint in memory for a while before writing it (:mod:`tmo.optim.session`), so
        the optimiser must not keep references into what it returns.
        """

    @abstractmethod
    def _load(self, state: OptimizerState) -> None:
        """Restores the state between iterations from :meth:`_state`'s output."""

    @abstractmethod
    def _out_of_budget(self) -> bool:
        """Whether what is left of the budget cannot pay for another iteration."""

    @property
    def finished(self) -> bool:
        """Whether the budget is spent (:meth:`ask` then refuses); never in the middle of an iteration."""
        return self._gen is None and self._out_of_budget()

    @property
    @abstractmethod
    def spent(self) -> int:
        """The budget spent so far, in :attr:`UNIT`."""

    @property
    @abstractmethod
    def total(self) -> int:
        """The whole budget, in :attr:`UNIT`."""

    @property
    @abstractmethod
    def best(self) -> Best:
        """The best mapping so far and its estimate."""

    # --- what the run loop asks of each optimiser (defaults) ----------------------------------------------

    @classmethod
    def prepare(cls, problem: Problem, config: _C) -> _C:
        """The configuration a run records, checked against ``problem`` before any run folder exists.

        Raises:
            ConfigError: If ``config`` cannot run on ``problem``.
        """
        return config

    def describe(self) -> str:
        """The progress bar's label."""
        return self.KIND

    def postfix(self) -> dict[str, str]:
        """What the progress bar shows after each iteration."""
        return {"best": f"{self.best.estimate:.4f}"}

    def write_outputs(self, folder: RunFolder, final: bool) -> None:
        """Writes the optimiser's files into its run folder after each iteration (``final``: at the end)."""
        best = self.best
        folder.write_best(best.mapping, best.estimate)

    def result(self, run_dir: Path, history: list[dict[str, Any]]) -> OptimResult:
        """The run's result, once the budget is spent."""
        best = self.best
        return OptimResult(
            best=best.mapping,
            best_throughput=best.estimate,
            n_evals=self.evaluated,
            history=history,
            run_dir=run_dir,
        )

    @property
    def evaluated(self) -> int:
        """Mappings evaluated so far (the result's ``n_evals``)."""
        return self.spent

    def _receive(self, result: BatchResult, request: Request) -> Told:
        """The :class:`Told` of a :class:`tmo.BatchResult` (its per-simulation throughputs)."""
        return Told(np.asarray(result.throughput, dtype=np.float64))

    # --- ask/tell ----------------------------------------------------------------------------------------

    @property
    def request(self) -> Request | None:
        """The batch :meth:`ask` returned and :meth:`tell` waits for.

        None when none is pending: before the first :meth:`ask` and after the :meth:`tell` that ends an
        iteration (the next :meth:`ask` begins the next iteration).
        """
        return self._pending

    def ask(self) -> IntArray:
        """The next batch to evaluate: ``[B, M]`` int64 valid mappings (the same again until told).

        Raises:
            InputError: If the budget is spent (:attr:`finished`).
        """
        if self._pending is None:
            if self._gen is None:
                if self.finished:
                    raise InputError(
                        f"the {self.config.OWNER} optimiser's budget is spent ({self.spent:,} of "
                        f"{self.total:,} {self.UNIT}s): check .finished before ask()"
                    )
                self._t0 = self.clock()
                self._gen = self._iteration()
                self._pending = next(self._gen)
            self._asked_at = self.clock()
        assert self._pending is not None
        return self._pending.thetas

    def tell(self, values: BatchResult | npt.ArrayLike) -> None:
        """Gives the values of the batch :meth:`ask` returned.

        Args:
            values: The batch's :class:`tmo.BatchResult` (evaluated as :attr:`request` says: its
                per-simulation throughputs are the values, and the noise controls when recorded), or finite
                values ``[B]`` (one per mapping) or ``[B, S]`` (S simulations each; higher is better).

        When this batch ends an iteration, :attr:`request` is None afterwards and :attr:`last_row` holds the
        iteration's history row; otherwise :attr:`request` is the iteration's next batch.

        Raises:
            InputError: If no batch is pending, or ``values`` does not fit the batch or is not finite.
        """
        request = self._pending
        if request is None:
            raise InputError(f"{type(self).__name__}.tell() without a pending batch: call ask() first")
        self._sim_s += self.clock() - self._asked_at
        if isinstance(values, BatchResult):
            told = self._receive(values, request)
        else:
            told = Told(_values(values, len(request.thetas)))
        if told.values.shape[0] != len(request.thetas):
            raise InputError(
                f"tell() got values for {told.values.shape[0]} mappings; the batch has {len(request.thetas)}"
            )
        self._send(told)

    def _send(self, told: Told) -> None:
        assert self._gen is not None
        self._pending = None
        self._told.append(told)
        try:
            self._pending = self._gen.send(told)
            return
        except StopIteration as stop:
            row: dict[str, Any] = stop.value
        self._gen, self._told = None, []
        now = self.clock()
        # the timing columns the row names are filled in here; evals_per_s holds the rows evaluated
        row["evals_per_s"] = row["evals_per_s"] / max(now - self._t0, 1e-9)
        timing = {"elapsed_s": now, "sim_s": self._sim_s, "iteration_s": now - self._t0}
        row.update({k: v for k, v in timing.items() if k in row})
        self._sim_s = 0.0
        self._snapshot = self._state()
        self.last_row = row

    def state(self) -> OptimizerState:
        """The state now: restores an equal optimiser (``type(opt)(problem, config, state=opt.state())``).

        Taken between iterations it is the optimiser's checkpoint; in the middle of one it also holds the
        values told since the iteration began, which the restored optimiser replays.
        """
        if not self._told:
            return self._snapshot
        data = {**self._snapshot.data, _TOLD: [_told_to_data(t) for t in self._told]}
        return OptimizerState(data, self._snapshot.arrays)


class _Since:
    """Seconds since ``origin`` (``time.monotonic``), as a clock."""

    def __init__(self, origin: float) -> None:
        self.origin = origin

    def __call__(self) -> float:
        return time.monotonic() - self.origin


def _values(values: npt.ArrayLike, rows: int) -> FloatArray:
    """Told values as ``[B, S]`` float64 (``[B]`` becomes ``[B, 1]``), checked finite."""
    try:
        x = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(
            f"tell() needs numbers, one per mapping or one per simulation; got {values!r}"
        ) from None
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[1] < 1:
        raise InputError(f"tell() needs values of shape [B] or [B, S] for B = {rows}; got {x.shape}")
    if not np.isfinite(x).all():
        raise InputError("tell() got a value that is not finite (NaN or infinity); give finite values")
    return x
