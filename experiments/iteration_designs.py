"""How much one iteration of the screened EA gains per simulation, for other designs of the iteration.

A check for issue 7 (``experiments/screened_ea_measurements.md``): was the screened EA's iteration of that
time (``lam20``: 20 children screened with 1 simulation each, the best 3 promoted to 5 fresh ones, a close
call of 5 more, the incumbent re-simulated twice) near the best use of its simulations, or would another
design (fewer or more children, fewer promotion simulations, promoting children one at a time until one
wins) make faster progress?
It found cheaper iterations faster (10 children, 2 promoted), which full runs confirmed; that is the default
now, and the designs below are changes of ``lam20``.

1. **Data.** For each run folder given (``experiments/compare_optimisers.py``'s screened-EA runs) and each
   share of the budget in ``--fractions``, the run's incumbent at that share is the parent. It gets 30
   simulations; 30 of its children (made as the screened EA's children step makes them: its operators
   of :mod:`tmo.optim.screened.operators`, then the exact repair of :class:`tmo.optim.space.SearchSpace`)
   get 16 each.
   Every simulation records its closure noise, and all throughputs are adjusted with one control-variate
   fit (:mod:`tmo.optim.screened.controls`) on all of them, as the method's estimates are.
2. **Replay.** Each mapping's adjusted simulations stand for its distribution of throughputs and their mean
   for its true value. One iteration of a design is replayed 1,000 times by drawing from these
   simulations: ``lam`` children drawn from the 30, screened with ``screen_sims`` draws each, the best
   ``n_promote`` given ``n_sims`` draws, the close call (``close_sims`` more when the lead is below
   ``close_z`` standard errors, one simulation's standard deviation taken as 0.1), against an incumbent
   estimate from 20 draws. ``race`` promotes the children one at a time, best-screened first, and stops at
   the first that leads. The gain of an iteration is the accepted child's true value minus the parent's
   (negative when a worse child wins; 0 when none is accepted); its cost counts every draw plus the
   incumbent's 2.
3. **Output.** The children's true gains (mean, share above 0, per operator), then per design the mean gain
   per iteration, the mean cost in simulations and the gain per 1,000 simulations, the rate that decides how
   far a run gets on its budget.

The replay looks one iteration ahead only: it leaves out that a challenger accepted on a few simulations
becomes an incumbent whose estimate is biased upwards for a while. Example (about 6 minutes per setup on two
cores)::

    python experiments/iteration_designs.py --setup 1 --threads 2 \
        --runs runs/cmp/paper/setup1/seed0/lam20 runs/cmp/paper/setup1/seed1/lam20
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

import tmo
from tmo.optim.screened import ScreenedEAConfig
from tmo.optim.screened.config import NEIGHBOURS
from tmo.optim.screened.controls import ControlVariate, noise_controls
from tmo.optim.screened.operators import OPERATORS, Operators
from tmo.optim.space import SearchSpace

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
N_CHILDREN, CHILD_SIMS, PARENT_SIMS, INCUMBENT_DRAWS, SIM_SD = 30, 16, 30, 20, 0.1
REDRAWS = 20  # draws of a child before giving up on a new one, as the screened EA


@dataclass(frozen=True)
class Parent:
    """One parent's adjusted simulations and its children's, with the operator of each child."""

    label: str
    parent: FloatArray  # [PARENT_SIMS]
    children: FloatArray  # [N_CHILDREN, CHILD_SIMS]
    ops: list[int]


@dataclass(frozen=True)
class Design:
    """One iteration design: ``lam20`` (the default before ``lam=10, n_promote=2``) unless changed."""

    lam: int = 20
    n_promote: int = 3
    n_sims: int = 5
    screen_sims: int = 1
    close_sims: int = 5
    close_z: float = 1.0
    race: bool = False

    def label(self) -> str:
        base = Design()
        changed = [f"{k}={v}" for k, v in vars(self).items() if getattr(base, k) != v]
        return ", ".join(changed) or "lam20 (20 children, 3 promoted)"


DESIGNS = [
    Design(),
    Design(lam=10),
    Design(lam=15),
    Design(lam=30),
    Design(lam=10, n_promote=2),
    Design(lam=30, n_promote=5),
    Design(race=True),
    Design(n_sims=3),
    Design(n_sims=8),
    Design(lam=10, screen_sims=2),
    Design(close_z=0.5),
    Design(close_z=2.0),
]


def make_children(
    parent: IntArray,
    space: SearchSpace,
    ops: Operators,
    weights: list[float],
    rng: np.random.Generator,
    n: int,
) -> tuple[IntArray, list[int]]:
    """``[n', M]`` distinct repaired children of ``parent`` and the operator index of each (``n' <= n``).

    The screened EA's children step: an operator drawn with probabilities ``weights``, its mutation, the
    exact repair; a child equal to the parent or to an earlier child is drawn again, up to ``REDRAWS`` times.
    """
    seen = {parent.tobytes()}
    kids: list[IntArray] = []
    used: list[int] = []
    for _ in range(n):
        for _try in range(REDRAWS):
            op = ops.choose(weights, rng)
            child = space.repair(ops.mutate(parent, OPERATORS[op], rng)[None, :])[0]
            if child.tobytes() not in seen:
                seen.add(child.tobytes())
                kids.append(child)
                used.append(op)
                break
    if not kids:  # every draw repaired back to the parent
        return parent[None, :].copy(), [0]
    return np.stack(kids).astype(np.int64), used


def collect(problem: tmo.Problem, runs: list[Path], fractions: list[float], threads: int) -> list[Parent]:
    """Simulates the parents (incumbents at the given budget shares) and their children."""
    config = ScreenedEAConfig(n_threads=threads)
    space = SearchSpace.of(problem, delta=config.delta, n_threads=threads, start=None, max_changes=None)
    ops = Operators(problem, neighbours=NEIGHBOURS, p=config.p_mutation, free=space.free)
    rng = np.random.default_rng(777)
    offset = 0
    raw: list[tuple[str, list[int], FloatArray, FloatArray, FloatArray, FloatArray]] = []
    for run in runs:
        rows = (run / "incumbents.csv").read_text().splitlines()[1:]
        spent = np.array([int(r.split(",")[0]) for r in rows])
        budget = float(tmo.RunFolder.open(run).config["config"]["budget"])
        for f in fractions:
            i = max(int(np.searchsorted(spent, f * budget, side="right")) - 1, 0)
            parent = np.array(rows[i].split(",")[2].split(), dtype=np.int64)
            kids, used = make_children(parent, space, ops, list(config.operator_weights), rng, N_CHILDREN)
            sims = []
            for thetas, n in ((parent[None, :], PARENT_SIMS), (kids, CHILD_SIMS)):
                r = tmo.evaluate_batch(
                    thetas,
                    problem,
                    n_sims=n,
                    seed=5151,
                    index_offset=offset,
                    n_threads=threads,
                    record_usage=True,
                )
                offset += len(thetas)
                assert r.chute_noise_excess is not None
                assert r.chute_noise_excess_late is not None
                x = noise_controls(problem, thetas, r.chute_noise_excess, r.chute_noise_excess_late)
                sims.append((np.asarray(r.throughput, dtype=np.float64), x))
            raw.append((f"{run} at {f:.0%}", used, *sims[0], *sims[1]))
            print(f"simulated {raw[-1][0]}", flush=True)
    fit = ControlVariate()
    for _, _, py, px, ky, kx in raw:
        fit.update(py, px)
        fit.update(ky, kx)
    beta = fit.beta
    return [Parent(label, (py - px @ beta)[0], ky - kx @ beta, used) for label, used, py, px, ky, kx in raw]


def _lead(draws: FloatArray, incumbent: float, d: Design) -> tuple[float, int]:
    """A promoted child's lead over the incumbent after the close call, and the close call's cost."""
    first = float(draws[: d.n_sims].mean()) - incumbent
    se = SIM_SD * np.hypot(1 / np.sqrt(d.n_sims), 1 / np.sqrt(INCUMBENT_DRAWS))
    if 0 < first < d.close_z * se and d.close_sims > 0:
        return float(draws.mean()) - incumbent, d.close_sims
    return first, 0


def iteration(p: Parent, d: Design, rng: np.random.Generator) -> tuple[float, int]:
    """One replayed iteration of design ``d`` from parent ``p``: the true gain and the simulations spent."""
    kids = rng.choice(len(p.children), d.lam, replace=False)
    screen = np.array([rng.choice(p.children[c], d.screen_sims).mean() for c in kids])
    order = [int(c) for c in kids[np.argsort(-screen, kind="stable")][: d.n_promote]]
    incumbent = float(rng.choice(p.parent, INCUMBENT_DRAWS).mean())
    draws = {c: rng.choice(p.children[c], d.n_sims + d.close_sims) for c in order}
    cost = d.lam * d.screen_sims + 2
    won: int | None = None
    if d.race:
        for c in order:
            lead, extra = _lead(draws[c], incumbent, d)
            cost += d.n_sims + extra
            if lead > 0:
                won = c
                break
    else:
        best = max(order, key=lambda c: float(draws[c][: d.n_sims].mean()))
        lead, extra = _lead(draws[best], incumbent, d)
        cost += d.n_promote * d.n_sims + extra
        won = best if lead > 0 else None
    gain = 0.0 if won is None else float(p.children[won].mean() - p.parent.mean())
    return gain, cost


def replay(p: Parent, d: Design, rng: np.random.Generator, reps: int = 1000) -> tuple[float, float]:
    """Mean true gain and mean cost (simulations) of one iteration of design ``d`` from parent ``p``."""
    runs = [iteration(p, d, rng) for _ in range(reps)]
    return float(np.mean([g for g, _ in runs])), float(np.mean([c for _, c in runs]))


def report(parents: list[Parent]) -> None:
    gains = np.concatenate([p.children.mean(axis=1) - p.parent.mean() for p in parents])
    ops = np.concatenate([p.ops for p in parents])
    print(
        f"{len(parents)} parents, {len(gains)} children: true gain mean {gains.mean():+.3f}, "
        f"share > 0 {np.mean(gains > 0):.2f}, share > +0.03 {np.mean(gains > 0.03):.2f}"
    )
    for o, name in enumerate(OPERATORS):
        g = gains[ops == o]
        if len(g):
            print(f"  {name:8s} {len(g):4d} children: mean {g.mean():+.3f}, share > 0 {np.mean(g > 0):.2f}")
    rng = np.random.default_rng(0)
    for d in DESIGNS:
        results = [replay(p, d, rng) for p in parents]
        gain, cost = sum(g for g, _ in results), sum(c for _, c in results)
        n = len(parents)
        print(
            f"  {d.label():28s} gain per iteration {gain / n:+.4f}, cost {cost / n:5.1f} simulations, "
            f"gain per 1,000 simulations {1000 * gain / cost:+.3f}"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=Path, nargs="+", required=True, help="finished screened-EA run folders")
    ap.add_argument("--setup", type=int, default=1)
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--fractions", default="0.05,0.12,0.2,0.28", help="budget shares of the parents")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    problem = tmo.Problem.setup(args.setup, args.preset)
    fractions = [float(x) for x in args.fractions.split(",")]
    report(collect(problem, args.runs, fractions, args.threads))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
