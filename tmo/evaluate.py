"""Batch evaluation of mappings: many simulations in parallel in the Rust core, results as numpy arrays.

What a batch records besides its counts (visits, positions, usage) is sized before anything is simulated and
refused past tmo's memory budget (:func:`memory_budget`: 2048 MiB, or the environment variable
``TMO_MEMORY_BUDGET_MB``), the budget the core holds its own allocations to.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo import _core
from tmo._core import Floor, Problem
from tmo.errors import ConfigError, InputError, MappingError
from tmo.mapping import Mapping
from tmo.parallel import run_chunks
from tmo.problem import problem_to_dict
from tmo.problem.objective import Objective
from tmo.summary import SummaryMixin

__all__ = [
    "COUNTS",
    "DEFAULT_MEMORY_BUDGET_MB",
    "MEMORY_BUDGET_VAR",
    "METRICS",
    "BatchResult",
    "check_memory",
    "check_positions",
    "evaluate",
    "evaluate_batch",
    "memory_budget",
    "recorded_bytes",
]

#: Raw per-simulation counts of a :class:`BatchResult` (integer arrays ``[B, n_sims]``).
COUNTS = ("pickups", "sorted", "recirculated", "closures", "closed_chute_steps")
#: Derived per-simulation metrics of a :class:`BatchResult` (float arrays ``[B, n_sims]``).
METRICS = ("throughput", "recirculation_rate", "sorted_per_step", "recirculated_share")

#: tmo's memory budget in MiB when :data:`MEMORY_BUDGET_VAR` is not set (the core's default, 2 GiB).
DEFAULT_MEMORY_BUDGET_MB = 2048
#: The environment variable that sets the memory budget: a whole number of MiB, at least 1.
MEMORY_BUDGET_VAR = "TMO_MEMORY_BUDGET_MB"

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
#: Counts are integers, but for a problem with scenarios they are the objective's weighted means (floats).
CountArray = npt.NDArray[np.int64] | npt.NDArray[np.float64]
#: Usage arrays of a simulation: recorded counts, or weighted means over scenarios.
UsageArray = npt.NDArray[np.uint32] | npt.NDArray[np.float64]


@dataclass(frozen=True, repr=False)
class BatchResult(SummaryMixin):
    """Results of :func:`evaluate_batch`: every count and metric as an array ``[B, n_sims]``.

    For a problem with volume scenarios, :attr:`by_scenario` holds each scenario's own results, and every
    top-level array is the objective's combination of them, simulation by simulation (weights from
    :meth:`tmo.operations.objective.Objective.weights`): ``throughput`` is the objective; counts and the other
    metrics are weighted with the same weights (so they are floats; for ``worst``, the worst scenario's).

    Attributes:
        pickups: Packages picked up at workstations.
        sorted: Packages dropped into non-recirculation chutes.
        recirculated: Packages dropped into recirculation chutes.
        closures: Chute closures.
        closed_chute_steps: Closed chute-steps (each closure's closed time, cut at the horizon).
        throughput: (pickups + sorted) / T, the study's objective.
        recirculation_rate: recirculated / (pickups + sorted + recirculated), as the study reports it.
        sorted_per_step: sorted / T.
        recirculated_share: recirculated / (sorted + recirculated).
        horizon: T of the simulations.
        seed: Master seed used.
        visits: ``[B, n_sims, rows * cols]`` robot-steps per cell, if recorded.
        positions: ``[B, n_sims, T + 1, N_a]`` robot cells at every step, if recorded.
        dest_recirculated: ``[B, n_sims, N]`` drops of each destination sent to recirculation because all of
            its chutes were closed (counted when assigned), if usage was recorded.
        chute_drops: ``[B, n_sims, M]`` packages dropped into each chute, if usage was recorded.
        chute_closed_steps: ``[B, n_sims, M]`` closed steps of each chute (cut at T), if usage was recorded.
        chute_noise_excess: ``[B, n_sims, M]`` float64, per chute the sum over its closures of the drawn
            closed-time noise minus the noise's mean (mean 0 for every mapping;
            :mod:`tmo.optim.screened.controls`), if usage
            was recorded.
        chute_noise_excess_late: ``[B, n_sims, M]`` float64, the same with each closure weighted by the
            share of the horizon left when it closed, ``(T - t) / T``, if usage was recorded.
        scenario_names: The problem's scenarios (empty without scenarios).
        scenario_probabilities: ``[S]`` their probabilities (empty without scenarios).
        by_scenario: One :class:`BatchResult` per scenario, on the same random streams (empty without).
        objective: How the scenarios were combined (``"mean"``, ``"worst"``, ``"cvar:A"``), or None without.
    """

    pickups: CountArray
    sorted: CountArray
    recirculated: CountArray
    closures: CountArray
    closed_chute_steps: CountArray
    throughput: FloatArray
    recirculation_rate: FloatArray
    sorted_per_step: FloatArray
    recirculated_share: FloatArray
    horizon: int
    seed: int
    visits: npt.NDArray[np.uint32] | None = field(default=None, repr=False)
    positions: npt.NDArray[np.uint32] | None = field(default=None, repr=False)
    dest_recirculated: UsageArray | None = field(default=None, repr=False)
    chute_drops: UsageArray | None = field(default=None, repr=False)
    chute_closed_steps: UsageArray | None = field(default=None, repr=False)
    chute_noise_excess: FloatArray | None = field(default=None, repr=False)
    chute_noise_excess_late: FloatArray | None = field(default=None, repr=False)
    scenario_names: tuple[str, ...] = ()
    scenario_probabilities: FloatArray = field(default_factory=lambda: np.zeros(0), repr=False)
    by_scenario: tuple[BatchResult, ...] = field(default=(), repr=False)
    objective: str | None = None

    @property
    def n_mappings(self) -> int:
        """Number of mappings B."""
        return int(self.throughput.shape[0])

    @property
    def n_sims(self) -> int:
        """Simulations per mapping."""
        return int(self.throughput.shape[1])

    def mean(self, metric: str = "throughput") -> FloatArray:
        """Per-mapping mean ``[B]`` of a count or metric over its simulations."""
        x = np.asarray(self._get(metric), dtype=np.float64)
        return np.asarray(x.mean(axis=1), dtype=np.float64)

    def sem(self, metric: str = "throughput") -> FloatArray:
        """Per-mapping standard error of the mean ``[B]`` (0 for a single simulation)."""
        x = np.asarray(self._get(metric), dtype=np.float64)
        if x.shape[1] < 2:
            return np.zeros(x.shape[0])
        return np.asarray(x.std(axis=1, ddof=1) / np.sqrt(x.shape[1]), dtype=np.float64)

    def _get(self, metric: str) -> npt.NDArray[np.generic]:
        if metric not in COUNTS + METRICS:
            raise InputError(f"unknown metric {metric!r}; choose one of {', '.join(COUNTS + METRICS)}")
        return np.asarray(getattr(self, metric))

    def scenario(self, name: str) -> BatchResult:
        """The results under scenario ``name``.

        Raises:
            ConfigError: If the problem has no such scenario (the message lists them).
        """
        if name not in self.scenario_names:
            raise ConfigError(
                f"no scenario {name!r}; the scenarios are {', '.join(self.scenario_names) or 'none'}"
            )
        return self.by_scenario[self.scenario_names.index(name)]

    def scenario_means(self) -> FloatArray:
        """``[B, S]`` mean throughput of every mapping under every scenario (``[B, 0]`` without scenarios)."""
        if not self.by_scenario:
            return np.zeros((self.n_mappings, 0))
        return np.stack([r.mean() for r in self.by_scenario], axis=1)

    def summary(self) -> str:
        """One line per mapping: mean ± standard error of throughput and recirculation rate.

        With scenarios, the line gives the objective and each scenario's mean throughput.
        """
        tp, tps = self.mean(), self.sem()
        rr, rrs = self.mean("recirculation_rate"), self.sem("recirculation_rate")
        per = self.scenario_means()
        lines = []
        for b in range(self.n_mappings):
            what = "throughput" if self.objective is None else f"objective ({self.objective} over scenarios)"
            line = (
                f"mapping {b}: {what} {tp[b]:.3f} ± {tps[b]:.3f}, recirculation {100 * rr[b]:.2f}% "
                f"± {100 * rrs[b]:.2f}% ({self.n_sims} simulations)"
            )
            if self.by_scenario:
                line += "; " + ", ".join(f"{n} {per[b, k]:.3f}" for k, n in enumerate(self.scenario_names))
            lines.append(line)
        return "\n".join(lines)


def memory_budget() -> int:
    """The memory budget, bytes: :data:`MEMORY_BUDGET_VAR` MiB if set, else :data:`DEFAULT_MEMORY_BUDGET_MB`.

    It is read at every call, as the core reads it, so a process may change it between calls.

    Raises:
        ConfigError: If the variable is set to something other than a whole number of MiB of at least 1.
    """
    raw = os.environ.get(MEMORY_BUDGET_VAR)
    if raw is None:
        return DEFAULT_MEMORY_BUDGET_MB << 20
    text = raw.strip()
    if not text.isdigit() or len(text) > 12 or int(text) < 1:
        raise ConfigError(
            f"invalid environment variable {MEMORY_BUDGET_VAR} = {raw!r}: give a whole number of MiB, at "
            f"least 1 (unset: {DEFAULT_MEMORY_BUDGET_MB})"
        )
    return int(text) << 20


def check_memory(what: str, need: int, fix: str) -> None:
    """Refuses, before anything is allocated, ``what`` if its ``need`` bytes exceed :func:`memory_budget`.

    Args:
        what: What would be allocated (``"the recorded visits of this batch"``).
        need: Its size in bytes.
        fix: How to need less (``"record fewer simulations"``).

    Raises:
        ConfigError: Naming ``what``, the MiB needed and allowed, ``fix``, and the budget that would allow it.
    """
    budget = memory_budget()
    if need > budget:
        need_mb = -(-need // 2**20)
        raise ConfigError(
            f"{what} would need {need_mb} MiB, more than tmo's budget of {budget >> 20} MiB; {fix}, or raise "
            f"the budget: set the environment variable {MEMORY_BUDGET_VAR} to at least {need_mb} (MiB)"
        )


def recorded_bytes(
    problem: Problem,
    n_simulations: int,
    *,
    record_visits: bool = False,
    record_positions: bool = False,
    record_usage: bool = False,
) -> dict[str, int]:
    """The bytes each array a batch of ``n_simulations`` records will hold (0 for those not recorded).

    Args:
        problem: The problem simulated (with scenarios, usage is recorded under each and combined).
        n_simulations: Mappings times simulations per mapping.
        record_visits: Whether visits are recorded: ``rows * cols`` uint32 per simulation.
        record_positions: Whether positions are recorded: ``(T + 1) * N_a`` uint32 per simulation.
        record_usage: Whether usage is recorded: ``N + 2 M`` uint32 and ``2 M`` float64 per simulation, per
            scenario, and the scenarios' float64 combination.

    Returns:
        ``{"visits": ..., "positions": ..., "usage": ...}`` in bytes.
    """
    floor, m, n = problem.floor, problem.n_chutes, problem.n_destinations
    usage = 4 * (n + 2 * m) + 16 * m
    if problem.scenarios:
        usage = usage * len(problem.scenarios) + 8 * (n + 4 * m)
    return {
        "visits": n_simulations * floor.rows * floor.cols * 4 if record_visits else 0,
        "positions": n_simulations * (problem.horizon + 1) * problem.n_agents * 4 if record_positions else 0,
        "usage": n_simulations * usage if record_usage else 0,
    }


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _problem_difference(a: Problem, b: Problem, records: dict[int, dict[str, Any]]) -> str | None:
    """The first field (in the problem record's order) where two problems differ, with both values.

    Destination codes are left out: they name destinations and change no simulation. ``records`` caches
    problem records by ``id`` for a batch (its problems stay alive while it is checked).
    """
    if a is b:
        return None
    if a.floor != b.floor:
        return f"floor ({a.floor.name!r}, {b.floor.name!r})"
    for p in (a, b):
        if id(p) not in records:
            records[id(p)] = problem_to_dict(p)
    da, db = records[id(a)], records[id(b)]
    for key in [*da, *(k for k in db if k not in da)]:
        va, vb = da.get(key), db.get(key)
        if key in ("floor", "destination_codes") or va == vb:
            continue
        if isinstance(va, dict) and isinstance(vb, dict):
            sub = next(k for k in [*va, *vb] if va.get(k) != vb.get(k))
            key, va, vb = f"{key}.{sub}", va.get(sub), vb.get(sub)
        return f"{key} ({_short(va)}, {_short(vb)})"
    return None


def _as_thetas(
    mappings: Sequence[Mapping] | npt.ArrayLike, problem: Problem | None
) -> tuple[IntArray, Problem]:
    """Normalises the inputs of :func:`evaluate_batch` to a ``[B, M]`` int64 array and its problem."""
    if isinstance(mappings, Sequence) and len(mappings) > 0 and all(isinstance(m, Mapping) for m in mappings):
        maps: Sequence[Mapping] = mappings  # type: ignore[assignment]
        prob = problem if problem is not None else maps[0].problem
        records: dict[int, dict[str, Any]] = {}
        for i, m in enumerate(maps):
            if m.problem is not prob and m.problem.floor != prob.floor:
                raise MappingError(
                    f"mapping {i} belongs to floor {m.problem.floor.name}, not {prob.floor.name}"
                )
            if problem is None:
                differs = _problem_difference(prob, m.problem, records)
                if differs is not None:
                    raise InputError(
                        f"mapping {i} belongs to another problem than mapping 0: they differ in {differs}. A "
                        "batch is simulated under one problem: evaluate each problem's mappings in a call of "
                        "their own, or pass problem= to simulate all of them under that one"
                    )
        return np.stack([m.theta for m in maps]).astype(np.int64), prob
    if problem is None:
        raise InputError("evaluate_batch(array) needs problem=: pass a tmo.Problem, or a list of tmo.Mapping")
    arr = np.asarray(mappings)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise MappingError(f"mappings must be a non-empty [B, M] integer array, got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise MappingError(f"mappings must hold integer destinations, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=np.int64), problem


def evaluate_batch(
    mappings: Sequence[Mapping] | npt.ArrayLike,
    problem: Problem | None = None,
    *,
    n_sims: int = 5,
    seed: int = 0,
    n_threads: int | None = None,
    index_offset: int = 0,
    record_visits: bool = False,
    record_positions: bool = False,
    check_plan: bool = False,
    record_usage: bool = False,
    executor: Executor | None = None,
    chunk_size: int | None = None,
    objective: str | Objective = "mean",
) -> BatchResult:
    """Simulates every mapping ``n_sims`` times in parallel and returns all counts and metrics.

    A problem with volume scenarios (:attr:`tmo.Problem.scenarios`) is simulated under each of them on the
    same random streams (common random numbers), and the results combine them with ``objective``
    (:class:`BatchResult` says how).

    The GIL is released for the whole batch, which runs on a local pool of ``n_threads`` threads, or, with
    ``executor``, in chunks on that executor's workers (:mod:`tmo.parallel`). Simulation ``s`` of mapping
    ``b`` uses the random stream named by ``(seed, index_offset + b, s)``, so results are bit-identical for
    any number of threads or workers, and a batch split into chunks with matching ``index_offset`` gives the
    same results.

    A batch is simulated under one problem. A list of :class:`tmo.Mapping` without ``problem`` is simulated
    under their problem, which must be the same for all (equal robots, horizon, weights, settings, chute rules
    and scenarios; their destination codes may differ, as codes change no simulation): mappings of different
    problems are refused, naming the first field that differs, rather than simulated under the first one's.
    With ``problem`` given, every mapping is simulated under it (their own problems must share its floor).

    What is recorded besides the counts is sized first (:func:`recorded_bytes`) and refused past
    :func:`memory_budget` before anything is simulated: visits, positions and usage together.

    Args:
        mappings: A list of :class:`tmo.Mapping` of one problem (then ``problem`` may be omitted) or an
            integer array ``[B, M]`` (or ``[M]`` for one mapping) of destinations.
        problem: The problem; required for arrays.
        n_sims: Simulations per mapping (the study's N_e = 5).
        seed: Master seed.
        n_threads: Worker threads; ``None`` uses all cores.
        index_offset: Index of the first mapping in the seed derivation (for chunked batches).
        record_visits: Also return robot-steps per cell (``visits``).
        record_positions: Also return every robot's cell at every step (``positions``; large).
        check_plan: Check every step with the plan validator (raises :class:`tmo.errors.InternalError` on a
            violation, which would be a bug).
        record_usage: Also return where the packages went: ``dest_recirculated`` per destination,
            ``chute_drops``, ``chute_closed_steps``, ``chute_noise_excess`` and ``chute_noise_excess_late``
            per chute.
        executor: A :class:`concurrent.futures.Executor` (a ``ProcessPoolExecutor``, a Dask
            ``Client.get_executor()``) to run the batch on, in chunks; None runs it here. ``n_threads`` is
            then the threads per chunk (None: each worker decides, see :func:`tmo.parallel.worker_threads`).
        chunk_size: Mappings per chunk with ``executor`` (None: about two chunks per worker thread).
        objective: For a problem with scenarios: ``"mean"``, ``"worst"`` or ``"cvar:A"``
            (:mod:`tmo.operations.objective`); ignored without scenarios.

    Returns:
        A :class:`BatchResult` with arrays ``[B, n_sims]``.

    Raises:
        MappingError: If a mapping is invalid (the message names the first invalid one).
        InputError: If the mappings of a list belong to different problems and ``problem`` is not given.
        ConfigError: If ``n_sims``, ``n_threads`` or ``chunk_size`` is not positive, ``objective`` is unknown,
            visits or positions are asked of a problem with scenarios, or what would be recorded exceeds
            the memory budget (the message gives the MiB needed and allowed).
        ClusterError: If the executor cannot run the chunks (see :func:`tmo.parallel.run_chunks`).
    """
    thetas, prob = _as_thetas(mappings, problem)
    _check_options(n_sims, n_threads, seed, index_offset)
    if prob.scenarios and (record_visits or record_positions):
        raise ConfigError(
            "visits and positions are recorded for one volume profile at a time; evaluate "
            "problem.scenario_problem(k) for scenario k"
        )
    sims = thetas.shape[0] * n_sims
    need = recorded_bytes(
        prob, sims, record_visits=record_visits, record_positions=record_positions, record_usage=record_usage
    )
    check_memory(
        f"the recorded {' and '.join(k for k, v in need.items() if v)} of this batch",
        sum(need.values()),
        f"record fewer mappings ({thetas.shape[0]}), simulations ({n_sims} each), robots or steps",
    )
    flags = {
        "record_visits": record_visits,
        "record_positions": record_positions,
        "check_plan": check_plan,
        "record_usage": record_usage,
    }

    def simulate(p: Problem) -> BatchResult:
        """The batch on one volume profile."""
        if executor is not None:
            raw = run_chunks(
                executor,
                p,
                thetas,
                n_sims=n_sims,
                seed=seed,
                index_offset=index_offset,
                n_threads=n_threads,
                flags=flags,
                chunk_size=chunk_size,
            )
        else:
            raw = _core.evaluate_batch(
                p, thetas, n_sims=n_sims, seed=seed, n_threads=n_threads, index_offset=index_offset, **flags
            )
        return BatchResult(**raw, horizon=p.horizon, seed=seed)  # type: ignore[arg-type]

    if not prob.scenarios:
        return simulate(prob)
    combine = objective if isinstance(objective, Objective) else Objective.parse(objective)
    parts = tuple(simulate(prob.scenario_problem(k)) for k in range(len(prob.scenarios)))
    return _combine_scenarios(prob, combine, parts)


_COMBINED = (
    COUNTS
    + METRICS[1:]
    + (
        "dest_recirculated",
        "chute_drops",
        "chute_closed_steps",
        "chute_noise_excess",
        "chute_noise_excess_late",
    )
)


def _check_options(n_sims: int, n_threads: int | None, seed: int, index_offset: int) -> None:
    """Refuses counts below 1 and seeds or offsets outside ``0 .. 2**64 - 1`` (:class:`ConfigError`)."""
    for name, value in (("n_sims", n_sims), ("n_threads", 1 if n_threads is None else n_threads)):
        if value < 1:
            raise ConfigError(f"invalid parameter {name} = {value}: use at least 1")
    for name, value in (("seed", seed), ("index_offset", index_offset)):
        if not 0 <= value < 2**64:
            raise ConfigError(f"invalid parameter {name} = {value}: use an integer in 0 <= {name} < 2**64")


def _combine_scenarios(prob: Problem, objective: Objective, parts: tuple[BatchResult, ...]) -> BatchResult:
    """The results of every scenario (same streams) combined by ``objective`` (see :class:`BatchResult`)."""
    names = tuple(name for name, _, _ in prob.scenarios)
    p = np.array([q for _, q, _ in prob.scenarios], dtype=np.float64)
    x = np.stack([r.throughput for r in parts], axis=1)
    w = objective.weights(x, p)
    combined: dict[str, Any] = {"throughput": (w * x).sum(axis=1)}
    for name in _COMBINED:
        arrays = [getattr(r, name) for r in parts]
        if arrays[0] is None:
            combined[name] = None
            continue
        y = np.stack([np.asarray(a, dtype=np.float64) for a in arrays], axis=1)
        ww = w.reshape(w.shape + (1,) * (y.ndim - w.ndim))
        combined[name] = (ww * y).sum(axis=1)
    return BatchResult(
        **combined,
        horizon=prob.horizon,
        seed=parts[0].seed,
        scenario_names=names,
        scenario_probabilities=p,
        by_scenario=parts,
        objective=str(objective),
    )


def evaluate(
    mapping: Mapping | npt.ArrayLike,
    problem: Problem | None = None,
    *,
    n_sims: int = 5,
    seed: int = 0,
    n_threads: int | None = None,
    **kwargs: Any,
) -> BatchResult:
    """Evaluates a single mapping: :func:`evaluate_batch` with a batch of one (``kwargs`` are its options)."""
    batch: Sequence[Mapping] | npt.ArrayLike = [mapping] if isinstance(mapping, Mapping) else mapping
    return evaluate_batch(batch, problem, n_sims=n_sims, seed=seed, n_threads=n_threads, **kwargs)


def check_positions(floor: Floor, positions: npt.ArrayLike) -> str | None:
    """Checks a recorded run (e.g. ``res.positions[b, s]``) with the plan validator.

    The first row must be conflict-free; each later row must follow from the previous one by moves to equal or
    4-adjacent traversable cells, with no two robots on one cell and no two robots swapping cells.

    Args:
        floor: The floor of the run.
        positions: ``[T + 1, N_a]`` integer cell ids (any integer dtype, e.g. the ``uint32`` arrays that
            :func:`evaluate_batch` records).

    Returns:
        None if the run is valid, else a description of the first violation (step, robots and cells).

    Raises:
        InputError: If ``positions`` is not a 2-D integer array.
    """
    arr = np.asarray(positions)
    if arr.ndim != 2 or not np.issubdtype(arr.dtype, np.integer):
        raise InputError(
            "positions must be a [T + 1, N_a] integer array of cell ids, "
            f"got shape {arr.shape} and dtype {arr.dtype}"
        )
    return _core.check_positions(floor, np.ascontiguousarray(arr, dtype=np.int64))
