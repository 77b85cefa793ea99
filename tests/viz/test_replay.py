"""tmo.viz.replay: recorded runs, their GIF and their PlanViz export."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest
from PIL import Image

import tmo
from tmo.viz import replay
from tmo.viz.trace import Trace, trace


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, 100)


@pytest.fixture(scope="module")
def mapping(problem: tmo.Problem) -> tmo.Mapping:
    return tmo.mapping.min_dist(problem)


@pytest.fixture(scope="module")
def positions(mapping: tmo.Mapping) -> np.ndarray:
    return replay.record(mapping, horizon=30, seed=3)


def test_record_shape_and_validity(problem: tmo.Problem, mapping: tmo.Mapping) -> None:
    pos = replay.record(mapping)
    assert pos.shape == (problem.horizon + 1, problem.n_agents)
    assert pos.dtype == np.uint32
    assert tmo.check_positions(problem.floor, pos) is None
    # the same run as evaluate_batch's simulation 0, and reproducible
    res = tmo.evaluate_batch([mapping], n_sims=1, seed=0, record_positions=True)
    assert res.positions is not None
    np.testing.assert_array_equal(pos, res.positions[0, 0])
    np.testing.assert_array_equal(pos, replay.record(mapping))


def test_record_other_horizon(positions: np.ndarray, problem: tmo.Problem) -> None:
    assert positions.shape == (31, problem.n_agents)
    assert tmo.check_positions(problem.floor, positions) is None


@pytest.mark.parametrize(("every", "with_mapping"), [(1, True), (4, False)])
def test_animate_writes_gif(
    problem: tmo.Problem,
    mapping: tmo.Mapping,
    positions: np.ndarray,
    tmp_path: Path,
    every: int,
    with_mapping: bool,
) -> None:
    background = mapping if with_mapping else None
    out = replay.animate(problem, positions, tmp_path / "run.gif", every=every, fps=5, mapping=background)
    assert out == tmp_path / "run.gif"
    with Image.open(out) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == math.ceil(positions.shape[0] / every)


def test_animate_rejects_bad_input(problem: tmo.Problem, positions: np.ndarray, tmp_path: Path) -> None:
    with pytest.raises(tmo.InputError, match="every"):
        replay.animate(problem, positions, tmp_path / "x.gif", every=0)
    with pytest.raises(tmo.InputError, match="shape"):
        replay.animate(problem, positions[0], tmp_path / "x.gif")
    with pytest.raises(tmo.InputError, match="outside"):
        replay.animate(problem, positions + 10_000, tmp_path / "x.gif")


# a decoder written from PlanViz's documented "MAPF" model: R col + 1, L col - 1, U row + 1, D row - 1, W wait
_STEP = {"R": (0, 1), "L": (0, -1), "U": (1, 0), "D": (-1, 0), "W": (0, 0)}


def _decode(start: list, actions: str) -> list[tuple[int, int]]:
    r, c = int(start[0]), int(start[1])
    cells = [(r, c)]
    for a in actions.split(","):
        dr, dc = _STEP[a]
        r, c = r + dr, c + dc
        cells.append((r, c))
    return cells


@pytest.fixture(scope="module")
def closing() -> Trace:
    """A short run on the small floor whose chutes close (small capacity) and that recirculates."""
    problem = tmo.Problem(tmo.Floor.small(), 6, 30, 150, config=tmo.SimConfig(chute_capacity=4))
    return trace(tmo.mapping.min_dist(problem), seed=5)


def test_to_planviz_replays_to_the_recording(closing: Trace, tmp_path: Path) -> None:
    out = replay.to_planviz(closing, tmp_path / "run.json")
    doc = json.loads(out.read_text())
    positions = closing.positions
    problem = closing.mapping.problem
    horizon, team = positions.shape[0] - 1, positions.shape[1]
    assert doc["version"] == "2024 LoRR"
    assert doc["actionModel"] == "MAPF"
    assert doc["AllValid"] == "Yes"
    assert doc["teamSize"] == team
    assert doc["makespan"] == horizon
    assert len(doc["start"]) == len(doc["actualPaths"]) == len(doc["plannerPaths"]) == team
    assert doc["errors"] == [] == doc["scheduleErrors"]
    cols = problem.floor.cols
    for a in range(team):
        assert doc["start"][a][2] == "N/A"
        assert len(doc["actualPaths"][a].split(",")) == horizon
        assert doc["plannerPaths"][a] == doc["actualPaths"][a]
        cells = _decode(doc["start"][a], doc["actualPaths"][a])
        assert [r * cols + c for r, c in cells] == positions[:, a].tolist()
    # some robot moves in every direction's axis, so the test sees both kinds of move
    letters = set(",".join(doc["actualPaths"]).split(","))
    assert letters <= set(_STEP)
    assert letters & {"U", "D"}
    assert letters & {"L", "R"}


def test_to_planviz_tasks_schedule_and_events(closing: Trace, tmp_path: Path) -> None:
    """Read as the Start-Kit's format documents them: tasks [id, release, [row, col, ...]], a schedule
    "step:id,..." per robot, events [step, robot, task, errand index]; each finished task's robot stands on
    its location at the event's step."""
    doc = json.loads(replay.to_planviz(closing, tmp_path / "run.json").read_text())
    cols = closing.mapping.problem.floor.cols
    tasks = {t[0]: t for t in doc["tasks"]}
    assert len(tasks) == len(doc["tasks"]) == closing.task_goal.size
    owner: dict[int, tuple[int, int]] = {}
    for robot, sched in enumerate(doc["actualSchedule"]):
        for entry in sched.split(","):
            step, tid = (int(x) for x in entry.split(":"))
            assert tasks[tid][1] == step
            owner[tid] = (robot, step)
    assert set(owner) == set(tasks)
    assert doc["plannerSchedule"] == doc["actualSchedule"]
    assert doc["numTaskFinished"] == len(doc["events"])
    c = closing.counts
    assert doc["numTaskFinished"] == c["pickups"] + c["sorted"] + c["recirculated"]
    steps = [e[0] for e in doc["events"]]
    assert steps == sorted(steps)
    for step, robot, tid, errand in doc["events"]:
        assert errand == 1
        assert owner[tid][0] == robot
        assert owner[tid][1] < step
        (row, col) = tasks[tid][2]
        assert closing.positions[step, robot] == row * cols + col


def test_to_planviz_marks_invalid_recordings(closing: Trace, tmp_path: Path) -> None:
    clash = closing.positions.copy()
    clash[:, 1] = clash[:, 0]  # robot 1 shadows robot 0: a vertex conflict at every step
    floor = closing.mapping.problem.floor
    assert tmo.check_positions(floor, clash) is not None
    bad = dataclasses.replace(closing, positions=clash)
    doc = json.loads(replay.to_planviz(bad, tmp_path / "clash.json").read_text())
    assert doc["AllValid"] == "No"


def test_to_planviz_writes_map(closing: Trace, tmp_path: Path) -> None:
    replay.to_planviz(closing, tmp_path / "run.json")
    lines = (tmp_path / "run.map").read_text().splitlines()
    floor = closing.mapping.problem.floor
    assert lines[:4] == ["type octile", f"height {floor.rows}", f"width {floor.cols}", "map"]
    grid = lines[4:]
    assert len(grid) == floor.rows
    assert all(len(row) == floor.cols for row in grid)
    assert set("".join(grid)) <= set("@T.SE")  # letters PlanViz's loader keeps
    for r, (row, tmo_row) in enumerate(zip(grid, floor.layout, strict=True)):
        for c, (ch, tmo_ch) in enumerate(zip(row, tmo_row, strict=True)):
            assert ch == {"w": "S", "e": "E"}.get(tmo_ch, tmo_ch), (r, c)
    # and tmo reads PlanViz's map back as the same floor: tmo -> PlanViz -> tmo
    back = tmo.load_floor(tmp_path / "run.map")
    assert back.layout == floor.layout


def test_planviz_actions_rejects_jumps(problem: tmo.Problem) -> None:
    floor = problem.floor
    free = [i for i, ch in enumerate("".join(floor.layout)) if ch == "."]
    pos = np.array([[free[0]], [free[0] + 2]], dtype=np.uint32)
    with pytest.raises(tmo.InputError, match="jumps"):
        replay.planviz_actions(floor, pos)
    # a row-wrap is not a move either: the last column of one row to the first of the next
    wrap = np.array([[floor.cols - 1], [floor.cols]], dtype=np.uint32)
    with pytest.raises(tmo.InputError, match="jumps"):
        replay.planviz_actions(floor, wrap)
