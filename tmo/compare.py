"""Paired comparison of mappings: every mapping simulated on the same random streams, differences tested.

Common random numbers: mapping ``i`` of :func:`compare` gets the streams ``(seed, 0, s)`` for ``s < n_sims``,
the same as every other mapping, so the task arrivals, destinations and closed times a simulation draws are
shared as far as the mappings let them be, and the difference of two mappings' throughputs has far less
variance than that of independent estimates. Each mapping after the first is compared with the first: the mean
of the paired differences, its 95% t-interval and a paired t-test (``scipy.stats.ttest_rel``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.evaluate import BatchResult, evaluate_batch
from tmo.extras import require
from tmo.mapping import Mapping

__all__ = ["Comparison", "compare"]


@dataclass(frozen=True)
class Comparison:
    """The paired comparison of mappings with the first (the baseline), on common random numbers.

    Attributes:
        results: Each mapping's simulations (``B = 1`` each, the same streams for all).
        changed: For each mapping, the chutes whose destination differs from the baseline's.
        diff_mean: Mean paired difference of throughput to the baseline (0 for the baseline).
        diff_low: Lower end of its 95% t-interval.
        diff_high: Upper end.
        p_value: Two-sided p-value of the paired t-test (1 for the baseline; 0 when every pair differs by the
            same non-zero amount).
    """

    results: list[BatchResult] = field(repr=False)
    changed: list[npt.NDArray[np.int64]] = field(repr=False)
    diff_mean: list[float]
    diff_low: list[float]
    diff_high: list[float]
    p_value: list[float]

    def rows(self) -> list[dict[str, Any]]:
        """One dict per mapping: throughput, recirculation, closures, changed chutes, paired statistics."""
        out = []
        for i, r in enumerate(self.results):
            out.append(
                {
                    "throughput": float(r.mean("throughput")[0]),
                    "throughput_sem": float(r.sem("throughput")[0]),
                    "recirculation_rate": float(r.mean("recirculation_rate")[0]),
                    "closures": float(np.mean(r.closures)),
                    "changed_chutes": int(self.changed[i].size),
                    "diff_mean": self.diff_mean[i],
                    "diff_low": self.diff_low[i],
                    "diff_high": self.diff_high[i],
                    "p_value": self.p_value[i],
                }
            )
        return out


def compare(
    mappings: Sequence[Mapping | npt.ArrayLike],
    problem: Problem | None = None,
    *,
    n_sims: int = 20,
    seed: int = 0,
    n_threads: int | None = None,
    objective: str = "mean",
    progress: bool = False,
) -> Comparison:
    """Simulates every mapping on the same streams and compares each with the first.

    Args:
        mappings: Two or more valid mappings of one problem; the first is the baseline.
        problem: Their problem (None: the first :class:`Mapping`'s).
        n_sims: Simulations per mapping (the pairs of the test); at least 2.
        seed: Master seed.
        n_threads: Threads per batch (None: all cores).
        objective: How a problem's volume scenarios combine (``"mean"``, ``"worst"``, ``"cvar:A"``); the
            compared throughput is that objective (ignored without scenarios).
        progress: Show a progress bar over the mappings (on stderr).

    Returns:
        The :class:`Comparison`.

    Raises:
        ConfigError: If fewer than two mappings or simulations are given, or the mappings' problems differ.
        MappingError: If a mapping is invalid.
    """
    if len(mappings) < 2:
        raise ConfigError(f"compare needs at least two mappings, got {len(mappings)}")
    if isinstance(n_sims, bool) or not isinstance(n_sims, int) or n_sims < 2:
        raise ConfigError(
            f"invalid parameter n_sims = {n_sims!r}: a paired test needs at least 2 simulations"
        )
    require("scipy", "the paired test of tmo compare")
    from scipy import stats

    if problem is None:
        first = mappings[0]
        if not isinstance(first, Mapping):
            raise ConfigError("give the problem, or Mapping objects that carry it")
        problem = first.problem
    thetas = [np.asarray(m.theta if isinstance(m, Mapping) else m, dtype=np.int64) for m in mappings]
    from tqdm import tqdm

    results = [
        evaluate_batch(
            t[None, :], problem, n_sims=n_sims, seed=seed, n_threads=n_threads, objective=objective
        )
        for t in tqdm(thetas, desc="comparing", unit="mapping", disable=not progress, leave=False)
    ]
    base = results[0].throughput[0]
    means, lows, highs, ps = [], [], [], []
    for r in results:
        d = r.throughput[0] - base
        mean = float(d.mean())
        sem = float(d.std(ddof=1) / math.sqrt(d.size))
        half = float(stats.t.ppf(0.975, d.size - 1)) * sem
        means.append(mean)
        lows.append(mean - half)
        highs.append(mean + half)
        if sem == 0:
            ps.append(1.0 if mean == 0 else 0.0)  # every pair differs by the same amount
        else:
            ps.append(float(stats.ttest_rel(r.throughput[0], base).pvalue))
    changed = [np.flatnonzero(t != thetas[0]).astype(np.int64) for t in thetas]
    return Comparison(results, changed, means, lows, highs, ps)
