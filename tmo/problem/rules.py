"""A problem's chute rules (disabled and pinned chutes) and volume scenarios in its JSON form.

Each is optional and written only when the problem has it, so a problem without them has the JSON form it had
before they existed: ``"disabled"`` (chute indices), ``"pinned"`` (``[chute, destination]`` pairs, by chute)
and ``"scenarios"`` (``{"name", "probability", "weights"}`` objects). Reading, each may also be the name of a
CSV file (:mod:`tmo.problem.files`), relative to the problem file's folder.
"""

from __future__ import annotations

from collections.abc import Callable
from collections.abc import Mapping as MappingABC
from os import PathLike
from pathlib import Path
from typing import Any

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.problem.files import Scenario, read_disabled, read_pinned, read_scenarios

__all__ = ["RULE_KEYS", "rules_to_dict", "with_extras"]

#: The keys of the chute rules and scenarios in a problem's JSON form.
RULE_KEYS = ("disabled", "pinned", "scenarios")

PathOf = Callable[[str], Path]


def rules_to_dict(problem: Problem) -> dict[str, Any]:
    """The problem's chute rules and scenarios as JSON data; only those it has (none: an empty dict)."""
    out: dict[str, Any] = {}
    if problem.disabled:
        out["disabled"] = list(problem.disabled)
    if problem.pinned:
        out["pinned"] = [[c, d] for c, d in sorted(problem.pinned.items())]
    if problem.scenarios:
        out["scenarios"] = [
            {"name": n, "probability": float(p), "weights": [float(x) for x in w]}
            for n, p, w in problem.scenarios
        ]
    return out


def _disabled(value: object, problem: Problem, path_of: PathOf) -> list[int]:
    if isinstance(value, str):
        value = read_disabled(path_of(value), problem.floor)
    if not isinstance(value, list) or not all(isinstance(c, int) and not isinstance(c, bool) for c in value):
        raise ConfigError(
            f"a problem's 'disabled' must be a CSV file or a list of chute indices, got {value!r}"
        )
    return value


def _pinned(value: object, problem: Problem, path_of: PathOf) -> dict[int, int]:
    if isinstance(value, str):
        return read_pinned(path_of(value), problem.floor, problem.destination_codes)
    pairs = value if isinstance(value, list) else None
    if pairs is None or not all(
        isinstance(x, list) and len(x) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in x)
        for x in pairs
    ):
        raise ConfigError(
            f"a problem's 'pinned' must be a CSV file or a list of [chute, destination] pairs, got {value!r}"
        )
    return {int(c): int(d) for c, d in pairs}


def _scenarios(value: object, problem: Problem, path_of: PathOf) -> list[Scenario]:
    if isinstance(value, str):
        return read_scenarios(path_of(value), problem.n_destinations, problem.destination_codes)
    if not isinstance(value, list) or not all(isinstance(x, MappingABC) for x in value):
        raise ConfigError(f"a problem's 'scenarios' must be a CSV file or a list of objects, got {value!r}")
    return [_scenario(k, x) for k, x in enumerate(value)]


def _real(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _scenario(k: int, x: MappingABC[str, Any]) -> Scenario:
    """One scenario object: a string ``name``, a list of numbers ``weights``, a number ``probability``."""
    name, p, w = x.get("name"), x.get("probability", 1.0), x.get("weights")
    if not isinstance(name, str) or not _real(p) or not isinstance(w, list) or not all(map(_real, w)):
        raise ConfigError(
            f"a problem's scenario {k} needs 'name' and 'weights' (a string and a list of numbers; "
            f"'probability', if given, a number), got {dict(x)!r}"
        )
    try:
        return name, float(p), [float(v) for v in w]
    except OverflowError:
        raise ConfigError(f"a problem's scenario {k} holds an integer too large for a float") from None


def with_extras(
    problem: Problem, data: MappingABC[str, Any], base: str | PathLike[str] | None = None
) -> Problem:
    """``problem`` with the chute rules and scenarios that ``data`` gives (files relative to ``base``).

    Args:
        problem: The problem without them.
        data: A problem's JSON data (or just its ``disabled``, ``pinned`` and ``scenarios`` entries): lists
            as :func:`rules_to_dict` writes them, or names of CSV files.
        base: The folder that file names are relative to (None: the current one).

    Returns:
        The problem with the rules and scenarios given (``problem`` itself when there are none), and
        ``problem``'s destination codes (CSV files may name destinations by them).

    Raises:
        ConfigError: If an entry is malformed or does not fit the problem.
        TmoIOError: If a referenced file cannot be read.
    """
    folder = None if base is None else Path(base)

    def path_of(value: str) -> Path:
        p = Path(value)
        return p if p.is_absolute() or folder is None else folder / p

    changes: dict[str, Any] = {}
    for key, read in (("disabled", _disabled), ("pinned", _pinned), ("scenarios", _scenarios)):
        if data.get(key) is not None:
            changes[key] = read(data[key], problem, path_of)
    return problem.replace(**changes) if changes else problem
