"""Every import in tmo/ runs down the layers of CONTRIBUTING.md, and no two subpackages import each other.

Each module of ``tmo/`` is parsed with :mod:`ast` (its module-level imports, and those inside functions and
``TYPE_CHECKING`` blocks alike) and placed in its layer by :data:`LAYERS`, the one table of the layers, which
CONTRIBUTING.md shows too. An import of a module of a higher layer fails the test, and so does a cycle between
the package's units (a subpackage such as ``tmo.optim``, or a top-level module such as ``tmo.evaluate``), even
within one layer.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

from tests.helpers import REPO

#: The layers, bottom first: a module may import its own layer and the ones below, never one above. A module
#: belongs to the entry with the longest matching prefix; ``tmo`` alone is the package's ``__init__`` (the
#: public API); a ``__main__`` module is what ``python -m`` runs, imported by nothing: the top layer.
BASE = ("tmo._core", "tmo._pickle", "tmo.errors", "tmo.atomic", "tmo.textfile", "tmo.extras", "tmo.floors",
        "tmo.stats", "tmo.summary")  # fmt: skip
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("base", BASE),
    ("problem", ("tmo.problem",)),
    ("mapping", ("tmo.mapping",)),
    ("evaluate", ("tmo.parallel", "tmo.evaluate", "tmo.compare")),
    ("runs", ("tmo.runs",)),
    ("viz", ("tmo.viz",)),
    ("optim", ("tmo.optim",)),
    ("operations", ("tmo.operations",)),
    ("api", ("tmo",)),
    ("study", ("tmo.study",)),
    ("cli", ("tmo.cli",)),
    ("entry", ("__main__",)),
)
LEVEL = {name: k for k, (name, _) in enumerate(LAYERS)}


def layer_of(module: str) -> str | None:
    """The layer of a module by :data:`LAYERS` (None: in no layer)."""
    if module.rpartition(".")[2] == "__main__":
        return "entry"
    best: tuple[int, str] | None = None
    for name, prefixes in LAYERS:
        for prefix in prefixes:
            hit = module == prefix or (prefix != "tmo" and module.startswith(prefix + "."))
            if hit and (best is None or len(prefix) > best[0]):
                best = (len(prefix), name)
    return None if best is None else best[1]


def unit_of(module: str) -> str:
    """The unit of a module: ``tmo.optim.ea`` -> ``tmo.optim``; the package itself is ``tmo``; a ``__main__``
    module is a unit of its own (an entry point, not part of the package it runs)."""
    if module.rpartition(".")[2] == "__main__":
        return module
    return ".".join(module.split(".")[:2])


def modules(root: Path) -> dict[str, Path]:
    """Every module of the package at ``root`` by dotted name (``tmo/optim/__init__.py`` is ``tmo.optim``)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    out["tmo._core"] = root / "_core.pyi"  # the native module: its stub imports nothing of tmo
    return out


def imports(module: str, source: str, known: Iterable[str]) -> set[str]:
    """The modules of tmo that ``source`` (the text of ``module``) imports, anywhere in the file.

    ``from tmo.x import y`` names the module ``tmo.x.y`` when there is one, else ``tmo.x``; relative imports
    are resolved against ``module``'s package.
    """
    names = set(known)
    package = module if module in names and _is_package(module, names) else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*parent, base] if base else parent)
            for alias in node.names:
                full = f"{base}.{alias.name}"
                found.add(full if full in names else base)
    return {_known(name, names) for name in found if name == "tmo" or name.startswith("tmo.")} - {module}


def _is_package(module: str, names: set[str]) -> bool:
    return any(other.startswith(module + ".") for other in names)


def _known(name: str, names: set[str]) -> str:
    """``name`` cut to its longest prefix that is a module of tmo (``tmo.optim.ea.run_ea``: its module)."""
    while name not in names and "." in name:
        name = name.rpartition(".")[0]
    return name


def violations(graph: Mapping[str, set[str]]) -> list[str]:
    """Every import of ``graph`` (module -> modules it imports) that runs up, or leaves the layer table."""
    out = []
    for module, targets in sorted(graph.items()):
        here = layer_of(module)
        if here is None:
            out.append(f"{module} is in no layer: add it to LAYERS here and to CONTRIBUTING.md")
            continue
        for target in sorted(targets):
            there = layer_of(target)
            if there is not None and LEVEL[there] > LEVEL[here]:
                out.append(f"{module} ({here}) imports {target} ({there}), a higher layer")
    return out


def unit_cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The cycles between units (strongly connected components of two or more units), each sorted."""
    edges: dict[str, set[str]] = {}
    for module, targets in graph.items():
        a = unit_of(module)
        edges.setdefault(a, set()).update(unit_of(t) for t in targets if unit_of(t) != a)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return sorted(found)


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    mods = modules(REPO / "tmo")
    return {name: imports(name, path.read_text(), mods) for name, path in mods.items()}


def test_every_import_runs_down(graph: dict[str, set[str]]) -> None:
    assert violations(graph) == []


def test_no_two_subpackages_import_each_other(graph: dict[str, set[str]]) -> None:
    assert unit_cycles(graph) == []


def test_the_checks_see_an_upward_import_and_a_cycle() -> None:
    known = ["tmo", "tmo.errors", "tmo.evaluate", "tmo.viz", "tmo.viz.colors", "tmo.viz.plots", "tmo.optim"]
    source = "import numpy\ndef f():\n    from tmo.viz.plots import draw\n    import tmo.optim\n"
    assert imports("tmo.evaluate", source, known) == {"tmo.viz.plots", "tmo.optim"}
    relative = "from . import colors\nfrom .. import errors\n"
    assert imports("tmo.viz.plots", relative, known) == {"tmo.viz.colors", "tmo.errors"}
    assert violations({"tmo.evaluate": {"tmo.viz.plots", "tmo.errors"}}) == [
        "tmo.evaluate (evaluate) imports tmo.viz.plots (viz), a higher layer"
    ]
    assert violations({"tmo.nowhere": set()})[0].startswith("tmo.nowhere is in no layer")
    assert unit_cycles({"tmo.evaluate": {"tmo.parallel"}, "tmo.parallel": {"tmo.evaluate"}}) == [
        ["tmo.evaluate", "tmo.parallel"]
    ]
    assert unit_cycles({"tmo.optim.ea": {"tmo.optim.session"}, "tmo.optim.session": {"tmo.optim.ea"}}) == []
    assert unit_cycles({"tmo.study.__main__": {"tmo.cli.study"}, "tmo.cli.study": {"tmo.study"}}) == []
    assert layer_of("tmo") == "api"
    assert layer_of("tmo.study.__main__") == "entry"
    assert layer_of("tmo.problem.record") == "problem"
    assert layer_of("tmo.problemx") is None


def test_contributing_shows_the_same_table() -> None:
    section = (REPO / "CONTRIBUTING.md").read_text().split("### The layers", 1)[1].split("\n#", 1)[0]
    rows = [line.strip("|").split("|") for line in section.splitlines() if line.startswith("| ")]
    shown = {cells[0].strip(): tuple(re.findall(r"`([\w.]+)`", cells[1])) for cells in rows[1:]}
    assert list(shown) == [name for name, _ in reversed(LAYERS)]  # the table shows the top first
    assert shown == dict(LAYERS)
