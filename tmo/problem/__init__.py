"""The problem record: one JSON form of a whole problem, its files, and its objective over scenarios.

A problem is a :class:`tmo.Problem` (floor, volumes, robots, horizon, simulator settings, chute rules, volume
scenarios); this package is what surrounds it, at the bottom of tmo (it uses only the native core and the
base modules):

- :mod:`tmo.problem.record`: the one JSON form (:func:`problem_to_dict`, :func:`problem_from_dict`), which
  problem files, run folders and the study's cache hold, and problem files (:func:`load_problem`,
  :func:`save_problem`);
- :mod:`tmo.problem.rules`: the chute rules and scenarios within it (:func:`with_extras`);
- :mod:`tmo.problem.files`: the CSV files (volumes, disabled chutes, pinned chutes, volume scenarios);
- :mod:`tmo.problem.codes`: destination codes (``LON``, ``Leeds 2``), by which files may name destinations
  (the problem keeps them: :attr:`tmo.Problem.destination_codes`), and the names messages give destinations
  (:func:`destination_label`);
- :mod:`tmo.problem.objective`: the objective over volume scenarios (mean, worst, CVaR).

``Problem.to_dict``, ``Problem.from_dict``, ``Problem.save`` and ``Problem.load`` call these functions.

Example:
    >>> import tmo
    >>> problem = tmo.Problem(tmo.Floor.small(), 10, 40, 300)
    >>> data = tmo.problem.problem_to_dict(problem)
    >>> data["schema"], data["floor"]["name"], data["horizon"]
    (1, 'sortation_small', 300)
    >>> repr(tmo.problem.problem_from_dict(data)) == repr(problem)
    True
"""

from tmo.problem.codes import destination_label, destination_name
from tmo.problem.files import (
    Scenario,
    VolumeTable,
    read_disabled,
    read_pinned,
    read_scenarios,
    read_volume_table,
    read_volumes,
)
from tmo.problem.objective import OBJECTIVES, Objective
from tmo.problem.record import (
    SCHEMA,
    layout_sha256,
    load_problem,
    problem_from_dict,
    problem_to_dict,
    save_problem,
)
from tmo.problem.rules import with_extras

__all__ = [
    "OBJECTIVES",
    "SCHEMA",
    "Objective",
    "Scenario",
    "VolumeTable",
    "destination_label",
    "destination_name",
    "layout_sha256",
    "load_problem",
    "problem_from_dict",
    "problem_to_dict",
    "read_disabled",
    "read_pinned",
    "read_scenarios",
    "read_volume_table",
    "read_volumes",
    "save_problem",
    "with_extras",
]
