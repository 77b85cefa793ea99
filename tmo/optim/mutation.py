"""The study's initialisation and mutation of mappings, shared by the EA and MAP-Elites.

Zhang, Barbosa, Pecora, Li, "Destination-to-Chutes Task Mapping Optimization for Multi-Robot Coordination in
Robotic Sorting Systems", MRS 2025.

- :func:`geometric_mutation`: choose ``k ~ Geometric(p)`` (on ``{1, 2, ...}``, capped at M) distinct chutes
  and give each a uniformly random destination in ``[0, N)``; the child is *not* repaired.
- :func:`initial_population`: sampled mappings (independent draws from the weights, then the exact repair),
  the last two replaced by the min-dist and cluster greedy mappings for "EA w/ Greedy Initialization"; or,
  with ``striped``, striped mappings (:mod:`tmo.mapping.striped`) instead of the sampled ones.

Both draw only from the ``numpy`` generator they are given, so they are deterministic given its state.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError, MappingError
from tmo.mapping import DEFAULT_DELTA, cluster, min_dist, repair_array
from tmo.optim.space import SearchSpace

__all__ = ["geometric_mutation", "initial_population"]

IntArray = npt.NDArray[np.int64]


def _check_p(p: float) -> float:
    if not 0.0 < p <= 1.0:
        raise ConfigError(f"invalid mutation probability p = {p}: use 0 < p <= 1 (the study's is 0.5)")
    return float(p)


def geometric_mutation(
    theta: IntArray,
    n_destinations: int,
    rng: np.random.Generator,
    p: float = 0.5,
    free: npt.NDArray[np.bool_] | None = None,
) -> IntArray:
    """A mutated copy of ``theta``: ``k ~ Geometric(p)`` distinct chutes get uniformly random destinations.

    ``k`` is drawn on ``{1, 2, ...}`` (mean ``1 / p``) and capped at M; the chutes are drawn without
    replacement and each gets a destination uniform in ``[0, N)`` (possibly its old one, so at most ``k``
    chutes change). The result may be invalid: repair it (:func:`tmo.mapping.repair_array`).

    Args:
        theta: ``[M]`` integer destinations of the parent (not modified).
        n_destinations: N.
        rng: The generator drawn from (one geometric, one choice of ``k`` chutes, ``k`` integers).
        p: Success probability of the geometric distribution (the study's 1/2).
        free: ``[M]`` the chutes that may change (:attr:`tmo.optim.space.SearchSpace.free`); None: all. ``k``
            is then capped at the number of free chutes and the chutes are drawn among them.

    Returns:
        int64 ``[M]``: the child.

    Raises:
        MappingError: If ``theta`` is not a non-empty 1-D integer array.
        ConfigError: If ``p`` is not in ``(0, 1]`` or ``n_destinations < 1``.

    Example:
        >>> import numpy as np
        >>> parent = np.zeros(10, dtype=np.int64)
        >>> child = geometric_mutation(parent, 4, np.random.default_rng(0))
        >>> int((child != parent).sum()) <= 10
        True
    """
    arr = np.asarray(theta)
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise MappingError(
            "geometric_mutation takes a non-empty [M] integer array, "
            f"got shape {arr.shape} and dtype {arr.dtype}"
        )
    p = _check_p(p)
    if n_destinations < 1:
        raise ConfigError(f"invalid n_destinations = {n_destinations}: use at least 1")
    child = arr.astype(np.int64, copy=True)
    if free is not None:
        idx = np.flatnonzero(free)
        if idx.size == 0:
            return child
        k = min(int(rng.geometric(p)), idx.size)
        chutes = idx[rng.choice(idx.size, size=k, replace=False)]
        child[chutes] = rng.integers(0, n_destinations, size=k)
        return child
    m = arr.size
    k = min(int(rng.geometric(p)), m)
    chutes = rng.choice(m, size=k, replace=False)
    child[chutes] = rng.integers(0, n_destinations, size=k)
    return child


def initial_population(
    problem: Problem,
    size: int,
    *,
    greedy_init: bool,
    rng: np.random.Generator,
    delta: float = DEFAULT_DELTA,
    n_threads: int | None = None,
    space: SearchSpace | None = None,
) -> IntArray:
    """The study's initial population: sampled mappings, plus the two greedy ones when ``greedy_init``.

    Each sampled mapping draws every chute's destination independently from ``problem.weights`` (one
    ``rng.choice`` of M per mapping, as :func:`tmo.mapping.sampled`) and is then repaired exactly. With
    ``greedy_init``, ``size - 2`` mappings are sampled and rows ``size - 2`` and ``size - 1`` are
    :func:`tmo.mapping.min_dist` and :func:`tmo.mapping.cluster`.

    Args:
        problem: The problem.
        size: Number of mappings (lambda).
        greedy_init: Replace the last two by the greedy mappings ("EA w/ Greedy Initialization").
        rng: The generator drawn from.
        delta: Slack factor of the repair's volume bounds.
        n_threads: Threads of the batched repair (None = all cores).
        space: The search space (chute rules, change budget): every row is repaired onto it, and with a
            start mapping, row 0 is the start (repaired onto the rules). None: the plain problem.

    Returns:
        int64 ``[size, M]``, every row a valid mapping within the bounds.

    Raises:
        ConfigError: If ``size < 1`` (``size < 2`` with ``greedy_init``) or the repair is infeasible.
    """
    need = 2 if greedy_init else 1
    if size < need:
        raise ConfigError(
            f"invalid population size {size}: use at least {need}"
            + (" (greedy initialisation adds the min-dist and cluster mappings)" if greedy_init else "")
        )
    m, n = problem.n_chutes, problem.n_destinations
    n_sampled = size - 2 if greedy_init else size
    weights = np.asarray(problem.weights, dtype=np.float64)
    pop = np.empty((size, m), dtype=np.int64)
    if n_sampled:
        drawn = np.stack([rng.choice(n, size=m, p=weights) for _ in range(n_sampled)]).astype(np.int64)
        if space is None:
            pop[:n_sampled] = repair_array(drawn, problem, delta=delta, n_threads=n_threads)
        else:
            pop[:n_sampled] = space.repair(drawn)
    if greedy_init:
        pop[-2] = min_dist(problem).theta
        pop[-1] = cluster(problem).theta
        if space is not None:
            pop[-2:] = space.repair(pop[-2:])
    first = None if space is None else space.first()
    if first is not None:
        pop[0] = first
    return pop
