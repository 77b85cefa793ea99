"""Every file reader of tmo, fed hostile input: each failure is a ``tmo.TmoError``, never a bare built-in.

Each reader has a target: a hypothesis strategy of file contents (random bytes, or a valid file with random
fields replaced by random JSON values: wrong types, huge integers, deep nesting, NaN and infinities, wrong
shapes; random CSV rows; damaged ``.npy`` headers) and a function that writes them to a file and reads it the
way tmo does. The tests run each target a few hundred times; ``benches/fuzz_readers.py`` runs them longer and
counts what is left untyped.
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import tmo
from tmo.problem import load_problem, read_disabled, read_pinned, read_scenarios, read_volumes
from tmo.runs import RunFolder
from tmo.runs.checkpoint import read_checkpoint, run_identity

# --- values -------------------------------------------------------------------------------------------------

HUGE = [10**23, -(10**23), 2**31, 2**32, 2**63, 2**64, -(2**63) - 1, 10**300]
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 300),
    st.sampled_from(HUGE),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e308, -0.0, 0.5]),
    st.text(max_size=8),
    st.sampled_from(["", "paper", "published", "sortation_small", "x.csv", "/dev/null", "..", "0"]),
)
json_values = st.recursive(
    scalars,
    lambda kids: st.one_of(
        st.lists(kids, max_size=5), st.dictionaries(st.text(max_size=6), kids, max_size=5)
    ),
    max_leaves=20,
)


def deep(depth: int) -> Any:
    """A list nested ``depth`` deep."""
    value: Any = 0
    for _ in range(depth):
        value = [value]
    return value


values = st.one_of(json_values, st.integers(40, 5000).map(deep))


def _paths(record: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path to a value inside a JSON record (keys and list indices), 6 deep at most."""
    out = [prefix] if prefix else []
    if len(prefix) >= 6:
        return out
    if isinstance(record, dict):
        for k, v in record.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(record, list) and len(record) <= 8:
        for i, v in enumerate(record):
            out += _paths(v, (*prefix, i))
    return out


@st.composite
def mutated(draw: st.DrawFn, base: dict[str, Any]) -> dict[str, Any]:
    """``base`` with 1 to 3 of its values replaced by random values, deleted, or a key added."""
    record = json.loads(json.dumps(base))
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(record)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = record
        for key in path[:-1]:
            parent = parent[key]
        how = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if how == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif how == "add" and isinstance(parent, dict):
            parent[draw(st.text(max_size=6))] = draw(values)
        else:
            parent[path[-1]] = draw(values)
    return record


def dumps(record: Any) -> bytes:
    """JSON bytes as Python writes them (NaN and Infinity included)."""
    try:
        return json.dumps(record).encode()
    except (RecursionError, ValueError):  # a value too deep for the writer: write it by hand
        return b"[" * 3000 + b"]" * 3000


# --- the files the readers read -----------------------------------------------------------------------------


@cache
def small_problem() -> tmo.Problem:
    """A small problem with every chute rule and two scenarios."""
    base = tmo.Problem(tmo.Floor.small(), 6, 20, 50)
    return base.replace(
        disabled=[3, 7],
        pinned={0: 1, 5: 2},
        scenarios=[("a", 0.5, [1.0] * 6), ("b", 0.5, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])],
    )


@cache
def problem_forms() -> tuple[dict[str, Any], ...]:
    """A full problem record and two hand-written ones (inline floor and a setup)."""
    return (
        tmo.problem.problem_to_dict(small_problem()),
        {
            "floor": {"bundled": "sortation_small"},
            "n_destinations": 6,
            "n_agents": 20,
            "horizon": 50,
            "volumes": [1, 2, 3, 4, 5, 6],
            "preset": "published",
            "config": {"alpha": 6.0},
            "disabled": [3],
            "pinned": [[0, 1]],
        },
        {"setup": 1, "preset": "published", "n_agents": 30, "horizon": 40},
    )


@cache
def run_config() -> dict[str, Any]:
    """A run folder's config.json as tmo writes it (format 3)."""
    return {
        "format": 3,
        "kind": "ea",
        "config": {"lam": 4, "n_sims": 1},
        "seed": 3,
        "problem": tmo.problem.problem_to_dict(small_problem()),
        "versions": {"tmo": tmo.__version__},
        "git_revision": None,
        "created": "2026-01-01T00:00:00Z",
    }


@cache
def scratch() -> Path:
    """A folder for the fuzzed files (one per process, reused: the targets write one file at a time)."""
    return Path(tempfile.mkdtemp(prefix="tmo-fuzz-"))


def _write(name: str, data: bytes) -> Path:
    path = scratch() / name
    path.write_bytes(data)
    return path


# --- the targets --------------------------------------------------------------------------------------------


def read_problem_bytes(data: bytes) -> None:
    load_problem(_write("problem.json", data))


def read_problem_record(record: Any) -> None:
    load_problem(_write("problem.json", dumps(record)))


cells = st.one_of(
    st.integers(-3, 12).map(str),
    st.sampled_from([str(c) for c in tmo.Floor.small().chutes]),  # cell ids, to get past the first row
    st.sampled_from([str(h) for h in HUGE] + ["nan", "inf", "-inf", "1e400", "", "x", "1.5", "0x10"]),
    st.text(max_size=4),
)
csv_rows = st.lists(st.lists(cells, min_size=0, max_size=4), max_size=10)
HEADERS = {
    "volumes": ["destination,volume"],
    "disabled": ["chute", "cell"],
    "pinned": ["chute,destination", "cell,destination"],
    "scenarios": ["destination,a,b", "destination,a"],
}


def csv_text(header: str, rows: list[list[str]]) -> bytes:
    return ("\n".join([header, *(",".join(r) for r in rows)]) + "\n").encode()


@st.composite
def csv_files(draw: st.DrawFn) -> tuple[str, bytes]:
    kind = draw(st.sampled_from(sorted(HEADERS)))
    valid = st.sampled_from(HEADERS[kind])
    header = draw(st.one_of(valid, valid, valid, st.text(max_size=10)))
    width = len(header.split(","))
    rows = draw(st.one_of(csv_rows, st.lists(st.lists(cells, min_size=width, max_size=width), max_size=8)))
    if kind == "scenarios" and draw(st.booleans()):
        rows = [["probability", *draw(st.lists(cells, max_size=3))], *rows]
    return kind, csv_text(header, rows)


def read_csv_file(case: tuple[str, bytes]) -> None:
    kind, data = case
    path = _write(f"{kind}.csv", data)
    problem = small_problem()
    if kind == "volumes":
        read_volumes(path, 6)
    elif kind == "disabled":
        read_disabled(path, problem.floor)
    elif kind == "pinned":
        read_pinned(path, problem.floor)
    else:
        read_scenarios(path, 6)


def _mapping_json() -> dict[str, Any]:
    return tmo.mapping.random_valid(small_problem(), seed=1).to_dict()


def read_mapping_record(record: Any) -> None:
    tmo.Mapping.load(_write("mapping.json", dumps(record)), small_problem())


def _npy() -> bytes:
    buf = io.BytesIO()
    np.save(buf, tmo.mapping.random_valid(small_problem(), seed=1).theta)
    return buf.getvalue()


@st.composite
def damaged_npy(draw: st.DrawFn) -> bytes:
    """A valid ``.npy`` with its header damaged: bytes replaced, cut short, or a header of random text."""
    data = bytearray(_npy())
    how = draw(st.sampled_from(["bytes", "cut", "header"]))
    if how == "bytes":
        for _ in range(draw(st.integers(1, 4))):
            at = draw(st.integers(0, 127))
            data[at : at + 1] = draw(st.binary(min_size=1, max_size=3))
        return bytes(data)
    if how == "cut":
        return bytes(data[: draw(st.integers(0, len(data) - 1))])
    text = draw(
        st.one_of(
            st.text(max_size=60),
            st.sampled_from(
                [
                    "{'descr': '<i8', 'fortran_order': False, 'shape': (10**23,), }",
                    "{'descr': '<i8', 'fortran_order': False, 'shape': (-1,), }",
                    "{'descr': '|O', 'fortran_order': False, 'shape': (3,), }",
                    "{'descr': '<f8', 'fortran_order': False, 'shape': (40,), }",
                    "{'descr': '<i8', 'fortran_order': False, 'shape': (2, 20), }",
                    "{'descr': '<i8', 'fortran_order': False, 'shape': (40,)",
                    "{'descr': '<i8', 'fortran_order': False, 'shape': ((((((",
                ]
            ),
        )
    ).encode("utf-8", "surrogatepass")
    header = text + b" " * (-(len(text) + 11) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header + bytes(data[128:])


def read_npy(data: bytes) -> None:
    tmo.Mapping.load(_write("mapping.npy", data), small_problem())


def read_run_config(record: Any) -> None:
    folder = scratch() / "run"
    folder.mkdir(exist_ok=True)
    (folder / "config.json").write_bytes(dumps(record))
    RunFolder.open(folder).problem()


def _checkpoint_meta() -> dict[str, Any]:
    identity = run_identity(run_config())
    return {
        "schema": tmo.runs.checkpoint.SCHEMA,
        "kind": "ea",
        "identity": identity,
        "run": tmo.runs.checkpoint.identity_hash(identity),
        "state": {"generation": 2, "population": [[0, 1, 2]]},
        "history": [{"iteration": 0, "best": 1.5}],
        "history_rows": 0,
        "history_bytes": 0,
    }


def _npz(meta: bytes) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, __meta__=np.frombuffer(meta, dtype=np.uint8), elites=np.arange(4))
    return buf.getvalue()


def read_checkpoint_meta(meta: Any) -> None:
    path = _write("checkpoint.npz", _npz(dumps(meta)))
    read_checkpoint(path, kind="ea", identity=run_identity(run_config()))


def read_checkpoint_bytes(damage: tuple[int, bytes]) -> None:
    data = bytearray(_npz(dumps(_checkpoint_meta())))
    at, chunk = damage
    data[at % len(data) : at % len(data) + len(chunk)] = chunk
    path = _write("checkpoint.npz", bytes(data))
    read_checkpoint(path, kind="ea", identity=run_identity(run_config()))


@dataclass(frozen=True)
class Target:
    """A reader under fuzzing: what it is fed and how it reads it."""

    strategy: Callable[[], st.SearchStrategy[Any]]
    read: Callable[[Any], None]


TARGETS: dict[str, Target] = {
    "problem-bytes": Target(lambda: st.binary(max_size=200), read_problem_bytes),
    "problem-record": Target(lambda: st.sampled_from(problem_forms()).flatmap(mutated), read_problem_record),
    "csv": Target(csv_files, read_csv_file),
    "mapping-json": Target(lambda: st.one_of(mutated(_mapping_json()), values), read_mapping_record),
    "mapping-npy": Target(damaged_npy, read_npy),
    "run-config": Target(lambda: mutated(run_config()), read_run_config),
    "checkpoint-meta": Target(lambda: mutated(_checkpoint_meta()), read_checkpoint_meta),
    "checkpoint-bytes": Target(
        lambda: st.tuples(st.integers(0, 10_000), st.binary(min_size=1, max_size=8)), read_checkpoint_bytes
    ),
}


def untyped(target: Target, value: Any) -> BaseException | None:
    """The error other than a ``tmo.TmoError`` that reading ``value`` raises, or None."""
    try:
        target.read(value)
    except tmo.TmoError:
        return None
    except Exception as e:  # anything else is what the fuzzing looks for
        return e
    return None


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_every_failure_is_a_tmo_error(name: str) -> None:
    target = TARGETS[name]

    @settings(
        max_examples=100,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(target.strategy())
    def check(value: Any) -> None:
        error = untyped(target, value)
        assert error is None, f"{name}: {type(error).__name__}: {error}"

    check()


def test_the_base_files_read_back() -> None:
    # the fuzzing starts from files that read: a failure is the mutation's, not the base's
    for form in problem_forms():
        read_problem_record(form)
    read_mapping_record(_mapping_json())
    read_npy(_npy())
    read_run_config(run_config())
    read_checkpoint_meta(_checkpoint_meta())


# --- the probes that used to end in a bare built-in error ---------------------------------------------------


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (b"", "not a valid .npy array"),  # was EOFError, which the command line reported as interrupted
        (b"\x93NUMPY\x01\x00\x20\x00{'descr': '<i8', 'shape': ((((((  \n", "not a valid .npy array"),
        (b"\x93NUMPY\x01\x00", "not a valid .npy array"),
    ],
)
def test_a_damaged_npy_mapping_is_a_mapping_error(tmp_path: Path, data: bytes, match: str) -> None:
    (tmp_path / "m.npy").write_bytes(data)
    with pytest.raises(tmo.MappingError, match=match):
        tmo.Mapping.load(tmp_path / "m.npy", small_problem())


def test_an_npy_larger_than_a_mapping_is_refused_before_it_is_read(tmp_path: Path) -> None:
    path = tmp_path / "m.npy"
    with path.open("wb") as f:
        f.truncate(2**31)
    with pytest.raises(tmo.MappingError, match=r"more than a \.npy mapping of 40 chutes can have"):
        tmo.Mapping.load(path, small_problem())


@pytest.mark.parametrize("name", ["m.npy", "m.json", "checkpoint.npz"])
def test_a_fifo_mapping_or_checkpoint_is_refused_before_it_is_opened(tmp_path: Path, name: str) -> None:
    os.mkfifo(tmp_path / name)

    def read() -> object:
        if name == "checkpoint.npz":
            return read_checkpoint(tmp_path / name, kind="ea", identity=run_identity(run_config()))
        return tmo.Mapping.load(tmp_path / name, small_problem())

    with pytest.raises(tmo.TmoIOError, match="is a FIFO"):
        read()


def test_a_deep_json_mapping_is_a_mapping_error(tmp_path: Path) -> None:
    (tmp_path / "m.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(tmo.MappingError, match="nests lists or objects more than 32 deep"):
        tmo.Mapping.load(tmp_path / "m.json", small_problem())


def test_a_deep_config_json_is_a_damaged_run_folder(tmp_path: Path) -> None:
    (tmp_path / "config.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(tmo.TmoIOError, match="is damaged: nests lists or objects more than 32 deep"):
        RunFolder.open(tmp_path)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"identity": [1]}, "its identity is list, not dict"),
        ({"state": "x"}, "its state is str, not dict"),
        ({"schema": True}, "its schema is bool, not int"),
    ],
)
def test_a_checkpoint_meta_of_the_wrong_types_is_damaged(change: dict[str, Any], match: str) -> None:
    with pytest.raises(tmo.TmoIOError, match=match):
        read_checkpoint_meta(_checkpoint_meta() | change)
