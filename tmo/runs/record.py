"""The problem a run folder records, whichever format wrote it.

A run folder of format 3 records its problem in the problem record's one JSON form
(:func:`tmo.problem.problem_to_dict`). Folders of formats 1 and 2 hold an earlier description of the same
facts: ``floor`` (the floor's name), ``layout`` (its rows; format 1 left it out, naming a bundled floor),
``rows``, ``cols``, ``n_chutes``, ``layout_sha256``, ``n_destinations``, ``n_agents``, ``horizon``,
``weights``, ``sim_config`` (every simulator setting) and the chute rules and scenarios as in the one form.
:func:`problem_record` turns either into the one form, :func:`recorded_problem` into the problem.
"""

from __future__ import annotations

from collections.abc import Mapping as MappingABC
from typing import Any

from tmo._core import Problem
from tmo.errors import ConfigError
from tmo.floors import bundled_floors
from tmo.problem import SCHEMA, problem_from_dict
from tmo.problem.rules import RULE_KEYS

__all__ = ["problem_record", "recorded_problem"]

_FLOOR_FACTS = ("rows", "cols", "n_chutes", "layout_sha256")
_COUNTS = ("n_destinations", "n_agents", "horizon", "weights")


def _damaged(detail: str) -> ConfigError:
    return ConfigError(
        f"the run's recorded problem is incomplete or damaged ({detail}); the folder's config.json was "
        "edited or cut short: restore it, or start the run again in a new folder"
    )


def problem_record(recorded: object) -> dict[str, Any]:
    """The problem record of a run folder's ``config.json`` in the one JSON form (a copy).

    Args:
        recorded: ``config.json``'s ``problem``: the one form (it has ``schema``), or the description of a
            folder of format 1 or 2 (module docs).

    Raises:
        ConfigError: If it is not an object, or an earlier description lacks a field or names a floor that is
            neither recorded nor bundled.
    """
    if not isinstance(recorded, MappingABC):
        raise _damaged(f"it is {type(recorded).__name__}, not an object")
    if "schema" in recorded:
        return dict(recorded)
    missing = [k for k in ("floor", "sim_config", *_COUNTS) if k not in recorded]
    if missing:
        raise _damaged(f"it lacks {', '.join(missing)}")
    name = recorded["floor"]
    floor: dict[str, Any]
    if "layout" in recorded:
        floor = {"name": name, "layout": recorded["layout"]}
    elif isinstance(name, str) and name in bundled_floors():
        floor = {"bundled": name}
    else:
        raise ConfigError(f"the run's floor {name!r} is neither recorded in its folder nor bundled")
    floor |= {k: recorded[k] for k in _FLOOR_FACTS if k in recorded}
    return {
        "schema": SCHEMA,
        "floor": floor,
        **{k: recorded[k] for k in _COUNTS},
        "config": recorded["sim_config"],
        **{k: recorded[k] for k in RULE_KEYS if k in recorded},
    }


def recorded_problem(recorded: object) -> Problem:
    """The problem a run folder's ``config.json`` records (``problem``, in any format tmo wrote).

    Raises:
        ConfigError: If the record is incomplete or damaged (the message says so, with the field), or its
            floor's layout does not match its recorded size or hash.
        FloorError: If the recorded layout is not a valid floor.
    """
    record = problem_record(recorded)
    try:
        return problem_from_dict(record)
    except ConfigError as e:
        raise _damaged(str(e)) from None
