"""The objective of a problem with volume scenarios: the mean, the worst scenario, or a CVaR.

Every mapping is simulated under each scenario on the same random streams (common random numbers: simulation
``k`` of a mapping uses stream ``k`` in every scenario). For each simulation ``k`` the objective combines the
scenarios' throughputs ``x_1k .. x_Sk`` with the scenario probabilities ``p_s``:

- ``mean``: ``sum_s p_s x_sk``;
- ``worst``: ``min_s x_sk``;
- ``cvar:A`` (``0 < A <= 1``): the mean of the worst ``A`` of the probability mass: the scenarios in ascending
  order of ``x_sk`` are taken until their probabilities sum to ``A`` (the last one in part), and their
  throughputs averaged with those weights. ``cvar:1`` is the mean; as ``A`` falls it approaches ``worst``.

A mapping's objective is the mean of its simulations' values, so the optimisers, their statistics and their
resumes work on it exactly as on a single volume profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from tmo.errors import ConfigError

__all__ = ["OBJECTIVES", "Objective"]

#: The objective kinds.
OBJECTIVES = ("mean", "worst", "cvar")

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Objective:
    """How the scenarios' throughputs combine into one value per simulation (module docs).

    Attributes:
        kind: ``"mean"``, ``"worst"`` or ``"cvar"``.
        alpha: The probability mass of a CVaR (``0 < alpha <= 1``); 1 for the other kinds.
    """

    kind: Literal["mean", "worst", "cvar"] = "mean"
    alpha: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in OBJECTIVES:
            raise ConfigError(f"unknown objective {self.kind!r}; use mean, worst or cvar:A (0 < A <= 1)")
        if not (math.isfinite(self.alpha) and 0 < self.alpha <= 1):
            raise ConfigError(f"a CVaR's mass must be in (0, 1], got {self.alpha}; e.g. cvar:0.25")

    @classmethod
    def parse(cls, text: str) -> Objective:
        """An objective from its text: ``mean``, ``worst`` or ``cvar:A`` (e.g. ``cvar:0.25``).

        Raises:
            ConfigError: For anything else.
        """
        text = text.strip().lower()
        if text in ("mean", "worst"):
            return cls(text)  # type: ignore[arg-type]
        kind, _, value = text.partition(":")
        if kind == "cvar" and value:
            try:
                alpha = float(value)
            except ValueError:
                raise ConfigError(f"a CVaR's mass must be a number, got {value!r}; e.g. cvar:0.25") from None
            return cls("cvar", alpha)
        raise ConfigError(
            f"unknown objective {text!r}; use mean, worst or cvar:A (0 < A <= 1, e.g. cvar:0.25)"
        )

    def __str__(self) -> str:
        return f"cvar:{self.alpha:g}" if self.kind == "cvar" else self.kind

    def weights(self, throughput: npt.ArrayLike, probabilities: npt.ArrayLike) -> FloatArray:
        """The weight of each scenario in each simulation's objective.

        Args:
            throughput: ``[B, S, n_sims]`` throughputs of every mapping under every scenario.
            probabilities: ``[S]`` scenario probabilities summing to 1.

        Returns:
            ``[B, S, n_sims]`` non-negative weights summing to 1 over the scenarios: the objective of
            simulation ``k`` is ``sum_s w[b, s, k] * x[b, s, k]``. Ties in ``worst`` go to the first scenario.
        """
        x = np.asarray(throughput, dtype=np.float64)
        p = np.asarray(probabilities, dtype=np.float64)
        if self.kind == "mean" or (self.kind == "cvar" and self.alpha >= 1):
            return np.broadcast_to(p[None, :, None], x.shape).copy()
        if self.kind == "worst":
            w = np.zeros_like(x)
            np.put_along_axis(w, np.argmin(x, axis=1)[:, None, :], 1.0, axis=1)
            return w
        order = np.argsort(x, axis=1, kind="stable")
        mass = np.take_along_axis(np.broadcast_to(p[None, :, None], x.shape), order, axis=1)
        before = np.cumsum(mass, axis=1) - mass
        taken = np.clip(np.minimum(mass, self.alpha - before), 0.0, None) / self.alpha
        w = np.zeros_like(x)
        np.put_along_axis(w, order, taken, axis=1)
        return w

    def combine(self, throughput: npt.ArrayLike, probabilities: npt.ArrayLike) -> FloatArray:
        """Each simulation's objective ``[B, n_sims]`` from the scenarios' ``[B, S, n_sims]`` throughputs."""
        x = np.asarray(throughput, dtype=np.float64)
        return np.asarray((self.weights(x, probabilities) * x).sum(axis=1), dtype=np.float64)
