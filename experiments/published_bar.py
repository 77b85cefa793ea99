"""An optimiser against the study's best published mappings: the confirmation protocol, end to end.

For each setup and optimiser seed, one run of the screened EA (``--variant``, a variant of
``compare_optimisers.py``; ``default`` is tmo's default optimiser) at the budget of 2,000 mappings x 5
simulations x T = 5,000 = 5 x 10^7 simulated timesteps (``--evals``), preset ``published``. Its final
incumbent and its incumbents at every 5% of the budget are re-scored with 20 simulations of a master seed no
optimiser uses (``compare_optimisers.RESCORE_SEED``; re-scores cached in ``rescores.json``), and compared with
the target: the study's best published mapping of the setup, re-scored the same way (``TARGETS``).

The bar: on every setup, the mean of the runs is at least 5% above the target and every run at least 3% above
it. The table gives, per run, the re-scored final, its gain over the target, and the first 5% mark of the
budget at which the re-scored incumbent is above the target. With ``--mappings DIR`` each final mapping is
written there in the study's JSON format as ``setup{S}-seed{N}.json``. Runs are resumable: stop the script at
any time and start it again with the same arguments.

Confirmation runs use the optimiser seeds 100, 101 and 102 and nothing else may use them first. Example
(about 6-7 minutes per run of setups 1-2 and 13-14 minutes per run of setups 3-4 on the 2-core machine, two
threads)::

    python experiments/published_bar.py --setups 1 2 3 4 --seeds 100 101 102 --threads 2 \
        --out runs/published-bar --mappings docs/data --figure docs/img/published_bar.png
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

import tmo

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_optimisers import (
    FRACTIONS,
    VARIANTS,
    Rescorer,
    curve_points,
    log,
    make_problem,
    run_new_cell,
)

#: The best published mapping of each setup, re-scored by tmo under preset ``published`` (20 simulations of a
#: master seed no optimiser uses).
TARGETS = {1: 19.010, 2: 19.228, 3: 27.231, 4: 26.694}
#: The bar: the mean of a setup's runs at least this much above its target ...
MEAN_GAIN = 0.05
#: ... and every run at least this much.
RUN_GAIN = 0.03
#: ... and every run first past the target within this fraction of its budget.
PASS_BY = 0.25


def first_pass(curve: list[tuple[float, float]], target: float) -> float | None:
    """The first fraction of the budget at which the re-scored incumbent is above ``target``."""
    return next((f for f, v in curve if v > target), None)


def one_run(
    setup: int, seed: int, args: argparse.Namespace, rescore: Rescorer, target: float
) -> dict[str, Any]:
    """Runs (or resumes, or reads) one run and re-scores it."""
    problem = make_problem(setup, "published")
    d = args.out / f"setup{setup}" / f"seed{seed}"
    d.mkdir(parents=True, exist_ok=True)
    cell = run_new_cell(problem, d, seed, args.evals, args.threads, args.variant, args.method)
    final = rescore(problem, cell["final"])
    budget = 5 * args.evals * problem.horizon
    curve = curve_points(problem, cell, budget, rescore)
    if args.mappings is not None:
        args.mappings.mkdir(parents=True, exist_ok=True)
        tmo.Mapping(np.asarray(cell["final"], dtype=np.int64), problem).save(
            args.mappings / f"setup{setup}-seed{seed}.json"
        )
    return {
        "setup": setup,
        "seed": seed,
        "method": args.method,
        "variant": args.variant,
        "target": target,
        "rescored": final,
        "gain_pct": 100 * (final / target - 1),
        "first_pass_fraction": first_pass(curve, target),
        "timesteps": cell["timesteps"],
        "budget": budget,
        "curve": curve,
    }


def verdicts(rows: list[dict[str, Any]]) -> dict[int, dict[str, Any]]:
    """Per setup: the mean of its runs, its gain, the lowest run's gain and whether the bar holds."""
    out: dict[int, dict[str, Any]] = {}
    for setup in sorted({r["setup"] for r in rows}):
        runs = [r for r in rows if r["setup"] == setup]
        mean = float(np.mean([r["rescored"] for r in runs]))
        target = TARGETS[setup]
        low = min(r["gain_pct"] for r in runs)
        passed = [r["first_pass_fraction"] for r in runs]
        early = all(f is not None and f <= PASS_BY for f in passed)
        met = mean >= (1 + MEAN_GAIN) * target and low >= 100 * RUN_GAIN and early
        out[setup] = {"runs": len(runs), "mean": mean, "mean_gain_pct": 100 * (mean / target - 1)}
        out[setup] |= {"lowest_gain_pct": low, "bar_met": met}
    return out


def markdown(rows: list[dict[str, Any]]) -> str:
    """The runs and the per-setup verdicts as Markdown tables."""
    lines = [
        "| setup | seed | target | re-scored | gain | passed the target at | timesteps |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        reach = r["first_pass_fraction"]
        lines.append(
            f"| {r['setup']} | {r['seed']} | {r['target']:.3f} | {r['rescored']:.3f} | "
            + f"{r['gain_pct']:+.2f}% | "
            + ("not passed" if reach is None else f"{100 * reach:.0f}% of the budget")
            + f" | {r['timesteps']:,} |"
        )
    lines += [
        "",
        "| setup | runs | mean | mean gain | lowest run's gain | bar met |",
        "|---|---|---|---|---|---|",
    ]
    for setup, v in verdicts(rows).items():
        lines.append(
            f"| {setup} | {v['runs']} | {v['mean']:.3f} | {v['mean_gain_pct']:+.2f}% | "
            f"{v['lowest_gain_pct']:+.2f}% | {'yes' if v['bar_met'] else 'no'} |"
        )
    return "\n".join(lines)


def figure(rows: list[dict[str, Any]], path: Path, others: list[dict[str, Any]] | None = None) -> None:
    """Re-scored incumbent against simulated timesteps, one panel per setup, the target dashed.

    ``others``: the runs of a second method (another summary's ``runs``), drawn in grey beside them.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    setups = sorted({r["setup"] for r in rows})
    fig, axes = plt.subplots(1, len(setups), figsize=(4.6 * len(setups), 3.8), squeeze=False)
    for ax, setup in zip(axes[0], setups, strict=True):
        runs = [r for r in rows if r["setup"] == setup]
        for r in runs:
            ax.plot([f * r["budget"] for f, _ in r["curve"]], [v for _, v in r["curve"]], lw=1, alpha=0.8,
                    marker=".", label=f"{r['method']}, seed {r['seed']}")  # fmt: skip
        for r in (o for o in others or [] if o["setup"] == setup):
            name = r.get("method", "screened-ea")
            ax.plot([f * r["budget"] for f, _ in r["curve"]], [v for _, v in r["curve"]], lw=1, alpha=0.6,
                    color="0.55", ls="-.", label=f"{name}, seed {r['seed']}")  # fmt: skip
        target = TARGETS[setup]
        for gain, style in ((0.0, ":"), (RUN_GAIN, "--"), (MEAN_GAIN, "-")):
            ax.axhline(target * (1 + gain), color="gray", ls=style, lw=1)
        ax.set_title(f"setup {setup}: target {target:.2f} (dotted), +3%, +5%")
        ax.set_xlabel("simulated timesteps used by the optimiser")
        ax.set_ylabel("incumbent throughput (20 fresh simulations)")
        ax.legend(fontsize=7, loc="lower right", ncol=2 if others else 1)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--setups", type=int, nargs="+", default=[1, 2, 3, 4], choices=sorted(TARGETS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102])
    ap.add_argument("--evals", type=int, default=2000, help="budget: this many mappings x 5 simulations")
    ap.add_argument("--method", default="screened-ea", choices=sorted(tmo.optim.METHODS))
    ap.add_argument("--variant", default="default", choices=sorted(VARIANTS), help="of the screened EA")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("runs/published-bar"))
    ap.add_argument("--mappings", type=Path, help="write each final mapping here (study JSON)")
    ap.add_argument("--figure", type=Path, help="draw the convergence figure here")
    ap.add_argument(
        "--compare", type=Path, help="another method's summary.json, its curves drawn in grey in the figure"
    )
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rescore = Rescorer(args.out / "rescores.json", args.threads)
    rows = []
    for setup in args.setups:
        for seed in args.seeds:
            rows.append(one_run(setup, seed, args, rescore, TARGETS[setup]))
            log(f"setup {setup} seed {seed}: {rows[-1]['rescored']:.3f} ({rows[-1]['gain_pct']:+.2f}%)")
            (args.out / "summary.json").write_text(
                json.dumps({"runs": rows, "verdicts": verdicts(rows)}, indent=2) + "\n"
            )
    print(markdown(rows))
    if args.figure is not None:
        others = None if args.compare is None else json.loads(args.compare.read_text())["runs"]
        figure(rows, args.figure, others)
    assert FRACTIONS[-1] == 1.0  # the curve ends at the whole budget
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
