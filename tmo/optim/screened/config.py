"""The parameters of the screened EA (:mod:`tmo.optim.screened.loop`): :class:`ScreenedEAConfig`.

Twelve fields, the ones worth tuning. The method's other constants (one screening simulation per child, the
incumbent's re-evaluation and the close-lead check) are fixed: measurement found no setting that gained.
"""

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

__all__ = [
    "CLOSE_SIMS",
    "CLOSE_Z",
    "INCUMBENT_SIMS",
    "MAX_INCUMBENT_SIMS",
    "NEIGHBOURS",
    "SCREEN_SIMS",
    "ScreenedEAConfig",
]

_OWNER = "screened-EA"

#: Simulations (full horizon) of every child in the screening.
SCREEN_SIMS = 1
#: Fresh simulations of the incumbent per iteration ...
INCUMBENT_SIMS = 2
#: ... while it has fewer than this many.
MAX_INCUMBENT_SIMS = 40
#: Extra simulations of a challenger whose lead over the incumbent is within :data:`CLOSE_Z` standard errors.
CLOSE_SIMS = 5
#: See :data:`CLOSE_SIMS`.
CLOSE_Z = 1.0
#: Nearest chutes a ``swap`` partner is drawn from.
NEIGHBOURS = 8


def _check_weights(ws: object) -> None:
    if (
        not isinstance(ws, tuple)
        or len(ws) != len(OPERATORS)
        or not all(
            isinstance(w, (int, float)) and not isinstance(w, bool) and 0 <= w < float("inf") for w in ws
        )
        or sum(ws) <= 0
    ):
        raise invalid(
            _OWNER,
            "operator_weights",
            ws,
            f"give a tuple of {len(OPERATORS)} finite weights >= 0 ({', '.join(OPERATORS)}), not all 0",
        )


@dataclass(frozen=True, kw_only=True)
class ScreenedEAConfig(OptimConfig, OperationsFields):
    """Parameters of the screened EA (see :mod:`tmo.optim.screened.loop` for the algorithm).

    Attributes:
        budget: Simulated timesteps the optimiser may spend (sum of the horizons of all its simulations);
            the default is that of the study's EA at 2,000 mappings x 5 simulations x T = 5,000.
        lam: Children per iteration.
        n_start: Size of the start population (None: ``lam``).
        n_promote: Children promoted from the screening to ``n_sims`` fresh full simulations.
        n_sims: Simulations of a promoted child (its estimate's sample size).
        operator_weights: Probabilities (any scale) of the operators ``uniform, move, swap, closer``
            (:mod:`tmo.optim.screened.operators`).
        p_mutation: p of the geometric number of elementary changes of every operator (mean ``1 / p``).
        control_variates: Subtract from every simulated throughput the part explained by the closed-time
            noise that simulation drew (:mod:`tmo.optim.screened.controls`; the coefficients fitted online).
            The estimates stay unbiased and their variance drops. Nothing changes when ``closed_noise_mean``
            is 0.
        greedy_init: Put the min-dist and cluster greedy mappings into the start population.
        seed: Master seed.
        delta: Slack factor of the repair's volume bounds ``U_j``.
        n_threads: Threads for simulation and repair (None = all cores); results do not depend on it.
        start, max_changes, objective: The mapping in use today, the change budget around it and the
            objective over volume scenarios (:class:`tmo.optim.config.OperationsFields`; off by default).

    Raises:
        ConfigError: If a value is out of range (the message names it and the fix).
    """

    OWNER: ClassVar[str] = _OWNER
    budget: int = 50_000_000
    lam: int = 10
    n_start: int | None = 20
    n_promote: int = 2
    n_sims: int = 5
    operator_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    p_mutation: float = 0.5
    control_variates: bool = True
    greedy_init: bool = True
    seed: int = 0
    delta: float = 1.5
    n_threads: int | None = None

    def __post_init__(self) -> None:
        check_bool(_OWNER, "greedy_init", self.greedy_init)
        check_bool(_OWNER, "control_variates", self.control_variates)
        check_int(_OWNER, "budget", self.budget, 1, "give a positive number of simulated timesteps")
        check_int(
            _OWNER, "lam", self.lam, 2 if self.greedy_init else 1, "use lam >= 2 (>= 1 without greedy_init)"
        )
        check_int(_OWNER, "n_sims", self.n_sims, 1, "use at least 1 full simulation per promoted child")
        check_int(_OWNER, "n_promote", self.n_promote, 1, "promote at least 1 child")
        if self.n_promote > self.lam:
            raise invalid(
                _OWNER, "n_promote", self.n_promote, f"at most lam = {self.lam} children can be promoted"
            )
        if self.n_start is not None:
            fix = f"use n_start >= n_promote = {self.n_promote} (and >= 2 with greedy_init), or None for lam"
            check_int(_OWNER, "n_start", self.n_start, max(2 if self.greedy_init else 1, self.n_promote), fix)
        _check_weights(self.operator_weights)
        check_real(
            _OWNER, "p_mutation", self.p_mutation, 0.0, "use 0 < p_mutation <= 1", strict=True, high=1.0
        )
        check_seed(_OWNER, self.seed)
        check_real(_OWNER, "delta", self.delta, 0.0, "use a finite delta > 0 (default 1.5)", strict=True)
        check_threads(_OWNER, self.n_threads)
        self.check_operations(_OWNER)

    @property
    def start_size(self) -> int:
        """The size of the start population: ``n_start``, or ``lam`` when that is None."""
        return self.lam if self.n_start is None else self.n_start

    @staticmethod
    def budget_of(n_evals: int, n_sims: int, horizon: int) -> int:
        """The timesteps of ``n_evals`` mappings x ``n_sims`` simulations x ``horizon`` (the EA's budget)."""
        return int(n_evals) * int(n_sims) * int(horizon)

    @classmethod
    def from_budget(cls, horizon: int, budget: StudyBudget, **fields: Any) -> ScreenedEAConfig:
        """The configuration with the simulated timesteps of the EA at ``budget`` (:meth:`budget_of`).

        Args:
            horizon: The problem's horizon T.
            budget: The EA's budget (``lam`` None: this method's own default).
            **fields: Other fields.

        Raises:
            ConfigError: If a value is out of range.
        """
        values: dict[str, Any] = {"budget": cls.budget_of(budget.n_evals, budget.n_sims, horizon)}
        values["n_sims"] = budget.n_sims
        if budget.lam is not None:
            values["lam"] = budget.lam
        return cls(**values, **fields)

    def study_budget(self, horizon: int) -> StudyBudget:
        """The EA's budget of the same timesteps: ``budget // (n_sims * horizon)`` mappings."""
        return StudyBudget(self.budget // (self.n_sims * horizon), self.n_sims, self.lam)

    def budget_note(self, horizon: int) -> str | None:
        """The budget in simulated timesteps, and the EA's evaluations it equals."""
        evals = self.study_budget(horizon).n_evals
        return f"screened-ea budget: {self.budget:,} simulated timesteps (the EA's at {evals})"
