"""``tmo tradeoff``: throughput against the number of changed chutes, from the mapping in use today."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path
from typing import Any

import click

from tmo.cli.common import (
    ProblemChoice,
    checked_objective,
    load_current,
    matplotlib_and_plots,
    objective_option,
    problem_options,
    require_plots,
    save_figure,
    threads_option,
)
from tmo.cli.jsonout import emit, json_option, problem_fields
from tmo.cli.outputs import check_outputs, force_option
from tmo.cli.today import warn_over_bounds
from tmo.errors import MappingError
from tmo.extras import require
from tmo.mapping import Mapping
from tmo.operations.tradeoff import RESCORE_SEED
from tmo.operations.tradeoff import tradeoff as run_tradeoff
from tmo.optim import DEFAULT_METHOD, METHODS, StudyBudget
from tmo.optim import method as named_method


def _budgets(_ctx: click.Context, _param: click.Parameter, value: tuple[str, ...]) -> list[int]:
    """``--changes 0,5,10`` or ``--changes 0 --changes 5``: the budgets, in order."""
    out: list[int] = []
    for part in ",".join(value).split(","):
        if not part.strip():
            continue
        try:
            k = int(part)
        except ValueError:
            raise click.BadParameter(f"{part!r} is not a whole number of chutes") from None
        if k < 0:
            raise click.BadParameter(f"a change budget must be >= 0, got {k}")
        out.append(k)
    return out


@click.command()
@click.option(
    "--from",
    "start_file",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="The mapping in use today (JSON or .npy).",
)
@click.option(
    "--changes",
    multiple=True,
    default=("0,5,10,25,50",),
    show_default=True,
    callback=_budgets,
    help="Change budgets K, comma-separated or repeated (K = 0 is today's mapping).",
)
@click.option("--full", is_flag=True, help="Also re-optimise without a budget, for the whole gain.")
@problem_options
@click.option(
    "--method",
    type=click.Choice(sorted(METHODS)),
    help=f"The optimiser of each run.  [default: {DEFAULT_METHOD}]",
)
@click.option(
    "--evals",
    type=click.IntRange(min=1),
    help="Budget of each run, in evaluations (screened-ea: the timesteps of that many; default: 5000 on the "
    "small floor, else 10,000).",
)
@click.option("--sims", type=click.IntRange(min=1), help="Simulations per evaluated mapping (default 3/5).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Optimiser seed.")
@objective_option
@click.option(
    "--rescore-sims",
    default=20,
    show_default=True,
    type=click.IntRange(min=2),
    help="Simulations of each result in the final re-scoring (common random numbers).",
)
@click.option(
    "--rescore-seed",
    default=RESCORE_SEED,
    show_default=True,
    type=click.IntRange(min=0),
    help="Master seed of the re-scoring (keep it apart from the optimiser seeds).",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder of the runs, one per budget (default: fresh folders under runs/).",
)
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), help="Draw the trade-off (.png).")
@threads_option
@click.option("--no-progress", is_flag=True, help="No progress bars.")
@force_option
@json_option
def tradeoff(**o: Any) -> None:
    """Throughput against the number of changed chutes.

    For each budget K of --changes, re-optimise from today's mapping (--from) changing at most K chutes,
    then re-score every result and today's mapping together on the same random streams: a table (or --json)
    of throughput, the gain over today's mapping with its 95% interval, and the chutes changed.
    """
    require("scipy", "tmo tradeoff (its change budgets and paired re-scoring)")
    if o["plot"] is not None:
        check_outputs([("--plot", o["plot"])], force=o["force"])
        require_plots("tmo tradeoff --plot")
    choice: ProblemChoice = o["choice"]
    problem = choice.build()
    current = load_current(o["start_file"], problem)
    with contextlib.suppress(MappingError):  # one that breaks the chute rules is repaired onto them
        warn_over_bounds(Mapping(current, problem), str(o["start_file"]))
    method = o["method"] or DEFAULT_METHOD
    m = named_method(method)
    base = m.small if choice.small else m.study
    evals = o["evals"] if o["evals"] is not None else base.n_evals
    sims = o["sims"] if o["sims"] is not None else base.n_sims
    config: dict[str, Any] = {"seed": o["seed"]}
    if checked_objective(problem, o["objective"]) is not None:
        config["objective"] = o["objective"]
    config = m.for_budget(problem.horizon, StudyBudget(evals, sims), **config).fields()
    stream = sys.stderr if o["as_json"] else sys.stdout
    with contextlib.redirect_stdout(stream):
        click.echo(f"{problem!r}; budgets {o['changes']}{' and a full run' if o['full'] else ''}")
        points = run_tradeoff(
            problem,
            current,
            o["changes"],
            method=method,
            config=config,
            full=o["full"],
            rescore_sims=o["rescore_sims"],
            rescore_seed=o["rescore_seed"],
            out=o["out"],
            progress=not o["no_progress"],
            n_threads=o["threads"],
        )
    record = {
        "problem": problem_fields(problem),
        "method": method,
        "rescore_sims": o["rescore_sims"],
        "rescore_seed": o["rescore_seed"],
        "points": [p.fields() for p in points],
    }
    if o["plot"] is not None:
        plot_tradeoff(record, o["plot"])
    if o["as_json"]:
        emit(record)
        return
    click.echo(
        f"re-scored with {o['rescore_sims']} simulations each on the same streams (seed {o['rescore_seed']})"
    )
    click.echo(f"{'budget K':>9}  {'changed':>7}  {'throughput':>16}  {'gain over today (95% interval)':>34}")
    for p in points:
        k = "full" if p.max_changes is None else str(p.max_changes)
        click.echo(
            f"{k:>9}  {p.changed:>7}  {p.throughput:>9.3f} ± {p.throughput_sem:.3f}  "
            f"{p.gain:+10.3f} ({p.gain_low:+.3f} to {p.gain_high:+.3f})"
        )
    if o["plot"] is not None:
        click.echo(f"wrote {o['plot']}")


def plot_tradeoff(record: dict[str, Any], path: Path) -> None:
    """Draws the object of ``tmo tradeoff --json`` to ``path`` (:func:`tmo.viz.plots.plot_tradeoff`)."""
    plt, plots = matplotlib_and_plots()
    save_figure(plt, plots.plot_tradeoff(record), path)
