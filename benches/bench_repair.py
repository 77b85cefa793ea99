"""Benchmark of repair: the Rust flow repair against the PuLP + CBC MILP.

    .venv/bin/python benches/bench_repair.py [--flow-runs 5] [--batch 100] [--no-milp]

Setup 3 (703 chutes x 300 destinations): one random invalid mapping (uniform draws, 5% out-of-range
entries), median of `--flow-runs` flow repairs and one MILP solve on the same input. Setup 1: a batch of
`--batch` such mappings repaired in one call (all cores). Prints the figures and checks that both methods
change as many chutes.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import tmo
from tmo.mapping import repair_array


def invalid_mappings(problem: tmo.Problem, b: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    m, n = problem.n_chutes, problem.n_destinations
    thetas = rng.integers(0, n, size=(b, m))
    for row in thetas:
        row[rng.choice(m, size=m // 20, replace=False)] = n + 3
    return thetas


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--flow-runs", type=int, default=5)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--no-milp", action="store_true")
    args = ap.parse_args()
    print(f"tmo {tmo.__version__}, {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs")

    p3 = tmo.Problem.setup(3)
    theta = invalid_mappings(p3, 1, seed=3)[0]
    times = []
    for _ in range(args.flow_runs):
        t = time.perf_counter()
        by_flow = repair_array(theta, p3)
        times.append(time.perf_counter() - t)
    changed = int((by_flow != theta).sum())
    median = statistics.median(times) * 1e3
    print(
        f"setup 3 ({p3.n_chutes} x {p3.n_destinations}), flow: median {median:.3f} ms "
        f"of {args.flow_runs} (min {min(times) * 1e3:.3f} ms), {changed} chutes changed"
    )
    if not args.no_milp:
        t = time.perf_counter()
        by_milp = repair_array(theta, p3, method="milp")
        dt = time.perf_counter() - t
        changed_milp = int((by_milp != theta).sum())
        cbc = tmo.mapping.find_cbc()
        print(f"setup 3, milp (PuLP + CBC {cbc}): {dt:.2f} s, {changed_milp} chutes changed")
        assert changed_milp == changed, "flow and MILP disagree on the optimum"

    p1 = tmo.Problem.setup(1)
    batch = invalid_mappings(p1, args.batch, seed=1)
    repair_array(batch[:2], p1)  # warm up the thread pool
    times = []
    for _ in range(args.flow_runs):
        t = time.perf_counter()
        repair_array(batch, p1)
        times.append(time.perf_counter() - t)
    print(
        f"setup 1 ({p1.n_chutes} x {p1.n_destinations}), flow batch of {args.batch}: "
        f"median {statistics.median(times) * 1e3:.3f} ms of {args.flow_runs}"
    )


if __name__ == "__main__":
    main()
