"""Robust to volumes: a mapping optimised for one volume profile against one optimised for three.

For a study setup, three profiles: ``base`` (the setup's 7:2:1 volumes) and two in which the heaviest tenth of
the destinations trade volumes among themselves (random permutations from seeds 1 and 2, each redrawn until it
moves at least half of those destinations). Two screened-EA
runs with the same budget of simulated timesteps:

- *single*: optimised for ``base`` alone;
- *robust*: optimised for all three (objective ``worst``: each simulation's worst scenario, on common random
  numbers); the problem's own weights, which set the volume bounds, are the three profiles' mean.

Both final mappings are re-scored under every profile with 20 simulations each on a master seed neither run
used, on common random numbers, and the worst-scenario throughputs compared (paired over simulations).

Usage::

    python experiments/robust_scenarios.py --setup 1 --evals 1000 --out runs/robust \\
        --json experiments/results/robust-setup1.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

import tmo
from tmo.optim.screened import ScreenedEAConfig, run_screened_ea

RESCORE_SEED = 424_242


def profiles(problem: tmo.Problem) -> list[tuple[str, float, list[float]]]:
    """``base`` and two profiles with the heaviest tenth's volumes permuted (module docs)."""
    w = np.asarray(problem.weights, dtype=np.float64)
    top = max(2, (problem.n_destinations - 1) // 10)
    out = [("base", 1.0, w.tolist())]
    for seed in (1, 2):
        v = w.copy()
        rng = np.random.default_rng(seed)
        perm = rng.permutation(top)
        while (perm != np.arange(top)).sum() < top / 2:  # redraw until at least half the entries move
            perm = rng.permutation(top)
        v[:top] = w[:top][perm]
        out.append((f"permuted-{seed}", 1.0, v.tolist()))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--setup", type=int, required=True)
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--evals", type=int, default=1000, help="budget: the timesteps of this many x 5 sims")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rescore", type=int, default=20)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    base = tmo.Problem.setup(args.setup, args.preset)
    scen = profiles(base)
    mean_w = np.mean([s[2] for s in scen], axis=0)
    robust = base.replace(weights=mean_w.tolist(), scenarios=scen)
    budget = args.evals * 5 * base.horizon
    runs: dict[str, Any] = {}
    for name, problem, objective in (("single", base, "mean"), ("robust", robust, "worst")):
        cfg = ScreenedEAConfig(budget=budget, seed=args.seed, objective=objective)
        res = run_screened_ea(problem, cfg, out=args.out / f"setup{args.setup}-{name}", progress=False)
        runs[name] = res.best.theta
        print(f"{name}: done, estimate {res.best_throughput:.3f}", flush=True)
    rescore = base.replace(scenarios=scen)
    per: dict[str, np.ndarray[Any, Any]] = {}
    for name, theta in runs.items():
        r = tmo.evaluate_batch(
            theta[None, :], rescore, n_sims=args.rescore, seed=RESCORE_SEED, objective="worst"
        )
        per[name] = np.stack([s.throughput[0] for s in r.by_scenario])  # [S, sims]
    worst = {k: v.min(axis=0) for k, v in per.items()}  # each simulation's worst scenario
    d = worst["robust"] - worst["single"]
    sem = float(d.std(ddof=1) / math.sqrt(d.size))
    half = float(stats.t.ppf(0.975, d.size - 1)) * sem
    out = {
        "setup": args.setup,
        "preset": args.preset,
        "budget_timesteps": budget,
        "rescore_sims": args.rescore,
        "scenarios": [s[0] for s in scen],
        "mean_by_scenario": {k: v.mean(axis=1).tolist() for k, v in per.items()},
        "worst_scenario_of_means": {k: float(v.mean(axis=1).min()) for k, v in per.items()},
        "mean_of_worst": {k: float(v.mean()) for k, v in worst.items()},
        "gain_worst": float(d.mean()),
        "gain_worst_low": float(d.mean()) - half,
        "gain_worst_high": float(d.mean()) + half,
        "p_value": float(stats.ttest_rel(worst["robust"], worst["single"]).pvalue),
    }
    print(json.dumps(out, indent=1))
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
