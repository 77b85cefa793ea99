"""Seeds: results depend only on (seed, mapping index, simulation index), never on threads or batch layout."""

from __future__ import annotations

import numpy as np
import pytest

import tmo
from tests.helpers import sim

FIELDS = (
    "pickups",
    "sorted",
    "recirculated",
    "closures",
    "closed_chute_steps",
    "throughput",
    "recirculation_rate",
    "sorted_per_step",
    "recirculated_share",
)


def assert_same(a: tmo.BatchResult, b: tmo.BatchResult) -> None:
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in ("visits", "positions"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None)
        if x is not None:
            assert np.array_equal(x, y), name


@pytest.fixture(scope="module")
def closing_problem(small_problem: tmo.Problem) -> tmo.Problem:
    """Chutes that close often, so that the chute and recirculation code paths draw random numbers."""
    return small_problem.replace(config=tmo.SimConfig(chute_capacity=6, weight_noise_sigma=0.01))


def test_threads_give_identical_results(closing_problem: tmo.Problem, small_thetas: np.ndarray) -> None:
    kw = {"n_sims": 3, "seed": 11, "record_visits": True, "record_positions": True}
    one = sim(small_thetas, closing_problem, n_threads=1, **kw)
    for n in (2, 4):
        assert_same(one, sim(small_thetas, closing_problem, n_threads=n, **kw))
    assert_same(one, sim(small_thetas, closing_problem, n_threads=None, **kw))


def test_same_seed_repeats(closing_problem: tmo.Problem, small_thetas: np.ndarray) -> None:
    assert_same(
        sim(small_thetas, closing_problem, n_sims=2, seed=5),
        sim(small_thetas, closing_problem, n_sims=2, seed=5),
    )


def test_chunks_with_index_offset_match_the_whole_batch(
    closing_problem: tmo.Problem, small_thetas: np.ndarray
) -> None:
    whole = sim(small_thetas, closing_problem, n_sims=3, seed=3, n_threads=2)
    first = sim(small_thetas[:1], closing_problem, n_sims=3, seed=3, index_offset=0)
    middle = sim(small_thetas[1:3], closing_problem, n_sims=3, seed=3, index_offset=1)
    last = sim(small_thetas[3:], closing_problem, n_sims=3, seed=3, index_offset=3)
    for name in FIELDS:
        joined = np.concatenate([getattr(r, name) for r in (first, middle, last)])
        assert np.array_equal(joined, getattr(whole, name)), name
    # more simulations extend, never change, the earlier ones
    more = sim(small_thetas, closing_problem, n_sims=5, seed=3)
    for name in FIELDS:
        assert np.array_equal(getattr(more, name)[:, :3], getattr(whole, name)), name


def test_without_offset_a_chunk_uses_other_streams(
    closing_problem: tmo.Problem, small_thetas: np.ndarray
) -> None:
    whole = sim(small_thetas, closing_problem, n_sims=2, seed=3)
    shifted = sim(small_thetas[2:], closing_problem, n_sims=2, seed=3)
    assert not np.array_equal(shifted.pickups, whole.pickups[2:])


def test_identical_mappings_in_a_batch_get_different_streams(closing_problem: tmo.Problem) -> None:
    m = tmo.mapping.random_valid(closing_problem, seed=0)
    res = sim([m, m], n_sims=2)
    assert not np.array_equal(res.pickups[0], res.pickups[1])
    # and the simulations of one mapping differ from each other
    assert res.positions is None
    assert not np.array_equal(res.pickups[:, 0], res.pickups[:, 1]) or not np.array_equal(
        res.sorted[:, 0], res.sorted[:, 1]
    )


def test_different_seeds_differ(closing_problem: tmo.Problem, small_thetas: np.ndarray) -> None:
    a = sim(small_thetas, closing_problem, n_sims=2, seed=0, record_positions=True)
    b = sim(small_thetas, closing_problem, n_sims=2, seed=1, record_positions=True)
    assert a.positions is not None
    assert b.positions is not None
    assert not np.array_equal(a.positions[:, :, 0], b.positions[:, :, 0]), "start cells are shuffled by seed"
    assert not np.array_equal(a.pickups, b.pickups)


def test_study_setup_threads_agree() -> None:
    problem = tmo.Problem.setup(2, preset="public-simulator").replace(horizon=150)
    thetas = np.stack([tmo.mapping.random_valid(problem, seed=s).theta for s in range(2)])
    one = sim(thetas, problem, n_sims=2, n_threads=1)
    assert_same(one, sim(thetas, problem, n_sims=2, n_threads=2))
