"""Constrained repair: the nearest mapping under operational rules (disabled, pinned chutes, a change budget).

The problem. Given any ``theta[M]`` (entries may be out of range), find ``theta'`` that minimises the Hamming
distance ``|{i : theta'_i != theta_i}|`` subject to

- *disabled* chutes (out of service) have ``theta'_i = NO_DESTINATION = -1`` and count for no destination;
- *pinned* chutes have ``theta'_i = pinned_i`` (and count towards that destination);
- every other (*free*) chute has a destination in ``0..N-1``;
- every destination ``j`` has between 1 and ``U_j`` chutes (``bounds``, each >= 1), pinned ones included;
- optionally, a *change budget*: ``theta'`` differs from ``center`` (the mapping in use today) in at most
  ``K = max_changes`` entries (a disabled chute whose center entry is a destination, or a pinned chute whose
  center entry is not its pin, is a change).

Without the budget this is a transportation problem (totally unimodular); the single budget row makes it
NP-hard in general (center ``[0, 1]``, theta ``[1, 0]``, ``U = [1, 1]``, ``K = 1``: LP optimum 1, integer
optimum 2). It is solved exactly as a small MILP with HiGHS (``scipy.optimize.milp``).

The formulation. Disabled and pinned chutes are fixed; only the free chutes are decided. Each free chute ``i``
has a *stay* value ``s_i`` (``center_i`` when there is a budget and ``center_i`` is in range; without a
budget ``s_i = t_i``) and a *target* ``t_i`` (``theta_i`` when in range), either of which may be absent. A
free chute has three kinds of choice: stay at ``s_i`` (distance ``[t_i != s_i]``, budget 0), take ``t_i`` when
``t_i != s_i`` (distance 0, budget 1), or *move* to any destination (distance 1, budget 1). Free chutes with
the same ``(s, t)`` form a class ``c`` of ``n_c`` chutes, and the model has one integer per choice and class,
not per chute: ``x_c`` stay, ``y_c`` take ``t`` (``x_c + y_c <= n_c``), and a pool of ``z_j`` movers arriving
at each destination ``j`` with ``sum_j z_j = sum_c (n_c - x_c - y_c)``. With ``p_j`` pinned chutes at
``j``, the bounds read ``max(0, 1 - p_j) <= sum_{s_c = j} x_c + sum_{t_c = j} y_c + z_j <= U_j - p_j``, the
budget ``sum_c (n_c - x_c) <= K - (changes of the fixed chutes)``, and the objective maximises the chutes
left at theta, ``sum_{s_c = t_c} x_c + sum_c y_c``.

The group. A destination ``j`` that no class other than ``(j, j)`` names (with a budget: each free chute
whose center or theta entry is ``j`` has both; without one: every destination) has just ``x_jj`` and
``z_j``. All such destinations are merged into one group with two integers: ``A = sum_j (n_jj - x_jj)``
chutes leaving and ``Z = sum_j z_j`` movers arriving. Each destination's feasible ``(a_j, z_j)`` is a polygon
with edges normal to ``a``, ``z`` or ``z - a``; so is their Minkowski sum, which is therefore given exactly
by the sums of the destinations' tight bounds on ``A``, ``Z`` and ``Z - A``, and its integer points split
into integer ``(a_j, z_j)`` (the system is totally unimodular; :func:`_split_group` splits them greedily).
The model thus has about two integers per destination that theta and the center disagree on, whatever M
and N (a few dozen on the study's setups, where the full model has ``2N``). With no such destination the
optimum is in closed form (the fewest ``A``) and no solver is called (so scipy is only needed with a
budget); otherwise the LP relaxation is
solved first and, when its optimum is integral (the usual case), it is the MILP's optimum; else HiGHS's
branch and bound solves the MILP to a zero gap.

Two shortcuts give the same mappings faster. When every free chute's center entry is a destination and the
center meets the bounds (today's mapping is valid), no point of the model is nearer to theta than the
center's distance minus the budget ``B`` left to the free chutes, and the points at that distance are sets of
exactly ``B`` takes (chutes moved from their center entry to their theta entry). They are enumerated while
few: when exactly one set meets the bounds, it is the unique optimum, which the MILP would return too, and no
solver is called. When several sets tie, the solver decides, as it always has. And a :class:`Repairer`
(which a search uses for all its candidates) remembers each model's solution, so a candidate whose model was
met before is not solved again.

Why it is exact. Every mapping meeting the rules gives a model point of the same distance and budget
(count, per class, the chutes at ``s``, at ``t`` and elsewhere, and where the latter land; per group
destination, the chutes leaving and arriving). Conversely, any model point is turned into a mapping
(deterministically: the group's ``A`` and ``Z`` are split per destination; per class in ascending chute
index the first ``x_c`` stay, the next ``y_c`` take ``t``; the movers, in ascending chute index, take the
pool's destinations in ascending order) whose destination counts are exactly the model's, hence within the
bounds. A mover that happens to land on its own ``t_i`` or ``s_i`` only lowers the distance or the budget
used, so the mapping is at least as good as the point. The two optima are therefore equal, and the mapping
built from an optimal point is optimal (and is checked to have exactly the model's distance).

:func:`least_changes` (the fewest changes from the center that the pinned and disabled chutes and the
bounds force) has a closed form, and the budget is checked against it first, so a model that reaches the
solver is always feasible.

Example:
    >>> import numpy as np
    >>> rules = Rules.build(2, center=[0, 1], max_changes=1)
    >>> constrained_repair(np.array([1, 0]), 2, [1, 1], rules).tolist()  # theta is 2 changes from center
    [0, 1]
"""

from __future__ import annotations

import operator
from collections.abc import Iterable
from collections.abc import Mapping as MappingABC
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo.errors import ConfigError, InternalError, MappingError
from tmo.mapping.constrained_model import SolutionCache, solve

__all__ = [
    "NO_DESTINATION",
    "Repairer",
    "Rules",
    "changes",
    "constrained_repair",
    "constrained_repair_batch",
    "least_changes",
    "satisfies",
]

#: The entry of a disabled chute.
NO_DESTINATION: int = -1

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def _int_vector(value: Any, name: str) -> IntArray:
    arr = np.asarray(value)
    if arr.ndim != 1 or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise ConfigError(f"{name} must be a 1-D integer array, got shape {arr.shape} and dtype {arr.dtype}")
    out = arr.astype(np.int64, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Rules:
    """The operational rules of a constrained repair, other than the volume bounds.

    The arrays are stored as read-only copies (int64, or bool for ``disabled``); rules compare by identity.

    Attributes:
        disabled: ``[M]`` bool: chutes out of service (their entry must be :data:`NO_DESTINATION`).
        pinned: ``[M]`` int: ``pinned[i] >= 0`` fixes chute ``i`` to that destination; -1 = not pinned.
        center: ``[M]`` the mapping in use today (any values), or None. Needed by ``max_changes`` and
            :func:`least_changes`.
        max_changes: At most this many entries may differ from ``center`` (None = no budget).

    Raises:
        ConfigError: If the arrays are not 1-D of one length M, ``disabled`` is not boolean (or 0/1),
            ``pinned`` has entries below -1, a chute is both pinned and disabled, or ``max_changes`` is
            negative or given without ``center``.
    """

    disabled: BoolArray
    pinned: IntArray
    center: IntArray | None = None
    max_changes: int | None = None

    def __post_init__(self) -> None:
        raw = np.asarray(self.disabled)
        if raw.ndim != 1 or not (
            raw.dtype == np.bool_
            or raw.size == 0
            or (np.issubdtype(raw.dtype, np.integer) and np.isin(raw, (0, 1)).all())
        ):
            raise ConfigError(
                f"rules.disabled must be a 1-D boolean array [M], got shape {raw.shape} and dtype {raw.dtype}"
            )
        disabled = raw.astype(np.bool_, copy=True)
        disabled.setflags(write=False)
        pinned = _int_vector(self.pinned, "rules.pinned")
        m = disabled.size
        if pinned.size != m:
            raise ConfigError(
                f"rules.pinned has {pinned.size} entries but rules.disabled has {m}; give one entry per chute"
            )
        if (pinned < -1).any():
            i = int(np.flatnonzero(pinned < -1)[0])
            raise ConfigError(
                f"rules.pinned[{i}] = {int(pinned[i])}: use a destination >= 0 to pin a chute, -1 for none"
            )
        both = np.flatnonzero(disabled & (pinned >= 0))
        if both.size:
            listed = ", ".join(str(int(i)) for i in both[:8]) + (" ..." if both.size > 8 else "")
            raise ConfigError(
                f"chute(s) {listed} are both pinned and disabled; a disabled chute serves no destination, so "
                "unpin it or enable it"
            )
        center = None
        if self.center is not None:
            center = _int_vector(self.center, "rules.center")
            if center.size != m:
                raise ConfigError(
                    f"rules.center has {center.size} entries but the rules cover {m} chutes; give the "
                    "current mapping of every chute (-1 for a disabled one)"
                )
        k = self.max_changes
        if k is not None:
            if isinstance(k, bool):
                raise ConfigError(f"rules.max_changes must be an integer >= 0 or None, got {k!r}")
            try:
                k = operator.index(k)
            except TypeError:
                raise ConfigError(f"rules.max_changes must be an integer >= 0 or None, got {k!r}") from None
            if k < 0:
                raise ConfigError(f"rules.max_changes must be >= 0, got {k}")
            if center is None:
                raise ConfigError(
                    "rules.max_changes needs rules.center: the budget counts changes from the current mapping"
                )
        object.__setattr__(self, "disabled", disabled)
        object.__setattr__(self, "pinned", pinned)
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "max_changes", k)

    @classmethod
    def build(
        cls,
        n_chutes: int,
        *,
        disabled: Iterable[int] = (),
        pinned: MappingABC[int, int] | None = None,
        center: npt.ArrayLike | None = None,
        max_changes: int | None = None,
    ) -> Rules:
        """Rules from chute indices rather than masks.

        Args:
            n_chutes: M.
            disabled: Indices of the disabled chutes.
            pinned: ``{chute: destination}`` of the pinned chutes.
            center: ``[M]`` the mapping in use today, or None.
            max_changes: The change budget (needs ``center``), or None.

        Returns:
            The rules.

        Raises:
            ConfigError: If an index is outside ``0..M-1`` or the rules are inconsistent (see :class:`Rules`).
        """
        m = operator.index(n_chutes)
        mask = np.zeros(m, dtype=np.bool_)
        pins = np.full(m, -1, dtype=np.int64)
        for i in disabled:
            if not 0 <= i < m:
                raise ConfigError(f"disabled chute {i} is not in 0..{m - 1}")
            mask[i] = True
        for i, j in (pinned or {}).items():
            if not 0 <= i < m:
                raise ConfigError(f"pinned chute {i} is not in 0..{m - 1}")
            pins[i] = j
        return cls(mask, pins, None if center is None else np.asarray(center), max_changes)

    @property
    def n_chutes(self) -> int:
        """M, the number of chutes the rules cover."""
        return int(self.disabled.size)


# --- checks -------------------------------------------------------------------------------------------------


def _check_bounds(n_destinations: int, bounds: npt.ArrayLike) -> tuple[int, IntArray]:
    n = operator.index(n_destinations)
    if n < 1:
        raise ConfigError(f"n_destinations must be >= 1, got {n}")
    arr = np.asarray(bounds)
    if arr.ndim != 1 or arr.size != n or not np.issubdtype(arr.dtype, np.integer):
        raise ConfigError(
            f"bounds must be an integer array of the {n} destinations' bounds U_j, got shape {arr.shape} and "
            f"dtype {arr.dtype}"
        )
    u = arr.astype(np.int64)
    if (u < 1).any():
        j = int(np.flatnonzero(u < 1)[0])
        raise ConfigError(
            f"bounds must all be >= 1 (each destination needs a chute), got U_{j} = {int(u[j])}"
        )
    return n, u


def _check_pins(rules: Rules, n: int) -> None:
    bad = np.flatnonzero(rules.pinned >= n)
    if bad.size:
        i = int(bad[0])
        raise ConfigError(
            f"chute {i} is pinned to destination {int(rules.pinned[i])}, out of range: use 0 to {n - 1} "
            f"(N = {n})"
        )


def _pin_counts(rules: Rules, n: int) -> IntArray:
    pins = rules.pinned[rules.pinned >= 0]
    return np.bincount(pins, minlength=n).astype(np.int64)


def _check_feasible(rules: Rules, n: int, u: IntArray) -> tuple[IntArray, IntArray]:
    """Checks that disabled, pinned and bounds admit a mapping; returns the free chutes' ``(lo, hi)``."""
    _check_pins(rules, n)
    p = _pin_counts(rules, n)
    over = np.flatnonzero(p > u)
    if over.size:
        j = int(over[0])
        raise ConfigError(
            f"destination {j} has {int(p[j])} pinned chutes but its bound U_{j} is {int(u[j])}; unpin "
            f"{int(p[j] - u[j])} of them or raise the bound (delta)"
        )
    enabled = int(rules.n_chutes - rules.disabled.sum())
    if enabled < n:
        raise ConfigError(
            f"the rules are infeasible: {enabled} enabled chutes cannot give each of the {n} destinations a "
            "chute; enable chutes or use fewer destinations"
        )
    free = enabled - int(p.sum())
    lo = (p == 0).astype(np.int64)
    hi = u - p
    unserved = int(lo.sum())
    if free < unserved:
        raise ConfigError(
            f"the rules are infeasible: {unserved} destinations have no pinned chute but only {free} enabled "
            "chutes are not pinned; unpin chutes (several pins share a destination) or enable chutes"
        )
    total = int(u.sum())
    if enabled > total:
        raise ConfigError(
            f"the rules are infeasible: the {enabled} enabled chutes exceed the sum of the bounds U_j "
            f"({total}); raise delta or disable chutes"
        )
    return lo, hi


def _theta_vector(theta: npt.ArrayLike, m: int) -> IntArray:
    arr = np.asarray(theta)
    if arr.ndim != 1 or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise MappingError(
            f"a mapping is a 1-D integer array of destinations, got shape {arr.shape} and dtype {arr.dtype}"
        )
    if arr.size != m:
        raise MappingError(
            f"the mapping has {arr.size} entries but the rules cover {m} chutes; give one destination "
            "per chute"
        )
    return arr.astype(np.int64)


def _fixed(rules: Rules) -> IntArray:
    """The entries of the fixed chutes (-1 for disabled, the pin for pinned); free chutes get -1 too."""
    out = rules.pinned.copy()
    out[rules.disabled] = NO_DESTINATION
    return out


def _free(rules: Rules) -> BoolArray:
    return np.asarray(~rules.disabled & (rules.pinned < 0), dtype=np.bool_)


def _meets(theta: IntArray, n: int, u: IntArray, rules: Rules) -> bool:
    """:func:`satisfies` for checked inputs."""
    disabled = rules.disabled
    if (theta[disabled] != NO_DESTINATION).any():
        return False
    pinned = rules.pinned >= 0
    if (theta[pinned] != rules.pinned[pinned]).any():
        return False
    enabled = theta[~disabled]
    if ((enabled < 0) | (enabled >= n)).any():
        return False
    counts = np.bincount(enabled, minlength=n)
    if (counts < 1).any() or (counts > u).any():
        return False
    return not (
        rules.max_changes is not None
        and rules.center is not None
        and changes(theta, rules.center) > rules.max_changes
    )


# --- public functions ---------------------------------------------------------------------------------------


def changes(a: npt.ArrayLike, b: npt.ArrayLike) -> int:
    """The Hamming distance of two mappings: the entries where they differ.

    Args:
        a: ``[M]`` integer array.
        b: ``[M]`` integer array.

    Returns:
        ``|{i : a_i != b_i}|``.

    Raises:
        MappingError: If the arrays are not 1-D of the same length.
    """
    x, y = np.asarray(a), np.asarray(b)
    if x.ndim != 1 or x.shape != y.shape:
        raise MappingError(
            f"changes compares two 1-D arrays of one length, got shapes {x.shape} and {y.shape}"
        )
    return int(np.count_nonzero(x != y))


def satisfies(theta: npt.ArrayLike, n_destinations: int, bounds: npt.ArrayLike, rules: Rules) -> bool:
    """Whether ``theta`` meets every rule and bound.

    That is: disabled chutes are :data:`NO_DESTINATION`, pinned chutes have their pin, every other chute a
    destination in ``0..N-1``, every destination between 1 and ``U_j`` chutes, and, with a budget, at most
    ``max_changes`` entries differ from ``center``.

    Args:
        theta: ``[M]`` integer array.
        n_destinations: N.
        bounds: ``[N]`` the bounds ``U_j`` (each >= 1).
        rules: The rules.

    Returns:
        True if ``theta`` meets them all (False for a mapping of the wrong length).

    Raises:
        MappingError: If ``theta`` is not a 1-D integer array.
        ConfigError: If ``bounds`` is not ``[N]`` integers >= 1 or a pin is out of range.
    """
    n, u = _check_bounds(n_destinations, bounds)
    _check_pins(rules, n)
    arr = np.asarray(theta)
    if arr.ndim != 1 or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise MappingError(
            f"a mapping is a 1-D integer array of destinations, got shape {arr.shape} and dtype {arr.dtype}"
        )
    if arr.size != rules.n_chutes:
        return False
    return _meets(arr.astype(np.int64), n, u, rules)


def least_changes(n_destinations: int, bounds: npt.ArrayLike, rules: Rules) -> int:
    """The fewest changes from ``rules.center`` to any mapping that meets the pins, disabled chutes, bounds.

    ``max_changes`` is ignored: a budget below this number cannot be met. In closed form: the fixed chutes
    whose center entry is not theirs, plus ``max(E, D)`` over the free chutes, where ``E`` counts free chutes
    that must change (center out of range, or beyond what their destination still has room for) and ``D`` the
    chutes that destinations without enough free chutes (and no pin) are missing.

    Args:
        n_destinations: N.
        bounds: ``[N]`` the bounds ``U_j`` (each >= 1).
        rules: The rules; ``rules.center`` must be given.

    Returns:
        The fewest entries any feasible mapping differs from ``rules.center`` in.

    Raises:
        ConfigError: If ``rules.center`` is None, ``bounds`` is bad, a pin is out of range, or the rules admit
            no mapping at all.
    """
    if rules.center is None:
        raise ConfigError("least_changes counts changes from the current mapping: give rules.center")
    n, u = _check_bounds(n_destinations, bounds)
    lo, hi = _check_feasible(rules, n, u)
    return _least_changes(rules.center, n, lo, hi, rules)


def _least_changes(center: IntArray, n: int, lo: IntArray, hi: IntArray, rules: Rules) -> int:
    free = _free(rules)
    fixed = ~free
    fixed_cost = int(np.count_nonzero(center[fixed] != _fixed(rules)[fixed]))
    c = center[free]
    ok = (c >= 0) & (c < n)
    counts = np.bincount(c[ok], minlength=n)
    must = int(np.count_nonzero(~ok)) + int(np.maximum(counts - hi, 0).sum())
    missing = int(np.maximum(lo - counts, 0).sum())
    return fixed_cost + max(must, missing)


def constrained_repair(
    theta: npt.ArrayLike, n_destinations: int, bounds: npt.ArrayLike, rules: Rules
) -> IntArray:
    """The mapping nearest to ``theta`` (fewest changed entries) that meets the rules and bounds.

    Exact (see the module docstring); deterministic for a given input. A ``theta`` that already meets
    everything is returned unchanged (as a copy). To repair many mappings under the same rules, a
    :class:`Repairer` checks the rules once and reuses its solutions.

    Args:
        theta: ``[M]`` integer destinations per chute (any values; out-of-range entries count as changed).
        n_destinations: N.
        bounds: ``[N]`` the bounds ``U_j`` (each >= 1), e.g. :func:`tmo.mapping.volume_bounds`.
        rules: The disabled and pinned chutes and the optional change budget.

    Returns:
        ``[M]`` int64: -1 on the disabled chutes, the pins on the pinned ones, and a destination on every
        other chute, every destination with 1 to ``U_j`` chutes, within ``max_changes`` of ``center``, and
        with the fewest entries different from ``theta``.

    Raises:
        MappingError: If ``theta`` is not a 1-D integer array of M entries.
        ConfigError: If ``bounds`` is bad, a pin is out of range, the rules admit no mapping (too few or too
            many enabled chutes, too many pins on a destination), or ``max_changes`` is below
            :func:`least_changes`.
        MissingExtraError: If scipy is needed and not installed (only with a budget, when ``theta`` must
            change and differs from ``center`` on a free chute).
        InternalError: If the solver fails on the (always feasible) model.
    """
    return Repairer(n_destinations, bounds, rules).repair(theta)


def constrained_repair_batch(
    thetas: npt.ArrayLike, n_destinations: int, bounds: npt.ArrayLike, rules: Rules
) -> IntArray:
    """:func:`constrained_repair` of every row of ``thetas``.

    Args:
        thetas: ``[B, M]`` integer array.
        n_destinations: N.
        bounds: ``[N]`` the bounds ``U_j``.
        rules: The rules, shared by every row.

    Returns:
        ``[B, M]`` int64: row ``b`` is ``constrained_repair(thetas[b], ...)``.

    Raises:
        MappingError: If ``thetas`` is not a 2-D integer array of M columns.
        ConfigError: As :func:`constrained_repair`.
        MissingExtraError: As :func:`constrained_repair`.
        InternalError: If the solver fails on the (always feasible) model.
    """
    return Repairer(n_destinations, bounds, rules).repair_batch(thetas)


class Repairer:
    """:func:`constrained_repair` under fixed rules and bounds, for many mappings.

    The rules, the bounds and the budget are checked once, at construction, and the solutions of the class
    model are remembered (:class:`tmo.mapping.constrained_model.SolutionCache`, in ``cache``): a search
    repairs thousands of candidates a few chutes away from today's mapping, and many of them give a model
    already solved. Every result is the one :func:`constrained_repair` gives.

    Args:
        n_destinations: N.
        bounds: ``[N]`` the bounds ``U_j`` (each >= 1).
        rules: The disabled and pinned chutes and the optional change budget.
        cache_size: Most class models remembered.

    Raises:
        ConfigError: As :func:`constrained_repair`, for bad bounds or rules that admit no mapping.

    Example:
        >>> import numpy as np
        >>> repairer = Repairer(2, [1, 1], Rules.build(2, center=[0, 1], max_changes=1))
        >>> repairer.repair_batch(np.array([[1, 0], [1, 1]])).tolist()
        [[0, 1], [0, 1]]
    """

    def __init__(
        self, n_destinations: int, bounds: npt.ArrayLike, rules: Rules, *, cache_size: int = 4096
    ) -> None:
        self.n, self.bounds = _check_bounds(n_destinations, bounds)
        self.lo, self.hi = _check_feasible(rules, self.n, self.bounds)
        self.budget = _check_budget(rules, self.n, self.lo, self.hi)
        self.rules = rules
        self._free = np.flatnonzero(_free(rules))
        self._template = _fixed(rules)
        self._stay: IntArray | None = None
        if self.budget is not None and rules.center is not None:
            c = rules.center[self._free]
            self._stay = np.where((c >= 0) & (c < self.n), c, -1)
        self.cache = SolutionCache(cache_size)

    def repair(self, theta: npt.ArrayLike) -> IntArray:
        """:func:`constrained_repair` of ``theta`` under these rules (raising as it does)."""
        return self._repair_one(_theta_vector(theta, self.rules.n_chutes))

    def repair_batch(self, thetas: npt.ArrayLike) -> IntArray:
        """:func:`constrained_repair_batch` of ``thetas`` under these rules (raising as it does)."""
        arr = np.asarray(thetas)
        m = self.rules.n_chutes
        if arr.ndim != 2 or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
            raise MappingError(
                f"constrained_repair_batch takes an integer array [B, M], got shape {arr.shape} and dtype "
                f"{arr.dtype}"
            )
        if arr.shape[1] != m:
            raise MappingError(
                f"the mappings have {arr.shape[1]} entries but the rules cover {m} chutes; give one "
                "destination per chute"
            )
        batch = arr.astype(np.int64)
        out = np.empty_like(batch)
        for b in range(batch.shape[0]):
            out[b] = self._repair_one(batch[b])
        return out

    def _repair_one(self, theta: IntArray) -> IntArray:
        n, u, rules = self.n, self.bounds, self.rules
        if _meets(theta, n, u, rules):
            return theta.copy()
        t = theta[self._free]
        t = np.where((t >= 0) & (t < n), t, -1)
        out = self._template.copy()
        out[self._free] = solve(
            t if self._stay is None else self._stay, t, n, self.lo, self.hi, self.budget, self.cache
        )
        if not _meets(out, n, u, rules):
            raise InternalError("constrained repair built a mapping that breaks the rules; please report it")
        return out


# --- the model ----------------------------------------------------------------------------------------------


def _check_budget(rules: Rules, n: int, lo: IntArray, hi: IntArray) -> int | None:
    """The budget left for the free chutes, or None without a budget; checks it is reachable."""
    if rules.max_changes is None or rules.center is None:
        return None
    k = rules.max_changes
    least = _least_changes(rules.center, n, lo, hi, rules)
    if k < least:
        raise ConfigError(
            f"max_changes = {k} is below the {least} changes from the current mapping that "
            "the pinned and disabled chutes and the volume bounds force; allow at least "
            f"{least} changes"
        )
    free = _free(rules)
    fixed = ~free
    return k - int(np.count_nonzero(rules.center[fixed] != _fixed(rules)[fixed]))
