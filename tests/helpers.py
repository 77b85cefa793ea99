"""Test helpers: tiny hand-written floors, the study's setups, and `sim`, which always validates plans."""

from __future__ import annotations

import doctest
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

import tmo
import tmo.optim.session

REPO = Path(__file__).resolve().parents[1]
REFERENCE_MAPS = REPO / "tests" / "data" / "reference_maps"

#: The study's setups: file name, M chutes, `e` cells, `w` cells, N destinations, N_a robots (SPEC section 1).
STUDY = {
    1: ("sortation_33_57", 253, 540, 24, 100, 600),
    2: ("sortation_33_57_105-chutes", 105, 420, 24, 42, 600),
    3: ("sortation_50_86", 703, 1462, 40, 300, 1200),
    4: ("sortation_50_86-325-chutes", 325, 1300, 40, 139, 1200),
}

#: Two chutes (cells 11, 13) sharing endpoint 12, two workstations (0, 24).
TINY = ["w....", ".e.e.", "e@e@e", ".e.e.", "....w"]

#: One workstation (4), chutes 0 and 2 sharing the single endpoint 1: a lone robot finishes one task per step.
SHUTTLE = ["@e@", ".w."]

#: Chutes at cells 1, 2, 4, 7; chutes 0 and 2 are served by endpoint 5, chutes 1 and 3 by endpoint 6.
FOUR = ["T@@T", "@ee@", "TwTT"]

#: Three chutes with dead-end endpoints 1 (chute 0), 5 (chute 1) and 10 (chute 2); workstation 3.
DEAD_END = ["@e.w.e@", "TTTeTTT", "TTT@TTT"]

#: The operations tests' case: the small floor with N = 4 destinations, 20 robots and T = 100, chutes 0 and 5
#: out of service and chutes 10 and 30 pinned to destinations 2 and 1 (``RULES_PROBLEM``; ``RULES_BARE``
#: without the rules). Today's mapping ``RULES_START`` is the bare problem's min-dist mapping: the rules force
#: 4 changes on it.
RULES_N = 4
RULES_DISABLED = [0, 5]
RULES_PINNED = {10: 2, 30: 1}
RULES_BARE = tmo.Problem(tmo.Floor.small(), RULES_N, 20, 100)
RULES_PROBLEM = RULES_BARE.replace(disabled=RULES_DISABLED, pinned=RULES_PINNED)
RULES_START = tmo.mapping.min_dist(RULES_BARE).theta


def sim(mappings: Any, problem: tmo.Problem | None = None, **kwargs: Any) -> tmo.BatchResult:
    """`tmo.evaluate_batch` with the plan validator on every step (every simulated test goes through here)."""
    assert "check_plan" not in kwargs
    return tmo.evaluate_batch(mappings, problem, check_plan=True, **kwargs)


def fixed_closure(capacity: int, steps: int, **kwargs: Any) -> tmo.SimConfig:
    """A configuration whose chutes close after `capacity` packages for exactly `steps` timesteps."""
    return tmo.SimConfig(
        chute_capacity=capacity, closed_base=float(steps), closed_coef=0.0, closed_noise_mean=0.0, **kwargs
    )


class CrashError(Exception):
    """The failure that `fail_after` injects by default."""


def fail_after(
    monkeypatch: pytest.MonkeyPatch, calls: int, error: Callable[[], BaseException] = CrashError
) -> None:
    """Makes the optimisers' ``evaluate_batch`` raise ``error()`` on every call after the first ``calls``.

    ``monkeypatch.undo()`` restores it (so that the run can be resumed in the same test).
    """
    real = tmo.optim.session.evaluate_batch
    made = 0

    def failing(*args: Any, **kwargs: Any) -> tmo.BatchResult:
        nonlocal made
        made += 1
        if made > calls:
            raise error()
        return real(*args, **kwargs)

    monkeypatch.setattr(tmo.optim.session, "evaluate_batch", failing)


#: Eight chutes in one row (cells 18..25), workstations at (0, 0) and (0, 8).
LINE = ["w.......w", "eeeeeeee.", "@@@@@@@@T"]


def markdown_doctest(text: str, name: str) -> doctest.DocTest:
    """The ``>>>`` examples of a Markdown text; a code fence ends an example's expected output."""
    text = "\n".join("" if line.startswith("```") else line for line in text.split("\n"))
    return doctest.DocTestParser().get_doctest(text, {}, name, name, 0)


def run_doctest(test: doctest.DocTest) -> None:
    """Runs a doctest (whitespace-normalised) and fails if any example printed something else."""
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    assert runner.failures == 0, f"{runner.failures} example(s) of {test.name} failed (output above)"
