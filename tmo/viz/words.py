"""The words of tmo's pictures: axis labels, method names, and titles naming the method, run and throughput.

Every picture says throughput the way the rest of tmo does, (pick-ups + sorted) / T in tasks per timestep,
and names an optimiser as the documentation does. :class:`RunContext` reads what a title needs from a run
folder through :class:`tmo.runs.RunFolder`'s readers. Nothing here needs matplotlib.

Example:
    >>> import tmo
    >>> from tmo.viz import words
    >>> words.THROUGHPUT_LABEL
    'throughput (tasks per timestep)'
    >>> words.problem_words(tmo.Problem(tmo.Floor.small(), 6, 20, 100))
    'sortation_small, N = 6, 20 robots, T = 100'
"""

from __future__ import annotations

from collections.abc import Mapping as MappingABC
from dataclasses import dataclass
from typing import Any

from tmo._core import Problem
from tmo.runs import RunFolder
from tmo.runs.history import HISTORY

__all__ = [
    "METHOD_LABELS",
    "THROUGHPUT_LABEL",
    "THROUGHPUT_UNIT",
    "TIMESTEPS_LABEL",
    "RunContext",
    "headline",
    "method_label",
    "problem_words",
]

#: The unit of throughput: (pick-ups + sorted) / T.
THROUGHPUT_UNIT = "tasks per timestep"
#: The axis label of throughput.
THROUGHPUT_LABEL = f"throughput ({THROUGHPUT_UNIT})"
#: The axis label of the budget every optimiser spends.
TIMESTEPS_LABEL = "simulated timesteps"
#: An optimiser's name in a picture, by the ``kind`` its run folder records.
METHOD_LABELS = {
    "ea": "EA",
    "screened-ea": "screened EA",
    "map-elites": "MAP-Elites",
    "factorial": "factorial screening",
}


def method_label(kind: str, config: MappingABC[str, Any] | None = None) -> str:
    """The name of an optimiser in a picture.

    Args:
        kind: The run's kind (``config.json``'s ``kind``, e.g. ``"screened-ea"``) or a method of ``tmo
            optimize --method``.
        config: The run's configuration (``config.json``'s ``config``); an EA with ``greedy_init`` is "EA w/
            greedy init".

    Returns:
        The name, e.g. ``"screened EA"``; a kind tmo does not know is returned as it is.
    """
    if kind == "ea-greedy" or (kind == "ea" and config is not None and config.get("greedy_init")):
        return "EA w/ greedy init"
    return METHOD_LABELS.get(kind, kind)


def problem_words(problem: Problem | MappingABC[str, Any]) -> str:
    """The problem in a title: its floor, N, robots and horizon.

    Args:
        problem: The problem, or its JSON fields (``floor``, ``n_destinations``, ``n_agents``, ``horizon``, as
            ``--json`` outputs give them).
    """
    if isinstance(problem, Problem):
        floor, n = problem.floor.name, problem.n_destinations
        robots, horizon = problem.n_agents, problem.horizon
    else:
        floor, n = problem["floor"], problem["n_destinations"]
        robots, horizon = problem["n_agents"], problem["horizon"]
    return f"{floor}, N = {n}, {robots} robots, T = {horizon}"


def headline(
    method: str | None = None, run: str | None = None, throughput: float | None = None, *, what: str = "best"
) -> str:
    """A title's first line: ``"<method>, run <run>: <what> <throughput> tasks per timestep"``.

    Args:
        method: The method's name (None: not named).
        run: The run folder's name (None: not named).
        throughput: The throughput to state (None: not stated).
        what: The word before the throughput (``"best"``; empty for none).

    Returns:
        The parts that are given, e.g. ``"EA, run ea-1: best 19.902 tasks per timestep"``.
    """
    name = ", ".join(p for p in (method, f"run {run}" if run else None) if p)
    if throughput is None:
        return name
    value = f"{what} {throughput:.3f} {THROUGHPUT_UNIT}".strip()
    return f"{name}: {value}" if name else value


@dataclass(frozen=True)
class RunContext:
    """What a picture of a run names: its method, its folder, its problem and its best throughput.

    Attributes:
        method: The method's name (:func:`method_label`).
        run: The run folder's name.
        problem: The run's problem (:meth:`tmo.runs.RunFolder.problem`).
        best: The last ``best`` of its history (None: no history yet).
    """

    method: str
    run: str
    problem: Problem
    best: float | None

    @classmethod
    def of(cls, folder: RunFolder) -> RunContext:
        """The context of a run folder, read through its readers.

        Raises:
            TmoIOError: If the history cannot be read or is damaged.
            ConfigError: If the recorded problem is incomplete or damaged.
        """
        inner = folder.config.get("config")
        kind = str(folder.config.get("kind"))
        method = method_label(kind, inner if isinstance(inner, MappingABC) else None)
        best = None
        if (folder.path / HISTORY).is_file():
            column = folder.history_columns().get("best")
            if column is not None and column.size:
                best = float(column[-1])
        return cls(method=method, run=folder.path.name, problem=folder.problem(), best=best)

    def title(self, what: str = "best", throughput: float | None = None, detail: str | None = None) -> str:
        """Two lines: the method, the run and the throughput; then ``detail`` and the problem.

        Args:
            what: The word before the throughput.
            throughput: The throughput to state (None: :attr:`best`).
            detail: Words before the problem on the second line (e.g. the archive's filled cells).
        """
        value = self.best if throughput is None else throughput
        second = "; ".join(p for p in (detail, problem_words(self.problem)) if p)
        return f"{headline(self.method, self.run, value, what=what)}\n{second}"
