"""End-to-end benchmark of ``tmo.evaluate_batch``: simulations per second on 1 and 2 threads, and peak memory.

Usage::

    python benches/bench_evaluate.py                 # setups 1 and 3, 1 and 2 threads
    python benches/bench_evaluate.py --setups 1 --mappings 4 --sims 5
    python benches/bench_evaluate.py --memory 3      # peak resident memory, 20 mappings x 5 sims on setup 3

Each timing is the best of ``--repeat`` runs of the same batch (same seed, so the same work). The first call
on a floor builds its distance tables; a warm-up call does that before timing.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import time

import numpy as np
import numpy.typing as npt

import tmo


def batch(problem: tmo.Problem, n: int) -> npt.NDArray[np.int64]:
    """``n`` random valid mappings of ``problem`` as a ``[n, M]`` array."""
    return np.stack([tmo.mapping.random_valid(problem, seed=s).theta for s in range(n)])


def time_batch(
    problem: tmo.Problem, thetas: npt.NDArray[np.int64], sims: int, threads: int, repeat: int
) -> float:
    """Best wall time of ``repeat`` evaluations."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        tmo.evaluate_batch(thetas, problem, n_sims=sims, n_threads=threads)
        best = min(best, time.perf_counter() - t0)
    return best


def memory(setup: int, preset: str) -> None:
    """Peak resident memory of a batch of 20 mappings x 5 simulations on ``setup``."""
    problem = tmo.Problem.setup(setup, preset)
    thetas = batch(problem, 20)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    res = tmo.evaluate_batch(thetas, problem, n_sims=5)
    dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"setup {setup}: 20 mappings x 5 sims in {dt:.2f} s; peak RSS {peak:.1f} MB "
        f"(before the batch {before:.1f} MB); mean throughput {res.mean().mean():.3f}"
    )


def speed(setups: list[int], preset: str, mappings: int, sims: int, repeat: int) -> None:
    """Times the same batch with 1 and 2 threads on each setup."""
    for k in setups:
        problem = tmo.Problem.setup(k, preset)
        thetas = batch(problem, mappings)
        tmo.evaluate_batch(thetas[:1], problem, n_sims=1, n_threads=1)  # builds the distance tables
        n = mappings * sims
        t1 = time_batch(problem, thetas, sims, 1, repeat)
        t2 = time_batch(problem, thetas, sims, 2, repeat)
        steps = n * problem.n_agents * problem.horizon
        print(f"setup {k} ({problem.n_agents} robots, T={problem.horizon}, {n} sims, preset {preset}):")
        print(
            f"  1 thread : {t1:.3f} s, {n / t1:.2f} sims/s, {t1 / n:.4f} s/sim, "
            f"{steps / t1:.3e} robot-steps/s"
        )
        print(f"  2 threads: {t2:.3f} s, {n / t2:.2f} sims/s, {t2 / n:.4f} s/sim, speed-up {t1 / t2:.2f}x")


def main() -> None:
    """Parses the command line and runs the requested measurement."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--setups", type=int, nargs="+", default=[1, 3])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--mappings", type=int, default=4)
    ap.add_argument("--sims", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--memory", type=int, metavar="SETUP", help="only measure peak memory of a 20 x 5 batch")
    args = ap.parse_args()
    print(
        f"tmo {tmo.__version__}, Python {platform.python_version()}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs"
    )
    if args.memory is not None:
        memory(args.memory, args.preset)
    else:
        speed(args.setups, args.preset, args.mappings, args.sims, args.repeat)


if __name__ == "__main__":
    main()
