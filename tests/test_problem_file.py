"""The problem record and problem files (tmo.problem, Problem.to_dict/from_dict/save/load): the one JSON form,
round trips, references, checks, errors."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

import tmo
from tmo.problem import SCHEMA, layout_sha256, problem_from_dict, problem_to_dict, read_volumes

SMALL = {"floor": {"bundled": "sortation_small"}}


@pytest.mark.parametrize(
    "problem",
    [
        tmo.Problem.setup(2, "published"),
        tmo.Problem(
            tmo.Floor.small(), 10, 40, 300, weights=np.arange(1.0, 11.0), config=tmo.SimConfig(alpha=3.0)
        ),
    ],
    ids=["setup2", "small"],
)
def test_round_trip_is_the_same_problem(problem: tmo.Problem, tmp_path: Path) -> None:
    back = tmo.Problem.from_dict(json.loads(json.dumps(problem.to_dict())))
    assert repr(back) == repr(problem)
    assert back.floor.layout == problem.floor.layout
    np.testing.assert_array_equal(back.weights, problem.weights)
    assert back.config == problem.config
    problem.save(tmp_path / "p.json")
    loaded = tmo.Problem.load(tmp_path / "p.json")
    np.testing.assert_array_equal(loaded.weights, problem.weights)
    m = tmo.mapping.random_valid(problem, seed=0).theta[None, :]
    a = tmo.evaluate_batch(m, problem.replace(horizon=100), n_sims=2)
    b = tmo.evaluate_batch(m, loaded.replace(horizon=100), n_sims=2)
    np.testing.assert_array_equal(a.pickups, b.pickups)


def test_references_are_relative_to_the_file(tmp_path: Path) -> None:
    (tmp_path / "floors").mkdir()
    (tmp_path / "floors" / "hall.json").write_text(tmo.Floor.small().to_json())
    (tmp_path / "v.csv").write_text("destination,volume\n" + "".join(f"{d},{d + 1}\n" for d in range(5)))
    data = {"floor": "floors/hall.json", "volumes": "v.csv", "n_destinations": 5, "n_agents": 30,
            "horizon": 50, "preset": "published", "config": {"alpha": 2.0}}  # fmt: skip
    (tmp_path / "p.json").write_text(json.dumps(data))
    p = tmo.Problem.load(tmp_path / "p.json")
    np.testing.assert_allclose(p.weights, np.arange(1, 6) / 15)
    assert p.config == tmo.SimConfig.preset("published").replace(alpha=2.0)
    setup = problem_from_dict({"setup": 1, "n_agents": 300})
    assert (setup.n_agents, setup.n_destinations) == (300, 100)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (
            {"floor": {"bundled": "sortation_small"}, "n_destinations": 5, "n_agents": 30, "colour": 1},
            "unknown",
        ),
        ({"floor": {"bundled": "nope"}, "n_destinations": 5, "n_agents": 30}, "no bundled floor"),
        ({"floor": {"bundled": "sortation_small"}, "n_agents": 30}, "needs 'n_destinations'"),
        (
            {"floor": {"bundled": "sortation_small"}, "n_destinations": True, "n_agents": 30},
            "must be an integer",
        ),
        ({"setup": 1, "floor": "x.map"}, "takes its floor"),
        (
            {"floor": {"bundled": "sortation_small"}, "n_destinations": 5, "n_agents": 30, "preset": "x"},
            "preset",
        ),
    ],
)
def test_bad_problem_data_is_a_config_error(data: dict[str, object], match: str) -> None:
    with pytest.raises(tmo.ConfigError, match=match):
        tmo.Problem.from_dict(data)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("dest,vol\n0,1\n", "header"),
        ("destination,volume\n0,1\n0,2\n", "listed twice"),
        ("destination,volume\n0,1\n2,1\n", r"destinations \[1\] have no row"),
        ("destination,volume\n0,-1\n1,1\n", "finite number >= 0"),
        ("destination,volume\n0,0\n1,0\n", "every volume is 0"),
        ("destination,volume\n0,x\n", "row 2: 'x' is not a number"),
        ("destination,volume\n0,1\nx,1\n", "row 2: '0' names a destination by index, but row 3 names one"),
        ("destination,volume\n0,1,2\n", "row 2: expected 'destination,volume'"),
    ],
)
def test_bad_volume_files_name_the_row(tmp_path: Path, text: str, match: str) -> None:
    (tmp_path / "v.csv").write_text(text)
    with pytest.raises(tmo.ConfigError, match=match):
        read_volumes(tmp_path / "v.csv")


def test_the_json_form_is_self_contained() -> None:
    problem = tmo.Problem(tmo.Floor.small(), 10, 40, 300, disabled=[0], pinned={5: 2, 1: 3},
                          scenarios=[("a", 1, list(range(1, 11))), ("b", 3, [1] * 10)])  # fmt: skip
    data = problem_to_dict(problem)
    assert list(data) == ["schema", "floor", "n_destinations", "n_agents", "horizon", "weights", "config",
                          "disabled", "pinned", "scenarios"]  # fmt: skip
    assert data["schema"] == SCHEMA == 1
    floor = tmo.Floor.small()
    assert data["floor"] == {"name": floor.name, "rows": floor.rows, "cols": floor.cols,
                             "n_chutes": floor.n_chutes, "layout_sha256": layout_sha256(floor),
                             "layout": list(floor.layout)}  # fmt: skip
    assert layout_sha256(floor) == hashlib.sha256("\n".join(floor.layout).encode()).hexdigest()
    assert (data["n_destinations"], data["n_agents"], data["horizon"]) == (10, 40, 300)
    assert data["weights"] == list(problem.weights)
    assert data["config"] == problem.config.to_dict()
    assert data["disabled"] == [0]
    assert data["pinned"] == [[1, 3], [5, 2]]
    assert [s["name"] for s in data["scenarios"]] == ["a", "b"]
    assert data["scenarios"][1]["probability"] == 0.75
    assert tmo.problem.problem_to_dict(problem) == data == problem.to_dict()
    back = problem_from_dict(json.loads(json.dumps(data)))
    assert problem_to_dict(back) == data
    # two problems that simulate alike have equal forms; any difference shows
    assert problem_to_dict(tmo.Problem(tmo.Floor.small(), 10, 40, 300)) == problem_to_dict(
        tmo.Problem(tmo.Floor.small(), 10, 40, 300)
    )
    assert problem_to_dict(problem.replace(horizon=301)) != data
    assert problem_to_dict(problem.replace(config=tmo.SimConfig(alpha=2.0))) != data


def test_a_floor_object_checks_what_it_states() -> None:
    data = problem_to_dict(tmo.Problem(tmo.Floor.small(), 10, 40, 300))
    for key, wrong in (("layout_sha256", "0" * 64), ("rows", 3), ("cols", 4), ("n_chutes", 41)):
        bad = json.loads(json.dumps(data))
        bad["floor"][key] = wrong
        with pytest.raises(tmo.ConfigError, match=rf"floor\.{key} is .*edited or damaged"):
            problem_from_dict(bad)
    # the checks apply to a bundled floor (or a floor file) too
    bundled = {"bundled": "sortation_small", "layout_sha256": data["floor"]["layout_sha256"]}
    assert problem_from_dict({**data, "floor": bundled}).floor.layout == tmo.Floor.small().layout
    with pytest.raises(tmo.ConfigError, match="layout_sha256"):
        problem_from_dict({**data, "floor": {"bundled": "sortation_small", "layout_sha256": "x"}})


@pytest.mark.parametrize(
    ("floor", "match"),
    [
        ({"bundled": "sortation_small", "colour": 1}, "floor object gives one of"),
        ({"bundled": "sortation_small", "layout": ["w@e"]}, "floor object gives one of"),
        ({"name": "x"}, "floor object gives one of"),
        ({"layout": "w@e"}, "list of row strings"),
        (3, "file path or an object"),
    ],
)
def test_bad_floor_objects_are_config_errors(floor: object, match: str) -> None:
    with pytest.raises(tmo.ConfigError, match=match):
        problem_from_dict({"floor": floor, "n_destinations": 5, "n_agents": 30})


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"schema": 2}, "schema 2; this tmo reads schema 1"),
        ({"schema": True}, "schema True"),
        ({"weights": ["a"] * 10}, "list of N numbers"),
        ({"weights": [1.0] * 10, "volumes": [1.0] * 10}, "not both"),
        ({"config": {"alpha": 2.0, "colour": 1}}, "colour"),
        ({"config": [1]}, "object of SimConfig fields"),
        ({"pinned": [[1, 2.5]]}, "list of \\[chute, destination\\] pairs"),
        ({"disabled": [True]}, "list of chute indices"),
        ({"scenarios": [{"name": "a"}]}, "needs 'name' and 'weights'"),
    ],
)
def test_bad_fields_are_config_errors(change: dict[str, object], match: str) -> None:
    data = problem_to_dict(tmo.Problem(tmo.Floor.small(), 10, 40, 300)) | change
    with pytest.raises(tmo.ConfigError, match=match):
        problem_from_dict(data)


def test_a_problem_file_that_is_not_json_names_the_file(tmp_path: Path) -> None:
    (tmp_path / "p.json").write_text("{floor: 1}")
    with pytest.raises(tmo.ConfigError, match=r"problem .*p\.json is not valid JSON .*fix the JSON syntax"):
        tmo.Problem.load(tmp_path / "p.json")
    with pytest.raises(tmo.ConfigError, match="a problem must be a JSON object, got list"):
        problem_from_dict([1])  # type: ignore[arg-type]


def test_the_package_example_runs() -> None:
    import doctest

    import tmo.problem

    results = doctest.testmod(tmo.problem)
    assert results.attempted >= 4
    assert results.failed == 0


# --- hostile problem files ----------------------------------------------------------------------------------


def _problem_file(tmp_path: Path, data: object) -> Path:
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


@pytest.mark.parametrize("where", ["problem", "floor", "volumes", "disabled"])
def test_a_fifo_is_refused_before_it_is_opened(tmp_path: Path, where: str) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # opening it to read would wait for a writer forever
    data = {**SMALL, "n_destinations": 10, "n_agents": 30}
    if where == "problem":
        path = fifo
    else:
        key = {"floor": "floor", "volumes": "volumes", "disabled": "disabled"}[where]
        path = _problem_file(tmp_path, data | {key: "fifo"})
    with pytest.raises(tmo.TmoIOError, match=r"is a FIFO \(named pipe\), not a regular file"):
        tmo.problem.load_problem(path)


def test_a_file_past_the_size_limit_is_refused_before_it_is_read(tmp_path: Path) -> None:
    path = tmp_path / "huge.json"
    with path.open("wb") as f:
        f.truncate(3 * 2**30)  # 3 GB, sparse: reading it whole would exhaust memory
    with pytest.raises(tmo.ConfigError, match=r"huge.json is larger than \d+ bytes"):
        tmo.problem.load_problem(path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[" * 100_000 + "]" * 100_000, "nests lists or objects more than 32 deep"),
        ('{"floor": {"bundled": "sortation_small"}, "weights": [NaN]}', "NaN, which is not a JSON number"),
        ('{"horizon": Infinity}', "Infinity, which is not a JSON number"),
        ('{"horizon": 1e400}', "1e400, a number too large for a float"),
        ('{"horizon": ' + "9" * 5000 + "}", "an integer of 5000 digits"),
    ],
)
def test_json_that_python_would_choke_on_is_a_config_error(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(tmo.ConfigError, match=match):
        tmo.problem.load_problem(_problem_file(tmp_path, text))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"config": {"alpha": "high"}}, r"config.alpha must be a number, got 'high'"),
        ({"config": {"chute_capacity": 2.5}}, r"config.chute_capacity must be an integer"),
        ({"config": {"legacy_weights": 1}}, r"config.legacy_weights must be true or false"),
        ({"config": {"nope": 1}}, r"config.nope is not a SimConfig field"),
        ({"floor": {"path": 7}}, "floor path must be a string"),
        ({"floor": {"bundled": ["x"]}}, "'bundled' must be a floor's name"),
        ({"scenarios": [{"name": "a", "weights": ["x"] * 10}]}, "scenario 0 needs 'name' and 'weights'"),
        ({"scenarios": [{"name": "a", "weights": [10**400] * 10}]}, "scenario 0 holds an integer too large"),
        ({"weights": [10**400] * 10}, "integer too large for a float"),
    ],
)
def test_values_of_the_wrong_type_name_the_field(change: dict[str, object], match: str) -> None:
    data = problem_to_dict(tmo.Problem(tmo.Floor.small(), 10, 40, 300)) | change
    with pytest.raises(tmo.ConfigError, match=match):
        problem_from_dict(data)


def test_a_cell_id_past_any_integer_type_is_not_a_chute(tmp_path: Path) -> None:
    (tmp_path / "off.csv").write_text("cell\n100000000000000000000000\n")
    with pytest.raises(tmo.ConfigError, match=r"off.csv, row 2: cell 1(0){23} is not a chute"):
        tmo.problem.read_disabled(tmp_path / "off.csv", tmo.Floor.small())
