"""What the documentation cites exists: repository paths on disk, tmo's Python names importable.

The parser is deliberately simple. Each document is cut into tokens at whitespace and at the punctuation
``( ) [ ] , ; | ' " ` =``, and trailing ``. , : ; ! ?`` are dropped. A token is

- a **repository path** when it starts with one of :data:`ROOTS` (``tmo/optim/folder.py``,
  ``tests/optim/test_ea.py::test_resume``, ``docs/img/``); a pytest node id or ``:line`` suffix is cut off,
  and the path must exist under the repository root;
- a **Python name** when it is dotted and starts with ``tmo.`` (``tmo.optim.run_ea``, the name in
  ``:func:`tmo.evaluate_batch```) or with a public class of ``tmo`` (``ScreenedEAConfig.budget_of``); the
  longest importable module prefix is imported and the rest resolved with ``getattr`` (a dataclass field
  counts as an attribute of its class).

Markdown link targets (``[text](formats.md#problem-files)``) are paths relative to the document. Tokens that
hold a placeholder (``<``, ``>``, ``{``, ``}``, ``*``, ``$``, ``...``) are skipped, as are run-folder outputs
(``runs/...``, not a root) and URLs.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from pathlib import Path

import pytest

import tmo

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted(
    [
        *(ROOT / "docs").glob("*.md"),
        ROOT / "README.md",
        ROOT / "CONTRIBUTING.md",
        ROOT / "maps" / "README.md",
        ROOT / "benches" / "README.md",
        ROOT / "experiments" / "README.md",
    ]
)
ROOTS = ("tmo/", "tests/", "docs/", "benches/", "maps/", "experiments/", "rust/", ".ci/")

_SPLIT = re.compile(r"[\s()\[\],;|'\"`=]+")
_LINK = re.compile(r"\]\(([^)\s]+)\)")
_PLACEHOLDER = ("<", ">", "{", "}", "*", "$", "...", "\u2026")
_NAME = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+")
_CLASSES = {n for n in tmo.__all__ if n[0].isupper()}  # Mapping, Problem, ScreenedEAConfig, ...


def _tokens(text: str) -> list[str]:
    return [t.rstrip(".,:;!?") for t in _SPLIT.split(text) if t and not any(p in t for p in _PLACEHOLDER)]


def paths_cited(doc: Path, root: Path = ROOT) -> set[Path]:
    """The paths the document cites: repository paths under ``root``, link targets beside the document."""
    text = doc.read_text(encoding="utf-8")
    found = {root / t.split("::")[0].split(":")[0] for t in _tokens(text) if t.startswith(ROOTS)}
    for target in _LINK.findall(text):
        target = target.split("#")[0]
        if target and "://" not in target and not target.startswith("mailto:"):
            found.add(doc.parent / target)
    return found


def names_cited(doc: Path) -> set[str]:
    """The dotted names of tmo the document cites: ``tmo.x.y``, or ``X.y`` with ``X`` a class of tmo."""
    names = set()
    for t in _tokens(doc.read_text(encoding="utf-8")):
        t = t.removeprefix(":")  # the rest of a role such as :func:
        if _NAME.fullmatch(t) and (t.startswith("tmo.") or t.split(".")[0] in _CLASSES):
            names.add(t if t.startswith("tmo.") else f"tmo.{t}")
    return names


def resolves(name: str) -> bool:
    """Whether ``name`` (``tmo.a.b.C.d``) is an importable module plus a chain of attributes."""
    parts = name.split(".")
    obj: object = None
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        rest = parts[i:]
        break
    else:
        return False
    for attr in rest:
        if hasattr(obj, attr):
            obj = getattr(obj, attr)
        elif isinstance(obj, type) and dataclasses.is_dataclass(obj) and attr in obj.__dataclass_fields__:
            return attr == rest[-1]
        else:
            return False
    return True


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_cited_paths_exist(doc: Path) -> None:
    missing = sorted(str(p.resolve().relative_to(ROOT)) for p in paths_cited(doc) if not p.exists())
    assert not missing, f"{doc.relative_to(ROOT)} cites paths that do not exist: {missing}"


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_cited_names_resolve(doc: Path) -> None:
    missing = sorted(n for n in names_cited(doc) if not resolves(n))
    assert not missing, f"{doc.relative_to(ROOT)} cites names that tmo does not have: {missing}"


def test_the_parser_finds_what_a_document_cites(tmp_path: Path) -> None:
    doc = tmp_path / "doc.md"
    doc.write_text(
        "See `tmo/optim/folder.py`, ``:func:`tmo.evaluate_batch` ``, `ScreenedEAConfig.budget_of(...)`,\n"
        "[the formats](formats.md#problem-files), `tests/optim/test_ea.py::test_x` and `runs/<name>/` or\n"
        "`tmo optimize --out runs/setup1` (an output) and `~/.config/fish/completions/tmo.fish`.\n",
        encoding="utf-8",
    )
    assert names_cited(doc) == {"tmo.evaluate_batch", "tmo.ScreenedEAConfig.budget_of"}
    assert paths_cited(doc, root=tmp_path) == {
        tmp_path / "tmo/optim/folder.py",
        tmp_path / "formats.md",
        tmp_path / "tests/optim/test_ea.py",
    }
    assert resolves("tmo.ScreenedEAConfig.budget_of")
    assert resolves("tmo.Problem.setup")
    assert resolves("tmo.runs.RunFolder")
    assert not resolves("tmo.ScreenedEAConfig.EARLIER")
    assert not resolves("tmo.optim.make_children")


def test_model_names_every_core_module() -> None:
    """docs/model.md's table of where each part lives names every module of rust/tmo-core/src/."""
    table = (ROOT / "docs" / "model.md").read_text(encoding="utf-8").split("## 9. Where each part lives")[1]
    modules = sorted(p.name for p in (ROOT / "rust" / "tmo-core" / "src").glob("*.rs") if p.name != "lib.rs")
    missing = [m for m in modules if f"`{m}`" not in table]
    assert not missing, f"docs/model.md section 9 does not place {missing}"


def test_cli_docstring_names_every_command_module() -> None:
    """The docstring of tmo.cli names each of its modules."""
    import tmo.cli

    modules = sorted(p.stem for p in (ROOT / "tmo" / "cli").glob("*.py") if not p.stem.startswith("__"))
    doc = tmo.cli.__doc__ or ""
    missing = [m for m in modules if f":mod:`tmo.cli.{m}`" not in doc]
    assert not missing, f"tmo/cli/__init__.py's docstring does not name {missing}"
