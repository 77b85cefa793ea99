"""Missing extras: every command that needs one says which, in one line, before it runs anything.

Each command runs in a subprocess whose ``sitecustomize`` (on ``PYTHONPATH``) puts a finder first on the
meta path that refuses the hidden modules, as a Python without the extra does.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import REPO
from tmo.cli.common import ProblemChoice
from tmo.extras import MissingExtraError, installed, require, require_all
from tmo.mapping import min_dist

HIDER = """
import os
import sys

_HIDDEN = set(filter(None, os.environ.get("TMO_TEST_HIDE", "").split(",")))


class _Hide:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in _HIDDEN:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, _Hide())
"""


def _run(args: list[str], hidden: tuple[str, ...], cwd: Path) -> subprocess.CompletedProcess[str]:
    site = cwd.parent / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(HIDER)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(REPO)])
    env["TMO_TEST_HIDE"] = ",".join(hidden)
    return subprocess.run(
        [sys.executable, "-m", "tmo", *args], cwd=cwd, env=env, capture_output=True, text=True, check=False
    )


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with two mappings of the small floor and a finished run folder (``run``)."""
    folder = tmp_path_factory.mktemp("extras") / "work"
    folder.mkdir()
    problem = ProblemChoice().build()
    min_dist(problem).save(folder / "a.json")
    min_dist(problem).save(folder / "b.json")
    args = ["optimize", "--method", "ea", "--evals", "20", "--lam", "10", "--sims", "1", "--horizon", "30",
            "--out", "run", "--no-progress"]  # fmt: skip
    out = _run(args, (), folder)
    assert out.returncode == 0, out.stderr
    return folder


#: (command, hidden modules, the extra the message names, files the command would write).
CASES = [
    (["plot", "run", "--out", "pics"], ("matplotlib",), "viz", ["pics"]),
    (["floors", "--plot", "sortation_small", "--out", "f.png"], ("matplotlib",), "viz", ["f.png"]),
    (["compare", "a.json", "b.json", "--plot", "c.png"], ("matplotlib",), "viz", ["c.png"]),
    (["tradeoff", "--from", "a.json", "--plot", "t.png"], ("matplotlib",), "viz", ["t.png", "runs"]),
    (["replay", "a.json", "--gif", "--out", "r.gif"], ("PIL",), "viz", ["r.gif"]),
    (["replay", "a.json", "--gif", "--out", "r.gif"], ("matplotlib",), "viz", ["r.gif"]),
    (["study", "--budget", "tiny", "--setups", "small", "--out", "s"], ("matplotlib",), "study", ["s"]),
    (["study", "--budget", "tiny", "--setups", "small", "--out", "s"], ("scipy",), "study", ["s"]),
    (["study", "--budget", "tiny", "--setups", "small", "--out", "s"], ("ribs",), "study", ["s"]),
    (["study", "--budget", "tiny", "--setups", "small", "--out", "s"], ("pulp",), "study", ["s"]),
    (["optimize", "--from", "a.json"], ("scipy",), "ops", ["runs"]),
    (["optimize", "--from", "a.json", "--max-changes", "3"], ("scipy",), "ops", ["runs"]),
    (["compare", "a.json", "b.json"], ("scipy",), "ops", []),
    (["tradeoff", "--from", "a.json"], ("scipy",), "ops", ["runs"]),
    (["optimize", "--method", "map-elites"], ("ribs",), "qd", ["runs"]),
    (["repair", "a.json", "--method", "milp", "--out", "m.json"], ("pulp",), "milp", ["m.json"]),
    (["optimize", "--scheduler", "tcp://127.0.0.1:9"], ("distributed", "dask"), "distributed", ["runs"]),
]


@pytest.mark.parametrize(("args", "hidden", "extra", "outputs"), CASES, ids=lambda x: str(x))
def test_a_missing_extra_is_one_line_before_any_work(
    work: Path, args: list[str], hidden: tuple[str, ...], extra: str, outputs: list[str]
) -> None:
    before = sorted(p.name for p in work.iterdir())
    out = _run(args, hidden, work)
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith("error: "), lines
    assert f"pip install 'tmo[{extra}]'" in lines[0]
    assert "Traceback" not in out.stderr
    assert sorted(p.name for p in work.iterdir()) == before
    for name in outputs:
        assert not (work / name).exists()


def test_map_elites_without_matplotlib_skips_its_picture_in_one_line(work: Path) -> None:
    args = ["optimize", "--method", "map-elites", "--evals", "30", "--lam", "10", "--sims", "1",
            "--horizon", "30", "--dims", "4", "4", "--out", "me", "--no-progress"]  # fmt: skip
    out = _run(args, ("matplotlib", "pulp", "dask", "distributed"), work)  # tmo[qd] alone (ribs brings scipy)
    assert out.returncode == 0, out.stderr
    notes = [line for line in out.stderr.splitlines() if "archive.png" in line]
    assert len(notes) == 1, out.stderr
    assert "pip install 'tmo[viz]'" in notes[0]
    assert (work / "me" / "archive.csv").is_file()
    assert (work / "me" / "best.json").is_file()
    assert not (work / "me" / "archive.png").exists()


def test_require_treats_a_blocked_module_as_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "scipy", None)
    assert not installed("scipy")
    with pytest.raises(MissingExtraError, match=r"pip install 'tmo\[ops\]'"):
        require("scipy", "a test")
    with pytest.raises(MissingExtraError, match=r"a test needs scipy.*pip install 'tmo\[study\]'"):
        require_all(("numpy", "scipy"), "a test", extra="study")


def test_require_accepts_an_installed_module() -> None:
    assert installed("numpy")
    require("numpy", "a test")
    require_all(("numpy", "click"), "a test")
    assert not installed("tmo_no_such_module")
