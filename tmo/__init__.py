"""tmo: fast simulation and optimisation of destination-to-chute task mappings in robotic sortation systems.

The Rust core simulates a sortation floor (lifelong PIBT, greedy target assignment, chutes that close,
recirculation) and runs many simulations in parallel; this package is its typed Python surface.

Example:
    >>> import tmo
    >>> problem = tmo.Problem.setup(1, preset="paper")
    >>> mapping = tmo.mapping.random_valid(problem, seed=0)
    >>> res = tmo.evaluate_batch([mapping], n_sims=2)  # doctest: +SKIP
    >>> res.mean("throughput")  # doctest: +SKIP
"""

import importlib
from typing import Any

from tmo import ea, mapping, measures, mutation, parallel, runs
from tmo._core import Floor, Problem, SimConfig, __version__, load_floor, seven_two_one
from tmo.ea import EAConfig, OptimResult, run_ea
from tmo.errors import (
    ClusterError,
    ConfigError,
    FloorError,
    InputError,
    InternalError,
    MappingError,
    SolverNotFoundError,
    TmoError,
    TmoIOError,
)
from tmo.evaluate import BatchResult, check_positions, evaluate, evaluate_batch
from tmo.mapping import Mapping, repair
from tmo.runs import RunFolder

# Imported on first use: MAP-Elites loads pyribs (about 1.7 s), the pictures load matplotlib.
_LAZY_MODULES = ("qd", "plots", "replay")
_LAZY_NAMES = {"MapElitesConfig": "qd", "QDResult": "qd", "run_map_elites": "qd"}


def __getattr__(name: str) -> Any:
    """Imports the optional heavy submodules (``qd``, ``plots``, ``replay``) and their names on first use."""
    if name in _LAZY_MODULES:
        return importlib.import_module(f"tmo.{name}")
    if name in _LAZY_NAMES:
        return getattr(importlib.import_module(f"tmo.{_LAZY_NAMES[name]}"), name)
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
    "MapElitesConfig",
    "Mapping",
    "MappingError",
    "OptimResult",
    "Problem",
    "QDResult",
    "RunFolder",
    "SimConfig",
    "SolverNotFoundError",
    "TmoError",
    "TmoIOError",
    "__version__",
    "check_positions",
    "ea",
    "evaluate",
    "evaluate_batch",
    "load_floor",
    "mapping",
    "measures",
    "mutation",
    "parallel",
    "plots",
    "qd",
    "repair",
    "replay",
    "run_ea",
    "run_map_elites",
    "runs",
    "seven_two_one",
]
