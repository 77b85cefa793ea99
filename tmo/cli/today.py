"""Today's mapping as the command line reports it: chute names, volume-bound warnings, repair reasons.

A mapping from a real floor often breaks tmo's volume bounds (two recirculation chutes where the bound allows
one): ``evaluate``, ``compare`` and ``replay`` simulate it as it is and warn, one line per destination over
its bound; ``repair`` names every chute it changed and the violation that forced the change. A chute is named
by its index (its position in a mapping) and its cell (id, row and column): either way of counting finds it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click
import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.errors import MappingError
from tmo.mapping import DEFAULT_DELTA, Mapping, Violation, violations
from tmo.problem.codes import destination_label, destination_name
from tmo.problem.files import chute_name

__all__ = ["chute_name", "load_mapping", "repair_changes", "warn_over_bounds"]


def load_mapping(path: Path, problem: Problem) -> Mapping:
    """:meth:`Mapping.load`, with the chutes named by index and cell when the mapping breaks the chute rules.

    Raises:
        MappingError: If the file is not a valid mapping of ``problem``; for a disabled chute with a
            destination or a pin not kept, the message names each such chute and the fix.
    """
    try:
        return Mapping.load(path, problem)
    except MappingError as first:
        if not (problem.disabled or problem.pinned):
            raise
        try:
            theta = Mapping.load(path, problem.replace(disabled=[], pinned={})).theta
        except MappingError:
            raise first from None
        fl = problem.floor
        broken = [
            f"{chute_name(fl, int(v.chute or 0))} is "
            + ("disabled" if v.kind == "disabled_assigned" else f"pinned to {_named(problem, v.bound)}")
            + f" but has {destination_label(problem, int(v.destination or 0))}"
            for v in violations(theta, problem)
            if v.kind in ("disabled_assigned", "pin_moved")
        ]
        if not broken:
            raise
        more = f" ... ({len(broken) - 5} more)" if len(broken) > 5 else ""
        raise MappingError(
            f"{path} breaks the chute rules: {'; '.join(broken[:5])}{more}; tmo repair {path} --out FILE "
            "(with the same --disabled and --pinned) changes the fewest chutes to keep them"
        ) from None


def _destination(problem: Problem, d: int) -> str:
    recirculation = " (recirculation)" if d == problem.n_destinations - 1 else ""
    return f"{destination_label(problem, d)}{recirculation}"


def _named(problem: Problem, d: int | None) -> str:
    """Destination ``d`` by its code, or its index where the problem has no codes."""
    return destination_name(problem, int(d or 0))


def over_bounds(
    theta: Mapping | npt.ArrayLike, problem: Problem, delta: float = DEFAULT_DELTA
) -> list[Violation]:
    """The destinations of ``theta`` with more chutes than their volume bound ``U_j`` (at ``delta``)."""
    return [v for v in violations(theta, problem, delta=delta) if v.kind == "over_bound"]


def warn_over_bounds(m: Mapping, what: str, delta: float = DEFAULT_DELTA) -> None:
    """Warns on stderr, one line per destination of ``m`` over its volume bound; ``m`` is used as it is.

    Args:
        m: The mapping (valid: every destination has a chute, the chute rules are kept).
        what: The mapping's name for the message (its file).
        delta: The slack of the bounds.
    """
    for v in over_bounds(m, m.problem, delta):
        click.echo(
            f"warning: {what}: {_destination(m.problem, int(v.destination or 0))} has {v.count} chutes, more "
            f"than its volume bound U = {v.bound} (delta {delta:g}); evaluated as it is (tmo repair changes "
            "the fewest chutes to keep the bounds)",
            err=True,
        )


def _reason(problem: Problem, i: int, before: int, after: int, found: list[Violation]) -> str:
    """Why repair changed chute ``i`` from ``before`` to ``after``: the violation that forced it."""
    for v in found:
        if v.chute == i:
            if v.kind == "out_of_range":
                return f"its destination {before} is out of range (N = {problem.n_destinations})"
            if v.kind == "disabled_assigned":
                return "it is disabled"
            if v.kind == "pin_moved":
                return f"it is pinned to {destination_label(problem, int(v.bound or 0))}"
    for v in found:
        if v.kind == "over_bound" and v.destination == before:
            return (
                f"{_destination(problem, before)} had {v.count} chutes, more than its volume bound "
                f"U = {v.bound}"
            )
    for v in found:
        if v.kind == "no_chute" and v.destination == after:
            return f"{_destination(problem, after)} had no chute"
    return "to keep the volume bounds with the fewest changes"


def repair_changes(
    theta: npt.NDArray[np.int64], fixed: npt.NDArray[np.int64], problem: Problem, delta: float
) -> list[dict[str, Any]]:
    """Every chute that a repair changed, with the violation of ``theta`` that forced it.

    Args:
        theta: ``[M]`` the mapping before the repair (possibly invalid).
        fixed: ``[M]`` the repaired mapping.
        problem: The problem.
        delta: The slack of the volume bounds the repair kept.

    Returns:
        One row per changed chute, by index: ``chute``, ``cell``, ``row``, ``col``, ``from``, ``to`` and
        ``reason`` (text); where the problem's destinations have codes, also ``from_code`` and ``to_code``
        (None for -1, out of service, or an index out of range).
    """
    found = violations(theta, problem, delta=delta)
    fl = problem.floor
    codes = problem.destination_codes
    rows = []
    for i in np.flatnonzero(np.asarray(fixed) != np.asarray(theta)):
        index = int(i)
        cell = int(fl.chutes[index])
        row, col = fl.coords(cell)
        before, after = int(theta[index]), int(fixed[index])
        rows.append(
            {
                "chute": index,
                "cell": cell,
                "row": row,
                "col": col,
                "from": before,
                "to": after,
                "reason": _reason(problem, index, before, after, found),
            }
        )
        if codes is not None:
            rows[-1]["from_code"] = codes[before] if 0 <= before < len(codes) else None
            rows[-1]["to_code"] = codes[after] if 0 <= after < len(codes) else None
    return rows
