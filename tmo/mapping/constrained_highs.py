"""HiGHS for the class MILP of :mod:`tmo.mapping.constrained_model`: the LP relaxation, then branch and bound.

HiGHS is called with the model and options that ``scipy.optimize.milp`` gives it, directly through scipy's own
bindings where they exist (on a model of a few dozen variables ``milp`` spends more time checking and
converting its arguments than HiGHS solving), else through ``milp``; both give the same point.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo.errors import InternalError

__all__ = ["highs", "highs_core", "integer_optimum"]

IntArray = npt.NDArray[np.int64]


def integer_optimum(
    cost: npt.NDArray[np.float64],
    lb: npt.NDArray[np.float64],
    ub: npt.NDArray[np.float64],
    matrix: Any,
    row_lo: npt.NDArray[np.float64],
    row_hi: npt.NDArray[np.float64],
) -> IntArray:
    """An optimal integer point of ``min cost x`` s.t. ``lb <= x <= ub``, ``row_lo <= matrix x <= row_hi``.

    The LP relaxation is solved first (HiGHS simplex, about a millisecond): when its optimum is integral it
    is an optimum of the integer program too (the LP value bounds the integer one from below). Otherwise, as
    when the budget row cuts through the transportation polytope, HiGHS's branch and bound solves the MILP
    to a zero gap.

    Args:
        cost: ``[V]`` the objective.
        lb: ``[V]`` lower bounds of the variables.
        ub: ``[V]`` upper bounds.
        matrix: ``[R, V]`` the rows (a ``scipy.sparse.csc_array`` in canonical form).
        row_lo: ``[R]`` lower bounds of the rows.
        row_hi: ``[R]`` upper bounds (``inf`` for none).

    Returns:
        ``[V]`` an optimal integer point.

    Raises:
        InternalError: If HiGHS finds no optimum (the repair's models are always feasible).
    """
    x, fun, _ = highs(cost, lb, ub, matrix, row_lo, row_hi, integer=False)
    if x is not None:
        sol: IntArray = np.rint(x).astype(np.int64)
        ax = matrix @ sol
        if (
            np.abs(x - sol).max(initial=0.0) <= 1e-7
            and (sol >= lb).all()
            and (sol <= ub).all()
            and (ax >= row_lo).all()
            and (ax <= row_hi).all()
            and float(cost @ sol) <= fun + 0.5
        ):
            return sol
    x, _, status = highs(cost, lb, ub, matrix, row_lo, row_hi, integer=True)
    if x is None:
        raise InternalError(
            f"HiGHS did not solve the feasible constrained-repair MILP ({status}); please report it"
        )
    sol = np.asarray(np.rint(x), dtype=np.int64)
    if np.abs(x - sol).max(initial=0.0) > 1e-6:
        raise InternalError("HiGHS returned a fractional constrained-repair solution; please report it")
    return sol


def highs(
    cost: npt.NDArray[np.float64],
    lb: npt.NDArray[np.float64],
    ub: npt.NDArray[np.float64],
    matrix: Any,
    row_lo: npt.NDArray[np.float64],
    row_hi: npt.NDArray[np.float64],
    *,
    integer: bool,
) -> tuple[npt.NDArray[np.float64] | None, float, str]:
    """HiGHS on the model, all variables continuous or all integer (a zero gap), as ``scipy.optimize.milp``.

    On models this small ``milp`` spends most of its time checking and converting its arguments, so where
    scipy has its own HiGHS bindings (scipy 1.15 and later) they are called directly, with the very model and
    options ``milp`` passes them (``matrix`` is in the canonical column form that ``milp`` hands on): the
    same solver on the same input, so the same point. Elsewhere ``milp`` itself is called.

    Args:
        cost: As :func:`integer_optimum`.
        lb: As :func:`integer_optimum`.
        ub: As :func:`integer_optimum`.
        matrix: As :func:`integer_optimum`.
        row_lo: As :func:`integer_optimum`.
        row_hi: As :func:`integer_optimum`.
        integer: Every variable integer (branch and bound to a zero gap), else none (the LP relaxation).

    Returns:
        The optimal point (None unless HiGHS reports an optimum), the optimum, and HiGHS's status.
    """
    core = highs_core()
    if core is None:
        from scipy.optimize import Bounds, LinearConstraint, milp

        res = milp(
            cost,
            integrality=np.full(cost.size, int(integer)),
            bounds=Bounds(lb, ub),
            constraints=LinearConstraint(matrix, row_lo, row_hi),
            options={"mip_rel_gap": 0.0} if integer else None,
        )
        ok = res.status == 0 and res.x is not None
        return (np.asarray(res.x) if ok else None), float(res.fun if ok else np.nan), str(res.message)
    lp = core.HighsLp()
    lp.num_col_ = lp.a_matrix_.num_col_ = cost.size
    lp.num_row_ = lp.a_matrix_.num_row_ = row_lo.size
    lp.a_matrix_.format_ = core.MatrixFormat.kColwise
    lp.col_cost_, lp.col_lower_, lp.col_upper_ = cost, lb, ub
    lp.row_lower_, lp.row_upper_ = row_lo, row_hi
    lp.a_matrix_.start_, lp.a_matrix_.index_ = matrix.indptr, matrix.indices
    lp.a_matrix_.value_ = matrix.data.astype(np.float64)
    lp.integrality_ = [core.HighsVarType(int(integer))] * cost.size
    solver = core._Highs()
    options = core.HighsOptions()
    options.log_to_console = False
    if integer:
        options.mip_rel_gap = 0.0
    error = core.HighsStatus.kError
    if solver.passOptions(options) == error or solver.passModel(lp) == error or solver.run() == error:
        return None, np.nan, "HiGHS refused the model"
    status = solver.getModelStatus()
    if status != core.HighsModelStatus.kOptimal:
        return None, np.nan, str(solver.modelStatusToString(status))
    x = np.array(solver.getSolution().col_value)
    return x, float(solver.getInfo().objective_function_value), "Optimal"


@lru_cache(maxsize=1)
def highs_core() -> Any:
    """The HiGHS bindings that ``scipy.optimize.milp`` calls, or None where this scipy has none."""
    try:
        from scipy.optimize._highspy import _core
    except ImportError:
        return None
    names = (
        "HighsLp",
        "_Highs",
        "HighsOptions",
        "HighsVarType",
        "MatrixFormat",
        "HighsModelStatus",
        "HighsStatus",
    )
    return _core if all(hasattr(_core, name) for name in names) else None
