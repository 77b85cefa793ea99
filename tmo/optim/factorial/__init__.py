"""Factorial move screening: many moves around the incumbent judged at once by a factorial design.

See :mod:`tmo.optim.factorial.loop` for the method, :mod:`tmo.optim.factorial.design` for its statistics and
:class:`FactorialConfig` for its parameters.
"""

from tmo.optim.factorial.config import FactorialConfig
from tmo.optim.factorial.loop import KIND, FactorialScreening, run_factorial

__all__ = ["KIND", "FactorialConfig", "FactorialScreening", "run_factorial"]
