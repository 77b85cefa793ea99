"""What an optimisation run returns: :class:`OptimResult`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from tmo.mapping import Mapping
from tmo.summary import SummaryMixin

__all__ = ["OptimResult"]


@dataclass(frozen=True, repr=False)
class OptimResult(SummaryMixin):
    """The result of an optimisation run.

    Attributes:
        best: The best mapping found.
        best_throughput: Its estimated throughput (the optimiser's own estimate: the mean of the simulations
            it was evaluated with).
        n_evals: Mappings evaluated (initial population included).
        history: One dict per iteration (iteration 0 = the initial population) with the columns of
            :data:`tmo.runs.HISTORY_COLUMNS` and the optimiser's own, among them ``sim_s`` (seconds
            spent simulating) where the optimiser records it.
        run_dir: The run folder.
    """

    best: Mapping
    best_throughput: float
    n_evals: int
    history: list[dict[str, float | int]] = field(repr=False)
    run_dir: Path | None
