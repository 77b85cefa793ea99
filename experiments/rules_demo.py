"""Pinned and disabled chutes end to end on a study floor: every candidate of a run, and the simulator.

Setup 1 from its min-dist mapping, with the five chutes nearest a workstation out of service (the ones the
min-dist mapping gives its heaviest destination) and three chutes pinned to their min-dist destinations; a
screened-EA run within a budget of 20 changed chutes. Every mapping the run evaluates is recorded and checked
(disabled chutes -1, pins kept, at most 20 changes from today's mapping); the best mapping is then simulated
with per-chute usage recorded: the disabled chutes must receive no package and never close.

Usage::

    python experiments/rules_demo.py --evals 200 --out runs/rules-demo \\
        --json experiments/results/rules-demo.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

import tmo
from tmo.mapping.measures import chute_workstation_distance
from tmo.optim.screened import ScreenedEAConfig, run_screened_ea
from tmo.optim.session import Session

K = 20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--evals", type=int, default=200)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    plain = tmo.Problem.setup(1)
    today = tmo.mapping.min_dist(plain).theta
    near = np.argsort(chute_workstation_distance(plain.floor), kind="stable")
    disabled = [int(c) for c in near[:5]]
    pinned = {int(c): int(today[c]) for c in near[5:8]}
    problem = plain.replace(disabled=disabled, pinned=pinned)
    seen: list[np.ndarray[Any, Any]] = []
    original = Session.evaluate

    def recording(self: Session, thetas: Any, *a: Any, **kw: Any) -> Any:
        seen.append(np.array(thetas, copy=True))
        return original(self, thetas, *a, **kw)

    Session.evaluate = recording  # type: ignore[method-assign]
    cfg = ScreenedEAConfig(
        budget=args.evals * 5 * plain.horizon, start=tuple(int(x) for x in today), max_changes=K
    )
    res = run_screened_ea(problem, cfg, out=args.out, progress=False)
    Session.evaluate = original  # type: ignore[method-assign]
    cands = np.concatenate(seen)
    off = np.zeros(problem.n_chutes, dtype=bool)
    off[disabled] = True
    pins = np.array(list(pinned)), np.array(list(pinned.values()))
    ok_disabled = bool((cands[:, off] == -1).all() and (cands[:, ~off] >= 0).all())
    ok_pins = bool((cands[:, pins[0]] == pins[1]).all())
    changes = (cands != today).sum(axis=1)
    usage = tmo.evaluate_batch([res.best], n_sims=10, seed=31_337, record_usage=True)
    assert usage.chute_drops is not None
    assert usage.chute_closed_steps is not None
    out = {
        "disabled": disabled,
        "pinned": pinned,
        "max_changes": K,
        "candidates": int(cands.shape[0]),
        "every_candidate_keeps_disabled": ok_disabled,
        "every_candidate_keeps_pins": ok_pins,
        "every_candidate_valid": bool(all(tmo.mapping.is_valid(c, problem) for c in cands)),
        "most_changes_of_a_candidate": int(changes.max()),
        "best_changes": int((res.best.theta != today).sum()),
        "drops_at_disabled_chutes": int(usage.chute_drops[0][:, off].sum()),
        "closed_steps_at_disabled_chutes": int(usage.chute_closed_steps[0][:, off].sum()),
        "drops_at_other_chutes_per_sim": float(usage.chute_drops[0][:, ~off].sum(axis=1).mean()),
        "best_throughput_rescored": float(usage.mean()[0]),
        "today_throughput_rescored": float(
            tmo.evaluate_batch(
                [tmo.Mapping(tmo.repair(today, problem).theta, problem)], n_sims=10, seed=31_337
            ).mean()[0]
        ),
    }
    print(json.dumps(out, indent=1))
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
