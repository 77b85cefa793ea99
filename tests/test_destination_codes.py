"""Destination codes: read from volumes files, kept in the problem record, shown in every output people read.

Integer ids keep working as before: the same volumes by index give the same problem and the same simulations.
"""

from __future__ import annotations

import csv
import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tmo
from tests.helpers import CrashError, fail_after
from tmo.operations.work_order import CODED_COLUMNS, COLUMNS, changed_chutes, write_work_order
from tmo.problem import (
    destination_label,
    load_problem,
    problem_from_dict,
    problem_to_dict,
    read_pinned,
    read_scenarios,
    read_volume_table,
    read_volumes,
    save_problem,
    with_extras,
)

#: The walkthrough's hall (docs/your-floor.md): six chutes, cells 35, 37, 39, 95, 97 and 99.
HALL = """type octile
height 9
width 15
map
...............
.S...E.E.E...S.
....E@E@E@E....
.....E.E.E.....
...............
.....E.E.E.....
....E@E@E@E....
.S...E.E.E...S.
...............
"""
CODES = ("LON", "MAN", "Leeds 2", "REC")
BY_CODE = "destination,volume\nLON,50\nMAN,30\nLeeds 2,15\nREC,5\n"
BY_INDEX = "destination,volume\n0,50\n1,30\n2,15\n3,5\n"
#: Today's mapping of the walkthrough's hall: two recirculation chutes.
TODAY = {"LON": [35, 37], "MAN": [39], "Leeds 2": [97], "REC": [95, 99]}
TODAY_BY_INDEX = {"0": [35, 37], "1": [39], "2": [97], "3": [95, 99]}


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "hall.map").write_text(HALL)
    (tmp_path / "by-code.csv").write_text(BY_CODE)
    (tmp_path / "by-index.csv").write_text(BY_INDEX)
    for name, volumes in (("coded", "by-code.csv"), ("plain", "by-index.csv")):
        data = {"floor": "hall.map", "volumes": volumes, "n_agents": 8, "horizon": 200}
        (tmp_path / f"{name}.json").write_text(json.dumps(data))
    (tmp_path / "today.json").write_text(json.dumps(TODAY))
    (tmp_path / "today-by-index.json").write_text(json.dumps(TODAY_BY_INDEX))
    return tmp_path


def _csv(tmp_path: Path, text: str, name: str = "v.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# --- the volumes reader -------------------------------------------------------------------------------------


def test_volumes_by_code_give_the_codes_in_row_order(tmp_path: Path) -> None:
    table = read_volume_table(_csv(tmp_path, BY_CODE), 4)
    assert table.volumes == [50.0, 30.0, 15.0, 5.0]
    assert table.codes == CODES
    assert read_volume_table(_csv(tmp_path, BY_CODE)).codes == CODES  # N from the rows
    assert read_volumes(_csv(tmp_path, BY_CODE)) == table.volumes


def test_volumes_by_index_are_read_as_before(tmp_path: Path) -> None:
    shuffled = "destination,volume\n2,15\n0,50\n3,5\n1,30\n"
    table = read_volume_table(_csv(tmp_path, shuffled), 4)
    assert table == ([50.0, 30.0, 15.0, 5.0], None)


def test_codes_are_stripped_like_every_cell(tmp_path: Path) -> None:
    assert read_volume_table(_csv(tmp_path, 'destination,volume\n LON , 1\n"Leeds 2",2\n')).codes == (
        "LON",
        "Leeds 2",
    )


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("destination,volume\nLON,1\nLON,2\n", r"row 3: destination 'LON' is listed twice \(also row 2\)"),
        ("destination,volume\nLON,1\n,2\n", "row 3: the destination is empty"),
        ("destination,volume\nLON,1\n7,2\n",
         r"row 3: '7' names a destination by index, but row 2 names one by code: .* write 'D7'"),
        ("destination,volume\n0,1\nMAN,2\n", "row 2: '0' names a destination by index, but row 3 names one"),
        ("destination,volume\nLON,x\nMAN,1\n", "row 2: 'x' is not a number"),
        ("destination,volume\nLON,0\nMAN,0\n", "every volume is 0"),
        ("destination,volume\nLON,1,2\n", "row 2: expected 'destination,volume'"),
    ],
)  # fmt: skip
def test_bad_volumes_by_code_name_the_file_and_row(tmp_path: Path, text: str, match: str) -> None:
    path = _csv(tmp_path, text)
    with pytest.raises(tmo.ConfigError, match=match) as caught:
        read_volume_table(path)
    assert str(path) in str(caught.value)


def test_volumes_by_code_must_match_n(tmp_path: Path) -> None:
    with pytest.raises(tmo.ConfigError, match="4 destinations named by code, but the problem has N = 5"):
        read_volume_table(_csv(tmp_path, BY_CODE), 5)


# --- codes in the problem record ----------------------------------------------------------------------------


def test_a_problem_file_keeps_the_codes_through_its_record(folder: Path, tmp_path: Path) -> None:
    problem = load_problem(folder / "coded.json")
    assert problem.n_destinations == 4  # n_destinations left out: the volumes' rows give it
    assert problem.destination_codes == CODES
    data = problem_to_dict(problem)
    assert data["destination_codes"] == list(CODES)
    assert list(data)[list(data).index("weights") + 1] == "destination_codes"
    again = problem_from_dict(json.loads(json.dumps(data)))
    assert again.destination_codes == CODES
    assert problem_to_dict(again) == data
    save_problem(problem, tmp_path / "saved.json")
    assert tmo.Problem.load(tmp_path / "saved.json").destination_codes == CODES
    assert tmo.Problem.from_dict(problem.to_dict()).destination_codes == CODES


def test_a_record_without_codes_loads_and_writes_none(folder: Path) -> None:
    problem = load_problem(folder / "plain.json")
    assert problem.destination_codes is None
    data = problem_to_dict(problem)
    assert "destination_codes" not in data
    assert problem_from_dict(data).destination_codes is None


def test_the_same_volumes_by_index_and_by_code_are_the_same_problem(folder: Path) -> None:
    coded, plain = load_problem(folder / "coded.json"), load_problem(folder / "plain.json")
    before = tmo.Problem(
        tmo.load_floor(folder / "hall.map"), 4, 8, 200, weights=[50, 30, 15, 5]
    )  # as tmo built it before
    record = problem_to_dict(coded)
    assert record.pop("destination_codes") == list(CODES)
    assert record == problem_to_dict(plain) == problem_to_dict(before)
    theta = tmo.Mapping.load(folder / "today-by-index.json", plain).theta
    assert np.array_equal(tmo.Mapping.load(folder / "today.json", coded).theta, theta)
    runs = [tmo.evaluate_batch(theta[None], p, n_sims=3, seed=5) for p in (coded, plain, before)]
    for name in ("throughput", "sorted", "recirculated", "closures"):
        first = np.asarray(getattr(runs[0], name))
        assert all(np.array_equal(first, np.asarray(getattr(r, name))) for r in runs[1:]), name


def test_codes_given_as_a_list_beside_a_list_of_volumes() -> None:
    data = {"floor": {"bundled": "sortation_small"}, "volumes": [4, 3, 2, 1], "n_agents": 10, "horizon": 50,
            "destination_codes": ["A", "B", "C", "R"]}  # fmt: skip
    assert problem_from_dict(data).destination_codes == ("A", "B", "C", "R")
    setup = problem_from_dict({"setup": 2, "destination_codes": [f"D{k}" for k in range(42)]})
    assert setup.destination_codes == tuple(f"D{k}" for k in range(42))


@pytest.mark.parametrize(
    ("codes", "match"),
    [
        (["A", "B", "C"], "3 codes for N = 4 destinations"),
        (["A", "B", "A", "R"], "destinations 0 and 2 both have the code 'A'"),
        (["A", "", "C", "R"], "code 1 is ''; a code is a non-empty string"),
        (["A", " B", "C", "R"], "without leading or trailing spaces"),
        (["A", "7", "C", "R"], "code 1 is '7', a whole number, which reads as a destination index.*'D7'"),
        (["A", 2, "C", "R"], "code 1 is 2, not a string"),
        ("ABCR", "must be a list of N strings"),
    ],
)
def test_bad_codes_in_a_record_are_config_errors(codes: object, match: str) -> None:
    data = {"floor": {"bundled": "sortation_small"}, "volumes": [4, 3, 2, 1], "n_agents": 10, "horizon": 50,
            "destination_codes": codes}  # fmt: skip
    with pytest.raises(tmo.ConfigError, match=match) as caught:
        problem_from_dict(data)
    assert "destination_codes" in str(caught.value)


def test_codes_in_the_volumes_file_and_the_record_are_refused(folder: Path) -> None:
    data = json.loads((folder / "coded.json").read_text()) | {"destination_codes": list(CODES)}
    with pytest.raises(tmo.ConfigError, match="names its destinations by code: drop 'destination_codes'"):
        problem_from_dict(data, base=folder)


def test_the_problem_holds_the_codes_and_every_problem_derived_from_it_keeps_them(folder: Path) -> None:
    problem = load_problem(folder / "coded.json")
    assert problem.replace(horizon=10).destination_codes == CODES
    assert problem.replace(weights=[1, 1, 1, 1], n_agents=4).destination_codes == CODES
    assert problem.replace(destination_codes=["A", "B", "C", "R"]).destination_codes == ("A", "B", "C", "R")
    assert problem.replace(destination_codes=[]).destination_codes is None  # [] removes them
    assert problem.destination_codes == CODES  # replace leaves its problem alone
    (folder / "pins.csv").write_text("cell,destination\n99,REC\n")
    pinned = with_extras(problem, {"pinned": "pins.csv"}, folder)
    assert pinned.pinned == {5: 3}
    assert pinned.destination_codes == CODES
    assert pinned.replace(disabled=[], pinned={}).destination_codes == CODES
    assert load_problem(folder / "plain.json").destination_codes is None


def test_codes_given_to_the_constructor() -> None:
    plain = tmo.Problem(tmo.Floor.small(), 3, 10, 50)
    coded = tmo.Problem(tmo.Floor.small(), 3, 10, 50, destination_codes=["A", "B", "R"])
    assert plain.destination_codes is None
    assert coded.destination_codes == ("A", "B", "R")
    assert destination_label(coded, 1) == "destination B"
    assert destination_label(plain, 1) == "destination 1"
    assert problem_to_dict(coded) == problem_to_dict(plain) | {"destination_codes": ["A", "B", "R"]}
    with pytest.raises(TypeError):
        tmo.Problem(tmo.Floor.small(), 3, 10, 50, None, None, None, None, None, ["A", "B", "R"])  # type: ignore[call-arg]


@pytest.mark.parametrize(
    ("codes", "match"),
    [
        (["A", "B", "C"], "3 codes for N = 4 destinations; give one code per destination, recirculation"),
        (("A", "B", "A", "R"), "destinations 0 and 2 both have the code 'A'"),
        (["A", "", "C", "R"], "code 1 is ''; a code is a non-empty string"),
        (["A", "B\t", "C", "R"], r"code 1 is 'B\\t'; .* without leading or trailing spaces"),
        (["A", "-3", "C", "R"], r"code 1 is '-3', a whole number, .* \(e.g. 'D-3'\)"),
        (["A", b"B", "C", "R"], "code 1 is b'B', not a string"),
        ({"A": 1}, "must be a list of N strings"),
    ],
)
def test_bad_codes_given_to_the_constructor_or_replace_are_config_errors(codes: object, match: str) -> None:
    plain = tmo.Problem(tmo.Floor.small(), 4, 10, 50)
    with pytest.raises(tmo.ConfigError, match=match):
        tmo.Problem(tmo.Floor.small(), 4, 10, 50, destination_codes=codes)  # type: ignore[arg-type]
    with pytest.raises(tmo.ConfigError, match=match):
        plain.replace(destination_codes=codes)  # type: ignore[arg-type]


def test_scenario_problems_keep_the_codes(folder: Path) -> None:
    (folder / "scenarios.csv").write_text("destination,week,peak\nREC,1,1\nLON,5,9\nMAN,3,3\nLeeds 2,1,2\n")
    problem = with_extras(load_problem(folder / "coded.json"), {"scenarios": "scenarios.csv"}, folder)
    assert [name for name, _, _ in problem.scenarios] == ["week", "peak"]
    for k in range(2):
        assert problem.scenario_problem(k).destination_codes == CODES
    assert problem.replace(scenarios=[]).destination_codes == CODES


def test_pickled_problems_keep_their_codes(folder: Path) -> None:
    problem = load_problem(folder / "coded.json")
    (folder / "pins.csv").write_text("cell,destination\n99,REC\n")
    pinned = with_extras(problem, {"pinned": "pins.csv"}, folder)
    for protocol in range(pickle.HIGHEST_PROTOCOL + 1):
        again = pickle.loads(pickle.dumps(pinned, protocol=protocol))
        assert again.destination_codes == CODES
        assert problem_to_dict(again) == problem_to_dict(pinned)
    plain = load_problem(folder / "plain.json")
    assert pickle.loads(pickle.dumps(plain)).destination_codes is None
    assert problem_to_dict(pickle.loads(pickle.dumps(plain))) == problem_to_dict(plain)


def test_mappings_of_problems_that_differ_only_in_codes_are_one_batch(folder: Path) -> None:
    coded, plain = load_problem(folder / "coded.json"), load_problem(folder / "plain.json")
    theta = tmo.Mapping.load(folder / "today-by-index.json", plain).theta
    mixed = tmo.evaluate_batch([tmo.Mapping(theta, coded), tmo.Mapping(theta, plain)], n_sims=2, seed=1)
    alone = tmo.evaluate_batch(np.stack([theta, theta]), plain, n_sims=2, seed=1)
    assert np.array_equal(np.asarray(mixed.throughput), np.asarray(alone.throughput))
    other = tmo.Mapping(theta, coded.replace(horizon=100))
    with pytest.raises(tmo.InputError, match=r"they differ in horizon \(200, 100\)"):
        tmo.evaluate_batch([tmo.Mapping(theta, coded), other], n_sims=1)


# --- other files that name destinations ---------------------------------------------------------------------


def test_pinned_chutes_by_code(folder: Path) -> None:
    floor = tmo.load_floor(folder / "hall.map")
    assert read_pinned(_csv(folder, "cell,destination\n99,REC\n35,Leeds 2\n"), floor, CODES) == {5: 3, 0: 2}
    unknown = r"row 2: unknown destination code 'rec'; the problem's codes are LON, MAN, Leeds 2, REC \(codes"
    with pytest.raises(tmo.ConfigError, match=unknown):
        read_pinned(_csv(folder, "cell,destination\n99,rec\n"), floor, CODES)
    with pytest.raises(
        tmo.ConfigError, match=r"row 3: '0' names a destination by index, but .*row 2 names one"
    ):
        read_pinned(_csv(folder, "cell,destination\n99,REC\n35,0\n"), floor, CODES)
    with pytest.raises(tmo.ConfigError, match="row 2: 'REC' is not an integer destination index, and the "
                       "problem names no destination by code"):  # fmt: skip
        read_pinned(_csv(folder, "cell,destination\n99,REC\n"), floor)


def test_volume_scenarios_by_code(folder: Path) -> None:
    text = "destination,week,peak\nREC,1,1\nLON,5,9\nMAN,3,3\nLeeds 2,1,2\n"
    [week, peak] = read_scenarios(_csv(folder, text), 4, CODES)
    assert week == ("week", 1.0, [5.0, 3.0, 1.0, 1.0])
    assert peak[2] == [9.0, 3.0, 2.0, 1.0]
    with pytest.raises(tmo.ConfigError, match=r"destinations \['REC'\] have no row \(give every code\)"):
        read_scenarios(_csv(folder, "destination,a\nLON,1\nMAN,1\nLeeds 2,1\n"), 4, CODES)
    with pytest.raises(tmo.ConfigError, match="row 3: destination 'LON' is listed twice"):
        read_scenarios(_csv(folder, "destination,a\nLON,1\nLON,1\n"), 4, CODES)


def test_mappings_by_code_by_index_and_the_codes_tmo_writes(folder: Path) -> None:
    problem = load_problem(folder / "coded.json")
    by_code = tmo.Mapping.load(folder / "today.json", problem)
    assert by_code == tmo.Mapping.load(folder / "today-by-index.json", problem)
    written = by_code.to_dict()
    assert written == TODAY_BY_INDEX | {"destination_codes": dict(zip("0123", CODES, strict=True))}
    assert list(written)[-1] == "destination_codes"
    assert by_code.to_dict(codes=False) == TODAY_BY_INDEX  # the study's format alone
    by_code.save(folder / "saved.json")
    assert tmo.Mapping.load(folder / "saved.json", problem) == by_code
    plain = load_problem(folder / "plain.json")
    assert tmo.Mapping.load(folder / "saved.json", plain) == by_code  # the codes only label the file there
    assert tmo.Mapping(by_code.theta, plain).to_dict() == TODAY_BY_INDEX


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"LON": [35, 37], "1": [39], "Leeds 2": [97], "REC": [95, 99]},
         "mapping key '1': '1' names a destination by index, but mapping key 'LON' names one by code"),
        ({"LON": [35, 37], "MAN": [39], "LDS": [97], "REC": [95, 99]}, "unknown destination code 'LDS'"),
        (TODAY_BY_INDEX | {"destination_codes": {"0": "LON", "1": "MAN", "2": "LDS", "3": "REC"}},
         "name destination 2 'LDS', but the problem names it 'Leeds 2': is the mapping for another problem"),
        (TODAY_BY_INDEX | {"destination_codes": ["LON"]}, "is an object"),
        ({"LON": [35, 37], "MAN": [39, 39], "Leeds 2": [97], "REC": [95, 99]},
         "chute cell 39 is listed for destinations MAN and MAN"),
        ({"LON": [35, 37, 39, 97], "MAN": [95, 99], "Leeds 2": [], "REC": []},
         "destination Leeds 2, destination REC have no chute"),
    ],
)  # fmt: skip
def test_bad_mappings_by_code_are_mapping_errors(folder: Path, data: dict[str, object], match: str) -> None:
    problem = load_problem(folder / "coded.json")
    with pytest.raises(tmo.MappingError, match=match):
        tmo.Mapping.from_dict(data, problem)


def test_a_mapping_by_code_needs_a_problem_with_codes(folder: Path) -> None:
    message = "mapping key 'LON' is not a destination index, and the problem names no destination by code"
    with pytest.raises(tmo.MappingError, match=message):
        tmo.Mapping.load(folder / "today.json", load_problem(folder / "plain.json"))


# --- outputs: work orders, legends, --json ------------------------------------------------------------------


def test_work_orders_carry_the_codes(folder: Path) -> None:
    problem = load_problem(folder / "coded.json")
    today = tmo.Mapping.load(folder / "today.json", problem)
    new = tmo.mapping.repair(today.theta, problem)
    assert isinstance(new, tmo.Mapping)
    [change] = changed_chutes(today, new)
    assert (change.old, change.old_code, change.new_code) == (3, "REC", CODES[change.new])
    write_work_order([change], folder / "order.csv")
    with (folder / "order.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames or ()) == CODED_COLUMNS
        [row] = list(reader)
    assert (row["old_destination"], row["old_code"], row["new_code"]) == ("3", "REC", CODES[change.new])
    plain = load_problem(folder / "plain.json")
    plain_today = tmo.Mapping.load(folder / "today-by-index.json", plain)
    plain_new = tmo.mapping.repair(plain_today.theta, plain)
    assert isinstance(plain_new, tmo.Mapping)
    [bare] = changed_chutes(plain_today, plain_new)
    assert (bare.old_code, bare.new_code) == (None, None)
    assert tuple(bare.row(1)) == COLUMNS
    assert tuple(change.row(1)) == CODED_COLUMNS


def test_replay_page_and_picture_legends_name_the_codes(folder: Path) -> None:
    from tmo.viz.html import page_data
    from tmo.viz.trace import trace

    problem = load_problem(folder / "coded.json")
    m = tmo.Mapping.load(folder / "today.json", problem)
    labels = [e["label"] for e in page_data(trace(m, horizon=20))["legend"]]
    assert labels == ["destination LON (50.0% of volume)", "destination MAN (30.0% of volume)",
                      "destination Leeds 2 (15.0% of volume)", "recirculation (destination REC)"]  # fmt: skip
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tmo.viz.plots import plot_mapping

    ax = plot_mapping(m)
    legend = ax.get_legend()
    assert legend is not None
    texts = [t.get_text() for t in legend.get_texts()]
    plt.close("all")
    assert "destination LON (50.0%)" in texts
    assert "destination Leeds 2 (15.0%)" in texts
    assert "recirculation (destination REC)" in texts


def _tmo(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tmo", *args], cwd=cwd, capture_output=True, text=True,
                          check=False)  # fmt: skip


def test_json_outputs_carry_the_codes(folder: Path) -> None:
    out = _tmo(folder, "evaluate", "today.json", "--problem", "coded.json", "--sims", "1", "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["problem"]["destination_codes"] == list(CODES)
    assert "destination REC (recirculation) has 2 chutes" in out.stderr
    out = _tmo(folder, "evaluate", "today-by-index.json", "--problem", "plain.json", "--sims", "1", "--json")
    assert "destination_codes" not in json.loads(out.stdout)["problem"]
    run = ["--evals", "30", "--sims", "1", "--work-order-sims", "2", "--out", "run", "--no-progress"]
    out = _tmo(folder, "optimize", "--problem", "coded.json", "--from", "today.json", *run, "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["problem"]["destination_codes"] == list(CODES)
    for row in result["work_order"]:
        assert row["old_code"] == CODES[row["old_destination"]]
        assert row["new_code"] == CODES[row["new_destination"]]
    config = json.loads((folder / "run" / "config.json").read_text())
    assert config["problem"]["destination_codes"] == list(CODES)
    assert json.loads((folder / "run" / "best.json").read_text())["destination_codes"]["3"] == "REC"
    assert tmo.RunFolder.open(folder / "run").problem().destination_codes == CODES


def test_the_command_line_reads_volumes_by_code_without_a_problem_file(folder: Path) -> None:
    out = _tmo(folder, "evaluate", "today.json", "--floor", "hall.map", "--weights", "by-code.csv",
               "--agents", "8", "--horizon", "200", "--sims", "1", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["problem"]["destination_codes"] == list(CODES)
    out = _tmo(folder, "evaluate", "today.json", "--floor", "hall.map", "--weights", "by-code.csv",
               "--destinations", "5", "--sims", "1")  # fmt: skip
    assert out.returncode == 2
    assert "by-code.csv: 4 destinations named by code, but the problem has N = 5" in out.stderr


def test_a_resumed_run_folder_keeps_the_codes(folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    problem, config = load_problem(folder / "coded.json"), tmo.EAConfig(lam=4, n_evals=24, n_sims=1, seed=3)
    whole = tmo.run_ea(problem, config, out=folder / "whole", progress=False)
    fail_after(monkeypatch, 2)
    with pytest.raises(CrashError):
        tmo.run_ea(problem, config, out=folder / "cut", progress=False)
    monkeypatch.undo()
    assert tmo.RunFolder.open(folder / "cut").problem().destination_codes == CODES
    out = _tmo(folder, "optimize", "--resume", "cut", "--no-progress", "--json")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["problem"]["destination_codes"] == list(CODES)
    assert result["n_evals"] == whole.n_evals
    best = json.loads((folder / "cut" / "best.json").read_text())
    assert best == whole.best.to_dict() == json.loads((folder / "whole" / "best.json").read_text())
    assert best["destination_codes"] == dict(zip("0123", CODES, strict=True))
    assert tmo.RunFolder.open(folder / "cut").problem().destination_codes == CODES
