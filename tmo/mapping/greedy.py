"""Sampled and greedy mappings, the EA's and MAP-Elites' initial mappings.

Destinations go in descending weight (stable in index) and destination ``k`` wants
``m_k = floor(v_k * M) + 1`` chutes, ``v`` the weights normalised over all N entries.

- :func:`sampled`: each chute's destination drawn independently from ``v``, then repaired (``method="flow"``).
- :func:`min_dist`: chutes in ascending path length to the nearest workstation (ties by chute index); each
  destination in turn takes the next chutes while it has fewer than ``m_k`` and more chutes remain than
  destinations after it.
- :func:`cluster`: each destination takes ``min(m_k, max(remaining - (N - k - 1), 0))`` chutes: the first is
  the lowest-index chute (``k = 0``) or the unassigned chute farthest on average from the centroids placed so
  far, each further one the unassigned chute nearest on average to its chosen chutes (Euclidean distances,
  ties by chute index).

All three always return valid mappings; the greedy ones are deterministic, :func:`sampled` given its seed.
On a problem with chute rules (:attr:`tmo.Problem.disabled`, :attr:`tmo.Problem.pinned`), the greedy mapping
of the whole floor is repaired onto the rules with the fewest changes (:func:`tmo.repair`), so it keeps every
pin and leaves every disabled chute without a destination.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from tmo import _core
from tmo._core import Problem
from tmo.mapping.core import Mapping
from tmo.mapping.exact_repair import repair_array
from tmo.mapping.validity import DEFAULT_DELTA

__all__ = ["cluster", "min_dist", "sampled"]


def sampled(problem: Problem, *, seed: int, delta: float = DEFAULT_DELTA) -> Mapping:
    """The study's sampled mapping: independent draws from the weights, then the exact repair.

    Args:
        problem: The problem.
        seed: Seed of the ``numpy`` generator (``np.random.default_rng(seed)``) that draws the destinations.
        delta: Slack factor of the repair's volume bounds.

    Returns:
        A valid mapping within the bounds ``U_j``.

    Raises:
        ConfigError: If the repair is infeasible for the problem (see :func:`tmo.repair`).
    """
    rng = np.random.default_rng(seed)
    theta = rng.choice(problem.n_destinations, size=problem.n_chutes, p=problem.weights)
    return Mapping(repair_array(theta.astype(np.int64), problem, delta=delta), problem)


def min_dist(problem: Problem) -> Mapping:
    """The min-dist greedy mapping: high-volume destinations on the chutes nearest a workstation.

    Args:
        problem: The problem.

    Returns:
        The valid mapping (see the module docstring for the algorithm).
    """
    return _with_rules(_core.greedy_min_dist(problem), problem)


def cluster(problem: Problem) -> Mapping:
    """The cluster greedy mapping: each destination's chutes close together, destinations spread apart.

    Args:
        problem: The problem.

    Returns:
        The valid mapping (see the module docstring for the algorithm).
    """
    return _with_rules(_core.greedy_cluster(problem), problem)


def _with_rules(theta: npt.NDArray[np.int64], problem: Problem) -> Mapping:
    """``theta`` as a mapping; repaired onto the problem's chute rules if it has any."""
    if problem.disabled or problem.pinned:
        theta = repair_array(theta, problem)
    return Mapping(theta, problem)
