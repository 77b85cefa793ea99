"""The throughput / changed chutes trade-off (tmo.operations.tradeoff)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import tmo
from tests.helpers import RULES_BARE, RULES_N
from tests.helpers import RULES_PROBLEM as PROBLEM
from tests.helpers import RULES_START as START
from tmo.operations.tradeoff import RESCORE_SEED, TradeoffPoint, tradeoff

#: Today's mapping, already meeting the rules.
TODAY = tmo.mapping.repair_array(START, PROBLEM, center=START, max_changes=4)
TINY = {"budget": 3000, "lam": 4, "n_start": 4, "n_promote": 1, "n_sims": 1, "seed": 1}


@pytest.fixture(scope="module")
def points(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[TradeoffPoint], Path]:
    out = tmp_path_factory.mktemp("tradeoff")
    found = tradeoff(
        PROBLEM, TODAY, [0, 2, 4], config=TINY, full=True, rescore_sims=3, out=out, progress=False
    )
    return found, out


def test_points_stay_within_their_budgets(points: tuple[list[TradeoffPoint], Path]) -> None:
    found, out = points
    assert [p.max_changes for p in found] == [0, 2, 4, None]
    for p in found:
        assert p.changed == int((p.mapping.theta != TODAY).sum())
        if p.max_changes is not None:
            assert p.changed <= p.max_changes
        assert tmo.mapping.violations(p.mapping.theta, PROBLEM) == []
        assert p.gain_low <= p.gain <= p.gain_high
    assert [p.run_dir for p in found] == [None, out / "k002", out / "k004", out / "full"]
    for p in found[1:]:
        assert p.run_dir is not None
        assert (p.run_dir / "best.json").is_file()
    full = tmo.RunFolder.open(out / "full").config["config"]
    assert full["max_changes"] is None
    assert full["start"] == TODAY.tolist()
    assert tmo.RunFolder.open(out / "k004").config["config"]["max_changes"] == 4


def test_k0_is_today_with_no_gain(points: tuple[list[TradeoffPoint], Path]) -> None:
    zero = points[0][0]
    np.testing.assert_array_equal(zero.mapping.theta, TODAY)
    assert (zero.changed, zero.gain, zero.gain_low, zero.gain_high) == (0, 0.0, 0.0, 0.0)


def test_points_are_rescored_on_common_streams(points: tuple[list[TradeoffPoint], Path]) -> None:
    found, _ = points
    base = tmo.evaluate_batch(TODAY[None], PROBLEM, n_sims=3, seed=RESCORE_SEED).throughput[0]
    for p in found:
        tp = tmo.evaluate_batch(p.mapping.theta[None], PROBLEM, n_sims=3, seed=RESCORE_SEED).throughput[0]
        assert p.throughput == pytest.approx(float(tp.mean()), abs=1e-12)
        assert p.gain == pytest.approx(float((tp - base).mean()), abs=1e-12)
        assert p.throughput_sem == pytest.approx(float(tp.std(ddof=1) / np.sqrt(3)), abs=1e-12)
    fields = found[-1].fields()
    assert fields["max_changes"] is None
    assert set(fields) == {
        "max_changes", "changed_chutes", "throughput", "throughput_sem", "gain", "gain_low", "gain_high",
        "run_dir",
    }  # fmt: skip


def test_a_mapping_that_breaks_the_rules_counts_the_forced_changes(tmp_path: Path) -> None:
    cfg = {"n_evals": 8, "lam": 4, "n_sims": 1, "seed": 2}
    found = tradeoff(
        PROBLEM, START, [4, 6], method="ea", config=cfg, rescore_sims=2, out=tmp_path, progress=False
    )
    assert [p.max_changes for p in found] == [4, 6]
    # at K = 4 only the forced changes fit: the repaired start
    np.testing.assert_array_equal(found[0].mapping.theta, TODAY)
    assert found[0].changed == 4
    assert found[0].gain == 0.0  # the baseline is today's mapping repaired onto the rules
    assert 4 <= found[1].changed <= 6


@pytest.mark.parametrize(
    ("budgets", "message"),
    [
        ([], "give at least one change budget"),
        ([2, 2], "must be distinct integers >= 0"),
        ([-1], "must be distinct integers >= 0"),
    ],
)
def test_bad_budgets(budgets: list[int], message: str, tmp_path: Path) -> None:
    with pytest.raises(tmo.ConfigError, match=message):
        tradeoff(PROBLEM, TODAY, budgets, config=TINY, out=tmp_path, progress=False)


def test_budget_below_the_forced_changes(tmp_path: Path) -> None:
    for k in (0, 3):
        with pytest.raises(tmo.ConfigError, match="allow at least 4 changes"):
            tradeoff(PROBLEM, START, [k], config=TINY, out=tmp_path / "r", progress=False)
    assert not (tmp_path / "r").exists()


def test_k0_is_today_as_it_is_outside_the_volume_bounds(tmp_path: Path) -> None:
    bare = tmo.mapping.min_dist(RULES_BARE).theta
    today = bare.copy()
    today[np.flatnonzero(bare == 0)[:3]] = RULES_N - 1  # four recirculation chutes, its bound is 2
    over = [v for v in tmo.mapping.violations(today, RULES_BARE, delta=1.5) if v.kind == "over_bound"]
    assert [(v.destination, v.count, v.bound) for v in over] == [(RULES_N - 1, 4, 2)]
    found = tradeoff(RULES_BARE, today, [0, 3], config=TINY, rescore_sims=2, out=tmp_path, progress=False)
    zero, three = found
    np.testing.assert_array_equal(zero.mapping.theta, today)  # not repaired
    assert (zero.changed, zero.gain, zero.gain_low, zero.gain_high) == (0, 0.0, 0.0, 0.0)
    assert zero.run_dir is None
    assert 2 <= three.changed <= 3  # the bound forces two of them
    assert tmo.mapping.is_valid(three.mapping.theta, RULES_BARE, delta=1.5)
    base = tmo.evaluate_batch(today[None], RULES_BARE, n_sims=2, seed=RESCORE_SEED).throughput[0]
    tp = tmo.evaluate_batch(three.mapping.theta[None], RULES_BARE, n_sims=2, seed=RESCORE_SEED).throughput[0]
    assert three.gain == pytest.approx(float((tp - base).mean()), abs=1e-12)  # gained over today as it is
