"""Finished study steps as JSON files, written atomically, so that a re-run skips them.

Each file holds ``{"format", "key", "elapsed_s", "created", "result"}``: ``key`` says what was computed
(the problem, named by the hash of its one JSON form :func:`tmo.problem.problem_to_dict`, the mapping's hash,
the seeds, the number of simulations...), ``result`` what came out. A file whose ``key`` differs from the
requested one is an error (the output folder holds another study), never silently overwritten; a missing file
means the step has not finished.

Files of cache format 1 named the problem by the hash of an earlier description of it, which this tmo cannot
recompute: such a file whose other key entries all match is a step of the same study, recomputed (with the
same seeds, to the same result) and rewritten; one that differs elsewhere is an error as above.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo.atomic import atomic_write
from tmo.errors import ConfigError, TmoIOError
from tmo.textfile import read_json

__all__ = ["CACHE_FORMAT", "cached", "read_cached", "theta_sha"]

#: Layout version of the cache files (2: the problem named by the hash of its one JSON form).
CACHE_FORMAT = 2
#: The cache format before the problem record had one JSON form; its problem hashes are of another form.
_EARLIER_FORMAT = 1
_DELETE = "delete it and re-run to recompute that step"


def theta_sha(theta: npt.ArrayLike) -> str:
    """SHA-256 (first 16 hex digits) of a mapping's destinations as int64: names a mapping in cache keys."""
    arr = np.ascontiguousarray(np.asarray(theta, dtype=np.int64))
    return hashlib.sha256(arr.tobytes()).hexdigest()[:16]


def _json_ready(value: Any) -> Any:
    return json.loads(json.dumps(value))


def read_cached(path: Path, key: dict[str, Any]) -> dict[str, Any] | None:
    """The stored record of a finished step, or None if it has not finished.

    Args:
        path: The cache file.
        key: What the step computes; must equal the stored key.

    Returns:
        The record (``result``, ``elapsed_s``, ...), or None when the step has not finished: there is no file,
        or a file of cache format 1 of this step (to be recomputed).

    Raises:
        ConfigError: If the file holds another step (its key differs): the message names both keys' differing
            entries and the fix.
        TmoIOError: If the file cannot be read, is damaged or is not a cache file.
    """
    if not path.exists():
        return None
    record = read_json(path, "study step", damaged=_DELETE)
    formats = (CACHE_FORMAT, _EARLIER_FORMAT)
    if (
        not isinstance(record, dict)
        or record.get("format") not in formats
        or "result" not in record
        or not isinstance(record.get("key"), dict)
    ):
        raise TmoIOError(f"{path} is not a tmo study cache file; {_DELETE}")
    want, stored = _json_ready(key), record["key"]
    diffs = [
        f"{k} (file {stored.get(k, '<missing>')!r}, requested {want.get(k, '<missing>')!r})"
        for k in sorted(set(stored) | set(want))
        if stored.get(k) != want.get(k)
    ]
    if record["format"] == _EARLIER_FORMAT and all(d.startswith("problem ") for d in diffs):
        return None  # the same step, its problem named the earlier way: recompute it
    if diffs:
        raise ConfigError(
            f"{path} holds another computation than the one requested; differing: {'; '.join(diffs)}. "
            "Use another --out folder for another budget or problem, or delete the file to recompute it"
        )
    return record


def cached(path: Path, key: dict[str, Any], compute: Callable[[], Any]) -> dict[str, Any]:
    """The record of a step: read from ``path`` when finished before, else computed and stored atomically.

    Args:
        path: The cache file (its folder is created).
        key: What the step computes (JSON data).
        compute: Computes the step's result (JSON data), called only when ``path`` does not exist.

    Returns:
        The record: ``result``, ``elapsed_s`` (seconds ``compute`` took when it ran), ``key``, ``created``.

    Raises:
        ConfigError: If ``path`` holds another step (see :func:`read_cached`).
        TmoIOError: If the file cannot be read or written.
    """
    record = read_cached(path, key)
    if record is not None:
        return record
    t0 = time.perf_counter()
    result = compute()
    elapsed = time.perf_counter() - t0
    record = {
        "format": CACHE_FORMAT,
        "key": _json_ready(key),
        "elapsed_s": elapsed,
        "created": dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ"),
        "result": _json_ready(result),
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise TmoIOError(f"cannot create {path.parent}: {e}") from e
    atomic_write(path, (json.dumps(record, indent=1) + "\n").encode())
    return record
