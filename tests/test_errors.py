"""Bad input gets a typed error (tmo.TmoError; input errors also ValueError) whose message names the value."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tmo
from tmo import _core


def raises_input_error(cls: type[tmo.TmoError], match: str) -> Any:
    """pytest.raises for an input error, checking the class hierarchy of what is raised."""
    assert issubclass(cls, tmo.TmoError)
    assert issubclass(cls, ValueError)
    return pytest.raises(cls, match=match)


def test_error_hierarchy() -> None:
    for cls in (tmo.FloorError, tmo.MappingError, tmo.ConfigError):
        assert issubclass(cls, tmo.InputError)
        assert issubclass(cls, tmo.TmoError)
        assert issubclass(cls, ValueError)
    assert issubclass(tmo.TmoIOError, OSError)
    assert issubclass(tmo.TmoIOError, tmo.TmoError)
    assert not issubclass(tmo.TmoIOError, ValueError)
    assert issubclass(tmo.InternalError, tmo.TmoError)
    assert not issubclass(tmo.InternalError, ValueError)


# --- floors -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("layout", "match"),
    [
        (["w.x@e"], r"unknown cell character 'x' at row 0, column 2"),
        (["w.e@e", "...", "....."], r"row 1 has 3 cells but row 0 has 5"),
        (["..e@e", "....."], r"no workstations"),
        (["w..ee", "....."], r"no chutes"),
        (["w.@..", "....e"], r"chute 0 \(cell 2, row 0, column 2\) has no endpoint"),
        (["w.T.", "eTT.", "@..."], r"not connected: cell 3 \(row 0, column 3\)"),
        ([], r"floor is empty"),
        ([""], r"floor is empty"),
    ],
    ids=[
        "unknown-char",
        "ragged",
        "no-workstation",
        "no-chute",
        "chute-without-endpoint",
        "disconnected",
        "no-rows",
        "empty-row",
    ],
)
def test_bad_layouts(layout: list[str], match: str) -> None:
    with raises_input_error(tmo.FloorError, match):
        tmo.Floor.from_layout(layout)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{", "invalid JSON"),
        ("[1, 2]", "expected a JSON object"),
        ('{"name": "x"}', 'missing "layout"'),
        ('{"layout": ["w.e@e", 7]}', "layout row 1 is not a string"),
        ('{"layout": ["w.e@e"], "n_row": 3}', '"n_row" is 3 but the layout has 1'),
        ('{"layout": ["w.e@e"], "n_col": 4}', '"n_col" is 4 but the layout has 5'),
        ('{"layout": ["w.e@e"], "n_row": "one"}', '"n_row" is not an integer'),
        ('{"layout": ["w.e@?"]}', "unknown cell character '\\?'"),
    ],
)
def test_bad_floor_json(text: str, match: str) -> None:
    with raises_input_error(tmo.FloorError, match):
        tmo.Floor.from_json(text, name="input.json")


def test_bad_floor_file_names_the_path(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"layout": 3}')
    with raises_input_error(tmo.FloorError, "broken.json"):
        tmo.load_floor(path)


def test_missing_floor_file(tmp_path: Path) -> None:
    with pytest.raises(tmo.TmoIOError, match=r"nowhere\.json") as info:
        tmo.load_floor(tmp_path / "nowhere.json")
    assert isinstance(info.value, OSError)


@given(st.lists(st.text(alphabet=".ew@Tx", min_size=0, max_size=7), min_size=0, max_size=6))
def test_layout_parser_never_crashes(layout: list[str]) -> None:
    try:
        f = tmo.Floor.from_layout(layout)
    except tmo.FloorError:
        return
    assert f.layout == layout
    assert f.n_chutes >= 1
    assert len(f.workstations) >= 1


@given(st.text(max_size=60))
def test_json_parser_never_crashes(text: str) -> None:
    with contextlib.suppress(tmo.FloorError):
        tmo.Floor.from_json(text)


# --- problems and configurations ----------------------------------------------------------------------------


def test_too_many_robots(small_floor: tmo.Floor) -> None:
    free = small_floor.n_traversable
    tmo.Problem(small_floor, 5, free, 10)  # exactly full is fine
    with raises_input_error(tmo.ConfigError, f"{free + 1} robots do not fit on the {free} traversable cells"):
        tmo.Problem(small_floor, 5, free + 1, 10)
    with raises_input_error(tmo.ConfigError, "use at most 1564 robots"):
        tmo.Problem.setup(1).replace(n_agents=100_000)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((5, 0, 10), "n_agents = 0"),
        ((5, 10, 0), "horizon = 0"),
        ((1, 10, 10), "n_destinations = 1"),
        ((41, 10, 10), "n_destinations = 41 .* only 40 chutes"),
    ],
)
def test_bad_problem_sizes(small_floor: tmo.Floor, args: tuple[int, int, int], match: str) -> None:
    with raises_input_error(tmo.ConfigError, match):
        tmo.Problem(small_floor, *args)


def test_zero_horizon_in_replace(small_problem: tmo.Problem) -> None:
    with raises_input_error(tmo.ConfigError, "horizon = 0"):
        small_problem.replace(horizon=0)


@pytest.mark.parametrize("bad", [-1.0, float("nan")])
def test_negative_or_nan_weights(small_floor: tmo.Floor, bad: float) -> None:
    w = np.array([1.0, 1.0, bad, 1.0])
    with raises_input_error(tmo.ConfigError, f"weight 2 is {'NaN' if bad != bad else '-1'}"):
        tmo.Problem(small_floor, 4, 10, 10, weights=w)


def test_unknown_preset_and_setup() -> None:
    with raises_input_error(tmo.ConfigError, 'unknown preset "nope"'):
        tmo.SimConfig.preset("nope")
    with raises_input_error(tmo.ConfigError, 'unknown preset "fast"'):
        tmo.Problem.setup(1, "fast")
    for k in (0, 5):
        with raises_input_error(tmo.ConfigError, f"unknown setup {k}"):
            tmo.Problem.setup(k)
        with raises_input_error(tmo.ConfigError, f"unknown setup {k}"):
            tmo.Floor.study(k)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("alpha", -1.0, "alpha = -1"),
        ("alpha", float("nan"), "alpha = NaN"),
        ("closed_base", float("inf"), "closed_base = inf"),
        ("closed_coef", -2.0, "closed_coef = -2"),
        ("closed_noise_mean", -0.5, "closed_noise_mean = -0.5"),
        ("weight_noise_sigma", -0.1, "weight_noise_sigma = -0.1"),
        ("chute_capacity", 0, "chute_capacity = 0"),
    ],
)
def test_bad_config_values(field: str, value: float, match: str) -> None:
    with raises_input_error(tmo.ConfigError, match):
        tmo.SimConfig(**{field: value})
    with raises_input_error(tmo.ConfigError, match):
        tmo.SimConfig().replace(**{field: value})


def test_config_replace_unknown_field() -> None:
    with pytest.raises(TypeError, match=r"no field .speed."):
        tmo.SimConfig().replace(speed=2)


def test_config_is_keyword_only() -> None:
    with pytest.raises(TypeError):
        tmo.SimConfig(8.0)  # type: ignore[misc]


# --- mappings -----------------------------------------------------------------------------------------------


@pytest.fixture
def problem5(small_floor: tmo.Floor) -> tmo.Problem:
    return tmo.Problem(small_floor, 5, 10, 50)


@pytest.fixture
def theta5() -> np.ndarray:
    return np.arange(40) % 5


def test_mapping_wrong_length(problem5: tmo.Problem, theta5: np.ndarray) -> None:
    with raises_input_error(tmo.MappingError, "39 entries but the floor has 40 chutes"):
        tmo.Mapping(theta5[:39], problem5)
    with raises_input_error(tmo.MappingError, "30 entries but the floor has 40 chutes"):
        tmo.evaluate_batch(theta5[:30], problem5, check_plan=True)
    with raises_input_error(tmo.MappingError, "41 entries"):
        _core.evaluate_batch(problem5, np.zeros((2, 41), dtype=np.int64), check_plan=True)


@pytest.mark.parametrize(
    "call",
    [_core.evaluate_batch, _core.repair_batch, _core.measures_batch, _core.destination_spreads],
    ids=lambda f: f.__name__,
)
def test_batch_of_the_wrong_width_is_named(problem5: tmo.Problem, call: Any) -> None:
    with raises_input_error(tmo.MappingError, "30 entries but the floor has 40 chutes") as info:
        call(problem5, np.zeros((2, 30), dtype=np.int64))
    assert str(info.value) == (
        "thetas (a [2, 30] batch of mappings): each mapping has 30 entries but the floor has 40 chutes; "
        "give a [B, 40] array, one destination per chute"
    )


def test_traced_mapping_of_the_wrong_length_is_named(problem5: tmo.Problem) -> None:
    with raises_input_error(tmo.MappingError, "theta has 39 entries") as info:
        _core.trace_simulation(problem5, np.zeros(39, dtype=np.int64))
    message = "theta has 39 entries but the floor has 40 chutes; give one destination per chute"
    assert str(info.value) == message


def test_mapping_out_of_range(problem5: tmo.Problem, theta5: np.ndarray) -> None:
    bad = theta5.copy()
    bad[3], bad[5] = 7, -1
    with raises_input_error(tmo.MappingError, r"chute 3 -> 7, chute 5 -> -1"):
        tmo.Mapping(bad, problem5)
    with raises_input_error(tmo.MappingError, r"mapping 1 has destinations out of range: chute 3 -> 7"):
        tmo.evaluate_batch(np.stack([theta5, bad]), problem5, check_plan=True)


def test_mapping_destination_without_chute(problem5: tmo.Problem) -> None:
    theta = np.zeros(40, dtype=np.int64)
    theta[:3] = [1, 2, 4]
    with raises_input_error(tmo.MappingError, r"destination\(s\) 3 have no chute"):
        tmo.Mapping(theta, problem5)
    with raises_input_error(tmo.MappingError, r"destination\(s\) 3 have no chute"):
        tmo.evaluate_batch(theta, problem5, check_plan=True)


def test_mapping_recirculation_needs_a_chute(problem5: tmo.Problem) -> None:
    theta = np.arange(40) % 4  # destination 4 = recirculation has no chute
    with raises_input_error(tmo.MappingError, r"destination\(s\) 4 have no chute"):
        tmo.Mapping(theta, problem5)


def test_mapping_wrong_dtype_or_shape(problem5: tmo.Problem, theta5: np.ndarray) -> None:
    with raises_input_error(tmo.MappingError, "dtype float64"):
        tmo.Mapping(theta5.astype(float), problem5)
    with raises_input_error(tmo.MappingError, r"shape \(2, 40\)"):
        tmo.Mapping(np.stack([theta5, theta5]), problem5)
    with raises_input_error(tmo.MappingError, "dtype float64"):
        tmo.evaluate_batch(theta5.astype(float), problem5, check_plan=True)
    with raises_input_error(tmo.MappingError, r"shape \(0, 40\)"):
        tmo.evaluate_batch(np.zeros((0, 40), dtype=np.int64), problem5, check_plan=True)


def test_json_mapping_with_non_chute_ids(problem5: tmo.Problem, theta5: np.ndarray) -> None:
    data = tmo.Mapping(theta5, problem5).to_dict()
    data["0"] = [*data["0"], 0, 1]
    with raises_input_error(
        tmo.MappingError, r"cell id\(s\) 0, 1 that are not chutes of floor sortation_small"
    ):
        tmo.Mapping.from_json(json.dumps(data), problem5)


def test_n_sims_and_threads_must_be_positive(problem5: tmo.Problem, theta5: np.ndarray) -> None:
    with raises_input_error(tmo.ConfigError, "n_sims = 0"):
        tmo.evaluate_batch(theta5, problem5, n_sims=0, check_plan=True)
    with raises_input_error(tmo.ConfigError, "n_sims = 0"):
        _core.evaluate_batch(problem5, theta5[None, :], n_sims=0, check_plan=True)
    with raises_input_error(tmo.ConfigError, "n_threads = 0"):
        tmo.evaluate_batch(theta5, problem5, n_threads=0, check_plan=True)
    with raises_input_error(tmo.ConfigError, "n_threads = 0"):
        _core.evaluate_batch(problem5, theta5[None, :], n_threads=0, check_plan=True)


@pytest.mark.parametrize("seed", [-1, 2**64])
def test_seed_out_of_range(problem5: tmo.Problem, theta5: np.ndarray, seed: int) -> None:
    with raises_input_error(tmo.ConfigError, f"seed = {seed}"):
        tmo.evaluate_batch(theta5, problem5, seed=seed)


def test_largest_seed_is_accepted(problem5: tmo.Problem, theta5: np.ndarray) -> None:
    res = tmo.evaluate_batch(theta5, problem5, n_sims=1, seed=2**64 - 1, check_plan=True)
    assert res.seed == 2**64 - 1


@pytest.mark.parametrize(
    ("make", "name"),
    [
        (lambda f: tmo.Problem(f, 5, 10, -1), "horizon"),
        (lambda f: tmo.Problem(f, -5, 10, 100), "n_destinations"),
        (lambda f: tmo.Problem(f, 5, -10, 100), "n_agents"),
        (lambda f: tmo.SimConfig(chute_capacity=-1), "chute_capacity"),
        (lambda f: tmo.Floor.generate(21, 21, pitch=-2), "pitch"),
        (lambda f: tmo.Floor.generate(21, 21, corner=2, ws_offset=0), "ws_offset"),
    ],
)
def test_negative_integers_are_config_errors(small_floor: tmo.Floor, make: Any, name: str) -> None:
    with pytest.raises(tmo.ConfigError, match=name):
        make(small_floor)


def test_negative_indices_are_index_errors(small_floor: tmo.Floor) -> None:
    with pytest.raises(IndexError, match="-1"):
        small_floor.endpoints_of(-1)
    with pytest.raises(IndexError, match="outside"):
        small_floor.coords(-3)


def test_weights_accept_any_sequence(small_floor: tmo.Floor) -> None:
    as_list = tmo.Problem(small_floor, 4, 10, 100, weights=[4, 3, 2, 1])
    as_ints = tmo.Problem(small_floor, 4, 10, 100, weights=np.array([4, 3, 2, 1]))
    np.testing.assert_array_equal(as_list.weights, [0.4, 0.3, 0.2, 0.1])
    np.testing.assert_array_equal(as_ints.weights, as_list.weights)
