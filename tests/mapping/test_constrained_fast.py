"""tmo.mapping.constrained's shortcuts: the unique optimum found without a solver, the cache, the Repairer.

Every test compares with the solver itself (the shortcut turned off), on random cases and by hand: the
shortcuts must give today's mappings, ties included.
"""

from __future__ import annotations

import math
import pickle
from typing import Any
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tmo
from tests.mapping.test_constrained_repair import (
    Instance,
    _all_meeting,
    _free_rules,
    _per_chute_milp,
    _rules,
    instances,
)
from tmo.errors import ConfigError, MappingError
from tmo.mapping import constrained, constrained_highs, constrained_model
from tmo.mapping.constrained import Rules, changes, constrained_repair, least_changes

pytest.importorskip("scipy")


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 4, 10, 100)


def _solver_only() -> Any:
    """A patch that turns the fast path off: every model that needs one goes to the solver."""
    return mock.patch.object(constrained_model, "_unique_takes", return_value=None)


class _Spy:
    """Counts the calls of a function of constrained_model and the non-None results."""

    def __init__(self, name: str) -> None:
        self.real = getattr(constrained_model, name)
        self.name = name
        self.calls = 0
        self.found = 0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        self.calls += 1
        out = self.real(*args, **kwargs)
        self.found += out is not None
        return out

    def patch(self) -> Any:
        return mock.patch.object(constrained_model, self.name, self)


def _near_center(problem: tmo.Problem, seed: int, *, rules: bool) -> tuple[np.ndarray, Rules, np.ndarray]:
    """A search-like case: a valid center, theta a few changes from it (or from a point near it), a budget."""
    m, n = problem.n_chutes, problem.n_destinations
    rng = np.random.default_rng(seed)
    bounds = tmo.mapping.volume_bounds(problem, float(rng.choice([1.2, 1.5, 2.0])))
    center = constrained_repair(rng.integers(0, n, size=m), n, bounds, _free_rules(m))
    theta = center.copy()
    for _ in range(2):  # a parent within the ball, then a child
        moved = rng.choice(m, int(rng.integers(1, 6)), replace=False)
        theta[moved] = rng.integers(0, n, size=moved.size)
    if rng.random() < 0.15:
        theta[rng.integers(0, m)] = n + 1  # an out-of-range entry
    disabled: list[int] = []
    pins: dict[int, int] = {}
    if rules:
        chutes = rng.permutation(m)
        disabled = chutes[: int(rng.integers(0, 2))].tolist()
        pins = {
            int(i): int(center[i]) if rng.random() < 0.7 else int(rng.integers(0, n)) for i in chutes[2:4]
        }
    base = Rules.build(m, disabled=disabled, pinned=pins, center=center)
    k = least_changes(n, bounds, base) + int(rng.integers(0, 6))
    return theta, Rules(base.disabled, base.pinned, center, k), bounds


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rules=st.booleans())
def test_fast_path_gives_the_solvers_mapping(problem: tmo.Problem, seed: int, rules: bool) -> None:
    """Where the optimum is certainly unique the fast path answers, and its mapping is the solver's."""
    try:
        theta, budgeted, bounds = _near_center(problem, seed, rules=rules)
    except ConfigError:
        return  # pins that overfill a destination
    n = problem.n_destinations
    fast = constrained_repair(theta, n, bounds, budgeted)
    with _solver_only():
        slow = constrained_repair(theta, n, bounds, budgeted)
    assert np.array_equal(fast, slow)
    assert changes(fast, theta) == _per_chute_milp(theta, n, bounds, budgeted)


@settings(max_examples=300, deadline=None)
@given(inst=instances(with_center=True))
def test_fast_path_on_tiny_instances(inst: Instance) -> None:
    """The same on the tiny instances, against the solver and brute force."""
    theta, n, bounds, rules = inst.theta, inst.n, inst.bounds, inst.rules
    try:
        least = least_changes(n, bounds, rules)
    except ConfigError:
        return
    k = least + (inst.slack if inst.slack is not None else 1)
    rules = Rules(rules.disabled, rules.pinned, rules.center, k)
    fast = constrained_repair(theta, n, bounds, rules)
    with _solver_only():
        slow = constrained_repair(theta, n, bounds, rules)
    assert np.array_equal(fast, slow)
    feasible = _all_meeting(n, bounds, rules, ball=True)
    assert changes(fast, theta) == int((feasible != theta).sum(axis=1).min())


def test_fast_path_answers_a_unique_optimum_and_leaves_a_tie() -> None:
    # center [0, 0, 1, 1], theta takes chute 0 to 1 and chute 2 to 0; one change allowed
    center, theta = np.array([0, 0, 1, 1]), np.array([1, 0, 0, 1])
    rules = Rules(np.zeros(4, dtype=bool), np.full(4, -1), center, 1)
    spy = _Spy("_unique_takes")
    with spy.patch():
        # U = [3, 3]: either take fits, a tie the solver decides
        tie = constrained_repair(theta, 2, [3, 3], rules)
        assert (spy.calls, spy.found) == (1, 0)
        # U = [2, 3]: only chute 0 -> 1 fits (destination 0 cannot take a third chute)
        no_solver = AssertionError("no solver for a unique optimum")
        with mock.patch.object(constrained_highs, "highs", side_effect=no_solver):
            unique = constrained_repair(theta, 2, [2, 3], rules)
        assert (spy.calls, spy.found) == (2, 1)
    assert unique.tolist() == [1, 0, 1, 1]
    assert changes(tie, center) == 1
    assert changes(tie, theta) == 1


def test_fast_path_gives_up_on_too_many_take_sets() -> None:
    # 14 chutes at 0, 13 of which theta sends to 1..13, budget 7: too many sets of takes to enumerate
    m, n = 27, 14
    center = np.array([0] * 14 + list(range(1, 14)))
    theta = center.copy()
    theta[:14] = [0, *range(1, 14)]
    rules = Rules(np.zeros(m, dtype=bool), np.full(m, -1), center, 7)
    bounds = np.full(n, 14)
    spy = _Spy("_solve_milp")
    with spy.patch():
        fixed = constrained_repair(theta, n, bounds, rules)
    assert spy.calls == 1
    assert changes(fixed, center) == 7
    assert changes(fixed, theta) == 6
    assert math.comb(13 + 6 - 1, 6) > constrained_model.MAX_TAKE_SETS  # the 6 takes left out, of 13


def _search_like_rows(problem: tmo.Problem, seed: int, rows: int) -> tuple[np.ndarray, Rules, np.ndarray]:
    """Candidates as a search draws them: children of a few parents near one center, many repeated."""
    theta, rules, bounds = _near_center(problem, seed, rules=False)
    assert rules.center is not None
    m, n = problem.n_chutes, problem.n_destinations
    rng = np.random.default_rng(seed + 1)
    parents = [constrained_repair(theta, n, bounds, rules)]
    out = []
    for _ in range(rows):
        child = parents[int(rng.integers(0, len(parents)))].copy()
        moved = rng.choice(m, int(rng.integers(1, 3)), replace=False)
        child[moved] = rng.integers(0, n, size=moved.size)
        out.append(child)
        if rng.random() < 0.2:
            parents.append(constrained_repair(child, n, bounds, rules))
    return np.stack(out), rules, bounds


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_repairer_and_its_cache_give_the_solvers_mappings(problem: tmo.Problem, seed: int) -> None:
    thetas, rules, bounds = _search_like_rows(problem, seed, 120)
    n = problem.n_destinations
    repairer = constrained.Repairer(n, bounds, rules)
    solver = _Spy("_solve_milp")
    fast = _Spy("_unique_takes")
    with solver.patch(), fast.patch():
        got = repairer.repair_batch(thetas)
        first_solves = solver.calls
        again = repairer.repair_batch(thetas)
    assert np.array_equal(again, got)
    assert solver.calls == first_solves  # every model of the second pass was remembered
    assert fast.found > 0  # the fast path answered some models
    assert 0 < len(repairer.cache) <= 120
    with _solver_only():
        reference = np.stack([constrained_repair(theta, n, bounds, rules) for theta in thetas])
    assert np.array_equal(got, reference)
    for theta, row in zip(thetas[:20], got[:20], strict=True):
        assert np.array_equal(repairer.repair(theta), row)


def test_solution_cache_keeps_its_capacity_and_pickles(problem: tmo.Problem) -> None:
    thetas, rules, bounds = _search_like_rows(problem, 21, 60)
    n = problem.n_destinations
    small = constrained.Repairer(n, bounds, rules, cache_size=3)
    assert np.array_equal(
        small.repair_batch(thetas), constrained.Repairer(n, bounds, rules).repair_batch(thetas)
    )
    assert len(small.cache) <= 3
    copy = pickle.loads(pickle.dumps(small))
    assert len(copy.cache) == 0
    assert copy.cache.capacity == 3
    assert np.array_equal(copy.repair_batch(thetas[:5]), small.repair_batch(thetas[:5]))


def test_repairer_checks_once_and_like_the_functions() -> None:
    rules = _rules(pinned=np.array([0, 0, -1, -1]))
    with pytest.raises(ConfigError, match="2 pinned chutes but its bound U_0 is 1"):
        constrained.Repairer(2, [1, 3], rules)
    repairer = constrained.Repairer(2, [3, 3], _rules())
    with pytest.raises(MappingError, match="3 entries but the rules cover 4"):
        repairer.repair(np.zeros(3, dtype=np.int64))
    with pytest.raises(MappingError, match=r"\[B, M\]"):
        repairer.repair_batch(np.zeros(4, dtype=np.int64))
    assert (
        repairer.repair(np.array([0, 0, 0, 0])).tolist()
        == constrained_repair(np.array([0, 0, 0, 0]), 2, [3, 3], _rules()).tolist()
    )


@settings(max_examples=100, deadline=None)
@given(inst=instances(with_center=True))
def test_the_milp_matrix_is_its_rows_in_canonical_form(inst: Instance) -> None:
    """The sparse matrix HiGHS gets is the rows as the model states them, by columns with ascending rows."""
    seen: list[tuple[Any, Any, Any]] = []
    real = constrained_model._constraints

    def spy(c: Any, lo: Any, hi: Any, r0: int, net: tuple[int, int], budget: int | None) -> Any:
        out = real(c, lo, hi, r0, net, budget)
        seen.append((c, (lo, hi, r0, net, budget), out))
        return out

    theta, n, bounds, rules = inst.theta, inst.n, inst.bounds, inst.rules
    with mock.patch.object(constrained_model, "_constraints", spy), _solver_only():
        try:
            constrained_repair(theta, n, bounds, rules)
        except ConfigError:
            return
    for c, (lo, hi, r0, net, budget), (matrix, row_lo, row_hi) in seen:
        assert matrix.format == "csc"
        assert matrix.has_sorted_indices
        dense = matrix.toarray()
        rows: list[tuple[np.ndarray, float, float]] = []
        for r, j in enumerate(c.dests):  # each touched destination
            row = np.zeros(c.n_var)
            row[c.x_col[c.has_x & (c.ecs == j)]] = 1
            row[c.y_col[c.has_y & (c.ect == j)]] = 1
            row[c.z0 + r] = 1
            rows.append((row, lo[j], hi[j]))
        pool = np.zeros(c.n_var)
        pool[: c.col_a] = 1
        pool[c.col_a] = -1
        pool[c.col_z] = 1
        rows.append((pool, c.en.sum() + r0, c.en.sum() + r0))
        grp = np.zeros(c.n_var)
        grp[c.col_z], grp[c.col_a] = 1, -1
        rows.append((grp, net[0], net[1]))
        for i in np.flatnonzero(c.has_x & c.has_y):
            row = np.zeros(c.n_var)
            row[c.x_col[i]] = row[c.y_col[i]] = 1
            rows.append((row, 0, c.en[i]))
        if budget is not None:
            row = np.zeros(c.n_var)
            row[c.x_col[c.has_x]] = 1
            row[c.col_a] = -1
            rows.append((row, c.en.sum() + r0 - budget, np.inf))
        assert np.array_equal(dense, np.stack([r[0] for r in rows]))
        assert row_lo.tolist() == [float(r[1]) for r in rows]
        assert row_hi.tolist() == [float(r[2]) for r in rows]


def _models(problem: tmo.Problem, seeds: range) -> list[tuple[Any, ...]]:
    """The MILPs that the repairs of some search-like cases give to HiGHS."""
    seen: list[tuple[Any, ...]] = []
    real = constrained_highs.integer_optimum

    def spy(*args: Any) -> Any:
        seen.append(args)
        return real(*args)

    n = problem.n_destinations
    with mock.patch.object(constrained_highs, "integer_optimum", spy), _solver_only():
        for seed in seeds:
            try:
                theta, rules, bounds = _near_center(problem, seed, rules=seed % 2 == 0)
            except ConfigError:
                continue
            constrained_repair(theta, n, bounds, rules)
    return seen


@pytest.mark.skipif(constrained_highs.highs_core() is None, reason="no HiGHS bindings of scipy's own")
def test_direct_highs_is_milp(problem: tmo.Problem) -> None:
    """HiGHS called directly gives milp's answer exactly, for the LP and the integer program."""
    models = _models(problem, range(80))
    assert len(models) > 30
    for args in models:
        for integer in (False, True):
            direct = constrained_highs.highs(*args, integer=integer)
            with mock.patch.object(constrained_highs, "highs_core", return_value=None):
                through_milp = constrained_highs.highs(*args, integer=integer)
            assert direct[0] is not None
            assert through_milp[0] is not None
            assert np.array_equal(direct[0], through_milp[0])
            assert direct[1] == through_milp[1]


def test_repair_without_direct_highs_is_the_same(problem: tmo.Problem) -> None:
    thetas, rules, bounds = _search_like_rows(problem, 31, 40)
    n = problem.n_destinations
    direct = constrained.Repairer(n, bounds, rules).repair_batch(thetas)
    with mock.patch.object(constrained_highs, "highs_core", return_value=None):
        through_milp = constrained.Repairer(n, bounds, rules).repair_batch(thetas)
    assert np.array_equal(direct, through_milp)


def test_an_infeasible_model_is_reported() -> None:
    from scipy.sparse import csc_array

    # x0 >= 2 and x0 <= 1: no point, whichever way HiGHS is called
    matrix = csc_array(np.array([[1.0]]))
    args = (np.array([1.0]), np.array([0.0]), np.array([1.0]), matrix, np.array([2.0]), np.array([np.inf]))
    for core in (constrained_highs.highs_core(), None):
        with mock.patch.object(constrained_highs, "highs_core", return_value=core):
            x, _, status = constrained_highs.highs(*args, integer=False)
            assert x is None
            assert status
            with pytest.raises(tmo.InternalError, match="HiGHS did not solve"):
                constrained_highs.integer_optimum(*args)
