"""The screened EA's ``elite_pool``: replaced incumbents are kept; the search falls back to a better one."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tmo
import tmo.runs
import tmo.screened_ea
from tmo.screened_ea import ScreenedEAConfig, run_screened_ea

T = 200
# without control variates: the fake simulator below returns throughputs only, no closure noise to adjust by
SMALL = ScreenedEAConfig(
    budget=60 * T * 5, lam=6, n_promote=2, max_incumbent_sims=8, seed=3, control_variates=False
)


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, T)


class _Flattering:
    """A fake evaluate_batch: a mapping's first ``n_first`` simulations score 10 + u (u fixed per mapping,
    in [0, 1)), every later one 5 + u. Every challenger looks better than it is, until it is re-evaluated."""

    def __init__(self, n_first: int) -> None:
        self.n_first = n_first
        self.seen: dict[bytes, int] = {}
        self.u: dict[bytes, float] = {}
        self.rng = np.random.default_rng(0)

    def __call__(self, thetas: Any, problem: tmo.Problem, **kwargs: Any) -> tmo.BatchResult:
        rows = np.asarray(thetas, dtype=np.int64)
        n = int(kwargs["n_sims"])
        tp = np.empty((len(rows), n))
        for r, theta in enumerate(rows):
            key = theta.tobytes()
            u = self.u.setdefault(key, float(self.rng.random()))
            for k in range(n):
                count = self.seen.get(key, 0)
                tp[r, k] = (10.0 if count < self.n_first else 5.0) + u
                self.seen[key] = count + 1
        zeros = np.zeros((len(rows), n), dtype=np.int64)
        return tmo.BatchResult(
            pickups=zeros,
            sorted=zeros,
            recirculated=zeros,
            closures=zeros,
            closed_chute_steps=zeros,
            throughput=tp,
            recirculation_rate=tp * 0,
            sorted_per_step=tp * 0,
            recirculated_share=tp * 0,
            horizon=problem.horizon,
            seed=int(kwargs["seed"]),
        )


def _pool_of(run: Path) -> tuple[dict[str, Any], list[tuple[np.ndarray, list[float]]]]:
    loaded = tmo.runs.RunFolder.open(run).load_checkpoint()
    assert loaded is not None
    state = loaded[0]
    return state, [(np.asarray(th), list(r)) for th, r in state["pool"]]


def test_bad_pool_size_is_a_config_error() -> None:
    with pytest.raises(tmo.ConfigError, match=r"elite_pool = -1: use 0 \(off\)"):
        ScreenedEAConfig(elite_pool=-1)
    assert ScreenedEAConfig.from_dict(ScreenedEAConfig(elite_pool=4).to_dict()).elite_pool == 4


@pytest.mark.parametrize("size", [0, 1])
def test_off_is_the_method_without_a_pool(problem: tmo.Problem, tmp_path: Path, size: int) -> None:
    base = run_screened_ea(problem, SMALL, out=tmp_path / "base", progress=False)
    off = run_screened_ea(
        problem, dataclasses.replace(SMALL, elite_pool=size), out=tmp_path / "off", progress=False
    )
    assert off.best == base.best
    assert [r["best"] for r in off.history] == [r["best"] for r in base.history]
    assert not any(r["reverted"] for r in off.history)
    assert _pool_of(tmp_path / "off")[1] == []


def test_a_flattered_challenger_falls_back_to_the_kept_incumbent(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # screening (1) + promotion (5) are flattering; re-evaluations show the truth, 5 lower
    monkeypatch.setattr(tmo.screened_ea, "evaluate_batch", _Flattering(n_first=6))
    config = dataclasses.replace(SMALL, elite_pool=3, close_sims=0, max_incumbent_sims=40)
    res = run_screened_ea(problem, config, out=tmp_path / "run", progress=False)
    reverted = [r for r in res.history if r["reverted"]]
    assert reverted, "re-evaluations lowered every new incumbent, so the search must fall back"
    # a fall-back makes an earlier incumbent current again, and it is logged as an incumbent change
    seen: list[bytes] = []
    changes = iter(res.incumbents)
    for row in res.history:
        if row["accepted"] or row["reverted"]:
            _, _, theta = next(changes)
            if row["reverted"] and not row["accepted"]:
                assert theta.tobytes() in seen
            seen.append(theta.tobytes())
    assert next(changes, None) is None
    state, pool = _pool_of(tmp_path / "run")
    assert 1 <= len(pool) <= config.elite_pool - 1
    inc_mean = float(np.mean(state["incumbent_sims"]))
    assert all(float(np.mean(r)) <= inc_mean for _, r in pool)
    assert [float(np.mean(r)) for _, r in pool] == sorted((float(np.mean(r)) for _, r in pool), reverse=True)
    assert res.best_throughput == pytest.approx(inc_mean)


def test_without_a_pool_the_flattered_challengers_are_kept(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(tmo.screened_ea, "evaluate_batch", _Flattering(n_first=6))
    config = dataclasses.replace(SMALL, close_sims=0, max_incumbent_sims=40)
    res = run_screened_ea(problem, config, out=tmp_path / "run", progress=False)
    assert not any(r["reverted"] for r in res.history)


def test_pool_members_are_earlier_incumbents_below_the_current_one(
    problem: tmo.Problem, tmp_path: Path
) -> None:
    config = dataclasses.replace(SMALL, elite_pool=3, budget=120 * T * 5)
    res = run_screened_ea(problem, config, out=tmp_path / "run", progress=False)
    state, pool = _pool_of(tmp_path / "run")
    earlier = {th.tobytes() for _, _, th in res.incumbents}
    inc_mean = float(np.mean(state["incumbent_sims"]))
    assert len(pool) <= 2
    for theta, runs in pool:
        assert theta.astype(np.int64).tobytes() in earlier
        assert float(np.mean(runs)) <= inc_mean
        assert tmo.mapping.violations(theta, problem, delta=config.delta) == []
