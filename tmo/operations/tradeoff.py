"""Throughput against the number of changed chutes: one re-optimisation per change budget, re-scored together.

For each budget ``K`` the optimiser runs from the mapping in use today with ``max_changes = K`` (``K = 0`` is
today's mapping itself, as it is, even where it breaks the volume bounds; a budget below the changes that the
chute rules force on it is refused); optionally a run without a budget shows what a full re-optimisation
reaches. Every resulting mapping is then re-scored on
common random numbers against today's (:func:`tmo.compare.compare`, a master seed no optimiser run uses), so
the points differ only by their mappings: each has its throughput, the paired gain over today's mapping with a
95% t-interval, and the number of chutes it changes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tmo._core import Problem
from tmo.compare import compare
from tmo.errors import ConfigError, MappingError
from tmo.mapping import Mapping
from tmo.optim.space import SearchSpace

__all__ = ["RESCORE_SEED", "TradeoffPoint", "tradeoff"]

#: Master seed of the re-scoring simulations (no optimiser run uses it by default).
RESCORE_SEED = 987_654_321


@dataclass(frozen=True)
class TradeoffPoint:
    """One point of the trade-off.

    Attributes:
        max_changes: The budget K (None: the run without a budget).
        mapping: The best mapping the run found (today's for K = 0).
        changed: Chutes it changes from today's mapping.
        throughput: Its re-scored mean throughput (the objective, with scenarios).
        throughput_sem: The standard error of that mean.
        gain: The mean paired gain over today's mapping.
        gain_low: Lower end of the gain's 95% t-interval.
        gain_high: Upper end.
        run_dir: The run folder (None for K = 0).
    """

    max_changes: int | None
    mapping: Mapping
    changed: int
    throughput: float
    throughput_sem: float
    gain: float
    gain_low: float
    gain_high: float
    run_dir: Path | None

    def fields(self) -> dict[str, Any]:
        """The point as JSON fields."""
        return {
            "max_changes": self.max_changes,
            "changed_chutes": self.changed,
            "throughput": self.throughput,
            "throughput_sem": self.throughput_sem,
            "gain": self.gain,
            "gain_low": self.gain_low,
            "gain_high": self.gain_high,
            "run_dir": None if self.run_dir is None else str(self.run_dir),
        }


def tradeoff(
    problem: Problem,
    current: Sequence[int] | np.ndarray[Any, Any],
    budgets: Sequence[int],
    *,
    method: str = "screened-ea",
    config: dict[str, Any] | None = None,
    full: bool = False,
    rescore_sims: int = 20,
    rescore_seed: int = RESCORE_SEED,
    out: Path | str | None = None,
    progress: bool = True,
    n_threads: int | None = None,
) -> list[TradeoffPoint]:
    """Re-optimises from ``current`` under each budget and re-scores the results together (module docs).

    Args:
        problem: The problem (its chute rules and scenarios included).
        current: ``[M]`` the mapping in use today. It may break the volume bounds: it is then the baseline and
            the point K = 0 as it is, and every run's first candidate is its repair. It may break the chute
            rules (a disabled chute with a destination, a pin moved): the baseline is then today's mapping
            with the changes they force, and K = 0 is refused.
        budgets: The change budgets K, each >= 0, listed once.
        method: The optimiser (a :data:`tmo.optim.METHODS` name).
        config: Fields of the optimiser's configuration other than ``start`` and ``max_changes`` (its budget,
            ``seed``, ``objective``...); the same for every run.
        full: Also run without a budget (the point with ``max_changes`` None).
        rescore_sims: Simulations of each mapping in the re-scoring (at least 2).
        rescore_seed: Master seed of the re-scoring.
        out: Folder for the runs (one sub-folder per budget: ``k005``, ..., ``full``); None: fresh folders
            under ``runs/``.
        progress: Show each run's progress bar.
        n_threads: Threads for the runs and the re-scoring (None: all cores).

    Returns:
        One point per budget, in the order given, then the full run's.

    Raises:
        ConfigError: If a budget is negative or repeated, no budget is given, a budget is below the changes
            that the chute rules force on ``current``, or the optimiser's configuration is invalid.
    """
    ks = _check_budgets(budgets, full)
    start = tuple(int(x) for x in np.asarray(current, dtype=np.int64))
    base = {k: v for k, v in (config or {}).items() if k not in ("start", "max_changes")}
    base["n_threads"] = n_threads
    baseline, as_is = _baseline(problem, start, base)
    folder = None if out is None else Path(out)
    runs = _runs(problem, start, ks, full, method, base, folder, progress, baseline, as_is)
    cmp = compare(
        [baseline, *[m.theta for _, m, _ in runs]],
        problem,
        n_sims=rescore_sims,
        seed=rescore_seed,
        n_threads=n_threads,
        objective=str(base.get("objective", "mean")),
        progress=progress,
    )
    current_theta = np.asarray(start, dtype=np.int64)
    return [
        TradeoffPoint(
            k,
            m,
            int((m.theta != current_theta).sum()),
            float(cmp.results[j].mean()[0]),
            float(cmp.results[j].sem()[0]),
            cmp.diff_mean[j],
            cmp.diff_low[j],
            cmp.diff_high[j],
            run_dir,
        )
        for j, (k, m, run_dir) in enumerate(runs, start=1)
    ]


def _check_budgets(budgets: Sequence[int], full: bool) -> list[int]:
    ks = [int(k) for k in budgets]
    if not ks and not full:
        raise ConfigError("give at least one change budget K (e.g. 0 5 10 25 50)")
    if any(k < 0 for k in ks) or len(set(ks)) != len(ks):
        raise ConfigError(f"the change budgets must be distinct integers >= 0, got {ks}")
    return ks


def _runs(
    problem: Problem,
    start: tuple[int, ...],
    ks: list[int],
    full: bool,
    method: str,
    base: dict[str, Any],
    folder: Path | None,
    progress: bool,
    baseline: np.ndarray[Any, Any],
    as_is: bool,
) -> list[tuple[int | None, Mapping, Path | None]]:
    """One run per budget (K = 0: today's mapping, as it is when ``as_is``), then the full run if asked."""
    from tmo.optim import method as named_method

    m = named_method(method)
    runs: list[tuple[int | None, Mapping, Path | None]] = []
    for k in ks:
        if k == 0:  # today's mapping; refused, as every budget, if the chute rules force changes on it
            if not as_is:
                SearchSpace.of(
                    problem, delta=base.get("delta", 1.5), n_threads=None, start=start, max_changes=0
                )
            runs.append((0, Mapping(baseline, problem), None))
            continue
        res = m.run(
            problem,
            m.make_config(**base, start=start, max_changes=k),
            out=None if folder is None else folder / f"k{k:03d}",
            progress=progress,
        )
        runs.append((k, res.best, res.run_dir))
    if full:
        res = m.run(
            problem,
            m.make_config(**base, start=start),
            out=None if folder is None else folder / "full",
            progress=progress,
        )
        runs.append((None, res.best, res.run_dir))
    return runs


def _baseline(
    problem: Problem, start: tuple[int, ...], base: dict[str, Any]
) -> tuple[np.ndarray[Any, Any], bool]:
    """The baseline of the re-scoring, and whether it is today's mapping as it is.

    Today's mapping as it is whenever it can be simulated (its volume bounds may be broken); else, when it
    breaks the chute rules, its repair onto them.
    """
    theta = np.asarray(start, dtype=np.int64)
    try:
        Mapping(theta, problem)
    except MappingError:
        return _repaired(problem, start, base), False
    return theta, True


def _repaired(problem: Problem, start: tuple[int, ...], base: dict[str, Any]) -> np.ndarray[Any, Any]:
    """Today's mapping repaired onto the chute rules and the volume bounds."""
    space = SearchSpace.of(
        problem, delta=base.get("delta", 1.5), n_threads=None, start=start, max_changes=None
    )
    first = space.first()
    assert first is not None
    return first
