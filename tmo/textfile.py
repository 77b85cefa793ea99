"""Reading text files: one reader for every file tmo reads (problems, CSVs, run folders, the study's cache).

:func:`read_text` reads a file whole, up to a size limit, and decodes it as UTF-8 (a byte-order mark is
accepted); :func:`read_json` and :func:`read_csv` parse what it read. Their errors follow one rule:

- a file that cannot be read at all (missing, a folder, a FIFO or device, no permission) is a
  :class:`tmo.TmoIOError`; what is not a regular file is refused before it is opened (opening a FIFO would
  wait for a writer forever), and the size limit is checked from the file's metadata before it is read;
- a file given as input (a problem, volumes, chute rules, scenarios) that is too large, not UTF-8, not JSON or
  not CSV is a :class:`tmo.ConfigError` saying how to fix it;
- a file tmo wrote itself (a run folder's, the study's cache) in that state is damaged: a
  :class:`tmo.TmoIOError` that says what to do (the caller's ``damaged`` text).

JSON is also refused when it nests deeper than :data:`MAX_JSON_DEPTH`, holds ``NaN``, ``Infinity`` or a number
too large for a float (a file tmo wrote may hold them), or an integer of more than :data:`MAX_INT_DIGITS`
digits.

Every message names the file and what it was read as (``"volume scenarios x.csv is not UTF-8 text"``); the
parsers built on :func:`read_csv` name the row as well.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import stat
from os import PathLike
from pathlib import Path
from typing import Any

from tmo.errors import ConfigError, TmoError, TmoIOError

__all__ = [
    "MAX_INT_DIGITS",
    "MAX_JSON_DEPTH",
    "MAX_TEXT_BYTES",
    "check_regular_file",
    "json_depth",
    "parse_json",
    "read_csv",
    "read_json",
    "read_text",
]

#: The largest file :func:`read_text` reads by default (64 MiB): far above any problem, CSV or record tmo
#: writes, and below what would exhaust memory.
MAX_TEXT_BYTES = 64 * 2**20
#: The deepest nesting of lists and objects :func:`read_json` accepts: tmo's own forms nest at most 5 deep.
MAX_JSON_DEPTH = 32
#: The most digits an integer in a JSON file may have: every count tmo reads fits in 20.
MAX_INT_DIGITS = 40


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
    size = check_regular_file(path, what)
    if size > limit:  # from the metadata, before a byte is read
        raise _bad(what, path, f"is larger than {limit} bytes", "is it the right file?", damaged)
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


def check_regular_file(path: str | PathLike[str], what: str) -> int:
    """Checks, without opening it, that ``path`` is a regular file (a link to one is followed); its size.

    Args:
        path: The file.
        what: What the file is, for messages.

    Returns:
        The file's size in bytes.

    Raises:
        TmoIOError: If it does not exist, cannot be examined, or is a folder, a FIFO, a socket or a device
            (opening a FIFO waits for a writer forever; tmo reads files only).
    """
    try:
        info = os.stat(path)
    except (OSError, ValueError) as e:  # ValueError: a path with a NUL byte
        raise TmoIOError(f"cannot read {what} {path}: {e}") from e
    if not stat.S_ISREG(info.st_mode):
        kind = (
            "a folder"
            if stat.S_ISDIR(info.st_mode)
            else "a FIFO (named pipe)"
            if stat.S_ISFIFO(info.st_mode)
            else "a socket"
            if stat.S_ISSOCK(info.st_mode)
            else "a device"
        )
        raise TmoIOError(f"cannot read {what} {path}: it is {kind}, not a regular file; give a file")
    return int(info.st_size)


def json_depth(value: object, limit: int = MAX_JSON_DEPTH) -> int:
    """The nesting depth of parsed JSON (a scalar: 0), counted without recursion and up to ``limit + 1``."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: list[object] = list(item.values())
        elif isinstance(item, list):
            children = item
        else:
            continue
        deepest = max(deepest, depth + 1)
        if deepest > limit:
            return deepest
        stack.extend((c, depth + 1) for c in children)
    return deepest


class _RefusedValueError(ConfigError):
    """A value the JSON parser's hooks refuse (re-raised with the file's name by :func:`parse_json`)."""


def _refuse_constant(name: str) -> float:
    raise _RefusedValueError(f"{name}, which is not a JSON number")


def _bounded_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise _RefusedValueError(f"an integer of {digits} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def _finite_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise _RefusedValueError(f"{text}, a number too large for a float")
    return x


def parse_json(text: str, what: str, path: str | PathLike[str], *, damaged: str | None = None) -> Any:
    """Parses JSON text read from ``path`` (:func:`read_json`'s checks: syntax, depth, NaN, huge integers).

    Args:
        text: The text.
        what: What the file is, for messages.
        path: Where the text came from, for messages.
        damaged: As for :func:`read_text`; a file tmo wrote (``damaged`` given) may hold ``NaN`` and
            ``Infinity``, which Python's JSON writer emits.

    Raises:
        TmoIOError: With ``damaged``, if the text is not such JSON.
        ConfigError: Without, if the text is not such JSON.
    """
    where = Path(path)
    own = damaged is not None
    try:
        data = json.loads(
            text,
            parse_constant=None if own else _refuse_constant,
            parse_float=None if own else _finite_float,
            parse_int=_bounded_int,
        )
    except json.JSONDecodeError as e:
        raise _bad(what, where, f"is not valid JSON ({e})", "fix the JSON syntax", damaged) from None
    except RecursionError:
        problem = f"nests lists or objects more than {MAX_JSON_DEPTH} deep"
        raise _bad(what, where, problem, "is it the right file?", damaged) from None
    except _RefusedValueError as e:
        raise _bad(what, where, f"holds {e}", "give finite numbers of a sensible size", damaged) from None
    if json_depth(data) > MAX_JSON_DEPTH:
        problem = f"nests lists or objects more than {MAX_JSON_DEPTH} deep"
        raise _bad(what, where, problem, "is it the right file?", damaged)
    return data


def read_json(
    path: str | PathLike[str],
    what: str,
    *,
    max_bytes: int | None = None,
    damaged: str | None = None,
) -> Any:
    """The parsed JSON of a file read with :func:`read_text` (same arguments).

    Raises:
        TmoIOError: If the file cannot be read, or (with ``damaged``) it is not JSON text as
            :func:`parse_json` reads it.
        ConfigError: If an input file is not such JSON text.
    """
    text = read_text(path, what, max_bytes=max_bytes, damaged=damaged)
    return parse_json(text, what, path, damaged=damaged)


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
