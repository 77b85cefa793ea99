"""SimConfig and Problem: fields, presets, replace, equality, pickling."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import tmo

FIELDS = {
    "alpha": 8.0,
    "chute_capacity": 50,
    "closed_base": 50.0,
    "closed_coef": 2.0,
    "closed_noise_mean": 100.0,
    "legacy_weights": False,
    "legacy_recirculation": False,
    "weight_noise_sigma": 0.0,
    "reserve_on_assignment": False,
}


def test_defaults_are_the_study_values() -> None:
    c = tmo.SimConfig()
    assert c.to_dict() == FIELDS
    for name, value in FIELDS.items():
        assert getattr(c, name) == value
    assert c == tmo.SimConfig.preset("paper")


def test_presets() -> None:
    assert tmo.SimConfig.presets() == ["paper", "published", "public-simulator"]
    published = tmo.SimConfig.preset("published")
    assert published == tmo.SimConfig(legacy_weights=True, legacy_recirculation=True)
    public = tmo.SimConfig.preset("public-simulator")
    assert public == tmo.SimConfig(
        legacy_weights=True,
        legacy_recirculation=True,
        closed_base=50.0,
        closed_coef=0.0,
        closed_noise_mean=0.0,
        weight_noise_sigma=0.01,
    )


def test_replace_and_equality() -> None:
    c = tmo.SimConfig()
    d = c.replace(alpha=2.5, reserve_on_assignment=True)
    assert (d.alpha, d.reserve_on_assignment) == (2.5, True)
    assert c.alpha == 8.0, "replace returns a copy"
    assert d != c
    assert d == tmo.SimConfig(alpha=2.5, reserve_on_assignment=True)
    assert c.replace() == c
    assert c != "paper"


def test_config_is_unhashable_and_frozen() -> None:
    c = tmo.SimConfig()
    with pytest.raises(TypeError):
        hash(c)
    with pytest.raises(AttributeError):
        c.alpha = 1.0  # type: ignore[misc]


def test_config_repr_rebuilds() -> None:
    c = tmo.SimConfig(alpha=3.0, chute_capacity=7, legacy_recirculation=True)
    assert repr(c).startswith("SimConfig(alpha=3.0, chute_capacity=7,")
    assert eval(repr(c), {"SimConfig": tmo.SimConfig}) == c


@pytest.mark.parametrize("name", ["paper", "published", "public-simulator"])
def test_config_pickles(name: str) -> None:
    c = tmo.SimConfig.preset(name).replace(chute_capacity=9)
    assert pickle.loads(pickle.dumps(c)) == c


def test_problem_fields(small_floor: tmo.Floor) -> None:
    cfg = tmo.SimConfig(alpha=4.0)
    p = tmo.Problem(small_floor, 7, 25, 123, config=cfg)
    assert p.floor == small_floor
    assert (p.n_destinations, p.n_agents, p.horizon, p.n_chutes) == (7, 25, 123, 40)
    assert p.config == cfg
    assert p.weights.shape == (7,)
    assert repr(p) == 'Problem(floor="sortation_small", n_destinations=7, n_agents=25, horizon=123)'
    assert tmo.Problem(small_floor, 7, 25).horizon == 5000


def test_problem_replace(small_floor: tmo.Floor) -> None:
    w = np.array([5.0, 4.0, 3.0, 2.0, 1.0])
    p = tmo.Problem(small_floor, 5, 20, 100, weights=w)
    q = p.replace(n_agents=30, horizon=50, config=tmo.SimConfig(legacy_weights=True))
    assert (q.n_agents, q.horizon, q.n_destinations) == (30, 50, 5)
    assert q.config.legacy_weights
    np.testing.assert_allclose(q.weights, p.weights, rtol=1e-15)  # weights are kept
    r = p.replace()
    assert (r.n_agents, r.horizon, r.config) == (p.n_agents, p.horizon, p.config)


def test_problem_pickles(small_floor: tmo.Floor) -> None:
    p = tmo.Problem(
        small_floor,
        6,
        30,
        77,
        weights=np.array([1.0, 2.0, 3.0, 0.0, 1.0, 1.0]),
        config=tmo.SimConfig(alpha=1.0),
    )
    q = pickle.loads(pickle.dumps(p))
    assert q.floor == p.floor
    assert (q.n_destinations, q.n_agents, q.horizon) == (6, 30, 77)
    assert q.config == p.config
    np.testing.assert_allclose(q.weights, p.weights, rtol=1e-15)


def test_problem_pickle_and_replace_keep_weights_bit_for_bit() -> None:
    p = tmo.Problem.setup(1)
    assert np.array_equal(pickle.loads(pickle.dumps(p)).weights, p.weights)
    assert np.array_equal(p.replace(horizon=100).weights, p.weights)
