"""Checkpoints: an optimiser's state as data (JSON and numpy arrays), never code, tied to its run.

A checkpoint is one file, ``checkpoint.npz``, written atomically: a numpy ``.npz`` archive whose member
``__meta__`` holds UTF-8 JSON (the schema version, the optimiser's kind, the run's identity and its hash, the
state, and how many rows and bytes of ``history.csv`` it stands for) and whose other members are the state's
arrays (MAP-Elites' archive). It is read with ``numpy.load(..., allow_pickle=False)`` and ``json.loads``:
loading a checkpoint never runs code, whoever wrote the file.

Its size does not grow with the run's length: the history is in ``history.csv``, whose first
``history_bytes`` bytes (``history_rows`` rows) are the checkpoint's; it carries only the last rows that
are not yet forced to disk there (``history_tail``, a bounded number). Checkpoints of schema 1 (tmo before the
history was appended) carry the history itself, and still load.

The run's *identity* is what decides its results: the optimiser's kind, its configuration (but the fields of
:data:`RESULT_NEUTRAL`), the master seed and the problem (floor layout, volumes, robots, horizon, simulator
settings). The checkpoint stores it, so a checkpoint copied from another run, or a ``config.json`` edited
after the run started, is refused with the differing fields named.
"""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Mapping as MappingABC
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo.errors import ConfigError, TmoIOError
from tmo.runs.files import replace_file
from tmo.textfile import check_regular_file, parse_json

__all__ = [
    "CHECKPOINT",
    "LEGACY_CHECKPOINT",
    "OPERATIONS_DEFAULTS",
    "READABLE_SCHEMAS",
    "RESULT_NEUTRAL",
    "SCHEMA",
    "Checkpoint",
    "identity_diff",
    "identity_hash",
    "read_checkpoint",
    "run_identity",
    "write_checkpoint",
]

#: The checkpoint's file name in a run folder.
CHECKPOINT = "checkpoint.npz"
#: The pickle checkpoint of tmo before 0.2, refused (loading a pickle can run any code).
LEGACY_CHECKPOINT = "checkpoint.pkl"
#: Version of the checkpoint's layout (2: the history is counted, not carried).
SCHEMA = 2
#: The layouts this tmo reads (1: the history inside the checkpoint).
READABLE_SCHEMAS = (1, 2)
#: Configuration fields that never change a run's result (a run may be resumed with other values).
RESULT_NEUTRAL = ("n_threads",)
#: The day-to-day fields of every optimiser's configuration (:class:`tmo.optim.config.OperationsFields`) and
#: their defaults: a run identity leaves them out while they are at the default, so that runs without them
#: keep the identity they had before the fields existed (and a folder written then, without them, resumes).
OPERATIONS_DEFAULTS: dict[str, Any] = {"start": None, "max_changes": None, "objective": "mean"}
_META = "__meta__"

History = list[dict[str, float | int]]


@dataclass
class Checkpoint:
    """What a checkpoint holds: the optimiser's state (JSON data), its arrays and the history.

    Attributes:
        state: The optimiser's state.
        history: The history rows the checkpoint stands for (read from ``history.csv`` by
            :meth:`tmo.runs.RunFolder.load_checkpoint`; carried inside checkpoints of schema 1).
        arrays: The state's arrays.
        history_rows: Rows of ``history.csv`` the checkpoint stands for (None: schema 1, which carries them).
        history_bytes: Their length in bytes, header included (None: schema 1).
        history_tail: The last of those rows, carried until ``history.csv`` has them on disk.
    """

    state: dict[str, Any]
    history: History
    arrays: dict[str, npt.NDArray[Any]] = field(default_factory=dict)
    history_rows: int | None = None
    history_bytes: int | None = None
    history_tail: History = field(default_factory=list)


def run_identity(record: MappingABC[str, Any]) -> dict[str, Any]:
    """The identity of the run that a ``config.json`` record describes (kind, config, seed, problem)."""
    config = record.get("config")
    if isinstance(config, dict):
        config = {
            k: v
            for k, v in config.items()
            if k not in RESULT_NEUTRAL and not (k in OPERATIONS_DEFAULTS and v == OPERATIONS_DEFAULTS[k])
        }
    return {
        "kind": record.get("kind"),
        "seed": record.get("seed"),
        "config": config,
        "problem": record.get("problem"),
    }


def identity_hash(identity: MappingABC[str, Any]) -> str:
    """SHA-256 of the identity's canonical JSON."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _flat(value: Any, prefix: str, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flat(v, f"{prefix}.{k}" if prefix else str(k), out)
    else:
        out[prefix] = value


def identity_diff(a: MappingABC[str, Any], b: MappingABC[str, Any]) -> list[str]:
    """The dotted names of the fields where two identities differ (``config.alpha``, ``seed``, ...)."""
    fa: dict[str, Any] = {}
    fb: dict[str, Any] = {}
    _flat(dict(a), "", fa)
    _flat(dict(b), "", fb)
    return sorted(k for k in set(fa) | set(fb) if fa.get(k, "<missing>") != fb.get(k, "<missing>"))


def write_checkpoint(
    path: Path,
    *,
    kind: str,
    identity: MappingABC[str, Any],
    state: MappingABC[str, Any],
    history_rows: int,
    history_bytes: int,
    history_tail: Sequence[MappingABC[str, float | int]] = (),
    arrays: MappingABC[str, npt.NDArray[Any]] | None = None,
) -> None:
    """Writes a checkpoint atomically and durably (forced to disk before it replaces the last one).

    Args:
        path: The checkpoint file.
        kind: The optimiser's run folder kind.
        identity: The run's identity (:func:`run_identity`).
        state: JSON data (numbers, strings, lists, dicts).
        history_rows: Rows of ``history.csv`` the checkpoint stands for.
        history_bytes: The length of those rows and the header in ``history.csv``, in bytes.
        history_tail: The last of those rows, not yet forced to disk in ``history.csv`` (a power cut may
            lose them there; a resumed run writes them again from the checkpoint).
        arrays: Named numpy arrays of the state (numbers only; no object arrays).

    Raises:
        ConfigError: If ``state`` is not JSON data or an array holds objects (a bug in the optimiser).
        TmoIOError: If the file cannot be written.
    """
    meta = {
        "schema": SCHEMA,
        "kind": kind,
        "identity": dict(identity),
        "run": identity_hash(identity),
        "state": dict(state),
        "history_rows": int(history_rows),
        "history_bytes": int(history_bytes),
        "history_tail": [dict(r) for r in history_tail],
    }
    try:
        text = json.dumps(meta)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"a checkpoint's state must be JSON data: {e}") from e
    members = {_META: np.frombuffer(text.encode(), dtype=np.uint8)}
    for name, arr in (arrays or {}).items():
        a = np.asarray(arr)
        if a.dtype == object or name == _META:
            raise ConfigError(f"checkpoint array {name!r} must hold numbers")
        members[name] = a
    buf = io.BytesIO()
    np.savez(buf, **members)  # type: ignore[arg-type]
    replace_file(path, buf.getvalue(), durable=True)


def read_checkpoint(path: Path, *, kind: str, identity: MappingABC[str, Any]) -> Checkpoint | None:
    """Reads a checkpoint, checking that it is data of this run; None if there is none.

    Args:
        path: The checkpoint file.
        kind: The optimiser expected.
        identity: The identity of the run being resumed (from its ``config.json``).

    Returns:
        The checkpoint, or None when ``path`` does not exist.

    Raises:
        TmoIOError: If the file cannot be read or is not a tmo checkpoint.
        ConfigError: If it is another kind's, of another schema, or of another run (the fields are named).
    """
    legacy = path.with_name(LEGACY_CHECKPOINT)
    if legacy.exists():
        raise ConfigError(
            f"{legacy} is a checkpoint of an earlier tmo (a Python pickle); this tmo does not load pickles, "
            "since loading one can run any code. Finish the run with the tmo that started it, or start it "
            "again in a new folder (its config.json records its settings)"
        )
    members = _members(path)
    if members is None:
        return None
    meta = _meta(path, members)
    if meta["schema"] not in READABLE_SCHEMAS:
        raise ConfigError(
            f"{path} has checkpoint schema {meta['schema']!r}; this tmo reads schemas {READABLE_SCHEMAS}"
        )
    counted = ("history_rows", "history_bytes") if meta["schema"] >= 2 else ("history",)
    if not set(counted) <= meta.keys():
        raise TmoIOError(f"{path} is not a tmo checkpoint (it lacks {', '.join(counted)})")
    if meta["kind"] != kind:
        raise ConfigError(f"{path} is a {meta['kind']!r} checkpoint in a {kind!r} run")
    if meta["run"] != identity_hash(identity) or meta["identity"] != json.loads(json.dumps(dict(identity))):
        diff = identity_diff(meta["identity"], identity) or ["(the hash)"]
        raise ConfigError(
            f"{path} belongs to another run than the one its folder's config.json describes; differing: "
            f"{', '.join(diff[:12])}. A config.json edited after the run started, or a checkpoint copied "
            "from another run, cannot be resumed: start a new run"
        )
    if meta["schema"] == 1:
        return Checkpoint(state=meta["state"], history=meta["history"], arrays=members)
    rows, size, tail = meta["history_rows"], meta["history_bytes"], meta.get("history_tail", [])
    if not (isinstance(rows, int) and isinstance(size, int) and rows >= 0 and size >= 0):
        raise TmoIOError(f"{path} is damaged: its history_rows and history_bytes are not counts")
    if not (isinstance(tail, list) and len(tail) <= rows and all(isinstance(r, dict) for r in tail)):
        raise TmoIOError(f"{path} is damaged: its history_tail is not a list of at most {rows} rows")
    return Checkpoint(
        state=meta["state"],
        history=[],
        arrays=members,
        history_rows=rows,
        history_bytes=size,
        history_tail=tail,
    )


#: The largest checkpoint read (4 GiB): far above any optimiser's state, below what would exhaust memory.
MAX_CHECKPOINT_BYTES = 4 * 2**30
_META_TYPES = {"schema": int, "kind": str, "identity": dict, "run": str, "state": dict}


def _members(path: Path) -> dict[str, npt.NDArray[Any]] | None:
    """The arrays of a checkpoint file (None if there is none), read without pickles."""
    if not path.exists() and not path.is_symlink():
        return None
    size = check_regular_file(path, "checkpoint")
    if size > MAX_CHECKPOINT_BYTES:
        raise TmoIOError(
            f"{path} has {size} bytes, more than a checkpoint can have ({MAX_CHECKPOINT_BYTES}): it is "
            "damaged or not a tmo checkpoint"
        )
    try:
        with path.open("rb") as f:  # numpy leaves a file it opened open when the archive is damaged
            loaded = np.load(f, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise TmoIOError(f"{path} is not a tmo checkpoint (a .npy array, not an .npz archive)")
            with loaded as npz:
                return {name: np.asarray(npz[name]) for name in npz.files}
    except FileNotFoundError:
        return None
    except TmoIOError:
        raise
    except OSError as e:
        raise TmoIOError(f"cannot read {path}: {e}") from e
    except Exception as e:  # numpy and zipfile raise many kinds on a damaged archive
        raise TmoIOError(f"{path} is damaged or not a tmo checkpoint: {e or type(e).__name__}") from e


def _meta(path: Path, members: dict[str, npt.NDArray[Any]]) -> dict[str, Any]:
    """A checkpoint's ``__meta__`` record, checked to hold every field with its type."""
    raw = members.pop(_META, None)
    if raw is None or raw.dtype != np.uint8 or raw.ndim != 1:
        raise TmoIOError(f"{path} is not a tmo checkpoint (no readable {_META})")
    try:
        text = raw.tobytes().decode()
    except UnicodeDecodeError as e:
        raise TmoIOError(f"{path} is not a tmo checkpoint (no readable {_META}: {e})") from e
    meta = parse_json(text, "checkpoint", path, damaged="start the run again in a new folder")
    if not isinstance(meta, dict) or not _META_TYPES.keys() <= meta.keys():
        raise TmoIOError(f"{path} is not a tmo checkpoint")
    for key, kind in _META_TYPES.items():
        if not isinstance(meta[key], kind) or isinstance(meta[key], bool):
            raise TmoIOError(
                f"{path} is damaged: its {key} is {type(meta[key]).__name__}, not {kind.__name__}; start the "
                "run again in a new folder"
            )
    history = meta.get("history")
    if meta["schema"] == 1 and not (isinstance(history, list) and all(isinstance(r, dict) for r in history)):
        raise TmoIOError(f"{path} is damaged: its history is not a list of objects; start the run again")
    return meta
