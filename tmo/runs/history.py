"""A run's history: one row per iteration, kept in the checkpoint and written out as ``history.csv``.

The optimisers append one dict per iteration (:data:`HISTORY_COLUMNS` first, then their own columns);
:func:`history_csv` writes them as CSV (integers as integers, floats so that they read back exactly), and
:func:`read_history_columns` reads such a file back as one numpy array per column.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping as MappingABC
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from tmo.errors import TmoIOError
from tmo.textfile import read_csv

__all__ = ["HISTORY", "HISTORY_COLUMNS", "History", "history_csv", "read_history_columns"]

#: The first columns of ``history.csv``, in order; optimisers may add their own after these.
HISTORY_COLUMNS = ("iteration", "evaluations", "best", "mean", "evals_per_s", "elapsed_s")
#: The history's file name in a run folder.
HISTORY = "history.csv"
#: What the fix of a damaged ``history.csv`` is.
_REWRITE = "a resumed run rewrites it from its checkpoint"

History = list[dict[str, float | int]]


def history_csv(history: Sequence[MappingABC[str, float | int]]) -> str:
    """The history as CSV text: :data:`HISTORY_COLUMNS` first, then other keys in first-seen order."""
    columns = list(HISTORY_COLUMNS)
    for row in history:
        columns.extend(k for k in row if k not in columns)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in history:
        writer.writerow(["" if (v := row.get(c)) is None else _cell(v) for c in columns])
    return buf.getvalue()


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
