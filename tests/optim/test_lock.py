"""The run folder's lock (tmo.optim.lock): taken before anything is written, whole or not at all, damaged
locks named and taken over once old, and a folder made read-only mid-run ends in one TmoIOError."""

from __future__ import annotations

import errno
import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import tmo
import tmo.optim.lock
import tmo.optim.session
from tmo.optim.ea import EAConfig, run_ea
from tmo.optim.lock import DAMAGED_GRACE_S, RunLock

CONFIG = EAConfig(lam=4, n_evals=16, n_sims=1, seed=5, n_threads=1)


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, 100)


@pytest.fixture
def holder() -> Iterator[subprocess.Popen[bytes]]:
    """A live process of this host, to name as a lock's owner."""
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        yield proc
    finally:
        proc.kill()
        proc.wait()


def _held_by(folder: Path, pid: int) -> None:
    folder.mkdir(exist_ok=True)
    record = {"pid": pid, "host": socket.gethostname(), "started": "now"}
    (folder / "run.lock").write_text(json.dumps(record))


def test_config_json_is_not_written_while_another_process_holds_the_folder(
    problem: tmo.Problem, tmp_path: Path, holder: subprocess.Popen[bytes]
) -> None:
    run = tmp_path / "run"
    _held_by(run, holder.pid)
    with pytest.raises(tmo.ConfigError, match=f"in use by process {holder.pid}"):
        run_ea(problem, CONFIG, out=run, progress=False)
    # the loser of a race on one folder writes nothing: the winner's config.json is never rewritten
    assert sorted(p.name for p in run.iterdir()) == ["run.lock"]
    assert json.loads((run / "run.lock").read_text())["pid"] == holder.pid


def test_two_runs_started_at_once_on_one_folder(problem: tmo.Problem, tmp_path: Path) -> None:
    run = tmp_path / "run"
    script = (
        "import sys, tmo\nfrom tmo.optim.ea import EAConfig, run_ea\n"
        "p = tmo.Problem(tmo.Floor.small(), 6, 20, 100)\n"
        "run_ea(p, EAConfig(lam=4, n_evals=16, n_sims=1, seed=int(sys.argv[2]), n_threads=1), "
        "out=sys.argv[1], progress=False)\n"
    )
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", script, str(run), str(seed)], stderr=subprocess.PIPE, text=True
        )
        for seed in (1, 2)
    ]
    errors = [p.communicate(timeout=120)[1] for p in procs]
    results = [(p.returncode, err) for p, err in zip(procs, errors, strict=True)]
    won = [seed for seed, (code, _) in zip((1, 2), results, strict=True) if code == 0]
    assert len(won) == 1, results
    lost = next(err for code, err in results if code != 0)
    assert "in use by process" in lost or "already holds a run" in lost, lost
    # the folder is the winner's run, whole
    assert json.loads((run / "config.json").read_text())["seed"] == won[0]
    assert tmo.runs.RunFolder.open(run).load_checkpoint() is not None
    assert not (run / "run.lock").exists()


def test_a_lock_that_cannot_be_written_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = open

    class Full:
        def __init__(self, path: Path, mode: str) -> None:
            self.f = real(path, mode)

        def __enter__(self) -> Full:
            return self

        def __exit__(self, *exc: object) -> None:
            self.f.close()

        def write(self, data: bytes) -> int:
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(tmo.optim.lock, "open", Full, raising=False)
    with pytest.raises(tmo.TmoIOError, match=r"cannot lock .*run\.lock: .*No space left on device"):
        RunLock(tmp_path).acquire()
    assert list(tmp_path.iterdir()) == []
    # on a file system without hard links the lock is made in place, and removed as well when it fails
    monkeypatch.delattr(tmo.optim.lock, "open")
    monkeypatch.setattr(os, "link", lambda *a: (_ for _ in ()).throw(OSError(errno.EPERM, "no links")))
    monkeypatch.setattr(os, "fdopen", lambda fd, mode: (os.close(fd), Full(Path(os.devnull), "wb"))[1])
    with pytest.raises(tmo.TmoIOError, match="No space left on device"):
        RunLock(tmp_path).acquire()
    assert list(tmp_path.iterdir()) == []


def test_without_hard_links_the_lock_is_made_in_place(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(os, "link", lambda *a: (_ for _ in ()).throw(OSError(errno.EPERM, "no links")))
    with RunLock(tmp_path):
        assert json.loads((tmp_path / "run.lock").read_text())["pid"] == os.getpid()
        with pytest.raises(tmo.ConfigError, match=f"in use by process {os.getpid()}"):
            RunLock(tmp_path).acquire()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("content", ["", "{not json", '{"host": "x"}', "[1]"])
def test_an_empty_or_damaged_lock_is_named_then_taken_over_once_old(tmp_path: Path, content: str) -> None:
    lock = tmp_path / "run.lock"
    lock.write_text(content)
    with pytest.raises(tmo.ConfigError) as e:
        RunLock(tmp_path).acquire()
    message = str(e.value)
    assert f"the lock file {lock} is empty or damaged" in message
    assert f"delete {lock}" in message
    assert "process None" not in message
    old = time.time() - DAMAGED_GRACE_S - 5
    os.utime(lock, (old, old))
    with RunLock(tmp_path):
        assert json.loads(lock.read_text())["pid"] == os.getpid()
    assert not lock.exists()


def test_a_lock_of_a_dead_process_is_taken_over_and_one_of_a_live_one_refused(
    tmp_path: Path, holder: subprocess.Popen[bytes]
) -> None:
    _held_by(tmp_path, holder.pid)
    with pytest.raises(tmo.ConfigError, match=f"in use by process {holder.pid} on {socket.gethostname()}"):
        RunLock(tmp_path).acquire()
    holder.kill()
    holder.wait()
    with RunLock(tmp_path):
        assert json.loads((tmp_path / "run.lock").read_text())["pid"] == os.getpid()


def _read_only_after(folder: Path, monkeypatch: pytest.MonkeyPatch, flag: list[bool]) -> None:
    """Every change inside ``folder`` fails as on a read-only file system once ``flag[0]`` is set."""

    def inside(path: Any) -> bool:
        return flag[0] and Path(os.fsdecode(path)).resolve().is_relative_to(folder.resolve())

    def refuse(path: Any) -> None:
        raise OSError(errno.EROFS, "Read-only file system", os.fsdecode(path))

    import builtins

    real_open, real_replace, real_unlink = builtins.open, os.replace, os.unlink
    real_truncate, real_link = os.truncate, os.link

    def ro_open(file: Any, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
        if isinstance(file, (str, bytes, os.PathLike)) and any(c in mode for c in "wax+") and inside(file):
            refuse(file)
        return real_open(file, mode, *args, **kwargs)

    def guarded(real: Any) -> Any:
        def call(src: Any, *args: Any, **kwargs: Any) -> Any:
            if inside(src):
                refuse(src)
            return real(src, *args, **kwargs)

        return call

    monkeypatch.setattr(builtins, "open", ro_open)
    monkeypatch.setattr(os, "replace", guarded(real_replace))
    monkeypatch.setattr(os, "unlink", guarded(real_unlink))
    monkeypatch.setattr(os, "truncate", guarded(real_truncate))
    monkeypatch.setattr(os, "link", guarded(real_link))


def test_a_folder_made_read_only_mid_run_is_one_tmo_io_error(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = tmp_path / "run"
    flag = [False]
    _read_only_after(run, monkeypatch, flag)
    real = tmo.optim.session.evaluate_batch
    calls = []

    def evaluate(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        if len(calls) == 3:  # after the first checkpoints
            flag[0] = True
        return real(*args, **kwargs)

    monkeypatch.setattr(tmo.optim.session, "evaluate_batch", evaluate)
    with pytest.raises(tmo.TmoError) as e:
        run_ea(problem, CONFIG, out=run, progress=False)
    assert isinstance(e.value, tmo.TmoIOError), repr(e.value)
    assert "Read-only file system" in str(e.value)
    assert str(run) in str(e.value)
    # the lock could not be removed: it names this process, which a later run takes over once it is gone
    assert json.loads((run / "run.lock").read_text())["pid"] == os.getpid()
    flag[0] = False
    monkeypatch.undo()
    (run / "run.lock").unlink()
    resumed = run_ea(problem, CONFIG, resume=run, progress=False)
    assert resumed.best == run_ea(problem, CONFIG, out=tmp_path / "full", progress=False).best
