"""tmo: fast simulation and optimisation of destination-to-chute task mappings in robotic sortation systems.

The Rust core simulates a sortation floor (lifelong PIBT, greedy target assignment, chutes that close,
recirculation) and runs many simulations in parallel; this package is its typed Python surface. The default
optimiser is the screened EA (:func:`run_screened_ea`); the study's EA and MAP-Elites are in :mod:`tmo.optim`.

Example:
    >>> import tmo
    >>> problem = tmo.Problem.setup(1, preset="paper")
    >>> mapping = tmo.mapping.random_valid(problem, seed=0)
    >>> res = tmo.evaluate_batch([mapping], n_sims=2)  # doctest: +SKIP
    >>> res.mean("throughput")  # doctest: +SKIP
"""

import importlib as _importlib
import operator as _operator
from typing import Any as _Any

import numpy as _np
import numpy.typing as _npt

from tmo import _core, floors, mapping, optim, problem
from tmo._core import Floor, Problem, SimConfig, __version__, load_floor
from tmo.errors import (
    ClusterError,
    ConfigError,
    FloorError,
    InputError,
    InternalError,
    Interrupted,
    MappingError,
    SolverNotFoundError,
    TmoError,
    TmoIOError,
)
from tmo.evaluate import BatchResult, check_memory, check_positions, evaluate, evaluate_batch
from tmo.mapping import Mapping, repair
from tmo.optim import (
    EAConfig,
    MapElitesConfig,
    OptimResult,
    RunFolder,
    ScreenedEAConfig,
    run_ea,
    run_map_elites,
    run_screened_ea,
)


def seven_two_one(n: int, *, legacy: bool = False) -> _npt.NDArray[_np.float64]:
    """The study's 7:2:1 destination weights over ``n`` entries, normalised to sum 1.

    10% of the entries carry 70% of the volume, the next 20% carry 20% and the rest 10%, with ``1/(i+1)``
    weighting inside each tier.

    Args:
        n: Number of entries (N, recirculation included): a positive integer (not a bool) whose weights fit
            tmo's memory budget (:func:`tmo.evaluate.memory_budget`; 8 bytes an entry, twice over while they
            are built).
        legacy: Reproduce the study code, which leaves entry ``floor(0.3 n)`` at zero (e.g. 30 for n = 100).

    Returns:
        ``[n]`` weights.

    Raises:
        ConfigError: If ``n`` is 0, negative, a bool or not an integer, or its weights exceed the budget.
    """
    if isinstance(n, bool) or not hasattr(n, "__index__"):
        raise ConfigError(f"invalid parameter n_destinations = {n!r}: use a positive whole number")
    count = _operator.index(n)
    if count < 0:
        raise ConfigError(f"invalid parameter n_destinations = {count}: use a positive whole number")
    check_memory(f"the 7:2:1 weights of {count} entries", 16 * count, "use fewer entries")
    return _core.seven_two_one(count, legacy=bool(legacy))


def __getattr__(name: str) -> _Any:
    """Imports the pictures (``viz``, with matplotlib) on first use."""
    if name == "viz":
        return _importlib.import_module("tmo.viz")
    raise AttributeError(f"module 'tmo' has no attribute {name!r}")


__all__ = [
    "BatchResult",
    "ClusterError",
    "ConfigError",
    "EAConfig",
    "Floor",
    "FloorError",
    "InputError",
    "InternalError",
    "Interrupted",
    "MapElitesConfig",
    "Mapping",
    "MappingError",
    "OptimResult",
    "Problem",
    "RunFolder",
    "ScreenedEAConfig",
    "SimConfig",
    "SolverNotFoundError",
    "TmoError",
    "TmoIOError",
    "__version__",
    "check_positions",
    "evaluate",
    "evaluate_batch",
    "floors",
    "load_floor",
    "mapping",
    "optim",
    "problem",
    "repair",
    "run_ea",
    "run_map_elites",
    "run_screened_ea",
    "seven_two_one",
    "viz",
]
