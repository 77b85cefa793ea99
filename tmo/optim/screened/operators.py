"""Volume-aware mutation operators of the screened EA (:mod:`tmo.optim.screened.loop`).

Each operator makes a child of a parent mapping by ``k ~ Geometric(p)`` elementary changes (``k`` on
``{1, 2, ...}``, as the study's mutation, capped at M); the child is then repaired by the caller
(:func:`tmo.mapping.repair_array`). ``v`` are the destination weights normalised over all N entries.

- ``"uniform"``: the study's :func:`tmo.optim.mutation.geometric_mutation` (``k`` chutes get uniform
destinations).
- ``"move"``: a chute changes destination in proportion to volume: the receiver ``j`` is drawn with
  probability ``v_j``, the donor destination ``d`` (``d != j``, at least 2 chutes) in proportion to its
  chutes per unit of volume ``c_d / (v_d M + 1)``, and one of ``d``'s chutes, uniformly, goes to ``j``.
- ``"swap"``: chute ``a`` (uniform) swaps destinations with one of its ``neighbours`` nearest chutes
  (Euclidean, in cells) that has another destination: chute counts stay, the arrangement changes locally.
- ``"closer"``: a chute ``a`` of a destination drawn with probability ``v_j`` swaps destinations with a chute
  nearer a workstation (:func:`tmo.mapping.measures.chute_workstation_distance`) whose destination has less
  volume.

All draw only from the generator they are given, so children are deterministic given its state. Given the
*free* chutes of a problem with chute rules (:attr:`tmo.optim.space.SearchSpace.free`), every operator changes
only free chutes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.mapping.measures import chute_workstation_distance
from tmo.optim.mutation import geometric_mutation

__all__ = ["OPERATORS", "Operators"]

#: The operator names, in the order of :attr:`tmo.optim.screened.loop.ScreenedEAConfig.operator_weights`.
OPERATORS = ("uniform", "move", "swap", "closer")

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


def _cdf(p: npt.ArrayLike) -> FloatArray:
    """The cumulative distribution that ``Generator.choice(len(p), p=p)`` searches, computed as it does."""
    cdf = np.asarray(p, dtype=np.float64).cumsum()
    cdf /= cdf[-1]
    return cdf


def _draw(cdf: FloatArray, rng: np.random.Generator) -> int:
    """One index drawn from ``cdf``: the value and generator state of ``choice(len(p), p=p)``.

    The same draw, without the argument checks that made ``choice`` most of an operator's time.
    """
    return int(cdf.searchsorted(rng.random(), side="right"))


class Operators:
    """The mutation operators of one problem, with the floor's geometry computed once.

    Args:
        problem: The problem (its floor's chute coordinates and workstation distances, and the weights).
        neighbours: Nearest chutes a ``"swap"`` partner is drawn from (at least 1).
        p: Success probability of the geometric number of changes (mean ``1 / p``).
        free: ``[M]`` the chutes the operators may change; None: all.

    Raises:
        ConfigError: If ``neighbours < 1`` or ``p`` is not in ``(0, 1]``.
    """

    def __init__(
        self,
        problem: Problem,
        *,
        neighbours: int = 8,
        p: float = 0.5,
        free: npt.NDArray[np.bool_] | None = None,
    ) -> None:
        if neighbours < 1:
            raise ConfigError(f"invalid neighbours = {neighbours}: use at least 1 nearest chute")
        if not 0.0 < p <= 1.0:
            raise ConfigError(f"invalid mutation probability p = {p}: use 0 < p <= 1 (the study's is 0.5)")
        floor = problem.floor
        self.m, self.n, self.p = problem.n_chutes, problem.n_destinations, float(p)
        w = np.asarray(problem.weights, dtype=np.float64)
        self.v = w / w.sum()
        self.v_cdf = _cdf(self.v)
        self._operator_cdf: dict[tuple[float, ...], FloatArray] = {}
        xy = np.array([floor.coords(int(c)) for c in floor.chutes], dtype=np.float64)
        d2 = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2)
        np.fill_diagonal(d2, np.inf)
        k = min(neighbours, self.m - 1)
        self.nearest: IntArray = np.argsort(d2, axis=1, kind="stable")[:, :k].astype(np.int64)
        self.ws_dist: IntArray = chute_workstation_distance(floor).astype(np.int64)
        self.free = None if free is None else np.asarray(free, dtype=bool)
        self.free_idx: IntArray = np.flatnonzero(self.free) if self.free is not None else np.arange(self.m)

    def _k(self, rng: np.random.Generator) -> int:
        return min(int(rng.geometric(self.p)), self.m)

    def mutate(self, theta: IntArray, operator: str, rng: np.random.Generator) -> IntArray:
        """A child of ``theta`` made by one operator (not repaired).

        Args:
            theta: ``[M]`` destinations of a valid parent (not modified).
            operator: One of :data:`OPERATORS`.
            rng: The generator drawn from.

        Returns:
            int64 ``[M]``: the child (``"swap"`` and ``"closer"`` keep every destination's chute count;
            ``"uniform"`` and ``"move"`` may need repair).

        Raises:
            ConfigError: If ``operator`` is unknown.
        """
        if operator == "uniform":
            return geometric_mutation(theta, self.n, rng, self.p, free=self.free)
        child = np.asarray(theta, dtype=np.int64).copy()
        k = self._k(rng)
        if operator == "move":
            for _ in range(k):
                self._move(child, rng)
        elif operator == "swap":
            for _ in range(k):
                self._swap(child, rng)
        elif operator == "closer":
            for _ in range(k):
                self._closer(child, rng)
        else:
            raise ConfigError(f"unknown operator {operator!r}; use one of {', '.join(OPERATORS)}")
        return child

    def _move(self, child: IntArray, rng: np.random.Generator) -> None:
        counts = np.bincount(child[child >= 0], minlength=self.n)
        j = _draw(self.v_cdf, rng)
        surplus = counts / (self.v * self.m + 1.0)
        surplus[(counts < 2) | (np.arange(self.n) == j)] = 0.0
        total = surplus.sum()
        if total <= 0:
            return
        d = _draw(_cdf(surplus / total), rng)
        chutes = np.flatnonzero(child == d) if self.free is None else np.flatnonzero((child == d) & self.free)
        if chutes.size == 0:
            return
        child[int(chutes[rng.integers(chutes.size)])] = j

    def _swap(self, child: IntArray, rng: np.random.Generator) -> None:
        if self.free is None:
            a = int(rng.integers(self.m))
            partners = self.nearest[a][child[self.nearest[a]] != child[a]]
        else:
            if self.free_idx.size == 0:
                return
            a = int(self.free_idx[rng.integers(self.free_idx.size)])
            near = self.nearest[a]
            partners = near[(child[near] != child[a]) & self.free[near]]
        if partners.size == 0:
            return
        b = int(partners[rng.integers(partners.size)])
        child[a], child[b] = child[b], child[a]

    def _closer(self, child: IntArray, rng: np.random.Generator) -> None:
        j = _draw(self.v_cdf, rng)
        own = np.flatnonzero(child == j) if self.free is None else np.flatnonzero((child == j) & self.free)
        if own.size == 0:
            return
        a = int(own[rng.integers(own.size)])
        nearer = (self.ws_dist < self.ws_dist[a]) & (self.v[child] < self.v[j])
        partners = np.flatnonzero(nearer if self.free is None else nearer & self.free)
        if partners.size == 0:
            return
        b = int(partners[rng.integers(partners.size)])
        child[a], child[b] = child[b], child[a]

    def choose(self, weights: Sequence[float], rng: np.random.Generator) -> int:
        """Draws an operator index with probability proportional to ``weights`` (one per operator)."""
        key = tuple(float(x) for x in weights)
        cdf = self._operator_cdf.get(key)
        if cdf is None:  # a run draws with the same weights throughout: computed once
            w = np.asarray(key, dtype=np.float64)
            cdf = self._operator_cdf[key] = _cdf(w / w.sum())
        return _draw(cdf, rng)
