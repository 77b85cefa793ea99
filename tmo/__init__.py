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

from tmo import mapping, measures
from tmo._core import Floor, Problem, SimConfig, __version__, load_floor, seven_two_one
from tmo.errors import (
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

__all__ = [
    "BatchResult",
    "ConfigError",
    "Floor",
    "FloorError",
    "InputError",
    "InternalError",
    "Mapping",
    "MappingError",
    "Problem",
    "SimConfig",
    "SolverNotFoundError",
    "TmoError",
    "TmoIOError",
    "__version__",
    "check_positions",
    "evaluate",
    "evaluate_batch",
    "load_floor",
    "mapping",
    "measures",
    "repair",
    "seven_two_one",
]
