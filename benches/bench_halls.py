"""Large halls: how the cost of a simulation grows with the floor, from the study's four setups to a
140 x 500 hall with 10,000 robots.

Usage::

    python benches/bench_halls.py                        # every floor of the table, one after another
    python benches/bench_halls.py --floors hall_140_500  # the 140 x 500 hall: 10,000 robots, 5,000 steps
    python benches/bench_halls.py --steps 500 --repeat 1

Every floor runs in a fresh subprocess, so that its peak resident memory is its own. For each it prints the
cells, chutes, destinations and robots, the bytes of the distance tables (``Floor.table_bytes()``, stated
before they are built), the time to build them on all cores (the first query of a distance builds them), the
best of ``--repeat`` single-thread simulations of a random valid mapping (preset ``paper``, ``--steps``
steps) with its throughput (packages per step, a check that the simulation did its work), and the process's
peak resident memory. Both memory figures are in MB of 10^6 bytes. The halls follow the study's sparse pattern
(``Floor.generate`` with pitch 3, the pattern of setups 2 and 4) with 40% as many destinations as chutes (as
in setups 2 and 4) and one robot per 7 cells (10,000 on 140 x 500). The 140 x 500 hall's tables need about 4.7
GiB, more than tmo's default memory budget of 2 GiB: this script gives the halls' processes a budget of 8 GiB
(``TMO_MEMORY_BUDGET_MB``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from dataclasses import dataclass

import tmo


@dataclass(frozen=True)
class Hall:
    """A floor of the table: a study setup, or a generated hall."""

    name: str
    setup: int | None = None
    rows: int = 0
    cols: int = 0

    def problem(self, steps: int) -> tmo.Problem:
        """The floor's problem with ``steps`` timesteps."""
        if self.setup is not None:
            return tmo.Problem.setup(self.setup).replace(horizon=steps)
        floor = tmo.Floor.generate(self.rows, self.cols, pitch=3, name=self.name)
        robots = round(self.rows * self.cols / 7 / 100) * 100
        return tmo.Problem(floor, round(0.4 * floor.n_chutes), robots, steps)


#: The memory budget (MiB) of the generated halls' processes: room for the 140 x 500 hall's tables.
HALL_BUDGET_MIB = 8192

HALLS = [
    *(Hall(f"setup{k}", setup=k) for k in (1, 2, 3, 4)),
    Hall("hall_70_150", rows=70, cols=150),
    Hall("hall_100_300", rows=100, cols=300),
    Hall("hall_140_500", rows=140, cols=500),
]


def measure(hall: Hall, steps: int, repeat: int) -> dict[str, object]:
    """Builds the hall's tables and times its simulations (run in the subprocess of one floor)."""
    problem = hall.problem(steps)
    floor = problem.floor
    theta = tmo.mapping.random_valid(problem, seed=0).theta[None, :]
    t0 = time.perf_counter()
    floor.distance(int(floor.workstations[0]), int(floor.endpoints[0]))  # builds the tables, all cores
    t_tables = time.perf_counter() - t0
    best = float("inf")
    throughput = 0.0
    for r in range(repeat):
        t0 = time.perf_counter()
        res = tmo.evaluate_batch(theta, problem, n_sims=1, seed=r, n_threads=1)
        best = min(best, time.perf_counter() - t0)
        throughput = float(res.throughput[0, 0])
    return {
        "name": hall.name,
        "cells": floor.rows * floor.cols,
        "chutes": floor.n_chutes,
        "destinations": problem.n_destinations,
        "robots": problem.n_agents,
        "steps": steps,
        "table_mb": floor.table_bytes() / 1e6,
        "tables_s": t_tables,
        "sim_s": best,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6,
        "throughput": throughput,
    }


def run_one(hall: Hall, steps: int, repeat: int) -> dict[str, object]:
    """Measures ``hall`` in a fresh Python process (a generated hall with a budget of ``HALL_BUDGET_MIB``)."""
    env = dict(os.environ)
    if hall.setup is None:
        env["TMO_MEMORY_BUDGET_MB"] = str(HALL_BUDGET_MIB)
    out = subprocess.run(
        [sys.executable, __file__, "--one", hall.name, "--steps", str(steps), "--repeat", str(repeat)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    row: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    return row


def main() -> None:
    """Parses the command line and prints the table (or, with ``--one``, one floor's JSON row)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--floors", nargs="+", default=[h.name for h in HALLS], choices=[h.name for h in HALLS])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args()
    by_name = {h.name: h for h in HALLS}
    if args.one:
        print(json.dumps(measure(by_name[args.one], args.steps, args.repeat)))
        return
    print(
        f"tmo {tmo.__version__}, Python {platform.python_version()}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs, {args.steps} steps, best of {args.repeat}"
    )
    print(
        "| floor | cells | chutes | N | robots | steps | tables MB | tables s | s per simulation "
        "| throughput | peak RSS MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.floors:
        r = run_one(by_name[name], args.steps, args.repeat)
        print(
            f"| {r['name']} | {r['cells']:,} | {r['chutes']:,} | {r['destinations']:,} | {r['robots']:,} "
            f"| {r['steps']:,} | {r['table_mb']:,.1f} | {r['tables_s']:.2f} | {r['sim_s']:.2f} "
            f"| {r['throughput']:.2f} | {r['peak_rss_mb']:,.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
