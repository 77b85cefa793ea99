"""The operations files: disabled chutes, pinned chutes and volume scenarios, as CSV (docs/formats.md).

- **Disabled chutes**: a header ``chute`` (chute indices) or ``cell`` (the chutes' cell ids), then one a row.
- **Pinned chutes**: a header ``chute,destination`` or ``cell,destination``, then one pin a row.
- **Volume scenarios**: a header ``destination,<name>,<name>,...``; an optional row
  ``probability,<p>,<p>,...`` (any positive scale; default equal); then one row per destination
  ``0 .. N-1`` with its volume in each scenario (any scale: each column is normalised).

All files are UTF-8 (a byte-order mark is accepted); blank rows are skipped; errors name the file and row.
"""

from __future__ import annotations

import csv
import io
import math
from os import PathLike
from pathlib import Path

from tmo._core import Floor
from tmo.errors import ConfigError, TmoIOError

__all__ = ["read_disabled", "read_pinned", "read_scenarios"]

Scenario = tuple[str, float, list[float]]


def _rows(path: Path, what: str) -> list[tuple[int, list[str]]]:
    """The non-blank rows of a CSV with their 1-based line numbers."""
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as e:
        raise TmoIOError(f"cannot read {what} {path}: {e}") from e
    except UnicodeDecodeError as e:
        raise ConfigError(f"{what} {path} is not UTF-8 text ({e})") from None
    rows = [
        (i, [c.strip() for c in row])
        for i, row in enumerate(csv.reader(io.StringIO(text)), start=1)
        if row and any(c.strip() for c in row)
    ]
    if not rows:
        raise ConfigError(f"{what} {path} is empty; it needs a header row")
    return rows


def _int(value: str, path: Path, line: int, what: str) -> int:
    try:
        return int(value)
    except ValueError:
        raise ConfigError(f"{what} {path}, row {line}: {value!r} is not an integer") from None


def _chute(kind: str, value: int, floor: Floor, path: Path, line: int, what: str) -> int:
    """A chute index from a chute index or a cell id."""
    if kind == "chute":
        if not 0 <= value < floor.n_chutes:
            raise ConfigError(
                f"{what} {path}, row {line}: chute {value} does not exist (floor {floor.name} has chutes 0 "
                f"to {floor.n_chutes - 1})"
            )
        return value
    index = floor.chute_index(value) if value >= 0 else None
    if index is None:
        raise ConfigError(f"{what} {path}, row {line}: cell {value} is not a chute of floor {floor.name}")
    return int(index)


def read_disabled(path: str | PathLike[str], floor: Floor) -> list[int]:
    """Reads a disabled-chutes file (module docs) and returns the chute indices, in file order.

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: For a wrong header, a row that is not one integer, a chute the floor lacks or a chute
            listed twice.
    """
    path, what = Path(path), "disabled chutes"
    rows = _rows(path, what)
    header = [c.lower() for c in rows[0][1]]
    if header not in (["chute"], ["cell"]):
        raise ConfigError(f"{what} {path}: the first row must be the header 'chute' or 'cell'")
    out: list[int] = []
    for line, row in rows[1:]:
        if len(row) != 1:
            raise ConfigError(f"{what} {path}, row {line}: expected one {header[0]}, got {row!r}")
        chute = _chute(header[0], _int(row[0], path, line, what), floor, path, line, what)
        if chute in out:
            raise ConfigError(f"{what} {path}, row {line}: chute {chute} is listed twice")
        out.append(chute)
    return out


def read_pinned(path: str | PathLike[str], floor: Floor) -> dict[int, int]:
    """Reads a pinned-chutes file (module docs) and returns ``{chute index: destination}``.

    Destinations are checked against the problem's N when the problem is built.

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: For a wrong header, a bad row, a chute the floor lacks or a chute pinned twice.
    """
    path, what = Path(path), "pinned chutes"
    rows = _rows(path, what)
    header = [c.lower() for c in rows[0][1]]
    if header not in (["chute", "destination"], ["cell", "destination"]):
        raise ConfigError(
            f"{what} {path}: the first row must be the header 'chute,destination' or 'cell,destination'"
        )
    out: dict[int, int] = {}
    for line, row in rows[1:]:
        if len(row) != 2:
            raise ConfigError(f"{what} {path}, row {line}: expected '{header[0]},destination', got {row!r}")
        chute = _chute(header[0], _int(row[0], path, line, what), floor, path, line, what)
        if chute in out:
            raise ConfigError(f"{what} {path}, row {line}: chute {chute} is pinned twice")
        out[chute] = _int(row[1], path, line, what)
    return out


def read_scenarios(path: str | PathLike[str], n_destinations: int) -> list[Scenario]:
    """Reads a volume-scenarios file (module docs): ``(name, probability, volumes[N])`` per scenario.

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: For a wrong header, a repeated name, a bad probability or volume, an unknown or missing
            destination (the message names the row).
    """
    path, what = Path(path), "volume scenarios"
    rows = _rows(path, what)
    header = rows[0][1]
    names = header[1:]
    if header[0].lower() != "destination" or not names or not all(names):
        raise ConfigError(f"{what} {path}: the first row must be 'destination,<scenario>,<scenario>,...'")
    if len(set(names)) != len(names):
        raise ConfigError(f"{what} {path}: scenario names must be unique, got {names}")
    body = rows[1:]
    probabilities = [1.0] * len(names)
    if body and body[0][1][0].lower() == "probability":
        line, row = body.pop(0)
        probabilities = [_number(c, path, line, what, positive=True) for c in _cells(row, names, path, line)]
    volumes: dict[int, list[float]] = {}
    for line, row in body:
        d = _int(row[0], path, line, what)
        if not 0 <= d < n_destinations:
            raise ConfigError(
                f"{what} {path}, row {line}: unknown destination {d} (N = {n_destinations}: use 0 to "
                f"{n_destinations - 1})"
            )
        if d in volumes:
            raise ConfigError(f"{what} {path}, row {line}: destination {d} is listed twice")
        volumes[d] = [_number(c, path, line, what) for c in _cells(row, names, path, line)]
    missing = [d for d in range(n_destinations) if d not in volumes]
    if missing:
        raise ConfigError(
            f"{what} {path}: destinations {missing[:10]} have no row (give every 0 to {n_destinations - 1})"
        )
    return [
        (name, probabilities[k], [volumes[d][k] for d in range(n_destinations)])
        for k, name in enumerate(names)
    ]


def _cells(row: list[str], names: list[str], path: Path, line: int) -> list[str]:
    if len(row) != len(names) + 1:
        raise ConfigError(
            f"volume scenarios {path}, row {line}: expected {len(names) + 1} cells (one per scenario), "
            f"got {len(row)}"
        )
    return row[1:]


def _number(value: str, path: Path, line: int, what: str, *, positive: bool = False) -> float:
    try:
        x = float(value)
    except ValueError:
        raise ConfigError(f"{what} {path}, row {line}: {value!r} is not a number") from None
    if not math.isfinite(x) or x < 0 or (positive and x == 0):
        need = "> 0" if positive else ">= 0"
        raise ConfigError(f"{what} {path}, row {line}: {value!r} is not a finite number {need}")
    return x
