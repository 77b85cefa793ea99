"""The operations options of the command line, end to end in a subprocess: --from, --max-changes, --objective,
--disabled, --pinned, --scenarios, the work order, ``tmo tradeoff`` and ``tmo compare`` with scenarios."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tmo
from tests.helpers import RULES_BARE as BARE
from tests.helpers import RULES_DISABLED as DISABLED
from tests.helpers import RULES_N as N
from tests.helpers import RULES_PINNED as PINNED
from tests.helpers import RULES_PROBLEM as RULES
from tests.helpers import RULES_START as START
from tmo.compare import compare
from tmo.operations.work_order import COLUMNS

#: The problem options of every command here (the small floor).
SMALL = ("--destinations", str(N), "--agents", "20", "--horizon", "100", "--threads", "2")
SCENARIOS = "destination,weekday,peak\nprobability,3,1\n0,5,1\n1,3,1\n2,2,6\n3,1,1\n"
#: The problem that --scenarios SCENARIOS gives on the small floor.
SCENARIO_PROBLEM = BARE.replace(scenarios=[("weekday", 3, [5, 3, 2, 1]), ("peak", 1, [1, 1, 6, 1])])


def tmo_cli(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    # in a scratch folder: a command that falls back to runs/ must not write into the repository
    return subprocess.run(
        [sys.executable, "-m", "tmo.cli", *args], capture_output=True, text=True, cwd=cwd, check=False
    )


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    paths = {
        "disabled": tmp_path / "disabled.csv",
        "pinned": tmp_path / "pinned.csv",
        "scenarios": tmp_path / "scenarios.csv",
        "today": tmp_path / "today.json",
    }
    paths["disabled"].write_text("chute\n" + "".join(f"{c}\n" for c in DISABLED))
    paths["pinned"].write_text("chute,destination\n" + "".join(f"{c},{d}\n" for c, d in PINNED.items()))
    paths["scenarios"].write_text(SCENARIOS)
    tmo.Mapping(START, BARE).save(paths["today"])  # breaks the rules: they force 4 changes
    return paths


def rules(files: dict[str, Path]) -> tuple[str, ...]:
    return ("--disabled", str(files["disabled"]), "--pinned", str(files["pinned"]))


def test_optimize_from_today_writes_the_work_order(files: dict[str, Path], tmp_path: Path) -> None:
    run = tmp_path / "run"
    out = tmo_cli(
        tmp_path, "optimize", "--from", str(files["today"]), "--max-changes", "7", "--evals", "50",
        "--out", str(run), "--no-progress", "--work-order-sims", "3", "--json", *rules(files), *SMALL,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert f"change budget: at most 7 chutes changed from {files['today']}" in out.stderr
    assert "work order: " in out.stderr
    data = json.loads(out.stdout)
    best = np.array(data["theta"], dtype=np.int64)
    assert np.flatnonzero(best == -1).tolist() == DISABLED
    assert all(best[c] == d for c, d in PINNED.items())
    assert tmo.mapping.violations(best, RULES) == []
    changed = np.flatnonzero(best != START).tolist()
    assert 4 <= len(changed) <= 7
    # the work order: a CSV in the run folder, and the same rows in the JSON
    with (run / "work_order.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames or ()) == COLUMNS
        rows = list(reader)
    assert sorted(int(r["chute"]) for r in rows) == changed
    assert [r["forced"] for r in rows[:4]] == ["yes"] * 4
    assert sorted(int(r["chute"]) for r in rows[:4]) == [0, 5, 10, 30]
    assert all(r["forced"] == "no" for r in rows[4:])
    assert [{k: str(v) for k, v in r.items()} for r in data["work_order"]] == rows
    for r in rows:
        chute = int(r["chute"])
        assert (int(r["old_destination"]), int(r["new_destination"])) == (START[chute], best[chute])
    config = json.loads((run / "config.json").read_text())
    assert config["config"]["start"] == START.tolist()
    assert config["config"]["max_changes"] == 7
    assert config["problem"]["disabled"] == DISABLED


def test_max_changes_below_the_forced_changes(files: dict[str, Path], tmp_path: Path) -> None:
    run = tmp_path / "run"
    out = tmo_cli(
        tmp_path, "optimize", "--from", str(files["today"]), "--max-changes", "3", "--evals", "20",
        "--out", str(run), "--no-progress", *rules(files), *SMALL,
    )  # fmt: skip
    assert out.returncode == 2
    assert "allow at least 4 changes" in out.stderr
    assert not run.exists()


def test_operations_usage_errors(files: dict[str, Path], tmp_path: Path) -> None:
    today = str(files["today"])
    cases = {
        ("optimize", "--max-changes", "3", *SMALL): "--max-changes counts changes from today's mapping: give "
        "it with --from",
        (
            "optimize",
            "--objective",
            "worst",
            *SMALL,
        ): "--objective combines volume scenarios: give --scenarios",
        (
            "tradeoff",
            "--from",
            today,
            "--objective",
            "worst",
            *SMALL,
        ): "--objective combines volume scenarios",
        ("evaluate", "--objective", "worst", *SMALL): "--objective combines volume scenarios: give",
        ("tradeoff", "--from", today, "--changes", "1,x", *SMALL): "'x' is not a whole number",
        ("tradeoff", "--changes", "1", *SMALL): "Missing option '--from'",
    }
    for args, message in cases.items():
        out = tmo_cli(tmp_path, *args)
        assert out.returncode == 2, args
        assert "Error:" in out.stderr, args
        assert message in out.stderr, (args, out.stderr)
        assert "Traceback" not in out.stderr, args
    assert not (tmp_path / "runs").exists()  # no run was started


def test_scenarios_file_with_an_unknown_destination(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("destination,a,b\n0,1,1\n1,1,1\n2,1,1\n7,1,1\n3,1,1\n")
    for cmd in ("evaluate", "optimize"):
        out = tmo_cli(tmp_path, cmd, "--scenarios", str(bad), *SMALL)
        assert out.returncode == 2, cmd
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1, out.stderr
        assert lines[0].startswith("error: ")
        assert f"{bad}, row 5: unknown destination 7 (N = 4: use 0 to 3)" in lines[0]
    assert not (tmp_path / "runs").exists()


def test_tradeoff_json(files: dict[str, Path], tmp_path: Path) -> None:
    today = tmp_path / "valid_today.json"
    valid = tmo.mapping.repair_array(START, RULES)
    tmo.Mapping(valid, RULES).save(today)
    out = tmo_cli(
        tmp_path, "tradeoff", "--from", str(today), "--changes", "0,2", "--evals", "30",
        "--rescore-sims", "3", "--json", "--no-progress", "--out", str(tmp_path / "runs_k"),
        *rules(files), *SMALL,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["rescore_sims"] == 3
    assert data["method"] == "screened-ea"
    points = data["points"]
    assert [p["max_changes"] for p in points] == [0, 2]
    assert points[0]["changed_chutes"] == 0
    assert points[0]["gain"] == 0.0
    assert points[0]["run_dir"] is None
    assert points[1]["changed_chutes"] <= 2
    assert points[1]["run_dir"] == str(tmp_path / "runs_k" / "k002")
    assert points[1]["gain_low"] <= points[1]["gain"] <= points[1]["gain_high"]


def test_compare_on_a_scenario_problem(files: dict[str, Path], tmp_path: Path) -> None:
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    tmo.Mapping(START, BARE).save(a)
    other = tmo.mapping.random_valid(BARE, seed=3)
    other.save(b)
    out = tmo_cli(
        tmp_path, "compare", str(a), str(b), "--scenarios", str(files["scenarios"]), "--objective", "worst",
        "--sims", "3", "--seed", "4", "--json", *SMALL,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert [m["file"] for m in data["mappings"]] == [str(a), str(b)]
    want = compare([START, other.theta], SCENARIO_PROBLEM, n_sims=3, seed=4, objective="worst")
    assert data["mappings"][1]["diff_mean"] == pytest.approx(want.diff_mean[1], abs=1e-12)
    # the text table runs too, and the objective changes the numbers
    text = tmo_cli(tmp_path, "compare", str(a), str(b), "--scenarios", str(files["scenarios"]), "--sims", "3",
                   *SMALL)  # fmt: skip
    assert text.returncode == 0, text.stderr
    mean = compare([START, other.theta], SCENARIO_PROBLEM, n_sims=3, seed=0, objective="mean")
    assert mean.diff_mean[1] != want.diff_mean[1]


def test_evaluate_with_an_objective_over_scenarios(files: dict[str, Path], tmp_path: Path) -> None:
    today = tmp_path / "today.json"
    tmo.Mapping(START, BARE).save(today)
    got = {}
    for objective in ("mean", "worst"):
        out = tmo_cli(
            tmp_path, "evaluate", str(today), "--scenarios", str(files["scenarios"]),
            "--objective", objective, "--sims", "3", "--seed", "2", "--json", *SMALL,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr
        got[objective] = json.loads(out.stdout)
        want = tmo.evaluate_batch([START], SCENARIO_PROBLEM, n_sims=3, seed=2, objective=objective)
        assert got[objective]["objective"] == objective
        assert got[objective]["throughput"]["mean"] == pytest.approx(float(want.mean()[0]), abs=1e-12)
    # the worst scenario of each simulation is below the scenarios' mean
    assert got["worst"]["throughput"]["mean"] < got["mean"]["throughput"]["mean"]
    assert got["worst"]["scenarios"] == got["mean"]["scenarios"]
    text = tmo_cli(tmp_path, "evaluate", str(today), "--scenarios", str(files["scenarios"]), "--objective",
                   "worst", "--sims", "3", *SMALL)  # fmt: skip
    assert text.returncode == 0, text.stderr
    assert "objective (worst over scenarios)" in text.stdout
    assert "weekday" in text.stdout
    assert "peak" in text.stdout


def test_resume_a_run_folder_written_before_the_operations_fields(tmp_path: Path) -> None:
    run = tmp_path / "run"
    out = tmo_cli(tmp_path, "optimize", "--evals", "30", "--lam", "4", "--sims", "1", "--out", str(run),
                  "--no-progress", *SMALL)  # fmt: skip
    assert out.returncode == 0, out.stderr
    config = json.loads((run / "config.json").read_text())
    for key in ("start", "max_changes", "objective"):
        assert config["config"].pop(key) == {"start": None, "max_changes": None, "objective": "mean"}[key]
    (run / "config.json").write_text(json.dumps(config, indent=2))
    again = tmo_cli(tmp_path, "optimize", "--resume", str(run), "--no-progress")
    assert again.returncode == 0, again.stderr
    best = [line for line in out.stdout.splitlines() if line.startswith("best throughput ")]
    assert best == [line for line in again.stdout.splitlines() if line.startswith("best throughput ")]
    assert not (run / "work_order.csv").exists()
