"""The study's cache (tmo.study.cache): a finished step's file is reused, another step's refused, and a file
of cache format 1 (its problem hash of an earlier form of the problem) recomputed when it is the same step."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import tmo
from tmo.study.cache import CACHE_FORMAT, cached, read_cached

KEY = {"problem": "0123456789abcdef", "n_sims": 2, "seed": 5}


def _write(path: Path, fmt: int, key: dict[str, object]) -> None:
    record = {"format": fmt, "key": key, "elapsed_s": 1.0, "created": "20250101T000000Z", "result": {"x": 1}}
    path.write_text(json.dumps(record))


def test_a_format_1_file_of_the_same_step_is_recomputed(tmp_path: Path) -> None:
    path = tmp_path / "cell.json"
    _write(path, 1, {**KEY, "problem": "fedcba9876543210"})
    assert read_cached(path, KEY) is None
    record = cached(path, KEY, lambda: {"x": 2})
    assert record["result"] == {"x": 2}
    stored = json.loads(path.read_text())
    assert (stored["format"], stored["key"]) == (CACHE_FORMAT, KEY) == (2, KEY)
    assert cached(path, KEY, lambda: pytest.fail("recomputed"))["result"] == {"x": 2}


def test_a_format_1_file_of_another_step_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "cell.json"
    _write(path, 1, {**KEY, "problem": "fedcba9876543210", "n_sims": 3})
    with pytest.raises(tmo.ConfigError, match=r"n_sims \(file 3, requested 2\)"):
        cached(path, KEY, lambda: pytest.fail("recomputed"))
    _write(path, 2, {**KEY, "problem": "fedcba9876543210"})  # format 2: the problem itself differs
    with pytest.raises(tmo.ConfigError, match=r"problem \(file 'fedcba9876543210'"):
        cached(path, KEY, lambda: pytest.fail("recomputed"))


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"{not json", r"study step .*cell\.json is damaged: is not valid JSON .*; delete it and re-run"),
        (b"\xff\xfe", "is damaged: is not UTF-8 text"),
        (json.dumps({"format": 9, "key": KEY, "result": 1}).encode(), "not a tmo study cache file"),
        (json.dumps({"format": 2, "key": [1], "result": 1}).encode(), "not a tmo study cache file"),
    ],
)
def test_a_damaged_file_is_an_io_error_naming_the_fix(tmp_path: Path, content: bytes, match: str) -> None:
    path = tmp_path / "cell.json"
    path.write_bytes(content)
    with pytest.raises(tmo.TmoIOError, match=match):
        cached(path, KEY, lambda: pytest.fail("recomputed"))
