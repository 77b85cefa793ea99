"""Problem files: a whole problem (floor, volumes, robots, horizon, simulator settings) as JSON data.

A problem file is a JSON object (``docs/formats.md``, "Problem files")::

    {
      "floor": "floors/hall-a.map",          # a floor file (.map or the study's JSON), relative to this file,
                                             # or {"name": ..., "layout": [...]} inline, or {"bundled": NAME}
      "n_destinations": 24,
      "n_agents": 600,
      "horizon": 5000,
      "volumes": "volumes.csv",              # optional: a CSV "destination,volume", or a list of N numbers
      "preset": "published",                 # optional (default "paper")
      "config": {"alpha": 6.0},              # optional: SimConfig fields that override the preset
      "disabled": "disabled.csv",            # optional: chutes out of service (a CSV, or a list of indices)
      "pinned": "pinned.csv",                # optional: fixed chutes (a CSV, or [chute, destination] pairs)
      "scenarios": "scenarios.csv"           # optional: volume scenarios (a CSV, or a list of
                                             # {"name", "probability", "weights"})
    }

or, for one of the study's setups, ``{"setup": 1, "preset": "published"}`` (``n_agents`` and ``horizon`` may
override the setup's). :func:`problem_to_dict` writes the self-contained form (the floor inline, the weights
as a list, every simulator setting), which run folders store; :func:`problem_from_dict` reads either form.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping as MappingABC
from os import PathLike
from pathlib import Path
from typing import Any

from tmo._core import Floor, Problem, SimConfig, load_floor
from tmo.errors import ConfigError, TmoIOError
from tmo.floors import bundled_floors

__all__ = [
    "extras_to_dict",
    "load_problem",
    "problem_from_dict",
    "problem_to_dict",
    "read_volumes",
    "save_problem",
    "with_extras",
]

_EXTRAS = ("disabled", "pinned", "scenarios")
_KEYS = {
    "setup",
    "floor",
    "n_destinations",
    "n_agents",
    "horizon",
    "volumes",
    "weights",
    "preset",
    "config",
    *_EXTRAS,
}


def problem_to_dict(problem: Problem) -> dict[str, Any]:
    """The problem as self-contained JSON data: floor inline, weights, robots, horizon, every setting.

    Args:
        problem: The problem.

    Returns:
        A dict of JSON types; :func:`problem_from_dict` gives back an identical problem.
    """
    floor = problem.floor
    return {
        "floor": {"name": floor.name, "layout": list(floor.layout)},
        "n_destinations": problem.n_destinations,
        "n_agents": problem.n_agents,
        "horizon": problem.horizon,
        "weights": [float(w) for w in problem.weights],
        "config": problem.config.to_dict(),
        **extras_to_dict(problem),
    }


def extras_to_dict(problem: Problem) -> dict[str, Any]:
    """The problem's chute rules and scenarios as JSON data; only those it has (none: an empty dict).

    Returns:
        Some of ``"disabled"`` (chute indices), ``"pinned"`` (``[chute, destination]`` pairs) and
        ``"scenarios"`` (``{"name", "probability", "weights"}`` objects).
    """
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


def with_extras(
    problem: Problem, data: MappingABC[str, Any], base: str | PathLike[str] | None = None
) -> Problem:
    """``problem`` with the chute rules and scenarios that ``data`` gives (files relative to ``base``).

    Raises:
        ConfigError: If an entry is malformed or does not fit the problem.
        TmoIOError: If a referenced file cannot be read.
    """
    from tmo.operations.files import read_disabled, read_pinned, read_scenarios

    folder = None if base is None else Path(base)

    def path_of(value: str) -> Path:
        p = Path(value)
        return p if p.is_absolute() or folder is None else folder / p

    changes: dict[str, Any] = {}
    disabled, pinned, scenarios = (data.get(k) for k in _EXTRAS)
    if disabled is not None:
        if isinstance(disabled, str):
            disabled = read_disabled(path_of(disabled), problem.floor)
        if not isinstance(disabled, list) or not all(
            isinstance(c, int) and not isinstance(c, bool) for c in disabled
        ):
            raise ConfigError(
                f"a problem's 'disabled' must be a CSV file or a list of chute indices, got {disabled!r}"
            )
        changes["disabled"] = disabled
    if pinned is not None:
        if isinstance(pinned, str):
            pinned = read_pinned(path_of(pinned), problem.floor)
        elif isinstance(pinned, list) and all(isinstance(x, list) and len(x) == 2 for x in pinned):
            pinned = {int(c): int(d) for c, d in pinned}
        else:
            raise ConfigError(
                "a problem's 'pinned' must be a CSV file or a list of [chute, destination] pairs, "
                f"got {pinned!r}"
            )
        changes["pinned"] = pinned
    if scenarios is not None:
        if isinstance(scenarios, str):
            scenarios = read_scenarios(path_of(scenarios), problem.n_destinations)
        elif isinstance(scenarios, list) and all(isinstance(x, MappingABC) for x in scenarios):
            try:
                scenarios = [
                    (str(x["name"]), float(x.get("probability", 1.0)), list(x["weights"])) for x in scenarios
                ]
            except (KeyError, TypeError, ValueError) as e:
                raise ConfigError(
                    f"a scenario needs 'name' and 'weights' (and may give 'probability'): {e}"
                ) from None
        else:
            raise ConfigError(
                f"a problem's 'scenarios' must be a CSV file or a list of objects, got {scenarios!r}"
            )
        changes["scenarios"] = scenarios
    return problem.replace(**changes) if changes else problem


def read_volumes(path: str | PathLike[str], n_destinations: int | None = None) -> list[float]:
    """Reads destination volumes from a CSV with a header ``destination,volume``.

    Destinations are the integers ``0 .. N-1``, each listed once; volumes are finite numbers >= 0, not all 0
    (any scale: tmo normalises them).

    Args:
        path: The CSV file (UTF-8; a byte-order mark is accepted).
        n_destinations: N, if known: every destination below it must be listed, none above.

    Returns:
        The volumes in destination order.

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: If the header, a row, a destination or a volume is wrong (the message names the row).
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as e:
        raise TmoIOError(f"cannot read volumes {path}: {e}") from e
    except UnicodeDecodeError as e:
        raise ConfigError(f"volumes {path} is not UTF-8 text ({e})") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or [c.strip().lower() for c in rows[0]] != ["destination", "volume"]:
        raise ConfigError(f"volumes {path}: the first row must be the header 'destination,volume'")
    volumes: dict[int, float] = {}
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 2:
            raise ConfigError(f"volumes {path}, row {line}: expected 'destination,volume', got {row!r}")
        try:
            d, v = int(row[0]), float(row[1])
        except ValueError:
            raise ConfigError(f"volumes {path}, row {line}: not an integer and a number: {row!r}") from None
        if d < 0 or (n_destinations is not None and d >= n_destinations):
            top = "" if n_destinations is None else f" (N = {n_destinations}: use 0..{n_destinations - 1})"
            raise ConfigError(f"volumes {path}, row {line}: unknown destination {d}{top}")
        if not (math.isfinite(v) and v >= 0):
            raise ConfigError(f"volumes {path}, row {line}: volume {row[1]!r} is not a finite number >= 0")
        if d in volumes:
            raise ConfigError(f"volumes {path}, row {line}: destination {d} is listed twice")
        volumes[d] = v
    n = n_destinations if n_destinations is not None else len(volumes)
    missing = [d for d in range(n) if d not in volumes]
    if missing:
        raise ConfigError(f"volumes {path}: destinations {missing[:10]} have no row (give every 0..{n - 1})")
    if not any(volumes.values()):
        raise ConfigError(f"volumes {path}: every volume is 0")
    return [volumes[d] for d in range(n)]


def _floor(spec: object, base: Path | None) -> Floor:
    """The floor of a problem file: a path, ``{"path": ...}``, ``{"bundled": NAME}`` or inline."""
    if isinstance(spec, str):
        spec = {"path": spec}
    if not isinstance(spec, MappingABC):
        raise ConfigError(f"a problem's floor must be a file path or an object, got {spec!r}")
    if "path" in spec:
        p = Path(str(spec["path"]))
        return load_floor(p if p.is_absolute() or base is None else base / p)
    if "bundled" in spec:
        name, floors = str(spec["bundled"]), bundled_floors()
        if name not in floors:
            raise ConfigError(f"no bundled floor {name!r}; bundled: {', '.join(floors)}")
        return floors[name]
    layout = spec.get("layout")
    if not isinstance(layout, list) or not all(isinstance(r, str) for r in layout):
        raise ConfigError("an inline floor needs 'layout', a list of row strings (and optionally 'name')")
    return Floor.from_layout(layout, name=str(spec.get("name", "floor")))


def _config(data: MappingABC[str, Any]) -> SimConfig:
    preset = data.get("preset", "paper")
    if not isinstance(preset, str) or preset not in SimConfig.presets():
        raise ConfigError(f"unknown preset {preset!r}; presets: {', '.join(SimConfig.presets())}")
    config = SimConfig.preset(preset)
    changes = data.get("config", {})
    if not isinstance(changes, MappingABC):
        raise ConfigError(f"a problem's 'config' must be an object of SimConfig fields, got {changes!r}")
    return config.replace(**dict(changes)) if changes else config


def _count(data: MappingABC[str, Any], key: str) -> int | None:
    value = data.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"a problem's {key} must be an integer, got {value!r}")
    return value


def problem_from_dict(data: MappingABC[str, Any], base: str | PathLike[str] | None = None) -> Problem:
    """Builds a problem from a problem file's data (see the module docstring).

    Args:
        data: The parsed JSON object.
        base: The folder that relative paths (floor, volumes) are relative to (None: the current one).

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
    folder = None if base is None else Path(base)
    agents, horizon = _count(data, "n_agents"), _count(data, "horizon")
    if "setup" in data:
        extra = sorted({"floor", "n_destinations", "volumes", "weights"} & set(data))
        if extra:
            raise ConfigError(f"a problem with 'setup' takes its floor and volumes from it; drop {extra}")
        setup = _count(data, "setup")
        problem = Problem.setup(int(setup or 0), str(data.get("preset", "paper")))
        problem = problem.replace(config=_config(data)) if "config" in data else problem
        return with_extras(problem.replace(n_agents=agents, horizon=horizon), data, folder)
    for key in ("floor", "n_destinations", "n_agents"):
        if key not in data:
            raise ConfigError(f"a problem needs '{key}' (or 'setup' for one of the study's setups)")
    n = _count(data, "n_destinations")
    weights: Any = data.get("weights", data.get("volumes"))
    if "weights" in data and "volumes" in data:
        raise ConfigError("give a problem's 'volumes' or 'weights', not both")
    if isinstance(weights, str):
        p = Path(weights)
        weights = read_volumes(p if p.is_absolute() or folder is None else folder / p, n)
    problem = Problem(
        _floor(data["floor"], folder),
        int(n or 0),
        int(agents or 0),
        5000 if horizon is None else horizon,
        weights=weights,
        config=_config(data),
    )
    return with_extras(problem, data, folder)


def load_problem(path: str | PathLike[str]) -> Problem:
    """Reads a problem file (JSON; paths inside it are relative to its folder).

    Raises:
        TmoIOError: If the file cannot be read.
        ConfigError: If it is not valid JSON or not a valid problem.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except OSError as e:
        raise TmoIOError(f"cannot read problem {path}: {e}") from e
    except UnicodeDecodeError as e:
        raise ConfigError(f"problem {path} is not UTF-8 text ({e})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"problem {path} is not valid JSON: {e}") from None
    return problem_from_dict(data, base=path.parent)


def save_problem(problem: Problem, path: str | PathLike[str]) -> None:
    """Writes ``problem`` as a self-contained problem file (:func:`problem_to_dict`, JSON).

    Raises:
        TmoIOError: If the file cannot be written.
    """
    from tmo.atomic import atomic_write

    atomic_write(Path(path), (json.dumps(problem_to_dict(problem), indent=1) + "\n").encode())
