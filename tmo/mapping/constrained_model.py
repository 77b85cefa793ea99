"""The integer program behind :mod:`tmo.mapping.constrained`: the class model, its solution and its split.

:func:`solve` gives the free chutes' destinations from their stay values ``s`` and targets ``t``
(:mod:`tmo.mapping.constrained` explains the formulation and why it is exact): a closed form when no
destination is touched by a change; else, when the model's optimum is certainly unique and made of takes only
(:func:`_unique_takes`), that point without a solver; else the LP relaxation, and HiGHS branch and bound
when that is fractional (:mod:`tmo.mapping.constrained_highs`). A :class:`SolutionCache` remembers the model
points found, so that a model met again (a search draws many candidates with the same classes) needs no new
solve.
"""

from __future__ import annotations

import itertools
import math
import threading
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo.errors import InternalError
from tmo.extras import require
from tmo.mapping import constrained_highs

__all__ = ["SolutionCache", "solve"]

#: The entry of a disabled chute (as :data:`tmo.mapping.constrained.NO_DESTINATION`).
NO_DESTINATION = -1
#: :func:`_unique_takes` gives up (and the solver decides) above this many candidate sets of takes.
MAX_TAKE_SETS = 4096

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class _Point:
    """An optimal point of the class model, aligned with its explicit classes and touched destinations.

    ``stay`` and ``take`` have one entry per explicit class (0 where the class has no such choice), ``z`` one
    per touched destination; ``total_a`` and ``total_z`` are the group's A and Z, ``distance`` the optimum.
    """

    stay: IntArray
    take: IntArray
    z: IntArray
    total_a: int
    total_z: int
    distance: int


class SolutionCache:
    """Model points by model: a model met again is not solved again.

    The key is the whole model (its classes and their sizes, the destinations' bounds and the budget), and
    each model's point is the one the first solve gave, so the mapping of a candidate does not depend on what
    was solved before it. The oldest entries go first once ``capacity`` is reached. Safe to share between
    threads.

    Args:
        capacity: Most models kept (>= 1).
    """

    def __init__(self, capacity: int = 4096) -> None:
        self.capacity = max(1, int(capacity))
        self._points: dict[bytes, _Point] = {}
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._points)

    def get(self, key: bytes) -> _Point | None:
        """The point stored for ``key``, or None."""
        return self._points.get(key)

    def put(self, key: bytes, point: _Point) -> None:
        """Stores ``point`` for ``key`` (dropping the oldest entry when full)."""
        with self._lock:
            if key not in self._points and len(self._points) >= self.capacity:
                del self._points[next(iter(self._points))]
            self._points[key] = point

    def __getstate__(self) -> dict[str, Any]:
        return {"capacity": self.capacity}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.capacity = state["capacity"]
        self._points = {}
        self._lock = threading.Lock()


def _model_key(
    keys: IntArray, sizes: IntArray, n: int, lo: IntArray, hi: IntArray, budget: int | None
) -> bytes:
    head = np.array([n, -1 if budget is None else budget, keys.size], dtype=np.int64)
    return b"".join(a.tobytes() for a in (head, keys, sizes, lo, hi))


def solve(
    s: IntArray,
    t: IntArray,
    n: int,
    lo: IntArray,
    hi: IntArray,
    budget: int | None,
    cache: SolutionCache | None = None,
) -> IntArray:
    """Destinations of the free chutes (stay values ``s``, targets ``t``, -1 = none) from the class model.

    Args:
        s: ``[F]`` stay value of each free chute (ascending chute index), -1 = none.
        t: ``[F]`` target (in-range theta) of each free chute, -1 = none.
        n: N.
        lo: ``[N]`` least free chutes per destination.
        hi: ``[N]`` most free chutes per destination.
        budget: Most free chutes that may leave their stay value, or None.
        cache: Where model points are remembered and looked up, or None.

    Returns:
        ``[F]`` destinations.
    """
    # classes of equal (s, t), in ascending key order; `inverse` maps each free chute to its class
    keys, inverse, sizes = np.unique((s + 1) * (n + 1) + (t + 1), return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    cs, ct = keys // (n + 1) - 1, keys % (n + 1) - 1
    mixed = cs != ct
    touched = np.zeros(n, dtype=np.bool_)
    touched[cs[mixed & (cs >= 0)]] = True
    touched[ct[mixed & (ct >= 0)]] = True
    diag = ~mixed & (cs >= 0)
    grouped = diag & ~touched[np.maximum(cs, 0)]  # the (j, j) class of an untouched destination
    lost = ~mixed & (cs < 0)  # (none, none): always moves
    explicit = ~grouped & ~lost
    group = np.flatnonzero(~touched)
    n_at = np.zeros(n, dtype=np.int64)
    n_at[cs[diag]] = sizes[diag]
    g_n, g_lo, g_hi = n_at[group], lo[group], hi[group]
    r0 = int(sizes[lost].sum())
    stay = np.zeros(keys.size, dtype=np.int64)  # chutes of each class left at s
    take = np.zeros(keys.size, dtype=np.int64)  # chutes of each class moved to t
    z_all = np.zeros(n, dtype=np.int64)
    # the untouched destinations as one group: A chutes leave them, Z movers arrive (see _split_group)
    a_lo, a_hi = int(np.maximum(g_n - g_hi, 0).sum()), int(g_n.sum())
    z_lo, z_hi = int(np.maximum(g_lo - g_n, 0).sum()), int(g_hi.sum())
    d_lo, d_hi = int((g_lo - g_n).sum()), int((g_hi - g_n).sum())
    if not explicit.any():
        total_a, total_z, distance = _group_only(r0, (a_lo, a_hi, z_lo, z_hi, d_lo, d_hi), budget)
    else:
        key = _model_key(keys, sizes, n, lo, hi, budget) if cache is not None else b""
        point = cache.get(key) if cache is not None else None
        if point is None:
            point = _unique_takes(cs, ct, sizes, explicit, touched, lo, hi, budget)
            if point is None:
                point = _solve_milp(
                    cs, ct, sizes, explicit, touched, lo, hi, budget, r0, (a_lo, a_hi, z_lo, z_hi, d_lo, d_hi)
                )
            if cache is not None:
                cache.put(key, point)
        ex = np.flatnonzero(explicit)
        stay[ex], take[ex] = point.stay, point.take
        z_all[touched] = point.z
        total_a, total_z, distance = point.total_a, point.total_z, point.distance
    a_g, z_g = _split_group(total_a, total_z, g_n, g_lo, g_hi)
    z_all[group] = z_g
    stay[grouped] = n_at[cs[grouped]] - a_g[np.searchsorted(group, cs[grouped])]

    out = _disaggregate(inverse, sizes, cs, ct, stay, take, z_all)
    # the mapping is never worse than its model point, and not better than the model's optimum
    if int(np.count_nonzero(out != t)) != distance:
        raise InternalError("the constrained repair's mapping and model disagree; please report it")
    return out


def _unique_takes(
    cs: IntArray,
    ct: IntArray,
    sizes: IntArray,
    explicit: BoolArray,
    touched: BoolArray,
    lo: IntArray,
    hi: IntArray,
    budget: int | None,
) -> _Point | None:
    """The model's optimum when it is certainly unique and made of ``budget`` takes; else None.

    When every free chute has a stay value and those values meet the bounds (the usual case: today's mapping
    is valid), staying everywhere is feasible at distance ``D0`` (the free chutes with ``s != t``), and each
    chute that leaves can lower the distance by at most one (a take), so no point is below ``D0 - budget``,
    and a point at ``D0 - budget`` has exactly ``budget`` takes and no other leaver, hence no mover, no A and
    no Z. Such points are the take vectors ``0 <= y_c <= n_c`` (over the classes with ``s != t``, both in
    range) with ``sum y = budget`` whose destination counts stay within the bounds. They are enumerated (as
    the ``budget`` takes, or the ``T - budget`` takes left out, whichever is fewer; at most
    :data:`MAX_TAKE_SETS` candidate sets): when exactly one is feasible it is the model's unique optimum,
    which any exact solver returns too. With none, several (a tie: the solver's choice decides) or too many
    to enumerate, None.
    """
    if budget is None or (cs < 0).any():
        return None
    n = lo.size
    counts = np.zeros(n, dtype=np.int64)
    np.add.at(counts, cs, sizes)
    if (counts < lo).any() or (counts > hi).any():
        return None
    takeable = (cs != ct) & (ct >= 0)
    cap = sizes[takeable]
    total = int(cap.sum())
    if total < budget:
        return None
    left_out = total - budget < budget
    sets = _take_sets(cap, total - budget if left_out else budget)
    if sets is None:
        return None
    y = cap - sets if left_out else sets
    dests = np.flatnonzero(touched)
    col = np.searchsorted(dests, cs[takeable]), np.searchsorted(dests, ct[takeable])
    moves = np.zeros((cap.size, dests.size), dtype=np.int64)
    rows = np.arange(cap.size)
    moves[rows, col[0]] -= 1
    moves[rows, col[1]] += 1
    after = counts[dests] + y @ moves
    ok = np.flatnonzero(((after >= lo[dests]) & (after <= hi[dests])).all(axis=1))
    if ok.size != 1:
        return None
    ex_take = np.zeros(cs.size, dtype=np.int64)
    ex_take[takeable] = y[ok[0]]
    ex = np.flatnonzero(explicit)
    take = ex_take[ex]
    distance = int(sizes[cs != ct].sum()) - budget
    return _Point(sizes[ex] - take, take, np.zeros(dests.size, dtype=np.int64), 0, 0, distance)


def _take_sets(cap: IntArray, r: int) -> IntArray | None:
    """Every vector ``0 <= v <= cap`` with ``sum v = r``, as rows, or None when there may be too many."""
    c = int(cap.size)
    if r == 0:
        return np.zeros((1, c), dtype=np.int64)
    if c == 0 or math.comb(c + r - 1, r) > MAX_TAKE_SETS:
        return None
    sets = _multisets(c, r)
    return sets[(sets <= cap).all(axis=1)]


@lru_cache(maxsize=64)
def _multisets(c: int, r: int) -> IntArray:
    """Every multiset of ``r`` of ``c`` items, as ``[K, c]`` counts (read-only)."""
    picks = np.asarray(list(itertools.combinations_with_replacement(range(c), r)), dtype=np.int64)
    out = np.zeros((picks.shape[0], c), dtype=np.int64)
    np.add.at(out, (np.repeat(np.arange(picks.shape[0]), r), picks.reshape(-1)), 1)
    out.setflags(write=False)
    return out


def _group_only(
    r0: int, group_bounds: tuple[int, int, int, int, int, int], budget: int | None
) -> tuple[int, int, int]:
    """The closed form when every destination is untouched: the group's A and Z, and the optimum.

    The movers are the A chutes and the ``r0`` lost ones: Z = A + r0, and the fewest A is optimal.
    """
    a_lo, a_hi, z_lo, z_hi, d_lo, d_hi = group_bounds
    total_a = max(a_lo, z_lo - r0)
    total_z = total_a + r0
    if (
        total_a > a_hi
        or total_z > z_hi
        or not d_lo <= r0 <= d_hi
        or (budget is not None and total_a + r0 > budget)
    ):
        raise InternalError("the constrained-repair model is infeasible; please report it")
    return total_a, total_z, total_a + r0


def _disaggregate(
    inverse: IntArray,
    sizes: IntArray,
    cs: IntArray,
    ct: IntArray,
    stay: IntArray,
    take: IntArray,
    z_all: IntArray,
) -> IntArray:
    """The free chutes' destinations from the class counts.

    Per class in ascending chute index, ``stay`` chutes keep s, ``take`` take t, the rest move; the movers, in
    ascending chute index, take the pool's destinations (``z_all`` of each) in ascending order.
    """
    f = int(inverse.size)
    order = np.argsort(inverse, kind="stable")
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1]))
    rank = np.empty(f, dtype=np.int64)
    rank[order] = np.arange(f) - starts[inverse[order]]
    n_stay, n_take = stay[inverse], take[inverse]
    out = np.full(f, NO_DESTINATION, dtype=np.int64)
    keeps = rank < n_stay
    out[keeps] = cs[inverse[keeps]]
    takes = ~keeps & (rank < n_stay + n_take)
    out[takes] = ct[inverse[takes]]
    moving = np.flatnonzero(~keeps & ~takes)
    pool = np.repeat(np.arange(z_all.size, dtype=np.int64), z_all)
    if pool.size != moving.size:
        raise InternalError("the constrained-repair pool does not match its movers; please report it")
    out[moving] = pool
    return out


@dataclass(frozen=True)
class _Columns:
    """The variables of the class MILP.

    x_c (stay) and y_c (take t) of the explicit classes, z_j of the touched destinations, then the group's A
    and Z.
    """

    ecs: IntArray  # stay value of each explicit class
    ect: IntArray  # target of each explicit class
    en: IntArray  # size of each explicit class
    has_x: BoolArray
    has_y: BoolArray
    x_col: IntArray
    y_col: IntArray
    dests: IntArray  # the touched destinations
    row_of: IntArray  # each touched destination's row
    z0: int
    col_a: int
    col_z: int

    @property
    def n_var(self) -> int:
        return self.col_z + 1


def _solve_milp(
    cs: IntArray,
    ct: IntArray,
    sizes: IntArray,
    explicit: BoolArray,
    touched: BoolArray,
    lo: IntArray,
    hi: IntArray,
    budget: int | None,
    r0: int,
    group_bounds: tuple[int, int, int, int, int, int],
) -> _Point:
    """Solves the class MILP with HiGHS.

    Returns:
        The optimal point (the group's A and Z, and the optimum: the free chutes not at theta).
    """
    a_lo, a_hi, z_lo, z_hi, d_lo, d_hi = group_bounds
    ex = np.flatnonzero(explicit)
    c = _columns(cs[ex], ct[ex], sizes[ex], touched)
    # minimise the free chutes not at theta: -(stays with s = t) - (takes) + A (+ constants)
    cost = np.zeros(c.n_var)
    cost[c.x_col[c.has_x & (c.ecs == c.ect)]] = -1.0
    cost[c.y_col[c.has_y]] = -1.0
    cost[c.col_a] = 1.0
    lb = np.zeros(c.n_var)
    ub = np.empty(c.n_var)
    ub[c.x_col[c.has_x]] = c.en[c.has_x]
    ub[c.y_col[c.has_y]] = c.en[c.has_y]
    ub[c.z0 : c.z0 + c.dests.size] = hi[c.dests]
    lb[c.col_a], ub[c.col_a] = a_lo, a_hi
    lb[c.col_z], ub[c.col_z] = z_lo, z_hi
    matrix, row_lo, row_hi = _constraints(c, lo, hi, r0, (d_lo, d_hi), budget)
    sol = constrained_highs.integer_optimum(cost, lb, ub, matrix, row_lo, row_hi)
    stay = np.where(c.has_x, sol[c.x_col], 0)
    take = np.where(c.has_y, sol[c.y_col], 0)
    distance = int(c.en.sum()) + r0 + round(float(cost @ sol))
    return _Point(
        stay, take, sol[c.z0 : c.z0 + c.dests.size].copy(), int(sol[c.col_a]), int(sol[c.col_z]), distance
    )


def _columns(ecs: IntArray, ect: IntArray, en: IntArray, touched: BoolArray) -> _Columns:
    """The MILP's columns for the explicit classes ``(ecs, ect)`` of sizes ``en``."""
    n = int(touched.size)
    has_x = ecs >= 0
    has_y = (ect >= 0) & (ect != ecs)
    n_x, n_y = int(has_x.sum()), int(has_y.sum())
    dests = np.flatnonzero(touched)
    row_of = np.full(n, -1, dtype=np.int64)
    row_of[dests] = np.arange(dests.size)
    x_col = np.full(ecs.size, -1, dtype=np.int64)
    x_col[has_x] = np.arange(n_x)
    y_col = np.full(ecs.size, -1, dtype=np.int64)
    y_col[has_y] = n_x + np.arange(n_y)
    z0 = n_x + n_y
    return _Columns(
        ecs, ect, en, has_x, has_y, x_col, y_col, dests, row_of, z0, z0 + dests.size, z0 + dests.size + 1
    )


def _constraints(
    c: _Columns,
    lo: IntArray,
    hi: IntArray,
    r0: int,
    net: tuple[int, int],
    budget: int | None,
) -> tuple[Any, npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The MILP's rows: the matrix (sparse, by columns) and the rows' lower and upper bounds.

    The rows: one per touched destination ``j``, ``lo_j <= sum_{s_c = j} x_c + sum_{t_c = j} y_c + z_j <=
    hi_j``; the pool, where the movers (the explicit ones, A and the ``r0`` lost ones) are the arrivals (the
    ``z_j`` and Z); the group, Z - A between the sums of the untouched destinations' least and most net
    arrivals; ``x_c + y_c <= n_c`` for each class with both choices; and, with a budget, the free chutes not
    left at their stay value, ``sum_c (n_c - x_c) + A + r0``, at most ``budget``. The matrix is built column
    by column with ascending rows: the canonical form that HiGHS is given.
    """
    require("scipy", "the constrained repair")
    from scipy.sparse import csc_array

    has_x, has_y, en = c.has_x, c.has_y, c.en
    n_d = int(c.dests.size)
    pool, grp = n_d, n_d + 1
    both = np.flatnonzero(has_x & has_y)
    rank = np.full(en.size, -1, dtype=np.int64)
    rank[both] = n_d + 2 + np.arange(both.size)  # each class's row x_c + y_c <= n_c
    last = n_d + 2 + int(both.size)  # the budget's row
    n_x, n_y = int(has_x.sum()), int(has_y.sum())
    xs = np.stack(
        [
            c.row_of[c.ecs[has_x]],
            np.full(n_x, pool),
            rank[has_x],
            np.full(n_x, last if budget is not None else -1),
        ],
        axis=1,
    )
    ys = np.stack([c.row_of[c.ect[has_y]], np.full(n_y, pool), rank[has_y]], axis=1)
    zs = np.stack([np.arange(n_d), np.full(n_d, pool)], axis=1)
    a_rows = [pool, grp, last] if budget is not None else [pool, grp]
    blocks = [xs, ys, zs, np.array([a_rows]), np.array([[pool, grp]])]
    counts = np.concatenate([(b >= 0).sum(axis=1) for b in blocks])
    indices = np.concatenate([b[b >= 0] for b in blocks])
    data = np.ones(indices.size)
    a_start = int(counts[: c.col_a].sum())
    data[a_start : a_start + len(a_rows)] = -1.0
    indptr = np.concatenate(([0], np.cumsum(counts)))
    n_rows = last + (1 if budget is not None else 0)
    matrix = csc_array((data, indices, indptr), shape=(n_rows, c.n_var))
    moved = float(en.sum() + r0)
    row_lo: list[npt.NDArray[np.float64]] = [
        lo[c.dests].astype(np.float64),
        np.array([moved, net[0]], dtype=np.float64),
        np.zeros(both.size),
    ]
    row_hi: list[npt.NDArray[np.float64]] = [
        hi[c.dests].astype(np.float64),
        np.array([moved, net[1]], dtype=np.float64),
        en[both].astype(np.float64),
    ]
    if budget is not None:
        row_lo.append(np.array([moved - budget], dtype=np.float64))
        row_hi.append(np.array([np.inf]))
    return matrix, np.concatenate(row_lo), np.concatenate(row_hi)


def _split_group(
    total_a: int, total_z: int, n: IntArray, lo: IntArray, hi: IntArray
) -> tuple[IntArray, IntArray]:
    """Splits the group's totals into ``a_j`` chutes leaving and ``z_j`` movers arriving at each destination.

    Destination ``j`` of the group has ``n_j`` chutes that stay unless they leave, and needs
    ``lo_j <= n_j - a_j + z_j <= hi_j`` with ``0 <= a_j <= n_j``, ``0 <= z_j <= hi_j``. Each such set is a
    polygon whose edges are normal to ``a``, ``z`` or ``z - a``, so their Minkowski sum is the polygon given
    by the sums of their tight bounds on ``a``, ``z`` and ``z - a`` (the model's A, Z and Z - A bounds), and
    its integer points decompose (the system is totally unimodular). The split goes in destination order: each
    destination takes the smallest ``a_j`` (then ``z_j``) that leaves the rest inside the polygon of the
    destinations after it.

    Args:
        total_a: A, in the group's polygon with ``total_z``.
        total_z: Z.
        n: ``[G]`` chutes of each destination that stay unless they leave.
        lo: ``[G]`` least chutes.
        hi: ``[G]`` most chutes.

    Returns:
        ``([G] a_j, [G] z_j)`` summing to ``(total_a, total_z)``.

    Raises:
        InternalError: If ``(total_a, total_z)`` is outside the group's polygon.
    """
    if total_a == 0 and total_z == 0 and bool(((lo <= n) & (n <= hi)).all()):
        # every destination keeps its chutes: the greedy split would take a_j = z_j = 0 at each
        zeros = np.zeros(n.size, dtype=np.int64)
        return zeros, zeros.copy()
    return _split_greedy(total_a, total_z, n, lo, hi)


def _split_greedy(
    total_a: int, total_z: int, n: IntArray, lo: IntArray, hi: IntArray
) -> tuple[IntArray, IntArray]:
    """:func:`_split_group`, destination by destination."""
    amin, amax = np.maximum(n - hi, 0), n
    zmin, zmax = np.maximum(lo - n, 0), hi
    dmin, dmax = lo - n, hi - n

    def after(v: IntArray) -> list[int]:
        tail = np.cumsum(v[::-1])[::-1]
        return [*tail[1:].tolist(), 0]

    ra_lo, ra_hi, rz_lo, rz_hi, rd_lo, rd_hi = (after(v) for v in (amin, amax, zmin, zmax, dmin, dmax))
    bounds = zip(
        amin.tolist(), amax.tolist(), zmin.tolist(), zmax.tolist(), dmin.tolist(), dmax.tolist(), strict=True
    )
    a_out: list[int] = []
    z_out: list[int] = []
    a_left, z_left = total_a, total_z
    for k, (a_min, a_max, z_min, z_max, d_min, d_max) in enumerate(bounds):
        a1, a2 = max(a_min, a_left - ra_hi[k]), min(a_max, a_left - ra_lo[k])
        z1, z2 = max(z_min, z_left - rz_hi[k]), min(z_max, z_left - rz_lo[k])
        e1, e2 = max(d_min, z_left - a_left - rd_hi[k]), min(d_max, z_left - a_left - rd_lo[k])
        a_k = max(a1, z1 - e2)
        if a_k > min(a2, z2 - e1) or z1 > z2 or e1 > e2:
            raise InternalError("the constrained-repair group cannot be split; please report it")
        z_k = max(z1, a_k + e1)
        a_out.append(a_k)
        z_out.append(z_k)
        a_left -= a_k
        z_left -= z_k
    if a_left or z_left:
        raise InternalError("the constrained-repair group cannot be split; please report it")
    return np.asarray(a_out, dtype=np.int64), np.asarray(z_out, dtype=np.int64)
