"""The problem record: a whole problem as one JSON form, and the problem file that holds it.

A problem is its floor, volumes, robots, horizon, simulator settings, chute rules and volume scenarios.

:func:`problem_to_dict` writes the self-contained form, which problem files, run folders' ``config.json``
and the study's cache keys all use::

    {
      "schema": 1,
      "floor": {"name": "hall-a", "rows": 33, "cols": 57, "n_chutes": 253,
                "layout_sha256": "...", "layout": ["..@e..", ...]},
      "n_destinations": 24, "n_agents": 600, "horizon": 5000,
      "weights": [0.2, ...],                 # N normalised weights, recirculation last
      "destination_codes": ["LON", ...],     # only if the destinations have codes: N codes in order
      "config": {"alpha": 8.0, ...},         # every SimConfig field
      "disabled": [3, 17],                   # only if the problem has them: chutes out of service,
      "pinned": [[5, 0]],                    # [chute, destination] pins,
      "scenarios": [{"name": "peak", "probability": 0.4, "weights": [...]}]   # volume scenarios
    }

:func:`problem_from_dict` reads it back to an identical problem, and also what people write by hand (all but
``floor``, ``n_destinations`` and ``n_agents`` optional)::

    {
      "floor": "floors/hall-a.map",          # a floor file (.map or the study's JSON), relative to the file,
                                             # or {"bundled": NAME}, or inline {"name": ..., "layout": [...]}
      "n_destinations": 24, "n_agents": 600, "horizon": 5000,
      "volumes": "volumes.csv",              # a CSV "destination,volume" (by index or code: N is its rows,
                                             # n_destinations may be left out), or a list of N numbers
      "destination_codes": ["LON", ...],     # codes for volumes given as a list (tmo.problem.codes)
      "preset": "published",                 # the SimConfig preset (default "paper") ...
      "config": {"alpha": 6.0},              # ... and the fields that override it
      "disabled": "disabled.csv", "pinned": "pinned.csv", "scenarios": "scenarios.csv"   # CSV files
    }

or, for one of the study's setups, ``{"setup": 1, "preset": "published"}`` (``n_agents`` and ``horizon`` may
override the setup's). A floor object may carry ``rows``, ``cols``, ``n_chutes`` and ``layout_sha256``
(SHA-256 of the layout's rows joined by newlines): each is checked against the floor read. A file or an inline
layout drawn in the League of Robot Runners' letters states its reading and names its chutes
(:func:`tmo.floors.read_floor`)::

    "floor": {"path": "hall.map", "reading": "lorr", "chutes": "chutes.csv"}   # or a list of cells, or
                                                                              # "obstacles-next-to-endpoints"

The self-contained form always holds the floor as read, in tmo's letters, so it needs no reading.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from collections.abc import Mapping as MappingABC
from os import PathLike
from pathlib import Path
from typing import Any

from tmo._core import Floor, Problem, SimConfig
from tmo.atomic import atomic_write
from tmo.errors import ConfigError
from tmo.floors import bundled_floors, floor_from_rows, read_floor
from tmo.problem.files import read_volume_table
from tmo.problem.rules import RULE_KEYS, rules_to_dict, with_extras
from tmo.textfile import read_json

__all__ = [
    "SCHEMA",
    "layout_sha256",
    "load_problem",
    "problem_from_dict",
    "problem_to_dict",
    "save_problem",
]

#: Version of the problem record's JSON form (its ``"schema"``; a hand-written file may leave it out).
SCHEMA = 1

_KEYS = {"schema", "setup", "floor", "n_destinations", "n_agents", "horizon", "volumes", "weights", "preset",
         "config", "destination_codes", *RULE_KEYS}  # fmt: skip
#: What a floor object may give: where the floor comes from, and facts about it that are checked.
_FLOOR_SOURCES = ("path", "bundled", "layout")
_FLOOR_CHECKS = ("rows", "cols", "n_chutes", "layout_sha256")
#: How a floor file or inline layout is read (tmo.floors.read_floor): the reading and, for LoRR's, its chutes.
_FLOOR_READING = ("reading", "chutes", "workstation_letter")


def layout_sha256(floor: Floor) -> str:
    """SHA-256 of the floor's rows joined by newlines: what the problem record names a layout by."""
    return hashlib.sha256("\n".join(floor.layout).encode()).hexdigest()


def _floor_record(floor: Floor) -> dict[str, Any]:
    return {
        "name": floor.name,
        "rows": floor.rows,
        "cols": floor.cols,
        "n_chutes": floor.n_chutes,
        "layout_sha256": layout_sha256(floor),
        "layout": list(floor.layout),
    }


def problem_to_dict(problem: Problem) -> dict[str, Any]:
    """The problem as its self-contained JSON form (the module docstring).

    Args:
        problem: The problem.

    Returns:
        A dict of JSON types; :func:`problem_from_dict` gives back an identical problem (its destination codes
        included), and two problems simulate identically if and only if their dicts are equal but for
        ``destination_codes``, which name destinations and change no simulation.
    """
    codes = problem.destination_codes
    return {
        "schema": SCHEMA,
        "floor": _floor_record(problem.floor),
        "n_destinations": problem.n_destinations,
        "n_agents": problem.n_agents,
        "horizon": problem.horizon,
        "weights": [float(w) for w in problem.weights],
        **({"destination_codes": list(codes)} if codes is not None else {}),
        "config": problem.config.to_dict(),
        **rules_to_dict(problem),
    }


def _floor(spec: object, base: Path | None) -> Floor:
    """The floor of a problem: a path, or an object with a ``path``, a ``bundled`` name or a ``layout``.

    A file or an inline layout is read in the ``reading`` the object states: tmo's letters by default, or the
    Start-Kit's with the ``chutes`` it names.
    """
    if isinstance(spec, str):
        spec = {"path": spec}
    if not isinstance(spec, MappingABC):
        raise ConfigError(f"a problem's floor must be a file path or an object, got {spec!r}")
    unknown = sorted(set(spec) - {"name", *_FLOOR_SOURCES, *_FLOOR_CHECKS, *_FLOOR_READING})
    sources = [k for k in _FLOOR_SOURCES if k in spec]
    if unknown or len(sources) != 1:
        raise ConfigError(
            "a problem's floor object gives one of 'path', 'bundled' or 'layout' (with 'name'), and may "
            f"give {', '.join(_FLOOR_CHECKS)} and {', '.join(_FLOOR_READING)}; got {sorted(spec)}"
        )
    reading = _floor_reading(spec)
    if "path" in spec:
        if not isinstance(spec["path"], str):
            raise ConfigError(f"a problem's floor path must be a string, got {spec['path']!r}")
        p = Path(spec["path"])
        p = p if p.is_absolute() or base is None else base / p
        floor = _read(lambda: read_floor(p, **reading, base=base))
    elif "bundled" in spec:
        name, floors = spec["bundled"], bundled_floors()
        if not isinstance(name, str):
            raise ConfigError(f"a problem's floor 'bundled' must be a floor's name, got {name!r}")
        if name not in floors:
            raise ConfigError(f"no bundled floor {name!r}; bundled: {', '.join(floors)}")
        if any(key in spec for key in _FLOOR_READING):
            raise ConfigError(
                "a bundled floor is tmo's own: drop the floor's reading, chutes and workstation_letter"
            )
        floor = floors[name]
    else:
        layout = spec["layout"]
        name = spec.get("name", "floor")
        if not isinstance(layout, list) or not all(isinstance(r, str) for r in layout):
            raise ConfigError("an inline floor's 'layout' must be a list of row strings")
        if not isinstance(name, str):
            raise ConfigError(f"a problem's floor name must be a string, got {name!r}")
        floor = _read(lambda: floor_from_rows(layout, name, **reading, base=base))
    facts = _floor_record(floor)
    for key in _FLOOR_CHECKS:
        if key in spec and spec[key] != facts[key]:
            raise ConfigError(
                f"the problem's floor.{key} is {spec[key]!r}, but its floor {floor.name!r} has "
                f"{facts[key]!r}: the record was edited or damaged, or names another floor"
            )
    return floor


def _floor_reading(spec: MappingABC[str, Any]) -> dict[str, Any]:
    """The reading a floor object states, as :func:`tmo.floors.read_floor` takes it (types checked here)."""
    reading = spec.get("reading", "tmo")
    chutes = spec.get("chutes")
    letter = spec.get("workstation_letter")
    if not isinstance(reading, str):
        raise ConfigError(f'a problem\'s floor.reading must be "tmo" or "lorr", got {reading!r}')
    if chutes is not None and not isinstance(chutes, str | list):
        raise ConfigError(
            'a problem\'s floor.chutes must be "obstacles-next-to-endpoints", a chute list file or a list '
            f"of cell ids and [row, column] pairs, got {chutes!r}"
        )
    if letter is not None and not isinstance(letter, str):
        raise ConfigError(f'a problem\'s floor.workstation_letter must be "S" or "E", got {letter!r}')
    return {"reading": reading, "chutes": chutes, "workstation_letter": letter}


def _read(read: Callable[[], Floor]) -> Floor:
    """Reads a problem's floor; a bad reading or chute list names the floor field."""
    try:
        return read()
    except ConfigError as e:
        raise ConfigError(f"a problem's floor: {e}") from None


def _config(data: MappingABC[str, Any]) -> SimConfig:
    preset = data.get("preset", "paper")
    if not isinstance(preset, str) or preset not in SimConfig.presets():
        raise ConfigError(f"unknown preset {preset!r}; presets: {', '.join(SimConfig.presets())}")
    config = SimConfig.preset(preset)
    changes = data.get("config", {})
    if not isinstance(changes, MappingABC):
        raise ConfigError(f"a problem's 'config' must be an object of SimConfig fields, got {changes!r}")
    fields = config.to_dict()
    for key, value in changes.items():
        if key not in fields:
            raise ConfigError(
                f"a problem's config.{key} is not a SimConfig field; the fields: {', '.join(fields)}"
            )
        _check_type(f"config.{key}", value, type(fields[key]))
    try:
        return config.replace(**dict(changes)) if changes else config
    except (TypeError, OverflowError) as e:
        raise ConfigError(f"a problem's 'config' holds a value of the wrong type: {e}") from None


def _check_type(name: str, value: object, kind: type) -> None:
    """Refuses a setting whose JSON type is not the field's (an integer is accepted for a float)."""
    if kind is bool:
        ok = isinstance(value, bool)
    elif kind is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    else:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not ok:
        want = {bool: "true or false", int: "an integer"}.get(kind, "a number")
        raise ConfigError(f"a problem's {name} must be {want}, got {value!r}")


def _count(data: MappingABC[str, Any], key: str) -> int | None:
    value = data.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"a problem's {key} must be an integer, got {value!r}")
    return value


def _codes(data: MappingABC[str, Any], from_file: tuple[str, ...] | None) -> Any:
    """The destination codes: of the volumes file, or the ``destination_codes`` field (not both).

    The field is returned as given: ``Problem`` checks it (a ConfigError naming ``destination_codes``).
    """
    given = data.get("destination_codes")
    if given is None:
        return from_file
    if from_file is not None:
        raise ConfigError(
            "the problem's volumes file names its destinations by code: drop 'destination_codes' (or name "
            "the destinations by index in the file)"
        )
    return given


def _weights(data: MappingABC[str, Any], n: int | None, base: Path | None) -> tuple[list[float] | None, Any]:
    """The volumes (None: the default weights) and the destination codes of a problem's data."""
    if "weights" in data and "volumes" in data:
        raise ConfigError("give a problem's 'volumes' or 'weights', not both")
    weights = data.get("weights", data.get("volumes"))
    if weights is None:
        return None, _codes(data, None)
    if isinstance(weights, str):
        p = Path(weights)  # read_volume_table checks that it is a regular file before opening it
        table = read_volume_table(p if p.is_absolute() or base is None else base / p, n)
        return table.volumes, _codes(data, table.codes)
    return _weight_list(weights), _codes(data, None)


def _weight_list(weights: object) -> list[float]:
    """A problem's volumes given as a JSON list."""
    if not isinstance(weights, list) or not all(
        isinstance(w, (int, float)) and not isinstance(w, bool) for w in weights
    ):
        raise ConfigError(
            f"a problem's 'volumes' or 'weights' must be a CSV file or a list of N numbers, got {weights!r}"
        )
    try:
        return [float(w) for w in weights]
    except OverflowError:
        raise ConfigError(
            "a problem's 'volumes' or 'weights' hold an integer too large for a float"
        ) from None


def _schema(data: MappingABC[str, Any]) -> None:
    schema = data.get("schema", SCHEMA)
    if schema != SCHEMA or isinstance(schema, bool):
        raise ConfigError(
            f"the problem has schema {schema!r}; this tmo reads schema {SCHEMA} (a newer tmo wrote it: "
            "upgrade tmo)"
        )


def problem_from_dict(data: MappingABC[str, Any], base: str | PathLike[str] | None = None) -> Problem:
    """Builds a problem from its JSON form or a hand-written problem file's data (the module docstring).

    Args:
        data: The parsed JSON object.
        base: The folder that file names (floor, volumes, chute rules, scenarios) are relative to (None: the
            current one).

    Returns:
        The problem.

    Raises:
        ConfigError: On unknown keys, missing fields, bad volumes or settings (the message names them).
        FloorError: If the floor is not a valid floor.
        TmoIOError: If a referenced file cannot be read.
    """
    if not isinstance(data, MappingABC):
        raise ConfigError(f"a problem must be a JSON object, got {type(data).__name__}")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise ConfigError(f"unknown problem field(s) {', '.join(unknown)}; known: {', '.join(sorted(_KEYS))}")
    _schema(data)
    folder = None if base is None else Path(base)
    agents, horizon = _count(data, "n_agents"), _count(data, "horizon")
    if "setup" in data:
        extra = sorted({"floor", "n_destinations", "volumes", "weights"} & set(data))
        if extra:
            raise ConfigError(f"a problem with 'setup' takes its floor and volumes from it; drop {extra}")
        problem = Problem.setup(int(_count(data, "setup") or 0), str(data.get("preset", "paper")))
        problem = problem.replace(config=_config(data)) if "config" in data else problem
        problem = problem.replace(n_agents=agents, horizon=horizon, destination_codes=_codes(data, None))
        return with_extras(problem, data, folder)
    given_volumes = "volumes" in data or "weights" in data
    for key in ("floor", "n_destinations", "n_agents"):
        if key not in data and not (key == "n_destinations" and given_volumes):
            raise ConfigError(f"a problem needs '{key}' (or 'setup' for one of the study's setups)")
    n = _count(data, "n_destinations")
    weights, codes = _weights(data, n, folder)
    problem = Problem(
        _floor(data["floor"], folder),
        int(n if n is not None else len(weights or ())),
        int(agents or 0),
        5000 if horizon is None else horizon,
        weights=weights,
        config=_config(data),
        destination_codes=codes,
    )
    return with_extras(problem, data, folder)


def load_problem(path: str | PathLike[str]) -> Problem:
    """Reads a problem file (JSON; file names inside it are relative to its folder).

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: If it is not UTF-8 JSON or not a valid problem.
    """
    path = Path(path)
    return problem_from_dict(read_json(path, "problem"), base=path.parent)


def save_problem(problem: Problem, path: str | PathLike[str]) -> None:
    """Writes ``problem`` as a self-contained problem file (:func:`problem_to_dict`, JSON), atomically.

    Raises:
        TmoIOError: If the file cannot be written.
    """
    atomic_write(Path(path), (json.dumps(problem_to_dict(problem), indent=1) + "\n").encode())
