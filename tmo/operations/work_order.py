"""The work order of a re-optimised mapping: which chutes to relabel, in the order of the gain each brings.

Given the mapping in use today and a new one, every chute whose destination differs is one line of the work
order: ``chute, cell, old destination, new destination`` (and, where the problem's destinations have codes,
the old and the new destination's code: :mod:`tmo.problem.codes`). The gain of a change is estimated by
leaving it out: the new mapping is compared, on common random numbers (:func:`tmo.compare.compare`), with the
new mapping whose chute is set back to its old destination; the paired difference is that change's gain
given the others. A change whose reversal alone leaves an invalid mapping (a destination without chute, a
broken pin) has no estimate: it only works together with others; such lines come last, in chute order. The
changes the chute rules force (a chute taken out of service, a pin the old mapping did not keep) come first,
since they are not optional; the others come in descending estimated gain, so a floor team that stops early
has done the changes worth most.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo.atomic import atomic_write
from tmo.compare import compare
from tmo.errors import ConfigError
from tmo.mapping import Mapping, is_valid

__all__ = ["CODED_COLUMNS", "COLUMNS", "Change", "changed_chutes", "work_order", "write_work_order"]

#: The work order CSV's columns, in order.
COLUMNS = (
    "step",
    "chute",
    "cell",
    "old_destination",
    "new_destination",
    "forced",
    "gain",
    "gain_low",
    "gain_high",
)
#: The columns where the destinations have codes: ``old_code`` and ``new_code`` follow ``new_destination``.
CODED_COLUMNS = (*COLUMNS[:5], "old_code", "new_code", *COLUMNS[5:])


@dataclass(frozen=True)
class Change:
    """One line of a work order.

    Attributes:
        chute: The chute index.
        cell: Its cell id on the floor.
        old: Its destination today (-1: out of service).
        new: Its destination in the new mapping (-1: out of service).
        gain: Estimated throughput gain of the change given the others (None: not estimable alone).
        gain_low: Lower end of the gain's 95% t-interval (None with ``gain``).
        gain_high: Upper end (None with ``gain``).
        forced: Whether the chute rules force it (a disabled or pinned chute).
        old_code: The code of ``old`` where the problem's destinations have codes (``""`` for -1), else None.
        new_code: The code of ``new``, likewise.
    """

    chute: int
    cell: int
    old: int
    new: int
    forced: bool = False
    gain: float | None = None
    gain_low: float | None = None
    gain_high: float | None = None
    old_code: str | None = None
    new_code: str | None = None

    def row(self, step: int) -> dict[str, Any]:
        """The CSV row of this change at ``step`` (1-based): :data:`COLUMNS` or :data:`CODED_COLUMNS`."""

        def fmt(x: float | None) -> str:
            return "" if x is None else f"{x:.6g}"

        coded = self.old_code is not None or self.new_code is not None
        return {
            "step": step,
            "chute": self.chute,
            "cell": self.cell,
            "old_destination": self.old,
            "new_destination": self.new,
            **({"old_code": self.old_code or "", "new_code": self.new_code or ""} if coded else {}),
            "forced": "yes" if self.forced else "no",
            "gain": fmt(self.gain),
            "gain_low": fmt(self.gain_low),
            "gain_high": fmt(self.gain_high),
        }


def changed_chutes(current: Mapping | npt.ArrayLike, new: Mapping) -> list[Change]:
    """The chutes whose destination differs between two mappings of one floor, ascending, without gains.

    Args:
        current: Today's mapping: a :class:`tmo.Mapping`, or ``[M]`` destinations of ``new``'s floor (which
            may break the chute rules of ``new``'s problem, e.g. give a chute disabled since a destination).
        new: The new mapping.

    Raises:
        ConfigError: If the mappings belong to different floors (or ``current`` has the wrong length).
    """
    if isinstance(current, Mapping):
        if current.problem.floor != new.problem.floor:
            raise ConfigError(
                "the mappings belong to different floors "
                f"({current.problem.floor.name}, {new.problem.floor.name})"
            )
        old = current.theta
    else:
        old = np.asarray(current, dtype=np.int64)
        if old.shape != new.theta.shape:
            raise ConfigError(
                f"today's mapping has {old.size} entries but floor {new.problem.floor.name} has "
                f"{new.theta.size} chutes"
            )
    cells = new.problem.floor.chutes
    nw = new.theta
    ruled = set(new.problem.disabled) | set(new.problem.pinned)
    codes = new.problem.destination_codes

    def code(d: int) -> str | None:
        return None if codes is None else codes[d] if 0 <= d < len(codes) else ""

    changes = []
    for i in np.flatnonzero(old != nw):
        was, now = int(old[i]), int(nw[i])
        changes.append(
            Change(int(i), int(cells[i]), was, now, int(i) in ruled, old_code=code(was), new_code=code(now))
        )
    return changes


def work_order(
    current: Mapping | npt.ArrayLike,
    new: Mapping,
    *,
    n_sims: int = 10,
    seed: int = 0,
    n_threads: int | None = None,
    objective: str = "mean",
    progress: bool = False,
) -> list[Change]:
    """The changes from ``current`` to ``new``, with their estimated gains, best first (module docs).

    Args:
        current: The mapping in use today (a :class:`tmo.Mapping` or ``[M]`` destinations; see
            :func:`changed_chutes`).
        new: The re-optimised mapping (of ``new.problem``, which is used to simulate).
        n_sims: Simulations per mapping of each leave-one-out comparison (at least 2).
        seed: Master seed of the comparisons.
        n_threads: Threads per batch (None: all cores).
        objective: The objective over the problem's volume scenarios (ignored without scenarios).
        progress: Show a progress bar over the comparisons (on stderr).

    Returns:
        The changes: estimated ones in descending gain, then the others in chute order.

    Raises:
        ConfigError: If the mappings belong to different floors or ``n_sims < 2``.
    """
    lines = changed_chutes(current, new)
    problem = new.problem
    reverts, which = [], []
    for k, c in enumerate(lines):
        if c.forced:
            continue
        theta = new.to_array()
        theta[c.chute] = c.old
        if is_valid(theta, problem):
            reverts.append(theta)
            which.append(k)
    forced = [c for c in lines if c.forced]
    if not reverts:
        return forced + [c for c in lines if not c.forced]
    cmp = compare(
        [new.theta, *reverts],
        problem,
        n_sims=n_sims,
        seed=seed,
        n_threads=n_threads,
        objective=objective,
        progress=progress,
    )
    estimated = []
    for j, k in enumerate(which, start=1):
        c = lines[k]
        lo, hi = -cmp.diff_high[j], -cmp.diff_low[j]
        gain = 0.0 - cmp.diff_mean[j]
        estimated.append(dataclasses.replace(c, gain=gain, gain_low=lo + 0.0, gain_high=hi + 0.0))
    estimated.sort(
        key=lambda c: (-(c.gain if c.gain is not None and math.isfinite(c.gain) else -math.inf), c.chute)
    )
    rest = [c for k, c in enumerate(lines) if k not in set(which) and not c.forced]
    return forced + estimated + rest


def write_work_order(changes: list[Change], path: str | Path) -> None:
    """Writes a work order as CSV, atomically; empty gain cells where the gain was not estimated.

    The columns are :data:`COLUMNS`, or :data:`CODED_COLUMNS` where the changes carry destination codes.

    Raises:
        TmoIOError: If the file cannot be written.
    """
    coded = any(c.old_code is not None or c.new_code is not None for c in changes)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CODED_COLUMNS if coded else COLUMNS, lineterminator="\n")
    writer.writeheader()
    for step, c in enumerate(changes, start=1):
        writer.writerow(c.row(step))
    atomic_write(Path(path), buf.getvalue().encode())
