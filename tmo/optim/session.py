"""The life of one optimisation run, shared by every optimiser: folder, resume, progress, checkpoints.

:func:`tmo.optim.runner.run` drives an ask/tell optimiser (:mod:`tmo.optim.asktell`) through it::

    config = resume_config(config, resume, kind=KIND)          # the run's own config when resuming
    with Session.start(KIND, config, problem, out=out, resume=resume, state_keys=...) as session:
        ...restore the optimiser from session.state and session.arrays, or make a new one...
        with session.progress(total, initial, unit=..., desc=..., enabled=...) as bar:
            while <budget left>:
                ...the iteration's batches, each evaluated with session.evaluate(...)...
                session.history.append(row)
                session.checkpoint(state, arrays)               # atomic; history.csv follows
                bar.update(...)

:class:`Session` makes or reopens the run folder (:class:`tmo.runs.RunFolder`), reads the checkpoint
back, checks that it is the optimiser's own, runs batches with :func:`tmo.evaluate_batch` (a cluster failure
becomes a :class:`tmo.ClusterError` that says how to resume) and keeps the run's wall-clock time across
resumes.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Executor
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
from tqdm import tqdm

from tmo._core import Problem
from tmo.errors import ClusterError, Interrupted, TmoIOError
from tmo.evaluate import BatchResult, evaluate_batch
from tmo.optim.config import OptimConfig
from tmo.optim.lock import RunLock
from tmo.runs import History, RunFolder
from tmo.runs.checkpoint import RESULT_NEUTRAL, Checkpoint

__all__ = ["CHECKPOINT_EVERY_S", "RESULT_NEUTRAL", "Session", "resume_config", "run_outputs"]

#: The least seconds between two checkpoints that a run writes. An iteration's checkpoint that comes sooner is
#: held back in memory and written when the next one is due, when the run ends, or when its session
#: ends for any other reason (Ctrl-C, an error): a run stopped in its process loses nothing, and one killed
#: (``kill -9``, a power cut) resumes from at most this many seconds earlier, with the same result. A
#: checkpoint forced to disk costs milliseconds; on a small floor, once per iteration, that was a tenth of the
#: run.
CHECKPOINT_EVERY_S = 2.0

_C = TypeVar("_C", bound=OptimConfig)
#: The options that new runs store as changing their other outputs (:func:`run_outputs`).
_OUTPUTS: ContextVar[Mapping[str, Any] | None] = ContextVar("tmo_run_outputs", default=None)


@contextmanager
def run_outputs(**outputs: Any) -> Iterator[None]:
    """Within the block, a new run stores ``outputs`` in its ``config.json`` (as ``outputs``).

    These are options that change what is made from the run (``tmo optimize``'s work order and its
    simulations), not the run's result; a resumed run reads them back (:meth:`tmo.runs.RunFolder.outputs`).

    Example:
        >>> with run_outputs(work_order_sims=20):  # doctest: +SKIP
        ...     tmo.run_screened_ea(problem, config, out="runs/today")
    """
    token = _OUTPUTS.set(dict(outputs))
    try:
        yield
    finally:
        _OUTPUTS.reset(token)


def resume_config(config: _C, resume: Path | str | None, *, kind: str) -> _C:
    """The configuration a run continues with: the stored one when ``config`` is the default.

    Resuming with the default configuration of its class (any ``n_threads``) means "the run's own": the
    configuration stored in the run folder is read back with ``from_dict``, keeping ``config``'s
    ``n_threads``. Any other ``config`` is returned as it is, for :meth:`Session.start` to check against the
    folder.

    Args:
        config: The configuration given.
        resume: The run folder to continue, or None for a new run.
        kind: The optimiser's run folder kind.

    Returns:
        The configuration to run with.

    Raises:
        TmoIOError: If ``resume`` is not a run folder.
        ConfigError: If its stored configuration cannot be read back.
    """
    cls = type(config)
    if resume is None or dataclasses.replace(config, n_threads=None) != cls():  # type: ignore[type-var]
        return config
    stored = RunFolder.open(Path(resume)).resumable().config
    if stored["kind"] != kind or not isinstance(stored["config"], dict):
        return config
    loaded = cls.from_dict(stored["config"])
    threads = getattr(config, "n_threads", None)
    return dataclasses.replace(loaded, n_threads=threads)  # type: ignore[type-var]


class Session:
    """One run of an optimiser: its folder, the state it resumes from, its evaluations and checkpoints.

    Make one with :meth:`start`, and use it as a context manager: it holds the run folder's lock
    (:class:`tmo.optim.lock.RunLock`) until the block ends.

    Attributes:
        folder: The run folder.
        state: The checkpointed optimiser state to resume from (None for a new run or an empty folder).
        arrays: The checkpoint's arrays (empty for a new run).
        history: The history so far (one dict per iteration); the optimiser appends to it.
        executor: Where batches run (None: here).
        n_threads: Threads per batch (per chunk with an executor).
    """

    def __init__(
        self,
        folder: RunFolder,
        state: dict[str, Any] | None,
        history: History,
        *,
        executor: Executor | None,
        n_threads: int | None,
        lock: RunLock,
        arrays: dict[str, Any] | None = None,
    ) -> None:
        self.folder, self.state, self.history = folder, state, history
        self.arrays = arrays or {}
        self.lock = lock
        self.executor, self.n_threads = executor, n_threads
        self._prior_s = float(state["elapsed_s"]) if state is not None and "elapsed_s" in state else 0.0
        self._start = time.monotonic()
        # a checkpoint held back (state, arrays, history rows), and when the last one was written
        self._held: tuple[dict[str, Any], dict[str, Any] | None, int] | None = None
        self._saved_at = -math.inf

    @classmethod
    def start(
        cls,
        kind: str,
        config: OptimConfig,
        problem: Problem,
        *,
        out: Path | str | None,
        resume: Path | str | None,
        state_keys: Sequence[str],
        executor: Executor | None = None,
        outputs: Mapping[str, Any] | None = None,
    ) -> Session:
        """Creates the run folder ``out``, or reopens ``resume`` and reads its last checkpoint.

        The folder's lock is taken before anything is written into it: of two runs started at once on one
        folder, the second is refused and writes nothing.

        Args:
            kind: The optimiser's run folder kind.
            config: Its resolved configuration (a frozen dataclass with ``seed`` and ``n_threads``).
            problem: The problem.
            out: The folder to create (None: ``runs/<kind>-<floor>-<UTC time>``); with ``resume``, the same
                folder or None.
            resume: An existing run folder to continue; its kind, configuration (but ``n_threads``), seed and
                problem must be the ones given.
            state_keys: Keys the optimiser's checkpointed state must have.
            executor: Where batches run.
            outputs: For a new run: options that change its other outputs, stored in its ``config.json``
                (None: the ones :func:`run_outputs` set, if any).

        Returns:
            The session; :attr:`state` is None unless a checkpoint was read.

        Raises:
            ConfigError: If ``out`` already holds a run, ``resume`` holds a different run, or the two differ.
            TmoIOError: If the folder cannot be read or written, or its checkpoint is not this optimiser's.
        """
        seed = int(config.seed)  # type: ignore[attr-defined]
        n_threads: int | None = config.n_threads  # type: ignore[attr-defined]
        locks: list[RunLock] = []
        outputs = outputs if outputs is not None else _OUTPUTS.get()
        try:
            # the lock is taken as soon as the folder exists, before anything is written into it
            folder = RunFolder.create_or_resume(
                None if out is None else Path(out),
                None if resume is None else Path(resume),
                kind=kind,
                config=config.to_dict(),
                seed=seed,
                problem=problem,
                ignore=RESULT_NEUTRAL,
                outputs=outputs,
                claim=lambda path: locks.append(RunLock(path).acquire()),
            )
            (lock,) = locks
            if resume is not None:
                folder.remove_stale_tmp()  # with the lock held no other writer can own them
            loaded = folder.load_checkpoint() if resume is not None else None
            if loaded is None:
                return cls(folder, None, [], executor=executor, n_threads=n_threads, lock=lock)
            return cls._resumed(folder, loaded, kind, config, state_keys, executor, n_threads, lock)
        except BaseException:
            for held in locks:
                held.release()
            raise

    @classmethod
    def _resumed(
        cls,
        folder: RunFolder,
        loaded: Checkpoint,
        kind: str,
        config: OptimConfig,
        state_keys: Sequence[str],
        executor: Executor | None,
        n_threads: int | None,
        lock: RunLock,
    ) -> Session:
        state, history = loaded.state, loaded.history
        missing = [k for k in state_keys if k not in state]
        if missing:
            raise TmoIOError(
                f"the checkpoint in {folder.path} is not a checkpoint of this optimiser "
                f"({type(config).OWNER}): "
                f"it lacks {missing}"
            )
        folder.restore_history(loaded)  # rows a killed run appended after its checkpoint are cut off
        return cls(
            folder,
            state,
            list(history),
            executor=executor,
            n_threads=n_threads,
            lock=lock,
            arrays=loaded.arrays,
        )

    def __enter__(self) -> Session:
        return self

    def __exit__(self, exc_type: object, exc: BaseException | None, tb: object) -> None:
        try:
            self.save_held()  # the last iteration's checkpoint, if it was held back, before the lock goes
        except TmoIOError:
            if exc is None:
                raise
        finally:
            self.lock.release()
        if isinstance(exc, KeyboardInterrupt) and not isinstance(exc, Interrupted):
            hint = self.folder.resume_hint(self.checkpointed())
            raise Interrupted(f"interrupted; {hint}", run_dir=self.folder.path) from exc

    def elapsed(self) -> float:
        """Wall-clock seconds of the run so far, over all its sessions."""
        return self._prior_s + (time.monotonic() - self._start)

    def evaluate(
        self,
        thetas: npt.NDArray[np.int64],
        problem: Problem,
        *,
        n_sims: int,
        seed: int,
        index_offset: int,
        record_usage: bool = False,
        objective: str = "mean",
    ) -> BatchResult:
        """:func:`tmo.evaluate_batch` of ``[B, M]`` valid mappings, on the session's threads and executor.

        ``objective`` combines the volume scenarios of a problem that has them.

        Raises:
            ClusterError: If the executor cannot run the batch; the message ends with how to resume the run.
        """
        try:
            return evaluate_batch(
                thetas,
                problem,
                n_sims=n_sims,
                seed=seed,
                index_offset=index_offset,
                n_threads=self.n_threads,
                executor=self.executor,
                record_usage=record_usage,
                objective=objective,
            )
        except ClusterError as e:
            raise ClusterError(f"{e}; {self.folder.resume_hint(self.checkpointed())}") from e

    def checkpointed(self) -> int:
        """Mappings evaluated in the last checkpoint (0 before the first)."""
        return int(self.history[-1]["evaluations"]) if self.history else 0

    def checkpoint(self, state: dict[str, Any], arrays: dict[str, Any] | None = None) -> None:
        """Saves ``state`` (with ``elapsed_s`` added), its arrays and :attr:`history`; history.csv follows.

        The save waits until :data:`CHECKPOINT_EVERY_S` seconds have passed since the last one: until then
        it is held back, and written by the next save that is due, by :meth:`save_held` or when the
        session ends.

        Raises:
            TmoIOError: If a file cannot be written.
        """
        # the run's time is its last history row's, so that the two never disagree
        elapsed = float(self.history[-1]["elapsed_s"]) if self.history else self.elapsed()
        state = {**state, "elapsed_s": elapsed}
        if time.monotonic() - self._saved_at < CHECKPOINT_EVERY_S:
            # held as it is: an optimiser's state is built anew for each checkpoint and never changed after
            # (tmo.optim.asktell.Optimizer._state), so no copy is needed
            self._held = (state, arrays, len(self.history))
            return
        self._save(state, arrays, len(self.history))

    def save_held(self) -> None:
        """Writes the checkpoint that :meth:`checkpoint` held back, if there is one.

        Raises:
            TmoIOError: If a file cannot be written.
        """
        if self._held is not None:
            self._save(*self._held)

    def _save(self, state: dict[str, Any], arrays: dict[str, Any] | None, rows: int) -> None:
        """Saves a checkpoint that stands for the first ``rows`` rows of :attr:`history`."""
        self._held = None
        self.folder.save_checkpoint(state, self.history[:rows], arrays)
        self._saved_at = time.monotonic()

    @contextmanager
    def progress(self, total: int, initial: int, *, unit: str, desc: str, enabled: bool) -> Iterator[tqdm]:  # type: ignore[type-arg]
        """A tqdm bar over the budget on stderr, closed when the block ends."""
        bar = tqdm(
            total=total,
            initial=initial,
            unit=unit,
            unit_scale=unit == "step",
            desc=desc,
            file=sys.stderr,
            disable=not enabled,
            dynamic_ncols=True,
        )
        try:
            yield bar
        finally:
            bar.close()
