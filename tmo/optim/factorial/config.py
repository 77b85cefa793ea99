"""The parameters of factorial move screening (:mod:`tmo.optim.factorial.loop`): :class:`FactorialConfig`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from tmo.optim.config import (
    OperationsFields,
    OptimConfig,
    StudyBudget,
    check_bool,
    check_int,
    check_real,
    check_seed,
    check_threads,
    invalid,
)
from tmo.optim.screened.operators import OPERATORS

__all__ = ["FactorialConfig"]

_OWNER = "factorial"


@dataclass(frozen=True, kw_only=True)
class FactorialConfig(OptimConfig, OperationsFields):
    """Parameters of factorial move screening (see :mod:`tmo.optim.factorial.loop` for the method).

    Attributes:
        budget: Simulated timesteps the optimiser may spend (the sum of its simulations' horizons).
        n_moves: K, moves screened per round.
        children: Children per round, as a multiple of K (each simulated once).
        p_include: p, the share of the children that hold each move.
        n_start: Size of the start population (the screened EA's start: screened once, the best promoted).
        n_sims: Simulations of a promoted start mapping and of each new candidate at first.
        rescore: Re-evaluations per candidate of a round, in all (given by OCBA among the candidates and the
            incumbent).
        accept: Posterior probability above which a move joins a candidate (the candidates are the moves
            above each of ``accept`` and the two levels halfway from it to 1), and with which the best
            candidate must lead the incumbent to replace it.
        operator_weights: Probabilities (any scale) of the move kinds ``uniform, move, swap, closer``
            (:mod:`tmo.optim.screened.operators`, one elementary change each).
        control_variates: Take the closed-time noise out of every throughput (as the screened EA does).
        greedy_init: Put the min-dist and cluster greedy mappings into the start population.
        seed: Master seed.
        delta: Slack factor of the volume bounds ``U_j``.
        n_threads: Threads for simulation and repair (None = all cores); results do not depend on it.
        start, max_changes, objective: The mapping in use today, the change budget around it and the
            objective over volume scenarios (:class:`tmo.optim.config.OperationsFields`; off by default).

    Raises:
        ConfigError: If a value is out of range (the message names it and the fix).
    """

    OWNER: ClassVar[str] = _OWNER

    budget: int = 50_000_000
    n_moves: int = 64
    children: float = 2.0
    p_include: float = 0.25
    n_start: int = 20
    n_sims: int = 5
    rescore: int = 24
    accept: float = 0.7
    operator_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    control_variates: bool = True
    greedy_init: bool = True
    seed: int = 0
    delta: float = 1.5
    n_threads: int | None = None

    def __post_init__(self) -> None:
        own = _OWNER
        check_int(own, "budget", self.budget, 1, "give a positive number of simulated timesteps")
        check_int(own, "n_moves", self.n_moves, 1, "screen at least 1 move per round")
        check_real(
            own, "children", self.children, 0.0, "use children > 0 (a multiple of n_moves)", strict=True
        )
        check_real(own, "p_include", self.p_include, 0.0, "use 0 < p_include < 1", strict=True, high=1.0)
        if self.p_include >= 1.0:
            raise invalid(own, "p_include", self.p_include, "use 0 < p_include < 1")
        check_bool(own, "greedy_init", self.greedy_init)
        check_int(own, "n_start", self.n_start, 2 if self.greedy_init else 1, "use n_start >= 2")
        check_int(own, "n_sims", self.n_sims, 2, "use at least 2 simulations per candidate")
        check_int(own, "rescore", self.rescore, 0, "use rescore >= 0 re-evaluations per candidate")
        check_real(own, "accept", self.accept, 0.5, "use 0.5 <= accept < 1", high=1.0)
        if self.accept >= 1.0:
            raise invalid(own, "accept", self.accept, "use 0.5 <= accept < 1")
        ws = self.operator_weights
        ok = isinstance(ws, tuple) and len(ws) == len(OPERATORS)
        if ok:
            try:
                ok = all(float(w) >= 0 for w in ws) and sum(float(w) for w in ws) > 0
            except (TypeError, ValueError):
                ok = False
        if not ok:
            raise invalid(own, "operator_weights", ws, f"give {len(OPERATORS)} weights >= 0, not all 0")
        check_bool(own, "control_variates", self.control_variates)
        check_seed(own, self.seed)
        check_real(own, "delta", self.delta, 0.0, "use a finite delta > 0 (default 1.5)", strict=True)
        check_threads(own, self.n_threads)
        self.check_operations(own)

    @property
    def n_children(self) -> int:
        """Children per round: ``round(children * n_moves)``, at least 2."""
        return max(2, round(self.children * self.n_moves))

    @classmethod
    def from_budget(cls, horizon: int, budget: StudyBudget, **fields: Any) -> FactorialConfig:
        """The configuration with the simulated timesteps of the EA at ``budget`` (``lam`` is not used).

        Raises:
            ConfigError: If a value is out of range.
        """
        timesteps = int(budget.n_evals) * int(budget.n_sims) * int(horizon)
        return cls(budget=timesteps, n_sims=budget.n_sims, **fields)

    def study_budget(self, horizon: int) -> StudyBudget:
        """The EA's budget of the same timesteps (``n_sims`` simulations per mapping, ``n_moves`` a batch)."""
        return StudyBudget(self.budget // (self.n_sims * horizon), self.n_sims, self.n_moves)

    def budget_note(self, horizon: int) -> str | None:
        """The budget in simulated timesteps."""
        evals = self.study_budget(horizon).n_evals
        return f"factorial budget: {self.budget:,} simulated timesteps (the EA's at {evals})"
