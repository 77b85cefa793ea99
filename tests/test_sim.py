"""Simulation behaviour (SPEC section 4): counts, chutes closing and reopening, recirculation, switches."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import tmo
from tests.helpers import DEAD_END, FOUR, SHUTTLE, TINY, fixed_closure, sim
from tests.oracle import Shuttle, lone_robot

#: One workstation (7) below one endpoint (4) that serves all three chutes: (0,1), (1,0) and (1,2).
CROSS = ["T@T", "@e@", "TwT"]

COUNTS = ("pickups", "sorted", "recirculated", "closures", "closed_chute_steps")


def check_counts(res: tmo.BatchResult, n_agents: int) -> None:
    """The derived metrics follow from the counts exactly, and every robot alternates pick-ups and drops."""
    t = res.horizon
    p, s, r = res.pickups, res.sorted, res.recirculated
    for name in COUNTS:
        assert getattr(res, name).dtype == np.int64
        assert (getattr(res, name) >= 0).all()
    assert np.array_equal(res.throughput, (p + s) / t)
    assert np.array_equal(res.sorted_per_step, s / t)
    finished = p + s + r
    assert np.array_equal(res.recirculation_rate, np.where(finished > 0, r / np.maximum(finished, 1), 0.0))
    drops = s + r
    assert np.array_equal(res.recirculated_share, np.where(drops > 0, r / np.maximum(drops, 1), 0.0))
    assert (np.abs(p - drops) <= n_agents).all()
    assert (res.closed_chute_steps <= res.closures * t).all()


# --- the exact one-robot reference --------------------------------------------------------------------------


def run_against_oracle(
    layout: list[str], theta: list[int], cfg: tmo.SimConfig, horizon: int, spread_sq: float
) -> tmo.BatchResult:
    floor = tmo.Floor.from_layout(layout)
    problem = tmo.Problem(floor, 2, 1, horizon, config=cfg)
    res = sim(np.array([theta]), problem, n_sims=8, record_positions=True)
    assert res.positions is not None
    s_package = math.floor(cfg.closed_coef * spread_sq + cfg.closed_base)
    closed_times = [s_package if d == 0 else math.floor(cfg.closed_base) for d in theta]
    ws = int(floor.workstations[0])
    for s in range(8):
        model = Shuttle(theta, closed_times, cfg.chute_capacity, horizon, cfg.reserve_on_assignment)
        expected = model.run(starts_on_workstation=int(res.positions[0, s, 0, 0]) == ws)
        got = {k: int(getattr(res, k)[0, s]) for k in COUNTS}
        assert got == expected, f"simulation {s}"
    check_counts(res, 1)
    return res


@pytest.mark.parametrize(
    ("capacity", "closed", "horizon", "reserve"),
    [
        (3, 7, 60, False),
        (1, 1, 30, False),
        (4, 100, 40, False),
        (2, 0, 30, False),
        (2, 20, 50, True),
        (5, 3, 100, True),
    ],
)
def test_one_robot_matches_the_reference(capacity: int, closed: int, horizon: int, reserve: bool) -> None:
    cfg = fixed_closure(capacity, closed, reserve_on_assignment=reserve)
    res = run_against_oracle(SHUTTLE, [0, 1], cfg, horizon, 0.0)
    # one task finishes every step
    assert np.array_equal(res.pickups + res.sorted + res.recirculated, np.full((1, 8), horizon))
    assert (res.closures > 0).all()
    if closed >= 2:
        # closed at the step of a drop, still closed at the next step's drop assignment
        assert (res.recirculated > 0).all(), "a closed destination sends its packages to recirculation"
    else:
        assert (res.recirculated == 0).all()


@pytest.mark.parametrize(("theta", "spread_sq"), [([0, 0, 1], 0.5), ([1, 0, 0], 1.0), ([0, 1, 0], 0.5)])
@pytest.mark.parametrize("reserve", [False, True])
def test_closed_time_grows_with_the_destination_spread(
    theta: list[int], spread_sq: float, reserve: bool
) -> None:
    cfg = tmo.SimConfig(
        chute_capacity=3,
        closed_base=10.0,
        closed_coef=3.0,
        closed_noise_mean=0.0,
        reserve_on_assignment=reserve,
    )
    run_against_oracle(CROSS, theta, cfg, 120, spread_sq)
    # the reference tells the two spreads apart, so the check above pins x_d down
    s_half, s_one = math.floor(3 * 0.5 + 10), math.floor(3 * 1.0 + 10)
    a = Shuttle(theta, [s_half if d == 0 else 10 for d in theta], 3, 120, reserve).run(False)
    b = Shuttle(theta, [s_one if d == 0 else 10 for d in theta], 3, 120, reserve).run(False)
    assert a != b


# --- recirculation and the legacy switch --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("weights", "legacy", "closures"),
    [
        ([0.0, 0.0, 1.0, 0.0], False, 1),
        ([0.0, 0.0, 1.0, 0.0], True, 2),
        ([1.0, 0.0, 0.0, 0.0], True, 1),
    ],
)
def test_legacy_recirculation_sends_packages_back_as_destination_1(
    weights: list[float], legacy: bool, closures: int
) -> None:
    # one chute per destination, capacity 1 and a closed time beyond the horizon: a chute closes at its first
    # package and stays closed; every later package of its destination is recirculated, again and again
    floor = tmo.Floor.from_layout(FOUR)
    cfg = fixed_closure(1, 10_000, legacy_recirculation=legacy)
    problem = tmo.Problem(floor, 4, 1, 100, weights=np.array(weights), config=cfg)
    res = sim(np.array([[2, 1, 0, 3]]), problem, n_sims=4)
    check_counts(res, 1)
    # without the switch (or for destination 0) only the sampled destination's chute ever gets a package; with
    # it, recirculated packages come back as destination 1, whose chute then receives one package and closes
    assert (res.closures == closures).all()
    assert (res.sorted == closures).all()
    assert (res.recirculated > 20).all()


def test_small_capacity_closes_chutes_and_recirculates(
    small_problem: tmo.Problem, small_thetas: np.ndarray
) -> None:
    problem = small_problem.replace(config=tmo.SimConfig(chute_capacity=3, closed_base=400.0))
    res = sim(small_thetas, problem, n_sims=2)
    check_counts(res, problem.n_agents)
    assert (res.closures > 0).all()
    assert (res.recirculated > 0).all()
    assert (res.recirculation_rate > 0).all()


def test_huge_capacity_never_closes(small_problem: tmo.Problem, small_thetas: np.ndarray) -> None:
    problem = small_problem.replace(config=tmo.SimConfig(chute_capacity=2**31))
    res = sim(small_thetas, problem, n_sims=2)
    check_counts(res, problem.n_agents)
    assert (res.closures == 0).all()
    assert (res.closed_chute_steps == 0).all()
    assert (res.recirculated == 0).all(), (
        "recirculation only happens when a destination's chutes are all closed"
    )
    assert (res.recirculation_rate == 0).all()
    assert (res.throughput > 0).all()


@pytest.mark.parametrize("closed", [1, 25, 200])
def test_closed_chute_steps_with_a_fixed_closed_time(
    small_problem: tmo.Problem, small_thetas: np.ndarray, closed: int
) -> None:
    problem = small_problem.replace(config=fixed_closure(5, closed))
    res = sim(small_thetas, problem, n_sims=2)
    check_counts(res, problem.n_agents)
    assert (res.closures > 0).all()
    # every closure lasts `closed` steps; only each chute's last closure can be cut at the horizon
    full = res.closures * closed
    assert (res.closed_chute_steps <= full).all()
    assert (res.closed_chute_steps >= full - problem.n_chutes * closed).all()
    if closed == 1:
        assert np.array_equal(res.closed_chute_steps, full)


def test_default_config_counts(small_problem: tmo.Problem, small_thetas: np.ndarray) -> None:
    res = sim(small_thetas, small_problem, n_sims=3)
    check_counts(res, small_problem.n_agents)
    assert (res.throughput > 0).all()
    assert (res.pickups > 0).all()
    assert (res.sorted > 0).all()


# --- the switches change results ----------------------------------------------------------------------------


def _results(problem: tmo.Problem, thetas: np.ndarray, cfg: tmo.SimConfig) -> np.ndarray:
    res = sim(thetas, problem.replace(config=cfg), n_sims=2)
    return np.stack([getattr(res, k) for k in COUNTS])


@pytest.mark.parametrize(
    "changed",
    [
        {"reserve_on_assignment": True},
        {"legacy_recirculation": True},
        {"weight_noise_sigma": 0.02},
        {"alpha": 0.0},
        {"closed_coef": 0.0, "closed_noise_mean": 0.0},
    ],
    ids=lambda d: ",".join(d),
)
def test_switches_change_results(
    small_problem: tmo.Problem, small_thetas: np.ndarray, changed: dict[str, float]
) -> None:
    base = tmo.SimConfig(chute_capacity=5, closed_base=100.0)
    a = _results(small_problem, small_thetas, base)
    b = _results(small_problem, small_thetas, base.replace(**changed))
    assert not np.array_equal(a, b)


def test_reserve_on_assignment_closes_earlier(small_problem: tmo.Problem, small_thetas: np.ndarray) -> None:
    base = fixed_closure(5, 50)
    a = sim(small_thetas, small_problem.replace(config=base), n_sims=3)
    b = sim(small_thetas, small_problem.replace(config=base.replace(reserve_on_assignment=True)), n_sims=3)
    check_counts(b, small_problem.n_agents)
    # counting at assignment fills chutes while robots are still on their way: more closures overall
    assert b.closures.sum() > a.closures.sum()


def test_weight_noise_reaches_zero_weight_destinations() -> None:
    # destination 1 has weight 0 and its chute's endpoint (cell 5) is a dead end nobody passes through
    floor = tmo.Floor.from_layout(DEAD_END)
    assert floor.endpoints_of(1) == [5]
    theta = np.array([[0, 1, 2]])
    visits = {}
    for sigma in (0.0, 0.5):
        cfg = tmo.SimConfig(chute_capacity=10**9, weight_noise_sigma=sigma)
        problem = tmo.Problem(floor, 3, 1, 200, weights=np.array([1.0, 0.0, 0.0]), config=cfg)
        res = sim(theta, problem, n_sims=4, record_visits=True)
        check_counts(res, 1)
        assert res.visits is not None
        visits[sigma] = res.visits[0, :, 5]
        assert (res.sorted > 0).all()
    assert (visits[0.0] == 0).all()
    assert visits[0.5].sum() > 0


# --- PIBT on crowded and random floors ----------------------------------------------------------------------


@pytest.mark.parametrize("fill", [1.0, 0.99, 0.5])
def test_crowded_floor(small_floor: tmo.Floor, fill: float) -> None:
    n_agents = round(small_floor.n_traversable * fill)
    problem = tmo.Problem(small_floor, 10, n_agents, 200)
    res = sim([tmo.mapping.random_valid(problem, seed=1)], n_sims=2)
    check_counts(res, n_agents)
    assert (res.throughput > 0).all()


@given(
    rows=st.integers(9, 17),
    cols=st.integers(9, 21),
    pitch=st.sampled_from([2, 3]),
    margin=st.integers(2, 3),
    corner=st.integers(0, 2),
    agents_share=st.floats(0.01, 1.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_random_floors_keep_plans_valid(
    rows: int, cols: int, pitch: int, margin: int, corner: int, agents_share: float, seed: int
) -> None:
    floor = tmo.Floor.generate(rows, cols, pitch=pitch, margin=margin, corner=corner, ws_offset=corner + 1)
    assume(floor.n_chutes >= 2)
    n_dest = max(2, floor.n_chutes // 2)
    n_agents = max(1, round(agents_share * floor.n_traversable))
    problem = tmo.Problem(floor, n_dest, n_agents, 100, config=tmo.SimConfig(chute_capacity=4))
    res = sim([tmo.mapping.random_valid(problem, seed=seed % 1000)], n_sims=1, seed=seed)
    check_counts(res, n_agents)


# --- a study setup ------------------------------------------------------------------------------------------


def test_setup_1_published_throughput_is_plausible() -> None:
    problem = tmo.Problem.setup(1, preset="published").replace(horizon=1000)
    res = sim([tmo.mapping.random_valid(problem, seed=0)], n_sims=1)
    check_counts(res, problem.n_agents)
    assert 8.0 <= float(res.throughput[0, 0]) <= 25.0
    assert (res.closures > 0).all()


@pytest.mark.parametrize("layout", [TINY, "small"], ids=["tiny", "small"])
def test_lone_robot_follows_the_reference_path(layout: list[str] | str) -> None:
    # one package destination (0) with every chute but the last; the last chute is recirculation
    floor = tmo.Floor.small() if layout == "small" else tmo.Floor.from_layout(layout)
    rows = floor.layout
    m = floor.n_chutes
    weights = np.array([1.0, 0.0])
    problem = tmo.Problem(floor, 2, 1, 120, weights=weights, config=tmo.SimConfig(chute_capacity=10**6))
    theta = np.zeros(m, dtype=np.int64)
    theta[-1] = 1
    candidates = [e for i in range(m - 1) for e in floor.endpoints_of(i)]
    res = sim(theta, problem, n_sims=6, record_positions=True)
    assert res.positions is not None
    for s in range(6):
        got = res.positions[0, s, :, 0].tolist()
        path, pickups, drops = lone_robot(rows, got[0], 120, candidates)
        assert got == path, f"simulation {s}"
        assert (int(res.pickups[0, s]), int(res.sorted[0, s])) == (pickups, drops)
        assert all(a != b for a, b in itertools.pairwise(got)), "a lone robot never waits"
