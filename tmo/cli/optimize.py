"""The ``tmo optimize`` and ``tmo plot`` commands: optimisation runs and their pictures."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
from concurrent.futures import Executor
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import click
import numpy as np

from tmo._core import Problem
from tmo.cli.common import (
    ProblemChoice,
    checked_objective,
    load_current,
    matplotlib_and_plots,
    objective_option,
    open_executor,
    problem_file_given,
    problem_options,
    read_given_floor,
    regular_floor_file,
    save_figure,
    scheduler_options,
    threads_option,
)
from tmo.cli.jsonout import emit, json_option, problem_fields
from tmo.cli.outputs import check_outputs, force_option
from tmo.extras import require
from tmo.optim import DEFAULT_METHOD, METHODS, Method, StudyBudget, method_of_run
from tmo.optim import method as named_method
from tmo.optim.config import OptimConfig, json_tuples
from tmo.optim.session import run_outputs

# --- optimize -----------------------------------------------------------------------------------------------

#: optimize's options that define a run (on --resume they come from the run folder and must not conflict).
RUN_OPTIONS = (
    "method",
    "setup",
    "floor",
    "preset",
    "agents",
    "horizon",
    "destinations",
    "evals",
    "lam",
    "sims",
)


@click.command()
@click.option(
    "--method",
    type=click.Choice(sorted(METHODS)),
    help="; ".join(f"{m.name}: {m.summary}" for m in METHODS.values()) + f".  [default: {DEFAULT_METHOD}]",
)
@problem_options
@click.option(
    "--evals",
    type=click.IntRange(min=1),
    help="Budget N_eval: mappings to evaluate (default: 5000 on the small floor, else the study's 10,000; "
    "100,000 for map-elites).",
)
@click.option(
    "--lam",
    type=click.IntRange(min=1),
    help="lambda: mappings per iteration (default: 20 on the small floor, else 100; screened-ea: 10).",
)
@click.option(
    "--sims",
    type=click.IntRange(min=1),
    help="N_e: simulations per mapping (default: 3 on the small floor, else 5).",
)
@click.option(
    "--dims",
    nargs=2,
    type=click.IntRange(min=1),
    help="map-elites: archive cells along AMDW and ACD.  [default: 25 25]",
)
@click.option("--seed", type=click.IntRange(min=0), help="Master seed.  [default: 0]")
@click.option(
    "--from",
    "start_file",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="The mapping in use today (JSON or .npy): the run starts from it and writes work_order.csv, the "
    "changes ordered by their gain (docs/operations.md).",
)
@click.option(
    "--max-changes",
    type=click.IntRange(min=0),
    help="With --from: every candidate stays within this many changed chutes of today's mapping.",
)
@objective_option
@click.option(
    "--work-order-sims",
    default=10,
    show_default=True,
    type=click.IntRange(min=2),
    help="With --from: simulations of each comparison that estimates a change's gain.",
)
@threads_option
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Run folder (default: runs/<kind>-<floor>-<UTC time>).",
)
@click.option(
    "--resume",
    type=click.Path(exists=True, file_okay=False, path_type=Path),
    help="Continue the run in this folder (its configuration is read from the folder).",
)
@scheduler_options
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@json_option
@click.pass_context
def optimize(ctx: click.Context, /, **options: Any) -> None:
    """Optimise a mapping (screened EA, the study's EA or MAP-Elites); print the best and the run folder.

    With no options it runs a small, complete optimisation on the bundled small floor (N = 13, 55 robots,
    T = 1000; the screened EA with the budget of 5000 evaluations x 3 simulations, lambda 10). A progress bar
    on stderr shows the rate and the ETA. --resume DIR continues a run (killed or finished) from its last
    checkpoint. --scheduler ADDRESS evaluates the batches on a Dask cluster.
    """
    with ExitStack() as stack:
        executor = open_executor(stack, options["scheduler"], options["scheduler_timeout"])
        if not options["as_json"]:
            _optimize(ctx, executor)
            return

        with contextlib.redirect_stdout(sys.stderr):  # the run's messages; stdout gets the JSON alone
            result, order = _optimize(ctx, executor)

        fields = _result_fields(result)
        if order is not None:
            fields["work_order"] = [c.row(i) for i, c in enumerate(order, start=1)]
        emit(fields)


def _result_fields(result: Any) -> dict[str, Any]:
    """The result of ``tmo optimize`` as JSON fields (``--json``)."""
    fields: dict[str, Any] = {
        "problem": problem_fields(result.best.problem),
        "run_dir": str(result.run_dir),
        "best_throughput": result.best_throughput,
        "n_evals": result.n_evals,
        "iterations": len(result.history),
    }
    for name in ("timesteps", "archive_size", "coverage"):
        if hasattr(result, name):
            fields[name] = getattr(result, name)
    fields["theta"] = [int(x) for x in result.best.theta]
    return fields


def _optimize(ctx: click.Context, executor: Executor | None) -> tuple[Any, list[Any] | None]:
    """The body of :func:`optimize`, with the options in ``ctx.params``: the result and its work order."""
    p = ctx.params
    if p["max_changes"] is not None and p["start_file"] is None:
        raise click.UsageError("--max-changes counts changes from today's mapping: give it with --from")
    if p["start_file"] is not None:  # the work order at the end needs scipy: say so before the run
        require("scipy", "tmo optimize --from (its work order and change budget)")
    if p["method"] == "map-elites":  # before the run folder is made
        require("ribs", "MAP-Elites (--method map-elites)")
    t0 = time.perf_counter()
    progress = not p["no_progress"]
    if p["resume"] is not None:
        _check_resume_options(ctx)
        given = {
            name: p[name]
            for name in (*RUN_OPTIONS, "seed", "dims")
            if ctx.get_parameter_source(name) == click.core.ParameterSource.COMMANDLINE
        }
        floor = ProblemChoice.of(p).floor
        order_sims = _stored_work_order_sims(ctx)
        result, sims = _resume(p["resume"], given, floor, p["threads"], progress=progress, executor=executor)
    else:
        m, problem, config = _new_run(p)
        sims = config.study_budget(problem.horizon).n_sims
        order_sims = p["work_order_sims"]
        # the work order's simulations change an output of the run: its folder keeps them for --resume
        outputs = {"work_order_sims": order_sims} if p["start_file"] is not None else {}
        with run_outputs(**outputs):
            result = m.run(problem, config, out=p["out"], resume=None, progress=progress, executor=executor)
    _report(result, sims, time.perf_counter() - t0, resumed=p["resume"] is not None)
    return result, _work_order(result, order_sims, p["threads"], progress)


def _stored_work_order_sims(ctx: click.Context) -> int:
    """With --resume: the run's own --work-order-sims (a different one given is refused)."""
    from tmo.runs import RunFolder

    p = ctx.params
    stored = RunFolder.open(p["resume"]).outputs().get("work_order_sims")
    if stored is None:  # a run without --from, or of an earlier tmo: the option as given
        return int(p["work_order_sims"])
    given = ctx.get_parameter_source("work_order_sims") == click.core.ParameterSource.COMMANDLINE
    if given and p["work_order_sims"] != stored:
        raise click.UsageError(
            f"--work-order-sims {p['work_order_sims']} conflicts with the run in {p['resume']} "
            f"(work_order_sims = {stored}); drop --work-order-sims to resume it"
        )
    return int(stored)


def _check_resume_options(ctx: click.Context) -> None:
    """Refuses the options that a run folder fixes, given with --resume."""
    p = ctx.params
    if p["out"] is not None:
        raise click.UsageError("--resume continues the run in its own folder; drop --out")
    for name in ("start_file", "max_changes", "objective"):
        if p[name] is not None:
            flag = "--from" if name == "start_file" else "--" + name.replace("_", "-")
            raise click.UsageError(f"{flag} conflicts with --resume: the run folder fixes it")
    if problem_file_given():
        raise click.UsageError(
            "--problem and --weights conflict with --resume: the run folder fixes the problem"
        )


def _new_run(p: dict[str, Any]) -> tuple[Method, Problem, OptimConfig]:
    """The method, problem and configuration of a new run, from the options (the method's own budgets)."""
    m = named_method(p["method"] if p["method"] is not None else DEFAULT_METHOD)
    choice = ProblemChoice.of(p)
    base = m.small if choice.small else m.study
    budget = StudyBudget(
        p["evals"] if p["evals"] is not None else base.n_evals,
        p["sims"] if p["sims"] is not None else base.n_sims,
        p["lam"] if p["lam"] is not None else base.lam,
    )
    problem = choice.build()
    fields: dict[str, Any] = {"seed": p["seed"] or 0, "n_threads": p["threads"]}
    if p["dims"] is not None:
        if not m.has_field("dims"):
            names = " or ".join(f"--method {x.name}" for x in METHODS.values() if x.has_field("dims"))
            raise click.UsageError(f"--dims is for {names}")
        fields["dims"] = (p["dims"][0], p["dims"][1])
    fields.update(_operations(problem, p))
    config = m.for_budget(problem.horizon, budget, **fields)
    used = config.study_budget(problem.horizon)
    click.echo(f"{problem!r}")
    click.echo(
        f"{m.name}: lambda {used.lam}, {used.n_evals} evaluations, {used.n_sims} simulations each, "
        f"seed {fields['seed']}"
    )
    if p["max_changes"] is not None:
        click.echo(f"change budget: at most {p['max_changes']} chutes changed from {p['start_file']}")
    note = config.budget_note(problem.horizon)
    if note is not None:
        click.echo(note)
    return m, problem, config


def _operations(problem: Problem, p: dict[str, Any]) -> dict[str, Any]:
    """The config fields of --from, --max-changes and --objective."""
    fields: dict[str, Any] = {}
    if checked_objective(problem, p["objective"]) is not None:
        fields["objective"] = p["objective"]
    if p["start_file"] is not None:
        fields["start"] = tuple(int(x) for x in load_current(p["start_file"], problem))
        if p["max_changes"] is not None:
            fields["max_changes"] = p["max_changes"]
    return fields


def _work_order(result: Any, n_sims: int, threads: int | None, progress: bool) -> list[Any] | None:
    """With a start mapping: the work order, estimated, written to the run folder and summarised."""
    from tmo.operations.work_order import work_order, write_work_order
    from tmo.runs import RunFolder

    run = RunFolder.open(result.run_dir).config["config"]
    if run.get("start") is None:
        return None
    current = np.asarray(run["start"], dtype=np.int64)
    click.echo(f"estimating the gain of each change ({n_sims} simulations per comparison)...")
    order = work_order(
        current,
        result.best,
        n_sims=n_sims,
        seed=run["seed"],
        n_threads=threads,
        objective=run.get("objective", "mean"),
        progress=progress,
    )
    path = Path(result.run_dir) / "work_order.csv"
    write_work_order(order, path)
    click.echo(f"work order: {len(order)} changed chutes, written to {path}")
    for step, c in enumerate(order[:10], start=1):
        gain = (
            "forced by the chute rules"
            if c.forced
            else "together with others"
            if c.gain is None
            else f"gain {c.gain:+.4f} [{c.gain_low:+.4f}, {c.gain_high:+.4f}]"
        )
        old, new = c.old_code or c.old, c.new_code or c.new  # a code where the destinations have them
        click.echo(f"  {step:3d}. chute {c.chute} (cell {c.cell}): {old} -> {new}, {gain}")
    if len(order) > 10:
        click.echo(f"  ... {len(order) - 10} more in {path.name}")
    return order


def _report(result: Any, n_sims: int, elapsed: float, *, resumed: bool) -> None:
    screened = hasattr(result, "timesteps")  # a ScreenedResult: its budget is in timesteps
    if screened:
        click.echo(
            f"best throughput {result.best_throughput:.4f} (the incumbent's mean over all its fresh "
            f"simulations; {result.timesteps:,} simulated timesteps spent)"
        )
    else:
        click.echo(
            f"best throughput {result.best_throughput:.4f} (the run's best mean over {n_sims} simulations of "
            "one mapping, as evaluated during the run; not re-evaluated)"
        )
    if hasattr(result, "archive_size"):
        click.echo(f"archive: {result.archive_size} elites, coverage {100 * result.coverage:.1f}%")
    what = "mappings screened" if screened else "evaluations"
    if resumed:
        click.echo(f"the run holds {result.n_evals} {what}; resumed in {elapsed:.1f} s")
    else:
        rate = result.n_evals / elapsed if elapsed > 0 else float("nan")
        unit = "mappings" if screened else "evaluations"
        click.echo(f"{result.n_evals} {what} in {elapsed:.1f} s ({rate:.1f} {unit}/s)")
    click.echo(f"run folder: {result.run_dir}")


def _run_problem(config: dict[str, Any], floor_file: Path | None) -> Problem:
    """Rebuilds a run's problem from its config.json (which records the floor's layout).

    A ``--floor FILE`` given too, read as the command's reading options state, must have the run's layout (a
    check, not a source).
    """
    from tmo.runs import recorded_problem

    problem = recorded_problem(config["problem"])
    if floor_file is not None and read_given_floor(floor_file).layout != problem.floor.layout:
        raise click.UsageError(
            f"{floor_file} is not the run's floor {problem.floor.name!r} (its layout differs)"
        )
    return problem


def _resume(
    path: Path,
    given: dict[str, Any],
    floor_file: Path | None,
    threads: int | None,
    *,
    progress: bool,
    executor: Executor | None,
) -> tuple[Any, int]:
    """Resumes the run in ``path``; options given on the command line must agree with its configuration."""
    import tmo.runs as runs

    config = runs.RunFolder.open(path).config
    problem = _run_problem(config, floor_file)
    run = config["config"]
    m = method_of_run(config["kind"], run)
    stored_config = m.config.from_dict(run)
    budget = stored_config.study_budget(problem.horizon)
    stored: dict[str, Any] = {
        "method": m.name,
        "preset": None,
        "agents": problem.n_agents,
        "horizon": problem.horizon,
        "destinations": problem.n_destinations,
        "evals": budget.n_evals,
        "lam": budget.lam,
        "sims": budget.n_sims,
        "seed": run["seed"],
        "dims": json_tuples(run.get("dims")),
    }
    for name, value in given.items():
        if name in ("setup", "floor", "preset"):
            if name == "floor":
                continue  # checked against the run's layout in _run_problem
            raise click.UsageError(f"--{name} conflicts with --resume: the run folder fixes the problem")
        if name in stored and stored[name] != (tuple(value) if isinstance(value, (list, tuple)) else value):
            raise click.UsageError(
                f"--{name} {value} conflicts with the run in {path} ({name} = {stored[name]}); "
                f"drop --{name} to resume it"
            )
    click.echo(f"resuming {path}: {problem!r}")
    click.echo(
        f"{m.name}: lambda {budget.lam}, {budget.n_evals} evaluations, {budget.n_sims} simulations each"
    )
    if threads is not None:
        stored_config = dataclasses.replace(stored_config, n_threads=threads)  # type: ignore[type-var]
    result = m.run(problem, stored_config, out=None, resume=path, progress=progress, executor=executor)
    return result, budget.n_sims


# --- plot ---------------------------------------------------------------------------------------------------


@click.command()
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder for the pictures (default: RUN_DIR).",
)
@click.option(
    "--floor",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    callback=regular_floor_file,
    help="Check that the run's floor is this file's (the run folder records its layout).",
)
@force_option
def plot(run_dir: Path, out: Path | None, floor: Path | None, force: bool) -> None:
    """Draw a run: progress.png, best_mapping.png and, for MAP-Elites, archive.png.

    The pictures of the run folder are replaced; in another --out folder, an existing picture only with
    --force.
    """
    import tmo.runs as runs

    config = runs.RunFolder.open(run_dir).config
    _run_problem(config, floor)  # a --floor given must be the run's
    best = run_dir / "best.json"
    if not best.is_file():
        raise click.UsageError(f"{run_dir} has no best.json yet: has the run finished an iteration?")
    out = out if out is not None else run_dir
    names = ["progress.png", "best_mapping.png"]
    names += ["archive.png"] if (run_dir / "archive.csv").is_file() else []
    in_run = out.is_dir() and os.path.samefile(out, run_dir)
    check_outputs([("--out", out / name) for name in names], force=force, own=lambda _path: in_run)
    plt, plots = matplotlib_and_plots()
    written = []
    ax = plots.plot_progress(run_dir)
    save_figure(plt, ax, out / "progress.png")
    written.append(out / "progress.png")
    ax = plots.plot_best(run_dir)
    save_figure(plt, ax, out / "best_mapping.png")
    written.append(out / "best_mapping.png")
    if (run_dir / "archive.csv").is_file():
        ax = plots.plot_archive(run_dir)
        save_figure(plt, ax, out / "archive.png")
        written.append(out / "archive.png")
    for p in written:
        click.echo(f"wrote {p}")
