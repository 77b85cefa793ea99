"""Checkpoints are written at most every CHECKPOINT_EVERY_S seconds; one held back is not lost in-process."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

import tmo
import tmo.optim.session
from tests.helpers import fail_after
from tmo.runs import RunFolder

PROBLEM = tmo.Problem(tmo.Floor.small(), 13, 30, 120)
CONFIG = tmo.EAConfig(lam=4, n_evals=80, n_sims=1, seed=2, n_threads=1)
ITERATIONS = 20  # 80 evaluations, 4 a batch


def _count_saves(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The history rows of every checkpoint written from now on."""
    saved: list[int] = []
    real = RunFolder.save_checkpoint

    def save(self: RunFolder, state: dict[str, Any], history: Any, arrays: Any = None) -> None:
        saved.append(len(history))
        real(self, state, history, arrays)

    monkeypatch.setattr(RunFolder, "save_checkpoint", save)
    return saved


def test_a_quick_run_writes_its_first_and_last_checkpoints(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(tmo.optim.session, "CHECKPOINT_EVERY_S", 3600.0)
    saved = _count_saves(monkeypatch)
    res = tmo.run_ea(PROBLEM, CONFIG, out=tmp_path / "run", progress=False)
    assert len(res.history) == ITERATIONS
    assert saved == [1, ITERATIONS]  # the first iteration's, then the held-back last one at the end
    loaded = RunFolder.open(tmp_path / "run").load_checkpoint()
    assert loaded is not None
    assert len(loaded.history) == ITERATIONS
    assert len((tmp_path / "run" / "history.csv").read_text().splitlines()) == 1 + ITERATIONS


def test_every_iteration_is_written_when_they_are_far_enough_apart(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(tmo.optim.session, "CHECKPOINT_EVERY_S", 0.0)
    saved = _count_saves(monkeypatch)
    tmo.run_ea(PROBLEM, CONFIG, out=tmp_path / "run", progress=False)
    assert saved == list(range(1, ITERATIONS + 1))


def test_ctrl_c_writes_the_held_checkpoint_and_the_run_resumes_to_the_same_result(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    whole = tmo.run_ea(PROBLEM, CONFIG, out=tmp_path / "whole", progress=False)
    monkeypatch.setattr(tmo.optim.session, "CHECKPOINT_EVERY_S", 3600.0)
    saved = _count_saves(monkeypatch)
    fail_after(monkeypatch, 11, KeyboardInterrupt)  # 11 batches (11 history rows), then Ctrl-C
    with pytest.raises(tmo.Interrupted, match="--resume"):
        tmo.run_ea(PROBLEM, CONFIG, out=tmp_path / "cut", progress=False)
    assert saved == [1, 11]  # the first, and the one held back, written as the session ended
    monkeypatch.undo()
    loaded = RunFolder.open(tmp_path / "cut").load_checkpoint()
    assert loaded is not None
    assert len(loaded.history) == 11
    again = tmo.run_ea(PROBLEM, CONFIG, resume=tmp_path / "cut", progress=False)
    assert (again.best, again.best_throughput, again.n_evals) == (
        whole.best,
        whole.best_throughput,
        whole.n_evals,
    )
    timing = ("evals_per_s", "elapsed_s", "sim_s", "iteration_s")
    strip = [{k: v for k, v in r.items() if k not in timing} for r in whole.history]
    assert [{k: v for k, v in r.items() if k not in timing} for r in again.history] == strip
