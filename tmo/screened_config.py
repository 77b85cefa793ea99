"""The parameters of the screened EA (:mod:`tmo.screened_ea`): :class:`ScreenedEAConfig`."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping as MappingABC
from dataclasses import dataclass
from typing import Any

import numpy as np

from tmo.errors import ConfigError, check_int
from tmo.screened_ops import OPERATORS

__all__ = ["EARLIER_VALUES", "ScreenedEAConfig"]

#: Fields whose default is not the behaviour of the tmo that came before them, with that earlier value: a
#: run folder written before such a field existed ran with this value, not with today's default.
EARLIER_VALUES: dict[str, Any] = {"control_variates": False}


def _int(name: str, value: object, low: int, fix: str) -> None:
    check_int("screened-EA", name, value, low, fix)


def _real(name: str, value: object, low: float, fix: str, *, strict: bool = False) -> None:
    ok = isinstance(value, (int, float, np.floating)) and not isinstance(value, bool)
    if ok:
        x = float(value)  # type: ignore[arg-type]
        ok = math.isfinite(x) and (x > low if strict else x >= low)
    if not ok:
        raise ConfigError(f"invalid screened-EA parameter {name} = {value!r}: {fix}")


def _weights(name: str, ws: object) -> None:
    if (
        not isinstance(ws, tuple)
        or len(ws) != len(OPERATORS)
        or not all(isinstance(w, (int, float)) and math.isfinite(w) and w >= 0 for w in ws)
        or sum(ws) <= 0
    ):
        raise ConfigError(
            f"invalid screened-EA parameter {name} = {ws!r}: give a tuple of {len(OPERATORS)} "
            f"finite weights >= 0 ({', '.join(OPERATORS)}), not all 0"
        )


@dataclass(frozen=True, kw_only=True)
class ScreenedEAConfig:
    """Parameters of the screened EA (see the module docstring for the algorithm).

    Attributes:
        budget: Simulated timesteps the optimiser may spend (sum of the horizons of all its simulations);
            the default is that of the study's EA at 2,000 mappings x 5 simulations x T = 5,000.
        lam: Children per iteration.
        n_start: Size of the start population (None: ``lam``).
        n_sims: Full-horizon simulations of a promoted child (its estimate's sample size).
        screen_sims: Simulations of every child in the screening.
        screen_horizon: Horizon of the screening simulations (None: the problem's T).
        n_promote: Children promoted from the screening to ``n_sims`` full simulations.
        merge_top: Also give ``n_sims`` full simulations to the incumbent with the changes of the
            ``merge_top`` best-screened children merged (0: off, else at least 2 and at most ``lam``).
        reuse_screen: Count a promoted child's full-horizon screening simulations in its estimate.
        incumbent_sims: Fresh full simulations of the incumbent per iteration.
        max_incumbent_sims: No more re-evaluation once the incumbent has this many simulations.
        close_sims: Extra simulations of a challenger whose lead is within ``close_z`` standard errors.
        close_z: See ``close_sims`` (0: never).
        elite_pool: Keep the last incumbents, up to this many with the current one, each with its
            simulations; whenever another member's mean is higher than the incumbent's, that member becomes
            the incumbent again (0 or 1: off, the replaced incumbent is dropped).
        operator_weights: Probabilities (any scale) of the operators ``uniform, move, swap, closer``.
        late_weights: The operators' weights at the end of the budget (None: ``operator_weights``
            throughout); an iteration that starts with a share ``f`` of the budget spent uses
            ``(1 - f) * operator_weights + f * late_weights``.
        adaptive: Multiply each operator's weight by ``(promoted + 1) / (tried + 2)``, its children's
            promotion rate, counts decaying by :data:`tmo.screened_ea.ADAPT_DECAY` per iteration.
        p_mutation: p of the geometric number of elementary changes of every operator (mean ``1 / p``).
        neighbours: Nearest chutes a ``swap`` partner is drawn from.
        surrogate_pool: Make this many children per iteration and screen the ``lam`` that the surrogate
            (:mod:`tmo.surrogate`, fitted online to the screened children) ranks best (0: off, else
            more than ``lam``).
        control_variates: Subtract from every simulated throughput the part explained by the closed-time
            noise that simulation drew (:mod:`tmo.controls`; the coefficients fitted online). The estimates
            stay unbiased and their variance drops. Nothing changes when ``closed_noise_mean`` is 0. Run
            folders from before this field existed ran without it (:data:`EARLIER_VALUES`).
        greedy_init: Put the min-dist and cluster greedy mappings into the start population.
        striped_start: Build the start population's other mappings as striped mappings
            (:mod:`tmo.mapping.striped`, parameters drawn at random) instead of sampling them.
        seed: Master seed.
        delta: Slack factor of the repair's volume bounds ``U_j``.
        n_threads: Threads for simulation and repair (None = all cores); results do not depend on it.

    Raises:
        ConfigError: If a value is out of range (the message names it and the fix).
    """

    budget: int = 50_000_000
    lam: int = 10
    n_start: int | None = 20
    n_sims: int = 5
    screen_sims: int = 1
    screen_horizon: int | None = None
    n_promote: int = 2
    merge_top: int = 0
    reuse_screen: bool = False
    incumbent_sims: int = 2
    max_incumbent_sims: int = 40
    close_sims: int = 5
    close_z: float = 1.0
    elite_pool: int = 0
    operator_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    late_weights: tuple[float, ...] | None = None
    adaptive: bool = False
    p_mutation: float = 0.5
    neighbours: int = 8
    surrogate_pool: int = 0
    control_variates: bool = True
    greedy_init: bool = True
    striped_start: bool = False
    seed: int = 0
    delta: float = 1.5
    n_threads: int | None = None

    def __post_init__(self) -> None:
        _int("budget", self.budget, 1, "give a positive number of simulated timesteps")
        _int("lam", self.lam, 2 if self.greedy_init else 1, "use lam >= 2 (>= 1 without greedy_init)")
        _int("n_sims", self.n_sims, 1, "use at least 1 full simulation per promoted child")
        _int("screen_sims", self.screen_sims, 1, "use at least 1 screening simulation per child")
        if self.screen_horizon is not None:
            _int("screen_horizon", self.screen_horizon, 1, "use a positive horizon, or None for T")
        _int("n_promote", self.n_promote, 1, "promote at least 1 child")
        if self.n_promote > self.lam:
            raise ConfigError(
                f"invalid screened-EA parameter n_promote = {self.n_promote}: at most lam = {self.lam} "
                "children can be promoted; use n_promote <= lam"
            )
        if self.n_start is not None:
            _int(
                "n_start", self.n_start, max(2 if self.greedy_init else 1, self.n_promote), self._start_fix()
            )
        if self.merge_top != 0:
            _int("merge_top", self.merge_top, 2, "use 0 (off) or merge at least 2 children")
            if self.merge_top > self.lam:
                raise ConfigError(
                    f"invalid screened-EA parameter merge_top = {self.merge_top}: at most lam = {self.lam} "
                    "children can be merged; use merge_top <= lam"
                )
        _int("incumbent_sims", self.incumbent_sims, 0, "use 0 or more re-evaluations per iteration")
        _int("max_incumbent_sims", self.max_incumbent_sims, 1, "use a positive cap")
        _int("close_sims", self.close_sims, 0, "use 0 or more extra simulations")
        _real("close_z", self.close_z, 0.0, "use a finite close_z >= 0 (0: no extra simulations)")
        _int("elite_pool", self.elite_pool, 0, "use 0 (off) or the number of incumbents to keep")
        _weights("operator_weights", self.operator_weights)
        if self.late_weights is not None:
            _weights("late_weights", self.late_weights)
        _real("p_mutation", self.p_mutation, 0.0, "use 0 < p_mutation <= 1", strict=True)
        if self.p_mutation > 1:
            raise ConfigError(f"invalid screened-EA parameter p_mutation = {self.p_mutation}: use <= 1")
        _int("neighbours", self.neighbours, 1, "use at least 1 nearest chute")
        if self.surrogate_pool != 0:
            _int(
                "surrogate_pool",
                self.surrogate_pool,
                self.lam + 1,
                f"use 0 (off) or more than lam = {self.lam}",
            )
        if not isinstance(self.reuse_screen, bool):
            raise ConfigError(
                f"invalid screened-EA parameter reuse_screen = {self.reuse_screen!r}: use a bool"
            )
        if not isinstance(self.adaptive, bool):
            raise ConfigError(f"invalid screened-EA parameter adaptive = {self.adaptive!r}: use a bool")
        if not isinstance(self.control_variates, bool):
            raise ConfigError(
                f"invalid screened-EA parameter control_variates = {self.control_variates!r}: use a bool"
            )
        if not isinstance(self.striped_start, bool):
            raise ConfigError(
                f"invalid screened-EA parameter striped_start = {self.striped_start!r}: use a bool"
            )
        if not isinstance(self.greedy_init, bool):
            raise ConfigError(f"invalid screened-EA parameter greedy_init = {self.greedy_init!r}: use a bool")
        _int("seed", self.seed, 0, "use an integer in 0 <= seed < 2**64")
        if self.seed >= 2**64:
            raise ConfigError(f"invalid screened-EA parameter seed = {self.seed}: use 0 <= seed < 2**64")
        _real("delta", self.delta, 0.0, "use a finite delta > 0 (default 1.5)", strict=True)
        if self.n_threads is not None:
            _int("n_threads", self.n_threads, 1, "use at least 1 thread, or None for all cores")

    def _start_fix(self) -> str:
        return f"use n_start >= n_promote = {self.n_promote} (and >= 2 with greedy_init), or None for lam"

    @property
    def start_size(self) -> int:
        """The size of the start population: ``n_start``, or ``lam`` when that is None."""
        return self.lam if self.n_start is None else self.n_start

    @staticmethod
    def budget_of(n_evals: int, n_sims: int, horizon: int) -> int:
        """The timesteps of ``n_evals`` mappings x ``n_sims`` simulations x ``horizon`` (the EA's budget)."""
        return int(n_evals) * int(n_sims) * int(horizon)

    def to_dict(self) -> dict[str, Any]:
        """The configuration as a plain dict (as stored in the run folder's ``config.json``)."""
        d = dataclasses.asdict(self)
        d["operator_weights"] = list(self.operator_weights)
        if self.late_weights is not None:
            d["late_weights"] = list(self.late_weights)
        return d

    @classmethod
    def folder_defaults(cls) -> dict[str, Any]:
        """What a run folder's configuration means by a missing field, as :meth:`to_dict` writes values.

        The class defaults, except for the fields of :data:`EARLIER_VALUES`: a folder written before one of
        them existed ran with the earlier behaviour.
        """
        return {**cls().to_dict(), **EARLIER_VALUES}

    @classmethod
    def from_dict(cls, data: MappingABC[str, Any]) -> ScreenedEAConfig:
        """Rebuilds a configuration from :meth:`to_dict` output (lists become tuples).

        A field of :data:`EARLIER_VALUES` that ``data`` lacks gets its earlier value (``data`` comes from a
        run folder older than the field); other missing fields get their defaults.

        Raises:
            ConfigError: If ``data`` has unknown keys or a value is out of range.
        """
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(
                f"unknown ScreenedEAConfig field(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}"
            )
        values = {**{k: v for k, v in EARLIER_VALUES.items() if k not in data}, **data}
        for key in ("operator_weights", "late_weights"):
            if isinstance(values.get(key), list):
                values[key] = tuple(values[key])
        return cls(**values)
