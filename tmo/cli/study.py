"""The ``tmo study`` command (also ``python -m tmo.study``): reproduce the study and write its page."""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

import click

from tmo.cli.common import open_executor, run_command, scheduler_options
from tmo.errors import TmoError
from tmo.extras import require_all
from tmo.study.budgets import BUDGETS, budget_named
from tmo.study.setups import SETUP_KEYS, parse_setups

__all__ = ["STUDY_MODULES", "main", "study"]

#: The optional modules that ``tmo study`` needs (the ``study`` extra): MAP-Elites, the MILP reference
#: repair, the statistics and the figures.
STUDY_MODULES = ("ribs", "pulp", "scipy", "matplotlib")


@click.command()
@click.option(
    "--budget",
    default="smoke",
    show_default=True,
    type=click.Choice(list(BUDGETS)),
    help="smoke: every part in minutes; full: the study's budgets (about 10 hours on one core); tiny: a "
    "test on the small floor (use with --setups small).",
)
@click.option(
    "--setups",
    default="1 2 3 4",
    show_default=True,
    help=f"Setups to run, comma- or space-separated, among {', '.join(SETUP_KEYS)} (small: the bundled small "
    "floor, no published figures).",
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Output folder of run folders and cached steps (default: runs/study-<budget>); re-running with the "
    "same folder skips finished work.",
)
@click.option(
    "--docs",
    default=None,
    type=click.Path(file_okay=False, path_type=Path),
    help="Where results.md and img/results/*.png are written (default: OUT/docs, under the output folder; "
    "pass --docs docs to refresh the repository's page).",
)
@click.option("--threads", type=click.IntRange(min=1), help="Worker threads (default: all cores).")
@scheduler_options
@click.option("--no-progress", is_flag=True, help="No progress bars.")
def study(
    budget: str,
    setups: str,
    out: Path | None,
    docs: Path | None,
    threads: int | None,
    scheduler: str | None,
    scheduler_timeout: float,
    no_progress: bool,
) -> None:
    """Reproduce the study (Table II, robots sweep, MAP-Elites, speed) and write DOCS/results.md.

    Every EA and MAP-Elites run has its own run folder under --out and every evaluation step is cached
    there, so an interrupted study continues where it stopped when the same command is run again.
    """
    require_all(STUDY_MODULES, "tmo study", extra="study")
    from tmo.study.runner import run_study

    try:
        chosen = parse_setups(setups)
    except TmoError as e:
        raise click.BadParameter(str(e), param_hint="--setups") from None
    b = budget_named(budget)
    folder = out if out is not None else Path("runs") / f"study-{b.name}"
    docs = docs if docs is not None else folder / "docs"
    click.echo(f"tmo study: budget {b.name}, setups {' '.join(s.key for s in chosen)}, output {folder}")
    with ExitStack() as stack:
        executor = open_executor(stack, scheduler, scheduler_timeout)
        outcome = run_study(
            b, chosen, out=folder, docs=docs, threads=threads, progress=not no_progress, executor=executor
        )
    click.echo(f"wrote {outcome.page} and {len(outcome.figures)} figures under {docs / 'img' / 'results'}")
    click.echo(
        f"this invocation: {outcome.wall_s:.1f} s; compute time of all steps (all sessions): "
        f"{outcome.compute_s:.1f} s"
    )


def main() -> None:
    """Entry point of ``python -m tmo.study``: tmo errors become one line on stderr and exit status 2."""
    run_command(study)
