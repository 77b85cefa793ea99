"""The ``tmo`` command line: floors, evaluation, greedy mappings, repair, optimisation runs, pictures.

Every command that needs a problem takes the same options: ``--setup K`` (a study setup) or ``--floor FILE``
(a floor file), or neither for the bundled small floor, plus ``--destinations``, ``--agents``, ``--horizon``
and ``--preset``. See ``docs/cli.md`` for every command with examples. This module holds the group and the
floor, evaluation, greedy and repair commands; ``tmo.cli.optimize`` holds ``optimize`` and ``plot``, and
``tmo.cli.common`` the options and helpers they share.
"""

from __future__ import annotations

import json
from pathlib import Path

import click
import numpy as np
import numpy.typing as npt

from tmo._core import Floor, Problem, load_floor
from tmo.cli.common import (
    GREEDY,
    ProblemChoice,
    checked_objective,
    floor_named,
    matplotlib_and_plots,
    objective_option,
    print_evaluation,
    problem_options,
    require_plots,
    run_command,
    save_figure,
    seed_option,
    sims_option,
    threads_option,
    timed_evaluation,
)
from tmo.cli.compare import compare
from tmo.cli.jsonout import emit, evaluation, json_option, problem_fields
from tmo.cli.optimize import optimize, plot
from tmo.cli.outputs import check_outputs, force_option
from tmo.cli.replay import replay
from tmo.cli.study import study
from tmo.cli.today import chute_name, load_mapping, repair_changes, warn_over_bounds
from tmo.cli.tradeoff import tradeoff
from tmo.errors import TmoError
from tmo.extras import require
from tmo.floors import (
    OBSTACLES_NEXT_TO_ENDPOINTS,
    READINGS,
    WORKSTATION_LETTERS,
    bundled_floors,
    chute_table,
    floor_counts,
    write_maps,
)
from tmo.mapping import DEFAULT_DELTA, Mapping, cluster, is_valid, min_dist, random_valid, repair, sampled
from tmo.mapping.core import destination_entries
from tmo.problem.codes import destination_label, destination_name
from tmo.textfile import check_regular_file


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="tmo")
def cli() -> None:
    """tmo: simulate robotic sortation floors and optimise destination-to-chute mappings."""


# --- floors -------------------------------------------------------------------------------------------------


@cli.command()
@click.option(
    "--write", "write", type=click.Path(path_type=Path), help="Write every bundled floor as JSON here."
)
@click.option("--show", "show", metavar="NAME", help="Print the layout of this floor (bundled name or file).")
@click.option("--plot", "plot", metavar="NAME", help="Draw this floor (bundled name or file) to --out.")
@click.option(
    "--out", type=click.Path(dir_okay=False, path_type=Path), help="Picture file for --plot (.png)."
)
@click.option(
    "--bare",
    is_flag=True,
    help="--plot: the floor only (default: a study floor with its setup's min-dist mapping).",
)
@click.option(
    "--chutes",
    is_flag=True,
    help="--show: also the chute table (index, cell id, row, column, nearest workstation).",
)
@click.option(
    "--map-reading",
    type=click.Choice(READINGS),
    default="tmo",
    show_default=True,
    help="How a floor file's letters are read, as --floor's elsewhere: tmo or lorr (the Start-Kit's and "
    "PlanViz's letters; give --chute-list).",
)
@click.option(
    "--chute-list",
    metavar="FILE|" + OBSTACLES_NEXT_TO_ENDPOINTS,
    help="With --map-reading lorr: the chutes, a CSV 'cell' or 'row,column' (one chute a row), or "
    f"{OBSTACLES_NEXT_TO_ENDPOINTS} (the --chutes of the other commands).",
)
@click.option(
    "--workstation-letter",
    type=click.Choice(WORKSTATION_LETTERS),
    help="With --map-reading lorr: the letter of the workstations, S (default) or E.",
)
@force_option
@json_option
def floors(
    write: Path | None,
    show: str | None,
    plot: str | None,
    out: Path | None,
    bare: bool = False,
    chutes: bool = False,
    map_reading: str = "tmo",
    chute_list: str | None = None,
    workstation_letter: str | None = None,
    force: bool = False,
    as_json: bool = False,
) -> None:
    """List the bundled floors (or write them, or show or draw one).

    --show NAME prints the floor's counts (cells, chutes, endpoints, workstations, free cells, obstacles) and
    its letters; with --chutes, one row per chute: its index (its position in a mapping), its cell id
    (row * columns + column), row, column and the fewest moves from a workstation to one of its endpoints.
    A floor file in the Start-Kit's or PlanViz's letters is read with --map-reading lorr and --chute-list
    (--chutes is taken here by the chute table); the letters shown are then tmo's.
    --write replaces the floor files it wrote before (a bundled floor's name holding that floor's name); any
    other existing file only with --force.
    """
    if sum(x is not None for x in (write, show, plot)) > 1:
        raise click.UsageError("give at most one of --write, --show, --plot")
    if out is not None and plot is None:
        raise click.UsageError("--out goes with --plot NAME")
    if (chutes or as_json) and show is None:
        raise click.UsageError("--chutes and --json go with --show NAME")
    if map_reading != "lorr" and (chute_list is not None or workstation_letter is not None):
        raise click.UsageError("--chute-list and --workstation-letter go with --map-reading lorr")
    if map_reading == "lorr" and chute_list is None:
        raise click.UsageError(
            "--map-reading lorr needs the chutes: --chute-list FILE (a CSV 'cell' or 'row,column') or "
            f"--chute-list {OBSTACLES_NEXT_TO_ENDPOINTS} (the Start-Kit's letters mark no chute)"
        )
    if (map_reading != "tmo" or chute_list is not None) and show is None and plot is None:
        raise click.UsageError("--map-reading and --chute-list go with --show FILE or --plot FILE")
    bundled = bundled_floors()
    if write is not None:
        check_outputs([("--write", write / f"{name}.json") for name in bundled], force=force, own=_floor_file)
        for p in write_maps(write):
            click.echo(f"wrote {p}")
        return
    if show is not None:
        fl = floor_named(show, reading=map_reading, chutes=chute_list, workstation_letter=workstation_letter)
        _show_floor(fl, chutes=chutes, as_json=as_json)
        return
    if plot is not None:
        if out is None:
            raise click.UsageError("--plot needs --out FILE.png")
        check_outputs([("--out", out)], force=force)
        require_plots("tmo floors --plot")
        fl = floor_named(plot, reading=map_reading, chutes=chute_list, workstation_letter=workstation_letter)
        _plot_floor(fl, out, bare=bare)
        click.echo(f"wrote {out}")
        return
    for name, f in bundled.items():
        click.echo(
            f"{name:30s} {f.rows}x{f.cols}  chutes {f.n_chutes:4d}  workstations {len(f.workstations):3d}"
        )


def _floor_file(path: Path) -> bool:
    """Whether ``path`` holds a floor named after its file, as ``tmo floors --write`` writes them."""
    try:
        check_regular_file(path, "floor")
        return load_floor(path).name == path.stem
    except TmoError:
        return False


def _show_floor(fl: Floor, *, chutes: bool, as_json: bool) -> None:
    """``tmo floors --show``: the counts and the letters, and with ``chutes`` the chute table."""
    counts = floor_counts(fl)
    table = chute_table(fl) if chutes else None
    if as_json:
        emit(counts | {"layout": fl.layout} | ({"chute_table": table} if table is not None else {}))
        return
    c = counts
    click.echo(f"{c['name']}: {c['rows']} x {c['cols']} = {c['cells']} cells")
    click.echo(
        f"chutes {c['chutes']}, endpoints {c['endpoints']}, workstations {c['workstations']}, "
        f"free cells {c['free_cells']}, obstacles {c['obstacles']} ({c['traversable']} cells robots may use)"
    )
    click.echo("\n".join(fl.layout))
    if table is None:
        return
    click.echo(f"{'chute':>6} {'cell':>7} {'row':>5} {'column':>6}  nearest workstation (moves)")
    for r in table:
        near = "unreachable" if r["nearest_workstation"] is None else str(r["nearest_workstation"])
        click.echo(f"{r['chute']:>6} {r['cell']:>7} {r['row']:>5} {r['col']:>6}  {near}")


def _setup_of(fl: Floor) -> int | None:
    """The study setup whose floor ``fl`` is (same layout), if any."""
    for k in (1, 2, 3, 4):
        if Floor.study(k).layout == fl.layout:
            return k
    return None


def _plot_floor(fl: Floor, out: Path, *, bare: bool = False) -> None:
    """Draws a floor bare, or a study floor with its setup's min-dist mapping (the setup's N)."""
    plt, plots = matplotlib_and_plots()
    k = None if bare else _setup_of(fl)
    if k is None:
        ax = plots.plot_floor(fl)
        ax.set_title(f"{fl.name}: {fl.n_chutes} chutes, {len(fl.workstations)} workstations")
    else:
        problem = Problem.setup(k)
        ax = plots.plot_mapping(min_dist(problem))
        ax.set_title(f"{fl.name}: setup {k}'s min-dist mapping, N = {problem.n_destinations}")
    save_figure(plt, ax, out)


# --- evaluate, greedy, repair -------------------------------------------------------------------------------


@cli.command()
@click.argument("mapping", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@problem_options
@sims_option()
@seed_option
@threads_option
@click.option(
    "--check-plan", is_flag=True, help="Check every step with the plan validator (slower; for debugging)."
)
@objective_option
@json_option
def evaluate(
    mapping: Path | None,
    choice: ProblemChoice,
    sims: int,
    seed: int,
    threads: int | None,
    check_plan: bool,
    objective: str | None,
    as_json: bool = False,
) -> None:
    """Simulate MAPPING (JSON or .npy; default: a random valid mapping) and print its throughput.

    Prints the mean ± standard error of throughput and recirculation rate over --sims simulations; with
    volume scenarios, the objective over them (--objective) and each scenario's mean throughput.
    """
    problem = choice.build()
    objective = checked_objective(problem, objective) or "mean"
    m = load_mapping(mapping, problem) if mapping is not None else random_valid(problem, seed=seed)
    what = str(mapping) if mapping is not None else f"a random valid mapping (seed {seed})"
    if not as_json:
        click.echo(f"{problem!r}\nevaluating {what} with {sims} simulations ...")
    warn_over_bounds(m, what)
    res, seconds = timed_evaluation(m, sims, seed, threads, check_plan, objective)
    if as_json:
        emit({"problem": problem_fields(problem), "mapping": what} | evaluation(res, seconds))
    else:
        print_evaluation(res, seconds)


@cli.command()
@click.option(
    "--method", default="min-dist", show_default=True, type=click.Choice(GREEDY), help="Which mapping."
)
@problem_options
@click.option(
    "--out",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Mapping file to write (.npy: an array; else the study's JSON).",
)
@click.option("--no-eval", is_flag=True, help="Only write the mapping; do not simulate it.")
@sims_option()
@seed_option
@threads_option
@force_option
@json_option
def greedy(
    method: str,
    choice: ProblemChoice,
    out: Path,
    no_eval: bool,
    sims: int,
    seed: int,
    threads: int | None,
    force: bool = False,
    as_json: bool = False,
) -> None:
    """Write a greedy (min-dist, cluster) or sampled mapping to --out and print its evaluation.

    --seed seeds both the sampled mapping's draws and the evaluation.
    """
    check_outputs([("--out", out)], force=force)
    problem = choice.build()
    if method == "min-dist":
        m = min_dist(problem)
    elif method == "cluster":
        m = cluster(problem)
    else:
        m = sampled(problem, seed=seed)
    m.save(out)
    if as_json:
        payload: dict[str, object] = {"problem": problem_fields(problem), "method": method, "out": str(out)}
        payload["theta"] = [int(x) for x in m.theta]
        emit(payload if no_eval else payload | evaluation(*timed_evaluation(m, sims, seed, threads)))
        return
    click.echo(f"{problem!r}\nwrote the {method} mapping to {out}")
    if not no_eval:
        print_evaluation(*timed_evaluation(m, sims, seed, threads))


def _load_theta(path: Path, problem: Problem) -> npt.NDArray[np.int64]:
    """Reads a mapping file without checking validity (repair's input may be invalid)."""
    if path.suffix == ".npy":
        try:
            arr = np.load(path)
        except (OSError, ValueError) as e:
            raise click.BadParameter(f"cannot read {path} as a .npy array: {e}", param_hint="MAPPING") from e
        if arr.ndim != 1 or arr.shape[0] != problem.n_chutes or not np.issubdtype(arr.dtype, np.integer):
            raise click.BadParameter(
                f"{path} holds a {arr.dtype} array of shape {arr.shape}; "
                f"expected {problem.n_chutes} integer destinations",
                param_hint="MAPPING",
            )
        return np.asarray(arr, dtype=np.int64)
    try:
        data = json.loads(path.read_bytes().decode("utf-8-sig"))
    except (OSError, ValueError) as e:
        raise click.BadParameter(f"cannot read {path} as a JSON mapping: {e}", param_hint="MAPPING") from e
    if not isinstance(data, dict):
        raise click.BadParameter(
            f'{path}: a JSON mapping is an object {{"<destination>": [chute cell ids]}}', param_hint="MAPPING"
        )
    fl = problem.floor
    theta = np.full(fl.n_chutes, -1, dtype=np.int64)
    try:
        entries = destination_entries(data, problem)
    except ValueError as e:  # a MappingError: a key that names no destination of the problem
        raise click.BadParameter(f"{path}: {e}", param_hint="MAPPING") from None
    for dest, key, cells in entries:
        if not isinstance(cells, list):
            raise click.BadParameter(f"{path}: entry {key!r} is not a list of cell ids", param_hint="MAPPING")
        for cell in cells:
            ok = isinstance(cell, int) and not isinstance(cell, bool) and 0 <= cell < 2**63
            idx = fl.chute_index(int(cell)) if ok else None
            if idx is None:
                raise click.BadParameter(
                    f"{path}: cell {cell!r} (destination {key}) is not a chute of floor {fl.name}",
                    param_hint="MAPPING",
                )
            if theta[idx] >= 0:
                twice = " and ".join(destination_name(problem, int(d)) for d in (theta[idx], dest))
                raise click.BadParameter(
                    f"{path}: chute cell {cell} is listed for destinations {twice}", param_hint="MAPPING"
                )
            theta[idx] = dest
    if (theta < 0).any():
        raise click.BadParameter(
            f"{path}: {int((theta < 0).sum())} chute(s) have no destination", param_hint="MAPPING"
        )
    return theta


@cli.command("repair")
@click.argument("mapping", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@problem_options
@click.option(
    "--method",
    default="flow",
    show_default=True,
    type=click.Choice(["flow", "milp"]),
    help="flow: exact min-cost flow (Rust); milp: PuLP + CBC reference.",
)
@click.option(
    "--delta",
    default=DEFAULT_DELTA,
    show_default=True,
    type=click.FloatRange(min=1.0),
    help="Slack of the volume bounds U_j.",
)
@click.option(
    "--out", required=True, type=click.Path(dir_okay=False, path_type=Path), help="Repaired mapping file."
)
@force_option
@json_option
def repair_cmd(
    mapping: Path,
    choice: ProblemChoice,
    method: str,
    delta: float,
    out: Path,
    force: bool = False,
    as_json: bool = False,
) -> None:
    """Repair MAPPING (JSON or .npy, possibly invalid) to the nearest valid mapping; write it to --out."""
    check_outputs([("--out", out)], force=force)
    if method == "milp":
        require("pulp", "the MILP repair (--method milp)")
    problem = choice.build()
    theta = _load_theta(mapping, problem)
    was_valid = is_valid(theta, problem, delta=delta)
    fixed = repair(theta, problem, method="milp" if method == "milp" else "flow", delta=delta)
    assert isinstance(fixed, Mapping)
    fixed.save(out)
    changes = repair_changes(theta, fixed.theta, problem, delta)
    state = "valid" if was_valid else "invalid"
    if as_json:
        emit({"problem": problem_fields(problem), "mapping": str(mapping), "was_valid": was_valid,
              "method": method, "delta": delta, "changed": len(changes), "changes": changes, "out": str(out),
              "theta": [int(x) for x in fixed.theta]})  # fmt: skip
        return
    how = "exact repair keeping the chute rules" if problem.disabled or problem.pinned else f"{method} repair"
    click.echo(f"{mapping} was {state}: {len(changes)} of {problem.n_chutes} chutes changed ({how})")
    for c in changes:
        to = "no destination (out of service)" if c["to"] < 0 else destination_label(problem, c["to"])
        click.echo(
            f"  {chute_name(problem.floor, c['chute'])}: {destination_label(problem, c['from'])} -> {to}: "
            f"{c['reason']}"
        )
    click.echo(f"wrote {out}")


cli.add_command(compare)
cli.add_command(optimize)
cli.add_command(plot)
cli.add_command(study)
cli.add_command(replay)
cli.add_command(tradeoff)


def main() -> None:
    """Entry point of the ``tmo`` command: turns tmo errors into a one-line message and exit status 2."""
    run_command(cli)


if __name__ == "__main__":
    main()
