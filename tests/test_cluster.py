"""A real Dask cluster on loopback: local results, a worker killed mid-batch, a scheduler killed mid-run."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tmo
from tests.helpers import REPO
from tmo.cli.common import ProblemChoice
from tmo.optim.ea import EAConfig, run_ea

distributed = pytest.importorskip("distributed")

FIELDS = ("pickups", "sorted", "recirculated", "closures", "closed_chute_steps")


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    """Two worker processes with one thread each, on loopback only."""
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=40,
        ) as cluster,
        distributed.Client(cluster) as c,
    ):
        c.wait_for_workers(2, timeout=60)
        yield c


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 8, 30, 200)


def _thetas(problem: tmo.Problem, n: int) -> np.ndarray:
    return np.stack([tmo.mapping.random_valid(problem, seed=s).theta for s in range(n)])


def test_cluster_gives_the_local_result(client: Any, problem: tmo.Problem) -> None:
    thetas = _thetas(problem, 9)
    local = tmo.evaluate_batch(thetas, problem, n_sims=3, seed=2, index_offset=5)
    for chunk_size in (None, 1, 4):
        res = tmo.evaluate_batch(
            thetas,
            problem,
            n_sims=3,
            seed=2,
            index_offset=5,
            executor=client.get_executor(),
            chunk_size=chunk_size,
        )
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(res, name), getattr(local, name), err_msg=name)


def test_workers_pick_their_threads(client: Any) -> None:
    """A worker with one thread gives its chunk every core of the machine (no RAYON_NUM_THREADS set)."""
    ex = client.get_executor()
    assert tmo.parallel.executor_slots(ex) == 2
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    env = client.run(lambda: os.environ.get("RAYON_NUM_THREADS"))
    if all(v is None for v in env.values()):
        assert ex.submit(tmo.parallel.worker_threads).result() == cores


def test_optimisers_give_the_local_result(client: Any, problem: tmo.Problem, tmp_path: Path) -> None:
    config = EAConfig(lam=6, n_evals=30, n_sims=2, seed=5, greedy_init=True)
    local = run_ea(problem, config, out=tmp_path / "local", progress=False)
    dist = run_ea(problem, config, out=tmp_path / "dask", progress=False, executor=client.get_executor())
    assert dist.best == local.best
    assert dist.best_throughput == local.best_throughput
    assert [r["best"] for r in dist.history] == [r["best"] for r in local.history]
    qd_config = tmo.MapElitesConfig(lam=6, n_evals=24, n_sims=2, seed=1, dims=(5, 5))
    a = tmo.run_map_elites(problem, qd_config, out=tmp_path / "qd-local", progress=False)
    b = tmo.run_map_elites(
        problem, qd_config, out=tmp_path / "qd-dask", progress=False, executor=client.get_executor()
    )
    assert a.best == b.best
    assert a.best_throughput == b.best_throughput
    assert (tmp_path / "qd-local" / "archive.csv").read_text() == (
        tmp_path / "qd-dask" / "archive.csv"
    ).read_text()


def test_a_worker_killed_during_a_batch(client: Any) -> None:
    """The scheduler re-runs the dead worker's chunk elsewhere; the batch equals the local one."""
    problem = tmo.Problem(tmo.Floor.small(), 8, 40, 4000)
    thetas = _thetas(problem, 6)
    local = tmo.evaluate_batch(thetas, problem, n_sims=30, seed=3)
    pids_before = client.run(os.getpid)
    out: dict[str, Any] = {}

    def run() -> None:
        try:
            out["res"] = tmo.evaluate_batch(
                thetas, problem, n_sims=30, seed=3, executor=client.get_executor(), chunk_size=1
            )
        except BaseException as e:  # reported by the assertion below
            out["error"] = e

    thread = threading.Thread(target=run)
    thread.start()
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline and thread.is_alive():
        busy = [w for w, keys in client.processing().items() if keys]
        victim = busy[0] if busy else None
        time.sleep(0.01)
    assert victim is not None, "no worker was seen processing a chunk"
    os.kill(pids_before[victim], signal.SIGKILL)
    thread.join(timeout=300)
    assert not thread.is_alive()
    assert "error" not in out, out.get("error")
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(out["res"], name), getattr(local, name), err_msg=name)
    client.wait_for_workers(2, timeout=60)  # the nanny restarts the killed worker
    assert set(client.run(os.getpid).values()) != set(pids_before.values())


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start(*args: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", *args], cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


def _tmo(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tmo.cli", *args], cwd=REPO, capture_output=True, text=True, timeout=timeout
    )


EVALS = 1000
RUN = (  # the study's EA w/ greedy init, which the reference below runs in process
    "--method",
    "ea-greedy",
    "--destinations",
    "8",
    "--agents",
    "30",
    "--horizon",
    "400",
    "--lam",
    "10",
    "--sims",
    "2",
    "--seed",
    "4",
)


def test_a_dead_scheduler_stops_the_run_which_resumes(tmp_path: Path) -> None:
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _start(
        "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"
    )
    worker = _start(
        "distributed.cli.dask_worker", address, "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"
    )
    run = tmp_path / "run"
    try:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "tmo.cli",
                "optimize",
                *RUN,
                "--evals",
                str(EVALS),
                "--out",
                str(run),
                "--scheduler",
                address,
                "--no-progress",
            ],
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 120
        while not (run / "checkpoint.npz").exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert (run / "checkpoint.npz").exists(), proc.communicate()
        scheduler.send_signal(signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        for p in (scheduler, worker):
            p.kill()
            p.wait()
    assert proc.returncode == 2, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("error: the Dask client lost its scheduler"), err
    assert f"tmo optimize --resume {run}" in last
    state = tmo.RunFolder.open(run).load_checkpoint()
    assert state is not None
    assert 10 <= int(state.state["n_evals"]) < EVALS
    resumed = _tmo("optimize", "--resume", str(run), "--no-progress")
    assert resumed.returncode == 0, resumed.stderr
    problem = ProblemChoice(None, None, "paper", 30, 400, 8).build()
    config = EAConfig(lam=10, n_evals=EVALS, n_sims=2, seed=4, greedy_init=True)
    reference = run_ea(problem, config, out=tmp_path / "reference", progress=False)
    assert f"best throughput {reference.best_throughput:.4f}" in resumed.stdout
    final = tmo.RunFolder.open(run).load_checkpoint()
    assert final is not None
    assert [r["best"] for r in final.history] == [r["best"] for r in reference.history]
    assert np.array_equal(np.load(run / "best.npy"), reference.best.theta)


def test_unreachable_scheduler_is_a_clear_error() -> None:
    address = f"tcp://127.0.0.1:{_free_port()}"
    res = _tmo("optimize", *RUN, "--evals", "20", "--scheduler", address, "--scheduler-timeout", "2")
    assert res.returncode == 2
    assert f"error: cannot reach the Dask scheduler at {address} within 2 s" in res.stderr


def test_study_on_the_cluster_gives_the_local_results(client: Any, tmp_path: Path) -> None:
    from tmo.study import TINY, parse_setups, run_study

    small = parse_setups("small")
    local = run_study(TINY, small, out=tmp_path / "local", docs=tmp_path / "d1", threads=1, progress=False)
    dist = run_study(
        TINY,
        small,
        out=tmp_path / "dask",
        docs=tmp_path / "d2",
        progress=False,
        executor=client.get_executor(),
    )
    a, b = local.results["small"], dist.results["small"]
    assert a["mappings"] == b["mappings"]
    assert a["table"] == b["table"]
    assert [r["best_throughput"] for r in a["ea"].values()] == [
        r["best_throughput"] for r in b["ea"].values()
    ]
    assert a["qd"]["best_throughput"] == b["qd"]["best_throughput"]
