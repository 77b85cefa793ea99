"""Volume scenarios: evaluation on common random numbers, the objective's combination, their cost in the
screened EA, and the round trips of a problem that has them."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tmo
from tmo import _core
from tmo.evaluate import COUNTS, METRICS
from tmo.problem.objective import Objective

N = 4
SCENARIOS = [
    ("weekday", 3.0, [5.0, 3.0, 2.0, 0.5]),
    ("peak", 1.0, [1.0, 1.0, 6.0, 0.5]),
    ("quiet", 2.0, [2.0, 0.0, 1.0, 1.0]),
]
BASE = tmo.Problem(tmo.Floor.small(), N, 20, 150)
PROBLEM = BASE.replace(scenarios=SCENARIOS)
THETAS = np.stack([tmo.mapping.random_valid(BASE, seed=s).theta for s in range(3)])
OBJECTIVES = ["mean", "worst", "cvar:0.25", "cvar:0.6"]


def test_problem_normalises_the_scenarios() -> None:
    names = [n for n, _, _ in PROBLEM.scenarios]
    probs = [p for _, p, _ in PROBLEM.scenarios]
    assert names == ["weekday", "peak", "quiet"]
    assert probs == pytest.approx([0.5, 1 / 6, 1 / 3])
    for k, (_, _, w) in enumerate(PROBLEM.scenarios):
        raw = np.array(SCENARIOS[k][2])
        np.testing.assert_allclose(w, raw / raw.sum())
        sub = PROBLEM.scenario_problem(k)
        assert sub.scenarios == []
        np.testing.assert_allclose(sub.weights, raw / raw.sum())
        assert (sub.n_agents, sub.horizon) == (PROBLEM.n_agents, PROBLEM.horizon)
    with pytest.raises(tmo.ConfigError):
        PROBLEM.scenario_problem(3)
    assert PROBLEM.replace(scenarios=[]).scenarios == []


@pytest.mark.parametrize("objective", OBJECTIVES)
def test_each_scenario_is_its_own_problem_on_the_same_streams(objective: str) -> None:
    res = tmo.evaluate_batch(THETAS, PROBLEM, n_sims=3, seed=11, index_offset=5, objective=objective)
    assert res.scenario_names == ("weekday", "peak", "quiet")
    assert res.objective == objective
    assert len(res.by_scenario) == 3
    for k, part in enumerate(res.by_scenario):
        alone = tmo.evaluate_batch(THETAS, PROBLEM.scenario_problem(k), n_sims=3, seed=11, index_offset=5)
        for name in COUNTS + METRICS:
            np.testing.assert_array_equal(getattr(part, name), getattr(alone, name), err_msg=name)
        assert res.scenario(SCENARIOS[k][0]) is part
    # the scenarios differ (else the test would prove nothing)
    assert not np.array_equal(res.by_scenario[0].throughput, res.by_scenario[1].throughput)
    # throughput is the objective's combination, simulation by simulation
    x = np.stack([r.throughput for r in res.by_scenario], axis=1)
    p = np.array([q for _, q, _ in PROBLEM.scenarios])
    np.testing.assert_allclose(res.throughput, Objective.parse(objective).combine(x, p), rtol=1e-14)
    # counts and the other metrics are weighted with the same weights
    w = Objective.parse(objective).weights(x, p)
    for name in COUNTS + METRICS[1:]:
        y = np.stack([np.asarray(getattr(r, name), dtype=np.float64) for r in res.by_scenario], axis=1)
        np.testing.assert_allclose(getattr(res, name), (w * y).sum(axis=1), rtol=1e-14, err_msg=name)
    np.testing.assert_allclose(res.scenario_means(), np.stack([r.mean() for r in res.by_scenario], axis=1))


def test_worst_is_the_minimum_and_mean_the_weighted_mean() -> None:
    worst = tmo.evaluate_batch(THETAS, PROBLEM, n_sims=2, seed=3, objective="worst")
    mean = tmo.evaluate_batch(THETAS, PROBLEM, n_sims=2, seed=3, objective="mean")
    x = np.stack([r.throughput for r in worst.by_scenario], axis=1)
    np.testing.assert_array_equal(worst.throughput, x.min(axis=1))
    np.testing.assert_allclose(mean.throughput, np.einsum("bsn,s->bn", x, [0.5, 1 / 6, 1 / 3]))
    assert (worst.throughput <= mean.throughput + 1e-12).all()
    # for worst, every count is that of the worst scenario
    pick = np.argmin(x, axis=1)
    sorted_ = np.stack([r.sorted for r in worst.by_scenario], axis=1)
    np.testing.assert_array_equal(worst.sorted, np.take_along_axis(sorted_, pick[:, None, :], 1)[:, 0])


def test_usage_with_scenarios_is_weighted() -> None:
    res = tmo.evaluate_batch(THETAS[:1], PROBLEM, n_sims=2, seed=1, record_usage=True, objective="cvar:0.5")
    assert res.chute_drops is not None
    assert res.chute_drops.shape == (1, 2, PROBLEM.n_chutes)
    x = np.stack([r.throughput for r in res.by_scenario], axis=1)
    w = Objective.parse("cvar:0.5").weights(x, [q for _, q, _ in PROBLEM.scenarios])
    parts = np.stack([np.asarray(r.chute_drops, dtype=np.float64) for r in res.by_scenario], axis=1)
    np.testing.assert_allclose(res.chute_drops, (w[..., None] * parts).sum(axis=1))


def test_summary_names_the_scenarios() -> None:
    res = tmo.evaluate_batch(THETAS[:2], PROBLEM, n_sims=2, objective="worst")
    lines = res.summary().splitlines()
    assert len(lines) == 2
    means = res.scenario_means()
    for b, line in enumerate(lines):
        assert line.startswith(f"mapping {b}: objective (worst over scenarios) {res.mean()[b]:.3f}")
        assert line.endswith(f"weekday {means[b, 0]:.3f}, peak {means[b, 1]:.3f}, quiet {means[b, 2]:.3f}")
    with pytest.raises(tmo.ConfigError, match="no scenario 'nope'; the scenarios are weekday, peak, quiet"):
        res.scenario("nope")
    plain = tmo.evaluate_batch(THETAS[:1], BASE, n_sims=2)
    assert plain.objective is None
    assert plain.by_scenario == ()
    assert plain.scenario_means().shape == (1, 0)
    assert "scenario" not in plain.summary()


def test_objective_is_ignored_without_scenarios_and_checked_with() -> None:
    a = tmo.evaluate_batch(THETAS, BASE, n_sims=2, objective="worst")
    b = tmo.evaluate_batch(THETAS, BASE, n_sims=2)
    np.testing.assert_array_equal(a.throughput, b.throughput)
    with pytest.raises(tmo.ConfigError, match="unknown objective 'median'"):
        tmo.evaluate_batch(THETAS, PROBLEM, n_sims=2, objective="median")


@pytest.mark.parametrize("flag", ["record_positions", "record_visits"])
def test_positions_and_visits_need_one_scenario(flag: str) -> None:
    with pytest.raises(tmo.ConfigError, match="scenario_problem"):
        tmo.evaluate_batch(THETAS[:1], PROBLEM, n_sims=1, **{flag: True})


def test_problem_round_trips_keep_rules_and_scenarios(tmp_path: Path) -> None:
    problem = PROBLEM.replace(disabled=[3, 7], pinned={12: 1, 20: 0})

    def same(q: tmo.Problem) -> None:
        assert q.disabled == [3, 7]
        assert q.pinned == {12: 1, 20: 0}
        assert q.n_enabled_chutes == problem.n_chutes - 2
        assert [(n, p) for n, p, _ in q.scenarios] == [(n, p) for n, p, _ in problem.scenarios]
        for (_, _, a), (_, _, b) in zip(q.scenarios, problem.scenarios, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(q.weights, problem.weights)
        assert q.to_dict() == problem.to_dict()

    same(tmo.Problem.from_dict(problem.to_dict()))
    same(pickle.loads(pickle.dumps(problem)))
    problem.save(tmp_path / "p.json")
    same(tmo.Problem.load(tmp_path / "p.json"))
    # a problem without them writes none of the keys
    assert not {"disabled", "pinned", "scenarios"} & set(BASE.to_dict())
    # evaluation of a pickled problem is the same
    theta = tmo.mapping.repair_array(THETAS[:1], problem)
    a = tmo.evaluate_batch(theta, problem, n_sims=2, seed=5, objective="worst")
    b = tmo.evaluate_batch(theta, pickle.loads(pickle.dumps(problem)), n_sims=2, seed=5, objective="worst")
    np.testing.assert_array_equal(a.throughput, b.throughput)


def counting_simulator(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the timesteps the Rust core really simulates (rows x sims x horizon of every batch)."""
    spent = [0]
    original = _core.evaluate_batch

    def evaluate(problem: tmo.Problem, thetas: np.ndarray, **kwargs: Any) -> Any:
        spent[0] += len(thetas) * int(kwargs["n_sims"]) * problem.horizon
        return original(problem, thetas, **kwargs)

    monkeypatch.setattr(_core, "evaluate_batch", evaluate)
    return spent


def test_screened_ea_pays_for_every_scenario(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    spent = counting_simulator(monkeypatch)
    cfg = tmo.ScreenedEAConfig(lam=4, n_start=4, n_promote=1, n_sims=2, budget=12_000, seed=3)
    plain = tmo.run_screened_ea(BASE, cfg, out=tmp_path / "plain", progress=False)
    plain_spent = spent[0]
    spent[0] = 0
    robust = tmo.run_screened_ea(PROBLEM, cfg, out=tmp_path / "robust", progress=False)
    # the budget counts what the core simulated, every scenario included, and is kept
    assert plain.timesteps == plain_spent <= cfg.budget
    assert robust.timesteps == spent[0] <= cfg.budget
    # the start costs S = 3 times as much, and fewer mappings fit into the same budget
    assert robust.history[0]["timesteps"] == 3 * plain.history[0]["timesteps"]
    assert robust.n_evals < plain.n_evals
    assert len(robust.history) < len(plain.history)


def test_screened_ea_budget_check_counts_the_scenarios(tmp_path: Path) -> None:
    # the start alone: (4 rows x 1 screening + 1 promoted x 2 sims) x T = 900 without scenarios, 2700 with
    cfg = tmo.ScreenedEAConfig(lam=4, n_start=4, n_promote=1, n_sims=2, budget=2000, seed=3)
    with pytest.raises(tmo.ConfigError, match="the start population alone may cost 2700"):
        tmo.run_screened_ea(PROBLEM, cfg, out=tmp_path / "r", progress=False)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("objective", ["worst", "cvar:0.5"])
def test_the_ea_optimises_the_objective(
    objective: str, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from tmo.optim.session import Session

    calls: list[tuple[str, Any]] = []
    original = Session.evaluate

    def evaluate(self: Session, thetas: np.ndarray, problem: tmo.Problem, **kwargs: Any) -> Any:
        res = original(self, thetas, problem, **kwargs)
        calls.append((kwargs["objective"], res))
        return res

    monkeypatch.setattr(Session, "evaluate", evaluate)
    cfg = tmo.EAConfig(lam=4, n_evals=8, n_sims=2, seed=2, objective=objective)
    res = tmo.run_ea(PROBLEM, cfg, out=tmp_path / "ea", progress=False)
    assert [o for o, _ in calls] == [objective, objective]
    for _, batch in calls:
        assert batch.objective == objective
        assert len(batch.by_scenario) == 3
    # the best is the best objective value evaluated, not the best mean over scenarios
    assert res.best_throughput == max(float(r.mean().max()) for _, r in calls)
    stored = tmo.RunFolder.open(res.run_dir).config
    assert stored["config"]["objective"] == objective
    assert [s["name"] for s in stored["problem"]["scenarios"]] == ["weekday", "peak", "quiet"]
