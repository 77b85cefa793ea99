"""A problem's CSV files: destination volumes, disabled chutes, pinned chutes and volume scenarios.

- **Volumes**: a header ``destination,volume``, then one row per destination (any scale): destinations
  named by index ``0 .. N-1``, each once, or by code (``LON``, ``Leeds 2``; :mod:`tmo.problem.codes`), where
  row ``k`` is destination ``k`` and the last row recirculation.
- **Disabled chutes**: a header ``chute`` (chute indices), ``cell`` (the chutes' cell ids, ``row * columns +
  column``) or ``row,column``, then one chute a row.
- **Pinned chutes**: a header ``chute,destination``, ``cell,destination`` or ``row,column,destination``, then
  one pin a row.
- **Volume scenarios**: a header ``destination,<name>,<name>,...``; an optional row
  ``probability,<p>,<p>,...`` (any positive scale; default equal); then one row per destination
  ``0 .. N-1`` with its volume in each scenario (any scale: each column is normalised).

Pinned chutes and scenarios name destinations by index or, where the problem has codes, by code; one file
names all its destinations one way.

``tmo floors --show FLOOR --chutes`` lists every chute's index, cell id, row and column; messages name a chute
by both its index and its cell.

Every file is read by :func:`tmo.textfile.read_csv` (UTF-8, a byte-order mark accepted, blank rows skipped);
every error names the file and the row (``docs/formats.md``, section 7).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from os import PathLike
from pathlib import Path
from typing import NamedTuple

from tmo._core import Floor
from tmo.errors import ConfigError
from tmo.problem.codes import DestinationNames, is_index
from tmo.textfile import read_csv

__all__ = [
    "Scenario",
    "VolumeTable",
    "chute_name",
    "read_disabled",
    "read_pinned",
    "read_scenarios",
    "read_volume_table",
    "read_volumes",
]

#: A volume scenario: its name, probability and volumes ``[N]``.
Scenario = tuple[str, float, list[float]]


class VolumeTable(NamedTuple):
    """A volumes file: the volumes in destination order, and the destinations' codes if it names them so."""

    volumes: list[float]
    codes: tuple[str, ...] | None


def _int(value: str, where: str) -> int:
    try:
        return int(value)
    except ValueError:
        raise ConfigError(f"{where}: {value!r} is not an integer") from None


def _number(value: str, where: str, *, positive: bool = False) -> float:
    try:
        x = float(value)
    except ValueError:
        raise ConfigError(f"{where}: {value!r} is not a number") from None
    if not math.isfinite(x) or x < 0 or (positive and x == 0):
        raise ConfigError(f"{where}: {value!r} is not a finite number {'> 0' if positive else '>= 0'}")
    return x


def _destination(value: str, n_destinations: int | None, where: str) -> int:
    d = _int(value, where)
    if d < 0 or (n_destinations is not None and d >= n_destinations):
        top = "" if n_destinations is None else f" (N = {n_destinations}: use 0 to {n_destinations - 1})"
        raise ConfigError(f"{where}: unknown destination {d}{top}")
    return d


def _every_destination(seen: Mapping[int, object], n: int, what: str, path: Path) -> None:
    missing = [d for d in range(n) if d not in seen]
    if missing:
        raise ConfigError(f"{what} {path}: destinations {missing[:10]} have no row (give every 0 to {n - 1})")


def read_volumes(path: str | PathLike[str], n_destinations: int | None = None) -> list[float]:
    """Reads destination volumes from a CSV with a header ``destination,volume``.

    The volumes of :func:`read_volume_table`, without the codes.

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: If the header, a row, a destination or a volume is wrong (the message names the row).
    """
    return read_volume_table(path, n_destinations).volumes


def read_volume_table(path: str | PathLike[str], n_destinations: int | None = None) -> VolumeTable:
    """Reads destination volumes, and their codes if the file names them so, from a CSV with a header.

    The header is ``destination,volume``. Destinations are named by index, the integers ``0 .. N-1`` each
    listed once, or by code (any string that is not a whole number, each listed once:
    :mod:`tmo.problem.codes`), row ``k`` being destination ``k`` and the last row recirculation; never some
    of each. Volumes are finite numbers >= 0, not all 0 (any scale: tmo normalises them).

    Args:
        path: The CSV file.
        n_destinations: N, if known: every destination below it must be listed, none above (by code: N rows).

    Returns:
        The volumes in destination order, and the codes (None where the file names destinations by index).

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: If the header, a row, a destination or a volume is wrong (the message names the row).
    """
    path, what = Path(path), "volumes"
    rows = read_csv(path, what)
    if [c.lower() for c in rows[0][1]] != ["destination", "volume"]:
        raise ConfigError(f"{what} {path}: the first row must be the header 'destination,volume'")
    for line, row in rows[1:]:
        if len(row) != 2:
            raise ConfigError(f"{what} {path}, row {line}: expected 'destination,volume', got {row!r}")
    if any(not is_index(row[0]) for _, row in rows[1:]):
        return _coded_volumes(rows[1:], n_destinations, f"{what} {path}")
    volumes: dict[int, float] = {}
    for line, row in rows[1:]:
        where = f"{what} {path}, row {line}"
        d = _destination(row[0], n_destinations, where)
        if d in volumes:
            raise ConfigError(f"{where}: destination {d} is listed twice")
        volumes[d] = _number(row[1], where)
    _every_destination(volumes, n_destinations if n_destinations is not None else len(volumes), what, path)
    if not any(volumes.values()):
        raise ConfigError(f"{what} {path}: every volume is 0; give at least one destination a volume")
    return VolumeTable([volumes[d] for d in range(len(volumes))], None)


def _coded_volumes(rows: list[tuple[int, list[str]]], n_destinations: int | None, what: str) -> VolumeTable:
    """The volumes of a file that names its destinations by code (:func:`read_volume_table`)."""
    first: dict[str, int] = {}
    coded = next(line for line, row in rows if not is_index(row[0]))
    for line, row in rows:
        where = f"{what}, row {line}"
        code = row[0]
        if not code:
            raise ConfigError(f"{where}: the destination is empty; give its code (or name them all by index)")
        if is_index(code):
            raise ConfigError(
                f"{where}: {code!r} names a destination by index, but row {coded} names one by code: name "
                f"every destination by code or every one by index (a code is never a whole number: write "
                f"'D{code}')"
            )
        if code in first:
            raise ConfigError(f"{where}: destination {code!r} is listed twice (also row {first[code]})")
        first[code] = line
    if n_destinations is not None and len(first) != n_destinations:
        raise ConfigError(
            f"{what}: {len(first)} destinations named by code, but the problem has N = {n_destinations}; "
            "give one row per destination, recirculation last"
        )
    volumes = [_number(row[1], f"{what}, row {line}") for line, row in rows]
    if not any(volumes):
        raise ConfigError(f"{what}: every volume is 0; give at least one destination a volume")
    return VolumeTable(volumes, tuple(first))


#: The ways a file may name a chute: its header's first columns.
_CHUTE_KEYS = (["chute"], ["cell"], ["row", "column"])


def chute_name(floor: Floor, index: int) -> str:
    """``chute I (cell C, row R, column K)``: a chute by its index and its cell."""
    cell = int(floor.chutes[index])
    row, col = floor.coords(cell)
    return f"chute {index} (cell {cell}, row {row}, column {col})"


def _chute_key(header: list[str], rest: list[str]) -> list[str] | None:
    """The chute columns of ``header`` if it is one of :data:`_CHUTE_KEYS` followed by ``rest``."""
    for key in _CHUTE_KEYS:
        if header == [*key, *rest]:
            return key
    return None


def _chute(key: list[str], values: list[str], floor: Floor, where: str) -> int:
    """A chute index from a chute index, a cell id or a row and column."""
    numbers = [_int(v, where) for v in values]
    if key == ["chute"]:
        value = numbers[0]
        if not 0 <= value < floor.n_chutes:
            top = floor.n_chutes - 1
            raise ConfigError(
                f"{where}: chute {value} does not exist (floor {floor.name} has chutes 0 to {top}): a "
                "header 'cell' takes cell ids"
            )
        return value
    if key == ["cell"]:
        cell = numbers[0]
        index = floor.chute_index(cell) if 0 <= cell < floor.rows * floor.cols else None
        if index is None:
            raise ConfigError(
                f"{where}: cell {cell} is not a chute of floor {floor.name} (a header 'chute' takes chute "
                "indices; tmo floors --show FLOOR --chutes lists both)"
            )
        return int(index)
    row, col = numbers
    inside = 0 <= row < floor.rows and 0 <= col < floor.cols
    index = floor.chute_index(row * floor.cols + col) if inside else None
    if index is None:
        raise ConfigError(
            f"{where}: row {row}, column {col} is not a chute of floor {floor.name} ({floor.rows} rows, "
            f"{floor.cols} columns, counted from 0; tmo floors --show FLOOR --chutes lists the chutes)"
        )
    return int(index)


def read_disabled(path: str | PathLike[str], floor: Floor) -> list[int]:
    """Reads a disabled-chutes file (module docs) and returns the chute indices, in file order.

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: For a wrong header, a row that is not one integer, a chute the floor lacks or a chute
            listed twice.
    """
    path, what = Path(path), "disabled chutes"
    rows = read_csv(path, what)
    key = _chute_key([c.lower() for c in rows[0][1]], [])
    if key is None:
        raise ConfigError(
            f"{what} {path}: the first row must be the header 'chute' or 'cell' (chute indices or cell ids) "
            "or 'row,column'"
        )
    out: list[int] = []
    for line, row in rows[1:]:
        where = f"{what} {path}, row {line}"
        if len(row) != len(key):
            expected = f"one {key[0]}" if len(key) == 1 else f"'{','.join(key)}'"
            raise ConfigError(f"{where}: expected {expected}, got {row!r}")
        chute = _chute(key, row, floor, where)
        if chute in out:
            raise ConfigError(f"{where}: {chute_name(floor, chute)} is listed twice")
        out.append(chute)
    return out


def read_pinned(
    path: str | PathLike[str], floor: Floor, codes: tuple[str, ...] | None = None
) -> dict[int, int]:
    """Reads a pinned-chutes file (module docs) and returns ``{chute index: destination}``.

    Destinations by index are checked against the problem's N when the problem is built.

    Args:
        path: The CSV file.
        floor: The problem's floor.
        codes: The problem's destination codes (None: it has none, and the file names destinations by index).

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: For a wrong header, a bad row, a chute the floor lacks, a chute pinned twice or an
            unknown destination code.
    """
    path, what = Path(path), "pinned chutes"
    rows = read_csv(path, what)
    key = _chute_key([c.lower() for c in rows[0][1]], ["destination"])
    if key is None:
        raise ConfigError(
            f"{what} {path}: the first row must be the header 'chute,destination' or 'cell,destination' or "
            "'row,column,destination'"
        )
    out: dict[int, int] = {}
    names = DestinationNames(None if codes is None else len(codes), codes, check_range=codes is not None)
    for line, row in rows[1:]:
        where = f"{what} {path}, row {line}"
        if len(row) != len(key) + 1:
            raise ConfigError(f"{where}: expected '{','.join(key)},destination', got {row!r}")
        chute = _chute(key, row[:-1], floor, where)
        if chute in out:
            raise ConfigError(f"{where}: {chute_name(floor, chute)} is pinned twice")
        out[chute] = names.index(row[-1], where)
    return out


def read_scenarios(
    path: str | PathLike[str], n_destinations: int, codes: tuple[str, ...] | None = None
) -> list[Scenario]:
    """Reads a volume-scenarios file (module docs): ``(name, probability, volumes[N])`` per scenario.

    Args:
        path: The CSV file.
        n_destinations: The problem's N.
        codes: The problem's destination codes (None: it has none, and the file names destinations by index).

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: For a wrong header, a repeated name, a bad probability or volume, an unknown or missing
            destination (the message names the row).
    """
    path, what = Path(path), "volume scenarios"
    rows = read_csv(path, what)
    header = rows[0][1]
    names = header[1:]
    if header[0].lower() != "destination" or not names or not all(names):
        raise ConfigError(f"{what} {path}: the first row must be 'destination,<scenario>,<scenario>,...'")
    if len(set(names)) != len(names):
        raise ConfigError(f"{what} {path}: scenario names must be unique, got {names}")

    def cells(row: list[str], where: str) -> list[str]:
        if len(row) != len(names) + 1:
            raise ConfigError(f"{where}: expected {len(names) + 1} cells (one per scenario), got {len(row)}")
        return row[1:]

    body = rows[1:]
    probabilities = [1.0] * len(names)
    if body and body[0][1][0].lower() == "probability":
        line, row = body.pop(0)
        where = f"{what} {path}, row {line}"
        probabilities = [_number(c, where, positive=True) for c in cells(row, where)]
    volumes: dict[int, list[float]] = {}
    destinations = DestinationNames(n_destinations, codes)
    for line, row in body:
        where = f"{what} {path}, row {line}"
        d = destinations.index(row[0], where)
        if d in volumes:
            shown = d if is_index(row[0]) else repr(row[0])
            raise ConfigError(f"{where}: destination {shown} is listed twice")
        volumes[d] = [_number(c, where) for c in cells(row, where)]
    if codes is not None and any(not is_index(row[0]) for _, row in body):
        missing = [codes[d] for d in range(n_destinations) if d not in volumes]
        if missing:
            raise ConfigError(f"{what} {path}: destinations {missing[:10]} have no row (give every code)")
    _every_destination(volumes, n_destinations, what, path)
    return [
        (name, probabilities[k], [volumes[d][k] for d in range(n_destinations)])
        for k, name in enumerate(names)
    ]
