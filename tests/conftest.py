"""Shared fixtures; the hypothesis profile (no deadlines: no test depends on timing)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import tmo

settings.register_profile("tmo", deadline=None, max_examples=30, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("tmo")


@pytest.fixture(scope="session")
def small_floor() -> tmo.Floor:
    return tmo.Floor.small()


@pytest.fixture(scope="session")
def small_problem(small_floor: tmo.Floor) -> tmo.Problem:
    """The small bundled floor with 10 destinations, 60 robots and 300 steps."""
    return tmo.Problem(small_floor, 10, 60, 300)


@pytest.fixture(scope="session")
def small_mappings(small_problem: tmo.Problem) -> list[tmo.Mapping]:
    return [tmo.mapping.random_valid(small_problem, seed=s) for s in range(4)]


@pytest.fixture(scope="session")
def small_thetas(small_mappings: list[tmo.Mapping]) -> np.ndarray:
    return np.stack([m.theta for m in small_mappings])
