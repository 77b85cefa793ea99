"""Two builds of tmo side by side: one-thread simulation time of the study's setups, alternating old and new.

Each build is a checkout with its own ``.venv`` (``make install`` in it), for example two git worktrees of
two commits. For every round and setup the script runs four fresh processes, old, new, new, old, so that a
drift of the machine's load hits both builds alike. Each process builds the setup's distance tables with a
first distance query (timed: the first call's table build), then simulates one random valid mapping ``--sims``
times on one thread with ``tmo.evaluate_batch`` and reports the wall time and the process's CPU time per
simulation. The CPU time is what to compare on a shared machine: other processes stretch the wall time far
more. The two builds' throughputs must be identical (same input, same numbers); the script fails otherwise.

Example::

    .venv/bin/python benches/compare_builds.py ../bench-old ../bench-new --setups 1 2 3 4 --rounds 10

It prints, per setup, the medians of both builds and the median and range of the per-pair ratios new / old
(below 1: the new build is faster; its speed relative to the old one is the inverse).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path
from typing import Any

#: The measurement, run by each build's own interpreter.
CHILD = """
import json, sys, time
import tmo
setup, sims = int(sys.argv[1]), int(sys.argv[2])
problem = tmo.Problem.setup(setup)
floor = problem.floor
t0 = time.perf_counter()
floor.distance(int(floor.workstations[0]), int(floor.endpoints[0]))
tables = time.perf_counter() - t0
theta = tmo.mapping.random_valid(problem, seed=0).theta[None, :]
w0, c0 = time.perf_counter(), time.process_time()
res = tmo.evaluate_batch(theta, problem, n_sims=sims, n_threads=1)
w1, c1 = time.perf_counter(), time.process_time()
print(json.dumps({"tables": tables, "wall": (w1 - w0) / sims, "cpu": (c1 - c0) / sims,
                  "throughput": res.throughput.tolist()}))
"""

FIELDS = ("cpu", "wall", "tables")


def measure(build: Path, setup: int, sims: int) -> dict[str, Any]:
    """One fresh process of ``build``'s interpreter on ``setup``."""
    python = build / ".venv" / "bin" / "python"
    done = subprocess.run(
        [str(python), "-c", CHILD, str(setup), str(sims)],
        cwd=build,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"{build}: setup {setup} failed:\n{done.stderr}")
    row: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return row


def main() -> None:
    """Parses the command line, runs the rounds and prints the summary."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old", type=Path, help="checkout of the old build (with its .venv)")
    ap.add_argument("new", type=Path, help="checkout of the new build (with its .venv)")
    ap.add_argument("--setups", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--sims", type=int, default=5, help="simulations per process")
    args = ap.parse_args()
    builds = {"old": args.old.resolve(), "new": args.new.resolve()}
    print(f"load average before: {os.getloadavg()}; cores: {os.cpu_count()}", flush=True)
    rows: dict[tuple[int, str], list[dict[str, Any]]] = {(s, b): [] for s in args.setups for b in builds}
    for _ in range(args.rounds):
        for setup in args.setups:
            for name in ("old", "new", "new", "old"):
                rows[setup, name].append(measure(builds[name], setup, args.sims))
    print(f"load average after: {os.getloadavg()}")
    print(f"{args.rounds} rounds x 2 processes per build and setup, {args.sims} simulations each, 1 thread\n")
    print("| setup | measure | old median | new median | new / old: median (range) | speed new vs old |")
    print("|---|---|---|---|---|---|")
    for setup in args.setups:
        old, new = rows[setup, "old"], rows[setup, "new"]
        if any(a["throughput"] != b["throughput"] for a, b in zip(old, new, strict=True)):
            sys.exit(f"setup {setup}: the builds' throughputs differ")
        for field in FIELDS:
            a = [float(r[field]) for r in old]
            b = [float(r[field]) for r in new]
            ratios = [y / x for x, y in zip(a, b, strict=True)]
            med = statistics.median(ratios)
            print(
                f"| {setup} | {field} s | {statistics.median(a):.4f} | {statistics.median(b):.4f} "
                f"| {med:.3f} ({min(ratios):.3f}-{max(ratios):.3f}) | {1 / med:.3f}x |"
            )
    print("\nthroughputs identical in every pair: yes")


if __name__ == "__main__":
    main()
