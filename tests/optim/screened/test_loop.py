"""The screened EA (tmo.optim.screened): config, budget, streams, resume, operators."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tmo
import tmo.optim.screened.loop
import tmo.optim.session
import tmo.runs
from tests.helpers import CrashError, fail_after
from tests.strategies import problems
from tmo.optim.screened.loop import ScreenedEAConfig, ScreenedResult, run_screened_ea
from tmo.optim.screened.operators import OPERATORS, Operators

T = 200
SMALL = ScreenedEAConfig(budget=60 * T * 5, lam=6, n_start=None, n_promote=2, seed=3)
COMPARED = ("iteration", "evaluations", "best", "mean", "timesteps", "incumbent_sims", "accepted", "operator")


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, T)


def _same(a: ScreenedResult, b: ScreenedResult) -> None:
    assert a.best == b.best
    assert a.best_throughput == b.best_throughput
    assert (a.n_evals, a.timesteps) == (b.n_evals, b.timesteps)
    assert [[r[c] for c in COMPARED] for r in a.history] == [[r[c] for c in COMPARED] for r in b.history]
    assert len(a.incumbents) == len(b.incumbents)
    for (ta, ea, tha), (tb, eb, thb) in zip(a.incumbents, b.incumbents, strict=True):
        assert (ta, ea) == (tb, eb)
        np.testing.assert_array_equal(tha, thb)


# --- configuration ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"budget": 0}, r"budget = 0"),
        ({"lam": 1}, r"lam = 1: use lam >= 2"),
        ({"lam": 2.5}, r"lam = 2\.5"),
        ({"lam": True}, r"lam = True"),
        ({"n_sims": 0}, r"n_sims = 0"),
        ({"n_promote": 0}, r"n_promote = 0"),
        ({"n_promote": 30, "lam": 20}, r"n_promote = 30: at most lam = 20"),
        ({"operator_weights": (1.0, 1.0)}, r"operator_weights = \(1\.0, 1\.0\): give a tuple of 4"),
        ({"operator_weights": (0.0, 0.0, 0.0, 0.0)}, r"not all 0"),
        ({"operator_weights": (1.0, -1.0, 0.0, 0.0)}, r"operator_weights"),
        ({"p_mutation": 0.0}, r"p_mutation = 0\.0"),
        ({"p_mutation": 1.5}, r"p_mutation = 1\.5"),
        ({"greedy_init": 1}, r"greedy_init = 1"),
        ({"n_start": 2, "n_promote": 3}, r"n_start = 2: use n_start >= n_promote = 3"),
        ({"seed": -1}, r"seed = -1"),
        ({"control_variates": 1}, r"control_variates = 1: use True or False"),
        ({"operator_weights": (True, 1.0, 1.0, 1.0)}, r"operator_weights"),
        ({"seed": 2**64}, r"seed = 18446744073709551616"),
        ({"delta": 0.0}, r"delta = 0\.0"),
        ({"n_threads": 0}, r"n_threads = 0"),
    ],
)
def test_bad_config_is_a_config_error(changes: dict[str, Any], match: str) -> None:
    with pytest.raises(tmo.ConfigError, match=match):
        ScreenedEAConfig(**changes)


def test_lam_1_is_fine_without_greedy_init() -> None:
    assert ScreenedEAConfig(lam=1, n_promote=1, greedy_init=False).lam == 1


def test_config_dict_round_trip() -> None:
    c = dataclasses.replace(SMALL, operator_weights=(1.0, 2.0, 0.0, 0.5), n_start=7)
    assert ScreenedEAConfig.from_dict(c.to_dict()) == c
    assert ScreenedEAConfig.from_dict(json.loads(json.dumps(c.to_dict()))) == c
    with pytest.raises(tmo.ConfigError, match="unknown ScreenedEAConfig field"):
        ScreenedEAConfig.from_dict({**c.to_dict(), "n_evals": 5})


def test_default_budget_is_the_eas_at_2000_mappings() -> None:
    assert ScreenedEAConfig().budget == ScreenedEAConfig.budget_of(2000, 5, 5000) == 50_000_000


def test_problem_dependent_errors(problem: tmo.Problem, tmp_path: Path) -> None:
    with pytest.raises(tmo.ConfigError, match=r"budget = 1000: the start population alone"):
        run_screened_ea(problem, dataclasses.replace(SMALL, budget=1000), out=tmp_path / "b")


# --- results ------------------------------------------------------------------------------------------------


def test_same_seed_same_result_whatever_the_threads(problem: tmo.Problem, tmp_path: Path) -> None:
    a = run_screened_ea(problem, SMALL, out=tmp_path / "a", progress=False)
    b = run_screened_ea(problem, dataclasses.replace(SMALL, n_threads=1), out=tmp_path / "b", progress=False)
    _same(a, b)
    c = run_screened_ea(problem, dataclasses.replace(SMALL, seed=4), out=tmp_path / "c", progress=False)
    assert [r["mean"] for r in a.history] != [r["mean"] for r in c.history]


class _Recorder:
    """Wraps tmo.optim.session.evaluate_batch: records every call's streams and timesteps."""

    def __init__(self) -> None:
        self.real = tmo.optim.session.evaluate_batch
        self.calls: list[tuple[int, int, int, int]] = []  # index_offset, rows, n_sims, horizon
        self.thetas: list[np.ndarray] = []

    def __call__(self, thetas: Any, problem: tmo.Problem, **kwargs: Any) -> tmo.BatchResult:
        rows = int(np.asarray(thetas).shape[0])
        self.calls.append((kwargs["index_offset"], rows, kwargs["n_sims"], problem.horizon))
        self.thetas.append(np.array(thetas, dtype=np.int64))
        return self.real(thetas, problem, **kwargs)

    @property
    def timesteps(self) -> int:
        return sum(b * s * h for _, b, s, h in self.calls)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"lam": 10, "n_promote": 3},
        {"budget": 9 * T * 5 + 123},
        {"greedy_init": False, "operator_weights": (0, 0, 1, 1)},
        {"n_start": 15, "n_sims": 2},
        {"control_variates": False, "lam": 5},
    ],
)
def test_budget_and_streams(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, changes: dict[str, Any]
) -> None:
    config = dataclasses.replace(SMALL, **changes)
    rec = _Recorder()
    monkeypatch.setattr(tmo.optim.session, "evaluate_batch", rec)
    res = run_screened_ea(problem, config, out=tmp_path / "run", progress=False)
    assert res.timesteps == rec.timesteps <= config.budget
    steps = [r["timesteps"] for r in res.history]
    assert steps == sorted(steps)
    assert steps[-1] == res.timesteps
    # every call takes a fresh range of mapping indices: no random stream is used twice
    starts = [o for o, *_ in rec.calls]
    assert starts == sorted(starts)
    assert all(o + b == nxt for (o, b, *_), nxt in zip(rec.calls, starts[1:], strict=False))
    assert tmo.mapping.violations(res.best.theta, problem, delta=config.delta) == []
    assert res.n_evals == res.history[-1]["evaluations"]
    assert res.best_throughput == res.history[-1]["best"]


def test_incumbents_and_run_folder(problem: tmo.Problem, tmp_path: Path) -> None:
    res = run_screened_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    d = tmp_path / "run"
    assert {p.name for p in d.iterdir()} >= {"config.json", "checkpoint.npz", "history.csv", "best.npy"}
    assert json.loads((d / "config.json").read_text())["kind"] == "screened-ea"
    np.testing.assert_array_equal(np.load(d / "best.npy"), res.best.theta)
    assert res.incumbents[0][1] == SMALL.lam  # the start population's best
    np.testing.assert_array_equal(res.incumbents[-1][2], res.best.theta)
    assert [t for t, _, _ in res.incumbents] == sorted(t for t, _, _ in res.incumbents)
    assert sum(int(r["accepted"]) for r in res.history) == len(res.incumbents)
    lines = (d / "incumbents.csv").read_text().splitlines()
    assert lines[0] == "timesteps,evaluations,theta"
    assert len(lines) == 1 + len(res.incumbents)
    assert isinstance(res, tmo.optim.OptimResult)


def test_improves_on_the_start(problem: tmo.Problem, tmp_path: Path) -> None:
    config = dataclasses.replace(SMALL, budget=200 * T * 5, seed=11)
    res = run_screened_ea(problem, config, out=tmp_path / "run", progress=False)
    fresh = tmo.evaluate_batch(
        np.stack([res.incumbents[0][2], res.best.theta]), problem, n_sims=20, seed=12345
    ).mean()
    assert fresh[1] > fresh[0]


def test_an_executor_gives_the_same_result(problem: tmo.Problem, tmp_path: Path) -> None:
    from concurrent.futures import ThreadPoolExecutor

    a = run_screened_ea(problem, SMALL, out=tmp_path / "a", progress=False)
    with ThreadPoolExecutor(2) as pool:
        b = run_screened_ea(problem, SMALL, out=tmp_path / "b", progress=False, executor=pool)
    _same(a, b)


def test_a_lost_executor_names_the_run_to_resume(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    fail_after(monkeypatch, 4, lambda: tmo.errors.ClusterError("the scheduler is gone"))
    with pytest.raises(tmo.errors.ClusterError, match=r"the scheduler is gone; .*resume"):
        run_screened_ea(problem, SMALL, out=tmp_path / "run", progress=False)


def test_progress_bar_goes_to_stderr(
    problem: tmo.Problem, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run_screened_ea(problem, SMALL, out=tmp_path / "a", progress=True)
    out, err = capsys.readouterr()
    assert out == ""
    assert "screened EA" in err
    run_screened_ea(problem, SMALL, out=tmp_path / "b", progress=False)
    assert capsys.readouterr() == ("", "")


# --- resume -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"operator_weights": (0.0, 1.0, 3.0, 0.0)},
        {"control_variates": False},
    ],
)
def test_resume_after_an_exception_equals_an_uninterrupted_run(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, changes: dict[str, Any]
) -> None:
    config = dataclasses.replace(SMALL, **changes)
    full = run_screened_ea(problem, config, out=tmp_path / "full", progress=False)
    for crash_at in (1, 7, 12):
        fail_after(monkeypatch, crash_at)
        run = tmp_path / f"crash{crash_at}"
        with pytest.raises(CrashError):
            run_screened_ea(problem, config, out=run, progress=False)
        monkeypatch.undo()
        before = tmo.runs.RunFolder.open(run).load_checkpoint()
        resumed = run_screened_ea(problem, config, resume=run, progress=False)
        _same(full, resumed)
        if before is not None:
            assert resumed.history[: len(before.history)] == before.history


def test_resume_a_finished_run_and_with_the_default_config(problem: tmo.Problem, tmp_path: Path) -> None:
    a = run_screened_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    b = run_screened_ea(problem, ScreenedEAConfig(n_threads=1), resume=tmp_path / "run", progress=False)
    assert b.history == a.history  # nothing evaluated again
    _same(a, b)
    with pytest.raises(tmo.ConfigError, match=r"config\.lam \(folder 6, requested 8\)"):
        run_screened_ea(problem, dataclasses.replace(SMALL, lam=8), resume=tmp_path / "run", progress=False)
    with pytest.raises(tmo.ConfigError, match="not both"):
        run_screened_ea(problem, SMALL, out=tmp_path / "x", resume=tmp_path / "run", progress=False)


def test_a_folder_of_an_earlier_tmo_is_refused_with_the_reason(problem: tmo.Problem, tmp_path: Path) -> None:
    run_screened_ea(problem, SMALL, out=tmp_path / "run", progress=False)
    path = tmp_path / "run" / "config.json"
    stored = json.loads(path.read_text())
    stored["format"] = 1  # as an earlier tmo wrote it, with a pickle checkpoint and removed options
    stored["config"].update({"merge_top": 0, "adaptive": False})
    path.write_text(json.dumps(stored))
    (tmp_path / "run" / "checkpoint.pkl").write_bytes(b"\x80\x05N.")
    with pytest.raises(tmo.ConfigError, match=r"earlier tmo \(format 1, with a pickle checkpoint\)"):
        run_screened_ea(problem, ScreenedEAConfig(), resume=tmp_path / "run", progress=False)
    with pytest.raises(tmo.ConfigError, match="earlier tmo"):
        run_screened_ea(problem, SMALL, resume=tmp_path / "run", progress=False)


def test_resume_refuses_a_foreign_checkpoint(problem: tmo.Problem, tmp_path: Path) -> None:
    folder = tmo.runs.RunFolder.create(
        tmp_path / "run", kind="screened-ea", config=SMALL.to_dict(), seed=3, problem=problem
    )
    folder.save_checkpoint({"something": 1}, [])
    with pytest.raises(tmo.TmoIOError, match="not a checkpoint of this optimiser \\(screened-EA\\)"):
        run_screened_ea(problem, SMALL, resume=tmp_path / "run", progress=False)


# --- operators ----------------------------------------------------------------------------------------------


@given(problem=problems(), seed=st.integers(0, 2**32 - 1), op=st.sampled_from(OPERATORS))
def test_operators_keep_mappings_valid(problem: tmo.Problem, seed: int, op: str) -> None:
    rng = np.random.default_rng(seed)
    try:
        bounds = tmo.mapping.check_feasible(problem, 1.5)
    except tmo.ConfigError:
        return
    parent = tmo.mapping.repair_array(rng.integers(0, problem.n_destinations, problem.n_chutes), problem)
    ops = Operators(problem, neighbours=int(rng.integers(1, 10)), p=float(rng.uniform(0.2, 1.0)))
    before = parent.copy()
    child = ops.mutate(parent, op, rng)
    np.testing.assert_array_equal(parent, before)
    assert child.shape == parent.shape
    assert child.dtype == np.int64
    assert np.all((child >= 0) & (child < problem.n_destinations))
    if op in ("swap", "closer"):  # counts are kept: still valid and within bounds without repair
        n = problem.n_destinations
        assert np.array_equal(np.bincount(child, minlength=n), np.bincount(parent, minlength=n))
    fixed = tmo.mapping.repair_array(child, problem)
    assert tmo.mapping.violations(fixed, problem, delta=1.5) == []
    assert np.all(np.bincount(fixed, minlength=problem.n_destinations) <= bounds)


def test_move_gives_chutes_to_heavy_destinations(problem: tmo.Problem) -> None:
    ops = Operators(problem, p=1.0)  # exactly one change
    rng = np.random.default_rng(0)
    parent = tmo.mapping.random_valid(problem, seed=1).theta
    gained = np.zeros(problem.n_destinations)
    for _ in range(2000):
        child = ops.mutate(parent, "move", rng)
        changed = np.flatnonzero(child != parent)
        assert changed.size <= 1
        for i in changed:
            gained[child[i]] += 1
    share = gained / gained.sum()
    assert share[0] > share[problem.n_destinations - 2]  # the heaviest gains more than a light one


def test_closer_moves_heavy_destinations_towards_workstations(problem: tmo.Problem) -> None:
    ops = Operators(problem, p=1.0)
    rng = np.random.default_rng(0)
    parent = tmo.mapping.random_valid(problem, seed=2).theta
    dist = tmo.mapping.measures.chute_workstation_distance(problem.floor)
    v = problem.weights / problem.weights.sum()
    for _ in range(300):
        child = ops.mutate(parent, "closer", rng)
        changed = np.flatnonzero(child != parent)
        if changed.size:
            a, b = changed  # a swap of two chutes: the heavier destination ends nearer a workstation
            near, far = (a, b) if dist[a] < dist[b] else (b, a)
            assert v[child[near]] > v[child[far]]


def test_unknown_operator_and_bad_arguments(problem: tmo.Problem) -> None:
    with pytest.raises(tmo.ConfigError, match="unknown operator 'flip'"):
        Operators(problem).mutate(np.zeros(problem.n_chutes, dtype=np.int64), "flip", np.random.default_rng())
    with pytest.raises(tmo.ConfigError, match="neighbours = 0"):
        Operators(problem, neighbours=0)
    with pytest.raises(tmo.ConfigError, match="p = 0"):
        Operators(problem, p=0.0)
