"""A run's history: one row per iteration, appended to ``history.csv``.

The optimisers append one dict per iteration (:data:`HISTORY_COLUMNS` first, then their own columns);
:func:`history_csv` writes them as CSV (integers as integers, floats so that they read back exactly; a missing
or None value as an empty cell), :func:`history_lines` the rows alone, to append to such a file;
:func:`parse_history` reads a file's text back as the rows that wrote it, and :func:`read_history_columns` as
one numpy array per column.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping as MappingABC
from collections.abc import Sequence
from pathlib import Path
from typing import cast

import numpy as np
import numpy.typing as npt

from tmo.errors import TmoIOError
from tmo.textfile import read_csv

__all__ = [
    "HISTORY",
    "HISTORY_COLUMNS",
    "History",
    "history_csv",
    "history_header",
    "history_lines",
    "parse_history",
    "read_history_columns",
]

#: The first columns of ``history.csv``, in order; optimisers may add their own after these.
HISTORY_COLUMNS = ("iteration", "evaluations", "best", "mean", "evals_per_s", "elapsed_s")
#: The history's file name in a run folder.
HISTORY = "history.csv"
#: What the fix of a damaged ``history.csv`` is.
_REWRITE = "restore it from a copy of the run, or start the run again in a new folder"

History = list[dict[str, float | int]]


def history_header(history: Sequence[MappingABC[str, float | int | None]]) -> list[str]:
    """The columns of ``history``: :data:`HISTORY_COLUMNS` first, then other keys in first-seen order."""
    columns = list(HISTORY_COLUMNS)
    seen = set(columns)
    for row in history:
        for k in row:
            if k not in seen:
                seen.add(k)
                columns.append(k)
    return columns


def history_lines(history: Sequence[MappingABC[str, float | int | None]], columns: Sequence[str]) -> str:
    """The rows of ``history`` as CSV lines under ``columns`` (no header): what an append adds."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in history:
        writer.writerow(["" if (v := row.get(c)) is None else _cell(v) for c in columns])
    return buf.getvalue()


def history_csv(history: Sequence[MappingABC[str, float | int | None]]) -> str:
    """The history as CSV text: the header (:func:`history_header`), then one line per row."""
    columns = history_header(history)
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(columns)
    return buf.getvalue() + history_lines(history, columns)


def _value(cell: str) -> float | int | None:
    """A cell read back: None if empty, an int if it is one, else a float."""
    if not cell:
        return None
    try:
        return int(cell)
    except ValueError:
        return float(cell)


def parse_history(text: str, path: Path) -> tuple[list[str], History]:
    """The columns and rows that wrote the ``history.csv`` text ``text`` (:func:`history_csv`), exactly.

    An empty cell reads back as None, an integer as an int, anything else as a float; writing the rows again
    gives ``text`` byte for byte, or the text is refused.

    Raises:
        TmoIOError: If ``text`` is not a history that tmo wrote (the message names ``path``).
    """
    lines = list(csv.reader(io.StringIO(text)))
    if not lines:
        raise TmoIOError(f"history {path} is empty: it has no header; {_REWRITE}")
    columns, rows = lines[0], []
    try:
        for cells in lines[1:]:
            if len(cells) != len(columns):
                raise ValueError(f"a row has {len(cells)} cells, the header {len(columns)}")
            rows.append({c: _value(v) for c, v in zip(columns, cells, strict=True)})
    except ValueError as e:
        raise TmoIOError(f"history {path} is damaged ({e}); {_REWRITE}") from None
    if history_header(rows) != columns or history_csv(rows) != text:
        raise TmoIOError(
            f"history {path} was not written by tmo or was edited: its rows do not read back as written; "
            f"{_REWRITE}"
        )
    return columns, cast(History, rows)


def _cell(value: float | int) -> str:
    """A CSV cell: integers as integers, floats with full precision (``repr`` round-trips)."""
    if isinstance(value, (bool, np.bool_)):
        return str(int(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    f = float(value)
    return repr(f) if math.isfinite(f) else str(f)


def _column(cells: list[str], name: str, lines: list[int], path: Path) -> npt.NDArray[np.generic]:
    """One column: int64 if every cell is an integer, else float64 (an empty cell is NaN)."""
    try:
        return np.array([int(c) for c in cells], dtype=np.int64)
    except ValueError:
        pass
    out = np.empty(len(cells), dtype=np.float64)
    for k, c in enumerate(cells):
        try:
            out[k] = float(c) if c else math.nan
        except ValueError:
            raise TmoIOError(
                f"history {path} is damaged: row {lines[k]}, column {name!r} holds {c!r}, not a number; "
                f"{_REWRITE}"
            ) from None
    return out


def read_history_columns(path: Path) -> dict[str, npt.NDArray[np.generic]]:
    """The columns of a ``history.csv``, in file order, each a numpy array with one entry per iteration.

    Args:
        path: The file.

    Returns:
        ``{column: [n_iterations] array}``: int64 where every cell is an integer (``iteration``,
        ``evaluations``, counts), else float64 with NaN for an empty cell.

    Raises:
        TmoIOError: If the file cannot be read or is damaged (the message names the row and column).
    """
    rows = read_csv(path, "history", damaged=_REWRITE)
    header, body = rows[0][1], rows[1:]
    for line, row in body:
        if len(row) != len(header):
            raise TmoIOError(
                f"history {path} is damaged: row {line} has {len(row)} cells, the header {len(header)}; "
                f"{_REWRITE}"
            )
    lines = [line for line, _ in body]
    return {name: _column([row[j] for _, row in body], name, lines, path) for j, name in enumerate(header)}
