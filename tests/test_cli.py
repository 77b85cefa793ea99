"""The ``tmo`` command line, end to end in a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import tmo
from tests.helpers import REPO
from tmo import maps


def tmo_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tmo.cli", *args], capture_output=True, text=True, cwd=REPO, check=False
    )


def test_floors_lists_the_bundled_floors() -> None:
    out = tmo_cli("floors")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert [line.split()[0] for line in lines] == list(maps.bundled_floors())
    assert "33x57  chutes  253  workstations  24" in lines[0]


def test_floors_show_and_write(tmp_path: Path) -> None:
    out = tmo_cli("floors", "--show", "sortation_small")
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == tmo.Floor.small().layout
    out = tmo_cli("floors", "--write", str(tmp_path / "maps"))
    assert out.returncode == 0, out.stderr
    written = sorted(p.stem for p in (tmp_path / "maps").glob("*.json"))
    assert written == sorted(maps.bundled_floors())
    assert tmo.load_floor(tmp_path / "maps" / "sortation_33_57.json") == tmo.Floor.study(1)


def test_evaluate_end_to_end() -> None:
    out = tmo_cli("evaluate", "--horizon", "200", "--sims", "2", "--check-plan")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith('Problem(floor="sortation_small"')
    assert "horizon=200" in lines[0]
    assert lines[1] == "evaluating a random valid mapping (seed 0) with 2 simulations ..."
    assert lines[2].startswith("mapping 0: throughput ")
    assert lines[2].endswith("(2 simulations)")
    # the printed throughput is the library's
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 200)
    m = tmo.mapping.random_valid(problem, seed=0)
    res = tmo.evaluate(m, n_sims=2, seed=0, check_plan=True)
    assert f"throughput {res.mean()[0]:.3f} ± {res.sem()[0]:.3f}" in lines[2]


def test_evaluate_a_mapping_file(tmp_path: Path) -> None:
    floor_path = tmp_path / "floor.json"
    floor_path.write_text(tmo.Floor.small().to_json())
    problem = tmo.Problem(tmo.Floor.small(), 5, 30, 100)
    m = tmo.mapping.random_valid(problem, seed=9)
    path = tmp_path / "mapping.json"
    m.save(path)
    out = tmo_cli(
        "evaluate", str(path), "--floor", str(floor_path), "--destinations", "5", "--agents", "30",
        "--horizon", "100", "--sims", "1", "--seed", "2", "--threads", "1", "--check-plan",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    res = tmo.evaluate(m, n_sims=1, seed=2, check_plan=True)
    assert f"mapping 0: throughput {res.mean()[0]:.3f}" in out.stdout
    assert str(path) in out.stdout


def test_input_error_exits_with_status_2_and_one_line() -> None:
    out = tmo_cli("evaluate", "--setup", "1", "--agents", "100000", "--horizon", "10", "--check-plan")
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("error: 100000 robots do not fit")


def test_invalid_mapping_file_exits_with_status_2(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"0": [1]}))
    out = tmo_cli("evaluate", str(path), "--horizon", "10", "--check-plan")
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "error: mapping names cell id(s) 1 that are not chutes of floor sortation_small"
    ]


def test_usage_errors_exit_with_status_2() -> None:
    for args in (["evaluate", "--horizon", "0"], ["floors", "--show", "nope"], ["evaluate", "--seed", "-1"]):
        out = tmo_cli(*args)
        assert out.returncode == 2, args
        assert "Error:" in out.stderr


def test_version() -> None:
    out = tmo_cli("--version")
    assert out.returncode == 0
    assert tmo.__version__ in out.stdout
