"""Benchmark: ``tmo optimize`` with a change budget against the same run without one, old code and new.

Runs ``tmo optimize --evals E --sims S --from today.json --max-changes K`` and the same command without
``--max-changes`` on the bundled small floor, each with two copies of the ``tmo`` package: "new" (the working
tree) and "old" (the same tree with the constrained-repair files taken from ``--base``, a git revision). The
four commands alternate within each round (the order flips from round to round), so a drift of the machine's
load hits both sides alike. For every command it records the wall time, the CPU time of the process and the
screening time the command prints ("N mappings screened in X s"); one more run of each budgeted variant
counts the HiGHS solves (LP relaxations and branch and bound; the old code's ``scipy.optimize.milp`` calls).
It checks that old and new give the same run (best mapping, history without its timing columns, incumbents,
work order) and fails otherwise.

Example:
    .venv/bin/python benches/bench_change_budget.py --base 297e26e --rounds 3 --max-changes 1
"""

from __future__ import annotations

import argparse
import csv
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
#: The files whose old versions make the "old" tree.
OWNED = (
    "tmo/mapping/constrained.py",
    "tmo/mapping/constrained_model.py",
    "tmo/optim/space.py",
)
#: history.csv columns that are timings (they differ from run to run).
TIMING_COLUMNS = {"evals_per_s", "elapsed_s", "sim_s", "iteration_s"}
SCREENED = re.compile(r"mappings screened in ([0-9.]+) s")
COUNTER = """
import atexit, sys
import scipy.optimize as so
import tmo.mapping.constrained_model as cm
calls = [0, 0]
if hasattr(cm, "_highs"):  # the new code calls HiGHS through _highs, directly or through milp
    real_highs = cm._highs
    def highs(*args, integer):
        calls[int(integer)] += 1
        return real_highs(*args, integer=integer)
    cm._highs = highs
else:
    real_milp = so.milp
    def milp(*args, **kwargs):
        calls[0 if not kwargs.get("integrality").any() else 1] += 1
        return real_milp(*args, **kwargs)
    so.milp = milp
atexit.register(lambda: print(f"MILP-CALLS {calls[0]} {calls[1]}", file=sys.stderr))
from tmo.cli.main import main
sys.argv = ["tmo", *sys.argv[1:]]
main()
"""


@dataclass
class Timing:
    """One command's times in seconds."""

    wall: float
    cpu: float
    screening: float


def make_tree(dest: Path, base: str | None) -> Path:
    """A copy of the package (with the owned files of ``base`` if given) under ``dest``; returns ``dest``."""
    shutil.copytree(REPO / "tmo", dest / "tmo", ignore=shutil.ignore_patterns("__pycache__"))
    if base is not None:
        for path in OWNED:
            text = subprocess.run(
                ["git", "show", f"{base}:{path}"], cwd=REPO, check=True, capture_output=True, text=True
            ).stdout
            (dest / path).write_text(text)
    return dest


def command(args: argparse.Namespace, today: Path, out: Path, budget: bool) -> list[str]:
    cmd = ["optimize", "--evals", str(args.evals), "--sims", str(args.sims), "--from", str(today)]
    cmd += ["--seed", str(args.seed), "--out", str(out), "--no-progress"]
    return cmd + (["--max-changes", str(args.max_changes)] if budget else [])


def run(tree: Path, cmd: list[str], cwd: Path, *, count: bool = False) -> tuple[Timing, str]:
    """Runs ``tmo CMD`` with the package of ``tree``; returns its times and its output (stdout, stderr)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    argv = [sys.executable, "-c", COUNTER, *cmd] if count else [sys.executable, "-m", "tmo.cli", *cmd]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"tmo {' '.join(cmd)} failed:\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    output = done.stdout + done.stderr
    found = SCREENED.search(output)
    return Timing(wall, cpu, float(found.group(1)) if found else float("nan")), output


def run_record(folder: Path) -> tuple[bytes, list[list[str]], str, str]:
    """What must be the same in two runs: best mapping, history without timings, incumbents, work order."""
    with (folder / "history.csv").open(newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, name in enumerate(rows[0]) if name not in TIMING_COLUMNS]
    history = [[row[i] for i in keep] for row in rows]
    best = np.load(folder / "best.npy").tobytes()
    return best, history, (folder / "incumbents.csv").read_text(), (folder / "work_order.csv").read_text()


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--base", required=True, help="git revision of the old constrained-repair files")
    parser.add_argument("--max-changes", type=int, default=1)
    parser.add_argument("--evals", type=int, default=200)
    parser.add_argument("--sims", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0, help="the optimiser's seed")
    parser.add_argument(
        "--today", choices=("sampled", "min-dist"), default="sampled", help="how today's mapping is made"
    )
    parser.add_argument("--today-seed", type=int, default=7, help="seed of today's sampled mapping")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="tmo-bench-budget-") as tmp:
        root = Path(tmp)
        trees = {"old": make_tree(root / "old", args.base), "new": make_tree(root / "new", None)}
        today = root / "today.json"
        subprocess.run(
            [sys.executable, "-m", "tmo.cli", "greedy", "--method", args.today,
             "--seed", str(args.today_seed), "--out", str(today)],
            cwd=root, env={**os.environ, "PYTHONPATH": str(trees["new"])}, check=True, capture_output=True,
        )  # fmt: skip
        print(f"load average before: {os.getloadavg()}; cores: {os.cpu_count()}")
        times: dict[tuple[str, bool], list[Timing]] = {(t, b): [] for t in trees for b in (True, False)}
        records: dict[tuple[str, bool], object] = {}
        for r in range(args.rounds):
            order = [("old", True), ("new", True), ("old", False), ("new", False)]
            for name, budget in order if r % 2 == 0 else order[::-1]:
                out = root / f"run-{name}-{int(budget)}-{r}"
                timing, _ = run(trees[name], command(args, today, out, budget), root)
                times[name, budget].append(timing)
                record = run_record(out)
                if records.setdefault((name, budget), record) != record:
                    raise SystemExit(f"{name} with budget={budget} gave two different runs")
                shutil.rmtree(out)
        for budget in (True, False):
            if records["old", budget] != records["new", budget]:
                raise SystemExit(f"old and new differ (budget={budget}): the results must be identical")
        calls = {}
        for name, tree in trees.items():
            out = root / f"count-{name}"
            _, err = run(tree, command(args, today, out, True), root, count=True)
            found = re.search(r"MILP-CALLS (\d+) (\d+)", err)
            calls[name] = (int(found.group(1)), int(found.group(2))) if found else (-1, -1)
        print(f"load average after: {os.getloadavg()}")
        report(args, times, calls)


def report(
    args: argparse.Namespace, times: dict[tuple[str, bool], list[Timing]], calls: dict[str, tuple[int, int]]
) -> None:
    k = args.max_changes
    today = f"{args.today} (seed {args.today_seed})" if args.today == "sampled" else args.today
    print(f"\n{args.evals} x {args.sims}, --max-changes {k}, today's mapping {today}")
    print("old and new runs identical: yes\n")
    print("| code | run | wall s (rounds) | CPU s (rounds) | screening s (rounds) | MILP calls (LP + B&B) |")
    print("|---|---|---|---|---|---|")
    for name in ("old", "new"):
        for budget in (True, False):
            ts = times[name, budget]
            cols = [" / ".join(f"{getattr(t, f):.2f}" for t in ts) for f in ("wall", "cpu", "screening")]
            lp, bb = calls[name] if budget else (0, 0)
            label = f"--max-changes {k}" if budget else "no budget"
            print(f"| {name} | {label} | {cols[0]} | {cols[1]} | {cols[2]} | {lp} + {bb} |")
    print()
    for name in ("old", "new"):
        for field in ("wall", "cpu", "screening"):
            with_k = statistics.median(getattr(t, field) for t in times[name, True])
            without = statistics.median(getattr(t, field) for t in times[name, False])
            print(f"{name}: median {field} with budget / without: {with_k:.2f} / {without:.2f} = "
                  f"{with_k / without:.2f}x")  # fmt: skip


if __name__ == "__main__":
    main()
