"""The bundled floors: the study's four sortation floors and a small test floor, all made by tmo's generator.

The project's ``maps/`` folder holds these floors as files, written by :func:`write_maps` (``tmo floors
--write maps``); they are identical cell for cell to the study's floors.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from tmo._core import Floor

__all__ = [
    "STUDY_SETUPS",
    "bundled_floors",
    "chute_table",
    "floor_counts",
    "small_floor",
    "study_floor",
    "write_maps",
]

#: Setup number -> (floor name, N destinations incl. recirculation, robots N_a) of the study.
STUDY_SETUPS: dict[int, tuple[str, int, int]] = {
    1: ("sortation_33_57", 100, 600),
    2: ("sortation_33_57_105-chutes", 42, 600),
    3: ("sortation_50_86", 300, 1200),
    4: ("sortation_50_86-325-chutes", 139, 1200),
}


def study_floor(k: int) -> Floor:
    """The study's floor of setup ``k`` (1-4)."""
    return Floor.study(k)


def small_floor() -> Floor:
    """A small dense floor for fast tests and demos."""
    return Floor.small()


def bundled_floors() -> dict[str, Floor]:
    """All bundled floors by name."""
    floors = [study_floor(k) for k in STUDY_SETUPS] + [small_floor()]
    return {f.name: f for f in floors}


def write_maps(folder: str | Path) -> list[Path]:
    """Writes every bundled floor as ``<name>.json`` into ``folder`` and returns the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, floor in bundled_floors().items():
        path = folder / f"{name}.json"
        path.write_text(floor.to_json())
        out.append(path)
    return out


def floor_counts(floor: Floor) -> dict[str, Any]:
    """What a floor is made of: its size and how many cells of each kind it has.

    Returns:
        ``name``, ``rows``, ``cols``, ``cells`` (rows x cols), ``chutes``, ``endpoints``, ``workstations``,
        ``free_cells`` (plain floor, ``.``), ``obstacles`` and ``traversable`` (the cells robots may use:
        free cells, endpoints and workstations).
    """
    letters = "".join(floor.layout)
    return {
        "name": floor.name,
        "rows": floor.rows,
        "cols": floor.cols,
        "cells": floor.rows * floor.cols,
        "chutes": floor.n_chutes,
        "endpoints": len(floor.endpoints),
        "workstations": len(floor.workstations),
        "free_cells": letters.count("."),
        "obstacles": letters.count("T"),
        "traversable": floor.n_traversable,
    }


def chute_table(floor: Floor) -> list[dict[str, Any]]:
    """One row per chute, in chute-index order: where it is and how far its nearest workstation is.

    Returns:
        Per chute: ``chute`` (its index, the position in a mapping), ``cell`` (its cell id, ``row * cols +
        col``), ``row``, ``col``, ``endpoints`` (its drop-off cells) and ``nearest_workstation`` (the fewest
        moves from one of its endpoints to a workstation; None if no workstation is reachable).
    """
    workstations = [int(w) for w in floor.workstations]
    rows = []
    for index, cell in enumerate(int(c) for c in floor.chutes):
        row, col = floor.coords(cell)
        ends = floor.endpoints_of(index)
        found = [d for e in ends for w in workstations if (d := floor.distance(w, e)) is not None]
        rows.append(
            {
                "chute": index,
                "cell": cell,
                "row": row,
                "col": col,
                "endpoints": ends,
                "nearest_workstation": min(found) if found else None,
            }
        )
    return rows
