"""Run folders: the record of one optimisation run, its checkpoints, its history and its results.

Every optimisation run (:func:`tmo.run_screened_ea`, :func:`tmo.run_ea`, :func:`tmo.run_map_elites`) owns one
folder::

    config.json      format, kind, resolved config, master seed, the problem (its one JSON form:
                     tmo.problem.problem_to_dict), package versions, git revision (once)
    checkpoint.npz   the optimiser's state and the history as JSON and numpy arrays, with the run's identity
                     (:mod:`tmo.runs.checkpoint`; every iteration; loading it runs no code)
    history.csv      one row per iteration, rewritten from the checkpoint's history after every checkpoint
    best.json        best mapping so far, in the study's JSON format; best.npy the same as an int64 array
    summary.json     best mean throughput so far
    archive.csv      MAP-Elites only: its archive, one row per filled cell
    run.lock         while a process runs it (:mod:`tmo.optim.lock`)

The folder is self-contained: resuming and drawing it need nothing else, on any machine;
:meth:`RunFolder.problem`, :meth:`~RunFolder.history_columns`, :meth:`~RunFolder.best` and
:meth:`~RunFolder.archive` read it back as a problem, arrays and a mapping.

Every file is written atomically: to a temporary file in the same folder, flushed and ``fsync``-ed, then
renamed over ``<name>`` with :func:`os.replace`. A process killed at any moment (``kill -9`` included)
therefore leaves each file either old or new, never partial; since the history lives in the checkpoint and
``history.csv`` is derived from it, a resumed run never duplicates or loses a row relative to its checkpoint.

Folders of format 2 (whose ``config.json`` describes the problem in an earlier form, :mod:`tmo.runs.record`)
open, draw and resume; folders of format 1 (pickle checkpoints) open and draw only.
"""

from __future__ import annotations

import io
import json
from collections.abc import Iterable, Sequence
from collections.abc import Mapping as MappingABC
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.atomic import atomic_write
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
from tmo.runs.history import HISTORY, HISTORY_COLUMNS, History, history_csv, read_history_columns
from tmo.runs.provenance import git_revision, package_versions, safe_name, utc_stamp
from tmo.runs.record import problem_record, recorded_problem
from tmo.textfile import read_json

__all__ = ["FORMAT", "HISTORY_COLUMNS", "READABLE_FORMATS", "RESUMABLE_FORMATS", "History", "RunFolder"]

#: Version of the run folder layout, stored in ``config.json``: 3 records the problem in its one JSON form.
FORMAT = 3
#: The layouts this tmo opens and draws (1: pickle checkpoints; 2: the problem in its earlier description).
READABLE_FORMATS = (1, 2, 3)
#: The layouts this tmo resumes.
RESUMABLE_FORMATS = (2, 3)

_CONFIG = "config.json"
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

    @classmethod
    def create(
        cls,
        path: Path | None,
        *,
        kind: str,
        config: MappingABC[str, Any],
        seed: int,
        problem: Problem,
    ) -> RunFolder:
        """Creates the folder of a new run and writes its ``config.json``.

        Args:
            path: The folder (created with its parents; it may exist, but only empty). None:
                ``runs/<kind>-<floor name>-<UTC time>`` under the current directory (``-2``, ``-3``... added
                if that exists).
            kind: The optimiser (``"ea"``, ``"map-elites"``).
            config: The optimiser's resolved configuration (JSON types: numbers, strings, bools, None,
                lists).
            seed: The master seed.
            problem: The problem optimised.

        Returns:
            The run folder.

        Raises:
            ConfigError: If ``path`` already holds a run (resume it instead), is a non-empty folder that is
                not a run, or ``config`` is not JSON data.
            TmoIOError: If the folder cannot be created or written.
        """
        stamp = utc_stamp()
        if path is None:
            base = Path("runs") / f"{safe_name(kind)}-{safe_name(problem.floor.name)}-{stamp}"
            path, n = base, 1
            while path.exists():
                n += 1
                path = base.with_name(f"{base.name}-{n}")
        path = Path(path)
        if (path / _CONFIG).exists():
            raise ConfigError(
                f"{path} already holds a run (it has a {_CONFIG}); resume it (resume={str(path)!r}, or "
                "--resume) or choose another output folder"
            )
        if path.exists() and (not path.is_dir() or any(path.iterdir())):
            raise ConfigError(
                f"{path} is not an empty folder and holds no run: choose a new or empty output folder (tmo "
                "does not write a run among other files)"
            )
        try:
            record = {
                "format": FORMAT,
                "kind": kind,
                "config": _json_ready(dict(config)),
                "seed": int(seed),
                "problem": problem_to_dict(problem),
                "versions": package_versions(),
                "git_revision": git_revision(),
                "created": stamp,
            }
        except (TypeError, ValueError) as e:
            raise ConfigError(
                f"the run configuration must be JSON data (numbers, strings, lists): {e}"
            ) from e
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise TmoIOError(f"cannot create run folder {path}: {e}") from e
        folder = cls(path, record)
        atomic_write(path / _CONFIG, (json.dumps(record, indent=2) + "\n").encode())
        return folder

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
        """Saves the optimiser's state and the history atomically, then rewrites ``history.csv`` from it.

        Args:
            state: JSON data (numbers, strings, lists, dicts).
            history: One dict per iteration (see :data:`HISTORY_COLUMNS`).
            arrays: Named numeric arrays of the state.

        Raises:
            TmoIOError: If a file cannot be written.
        """
        rows = [dict(row) for row in history]
        write_checkpoint(
            self.path / CHECKPOINT,
            kind=str(self.config["kind"]),
            identity=run_identity(self.config),
            state=state,
            history=rows,
            arrays=arrays,
        )
        self.write_history(rows)

    def write_history(self, history: Sequence[MappingABC[str, float | int]]) -> None:
        """Rewrites ``history.csv`` atomically from ``history`` (:meth:`save_checkpoint` calls it).

        A resumed run calls it with the checkpoint's history, so that the file matches the checkpoint again
        after a crash between the two writes of :meth:`save_checkpoint`.

        Raises:
            TmoIOError: If the file cannot be written.
        """
        atomic_write(self.path / HISTORY, history_csv(history).encode())

    def load_checkpoint(self) -> Checkpoint | None:
        """The last saved checkpoint, or None if the run has none yet (reads only).

        Raises:
            TmoIOError: If the checkpoint cannot be read or is not a tmo checkpoint.
            ConfigError: If it is of another kind or another run, is a pickle of an earlier tmo, or is missing
                from a folder whose history has rows (resuming would start over and overwrite it).
        """
        self.resumable()
        found = read_checkpoint(
            self.path / CHECKPOINT, kind=str(self.config["kind"]), identity=run_identity(self.config)
        )
        if found is None and self._history_rows() > 0:
            raise ConfigError(
                f"{self.path} has a history ({HISTORY}) but no {CHECKPOINT}: resuming would start over and "
                f"overwrite it. Restore the checkpoint, or move {HISTORY} away to start the run again here"
            )
        return found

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

        Args:
            mapping: The best mapping so far.
            throughput: Its mean throughput.

        Raises:
            TmoIOError: If a file cannot be written.
        """
        atomic_write(self.path / "best.json", (mapping.to_json() + "\n").encode())
        buf = io.BytesIO()
        np.save(buf, np.asarray(mapping.theta, dtype=np.int64))
        atomic_write(self.path / "best.npy", buf.getvalue())
        summary = {"best_throughput": float(throughput), "written": utc_stamp()}
        atomic_write(self.path / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())

    def write_text(self, name: str, text: str) -> None:
        """Writes ``text`` to the file ``name`` in the folder atomically (``archive.csv``, ...).

        Args:
            name: A plain file name (no folders).
            text: The content (UTF-8).

        Raises:
            ConfigError: If ``name`` is not a plain file name.
            TmoIOError: If the file cannot be written.
        """
        if not name or Path(name).name != name or name in (".", ".."):
            raise ConfigError(f"write_text takes a plain file name inside the run folder, got {name!r}")
        atomic_write(self.path / name, text.encode())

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

        Returns:
            The run folder.

        Raises:
            ConfigError: If both folders are given and differ, ``out`` already holds a run, or ``resume``
                holds another run (:meth:`check_matches`).
            TmoIOError: If the folder cannot be read or written.
        """
        if resume is None:
            return cls.create(out, kind=kind, config=config, seed=seed, problem=problem)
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
        return folder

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
        loaded = self.load_checkpoint()
        if loaded is None:
            raise TmoIOError(f"{self.path} holds no archive yet (no {ARCHIVE} and no {CHECKPOINT})")
        if dims is None or ranges is None:
            raise ConfigError(
                f"{self.path / _CONFIG} records no archive dims and ranges to place the elites by"
            )
        return archive_from_checkpoint(loaded.arrays, dims, ranges)

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r}, kind={self.config.get('kind')!r})"
