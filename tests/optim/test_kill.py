"""kill -9 in the middle of a run, then --resume: the screened EA and factorial move screening end exactly as
an uninterrupted run (the EA's own kill tests are in test_ea.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

import tmo
from tests.golden_runs import TIMING
from tmo.optim import FactorialConfig, ScreenedEAConfig, ScreenedResult, run_factorial, run_screened_ea

REPO = Path(__file__).resolve().parents[2]

# A run slowed down (a pause before every batch; results unchanged) so that it can be killed mid-run; with a
# third argument it resumes the folder instead of creating it.
KILLED_RUN = """
import sys, time
from pathlib import Path
import tmo
from tests.optim.test_kill import CONFIGS, RUNS, problem
real = tmo.optim.session.evaluate_batch
def slow(*args, **kwargs):
    time.sleep(0.1)
    return real(*args, **kwargs)
tmo.optim.session.evaluate_batch = slow
method, folder = sys.argv[1], Path(sys.argv[2])
run = RUNS[method]
if len(sys.argv) > 3:
    run(problem(), CONFIGS[method], resume=folder, progress=False)
else:
    run(problem(), CONFIGS[method], out=folder, progress=False)
"""

CONFIGS = {
    "screened-ea": ScreenedEAConfig(budget=200 * 300, n_start=6, n_sims=3, seed=5),
    "factorial": FactorialConfig(budget=200 * 400, n_moves=8, n_start=6, n_sims=3, rescore=6, seed=5),
}
RUNS: dict[str, Callable[..., ScreenedResult]] = {"screened-ea": run_screened_ea, "factorial": run_factorial}


def problem() -> tmo.Problem:
    """The killed runs' problem: the small floor, 10 robots, T = 200."""
    return tmo.Problem(tmo.Floor.small(), 10, 40, 200, config=tmo.SimConfig.preset("published"))


def _run_and_kill(method: str, run: Path, rows: int, *, resume: bool) -> int:
    """Starts KILLED_RUN, kills it with SIGKILL once history.csv has ``rows`` rows; returns the rows left."""
    args = [sys.executable, "-c", KILLED_RUN, method, str(run), *(["resume"] if resume else [])]
    proc = subprocess.Popen(args, cwd=REPO)
    history = run / "history.csv"
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if history.exists() and len(history.read_text().splitlines()) >= 1 + rows:
                break
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    return len(history.read_text().splitlines()) - 1


@pytest.mark.parametrize("method", sorted(RUNS))
def test_killed_twice_then_resumed_equals_an_uninterrupted_run(method: str, tmp_path: Path) -> None:
    run = tmp_path / "killed"
    first = _run_and_kill(method, run, 2, resume=False)
    second = _run_and_kill(method, run, first + 1, resume=True)
    assert first < second
    resumed = RUNS[method](problem(), CONFIGS[method], resume=run, progress=False)
    full = RUNS[method](problem(), CONFIGS[method], out=tmp_path / "full", progress=False)
    assert resumed.best.theta.tolist() == full.best.theta.tolist()
    assert resumed.best_throughput == full.best_throughput
    strip = [
        [{k: v for k, v in row.items() if k not in TIMING} for row in r.history] for r in (resumed, full)
    ]
    assert strip[0] == strip[1]
    assert len(strip[1]) > second  # the kills came before the end
    for name in ("incumbents.csv", "best.json"):  # history.csv differs in its timing columns
        assert (run / name).read_bytes() == (tmp_path / "full" / name).read_bytes(), name
    assert not list(run.glob("*.tmp"))
