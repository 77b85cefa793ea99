"""The screened EA against the study's EA w/ Greedy Initialization at the same budget (issue 7).

For each preset, setup and optimiser seed: ``tmo.optim.ea.run_ea`` with ``EAConfig(lam=100, n_sims=5,
n_evals=EVALS, greedy_init=True, seed=s)`` and ``tmo.optim.run_screened_ea`` with the same budget in
simulated timesteps (EVALS x 5 x T) and each variant's configuration. Each run has its own run folder under
``--out``; a run found finished is not run again and an unfinished one is resumed, so the script can be
stopped and started again at any time. Measurement (not part of any optimiser's budget): the final
incumbents and the incumbents at every 5% of the budget are re-scored with 20 simulations of master seed
``RESCORE_SEED`` (never used by an optimiser run), the same 20 streams for every mapping. Re-scores are cached
in ``rescores.json``; ``summary.json`` and ``convergence.png`` are rewritten after every run.

The EA records no incumbents over time, so this script wraps ``RunFolder.write_best`` (called whenever the
EA's best improves) to log ``(evaluations, theta)`` to ``ea_incumbents.jsonl`` beside the run folder.

Examples::

    python experiments/compare_optimisers.py --setups 1 2 --presets paper --seeds 0 1 2 --threads 1 \
        --out runs/cmp
    python experiments/compare_optimisers.py --setups 1 --seeds 0 --evals 500 --variants default \
        uniform-only \
        --no-ea --out runs/ablation
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

import tmo
import tmo.optim.mutation
from tmo.optim.ea import EAConfig, run_ea
from tmo.optim.screened import ScreenedEAConfig, run_screened_ea
from tmo.runs import RunFolder

RESCORE_SEED = 2**40 + 7
RESCORE_SIMS = 20
FRACTIONS = tuple(round(0.05 * i, 2) for i in range(1, 21))

#: The default iteration before ``lam10`` became it (20 children, 3 promoted, a start of 20).
_LAM20: dict[str, Any] = {"lam": 20, "n_promote": 3, "n_start": None}

#: Variants of the screened EA measured before control variates were on by default: changes to the default
#: ScreenedEAConfig of that time (``plain``, ``lam20`` with ``control_variates=False``).
_WITHOUT_CONTROLS: dict[str, dict[str, Any]] = {
    "plain": {},
    "uniform-only": {"operator_weights": (1.0, 0.0, 0.0, 0.0)},
    "start100": {"n_start": 100},
    "lam100": {"lam": 100, "n_promote": 5},
    "lam40": {"lam": 40},
}

#: Variants of the screened EA for the ablation: changes to the default ScreenedEAConfig. ``lam20`` is the
#: default before this one (control variates on); every other variant is ``lam20`` with control variates off
#: and its own changes, as it was measured.
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "lam20": _LAM20,
    **{name: _LAM20 | changes | {"control_variates": False} for name, changes in _WITHOUT_CONTROLS.items()},
}


def make_problem(setup: int, preset: str) -> tmo.Problem:
    """The study's setup 1-4, or setup 0 (smoke tests): the small floor, N = 10, 60 robots, T = 300."""
    if setup == 0:
        return tmo.Problem(tmo.Floor.small(), 10, 60, 300, config=tmo.SimConfig.preset(preset))
    return tmo.Problem.setup(setup, preset)


def log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def is_finished(run: Path) -> bool:
    return (run / "done.json").is_file()


def folder_state(run: Path) -> str:
    if is_finished(run):
        return "done"
    return "resume" if (run / "config.json").is_file() else "new"


@contextmanager
def ea_incumbent_log(run: Path, logfile: Path) -> Iterator[None]:
    """Logs (evaluations, theta) whenever the EA in ``run`` writes its best mapping."""
    real = RunFolder.write_best

    def hooked(self: RunFolder, mapping: tmo.Mapping, throughput: float) -> None:
        real(self, mapping, throughput)
        if Path(self.path).resolve() == run.resolve():
            lines = (Path(self.path) / "history.csv").read_text().splitlines()
            evals = int(lines[-1].split(",")[1]) if len(lines) > 1 else 0
            rec = {"evaluations": evals, "estimate": throughput, "theta": [int(x) for x in mapping.theta]}
            with open(logfile, "a") as f:
                f.write(json.dumps(rec) + "\n")

    RunFolder.write_best = hooked  # type: ignore[method-assign]
    try:
        yield
    finally:
        RunFolder.write_best = real  # type: ignore[method-assign]


def run_ea_cell(problem: tmo.Problem, d: Path, seed: int, evals: int, threads: int) -> dict[str, Any]:
    run = d / "ea"
    config = EAConfig(lam=100, n_sims=5, n_evals=evals, greedy_init=True, seed=seed, n_threads=threads)
    state = folder_state(run)
    if state != "done":
        log(f"EA greedy {d} ({state})")
        t0 = time.monotonic()
        with ea_incumbent_log(run, d / "ea_incumbents.jsonl"):
            if state == "new":
                res = run_ea(problem, config, out=run, progress=False)
            else:
                res = run_ea(problem, config, resume=run, progress=False)
        (run / "done.json").write_text(
            json.dumps({"n_evals": res.n_evals, "best_throughput": res.best_throughput}) + "\n"
        )
        log(f"EA greedy {d}: done in {time.monotonic() - t0:.0f} s, estimate {res.best_throughput:.4f}")
    final = np.load(run / "best.npy")
    per_eval = 5 * problem.horizon
    curve: list[tuple[int, list[int]]] = []
    logfile = d / "ea_incumbents.jsonl"
    if logfile.is_file():
        by_evals: dict[int, list[int]] = {}
        for line in logfile.read_text().splitlines():
            rec = json.loads(line)
            by_evals[int(rec["evaluations"])] = rec["theta"]
        curve = [(e * per_eval, th) for e, th in sorted(by_evals.items())]
    return {"final": final, "timesteps": evals * per_eval, "incumbents": curve}


def run_new_cell(
    problem: tmo.Problem,
    d: Path,
    seed: int,
    evals: int,
    threads: int,
    variant: str,
    method: str = "screened-ea",
) -> dict[str, Any]:
    """One run of ``method`` (the screened EA in ``variant``) at the timesteps of ``evals`` x 5 sims."""
    if method == "screened-ea":
        run = d / variant
        config: Any = ScreenedEAConfig(
            **{
                "budget": ScreenedEAConfig.budget_of(evals, 5, problem.horizon),
                "seed": seed,
                "n_threads": threads,
            }
            | VARIANTS[variant]
        )
        runner: Any = run_screened_ea
    else:
        m = tmo.optim.method(method)
        run = d / method
        config = m.for_budget(problem.horizon, tmo.optim.StudyBudget(evals, 5), seed=seed, n_threads=threads)
        runner = m.run
    state = folder_state(run)
    if state != "done":
        log(f"{method} {variant} {d} ({state})")
        t0 = time.monotonic()
        if state == "new":
            res = runner(problem, config, out=run, progress=False)
        else:
            res = runner(problem, config, resume=run, progress=False)
        (run / "done.json").write_text(
            json.dumps({"timesteps": res.timesteps, "best_throughput": res.best_throughput}) + "\n"
        )
        log(f"{method} {variant} {d}: done in {time.monotonic() - t0:.0f} s, est {res.best_throughput:.4f}")
    final = np.load(run / "best.npy")
    lines = (run / "incumbents.csv").read_text().splitlines()[1:]
    curve = [(int(t), [int(x) for x in th.split()]) for t, _, th in (ln.split(",") for ln in lines)]
    timesteps = int(json.loads((run / "done.json").read_text())["timesteps"])
    return {"final": final, "timesteps": timesteps, "incumbents": curve}


class Rescorer:
    """20-simulation re-scores of mappings with a master seed no optimiser uses, cached on disk."""

    def __init__(self, path: Path, threads: int) -> None:
        self.path, self.threads = path, threads
        self.cache: dict[str, list[float]] = json.loads(path.read_text()) if path.is_file() else {}

    def __call__(self, problem: tmo.Problem, theta: Any) -> float:
        arr = np.asarray(theta, dtype=np.int64)
        desc = json.dumps(tmo.problem.problem_to_dict(problem), sort_keys=True)
        key = hashlib.sha256(desc.encode() + arr.tobytes()).hexdigest()
        if key not in self.cache:
            res = tmo.evaluate_batch(
                arr[None, :], problem, n_sims=RESCORE_SIMS, seed=RESCORE_SEED, n_threads=self.threads
            )
            self.cache[key] = [float(x) for x in res.throughput[0]]
            tmp = self.path.with_suffix(".tmp")
            tmp.write_text(json.dumps(self.cache))
            tmp.replace(self.path)
        return float(np.mean(self.cache[key]))


def curve_points(
    problem: tmo.Problem, cell: dict[str, Any], budget: int, rescore: Rescorer
) -> list[tuple[float, float]]:
    """(fraction of budget, re-scored incumbent) at every 5% of the budget."""
    pts = []
    incs = cell["incumbents"]
    for f in FRACTIONS:
        t = f * budget
        before = [th for ts, th in incs if ts <= t + 1e-9]
        if before:
            pts.append((f, rescore(problem, before[-1])))
    return pts


def summarise(rows: list[dict[str, Any]], out: Path, figure: Path | None = None) -> None:
    """Writes ``summary.json`` and the convergence figure (``convergence.png``, and ``figure`` if given)."""
    (out / "summary.json").write_text(json.dumps(rows, indent=2) + "\n")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    panels = sorted({(r["preset"], r["setup"]) for r in rows})
    if not panels:
        return
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4.2), squeeze=False)
    for ax, (preset, setup) in zip(axes[0], panels, strict=True):
        cell = [r for r in rows if (r["preset"], r["setup"]) == (preset, setup)]
        series: list[tuple[str, str, str, list[list[tuple[float, float]]]]] = [
            # one EA run per seed, whatever the number of variants compared with it
            (
                "EA w/ greedy init",
                "tab:gray",
                "--",
                list({r["seed"]: r["ea_curve"] for r in cell if r.get("ea_curve")}.values()),
            ),
        ]
        for variant in sorted({r["variant"] for r in cell}):
            name = "screened EA" + ("" if variant == "default" else f" ({variant})")
            curves = [r["new_curve"] for r in cell if r["variant"] == variant and r.get("new_curve")]
            series.append((name, f"C{len(series) - 1}", "-", curves))
        budget = cell[0]["budget"]
        for name, color, style, curves in series:
            if not curves:
                continue
            for curve in curves:
                ax.plot(
                    [f * budget for f, _ in curve],
                    [v for _, v in curve],
                    style,
                    color=color,
                    alpha=0.35,
                    lw=1,
                )
            # the mean over seeds at the fractions every seed has
            common = sorted(set.intersection(*({f for f, _ in c} for c in curves)))
            mean = [float(np.mean([dict(c)[f] for c in curves])) for f in common]
            label = f"{name}, mean of {len(curves)} seed{'s' if len(curves) > 1 else ''}"
            ax.plot([f * budget for f in common], mean, style, color=color, lw=2.2, marker=".", label=label)
        ax.set_title(f"setup {setup}, preset {preset}")
        ax.set_xlabel("simulated timesteps used by the optimiser")
        ax.set_ylabel(f"incumbent throughput ({RESCORE_SIMS} fresh simulations)")
        ax.legend(fontsize=8, loc="lower right")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    for path in (out / "convergence.png", figure):
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The comparison as a Markdown table, one row per run pair, with the bar's verdict per row."""
    lines = [
        "| setup | preset | seed | variant | EA w/ greedy init | screened EA | gain | timesteps (new / EA) "
        "| reached EA's final at | bar met |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ea, gain, reach = r["ea_rescored"], r["gain_pct"], r["reach_fraction"]
        met = (
            gain is not None
            and gain >= 3.0
            and reach is not None
            and reach <= 0.3
            and r["new_timesteps"] <= r["ea_timesteps"]
        )
        lines.append(
            f"| {r['setup']} | `{r['preset']}` | {r['seed']} | {r['variant']} | "
            + ("-" if ea is None else f"{ea:.3f}")
            + f" | {r['new_rescored']:.3f} | "
            + ("-" if gain is None else f"{gain:+.2f}%")
            + f" | {r['new_timesteps']:,} / "
            + ("-" if r["ea_timesteps"] is None else f"{r['ea_timesteps']:,}")
            + " | "
            + ("not reached" if reach is None else f"{100 * reach:.0f}%")
            + f" | {'yes' if met else 'no'} |"
        )
    return "\n".join(lines)


def merge_from(sources: list[Path], out: Path) -> None:
    """Copies run folders from other output folders into ``out`` and merges their re-score caches.

    Lets several processes run disjoint parts of a comparison side by side (one ``--out`` each) and the
    summary be made from all of them. A run folder is copied when ``out`` lacks it, or when the source's run
    is finished and ``out``'s is not (the EA's incumbent log goes with its folder); a finished run in ``out``
    is never overwritten.
    """
    import shutil

    cache_path = out / "rescores.json"
    cache: dict[str, list[float]] = json.loads(cache_path.read_text()) if cache_path.is_file() else {}
    for src in sources:
        for seed_dir in sorted(src.glob("*/setup*/seed*")):
            target = out / seed_dir.relative_to(src)
            for run in sorted(x for x in seed_dir.iterdir() if x.is_dir()):
                dest = target / run.name
                if dest.exists() and (is_finished(dest) or not is_finished(run)):
                    continue
                shutil.rmtree(dest, ignore_errors=True)
                target.mkdir(parents=True, exist_ok=True)
                shutil.copytree(run, dest)
                if run.name == "ea" and (seed_dir / "ea_incumbents.jsonl").is_file():
                    shutil.copy2(seed_dir / "ea_incumbents.jsonl", target / "ea_incumbents.jsonl")
        other = src / "rescores.json"
        if other.is_file():
            for key, value in json.loads(other.read_text()).items():
                cache.setdefault(key, value)
    out.mkdir(parents=True, exist_ok=True)
    tmp = cache_path.with_suffix(".tmp")
    tmp.write_text(json.dumps(cache))
    tmp.replace(cache_path)


def spearman(a: Any, b: Any) -> float:
    """Spearman rank correlation of two samples without ties."""
    ra = np.argsort(np.argsort(np.asarray(a)))
    rb = np.argsort(np.argsort(np.asarray(b)))
    return float(np.corrcoef(ra, rb)[0, 1])


def screening_check(setup: int, preset: str, threads: int) -> None:
    """Does short-horizon throughput rank mappings like full-horizon throughput? (prints the numbers)

    24 mappings: min-dist, cluster, 6 sampled, 16 mutants of min-dist (3 study mutations each, repaired),
    4 simulations at the full horizon, 3 at T = 1000 and 2 at T = 2000.
    """
    p = make_problem(setup, preset)
    rng = np.random.default_rng(5)
    base = tmo.mapping.min_dist(p).theta
    maps = [base, tmo.mapping.cluster(p).theta] + [tmo.mapping.sampled(p, seed=s).theta for s in range(6)]
    for _ in range(16):
        c = base.copy()
        for _ in range(3):
            c = tmo.optim.mutation.geometric_mutation(c, p.n_destinations, rng, 0.5)
        maps.append(tmo.mapping.repair_array(c, p))
    x = np.stack(maps)
    full = tmo.evaluate_batch(x, p, n_sims=4, seed=777, n_threads=threads).throughput
    fm = full.mean(axis=1)
    print(f"full horizon {p.horizon}: means {np.round(fm, 3).tolist()}")
    one = spearman(full[8:, 0], full[8:, 1:].mean(1))
    print(f"  one full simulation vs the mean of the other 3, mutants: {one:.3f}")
    for h, n in ((1000, 3), (2000, 2)):
        short = tmo.evaluate_batch(
            x, p.replace(horizon=h), n_sims=n, seed=778 + h, n_threads=threads
        ).throughput
        sm = short.mean(axis=1)
        print(
            f"T = {h} x {n}: mean of mutants {sm[8:].mean():.3f} (full {fm[8:].mean():.3f}); Spearman with "
            f"the full mean: all {spearman(sm, fm):.3f}, mutants {spearman(sm[8:], fm[8:]):.3f}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--setups", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--presets", nargs="+", default=["paper"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--evals", type=int, default=2000, help="the EA's evaluated mappings (x 5 simulations)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--variants", nargs="+", default=["default"], choices=sorted(VARIANTS))
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--no-ea", action="store_true", help="skip the EA runs")
    which.add_argument("--ea-only", action="store_true", help="run (and re-score) only the EA runs")
    ap.add_argument("--out", type=Path, default=Path("runs/compare-optimisers"))
    ap.add_argument("--screening-check", action="store_true", help="only the short-horizon ranking check")
    ap.add_argument(
        "--merge-from",
        type=Path,
        nargs="+",
        default=[],
        help="first copy the run folders --out lacks (and the re-scores) from these output folders",
    )
    ap.add_argument("--figure", type=Path, help="also save the convergence figure here")
    args = ap.parse_args(argv)
    if args.screening_check:
        for preset in args.presets:
            for setup in args.setups:
                screening_check(setup, preset, args.threads)
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    if args.merge_from:
        merge_from(args.merge_from, args.out)
    rescore = Rescorer(args.out / "rescores.json", args.threads)
    rows: list[dict[str, Any]] = []
    for seed in args.seeds:
        for preset in args.presets:
            for setup in args.setups:
                problem = make_problem(setup, preset)
                d = args.out / preset / f"setup{setup}" / f"seed{seed}"
                d.mkdir(parents=True, exist_ok=True)
                budget = ScreenedEAConfig.budget_of(args.evals, 5, problem.horizon)
                ea = None if args.no_ea else run_ea_cell(problem, d, seed, args.evals, args.threads)
                ea_final = rescore(problem, ea["final"]) if ea else None
                ea_curve = curve_points(problem, ea, budget, rescore) if ea else []
                for variant in [] if args.ea_only else args.variants:
                    new = run_new_cell(problem, d, seed, args.evals, args.threads, variant)
                    new_final = rescore(problem, new["final"])
                    new_curve = curve_points(problem, new, budget, rescore)
                    reach = None
                    if ea_final is not None:
                        reach = next((f for f, v in new_curve if v >= ea_final), None)
                    row = {
                        "preset": preset,
                        "setup": setup,
                        "seed": seed,
                        "variant": variant,
                        "budget": budget,
                        "ea_rescored": ea_final,
                        "new_rescored": new_final,
                        "gain_pct": None if ea_final is None else 100 * (new_final / ea_final - 1),
                        "ea_timesteps": ea["timesteps"] if ea else None,
                        "new_timesteps": new["timesteps"],
                        "reach_fraction": reach,
                        "ea_curve": ea_curve,
                        "new_curve": new_curve,
                    }
                    rows.append(row)
                    log(
                        f"{preset} setup {setup} seed {seed} {variant}: EA {ea_final}, new {new_final:.4f}, "
                        f"gain {row['gain_pct']}, reach {reach}, timesteps {new['timesteps']} / {budget}"
                    )
                    summarise(rows, args.out, args.figure)
    print(markdown_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
