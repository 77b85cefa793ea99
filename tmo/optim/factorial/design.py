"""Factorial move screening's statistics: moves around a mapping, a balanced design, a shrinkage fit, OCBA.

- :func:`draw_moves`: ``K`` elementary moves around the incumbent on disjoint chutes (swaps of two chutes'
  destinations and relabels of one chute), chosen so that *every subset* of them gives a valid mapping: a swap
  keeps every destination's chute count, and no destination is touched by two relabels, so a subset changes
  each count by at most one, in a direction each single relabel was checked for.
- :func:`balanced_design`: ``n`` children, each holding each move with probability ``p``, every move in
  exactly ``round(n p)`` of them (Plackett and Burman's balance, drawn at random column by column).
- :func:`fit_additive`: the additive model ``y = mu + sum_k beta_k z_k + e`` with the Gaussian shrinkage
  prior ``beta_k ~ N(0, tau^2)``, ``e ~ N(0, sigma^2)``, ``tau^2`` and ``sigma^2`` by empirical Bayes
  (MacKay's evidence updates, as in Bayesian ridge regression; Tipping, "Sparse Bayesian learning and the
  relevance vector machine", JMLR 2001): the posterior mean and standard deviation of every ``beta_k``.
- :func:`ocba_next`: which alternative the next re-evaluations go to, by the optimal computing budget
  allocation (Chen, Lin, Yucesan and Chick, "Simulation budget allocation for further enhancing the
  efficiency of ordinal optimization", Discrete Event Dynamic Systems 2000).

The idea of screening many factors with few runs by a factorial design and an additive model is the one of
group screening and sequential bifurcation (Wan, Ankenman and Nelson, "Controlled sequential bifurcation",
Operations Research 2006); a Bayesian linear model over binary variables is the surrogate of BOCS (Baptista
and Poloczek, ICML 2018).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from tmo.optim.screened.operators import OPERATORS, Operators

__all__ = ["Fit", "Move", "apply_moves", "balanced_design", "draw_moves", "fit_additive", "ocba_next"]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Tries to draw each move before a round settles for fewer.
_TRIES = 20


@dataclass(frozen=True)
class Move:
    """An elementary change of the incumbent: ``chutes`` get destinations ``new``.

    Attributes:
        chutes: The chutes it changes (one for a relabel, two for a swap).
        new: Their destinations after the move.
        operator: The index in :data:`tmo.optim.screened.operators.OPERATORS` of the operator that drew it.
    """

    chutes: tuple[int, ...]
    new: tuple[int, ...]
    operator: int


def draw_moves(
    theta: IntArray,
    k: int,
    ops: Operators,
    weights: tuple[float, ...],
    bounds: IntArray,
    rng: np.random.Generator,
) -> list[Move]:
    """Up to ``k`` moves around ``theta`` on disjoint chutes, every subset of which is valid (module docs).

    Args:
        theta: ``[M]`` the incumbent (valid).
        k: Moves wanted.
        ops: The operators (built with ``p = 1``: one elementary change per draw).
        weights: Operator probabilities (one per :data:`OPERATORS` entry).
        bounds: ``[N]`` the volume bounds ``U_j``.
        rng: The generator drawn from.

    Returns:
        The moves (fewer than ``k`` when the floor offers no more after repeated tries).
    """
    n = len(bounds)
    counts = np.bincount(theta[theta >= 0], minlength=n)
    used_chutes: set[int] = set()
    relabelled: set[int] = set()  # destinations some relabel already touches
    moves: list[Move] = []
    for _ in range(k):
        for _try in range(_TRIES):
            op = ops.choose(weights, rng)
            child = ops.mutate(theta, OPERATORS[op], rng)
            changed = np.flatnonzero(child != theta)
            if changed.size == 0 or changed.size > 2 or used_chutes.intersection(int(c) for c in changed):
                continue
            if changed.size == 1:  # a relabel: each destination touched once, its bounds kept
                c = int(changed[0])
                old, new = int(theta[c]), int(child[c])
                if old in relabelled or new in relabelled or counts[old] < 2 or counts[new] + 1 > bounds[new]:
                    continue
                relabelled.update((old, new))
            elif sorted(theta[changed].tolist()) != sorted(child[changed].tolist()):
                continue  # two chutes changed, but not a swap
            used_chutes.update(int(c) for c in changed)
            moves.append(Move(tuple(int(c) for c in changed), tuple(int(child[c]) for c in changed), op))
            break
    return moves


def balanced_design(n: int, k: int, p: float, rng: np.random.Generator) -> BoolArray:
    """``[n, k]`` inclusion of move ``j`` in child ``i``: every column has ``round(n p)`` ones (1 to n - 1).

    A row that holds no move takes one from the row that holds the most (same column, so the balance stays),
    so that every child differs from the incumbent where the design allows it.
    """
    ones = min(max(round(n * p), 1), max(n - 1, 1))
    z = np.zeros((n, k), dtype=bool)
    for j in range(k):
        z[rng.permutation(n)[:ones], j] = True
    for i in np.flatnonzero(~z.any(axis=1)):
        r = int(np.argmax(z.sum(axis=1)))
        if z[r].sum() < 2:
            break
        j = int(np.flatnonzero(z[r])[0])
        z[r, j], z[i, j] = False, True
    return z


def apply_moves(theta: IntArray, moves: list[Move], z: BoolArray) -> IntArray:
    """``[n, M]`` the children: ``theta`` with the moves of each row of ``z`` applied."""
    children = np.repeat(theta[None, :], len(z), axis=0)
    for j, move in enumerate(moves):
        rows = np.flatnonzero(z[:, j])
        for c, d in zip(move.chutes, move.new, strict=True):
            children[rows, c] = d
    return children


def holds(children: IntArray, moves: list[Move]) -> BoolArray:
    """``[n, k]`` whether each child carries each move (after a repair that may have undone some)."""
    z = np.ones((len(children), len(moves)), dtype=bool)
    for j, move in enumerate(moves):
        for c, d in zip(move.chutes, move.new, strict=True):
            z[:, j] &= children[:, c] == d
    return z


@dataclass(frozen=True)
class Fit:
    """The posterior of the additive model's move effects.

    Attributes:
        mean: ``[k]`` posterior means of the effects ``beta``.
        sd: ``[k]`` their posterior standard deviations.
        sigma: The residual standard deviation (one simulation's noise).
        tau: The prior standard deviation of an effect (fitted).
    """

    mean: FloatArray
    sd: FloatArray
    sigma: float
    tau: float

    def p_positive(self) -> FloatArray:
        """``[k]`` the posterior probability that each effect is above 0."""
        z = self.mean / np.maximum(self.sd, 1e-12)
        return np.array([0.5 * math.erfc(-x / math.sqrt(2.0)) for x in z], dtype=np.float64)


def fit_additive(z: BoolArray, y: FloatArray, *, iterations: int = 100) -> Fit:
    """Fits ``y = mu + z beta + e`` with ``beta ~ N(0, tau^2)`` by empirical Bayes (module docs).

    Args:
        z: ``[n, k]`` which moves each observation's mapping holds (rows of zeros: the incumbent).
        y: ``[n]`` the observations (one simulation each).
        iterations: Evidence updates of ``tau^2`` and ``sigma^2``.

    Returns:
        The posterior of ``beta`` (the intercept ``mu`` is not shrunk: the data are centred).
    """
    x = z.astype(np.float64)
    n, k = x.shape
    xc, yc = x - x.mean(axis=0), y - y.mean()
    xtx, xty = xc.T @ xc, xc.T @ yc
    sigma2 = max(float(yc.var()), 1e-12)
    tau2 = sigma2 / max(n, 1)
    eye = np.eye(k)
    for _ in range(iterations):
        cov = np.linalg.inv(xtx / sigma2 + eye / tau2)
        mean = cov @ xty / sigma2
        gamma = float(k - np.trace(cov) / tau2)
        new_tau2 = max(float(mean @ mean) / max(gamma, 1e-9), 1e-12)
        resid = yc - xc @ mean
        new_sigma2 = max(float(resid @ resid) / max(n - 1 - gamma, 1.0), 1e-12)
        done = abs(new_tau2 - tau2) <= 1e-9 * tau2 and abs(new_sigma2 - sigma2) <= 1e-9 * sigma2
        tau2, sigma2 = new_tau2, new_sigma2
        if done:
            break
    cov = np.linalg.inv(xtx / sigma2 + eye / tau2)
    mean = cov @ xty / sigma2
    return Fit(mean, np.sqrt(np.maximum(np.diag(cov), 0.0)), math.sqrt(sigma2), math.sqrt(tau2))


def ocba_next(means: FloatArray, counts: IntArray, sd: float) -> int:
    """The alternative the next re-evaluations should go to (OCBA; a common noise ``sd``).

    With ``b`` the best by mean and ``d_i = mean_b - mean_i``, OCBA's allocation is ``N_i ~ (sd / d_i)^2``
    for the others and ``N_b = sd * sqrt(sum_i N_i^2 / sd^2)``; the alternative furthest below its share of
    the simulations so far (plus one batch) is next.
    """
    b = int(np.argmax(means))
    gaps = np.maximum(means[b] - means, 1e-6 * max(sd, 1e-12))
    share = (sd / gaps) ** 2
    share[b] = 0.0
    share[b] = math.sqrt(float((share**2).sum()))
    total = float(counts.sum()) + 1.0
    target = share / share.sum() * total
    return int(np.argmax(target - counts))
