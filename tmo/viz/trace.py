"""One simulation traced step by step for replays: positions, tasks, what robots carry, chute states.

:func:`trace` runs simulation 0 of mapping 0 under ``seed`` (the run of
``tmo.evaluate_batch([mapping], n_sims=1, seed=seed)``) through the core's traced loop, which records every
task and every chute's open or closed state besides the positions; a core test checks that it is the
simulator's run, bit for bit. Rows: row 0 is the start, row ``t + 1`` the state after step ``t``.

Example:
    >>> import tmo
    >>> from tmo.viz.trace import trace
    >>> problem = tmo.Problem(tmo.Floor.small(), 6, 20, 100)
    >>> tr = trace(tmo.mapping.min_dist(problem), horizon=30)
    >>> tr.positions.shape, tr.chute_open.shape
    ((31, 20), (31, 40))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from tmo import _core
from tmo._core import Problem
from tmo.evaluate import check_memory
from tmo.mapping import Mapping

__all__ = ["Trace", "trace", "trace_bytes"]

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Trace:
    """A traced simulation (see the module documentation for rows).

    Attributes:
        mapping: The mapping simulated (its problem has the traced horizon).
        seed: Master seed.
        positions: ``[T + 1, N_a]`` robot cells.
        chute_open: ``[T + 1, M]`` whether each chute is open.
        carrying: ``[T + 1, N_a]`` the destination each robot carries (-1: none, heading to a workstation).
        task_robot: ``[K]`` robot of each task, in the order the tasks were given.
        task_dest: ``[K]`` destination of a drop task, -1 for a pick-up.
        task_chute: ``[K]`` chute of a drop task, -1 for a pick-up.
        task_goal: ``[K]`` goal cell.
        task_assigned: ``[K]`` row at which the task was given.
        task_finished: ``[K]`` row at which its robot reached the goal, -1 if not by T.
        counts: The run's counts (``pickups``, ``sorted``, ``recirculated``, ``closures``,
            ``closed_chute_steps``), as :func:`tmo.evaluate_batch` gives them.
        throughput: (pickups + sorted) / T, the study's objective in tasks per timestep.
    """

    mapping: Mapping
    seed: int
    positions: npt.NDArray[np.uint32] = field(repr=False)
    chute_open: npt.NDArray[np.bool_] = field(repr=False)
    carrying: IntArray = field(repr=False)
    task_robot: IntArray = field(repr=False)
    task_dest: IntArray = field(repr=False)
    task_chute: IntArray = field(repr=False)
    task_goal: IntArray = field(repr=False)
    task_assigned: IntArray = field(repr=False)
    task_finished: IntArray = field(repr=False)
    counts: dict[str, int]
    throughput: float

    @property
    def horizon(self) -> int:
        """T, the steps traced."""
        return int(self.positions.shape[0]) - 1

    def counted(self) -> npt.NDArray[np.bool_]:
        """``[K]`` whether each finished task counts towards throughput (pick-ups and sorted drops)."""
        recirc = self.mapping.problem.n_destinations - 1
        theta = np.asarray(self.mapping.theta, dtype=np.int64)
        is_drop = self.task_chute >= 0
        into_recirc = np.zeros(self.task_chute.shape, dtype=bool)
        into_recirc[is_drop] = theta[self.task_chute[is_drop]] == recirc
        return np.asarray((self.task_finished >= 0) & ~into_recirc, dtype=np.bool_)

    def finished_by_row(self) -> IntArray:
        """``[T + 1]`` tasks counted towards throughput that were finished by each row (cumulative)."""
        done = self.task_finished[self.counted()]
        per_row = np.bincount(done, minlength=self.horizon + 1)
        return np.asarray(np.cumsum(per_row), dtype=np.int64)

    def running_throughput(self) -> npt.NDArray[np.float64]:
        """``[T + 1]`` tasks per timestep so far (row 0: 0); the last entry is :attr:`throughput`."""
        done = self.finished_by_row().astype(np.float64)
        steps = np.arange(self.horizon + 1, dtype=np.float64)
        return np.divide(done, steps, out=np.zeros_like(done), where=steps > 0)


def trace_bytes(problem: Problem) -> int:
    """The bytes a trace of ``problem`` holds in its rows, computed before anything is simulated.

    Per row: every robot's position (uint32) and carried destination (int64), and every chute's state (bool).
    The tasks (six int64 each, far fewer than robots times steps) are not counted.
    """
    return (problem.horizon + 1) * (12 * problem.n_agents + problem.n_chutes)


def trace(mapping: Mapping, *, horizon: int | None = None, seed: int = 0) -> Trace:
    """Simulates a mapping once and records its :class:`Trace`.

    Args:
        mapping: The mapping (its problem gives the floor, robots and horizon).
        horizon: Another horizon T (default: the problem's).
        seed: Master seed (the run is simulation 0 of mapping 0 under this seed).

    Returns:
        The trace.

    Raises:
        ConfigError: If the trace's rows would exceed tmo's memory budget
            (:func:`tmo.evaluate.memory_budget`; refused before anything is simulated, with the MiB needed and
            allowed), or ``(T + 1) x max(N_a, M)`` is too large to keep.
    """
    if horizon is not None:
        mapping = Mapping(mapping.theta, mapping.problem.replace(horizon=horizon))
    problem = mapping.problem
    check_memory(
        f"a trace of {problem.horizon} steps of {problem.n_agents} robots and {problem.n_chutes} chutes",
        trace_bytes(problem),
        "trace a shorter horizon (--horizon)",
    )
    raw = _core.trace_simulation(mapping.problem, np.asarray(mapping.theta, dtype=np.int64), seed=seed)
    counts = {k: int(raw[k]) for k in ("pickups", "sorted", "recirculated", "closures", "closed_chute_steps")}
    return Trace(
        mapping=mapping,
        seed=seed,
        positions=raw["positions"],
        chute_open=raw["chute_open"],
        carrying=raw["carrying"],
        task_robot=raw["task_robot"],
        task_dest=raw["task_dest"],
        task_chute=raw["task_chute"],
        task_goal=raw["task_goal"],
        task_assigned=raw["task_assigned"],
        task_finished=raw["task_finished"],
        counts=counts,
        throughput=float(raw["throughput"]),
    )
