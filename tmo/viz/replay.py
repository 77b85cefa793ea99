"""Watching a floor move: record one simulation, animate it as a GIF, export it for PlanViz.

:func:`record` runs one simulation with ``record_positions=True`` and returns every robot's cell at every
step; :func:`animate` draws those positions over the floor with matplotlib and writes a GIF (Pillow; the
``viz`` extra); :func:`to_planviz` writes a :class:`tmo.viz.trace.Trace` in the current JSON output format of
the League of Robot Runners' Start-Kit that PlanViz reads (``"2024 LoRR"``, rotation-free ``"MAPF"`` actions,
with tasks, schedule and events) together with the floor as a MovingAI ``.map`` file in PlanViz's letters.
The self-contained HTML replay is :func:`tmo.viz.html.to_html`.

Example:
    >>> import tmo, tmo.viz.replay
    >>> problem = tmo.Problem(tmo.Floor.small(), 6, 20, 100)
    >>> positions = tmo.viz.replay.record(tmo.mapping.min_dist(problem), horizon=30)
    >>> positions.shape
    (31, 20)
    >>> from tmo.viz.trace import trace
    >>> tr = trace(tmo.mapping.min_dist(problem), horizon=30)
    >>> tmo.viz.replay.to_planviz(tr, "run.json")  # doctest: +SKIP
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo._core import Floor, Problem
from tmo.errors import InputError
from tmo.evaluate import check_positions, evaluate_batch
from tmo.mapping import Mapping
from tmo.viz.colors import ROBOT_EDGE, ROBOT_EMPTY
from tmo.viz.trace import Trace

__all__ = [
    "PLANVIZ_MOVES",
    "animate",
    "planviz_actions",
    "planviz_map",
    "planviz_plan",
    "record",
    "to_planviz",
]

#: PlanViz's rotation-free ("MAPF") actions as (row, column) steps. PlanViz decodes ``U`` as row + 1 and
#: ``D`` as row - 1 (its own documented convention, kept from the LoRR decoder), ``R`` / ``L`` as column
#: + 1 / - 1 and ``W`` as a wait.
PLANVIZ_MOVES: dict[tuple[int, int], str] = {
    (0, 0): "W",
    (1, 0): "U",
    (-1, 0): "D",
    (0, 1): "R",
    (0, -1): "L",
}


def record(mapping: Mapping, *, horizon: int | None = None, seed: int = 0) -> npt.NDArray[np.uint32]:
    """Simulates a mapping once and returns every robot's cell at every step.

    Args:
        mapping: The mapping (its problem gives the floor, robots and horizon).
        horizon: Another horizon T (default: the problem's).
        seed: Master seed (the run is simulation 0 of mapping 0 under this seed).

    Returns:
        ``[T + 1, N_a]`` cell ids (``row * cols + col``), row 0 the initial positions.
    """
    problem = mapping.problem
    if horizon is not None:
        problem = problem.replace(horizon=horizon)
        mapping = Mapping(mapping.theta, problem)
    res = evaluate_batch([mapping], problem, n_sims=1, seed=seed, record_positions=True)
    assert res.positions is not None
    return np.ascontiguousarray(res.positions[0, 0], dtype=np.uint32)


def _as_positions(floor: Floor, positions: npt.ArrayLike) -> npt.NDArray[np.int64]:
    pos = np.asarray(positions)
    if pos.ndim != 2 or pos.shape[0] < 1 or pos.shape[1] < 1:
        raise InputError(f"positions must be a [T + 1, N_a] array of cell ids, got shape {pos.shape}")
    if not np.issubdtype(pos.dtype, np.integer):
        raise InputError(f"positions must hold integer cell ids, got dtype {pos.dtype}")
    pos = pos.astype(np.int64)
    n_cells = floor.rows * floor.cols
    if pos.min() < 0 or pos.max() >= n_cells:
        raise InputError(f"positions hold cell ids outside 0..{n_cells - 1} of floor {floor.name}")
    return pos


def animate(
    problem: Problem,
    positions: npt.ArrayLike,
    path: str | Path,
    *,
    every: int = 1,
    fps: int = 10,
    mapping: Mapping | None = None,
    dpi: int = 80,
) -> Path:
    """Writes a GIF of the robots moving over the floor.

    Frames show steps ``0, every, 2 * every, ...`` up to T (``ceil((T + 1) / every)`` frames). The floor is
    drawn as in :func:`tmo.viz.plots.plot_mapping`, with the mapping's chute colours when ``mapping`` is given
    (grey chutes otherwise); robots are white discs ringed in black, colours that no chute has.

    Args:
        problem: The problem the positions were recorded on.
        positions: ``[T + 1, N_a]`` cell ids, e.g. from :func:`record`.
        path: Where to write the GIF.
        every: Draw every ``every``-th step.
        fps: Frames per second of the GIF.
        mapping: Optional mapping whose chute colours form the background.
        dpi: Resolution of the frames (dots per inch of a figure about 6 inches wide).

    Returns:
        The path written.

    Raises:
        InputError: If ``every``, ``fps`` or ``dpi`` is below 1 or the positions are not cells of the floor.
        MissingExtraError: If matplotlib or Pillow is missing (install ``tmo[viz]``).
    """
    if every < 1 or fps < 1 or dpi < 1:
        raise InputError(f"every, fps and dpi must be at least 1, got every={every}, fps={fps}, dpi={dpi}")
    from tmo.extras import require

    require("matplotlib", "a GIF replay")
    require("PIL", "a GIF replay")
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from tmo.viz.plots import _draw_floor, chute_colors

    floor = problem.floor
    pos = _as_positions(floor, positions)
    steps = list(range(0, pos.shape[0], every))
    rows, cols = np.divmod(pos, floor.cols)

    scale = min(0.25, 6.0 / max(floor.rows, floor.cols))
    fig = Figure(figsize=(max(2.0, floor.cols * scale), max(2.0, floor.rows * scale + 0.35)), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.01, 0.01, 0.98, 0.9))
    colors = chute_colors(mapping, top=10) if mapping is not None else None
    recirc = (
        floor.chutes[mapping.theta == problem.n_destinations - 1]
        if mapping is not None
        else np.zeros(0, dtype=np.int64)
    )
    _draw_floor(ax, floor, colors, np.asarray(recirc, dtype=np.int64))
    dots = ax.scatter(cols[0], rows[0], s=max(4.0, 900.0 / max(floor.rows, floor.cols)), c=ROBOT_EMPTY,
                      edgecolors=ROBOT_EDGE, linewidths=0.8, zorder=4)  # fmt: skip
    title = ax.set_title("", fontsize=9)

    def draw(t: int) -> tuple[Any, ...]:
        dots.set_offsets(np.column_stack([cols[t], rows[t]]))
        title.set_text(f"{floor.name}: t = {t} of {pos.shape[0] - 1}, {pos.shape[1]} robots")
        return dots, title

    anim = FuncAnimation(fig, draw, frames=steps, blit=False, repeat=False, cache_frame_data=False)
    out = Path(path)
    anim.save(str(out), writer=PillowWriter(fps=fps))
    return out


def planviz_actions(floor: Floor, positions: npt.ArrayLike) -> list[str]:
    """Each robot's moves as PlanViz "MAPF" actions (see :data:`PLANVIZ_MOVES`).

    Args:
        floor: The floor of the positions.
        positions: ``[T + 1, N_a]`` cell ids.

    Returns:
        ``N_a`` lists joined by commas, each of T actions.

    Raises:
        InputError: If a robot jumps between cells that are not 4-neighbours.
    """
    pos = _as_positions(floor, positions)
    r, c = np.divmod(pos, floor.cols)
    dr, dc = np.diff(r, axis=0), np.diff(c, axis=0)
    bad = np.abs(dr) + np.abs(dc) > 1
    if bad.any():
        t, a = (int(x[0]) for x in np.nonzero(bad))
        raise InputError(f"robot {a} jumps from cell {pos[t, a]} to {pos[t + 1, a]} at step {t}: not a move")
    return [
        ",".join(PLANVIZ_MOVES[(int(dr[t, a]), int(dc[t, a]))] for t in range(dr.shape[0]))
        for a in range(pos.shape[1])
    ]


def planviz_plan(tr: Trace) -> dict[str, Any]:
    """The trace as a Start-Kit output document (``"2024 LoRR"``) that PlanViz reads, with tasks and events.

    Every tmo task (a pick-up at a workstation, a drop at an endpoint) is one single-errand task. Fields:
    ``version`` ``"2024 LoRR"``; ``actionModel`` ``"MAPF"``; ``teamSize``; ``start`` ``[row, col, "N/A"]``;
    ``makespan`` T; ``actualPaths`` and ``plannerPaths`` the moves (:func:`planviz_actions`); ``tasks``
    ``[id, release, [row, col]]`` (released when assigned); ``actualSchedule`` and ``plannerSchedule`` per
    robot ``"step:id,step:id,..."``; ``events`` ``[step, robot, id, 1]`` per finished task;
    ``numTaskFinished``; ``sumOfCost``; ``AllValid``; ``errors`` and ``scheduleErrors`` empty.
    Steps are rows of the trace.

    Args:
        tr: The trace.

    Returns:
        The document (JSON-ready).
    """
    floor = tr.mapping.problem.floor
    pos = _as_positions(floor, tr.positions)
    actions = planviz_actions(floor, pos)
    horizon, team = pos.shape[0] - 1, pos.shape[1]
    moved = np.diff(pos, axis=0) != 0
    # cost of a robot: steps until its last move (waits at the end are free), as the Start-Kit counts it
    last = np.where(moved.any(axis=0), horizon - np.argmax(moved[::-1], axis=0), 0)
    valid = check_positions(floor, pos) is None
    rows, cols = np.divmod(tr.task_goal, floor.cols)
    tasks = [[k, int(tr.task_assigned[k]), [int(rows[k]), int(cols[k])]] for k in range(tr.task_goal.size)]
    schedule: list[list[str]] = [[] for _ in range(team)]
    for k in range(tr.task_goal.size):
        schedule[int(tr.task_robot[k])].append(f"{int(tr.task_assigned[k])}:{k}")
    sched = [",".join(s) for s in schedule]
    done = np.flatnonzero(tr.task_finished >= 0)
    done = done[np.lexsort((done, tr.task_finished[done]))]
    events = [[int(tr.task_finished[k]), int(tr.task_robot[k]), int(k), 1] for k in done]
    return {
        "version": "2024 LoRR",
        "actionModel": "MAPF",
        "AllValid": "Yes" if valid else "No",
        "teamSize": team,
        "start": [[int(p // floor.cols), int(p % floor.cols), "N/A"] for p in pos[0]],
        "numTaskFinished": len(events),
        "sumOfCost": int(last.sum()),
        "makespan": horizon,
        "actualPaths": actions,
        "plannerPaths": actions,
        "plannerTimes": [],
        "errors": [],
        "scheduleErrors": [],
        "actualSchedule": sched,
        "plannerSchedule": sched,
        "events": events,
        "tasks": tasks,
    }


def to_planviz(tr: Trace, path: str | Path) -> Path:
    """Writes a trace as a PlanViz plan (JSON, :func:`planviz_plan`) and the floor as a ``.map`` beside it.

    The map is written to ``path`` with the suffix ``.map`` in PlanViz's letters (:func:`planviz_map`); open
    both with ``python3 script/run.py --map RUN.map --plan RUN.json`` from PlanViz's folder. PlanViz then
    lists the tasks assigned and finished; it has no notion of a chute, so chute states are shown only by the
    HTML replay (:func:`tmo.viz.html.to_html`).

    Args:
        tr: The trace, from :func:`tmo.viz.trace.trace`.
        path: Where to write the JSON plan.

    Returns:
        The JSON path written.
    """
    out = Path(path)
    out.write_text(json.dumps(planviz_plan(tr)))
    out.with_suffix(".map").write_text(planviz_map(tr.mapping.problem.floor))
    return out


def planviz_map(floor: Floor) -> str:
    """The floor as a MovingAI ``.map`` in the letters PlanViz reads.

    PlanViz's map loader knows only ``@`` and ``T`` (obstacles), ``.`` and ``S`` (free), ``E`` (free, drawn as
    an emitter): the Start-Kit's letters, which :meth:`tmo.Floor.to_movingai` writes with ``letters="lorr"``
    (workstations ``w`` as service points ``S``, endpoints ``e`` as emitters ``E``; chutes ``@`` and obstacles
    ``T`` stay obstacles). :func:`tmo.load_floor` reads the file back as the same floor.

    Args:
        floor: The floor.

    Returns:
        The ``.map`` text.
    """
    return floor.to_movingai(letters="lorr")
