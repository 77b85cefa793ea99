"""Accepted input never panics or aborts: typed errors for what cannot be run, distinct random streams.

Each test is one of the probes of bad input that used to panic (a ``PanicException``), abort the process on
allocation, or quietly repeat random streams; and a hypothesis test drives the constructors and
``evaluate_batch`` with arbitrary arguments, accepting only tmo's own errors.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tmo
from tmo.evaluate import memory_budget, recorded_bytes
from tmo.viz.trace import trace, trace_bytes


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 10, 30, 60)


@pytest.fixture(scope="module")
def theta(problem: tmo.Problem) -> np.ndarray:
    return tmo.mapping.random_valid(problem, seed=0).theta[None, :]


def test_weights_whose_sum_overflows_are_refused_not_a_panic() -> None:
    with pytest.raises(tmo.ConfigError, match="sum to more than the largest float"):
        tmo.Problem(tmo.Floor.small(), 13, 40, 100, weights=[1e308] * 13)


def test_a_huge_alpha_is_refused_not_a_panic() -> None:
    with pytest.raises(tmo.ConfigError, match=r"alpha = .*use 0 <= alpha <= 1e12"):
        tmo.SimConfig(alpha=1e308)
    tmo.SimConfig(alpha=1e12)  # the bound itself runs


def test_distance_tables_past_the_memory_budget_are_refused_before_allocating() -> None:
    with pytest.raises(tmo.ConfigError, match=r"distance tables of this floor would need \d+ MiB"):
        tmo.Floor.generate(255, 255)


def test_recorded_positions_past_the_memory_budget_are_refused(theta: np.ndarray) -> None:
    big = tmo.Problem(tmo.Floor.small(), 10, 30, 16_000_000)
    with pytest.raises(tmo.ConfigError, match="recorded positions of this batch would need"):
        tmo.evaluate_batch(np.repeat(theta, 2, axis=0), big, n_sims=1, record_positions=True)


def test_stream_indices_that_would_repeat_are_refused(problem: tmo.Problem, theta: np.ndarray) -> None:
    last = tmo.evaluate_batch(theta, problem, n_sims=1, index_offset=2**32 - 1)
    first = tmo.evaluate_batch(theta, problem, n_sims=1, index_offset=0)
    assert not np.array_equal(last.throughput, first.throughput) or last.pickups[0, 0] != first.pickups[0, 0]
    for offset in (2**32, 2**40, 2**64 - 1):
        with pytest.raises(tmo.ConfigError, match="index_offset"):
            tmo.evaluate_batch(theta, problem, n_sims=1, index_offset=offset)
    with pytest.raises(tmo.ConfigError, match="index_offset"):
        tmo.evaluate_batch(np.repeat(theta, 2, axis=0), problem, n_sims=1, index_offset=2**32 - 1)


def test_thread_counts_are_capped(problem: tmo.Problem, theta: np.ndarray) -> None:
    with pytest.raises(tmo.ConfigError, match="use 1 to 1024 threads"):
        tmo.evaluate_batch(theta, problem, n_sims=1, n_threads=2**40)
    with pytest.raises(tmo.ConfigError, match="use 1 to 1024 threads"):
        tmo.mapping.repair_array(np.zeros((4, problem.n_chutes), dtype=np.int64), problem, n_threads=2**20)


@pytest.mark.parametrize(
    "call",
    [
        lambda: tmo.Problem(tmo.Floor.small(), 10, True, 100),
        lambda: tmo.Problem(tmo.Floor.small(), True, 30, 100),
        lambda: tmo.SimConfig(chute_capacity=True),
        lambda: tmo.Floor.generate(True, 30),
    ],
)
def test_bools_are_not_counts(call: object) -> None:
    with pytest.raises(tmo.ConfigError, match="not a bool"):
        call()  # type: ignore[operator]


def test_bool_counts_in_evaluate_batch(problem: tmo.Problem, theta: np.ndarray) -> None:
    with pytest.raises(tmo.ConfigError, match="not a bool"):
        tmo.evaluate_batch(theta, problem, n_sims=True)


def test_out_of_range_integers_are_config_errors() -> None:
    with pytest.raises(tmo.ConfigError, match="n_agents"):
        tmo.Problem(tmo.Floor.small(), 10, 2**70, 100)
    with pytest.raises(tmo.ConfigError, match="setup = -1"):
        tmo.Problem.setup(-1)
    with pytest.raises(tmo.ConfigError, match="setup = -1"):
        tmo.Floor.study(-1)


def test_an_empty_generated_floor_is_named_as_empty() -> None:
    with pytest.raises(tmo.ConfigError, match="rows = 0: a floor needs at least 1 row and 1 column"):
        tmo.Floor.generate(0, 0)


def test_destination_ranges_name_the_last_destination(problem: tmo.Problem) -> None:
    bad = np.full(problem.n_chutes, problem.n_destinations, dtype=np.int64)
    with pytest.raises(tmo.MappingError, match=r"destination 0 to 9 \(N = 10\)"):
        tmo.evaluate_batch(bad[None, :], problem, n_sims=1)


# --- arbitrary arguments: only tmo's errors -----------------------------------------------------------------

_ints = st.one_of(st.integers(-(2**70), 2**70), st.booleans(), st.integers(0, 80))
_floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(0, 1e6))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n_dest=_ints,
    n_agents=_ints,
    horizon=st.one_of(st.integers(2**24, 2**70), st.integers(-(2**70), 0), st.booleans(), st.integers(1, 40)),
    weights=st.one_of(st.none(), st.lists(_floats, max_size=14)),
    alpha=_floats,
    capacity=_ints,
    base=_floats,
    noise=_floats,
    sigma=_floats,
    n_sims=st.one_of(st.integers(2**40, 2**70), st.integers(-(2**70), 0), st.booleans(), st.integers(1, 2)),
    seed=_ints,
    offset=_ints,
    threads=st.one_of(st.none(), _ints, st.integers(1, 2)),
)
def test_arbitrary_arguments_give_results_or_tmo_errors(
    n_dest: int,
    n_agents: int,
    horizon: int,
    weights: list[float] | None,
    alpha: float,
    capacity: int,
    base: float,
    noise: float,
    sigma: float,
    n_sims: int,
    seed: int,
    offset: int,
    threads: int | None,
) -> None:
    try:
        config = tmo.SimConfig(
            alpha=alpha,
            chute_capacity=capacity,
            closed_base=base,
            closed_noise_mean=noise,
            weight_noise_sigma=sigma,
        )
        problem = tmo.Problem(tmo.Floor.small(), n_dest, n_agents, horizon, weights=weights, config=config)
        theta = tmo.mapping.random_valid(problem, seed=0).theta[None, :]
        res = tmo.evaluate_batch(
            theta, problem, n_sims=n_sims, seed=seed, index_offset=offset, n_threads=threads
        )
    except tmo.TmoError:
        return
    assert res.throughput.shape == (1, n_sims)
    assert all(math.isfinite(x) for x in res.throughput.ravel())


@settings(max_examples=60, deadline=None)
@given(rows=_ints, cols=_ints, pitch=_ints, margin=_ints, corner=_ints, spacing=_ints)
def test_arbitrary_generator_arguments_give_floors_or_tmo_errors(
    rows: int, cols: int, pitch: int, margin: int, corner: int, spacing: int
) -> None:
    try:
        floor = tmo.Floor.generate(rows, cols, pitch=pitch, margin=margin, corner=corner, ws_spacing=spacing)
    except tmo.TmoError:
        return
    assert floor.rows == rows
    assert floor.cols == cols


# --- memory sized up front on the Python side ---------------------------------------------------------------


def test_recorded_bytes_are_what_the_arrays_hold(problem: tmo.Problem, theta: np.ndarray) -> None:
    res = tmo.evaluate_batch(
        np.repeat(theta, 2, axis=0), problem, n_sims=3, record_visits=True, record_positions=True,
        record_usage=True,
    )  # fmt: skip
    need = recorded_bytes(problem, 6, record_visits=True, record_positions=True, record_usage=True)
    assert res.visits is not None
    assert res.positions is not None
    assert need["visits"] == res.visits.nbytes
    assert need["positions"] == res.positions.nbytes
    usage = ("dest_recirculated", "chute_drops", "chute_closed_steps", "chute_noise_excess",
             "chute_noise_excess_late")  # fmt: skip
    assert need["usage"] == sum(getattr(res, k).nbytes for k in usage)


def test_recorded_visits_past_the_budget_are_refused_before_simulating(
    problem: tmo.Problem, theta: np.ndarray, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("TMO_MEMORY_BUDGET_MB", "1")
    cells = problem.floor.rows * problem.floor.cols
    n_sims = 2**20 // (4 * cells) + 1  # one simulation more than 1 MiB of visits holds
    tmo.evaluate_batch(theta, problem, n_sims=n_sims - 1, record_visits=True)
    with pytest.raises(
        tmo.ConfigError,
        match=r"recorded visits of this batch would need 2 MiB, more than tmo's budget of 1 MiB; record "
        rf"fewer mappings \(1\), simulations \({n_sims} each\).*TMO_MEMORY_BUDGET_MB to at least 2",
    ):
        tmo.evaluate_batch(theta, problem, n_sims=n_sims, record_visits=True)


def test_usage_past_the_budget_is_refused(
    problem: tmo.Problem, theta: np.ndarray, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("TMO_MEMORY_BUDGET_MB", "1")
    per_sim = recorded_bytes(problem, 1, record_usage=True)["usage"]
    with pytest.raises(tmo.ConfigError, match="recorded usage of this batch would need"):
        tmo.evaluate_batch(theta, problem, n_sims=2**20 // per_sim + 1, record_usage=True)


@pytest.mark.parametrize("value", ["0", "-3", "lots", "1.5", ""])
def test_a_bad_budget_variable_is_a_config_error(
    problem: tmo.Problem, theta: np.ndarray, monkeypatch: pytest.MonkeyPatch, value: str
) -> None:
    monkeypatch.setenv("TMO_MEMORY_BUDGET_MB", value)
    with pytest.raises(tmo.ConfigError, match="TMO_MEMORY_BUDGET_MB"):
        memory_budget()


def test_a_trace_past_the_budget_is_refused_before_simulating(
    problem: tmo.Problem, monkeypatch: pytest.MonkeyPatch
) -> None:
    mapping = tmo.mapping.random_valid(problem, seed=0)
    small = trace(mapping, horizon=40)
    held = small.positions.nbytes + small.carrying.nbytes + small.chute_open.nbytes
    assert trace_bytes(small.mapping.problem) == held
    monkeypatch.setenv("TMO_MEMORY_BUDGET_MB", "1")
    rows = 2**20 // (12 * problem.n_agents + problem.n_chutes)  # the most rows 1 MiB holds
    trace(mapping, horizon=rows - 1)
    with pytest.raises(tmo.ConfigError, match=r"a trace of \d+ steps .* would need 2 MiB.*shorter horizon"):
        trace(mapping, horizon=rows)


def test_replay_of_a_horizon_past_the_budget_is_refused(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from click.testing import CliRunner

    from tmo.cli.main import cli

    monkeypatch.delenv("TMO_MEMORY_BUDGET_MB", raising=False)
    monkeypatch.chdir(tmp_path)
    out = CliRunner().invoke(cli, ["replay", "--horizon", "3600000", "--out", "never.html"])
    assert isinstance(out.exception, tmo.ConfigError)
    assert re.search(r"a trace of 3600000 steps .* would need \d+ MiB, more than tmo's budget of 2048 MiB",
                     str(out.exception))  # fmt: skip
    assert not Path("never.html").exists()


@pytest.mark.parametrize("n", [True, False, -1, 1.0, "7"])
def test_seven_two_one_refuses_what_is_not_a_count(n: object) -> None:
    with pytest.raises(tmo.ConfigError, match="n_destinations"):
        tmo.seven_two_one(n)  # type: ignore[arg-type]


@pytest.mark.parametrize("n", [10**9, 2**36, 2**70])
def test_seven_two_one_past_the_budget_is_refused(n: int) -> None:
    with pytest.raises(tmo.ConfigError, match=r"7:2:1 weights of \d+ entries would need \d+ MiB"):
        tmo.seven_two_one(n)


def test_seven_two_one_takes_numpy_integers() -> None:
    np.testing.assert_array_equal(tmo.seven_two_one(np.int64(12)), tmo.seven_two_one(12))
