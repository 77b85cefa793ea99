"""Today's mapping outside the volume bounds: evaluated as it is with a warning, repaired chute by chute.

The floor is the walkthrough's (docs/your-floor.md), whose volumes and mappings name destinations by code.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tmo
from tests.helpers import REPO
from tmo.problem import load_problem
from tmo.problem.files import read_disabled, read_pinned

DATA = REPO / "docs" / "your-floor"
#: Two recirculation chutes (cells 95 and 99) where REC's bound (destination 3) allows one.
TODAY = {"LON": [35, 37], "MAN": [39], "LDS": [97], "REC": [95, 99]}
#: Within the bounds.
VALID = {"LON": [35, 37], "MAN": [39, 95], "LDS": [97], "REC": [99]}
WARNING = (
    "warning: today.json: destination REC (recirculation) has 2 chutes, more than its volume bound U = 1 "
    "(delta 1.5); evaluated as it is"
)


@pytest.fixture
def hall(tmp_path: Path) -> Path:
    work = tmp_path / "hall"
    shutil.copytree(DATA, work)
    (work / "today.json").write_text(json.dumps(TODAY))
    (work / "valid.json").write_text(json.dumps(VALID))
    return work


def _tmo(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tmo", *args, "--problem", "problem.json"],
        cwd=cwd, capture_output=True, text=True, check=False,
    )  # fmt: skip


def _warnings(out: subprocess.CompletedProcess[str]) -> list[str]:
    return [line for line in out.stderr.splitlines() if line.startswith("warning: ")]


def test_evaluate_warns_and_simulates_today_as_it_is(hall: Path) -> None:
    out = _tmo(hall, "evaluate", "today.json", "--sims", "2", "--json")
    assert out.returncode == 0, out.stderr
    [warning] = _warnings(out)
    assert warning.startswith(WARNING)
    problem = load_problem(hall / "problem.json")
    theta = tmo.Mapping.load(hall / "today.json", problem).theta
    expected = tmo.evaluate_batch(theta[None], problem, n_sims=2, seed=0).throughput[0]
    assert json.loads(out.stdout)["throughput"]["per_sim"] == pytest.approx(expected.tolist(), abs=1e-12)
    assert _warnings(_tmo(hall, "evaluate", "valid.json", "--sims", "1")) == []


def test_compare_and_replay_warn_too(hall: Path) -> None:
    out = _tmo(hall, "compare", "today.json", "valid.json", "--sims", "2")
    assert out.returncode == 0, out.stderr
    assert [w[: len(WARNING)] for w in _warnings(out)] == [WARNING]
    out = _tmo(hall, "replay", "today.json", "--horizon", "20", "--out", "r.html")
    assert out.returncode == 0, out.stderr
    assert [w[: len(WARNING)] for w in _warnings(out)] == [WARNING]


def test_repair_names_each_chute_it_changed_and_why(hall: Path) -> None:
    out = _tmo(hall, "repair", "today.json", "--out", "fixed.json")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "today.json was invalid: 1 of 6 chutes changed (flow repair)"
    assert lines[1].startswith("  chute ")
    assert ": destination REC -> destination " in lines[1]
    assert lines[1].endswith(
        ": destination REC (recirculation) had 2 chutes, more than its volume bound U = 1"
    )
    out = _tmo(hall, "repair", "today.json", "--out", "fixed-too.json", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["problem"]["destination_codes"] == ["LON", "MAN", "LDS", "REC"]
    [change] = report["changes"]
    assert change["cell"] in (95, 99)
    assert change["cell"] == change["row"] * 15 + change["col"]
    assert (change["from"], change["from_code"]) == (3, "REC")
    assert change["to_code"] == ["LON", "MAN", "LDS", "REC"][change["to"]]
    fixed = json.loads((hall / "fixed.json").read_text())
    assert fixed["destination_codes"] == {"0": "LON", "1": "MAN", "2": "LDS", "3": "REC"}
    assert (
        f"chute {change['chute']} (cell {change['cell']}, row {change['row']}, column {change['col']})"
        in (lines[1])
    )


def test_repair_says_why_a_disabled_chute_changed(hall: Path) -> None:
    (hall / "off.csv").write_text("cell\n37\n")
    out = _tmo(hall, "repair", "valid.json", "--disabled", "off.csv", "--out", "fixed.json")
    assert out.returncode == 0, out.stderr
    assert "  chute 1 (cell 37, row 2, column 7): destination LON -> no destination (out of service): it " \
        "is disabled" in out.stdout  # fmt: skip


def test_tradeoff_k0_is_today_as_it_is(hall: Path) -> None:
    out = _tmo(hall, "tradeoff", "--from", "today.json", "--changes", "0,2", "--evals", "30", "--sims", "1",
               "--rescore-sims", "2", "--out", "runs", "--no-progress", "--json")  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert [w[: len(WARNING)] for w in _warnings(out)] == [WARNING]
    zero, two = json.loads(out.stdout)["points"]
    assert (zero["max_changes"], zero["changed_chutes"], zero["gain"], zero["run_dir"]) == (0, 0, 0.0, None)
    problem = load_problem(hall / "problem.json")
    theta = tmo.Mapping.load(hall / "today.json", problem).theta
    tp = tmo.evaluate_batch(theta[None], problem, n_sims=2, seed=987_654_321).throughput[0]
    assert zero["throughput"] == pytest.approx(float(np.mean(tp)), abs=1e-12)
    assert 1 <= two["changed_chutes"] <= 2


@pytest.mark.parametrize(
    "text", ["cell\n95\n", "chute\n3\n", "row,column\n6,5\n"], ids=["cell", "chute", "row-column"]
)
def test_a_disabled_chute_is_named_by_index_and_cell(hall: Path, text: str) -> None:
    (hall / "off.csv").write_text(text)
    out = _tmo(hall, "evaluate", "valid.json", "--disabled", "off.csv", "--sims", "1")
    assert out.returncode == 2
    assert out.stderr.strip() == (
        "error: valid.json breaks the chute rules: chute 3 (cell 95, row 6, column 5) is disabled but has "
        "destination MAN; tmo repair valid.json --out FILE (with the same --disabled and --pinned) changes "
        "the fewest chutes to keep them"
    )


def test_chute_lists_take_rows_and_columns(hall: Path) -> None:
    floor = tmo.load_floor(hall / "hall.map")
    codes = load_problem(hall / "problem.json").destination_codes
    (hall / "pins.csv").write_text("row,column,destination\n2,9,REC\n6,5,LON\n")
    assert read_pinned(hall / "pins.csv", floor, codes) == {2: 3, 3: 0}
    (hall / "by-index.csv").write_text("row,column,destination\n2,9,3\n6,5,0\n")
    assert read_pinned(hall / "by-index.csv", floor) == read_pinned(hall / "by-index.csv", floor, codes)
    (hall / "off.csv").write_text("row,column\n6,9\n2,5\n")
    assert read_disabled(hall / "off.csv", floor) == [5, 0]
    (hall / "bad.csv").write_text("row,column\n6,6\n")
    with pytest.raises(tmo.ConfigError, match="row 2: row 6, column 6 is not a chute of floor hall"):
        read_disabled(hall / "bad.csv", floor)
    (hall / "twice.csv").write_text("row,column,destination\n6,9,1\n6,9,2\n")
    with pytest.raises(tmo.ConfigError, match=r"chute 5 \(cell 99, row 6, column 9\) is pinned twice"):
        read_pinned(hall / "twice.csv", floor)
    out = _tmo(hall, "repair", "valid.json", "--pinned", "pins.csv", "--out", "fixed.json", "--json")
    assert out.returncode == 0, out.stderr
    theta = json.loads(out.stdout)["theta"]
    assert (theta[2], theta[3]) == (3, 0)
