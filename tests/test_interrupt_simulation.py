"""Ctrl-C inside one long simulation: it stops there, not at the simulation's end.

The simulations here are of setup 1 at the largest horizon (16,777,214 steps, hours on one core): a process
interrupted in one that ended only with the simulation would run past the tests' 30 s wait.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import tmo

#: The largest horizon the core takes (priority keys hold the step in 24 bits).
LONGEST = 2**24 - 2

CHILD = f"""
import tmo
problem = tmo.Problem.setup(1).replace(horizon={LONGEST})
mapping = tmo.mapping.min_dist(problem)
print("simulating", flush=True)
tmo.evaluate_batch([mapping], n_sims=1, n_threads=1)
print("finished", flush=True)
"""


def _interrupted(cmd: list[str], cwd: Path, ready: str) -> subprocess.CompletedProcess[str]:
    """Runs ``cmd``, sends SIGINT once it printed ``ready`` (and a moment more), returns how it ended."""
    env = os.environ | {"PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        seen = []
        for line in proc.stdout:
            seen.append(line)
            if ready in line:
                break
        assert any(ready in line for line in seen), (seen, proc.stderr.read() if proc.stderr else "")
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=1.0)  # the call is in the core by then
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(cmd, proc.returncode, "".join(seen) + out, err)


def test_keyboard_interrupt_stops_one_long_simulation(tmp_path: Path) -> None:
    assert tmo.Problem.setup(1).replace(horizon=LONGEST).horizon == LONGEST
    done = _interrupted([sys.executable, "-c", CHILD], tmp_path, "simulating")
    assert "KeyboardInterrupt" in done.stderr, done.stderr
    assert "finished" not in done.stdout
    assert done.returncode != 0


def test_the_command_line_exits_130_inside_one_long_simulation(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "tmo", "evaluate", "--setup", "1", "--horizon", str(LONGEST), "--sims", "1",
           "--threads", "1"]  # fmt: skip
    done = _interrupted(cmd, tmp_path, "evaluating")
    assert done.returncode == 130, done.stderr
    assert "interrupted" in done.stderr
    assert "Traceback" not in done.stderr
