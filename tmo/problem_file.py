"""Where ``Problem.to_dict``, ``from_dict``, ``save`` and ``load`` find their functions: :mod:`tmo.problem`.

The native module's ``tmo.Problem`` calls these four functions by this module's name; they are
:mod:`tmo.problem.record`'s, which documents the format.
"""

from tmo.problem.record import load_problem, problem_from_dict, problem_to_dict, save_problem

__all__ = ["load_problem", "problem_from_dict", "problem_to_dict", "save_problem"]
