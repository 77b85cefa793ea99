"""Shared pieces of the ``tmo`` command line: problem and scheduler options, budgets, picture helpers."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from concurrent.futures import Executor
from contextlib import ExitStack
from pathlib import Path
from typing import Any, TypeVar

import click
import numpy as np
import numpy.typing as npt

from tmo._core import Floor, Problem, SimConfig, load_floor
from tmo.errors import Interrupted, MappingError, TmoError, TmoIOError
from tmo.evaluate import evaluate_batch
from tmo.floors import bundled_floors
from tmo.mapping import Mapping
from tmo.parallel import dask_executor
from tmo.problem_file import load_problem, read_volumes, with_extras

F = TypeVar("F", bound=Callable[..., Any])

#: The demo optimisation that plain ``tmo optimize`` runs on the bundled small floor.
DEMO_LAM, DEMO_EVALS, DEMO_SIMS = 20, 5000, 3
#: The study's optimiser budgets, used with ``--setup`` or ``--floor`` unless given.
#: For ``screened-ea`` the budget is the simulated timesteps of the EA at that many evaluations, and lambda is
#: its own default (:class:`tmo.optim.screened.config.ScreenedEAConfig`, 10 children per iteration), on
#: the small floor too.
STUDY = {
    "ea": (100, 10_000, 5),
    "ea-greedy": (100, 10_000, 5),
    "map-elites": (100, 100_000, 5),
    "screened-ea": (10, 10_000, 5),
}
METHODS = ("ea", "ea-greedy", "map-elites", "screened-ea")
#: ``tmo optimize``'s method when --method is not given (it beats ea-greedy at an equal budget;
#: docs/optimisers.md).
DEFAULT_METHOD = "screened-ea"
GREEDY = ("min-dist", "cluster", "sampled")


# --- problems -----------------------------------------------------------------------------------------------


def build_problem(
    setup: int | None,
    floor: Path | None,
    preset: str,
    agents: int | None,
    horizon: int | None,
    destinations: int | None,
) -> Problem:
    """Builds the problem selected by the common options.

    ``--problem``, ``--weights``, ``--disabled``, ``--pinned`` and ``--scenarios`` included.
    """
    problem = _base_problem(setup, floor, preset, agents, horizon, destinations)
    meta = click.get_current_context().meta if click.get_current_context(silent=True) else {}
    extras = {key: str(meta[flag]) for key, flag in _EXTRA_KEYS.items() if flag in meta}
    return with_extras(problem, extras) if extras else problem


def _base_problem(
    setup: int | None,
    floor: Path | None,
    preset: str,
    agents: int | None,
    horizon: int | None,
    destinations: int | None,
) -> Problem:
    """The problem of the common options before chute rules and scenarios."""
    meta = click.get_current_context().meta if click.get_current_context(silent=True) else {}
    problem_file: Path | None = meta.get(_PROBLEM_KEY)
    volumes_file: Path | None = meta.get(_WEIGHTS_KEY)
    if problem_file is not None:
        ctx = click.get_current_context()
        extra = [
            f"--{n}" for n, v in (("setup", setup), ("floor", floor), ("destinations", destinations)) if v
        ]
        if ctx.get_parameter_source("preset") == click.core.ParameterSource.COMMANDLINE:
            extra.append("--preset")
        if volumes_file is not None:
            extra.append("--weights")
        if extra:
            raise click.UsageError(f"--problem fixes the problem; drop {', '.join(extra)}")
        return load_problem(problem_file).replace(n_agents=agents, horizon=horizon)
    if setup is not None and floor is not None:
        raise click.UsageError("give --setup or --floor, not both")
    if floor is not None:
        fl = load_floor(floor)
    elif setup is not None:
        if destinations is not None:
            raise click.UsageError(
                "--destinations is fixed by --setup; use it with --floor or the small floor"
            )
        prob = Problem.setup(setup, preset).replace(n_agents=agents, horizon=horizon)
        if volumes_file is None:
            return prob
        volumes = read_volumes(volumes_file, prob.n_destinations)
        return Problem(prob.floor, prob.n_destinations, prob.n_agents, prob.horizon, volumes, prob.config)
    else:
        fl = Floor.small()
    weights: list[float] | None = None
    if volumes_file is not None:
        weights = read_volumes(volumes_file, destinations)
        destinations = len(weights)
    n_dest = destinations if destinations is not None else max(2, fl.n_chutes // 3)
    n_agents = agents if agents is not None else max(1, fl.n_traversable // 6)
    return Problem(
        fl,
        n_dest,
        n_agents,
        horizon if horizon is not None else 1000,
        weights=weights,
        config=SimConfig.preset(preset),
    )


_PROBLEM_KEY, _WEIGHTS_KEY = "tmo.problem_file", "tmo.weights_file"
#: Problem file keys of the operations options, and where their files are remembered.
_EXTRA_KEYS = {
    "disabled": "tmo.disabled_file",
    "pinned": "tmo.pinned_file",
    "scenarios": "tmo.scenarios_file",
}


def _remember(key: str) -> Callable[[click.Context, click.Parameter, Any], None]:
    def store(ctx: click.Context, _param: click.Parameter, value: Any) -> None:
        if value is not None:
            ctx.meta[key] = value

    return store


def problem_file_given() -> bool:
    """Whether ``--problem``, ``--weights`` or an operations file was given to the running command."""
    meta = click.get_current_context().meta
    return any(key in meta for key in (_PROBLEM_KEY, _WEIGHTS_KEY, *_EXTRA_KEYS.values()))


def _file_option(flag: str, key: str, help_text: str) -> Callable[[F], F]:
    """An option naming an existing file, kept in the context under ``key`` for :func:`build_problem`."""
    return click.option(
        flag,
        type=click.Path(exists=True, dir_okay=False, path_type=Path),
        expose_value=False,
        callback=_remember(key),
        help=help_text,
    )


def problem_options(f: F) -> F:
    """The options that select a problem (see :func:`build_problem`)."""
    options = [
        _file_option(
            "--problem",
            _PROBLEM_KEY,
            "A problem file (JSON: floor, volumes, robots, horizon, preset; docs/formats.md).",
        ),
        _file_option(
            "--weights",
            _WEIGHTS_KEY,
            "Destination volumes, a CSV 'destination,volume' (with --setup, --floor or no floor).",
        ),
        _file_option(
            "--disabled",
            _EXTRA_KEYS["disabled"],
            "Chutes out of service, a CSV 'chute' or 'cell' (docs/formats.md): never used.",
        ),
        _file_option(
            "--pinned",
            _EXTRA_KEYS["pinned"],
            "Chutes whose destination may not change, a CSV 'chute,destination' or 'cell,destination'.",
        ),
        _file_option(
            "--scenarios",
            _EXTRA_KEYS["scenarios"],
            "Volume scenarios, a CSV 'destination,<name>,...' (docs/formats.md); mappings are then evaluated "
            "under each (see --objective).",
        ),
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


def load_current(path: Path, problem: Problem) -> npt.NDArray[np.int64]:
    """The mapping in use today from a file (study JSON or .npy), as ``[M]`` destinations.

    It may break the problem's chute rules (a chute disabled since, a pin it does not keep): it is read with
    the floor alone then, and a chute it leaves out gets -1.

    Raises:
        MappingError: If it is not a mapping of the problem's floor and destinations.
    """
    try:
        return Mapping.load(path, problem).to_array()
    except MappingError as first:
        bare = problem.replace(disabled=[], pinned={}) if problem.disabled or problem.pinned else None
        if bare is None:
            raise
        try:
            return Mapping.load(path, bare).to_array()
        except MappingError:
            raise first from None


def floor_named(name: str) -> Floor:
    """A bundled floor by name, or a floor file."""
    bundled = bundled_floors()
    if name in bundled:
        return bundled[name]
    if Path(name).is_file():
        return load_floor(name)
    raise click.BadParameter(
        f"unknown floor {name!r}; choose one of {', '.join(bundled)} or give a floor file"
    )


def evaluate_and_print(
    m: Mapping, sims: int, seed: int, threads: int | None, check_plan: bool = False
) -> None:
    """Simulates ``m`` and prints mean ± standard error of throughput and recirculation."""
    t0 = time.perf_counter()
    res = evaluate_batch([m], n_sims=sims, seed=seed, n_threads=threads, check_plan=check_plan)
    dt = time.perf_counter() - t0
    click.echo(res.summary())
    click.echo(f"{sims} simulations in {dt:.2f} s ({dt / sims:.3f} s each)")


def sims_option(default: int = 5) -> Callable[[F], F]:
    """The ``--sims`` option with the given default."""
    return click.option(
        "--sims", default=default, show_default=True, type=click.IntRange(min=1), help="Simulations."
    )


seed_option = click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Master seed."
)
threads_option = click.option(
    "--threads", type=click.IntRange(min=1), help="Worker threads (default: all cores)."
)


def matplotlib_and_plots() -> tuple[Any, Any]:
    """Pyplot on the Agg backend (no display) and tmo.viz.plots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tmo.viz import plots

    return plt, plots


def save_figure(plt: Any, ax: Any, out: Path) -> None:
    """Saves the figure of ``ax`` to ``out`` (creating its folder) and closes it."""
    fig = ax.get_figure()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=120, bbox_inches="tight")
    except OSError as e:
        raise TmoIOError(f"cannot write {out}: {e}") from e
    finally:
        plt.close(fig)


def scheduler_options(f: F) -> F:
    """The ``--scheduler`` and ``--scheduler-timeout`` options (evaluation on a Dask cluster)."""
    f = click.option(
        "--scheduler-timeout",
        default=30.0,
        show_default=True,
        type=click.FloatRange(min=0, min_open=True),
        help="Seconds to wait for the scheduler and a first worker.",
    )(f)
    return click.option(
        "--scheduler",
        metavar="ADDRESS",
        help="Evaluate the optimisers' batches on the Dask cluster of this scheduler (e.g. "
        "tcp://10.0.0.5:8786); results do not change. See docs/cluster.md.",
    )(f)


def open_executor(stack: ExitStack, scheduler: str | None, timeout: float) -> Executor | None:
    """The executor of ``--scheduler`` (closed with ``stack``), or None to evaluate here."""
    if scheduler is None:
        return None
    return stack.enter_context(dask_executor(scheduler, timeout=timeout))


def run_command(command: click.Command) -> None:
    """Runs a click command as a program: tmo errors become ``error: ...`` on stderr and exit status 2."""
    try:
        command.main(standalone_mode=False)
    except click.exceptions.Abort as e:
        cause = e.__cause__
        click.echo(f"\n{cause}" if isinstance(cause, Interrupted) else "\ninterrupted", err=True)
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except TmoError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(2)
