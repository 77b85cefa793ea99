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
from typing import Any as _Any

from tmo import floors, mapping, optim, problem
from tmo._core import Floor, Problem, SimConfig, __version__, load_floor, seven_two_one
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
from tmo.evaluate import BatchResult, check_positions, evaluate, evaluate_batch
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
