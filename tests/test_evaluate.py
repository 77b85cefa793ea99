"""tmo.evaluate_batch and tmo.evaluate: inputs, the BatchResult arrays, means and standard errors."""

from __future__ import annotations

import numpy as np
import pytest

import tmo
from tests.helpers import sim
from tmo.evaluate import COUNTS, METRICS


@pytest.fixture(scope="module")
def result(small_problem: tmo.Problem, small_mappings: list[tmo.Mapping]) -> tmo.BatchResult:
    return sim(small_mappings[:3], n_sims=4, seed=7)


def test_shapes_and_dtypes(result: tmo.BatchResult) -> None:
    assert (result.n_mappings, result.n_sims) == (3, 4)
    for name in COUNTS:
        arr = getattr(result, name)
        assert arr.shape == (3, 4)
        assert arr.dtype == np.int64
    for name in METRICS:
        arr = getattr(result, name)
        assert arr.shape == (3, 4)
        assert arr.dtype == np.float64
    assert result.horizon == 300
    assert result.seed == 7


@pytest.mark.parametrize("metric", COUNTS + METRICS)
def test_mean_and_sem(result: tmo.BatchResult, metric: str) -> None:
    x = getattr(result, metric).astype(np.float64)
    mean, sem = result.mean(metric), result.sem(metric)
    assert mean.shape == sem.shape == (3,)
    np.testing.assert_allclose(mean, x.mean(axis=1), rtol=1e-12)
    expected = np.array([np.std(row, ddof=1) / np.sqrt(4) for row in x])
    np.testing.assert_allclose(sem, expected, rtol=1e-12)


def test_mean_defaults_to_throughput(result: tmo.BatchResult) -> None:
    assert np.array_equal(result.mean(), result.mean("throughput"))
    assert np.array_equal(result.sem(), result.sem("throughput"))
    assert (result.sem() > 0).all()


def test_unknown_metric(result: tmo.BatchResult) -> None:
    with pytest.raises(tmo.InputError, match="unknown metric 'speed'"):
        result.mean("speed")


def test_sem_of_one_simulation_is_zero(small_mappings: list[tmo.Mapping]) -> None:
    res = sim(small_mappings[:2], n_sims=1)
    assert np.array_equal(res.sem(), np.zeros(2))
    assert np.array_equal(res.mean(), res.throughput[:, 0])


def test_summary(result: tmo.BatchResult) -> None:
    lines = result.summary().splitlines()
    assert len(lines) == 3
    tp, rr = result.mean(), result.mean("recirculation_rate")
    for b, line in enumerate(lines):
        assert line.startswith(f"mapping {b}: throughput {tp[b]:.3f} ± ")
        assert f"recirculation {100 * rr[b]:.2f}%" in line
        assert line.endswith("(4 simulations)")


def test_list_of_mappings_needs_no_problem(
    small_problem: tmo.Problem, small_mappings: list[tmo.Mapping], small_thetas: np.ndarray
) -> None:
    from_list = sim(small_mappings, n_sims=2)
    from_array = sim(small_thetas, small_problem, n_sims=2)
    from_lists = sim(small_thetas.tolist(), small_problem, n_sims=2)
    from_tuple = sim(tuple(small_mappings), n_sims=2)
    for name in COUNTS + METRICS:
        ref = getattr(from_list, name)
        assert ref.shape == (4, 2)
        for other in (from_array, from_lists, from_tuple):
            assert np.array_equal(getattr(other, name), ref), name


def test_array_without_problem_is_a_type_error(small_thetas: np.ndarray) -> None:
    with pytest.raises(tmo.InputError, match="needs problem="):
        tmo.evaluate_batch(small_thetas, check_plan=True)
    with pytest.raises(tmo.InputError, match="needs problem="):
        tmo.evaluate_batch([], check_plan=True)


def test_mappings_of_another_floor(small_mappings: list[tmo.Mapping]) -> None:
    other = tmo.Problem(tmo.Floor.study(2), 42, 10, 10)
    foreign = tmo.mapping.random_valid(other, seed=0)
    with pytest.raises(tmo.MappingError, match="mapping 1 belongs to floor sortation_33_57_105-chutes"):
        tmo.evaluate_batch([small_mappings[0], foreign], check_plan=True)


def test_evaluate_is_a_batch_of_one(small_problem: tmo.Problem, small_mappings: list[tmo.Mapping]) -> None:
    m = small_mappings[2]
    one = tmo.evaluate(m, n_sims=3, seed=4, check_plan=True)
    batch = sim([m], n_sims=3, seed=4)
    from_array = tmo.evaluate(m.theta, small_problem, n_sims=3, seed=4, check_plan=True)
    for name in COUNTS + METRICS:
        assert getattr(one, name).shape == (1, 3)
        assert np.array_equal(getattr(one, name), getattr(batch, name))
        assert np.array_equal(getattr(from_array, name), getattr(batch, name))
    rec = tmo.evaluate(m, n_sims=1, check_plan=True, record_visits=True)
    assert rec.visits is not None
    assert rec.visits.shape == (1, 1, small_problem.floor.rows * small_problem.floor.cols)


def test_usage_says_where_the_packages_went(
    small_problem: tmo.Problem, small_mappings: list[tmo.Mapping]
) -> None:
    plain = sim(small_mappings[:3], n_sims=2, seed=6)
    res = sim(small_mappings[:3], n_sims=2, seed=6, record_usage=True)
    for name in COUNTS + METRICS:
        assert np.array_equal(getattr(res, name), getattr(plain, name)), name
    assert plain.dest_recirculated is None
    assert plain.chute_drops is None
    assert plain.chute_closed_steps is None
    n, m = small_problem.n_destinations, small_problem.n_chutes
    assert res.dest_recirculated is not None
    assert res.dest_recirculated.shape == (3, 2, n)
    assert res.chute_drops is not None
    assert res.chute_drops.shape == (3, 2, m)
    assert res.chute_closed_steps is not None
    assert res.chute_closed_steps.shape == (3, 2, m)
    for b, mapping in enumerate(small_mappings[:3]):
        recirc = mapping.theta == n - 1
        drops = res.chute_drops[b].astype(np.int64)
        np.testing.assert_array_equal(drops[:, ~recirc].sum(axis=1), res.sorted[b])
        np.testing.assert_array_equal(drops[:, recirc].sum(axis=1), res.recirculated[b])
        np.testing.assert_array_equal(res.chute_closed_steps[b].sum(axis=1), res.closed_chute_steps[b])
        assert (res.dest_recirculated[b].sum(axis=1) >= res.recirculated[b]).all()
        assert (res.dest_recirculated[b, :, n - 1] == 0).all()


def test_problem_given_with_mappings_overrides_theirs(
    small_problem: tmo.Problem, small_mappings: list[tmo.Mapping]
) -> None:
    shorter = small_problem.replace(horizon=100)
    res = sim(small_mappings[:1], shorter, n_sims=1)
    assert res.horizon == 100
    assert res.throughput[0, 0] == (res.pickups[0, 0] + res.sorted[0, 0]) / 100


def test_results_are_independent_of_the_rest_of_the_batch(small_mappings: list[tmo.Mapping]) -> None:
    alone = sim(small_mappings[1:2], n_sims=2, index_offset=1)
    together = sim(small_mappings[:3], n_sims=2)
    for name in COUNTS:
        assert np.array_equal(getattr(alone, name)[0], getattr(together, name)[1]), name


def test_public_api() -> None:
    for name in tmo.__all__:
        assert hasattr(tmo, name), name
    assert isinstance(tmo.__version__, str)
    assert tmo.__version__.count(".") == 2


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"horizon": 61}, "horizon"),
        ({"n_agents": 31}, "n_agents"),
        ({"config": tmo.SimConfig(alpha=3.0)}, "config.alpha"),
        ({"pinned": {0: 1}}, "pinned"),
        ({"weights": np.arange(1.0, 11.0)}, "weights"),
    ],
)
def test_mappings_of_different_problems_are_refused_naming_the_field(
    small_problem: tmo.Problem, change: dict[str, object], field: str
) -> None:
    first = tmo.mapping.random_valid(small_problem, seed=0)
    second = tmo.mapping.random_valid(small_problem.replace(**change), seed=1)
    with pytest.raises(tmo.InputError, match=rf"mapping 1 belongs to another problem .* in {field} \("):
        tmo.evaluate_batch([first, second], n_sims=1)
    # given a problem, every mapping is simulated under it: that is asked for, not silent
    res = tmo.evaluate_batch([first, second], small_problem, n_sims=1)
    assert res.horizon == small_problem.horizon


def test_equal_problems_in_different_objects_are_one_problem(small_problem: tmo.Problem) -> None:
    a = tmo.mapping.random_valid(small_problem, seed=0)
    b = tmo.mapping.random_valid(small_problem.replace(horizon=small_problem.horizon), seed=1)
    assert b.problem is not a.problem
    together = tmo.evaluate_batch([a, b], n_sims=2, seed=4)
    alone = tmo.evaluate_batch(np.stack([a.theta, b.theta]), small_problem, n_sims=2, seed=4)
    np.testing.assert_array_equal(together.pickups, alone.pickups)
