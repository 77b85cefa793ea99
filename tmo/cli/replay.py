"""``tmo replay``: one simulation as a self-contained HTML page (default), a GIF or a PlanViz export."""

from __future__ import annotations

from pathlib import Path

import click

from tmo.cli.common import ProblemChoice, problem_options, seed_option
from tmo.cli.outputs import check_outputs, force_option
from tmo.cli.today import load_mapping, warn_over_bounds
from tmo.extras import require_all
from tmo.mapping import min_dist


@click.command()
@click.argument("mapping", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@problem_options
@seed_option
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="The HTML page (or the GIF with --gif) to write [default: replay.html, replay.gif].",
)
@click.option("--gif", is_flag=True, help="Write an animated GIF instead of the HTML page (needs tmo[viz]).")
@click.option(
    "--planviz",
    "planviz_dir",
    type=click.Path(file_okay=False, path_type=Path),
    help="Also write run.json and run.map for PlanViz into this folder.",
)
@click.option(
    "--every", default=1, show_default=True, type=click.IntRange(min=1), help="GIF: every k-th step."
)
@click.option(
    "--fps", default=10, show_default=True, type=click.IntRange(min=1), help="GIF: frames per second."
)
@click.option("--dpi", default=100, show_default=True, type=click.IntRange(min=10), help="GIF: resolution.")
@click.option(
    "--top",
    default=10,
    show_default=True,
    type=click.IntRange(min=0),
    help="Destinations with their own colour.",
)
@force_option
def replay(
    mapping: Path | None,
    choice: ProblemChoice,
    seed: int,
    out: Path | None,
    gif: bool,
    planviz_dir: Path | None,
    every: int,
    fps: int,
    dpi: int,
    top: int,
    force: bool,
) -> None:
    """Replay one simulation of MAPPING (JSON or .npy; default: the min-dist mapping).

    Writes a self-contained HTML page (one file; open it in any browser, no server or network): the floor,
    chutes coloured by destination and crossed out while closed, robots coloured by the destination they
    carry, play/pause/step/scrub, a legend and the running throughput. The run is simulation 0 of
    `tmo evaluate --sims 1 --seed SEED`; --horizon shortens it (the page holds every step).
    """
    from tmo.viz.trace import trace

    path = out if out is not None else Path("replay.gif" if gif else "replay.html")
    written = [("--out", path)]
    if planviz_dir is not None:
        written += [("--planviz", planviz_dir / "run.json"), ("--planviz", planviz_dir / "run.map")]
    check_outputs(written, force=force)
    if gif:
        require_all(("matplotlib", "PIL"), "tmo replay --gif")
    problem = choice.build()
    m = load_mapping(mapping, problem) if mapping is not None else min_dist(problem)
    warn_over_bounds(m, str(mapping) if mapping is not None else "the min-dist mapping")
    tr = trace(m, seed=seed)
    if gif:
        from tmo.viz.replay import animate

        animate(problem, tr.positions, path, every=every, fps=fps, mapping=m, dpi=dpi)
    else:
        from tmo.viz.html import to_html

        path = to_html(tr, path, top=top)
    click.echo(
        f"{problem!r}\nthroughput {tr.throughput:.3f} tasks per timestep, {tr.counts['closures']} closures; "
        f"wrote {path}"
    )
    if planviz_dir is not None:
        from tmo.viz.replay import to_planviz

        planviz_dir.mkdir(parents=True, exist_ok=True)
        plan = to_planviz(tr, planviz_dir / "run.json")
        click.echo(
            f"wrote {plan} and {plan.with_suffix('.map')} (PlanViz: script/run.py --map ... --plan ...)"
        )
