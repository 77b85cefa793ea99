"""Recorded runs: positions and visits, and the plan validator as an oracle on hand-corrupted runs."""

from __future__ import annotations

import numpy as np
import pytest

import tmo
from tests.helpers import sim


@pytest.fixture(scope="module")
def recorded(small_problem: tmo.Problem, small_mappings: list[tmo.Mapping]) -> tmo.BatchResult:
    problem = small_problem.replace(horizon=150)
    thetas = np.stack([m.theta for m in small_mappings[:3]])
    return sim(thetas, problem, n_sims=2, record_positions=True, record_visits=True)


def test_positions_shape(recorded: tmo.BatchResult, small_problem: tmo.Problem) -> None:
    assert recorded.positions is not None
    assert recorded.positions.shape == (3, 2, 150 + 1, small_problem.n_agents)
    assert recorded.positions.dtype == np.uint32


def test_start_cells_are_distinct_traversable_cells(
    recorded: tmo.BatchResult, small_floor: tmo.Floor
) -> None:
    assert recorded.positions is not None
    flat = "".join(small_floor.layout)
    for b in range(3):
        for s in range(2):
            start = recorded.positions[b, s, 0]
            assert len(set(start.tolist())) == start.size
            assert all(flat[c] in ".ew" for c in start.tolist())


def test_recorded_runs_are_valid(recorded: tmo.BatchResult, small_floor: tmo.Floor) -> None:
    assert recorded.positions is not None
    for b in range(3):
        for s in range(2):
            assert tmo.check_positions(small_floor, recorded.positions[b, s]) is None
            assert tmo._core.check_positions(small_floor, recorded.positions[b, s].astype(np.int64)) is None


def test_visits_sum_to_robot_steps(recorded: tmo.BatchResult, small_problem: tmo.Problem) -> None:
    assert recorded.visits is not None
    assert recorded.positions is not None
    floor = small_problem.floor
    assert recorded.visits.shape == (3, 2, floor.rows * floor.cols)
    assert (recorded.visits.sum(axis=2) == small_problem.n_agents * 150).all()
    # visits count the cells after every move, i.e. the positions of steps 1..T
    for b in range(3):
        for s in range(2):
            counted = np.bincount(recorded.positions[b, s, 1:].ravel(), minlength=floor.rows * floor.cols)
            assert np.array_equal(counted, recorded.visits[b, s])
    # never on a chute or an obstacle
    blocked = np.array([ch in "@T" for ch in "".join(floor.layout)])
    assert (recorded.visits[:, :, blocked] == 0).all()


def test_not_recorded_by_default(small_problem: tmo.Problem, small_mappings: list[tmo.Mapping]) -> None:
    res = sim(small_mappings[:1], n_sims=1)
    assert res.positions is None
    assert res.visits is None


@pytest.fixture
def run(recorded: tmo.BatchResult) -> np.ndarray:
    assert recorded.positions is not None
    return recorded.positions[0, 1].astype(np.int64)


def _moving_robot(run: np.ndarray, t: int) -> int:
    moved = np.flatnonzero(run[t + 1] != run[t])
    assert moved.size > 0
    return int(moved[0])


def test_vertex_conflict_is_reported(run: np.ndarray, small_floor: tmo.Floor) -> None:
    # find robots k and j such that j could step onto the cell k moves to at the same step
    cols = small_floor.cols
    found = None
    for t in range(10, run.shape[0] - 1):
        for k in np.flatnonzero(run[t + 1] != run[t]).tolist():
            target = int(run[t + 1, k])
            for j in range(run.shape[1]):
                (r1, c1), (r2, c2) = divmod(int(run[t, j]), cols), divmod(target, cols)
                if j != k and abs(r1 - r2) + abs(c1 - c2) <= 1:
                    found = (t, k, j, target)
                    break
            if found:
                break
        if found:
            break
    assert found is not None
    t, k, j, target = found
    bad = run[: t + 2].copy()
    bad[t + 1, j] = target
    msg = tmo.check_positions(small_floor, bad)
    assert msg is not None
    a, b = sorted((j, k))
    assert msg == f"invalid plan at step {t}: robots {a} and {b} both end on cell {target}"


def test_two_robots_on_one_cell(small_floor: tmo.Floor) -> None:
    c = 2 * small_floor.cols + 5
    msg = tmo.check_positions(small_floor, np.array([[c, c + 1], [c + 1, c + 1]]))
    assert msg is not None
    assert f"robots 0 and 1 both end on cell {c + 1}" in msg
    # at the start already
    msg = tmo.check_positions(small_floor, np.array([[c, c], [c, c + 1]]))
    assert msg is not None
    assert "step 0" in msg


def test_swap_is_reported(small_floor: tmo.Floor) -> None:
    c = 2 * small_floor.cols + 5
    msg = tmo.check_positions(small_floor, np.array([[c, c + 1], [c + 1, c]]))
    assert msg == f"invalid plan at step 0: robots 0 and 1 swap cells {c} and {c + 1}"
    # a rotation of four robots around a 2x2 block is allowed
    cols = small_floor.cols
    rot = np.array([[c, c + 1, c + 1 + cols, c + cols], [c + 1, c + 1 + cols, c + cols, c]])
    assert tmo.check_positions(small_floor, rot) is None


def test_jump_is_reported(run: np.ndarray, small_floor: tmo.Floor) -> None:
    bad = run.copy()
    t = 30
    k = _moving_robot(run, t)
    # robot k jumps two cells at once
    bad[t + 1 :, k] = run[t, k] + 2 * (run[t + 1, k] - run[t, k])
    msg = tmo.check_positions(small_floor, bad[: t + 2])
    assert msg is not None
    assert msg.startswith(f"invalid plan at step {t}: robot {k} ")
    assert "jumps" in msg or "non-traversable" in msg


def test_move_onto_a_chute_or_outside_is_reported(run: np.ndarray, small_floor: tmo.Floor) -> None:
    bad = run.copy()
    bad[5, 3] = small_floor.chutes[0]
    msg = tmo.check_positions(small_floor, bad)
    assert msg is not None
    assert "non-traversable" in msg
    bad = run.copy()
    bad[7, 2] = -1
    msg = tmo.check_positions(small_floor, bad)
    assert msg is not None
    assert "step 6" in msg


def test_staying_put_is_valid(small_floor: tmo.Floor) -> None:
    still = np.tile(small_floor.workstations[:3], (5, 1))
    assert tmo.check_positions(small_floor, still) is None
    assert tmo.check_positions(small_floor, still[:1]) is None


def test_check_positions_needs_a_2d_integer_array(small_floor: tmo.Floor) -> None:
    with pytest.raises(tmo.InputError, match="integer array"):
        tmo.check_positions(small_floor, np.zeros((3, 2)))
    with pytest.raises(tmo.InputError, match=r"shape \(3,\)"):
        tmo.check_positions(small_floor, np.zeros(3, dtype=np.int64))
