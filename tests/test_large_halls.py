"""Large halls: floors past 65,534 cells and 10,000 robots simulate with checked plans; the memory their
tables need is stated before anything is built, and a floor past the memory budget is refused up front."""

from __future__ import annotations

import numpy as np
import pytest

import tmo
from tests.helpers import sim

#: The environment variable that overrides tmo's memory budget (in MiB).
BUDGET_VAR = "TMO_MEMORY_BUDGET_MB"


def hall() -> tmo.Floor:
    """A 140 x 500 hall in the study's pattern with chutes 16 cells apart: 248 chutes, small tables."""
    return tmo.Floor.generate(140, 500, pitch=16, name="hall_140_500")


def test_a_140_by_500_hall_with_10000_robots_simulates_200_checked_steps() -> None:
    floor = hall()
    assert (floor.rows, floor.cols, floor.n_chutes) == (140, 500, 248)
    problem = tmo.Problem(floor, 100, 10_000, 200)
    theta = tmo.mapping.random_valid(problem, seed=3).theta[None, :]
    # every step is checked by the plan validator; the positions are recorded and checked again below
    res = sim(theta, problem, n_sims=2, seed=4, record_positions=True)
    assert res.positions is not None
    assert res.positions.shape == (1, 2, 201, 10_000)
    for s in range(2):
        assert tmo.check_positions(floor, res.positions[0, s]) is None
        assert len(np.unique(res.positions[0, s, -1])) == 10_000
    assert (res.pickups > 0).all()
    assert (res.sorted > 0).all()
    # one thread gives the same simulations
    one = sim(theta, problem, n_sims=2, seed=4, record_positions=True, n_threads=1)
    assert np.array_equal(one.positions, res.positions)
    assert np.array_equal(one.throughput, res.throughput)


def test_the_memory_of_the_tables_is_stated_before_they_are_built() -> None:
    floor = hall()
    n_targets = len(floor.workstations) + len(floor.endpoints)
    cells = floor.rows * floor.cols
    assert floor.table_bytes() == cells * n_targets * 2 + (cells + 1) // 2 * n_targets + cells


def test_a_floor_past_the_memory_budget_is_refused_up_front(monkeypatch: pytest.MonkeyPatch) -> None:
    # the hall's tables need about 220 MiB: refused under a budget of 16 MiB, naming the need and the fix
    monkeypatch.setenv(BUDGET_VAR, "16")
    with pytest.raises(tmo.ConfigError, match=r"distance tables of this floor would need (\d+) MiB") as err:
        hall()
    message = str(err.value)
    assert "more than tmo's budget of 16 MiB" in message
    assert f"set the environment variable {BUDGET_VAR} to at least" in message
    need = int(message.split("would need ")[1].split(" MiB")[0])
    assert need > 200
    assert isinstance(err.value, tmo.TmoError)
    # a budget at the need accepts it, and a study floor is far below any reasonable budget
    monkeypatch.setenv(BUDGET_VAR, str(need))
    assert hall().n_chutes == 248
    monkeypatch.setenv(BUDGET_VAR, "64")
    assert tmo.Floor.study(3).n_chutes == 703


@pytest.mark.parametrize("value", ["0", "-1", "many", "1.5"])
def test_a_budget_that_is_not_a_number_of_mib_is_refused(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    monkeypatch.setenv(BUDGET_VAR, value)
    with pytest.raises(tmo.ConfigError, match=f"{BUDGET_VAR}.*whole number of MiB"):
        tmo.Floor.small()


def test_more_robots_than_the_planner_holds_are_refused() -> None:
    floor = tmo.Floor.generate(300, 300, pitch=40)
    assert floor.n_traversable > 65_534
    with pytest.raises(tmo.ConfigError, match="use at most 65534 robots"):
        tmo.Problem(floor, 10, 65_535, 10)
