"""The ``tmo`` command line, end to end in a subprocess."""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tmo
from tests.helpers import REPO
from tmo.floors import bundled_floors
from tmo.optim.screened.config import ScreenedEAConfig


def tmo_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tmo.cli", *args], capture_output=True, text=True, cwd=REPO, check=False
    )


def test_floors_show_counts_and_chutes_of_a_floor_file() -> None:
    hall = REPO / "docs" / "data" / "walkthrough" / "hall.map"
    out = tmo_cli("floors", "--show", str(hall), "--chutes")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[1] == (
        "chutes 6, endpoints 20, workstations 4, free cells 105, obstacles 0 (129 cells robots may use)"
    )
    table = [line.split() for line in lines[-6:]]
    assert [(int(r[0]), int(r[1]), int(r[2]), int(r[3])) for r in table] == [
        (0, 35, 2, 5), (1, 37, 2, 7), (2, 39, 2, 9), (3, 95, 6, 5), (4, 97, 6, 7), (5, 99, 6, 9)
    ]  # fmt: skip
    assert [int(r[4]) for r in table] == [4, 6, 4, 4, 6, 4]


def test_floors_show_json() -> None:
    out = tmo_cli("floors", "--show", "sortation_small", "--chutes", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    fl = tmo.Floor.small()
    assert data["cells"] == fl.rows * fl.cols
    assert data["chutes"] == fl.n_chutes == len(data["chute_table"])
    assert data["free_cells"] + data["endpoints"] + data["workstations"] == data["traversable"]
    assert (
        data["free_cells"] + data["endpoints"] + data["workstations"] + data["chutes"] + data["obstacles"]
        == (data["cells"])
    )
    assert data["layout"] == fl.layout
    for row in data["chute_table"]:
        assert fl.chutes[row["chute"]] == row["cell"] == row["row"] * fl.cols + row["col"]
        assert row["nearest_workstation"] >= 1
    plain = json.loads(tmo_cli("floors", "--show", "sortation_small", "--json").stdout)
    assert "chute_table" not in plain
    refused = tmo_cli("floors", "--chutes")
    assert refused.returncode == 2
    assert "--show" in refused.stderr


def test_floors_lists_the_bundled_floors() -> None:
    out = tmo_cli("floors")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert [line.split()[0] for line in lines] == list(bundled_floors())
    assert "33x57  chutes  253  workstations  24" in lines[0]


def test_floors_show_and_write(tmp_path: Path) -> None:
    out = tmo_cli("floors", "--show", "sortation_small")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "sortation_small: 17 x 23 = 391 cells"
    assert lines[1].startswith("chutes 40, endpoints 93, workstations 14, free cells 228, obstacles 16")
    assert lines[2:] == tmo.Floor.small().layout
    out = tmo_cli("floors", "--write", str(tmp_path / "maps"))
    assert out.returncode == 0, out.stderr
    written = sorted(p.stem for p in (tmp_path / "maps").glob("*.json"))
    assert written == sorted(bundled_floors())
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
        "error: mapping names cell id(s) 1 that are not chutes of floor sortation_small; is the mapping for "
        "another floor?"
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


# --- floors --plot, greedy, repair --------------------------------------------------------------------------

PNG = b"\x89PNG\r\n\x1a\n"


def is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == PNG


def test_floors_plot(tmp_path: Path) -> None:
    out = tmo_cli("floors", "--plot", "sortation_small", "--out", str(tmp_path / "small.png"))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"wrote {tmp_path / 'small.png'}"
    assert is_png(tmp_path / "small.png")
    # a floor file works as well as a bundled name
    floor_path = tmp_path / "floor.json"
    floor_path.write_text(tmo.Floor.small().to_json())
    out = tmo_cli("floors", "--show", str(floor_path))
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[2:] == tmo.Floor.small().layout


def test_greedy_writes_valid_mappings_and_evaluates_them(tmp_path: Path) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 200)
    expected = {
        "min-dist": tmo.mapping.min_dist(problem),
        "cluster": tmo.mapping.cluster(problem),
        "sampled": tmo.mapping.sampled(problem, seed=3),
    }
    for method, suffix in (("min-dist", ".json"), ("cluster", ".npy"), ("sampled", ".json")):
        path = tmp_path / f"{method}{suffix}"
        out = tmo_cli(
            "greedy", "--method", method, "--horizon", "200", "--sims", "2", "--seed", "3", "--out", str(path)
        )
        assert out.returncode == 0, out.stderr
        assert f"wrote the {method} mapping to {path}" in out.stdout
        m = tmo.Mapping.load(path, problem)
        assert m == expected[method]
        assert tmo.mapping.is_valid(m, problem)
        res = tmo.evaluate(m, n_sims=2, seed=3)
        assert f"mapping 0: throughput {res.mean()[0]:.3f} ± {res.sem()[0]:.3f}" in out.stdout
    if_json = json.loads((tmp_path / "min-dist.json").read_text())
    assert sorted(int(k) for k in if_json) == list(range(13))


def test_greedy_no_eval_and_setup(tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    out = tmo_cli("greedy", "--setup", "2", "--no-eval", "--out", str(path))
    assert out.returncode == 0, out.stderr
    assert "mapping 0:" not in out.stdout
    problem = tmo.Problem.setup(2)
    assert tmo.Mapping.load(path, problem) == tmo.mapping.min_dist(problem)


def test_repair_counts_changed_chutes(tmp_path: Path) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 1000)
    theta = np.zeros(problem.n_chutes, dtype=np.int64)
    bad = tmp_path / "zeros.npy"
    np.save(bad, theta)
    fixed_path = tmp_path / "fixed.json"
    out = tmo_cli("repair", str(bad), "--out", str(fixed_path))
    assert out.returncode == 0, out.stderr
    fixed = tmo.repair(theta, problem)
    changed = int((fixed.theta != theta).sum())
    assert changed > 0
    lines = out.stdout.splitlines()
    assert lines[0] == f"{bad} was invalid: {changed} of {problem.n_chutes} chutes changed (flow repair)"
    assert lines[-1] == f"wrote {fixed_path}"
    # one line per changed chute, each with its reason
    listed = [int(line.split()[1]) for line in lines[1:-1]]
    assert listed == [int(i) for i in np.flatnonzero(fixed.theta != theta)]
    assert all(line.endswith("more than its volume bound U = 26") for line in lines[1:-1])
    assert tmo.Mapping.load(fixed_path, problem) == fixed
    # a valid mapping is left alone
    out = tmo_cli("repair", str(fixed_path), "--out", str(tmp_path / "again.npy"))
    assert out.returncode == 0, out.stderr
    assert "was valid: 0 of 40 chutes changed" in out.stdout
    assert np.array_equal(np.load(tmp_path / "again.npy"), fixed.theta)


@pytest.mark.skipif(tmo.mapping.find_cbc() is None, reason="no CBC executable")
def test_repair_milp_changes_as_few_chutes_as_flow(tmp_path: Path) -> None:
    bad = tmp_path / "zeros.npy"
    np.save(bad, np.zeros(40, dtype=np.int64))
    flow = tmo_cli("repair", str(bad), "--out", str(tmp_path / "flow.json"))
    milp = tmo_cli("repair", str(bad), "--method", "milp", "--out", str(tmp_path / "milp.json"))
    assert milp.returncode == 0, milp.stderr
    assert milp.stdout.splitlines()[0] == flow.stdout.splitlines()[0].replace("flow", "milp")


# --- optimize and plot --------------------------------------------------------------------------------------

TINY_RUN = ("--lam", "5", "--evals", "20", "--sims", "2", "--horizon", "100", "--threads", "2")


def best_line(stdout: str) -> str:
    return next(line for line in stdout.splitlines() if line.startswith("best throughput "))


def test_optimize_ea_then_plot_then_resume(tmp_path: Path) -> None:
    run = tmp_path / "run"
    out = tmo_cli("optimize", "--method", "ea", *TINY_RUN, "--seed", "4", "--out", str(run))
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == 'Problem(floor="sortation_small", n_destinations=13, n_agents=55, horizon=100)'
    assert lines[1] == "ea: lambda 5, 20 evaluations, 2 simulations each, seed 4"
    assert lines[-1] == f"run folder: {run}"
    assert "eval/s" in out.stderr  # the progress bar
    # the printed best is the run's, and best.json is a valid mapping of the problem
    summary = json.loads((run / "summary.json").read_text())
    assert best_line(out.stdout).startswith(f"best throughput {summary['best_throughput']:.4f} ")
    config = json.loads((run / "config.json").read_text())
    assert config["kind"] == "ea"
    assert config["config"]["greedy_init"] is False
    assert config["seed"] == 4
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 100)
    best = tmo.Mapping.load(run / "best.json", problem)
    assert tmo.mapping.is_valid(best, problem)
    assert (run / "history.csv").read_text().startswith("iteration,evaluations,best,mean,evals_per_s")

    plotted = tmo_cli("plot", str(run))
    assert plotted.returncode == 0, plotted.stderr
    assert plotted.stdout.splitlines() == [
        f"wrote {run / 'progress.png'}",
        f"wrote {run / 'best_mapping.png'}",
    ]
    assert is_png(run / "progress.png")
    assert is_png(run / "best_mapping.png")

    # resuming a finished run evaluates nothing and prints the same best
    before = (run / "history.csv").read_text()
    again = tmo_cli("optimize", "--resume", str(run), "--no-progress")
    assert again.returncode == 0, again.stderr
    assert best_line(again.stdout) == best_line(out.stdout)
    assert "the run holds 20 evaluations" in again.stdout
    assert (run / "history.csv").read_text() == before
    assert again.stderr == ""
    # options that agree with the run are accepted, others are usage errors
    same = tmo_cli(
        "optimize", "--resume", str(run), "--evals", "20", "--method", "ea", "--threads", "1", "--no-progress"
    )
    assert same.returncode == 0, same.stderr
    for extra in (["--evals", "40"], ["--method", "ea-greedy"], ["--seed", "5"], ["--setup", "1"]):
        bad = tmo_cli("optimize", "--resume", str(run), *extra)
        assert bad.returncode == 2, extra
        assert "Error:" in bad.stderr
        assert "conflicts" in bad.stderr, bad.stderr
    bad = tmo_cli("optimize", "--resume", str(run), "--out", str(tmp_path / "x"))
    assert bad.returncode == 2
    assert "drop --out" in bad.stderr


def test_optimize_defaults_on_the_small_floor(tmp_path: Path) -> None:
    # plain `tmo optimize` runs the screened EA with its own lambda (10) and the budget of the EA at 3
    # simulations per mapping; only the budget is cut here
    out = tmo_cli(
        "optimize", "--evals", "40", "--horizon", "100", "--no-progress", "--out", str(tmp_path / "r")
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[1] == "screened-ea: lambda 10, 40 evaluations, 3 simulations each, seed 0"
    assert lines[2] == "screened-ea budget: 12,000 simulated timesteps (the EA's at 40)"
    assert out.stderr == ""
    config = json.loads((tmp_path / "r" / "config.json").read_text())
    assert config["kind"] == "screened-ea"
    run = config["config"]
    assert (run["budget"], run["lam"], run["n_sims"]) == (12_000, ScreenedEAConfig().lam, 3)


def test_optimize_map_elites_then_plot(tmp_path: Path) -> None:
    run = tmp_path / "me"
    out = tmo_cli(
        "optimize",
        "--method",
        "map-elites",
        *TINY_RUN,
        "--dims",
        "5",
        "6",
        "--out",
        str(run),
        "--no-progress",
    )
    assert out.returncode == 0, out.stderr
    assert re.search(r"^archive: \d+ elites, coverage [\d.]+%$", out.stdout, re.M), out.stdout
    assert json.loads((run / "config.json").read_text())["config"]["dims"] == [5, 6]
    with (run / "archive.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert rows
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 100)
    for row in rows:
        assert tmo.mapping.is_valid(np.array(row["theta"].split(), dtype=np.int64), problem)
    pics = tmp_path / "pics"
    plotted = tmo_cli("plot", str(run), "--out", str(pics))
    assert plotted.returncode == 0, plotted.stderr
    for name in ("progress.png", "best_mapping.png", "archive.png"):
        assert is_png(pics / name), name
    again = tmo_cli("optimize", "--resume", str(run), "--no-progress")
    assert again.returncode == 0, again.stderr
    assert best_line(again.stdout) == best_line(out.stdout)


def test_optimize_a_floor_file(tmp_path: Path) -> None:
    floor_path = tmp_path / "floor.json"
    floor_path.write_text(tmo.Floor.from_layout(tmo.Floor.small().layout, name="mine").to_json())
    run = tmp_path / "run"
    out = tmo_cli(
        "optimize", "--floor", str(floor_path), "--destinations", "6", "--agents", "20", *TINY_RUN,
        "--out", str(run), "--no-progress",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "n_destinations=6, n_agents=20, horizon=100" in out.stdout
    # the floor is not bundled, but the folder records it: resuming and plotting need nothing else
    floor_path.unlink()
    again = tmo_cli("optimize", "--resume", str(run), "--no-progress")
    assert again.returncode == 0, again.stderr
    assert best_line(again.stdout) == best_line(out.stdout)
    plotted = tmo_cli("plot", str(run))
    assert plotted.returncode == 0, plotted.stderr
    # a --floor given anyway must be the run's
    other = tmp_path / "other.json"
    other.write_text(tmo.Floor.study(2).to_json())
    bad = tmo_cli("optimize", "--resume", str(run), "--floor", str(other))
    assert bad.returncode == 2
    assert "is not the run's floor" in bad.stderr


# --- usage errors -------------------------------------------------------------------------------------------


def test_bad_combinations_are_usage_errors(tmp_path: Path) -> None:
    floor_path = tmp_path / "floor.json"
    floor_path.write_text(tmo.Floor.small().to_json())
    cases = {
        ("optimize", "--setup", "1", "--floor", str(floor_path)): "give --setup or --floor, not both",
        ("greedy", "--setup", "1", "--floor", str(floor_path), "--out", "x.json"): "not both",
        ("optimize", "--method", "nope"): "'nope' is not one of 'ea', 'ea-greedy', 'factorial', 'map-elites'",
        ("greedy", "--method", "nope", "--out", "x.json"): "'nope' is not one of",
        ("greedy", "--no-eval"): "Missing option '--out'",
        ("optimize", "--dims", "5", "5"): "--dims is for --method map-elites",
        ("optimize", "--setup", "1", "--destinations", "7"): "--destinations is fixed by --setup",
        ("evaluate", str(tmp_path / "missing.json")): "does not exist",
        ("repair", str(tmp_path / "missing.json"), "--out", "x.json"): "does not exist",
        ("plot", str(tmp_path / "missing")): "does not exist",
        ("optimize", "--resume", str(tmp_path / "missing")): "does not exist",
        ("floors", "--plot", "sortation_small"): "--plot needs --out FILE.png",
        ("floors", "--show", "sortation_small", "--plot", "sortation_small"): "at most one of",
    }
    for args, message in cases.items():
        out = tmo_cli(*args)
        assert out.returncode == 2, args
        assert out.stdout == "", args
        assert "Error:" in out.stderr, args
        assert message in out.stderr, (args, out.stderr)


def test_not_a_run_folder_is_one_line_with_status_2(tmp_path: Path) -> None:
    for cmd in ("plot", "optimize"):
        args = [cmd, str(tmp_path)] if cmd == "plot" else [cmd, "--resume", str(tmp_path)]
        out = tmo_cli(*args)
        assert out.returncode == 2
        assert out.stderr.strip().splitlines() == [
            f"error: {tmp_path} is not a run folder: it has no config.json "
            "(run folders are made by the optimisers)"
        ]


def test_repair_rejects_files_that_are_no_mapping(tmp_path: Path) -> None:
    cases = {
        "cells.json": (
            json.dumps({"0": [1]}),
            "cell 1 (destination 0) is not a chute of floor sortation_small",
        ),
        "key.json": (json.dumps({"x": []}), "key 'x' is not a destination index"),
        "short.json": (
            json.dumps({"0": [int(tmo.Floor.small().chutes[0])]}),
            "39 chute(s) have no destination",
        ),
        "text.json": ("not json", "cannot read"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        out = tmo_cli("repair", str(tmp_path / name), "--out", str(tmp_path / "o.json"))
        assert out.returncode == 2, name
        assert message in out.stderr, (name, out.stderr)
    np.save(tmp_path / "short.npy", np.zeros(3, dtype=np.int64))
    out = tmo_cli("repair", str(tmp_path / "short.npy"), "--out", str(tmp_path / "o.json"))
    assert out.returncode == 2
    assert "expected 40 integer destinations" in out.stderr


def test_optimize_screened_ea_then_resume(tmp_path: Path) -> None:
    run = tmp_path / "run"
    out = tmo_cli("optimize", "--method", "screened-ea", *TINY_RUN, "--out", str(run))
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[1] == "screened-ea: lambda 5, 20 evaluations, 2 simulations each, seed 0"
    assert lines[2] == "screened-ea budget: 4,000 simulated timesteps (the EA's at 20)"
    config = json.loads((run / "config.json").read_text())
    assert config["kind"] == "screened-ea"
    assert config["config"]["budget"] == 20 * 2 * 100
    summary = json.loads((run / "summary.json").read_text())
    assert best_line(out.stdout).startswith(f"best throughput {summary['best_throughput']:.4f} ")
    spent = int(best_line(out.stdout).split("; ")[1].split()[0].replace(",", ""))
    assert 0 < spent <= 4000
    again = tmo_cli("optimize", "--resume", str(run), "--evals", "20", "--no-progress")
    assert again.returncode == 0, again.stderr
    assert best_line(again.stdout) == best_line(out.stdout)
    bad = tmo_cli("optimize", "--resume", str(run), "--evals", "30")
    assert bad.returncode == 2
    assert "--evals 30 conflicts with the run" in bad.stderr


# --- replay, --json, floors --plot with the setup's mapping -------------------------------------------------


def test_replay_writes_html_gif_and_planviz(tmp_path: Path) -> None:
    out = tmo_cli(
        "replay", "--horizon", "30", "--out", str(tmp_path / "r.html"), "--planviz", str(tmp_path / "pv")
    )
    assert out.returncode == 0, out.stderr
    assert "tasks per timestep" in out.stdout
    page = (tmp_path / "r.html").read_text()
    assert page.startswith("<!DOCTYPE html>")
    assert "window.tmoReplay" in page
    doc = json.loads((tmp_path / "pv" / "run.json").read_text())
    assert doc["version"] == "2024 LoRR"
    assert doc["makespan"] == 30
    assert doc["tasks"]
    assert tmo.load_floor(tmp_path / "pv" / "run.map").layout == tmo.Floor.small().layout
    out = tmo_cli("replay", "--horizon", "8", "--gif", "--dpi", "40", "--out", str(tmp_path / "r.gif"))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "r.gif").read_bytes()[:3] == b"GIF"


def test_json_output_of_evaluate_greedy_repair(tmp_path: Path) -> None:
    out = tmo_cli("evaluate", "--horizon", "40", "--sims", "2", "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["problem"]["horizon"] == 40
    assert doc["n_sims"] == 2
    assert len(doc["throughput"]["per_sim"]) == 2
    assert doc["throughput"]["mean"] == pytest.approx(np.mean(doc["throughput"]["per_sim"]))
    out = tmo_cli("greedy", "--horizon", "40", "--sims", "2", "--out", str(tmp_path / "g.json"), "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["method"] == "min-dist"
    assert len(doc["theta"]) == tmo.Floor.small().n_chutes
    assert "throughput" in doc
    out = tmo_cli("repair", str(tmp_path / "g.json"), "--out", str(tmp_path / "r.json"), "--json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["was_valid"] is True
    assert doc["changed"] == 0


def test_floors_plot_setup_mapping_or_bare(tmp_path: Path) -> None:
    out = tmo_cli("floors", "--plot", "sortation_33_57_105-chutes", "--out", str(tmp_path / "s2.png"))
    assert out.returncode == 0, out.stderr
    assert is_png(tmp_path / "s2.png")
    out = tmo_cli("floors", "--plot", "sortation_small", "--bare", "--out", str(tmp_path / "b.png"))
    assert out.returncode == 0, out.stderr
    assert is_png(tmp_path / "b.png")


def test_floors_plot_uses_the_setups_n() -> None:
    import importlib

    cli_main = importlib.import_module("tmo.cli.main")

    assert cli_main._setup_of(tmo.Floor.study(2)) == 2
    assert cli_main._setup_of(tmo.Floor.small()) is None


def test_study_writes_its_page_under_its_output_folder(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "tmo.cli", "study", "--budget", "tiny", "--setups", "small", "--threads", "1",
         "--out", str(tmp_path / "s"), "--no-progress"],
        capture_output=True, text=True, cwd=tmp_path, check=False,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "s" / "docs" / "results.md").is_file()
    assert not (tmp_path / "docs").exists()
