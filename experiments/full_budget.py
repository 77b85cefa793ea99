"""Summarises a finished run folder: wall time, evaluations/s, where the time went, the re-scored best.

Usage::

    tmo optimize --method ea-greedy --setup 2 --preset published --evals 10000 --lam 100 --sims 5 --seed 0 \\
        --out runs/full-budget-setup2                      # the study's full budget (about 50 min on 2 cores)
    python experiments/full_budget.py runs/full-budget-setup2 --json summary.json

The split comes from the run's ``history.csv``: ``sim_s`` (seconds inside :func:`tmo.evaluate_batch`),
``iteration_s - sim_s`` (mutation, repair, selection in Python) and the rest of ``elapsed_s`` (checkpoint
and history writes, the progress bar). The best mapping is re-scored with ``--rescore`` simulations (default
10) under master seed ``--seed`` (default 10,007), streams the run never used, so the figure is unbiased.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import time
from pathlib import Path
from typing import Any

import tmo
from tmo.runs import recorded_problem


def summarise(run: Path, rescore: int, seed: int) -> dict[str, Any]:
    """The run's summary as a JSON-ready dict (see the module's docs)."""
    folder = tmo.RunFolder.open(run)
    config = folder.config
    problem = recorded_problem(config["problem"])
    with open(run / "history.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    n_evals = int(rows[-1]["evaluations"])
    elapsed = float(rows[-1]["elapsed_s"])
    sim = sum(float(r["sim_s"]) for r in rows)
    iteration = sum(float(r["iteration_s"]) for r in rows)
    best = tmo.Mapping.load(run / "best.json", problem)
    t0 = time.perf_counter()
    res = tmo.evaluate_batch([best], n_sims=rescore, seed=seed)
    rescore_s = time.perf_counter() - t0
    improvements = [
        int(r["evaluations"]) for a, r in itertools.pairwise(rows) if float(r["best"]) > float(a["best"])
    ]
    return {
        "run": run.name,
        "kind": config["kind"],
        "config": config["config"],
        "problem": {k: v for k, v in config["problem"].items() if k != "weights"},
        "git_revision": config.get("git_revision"),
        "iterations": len(rows),
        "evaluations": n_evals,
        "simulations": n_evals * int(config["config"]["n_sims"]),
        "elapsed_s": elapsed,
        "evals_per_s": n_evals / elapsed,
        "sims_per_s": n_evals * int(config["config"]["n_sims"]) / elapsed,
        "split_s": {
            "simulation": sim,
            "mutation_repair_selection": iteration - sim,
            "checkpoints_and_rest": elapsed - iteration,
        },
        "best_during_run": float(rows[-1]["best"]),
        "best_found_at_evaluation": improvements[-1] if improvements else 0,
        "rescore": {
            "n_sims": rescore,
            "seed": seed,
            "throughput_mean": float(res.mean()[0]),
            "throughput_sem": float(res.sem()[0]),
            "recirculation_mean": float(res.mean("recirculation_rate")[0]),
            "recirculation_sem": float(res.sem("recirculation_rate")[0]),
            "seconds": rescore_s,
        },
        "initial_population_best": float(rows[0]["best"]),
        "greedy_mappings": _greedy_scores(problem, rescore, seed),
    }


def _greedy_scores(problem: tmo.Problem, rescore: int, seed: int) -> dict[str, float]:
    """The two greedy mappings' throughput under the same re-scoring, for comparison."""
    maps = [tmo.mapping.greedy.min_dist(problem), tmo.mapping.greedy.cluster(problem)]
    tp = tmo.evaluate_batch(maps, n_sims=rescore, seed=seed).mean()
    return {"min_dist": float(tp[0]), "cluster": float(tp[1])}


def markdown(s: dict[str, Any]) -> str:
    """The summary as a Markdown table."""
    split = s["split_s"]
    total = s["elapsed_s"]
    r = s["rescore"]
    lines = [
        "| quantity | value |",
        "|---|---|",
        f"| evaluated mappings / simulations | {s['evaluations']:,} / {s['simulations']:,} |",
        f"| wall time of the optimisation loop | {total:.0f} s ({total / 60:.1f} min) |",
        f"| evaluations/s, simulations/s | {s['evals_per_s']:.2f}, {s['sims_per_s']:.1f} |",
        f"| time in simulation (`evaluate_batch`) | {split['simulation']:.0f} s "
        f"({100 * split['simulation'] / total:.2f}%) |",
        f"| mutation, repair, selection (Python) | {split['mutation_repair_selection']:.1f} s "
        f"({100 * split['mutation_repair_selection'] / total:.2f}%) |",
        f"| checkpoints, history, progress bar | {split['checkpoints_and_rest']:.1f} s "
        f"({100 * split['checkpoints_and_rest'] / total:.2f}%) |",
        f"| best throughput as estimated in the run ({s['config']['n_sims']} sims) | "
        f"{s['best_during_run']:.3f} |",
        f"| best mapping re-scored ({r['n_sims']} fresh sims) | {r['throughput_mean']:.3f} ± "
        f"{r['throughput_sem']:.3f}, recirculation {100 * r['recirculation_mean']:.2f}% ± "
        f"{100 * r['recirculation_sem']:.2f}% |",
        f"| last improvement at evaluation | {s['best_found_at_evaluation']:,} |",
        f"| greedy mappings, same re-scoring | min-dist {s['greedy_mappings']['min_dist']:.3f}, "
        f"cluster {s['greedy_mappings']['cluster']:.3f} |",
    ]
    return "\n".join(lines)


def main() -> None:
    """Parses the command line, prints the Markdown summary and optionally writes the JSON."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path)
    ap.add_argument("--rescore", type=int, default=10)
    ap.add_argument("--seed", type=int, default=10_007)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    s = summarise(args.run, args.rescore, args.seed)
    if args.json is not None:
        args.json.write_text(json.dumps(s, indent=2) + "\n")
    print(markdown(s))


if __name__ == "__main__":
    main()
