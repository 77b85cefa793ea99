"""Every research script in experiments/ imports, runs nothing on import, and answers ``--help``.

Each script is run in a fresh interpreter (this one's, i.e. the project's environment) from the repository
root, as experiments/README.md says to run them: first imported as a module, which must print nothing (its
work sits behind ``if __name__ == "__main__":``), then run as ``python experiments/NAME.py --help``, which
must exit 0 with argparse's usage text. The scripts are also read with :mod:`ast`: they use tmo's public
names only (no ``_private`` name of a tmo module).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted((ROOT / "experiments").glob("*.py"))


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=300, check=False
    )


def test_there_are_scripts() -> None:
    assert len(SCRIPTS) >= 5, SCRIPTS


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_script_imports_quietly_and_answers_help(script: Path) -> None:
    probe = f"import sys; sys.path.insert(0, 'experiments'); import {script.stem}"
    imported = _run("-c", probe)
    assert imported.returncode == 0, f"importing {script.name} failed:\n{imported.stderr}"
    assert imported.stdout == "", f"importing {script.name} ran something:\n{imported.stdout}"
    helped = _run(str(script.relative_to(ROOT)), "--help")
    assert helped.returncode == 0, f"{script.name} --help failed:\n{helped.stderr}"
    assert helped.stdout.startswith("usage:"), helped.stdout


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_script_has_a_guarded_main_and_public_imports(script: Path) -> None:
    tree = ast.parse(script.read_text(encoding="utf-8"))
    guards = [
        node
        for node in tree.body
        if isinstance(node, ast.If)
        and isinstance(node.test, ast.Compare)
        and ast.unparse(node.test) in ("__name__ == '__main__'", '__name__ == "__main__"')
    ]
    assert guards, f'{script.name} has no `if __name__ == "__main__":`'
    assert any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body), script.name
    private = [
        f"line {node.lineno}: {ast.unparse(node)}"
        for node in ast.walk(tree)
        if (
            isinstance(node, ast.ImportFrom)
            and (node.module or "").split(".")[0] == "tmo"
            and any(a.name.startswith("_") or "._" in (node.module or "") for a in node.names)
        )
        or (
            isinstance(node, ast.Attribute)
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
            and ast.unparse(node).startswith("tmo.")
        )
    ]
    assert not private, f"{script.name} uses tmo's private names: " + "; ".join(private)
