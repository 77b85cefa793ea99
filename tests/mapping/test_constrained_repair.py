"""tmo.mapping.constrained: the exact repair under disabled and pinned chutes and a change budget."""

from __future__ import annotations

import doctest
import itertools
import subprocess
import sys
from dataclasses import dataclass
from typing import Any
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tmo
from tmo.errors import ConfigError, MappingError
from tmo.mapping import constrained, constrained_highs, constrained_model
from tmo.mapping.constrained import (
    NO_DESTINATION,
    Rules,
    changes,
    constrained_repair,
    constrained_repair_batch,
    least_changes,
    satisfies,
)

pytest.importorskip("scipy")


# --- an independent reference -------------------------------------------------------------------------------


def _meets(theta: np.ndarray, n: int, bounds: np.ndarray, rules: Rules, *, ball: bool = True) -> bool:
    """The rules checked entry by entry (independent of the module)."""
    counts = [0] * n
    for i, v in enumerate(theta.tolist()):
        if rules.disabled[i]:
            if v != NO_DESTINATION:
                return False
            continue
        if rules.pinned[i] >= 0 and v != rules.pinned[i]:
            return False
        if not 0 <= v < n:
            return False
        counts[v] += 1
    if any(not 1 <= c <= u for c, u in zip(counts, bounds.tolist(), strict=True)):
        return False
    if ball and rules.max_changes is not None:
        assert rules.center is not None
        return sum(int(a != b) for a, b in zip(theta, rules.center, strict=True)) <= rules.max_changes
    return True


def _all_meeting(n: int, bounds: np.ndarray, rules: Rules, *, ball: bool) -> np.ndarray:
    """Every mapping meeting the rules (``ball=False``: ignoring ``max_changes``), as ``[K, M]``."""
    m = rules.n_chutes
    choices = [
        [NO_DESTINATION]
        if rules.disabled[i]
        else [int(rules.pinned[i])]
        if rules.pinned[i] >= 0
        else range(n)
        for i in range(m)
    ]
    found = [
        np.asarray(c, dtype=np.int64)
        for c in itertools.product(*choices)
        if _meets(np.asarray(c, dtype=np.int64), n, bounds, rules, ball=ball)
    ]
    return np.stack(found) if found else np.empty((0, m), dtype=np.int64)


@dataclass
class Instance:
    theta: np.ndarray
    n: int
    bounds: np.ndarray
    rules: Rules
    slack: int | None = None  # if set, the test uses max_changes = least_changes + slack


@st.composite
def instances(draw: st.DrawFn, *, with_center: bool | None = None) -> Instance:
    """Tiny instances: M <= 6, N <= 3, random bounds, masks, center (maybe invalid), budget and theta."""
    n = draw(st.integers(1, 3))
    m = min(6, max(1, draw(st.sampled_from([n + 1, n + 2, n, n + 3, 6, n - 1]))))  # M = N - 1: infeasible
    bounds = np.asarray(
        draw(st.lists(st.sampled_from([1, 2, 3, 2, 4, 6]), min_size=n, max_size=n)), dtype=np.int64
    )
    disabled = np.asarray(
        draw(st.lists(st.sampled_from([False, False, False, True]), min_size=m, max_size=m))
    )
    pins = draw(st.lists(st.sampled_from([-1, -1, -1, *range(n)]), min_size=m, max_size=m))
    pinned = np.where(disabled, -1, np.asarray(pins, dtype=np.int64))
    center = None
    k = None
    slack = None
    has_center = draw(st.sampled_from([True, True, True, False])) if with_center is None else with_center
    if has_center:
        center = np.asarray(draw(st.lists(st.integers(-1, n), min_size=m, max_size=m)), dtype=np.int64)
        kind = draw(st.sampled_from(["slack", "any", "none", "slack", "slack"]))
        if kind == "any":
            k = draw(st.integers(0, m))
        elif kind == "slack":  # a budget at or just above the least reachable one: binding more often
            slack = draw(st.integers(0, 2))
    theta = np.asarray(draw(st.lists(st.integers(-2, n + 1), min_size=m, max_size=m)), dtype=np.int64)
    return Instance(theta, n, bounds, Rules(disabled, pinned, center, k), slack)


# --- against brute force ------------------------------------------------------------------------------------


def _check_against_brute_force(inst: Instance) -> None:
    theta, n, bounds, rules = inst.theta, inst.n, inst.bounds, inst.rules
    unbudgeted = _all_meeting(n, bounds, rules, ball=False)
    if unbudgeted.shape[0] == 0:
        with pytest.raises(ConfigError, match=r"infeasible|pinned chutes but its bound"):
            constrained_repair(theta, n, bounds, rules)
        if rules.center is not None:
            with pytest.raises(ConfigError):
                least_changes(n, bounds, rules)
        return
    if rules.center is not None:
        least = int((unbudgeted != rules.center).sum(axis=1).min())
        assert least_changes(n, bounds, rules) == least
        if inst.slack is not None:
            rules = Rules(rules.disabled, rules.pinned, rules.center, least + inst.slack)
        if rules.max_changes is not None and rules.max_changes < least:
            with pytest.raises(ConfigError, match=f"max_changes = {rules.max_changes} is below the {least}"):
                constrained_repair(theta, n, bounds, rules)
            return
    feasible = _all_meeting(n, bounds, rules, ball=True)
    assert feasible.shape[0] > 0
    best = int((feasible != theta).sum(axis=1).min())
    fixed = constrained_repair(theta, n, bounds, rules)
    assert fixed.dtype == np.int64
    assert fixed.shape == theta.shape
    assert _meets(fixed, n, bounds, rules), (fixed, rules)
    assert satisfies(fixed, n, bounds, rules)
    assert changes(fixed, theta) == best
    # satisfies agrees with the reference
    assert satisfies(theta, n, bounds, rules) == _meets(theta, n, bounds, rules)
    # a valid input comes back unchanged (a copy), and so does the repaired mapping
    for valid in (feasible[0], fixed):
        again = constrained_repair(valid, n, bounds, rules)
        assert np.array_equal(again, valid)
        assert again is not valid


@settings(max_examples=400, deadline=None)
@given(inst=instances())
def test_reaches_the_brute_force_optimum(inst: Instance) -> None:
    _check_against_brute_force(inst)


@settings(max_examples=150, deadline=None)
@given(inst=instances(with_center=True))
def test_branch_and_bound_reaches_the_brute_force_optimum(inst: Instance) -> None:
    """The same with the LP shortcut and the fast path off: every model goes to branch and bound."""
    real = constrained_highs.highs

    def no_lp(*args: Any, integer: bool) -> Any:
        return real(*args, integer=True) if integer else (None, np.nan, "LP shortcut off")

    with (
        mock.patch.object(constrained_highs, "highs", no_lp),
        mock.patch.object(constrained_model, "_unique_takes", return_value=None),
    ):
        _check_against_brute_force(inst)


@settings(max_examples=150, deadline=None)
@given(inst=instances(with_center=True))
def test_least_changes_matches_brute_force(inst: Instance) -> None:
    n, bounds, rules = inst.n, inst.bounds, inst.rules
    assert rules.center is not None
    unbudgeted = _all_meeting(n, bounds, rules, ball=False)
    if unbudgeted.shape[0] == 0:
        with pytest.raises(ConfigError):
            least_changes(n, bounds, rules)
    else:
        assert least_changes(n, bounds, rules) == int((unbudgeted != rules.center).sum(axis=1).min())


@settings(max_examples=100, deadline=None)
@given(inst=instances())
def test_satisfies_matches_the_reference(inst: Instance) -> None:
    n, bounds, rules = inst.n, inst.bounds, inst.rules
    rng = np.random.default_rng(int(inst.theta.sum()) % 1000)
    for _ in range(5):
        cand = rng.integers(-1, n, size=rules.n_chutes)
        assert satisfies(cand, n, bounds, rules) == _meets(cand, n, bounds, rules)


# --- the group split ----------------------------------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_group_split_reaches_every_point_of_the_polygon(data: st.DataObject) -> None:
    """The untouched destinations' (A, Z) polygon is exactly the sum of theirs, and every point splits."""
    g = data.draw(st.integers(1, 3))
    n = np.asarray(data.draw(st.lists(st.integers(0, 3), min_size=g, max_size=g)), dtype=np.int64)
    lo = np.asarray(data.draw(st.lists(st.integers(0, 1), min_size=g, max_size=g)), dtype=np.int64)
    hi = np.asarray([data.draw(st.integers(int(v), 3)) for v in lo], dtype=np.int64)

    def own(j: int) -> set[tuple[int, int]]:
        return {
            (a, z)
            for a in range(int(n[j]) + 1)
            for z in range(int(hi[j]) + 1)
            if lo[j] <= n[j] - a + z <= hi[j]
        }

    reachable = {(0, 0)}
    for j in range(g):
        reachable = {(a + b, z + w) for a, z in reachable for b, w in own(j)}
    a_lo, a_hi = int(np.maximum(n - hi, 0).sum()), int(n.sum())
    z_lo, z_hi = int(np.maximum(lo - n, 0).sum()), int(hi.sum())
    d_lo, d_hi = int((lo - n).sum()), int((hi - n).sum())
    described = {
        (a, z) for a in range(a_lo, a_hi + 1) for z in range(z_lo, z_hi + 1) if d_lo <= z - a <= d_hi
    }
    assert reachable == described
    for a_tot, z_tot in sorted(described):
        a, z = constrained_model._split_group(a_tot, z_tot, n, lo, hi)
        assert int(a.sum()) == a_tot
        assert int(z.sum()) == z_tot
        assert all((int(a[j]), int(z[j])) in own(j) for j in range(g))
    with pytest.raises(tmo.InternalError):
        constrained_model._split_group(a_hi + 1, z_hi + 1, n, lo, hi)
    if ((lo <= n) & (n <= hi)).all():  # the shortcut for "nothing leaves or arrives" is the greedy split
        a, z = constrained_model._split_greedy(0, 0, n, lo, hi)
        assert a.tolist() == z.tolist() == [0] * g


# --- examples -----------------------------------------------------------------------------------------------


def test_swap_example_needs_the_integer_optimum() -> None:
    # LP optimum 1 (half a swap), integer optimum 2: K = 1 keeps the center, K = 2 allows theta
    theta = np.array([1, 0])
    bounds = np.array([1, 1])

    def rules(k: int | None) -> Rules:
        return Rules(np.zeros(2, dtype=bool), np.full(2, -1), np.array([0, 1]), k)

    one = constrained_repair(theta, 2, bounds, rules(1))
    assert one.tolist() == [0, 1]
    assert changes(one, theta) == 2
    two = constrained_repair(theta, 2, bounds, rules(2))
    assert two.tolist() == [1, 0]
    assert least_changes(2, bounds, rules(None)) == 0


def test_disabled_and_pinned_by_hand() -> None:
    # chute 0 disabled, chute 1 pinned to 2; theta wants everything at 0
    rules = Rules.build(5, disabled=[0], pinned={1: 2})
    fixed = constrained_repair(np.zeros(5, dtype=np.int64), 3, [2, 2, 2], rules)
    assert fixed[0] == NO_DESTINATION
    assert fixed[1] == 2
    assert sorted(fixed[2:].tolist()) == [0, 0, 1]
    assert changes(fixed, np.zeros(5, dtype=np.int64)) == 3


def test_budget_forced_by_pins_and_disabled_chutes() -> None:
    center = np.array([0, 1, 2, 0, 1, 2])
    # chute 0 disabled (1 change), chute 1 pinned to 0 (1 change), destination 1 then needs chute 4 or
    # another: no extra change, since chute 4 keeps destination 1
    rules = Rules.build(6, disabled=[0], pinned={1: 0}, center=center, max_changes=1)
    with pytest.raises(ConfigError, match=r"max_changes = 1 is below the 2 changes .* force") as info:
        constrained_repair(center, 3, [2, 2, 2], rules)
    assert "pinned and disabled chutes and the volume bounds" in str(info.value)
    assert least_changes(3, [2, 2, 2], rules) == 2
    ok = Rules.build(6, disabled=[0], pinned={1: 0}, center=center, max_changes=2)
    fixed = constrained_repair(center, 3, [2, 2, 2], ok)
    assert changes(fixed, center) == 2
    assert satisfies(fixed, 3, [2, 2, 2], ok)


def test_module_doctests() -> None:
    result = doctest.testmod(constrained, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted > 0


def test_import_does_not_need_scipy() -> None:
    code = "import sys, tmo, tmo.mapping.constrained; assert 'scipy' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# --- against the exact (unconstrained) repair and a per-chute MILP ------------------------------------------


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 4, 10, 100)


def _free_rules(m: int, center: np.ndarray | None = None, k: int | None = None) -> Rules:
    return Rules(np.zeros(m, dtype=bool), np.full(m, -1, dtype=np.int64), center, k)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), skew=st.booleans())
def test_without_rules_matches_the_exact_repair(problem: tmo.Problem, seed: int, skew: bool) -> None:
    m, n = problem.n_chutes, problem.n_destinations
    bounds = tmo.mapping.volume_bounds(problem, 1.5)
    rng = np.random.default_rng(seed)
    theta = rng.integers(-1, n + 1, size=m) if not skew else rng.choice([0, 0, 0, 1, 3, 5], size=m)
    reference = changes(tmo.mapping.repair_array(theta, problem), theta)
    center = tmo.mapping.repair_array(rng.integers(0, n, size=m), problem)
    # no center; a center without budget (ignored); a budget that never binds
    for rules in (_free_rules(m), _free_rules(m, center), _free_rules(m, center, m)):
        fixed = constrained_repair(theta, n, bounds, rules)
        assert _meets(fixed, n, bounds, rules)
        assert changes(fixed, theta) == reference


def test_without_a_budget_no_solver_is_called(problem: tmo.Problem) -> None:
    m, n = problem.n_chutes, problem.n_destinations
    bounds = tmo.mapping.volume_bounds(problem, 1.5)
    rng = np.random.default_rng(5)
    rules = Rules.build(m, disabled=[0, 5], pinned={1: 3, 2: 0})
    theta = rng.integers(-1, n + 1, size=m)
    no_solver = AssertionError("no solver without a budget")
    with mock.patch.object(constrained_highs, "highs", side_effect=no_solver):
        fixed = constrained_repair(theta, n, bounds, rules)
    assert _meets(fixed, n, bounds, rules)
    assert changes(fixed, theta) == _per_chute_milp(theta, n, bounds, rules)


def _per_chute_milp(theta: np.ndarray, n: int, bounds: np.ndarray, rules: Rules) -> int:
    """The fewest changes by the textbook model: a binary e_ij per chute and destination (HiGHS)."""
    from scipy.optimize import Bounds, LinearConstraint, milp

    m = rules.n_chutes
    enabled = np.flatnonzero(~rules.disabled)
    k = enabled.size
    cost = np.ones((k, n))
    for r, i in enumerate(enabled):
        if 0 <= theta[i] < n:
            cost[r, theta[i]] = 0.0
    lb, ub = np.zeros((k, n)), np.ones((k, n))
    for r, i in enumerate(enabled):
        if rules.pinned[i] >= 0:
            lb[r, rules.pinned[i]] = 1.0
    rows: list[np.ndarray] = []
    lo: list[float] = []
    hi: list[float] = []
    for r in range(k):  # one destination per enabled chute
        row = np.zeros((k, n))
        row[r] = 1
        rows.append(row.ravel())
        lo.append(1)
        hi.append(1)
    for j in range(n):  # 1..U_j chutes per destination
        row = np.zeros((k, n))
        row[:, j] = 1
        rows.append(row.ravel())
        lo.append(1)
        hi.append(int(bounds[j]))
    fixed_cost = int((theta[rules.disabled] != NO_DESTINATION).sum())
    if rules.max_changes is not None:
        assert rules.center is not None
        # changes from center: enabled chutes not at their center entry, plus disabled ones that had one
        row = np.ones((k, n))
        for r, i in enumerate(enabled):
            if 0 <= rules.center[i] < n:
                row[r, rules.center[i]] = 0.0
        rows.append(row.ravel())
        lo.append(-np.inf)
        hi.append(rules.max_changes - int((rules.center[rules.disabled] != NO_DESTINATION).sum()))
    res = milp(
        cost.ravel(),
        integrality=np.ones(k * n),
        bounds=Bounds(lb.ravel(), ub.ravel()),
        constraints=LinearConstraint(np.asarray(rows), lo, hi),
        options={"mip_rel_gap": 0.0},
    )
    assert res.status == 0, res.message
    assert m == rules.n_chutes
    return round(float(res.fun)) + fixed_cost


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_moved=st.integers(0, 12), k=st.integers(0, 14))
def test_matches_a_per_chute_milp(problem: tmo.Problem, seed: int, n_moved: int, k: int) -> None:
    m, n = problem.n_chutes, problem.n_destinations
    bounds = tmo.mapping.volume_bounds(problem, 1.5)
    rng = np.random.default_rng(seed)
    center = tmo.mapping.repair_array(rng.integers(0, n, size=m), problem)
    theta = center.copy()
    moved = rng.choice(m, n_moved, replace=False)
    theta[moved] = rng.integers(-1, n + 1, size=n_moved)
    chutes = rng.permutation(m)
    pins = {int(i): int(rng.integers(0, n)) for i in chutes[:3]}
    rules = Rules.build(m, disabled=chutes[3:5].tolist(), pinned=pins, center=center, max_changes=k)
    try:
        least = least_changes(n, bounds, rules)
    except ConfigError:
        return  # three pins on the destination of bound 2
    if k < least:
        with pytest.raises(ConfigError, match="below the"):
            constrained_repair(theta, n, bounds, rules)
        return
    fixed = constrained_repair(theta, n, bounds, rules)
    assert _meets(fixed, n, bounds, rules)
    assert changes(fixed, theta) == _per_chute_milp(theta, n, bounds, rules)


# --- determinism and batches --------------------------------------------------------------------------------


def _study_like(problem: tmo.Problem, seed: int) -> tuple[np.ndarray, np.ndarray, Rules]:
    m, n = problem.n_chutes, problem.n_destinations
    rng = np.random.default_rng(seed)
    center = tmo.mapping.repair_array(rng.integers(0, n, size=m), problem)
    thetas = np.repeat(center[None], 6, axis=0)
    for row in thetas:
        moved = rng.choice(m, 6, replace=False)
        row[moved] = rng.integers(-1, n + 1, size=6)
    rules = Rules.build(m, disabled=[1, 7], pinned={2: 0, 9: 1, 30: 2}, center=center, max_changes=8)
    return thetas, center, rules


def test_deterministic(problem: tmo.Problem) -> None:
    thetas, center, rules = _study_like(problem, 3)
    bounds = tmo.mapping.volume_bounds(problem, 1.5)
    n = problem.n_destinations
    again = Rules(rules.disabled.copy(), rules.pinned.copy(), center.copy(), rules.max_changes)
    for theta in thetas:
        first = constrained_repair(theta, n, bounds, rules)
        assert np.array_equal(constrained_repair(theta, n, bounds, rules), first)
        assert np.array_equal(constrained_repair(theta.copy(), n, bounds.copy(), again), first)


def test_batch_is_rows(problem: tmo.Problem) -> None:
    thetas, _, rules = _study_like(problem, 4)
    bounds = tmo.mapping.volume_bounds(problem, 1.5)
    n = problem.n_destinations
    thetas[0] = constrained_repair(thetas[1], n, bounds, rules)  # a valid row
    batch = constrained_repair_batch(thetas, n, bounds, rules)
    assert batch.shape == thetas.shape
    assert batch.dtype == np.int64
    for theta, row in zip(thetas, batch, strict=True):
        assert np.array_equal(row, constrained_repair(theta, n, bounds, rules))
    assert np.array_equal(batch[0], thetas[0])
    empty = constrained_repair_batch(np.empty((0, problem.n_chutes), dtype=np.int64), n, bounds, rules)
    assert empty.shape == (0, problem.n_chutes)
    with pytest.raises(MappingError, match="entries but the rules cover"):
        constrained_repair_batch(thetas[:, :-1], n, bounds, rules)
    with pytest.raises(MappingError, match=r"\[B, M\]"):
        constrained_repair_batch(thetas[0], n, bounds, rules)


# --- bad input ----------------------------------------------------------------------------------------------


def _rules(**kw: Any) -> Rules:
    base: dict[str, Any] = {"disabled": np.zeros(4, dtype=bool), "pinned": np.full(4, -1)}
    base.update(kw)
    return Rules(**base)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pinned": np.full(5, -1)}, "rules.pinned has 5 entries but rules.disabled has 4"),
        ({"center": np.zeros(3, dtype=np.int64)}, "rules.center has 3 entries"),
        ({"pinned": np.array([-2, -1, -1, -1])}, r"rules.pinned\[0\] = -2"),
        ({"disabled": np.array([True, False, False, False]), "pinned": np.array([1, -1, -1, -1])}, "both"),
        ({"max_changes": 2}, "needs rules.center"),
        ({"center": np.zeros(4, dtype=np.int64), "max_changes": -1}, "must be >= 0"),
        ({"center": np.zeros(4, dtype=np.int64), "max_changes": 1.5}, "integer >= 0"),
        ({"disabled": np.array([0.0, 1.0, 0.0, 0.0])}, "boolean"),
        ({"pinned": np.array([0.5, -1, -1, -1])}, "integer array"),
    ],
)
def test_bad_rules(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        _rules(**kwargs)


@pytest.mark.parametrize(
    ("n", "bounds", "rules", "match"),
    [
        (2, [2, 0], _rules(), "bounds must all be >= 1"),
        (2, [2, 2, 2], _rules(), "bounds must be an integer array of the 2"),
        (2, [2, 2], _rules(pinned=np.array([5, -1, -1, -1])), "pinned to destination 5, out of range"),
        (
            2,
            [1, 3],
            _rules(pinned=np.array([0, 0, -1, -1])),
            "destination 0 has 2 pinned chutes but its bound U_0 is 1",
        ),
        (3, [3, 3, 3], _rules(disabled=np.array([True, True, False, False])), "2 enabled chutes cannot give"),
        (2, [1, 2], _rules(), "4 enabled chutes exceed the sum of the bounds U_j \\(3\\)"),
        (
            3,
            [3, 3, 3],
            _rules(pinned=np.array([0, 0, 0, -1])),
            "2 destinations have no pinned chute but only 1",
        ),
    ],
)
def test_infeasible_or_bad_bounds(n: int, bounds: list[int], rules: Rules, match: str) -> None:
    theta = np.zeros(4, dtype=np.int64)
    with pytest.raises(ConfigError, match=match):
        constrained_repair(theta, n, bounds, rules)
    with pytest.raises(ConfigError, match=match):
        constrained_repair_batch(theta[None], n, bounds, rules)


def test_bad_mappings_and_helpers() -> None:
    rules = _rules()
    with pytest.raises(MappingError, match="3 entries but the rules cover 4"):
        constrained_repair(np.zeros(3, dtype=np.int64), 2, [3, 3], rules)
    with pytest.raises(MappingError, match="1-D integer"):
        constrained_repair(np.zeros(4), 2, [3, 3], rules)
    assert not satisfies(np.zeros(3, dtype=np.int64), 2, [3, 3], rules)
    assert satisfies(np.array([0, 1, 1, 0]), 2, [3, 3], rules)
    with pytest.raises(ConfigError, match=r"give rules\.center"):
        least_changes(2, [3, 3], rules)
    with pytest.raises(MappingError):
        changes([0, 1], [0, 1, 2])
    assert changes([0, 1, 2], [0, 2, 2]) == 1
    with pytest.raises(ConfigError, match=r"not in 0\.\.3"):
        Rules.build(4, disabled=[4])
    with pytest.raises(ConfigError, match=r"not in 0\.\.3"):
        Rules.build(4, pinned={-1: 0})
    built = Rules.build(4, disabled=[1], pinned={2: 0})
    assert built.disabled.tolist() == [False, True, False, False]
    assert built.pinned.tolist() == [-1, -1, 0, -1]
    assert not built.pinned.flags.writeable
