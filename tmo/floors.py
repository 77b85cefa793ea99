"""Floors: the bundled ones, floor files read the way their user states, and what a floor is made of.

The bundled floors are the study's four sortation floors and a small test floor, all made by tmo's generator.
The project's ``maps/`` folder holds them as files, written by :func:`write_maps` (``tmo floors --write
maps``); they are identical cell for cell to the study's floors.

A floor file is read in one of two readings (:data:`READINGS`), which its user states and tmo never guesses:
tmo's own letters (``@`` marks the chutes, the default), or the League of Robot Runners' Start-Kit and PlanViz
letters (``@`` and ``T`` obstacles, ``S`` workstations, ``E`` endpoints), whose chutes are named by a list of
cells or by the rule :data:`OBSTACLES_NEXT_TO_ENDPOINTS` (:func:`read_floor`, :func:`read_chute_list`).
:func:`write_lorr_map` writes a floor the other way round: a map PlanViz draws, and the chute list beside it.
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import Any

from tmo._core import Floor, load_floor
from tmo.errors import ConfigError, FloorError
from tmo.textfile import check_regular_file, read_csv

__all__ = [
    "OBSTACLES_NEXT_TO_ENDPOINTS",
    "READINGS",
    "STUDY_SETUPS",
    "WORKSTATION_LETTERS",
    "ChuteList",
    "bundled_floors",
    "chute_table",
    "floor_counts",
    "floor_from_rows",
    "lorr_chute_list",
    "read_chute_list",
    "read_floor",
    "small_floor",
    "study_floor",
    "write_lorr_map",
    "write_maps",
]

#: The readings of a floor file: tmo's letters, or the Start-Kit's and PlanViz's with the chutes named.
READINGS = ("tmo", "lorr")
#: The chute rule of the LoRR reading: every obstacle (``@``, ``T``) with an endpoint among its 4-neighbours.
OBSTACLES_NEXT_TO_ENDPOINTS = "obstacles-next-to-endpoints"
#: The letters that may mark a LoRR map's workstations; the other one marks its endpoints.
WORKSTATION_LETTERS = ("S", "E")
#: The chutes of a LoRR-read map: the rule's name, or cells, each a cell id or a ``(row, column)`` pair.
ChuteList = str | Sequence[int | Sequence[int]]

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


# --- readings -----------------------------------------------------------------------------------------------


def read_chute_list(path: str | PathLike[str]) -> list[int | tuple[int, int]]:
    """Reads the chutes of a LoRR-read map from a chute list, a CSV file.

    The header is ``cell`` (cell ids, ``row * columns + column``, the Start-Kit's locations) or ``row,column``
    (counted from 0); then one chute a row, in any order.

    Returns:
        The cells as given: cell ids, or ``(row, column)`` pairs. The map checks them when it is read.

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: For a wrong header, a row that is not one or two integers >= 0, or no chute at all (the
            message names the file and the row).
    """
    path, what = Path(path), "chute list"
    rows = read_csv(path, what)
    header = [c.lower() for c in rows[0][1]]
    if header not in (["cell"], ["row", "column"]):
        raise ConfigError(
            f"{what} {path}: the first row must be the header 'cell' (cell ids, row * columns + column) or "
            f"'row,column', got {','.join(rows[0][1])!r}"
        )
    cells: list[int | tuple[int, int]] = []
    for line, row in rows[1:]:
        where = f"{what} {path}, row {line}"
        if len(row) != len(header) or not all(c.isdigit() for c in row):
            want = "one cell id" if header == ["cell"] else "a row and a column"
            raise ConfigError(f"{where}: expected {want} (integers >= 0), got {','.join(row)!r}")
        numbers = [int(c) for c in row]
        cells.append(numbers[0] if len(numbers) == 1 else (numbers[0], numbers[1]))
    if not cells:
        raise ConfigError(f"{what} {path}: it names no chute; list one cell a row under the header")
    return cells


def _chutes(chutes: ChuteList | PathLike[str] | None, base: Path | None) -> tuple[Any, Path | None]:
    """The chutes as the core takes them, and the chute list file they came from (None if none)."""
    if isinstance(chutes, str) and chutes == OBSTACLES_NEXT_TO_ENDPOINTS:
        return chutes, None
    if isinstance(chutes, str | PathLike):
        p = Path(chutes)
        p = p if p.is_absolute() or base is None else base / p
        if not p.exists():
            raise ConfigError(
                f"chutes {str(chutes)!r} is neither {OBSTACLES_NEXT_TO_ENDPOINTS!r} nor a chute list file "
                f"that exists ({p}): give the rule, a CSV 'cell' or 'row,column', or a list of cells"
            )
        return read_chute_list(p), p
    return chutes, None  # a list of cells (or None), which the core checks


def _check_reading(reading: str, chutes: object, workstation_letter: str | None) -> None:
    """Refuses a reading tmo does not know, and LoRR options given to tmo's reading or missing from LoRR's."""
    if reading not in READINGS:
        raise ConfigError(f"unknown reading {reading!r}: use {' or '.join(map(repr, READINGS))}")
    if reading == "tmo" and (chutes is not None or workstation_letter is not None):
        raise ConfigError(
            "chutes and the workstation letter go with the LoRR reading; in tmo's reading the '@' cells are "
            "the chutes"
        )
    if reading == "lorr" and chutes is None:
        raise ConfigError(
            "the LoRR reading needs the chutes named (the Start-Kit's letters mark none): a chute list file "
            f"(a CSV 'cell' or 'row,column'), a list of cells, or {OBSTACLES_NEXT_TO_ENDPOINTS!r}"
        )
    if workstation_letter is not None and workstation_letter not in WORKSTATION_LETTERS:
        raise ConfigError(
            f"unknown workstation letter {workstation_letter!r}: use 'S' (service points are workstations, "
            "emitters endpoints) or 'E' (the reverse)"
        )


def read_floor(
    path: str | PathLike[str],
    *,
    reading: str = "tmo",
    chutes: ChuteList | PathLike[str] | None = None,
    workstation_letter: str | None = None,
    base: str | PathLike[str] | None = None,
) -> Floor:
    """Reads a floor file in the reading its user states (the module docstring).

    Args:
        path: The file (``.map``, or the study's JSON with tmo's reading).
        reading: ``"tmo"`` (the default) or ``"lorr"``.
        chutes: With the LoRR reading, and required there: :data:`OBSTACLES_NEXT_TO_ENDPOINTS`, a chute list
            file (:func:`read_chute_list`) or a list of cell ids and ``(row, column)`` pairs.
        workstation_letter: With the LoRR reading: ``"S"`` (the default) or ``"E"``.
        base: The folder a relative chute list file is in (None: the current one).

    Returns:
        The floor, in tmo's letters.

    Raises:
        ConfigError: For an unknown reading or letter, LoRR options with tmo's reading, or a bad chute list.
        FloorError: If the map is not a valid floor; with the LoRR reading the message uses the map's letters
            and names the chute list file the chutes came from.
        TmoIOError: If a file cannot be read.
    """
    _check_reading(reading, chutes, workstation_letter)
    check_regular_file(path, "floor")  # before the core opens it: a FIFO would block forever
    if reading == "tmo":
        return load_floor(path)
    given, source = _chutes(chutes, None if base is None else Path(base))
    try:
        return load_floor(path, reading="lorr", chutes=given, workstation_letter=workstation_letter)
    except FloorError as e:
        if source is None:
            raise
        raise FloorError(f"{e} (the chutes are those of the chute list {source})") from None


def floor_from_rows(
    rows: Sequence[str],
    name: str = "floor",
    *,
    reading: str = "tmo",
    chutes: ChuteList | PathLike[str] | None = None,
    workstation_letter: str | None = None,
    base: str | PathLike[str] | None = None,
) -> Floor:
    """A floor from row strings in the reading its user states: :func:`read_floor` for a layout given inline.

    Raises:
        ConfigError: As :func:`read_floor`.
        FloorError: As :func:`read_floor`.
        TmoIOError: If a chute list file cannot be read.
    """
    _check_reading(reading, chutes, workstation_letter)
    if reading == "tmo":
        return Floor.from_layout(rows, name=name)
    given, source = _chutes(chutes, None if base is None else Path(base))
    try:
        return Floor.from_layout(
            rows, name=name, reading="lorr", chutes=given, workstation_letter=workstation_letter
        )
    except FloorError as e:
        if source is None:
            raise
        raise FloorError(f"{e} (the chutes are those of the chute list {source})") from None


def lorr_chute_list(floor: Floor) -> str:
    """The chutes of ``floor`` as a chute list (:func:`read_chute_list`).

    A header ``cell``, then each chute's cell id in chute-index order.
    """
    return "".join(f"{c}\n" for c in ["cell", *floor.chutes.tolist()])


def write_lorr_map(floor: Floor, path: str | PathLike[str]) -> tuple[Path, Path]:
    """Writes ``floor`` as a ``.map`` in the Start-Kit's letters and its chute list beside it.

    The map is what PlanViz draws (:meth:`Floor.to_movingai` with ``letters="lorr"``: chutes ``@`` and walls
    ``T``, both obstacles, as PlanViz's two-colour map format allows no other); the chute list
    (``<stem>.chutes.csv``, :func:`lorr_chute_list`) names the chutes, so that the LoRR reading of the two
    files gives ``floor`` back, as tmo's reading of the map alone does.

    Returns:
        The map's path and the chute list's.
    """
    out = Path(path)
    chutes = out.with_suffix(".chutes.csv")
    out.write_text(floor.to_movingai(letters="lorr"))
    chutes.write_text(lorr_chute_list(floor))
    return out, chutes
