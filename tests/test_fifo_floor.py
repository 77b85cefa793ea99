"""A FIFO as a floor file is refused before it is opened: by the command line and by the core's own reader.

Opening a FIFO to read waits for a writer, forever if none comes, and Ctrl-C does not reach a thread waiting
in ``open``. Every probe runs in a process of its own with a timeout, so that a reader that waits fails the
test instead of hanging it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

FIFO_MESSAGE = "it is a FIFO (named pipe), not a regular file; give a file"


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "floor.json"
    os.mkfifo(path)
    return path


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=60, check=False)


@pytest.mark.parametrize("name", ["floor.json", "floor.map"])
def test_the_cores_reader_refuses_a_fifo(tmp_path: Path, name: str) -> None:
    os.mkfifo(tmp_path / name)
    code = (
        "import sys, tmo\n"
        "try:\n"
        f"    tmo.load_floor({name!r})\n"
        "except tmo.TmoIOError as e:\n"
        "    print(e)\n"
        "    sys.exit(3)\n"
    )
    out = _run([sys.executable, "-c", code], tmp_path)
    assert out.returncode == 3, out.stderr
    assert out.stdout.strip() == f"cannot access {name}: {FIFO_MESSAGE}"


@pytest.mark.parametrize(
    "args",
    [
        ["evaluate", "--floor", "floor.json", "--sims", "1"],
        ["greedy", "--floor", "floor.json", "--out", "m.json", "--no-eval"],
    ],
    ids=["evaluate", "greedy"],
)
def test_floor_option_refuses_a_fifo(fifo: Path, args: list[str]) -> None:
    out = _run([sys.executable, "-m", "tmo", *args], fifo.parent)
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == f"error: cannot read floor floor.json: {FIFO_MESSAGE}"
    assert not (fifo.parent / "m.json").exists()


def test_plot_floor_option_refuses_a_fifo(fifo: Path) -> None:
    run = fifo.parent / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({}))
    out = _run([sys.executable, "-m", "tmo", "plot", "run", "--floor", "floor.json"], fifo.parent)
    assert out.returncode == 2, out.stderr
    assert f"error: cannot read floor floor.json: {FIFO_MESSAGE}" in out.stderr


def test_a_problem_files_fifo_floor_is_refused(fifo: Path) -> None:
    problem = {"floor": "floor.json", "n_destinations": 5, "n_agents": 10, "horizon": 20}
    (fifo.parent / "p.json").write_text(json.dumps(problem))
    out = _run([sys.executable, "-m", "tmo", "evaluate", "--problem", "p.json", "--sims", "1"], fifo.parent)
    assert out.returncode == 2, out.stderr
    assert FIFO_MESSAGE in out.stderr
