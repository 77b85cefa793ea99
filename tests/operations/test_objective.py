"""The objective over volume scenarios (tmo.operations.objective): mean, worst and CVaR."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import tmo
from tmo.problem.objective import Objective


def test_parse() -> None:
    assert Objective.parse("mean") == Objective("mean", 1.0)
    assert Objective.parse(" Worst ") == Objective("worst", 1.0)
    assert Objective.parse("cvar:0.25") == Objective("cvar", 0.25)
    assert Objective.parse("CVaR:1") == Objective("cvar", 1.0)
    assert [str(Objective.parse(t)) for t in ("mean", "worst", "cvar:0.25")] == ["mean", "worst", "cvar:0.25"]
    assert Objective() == Objective.parse("mean")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("cvar:0", "a CVaR's mass must be in (0, 1], got 0.0"),
        ("cvar:2", "a CVaR's mass must be in (0, 1], got 2.0"),
        ("cvar:-0.5", "must be in (0, 1]"),
        ("cvar:nan", "must be in (0, 1]"),
        ("cvar:x", "a CVaR's mass must be a number, got 'x'"),
        ("cvar", "unknown objective 'cvar'"),
        ("median", "unknown objective 'median'; use mean, worst or cvar:A"),
        ("", "unknown objective ''"),
    ],
)
def test_parse_errors(text: str, message: str) -> None:
    with pytest.raises(tmo.ConfigError) as e:
        Objective.parse(text)
    assert message in str(e.value)


def test_bad_kind_is_refused() -> None:
    with pytest.raises(tmo.ConfigError, match="unknown objective 'max'"):
        Objective("max")  # type: ignore[arg-type]


def random_case(seed: int, b: int = 3, s: int = 4, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.5, 2.0, size=(b, s, n))
    p = rng.uniform(0.1, 1.0, size=s)
    return x, p / p.sum()


@pytest.mark.parametrize("text", ["mean", "worst", "cvar:0.05", "cvar:0.3", "cvar:0.77", "cvar:1"])
def test_weights_are_a_distribution_over_scenarios(text: str) -> None:
    x, p = random_case(1)
    w = Objective.parse(text).weights(x, p)
    assert w.shape == x.shape
    assert (w >= 0).all()
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(Objective.parse(text).combine(x, p), (w * x).sum(axis=1), rtol=1e-15)


def test_mean_is_the_probability_weighted_mean() -> None:
    x, p = random_case(2)
    np.testing.assert_allclose(Objective.parse("mean").combine(x, p), np.einsum("bsn,s->bn", x, p))


def test_worst_picks_the_minimum() -> None:
    x, p = random_case(3)
    np.testing.assert_array_equal(Objective.parse("worst").combine(x, p), x.min(axis=1))
    w = Objective.parse("worst").weights(x, p)
    np.testing.assert_array_equal(np.argmax(w, axis=1), np.argmin(x, axis=1))
    # ties go to the first scenario
    tied = np.array([[[1.0], [1.0], [2.0]]])
    assert Objective.parse("worst").weights(tied, [0.2, 0.3, 0.5])[0, :, 0].tolist() == [1.0, 0.0, 0.0]


def test_cvar_one_is_the_mean() -> None:
    x, p = random_case(4)
    np.testing.assert_allclose(Objective.parse("cvar:1").combine(x, p), Objective.parse("mean").combine(x, p))


def test_small_cvar_is_the_worst() -> None:
    x, p = random_case(5)
    assert p.min() > 1e-3
    np.testing.assert_allclose(Objective.parse("cvar:0.001").combine(x, p), x.min(axis=1), rtol=1e-12)
    # as alpha falls, the CVaR falls towards the worst scenario
    values = [Objective("cvar", a).combine(x, p) for a in (1.0, 0.7, 0.4, 0.1, 0.001)]
    for hi, lo in itertools.pairwise(values):
        assert (lo <= hi + 1e-12).all()


def test_cvar_by_hand_with_unequal_probabilities() -> None:
    # scenarios in file order: x = 3, 1, 2 with p = 0.5, 0.2, 0.3; ascending: 1 (0.2), 2 (0.3), 3 (0.5)
    x = np.array([[[3.0], [1.0], [2.0]]])
    p = np.array([0.5, 0.2, 0.3])
    # alpha 0.4: all 0.2 of x=1 and 0.2 of the 0.3 of x=2 -> (0.2 * 1 + 0.2 * 2) / 0.4 = 1.5
    cvar = Objective("cvar", 0.4)
    assert cvar.weights(x, p)[0, :, 0].tolist() == pytest.approx([0.0, 0.5, 0.5])
    assert cvar.combine(x, p)[0, 0] == pytest.approx(1.5)
    # alpha 0.6: 0.2 of x=1, 0.3 of x=2, 0.1 of x=3 -> (0.2 + 0.6 + 0.3) / 0.6
    assert Objective("cvar", 0.6).combine(x, p)[0, 0] == pytest.approx(1.1 / 0.6)
    # alpha 0.2 exactly the worst scenario's mass: the worst alone
    assert Objective("cvar", 0.2).combine(x, p)[0, 0] == pytest.approx(1.0)
    # each simulation is ranked on its own
    # simulation 1: x = 3, 2, 1: 0.3 of x=1 and 0.1 of the 0.2 of x=2 -> (0.3 * 1 + 0.1 * 2) / 0.4
    # simulation 2: x = 1, 3, 2: the 0.5 of x=1 covers the whole 0.4 -> 1
    x2 = np.array([[[3.0, 3.0, 1.0], [1.0, 2.0, 3.0], [2.0, 1.0, 2.0]]])
    np.testing.assert_allclose(cvar.combine(x2, p), [[1.5, 1.25, 1.0]])
