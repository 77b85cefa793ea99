"""The work order (tmo.operations.work_order): the changed chutes, forced first, then by estimated gain."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

import tmo
from tests.helpers import RULES_BARE as BARE
from tests.helpers import RULES_DISABLED as DISABLED
from tests.helpers import RULES_PINNED as PINNED
from tests.helpers import RULES_PROBLEM as PROBLEM
from tests.helpers import RULES_START as START
from tmo.operations.work_order import COLUMNS, Change, changed_chutes, work_order, write_work_order

#: START repaired onto the rules: only the 4 forced changes.
FIRST = tmo.mapping.repair_array(START, PROBLEM, center=START, max_changes=4)


def new_theta() -> np.ndarray:
    """FIRST with two swaps (1 <-> 6, 13 <-> 16) and the recirculation chute moved from 21 to 22."""
    theta = FIRST.copy()
    assert theta[[1, 6, 13, 16, 21, 22]].tolist() == [0, 1, 2, 0, 3, 2]
    theta[[1, 6]] = theta[[6, 1]]
    theta[[13, 16]] = theta[[16, 13]]
    theta[21], theta[22] = 2, 3
    assert tmo.mapping.is_valid(theta, PROBLEM)
    return theta


CURRENT = tmo.Mapping(START, BARE)
NEW = tmo.Mapping(new_theta(), PROBLEM)
CHANGED = [0, 1, 5, 6, 10, 13, 16, 21, 22, 30]


def test_changed_chutes_lists_exactly_the_differences() -> None:
    lines = changed_chutes(CURRENT, NEW)
    assert [c.chute for c in lines] == CHANGED
    assert [c.chute for c in lines] == np.flatnonzero(NEW.theta != START).tolist()
    cells = tmo.Floor.small().chutes
    for c in lines:
        assert (c.cell, c.old, c.new) == (int(cells[c.chute]), int(START[c.chute]), int(NEW.theta[c.chute]))
        assert c.forced == (c.chute in DISABLED or c.chute in PINNED)
        assert c.gain is None
    assert [c.new for c in lines if c.chute in DISABLED] == [-1, -1]
    assert changed_chutes(NEW, NEW) == []


def test_changed_chutes_of_two_floors_is_refused() -> None:
    other = tmo.Problem(tmo.Floor.study(2), 4, 20, 100)
    with pytest.raises(tmo.ConfigError, match="different floors"):
        changed_chutes(CURRENT, tmo.mapping.random_valid(other))


@pytest.fixture(scope="module")
def order() -> list[Change]:
    return work_order(CURRENT, NEW, n_sims=4, seed=7)


def test_forced_first_then_by_gain_then_the_inseparable(order: list[Change]) -> None:
    assert sorted(c.chute for c in order) == CHANGED
    assert [c.chute for c in order[:4]] == [0, 5, 10, 30]  # the forced ones, in chute order
    assert all(c.forced and c.gain is None for c in order[:4])
    estimated = order[4:-1]
    assert sorted(c.chute for c in estimated) == [1, 6, 13, 16, 21]
    gains = [c.gain for c in estimated]
    assert all(g is not None for g in gains)
    assert gains == sorted(gains, reverse=True)  # type: ignore[type-var]
    for c in estimated:
        assert not c.forced
        assert c.gain_low is not None
        assert c.gain_high is not None
        assert c.gain_low <= c.gain <= c.gain_high  # type: ignore[operator]
    # chute 22 took the recirculation chute's place: undoing it alone leaves destination 3 without a chute
    last = order[-1]
    assert (last.chute, last.gain, last.gain_low, last.forced) == (22, None, None, False)


def test_a_gain_is_the_paired_difference_of_undoing_it(order: list[Change]) -> None:
    c = order[4]
    undone = NEW.to_array()
    undone[c.chute] = c.old
    a = tmo.evaluate_batch(NEW.theta[None], PROBLEM, n_sims=4, seed=7).throughput[0]
    b = tmo.evaluate_batch(undone[None], PROBLEM, n_sims=4, seed=7).throughput[0]
    assert c.gain == pytest.approx(float((a - b).mean()), abs=1e-12)


def test_only_forced_changes_need_no_simulation() -> None:
    lines = work_order(CURRENT, tmo.Mapping(FIRST, PROBLEM), n_sims=2)
    assert [(c.chute, c.forced, c.gain) for c in lines] == [(i, True, None) for i in (0, 5, 10, 30)]


def test_write_work_order_writes_the_documented_columns(order: list[Change], tmp_path: Path) -> None:
    path = tmp_path / "work_order.csv"
    write_work_order(order, path)
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames or ()) == COLUMNS
        rows = list(reader)
    assert COLUMNS == (
        "step", "chute", "cell", "old_destination", "new_destination", "forced", "gain", "gain_low",
        "gain_high",
    )  # fmt: skip
    assert [r["step"] for r in rows] == [str(i) for i in range(1, len(order) + 1)]
    for r, c in zip(rows, order, strict=True):
        assert (int(r["chute"]), int(r["cell"])) == (c.chute, c.cell)
        assert (int(r["old_destination"]), int(r["new_destination"])) == (c.old, c.new)
        assert r["forced"] == ("yes" if c.forced else "no")
        if c.gain is None:
            assert r["gain"] == r["gain_low"] == r["gain_high"] == ""
        else:
            assert float(r["gain"]) == pytest.approx(c.gain, rel=1e-5, abs=1e-9)
            assert float(r["gain_low"]) <= float(r["gain"]) <= float(r["gain_high"])
    write_work_order([], tmp_path / "empty.csv")
    assert (tmp_path / "empty.csv").read_text() == ",".join(COLUMNS) + "\n"
