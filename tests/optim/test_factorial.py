"""Factorial move screening: its moves, design and fit, and its runs (budget, resume, determinism)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tmo
from tests.golden_runs import TIMING
from tests.helpers import CrashError, fail_after
from tmo.mapping.validity import volume_bounds
from tmo.optim import FactorialConfig, run_factorial
from tmo.optim.factorial.design import (
    apply_moves,
    balanced_design,
    draw_moves,
    fit_additive,
    holds,
    ocba_next,
)
from tmo.optim.screened.operators import Operators

SMALL = FactorialConfig(budget=300 * 400, n_moves=8, n_start=6, n_sims=3, rescore=6, seed=4)


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 10, 40, 300, config=tmo.SimConfig.preset("published"))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 20))
def test_every_subset_of_the_moves_is_valid(seed: int, k: int) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 10, 40, 300)
    rng = np.random.default_rng(seed)
    theta = tmo.repair(tmo.mapping.random_valid(problem, seed=seed), problem).theta
    bounds = volume_bounds(problem, 1.5)
    moves = draw_moves(theta, k, Operators(problem, p=1.0), (1.0, 1.0, 1.0, 1.0), bounds, rng)
    assert 0 < len(moves) <= k
    chutes = [c for m in moves for c in m.chutes]
    assert len(chutes) == len(set(chutes))  # disjoint
    z = rng.random((30, len(moves))) < 0.5
    children = apply_moves(theta, moves, z)
    for child in children:
        assert tmo.mapping.violations(child, problem, delta=1.5) == []
    assert (holds(children, moves) == z).all()


def test_the_design_is_balanced() -> None:
    z = balanced_design(40, 12, 0.25, np.random.default_rng(0))
    assert z.shape == (40, 12)
    assert (z.sum(axis=0) == 10).all()
    assert z.any(axis=1).all()


def test_the_fit_finds_the_moves_that_help() -> None:
    rng = np.random.default_rng(1)
    beta = np.zeros(30)
    beta[:3] = 0.5
    beta[3:6] = -0.5
    z = balanced_design(120, 30, 0.3, rng)
    y = 10.0 + z @ beta + rng.normal(0.0, 0.3, 120)
    fit = fit_additive(z, y)
    prob = fit.p_positive()
    assert (prob[:3] > 0.95).all()
    assert (prob[3:6] < 0.05).all()
    assert 0.15 < fit.sigma < 0.45
    assert np.abs(fit.mean[6:]).max() < 0.25  # shrunk towards 0


def test_ocba_samples_the_contenders_not_the_hopeless() -> None:
    means = np.array([1.0, 1.02, 0.5])
    counts = np.array([10, 10, 10])
    assert ocba_next(means, counts, 0.1) in (0, 1)


def test_a_run_spends_its_budget_and_improves(problem: tmo.Problem, tmp_path: Path) -> None:
    res = run_factorial(problem, SMALL, out=tmp_path / "run", progress=False)
    assert res.timesteps <= SMALL.budget
    assert res.history[-1]["timesteps"] == res.timesteps
    assert res.best_throughput >= res.history[0]["best"] - 0.5
    assert (tmp_path / "run" / "incumbents.csv").is_file()
    assert tmo.mapping.violations(res.best.theta, problem, delta=1.5) == []
    one = run_factorial(
        problem, dataclasses.replace(SMALL, n_threads=1), out=tmp_path / "one", progress=False
    )
    assert one.best.theta.tolist() == res.best.theta.tolist()
    assert one.best_throughput == res.best_throughput


def test_resume_after_a_crash_equals_an_uninterrupted_run(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    full = run_factorial(problem, SMALL, out=tmp_path / "full", progress=False)
    strip = [{k: v for k, v in row.items() if k not in TIMING} for row in full.history]
    for crash_at in (2, 9):
        fail_after(monkeypatch, crash_at)
        run = tmp_path / f"crash{crash_at}"
        with pytest.raises(CrashError):
            run_factorial(problem, SMALL, out=run, progress=False)
        monkeypatch.undo()
        resumed = run_factorial(problem, SMALL, resume=run, progress=False)
        assert resumed.best.theta.tolist() == full.best.theta.tolist()
        assert [{k: v for k, v in row.items() if k not in TIMING} for row in resumed.history] == strip


def test_bad_parameters_are_config_errors(problem: tmo.Problem) -> None:
    with pytest.raises(tmo.ConfigError, match="p_include"):
        FactorialConfig(p_include=1.0)
    with pytest.raises(tmo.ConfigError, match="accept"):
        FactorialConfig(accept=0.3)
    with pytest.raises(tmo.ConfigError, match="the start alone"):
        run_factorial(problem, FactorialConfig(budget=300), progress=False)
