"""The space an optimiser searches: the valid mappings under the chute rules, within a change budget.

Every optimiser draws its candidates through one :class:`SearchSpace`: it mutates only the *free* chutes
(those neither pinned nor disabled), and every candidate passes :meth:`SearchSpace.repair`, the exact repair
onto the problem's volume bounds and chute rules and, with a change budget, onto the ball of ``max_changes``
changed chutes around the mapping in use today (:mod:`tmo.mapping.constrained`). So every mapping a run
evaluates is valid, keeps every pin, leaves every disabled chute out of service and stays within the budget.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.mapping import check_feasible, repair_array
from tmo.mapping.constrained import Repairer, Rules

__all__ = ["SearchSpace"]

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class SearchSpace:
    """Where an optimiser's candidates live (module docs).

    Attributes:
        problem: The problem (its chute rules included).
        delta: Slack factor of the volume bounds.
        n_threads: Threads of batched repairs (None = all cores).
        start: The mapping in use today, or None.
        max_changes: The change budget around ``start``, or None.
    """

    problem: Problem
    delta: float
    n_threads: int | None = None
    start: IntArray | None = None
    max_changes: int | None = None

    @classmethod
    def of(
        cls,
        problem: Problem,
        *,
        delta: float,
        n_threads: int | None,
        start: tuple[int, ...] | None,
        max_changes: int | None,
    ) -> SearchSpace:
        """The space of an optimiser's configuration, checked.

        The bounds must admit a mapping, ``start`` must fit the floor, and the budget must cover the changes
        that the rules and bounds force on ``start``.

        Raises:
            ConfigError: Otherwise (the message says what to change).
        """
        check_feasible(problem, delta)
        center = None
        if start is not None:
            center = np.asarray(start, dtype=np.int64)
            if center.shape != (problem.n_chutes,):
                raise ConfigError(
                    f"the start mapping has {center.size} entries but the floor has {problem.n_chutes} "
                    "chutes; "
                    "is it the mapping of another floor?"
                )
            center.setflags(write=False)
        space = cls(problem, float(delta), n_threads, center, max_changes)
        if center is not None:
            space.repair(center[None, :])  # raises when the budget is below the forced changes
        return space

    @classmethod
    def for_config(cls, problem: Problem, config: Any) -> SearchSpace:
        """:meth:`of` with a configuration's ``delta``, ``n_threads``, ``start`` and ``max_changes``."""
        return cls.of(
            problem,
            delta=config.delta,
            n_threads=config.n_threads,
            start=config.start,
            max_changes=config.max_changes,
        )

    @property
    def free(self) -> BoolArray | None:
        """``[M]`` the chutes a mutation may change (not pinned, not disabled); None when all are free."""
        if not self.problem.disabled and not self.problem.pinned:
            return None
        mask = np.ones(self.problem.n_chutes, dtype=bool)
        mask[self.problem.disabled] = False
        mask[list(self.problem.pinned)] = False
        return mask

    def repair(self, thetas: npt.ArrayLike) -> IntArray:
        """The exact repair of ``[B, M]`` candidates onto the space (see :func:`tmo.mapping.repair_array`).

        Under chute rules or a budget, one :class:`tmo.mapping.constrained.Repairer` serves the whole run:
        the rules are checked once and the solutions of its class models are reused (same results).
        """
        batch = np.asarray(thetas, dtype=np.int64)
        repairer = self._repairer
        if repairer is None:
            return repair_array(
                batch,
                self.problem,
                delta=self.delta,
                n_threads=self.n_threads,
                center=self.start if self.max_changes is not None else None,
                max_changes=self.max_changes,
            )
        return repairer.repair_batch(batch)

    @cached_property
    def _repairer(self) -> Repairer | None:
        """The constrained repair of this space, or None where :func:`tmo.mapping.repair_array` decides."""
        problem = self.problem
        budget = self.max_changes is not None
        if (not problem.disabled and not problem.pinned and not budget) or (budget and self.start is None):
            return None
        rules = Rules.build(
            problem.n_chutes,
            disabled=problem.disabled,
            pinned=problem.pinned,
            center=self.start if budget else None,
            max_changes=self.max_changes,
        )
        return Repairer(problem.n_destinations, check_feasible(problem, self.delta), rules)

    def first(self) -> IntArray | None:
        """The start mapping repaired onto the space (unchanged when it already meets every rule), or None."""
        return None if self.start is None else self.repair(self.start[None, :])[0]
