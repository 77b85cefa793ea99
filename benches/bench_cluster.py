"""Benchmark of evaluation on a Dask cluster against the local rayon pool, on the same batch.

Usage::

    python benches/bench_cluster.py                          # setup 2, 100 mappings x 5 sims, 2 workers
    python benches/bench_cluster.py --setup 1 --mappings 20 --workers 2

It times one batch (the study's EA iteration: lambda = 100 mappings x N_e = 5 simulations) three ways, each
after a warm-up batch: locally on all cores; on a loopback ``distributed.LocalCluster`` of ``--workers``
processes with one Dask thread and ``RAYON_NUM_THREADS = cores / workers`` each; and on a
``ProcessPoolExecutor`` of the same size. All three must give bit-identical results (checked). The difference
in time is the cost of the executor: pickling, task scheduling, the tail of the last chunks.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from concurrent.futures import Executor, ProcessPoolExecutor

import numpy as np
import numpy.typing as npt

import tmo


def timed(
    problem: tmo.Problem,
    thetas: npt.NDArray[np.int64],
    sims: int,
    executor: Executor | None,
    threads: int | None,
) -> tuple[float, tmo.BatchResult]:
    """Wall time of one batch (after a warm-up batch of the same size) and its result."""
    tmo.evaluate_batch(thetas, problem, n_sims=sims, seed=1, executor=executor, n_threads=threads)
    t0 = time.perf_counter()
    res = tmo.evaluate_batch(thetas, problem, n_sims=sims, seed=0, executor=executor, n_threads=threads)
    return time.perf_counter() - t0, res


def main() -> None:
    """Parses the command line and prints the three timings."""
    from distributed import Client, LocalCluster

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--setup", type=int, default=2)
    ap.add_argument("--preset", default="published")
    ap.add_argument("--mappings", type=int, default=100)
    ap.add_argument("--sims", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--cores", type=int, default=os.cpu_count() or 1, help="cores to use in all (default: all)"
    )
    args = ap.parse_args()
    cores = args.cores
    per_worker = max(1, cores // args.workers)
    print(
        f"tmo {tmo.__version__}, Python {platform.python_version()}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs, using {cores}"
    )
    problem = tmo.Problem.setup(args.setup, args.preset)
    thetas = np.stack([tmo.mapping.random_valid(problem, seed=s).theta for s in range(args.mappings)])
    n = args.mappings * args.sims
    print(f"setup {args.setup}, preset {args.preset}: {args.mappings} mappings x {args.sims} sims = {n} sims")

    t_local, local = timed(problem, thetas, args.sims, None, cores)
    print(f"  local rayon pool, {cores} threads: {t_local:.2f} s ({n / t_local:.2f} sims/s)")

    os.environ["RAYON_NUM_THREADS"] = str(per_worker)  # inherited by the worker processes
    with (
        LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        ) as cluster,
        Client(cluster) as client,
    ):
        t_dask, res = timed(problem, thetas, args.sims, client.get_executor(), None)
    assert np.array_equal(res.pickups, local.pickups)
    assert np.array_equal(res.sorted, local.sorted)
    print(
        f"  Dask LocalCluster, {args.workers} workers x {per_worker} threads: {t_dask:.2f} s "
        f"({n / t_dask:.2f} sims/s, {100 * (t_dask / t_local - 1):+.1f}% against local)"
    )

    with ProcessPoolExecutor(args.workers) as pool:
        t_pool, res = timed(problem, thetas, args.sims, pool, per_worker)
    assert np.array_equal(res.pickups, local.pickups)
    assert np.array_equal(res.sorted, local.sorted)
    print(
        f"  ProcessPoolExecutor, {args.workers} processes x {per_worker} threads: {t_pool:.2f} s "
        f"({n / t_pool:.2f} sims/s, {100 * (t_pool / t_local - 1):+.1f}% against local)"
    )
    print("  results: bit-identical in all three")


if __name__ == "__main__":
    main()
