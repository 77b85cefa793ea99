"""What every optimiser's configuration shares: one way to check a value, and the run folder round trip.

Each optimiser's parameters are a frozen, keyword-only dataclass that derives from :class:`OptimConfig` and
checks its fields in ``__post_init__`` with the functions below, so that every bad value reads the same way::

    invalid <optimiser> parameter <name> = <value>: <how to fix it>

:meth:`OptimConfig.to_dict` and :meth:`OptimConfig.from_dict` give the JSON form stored in a run folder's
``config.json``; tuple fields come back as tuples.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping as MappingABC
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, ClassVar, TypeVar

from tmo.errors import ConfigError
from tmo.runs.checkpoint import OPERATIONS_DEFAULTS

__all__ = [
    "OPERATIONS_DEFAULTS",
    "OperationsFields",
    "OptimConfig",
    "StudyBudget",
    "check_bool",
    "check_int",
    "check_real",
    "check_seed",
    "check_threads",
    "invalid",
    "json_tuples",
]

_C = TypeVar("_C", bound="OptimConfig")


def invalid(owner: str, name: str, value: object, fix: str) -> ConfigError:
    """The error of a bad parameter, in the one message style of every optimiser.

    Args:
        owner: The optimiser, as users know it (``"EA"``, ``"MAP-Elites"``, ``"screened-EA"``).
        name: The parameter.
        value: The value given.
        fix: What to give instead.

    Returns:
        ``ConfigError("invalid <owner> parameter <name> = <value!r>: <fix>")``.
    """
    return ConfigError(f"invalid {owner} parameter {name} = {value!r}: {fix}")


def check_int(owner: str, name: str, value: object, low: int, fix: str, *, high: int | None = None) -> None:
    """Checks that ``value`` is an integer (not a bool) in ``[low, high]``.

    Raises:
        ConfigError: Otherwise (:func:`invalid`).
    """
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise invalid(owner, name, value, fix)
    if int(value) < low or (high is not None and int(value) > high):
        raise invalid(owner, name, value, fix)


def check_real(
    owner: str,
    name: str,
    value: object,
    low: float,
    fix: str,
    *,
    strict: bool = False,
    high: float | None = None,
) -> None:
    """Checks that ``value`` is a finite real (not a bool) of at least ``low`` (above it with ``strict``).

    Args:
        owner: The optimiser.
        name: The parameter.
        value: The value given.
        low: The lower bound.
        fix: What to give instead.
        strict: Require ``value > low``.
        high: An inclusive upper bound, if any.

    Raises:
        ConfigError: Otherwise (:func:`invalid`).
    """
    ok = isinstance(value, Real) and not isinstance(value, bool)
    if ok:
        x = float(value)  # type: ignore[arg-type]
        ok = math.isfinite(x) and (x > low if strict else x >= low) and (high is None or x <= high)
    if not ok:
        raise invalid(owner, name, value, fix)


def check_bool(owner: str, name: str, value: object) -> None:
    """Checks that ``value`` is ``True`` or ``False``.

    Raises:
        ConfigError: Otherwise (:func:`invalid`).
    """
    if not isinstance(value, bool):
        raise invalid(owner, name, value, "use True or False")


def check_seed(owner: str, value: object) -> None:
    """Checks a master seed: an integer in ``0 <= seed < 2**64``.

    Raises:
        ConfigError: Otherwise (:func:`invalid`).
    """
    check_int(owner, "seed", value, 0, "use an integer in 0 <= seed < 2**64", high=2**64 - 1)


def check_threads(owner: str, value: object) -> None:
    """Checks ``n_threads``: None (all cores) or at least 1.

    Raises:
        ConfigError: Otherwise (:func:`invalid`).
    """
    if value is not None:
        check_int(owner, "n_threads", value, 1, "use at least 1 thread, or None for all cores")


@dataclass(frozen=True)
class StudyBudget:
    """A budget stated the study's way: ``n_evals`` mappings, ``n_sims`` simulations each, ``lam`` a batch.

    Each optimiser's configuration translates it into its own terms (:meth:`OptimConfig.from_budget`) and
    back (:meth:`OptimConfig.study_budget`).

    Attributes:
        n_evals: Mappings evaluated (N_eval).
        n_sims: Simulations per mapping (N_e).
        lam: Mappings per iteration (lambda), or None for the optimiser's own default.
    """

    n_evals: int
    n_sims: int
    lam: int | None = None


class OptimConfig:
    """The JSON round trip of an optimiser's configuration (a frozen dataclass deriving from this).

    Class attributes:
        OWNER: The optimiser's name in error messages.
    """

    OWNER: ClassVar[str] = "optimiser"

    @classmethod
    def from_budget(cls: type[_C], horizon: int, budget: StudyBudget, **fields: Any) -> _C:
        """The configuration that spends ``budget`` (the default: its ``n_evals``, ``n_sims`` and ``lam``).

        Args:
            horizon: The problem's horizon T (what one simulation costs in timesteps).
            budget: The budget.
            **fields: Other fields of the configuration.

        Raises:
            ConfigError: If a value is out of range.
        """
        values: dict[str, Any] = {"n_evals": budget.n_evals, "n_sims": budget.n_sims}
        if budget.lam is not None:
            values["lam"] = budget.lam
        return cls(**values, **fields)

    def study_budget(self, horizon: int) -> StudyBudget:
        """The budget this configuration spends, stated the study's way (:meth:`from_budget` inverted)."""
        values = self.__dict__
        return StudyBudget(int(values["n_evals"]), int(values["n_sims"]), int(values["lam"]))

    def fields(self) -> dict[str, Any]:
        """The configuration's fields and values, as given to its class (tuples stay tuples)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    def budget_note(self, horizon: int) -> str | None:
        """A line on how the optimiser counts its budget, where it differs from the study's (else None)."""
        return None

    def to_dict(self) -> dict[str, Any]:
        """The configuration as JSON-ready values (as stored in the run folder's ``config.json``)."""
        out = dataclasses.asdict(self)  # type: ignore[call-overload]
        # the optimiser's own fields first, the day-to-day ones (if the class has them) last
        own = [k for k in out if k not in OPERATIONS_DEFAULTS]
        order = own + [k for k in out if k in OPERATIONS_DEFAULTS]
        return {k: _lists(out[k]) for k in order}

    @classmethod
    def from_dict(cls: type[_C], data: MappingABC[str, Any]) -> _C:
        """Rebuilds a configuration from :meth:`to_dict` output (JSON lists become tuples).

        Missing fields get their defaults.

        Raises:
            ConfigError: If ``data`` has unknown keys or a value is out of range.
        """
        known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(
                f"unknown {cls.__name__} field(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}"
            )
        return cls(**{k: json_tuples(v) for k, v in data.items()})


def _lists(value: Any) -> Any:
    """Tuples (nested too) as lists: what JSON stores."""
    return [_lists(v) for v in value] if isinstance(value, (tuple, list)) else value


def json_tuples(value: Any) -> Any:
    """JSON lists back to tuples: the configurations' sequence fields are tuples."""
    return tuple(json_tuples(v) for v in value) if isinstance(value, list) else value


@dataclass(frozen=True, kw_only=True)
class OperationsFields:
    """The day-to-day fields every optimiser's configuration has (all off by default).

    Attributes:
        start: The mapping in use today (``M`` destinations, ``-1`` for disabled chutes), or None. The run's
            first candidate is this mapping (repaired onto the problem's chute rules if it breaks them).
        max_changes: At most this many chutes may differ from ``start`` in any candidate the optimiser
            considers (needs ``start``); None: no budget.
        objective: For a problem with volume scenarios: ``"mean"``, ``"worst"`` or ``"cvar:A"``
            (:mod:`tmo.operations.objective`); ignored without scenarios.
    """

    start: tuple[int, ...] | None = None
    max_changes: int | None = None
    objective: str = "mean"

    def check_operations(self, owner: str) -> None:
        """Checks the three fields.

        Raises:
            ConfigError: If ``start`` is not a sequence of integers, ``max_changes`` is negative or given
                without ``start``, or ``objective`` is unknown.
        """
        from tmo.problem.objective import Objective

        if self.start is not None:
            ok = isinstance(self.start, tuple) and all(
                isinstance(x, Integral) and not isinstance(x, bool) for x in self.start
            )
            if not ok or not self.start:
                raise invalid(owner, "start", self.start, "give the current mapping as a tuple of M integers")
        if self.max_changes is not None:
            check_int(owner, "max_changes", self.max_changes, 0, "use a number of changed chutes >= 0")
            if self.start is None:
                raise invalid(
                    owner,
                    "max_changes",
                    self.max_changes,
                    "give start too: the budget counts changes from it",
                )
        try:
            Objective.parse(self.objective)
        except ConfigError as e:
            raise invalid(owner, "objective", self.objective, str(e)) from None
