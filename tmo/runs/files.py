"""How a run folder writes its files: replaced whole, or appended to; durable where resuming needs it.

Every file of a run folder is replaced whole (a temporary file renamed over it, so that a killed writer leaves
it old or new, never partial), but for ``history.csv``, which grows by appends. Only what a resumed run starts
from is forced to disk (``fsync``): the checkpoint, and the history rows it counts, just before it
(:meth:`tmo.runs.RunFolder.save_checkpoint`). The other files (the best mapping, the summary, MAP-Elites'
archive) are derived from the optimiser's state: a ``kill -9`` never damages them either, but after a power
cut or a crash of the operating system they may be older than the checkpoint until the run's next iteration
rewrites them; the run's end forces them to disk (:meth:`tmo.runs.RunFolder.sync`).
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

from tmo.errors import TmoIOError

__all__ = ["append_bytes", "cut_to", "replace_file", "sync_file", "sync_folder"]


def replace_file(path: Path, data: bytes, *, durable: bool) -> None:
    """Replaces ``path`` with ``data`` through a temporary file and a rename (old or new, never partial).

    Args:
        path: The file.
        data: Its new content.
        durable: Force the content to disk before the rename, so that even after a power cut the file is
            the old or the new one (the rename itself reaches the disk with the folder: :func:`sync_folder`).

    Raises:
        TmoIOError: If the file cannot be written (the temporary file is removed).
    """
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            if durable:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise TmoIOError(f"cannot write {path}: {e}") from e
        raise


def sync_folder(path: Path) -> None:
    """Forces the names in folder ``path`` (what was created, renamed, removed) to disk.

    POSIX only; elsewhere (where a folder cannot be opened) it does nothing.
    """
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def append_bytes(path: Path, data: bytes, *, durable: bool) -> None:
    """Appends ``data`` to ``path`` (created if missing); with ``durable``, forces the file to disk.

    Raises:
        TmoIOError: If the file cannot be written.
    """
    try:
        with open(path, "ab") as f:
            f.write(data)
            f.flush()
            if durable:
                os.fsync(f.fileno())
    except OSError as e:
        raise TmoIOError(f"cannot write {path}: {e}") from e


def sync_file(path: Path) -> None:
    """Forces ``path``'s content to disk (nothing if it does not exist).

    Raises:
        TmoIOError: If the file exists but cannot be forced to disk.
    """
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return
    except OSError as e:
        raise TmoIOError(f"cannot write {path}: {e}") from e
    try:
        os.fsync(fd)
    except OSError as e:
        raise TmoIOError(f"cannot write {path}: {e}") from e
    finally:
        os.close(fd)


def cut_to(path: Path, size: int) -> None:
    """Cuts ``path`` back to its first ``size`` bytes (what a killed writer appended after them goes).

    Raises:
        TmoIOError: If the file cannot be cut.
    """
    try:
        os.truncate(path, size)
    except OSError as e:
        raise TmoIOError(f"cannot cut {path} back to its checkpointed rows: {e}") from e
