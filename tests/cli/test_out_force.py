"""No command writes over one of its inputs, or over a file tmo did not write, without ``--force``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

import tmo
from tmo.cli.main import cli

#: A short tradeoff (the old code ran it before it wrote over its --plot).
TRADEOFF = ("tradeoff", "--from", "in.json", "--horizon", "30", "--changes", "0", "--evals", "4",
            "--sims", "1", "--rescore-sims", "2", "--no-progress")  # fmt: skip
#: A problem file of the small floor (the floor bundled, so the file is the only input).
PROBLEM = {"floor": {"bundled": "sortation_small"}, "n_destinations": 13, "n_agents": 20, "horizon": 30}


def _tmo(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args))


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder with a mapping, a problem file and a volumes CSV of the small floor; the working directory."""
    monkeypatch.chdir(tmp_path)
    problem = tmo.Problem(tmo.Floor.small(), 13, 20, 30)
    tmo.mapping.random_valid(problem, seed=1).save(tmp_path / "in.json")
    (tmp_path / "p.json").write_text(json.dumps(PROBLEM))
    (tmp_path / "v.csv").write_text("destination,volume\n" + "".join(f"{d},{d + 1}\n" for d in range(13)))
    (tmp_path / "mine.txt").write_text("not tmo's\n")
    return tmp_path


def _refused(out: Result, *needles: str) -> None:
    assert out.exit_code == 2, out.output
    assert out.exception is None or isinstance(out.exception, SystemExit), out.exception
    assert "--force" in out.output, out.output
    for needle in needles:
        assert needle in out.output, out.output


INPUT_PROBES = {
    "replay-mapping": (("replay", "in.json", "--horizon", "20", "--out", "in.json"), "in.json", "MAPPING"),
    "greedy-problem": (
        ("greedy", "--problem", "p.json", "--no-eval", "--out", "p.json"),
        "p.json",
        "--problem",
    ),
    "greedy-weights": (("greedy", "--weights", "v.csv", "--no-eval", "--out", "v.csv"), "v.csv", "--weights"),
    "dot-slash": (("greedy", "--weights", "./v.csv", "--no-eval", "--out", "v.csv"), "v.csv", "--weights"),
    "repair": (("repair", "in.json", "--horizon", "30", "--out", "./in.json"), "in.json", "MAPPING"),
    "compare-plot": (
        ("compare", "in.json", "in.json", "--sims", "2", "--plot", "in.json"),
        "in.json",
        "MAPPINGS",
    ),
    "tradeoff-plot": ((*TRADEOFF, "--plot", "in.json"), "in.json", "--from"),
    "replay-problem": (("replay", "--problem", "p.json", "--out", "p.json"), "p.json", "--problem"),
}


@pytest.mark.parametrize("probe", INPUT_PROBES.values(), ids=INPUT_PROBES.keys())
def test_an_input_is_not_overwritten_without_force(
    work: Path, probe: tuple[tuple[str, ...], str, str]
) -> None:
    args, victim, named = probe
    before = (work / victim).read_bytes()
    _refused(_tmo(*args), "this command's input", named)
    assert (work / victim).read_bytes() == before


def test_a_link_to_an_input_is_the_input(work: Path) -> None:
    os.symlink("in.json", work / "link.json")
    os.link(work / "in.json", work / "hard.json")
    before = (work / "in.json").read_bytes()
    for name in ("link.json", "hard.json"):
        _refused(_tmo("repair", "in.json", "--horizon", "30", "--out", name), "this command's input")
    assert (work / "in.json").read_bytes() == before


EXISTING_PROBES = {
    "greedy": ("greedy", "--no-eval", "--out", "mine.txt"),
    "repair": ("repair", "in.json", "--horizon", "30", "--out", "mine.txt"),
    "replay": ("replay", "--horizon", "20", "--out", "mine.txt"),
    "replay-gif": ("replay", "--horizon", "20", "--gif", "--out", "mine.txt"),
    "floors-plot": ("floors", "--plot", "sortation_small", "--out", "mine.txt"),
    "compare-plot": ("compare", "in.json", "in.json", "--sims", "2", "--plot", "mine.txt"),
    "tradeoff-plot": (*TRADEOFF, "--plot", "mine.txt"),
}


@pytest.mark.parametrize("args", EXISTING_PROBES.values(), ids=EXISTING_PROBES.keys())
def test_an_existing_file_is_not_replaced_without_force(work: Path, args: tuple[str, ...]) -> None:
    _refused(_tmo(*args), "mine.txt already exists")
    assert (work / "mine.txt").read_text() == "not tmo's\n"


def test_force_replaces_an_existing_file_and_an_input(work: Path) -> None:
    out = _tmo("greedy", "--no-eval", "--out", "mine.txt", "--force")
    assert out.exit_code == 0, out.output
    assert json.loads((work / "mine.txt").read_text())  # the mapping, as JSON
    out = _tmo("repair", "in.json", "--horizon", "30", "--out", "in.json", "--force")
    assert out.exit_code == 0, out.output


def test_the_default_replay_page_is_not_replaced_without_force(work: Path) -> None:
    (work / "replay.html").write_text("mine")
    _refused(_tmo("replay", "--horizon", "20"), "replay.html already exists")
    assert (work / "replay.html").read_text() == "mine"


def test_planviz_files_are_not_replaced_without_force(work: Path) -> None:
    (work / "pv").mkdir()
    (work / "pv" / "run.map").write_text("mine")
    _refused(
        _tmo("replay", "--horizon", "20", "--out", "r.html", "--planviz", "pv"), "run.map already exists"
    )
    assert (work / "pv" / "run.map").read_text() == "mine"
    assert not (work / "r.html").exists()  # refused before anything was written


def test_a_fifo_is_never_an_output(work: Path) -> None:
    os.mkfifo(work / "pipe")
    for extra in ((), ("--force",)):  # in a process of its own: opening a FIFO to write waits for a reader
        cmd = [sys.executable, "-m", "tmo", "greedy", "--no-eval", "--out", "pipe", *extra]
        out = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=60, check=False)
        assert out.returncode == 2, out.stderr
        assert "is a FIFO (named pipe), not a regular file" in out.stderr


def test_floors_write_replaces_its_own_floor_files_only(work: Path) -> None:
    assert _tmo("floors", "--write", "maps").exit_code == 0
    out = _tmo("floors", "--write", "maps")  # the files it wrote: replaced
    assert out.exit_code == 0, out.output
    (work / "maps" / "sortation_small.json").write_text("my notes")
    _refused(_tmo("floors", "--write", "maps"), "sortation_small.json already exists")
    assert (work / "maps" / "sortation_small.json").read_text() == "my notes"
    assert _tmo("floors", "--write", "maps", "--force").exit_code == 0
    assert tmo.load_floor(work / "maps" / "sortation_small.json").layout == tmo.Floor.small().layout


def test_study_refuses_a_page_it_did_not_write(work: Path) -> None:
    pytest.importorskip("ribs")
    pytest.importorskip("pulp")
    (work / "d").mkdir()
    (work / "d" / "results.md").write_text("# my results\n")
    _refused(
        _tmo("study", "--budget", "tiny", "--setups", "small", "--out", "s", "--docs", "d"), "results.md"
    )
    assert (work / "d" / "results.md").read_text() == "# my results\n"
    assert not (work / "s").exists()


def test_plot_replaces_the_pictures_of_its_run_folder_only(work: Path) -> None:
    out = _tmo("optimize", "--method", "ea", "--evals", "20", "--lam", "5", "--sims", "1", "--horizon", "30",
               "--no-progress", "--out", "run")  # fmt: skip
    assert out.exit_code == 0, out.output
    for _ in range(2):  # the run's own pictures, drawn again
        out = _tmo("plot", "run")
        assert out.exit_code == 0, out.output
    (work / "pics").mkdir()
    (work / "pics" / "progress.png").write_text("mine")
    _refused(_tmo("plot", "run", "--out", "pics"), "progress.png already exists")
    assert (work / "pics" / "progress.png").read_text() == "mine"
    assert _tmo("plot", "run", "--out", "pics", "--force").exit_code == 0
    assert (work / "pics" / "progress.png").read_bytes().startswith(b"\x89PNG")
