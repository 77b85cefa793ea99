"""Run folders: the resolved configuration, atomic checkpoints, the history and the best mapping of a run.

Every optimisation run (:func:`tmo.optim.ea.run_ea`, :func:`tmo.optim.map_elites.run_map_elites`) owns one
folder::

    config.json      kind, resolved config, master seed, the whole problem (floor layout, volumes, robots,
                     horizon, simulator settings), package versions, git revision (once)
    checkpoint.npz   the optimiser's state and the history as JSON and numpy arrays, with the run's identity
                     (:mod:`tmo.optim.checkpoint`; every iteration; loading it runs no code)
    history.csv      one row per iteration, rewritten from the checkpoint's history after every checkpoint
    best.json        best mapping so far, in the study's JSON format; best.npy the same as an int64 array
    summary.json     best mean throughput so far
    run.lock         while a process runs it (:mod:`tmo.optim.lock`)

The folder is self-contained: ``--resume`` and ``tmo plot`` need nothing else, on any machine.

Every file is written atomically: to a temporary file in the same folder, flushed and ``fsync``-ed, then
renamed over ``<name>`` with :func:`os.replace`. A process killed at any moment (``kill -9`` included)
therefore leaves each file either old or new, never partial; since the history lives in the checkpoint and
``history.csv`` is derived from it, a resumed run never duplicates or loses a row relative to its checkpoint.
"""

from __future__ import annotations

import csv
import datetime as dt
import hashlib
import importlib.metadata
import io
import json
import math
import platform
import re
import subprocess
from collections.abc import Iterable, Sequence
from collections.abc import Mapping as MappingABC
from pathlib import Path
from typing import Any

import numpy as np

import tmo
from tmo._core import Floor, Problem, SimConfig
from tmo.atomic import atomic_write
from tmo.errors import ConfigError, TmoIOError
from tmo.floors import bundled_floors
from tmo.mapping import Mapping
from tmo.optim.checkpoint import CHECKPOINT, Checkpoint, read_checkpoint, run_identity, write_checkpoint
from tmo.optim.config import OPERATIONS_DEFAULTS
from tmo.problem.rules import rules_to_dict as extras_to_dict
from tmo.problem.rules import with_extras

__all__ = [
    "HISTORY_COLUMNS",
    "RunFolder",
    "git_revision",
    "package_versions",
    "problem_description",
]

#: The first columns of ``history.csv``, in order; optimisers may add their own after these.
HISTORY_COLUMNS = ("iteration", "evaluations", "best", "mean", "evals_per_s", "elapsed_s")
#: Version of the run folder layout, stored in ``config.json`` and the checkpoint.
FORMAT = 2
#: Earlier layouts this tmo still reads (for pictures; they cannot be resumed: their checkpoints are pickles).
READABLE_FORMATS = (1, 2)

_CONFIG = "config.json"
_HISTORY = "history.csv"
_CONFIG_KEYS = ("format", "kind", "config", "seed", "problem", "versions", "git_revision", "created")

History = list[dict[str, float | int]]


# --- what a run folder records ------------------------------------------------------------------------------


def _layout_sha256(floor: Floor) -> str:
    """SHA-256 of the floor's rows joined by newlines (how run folders name a layout)."""
    return hashlib.sha256("\n".join(floor.layout).encode()).hexdigest()


def problem_description(problem: Problem) -> dict[str, Any]:
    """The problem as JSON-ready data: floor name, layout and its hash, N, N_a, T, weights, simulator config.

    Args:
        problem: The problem.

    Returns:
        A dict whose values are JSON types; two problems simulate identically iff their descriptions are
        equal. :func:`problem_from_description` rebuilds the problem from it.
    """
    floor = problem.floor
    return {
        "floor": floor.name,
        "layout": list(floor.layout),
        "rows": floor.rows,
        "cols": floor.cols,
        "layout_sha256": _layout_sha256(floor),
        "n_chutes": problem.n_chutes,
        "n_destinations": problem.n_destinations,
        "n_agents": problem.n_agents,
        "horizon": problem.horizon,
        "weights": [float(w) for w in problem.weights],
        "sim_config": problem.config.to_dict(),
        **extras_to_dict(problem),
    }


def problem_from_description(desc: MappingABC[str, Any]) -> Problem:
    """Rebuilds the problem a run folder records (:func:`problem_description`).

    Folders written before the layout was recorded name a bundled floor; their layout hash is checked.

    Raises:
        ConfigError: If the description lacks a field, names a floor that is neither recorded nor bundled, or
            its layout does not match its hash.
        FloorError: If the recorded layout is not a valid floor.
    """
    try:
        name, layout = str(desc["floor"]), desc.get("layout")
        if layout is not None:
            floor = Floor.from_layout([str(r) for r in layout], name=name)
        elif name in bundled_floors():
            floor = bundled_floors()[name]
        else:
            raise ConfigError(f"the run's floor {name!r} is neither recorded in its folder nor bundled")
        want = desc.get("layout_sha256")
        if want is not None and _layout_sha256(floor) != want:
            raise ConfigError(f"the run's floor layout does not match its recorded hash (floor {name!r})")
        problem = Problem(
            floor,
            int(desc["n_destinations"]),
            int(desc["n_agents"]),
            int(desc["horizon"]),
            weights=[float(w) for w in desc["weights"]],
            config=SimConfig(**desc["sim_config"]),
        )
        return with_extras(problem, desc)
    except (KeyError, TypeError, ValueError) as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(
            f"the run's recorded problem is incomplete or damaged ({type(e).__name__}: {e})"
        ) from e


def safe_name(name: str) -> str:
    """``name`` as a safe path component: letters, digits, ``.``, ``_`` and ``-``; others become ``_``."""
    out = "".join(c if c.isascii() and (c.isalnum() or c in "._-") else "_" for c in name)
    out = re.sub(r"\.{2,}", "_", out).strip(".")
    return out or "floor"


def package_versions() -> dict[str, str | None]:
    """Versions of tmo, numpy, ribs (None when not installed) and Python."""
    try:
        ribs: str | None = importlib.metadata.version("ribs")
    except importlib.metadata.PackageNotFoundError:
        ribs = None
    return {
        "tmo": tmo.__version__,
        "numpy": np.__version__,
        "ribs": ribs,
        "python": platform.python_version(),
    }


def git_revision() -> str | None:
    """``git rev-parse HEAD`` in the tmo package's directory, or None when that fails (no git, no repo)."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(tmo.__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    rev = out.stdout.strip()
    return rev or None


def _json_ready(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists), for comparisons with a stored config."""
    return json.loads(json.dumps(value))


def _history_csv(history: Sequence[MappingABC[str, float | int]]) -> str:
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


def _utc_stamp() -> str:
    return dt.datetime.now(dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")


# --- the folder ---------------------------------------------------------------------------------------------


class RunFolder:
    """One run's folder: ``config.json``, the atomic checkpoint, ``history.csv`` and the best mapping.

    Make one with :meth:`create` (a new run) or :meth:`open` (an existing run, to resume it).

    Attributes:
        path: The folder.
        config: The parsed ``config.json``: ``format``, ``kind``, ``config`` (the optimiser's resolved
            configuration), ``seed``, ``problem`` (:func:`problem_description`), ``versions``,
            ``git_revision`` and ``created`` (UTC).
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
        stamp = _utc_stamp()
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
                "problem": problem_description(problem),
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
            TmoIOError: If ``path`` is not a folder or has no readable ``config.json`` (not a run folder).
            ConfigError: If its ``config.json`` is not a run configuration written by tmo.
        """
        path = Path(path)
        if not path.is_dir():
            raise TmoIOError(f"no run folder at {path}: it does not exist or is not a directory")
        cfg = path / _CONFIG
        try:
            text = cfg.read_text()
        except FileNotFoundError:
            raise TmoIOError(
                f"{path} is not a run folder: it has no {_CONFIG} (run folders are made by the optimisers)"
            ) from None
        except OSError as e:
            raise TmoIOError(f"cannot read {cfg}: {e}") from e
        try:
            record = json.loads(text)
        except json.JSONDecodeError as e:
            raise ConfigError(f"{cfg} is not valid JSON ({e}); the run folder is damaged") from e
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
            ConfigError: Naming every differing key (``config.<key>``, ``problem.<key>``, ``kind``, ``seed``)
                with the stored and the requested value.
        """
        skip = set(ignore)
        diffs: list[str] = []
        if self.config["kind"] != kind:
            diffs.append(f"kind (folder {self.config['kind']!r}, requested {kind!r})")
        if self.config["seed"] != seed:
            diffs.append(f"seed (folder {self.config['seed']!r}, requested {seed!r})")
        for section, stored, wanted in (
            ("config", self.config["config"], _json_ready(dict(config))),
            ("problem", self.config["problem"], problem_description(problem)),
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
                    shown = (a, b) if key not in ("weights", "layout") else ("...", "...")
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
        atomic_write(self.path / _HISTORY, _history_csv(history).encode())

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
                f"{self.path} has a history ({_HISTORY}) but no {CHECKPOINT}: resuming would start over and "
                f"overwrite it. Restore the checkpoint, or move {_HISTORY} away to start the run again here"
            )
        return found

    def resumable(self) -> RunFolder:
        """This folder, checked to be of the layout this tmo resumes (an earlier one can only be drawn).

        Raises:
            ConfigError: If the folder was written by an earlier tmo.
        """
        if self.config["format"] != FORMAT:
            raise ConfigError(
                f"{self.path} is a run folder of an earlier tmo (format {self.config['format']}, with a "
                "pickle checkpoint); it can be drawn (tmo plot) but not resumed: start the run again in a "
                "new folder"
            )
        return self

    def _history_rows(self) -> int:
        try:
            lines = (self.path / _HISTORY).read_text(errors="replace").splitlines()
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
        summary = {"best_throughput": float(throughput), "written": _utc_stamp()}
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

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r}, kind={self.config.get('kind')!r})"
