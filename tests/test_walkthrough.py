"""docs/your-floor.md: every ``$ tmo`` command of the page runs, from its data folder, in order.

The page's files are the folder's (each is shown on the page as it is), and every output line the page shows
is a line the command prints: the page is what a user will see, destination codes included.
"""

from __future__ import annotations

import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import REPO

PAGE = REPO / "docs" / "your-floor.md"
DATA = REPO / "docs" / "your-floor"


def _blocks(kind: str) -> list[list[str]]:
    """The lines of each fenced block of the page opened with ```kind."""
    blocks: list[tuple[str, list[str]]] = []
    inside: list[str] | None = None
    for line in PAGE.read_text().splitlines():
        if inside is None and line.startswith("```"):
            inside = []
            blocks.append((line[3:], inside))
        elif inside is not None and line == "```":
            inside = None
        elif inside is not None:
            inside.append(line)
    return [lines for k, lines in blocks if k == kind]


def _console() -> list[tuple[list[str], list[str]]]:
    """Each console block's command (after ``tmo``) and the output lines the page shows for it."""
    out = []
    for block in _blocks("console"):
        assert block[0].startswith("$ tmo "), block
        out.append((shlex.split(block[0][2:])[1:], block[1:]))
    return out


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tmo", *args], cwd=cwd, capture_output=True, text=True, check=False
    )


@pytest.fixture
def work(tmp_path: Path) -> Path:
    folder = tmp_path / "walkthrough"
    shutil.copytree(DATA, folder)
    return folder


def test_the_page_shows_commands() -> None:
    names = [args[0] for args, _ in _console()]
    assert names == ["evaluate", "repair", "optimize", "compare", "replay"]


def test_the_page_shows_the_folders_files() -> None:
    shown = ["\n".join(b) + "\n" for b in _blocks("") + _blocks("json")]
    for name in ("hall.map", "volumes.csv", "current.json", "problem.json"):
        assert (DATA / name).read_text() in shown, name


def test_the_walkthrough_names_destinations_by_code() -> None:
    assert (DATA / "volumes.csv").read_text().splitlines()[1:] == ["LON,50", "MAN,30", "LDS,15", "REC,5"]
    assert '"REC": [95, 99]' in (DATA / "current.json").read_text()


def test_every_command_of_the_page_runs_and_prints_what_it_shows(work: Path) -> None:
    for args, shown in _console():
        out = _run(args, work)
        assert out.returncode == 0, (args, out.stderr)
        printed = out.stdout.splitlines() + out.stderr.splitlines()
        missing = [line for line in shown if line not in printed]
        assert not missing, (args, missing, printed)
    order = (work / "runs" / "hall" / "work_order.csv").read_text().splitlines()
    best = (work / "runs" / "hall" / "best.json").read_text()
    [csv_block] = [b for b in _blocks("") if b and b[0].startswith("step,")]
    assert csv_block[:2] == order[:2]
    assert best in ["\n".join(b) + "\n" for b in _blocks("json")]
    assert '"destination_codes": {"0": "LON"' in best
    assert (work / "repaired.json").is_file()
    page = (work / "replay.html").read_text()
    assert page.startswith("<!DOCTYPE html>") or "<html" in page[:200]
    assert "http://" not in page
    assert "https://" not in page
    assert '"label":"destination LON (50.0% of volume)"' in page
    assert '"label":"recirculation (destination REC)"' in page


def test_todays_mapping_of_the_page_is_outside_the_bounds_and_warned(work: Path) -> None:
    [(evaluate, shown)] = [(a, s) for a, s in _console() if a[:2] == ["evaluate", "current.json"]]
    out = _run(evaluate, work)
    assert out.returncode == 0, out.stderr
    [warning] = [line for line in shown if line.startswith("warning: ")]
    assert "destination REC (recirculation) has 2 chutes" in warning
    assert out.stderr.strip().splitlines() == [warning]
    assert next(line for line in shown if line.startswith("mapping 0: ")) in out.stdout


def test_the_same_volumes_by_index_give_the_same_numbers(work: Path) -> None:
    [(evaluate, shown)] = [(a, s) for a, s in _console() if a[0] == "evaluate"]
    (work / "volumes.csv").write_text("destination,volume\n0,50\n1,30\n2,15\n3,5\n")
    (work / "current.json").write_text('{"0": [35, 37], "1": [39], "2": [97], "3": [95, 99]}')
    out = _run(evaluate, work)
    assert out.returncode == 0, out.stderr
    assert next(line for line in shown if line.startswith("mapping 0: ")) in out.stdout.splitlines()
    assert "destination 3 (recirculation) has 2 chutes" in out.stderr
