"""A cheap surrogate for ranking children before they are simulated: geometric features and a ridge fit.

:class:`GeoFeatures` describes a mapping by five volume-weighted sums over its destinations (``v_d`` the
weights normalised over all N entries, the recirculation destination left out):

0. ``near1``: the mean over workstations of the walking distance to the destination's nearest chute;
1. ``near3``: the same for the mean of its (up to) three nearest chutes, the ones robots use when the
   nearest is closed;
2. ``closed``: the expected closed time of one of its chutes, ``closed_coef * x_d^2 + closed_base +
   closed_noise_mean`` (``x_d`` its chutes' spread, :func:`tmo.measures.destination_spreads`; SPEC section 4);
3. ``per_chute``: ``1 / c_d`` for ``c_d`` chutes (how much each closure takes away);
4. ``closed_share``: ``closed / c_d``.

:class:`RidgeSurrogate` learns, online, a linear map from a child's feature *differences* to its parent
to the difference of their simulated throughputs, and predicts it for new children. Fitting uses every
screened child so far, so the model follows the search as the incumbent changes.

The distances are the floor's own shortest-path tables (:meth:`tmo.Floor.distance`, workstation to chute
endpoint). Features of a child are computed incrementally from its parent's: only the destinations whose
chute sets changed are recomputed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.measures import destination_spreads

__all__ = ["FEATURES", "GeoFeatures", "RidgeSurrogate"]

#: The feature names, in column order.
FEATURES = ("near1", "near3", "closed", "per_chute", "closed_share")

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


class GeoFeatures:
    """The geometric features of mappings of one problem, with the floor's distances computed once.

    Args:
        problem: The problem (its floor's workstations, chute endpoints and chute positions, its weights
            and its closed-time parameters).
    """

    def __init__(self, problem: Problem) -> None:
        floor = problem.floor
        self.n, self.m = problem.n_destinations, problem.n_chutes
        w = np.asarray(problem.weights, dtype=np.float64)
        self.v = w / w.sum()
        big = float(floor.rows * floor.cols)
        dist = np.empty((len(floor.workstations), self.m), dtype=np.float64)
        for i, ws in enumerate(floor.workstations):
            for c in range(self.m):
                ds = [floor.distance(int(ws), int(e)) for e in floor.endpoints_of(c)]
                reach = [d for d in ds if d is not None]
                dist[i, c] = min(reach) if reach else big
        self.dist = dist
        self.problem = problem
        cfg = problem.config
        self.coef, self.base = float(cfg.closed_coef), float(cfg.closed_base) + float(cfg.closed_noise_mean)

    def per_destination(self, theta: IntArray, dests: Sequence[int] | None = None) -> FloatArray:
        """``[N, 5]`` unweighted features of each destination (rows of ``dests`` only, others 0).

        ``theta`` is a valid mapping (every destination has a chute; :class:`tmo.MappingError` otherwise, from
        :func:`tmo.measures.destination_spreads`). The recirculation destination ``N - 1`` gets a zero row.
        """
        theta = np.asarray(theta, dtype=np.int64)
        spread = destination_spreads(self.problem, theta)
        out = np.zeros((self.n, len(FEATURES)), dtype=np.float64)
        for d in range(self.n - 1) if dests is None else dests:
            if d >= self.n - 1:
                continue
            cs = np.flatnonzero(theta == d)
            near = np.sort(self.dist[:, cs], axis=1)
            closed = self.coef * float(spread[d]) ** 2 + self.base
            out[d] = (
                near[:, 0].mean(),
                near[:, : min(3, cs.size)].mean(),
                closed,
                1.0 / cs.size,
                closed / cs.size,
            )
        return out

    def total(self, rows: FloatArray) -> FloatArray:
        """The mapping's features ``[5]``: the volume-weighted sum of :meth:`per_destination` rows."""
        return np.asarray(self.v @ rows, dtype=np.float64)

    def child_delta(self, parent: IntArray, rows: FloatArray, child: IntArray) -> FloatArray:
        """The features of ``child`` minus those of ``parent`` (whose :meth:`per_destination` is ``rows``)."""
        changed = np.flatnonzero(np.asarray(child) != np.asarray(parent))
        if changed.size == 0:
            return np.zeros(len(FEATURES), dtype=np.float64)
        dests = sorted({int(d) for d in parent[changed]} | {int(d) for d in child[changed]})
        new = self.per_destination(child, dests)
        idx = np.asarray(dests, dtype=np.int64)
        return np.asarray(self.v[idx] @ (new[idx] - rows[idx]), dtype=np.float64)


class RidgeSurrogate:
    """Online ridge regression of throughput differences on feature differences.

    Args:
        alpha: Ridge penalty on the standardised coefficients (> 0).
        min_rows: Rows needed before :meth:`ready` (at least the number of features + 1).

    Raises:
        ConfigError: If ``alpha`` is not a finite number > 0 or ``min_rows`` is too small.
    """

    def __init__(self, alpha: float = 1.0, min_rows: int = 40) -> None:
        if not (np.isfinite(alpha) and alpha > 0):
            raise ConfigError(f"invalid surrogate alpha = {alpha!r}: use a finite number > 0")
        if min_rows < len(FEATURES) + 1:
            raise ConfigError(f"invalid surrogate min_rows = {min_rows}: use at least {len(FEATURES) + 1}")
        self.alpha, self.min_rows = float(alpha), int(min_rows)
        self.x: list[list[float]] = []
        self.y: list[float] = []
        self._coef: FloatArray | None = None

    def add(self, x: FloatArray, y: float) -> None:
        """Adds one observation: a child's feature differences and its throughput difference."""
        self.x.append([float(a) for a in x])
        self.y.append(float(y))
        self._coef = None

    def ready(self) -> bool:
        """Whether there are at least ``min_rows`` observations."""
        return len(self.y) >= self.min_rows

    def _fit(self) -> FloatArray:
        x, y = np.asarray(self.x), np.asarray(self.y)
        mu, sd = x.mean(axis=0), x.std(axis=0)
        sd[sd == 0] = 1.0
        z = (x - mu) / sd
        ym = y.mean()
        beta = np.linalg.solve(z.T @ z + self.alpha * np.eye(z.shape[1]), z.T @ (y - ym))
        coef = beta / sd
        return np.concatenate([[ym - mu @ coef], coef])

    def predict(self, x: FloatArray) -> FloatArray:
        """Predicted throughput differences of the rows of ``x`` ``[B, 5]`` (0 before :meth:`ready`)."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        if not self.ready():
            return np.zeros(x.shape[0])
        if self._coef is None:
            self._coef = self._fit()
        return np.asarray(self._coef[0] + x @ self._coef[1:], dtype=np.float64)

    def state(self) -> dict[str, list[list[float]] | list[float]]:
        """The observations, for a checkpoint."""
        return {"x": [list(r) for r in self.x], "y": list(self.y)}

    def load(self, state: dict[str, list[list[float]] | list[float]]) -> None:
        """Restores the observations of :meth:`state`."""
        self.x = [[float(a) for a in r] for r in state["x"]]  # type: ignore[union-attr]
        self.y = [float(a) for a in state["y"]]  # type: ignore[arg-type]
        self._coef = None
