"""Hypothesis strategies for mapping tests: small generated floors, problems with random weights, thetas."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume
from hypothesis import strategies as st

import tmo
from tmo import _core


def needs_native(name: str) -> pytest.MarkDecorator:
    """Skips a test while the native module lacks `name` (the Rust half of a feature not built yet)."""
    return pytest.mark.skipif(not hasattr(_core, name), reason=f"tmo._core has no {name} yet")


@st.composite
def floors(draw: st.DrawFn) -> tmo.Floor:
    """Small generated floors (2..~60 chutes), dense or sparse, with or without corner blocks."""
    pitch = draw(st.sampled_from([2, 3]))
    margin = draw(st.integers(2, 4))
    rows = draw(st.integers(2 * margin + 1, 2 * margin + 9))
    cols = draw(st.integers(2 * margin + 1, 2 * margin + 13))
    corner = draw(st.sampled_from([0, 1, 2]))
    spacing = draw(st.integers(2, 7))
    try:
        floor = tmo.Floor.generate(
            rows, cols, pitch=pitch, margin=margin, corner=corner, ws_offset=corner + 1, ws_spacing=spacing
        )
    except tmo.TmoError:
        assume(False)
        raise
    assume(floor.n_chutes >= 2)
    return floor


@st.composite
def problems(draw: st.DrawFn, floor: tmo.Floor | None = None) -> tmo.Problem:
    """A problem on a small floor with N in 2..M and random weights (zeros and ties too; sometimes 7:2:1)."""
    floor = draw(floors()) if floor is None else floor
    m = floor.n_chutes
    n = draw(st.integers(2, min(m, 40)))
    if draw(st.booleans()):
        weights = None
    else:
        # zeros and ties as well as arbitrary positive weights
        entry = st.one_of(st.floats(0.01, 100.0), st.sampled_from([0.0, 1.0, 2.0]))
        raw = draw(st.lists(entry, min_size=n, max_size=n))
        assume(sum(raw[:-1]) > 0)
        weights = np.asarray(raw)
    return tmo.Problem(floor, n, 1, 10, weights=weights)


def thetas(problem: tmo.Problem, *, out_of_range: bool = True) -> st.SearchStrategy[np.ndarray]:
    """Arbitrary (usually invalid) mappings `[M]` for `problem`, out-of-range entries included."""
    n = problem.n_destinations
    lo, hi = (-2, n + 2) if out_of_range else (0, n - 1)
    # skewed: a few popular destinations make over-full and empty destinations likely
    popular = st.integers(0, min(n - 1, 2))
    entry = st.one_of(st.integers(lo, hi), popular)
    return st.lists(entry, min_size=problem.n_chutes, max_size=problem.n_chutes).map(
        lambda xs: np.asarray(xs, dtype=np.int64)
    )


def optimum_changes(theta: np.ndarray, problem: tmo.Problem, delta: float = 1.5) -> int:
    """The fewest changed chutes of any repair, in closed form: max(E, D).

    E = out-of-range entries + sum_j max(0, c_j - U_j) (chutes that must change), D = destinations with no
    chute (each needs a changed chute). Independent of both repair methods; SPEC section 5.
    """
    n = problem.n_destinations
    bounds = tmo.mapping.volume_bounds(problem, delta)
    bad = (theta < 0) | (theta >= n)
    counts = np.bincount(theta[~bad], minlength=n)
    forced = int(bad.sum()) + int(np.maximum(counts - bounds, 0).sum())
    empty = int((counts == 0).sum())
    return max(forced, empty)
