"""The ``tmo`` command line: floors, evaluation, greedy mappings, repair, optimisation runs, pictures.

Every command that needs a problem takes the same options: ``--setup K`` (a study setup) or ``--floor FILE``
(a floor file), or neither for the bundled small floor, plus ``--destinations``, ``--agents``, ``--horizon``
and ``--preset``. See ``docs/cli.md`` for every command with examples.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import click
import numpy as np
import numpy.typing as npt

from tmo import maps
from tmo._core import Floor, Problem, SimConfig, load_floor
from tmo.errors import TmoError
from tmo.evaluate import evaluate_batch
from tmo.mapping import DEFAULT_DELTA, Mapping, cluster, is_valid, min_dist, random_valid, repair, sampled

__all__ = ["main"]

F = TypeVar("F", bound=Callable[..., Any])

#: The demo optimisation that plain ``tmo optimize`` runs on the bundled small floor.
DEMO_LAM, DEMO_EVALS, DEMO_SIMS = 20, 5000, 3
#: The study's optimiser budgets (SPEC section 7), used with ``--setup`` or ``--floor`` unless given.
STUDY = {"ea": (100, 10_000, 5), "ea-greedy": (100, 10_000, 5), "map-elites": (100, 100_000, 5)}
METHODS = ("ea", "ea-greedy", "map-elites")
GREEDY = ("min-dist", "cluster", "sampled")


# --- problems -----------------------------------------------------------------------------------------------


def _problem(
    setup: int | None,
    floor: Path | None,
    preset: str,
    agents: int | None,
    horizon: int | None,
    destinations: int | None,
) -> Problem:
    """Builds the problem selected by the common options."""
    if setup is not None and floor is not None:
        raise click.UsageError("give --setup or --floor, not both")
    if floor is not None:
        fl = load_floor(floor)
    elif setup is not None:
        if destinations is not None:
            raise click.UsageError(
                "--destinations is fixed by --setup; use it with --floor or the small floor"
            )
        prob = Problem.setup(setup, preset)
        return prob.replace(n_agents=agents, horizon=horizon)
    else:
        fl = Floor.small()
    n_dest = destinations if destinations is not None else max(2, fl.n_chutes // 3)
    n_agents = agents if agents is not None else max(1, fl.n_traversable // 6)
    return Problem(
        fl, n_dest, n_agents, horizon if horizon is not None else 1000, config=SimConfig.preset(preset)
    )


def problem_options(f: F) -> F:
    """The options that select a problem (see :func:`_problem`)."""
    options = [
        click.option(
            "--setup",
            type=click.IntRange(1, 4),
            help="A study setup (1-4); default: the small bundled floor.",
        ),
        click.option(
            "--floor", type=click.Path(exists=True, dir_okay=False, path_type=Path), help="A floor file."
        ),
        click.option("--preset", default="paper", type=click.Choice(SimConfig.presets()), show_default=True),
        click.option(
            "--agents",
            type=click.IntRange(min=1),
            help="Robots (default: the setup's, or 1/6 of free cells).",
        ),
        click.option(
            "--horizon", type=click.IntRange(min=1), help="Timesteps (default: 5000 for setups, else 1000)."
        ),
        click.option(
            "--destinations",
            type=click.IntRange(min=2),
            help="N incl. recirculation (default for floors: a third of the chutes; setups fix it).",
        ),
    ]
    for option in reversed(options):
        f = option(f)
    return f


def _floor_named(name: str) -> Floor:
    """A bundled floor by name, or a floor file."""
    bundled = maps.bundled_floors()
    if name in bundled:
        return bundled[name]
    if Path(name).is_file():
        return load_floor(name)
    raise click.BadParameter(
        f"unknown floor {name!r}; choose one of {', '.join(bundled)} or give a floor file"
    )


def _evaluate_and_print(
    m: Mapping, sims: int, seed: int, threads: int | None, check_plan: bool = False
) -> None:
    t0 = time.perf_counter()
    res = evaluate_batch([m], n_sims=sims, seed=seed, n_threads=threads, check_plan=check_plan)
    dt = time.perf_counter() - t0
    click.echo(res.summary())
    click.echo(f"{sims} simulations in {dt:.2f} s ({dt / sims:.3f} s each)")


def _sims_option(default: int = 5) -> Callable[[F], F]:
    return click.option(
        "--sims", default=default, show_default=True, type=click.IntRange(min=1), help="Simulations."
    )


seed_option = click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Master seed."
)
threads_option = click.option(
    "--threads", type=click.IntRange(min=1), help="Worker threads (default: all cores)."
)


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
def floors(write: Path | None, show: str | None, plot: str | None, out: Path | None) -> None:
    """List the bundled floors (or write them, or show or draw one)."""
    if sum(x is not None for x in (write, show, plot)) > 1:
        raise click.UsageError("give at most one of --write, --show, --plot")
    if out is not None and plot is None:
        raise click.UsageError("--out goes with --plot NAME")
    bundled = maps.bundled_floors()
    if write is not None:
        for p in maps.write_maps(write):
            click.echo(f"wrote {p}")
        return
    if show is not None:
        fl = _floor_named(show)
        click.echo("\n".join(fl.layout))
        return
    if plot is not None:
        if out is None:
            raise click.UsageError("--plot needs --out FILE.png")
        fl = _floor_named(plot)
        _plot_floor(fl, out)
        click.echo(f"wrote {out}")
        return
    for name, f in bundled.items():
        click.echo(
            f"{name:30s} {f.rows}x{f.cols}  chutes {f.n_chutes:4d}  workstations {len(f.workstations):3d}"
        )


def _plot_floor(fl: Floor, out: Path) -> None:
    """Draws a floor with the min-dist mapping of its default problem (N = a third of the chutes)."""
    plt, plots = _matplotlib()
    problem = Problem(fl, max(2, fl.n_chutes // 3), 1, 1)
    ax = plots.plot_mapping(min_dist(problem))
    ax.set_title(f"{fl.name}: min-dist mapping, N = {problem.n_destinations}")
    _save(plt, ax, out)


def _matplotlib() -> tuple[Any, Any]:
    """Pyplot on the Agg backend (no display) and tmo.plots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tmo import plots

    return plt, plots


def _save(plt: Any, ax: Any, out: Path) -> None:
    fig = ax.get_figure()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)


# --- evaluate, greedy, repair -------------------------------------------------------------------------------


@cli.command()
@click.argument("mapping", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@problem_options
@_sims_option()
@seed_option
@threads_option
@click.option(
    "--check-plan", is_flag=True, help="Check every step with the plan validator (slower; for debugging)."
)
def evaluate(
    mapping: Path | None,
    setup: int | None,
    floor: Path | None,
    preset: str,
    agents: int | None,
    horizon: int | None,
    destinations: int | None,
    sims: int,
    seed: int,
    threads: int | None,
    check_plan: bool,
) -> None:
    """Simulate MAPPING (JSON or .npy; default: a random valid mapping) and print its throughput.

    Prints the mean ± standard error of throughput and recirculation rate over --sims simulations.
    """
    problem = _problem(setup, floor, preset, agents, horizon, destinations)
    m = Mapping.load(mapping, problem) if mapping is not None else random_valid(problem, seed=seed)
    what = str(mapping) if mapping is not None else f"a random valid mapping (seed {seed})"
    click.echo(f"{problem!r}\nevaluating {what} with {sims} simulations ...")
    _evaluate_and_print(m, sims, seed, threads, check_plan)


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
@_sims_option()
@seed_option
@threads_option
def greedy(
    method: str,
    setup: int | None,
    floor: Path | None,
    preset: str,
    agents: int | None,
    horizon: int | None,
    destinations: int | None,
    out: Path,
    no_eval: bool,
    sims: int,
    seed: int,
    threads: int | None,
) -> None:
    """Write a greedy (min-dist, cluster) or sampled mapping to --out and print its evaluation.

    --seed seeds both the sampled mapping's draws and the evaluation.
    """
    problem = _problem(setup, floor, preset, agents, horizon, destinations)
    if method == "min-dist":
        m = min_dist(problem)
    elif method == "cluster":
        m = cluster(problem)
    else:
        m = sampled(problem, seed=seed)
    m.save(out)
    click.echo(f"{problem!r}\nwrote the {method} mapping to {out}")
    if not no_eval:
        _evaluate_and_print(m, sims, seed, threads)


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
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise click.BadParameter(f"cannot read {path} as a JSON mapping: {e}", param_hint="MAPPING") from e
    if not isinstance(data, dict):
        raise click.BadParameter(
            f'{path}: a JSON mapping is an object {{"<destination>": [chute cell ids]}}', param_hint="MAPPING"
        )
    fl = problem.floor
    theta = np.full(fl.n_chutes, -1, dtype=np.int64)
    for key, cells in data.items():
        try:
            dest = int(key)
        except ValueError:
            raise click.BadParameter(
                f"{path}: key {key!r} is not a destination index", param_hint="MAPPING"
            ) from None
        if not isinstance(cells, list):
            raise click.BadParameter(f"{path}: entry {key!r} is not a list of cell ids", param_hint="MAPPING")
        for cell in cells:
            idx = fl.chute_index(int(cell)) if isinstance(cell, int) and 0 <= cell < 2**63 else None
            if idx is None:
                raise click.BadParameter(
                    f"{path}: cell {cell!r} (destination {key}) is not a chute of floor {fl.name}",
                    param_hint="MAPPING",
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
def repair_cmd(
    mapping: Path,
    setup: int | None,
    floor: Path | None,
    preset: str,
    agents: int | None,
    horizon: int | None,
    destinations: int | None,
    method: str,
    delta: float,
    out: Path,
) -> None:
    """Repair MAPPING (JSON or .npy, possibly invalid) to the nearest valid mapping; write it to --out."""
    problem = _problem(setup, floor, preset, agents, horizon, destinations)
    theta = _load_theta(mapping, problem)
    was_valid = is_valid(theta, problem, delta=delta)
    fixed = repair(theta, problem, method="milp" if method == "milp" else "flow", delta=delta)
    assert isinstance(fixed, Mapping)
    fixed.save(out)
    changed = int((fixed.theta != theta).sum())
    state = "valid" if was_valid else "invalid"
    click.echo(f"{mapping} was {state}: {changed} of {problem.n_chutes} chutes changed ({method} repair)")
    click.echo(f"wrote {out}")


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


@cli.command()
@click.option(
    "--method",
    type=click.Choice(METHODS),
    help="ea: the (1+lambda) EA from sampled mappings; ea-greedy: with the greedy mappings in its initial "
    "population; map-elites: MAP-Elites over (AMDW, ACD).  [default: ea-greedy]",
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
    help="lambda: mappings per iteration (default: 20 on the small floor, else 100).",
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
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.pass_context
def optimize(
    ctx: click.Context,
    method: str | None,
    setup: int | None,
    floor: Path | None,
    preset: str,
    agents: int | None,
    horizon: int | None,
    destinations: int | None,
    evals: int | None,
    lam: int | None,
    sims: int | None,
    dims: tuple[int, int] | None,
    seed: int | None,
    threads: int | None,
    out: Path | None,
    resume: Path | None,
    no_progress: bool,
) -> None:
    """Optimise a mapping with the EA or MAP-Elites; print the best throughput and the run folder.

    With no options it runs a small, complete optimisation on the bundled small floor (N = 13, 55 robots,
    T = 1000; ea-greedy, lambda 20, 5000 evaluations, 3 simulations each). A progress bar on stderr shows
    evaluations/s and the ETA. --resume DIR continues a run (killed or finished) from its last checkpoint.
    """
    t0 = time.perf_counter()
    if resume is not None:
        if out is not None:
            raise click.UsageError("--resume continues the run in its own folder; drop --out")
        given = {
            name: ctx.params[name]
            for name in (*RUN_OPTIONS, "seed", "dims")
            if ctx.get_parameter_source(name) == click.core.ParameterSource.COMMANDLINE
        }
        result, sims = _resume(resume, given, floor, threads, progress=not no_progress)
    else:
        small = setup is None and floor is None
        method = method if method is not None else "ea-greedy"
        study_lam, study_evals, study_sims = STUDY[method]
        lam = lam if lam is not None else (DEMO_LAM if small else study_lam)
        evals = evals if evals is not None else (DEMO_EVALS if small else study_evals)
        sims = sims if sims is not None else (DEMO_SIMS if small else study_sims)
        problem = _problem(setup, floor, preset, agents, horizon, destinations)
        if method != "map-elites" and dims is not None:
            raise click.UsageError("--dims is for --method map-elites")
        click.echo(f"{problem!r}")
        click.echo(f"{method}: lambda {lam}, {evals} evaluations, {sims} simulations each, seed {seed or 0}")
        params: dict[str, Any] = {"lam": lam, "n_evals": evals, "n_sims": sims, "seed": seed or 0}
        params["n_threads"] = threads
        if method == "map-elites":
            if dims is not None:
                params["dims"] = (dims[0], dims[1])
        else:
            params["greedy_init"] = method == "ea-greedy"
        result = _run(
            problem,
            method,
            params,
            out=out,
            resume=None,
            progress=not no_progress,
        )
    _report(result, sims, time.perf_counter() - t0, resumed=resume is not None)


def _run(
    problem: Problem,
    method: str,
    params: dict[str, Any],
    *,
    out: Path | None,
    resume: Path | None,
    progress: bool,
) -> Any:
    """Runs (or resumes) the optimiser with config fields ``params``; returns its OptimResult or QDResult."""
    if method == "map-elites":
        from tmo import qd

        qd_config = qd.MapElitesConfig(**params)
        return qd.run_map_elites(problem, qd_config, out=out, resume=resume, progress=progress)
    from tmo import ea

    ea_config = ea.EAConfig(**params)
    return ea.run_ea(problem, ea_config, out=out, resume=resume, progress=progress)


def _tuples(value: Any) -> Any:
    """JSON lists back to tuples (the configs' tuple fields)."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _report(result: Any, n_sims: int, elapsed: float, *, resumed: bool) -> None:
    click.echo(
        f"best throughput {result.best_throughput:.4f} (the run's best mean over {n_sims} simulations of one "
        "mapping, as evaluated during the run; not re-evaluated)"
    )
    if hasattr(result, "archive_size"):
        click.echo(f"archive: {result.archive_size} elites, coverage {100 * result.coverage:.1f}%")
    if resumed:
        click.echo(f"the run holds {result.n_evals} evaluations; resumed in {elapsed:.1f} s")
    else:
        rate = result.n_evals / elapsed if elapsed > 0 else float("nan")
        click.echo(f"{result.n_evals} evaluations in {elapsed:.1f} s ({rate:.1f} evaluations/s)")
    click.echo(f"run folder: {result.run_dir}")


def _run_problem(config: dict[str, Any], floor_file: Path | None) -> Problem:
    """Rebuilds a run's problem from its config.json (bundled floors by name, others from --floor FILE)."""
    desc = config["problem"]
    name = desc["floor"]
    bundled = maps.bundled_floors()
    if floor_file is not None:
        fl = load_floor(floor_file)
    elif name in bundled:
        fl = bundled[name]
    else:
        raise click.UsageError(f"the run's floor {name!r} is not bundled: give its file with --floor FILE")
    want = desc.get("layout_sha256")
    if want is not None and hashlib.sha256("\n".join(fl.layout).encode()).hexdigest() != want:
        raise click.UsageError(f"floor {fl.name} is not the run's floor {name!r} (its layout differs)")
    return Problem(
        fl,
        int(desc["n_destinations"]),
        int(desc["n_agents"]),
        int(desc["horizon"]),
        weights=desc["weights"],
        config=SimConfig(**desc["sim_config"]),
    )


def _method_of(config: dict[str, Any]) -> str:
    if config["kind"] == "map-elites":
        return "map-elites"
    return "ea-greedy" if config["config"].get("greedy_init") else "ea"


def _resume(
    path: Path, given: dict[str, Any], floor_file: Path | None, threads: int | None, *, progress: bool
) -> tuple[Any, int]:
    """Resumes the run in ``path``; options given on the command line must agree with its configuration."""
    from tmo import runs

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
        "evals": run["n_evals"],
        "lam": run["lam"],
        "sims": run["n_sims"],
        "seed": run["seed"],
        "dims": _tuples(run.get("dims")),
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
        f"{method}: lambda {run['lam']}, {run['n_evals']} evaluations, {run['n_sims']} simulations each"
    )
    params = {key: _tuples(value) for key, value in run.items()}
    if threads is not None:
        params["n_threads"] = threads
    return _run(problem, method, params, out=None, resume=path, progress=progress), int(run["n_sims"])


# --- plot ---------------------------------------------------------------------------------------------------


@cli.command()
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder for the pictures (default: RUN_DIR).",
)
@click.option(
    "--floor",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="The run's floor file (if not bundled).",
)
def plot(run_dir: Path, out: Path | None, floor: Path | None) -> None:
    """Draw a run: progress.png, best_mapping.png and, for MAP-Elites, archive.png."""
    from tmo import runs

    config = runs.RunFolder.open(run_dir).config
    problem = _run_problem(config, floor)
    best = run_dir / "best.json"
    if not best.is_file():
        raise click.UsageError(f"{run_dir} has no best.json yet: has the run finished an iteration?")
    out = out if out is not None else run_dir
    plt, plots = _matplotlib()
    written = []
    ax = plots.plot_progress(run_dir)
    _save(plt, ax, out / "progress.png")
    written.append(out / "progress.png")
    ax = plots.plot_mapping(Mapping.load(best, problem))
    _save(plt, ax, out / "best_mapping.png")
    written.append(out / "best_mapping.png")
    if (run_dir / "archive.csv").is_file():
        ax = plots.plot_archive(run_dir)
        _save(plt, ax, out / "archive.png")
        written.append(out / "archive.png")
    for p in written:
        click.echo(f"wrote {p}")


def main() -> None:
    """Entry point of the ``tmo`` command: turns tmo errors into a one-line message and exit status 2."""
    try:
        cli.main(standalone_mode=False)
    except click.exceptions.Abort:
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except TmoError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
