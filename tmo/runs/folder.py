"""Run folders: the record of one optimisation run, its checkpoints, its history and its results.

Every optimisation run (:func:`tmo.run_screened_ea`, :func:`tmo.run_ea`, :func:`tmo.run_map_elites`) owns one
folder::

    config.json      format, kind, resolved config, master seed, the problem (its one JSON form:
                     tmo.problem.problem_to_dict), package versions, git revision, and the options that
                     change the run's other outputs (``outputs``: the work order's simulations), written once
    checkpoint.npz   the optimiser's state as JSON and numpy arrays, with the run's identity and the number of
                     history rows it stands for (:mod:`tmo.runs.checkpoint`; after an iteration, at most
                     every 2 s (tmo.optim.session.CHECKPOINT_EVERY_S) and at the end; loading it runs no code)
    history.csv      one row per iteration, appended to before every checkpoint
    best.json        best mapping so far, in the study's JSON format; best.npy the same as an int64 array
    summary.json     best mean throughput so far
    archive.csv      MAP-Elites only: its archive, one row per filled cell
    run.lock         while a process runs it (:mod:`tmo.optim.lock`); taken before anything else is written

The folder is self-contained: resuming and drawing it need nothing else, on any machine;
:meth:`RunFolder.problem`, :meth:`~RunFolder.history_columns`, :meth:`~RunFolder.best` and
:meth:`~RunFolder.archive` read it back as a problem, arrays and a mapping.

Every file but ``history.csv`` is replaced whole: written to a temporary file in the same folder, then renamed
over ``<name>`` with :func:`os.replace`, so that a process killed at any moment (``kill -9`` included) leaves
it old or new, never partial. ``history.csv`` grows by one appended row per iteration; each checkpoint records
how many rows and bytes of it are its own, and is written after them, so a resumed run cuts the file back to
its checkpoint's rows (what a killed run appended after its last checkpoint goes) and never duplicates or
loses a row. A checkpoint is forced to disk (``fsync``) before it replaces the previous one, and the history
rows it counts before it; the other files follow at the run's end (:mod:`tmo.runs.files`). A checkpoint
costs the same at the run's first iteration and at its last.

Folders of format 2 (whose ``config.json`` describes the problem in an earlier form, :mod:`tmo.runs.record`)
open, draw and resume; folders of format 1 (pickle checkpoints) open and draw only.
"""

from __future__ import annotations

import io
import json
import math
import time
from collections.abc import Callable, Iterable, Sequence
from collections.abc import Mapping as MappingABC
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError, TmoIOError
from tmo.mapping import Mapping
from tmo.problem import problem_to_dict
from tmo.runs.archive import ARCHIVE, Archive, archive_from_checkpoint, archive_shape, read_archive_csv
from tmo.runs.checkpoint import (
    CHECKPOINT,
    OPERATIONS_DEFAULTS,
    Checkpoint,
    read_checkpoint,
    run_identity,
    write_checkpoint,
)
from tmo.runs.files import append_bytes, cut_to, replace_file, sync_file, sync_folder
from tmo.runs.history import (
    HISTORY,
    HISTORY_COLUMNS,
    History,
    history_csv,
    history_header,
    history_lines,
    parse_history,
    read_history_columns,
)
from tmo.runs.provenance import git_revision, package_versions, safe_name, utc_stamp
from tmo.runs.record import problem_record, recorded_problem
from tmo.textfile import read_json

__all__ = [
    "FORMAT",
    "HISTORY_COLUMNS",
    "LOCK",
    "READABLE_FORMATS",
    "RESUMABLE_FORMATS",
    "History",
    "RunFolder",
]

#: Version of the run folder layout, stored in ``config.json``: 3 records the problem in its one JSON form.
FORMAT = 3
#: The layouts this tmo opens and draws (1: pickle checkpoints; 2: the problem in its earlier description).
READABLE_FORMATS = (1, 2, 3)
#: The layouts this tmo resumes.
RESUMABLE_FORMATS = (2, 3)

_CONFIG = "config.json"
#: Appended history rows wait at most this many checkpoints before they are forced to disk (carried by the
#: checkpoint until then).
TAIL_ROWS = 16
#: When only the best throughput changed, summary.json follows it at most this often (seconds).
SUMMARY_EVERY_S = 2.0
_SUMMARY_KEY = "summary.json throughput"  # the throughput summary.json was last written with
#: The lock file's name in a run folder (:class:`tmo.optim.lock.RunLock`).
LOCK = "run.lock"
_CONFIG_KEYS = ("format", "kind", "config", "seed", "problem", "versions", "git_revision", "created")
_DAMAGED = "the run folder is damaged: restore config.json, or start the run again in a new folder"


def _json_ready(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists), for comparisons with a stored config."""
    return json.loads(json.dumps(value))


def _flat(record: MappingABC[str, Any]) -> dict[str, Any]:
    """A problem record with its floor's entries as ``floor.<key>`` (so that a difference names the entry)."""
    out = {k: v for k, v in record.items() if k != "floor"}
    floor = record.get("floor")
    if isinstance(floor, MappingABC):
        out |= {f"floor.{k}": v for k, v in floor.items()}
    elif floor is not None:
        out["floor"] = floor
    return out


def _last(history: Sequence[MappingABC[str, float | int]]) -> MappingABC[str, float | int] | None:
    return history[-1] if history else None


@dataclass(frozen=True)
class _Written:
    """What ``history.csv`` holds.

    Its columns, rows and size, its last row (the caller's object), how many of its bytes were forced to disk,
    and the rows after those (which the checkpoint carries).
    """

    columns: list[str]
    rows: int
    size: int
    last: MappingABC[str, float | int] | None
    durable: int
    tail: list[MappingABC[str, float | int]]

    def follows(self, history: Sequence[MappingABC[str, float | int]]) -> bool:
        """Whether ``history`` is these rows and new ones after them."""
        if len(history) < self.rows:
            return False
        if self.rows == 0:
            return self.last is None
        row = history[self.rows - 1]
        return row is self.last or row == self.last


# --- the folder ---------------------------------------------------------------------------------------------


class RunFolder:
    """One run's folder: ``config.json``, the atomic checkpoint, ``history.csv`` and the best mapping.

    Make one with :meth:`create` (a new run) or :meth:`open` (an existing run, to resume it).

    Attributes:
        path: The folder.
        config: The parsed ``config.json``: ``format``, ``kind``, ``config`` (the optimiser's resolved
            configuration), ``seed``, ``problem`` (the problem's one JSON form,
            :func:`tmo.problem.problem_to_dict`; an earlier description in folders of format 1 and 2),
            ``versions``, ``git_revision`` and ``created`` (UTC).
    """

    def __init__(self, path: Path, config: dict[str, Any]) -> None:
        self.path = path
        self.config = config
        self._written: _Written | None = None  # what history.csv holds, once this object wrote or cut it
        self._synced = False  # whether the folder's names were forced to disk since history.csv was made
        self._derived: dict[str, bytes] = {}  # the derived files this object wrote, by name
        self._best: npt.NDArray[np.int64] | None = None  # the mapping of the best.npy this object wrote
        self._summary: float | None = None  # the throughput summary.json is to hold
        self._summary_at = -math.inf  # when summary.json was last written (time.monotonic)

    @classmethod
    def new_path(cls, kind: str, problem: Problem) -> Path:
        """A new, empty folder ``runs/<kind>-<floor name>-<UTC time>`` under the current directory.

        ``-2``, ``-3``... is added if that exists. The folder is created here, so that two runs started at
        once never share it.

        Raises:
            TmoIOError: If the folder cannot be created.
        """
        base = Path("runs") / f"{safe_name(kind)}-{safe_name(problem.floor.name)}-{utc_stamp()}"
        path, n = base, 1
        while True:
            try:
                base.parent.mkdir(parents=True, exist_ok=True)
                path.mkdir()
                return path
            except FileExistsError:
                n += 1
                path = base.with_name(f"{base.name}-{n}")
            except OSError as e:
                raise TmoIOError(f"cannot create run folder {path}: {e}") from e

    @classmethod
    def create(
        cls,
        path: Path | None,
        *,
        kind: str,
        config: MappingABC[str, Any],
        seed: int,
        problem: Problem,
        outputs: MappingABC[str, Any] | None = None,
        claim: Callable[[Path], object] | None = None,
    ) -> RunFolder:
        """Creates the folder of a new run and writes its ``config.json``.

        Args:
            path: The folder (created with its parents; it may exist, but only empty). None:
                ``runs/<kind>-<floor name>-<UTC time>`` under the current directory (:meth:`new_path`).
            kind: The optimiser (``"ea"``, ``"map-elites"``).
            config: The optimiser's resolved configuration (JSON types: numbers, strings, bools, None,
                lists).
            seed: The master seed.
            problem: The problem optimised.
            outputs: Options that change the run's other outputs but not its result (JSON data; stored as
                ``config.json``'s ``outputs`` and checked when the run is resumed), e.g. the work order's
                simulations.
            claim: Called with the folder once it exists and before anything is written into it: the
                optimisers take the folder's lock (:class:`tmo.optim.lock.RunLock`) here, so that of two runs
                started at once on one folder the second writes nothing. Its file (``run.lock``) does not
                count as content.

        Returns:
            The run folder.

        Raises:
            ConfigError: If ``path`` already holds a run (resume it instead), is a non-empty folder that is
                not a run, or ``config`` is not JSON data; or what ``claim`` raises.
            TmoIOError: If the folder cannot be created or written.
        """
        record = cls._record(kind, config, seed, problem, outputs)
        if path is None:
            path = cls.new_path(kind, problem)
        path = Path(path)
        cls._check_new(path, claimed=False)  # before anything is made or written
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise TmoIOError(f"cannot create run folder {path}: {e}") from e
        if claim is not None:
            claim(path)
            cls._check_new(path, claimed=True)  # what was there when the folder was claimed
        replace_file(path / _CONFIG, (json.dumps(record, indent=2) + "\n").encode(), durable=True)
        sync_folder(path)
        return cls(path, record)

    @staticmethod
    def _record(
        kind: str,
        config: MappingABC[str, Any],
        seed: int,
        problem: Problem,
        outputs: MappingABC[str, Any] | None,
    ) -> dict[str, Any]:
        """The ``config.json`` of a new run."""
        try:
            record = {
                "format": FORMAT,
                "kind": kind,
                "config": _json_ready(dict(config)),
                "seed": int(seed),
                "problem": problem_to_dict(problem),
                "versions": package_versions(),
                "git_revision": git_revision(),
                "created": utc_stamp(),
            }
            if outputs:
                record["outputs"] = _json_ready(dict(outputs))
        except (TypeError, ValueError) as e:
            raise ConfigError(
                f"the run configuration must be JSON data (numbers, strings, lists): {e}"
            ) from e
        return record

    @staticmethod
    def _check_new(path: Path, *, claimed: bool) -> None:
        """Refuses a ``path`` that holds a run or other files (but the lock and its temporary files).

        Before the folder is ``claimed``, a folder with a lock is left to the lock to decide (another run
        may be writing its first files there).
        """
        if (path / _CONFIG).exists():
            raise ConfigError(
                f"{path} already holds a run (it has a {_CONFIG}); resume it (resume={str(path)!r}, or "
                "--resume) or choose another output folder"
            )
        if not claimed and (path / LOCK).exists():
            return
        if path.exists() and (not path.is_dir() or any(not p.name.startswith(LOCK) for p in path.iterdir())):
            raise ConfigError(
                f"{path} is not an empty folder and holds no run: choose a new or empty output folder (tmo "
                "does not write a run among other files)"
            )

    @classmethod
    def open(cls, path: Path) -> RunFolder:
        """Opens the folder of an existing run (to resume it or read it).

        Args:
            path: A folder made by :meth:`create`.

        Returns:
            The run folder, with :attr:`config` read from its ``config.json``.

        Raises:
            TmoIOError: If ``path`` is not a folder or has no readable ``config.json`` (not a run folder), or
                that file is damaged (not UTF-8 JSON).
            ConfigError: If its ``config.json`` is not a run configuration written by tmo.
        """
        path = Path(path)
        if not path.is_dir():
            raise TmoIOError(f"no run folder at {path}: it does not exist or is not a directory")
        cfg = path / _CONFIG
        if not cfg.is_file():
            raise TmoIOError(
                f"{path} is not a run folder: it has no {_CONFIG} (run folders are made by the optimisers)"
            )
        record = read_json(cfg, "run configuration", damaged=_DAMAGED)
        if not isinstance(record, dict):
            raise ConfigError(f"{cfg} is not a run configuration (expected a JSON object)")
        missing = [k for k in _CONFIG_KEYS if k not in record]
        if missing:
            raise ConfigError(
                f"{cfg} is not a run configuration written by tmo: it lacks {', '.join(missing)}"
            )
        if record["format"] not in READABLE_FORMATS:
            raise ConfigError(
                f"{cfg} has run folder format {record['format']!r}; this tmo reads formats {READABLE_FORMATS}"
            )
        return cls(path, record)

    # --- resuming -------------------------------------------------------------------------------------------

    def check_matches(
        self,
        *,
        kind: str,
        config: MappingABC[str, Any],
        seed: int,
        problem: Problem,
        ignore: Iterable[str] = (),
    ) -> None:
        """Checks that this folder's run is the one requested, before resuming it.

        Args:
            kind: The optimiser requested.
            config: Its resolved configuration.
            seed: The master seed.
            problem: The problem.
            ignore: Configuration keys that do not change results and may differ (e.g. ``"n_threads"``).

        Raises:
            ConfigError: Naming every differing key (``config.<key>``, ``problem.<key>``,
                ``problem.floor.<key>``, ``kind``, ``seed``) with the stored and the requested value, or if
                the stored problem is damaged.
        """
        skip = set(ignore)
        diffs: list[str] = []
        if self.config["kind"] != kind:
            diffs.append(f"kind (folder {self.config['kind']!r}, requested {kind!r})")
        if self.config["seed"] != seed:
            diffs.append(f"seed (folder {self.config['seed']!r}, requested {seed!r})")
        for section, stored, wanted in (
            ("config", self.config["config"], _json_ready(dict(config))),
            ("problem", _flat(problem_record(self.config["problem"])), _flat(problem_to_dict(problem))),
        ):
            if not isinstance(stored, dict):
                raise ConfigError(f"{self.path / _CONFIG}: {section} is not a JSON object")
            for key in sorted(set(stored) | set(wanted)):
                if key in skip and section == "config":
                    continue
                # a folder written before the day-to-day fields existed lacks them: they were at the default
                absent = OPERATIONS_DEFAULTS.get(key, "<missing>") if section == "config" else "<missing>"
                a, b = stored.get(key, absent), wanted.get(key, "<missing>")
                if a != b:
                    shown = (a, b) if key not in ("weights", "floor.layout") else ("...", "...")
                    diffs.append(f"{section}.{key} (folder {shown[0]!r}, requested {shown[1]!r})")
        if diffs:
            raise ConfigError(
                f"cannot resume {self.path}: it holds a different run; differing: {'; '.join(diffs)}. "
                "Resume with the run's own settings, or start a new run in another folder"
            )

    def remove_stale_tmp(self) -> list[Path]:
        """Deletes the ``*.tmp`` files a killed writer left; call it only when resuming (no writer active).

        Returns:
            The files removed.
        """
        removed = []
        for tmp in sorted(self.path.glob("*.tmp")):
            try:
                tmp.unlink()
            except OSError:
                continue
            removed.append(tmp)
        return removed

    # --- checkpoints ----------------------------------------------------------------------------------------

    def save_checkpoint(
        self,
        state: dict[str, Any],
        history: Sequence[MappingABC[str, float | int]],
        arrays: MappingABC[str, np.ndarray] | None = None,
    ) -> None:
        """Appends ``history``'s new rows to ``history.csv``, then saves the optimiser's state atomically.

        The checkpoint is forced to disk before it replaces the last one; the rows are forced to disk in
        batches, and the checkpoint carries those appended since (at most :data:`TAIL_ROWS` + 1), so the
        work does not grow with the run (only new rows are written).

        Args:
            state: JSON data (numbers, strings, lists, dicts).
            history: One dict per iteration (see :data:`HISTORY_COLUMNS`): the rows of the last call and
                new ones after them (else ``history.csv`` is written again whole).
            arrays: Named numeric arrays of the state.

        Raises:
            TmoIOError: If a file cannot be written.
        """
        self._append_history(history)
        write_checkpoint(
            self.path / CHECKPOINT,
            kind=str(self.config["kind"]),
            identity=run_identity(self.config),
            state=state,
            history_rows=len(history),
            history_bytes=self._written.size if self._written is not None else 0,
            history_tail=self._written.tail if self._written is not None else (),
            arrays=arrays,
        )
        if not self._synced:
            sync_folder(self.path)  # the new names (history.csv, the first checkpoint) are on disk too
            self._synced = True

    def _append_history(self, history: Sequence[MappingABC[str, float | int]]) -> None:
        """Brings ``history.csv`` to ``history``: appends the new rows, or writes it whole (and durably).

        Appended rows are forced to disk once more than :data:`TAIL_ROWS` wait; until then the checkpoint
        carries them, so that a power cut that loses them loses nothing a resumed run needs.
        """
        path, done = self.path / HISTORY, self._written
        if done is not None and done.follows(history):
            new = history[done.rows :]
            columns = done.columns + [c for c in history_header(new) if c not in done.columns]
            if columns == done.columns:
                text = history_lines(new, columns).encode()
                tail = [*done.tail, *new]
                durable = len(tail) > TAIL_ROWS
                self._written = None  # unknown until the append has succeeded
                append_bytes(path, text, durable=durable)
                size = done.size + len(text)
                kept = (size, []) if durable else (done.durable, tail)
                self._written = _Written(columns, len(history), size, _last(history), *kept)
                return
        data = history_csv(history).encode()
        self._written = None
        replace_file(path, data, durable=True)
        self._synced = False  # its new name reaches the disk with the checkpoint's
        columns = history_header(history)
        self._written = _Written(columns, len(history), len(data), _last(history), len(data), [])

    def write_history(self, history: Sequence[MappingABC[str, float | int]]) -> None:
        """Rewrites ``history.csv`` whole and durably from ``history``.

        A run resumed from a checkpoint that carries its history (schema 1, an earlier tmo) calls it, so that
        the file matches the checkpoint again.

        Raises:
            TmoIOError: If the file cannot be written.
        """
        self._written = None
        self._append_history(history)
        sync_folder(self.path)

    def load_checkpoint(self, *, history: bool = True) -> Checkpoint | None:
        """The last saved checkpoint, or None if the run has none yet (reads only).

        Args:
            history: Also read the history rows it stands for from ``history.csv`` (into
                :attr:`Checkpoint.history`).

        Raises:
            TmoIOError: If the checkpoint cannot be read or is not a tmo checkpoint, or ``history.csv`` lacks
                rows that the checkpoint counts (it was cut short or replaced).
            ConfigError: If it is of another kind or another run, is a pickle of an earlier tmo, or is missing
                from a folder whose history has more than one row (resuming would start over and overwrite
                it; one row is what a run killed before its first checkpoint leaves).
        """
        self.resumable()
        found = read_checkpoint(
            self.path / CHECKPOINT, kind=str(self.config["kind"]), identity=run_identity(self.config)
        )
        # a run killed between its first history row and its first checkpoint left one row: it starts over
        if found is None and self._history_rows() > 1:
            raise ConfigError(
                f"{self.path} has a history ({HISTORY}) but no {CHECKPOINT}: resuming would start over and "
                f"overwrite it. Restore the checkpoint, or move {HISTORY} away to start the run again here"
            )
        if found is not None and history and found.history_bytes is not None:
            found.history = self._history_of(found)[0]
        return found

    def _history_of(self, found: Checkpoint) -> tuple[History, tuple[int, bytes] | None]:
        """The rows of ``history.csv`` that ``found`` counts, and how to repair the file.

        The repair, for a file that lacks its last rows (a power cut lost rows appended after the last forced
        write; the checkpoint carries them), is the size to cut the file to and the bytes to append (None:
        nothing to repair).
        """
        path, size, n = self.path / HISTORY, int(found.history_bytes or 0), int(found.history_rows or 0)
        if n == 0:
            return [], None
        try:
            with open(path, "rb") as f:
                data = f.read(size)
        except OSError as e:
            raise TmoIOError(
                f"cannot read {path} ({e}): the checkpoint stands for its first {n} rows; restore it from a "
                "copy of the run, or start the run again in a new folder"
            ) from e
        rows = self._parsed(data, path)
        if len(data) == size and rows is not None and len(rows) == n:
            return rows, None
        tail = list(found.history_tail)
        header = data.split(b"\n", 1)[0].decode(errors="replace").split(",")
        text = history_lines(tail, header).encode()
        prefix = self._parsed(data[: size - len(text)], path) if tail and size > len(text) else None
        if (prefix is None or len(prefix) != n - len(tail)) and len(data) == size:
            parse_history(data.decode(errors="replace"), path)  # whole but damaged: says where
        if prefix is None or len(prefix) != n - len(tail):
            raise TmoIOError(
                f"{path} lacks rows that the checkpoint stands for (its first {n} rows, {size} bytes; the "
                f"file has {self._size(path)} bytes): it was cut short or replaced. Restore it from a copy "
                "of the run, or start the run again in a new folder"
            )
        return [*prefix, *(dict(r) for r in tail)], (size - len(text), text)

    @staticmethod
    def _parsed(data: bytes, path: Path) -> History | None:
        """The rows of a history file's first bytes ``data``, or None if they are not whole rows."""
        try:
            return parse_history(data.decode(), path)[1]
        except (UnicodeDecodeError, TmoIOError):
            return None

    @staticmethod
    def _size(path: Path) -> int:
        try:
            return path.stat().st_size
        except OSError:
            return 0

    def restore_history(self, found: Checkpoint) -> None:
        """Makes ``history.csv`` the checkpoint's rows again, before a resumed run appends to it.

        Rows that a killed run appended after its last checkpoint are cut off, rows that a power cut lost
        are written again from the checkpoint, and a checkpoint that carries its whole history (schema 1)
        writes the file again from it.

        Args:
            found: The checkpoint (from :meth:`load_checkpoint`, with its history).

        Raises:
            TmoIOError: If the file cannot be cut or written, or lacks rows the checkpoint counts.
        """
        if found.history_bytes is None:
            self.write_history(found.history)
            return
        path = self.path / HISTORY
        if found.history_rows == 0:
            self._written = None
            return
        rows, repair = self._history_of(found)
        if repair is not None:
            cut_to(path, repair[0])
            append_bytes(path, repair[1], durable=True)
        elif self._size(path) != found.history_bytes:
            cut_to(path, found.history_bytes)
        sync_file(path)  # what the checkpoint counts is on disk: the tail it carries is needed no more
        size = found.history_bytes
        self._written = _Written(history_header(rows), len(rows), size, _last(found.history), size, [])

    def sync(self) -> None:
        """Writes what :meth:`write_best` has held back, and forces every file of the folder to disk.

        The optimisers call it when a run ends.

        Raises:
            TmoIOError: If a file cannot be written or forced to disk.
        """
        self._write_summary()
        for p in sorted(self.path.iterdir()):
            if p.is_file() and p.name != LOCK and not p.name.endswith(".tmp"):
                sync_file(p)
        sync_folder(self.path)

    def resumable(self) -> RunFolder:
        """This folder, checked to be of a layout this tmo resumes (:data:`RESUMABLE_FORMATS`).

        Raises:
            ConfigError: If the folder was written by a tmo before 0.2 (format 1, a pickle checkpoint).
        """
        if self.config["format"] not in RESUMABLE_FORMATS:
            raise ConfigError(
                f"{self.path} is a run folder of an earlier tmo (format {self.config['format']}, with a "
                "pickle checkpoint); it can be drawn (tmo plot) but not resumed: start the run again in a "
                "new folder"
            )
        return self

    def _history_rows(self) -> int:
        try:
            lines = (self.path / HISTORY).read_text(errors="replace").splitlines()
        except OSError:
            return 0
        return max(len([line for line in lines if line.strip()]) - 1, 0)

    # --- results --------------------------------------------------------------------------------------------

    def write_best(self, mapping: Mapping, throughput: float) -> None:
        """Writes the best mapping (``best.json``, the study's format; ``best.npy``) and ``summary.json``.

        A file whose content has not changed since this object last wrote it is left as it is. When only the
        throughput changed (the screened EA's incumbent gathers simulations every iteration),
        ``summary.json`` follows it at most every :data:`SUMMARY_EVERY_S` seconds, and at the run's end
        (:meth:`sync`).

        Args:
            mapping: The best mapping so far.
            throughput: Its mean throughput.

        Raises:
            TmoIOError: If a file cannot be written.
        """
        theta = np.asarray(mapping.theta, dtype=np.int64)
        moved = self._best is None or not np.array_equal(theta, self._best)
        if moved:
            buf = io.BytesIO()
            np.save(buf, theta)
            moved = self._derive("best.npy", buf.getvalue())
            self._best = theta.copy()
        if moved:
            self._derive("best.json", (mapping.to_json() + "\n").encode(), force=True)
        self._summary = float(throughput)
        if moved or time.monotonic() - self._summary_at >= SUMMARY_EVERY_S:
            self._write_summary()

    def _write_summary(self) -> None:
        """Writes ``summary.json`` with the last throughput :meth:`write_best` was given, if it changed."""
        if self._summary is None or self._derived.get(_SUMMARY_KEY) == repr(self._summary).encode():
            return
        summary = {"best_throughput": self._summary, "written": utc_stamp()}
        self._derive("summary.json", (json.dumps(summary, indent=2) + "\n").encode(), force=True)
        self._derived[_SUMMARY_KEY] = repr(self._summary).encode()
        self._summary_at = time.monotonic()

    def write_text(self, name: str, text: str) -> None:
        """Writes ``text`` to the file ``name`` in the folder atomically (``archive.csv``, ...).

        Args:
            name: A plain file name (no folders).
            text: The content (UTF-8); a file that this object last wrote with the same content is left.

        Raises:
            ConfigError: If ``name`` is not a plain file name.
            TmoIOError: If the file cannot be written.
        """
        if not name or Path(name).name != name or name in (".", ".."):
            raise ConfigError(f"write_text takes a plain file name inside the run folder, got {name!r}")
        self._derive(name, text.encode())

    def _derive(self, name: str, data: bytes, *, force: bool = False) -> bool:
        """Replaces the derived file ``name`` with ``data`` unless it holds it already; True if written."""
        if not force and self._derived.get(name) == data:
            return False
        self._derived.pop(name, None)
        replace_file(self.path / name, data, durable=False)
        self._derived[name] = data
        return True

    @classmethod
    def create_or_resume(
        cls,
        out: Path | None,
        resume: Path | None,
        *,
        kind: str,
        config: dict[str, Any],
        seed: int,
        problem: Problem,
        ignore: Sequence[str] = (),
        outputs: MappingABC[str, Any] | None = None,
        claim: Callable[[Path], object] | None = None,
    ) -> RunFolder:
        """An optimiser's folder: a new one at ``out``, or ``resume`` checked to hold the same run.

        Args:
            out: The folder to create (None: a time-stamped one under ``runs/``); with ``resume`` it must be
                the same folder or None.
            resume: An existing run folder to continue.
            kind: The optimiser's kind.
            config: Its resolved configuration (as stored in ``config.json``).
            seed: The master seed.
            problem: The problem.
            ignore: Configuration keys that may differ when resuming (they do not change the result).
            outputs: For a new run: options that change its other outputs (:meth:`create`).
            claim: Called with the folder before anything is written into it (:meth:`create`); when resuming,
                after the folder was opened and checked (which only reads).

        Returns:
            The run folder.

        Raises:
            ConfigError: If both folders are given and differ, ``out`` already holds a run, or ``resume``
                holds another run (:meth:`check_matches`); or what ``claim`` raises.
            TmoIOError: If the folder cannot be read or written.
        """
        if resume is None:
            return cls.create(
                out, kind=kind, config=config, seed=seed, problem=problem, outputs=outputs, claim=claim
            )
        if out is not None and Path(out).resolve() != Path(resume).resolve():
            raise ConfigError(
                f"give out or resume, not both: resume={resume} continues the run in that folder"
            )
        folder = cls.open(Path(resume)).resumable()
        folder.check_matches(
            kind=kind,
            config=config,
            seed=seed,
            problem=problem,
            ignore=ignore,
        )
        if claim is not None:
            claim(folder.path)
        return folder

    def outputs(self) -> dict[str, Any]:
        """The options stored as changing the run's other outputs (``config.json``'s ``outputs``).

        Empty if there are none, as in folders of an earlier tmo.
        """
        stored = self.config.get("outputs")
        return dict(stored) if isinstance(stored, MappingABC) else {}

    def resume_hint(self, n_evals: int) -> str:
        """How to continue this run after it stopped with ``n_evals`` mappings checkpointed.

        Args:
            n_evals: Mappings evaluated in the last checkpoint.

        Returns:
            A sentence naming the folder and the command (and function argument) that resumes the run.
        """
        return (
            f"the run stopped; its last checkpoint ({n_evals} mappings evaluated) is in {self.path}: "
            f"resume it with `tmo optimize --resume {self.path}` (add `--scheduler ADDRESS` to use a cluster "
            f"again), or from Python with resume={str(self.path)!r}"
        )

    # --- reading ------------------------------------------------------------------------------------------

    def problem(self) -> Problem:
        """The problem of the run, rebuilt from ``config.json`` (whichever format wrote it).

        Raises:
            ConfigError: If the recorded problem is incomplete or damaged (the message names the field).
            FloorError: If the recorded layout is not a valid floor.
        """
        return recorded_problem(self.config["problem"])

    def history_columns(self) -> dict[str, npt.NDArray[np.generic]]:
        """The history (``history.csv``) as columns: ``{column: [n_iterations] array}``, in file order.

        Every optimiser's history has :data:`HISTORY_COLUMNS` (``iteration``, ``evaluations``, ``best``,
        ``mean``, ``evals_per_s``, ``elapsed_s``), then its own (MAP-Elites' ``coverage``, the screened EA's
        ``timesteps``, ...). A column is int64 where every entry is an integer, else float64 (NaN where a row
        has none).

        Raises:
            TmoIOError: If ``history.csv`` cannot be read or is damaged (the message names the row).
        """
        return read_history_columns(self.path / HISTORY)

    def best(self) -> Mapping:
        """The best mapping the run has written (``best.npy``, else ``best.json``), of :meth:`problem`.

        Raises:
            TmoIOError: If the run has written no best mapping yet, or the file cannot be read.
            MappingError: If the file is not a mapping of the run's problem (it was replaced or damaged).
        """
        problem = self.problem()
        npy, js = self.path / "best.npy", self.path / "best.json"
        if npy.is_file():
            try:
                theta = np.load(npy, allow_pickle=False)
            except (OSError, ValueError) as e:
                raise TmoIOError(f"{npy} is damaged or not a mapping ({e}); a resumed run rewrites it") from e
            return Mapping(np.asarray(theta, dtype=np.int64), problem)
        if js.is_file():
            return Mapping.load(js, problem)
        raise TmoIOError(f"{self.path} holds no best mapping yet (no best.npy or best.json)")

    def archive(self) -> Archive:
        """MAP-Elites' archive as arrays: from ``archive.csv``, else from the checkpoint's arrays.

        Returns:
            The elites in cell order, with the archive's ``dims`` and ``ranges`` where ``config.json`` records
            them (:class:`tmo.runs.archive.Archive`).

        Raises:
            ConfigError: If the run is not a MAP-Elites run, or its checkpoint holds no archive.
            TmoIOError: If the run has no archive yet, or a file cannot be read or is damaged.
        """
        kind = self.config["kind"]
        if kind != "map-elites":
            raise ConfigError(
                f"{self.path} is a {kind} run; only MAP-Elites runs (kind map-elites) have an archive"
            )
        inner = self.config["config"]
        dims, ranges = archive_shape(inner if isinstance(inner, MappingABC) else {})
        if (self.path / ARCHIVE).is_file():
            return read_archive_csv(self.path / ARCHIVE, dims, ranges)
        loaded = self.load_checkpoint(history=False)
        if loaded is None:
            raise TmoIOError(f"{self.path} holds no archive yet (no {ARCHIVE} and no {CHECKPOINT})")
        if dims is None or ranges is None:
            raise ConfigError(
                f"{self.path / _CONFIG} records no archive dims and ranges to place the elites by"
            )
        return archive_from_checkpoint(loaded.arrays, dims, ranges)

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r}, kind={self.config.get('kind')!r})"
