"""The screened EA, tmo's default optimiser: its loop, configuration, operators and control variates.

See :mod:`tmo.optim.screened.loop` for the algorithm and :class:`ScreenedEAConfig` for its parameters.
"""

from tmo.optim.screened.config import ScreenedEAConfig
from tmo.optim.screened.loop import KIND, ScreenedEA, ScreenedResult, run_screened_ea

__all__ = ["KIND", "ScreenedEA", "ScreenedEAConfig", "ScreenedResult", "run_screened_ea"]
