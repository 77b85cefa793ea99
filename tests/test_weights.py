"""Destination weights: the 7:2:1 distribution (SPEC section 3), intended and legacy, and user weights."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tmo


def reference_721(n: int, legacy: bool) -> np.ndarray:
    """SPEC section 3, step by step (for n >= 10, where the tiers need no clamping)."""
    h, m = math.floor(0.1 * n), math.floor(0.3 * n)
    p = np.zeros(n)
    h1 = sum(1 / (i + 1) for i in range(h))
    h2 = sum(1 / (i + 1) for i in range(h, m))
    h3 = sum(1 / (i + 1) for i in range(m, n))
    for i in range(h):
        p[i] = 0.7 / h1 / (i + 1)
    p[h] = p[h - 1]
    for i in range(h + 1, m):
        p[i] = 0.2 / h2 / (i + 1)
    if legacy:
        p[math.floor(0.1 * n + 0.2)] = p[m - 1]
    else:
        p[m] = p[m - 1]
    for i in range(m + 1, n):
        p[i] = 0.1 / h3 / (i + 1)
    return p / p.sum()


@pytest.mark.parametrize("n", [10, 20, 42, 100, 139, 300])
@pytest.mark.parametrize("legacy", [False, True])
def test_matches_the_spec_formula(n: int, legacy: bool) -> None:
    w = tmo.seven_two_one(n, legacy=legacy)
    assert w.shape == (n,)
    assert w.dtype == np.float64
    np.testing.assert_allclose(w, reference_721(n, legacy), rtol=1e-12, atol=0)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(("n", "zero"), [(100, 30), (42, 12), (300, 90), (139, 41)])
def test_legacy_leaves_one_entry_at_zero(n: int, zero: int) -> None:
    legacy = tmo.seven_two_one(n, legacy=True)
    assert np.flatnonzero(legacy == 0).tolist() == [zero]
    intended = tmo.seven_two_one(n)
    assert (intended > 0).all()
    assert np.all(np.diff(intended) <= 1e-15), "intended weights descend"


def test_legacy_139_overwrites_h_plus_one() -> None:
    w = tmo.seven_two_one(139, legacy=True)
    h = 13
    assert w[h] == w[h - 1]
    assert w[h + 1] == w[40]


@pytest.mark.parametrize("n", [20, 100, 300])
def test_tiers_weight_by_one_over_i_plus_one(n: int) -> None:
    w = tmo.seven_two_one(n)
    h, m = n // 10, 3 * n // 10
    scaled = w * np.arange(1, n + 1)
    tiers = [range(h), range(h + 1, m), range(m + 1, n)]
    consts = []
    for tier in tiers:
        c = scaled[list(tier)]
        np.testing.assert_allclose(c, c[0], rtol=1e-12)
        consts.append(c[0])
    harm = [sum(1 / (i + 1) for i in r) for r in (range(h), range(h, m), range(m, n))]
    # tier constants are 0.7 / H1, 0.2 / H2 and 0.1 / H3 up to the common normalisation
    assert consts[0] / consts[1] == pytest.approx((0.7 / harm[0]) / (0.2 / harm[1]), rel=1e-12)
    assert consts[1] / consts[2] == pytest.approx((0.2 / harm[1]) / (0.1 / harm[2]), rel=1e-12)
    # the two copied entries
    assert w[h] == w[h - 1]
    assert w[m] == w[m - 1]


@given(st.integers(min_value=1, max_value=400), st.booleans())
def test_any_n_is_normalised_and_usable(n: int, legacy: bool) -> None:
    w = tmo.seven_two_one(n, legacy=legacy)
    assert w.shape == (n,)
    assert np.isfinite(w).all()
    assert (w >= 0).all()
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    if n >= 2:
        assert w[: n - 1].sum() > 0


def test_zero_entries_is_an_error() -> None:
    with pytest.raises(tmo.ConfigError, match="n_destinations = 0"):
        tmo.seven_two_one(0)


def test_default_problem_weights_follow_legacy_flag(small_floor: tmo.Floor) -> None:
    p = tmo.Problem(small_floor, 20, 10, 100)
    np.testing.assert_allclose(p.weights, tmo.seven_two_one(20), atol=1e-15)
    q = tmo.Problem(small_floor, 20, 10, 100, config=tmo.SimConfig(legacy_weights=True))
    np.testing.assert_allclose(q.weights, tmo.seven_two_one(20, legacy=True), atol=1e-15)
    assert q.weights[6] == 0


def test_user_weights_are_normalised(small_floor: tmo.Floor) -> None:
    w = np.array([4.0, 3.0, 2.0, 1.0, 0.0, 10.0])
    p = tmo.Problem(small_floor, 6, 10, 100, weights=w)
    np.testing.assert_allclose(p.weights, w / w.sum(), rtol=1e-15)
    # the problem keeps its own copy
    w[0] = 100.0
    assert p.weights[0] == pytest.approx(0.2)


@pytest.mark.parametrize(
    ("weights", "match"),
    [
        ([1.0, -0.5, 1.0], "weight 1 is -0.5"),
        ([1.0, float("nan"), 1.0], "weight 1 is NaN"),
        ([float("inf"), 1.0, 1.0], "weight 0 is inf"),
        ([1.0, 1.0], "2 weights given for 3 destinations"),
        ([0.0, 0.0, 1.0], "total weight 0"),
    ],
)
def test_bad_user_weights(small_floor: tmo.Floor, weights: list[float], match: str) -> None:
    with pytest.raises(tmo.ConfigError, match=match) as info:
        tmo.Problem(small_floor, 3, 10, 100, weights=np.array(weights))
    assert isinstance(info.value, ValueError)
