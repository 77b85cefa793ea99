"""The ``tmo optimize`` and ``tmo plot`` commands: optimisation runs and their pictures."""

from __future__ import annotations

import contextlib
import sys
import time
from concurrent.futures import Executor
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import click
import numpy as np

from tmo._core import Problem, load_floor
from tmo.cli.common import (
    DEFAULT_METHOD,
    DEMO_EVALS,
    DEMO_LAM,
    DEMO_SIMS,
    METHODS,
    STUDY,
    ProblemChoice,
    checked_objective,
    load_current,
    matplotlib_and_plots,
    objective_option,
    open_executor,
    problem_file_given,
    problem_options,
    save_figure,
    scheduler_options,
    threads_option,
)
from tmo.cli.jsonout import emit, json_option, problem_fields
from tmo.floors import bundled_floors
from tmo.mapping import Mapping
from tmo.optim.config import json_tuples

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
    type=click.Choice(METHODS),
    help="ea: the (1+lambda) EA from sampled mappings; ea-greedy: with the greedy mappings in its initial "
    "population; map-elites: MAP-Elites over (AMDW, ACD); screened-ea: tmo's screened EA "
    "(docs/optimisers.md) with the timestep budget of the EA at --evals.  [default: screened-ea]",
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
    method, choice = p["method"], ProblemChoice.of(p)
    evals, lam, sims, dims, seed, threads = (
        p["evals"],
        p["lam"],
        p["sims"],
        p["dims"],
        p["seed"],
        p["threads"],
    )
    out, resume, no_progress = p["out"], p["resume"], p["no_progress"]
    if p["max_changes"] is not None and p["start_file"] is None:
        raise click.UsageError("--max-changes counts changes from today's mapping: give it with --from")
    t0 = time.perf_counter()
    if resume is not None:
        if out is not None:
            raise click.UsageError("--resume continues the run in its own folder; drop --out")
        for name in ("start_file", "max_changes", "objective"):
            if p[name] is not None:
                flag = "--from" if name == "start_file" else "--" + name.replace("_", "-")
                raise click.UsageError(f"{flag} conflicts with --resume: the run folder fixes it")
        if problem_file_given():
            raise click.UsageError(
                "--problem and --weights conflict with --resume: the run folder fixes the problem"
            )
        given = {
            name: ctx.params[name]
            for name in (*RUN_OPTIONS, "seed", "dims")
            if ctx.get_parameter_source(name) == click.core.ParameterSource.COMMANDLINE
        }
        result, sims = _resume(
            resume, given, choice.floor, threads, progress=not no_progress, executor=executor
        )
    else:
        small = choice.small
        method = method if method is not None else DEFAULT_METHOD
        study_lam, study_evals, study_sims = STUDY[method]
        if lam is None:  # the screened EA keeps its own lambda on the small floor too
            lam = DEMO_LAM if small and method != "screened-ea" else study_lam
        evals = evals if evals is not None else (DEMO_EVALS if small else study_evals)
        sims = sims if sims is not None else (DEMO_SIMS if small else study_sims)
        problem = choice.build()
        if method != "map-elites" and dims is not None:
            raise click.UsageError("--dims is for --method map-elites")
        operations = _operations(problem, p)
        click.echo(f"{problem!r}")
        click.echo(f"{method}: lambda {lam}, {evals} evaluations, {sims} simulations each, seed {seed or 0}")
        if p["max_changes"] is not None:
            click.echo(f"change budget: at most {p['max_changes']} chutes changed from {p['start_file']}")
        params: dict[str, Any] = {"lam": lam, "n_evals": evals, "n_sims": sims, "seed": seed or 0}
        params["n_threads"] = threads
        if method == "screened-ea":
            params["budget"] = params.pop("n_evals") * sims * problem.horizon
            click.echo(f"screened-ea budget: {params['budget']:,} simulated timesteps (the EA's at {evals})")
        elif method == "map-elites":
            if dims is not None:
                params["dims"] = (dims[0], dims[1])
        else:
            params["greedy_init"] = method == "ea-greedy"
        params.update(operations)
        result = _run(
            problem,
            method,
            params,
            out=out,
            resume=None,
            progress=not no_progress,
            executor=executor,
        )
    _report(result, sims, time.perf_counter() - t0, resumed=resume is not None)
    return result, _work_order(result, p["work_order_sims"], threads, not no_progress)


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
    from tmo.optim.folder import RunFolder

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
        click.echo(f"  {step:3d}. chute {c.chute} (cell {c.cell}): {c.old} -> {c.new}, {gain}")
    if len(order) > 10:
        click.echo(f"  ... {len(order) - 10} more in {path.name}")
    return order


def _run(
    problem: Problem,
    method: str,
    params: dict[str, Any],
    *,
    out: Path | None,
    resume: Path | None,
    progress: bool,
    executor: Executor | None,
) -> Any:
    """Runs (or resumes) the optimiser with config fields ``params``; returns its OptimResult or QDResult."""
    from tmo.optim import method as optimiser

    config_cls, run = optimiser("ea" if method == "ea-greedy" else method).load()
    return run(problem, config_cls(**params), out=out, resume=resume, progress=progress, executor=executor)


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

    A ``--floor FILE`` given too must have the run's layout (a check, not a source).
    """
    from tmo.optim.folder import problem_from_description

    problem = problem_from_description(config["problem"])
    if floor_file is not None and load_floor(floor_file).layout != problem.floor.layout:
        raise click.UsageError(
            f"{floor_file} is not the run's floor {problem.floor.name!r} (its layout differs)"
        )
    if "layout" not in config["problem"] and problem.floor.name not in bundled_floors():
        raise click.UsageError(f"the run's floor {problem.floor.name!r} is not recorded in its folder")
    return problem


def _method_of(config: dict[str, Any]) -> str:
    if config["kind"] in ("map-elites", "screened-ea"):
        return str(config["kind"])
    return "ea-greedy" if config["config"].get("greedy_init") else "ea"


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
    from tmo.optim import folder as runs

    config = runs.RunFolder.open(path).config
    problem = _run_problem(config, floor_file)
    run = config["config"]
    method = _method_of(config)
    stored: dict[str, Any] = {
        "method": method,
        "preset": None,
        "agents": problem.n_agents,
        "horizon": problem.horizon,
        "destinations": problem.n_destinations,
        "evals": run["n_evals"] if "n_evals" in run else run["budget"] // (run["n_sims"] * problem.horizon),
        "lam": run["lam"],
        "sims": run["n_sims"],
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
        f"{method}: lambda {run['lam']}, {stored['evals']} evaluations, {run['n_sims']} simulations each"
    )
    params = {key: json_tuples(value) for key, value in run.items()}
    if threads is not None:
        params["n_threads"] = threads
    result = _run(problem, method, params, out=None, resume=path, progress=progress, executor=executor)
    return result, int(run["n_sims"])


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
    help="Check that the run's floor is this file's (the run folder records its layout).",
)
def plot(run_dir: Path, out: Path | None, floor: Path | None) -> None:
    """Draw a run: progress.png, best_mapping.png and, for MAP-Elites, archive.png."""
    from tmo.optim import folder as runs

    config = runs.RunFolder.open(run_dir).config
    problem = _run_problem(config, floor)
    best = run_dir / "best.json"
    if not best.is_file():
        raise click.UsageError(f"{run_dir} has no best.json yet: has the run finished an iteration?")
    out = out if out is not None else run_dir
    plt, plots = matplotlib_and_plots()
    written = []
    ax = plots.plot_progress(run_dir)
    save_figure(plt, ax, out / "progress.png")
    written.append(out / "progress.png")
    ax = plots.plot_mapping(Mapping.load(best, problem))
    save_figure(plt, ax, out / "best_mapping.png")
    written.append(out / "best_mapping.png")
    if (run_dir / "archive.csv").is_file():
        ax = plots.plot_archive(run_dir)
        save_figure(plt, ax, out / "archive.png")
        written.append(out / "archive.png")
    for p in written:
        click.echo(f"wrote {p}")
