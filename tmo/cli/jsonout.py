"""``--json``: machine-readable output of ``tmo evaluate``, ``greedy`` and ``repair`` for scripts.

With ``--json`` a command prints exactly one JSON object on stdout and nothing else (progress and messages are
left out), so that ``tmo evaluate --json | jq .throughput.mean`` works. The fields are in ``docs/cli.md``.
"""

from __future__ import annotations

import json
from typing import Any

import click
import numpy as np

from tmo._core import Problem
from tmo.evaluate import BatchResult

__all__ = ["emit", "evaluation", "json_option", "problem_fields"]

json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON object (for scripts) instead of text."
)


def problem_fields(problem: Problem) -> dict[str, Any]:
    """The problem as JSON fields: floor, N, N_a, T, preset-independent.

    Where the destinations have codes, ``destination_codes`` lists them in destination order (the code of
    destination ``d`` is entry ``d``: the indices in ``theta`` and elsewhere are positions in it).
    """
    codes = problem.destination_codes
    return {
        "floor": problem.floor.name,
        "n_chutes": problem.n_chutes,
        "n_destinations": problem.n_destinations,
        "n_agents": problem.n_agents,
        "horizon": problem.horizon,
    } | ({"destination_codes": list(codes)} if codes is not None else {})


def evaluation(res: BatchResult, seconds: float) -> dict[str, Any]:
    """The evaluation of one mapping (``res`` of a batch of one) as JSON fields.

    Returns:
        ``{"n_sims", "seed", "seconds", "throughput": {"mean", "sem", "per_sim"},
        "recirculation_rate": {...}, "counts": {name: [per simulation]}}``; for a problem with scenarios also
        ``"objective"`` and ``"scenarios": {name: mean throughput}`` (the counts are then the objective's
        weighted means, floats).
    """
    out: dict[str, Any] = {"n_sims": res.n_sims, "seed": res.seed, "seconds": seconds}
    for metric in ("throughput", "recirculation_rate"):
        out[metric] = {
            "mean": float(res.mean(metric)[0]),
            "sem": float(res.sem(metric)[0]),
            "per_sim": [float(x) for x in np.asarray(getattr(res, metric))[0]],
        }
    counts = ("pickups", "sorted", "recirculated", "closures", "closed_chute_steps")
    out["counts"] = {k: np.asarray(getattr(res, k))[0].tolist() for k in counts}  # floats over scenarios
    if res.scenario_names:
        out["objective"] = res.objective
        out["scenarios"] = {
            name: float(mean) for name, mean in zip(res.scenario_names, res.scenario_means()[0], strict=True)
        }
    return out


def emit(payload: dict[str, Any]) -> None:
    """Prints ``payload`` as one JSON object (sorted keys kept in insertion order)."""
    click.echo(json.dumps(payload, indent=2))
