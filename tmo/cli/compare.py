"""``tmo compare``: mappings side by side on the same random streams, with paired differences."""

from __future__ import annotations

from pathlib import Path

import click

from tmo.cli.common import (
    ProblemChoice,
    matplotlib_and_plots,
    problem_options,
    require_plots,
    save_figure,
    seed_option,
    threads_option,
)
from tmo.cli.jsonout import emit, json_option, problem_fields
from tmo.cli.outputs import check_outputs, force_option
from tmo.cli.today import load_mapping, warn_over_bounds
from tmo.compare import compare as compare_mappings
from tmo.extras import require


@click.command()
@click.argument(
    "mappings", nargs=-1, required=True, type=click.Path(exists=True, dir_okay=False, path_type=Path)
)
@problem_options
@click.option(
    "--sims", default=20, show_default=True, type=click.IntRange(min=2), help="Simulations per mapping."
)
@seed_option
@threads_option
@click.option(
    "--objective",
    default="mean",
    show_default=True,
    help="With --scenarios: mean, worst or cvar:A; the compared throughput is that objective.",
)
@click.option(
    "--plot",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Draw the last mapping with the chutes that differ from the first circled (.png).",
)
@force_option
@json_option
def compare(
    mappings: tuple[Path, ...],
    choice: ProblemChoice,
    sims: int,
    seed: int,
    threads: int | None,
    objective: str,
    plot: Path | None,
    force: bool = False,
    as_json: bool = False,
) -> None:
    """Compare MAPPINGS (two or more; the first is the baseline) on the same random streams.

    Every mapping is simulated --sims times with the same seeds, so differences come from the mappings, not
    the draws; each is compared with the first: the mean paired difference of throughput with its 95%
    interval and the p-value of a paired t-test, beside recirculation, closures and the chutes changed.
    """
    if len(mappings) < 2:
        raise click.UsageError("give at least two mappings (the first is the baseline)")
    require("scipy", "tmo compare (its paired t-test)")
    if plot is not None:
        check_outputs([("--plot", plot)], force=force)
        require_plots("tmo compare --plot")
    problem = choice.build()
    loaded = [load_mapping(p, problem) for p in mappings]
    for path, m in zip(mappings, loaded, strict=True):
        warn_over_bounds(m, str(path))
    result = compare_mappings(loaded, problem, n_sims=sims, seed=seed, n_threads=threads, objective=objective)
    rows = result.rows()
    if plot is not None:
        plt, plots = matplotlib_and_plots()
        ax = plots.plot_mapping(loaded[-1])
        chutes = problem.floor.chutes
        cells = [problem.floor.coords(int(chutes[i])) for i in result.changed[-1]]
        if cells:
            ax.scatter([c for _, c in cells], [r for r, _ in cells], s=90, facecolors="none",
                       edgecolors="red", linewidths=1.4, zorder=4, label="changed chutes")  # fmt: skip
        from tmo.viz.words import THROUGHPUT_UNIT, problem_words

        first = f"{mappings[-1].name}: {rows[-1]['throughput']:.3f} {THROUGHPUT_UNIT}"
        second = f"{len(cells)} chutes differ (circled); {problem_words(problem)}"
        title = f"{first} against {rows[0]['throughput']:.3f} for {mappings[0].name}\n{second}"
        ax.set_title(title, fontsize="medium")
        save_figure(plt, ax, plot)
    if as_json:
        emit({"problem": problem_fields(problem), "n_sims": sims, "seed": seed,
              "mappings": [{"file": str(p)} | r for p, r in zip(mappings, rows, strict=True)]})  # fmt: skip
        return
    click.echo(f"{problem!r}\n{sims} simulations per mapping on the same streams (seed {seed})")
    for i, (path, r) in enumerate(zip(mappings, rows, strict=True)):
        head = (
            f"{path}: throughput {r['throughput']:.3f} ± {r['throughput_sem']:.3f}, recirculation "
            f"{100 * r['recirculation_rate']:.2f}%, {r['closures']:.1f} closures"
        )
        if i == 0:
            click.echo(f"{head} (baseline)")
            continue
        click.echo(
            f"{head}; {r['changed_chutes']} chutes changed; difference {r['diff_mean']:+.3f} "
            f"(95% interval {r['diff_low']:+.3f} to {r['diff_high']:+.3f}, paired t-test "
            f"p = {r['p_value']:.3g})"
        )
    if plot is not None:
        click.echo(f"wrote {plot}")
