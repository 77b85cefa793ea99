"""Regenerates the pictures of docs/pictures.md and docs/operations.md into docs/img/ (and a PlanViz export).

Run from the repository root (a few minutes on 2 cores):

    .venv/bin/python docs/make_pictures.py            # writes docs/img/*.png, docs/img/replay.gif
    .venv/bin/python docs/make_pictures.py --runs DIR # also keeps the optimisation run folders in DIR

Every number in the pictures comes from tmo itself with the fixed seeds below, so the pictures are
reproducible up to matplotlib's rendering; every title is the one tmo draws. The trade-off picture is drawn
from the measurement that docs/operations.md reports (experiments/results/tradeoff-setup1.json, the output
of its `tmo tradeoff --json`), since that run takes hours. The pictures of docs/results.md come from
`tmo study --docs docs` and the experiments' own scripts (docs/results.md names each).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt

import tmo
from tmo.optim.ea import EAConfig, run_ea
from tmo.optim.map_elites import MapElitesConfig, run_map_elites
from tmo.viz import plots, replay

IMG = Path(__file__).resolve().parent / "img"
TRADEOFF = Path(__file__).resolve().parent.parent / "experiments" / "results" / "tradeoff-setup1.json"
SEED = 0
# The EA pictures use setup 1 (its floor, N = 100, 600 robots) with a short horizon, so that a run takes about
# a minute; the study's runs use T = 5000 and 10,000 evaluations. The archive picture uses the small floor,
# where 6000 evaluations fill a visible part of the archive in under a minute (the study: 100,000).
HORIZON = 1000
EA = EAConfig(lam=50, n_sims=3, n_evals=1000, seed=SEED)
EA_GREEDY = EAConfig(lam=50, n_sims=3, n_evals=1000, seed=SEED, greedy_init=True)
QD = MapElitesConfig(lam=50, n_sims=3, n_evals=6000, seed=SEED, greedy_init=True, dims=(20, 20))


def _save(fig: plt.Figure, name: str) -> None:
    path = IMG / name
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {path.relative_to(IMG.parent.parent)} ({path.stat().st_size // 1024} KiB)")


def main() -> None:
    """Makes every picture."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--runs", type=Path, default=None, help="keep the run folders here (default: temp)")
    args = parser.parse_args()
    IMG.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        runs = args.runs if args.runs is not None else Path(tmp)
        runs.mkdir(parents=True, exist_ok=True)
        make(runs)


def make(runs: Path) -> None:
    """Makes every picture, with the optimisation run folders under ``runs``."""
    problem = tmo.Problem.setup(1).replace(horizon=HORIZON)

    # 1. the two greedy mappings of setup 1 on its floor, with their throughput (10 simulations each)
    fig, axes = plt.subplots(2, 1, figsize=(10, 10.5))
    greedy = {
        "min-dist greedy": tmo.mapping.min_dist(problem),
        "cluster greedy": tmo.mapping.cluster(problem),
    }
    for ax, (method, mapping) in zip(axes, greedy.items(), strict=True):
        throughput = float(tmo.evaluate_batch([mapping], problem, n_sims=10, seed=SEED).mean()[0])
        plots.plot_mapping(mapping, ax=ax, method=method, throughput=throughput)
    _save(fig, "mapping.png")

    # 2. progress of the two EA variants on setup 1
    t0 = time.perf_counter()
    ea = run_ea(problem, EA, out=runs / "ea", progress=False)
    ea_greedy = run_ea(problem, EA_GREEDY, out=runs / "ea-greedy", progress=False)
    print(f"EA runs: {time.perf_counter() - t0:.0f} s")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    plots.plot_progress(runs / "ea", ax=ax)
    plots.plot_progress(runs / "ea-greedy", ax=ax)
    _save(fig, "progress.png")

    # 3. a MAP-Elites archive on the small floor
    small = tmo.Problem(tmo.Floor.small(), 10, 60, 500)
    t0 = time.perf_counter()
    qd = run_map_elites(small, QD, out=runs / "map-elites", progress=False)
    print(f"MAP-Elites run: {time.perf_counter() - t0:.0f} s")
    print(f"MAP-Elites: {qd.n_evals} evaluations, {qd.archive_size} cells filled")
    fig, ax = plt.subplots(figsize=(6.5, 5))
    plots.plot_archive(runs / "map-elites", ax=ax)
    _save(fig, "archive.png")

    # 4. throughput against robots for the greedy mappings, a sampled one and the optimised ones
    mappings = {
        "sampled (seed 0)": tmo.mapping.sampled(problem, seed=0),
        "min_dist": tmo.mapping.min_dist(problem),
        "cluster": tmo.mapping.cluster(problem),
        "EA best": ea.best,
        "EA w/ greedy init best": ea_greedy.best,
    }
    fig, ax = plt.subplots(figsize=(7, 4.5))
    plots.plot_throughput_vs_robots(problem, mappings, [200, 400, 600, 800, 1000, 1200], n_sims=10, ax=ax)
    _save(fig, "robots.png")

    # 5. a short animation on the small floor, and its PlanViz export
    mapping = tmo.mapping.cluster(small)
    positions = replay.record(mapping, horizon=120, seed=SEED)
    gif = replay.animate(small, positions, IMG / "replay.gif", every=1, fps=8, mapping=mapping)
    print(f"wrote docs/img/{gif.name} ({gif.stat().st_size // 1024} KiB)")
    from tmo.viz.trace import trace

    plan = replay.to_planviz(trace(mapping, horizon=120, seed=SEED), runs / "replay_small.json")
    print(f"PlanViz export: {plan} and {plan.with_suffix('.map')}")

    # 6. the trade-off between changed chutes and throughput that docs/operations.md measured
    _save(plots.plot_tradeoff(TRADEOFF).figure, "tradeoff-setup1.png")


if __name__ == "__main__":
    main()
