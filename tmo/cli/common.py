"""Shared pieces of the ``tmo`` command line: problem and scheduler options, budgets, picture helpers."""

from __future__ import annotations

import functools
import sys
import time
from collections.abc import Callable
from collections.abc import Mapping as Mapping_
from concurrent.futures import Executor
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar, cast

import click
import numpy as np
import numpy.typing as npt

from tmo._core import Floor, Problem, SimConfig
from tmo.errors import Interrupted, MappingError, TmoError, TmoIOError
from tmo.evaluate import BatchResult, evaluate_batch
from tmo.extras import require
from tmo.floors import (
    OBSTACLES_NEXT_TO_ENDPOINTS,
    READINGS,
    WORKSTATION_LETTERS,
    bundled_floors,
    read_floor,
)
from tmo.mapping import Mapping
from tmo.parallel import dask_executor
from tmo.problem import load_problem, read_volume_table, with_extras
from tmo.textfile import check_regular_file

F = TypeVar("F", bound=Callable[..., Any])

GREEDY = ("min-dist", "cluster", "sampled")


# --- problems -----------------------------------------------------------------------------------------------


#: The options of :func:`problem_options` that a command receives together, as one :class:`ProblemChoice`.
PROBLEM_PARAMS = ("setup", "floor", "preset", "agents", "horizon", "destinations")


@dataclass(frozen=True)
class ProblemChoice:
    """What the problem options of a command selected (:func:`problem_options`); :meth:`build` makes it.

    Attributes:
        setup: ``--setup``: a study setup (1-4), or None.
        floor: ``--floor``: a floor file, or None.
        preset: ``--preset``: the simulator preset.
        agents: ``--agents``: robots, or None for the default.
        horizon: ``--horizon``: timesteps, or None for the default.
        destinations: ``--destinations``: N including recirculation, or None for the default.
    """

    setup: int | None = None
    floor: Path | None = None
    preset: str = "paper"
    agents: int | None = None
    horizon: int | None = None
    destinations: int | None = None

    @classmethod
    def of(cls, params: Mapping_[str, Any]) -> ProblemChoice:
        """The choice held in a command's parameters (``click.Context.params``)."""
        return cls(**{name: params[name] for name in PROBLEM_PARAMS})

    @property
    def small(self) -> bool:
        """Whether the bundled small floor is meant (neither ``--setup`` nor ``--floor``)."""
        return self.setup is None and self.floor is None

    def build(self) -> Problem:
        """The problem, with ``--problem``, ``--weights``, ``--disabled``, ``--pinned`` and ``--scenarios``.

        Raises:
            click.UsageError: If the options contradict each other (e.g. ``--setup`` with ``--floor``).
        """
        problem = self._base()
        meta = click.get_current_context().meta if click.get_current_context(silent=True) else {}
        extras = {key: str(meta[flag]) for key, flag in _EXTRA_KEYS.items() if flag in meta}
        return with_extras(problem, extras) if extras else problem

    def _base(self) -> Problem:
        """The problem before chute rules and scenarios."""
        meta = click.get_current_context().meta if click.get_current_context(silent=True) else {}
        problem_file: Path | None = meta.get(_PROBLEM_KEY)
        volumes_file: Path | None = meta.get(_WEIGHTS_KEY)
        _check_map_reading(meta, self, problem_file)
        if problem_file is not None:
            return self._from_file(problem_file, volumes_file is not None)
        if self.setup is not None and self.floor is not None:
            raise click.UsageError("give --setup or --floor, not both")
        if self.setup is not None:
            return self._setup(volumes_file)
        fl = read_floor(self.floor, **_map_reading(meta)) if self.floor is not None else Floor.small()
        destinations = self.destinations
        weights: list[float] | None = None
        codes: tuple[str, ...] | None = None
        if volumes_file is not None:
            weights, codes = read_volume_table(volumes_file, destinations)
            destinations = len(weights)
        return Problem(
            fl,
            destinations if destinations is not None else max(2, fl.n_chutes // 3),
            self.agents if self.agents is not None else max(1, fl.n_traversable // 6),
            self.horizon if self.horizon is not None else 1000,
            weights=weights,
            config=SimConfig.preset(self.preset),
            destination_codes=codes,
        )

    def _from_file(self, problem_file: Path, with_weights: bool) -> Problem:
        """``--problem FILE``, which fixes everything but the robots and the horizon."""
        ctx = click.get_current_context()
        given = (("setup", self.setup), ("floor", self.floor), ("destinations", self.destinations))
        extra = [f"--{n}" for n, v in given if v]
        if ctx.get_parameter_source("preset") == click.core.ParameterSource.COMMANDLINE:
            extra.append("--preset")
        if with_weights:
            extra.append("--weights")
        if extra:
            raise click.UsageError(f"--problem fixes the problem; drop {', '.join(extra)}")
        return load_problem(problem_file).replace(n_agents=self.agents, horizon=self.horizon)

    def _setup(self, volumes_file: Path | None) -> Problem:
        """``--setup K``, with ``--weights`` if given."""
        assert self.setup is not None
        if self.destinations is not None:
            raise click.UsageError(
                "--destinations is fixed by --setup; use it with --floor or the small floor"
            )
        prob = Problem.setup(self.setup, self.preset).replace(n_agents=self.agents, horizon=self.horizon)
        if volumes_file is None:
            return prob
        weights, codes = read_volume_table(volumes_file, prob.n_destinations)
        return prob.replace(weights=weights, destination_codes=codes)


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


#: Where ``--map-reading``, ``--chutes`` and ``--workstation-letter`` are remembered, by flag.
_READING_KEY, _CHUTES_KEY, _LETTER_KEY = "tmo.map_reading", "tmo.chute_list", "tmo.workstation_letter"
_READING_FLAGS = {"--map-reading": _READING_KEY, "--chutes": _CHUTES_KEY, "--workstation-letter": _LETTER_KEY}


def _check_map_reading(meta: Mapping_[str, Any], choice: ProblemChoice, problem_file: Path | None) -> None:
    """Refuses the floor reading options where they read no floor file, and a LoRR reading without chutes.

    The options are ``--map-reading``, ``--chutes`` and ``--workstation-letter``.
    """
    given = [flag for flag, key in _READING_FLAGS.items() if key in meta]
    if not given:
        return
    if problem_file is not None:
        raise click.UsageError(
            f"--problem states its floor's reading in its floor section; drop {', '.join(given)}"
        )
    if choice.floor is None:
        raise click.UsageError(
            f"{', '.join(given)} read a --floor FILE; give one, or drop {', '.join(given)}"
        )
    lorr = meta.get(_READING_KEY) == "lorr"
    if not lorr and given != ["--map-reading"]:
        raise click.UsageError("--chutes and --workstation-letter go with --map-reading lorr")
    if lorr and _CHUTES_KEY not in meta:
        raise click.UsageError(
            "--map-reading lorr needs --chutes: a CSV 'cell' or 'row,column' naming the chutes, or "
            f"--chutes {OBSTACLES_NEXT_TO_ENDPOINTS} (the Start-Kit's letters mark no chute)"
        )


def _map_reading(meta: Mapping_[str, Any]) -> dict[str, Any]:
    """The reading of ``--floor`` that the options state, as :func:`tmo.floors.read_floor` takes it."""
    return {
        "reading": meta.get(_READING_KEY) or "tmo",
        "chutes": meta.get(_CHUTES_KEY),
        "workstation_letter": meta.get(_LETTER_KEY),
    }


def read_given_floor(path: Path) -> Floor:
    """``--floor FILE`` read as the running command's reading options state (tmo's reading by default).

    The options are ``--map-reading``, ``--chutes`` and ``--workstation-letter``.

    Raises:
        ConfigError: If the reading's options are incomplete (the LoRR reading without chutes).
        FloorError: If the file is not a valid floor under that reading.
        TmoIOError: If it cannot be read.
    """
    return read_floor(path, **_map_reading(click.get_current_context().meta))


def problem_file_given() -> bool:
    """Whether ``--problem``, ``--weights`` or an operations file was given to the running command."""
    meta = click.get_current_context().meta
    return any(key in meta for key in (_PROBLEM_KEY, _WEIGHTS_KEY, *_EXTRA_KEYS.values()))


def problem_files_given() -> list[tuple[str, Path]]:
    """The files given to the running command with ``--problem``, ``--weights`` and the operations options."""
    meta = click.get_current_context().meta
    keys = {"--problem": _PROBLEM_KEY, "--weights": _WEIGHTS_KEY}
    keys |= {f"--{name}": key for name, key in _EXTRA_KEYS.items()}
    return [(flag, Path(meta[key])) for flag, key in keys.items() if key in meta]


def regular_floor_file(_ctx: click.Context, _param: click.Parameter, value: Path | None) -> Path | None:
    """The callback of a ``--floor FILE`` option: refuses a FIFO, a socket or a device before it is opened.

    Raises:
        TmoIOError: If ``value`` is not a regular file (the core's reader would wait for a FIFO's writer).
    """
    if value is not None:
        check_regular_file(value, "floor")
    return value


def _file_option(flag: str, key: str, help_text: str) -> Callable[[F], F]:
    """An option naming an existing file, kept in the context under ``key`` (:meth:`ProblemChoice.build`)."""
    return click.option(
        flag,
        type=click.Path(exists=True, dir_okay=False, path_type=Path),
        expose_value=False,
        callback=_remember(key),
        help=help_text,
    )


def problem_options(f: F) -> F:
    """The options that select a problem, given to the command as one ``choice`` (:class:`ProblemChoice`).

    ``--problem``, ``--weights``, ``--disabled``, ``--pinned`` and ``--scenarios`` are kept in the context,
    where :meth:`ProblemChoice.build` reads them.
    """

    @functools.wraps(f)
    def with_choice(*args: Any, **kwargs: Any) -> Any:
        choice = ProblemChoice(**{name: kwargs.pop(name) for name in PROBLEM_PARAMS})
        return f(*args, choice=choice, **kwargs)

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
            "Chutes out of service, a CSV 'chute', 'cell' or 'row,column' (docs/formats.md): never used.",
        ),
        _file_option(
            "--pinned",
            _EXTRA_KEYS["pinned"],
            "Chutes whose destination may not change, a CSV 'chute,destination', 'cell,destination' or "
            "'row,column,destination'.",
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
            "--floor",
            type=click.Path(exists=True, dir_okay=False, path_type=Path),
            callback=regular_floor_file,
            help="A floor file.",
        ),
        click.option(
            "--map-reading",
            type=click.Choice(READINGS),
            expose_value=False,
            callback=_remember(_READING_KEY),
            help="How --floor's letters are read: tmo ('@' marks the chutes; the default) or lorr (the "
            "League of Robot Runners' Start-Kit and PlanViz letters: '@' and 'T' obstacles, 'S' "
            "workstations, 'E' endpoints; give --chutes). See docs/formats.md.",
        ),
        click.option(
            "--chutes",
            metavar="FILE|" + OBSTACLES_NEXT_TO_ENDPOINTS,
            expose_value=False,
            callback=_remember(_CHUTES_KEY),
            help="With --map-reading lorr: the chutes, a CSV 'cell' or 'row,column' (one chute a row), or "
            f"{OBSTACLES_NEXT_TO_ENDPOINTS} (every obstacle beside an endpoint).",
        ),
        click.option(
            "--workstation-letter",
            type=click.Choice(WORKSTATION_LETTERS),
            expose_value=False,
            callback=_remember(_LETTER_KEY),
            help="With --map-reading lorr: the letter of the workstations, S (default) or E; the other "
            "letter marks the endpoints.",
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
    wrapped: Any = with_choice
    for option in reversed(options):
        wrapped = option(wrapped)
    return cast(F, wrapped)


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
        ruled = problem.disabled or problem.pinned
        bare = problem.replace(disabled=[], pinned={}) if ruled else None
        if bare is None:
            raise
        try:
            return Mapping.load(path, bare).to_array()
        except MappingError:
            raise first from None


def floor_named(
    name: str, *, reading: str = "tmo", chutes: str | None = None, workstation_letter: str | None = None
) -> Floor:
    """A bundled floor by name, or a floor file read as ``reading`` states (:func:`tmo.floors.read_floor`).

    Raises:
        click.UsageError: If the LoRR reading's options are given with a bundled floor.
        click.BadParameter: If ``name`` is neither a bundled floor nor a file.
        ConfigError: If the reading's options do not go together (:func:`tmo.floors.read_floor`).
    """
    bundled = bundled_floors()
    if name in bundled:
        if reading != "tmo" or chutes is not None or workstation_letter is not None:
            raise click.UsageError(f"{name} is a bundled floor, in tmo's letters: drop the reading options")
        return bundled[name]
    if Path(name).is_file():
        return read_floor(name, reading=reading, chutes=chutes, workstation_letter=workstation_letter)
    raise click.BadParameter(
        f"unknown floor {name!r}; choose one of {', '.join(bundled)} or give a floor file"
    )


def timed_evaluation(
    m: Mapping,
    sims: int,
    seed: int,
    threads: int | None,
    check_plan: bool = False,
    objective: str = "mean",
) -> tuple[BatchResult, float]:
    """Simulates ``m`` ``sims`` times; returns the result and the seconds it took.

    With volume scenarios the throughput is ``objective`` over them (``mean``, ``worst`` or ``cvar:A``).
    """
    t0 = time.perf_counter()
    res = evaluate_batch(
        [m], n_sims=sims, seed=seed, n_threads=threads, check_plan=check_plan, objective=objective
    )
    return res, time.perf_counter() - t0


def print_evaluation(res: BatchResult, seconds: float) -> None:
    """Prints mean ± standard error of throughput and recirculation (with scenarios, each one's mean too)."""
    click.echo(res.summary())
    click.echo(f"{res.n_sims} simulations in {seconds:.2f} s ({seconds / res.n_sims:.3f} s each)")


def sims_option(default: int = 5) -> Callable[[F], F]:
    """The ``--sims`` option with the given default."""
    return click.option(
        "--sims", default=default, show_default=True, type=click.IntRange(min=1), help="Simulations."
    )


#: ``--objective`` of the commands that optimise or evaluate (not ``compare``, which always has one).
objective_option = click.option(
    "--objective",
    help="With --scenarios: mean, worst or cvar:A (0 < A <= 1) over the volume scenarios.  [default: mean]",
)


def checked_objective(problem: Problem, objective: str | None) -> str | None:
    """``--objective`` as given; a :class:`click.UsageError` for a problem without volume scenarios."""
    if objective is not None and not problem.scenarios:
        raise click.UsageError(
            "--objective combines volume scenarios: give --scenarios (or a problem with them)"
        )
    return objective


seed_option = click.option(
    "--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Master seed."
)
threads_option = click.option(
    "--threads", type=click.IntRange(min=1), help="Worker threads (default: all cores)."
)


def require_plots(what: str = "a picture") -> None:
    """Raises :class:`tmo.extras.MissingExtraError` unless matplotlib (the ``viz`` extra) is installed.

    Commands call it before they simulate anything, so that a missing extra costs no budget.
    """
    require("matplotlib", what)


def matplotlib_and_plots(what: str = "a picture") -> tuple[Any, Any]:
    """Pyplot on the Agg backend (no display) and tmo.viz.plots.

    Raises:
        MissingExtraError: If matplotlib is not installed (the message says ``pip install 'tmo[viz]'``).
    """
    require_plots(what)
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
