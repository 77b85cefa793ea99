"""Repair: the valid mapping with the fewest changed chutes.

Given any ``theta[M]`` (entries may be out of range), repair finds a ``theta'`` that minimises the Hamming
distance ``|{i : theta'_i != theta_i}|`` subject to every chute having one destination and every destination
``j`` having between 1 and ``U_j = ceil(max(1, delta * M * v_j))`` chutes. Two exact methods:

- ``method="flow"`` (default): the Rust core's exact combinatorial repair (min-cost flow on the bipartite
  chute/destination graph, whose constraint matrix is totally unimodular), batched with the GIL released and
  deterministic for a given input.
- ``method="milp"``: the MILP with binaries ``e_ij`` built in PuLP and solved by CBC: the reference the flow
  method is checked against (slow: seconds on the study's larger setups).

Both check feasibility first: ``N <= M <= sum_j U_j``, else :class:`tmo.ConfigError`.

Under chute rules (a problem's disabled and pinned chutes) or a change budget (at most ``max_changes`` chutes
changed from a ``center`` mapping, the one in use today), repair is the exact constrained repair of
:mod:`tmo.mapping.constrained` whatever the method: disabled chutes get ``-1``, pinned chutes keep their pin,
``M`` counts the chutes in service, and the result is the nearest mapping within the budget.
"""

from __future__ import annotations

import os
import shutil
from typing import Any, Literal, overload

import numpy as np
import numpy.typing as npt

from tmo import _core
from tmo._core import Problem
from tmo.errors import ConfigError, InternalError, MappingError, SolverNotFoundError
from tmo.mapping.core import Mapping
from tmo.mapping.validity import DEFAULT_DELTA, volume_bounds

__all__ = ["METHODS", "SolverNotFoundError", "check_feasible", "find_cbc", "repair", "repair_array"]

#: Repair methods accepted by :func:`repair`.
METHODS = ("flow", "milp")

RepairMethod = Literal["flow", "milp"]
IntArray = npt.NDArray[np.int64]


def check_feasible(problem: Problem, delta: float = DEFAULT_DELTA) -> IntArray:
    """Checks that some valid mapping within the volume bounds exists and returns the bounds.

    Args:
        problem: The problem.
        delta: Slack factor of the bounds.

    Returns:
        ``[N]`` bounds ``U_j`` (see :func:`tmo.mapping.volume_bounds`).

    Raises:
        ConfigError: If ``M < N`` (a destination would have no chute) or ``M > sum_j U_j`` (some chute could
            not be given a destination without exceeding a bound), or ``delta`` is not > 0.
    """
    bounds = volume_bounds(problem, delta)
    m, n = problem.n_enabled_chutes, problem.n_destinations
    if m < n:
        raise ConfigError(
            f"repair is infeasible: {m} chutes cannot give each of the {n} destinations a chute; "
            "use fewer destinations or a floor with more chutes"
        )
    total = int(bounds.sum())
    if m > total:
        raise ConfigError(
            f"repair is infeasible: the {m} chutes exceed the sum of the volume bounds U_j ({total}) at "
            f"delta = {delta}; raise delta"
        )
    return bounds


def _as_batch(thetas: npt.ArrayLike | Mapping, problem: Problem) -> tuple[IntArray, bool]:
    """``thetas`` as a C-contiguous int64 ``[B, M]`` array, and whether the input was a single mapping."""
    if isinstance(thetas, Mapping):
        return thetas.theta.reshape(1, -1).astype(np.int64), True
    arr = np.asarray(thetas)
    if arr.ndim not in (1, 2) or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
        raise MappingError(
            "repair takes an integer array [M] or [B, M] of destinations, "
            f"got shape {arr.shape} and dtype {arr.dtype}"
        )
    single = arr.ndim == 1
    arr2 = np.ascontiguousarray(arr.reshape(1, -1) if single else arr, dtype=np.int64)
    if arr2.shape[1] != problem.n_chutes:
        raise MappingError(
            f"repair got mappings of {arr2.shape[1]} entries but the floor has {problem.n_chutes} chutes; "
            "give one destination per chute"
        )
    return arr2, single


def repair_array(
    thetas: npt.ArrayLike | Mapping,
    problem: Problem,
    *,
    method: RepairMethod = "flow",
    delta: float = DEFAULT_DELTA,
    n_threads: int | None = None,
    center: npt.ArrayLike | Mapping | None = None,
    max_changes: int | None = None,
) -> IntArray:
    """Repairs mappings and returns the results as an array of the input's shape.

    Args:
        thetas: ``[M]`` or ``[B, M]`` integer destinations per chute (any values; out-of-range entries count
            as changed), or a :class:`tmo.Mapping`.
        problem: The problem.
        method: ``"flow"`` (exact, fast, Rust) or ``"milp"`` (PuLP + CBC reference).
        delta: Slack factor of the volume bounds ``U_j``.
        n_threads: Threads for ``"flow"`` batches (None = all cores); ignored by ``"milp"``.
        center: The mapping in use today (``[M]`` or a :class:`tmo.Mapping`): with ``max_changes``, every
            result is within ``max_changes`` changed chutes of it.
        max_changes: The change budget K (needs ``center``).

    Returns:
        int64 array of the input's shape (``[M]`` for a :class:`tmo.Mapping`): each row a valid mapping
        within the bounds (and the budget) with the fewest changed chutes. Rows already valid, within bounds
        and within the budget are unchanged.

    Raises:
        MappingError: If ``thetas`` is not an integer array of M columns.
        ConfigError: If the problem is infeasible (``M < N`` or ``M > sum_j U_j``), ``method`` is unknown,
            ``max_changes`` is given without ``center`` or is below the changes that the chute rules and the
            bounds force on ``center`` (the message gives that number).
        SolverNotFoundError: If ``method="milp"`` and no CBC executable is found.
    """
    if method not in METHODS:
        raise ConfigError(f"unknown repair method {method!r}; use one of {', '.join(METHODS)}")
    batch, single = _as_batch(thetas, problem)
    bounds = check_feasible(problem, delta)
    if max_changes is not None and center is None:
        raise ConfigError(
            "max_changes needs center: the change budget counts changes from the current mapping"
        )
    if problem.disabled or problem.pinned or center is not None:
        from tmo.mapping.constrained import Rules, constrained_repair_batch

        rules = Rules.build(
            problem.n_chutes,
            disabled=problem.disabled,
            pinned=problem.pinned,
            center=center.theta if isinstance(center, Mapping) else center,
            max_changes=max_changes,
        )
        out = constrained_repair_batch(batch, problem.n_destinations, bounds, rules)
        return out[0] if single else out
    if method == "flow":
        out = _core.repair_batch(problem, batch, delta=float(delta), n_threads=n_threads)
    else:
        solver = _cbc_solver()
        out = batch.copy()
        for b, row in enumerate(batch):
            out[b] = _milp_one(row, bounds, problem.n_destinations, solver)
    out = np.asarray(out, dtype=np.int64)
    return out[0] if single else out


@overload
def repair(
    theta: Mapping,
    problem: Problem | None = None,
    *,
    method: RepairMethod = "flow",
    delta: float = DEFAULT_DELTA,
    n_threads: int | None = None,
    center: npt.ArrayLike | Mapping | None = None,
    max_changes: int | None = None,
) -> Mapping: ...
@overload
def repair(
    theta: npt.ArrayLike,
    problem: Problem,
    *,
    method: RepairMethod = "flow",
    delta: float = DEFAULT_DELTA,
    n_threads: int | None = None,
    center: npt.ArrayLike | Mapping | None = None,
    max_changes: int | None = None,
) -> Mapping | list[Mapping]: ...
def repair(
    theta: npt.ArrayLike | Mapping,
    problem: Problem | None = None,
    *,
    method: RepairMethod = "flow",
    delta: float = DEFAULT_DELTA,
    n_threads: int | None = None,
    center: npt.ArrayLike | Mapping | None = None,
    max_changes: int | None = None,
) -> Mapping | list[Mapping]:
    """The valid mapping nearest to ``theta``: fewest changed chutes, every destination within its bound.

    On a problem with chute rules it keeps them; with ``center`` and ``max_changes`` it stays within that
    many changed chutes of ``center`` (:func:`repair_array`).

    Args:
        theta: ``[M]`` integer destinations per chute (a :class:`tmo.Mapping` too), or ``[B, M]`` for a batch.
        problem: The problem (default: the mapping's own, for a :class:`tmo.Mapping`).
        method: ``"flow"`` (exact, fast, Rust) or ``"milp"`` (PuLP + CBC reference).
        delta: Slack factor of the volume bounds ``U_j = ceil(max(1, delta * M * v_j))``.
        n_threads: Threads for ``"flow"`` batches (None = all cores).
        center: The mapping in use today, for ``max_changes``.
        max_changes: The change budget K: results are within K changed chutes of ``center``.

    Returns:
        A :class:`tmo.Mapping` for ``[M]`` input, a list of ``B`` mappings for ``[B, M]`` input.

    Raises:
        MappingError: If ``theta`` is not an integer array of M columns.
        ConfigError: If the problem is infeasible (``M < N`` or ``M > sum_j U_j``) or ``method`` is unknown.
        SolverNotFoundError: If ``method="milp"`` and no CBC executable is found.

    Example:
        >>> import numpy as np, tmo
        >>> problem = tmo.Problem.setup(1)
        >>> fixed = tmo.repair(np.zeros(problem.n_chutes, dtype=np.int64), problem)
        >>> tmo.mapping.is_valid(fixed, problem, delta=1.5)
        True
    """
    if problem is None:
        if not isinstance(theta, Mapping):
            raise ConfigError("repair of an array needs its problem: tmo.repair(theta, problem)")
        problem = theta.problem
    out = repair_array(
        theta,
        problem,
        method=method,
        delta=delta,
        n_threads=n_threads,
        center=center,
        max_changes=max_changes,
    )
    if out.ndim == 1:
        return Mapping(out, problem)
    return [Mapping(row, problem) for row in out]


# --- the MILP reference -------------------------------------------------------------------------------------

_INSTALL_CBC = (
    "no CBC executable found for repair(method='milp'): install one with `pip install 'pulp[cbc]'` (or a "
    "pulp wheel that bundles CBC) or `apt-get install coinor-cbc`, or put `cbc` on PATH or in $TMO_CBC; "
    "method='flow' needs no solver"
)


def find_cbc() -> str | None:
    """The CBC executable that ``method="milp"`` uses, or None if there is none.

    Looked up in order: ``$TMO_CBC``, ``cbc`` on ``PATH`` (Debian's ``coinor-cbc``, ``pulp[cbc]``), the CBC
    bundled with the ``pulp`` wheel.

    Returns:
        The path of the executable, or None.
    """
    env = os.environ.get("TMO_CBC")
    if env:
        return env if os.access(env, os.X_OK) else None
    on_path = shutil.which("cbc")
    if on_path:
        return on_path
    try:
        from pulp.apis import coin_api
    except ImportError:
        return None
    bundled = os.path.normpath(str(coin_api.pulp_cbc_path))
    return bundled if os.path.isfile(bundled) and os.access(bundled, os.X_OK) else None


def _cbc_solver() -> Any:
    try:
        import pulp
    except ImportError:
        raise SolverNotFoundError(
            "repair(method='milp') needs PuLP: pip install 'tmo[milp]' (or 'tmo[all]')"
        ) from None
    path = find_cbc()
    if path is None:
        raise SolverNotFoundError(_INSTALL_CBC)
    return pulp.COIN_CMD(path=path, msg=False)


def _milp_one(theta: IntArray, bounds: IntArray, n: int, solver: Any) -> IntArray:
    """Solves the repair MILP (the study's model) for one mapping with CBC."""
    import pulp

    m = theta.size
    prob = pulp.LpProblem("tmo_repair", pulp.LpMinimize)
    e = [[prob.add_variable(f"e_{i}_{j}", 0, 1, pulp.LpBinary) for j in range(n)] for i in range(m)]
    # Hamming distance: chute i is unchanged iff e[i][theta_i] = 1 (an out-of-range theta_i always changes).
    keep = [e[i][int(t)] for i, t in enumerate(theta) if 0 <= t < n]
    prob += m - pulp.lpSum(keep)
    for i in range(m):
        prob += pulp.lpSum(e[i]) == 1, f"chute_{i}"
    for j in range(n):
        col = pulp.lpSum(e[i][j] for i in range(m))
        prob += col >= 1, f"min_{j}"
        prob += col <= int(bounds[j]), f"max_{j}"
    try:
        status = prob.solve(solver)
    except pulp.PulpSolverError as err:  # a CBC that is not executable, crashes or writes no solution
        raise SolverNotFoundError(
            f"the CBC solver at {getattr(solver, 'path', '?')} failed ({err}); install a working CBC "
            "(Debian's coinor-cbc, or pulp's bundled one) or set TMO_CBC to its path, or use the default "
            "method='flow'"
        ) from err
    if pulp.LpStatus[status] != "Optimal":
        raise InternalError(f"CBC did not solve the feasible repair MILP (status {pulp.LpStatus[status]})")
    out = np.empty(m, dtype=np.int64)
    for i in range(m):
        vals = [v.varValue or 0.0 for v in e[i]]
        out[i] = int(np.argmax(vals))
    return out
