"""The examples of docs/mapping.md and of the mapping modules' docstrings run and print what they show."""

from __future__ import annotations

import doctest
import importlib

import pytest

from tests.helpers import REPO


def _run(test: doctest.DocTest) -> None:
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    assert runner.failures == 0, f"{runner.failures} example(s) of {test.name} failed (output above)"


def test_mapping_doc_examples() -> None:
    text = (REPO / "docs" / "mapping.md").read_text()
    # fences end an example's expected output
    text = "\n".join("" if line.startswith("```") else line for line in text.split("\n"))
    test = doctest.DocTestParser().get_doctest(text, {}, "docs/mapping.md", "docs/mapping.md", 0)
    assert len(test.examples) >= 15
    _run(test)


# by module name (the package namespace holds the functions)
@pytest.mark.parametrize(
    "name", ["tmo.mapping.validity", "tmo.mapping.exact_repair", "tmo.mapping.greedy", "tmo.measures"]
)
def test_docstring_examples(name: str) -> None:
    tests = [t for t in doctest.DocTestFinder().find(importlib.import_module(name)) if t.examples]
    for test in tests:
        _run(test)
