"""Reading text files: one reader for every file tmo reads (problems, CSVs, run folders, the study's cache).

:func:`read_text` reads a file whole, up to a size limit, and decodes it as UTF-8 (a byte-order mark is
accepted); :func:`read_json` and :func:`read_csv` parse what it read. Their errors follow one rule:

- a file that cannot be read at all (missing, a folder, no permission) is a :class:`tmo.TmoIOError`;
- a file given as input (a problem, volumes, chute rules, scenarios) that is too large, not UTF-8, not JSON or
  not CSV is a :class:`tmo.ConfigError` saying how to fix it;
- a file tmo wrote itself (a run folder's, the study's cache) in that state is damaged: a
  :class:`tmo.TmoIOError` that says what to do (the caller's ``damaged`` text).

Every message names the file and what it was read as (``"volume scenarios x.csv is not UTF-8 text"``); the
parsers built on :func:`read_csv` name the row as well.
"""

from __future__ import annotations

import csv
import io
import json
from os import PathLike
from pathlib import Path
from typing import Any

from tmo.errors import ConfigError, TmoError, TmoIOError

__all__ = ["MAX_TEXT_BYTES", "read_csv", "read_json", "read_text"]

#: The largest file :func:`read_text` reads by default (64 MiB): far above any problem, CSV or record tmo
#: writes, and below what would exhaust memory.
MAX_TEXT_BYTES = 64 * 2**20


def _bad(what: str, path: Path, problem: str, fix: str, damaged: str | None) -> TmoError:
    """The error of a file read but unusable: a ConfigError for input, a TmoIOError for tmo's own files."""
    if damaged is not None:
        return TmoIOError(f"{what} {path} is damaged: {problem}; {damaged}")
    return ConfigError(f"{what} {path} {problem}; {fix}")


def read_text(
    path: str | PathLike[str],
    what: str,
    *,
    max_bytes: int | None = None,
    damaged: str | None = None,
) -> str:
    """The text of a UTF-8 file (a byte-order mark is accepted and dropped).

    Args:
        path: The file.
        what: What the file is, for messages (``"problem"``, ``"pinned chutes"``, ``"run configuration"``).
        max_bytes: The largest file accepted (None: :data:`MAX_TEXT_BYTES`).
        damaged: None for a file given as input; for a file tmo wrote, what to do when it is damaged (e.g.
            ``"delete it and re-run to recompute that step"``).

    Returns:
        The decoded text.

    Raises:
        TmoIOError: If the file cannot be read, or (with ``damaged``) it is too large or not UTF-8.
        ConfigError: If an input file is too large or not UTF-8.
    """
    path = Path(path)
    limit = MAX_TEXT_BYTES if max_bytes is None else max_bytes
    try:
        with path.open("rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise TmoIOError(f"cannot read {what} {path}: {e}") from e
    if len(data) > limit:
        raise _bad(what, path, f"is larger than {limit} bytes", "is it the right file?", damaged)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise _bad(what, path, f"is not UTF-8 text ({e})", "save it as UTF-8", damaged) from None


def read_json(
    path: str | PathLike[str],
    what: str,
    *,
    max_bytes: int | None = None,
    damaged: str | None = None,
) -> Any:
    """The parsed JSON of a file read with :func:`read_text` (same arguments).

    Raises:
        TmoIOError: If the file cannot be read, or (with ``damaged``) it is not JSON text.
        ConfigError: If an input file is not JSON text.
    """
    text = read_text(path, what, max_bytes=max_bytes, damaged=damaged)
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise _bad(what, Path(path), f"is not valid JSON ({e})", "fix the JSON syntax", damaged) from None


def read_csv(
    path: str | PathLike[str],
    what: str,
    *,
    max_bytes: int | None = None,
    damaged: str | None = None,
) -> list[tuple[int, list[str]]]:
    """The non-blank rows of a CSV file read with :func:`read_text`, cells stripped, with their line numbers.

    Args:
        path: The file.
        what: What the file is, for messages.
        max_bytes: The largest file accepted (None: :data:`MAX_TEXT_BYTES`).
        damaged: As for :func:`read_text`.

    Returns:
        ``(line, cells)`` for each row that has a non-blank cell; ``line`` counts from 1 (the header's).

    Raises:
        TmoIOError: If the file cannot be read, or (with ``damaged``) it is not CSV text.
        ConfigError: If an input file is not CSV text, or has no row at all (it needs a header).
    """
    text = read_text(path, what, max_bytes=max_bytes, damaged=damaged)
    try:
        rows = [
            (line, [c.strip() for c in row])
            for line, row in enumerate(csv.reader(io.StringIO(text)), start=1)
            if any(c.strip() for c in row)
        ]
    except csv.Error as e:
        raise _bad(what, Path(path), f"is not CSV text ({e})", "fix the quoting", damaged) from None
    if not rows:
        raise _bad(what, Path(path), "is empty", "it needs a header row", damaged)
    return rows
