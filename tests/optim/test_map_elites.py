"""MAP-Elites (tmo.optim.map_elites): the archive, its elites, the run folder, resume and kill -9, config
validation."""

from __future__ import annotations

import csv
import dataclasses
import doctest
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tmo
import tmo.optim.map_elites as qd
import tmo.runs
from tests.helpers import REPO, fail_after, markdown_doctest, run_doctest
from tmo.optim.emitter import make_scheduler
from tmo.optim.map_elites import MapElitesConfig, QDResult, default_ranges, floor_bounds, run_map_elites
from tmo.optim.mutation import initial_population

TIMING = ("evals_per_s", "elapsed_s")


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, 200)


CONFIG = MapElitesConfig(lam=8, n_evals=80, n_sims=2, seed=3)


@pytest.fixture(scope="module")
def full_run(problem: tmo.Problem, tmp_path_factory: pytest.TempPathFactory) -> QDResult:
    return run_map_elites(problem, CONFIG, out=tmp_path_factory.mktemp("qd") / "full", progress=False)


def read_archive(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "archive.csv", newline="") as f:
        return list(csv.DictReader(f))


def without_timing(history: list[dict[str, float | int]]) -> list[dict[str, float | int]]:
    return [{k: v for k, v in row.items() if k not in TIMING} for row in history]


def assert_same_run(a: QDResult, b: QDResult) -> None:
    assert a.best == b.best
    assert a.best_throughput == b.best_throughput
    assert (a.n_evals, a.archive_size, a.coverage) == (b.n_evals, b.archive_size, b.coverage)
    assert without_timing(a.history) == without_timing(b.history)
    assert a.run_dir is not None
    assert b.run_dir is not None
    assert (a.run_dir / "archive.csv").read_text() == (b.run_dir / "archive.csv").read_text()
    assert (a.run_dir / "best.json").read_text() == (b.run_dir / "best.json").read_text()


# --- the optimiser ------------------------------------------------------------------------------------------


def test_archive_fills_cells_with_valid_elites(problem: tmo.Problem, full_run: QDResult) -> None:
    assert full_run.n_evals == CONFIG.n_evals
    assert full_run.archive_size > 1
    assert full_run.coverage == pytest.approx(full_run.archive_size / 625)
    rows = read_archive(full_run.run_dir)  # type: ignore[arg-type]
    assert list(rows[0]) == ["index_0", "index_1", "amdw", "acd", "throughput", "theta"]
    assert len(rows) == full_run.archive_size
    assert len({(r["index_0"], r["index_1"]) for r in rows}) == len(rows)
    thetas = np.array([[int(x) for x in r["theta"].split()] for r in rows], dtype=np.int64)
    for theta in thetas:
        assert tmo.mapping.violations(theta, problem) == []
    # the stored measures are the elites' own, and each elite sits in the cell of its measures
    measures = np.array([[float(r["amdw"]), float(r["acd"])] for r in rows])
    np.testing.assert_array_equal(measures, tmo.mapping.measures.amdw_acd(thetas, problem))
    (a_lo, a_hi), (c_lo, c_hi) = default_ranges(problem)
    lo, hi = np.array([a_lo, c_lo]), np.array([a_hi, c_hi])
    cells = np.clip(((25 * (measures - lo) + 1e-6) / (hi - lo)).astype(int), 0, 24)
    np.testing.assert_array_equal(cells, [[int(r["index_0"]), int(r["index_1"])] for r in rows])


def test_best_is_the_archive_maximum(problem: tmo.Problem, full_run: QDResult) -> None:
    rows = read_archive(full_run.run_dir)  # type: ignore[arg-type]
    top = max(rows, key=lambda r: float(r["throughput"]))
    assert full_run.best_throughput == float(top["throughput"])
    assert full_run.best.theta.tolist() == [int(x) for x in top["theta"].split()]
    # best.json / best.npy hold it; its objective is its mean throughput over the run's simulations
    run_dir = full_run.run_dir
    assert run_dir is not None
    assert tmo.Mapping.load(run_dir / "best.json", problem) == full_run.best
    np.testing.assert_array_equal(np.load(run_dir / "best.npy"), full_run.best.theta)
    assert full_run.history[-1]["best"] == full_run.best_throughput
    bests = [row["best"] for row in full_run.history]
    assert bests == sorted(bests)


def test_history_and_config_json(full_run: QDResult) -> None:
    run_dir = full_run.run_dir
    assert run_dir is not None
    with open(run_dir / "history.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == list(qd.HISTORY_COLUMNS)
        rows = list(reader)
    assert len(rows) == len(full_run.history) == CONFIG.n_evals // CONFIG.lam
    assert [int(r["evaluations"]) for r in rows] == list(range(8, 81, 8))
    sizes = [int(r["archive_size"]) for r in rows]
    assert sizes == sorted(sizes)
    assert sizes[-1] == full_run.archive_size
    assert float(rows[-1]["qd_score"]) == pytest.approx(
        sum(float(r["throughput"]) for r in read_archive(run_dir))
    )
    config = json.loads((run_dir / "config.json").read_text())
    assert config["kind"] == "map-elites"
    assert config["config"]["ranges"] == [list(r) for r in default_ranges(full_run.best.problem)]


def test_last_batch_is_cut_to_the_budget(problem: tmo.Problem, tmp_path: Path) -> None:
    res = run_map_elites(
        problem, MapElitesConfig(lam=8, n_evals=20, n_sims=1), out=tmp_path / "r", progress=False
    )
    assert res.n_evals == 20
    assert [row["evaluations"] for row in res.history] == [8, 16, 20]


def test_greedy_init_puts_the_greedy_mappings_first(problem: tmo.Problem) -> None:
    config = MapElitesConfig(lam=6, greedy_init=True).resolved(problem)
    assert config.ranges is not None
    scheduler = make_scheduler(problem, config, config.ranges)
    first = scheduler.ask()
    assert first.dtype == np.int64
    assert first.shape == (6, problem.n_chutes)
    assert first[-2].tolist() == tmo.mapping.min_dist(problem).theta.tolist()
    assert first[-1].tolist() == tmo.mapping.cluster(problem).theta.tolist()


def test_threads_do_not_change_results(problem: tmo.Problem, full_run: QDResult, tmp_path: Path) -> None:
    one = run_map_elites(
        problem, dataclasses.replace(CONFIG, n_threads=1), out=tmp_path / "one", progress=False
    )
    assert_same_run(one, full_run)


# --- ranges -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("floor", [tmo.Floor.small(), tmo.Floor.study(2)], ids=lambda f: f.name)
def test_floor_bounds_hold_every_mapping(floor: tmo.Floor) -> None:
    problem = tmo.Problem(floor, 10, 20, 100)
    (a_lo, a_hi), (c_lo, c_hi) = floor_bounds(problem)
    d = tmo.mapping.measures.chute_workstation_distance(floor)
    assert (a_lo, a_hi) == (d.min(), d.max())
    assert c_lo == 0.0
    assert c_hi > 0
    maps = [tmo.mapping.random_valid(problem, seed=s) for s in range(20)]
    maps += [tmo.mapping.min_dist(problem), tmo.mapping.cluster(problem)]
    m = tmo.mapping.measures.amdw_acd(maps)
    assert np.all((m[:, 0] >= a_lo) & (m[:, 0] <= a_hi))
    assert np.all((m[:, 1] >= c_lo) & (m[:, 1] <= c_hi))
    # the worst case of the ACD bound: a destination on two opposite corners of the chute block
    coords = np.array([floor.coords(int(c)) for c in floor.chutes])
    corners = [
        int(np.argmin(coords.sum(axis=1))),
        int(np.argmax(coords.sum(axis=1))),
    ]
    theta = np.array([1 + i % 9 for i in range(floor.n_chutes)], dtype=np.int64)
    theta[corners] = 0
    assert tmo.mapping.violations(theta, problem) == []
    assert tmo.mapping.measures.amdw_acd(theta, problem, top_share=0.1)[0, 1] == pytest.approx(c_hi)


@pytest.mark.parametrize("k", [1, 2])
def test_default_ranges_surround_the_sampled_mappings_inside_the_floor_bounds(k: int) -> None:
    problem = tmo.Problem.setup(k, "published")
    ranges = default_ranges(problem)
    assert ranges == default_ranges(problem)  # the same for every run
    bounds = floor_bounds(problem)
    pop = initial_population(problem, 50, greedy_init=False, rng=np.random.default_rng(123))
    m = tmo.mapping.measures.amdw_acd(pop, problem)
    for axis in (0, 1):
        lo, hi = ranges[axis]
        assert bounds[axis][0] <= lo < hi <= bounds[axis][1]
        assert hi - lo < 0.8 * (bounds[axis][1] - bounds[axis][0])  # narrower: the elites fill it
        assert np.all((m[:, axis] >= lo) & (m[:, axis] <= hi))


def test_explicit_ranges_clip_into_edge_cells(problem: tmo.Problem, tmp_path: Path) -> None:
    res = run_map_elites(
        problem,
        MapElitesConfig(lam=8, n_evals=16, n_sims=1, dims=(4, 4), ranges=((0.0, 0.5), (0.0, 0.5))),
        out=tmp_path / "r",
        progress=False,
    )
    rows = read_archive(tmp_path / "r")
    assert res.archive_size == len(rows) == 1
    assert (rows[0]["index_0"], rows[0]["index_1"]) == ("3", "3")


# --- resume -------------------------------------------------------------------------------------------------


class InterruptError(Exception):
    pass


@pytest.mark.parametrize("fail_at", [1, 4])
def test_resume_after_an_interruption_equals_uninterrupted(
    problem: tmo.Problem, full_run: QDResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fail_at: int
) -> None:
    fail_after(monkeypatch, fail_at - 1, InterruptError)
    with pytest.raises(InterruptError):
        run_map_elites(problem, CONFIG, out=tmp_path / "r", progress=False)
    monkeypatch.undo()
    # interrupted in the first iteration: no checkpoint yet, the resumed run starts over
    assert (tmp_path / "r" / "checkpoint.npz").exists() == (fail_at > 1)
    if fail_at > 1:
        assert len((tmp_path / "r" / "history.csv").read_text().splitlines()) == 1 + fail_at - 1
    resumed = run_map_elites(problem, CONFIG, resume=tmp_path / "r", progress=False)
    assert_same_run(resumed, full_run)
    # the default config resumes with the run's own
    again = run_map_elites(problem, resume=tmp_path / "r", progress=False)
    assert_same_run(again, full_run)


def test_resume_of_a_finished_run_evaluates_nothing(
    problem: tmo.Problem, full_run: QDResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    fail_after(monkeypatch, 0, lambda: AssertionError("a finished run was evaluated again"))
    again = run_map_elites(problem, CONFIG, resume=full_run.run_dir, progress=False)
    assert_same_run(again, full_run)


def test_resume_refuses_a_foreign_checkpoint(problem: tmo.Problem, tmp_path: Path) -> None:
    run_map_elites(problem, dataclasses.replace(CONFIG, n_evals=8), out=tmp_path / "r", progress=False)
    folder = tmo.runs.RunFolder.open(tmp_path / "r")
    loaded = folder.load_checkpoint()
    assert loaded is not None
    state, history = loaded.state, loaded.history
    folder.save_checkpoint({"best_theta": [0]}, history)
    with pytest.raises(tmo.TmoIOError, match="not a checkpoint of this optimiser \\(MAP-Elites\\)"):
        run_map_elites(problem, resume=tmp_path / "r", progress=False)
    folder.save_checkpoint({**state, "format": 99}, history, loaded.arrays)
    with pytest.raises(tmo.ConfigError, match="format 99"):
        run_map_elites(problem, resume=tmp_path / "r", progress=False)


def test_resume_refuses_another_run(problem: tmo.Problem, full_run: QDResult) -> None:
    with pytest.raises(tmo.ConfigError, match="seed"):
        run_map_elites(problem, dataclasses.replace(CONFIG, seed=4), resume=full_run.run_dir, progress=False)
    with pytest.raises(tmo.ConfigError, match="not both"):
        run_map_elites(problem, CONFIG, out=full_run.run_dir / "x", resume=full_run.run_dir, progress=False)
    with pytest.raises(tmo.ConfigError, match="already holds a run"):
        run_map_elites(problem, CONFIG, out=full_run.run_dir, progress=False)
    other = tmo.Problem(tmo.Floor.small(), 6, 21, 200)
    with pytest.raises(tmo.ConfigError, match="n_agents"):
        run_map_elites(other, CONFIG, resume=full_run.run_dir, progress=False)


CHILD = """
import json, sys, time
import tmo, tmo.optim.map_elites as qd
real = tmo.optim.session.evaluate_batch
def slow(*args, **kwargs):
    time.sleep(0.1)
    return real(*args, **kwargs)
tmo.optim.session.evaluate_batch = slow
tmo.optim.session.CHECKPOINT_EVERY_S = 0  # every iteration checkpointed: killed between two
problem = tmo.Problem(tmo.Floor.small(), 6, 20, 200)
config = qd.MapElitesConfig.from_dict(json.loads(sys.argv[2]))
if sys.argv[3:] == ["resume"]:
    qd.run_map_elites(problem, config, resume=sys.argv[1], progress=False)
else:
    qd.run_map_elites(problem, config, out=sys.argv[1], progress=False)
"""


def kill_when(run_dir: Path, rows: int, *args: str) -> int:
    """Runs CHILD, kills it with SIGKILL once history.csv has ``rows`` rows; returns the rows then saved."""
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(run_dir), json.dumps(CONFIG.to_dict()), *args])
    history = run_dir / "history.csv"
    deadline = time.monotonic() + 30
    try:
        while time.monotonic() < deadline and child.poll() is None:
            if history.exists() and len(history.read_text().splitlines()) >= 1 + rows:
                os.kill(child.pid, signal.SIGKILL)
                break
            time.sleep(0.005)
    finally:
        rc = child.wait(timeout=30)
    assert rc == -signal.SIGKILL, "the child was not killed mid-run"
    return len(history.read_text().splitlines()) - 1


def test_kill_9_twice_then_resume_equals_uninterrupted(
    problem: tmo.Problem, full_run: QDResult, tmp_path: Path
) -> None:
    run_dir = tmp_path / "killed"
    first = kill_when(run_dir, 2)
    assert 2 <= first < 5
    second = kill_when(run_dir, 5, "resume")  # the resumed child is killed too
    assert 5 <= second < len(full_run.history)
    resumed = run_map_elites(problem, CONFIG, resume=run_dir, progress=False)
    assert_same_run(resumed, full_run)


# --- configuration ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"lam": 0}, "lam"),
        ({"n_sims": 0}, "n_sims"),
        ({"n_evals": -1}, "n_evals"),
        ({"lam": 2.5}, "lam"),
        ({"greedy_init": True, "lam": 1}, "greedy_init"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**64}, "seed"),
        ({"seed": "0"}, "seed"),
        ({"p_mutation": 0.0}, "p_mutation"),
        ({"p_mutation": float("nan")}, "p_mutation"),
        ({"delta": 0.0}, "delta"),
        ({"top_share": 1.5}, "top_share"),
        ({"dims": (25,)}, "dims"),
        ({"dims": (0, 25)}, "dims"),
        ({"ranges": ((1.0, 1.0), (0.0, 2.0))}, "AMDW"),
        ({"ranges": ((0.0, 1.0), (0.0, float("inf")))}, "ACD"),
        ({"ranges": (0.0, 1.0)}, "ranges"),
        ({"n_threads": 0}, "n_threads"),
    ],
)
def test_config_errors(changes: dict[str, Any], match: str) -> None:
    with pytest.raises(tmo.ConfigError, match=match):
        MapElitesConfig(**changes)


def test_config_round_trips_through_json() -> None:
    config = MapElitesConfig(lam=4, dims=(10, 12), ranges=((1.0, 5.0), (0.0, 3.0)), n_threads=2)
    assert MapElitesConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config
    assert MapElitesConfig(lam=np.int64(4), seed=np.uint64(7)).to_dict()["seed"] == 7
    with pytest.raises(tmo.ConfigError, match="unknown"):
        MapElitesConfig.from_dict({"lambda": 4})


def test_docs_examples() -> None:
    """The MAP-Elites section of docs/optimisers.md prints what it shows (the part before is
    tmo.optim.ea's)."""
    text = (REPO / "docs" / "optimisers.md").read_text().split("\n## MAP-Elites")[1]
    test = markdown_doctest(text, "docs/optimisers.md")
    assert len(test.examples) >= 10
    run_doctest(test)


def test_docstring_examples() -> None:
    tests = [t for t in doctest.DocTestFinder().find(qd) if t.examples]
    assert tests
    for test in tests:
        run_doctest(test)


def test_default_ranges_checks_top_share(problem: tmo.Problem) -> None:
    with pytest.raises(tmo.ConfigError, match="top_share"):
        default_ranges(problem, top_share=0.0)
