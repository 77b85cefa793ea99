"""The (1 + lambda) EA (tmo.optim.ea): progress, initial population, run folder, resume (after errors, kill
-9)."""

from __future__ import annotations

import csv
import dataclasses
import itertools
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
import tmo.optim.ea
import tmo.optim.mutation
import tmo.runs
from tests.helpers import REPO, CrashError, fail_after, markdown_doctest, run_doctest
from tmo.optim.ea import EAConfig, OptimResult, run_ea
from tmo.optim.mutation import initial_population

SMALL = EAConfig(lam=8, n_evals=60, n_sims=2, seed=3)
COMPARED = ("iteration", "evaluations", "best", "mean")  # history columns without the timing ones


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, 200)


def _same(a: OptimResult, b: OptimResult) -> None:
    assert a.best == b.best
    assert a.best_throughput == b.best_throughput
    assert a.n_evals == b.n_evals
    assert [[r[c] for c in COMPARED] for r in a.history] == [[r[c] for c in COMPARED] for r in b.history]


def _initial_throughputs(problem: tmo.Problem, config: EAConfig) -> tuple[np.ndarray, np.ndarray]:
    pop = initial_population(
        problem, config.lam, greedy_init=config.greedy_init, rng=np.random.default_rng(config.seed)
    )
    tp = tmo.evaluate_batch(pop, problem, n_sims=config.n_sims, seed=config.seed).mean()
    return pop, tp


def test_best_so_far_never_decreases_and_budget_is_exact(problem: tmo.Problem, tmp_path: Path) -> None:
    res = run_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    best = [r["best"] for r in res.history]
    assert all(b2 >= b1 for b1, b2 in itertools.pairwise(best))
    assert best[-1] == res.best_throughput
    # 8 per iteration, the last batch cut to 4
    assert [r["evaluations"] for r in res.history] == [8, 16, 24, 32, 40, 48, 56, 60]
    assert [r["iteration"] for r in res.history] == list(range(8))
    assert res.n_evals == 60
    assert res.run_dir == tmp_path / "run"
    assert all(r["evals_per_s"] > 0 and r["elapsed_s"] > 0 for r in res.history)
    assert tmo.mapping.violations(res.best.theta, problem, delta=1.5) == []


def _reference(problem: tmo.Problem, c: EAConfig) -> tuple[np.ndarray, float, list[tuple[float, float]]]:
    """The EA as SPEC section 7 and the seed scheme say, written out plainly."""
    rng = np.random.default_rng(c.seed)
    pop = initial_population(problem, c.lam, greedy_init=c.greedy_init, rng=rng)
    tp = tmo.evaluate_batch(pop, problem, n_sims=c.n_sims, seed=c.seed).mean()
    best, best_tp, done = pop[np.argmax(tp)], float(tp.max()), c.lam
    rows = [(best_tp, float(tp.mean()))]
    while done < c.n_evals:
        size = min(c.lam, c.n_evals - done)
        kids = np.stack(
            [tmo.optim.mutation.geometric_mutation(best, 6, rng, c.p_mutation) for _ in range(size)]
        )
        kids = tmo.mapping.repair_array(kids, problem)
        tp = tmo.evaluate_batch(kids, problem, n_sims=c.n_sims, seed=c.seed, index_offset=done).mean()
        done += size
        if tp.max() > best_tp:
            best, best_tp = kids[np.argmax(tp)], float(tp.max())
        rows.append((best_tp, float(tp.mean())))
    return best, best_tp, rows


@pytest.mark.parametrize("greedy_init", [False, True])
def test_equals_the_reference_loop(problem: tmo.Problem, tmp_path: Path, greedy_init: bool) -> None:
    config = dataclasses.replace(SMALL, greedy_init=greedy_init, p_mutation=0.3)
    res = run_ea(problem, config, out=tmp_path / "run", progress=False)
    best, best_tp, rows = _reference(problem, config)
    np.testing.assert_array_equal(res.best.theta, best)
    assert res.best_throughput == best_tp
    assert [(r["best"], r["mean"]) for r in res.history] == rows


def test_ends_strictly_above_the_initial_median(problem: tmo.Problem, tmp_path: Path) -> None:
    config = EAConfig(lam=10, n_evals=120, n_sims=2, seed=11)
    res = run_ea(problem, config, out=tmp_path / "run", progress=False)
    _, tp = _initial_throughputs(problem, config)
    assert res.history[0]["best"] == tp.max()
    assert res.history[0]["mean"] == pytest.approx(tp.mean())
    assert res.best_throughput > float(np.median(tp))
    assert res.best_throughput > tp.max()  # the EA found something better than the whole initial population


def test_greedy_init_puts_min_dist_and_cluster_in_the_population(
    problem: tmo.Problem, tmp_path: Path
) -> None:
    config = dataclasses.replace(SMALL, greedy_init=True)
    pop, tp = _initial_throughputs(problem, config)
    np.testing.assert_array_equal(pop[-2], tmo.mapping.min_dist(problem).theta)
    np.testing.assert_array_equal(pop[-1], tmo.mapping.cluster(problem).theta)
    res = run_ea(problem, config, out=tmp_path / "run", progress=False)
    assert res.history[0]["mean"] == pytest.approx(tp.mean())
    assert res.history[0]["best"] == tp.max()
    plain = run_ea(problem, SMALL, out=tmp_path / "plain", progress=False)
    assert plain.history[0]["mean"] != res.history[0]["mean"]


def test_same_config_same_result_whatever_the_threads(problem: tmo.Problem, tmp_path: Path) -> None:
    a = run_ea(problem, SMALL, out=tmp_path / "a", progress=False)
    b = run_ea(problem, dataclasses.replace(SMALL, n_threads=1), out=tmp_path / "b", progress=False)
    _same(a, b)
    c = run_ea(problem, dataclasses.replace(SMALL, seed=4), out=tmp_path / "c", progress=False)
    assert [r["mean"] for r in a.history] != [r["mean"] for r in c.history]


def test_run_folder_contents(problem: tmo.Problem, tmp_path: Path) -> None:
    res = run_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    d = tmp_path / "run"
    assert {p.name for p in d.iterdir()} == {
        "config.json", "checkpoint.npz", "history.csv", "best.json", "best.npy", "summary.json"
    }  # fmt: skip
    cfg = json.loads((d / "config.json").read_text())
    assert cfg["kind"] == "ea"
    assert cfg["seed"] == 3
    assert cfg["config"] == SMALL.to_dict()
    assert tmo.Mapping.load(d / "best.json", problem) == res.best
    np.testing.assert_array_equal(np.load(d / "best.npy"), res.best.theta)
    assert json.loads((d / "summary.json").read_text())["best_throughput"] == res.best_throughput
    with open(d / "history.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(res.history)
    assert list(rows[0]) == [
        "iteration",
        "evaluations",
        "best",
        "mean",
        "evals_per_s",
        "elapsed_s",
        "sim_s",
        "iteration_s",
    ]
    assert [float(r["best"]) for r in rows] == [r["best"] for r in res.history]
    assert not list(d.glob("*.tmp"))


def test_default_out_is_a_folder_under_runs(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    res = run_ea(problem, EAConfig(lam=4, n_evals=8, n_sims=1), progress=False)
    assert res.run_dir is not None
    assert res.run_dir.parent == Path("runs")
    assert res.run_dir.name.startswith("ea-sortation_small-")
    assert (tmp_path / res.run_dir / "best.json").is_file()


def test_progress_bar_goes_to_stderr(
    problem: tmo.Problem, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run_ea(problem, EAConfig(lam=4, n_evals=12, n_sims=1), out=tmp_path / "a", progress=True)
    out, err = capsys.readouterr()
    assert out == ""
    assert "12/12" in err
    assert "eval/s" in err
    run_ea(problem, EAConfig(lam=4, n_evals=12, n_sims=1), out=tmp_path / "b", progress=False)
    assert capsys.readouterr() == ("", "")


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"lam": 0}, r"lam = 0: use lam >= 1"),
        ({"lam": 1, "greedy_init": True, "n_evals": 5}, r"lam = 1: use lam >= 2 with greedy_init"),
        ({"lam": 2.5}, r"lam = 2\.5"),
        ({"n_sims": 0}, r"n_sims = 0: use at least 1"),
        ({"n_evals": 50, "lam": 100}, r"n_evals = 50: .* use n_evals >= lam"),
        ({"p_mutation": 0.0}, r"p_mutation = 0\.0: use 0 < p_mutation <= 1"),
        ({"p_mutation": 1.5}, r"p_mutation = 1\.5"),
        ({"delta": 0.0}, r"delta = 0\.0: use a finite delta > 0"),
        ({"seed": -1}, r"seed = -1"),
        ({"seed": 2**64}, r"seed = 18446744073709551616"),
        ({"n_threads": 0}, r"n_threads = 0"),
        ({"lam": True}, r"lam = True"),
    ],
)
def test_bad_config_is_a_config_error(changes: dict[str, Any], match: str) -> None:
    with pytest.raises(tmo.ConfigError, match=match):
        EAConfig(**changes)


def test_defaults_are_the_studys() -> None:
    c = EAConfig()
    assert (c.lam, c.n_sims, c.n_evals, c.greedy_init, c.p_mutation, c.delta) == (
        100,
        5,
        10_000,
        False,
        0.5,
        1.5,
    )


def test_out_and_resume_errors(problem: tmo.Problem, tmp_path: Path) -> None:
    run_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    with pytest.raises(tmo.ConfigError, match="already holds a run"):
        run_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    with pytest.raises(tmo.ConfigError, match="not both"):
        run_ea(problem, SMALL, out=tmp_path / "other", resume=tmp_path / "run", progress=False)
    with pytest.raises(tmo.TmoIOError, match="no run folder"):
        run_ea(problem, SMALL, resume=tmp_path / "missing", progress=False)
    with pytest.raises(tmo.ConfigError, match=r"config\.n_sims \(folder 2, requested 3\)"):
        run_ea(problem, dataclasses.replace(SMALL, n_sims=3), resume=tmp_path / "run", progress=False)
    with pytest.raises(tmo.ConfigError, match=r"seed \(folder 3, requested 4\)"):
        run_ea(problem, dataclasses.replace(SMALL, seed=4), resume=tmp_path / "run", progress=False)
    with pytest.raises(tmo.ConfigError, match=r"problem\.n_agents \(folder 20, requested 30\)"):
        run_ea(problem.replace(n_agents=30), SMALL, resume=tmp_path / "run", progress=False)


def test_resuming_a_finished_run_returns_its_result(problem: tmo.Problem, tmp_path: Path) -> None:
    a = run_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    # n_threads does not change results, so it may differ on resume
    b = run_ea(problem, dataclasses.replace(SMALL, n_threads=1), resume=tmp_path / "run", progress=False)
    _same(a, b)
    assert b.history == a.history  # nothing evaluated again: timing columns too


def test_resume_with_the_default_config_uses_the_runs_own(problem: tmo.Problem, tmp_path: Path) -> None:
    a = run_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    b = run_ea(problem, EAConfig(n_threads=1), resume=tmp_path / "run", progress=False)
    assert b.history == a.history
    assert b.best == a.best


def test_config_dict_round_trip() -> None:
    assert EAConfig.from_dict(SMALL.to_dict()) == SMALL
    assert EAConfig.from_dict(json.loads(json.dumps(SMALL.to_dict()))) == SMALL
    with pytest.raises(tmo.ConfigError, match="unknown EAConfig field"):
        EAConfig.from_dict({**SMALL.to_dict(), "dims": [2, 2]})


def test_resume_after_an_exception_equals_an_uninterrupted_run(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    full = run_ea(problem, SMALL, out=tmp_path / "full", progress=False)
    for crash_at in (1, 4):
        fail_after(monkeypatch, crash_at)
        run = tmp_path / f"crash{crash_at}"
        with pytest.raises(CrashError):
            run_ea(problem, SMALL, out=run, progress=False)
        monkeypatch.undo()
        lines = (run / "history.csv").read_text().splitlines()
        assert len(lines) == 1 + crash_at
        checkpoint = tmo.runs.RunFolder.open(run).load_checkpoint()
        assert checkpoint is not None
        resumed = run_ea(problem, SMALL, resume=run, progress=False)
        _same(full, resumed)
        assert resumed.history[:crash_at] == checkpoint.history  # the checkpoint's rows are kept as they were


def test_resume_refuses_a_foreign_checkpoint(problem: tmo.Problem, tmp_path: Path) -> None:
    folder = tmo.runs.RunFolder.create(
        tmp_path / "run", kind="ea", config=SMALL.to_dict(), seed=3, problem=problem
    )
    folder.save_checkpoint({"something": 1}, [])
    with pytest.raises(tmo.TmoIOError, match="not a checkpoint of this optimiser \\(EA\\)"):
        run_ea(problem, SMALL, resume=tmp_path / "run", progress=False)


def test_resume_without_a_checkpoint_starts_over(problem: tmo.Problem, tmp_path: Path) -> None:
    full = run_ea(problem, SMALL, out=tmp_path / "full", progress=False)
    # a run killed before its first checkpoint: only config.json
    tmo.runs.RunFolder.create(tmp_path / "run", kind="ea", config=SMALL.to_dict(), seed=3, problem=problem)
    _same(full, run_ea(problem, SMALL, resume=tmp_path / "run", progress=False))


# A run slowed down (a pause before every evaluation; results unchanged) so that it can be killed mid-run;
# with a second argument it resumes the folder instead of creating it.
KILLED_RUN = """
import sys, time
from pathlib import Path
import tmo, tmo.optim.ea
real = tmo.optim.session.evaluate_batch
def slow(*args, **kwargs):
    time.sleep(0.2)
    return real(*args, **kwargs)
tmo.optim.session.evaluate_batch = slow
tmo.optim.session.CHECKPOINT_EVERY_S = 0  # every iteration checkpointed: killed between two
problem = tmo.Problem(tmo.Floor.small(), 6, 20, 200)
config = tmo.optim.ea.EAConfig(lam=8, n_evals=60, n_sims=2, seed=3)
folder = Path(sys.argv[1])
if len(sys.argv) > 2:
    tmo.optim.ea.run_ea(problem, config, resume=folder, progress=False)
else:
    tmo.optim.ea.run_ea(problem, config, out=folder, progress=False)
"""


def _run_and_kill(run: Path, rows: int, *, resume: bool) -> int:
    """Starts KILLED_RUN, kills it with SIGKILL once history.csv has ``rows`` rows; returns the rows left."""
    args = [sys.executable, "-c", KILLED_RUN, str(run), *(["resume"] if resume else [])]
    proc = subprocess.Popen(args, cwd=REPO)
    history = run / "history.csv"
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if history.exists() and len(history.read_text().splitlines()) >= 1 + rows:
                break
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    return len(history.read_text().splitlines()) - 1


def test_kill_9_mid_run_then_resume_equals_uninterrupted(problem: tmo.Problem, tmp_path: Path) -> None:
    run = tmp_path / "killed"
    assert 2 <= _run_and_kill(run, 2, resume=False) < 8
    resumed = run_ea(problem, SMALL, resume=run, progress=False)
    full = run_ea(problem, SMALL, out=tmp_path / "full", progress=False)
    _same(full, resumed)
    assert not list(run.glob("*.tmp"))
    with open(run / "history.csv", newline="") as f:
        assert [int(r["evaluations"]) for r in csv.DictReader(f)] == [8, 16, 24, 32, 40, 48, 56, 60]


def test_killed_twice_resumed_twice(problem: tmo.Problem, tmp_path: Path) -> None:
    run = tmp_path / "killed"
    first = _run_and_kill(run, 1, resume=False)
    assert 1 <= first < 8
    second = _run_and_kill(run, first + 2, resume=True)
    assert first + 2 <= second < 8
    resumed = run_ea(problem, SMALL, resume=run, progress=False)
    _same(run_ea(problem, SMALL, out=tmp_path / "full", progress=False), resumed)


def test_docs_examples_run() -> None:
    """The EA example of docs/optimisers.md prints what it shows (the MAP-Elites part is
    tmo.optim.map_elites's)."""
    text = (REPO / "docs" / "optimisers.md").read_text().split("\n## MAP-Elites")[0]
    test = markdown_doctest(text, "docs/optimisers.md")
    assert len(test.examples) >= 10
    run_doctest(test)
