"""The native module documents itself at run time: help() and inspect show the same docs as tmo/_core.pyi."""

from __future__ import annotations

import ast
import doctest
import inspect
import pydoc
from pathlib import Path
from typing import Any

import pytest

import tmo
from tmo import _core

STUB = Path(tmo.__file__).parent / "_core.pyi"


def stub_docs() -> dict[str, str]:
    """Every docstring of the stub by qualified name (``"Floor"``, ``"Floor.generate"``, ``"load_floor"``)."""
    tree = ast.parse(STUB.read_text(encoding="utf-8"))
    docs: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef) and (doc := ast.get_docstring(node)):
            docs[node.name] = doc
        if isinstance(node, ast.ClassDef):
            for member in node.body:
                if isinstance(member, ast.FunctionDef) and (doc := ast.get_docstring(member)):
                    docs[f"{node.name}.{member.name}"] = doc
    return docs


def public_names() -> list[str]:
    """The public classes and functions of ``tmo._core`` and the public members of its classes."""
    names: list[str] = []
    for name in _core.__all__:
        obj = getattr(_core, name)
        if inspect.isclass(obj):
            names.append(name)
            names += [f"{name}.{m}" for m in vars(obj) if not m.startswith("_")]
        elif callable(obj):
            names.append(name)
    return names


def runtime(qualname: str) -> Any:
    """The object of ``tmo._core`` named ``qualname`` (a member through its class, as ``help`` sees it)."""
    obj: Any = _core
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def test_public_names_cover_every_kind_of_member() -> None:
    names = set(public_names())
    # a staticmethod, a getter, a method, a class and a module function, so the checks below see each kind
    assert {"Floor.generate", "Floor.chutes", "Floor.endpoints_of", "SimConfig", "evaluate_batch"} <= names
    assert len(names) >= len(_core.__all__) + 21 + 13 + 18 - 1


@pytest.mark.parametrize("qualname", public_names())
def test_every_public_name_has_a_docstring(qualname: str) -> None:
    doc = runtime(qualname).__doc__
    assert doc is not None, f"tmo._core.{qualname} has no docstring"
    assert doc.strip(), f"tmo._core.{qualname} has an empty docstring"


@pytest.mark.parametrize("qualname", public_names())
def test_runtime_docstring_is_the_stubs(qualname: str) -> None:
    docs = stub_docs()
    assert qualname in docs, f"tmo/_core.pyi documents no tmo._core.{qualname}"
    assert inspect.getdoc(runtime(qualname)) == docs[qualname]


def test_every_stub_docstring_is_at_run_time() -> None:
    missing = sorted(name for name in stub_docs() if not inspect.getdoc(runtime(name)))
    assert missing == []


def test_the_module_is_documented() -> None:
    assert inspect.getdoc(_core) == ast.get_docstring(ast.parse(STUB.read_text(encoding="utf-8")))


def test_signatures_name_the_parameters() -> None:
    params = list(inspect.signature(tmo.Floor.generate).parameters)
    assert params == [
        "rows",
        "cols",
        "pitch",
        "name",
        "margin",
        "chute_rows",
        "chute_cols",
        "corner",
        "ws_offset",
        "ws_spacing",
    ]
    assert inspect.signature(tmo.Floor.generate).parameters["pitch"].kind is inspect.Parameter.KEYWORD_ONLY
    assert list(inspect.signature(tmo.SimConfig).parameters)[:2] == ["alpha", "chute_capacity"]
    assert list(inspect.signature(tmo.Problem).parameters)[:3] == ["floor", "n_destinations", "n_agents"]
    repair = inspect.signature(_core.repair_batch)
    assert list(repair.parameters) == ["problem", "thetas", "delta", "n_threads"]


@pytest.mark.parametrize(
    ("qualname", "expected"),
    [
        ("Floor.generate", ["generate(rows, cols, *, pitch=2", "Args:", "ws_spacing: Spacing", "Raises:"]),
        ("Floor", ["Example:", ">>> f = Floor.from_layout("]),
        ("SimConfig", ["SimConfig(*, alpha=8.0", "Args:", "chute_capacity: N_p", "Raises:"]),
        ("Problem.replace", ["Args:", "n_agents: New N_a.", "Returns:"]),
        ("evaluate_batch", ["evaluate_batch(problem, thetas, *, n_sims=5", "Args:", "record_usage: Also"]),
        ("repair_batch", ["Args:", "thetas: ``[B, M]`` int64", "Raises:"]),
    ],
)
def test_help_shows_the_args(qualname: str, expected: list[str]) -> None:
    text = pydoc.render_doc(runtime(qualname), renderer=pydoc.plaintext)
    for part in expected:
        assert part in text, f"help(tmo._core.{qualname}) lacks {part!r}"


def test_the_floor_example_runs() -> None:
    doc = inspect.getdoc(tmo.Floor) or ""
    test = doctest.DocTestParser().get_doctest(doc, {"Floor": tmo.Floor}, "tmo.Floor", None, 0)
    assert len(test.examples) == 3
    failed, attempted = doctest.DocTestRunner().run(test)
    assert (failed, attempted) == (0, 3)
