"""The ``tmo`` command line."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from tmo import maps
from tmo._core import Floor, Problem, SimConfig, load_floor
from tmo.errors import TmoError
from tmo.evaluate import evaluate_batch
from tmo.mapping import Mapping, random_valid

__all__ = ["main"]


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
        prob = Problem.setup(setup, preset)
        return prob.replace(n_agents=agents, horizon=horizon)
    else:
        fl = Floor.small()
    n_dest = destinations if destinations is not None else max(2, fl.n_chutes // 3)
    n_agents = agents if agents is not None else max(1, fl.n_traversable // 6)
    return Problem(
        fl, n_dest, n_agents, horizon if horizon is not None else 1000, config=SimConfig.preset(preset)
    )


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="tmo")
def cli() -> None:
    """tmo: simulate robotic sortation floors and optimise destination-to-chute mappings."""


@cli.command()
@click.option(
    "--write", "write", type=click.Path(path_type=Path), help="Write every bundled floor as JSON here."
)
@click.option("--show", "show", help="Print the layout of this bundled floor.")
def floors(write: Path | None, show: str | None) -> None:
    """List the bundled floors (or write them, or show one)."""
    bundled = maps.bundled_floors()
    if write is not None:
        for p in maps.write_maps(write):
            click.echo(f"wrote {p}")
        return
    if show is not None:
        if show not in bundled:
            raise click.BadParameter(
                f"unknown floor {show!r}; choose one of {', '.join(bundled)}", param_hint="--show"
            )
        click.echo("\n".join(bundled[show].layout))
        return
    for name, f in bundled.items():
        click.echo(
            f"{name:30s} {f.rows}x{f.cols}  chutes {f.n_chutes:4d}  workstations {len(f.workstations):3d}"
        )


@cli.command()
@click.argument("mapping", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option(
    "--setup", type=click.IntRange(1, 4), help="A study setup (1-4); default: the small bundled floor."
)
@click.option("--floor", type=click.Path(exists=True, dir_okay=False, path_type=Path), help="A floor file.")
@click.option("--preset", default="paper", type=click.Choice(SimConfig.presets()), show_default=True)
@click.option(
    "--agents", type=click.IntRange(min=1), help="Robots (default: the setup's, or 1/6 of free cells)."
)
@click.option(
    "--horizon", type=click.IntRange(min=1), help="Timesteps (default: 5000 for setups, else 1000)."
)
@click.option("--destinations", type=click.IntRange(min=2), help="N incl. recirculation (floor files only).")
@click.option("--sims", default=5, show_default=True, type=click.IntRange(min=1), help="Simulations.")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Master seed.")
@click.option("--threads", type=click.IntRange(min=1), help="Worker threads (default: all cores).")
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
    """Simulate MAPPING (JSON or .npy; default: a random valid mapping) and print its throughput."""
    problem = _problem(setup, floor, preset, agents, horizon, destinations)
    m = Mapping.load(mapping, problem) if mapping is not None else random_valid(problem, seed=seed)
    what = str(mapping) if mapping is not None else f"a random valid mapping (seed {seed})"
    click.echo(f"{problem!r}\nevaluating {what} with {sims} simulations ...")
    t0 = time.perf_counter()
    res = evaluate_batch([m], n_sims=sims, seed=seed, n_threads=threads, check_plan=check_plan)
    dt = time.perf_counter() - t0
    click.echo(res.summary())
    click.echo(f"{sims} simulations in {dt:.2f} s ({dt / sims:.3f} s each)")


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
