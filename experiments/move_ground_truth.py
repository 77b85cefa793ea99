"""Ground truth of single moves at a plateau incumbent: paired effects, combined re-scores, a queueing prior.

At an incumbent mapping (the study's JSON, e.g. ``docs/data/setup3-seed101.json``) this script draws, with a
fixed seed (``--move-seed``), two kinds of move that keep the mapping valid:

- ``swap``: the destinations of two chutes with different destinations exchanged (counts per destination
  unchanged, so always valid);
- ``relabel``: one chute given to another destination, keeping every destination within its volume bound
  ``U_j`` (``delta = 1.5``, :func:`tmo.mapping.validity.violations`) and with at least one chute.

The parent is simulated ``--sims`` times (master seed ``SIM_SEED``, streams ``(seed, 0, s)``, usage recorded)
and so is every child, on the same streams (common random numbers): each move's effect is the mean of the
paired differences child - parent, its standard error their standard deviation over sqrt(n), z their ratio.
Then, on fresh streams (master seed ``FRESH_SEED``, ``--rescore-sims`` simulations, paired against the parent
on those streams), the best ``--singles`` moves one by one and the best 5 and 10 compatible moves combined
(disjoint chutes, the combined mapping still valid; a move not compatible with those already taken is
skipped): the combined effect against the sum of the individual estimates (additivity, winner's curse).

Also: the correlation of parent and child simulations on the same streams, an Erlang-B prior per destination
(offered rate ``lambda_d`` measured on the parent's simulations, closed time ``tau_d = closed_base +
closed_coef * x_d^2 + closed_noise_mean``, chutes close after ``C`` packages: ``A_d = lambda_d tau_d / C``
erlangs over ``k_d`` chutes, blocking ``B(k_d, A_d)``) and its Spearman correlation with the measured effects,
and what the figures imply for a factorial screening design (``design``).

The results file is written after every simulated mapping; run again with the same arguments to resume (moves
already measured are skipped; more ``--swaps``/``--relabels`` extend the same draws). ``--report`` prints the
tables of an existing results file. Example (about 30 min for setup 3 on two shared cores)::

    nice -n 19 python experiments/move_ground_truth.py --setup 3 --mapping docs/data/setup3-seed101.json \
        --swaps 40 --relabels 30 --threads 2 --out experiments/results/move-ground-truth-setup3.json
"""

from __future__ import annotations

import argparse
import json
import time
from itertools import zip_longest
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import stats

import tmo
from tmo.atomic import atomic_write
from tmo.mapping.validity import DEFAULT_DELTA, violations, volume_bounds

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
State = dict[str, Any]
SIM_SEED = 2**40 + 29  # master seed of the paired single-move simulations; no optimiser run uses it
FRESH_SEED = 2**40 + 31  # master seed of the re-scores on fresh streams
MOVE_SEED = 2025  # seed of the move draws (not an optimiser seed, none of the reserved 100-102, 200-202)
COMBOS = (5, 10)
SETUP1_BEST = 0.036  # the best of 40 swaps at the setup-1 incumbent, measured the same way


def log(msg: str) -> None:
    """Prints a time-stamped progress line."""
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


def move_key(move: dict[str, Any]) -> str:
    """A move's name: ``swap:a,b`` or ``relabel:c->d``."""
    if move["kind"] == "swap":
        return "swap:{},{}".format(*move["chutes"])
    return f"relabel:{move['chutes'][0]}->{move['to'][0]}"


def apply(theta: IntArray, move: dict[str, Any]) -> IntArray:
    """The child: ``theta`` with the move's chutes given their new destinations."""
    child = theta.copy()
    child[np.asarray(move["chutes"], dtype=np.int64)] = move["to"]
    return child


def draw_moves(
    problem: tmo.Problem, theta: IntArray, n_swaps: int, n_relabels: int, seed: int
) -> list[State]:
    """Distinct valid swaps and relabels, interleaved; a longer draw extends a shorter one with the same seed.

    Args:
        problem: The problem.
        theta: The incumbent.
        n_swaps: Swaps to draw (uniform pair of movable chutes with different destinations).
        n_relabels: Relabels to draw (uniform chute whose destination keeps a chute, then a uniform
            destination below its volume bound).
        seed: Seed of the draws (swaps and relabels have their own streams).

    Returns:
        The moves as dicts (``kind``, ``chutes``, ``from``, ``to``), swap and relabel alternating.
    """
    fixed = set(problem.disabled) | set(problem.pinned)
    free = np.array([c for c in range(problem.n_chutes) if c not in fixed], dtype=np.int64)
    counts = np.bincount(theta[free], minlength=problem.n_destinations)
    bounds = volume_bounds(problem, DEFAULT_DELTA)
    room = np.flatnonzero(counts < bounds)
    sources = free[counts[theta[free]] >= 2]
    swaps: list[State] = []
    rng = np.random.default_rng([seed, 0])
    while len(swaps) < n_swaps:
        a, b = sorted(int(c) for c in rng.choice(free, 2, replace=False))
        move = {"kind": "swap", "chutes": [a, b], "from": [int(theta[a]), int(theta[b])]}
        move["to"] = move["from"][::-1]
        if theta[a] != theta[b] and move_key(move) not in {move_key(m) for m in swaps}:
            swaps.append(move)
    relabels: list[State] = []
    rng = np.random.default_rng([seed, 1])
    while len(relabels) < n_relabels:
        c = int(rng.choice(sources))
        d = int(rng.choice(room))
        move = {"kind": "relabel", "chutes": [c], "from": [int(theta[c])], "to": [d]}
        if d != theta[c] and move_key(move) not in {move_key(m) for m in relabels}:
            assert not violations(apply(theta, move), problem, delta=DEFAULT_DELTA)
            relabels.append(move)
    return [m for pair in zip_longest(swaps, relabels) for m in pair if m is not None]


def simulate(
    problem: tmo.Problem, theta: IntArray, n_sims: int, seed: int, threads: int, usage: bool = False
) -> tmo.BatchResult:
    """``n_sims`` simulations of one mapping on the streams ``(seed, 0, s)``, the same for every mapping."""
    return tmo.evaluate_batch(
        theta[None, :],
        problem,
        n_sims=n_sims,
        seed=seed,
        n_threads=threads,
        index_offset=0,
        record_usage=usage,
    )


def erlang_b(k: int, a: float) -> float:
    """Erlang-B blocking probability of ``k`` servers at offered load ``a`` erlangs."""
    b = 1.0
    for i in range(1, k + 1):
        b = a * b / (i + a * b)
    return b


class Prior:
    """The Erlang-B prior: packages per step of each destination that find all of its chutes closed.

    Args:
        problem: The problem (closed-time parameters and chute capacity from its configuration).
        theta: The incumbent.
        drops: ``[M]`` mean packages dropped into each chute in the incumbent's simulations.
        recirculated: ``[N]`` mean packages of each destination sent to recirculation in them.
    """

    def __init__(
        self, problem: tmo.Problem, theta: IntArray, drops: FloatArray, recirculated: FloatArray
    ) -> None:
        cfg, n = problem.config, problem.n_destinations
        self.recirculated = recirculated
        self.offered = np.bincount(theta, weights=drops, minlength=n) + self.recirculated
        self.lam = self.offered / problem.horizon
        self.lam[n - 1] = 0.0  # recirculation chutes never close
        self.pos = np.array([problem.floor.coords(int(c)) for c in problem.floor.chutes], dtype=np.float64)
        self.base = cfg.closed_base + cfg.closed_noise_mean
        self.coef, self.cap = cfg.closed_coef, cfg.chute_capacity

    def lost(self, theta: IntArray, d: int) -> float:
        """Predicted packages of ``d`` per step that find all of its chutes closed under ``theta``."""
        p = self.pos[theta == d]
        x = float(np.linalg.norm(p - p.mean(axis=0), axis=1).mean()) if len(p) > 1 else 0.0
        a = self.lam[d] * (self.base + self.coef * x**2) / self.cap
        return float(self.lam[d] * erlang_b(len(p), a))

    def blocking(self, theta: IntArray) -> FloatArray:
        """``[N]`` predicted blocking probability of every destination under ``theta``."""
        n = len(self.lam)
        return np.array([self.lost(theta, d) / self.lam[d] if self.lam[d] > 0 else 0.0 for d in range(n)])

    def gain(self, theta: IntArray, move: dict[str, Any]) -> float:
        """Predicted fall of the lost packages per step when the move is made."""
        child = apply(theta, move)
        dests = set(move["from"]) | set(move["to"])
        return sum(self.lost(theta, d) - self.lost(child, d) for d in dests)


def measure_moves(
    problem: tmo.Problem, theta: IntArray, moves: list[State], state: State, args: argparse.Namespace
) -> None:
    """Simulates every move not yet in ``state`` on the parent's streams, writing the results after each."""
    done = state["moves"]
    todo = [m for m in moves if move_key(m) not in done]
    log(f"{len(done)} moves measured, {len(todo)} to go")
    for i, move in enumerate(todo):
        t0 = time.perf_counter()
        res = simulate(problem, apply(theta, move), args.sims, args.seed, args.threads)
        tp = np.asarray(res.throughput)[0]
        done[move_key(move)] = move | {"throughput": tp.tolist(), "seconds": time.perf_counter() - t0}
        eff = tp - np.asarray(state["parent"]["throughput"])
        se = eff.std(ddof=1) / np.sqrt(len(eff))
        log(f"[{i + 1}/{len(todo)}] {move_key(move)}: {eff.mean():+.4f} ± {se:.4f}")
        save(state, args.out)


def effects(state: State) -> list[State]:
    """Per measured move: paired effect, its standard error, z, the parent-child correlation, best first."""
    parent = np.asarray(state["parent"]["throughput"])
    rows = []
    for key, m in state["moves"].items():
        child = np.asarray(m["throughput"])
        diff = child - parent
        se = float(diff.std(ddof=1) / np.sqrt(len(diff)))
        unpaired = float(np.sqrt((child.var(ddof=1) + parent.var(ddof=1)) / len(diff)))
        rho = float(np.corrcoef(child, parent)[0, 1])
        rows.append(m | {"key": key, "effect": float(diff.mean()), "se": se, "z": float(diff.mean()) / se})
        rows[-1] |= {"se_unpaired": unpaired, "corr": rho, "child_sd": float(child.std(ddof=1))}
    return sorted(rows, key=lambda r: -r["effect"])


def compatible(problem: tmo.Problem, theta: IntArray, ranked: list[State], k: int) -> list[State]:
    """The first ``k`` moves of ``ranked`` that can be made together: disjoint chutes, a valid result."""
    child, used, taken = theta.copy(), set[int](), list[State]()
    for move in ranked:
        if len(taken) == k:
            break
        trial = apply(child, move)
        if used & set(move["chutes"]) or violations(trial, problem, delta=DEFAULT_DELTA):
            continue
        child, used = trial, used | set(move["chutes"])
        taken.append(move)
    return taken


def rescore(problem: tmo.Problem, theta: IntArray, state: State, args: argparse.Namespace) -> None:
    """On fresh streams: the best moves and the top 5 alone, then the best 5 and 10 compatible together."""
    ranked = effects(state)
    fresh = state.setdefault("fresh", {"candidates": {}})
    if "parent" not in fresh:
        res = simulate(problem, theta, args.rescore_sims, args.fresh_seed, args.threads)
        fresh["parent"] = np.asarray(res.throughput)[0].tolist()
        save(state, args.out)
    combos = {f"top{k}": compatible(problem, theta, ranked, k) for k in COMBOS}
    alone = ranked[: args.singles] + [m for m in combos["top5"] if m not in ranked[: args.singles]]
    wanted = {f"single:{r['key']}": [r] for r in alone} | combos
    for name, group in wanted.items():
        keys = [m["key"] for m in group]
        if fresh["candidates"].get(name, {}).get("moves") == keys:
            continue
        child = theta.copy()
        for move in group:
            child = apply(child, move)
        t0 = time.perf_counter()
        tp = np.asarray(
            simulate(problem, child, args.rescore_sims, args.fresh_seed, args.threads).throughput
        )[0]
        fresh["candidates"][name] = {"moves": keys, "throughput": tp.tolist()}
        diff = tp - np.asarray(fresh["parent"])
        log(f"fresh {name} ({len(keys)} moves, {time.perf_counter() - t0:.0f} s): {diff.mean():+.4f}")
        save(state, args.out)


def fresh_rows(state: State) -> list[State]:
    """Per fresh re-score: its effect and standard error against the sum of its moves' first estimates."""
    est = {r["key"]: r for r in effects(state)}
    fresh = state.get("fresh", {})
    parent = np.asarray(fresh.get("parent", []))
    rows = []
    for name, c in fresh.get("candidates", {}).items():
        diff = np.asarray(c["throughput"]) - parent
        singles = [fresh["candidates"].get(f"single:{k}") for k in c["moves"]]
        single_sum = None
        if all(s is not None for s in singles):
            single_sum = float(sum(np.mean(np.asarray(s["throughput"]) - parent) for s in singles))
        rows.append({"name": name, "moves": len(c["moves"]), "effect": float(diff.mean())})
        rows[-1] |= {"se": float(diff.std(ddof=1) / np.sqrt(len(diff)))}
        rows[-1] |= {"sum_estimates": float(sum(est[k]["effect"] for k in c["moves"]))}
        rows[-1] |= {"sum_fresh_singles": single_sum, "ranks": [list(est).index(k) + 1 for k in c["moves"]]}
    return rows


def spearman(x: list[float], y: list[float]) -> dict[str, float]:
    """Spearman's rank correlation and its two-sided p-value."""
    rho, pval = stats.spearmanr(x, y)
    return {"rho": float(rho), "p": float(pval), "n": float(len(x))}


def prior_summary(problem: tmo.Problem, theta: IntArray, prior: Prior, rows: list[State]) -> State:
    """How the Erlang-B prior ranks destinations (by measured recirculation) and moves (by their effects)."""
    block = prior.blocking(theta)
    live = np.flatnonzero(prior.lam > 0)
    measured = prior.recirculated[live] / prior.offered[live]
    out: State = {
        "destinations_vs_measured_recirculated_share": spearman(block[live].tolist(), measured.tolist()),
        "predicted_lost_per_step": float(sum(prior.lost(theta, int(d)) for d in live)),
        "measured_recirculated_per_step": float(prior.recirculated[live].sum() / problem.horizon),
    }
    for kind in ("swap", "relabel"):
        sel = [r for r in rows if r["kind"] == kind]
        if len(sel) > 2:
            eff = [r["effect"] for r in sel]
            out[f"{kind}_gain_vs_effect"] = spearman([prior.gain(theta, r) for r in sel], eff)
    sel = [r for r in rows if r["kind"] == "relabel"]
    if len(sel) > 2:
        eff = [r["effect"] for r in sel]
        out["relabel_target_blocking_vs_effect"] = spearman([float(block[r["to"][0]]) for r in sel], eff)
        out["relabel_source_blocking_vs_effect"] = spearman([-float(block[r["from"][0]]) for r in sel], eff)
    return out


def kind_summary(rows: list[State]) -> State:
    """Counts of improving and hurting moves, the distribution of effects, the value of common streams."""
    eff = np.array([r["effect"] for r in rows])
    se = np.array([r["se"] for r in rows])
    q = np.quantile(eff, [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0])
    true_var = max(0.0, float(eff.var(ddof=1) - np.mean(se**2)))
    return {
        "n": len(rows),
        "improving_z_gt_2": int(sum(r["z"] > 2 for r in rows)),
        "hurting_z_lt_-2": int(sum(r["z"] < -2 for r in rows)),
        "positive": int((eff > 0).sum()),
        "mean_effect": float(eff.mean()),
        "quantiles_0_10_25_50_75_90_100": [float(v) for v in q],
        "mean_se": float(se.mean()),
        "sd_true_effects": float(np.sqrt(true_var)),
        "mean_square_true_effect": float(np.mean(eff**2) - np.mean(se**2)),
        "best": {k: rows[int(np.argmax(eff))][k] for k in ("key", "effect", "se", "z")},
        "corr_mean": float(np.mean([r["corr"] for r in rows])),
        "corr_median": float(np.median([r["corr"] for r in rows])),
        "se_paired_over_unpaired": float(np.mean([r["se"] / r["se_unpaired"] for r in rows])),
    }


def design(sigma: float, beta2: float, mean_effect: float, targets: dict[str, float]) -> list[State]:
    """Factorial screening: K moves, n = 2K children holding each move with probability p, one simulation.

    With ``q = p (1 - p)``, a move's estimated effect has variance ``sigma^2 / (n q)`` in the ideal
    (noise only); ``(sigma^2 + K q beta2) / (n q)`` for the difference of the means of the children with and
    without it (the other moves' effects add to the noise, ``beta2`` their mean square); and ``sigma^2 /
    (q (n - K - 1))`` for a least-squares fit of all K effects (the mean of an inverse Wishart). For each
    target effect size (absolute value) and p: the least K to reach z = 2 on average (ideal) and 80% power
    at z > 2 (z = 2.84) by each estimate, with the moves per child and the mean shift of a child.
    """
    out = []
    for p in (0.05, 0.1, 0.2, 0.5):
        q = p * (1 - p)
        for name, delta in targets.items():
            row: State = {"p": p, "target": name, "delta": delta}
            for label, z in (("z2", 2.0), ("power80", 2.0 + 0.8416)):
                se2 = (abs(delta) / z) ** 2  # the largest variance that reaches z
                row[f"K_{label}_ideal"] = int(np.ceil(sigma**2 / (2 * q * se2)))
                row[f"K_{label}_ols"] = int(np.ceil(sigma**2 / (q * se2) + 1))
                room = 2 * q * se2 - q * beta2
                row[f"K_{label}_diff_means"] = int(np.ceil(sigma**2 / room)) if room > 0 else None
            row["moves_per_child"] = row["K_power80_ols"] * p
            row["child_mean_shift"] = row["K_power80_ols"] * p * mean_effect
            out.append(row)
    return out


def design_fixed_k(sigma: float, mean_effect: float, targets: dict[str, float]) -> list[State]:
    """Factorial screening of K given moves: the children a least-squares fit needs, against one at a time.

    The children (one simulation each) for 80% power at z > 2 on every move's effect, ``n = sigma^2 z^2 /
    (p (1-p) delta^2) + K + 1``; one move at a time, each child simulated until its mean has standard error
    ``delta / z`` against a parent measured with many simulations (no gain from common streams): ``K sigma^2
    z^2 / delta^2`` simulations.
    """
    z, out = 2.0 + 0.8416, []
    for name, delta in targets.items():
        if not name.startswith(("best, fresh", "mean of the fresh")):
            continue
        one = int(np.ceil(sigma**2 * z**2 / delta**2))
        for k in (10, 20, 50, 100):
            for p in (0.1, 0.2, 0.5):
                n = int(np.ceil(sigma**2 * z**2 / (p * (1 - p) * delta**2) + k + 1))
                row: State = {"target": name, "delta": delta, "K": k, "p": p, "children": n}
                row |= {"moves_per_child": k * p, "child_mean_shift": k * p * mean_effect}
                out.append(row | {"one_at_a_time_sims": k * one})
    return out


def summarise(problem: tmo.Problem, theta: IntArray, prior: Prior, state: State) -> None:
    """Recomputes ``state["summary"]`` from the measured moves and re-scores."""
    rows = effects(state)
    parent = np.asarray(state["parent"]["throughput"])
    summary: State = {"parent_mean": float(parent.mean()), "parent_sd": float(parent.std(ddof=1))}
    summary["all"] = kind_summary(rows)
    for kind in ("swap", "relabel"):
        sel = [r for r in rows if r["kind"] == kind]
        if sel:
            summary[kind] = kind_summary(sel)
    summary["fresh"] = fresh_rows(state)
    summary["prior"] = prior_summary(problem, theta, prior, rows)
    targets = {"best estimate": float(rows[0]["effect"])}
    best_fresh = [r for r in summary["fresh"] if r["name"] == f"single:{rows[0]['key']}"]
    if best_fresh:
        targets["best, fresh re-score"] = best_fresh[0]["effect"]
    singles = [r["effect"] for r in summary["fresh"] if r["name"].startswith("single:")]
    if singles:
        targets["mean of the fresh singles"] = float(np.mean(singles))
    top5 = [r for r in summary["fresh"] if r["name"] == "top5"]
    if top5:
        targets["top-5 combined, fresh, per move"] = top5[0]["effect"] / top5[0]["moves"]
    if rows[0]["effect"] <= 0:
        targets["setup 1's best estimate"] = SETUP1_BEST
    beta2 = max(0.0, summary["all"]["mean_square_true_effect"])
    sigma, shift = summary["parent_sd"], summary["all"]["mean_effect"]
    summary["design"] = design(sigma, beta2, shift, targets)
    summary["design_fixed_k"] = design_fixed_k(sigma, shift, targets)
    state["summary"] = summary


def save(state: State, path: Path) -> None:
    """Writes the results file atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, (json.dumps(state, indent=1) + "\n").encode())


def load_state(path: Path, config: State) -> State:
    """The results so far, or a new state; refuses a file made with other settings."""
    if not path.is_file():
        return {"config": config, "moves": {}}
    state: State = json.loads(path.read_text())
    if state["config"] != config:
        raise SystemExit(f"{path} was made with {state['config']}, not {config}: use another --out")
    return state


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return out + ["| " + " | ".join(r) + " |" for r in rows]


def kind_table(s: State) -> list[str]:
    """The per-kind summary as a Markdown table."""
    rows = []
    for kind in ("all", "swap", "relabel"):
        if kind in s:
            k = s[kind]
            q = " / ".join(f"{v:+.3f}" for v in k["quantiles_0_10_25_50_75_90_100"])
            b = k["best"]
            rows.append([kind, str(k["n"]), str(k["improving_z_gt_2"]), str(k["hurting_z_lt_-2"])])
            rows[-1] += [str(k["positive"]), f"{k['mean_effect']:+.4f}", q, f"{k['mean_se']:.4f}"]
            rows[-1] += [f"{k['sd_true_effects']:.4f}", f"{b['effect']:+.4f} ({b['se']:.4f})"]
            rows[-1] += [
                f"{k['corr_mean']:+.3f}, {k['corr_median']:+.3f}",
                f"{k['se_paired_over_unpaired']:.3f}",
            ]
    header = ["moves", "n", "z > 2", "z < -2", "> 0", "mean", "min / 10% / 25% / median / 75% / 90% / max"]
    header += ["mean se", "sd of true effects", "best (se)", "corr parent-child (mean, median)"]
    return table([*header, "se paired / unpaired"], rows)


def markdown(state: State) -> str:
    """The summary as Markdown tables (for the log)."""
    s = state["summary"]
    lines = [f"parent: {s['parent_mean']:.4f}, single-simulation sd {s['parent_sd']:.4f}", ""]
    lines += [*kind_table(s), ""]
    rows = [[r["key"], f"{r['effect']:+.4f}", f"{r['se']:.4f}", f"{r['z']:+.2f}"] for r in effects(state)]
    lines += [*table(["move", "effect", "se", "z"], rows), ""]
    rows = []
    for r in s["fresh"]:
        fs = "" if r["sum_fresh_singles"] is None else f"{r['sum_fresh_singles']:+.4f}"
        ranks = f"{r['moves']} ({', '.join(map(str, r['ranks']))})"
        rows.append(
            [r["name"], ranks, f"{r['effect']:+.4f} ± {r['se']:.4f}", f"{r['sum_estimates']:+.4f}", fs]
        )
    header = ["fresh re-score", "moves (ranks)", "effect ± se", "sum of estimates", "sum of fresh singles"]
    lines += [*table(header, rows), ""]
    pr = s["prior"]
    rows = [
        [k, f"{v['rho']:+.3f}", f"{v['p']:.3f}", f"{v['n']:.0f}"]
        for k, v in pr.items()
        if isinstance(v, dict)
    ]
    lines += table(["prior", "Spearman rho", "p", "n"], rows)
    lost, recirc = pr["predicted_lost_per_step"], pr["measured_recirculated_per_step"]
    lines += ["", f"predicted lost per step {lost:.4f}, measured recirculated per step {recirc:.4f}", ""]
    rows = []
    for r in s["design"]:
        dm = r["K_power80_diff_means"]
        rows.append([str(r["p"]), r["target"], f"{r['delta']:+.4f}", str(r["K_z2_ideal"])])
        rows[-1] += [str(r["K_power80_ideal"]), str(r["K_power80_ols"]), "-" if dm is None else str(dm)]
        rows[-1] += [f"{r['moves_per_child']:.1f}", f"{r['child_mean_shift']:+.3f}"]
    header = ["p", "target", "delta", "K (z=2, ideal)", "K (80%, ideal)", "K (80%, least squares)"]
    header += ["K (80%, diff. of means)", "moves per child (least sq.)", "child mean shift"]
    lines += [*table(header, rows), ""]
    rows = []
    for r in s.get("design_fixed_k", []):
        rows.append([r["target"], f"{r['delta']:+.4f}", str(r["K"]), str(r["p"]), str(r["children"])])
        rows[-1] += [
            f"{r['moves_per_child']:.0f}",
            f"{r['child_mean_shift']:+.3f}",
            str(r["one_at_a_time_sims"]),
        ]
    header = ["target", "delta", "K", "p", "children (least squares, 80%)", "moves per child"]
    return "\n".join(lines + table([*header, "child mean shift", "one at a time: simulations"], rows))


def main(argv: list[str] | None = None) -> int:
    """Runs (or resumes) the measurement and prints its tables."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--setup", type=int, required=True, help="the study's setup, 1-4")
    ap.add_argument("--mapping", type=Path, required=True, help="the incumbent (study JSON or .npy)")
    ap.add_argument("--preset", default="published")
    ap.add_argument("--swaps", type=int, default=40)
    ap.add_argument("--relabels", type=int, default=30)
    ap.add_argument("--sims", type=int, default=100, help="simulations of the parent and of each child")
    ap.add_argument("--rescore-sims", type=int, default=200, help="simulations of each fresh re-score")
    ap.add_argument("--singles", type=int, default=5, help="best moves re-scored alone on fresh streams")
    ap.add_argument("--move-seed", type=int, default=MOVE_SEED)
    ap.add_argument("--seed", type=int, default=SIM_SEED, help="master seed of the paired simulations")
    ap.add_argument("--fresh-seed", type=int, default=FRESH_SEED, help="master seed of the re-scores")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True, help="results file (JSON), read back to resume")
    ap.add_argument("--no-rescore", action="store_true", help="measure the single moves only")
    ap.add_argument("--report", action="store_true", help="only print the tables of --out")
    args = ap.parse_args(argv)
    log(f"tmo from {Path(tmo.__file__).parent}")
    if args.move_seed in (100, 101, 102, 200, 201, 202):
        ap.error("seeds 100-102 and 200-202 are reserved for confirmations")
    problem = tmo.Problem.setup(args.setup, args.preset)
    theta = tmo.Mapping.load(args.mapping, problem).to_array()
    config = {"setup": args.setup, "mapping": str(args.mapping), "preset": args.preset, "sims": args.sims}
    config |= {"rescore_sims": args.rescore_sims, "move_seed": args.move_seed, "seed": args.seed}
    config |= {"fresh_seed": args.fresh_seed}
    state = load_state(args.out, config)
    if not args.report:
        t0 = time.perf_counter()
        if "parent" not in state:
            res = simulate(problem, theta, args.sims, args.seed, args.threads, usage=True)
            state["parent"] = {"throughput": np.asarray(res.throughput)[0].tolist()}
            for name in ("chute_drops", "dest_recirculated"):
                state["parent"][name] = (
                    np.asarray(getattr(res, name), dtype=np.float64)[0].mean(axis=0).tolist()
                )
            state["parent"]["seconds"] = time.perf_counter() - t0
            log(f"parent: {np.mean(state['parent']['throughput']):.4f} ({state['parent']['seconds']:.0f} s)")
            save(state, args.out)
        moves = draw_moves(problem, theta, args.swaps, args.relabels, args.move_seed)
        measure_moves(problem, theta, moves, state, args)
        if not args.no_rescore:
            rescore(problem, theta, state, args)
        state["seconds_this_run"] = time.perf_counter() - t0
    usage = [np.asarray(state["parent"][k], dtype=np.float64) for k in ("chute_drops", "dest_recirculated")]
    summarise(problem, theta, Prior(problem, theta, *usage), state)
    if not args.report:
        save(state, args.out)
    print(markdown(state))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
