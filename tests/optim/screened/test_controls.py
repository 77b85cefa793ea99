"""Control variates (tmo.optim.screened.controls): the recorded noise excess, the controls, the online fit
and their use."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import tmo
from tests.helpers import fail_after
from tmo.optim.screened.controls import CONTROLS, MIN_DOF, ControlVariate, noise_controls
from tmo.optim.screened.loop import ScreenedEAConfig, run_screened_ea

T = 200
N = 6


def _problem(noise_mean: float) -> tmo.Problem:
    cfg = tmo.SimConfig(chute_capacity=3, closed_base=20.0, closed_coef=0.0, closed_noise_mean=noise_mean)
    return tmo.Problem(tmo.Floor.small(), N, 20, T, config=cfg)


@pytest.fixture(scope="module")
def closing() -> tmo.Problem:
    return _problem(30.0)


def _thetas(problem: tmo.Problem, k: int) -> np.ndarray:
    return np.stack([tmo.mapping.random_valid(problem, seed=s).theta for s in range(k)])


def test_noise_excess_is_recorded_and_has_mean_0(closing: tmo.Problem) -> None:
    th = _thetas(closing, 2)
    res = tmo.evaluate_batch(th, closing, n_sims=200, seed=1, n_threads=2, record_usage=True)
    ex, late = res.chute_noise_excess, res.chute_noise_excess_late
    assert ex is not None
    assert late is not None
    assert ex.shape == late.shape == (2, 200, closing.n_chutes)
    recirc = th == N - 1
    for b in range(2):
        assert (ex[b][:, recirc[b]] == 0).all(), "recirculation chutes never close"
        total = ex[b].sum(axis=1)
        assert np.abs(total).max() > 0
        # each closure's term has mean 0: the run totals average to 0 within sampling error
        assert abs(total.mean()) < 4 * total.std(ddof=1) / np.sqrt(len(total))
        assert abs(late[b].sum(axis=1).mean()) < 4 * late[b].sum(axis=1).std(ddof=1) / np.sqrt(len(total))
        # a closure lasts floor(20 + eps) <= 20 + eps steps (less when cut at T)
        upper = res.closures[b] * (20.0 + 30.0) + total
        assert (res.closed_chute_steps[b] <= upper + 1e-6).all()
    plain = tmo.evaluate_batch(th, closing, n_sims=3, seed=1, n_threads=1)
    assert plain.chute_noise_excess is None
    assert plain.chute_noise_excess_late is None


def test_no_noise_no_excess() -> None:
    p = _problem(0.0)
    res = tmo.evaluate_batch(_thetas(p, 2), p, n_sims=3, seed=0, n_threads=1, record_usage=True)
    assert res.closures.sum() > 0
    assert res.chute_noise_excess is not None
    assert not res.chute_noise_excess.any()
    assert res.chute_noise_excess_late is not None
    assert not res.chute_noise_excess_late.any()


def test_noise_controls_by_hand(closing: tmo.Problem) -> None:
    m = closing.n_chutes
    theta = np.arange(m) % N  # destination d on chutes d, d + N, ...
    ex = np.zeros((1, 2, m))
    late = np.zeros((1, 2, m))
    ex[0, 0, 0], late[0, 0, 0] = 5.0, 4.0  # a closure of destination 0 in simulation 0
    ex[0, 1, N - 1], late[0, 1, N - 1] = 7.0, 7.0  # recirculation: left out
    x = noise_controls(closing, theta[None, :], ex, late)
    assert x.shape == (1, 2, len(CONTROLS))
    w = np.asarray(closing.weights, dtype=np.float64)
    v0 = w[0] / w.sum()
    c0 = float((theta == 0).sum())
    expected = np.array([5.0, 4.0, 4.0 / c0, 4.0 * v0 / c0**2, 5.0 * v0 / c0**2]) * 1e-4
    np.testing.assert_allclose(x[0, 0], expected)
    np.testing.assert_array_equal(x[0, 1], 0.0)


def test_control_variate_learns_beta_from_within_mapping_deviations() -> None:
    rng = np.random.default_rng(0)
    beta = np.array([0.5, -1.0, 2.0, 0.0, 3.0])
    cv = ControlVariate()
    x0 = rng.normal(size=(4, 3, 5))
    y0 = rng.normal(size=(4, 3))
    np.testing.assert_array_equal(cv.adjust(y0, x0), y0)  # no fit yet: unchanged
    cv.update(rng.normal(size=(10, 1)), rng.normal(size=(10, 1, 5)))  # one simulation each: no information
    assert cv.dof == 0
    for _ in range(30):
        means = rng.normal(18.0, 1.0, size=(3, 1))  # the mappings' own means differ and must not matter
        x = rng.normal(size=(3, 4, 5))
        cv.update(means + x @ beta + rng.normal(0, 0.01, size=(3, 4)), x)
    assert cv.dof == 30 * 3 * 3 >= MIN_DOF
    np.testing.assert_allclose(cv.beta, beta, atol=0.02)
    y = np.full((2, 3), 19.0)
    np.testing.assert_allclose(cv.adjust(y, x0[:2]), y - x0[:2] @ cv.beta)
    other = ControlVariate()
    other.load(cv.state())
    np.testing.assert_array_equal(other.beta, cv.beta)


def test_the_adjustment_cuts_the_variance(closing: tmo.Problem) -> None:
    th = _thetas(closing, 6)
    res = tmo.evaluate_batch(th, closing, n_sims=60, seed=2, n_threads=2, record_usage=True)
    assert res.chute_noise_excess is not None
    assert res.chute_noise_excess_late is not None
    x = noise_controls(closing, th, res.chute_noise_excess, res.chute_noise_excess_late)
    cv = ControlVariate()
    cv.update(res.throughput[:3], x[:3])  # fitted on three mappings, applied to the other three
    adj = cv.adjust(res.throughput[3:], x[3:])
    assert adj.var(axis=1).mean() < 0.95 * res.throughput[3:].var(axis=1).mean()


SMALL = ScreenedEAConfig(budget=60 * T * 5, lam=6, n_start=None, n_promote=2, seed=3, n_threads=1)


def test_screened_ea_with_control_variates_resumes_exactly(
    closing: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = dataclasses.replace(SMALL, control_variates=True)
    full = run_screened_ea(closing, config, out=tmp_path / "full", progress=False)
    off = run_screened_ea(
        closing, dataclasses.replace(SMALL, control_variates=False), out=tmp_path / "off", progress=False
    )
    assert [r["best"] for r in full.history] != [r["best"] for r in off.history]
    state = tmo.runs.RunFolder.open(tmp_path / "full").load_checkpoint()
    assert state is not None
    assert state.state["controls"]["dof"] >= MIN_DOF
    fail_after(monkeypatch, 20, KeyboardInterrupt)
    with pytest.raises(KeyboardInterrupt):
        run_screened_ea(closing, config, out=tmp_path / "crash", progress=False)
    monkeypatch.undo()
    resumed = run_screened_ea(closing, config, resume=tmp_path / "crash", progress=False)
    assert resumed.best == full.best
    assert resumed.best_throughput == full.best_throughput
    compared = ("evaluations", "best", "mean", "timesteps", "accepted")
    assert [[r[c] for c in compared] for r in resumed.history] == [
        [r[c] for c in compared] for r in full.history
    ]


def test_control_variates_is_a_bool() -> None:
    with pytest.raises(tmo.ConfigError, match="control_variates"):
        ScreenedEAConfig(control_variates=1)  # type: ignore[arg-type]


def test_without_closure_noise_nothing_is_recorded_or_adjusted(tmp_path: Path) -> None:
    quiet = _problem(0.0)
    on = run_screened_ea(quiet, SMALL, out=tmp_path / "on", progress=False)
    off = run_screened_ea(
        quiet, dataclasses.replace(SMALL, control_variates=False), out=tmp_path / "off", progress=False
    )
    assert [r["best"] for r in on.history] == [r["best"] for r in off.history]
    state = tmo.runs.RunFolder.open(tmp_path / "on").load_checkpoint()
    assert state is not None
    assert state.state["controls"] is None
