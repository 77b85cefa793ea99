"""docs/your-floor.md: every ``$ tmo`` command of the page runs, from its data folder, in order."""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from tests.helpers import REPO

PAGE = REPO / "docs" / "your-floor.md"
DATA = REPO / "docs" / "data" / "walkthrough"


def _commands() -> list[list[str]]:
    return [shlex.split(line[2:])[1:] for line in PAGE.read_text().splitlines() if line.startswith("$ tmo ")]


def test_the_page_shows_commands() -> None:
    names = [c[0] for c in _commands()]
    assert names == ["evaluate", "repair", "optimize", "compare", "replay"]


def test_every_command_of_the_page_runs(tmp_path: Path) -> None:
    work = tmp_path / "walkthrough"
    shutil.copytree(DATA, work)
    for args in _commands():
        out = subprocess.run(
            [sys.executable, "-m", "tmo", *args], cwd=work, capture_output=True, text=True, check=False
        )
        assert out.returncode == 0, (args, out.stderr)
    assert (work / "runs" / "hall" / "best.json").is_file()
    assert (work / "repaired.json").is_file()
    page = (work / "replay.html").read_text()
    assert page.startswith("<!DOCTYPE html>") or "<html" in page[:200]
    assert "http://" not in page
    assert "https://" not in page


def test_todays_mapping_of_the_page_is_outside_the_bounds_and_warned(tmp_path: Path) -> None:
    work = tmp_path / "walkthrough"
    shutil.copytree(DATA, work)
    [evaluate] = [c for c in _commands() if c[:2] == ["evaluate", "current.json"]]
    out = subprocess.run(
        [sys.executable, "-m", "tmo", *evaluate], cwd=work, capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    warning = next(line for line in PAGE.read_text().splitlines() if line.startswith("warning: "))
    assert out.stderr.strip().splitlines() == [warning]
    shown = next(line for line in PAGE.read_text().splitlines() if line.startswith("mapping 0: "))
    assert shown in out.stdout
