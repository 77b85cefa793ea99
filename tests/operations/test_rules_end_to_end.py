"""Chute rules and a change budget through every optimiser: every candidate evaluated keeps the rules.

The problem has 2 disabled and 2 pinned chutes, the start mapping is the min-dist greedy mapping of the same
problem without rules (so it breaks all four), and the budget is K changed chutes.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tmo
from tests.helpers import RULES_DISABLED as DISABLED
from tests.helpers import RULES_N as N
from tests.helpers import RULES_PINNED as PINNED
from tests.helpers import RULES_PROBLEM as PROBLEM
from tests.helpers import RULES_START as START
from tmo.optim.session import Session
from tmo.optim.space import SearchSpace

#: The changes the rules force on START: both disabled chutes and both pins.
FORCED = 4
K = FORCED + 3

START_T = tuple(int(x) for x in START)


def ea(out: Path, **ops: Any) -> Any:
    cfg = tmo.EAConfig(lam=6, n_evals=24, n_sims=1, seed=1, **ops)
    return tmo.run_ea(PROBLEM, cfg, out=out, progress=False)


def screened(out: Path, **ops: Any) -> Any:
    cfg = tmo.ScreenedEAConfig(lam=4, n_start=5, n_promote=1, n_sims=1, budget=3000, seed=2, **ops)
    return tmo.run_screened_ea(PROBLEM, cfg, out=out, progress=False)


def map_elites(out: Path, **ops: Any) -> Any:
    from tmo.optim.map_elites import MapElitesConfig, run_map_elites

    cfg = MapElitesConfig(lam=6, n_evals=24, n_sims=1, seed=3, dims=(4, 4), **ops)
    return run_map_elites(PROBLEM, cfg, out=out, progress=False)


RUNS: dict[str, Callable[..., Any]] = {"ea": ea, "screened-ea": screened, "map-elites": map_elites}


@pytest.fixture
def recorded(monkeypatch: pytest.MonkeyPatch) -> list[np.ndarray]:
    """Every batch of mappings an optimiser evaluates, as it hands them to the simulator."""
    batches: list[np.ndarray] = []
    original = Session.evaluate

    def evaluate(self: Session, thetas: np.ndarray, problem: tmo.Problem, **kwargs: Any) -> Any:
        assert problem is PROBLEM
        batches.append(np.array(thetas, dtype=np.int64, copy=True))
        return original(self, thetas, problem, **kwargs)

    monkeypatch.setattr(Session, "evaluate", evaluate)
    return batches


def assert_keeps_the_rules(theta: np.ndarray) -> None:
    theta = np.asarray(theta, dtype=np.int64)
    assert theta.shape == (PROBLEM.n_chutes,)
    assert np.flatnonzero(theta == -1).tolist() == DISABLED
    for chute, dest in PINNED.items():
        assert theta[chute] == dest
    enabled = np.delete(theta, DISABLED)
    assert ((enabled >= 0) & (enabled < N)).all()
    assert np.unique(enabled).tolist() == list(range(N))  # every destination has a chute
    assert tmo.mapping.violations(theta, PROBLEM) == []
    assert int((theta != START).sum()) <= K


def test_the_start_breaks_the_rules() -> None:
    assert not tmo.mapping.is_valid(START, PROBLEM)
    assert int((START[DISABLED] != -1).sum() + sum(START[c] != d for c, d in PINNED.items())) == FORCED
    first = SearchSpace.of(PROBLEM, delta=1.5, n_threads=None, start=START_T, max_changes=K).first()
    assert first is not None
    assert_keeps_the_rules(first)
    assert int((first != START).sum()) == FORCED  # the repair changes only what it must


@pytest.mark.parametrize("method", list(RUNS))
def test_every_candidate_keeps_the_rules_and_the_budget(
    method: str, recorded: list[np.ndarray], tmp_path: Path
) -> None:
    result = RUNS[method](tmp_path / method, start=START_T, max_changes=K)
    assert recorded, "the optimiser evaluated nothing"
    candidates = np.concatenate(recorded)
    assert len(candidates) >= 10
    for theta in candidates:
        assert_keeps_the_rules(theta)
    assert_keeps_the_rules(result.best.theta)
    # the budget is used: some candidate changes more than the forced chutes
    assert int((candidates != START).sum(axis=1).max()) > FORCED
    # the start mapping, repaired onto the rules, is in the first batch (its first row)
    first = tmo.mapping.repair_array(START, PROBLEM, center=START, max_changes=K)
    np.testing.assert_array_equal(recorded[0][0], first)
    # the run folder records the rules and the start
    folder = tmo.RunFolder.open(result.run_dir)
    assert folder.config["problem"]["disabled"] == DISABLED
    assert folder.config["problem"]["pinned"] == [[10, 2], [30, 1]]
    assert folder.config["config"]["start"] == list(START_T)
    assert folder.config["config"]["max_changes"] == K


@pytest.mark.parametrize("method", list(RUNS))
def test_rules_alone_without_budget(method: str, recorded: list[np.ndarray], tmp_path: Path) -> None:
    # no start: the candidates keep the rules, anywhere on the floor
    result = RUNS[method](tmp_path / method)
    for theta in [*np.concatenate(recorded), result.best.theta]:
        assert np.flatnonzero(theta == -1).tolist() == DISABLED
        assert all(theta[c] == d for c, d in PINNED.items())
        assert tmo.mapping.violations(theta, PROBLEM) == []


@pytest.mark.parametrize("method", list(RUNS))
def test_budget_below_the_forced_changes_fails_before_any_folder(
    method: str, recorded: list[np.ndarray], tmp_path: Path
) -> None:
    out = tmp_path / "run"
    with pytest.raises(tmo.ConfigError) as e:
        RUNS[method](out, start=START_T, max_changes=FORCED - 1)
    assert f"allow at least {FORCED} changes" in str(e.value)
    assert f"max_changes = {FORCED - 1}" in str(e.value)
    assert not out.exists()
    assert recorded == []


def test_budget_exactly_the_forced_changes_evaluates_only_the_start(
    recorded: list[np.ndarray], tmp_path: Path
) -> None:
    result = ea(tmp_path / "ea", start=START_T, max_changes=FORCED)
    first = tmo.mapping.repair_array(START, PROBLEM, center=START, max_changes=FORCED)
    for theta in np.concatenate(recorded):
        np.testing.assert_array_equal(theta, first)
    np.testing.assert_array_equal(result.best.theta, first)


def test_start_of_another_floor_is_refused(tmp_path: Path) -> None:
    with pytest.raises(tmo.ConfigError, match="the start mapping has 3 entries but the floor has 40"):
        ea(tmp_path / "x", start=(0, 1, 2), max_changes=2)
    assert not (tmp_path / "x").exists()
    with pytest.raises(tmo.ConfigError, match="give start too"):
        tmo.EAConfig(max_changes=3)


def test_disabled_chutes_get_no_robot() -> None:
    problem = PROBLEM.replace(config=tmo.SimConfig(chute_capacity=2), n_agents=30, horizon=300)
    theta = tmo.mapping.repair_array(START, problem)
    res = tmo.evaluate_batch(theta[None], problem, n_sims=2, seed=4, record_usage=True, check_plan=True)
    assert res.chute_drops is not None
    assert res.chute_closed_steps is not None
    drops = res.chute_drops.sum(axis=(0, 1))
    closed = res.chute_closed_steps.sum(axis=(0, 1))
    assert drops[DISABLED].tolist() == [0, 0]
    assert closed[DISABLED].tolist() == [0, 0]
    enabled = np.delete(np.arange(problem.n_chutes), DISABLED)
    assert (drops[enabled] > 0).all()
    # every enabled sorting chute fills and closes (recirculation chutes never close)
    sorting = enabled[theta[enabled] != N - 1]
    assert (closed[sorting] > 0).all()
    assert int(drops.sum()) == int(res.sorted.sum() + res.recirculated.sum())


def test_a_mapping_using_a_disabled_chute_is_refused() -> None:
    theta = tmo.mapping.repair_array(START, PROBLEM)
    theta[DISABLED[0]] = 1
    with pytest.raises(tmo.MappingError):
        tmo.evaluate_batch(theta[None], PROBLEM, n_sims=1)
    theta = tmo.mapping.repair_array(START, PROBLEM)
    theta[10] = 0  # breaks a pin
    assert not tmo.mapping.is_valid(theta, PROBLEM)
