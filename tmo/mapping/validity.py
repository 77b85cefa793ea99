"""Validity of a mapping and the volume bounds U_j used by repair.

A mapping ``theta[M]`` is *valid* for a problem with N destinations when every chute in service has a
destination in ``0..N-1``, every disabled chute (:attr:`tmo.Problem.disabled`) has ``-1``
(:data:`NO_DESTINATION`), every pinned chute (:attr:`tmo.Problem.pinned`) has its pin, and every destination
(recirculation, ``N-1``, included) has at least one chute. Repair also keeps each destination within its
volume bound ``U_j = ceil(max(1, delta * M * v_j))``, ``M`` the chutes in service and ``v`` the weights
normalised over all N entries; that bound is checked here only when ``delta`` is given.

Example:
    >>> import numpy as np, tmo
    >>> problem = tmo.Problem(tmo.Floor.small(), 4, 10, 100)
    >>> theta = np.zeros(40, dtype=np.int64); theta[:3] = [1, 2, 7]
    >>> [(v.kind, v.chute, v.destination) for v in violations(theta, problem)]
    [('out_of_range', 2, 7), ('no_chute', None, 3)]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from tmo import _core
from tmo._core import Problem
from tmo.errors import ConfigError, MappingError
from tmo.mapping.core import Mapping

__all__ = [
    "DEFAULT_DELTA",
    "NO_DESTINATION",
    "Violation",
    "ViolationKind",
    "is_valid",
    "violations",
    "volume_bounds",
]

#: The study's slack factor of the volume bounds.
DEFAULT_DELTA = 1.5
#: The mapping entry of a disabled chute: it serves no destination.
NO_DESTINATION = -1

ViolationKind = Literal["length", "out_of_range", "disabled_assigned", "pin_moved", "no_chute", "over_bound"]


@dataclass(frozen=True)
class Violation:
    """One way in which a mapping is not valid.

    Attributes:
        kind: ``"length"`` (wrong number of entries; reported alone), ``"out_of_range"`` (a chute in service
            whose destination is not in ``0..N-1``), ``"disabled_assigned"`` (a disabled chute with a
            destination), ``"pin_moved"`` (a pinned chute with another destination), ``"no_chute"`` (a
            destination has no chute) or ``"over_bound"`` (a destination has more than ``U_j`` chutes; only
            checked when a ``delta`` is given).
        chute: The chute index (``"out_of_range"``, ``"disabled_assigned"``, ``"pin_moved"``), else None.
        destination: The destination (the chute's value for the chute kinds; ``"no_chute"``,
            ``"over_bound"``), else None.
        count: Entries of the mapping (``"length"``) or chutes of the destination (``"no_chute"``: 0,
            ``"over_bound"``), else None.
        bound: The expected number of entries M (``"length"``), the least number of chutes 1 (``"no_chute"``),
            ``U_j`` (``"over_bound"``) or the pin (``"pin_moved"``), else None.
    """

    kind: ViolationKind
    chute: int | None = None
    destination: int | None = None
    count: int | None = None
    bound: int | None = None

    def __str__(self) -> str:
        if self.kind == "length":
            return f"mapping has {self.count} entries but the floor has {self.bound} chutes"
        if self.kind == "out_of_range":
            return f"chute {self.chute} has destination {self.destination}, which is out of range"
        if self.kind == "disabled_assigned":
            return f"chute {self.chute} is disabled but has destination {self.destination} (use -1)"
        if self.kind == "pin_moved":
            return f"chute {self.chute} is pinned to {self.bound} but has destination {self.destination}"
        if self.kind == "no_chute":
            return f"destination {self.destination} has no chute"
        return f"destination {self.destination} has {self.count} chutes, more than its bound U = {self.bound}"


def _check_delta(delta: float) -> float:
    delta = float(delta)
    if not np.isfinite(delta) or delta <= 0:
        raise ConfigError(f"delta must be a finite number > 0 (the study uses 1.5), got {delta}")
    return delta


def volume_bounds(problem: Problem, delta: float = DEFAULT_DELTA) -> npt.NDArray[np.int64]:
    """The volume bounds ``U_j = ceil(max(1, delta * M * v_j))`` of every destination.

    Args:
        problem: The problem (M chutes, weights ``v`` normalised over all N entries).
        delta: Slack factor (> 0; the study's 1.5).

    Returns:
        ``[N]`` int64 bounds, each at least 1.

    Raises:
        ConfigError: If ``delta`` is not a finite number > 0.
    """
    return _core.volume_bounds(problem, _check_delta(delta))


def _as_theta(theta: Mapping | npt.ArrayLike) -> npt.NDArray[np.int64]:
    if isinstance(theta, Mapping):
        return theta.theta
    arr = np.asarray(theta)
    if arr.ndim != 1 or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise MappingError(
            f"a mapping is a 1-D integer array of destinations, got shape {arr.shape} and dtype {arr.dtype}"
        )
    return arr.astype(np.int64, copy=False)


def violations(
    theta: Mapping | npt.ArrayLike, problem: Problem, *, delta: float | None = None
) -> list[Violation]:
    """Every violation of ``theta`` as a structured record (the mapping validator).

    Args:
        theta: ``[M]`` destinations per chute (or a :class:`tmo.Mapping`).
        problem: The problem.
        delta: If given, also report destinations over their volume bound ``U_j`` (see :func:`volume_bounds`).

    Returns:
        An empty list for a valid mapping; else a ``"length"`` record alone, or the ``"out_of_range"`` records
        by chute, then the ``"no_chute"`` and ``"over_bound"`` records by destination.

    Raises:
        MappingError: If ``theta`` is not a 1-D integer array.
        ConfigError: If ``delta`` is not a finite number > 0.
    """
    arr = _as_theta(theta)
    m, n = problem.n_chutes, problem.n_destinations
    bounds = volume_bounds(problem, delta) if delta is not None else None
    if arr.size != m:
        return [Violation("length", count=int(arr.size), bound=m)]
    found: list[Violation] = []
    off = np.zeros(m, dtype=bool)
    off[problem.disabled] = True
    bad = ((arr < 0) | (arr >= n)) & ~off
    pin = np.full(m, NO_DESTINATION, dtype=np.int64)
    for c, d in problem.pinned.items():
        pin[c] = d
    assigned = off & (arr != NO_DESTINATION)
    moved = ~bad & (pin >= 0) & (arr != pin)
    for i in np.flatnonzero(bad | assigned | moved):
        chute, dest = int(i), int(arr[i])
        if bad[i]:
            found.append(Violation("out_of_range", chute=chute, destination=dest))
        elif assigned[i]:
            found.append(Violation("disabled_assigned", chute=chute, destination=dest))
        else:
            found.append(Violation("pin_moved", chute=chute, destination=dest, bound=int(pin[i])))
    counts = np.bincount(arr[~bad & ~off], minlength=n) if m else np.zeros(n, dtype=np.int64)
    for j in range(n):
        c = int(counts[j])
        if c == 0:
            found.append(Violation("no_chute", destination=j, count=0, bound=1))
        elif bounds is not None and c > bounds[j]:
            found.append(Violation("over_bound", destination=j, count=c, bound=int(bounds[j])))
    return found


def is_valid(theta: Mapping | npt.ArrayLike, problem: Problem, *, delta: float | None = None) -> bool:
    """Whether ``theta`` is a valid mapping for ``problem`` (and within the bounds if ``delta`` is given).

    Args:
        theta: ``[M]`` destinations per chute (or a :class:`tmo.Mapping`).
        problem: The problem.
        delta: If given, also require at most ``U_j`` chutes per destination.

    Returns:
        True when :func:`violations` finds nothing.
    """
    return not violations(theta, problem, delta=delta)
