"""One writer per run folder: an exclusive lock file with the owner's pid, and stale-lock detection.

:class:`RunLock` writes ``run.lock`` whole at once: the owner's pid, host and start time go to a temporary
file that is then linked to ``run.lock`` (``os.link``, which fails if the lock exists: atomic on every local
file system), so that a lock file is never seen empty or half written, and a full disk leaves no lock
behind. A second process that opens the same run is refused with the owner named. A lock left by a process
that no longer runs (``kill -9``, a crash) on this host is stale: it is taken over. A lock from another host
is never taken over automatically (its process cannot be checked from here); the message says how to remove
it.

A lock file that is empty or not a lock tmo wrote (a file system without links, where the lock is created and
then written, and a writer died between the two; or a damaged file) names no owner to check. It is refused
while it is younger than :data:`DAMAGED_GRACE_S` (a writer may be writing it), with its path and how to clear
it, and taken over once it is older (no live writer leaves its lock empty that long).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import secrets
import socket
import time
from pathlib import Path
from types import TracebackType

from tmo.errors import ConfigError, TmoIOError
from tmo.runs.folder import LOCK

__all__ = ["DAMAGED_GRACE_S", "LOCK", "RunLock"]

#: Seconds after which an empty or damaged lock file (no owner named) counts as left by a dead writer.
DAMAGED_GRACE_S = 60.0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a process of another user
        return True
    except OSError:
        return True
    return True


class RunLock:
    """The exclusive lock of a run folder (a context manager; :meth:`acquire` and :meth:`release`).

    Args:
        folder: The run folder.
    """

    def __init__(self, folder: Path) -> None:
        self.path = Path(folder) / LOCK
        self.held = False

    def _owner(self) -> tuple[dict[str, object] | None, float]:
        """The lock's owner record (None: no lock; empty: damaged) and the lock file's age in seconds."""
        try:
            age = time.time() - self.path.stat().st_mtime
            data = json.loads(self.path.read_text())
        except FileNotFoundError:
            return None, 0.0
        except (OSError, ValueError):
            return {}, age
        if not isinstance(data, dict) or not isinstance(data.get("pid"), int):
            return {}, age
        return data, age

    def acquire(self) -> RunLock:
        """Takes the lock (a stale one of a dead process on this host is taken over).

        Raises:
            ConfigError: If another live process holds it (the message names it), or the lock file is empty
                or damaged and younger than :data:`DAMAGED_GRACE_S` (the message names it and how to clear
                it).
            TmoIOError: If the lock file cannot be written (the disk is full, the folder read-only).
        """
        host = socket.gethostname()
        record = {"pid": os.getpid(), "host": host, "started": time.strftime("%Y-%m-%dT%H:%M:%S")}
        for _ in range(5):
            if self._create((json.dumps(record) + "\n").encode()):
                self.held = True
                return self
            owner, age = self._owner()
            if owner is None:
                continue  # released meanwhile
            if not owner:
                if age < DAMAGED_GRACE_S:
                    raise ConfigError(
                        f"the lock file {self.path} is empty or damaged (it names no process), so whether a "
                        f"run uses {self.path.parent} cannot be told. If no tmo run is using the folder, "
                        f"delete {self.path}; tmo takes such a file over once it is "
                        f"{DAMAGED_GRACE_S:.0f} s old"
                    )
                self._remove_stale()
                continue
            pid = owner.get("pid")
            if owner.get("host") == host and isinstance(pid, int) and not _alive(pid):
                self._remove_stale()  # stale: its process is gone
                continue
            raise ConfigError(
                f"{self.path.parent} is in use by process {pid} on {owner.get('host', '?')} (since "
                f"{owner.get('started', '?')}); wait for it to end. If that process is gone, delete "
                f"{self.path}"
            )
        raise ConfigError(f"cannot lock {self.path.parent}: its lock file {self.path} keeps changing")

    def _create(self, data: bytes) -> bool:
        """Makes the lock file with ``data`` whole; False if a lock file exists.

        Raises:
            TmoIOError: If it cannot be written (nothing is left behind).
        """
        tmp = self.path.with_name(f"{LOCK}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
        try:
            try:
                with open(tmp, "xb") as f:
                    f.write(data)
                os.link(tmp, self.path)
                return True
            except FileExistsError:
                return False
            except OSError as e:
                if e.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
                    raise
            return self._create_in_place(data)  # a file system without hard links
        except OSError as e:
            raise TmoIOError(f"cannot lock {self.path.parent}: cannot write {self.path}: {e}") from e
        finally:
            with contextlib.suppress(OSError):
                tmp.unlink(missing_ok=True)

    def _create_in_place(self, data: bytes) -> bool:
        """:meth:`_create` without hard links: create exclusively, then write (removed on an error)."""
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
        except BaseException:
            with contextlib.suppress(OSError):
                self.path.unlink()
            raise
        return True

    def _remove_stale(self) -> None:
        """Removes a stale lock file (one whose owner is gone)."""
        try:
            self.path.unlink(missing_ok=True)
        except OSError as e:
            raise TmoIOError(f"cannot take over the stale lock {self.path}: {e}") from e

    def release(self) -> None:
        """Removes the lock file if this object holds it.

        A lock that cannot be removed (the folder was made read-only) stays; it names this process, which
        will be gone, so the next run takes it over.
        """
        if self.held:
            self.held = False
            owner, _ = self._owner()
            if owner and owner.get("pid") == os.getpid():
                with contextlib.suppress(OSError):
                    self.path.unlink(missing_ok=True)

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()
