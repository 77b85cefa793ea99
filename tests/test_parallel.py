"""Evaluation on an executor (tmo.parallel): chunking, bit-identical results, retries and broken executors."""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest

import tmo
from tmo.parallel import evaluate_chunk, executor_slots, run_chunks, worker_threads

FIELDS = ("pickups", "sorted", "recirculated", "closures", "closed_chute_steps", "throughput")


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 8, 30, 200)


@pytest.fixture(scope="module")
def thetas(problem: tmo.Problem) -> np.ndarray:
    return np.stack([tmo.mapping.random_valid(problem, seed=s).theta for s in range(7)])


@pytest.fixture(scope="module")
def pool() -> Any:
    with ProcessPoolExecutor(2) as ex:
        yield ex


def assert_same(a: tmo.BatchResult, b: tmo.BatchResult) -> None:
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("chunk_size", [None, 1, 3, 7, 50])
def test_process_pool_gives_the_local_result_for_any_chunking(
    problem: tmo.Problem, thetas: np.ndarray, pool: ProcessPoolExecutor, chunk_size: int | None
) -> None:
    kw: dict[str, Any] = {
        "n_sims": 3,
        "seed": 9,
        "index_offset": 40,
        "record_visits": True,
        "record_usage": True,
    }
    local = tmo.evaluate_batch(thetas, problem, **kw)
    res = tmo.evaluate_batch(
        thetas,
        problem,
        **kw,
        executor=pool,
        chunk_size=chunk_size,
    )
    assert_same(local, res)
    assert res.visits is not None
    assert local.visits is not None
    np.testing.assert_array_equal(res.visits, local.visits)
    assert res.positions is None
    for name in ("dest_recirculated", "chute_drops", "chute_closed_steps"):
        np.testing.assert_array_equal(getattr(res, name), getattr(local, name), err_msg=name)
        assert getattr(res, name) is not None


def test_chunks_use_the_batch_offset(
    problem: tmo.Problem, thetas: np.ndarray, pool: ProcessPoolExecutor
) -> None:
    """A row's simulations depend on its global index: shifting the offset changes them, like a local run."""
    a = tmo.evaluate_batch(thetas, problem, n_sims=2, seed=1, index_offset=0, executor=pool, chunk_size=2)
    b = tmo.evaluate_batch(thetas, problem, n_sims=2, seed=1, index_offset=1, executor=pool, chunk_size=2)
    assert not np.array_equal(a.pickups, b.pickups)
    np.testing.assert_array_equal(
        a.pickups[1:], tmo.evaluate_batch(thetas[1:], problem, n_sims=2, seed=1, index_offset=1).pickups
    )


def test_invalid_mapping_is_named_by_its_batch_row(
    problem: tmo.Problem, thetas: np.ndarray, pool: ProcessPoolExecutor
) -> None:
    bad = thetas.copy()
    bad[5] = 0
    with pytest.raises(tmo.MappingError, match="mapping 5 is invalid"):
        tmo.evaluate_batch(bad, problem, executor=pool, chunk_size=2)
    with pytest.raises(tmo.MappingError):
        tmo.evaluate_batch(thetas[:, :-1], problem, executor=pool)


class FlakyExecutor(ThreadPoolExecutor):
    """Fails the first ``failures`` submissions of each chunk (known by its offset) with a lost connection."""

    def __init__(self, failures: int) -> None:
        super().__init__(2)
        self.failures = failures
        self.calls: dict[int, int] = {}

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        offset = int(args[4])
        self.calls[offset] = self.calls.get(offset, 0) + 1
        if self.calls[offset] <= self.failures:
            fut: Future[Any] = Future()
            fut.set_exception(ConnectionResetError("connection to the worker lost"))
            return fut
        return super().submit(fn, *args, **kwargs)


def test_failed_chunks_are_rerun_once_each(problem: tmo.Problem, thetas: np.ndarray) -> None:
    local = tmo.evaluate_batch(thetas, problem, n_sims=2, seed=4)
    with FlakyExecutor(failures=2) as ex:
        res = tmo.evaluate_batch(thetas, problem, n_sims=2, seed=4, executor=ex, chunk_size=3)
    assert_same(local, res)
    assert ex.calls == {0: 3, 3: 3, 6: 3}  # two failures and one success per chunk, nothing run twice


def test_a_chunk_that_keeps_failing_is_a_cluster_error(problem: tmo.Problem, thetas: np.ndarray) -> None:
    with FlakyExecutor(failures=3) as ex, pytest.raises(tmo.ClusterError, match="failed 3 times"):
        tmo.evaluate_batch(thetas, problem, executor=ex, chunk_size=4)
    with FlakyExecutor(failures=1) as ex, pytest.raises(tmo.ClusterError, match="ConnectionResetError"):
        run_chunks(ex, problem, thetas, n_sims=1, seed=0, index_offset=0, n_threads=1, flags={}, retries=0)


class CountingExecutor(ThreadPoolExecutor):
    def __init__(self) -> None:
        super().__init__(1)
        self.submitted = 0

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        self.submitted += 1
        return super().submit(fn, *args, **kwargs)


def test_tmo_errors_in_a_worker_are_not_retried(problem: tmo.Problem, thetas: np.ndarray) -> None:
    with CountingExecutor() as ex, pytest.raises(tmo.ConfigError, match="n_threads"):
        run_chunks(ex, problem, thetas, n_sims=1, seed=0, index_offset=0, n_threads=0, flags={}, chunk_size=7)
    assert ex.submitted == 1


def _die() -> None:
    os._exit(3)


def test_a_broken_process_pool_is_a_cluster_error(problem: tmo.Problem, thetas: np.ndarray) -> None:
    with ProcessPoolExecutor(1) as ex:
        with pytest.raises(Exception):  # noqa: B017, PT011 - the pool's own BrokenProcessPool
            ex.submit(_die).result()
        with pytest.raises(tmo.ClusterError, match="cannot take work"):
            tmo.evaluate_batch(thetas, problem, executor=ex)
    with pytest.raises(tmo.ClusterError, match="cannot take work"):
        tmo.evaluate_batch(thetas, problem, executor=ex)  # shut down


def test_bad_chunk_parameters(problem: tmo.Problem, thetas: np.ndarray, pool: ProcessPoolExecutor) -> None:
    for bad in (0, -1, 2.5, True):
        with pytest.raises(tmo.ConfigError, match="chunk_size"):
            tmo.evaluate_batch(thetas, problem, executor=pool, chunk_size=bad)  # type: ignore[arg-type]
    with pytest.raises(tmo.ConfigError, match="retries"):
        run_chunks(pool, problem, thetas, n_sims=1, seed=0, index_offset=0, n_threads=1, flags={}, retries=-1)


def test_worker_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("RAYON_NUM_THREADS", raising=False)
    assert worker_threads(3) == 3
    assert worker_threads() is None  # not in a Dask worker: all cores
    monkeypatch.setenv("RAYON_NUM_THREADS", "2")
    assert worker_threads() == 2
    assert worker_threads(5) == 5
    monkeypatch.setenv("RAYON_NUM_THREADS", "zero")
    assert worker_threads() is None


def test_executor_slots(pool: ProcessPoolExecutor) -> None:
    assert executor_slots(pool) == 2
    with ThreadPoolExecutor(3) as ex:
        assert executor_slots(ex) == 3


def test_evaluate_chunk_is_the_core_batch(problem: tmo.Problem, thetas: np.ndarray) -> None:
    raw = evaluate_chunk(problem, thetas[2:4], 2, 5, 12, 1, {"record_visits": False})
    local = tmo.evaluate_batch(thetas, problem, n_sims=2, seed=5, index_offset=10)
    np.testing.assert_array_equal(raw["pickups"], local.pickups[2:4])
