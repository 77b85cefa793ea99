"""Checks of ideas against simulation noise for the screened EA (docs/screened_ea_measurements.md, issue 7).

1. **Common random numbers**: is a mapping's throughput correlated with its mutants' when both are simulated
   with the same random streams (master seed and row index)? If it were, paired comparisons would need fewer
   simulations. Setup 1, preset ``paper``: a sampled mapping and 4 mutants, 16 simulations each.
2. **A surrogate**: does a ridge regression on per-chute destination volumes and per-destination chute counts,
   fitted to mappings simulated once, rank the children of one incumbent better than one simulation does? The
   incumbents of finished screened-EA runs (``incumbents.csv`` of ``benches/compare_optimisers.py``'s run
   folders) are the parents: 100 of them with 10 children each (1 simulation) for fitting, 8 late ones with 20
   children each (4 simulations) for testing; each predictor is compared with the mean of simulations 2-4.
3. **The children of a final incumbent** (``--check children``): 10 children per operator of the final
   incumbent of each run given, each child and the incumbent simulated 8 times; prints the mean and spread of
   child minus incumbent, overall and per operator (which operators still find gains late in a run).
4. **Striped mappings** (``--check striped``, no run folders needed): 100 striped mappings
   (:mod:`tmo.mapping.striped`, parameters drawn as the screened EA's ``striped_start`` draws them), 10
   sampled ones and the two greedy ones, 2 simulations each; the 6 best striped ones get 10 fresh
   simulations. How good a constructed start is, and which stripe parameters the floor favours.
5. **The geometric surrogate** (``--check geo``): 12 children per operator of the final incumbent of each run
   given, 4 simulations each (the incumbent 16); a linear fit of child minus incumbent on the differences of
   :class:`tmo.surrogate.GeoFeatures`, fitted on the other runs' children, ranks each run's children
   (Spearman correlation, overall and per operator).
6. **A directed move** (``--check directed``): the final incumbent of each run given is simulated 8 times
   with ``record_usage``; 12 children each give one chute to a destination drawn in proportion to its
   recirculations, taken from a destination with at least two chutes and a lower recirculation share (the
   chute drawn in proportion to ``1 / (1 + drops)``); each child is simulated 8 times, the incumbent 16.
7. **The surrogate online** (``--check online``): for each run of the ``surrogate_pool`` option given, its
   surrogate's observations (from the checkpoint) are replayed: every 10 iterations the model is refitted on
   the rows so far and predicts the next 10 iterations' screened children; prints the mean Spearman
   correlation of prediction and screening result within an iteration, per third of the run.
8. **Control variates** (``--check controls``): for each run given, four of its incumbents (the 6th, the 31st,
   the middle one and the last, from ``incumbents.csv``) are simulated 300 times with ``record_usage``; the
   coefficients of throughput on the five :mod:`tmo.controls` controls are fitted on each incumbent's
   simulations and applied to every incumbent's; prints the share of the throughput's variance each fit takes
   out of each incumbent (the diagonal is in-sample, the rest is what an online fit gets).

Example::

    python benches/noise_checks.py --runs runs/cmp/paper/setup1/seed0/default \
        runs/cmp/paper/setup1/seed1/default
    python benches/noise_checks.py --check children --setup 2 --runs runs/cmp/paper/setup2/seed1/default
    python benches/noise_checks.py --check striped --setup 2
    python benches/noise_checks.py --check geo --runs runs/cmp/paper/setup1/seed{0,1,2}/default
    python benches/noise_checks.py --check directed --runs runs/cmp/paper/setup1/seed1/default
    python benches/noise_checks.py --check controls --setup 2 --runs runs/cmp/paper/setup2/seed1/default
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
from compare_optimisers import spearman  # benches/ is on sys.path when run as a script

import tmo
import tmo.mutation
import tmo.runs
from tmo.controls import ControlVariate, noise_controls
from tmo.mapping.striped import striped_draws
from tmo.screened_ops import OPERATORS, Operators
from tmo.surrogate import FEATURES, GeoFeatures, RidgeSurrogate


def crn_check(problem: tmo.Problem, threads: int) -> None:
    rng = np.random.default_rng(3)
    base = tmo.mapping.sampled(problem, seed=1).theta
    kids = []
    for _ in range(4):
        c = base.copy()
        for _ in range(2):
            c = tmo.mutation.geometric_mutation(c, problem.n_destinations, rng, 0.5)
        kids.append(tmo.mapping.repair_array(c, problem))
    n = 16
    b = tmo.evaluate_batch(base[None], problem, n_sims=n, seed=99, n_threads=threads).throughput[0]
    for k in kids:
        same = tmo.evaluate_batch(k[None], problem, n_sims=n, seed=99, n_threads=threads).throughput[0]
        other = tmo.evaluate_batch(k[None], problem, n_sims=n, seed=98, n_threads=threads).throughput[0]
        print(
            f"mutant with {int((k != base).sum())} chutes changed: correlation with the mapping on the same "
            f"streams {np.corrcoef(b, same)[0, 1]:.2f}; s.d. of the difference: same streams "
            f"{np.std(b - same, ddof=1):.3f}, other streams {np.std(b - other, ddof=1):.3f}"
        )


def features(x: Any, v: Any, m: int, n: int) -> Any:
    per_chute = 10 * v[x]
    counts = np.stack([np.bincount(r, minlength=n) for r in x])
    per_dest = np.log((counts + 0.5) / (v * m + 0.5))
    return np.hstack([per_chute, per_dest])


def surrogate_check(problem: tmo.Problem, runs: list[Path], threads: int) -> None:
    ops = Operators(problem)
    inc = []
    for run in runs:
        for line in (run / "incumbents.csv").read_text().splitlines()[1:]:
            inc.append(np.array([int(x) for x in line.split(",")[2].split()], dtype=np.int64))
    rng = np.random.default_rng(11)
    test_parents = [inc[i] for i in rng.choice(np.arange(len(inc) // 2, len(inc)), 8, replace=False)]
    train_parents = [inc[i] for i in rng.choice(len(inc), 100, replace=True)]

    def kids(parent: Any, count: int) -> list[Any]:
        out: list[Any] = []
        while len(out) < count:
            op = OPERATORS[rng.integers(4)]
            c = tmo.mapping.repair_array(ops.mutate(parent, op, rng), problem)
            if (c != parent).any():
                out.append(c)
        return out

    xt = np.stack([c for par in train_parents for c in kids(par, 10)] + train_parents)
    yt = tmo.evaluate_batch(xt, problem, n_sims=1, seed=501, n_threads=threads).throughput[:, 0]
    test = [(g, c) for g, par in enumerate(test_parents) for c in kids(par, 20)]
    xs = np.stack([c for _, c in test])
    ys = tmo.evaluate_batch(xs, problem, n_sims=4, seed=502, n_threads=threads).throughput
    groups = np.array([g for g, _ in test])
    w = np.asarray(problem.weights, dtype=np.float64)
    v = w / w.sum()
    ft = features(xt, v, problem.n_chutes, problem.n_destinations)
    fs = features(xs, v, problem.n_chutes, problem.n_destinations)
    mu, sd = ft.mean(0), ft.std(0) + 1e-9
    a, b = (ft - mu) / sd, (fs - mu) / sd
    truth, one = ys[:, 1:].mean(1), ys[:, 0]
    for ridge in (1, 10, 100, 1000):
        coef = np.linalg.solve(a.T @ a + ridge * np.eye(a.shape[1]), a.T @ (yt - yt.mean()))
        pred = b @ coef + yt.mean()
        r = np.mean(
            [
                (
                    spearman(pred[groups == k], truth[groups == k]),
                    spearman(one[groups == k], truth[groups == k]),
                )
                for k in np.unique(groups)
            ],
            axis=0,
        )
        print(
            f"ridge {ridge}: Spearman with the 3-simulation mean within an incumbent's children: surrogate "
            f"{r[0]:.3f}, one simulation {r[1]:.3f}"
        )
    spread = np.mean([truth[groups == k].std() for k in np.unique(groups)])
    print(
        f"s.d. of the children's 3-simulation means within an incumbent {spread:.3f}; one simulation's s.d. "
        f"{ys.std(1, ddof=1).mean():.3f}"
    )


def children_check(problem: tmo.Problem, run: Path, threads: int, n_kids: int = 40, n_sims: int = 8) -> None:
    inc = np.load(run / "best.npy").astype(np.int64)
    ops = Operators(problem)
    rng = np.random.default_rng(5)
    used = [OPERATORS[i % len(OPERATORS)] for i in range(n_kids)]
    kids = [tmo.mapping.repair_array(ops.mutate(inc, op, rng), problem) for op in used]
    tp = tmo.evaluate_batch(np.stack([inc, *kids]), problem, n_sims=n_sims, seed=4242, n_threads=threads)
    y = tp.throughput
    parent, d = y[0].mean(), y[1:].mean(axis=1) - y[0].mean()
    noise = y[1:].std(axis=1, ddof=1).mean()
    true_sd = np.sqrt(max(d.var(ddof=1) - noise**2 / n_sims, 0.0))
    print(
        f"{run}: incumbent {parent:.3f} (s.e. {y[0].std(ddof=1) / np.sqrt(n_sims):.3f}); one simulation's "
        f"s.d. {noise:.3f}; child - incumbent: mean {d.mean():+.3f}, s.d. {d.std(ddof=1):.3f} "
        f"({true_sd:.3f} without the children's noise)"
    )
    for op in OPERATORS:
        mine = d[np.array([u == op for u in used])]
        best = ", ".join(f"{x:+.2f}" for x in np.sort(mine)[::-1][:4])
        print(f"  {op}: mean {mine.mean():+.3f}; best four {best}")


def geo_check(
    problem: tmo.Problem, runs: list[Path], threads: int, per_op: int = 12, n_sims: int = 4
) -> None:
    feats, ops, rng = GeoFeatures(problem), Operators(problem), np.random.default_rng(5)
    xs, ys, ops_of, group = [], [], [], []
    for g, run in enumerate(runs):
        inc = np.load(run / "best.npy").astype(np.int64)
        used = [op for op in OPERATORS for _ in range(per_op)]
        kids = np.stack([tmo.mapping.repair_array(ops.mutate(inc, op, rng), problem) for op in used])
        base = tmo.evaluate_batch(inc[None], problem, n_sims=16, seed=31, n_threads=threads).throughput.mean()
        tp = tmo.evaluate_batch(kids, problem, n_sims=n_sims, seed=31, index_offset=1, n_threads=threads)
        rows = feats.per_destination(inc)
        xs += [feats.child_delta(inc, rows, k) for k in kids]
        ys += list(tp.throughput.mean(axis=1) - base)
        ops_of += used
        group += [g] * len(kids)
    x, y, grp, op_arr = np.array(xs), np.array(ys), np.array(group), np.array(ops_of)
    pred = np.zeros_like(y)
    for g in range(len(runs)):
        train, test = grp != g, grp == g
        coef = np.linalg.lstsq(np.c_[x[train], np.ones(train.sum())], y[train], rcond=None)[0]
        pred[test] = np.c_[x[test], np.ones(test.sum())] @ coef
        print(f"{runs[g]}: held-out Spearman {spearman(pred[test], y[test]):.2f}")
    for op in OPERATORS:
        m = op_arr == op
        rho = spearman(pred[m], y[m])
        print(f"  {op}: child - incumbent {y[m].mean():+.3f}, Spearman within the operator {rho:.2f}")
    for j, name in enumerate(FEATURES):
        print(f"  feature {name}: Spearman with child - incumbent {spearman(x[:, j], y):+.2f}")


def directed_check(problem: tmo.Problem, run: Path, threads: int, n_kids: int = 12) -> None:
    inc = np.load(run / "best.npy").astype(np.int64)
    n, m = problem.n_destinations, problem.n_chutes
    r = tmo.evaluate_batch(inc[None], problem, n_sims=8, seed=4242, n_threads=threads, record_usage=True)
    assert r.dest_recirculated is not None
    assert r.chute_drops is not None
    recirc = r.dest_recirculated[0].mean(axis=0).astype(float)
    drops = r.chute_drops[0].mean(axis=0).astype(float)
    counts = np.bincount(inc, minlength=n)
    share = recirc / np.maximum(recirc + np.bincount(inc, weights=drops, minlength=n), 1.0)
    recirc[n - 1] = 0.0
    rng = np.random.default_rng(1)
    kids = []
    for _ in range(n_kids):
        d = int(rng.choice(n, p=recirc / recirc.sum()))
        donors = (counts[inc] >= 2) & (share[inc] < share[d]) & (inc != n - 1)
        w = np.where(donors, 1.0 / (1.0 + drops), 0.0)
        child = inc.copy()
        child[int(rng.choice(m, p=w / w.sum()))] = d
        kids.append(tmo.mapping.repair_array(child, problem))
    base = tmo.evaluate_batch(inc[None], problem, n_sims=16, seed=999, n_threads=threads).throughput[0]
    tp = tmo.evaluate_batch(np.stack(kids), problem, n_sims=8, seed=999, index_offset=1, n_threads=threads)
    diff = tp.throughput.mean(axis=1) - base.mean()
    top = ", ".join(
        f"{d} ({100 * s:.0f}%)" for d, s in sorted(enumerate(share[:-1]), key=lambda t: -t[1])[:4]
    )
    print(
        f"{run}: incumbent {base.mean():.3f} +- {base.std(ddof=1) / 4:.3f}; recirculation rate "
        f"{100 * r.recirculation_rate.mean():.2f}%; most recirculating destinations (share of their "
        f"packages): {top}; directed children - incumbent: mean {diff.mean():+.3f}, "
        f"{', '.join(f'{x:+.2f}' for x in diff)}"
    )


def controls_check(problem: tmo.Problem, run: Path, threads: int, n_sims: int = 300) -> None:
    rows = (run / "incumbents.csv").read_text().splitlines()[1:]
    picks = sorted({min(i, len(rows) - 1) for i in (5, 30, len(rows) // 2, len(rows) - 1)})
    thetas = np.stack([np.array(rows[i].split(",")[2].split(), dtype=np.int64) for i in picks])
    r = tmo.evaluate_batch(thetas, problem, n_sims=n_sims, seed=999, n_threads=threads, record_usage=True)
    assert r.chute_noise_excess is not None
    assert r.chute_noise_excess_late is not None
    x = noise_controls(problem, thetas, r.chute_noise_excess, r.chute_noise_excess_late)
    y = np.asarray(r.throughput, dtype=np.float64)
    xc, yc = x - x.mean(axis=1, keepdims=True), y - y.mean(axis=1, keepdims=True)
    betas = []
    for b in range(len(picks)):  # the method's own fit, on one incumbent's simulations
        fit = ControlVariate()
        fit.update(y[b : b + 1], x[b : b + 1])
        betas.append(fit.beta)
    print(f"{run}: share of the variance taken out, fitted on incumbent j (columns) and applied to i (rows)")
    for b, i in enumerate(picks):
        cut = [1.0 - float(np.var(yc[b] - xc[b] @ beta)) / float(np.var(yc[b])) for beta in betas]
        print(
            f"  incumbent {i + 1:3d}: mean {y[b].mean():.3f}, sd {y[b].std(ddof=1):.3f}; "
            + " ".join(f"{c:.2f}" for c in cut)
        )


def online_check(run: Path, lam: int = 20) -> None:
    loaded = tmo.runs.RunFolder.open(run).load_checkpoint()
    if loaded is None or not loaded[0].get("surrogate"):
        raise SystemExit(f"{run} has no surrogate observations (run with surrogate_pool)")
    x, y = np.array(loaded[0]["surrogate"]["x"]), np.array(loaded[0]["surrogate"]["y"])
    rhos = []
    for start in range(4 * lam, len(y) - lam, 10 * lam):
        model = RidgeSurrogate(min_rows=4 * lam)
        for xi, yi in zip(x[:start], y[:start], strict=True):
            model.add(xi, yi)
        for k in range(start, min(start + 10 * lam, len(y) - lam + 1), lam):
            rhos.append(spearman(model.predict(x[k : k + lam]), y[k : k + lam]))
    thirds = np.array_split(np.array(rhos), 3)
    print(f"{run}: {len(y)} screened children; " + ", ".join(f"{np.nanmean(t):+.2f}" for t in thirds))


def striped_check(problem: tmo.Problem, threads: int, n_striped: int = 100, n_top: int = 6) -> None:
    drawn = striped_draws(problem, n_striped, np.random.default_rng(0))  # striped_population's draws
    params = [p for p, _ in drawn]
    built = tmo.mapping.repair_array(np.stack([theta for _, theta in drawn]), problem)
    sampled = np.stack([tmo.mapping.sampled(problem, seed=s).theta for s in range(10)])
    greedy = np.stack([tmo.mapping.min_dist(problem).theta, tmo.mapping.cluster(problem).theta])
    rows_all = np.vstack([built, sampled, greedy])
    first = tmo.evaluate_batch(rows_all, problem, n_sims=2, seed=777, n_threads=threads)
    screen = first.throughput.mean(axis=1)
    s_built, s_sampled, s_greedy = screen[:n_striped], screen[n_striped:-2], screen[-2:]
    pct = ", ".join(f"{x:.2f}" for x in np.percentile(s_built, [10, 50, 90]))
    print(
        f"2-simulation means: striped 10/50/90% {pct}, best {s_built.max():.2f}; sampled mean "
        f"{s_sampled.mean():.2f}, best {s_sampled.max():.2f}; min-dist {s_greedy[0]:.2f}, "
        f"cluster {s_greedy[1]:.2f}"
    )
    top = np.argsort(-s_built, kind="stable")[:n_top]
    fresh = tmo.evaluate_batch(built[top], problem, n_sims=10, seed=999, n_threads=threads).throughput
    means, ses = fresh.mean(axis=1), fresh.std(axis=1, ddof=1) / np.sqrt(10)
    for i, tp, se in zip(top, means, ses, strict=True):
        p = params[int(i)]
        print(
            f"  alpha {p.alpha:.2f}, band {p.band:.2f}, axis {p.axis}, shift {p.shift}: screened "
            f"{s_built[int(i)]:.2f}, 10 fresh simulations {tp:.3f} +- {se:.3f}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=Path, nargs="+", default=[], help="finished screened-EA run folders")
    ap.add_argument("--setup", type=int, default=1)
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument(
        "--check",
        choices=["crn-surrogate", "children", "striped", "geo", "directed", "online", "controls"],
        default="crn-surrogate",
    )
    args = ap.parse_args(argv)
    problem = tmo.Problem.setup(args.setup, args.preset)
    if args.check == "striped":
        striped_check(problem, args.threads)
        return 0
    if not args.runs:
        ap.error(f"--check {args.check} needs --runs")
    if args.check == "children":
        for run in args.runs:
            children_check(problem, run, args.threads)
        return 0
    if args.check == "online":
        for run in args.runs:
            online_check(run)
        return 0
    if args.check == "controls":
        for run in args.runs:
            controls_check(problem, run, args.threads)
        return 0
    if args.check == "geo":
        geo_check(problem, args.runs, args.threads)
        return 0
    if args.check == "directed":
        for run in args.runs:
            directed_check(problem, run, args.threads)
        return 0
    crn_check(problem, args.threads)
    surrogate_check(problem, args.runs, args.threads)
    return 0


if __name__ == "__main__":
    sys.exit(main())
