"""What the structured moves are worth at an incumbent: children by operator, directed moves, gathering.

Given a run folder (its ``best.npy``), this script simulates, with fresh master seeds no optimiser uses:

- ``children``: 50 children per operator of the screened EA (``uniform``, ``move``, ``swap``, ``closer``),
  4 simulations each, against the incumbent's 40: the mean difference per operator and the share above it;
  then how well a ridge fit of the differences on per-chute flow features (the destination's volume share
  over its chute count, and its square) ranks held-out children (5-fold), against the number of changed
  chutes alone.
- ``directed``: one chute of the largest three destinations (the one with the fewest drops) given to each of
  the six destinations that send the most packages to recirculation (``record_usage``), 30 simulations each.
- ``crossover`` (with ``--partners``): children of the incumbent and other runs' incumbents that take the
  chutes on one side of a row or column cut (at the 25%, 50% and 75% quantiles of the chutes) from one parent
  and the rest from the other, repaired; 20 simulations each, the parents 40.
- ``gather``: the chutes of the largest three destinations pulled together (the chute farthest from their
  centroid swaps destinations with the nearest chute of a smaller destination, 1, 3 or 6 times), 20
  simulations each. The closed time of a chute grows with the square of its destination's spread.

Every candidate is repaired exactly (``SearchSpace.repair``). Example, on a screened-EA run at 20% of the
budget (``tmo optimize --setup 2 --preset published --evals 400 --seed 7 --out runs/s2-seed7-400``)::

    python experiments/incumbent_moves.py --setup 2 --run runs/s2-seed7-400 --out results/moves-setup2.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

import tmo
from tmo.optim.screened.operators import OPERATORS, Operators
from tmo.optim.space import SearchSpace

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
SEED = 2**40 + 11  # master seed of every simulation here; no optimiser run uses it


def simulate(problem: tmo.Problem, thetas: IntArray, n_sims: int, offset: int, usage: bool = False) -> Any:
    """``n_sims`` simulations of every row, streams ``(SEED, offset + b, s)``."""
    return tmo.evaluate_batch(
        thetas, problem, n_sims=n_sims, seed=SEED, index_offset=offset, record_usage=usage
    )


def flow_features(theta: IntArray, v: FloatArray) -> FloatArray:
    """Per chute: its destination's volume share over the destination's chute count, and its square."""
    flow = v[theta] / np.bincount(theta, minlength=len(v))[theta]
    return np.concatenate([flow, flow**2])


def cv_rank(x: FloatArray, y: FloatArray, ridge: float, rng: np.random.Generator) -> float:
    """Correlation of 5-fold ridge predictions of ``y`` from ``x`` with ``y``."""
    idx = rng.permutation(len(y))
    pred = np.zeros(len(y))
    for fold in np.array_split(idx, 5):
        train = np.setdiff1d(idx, fold)
        a, b = x[train], y[train]
        beta = np.linalg.solve(a.T @ a + ridge * np.eye(a.shape[1]), a.T @ b)
        pred[fold] = x[fold] @ beta
    return float(np.corrcoef(pred, y)[0, 1])


def children(problem: tmo.Problem, space: SearchSpace, parent: IntArray) -> dict[str, Any]:
    ops = Operators(problem, neighbours=8, p=0.5, free=space.free)
    rng = np.random.default_rng(11)
    kids, used = [], []
    for i in range(50 * len(OPERATORS)):
        op = OPERATORS[i % len(OPERATORS)]
        kids.append(space.repair(ops.mutate(parent, op, rng)[None, :])[0])
        used.append(op)
    thetas = np.stack(kids)
    base = np.asarray(simulate(problem, parent[None, :], 40, 0).throughput)[0]
    y = np.asarray(simulate(problem, thetas, 4, 1).throughput).mean(axis=1) - base.mean()
    out: dict[str, Any] = {"incumbent": float(base.mean()), "incumbent_sd": float(base.std(ddof=1))}
    for op in OPERATORS:
        m = np.array([u == op for u in used])
        out[op] = {
            "mean_diff": float(y[m].mean()),
            "share_above": float((y[m] > 0).mean()),
            "changed": float((thetas[m] != parent).sum(axis=1).mean()),
        }
    w = np.asarray(problem.weights, dtype=np.float64)
    v = w / w.sum()
    x = np.stack([flow_features(t, v) - flow_features(parent, v) for t in thetas])
    out["ridge_cv_corr"] = {str(r): cv_rank(x, y, r, np.random.default_rng(0)) for r in (1e-3, 1e-2, 1e-1)}
    out["fewer_changes_corr"] = float(np.corrcoef(-(thetas != parent).sum(axis=1), y)[0, 1])
    return out


def directed(problem: tmo.Problem, space: SearchSpace, parent: IntArray) -> dict[str, Any]:
    n = 30
    res = simulate(problem, parent[None, :], n, 0, usage=True)
    drops = np.asarray(res.chute_drops)[0].mean(axis=0)
    recirc = np.asarray(res.dest_recirculated)[0].mean(axis=0)
    base = np.asarray(res.throughput)[0]
    w = np.asarray(problem.weights, dtype=np.float64)
    largest = np.argsort(-w)[:3]
    rows, names = [], []
    for receiver in np.argsort(-recirc)[:6]:
        for donor in largest:
            if donor == receiver:
                continue
            chutes = np.flatnonzero(parent == donor)
            child = parent.copy()
            child[chutes[np.argmin(drops[chutes])]] = receiver
            rows.append(space.repair(child[None, :])[0])
            names.append(f"{donor}->{receiver}")
    tp = np.asarray(simulate(problem, np.stack(rows), n, 1).throughput)
    return {
        "incumbent": float(base.mean()),
        "recirculated_share_of_drops": float(recirc.sum() / drops.sum()),
        "moves": {k: float(t.mean() - base.mean()) for k, t in zip(names, tp, strict=True)},
        "se": float(np.sqrt(2 / n) * base.std(ddof=1)),
    }


def gather(problem: tmo.Problem, space: SearchSpace, parent: IntArray) -> dict[str, Any]:
    fl = problem.floor
    pos = np.array([fl.coords(int(c)) for c in fl.chutes], dtype=np.float64)
    w = np.asarray(problem.weights, dtype=np.float64)

    def spread(theta: IntArray, d: int) -> float:
        p = pos[theta == d]
        return float(np.linalg.norm(p - p.mean(axis=0), axis=1).mean()) if len(p) > 1 else 0.0

    def pulled(theta: IntArray, d: int, k: int) -> IntArray:
        theta = theta.copy()
        for _ in range(k):
            mine = np.flatnonzero(theta == d)
            centre = pos[mine].mean(axis=0)
            far = mine[np.argmax(np.linalg.norm(pos[mine] - centre, axis=1))]
            smaller = np.flatnonzero((theta != d) & (w[theta] < w[d]))
            near = smaller[np.argmin(np.linalg.norm(pos[smaller] - centre, axis=1))]
            theta[far], theta[near] = theta[near], theta[far]
        return theta

    rows, names = [parent], ["incumbent"]
    for d in np.argsort(-w)[:3]:
        for k in (1, 3, 6):
            child = pulled(parent, int(d), k)
            rows.append(space.repair(child[None, :])[0])
            before, after = spread(parent, int(d)), spread(child, int(d))
            names.append(f"dest {d}, {k} swaps: spread {before:.2f} -> {after:.2f}")
    tp = np.asarray(simulate(problem, np.stack(rows), 20, 0).throughput)
    return {name: float(t.mean() - tp[0].mean()) for name, t in zip(names, tp, strict=True)} | {
        "incumbent": float(tp[0].mean())
    }


def crossover(problem: tmo.Problem, space: SearchSpace, parents: list[IntArray]) -> dict[str, Any]:
    fl = problem.floor
    pos = np.array([fl.coords(int(c)) for c in fl.chutes], dtype=np.float64)
    rows, names = [], []
    for a, pa in enumerate(parents):
        for b, pb in enumerate(parents):
            if a == b:
                continue
            for axis, coord in (("col", pos[:, 1]), ("row", pos[:, 0])):
                for q in (0.25, 0.5, 0.75):
                    child = np.where(coord <= np.quantile(coord, q), pa, pb)
                    rows.append(space.repair(child[None, :])[0])
                    names.append(f"{a}|{b} {axis} <= q{q}")
    base = np.asarray(simulate(problem, np.stack(parents), 40, 0).throughput).mean(axis=1)
    tp = np.asarray(simulate(problem, np.stack(rows), 20, len(parents)).throughput).mean(axis=1)
    return {
        "parents": [float(x) for x in base],
        "children_minus_best_parent": {k: float(t - base.max()) for k, t in zip(names, tp, strict=True)},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--setup", type=int, required=True)
    ap.add_argument("--preset", default="published")
    ap.add_argument("--run", type=Path, required=True, help="a run folder with best.npy")
    ap.add_argument("--checks", nargs="+", default=["children", "directed", "gather"])
    ap.add_argument("--partners", type=Path, nargs="*", default=[], help="run folders for ``crossover``")
    ap.add_argument("--out", type=Path, help="also write the results here (JSON)")
    args = ap.parse_args(argv)
    problem = tmo.Problem.setup(args.setup, args.preset)
    space = SearchSpace.of(problem, delta=1.5, n_threads=None, start=None, max_changes=None)
    parent = np.load(args.run / "best.npy").astype(np.int64)
    checks = {"children": children, "directed": directed, "gather": gather}
    results = {name: checks[name](problem, space, parent) for name in args.checks if name in checks}
    if "crossover" in args.checks:
        partners = [np.load(run / "best.npy").astype(np.int64) for run in args.partners]
        results["crossover"] = crossover(problem, space, [parent, *partners])
    text = json.dumps(results, indent=2)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
