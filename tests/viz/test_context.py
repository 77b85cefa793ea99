"""Pictures with context: titles name the method, the run and the throughput; axes say tasks per timestep;
legends cover no plotted point; the optimisers' progress bars end at 100%.

The legend check here is written apart from :mod:`tmo.viz.legend`: after the figure is drawn, every plotted
point (line vertices, points sampled along each line segment, scatter centres, error-bar ends) and every
annotation is taken to display coordinates and compared with the legend's window extent.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.axes import Axes
from matplotlib.collections import PathCollection

import tmo
from tmo.optim import FactorialConfig, run_factorial
from tmo.optim.ea import EAConfig, run_ea
from tmo.optim.screened import ScreenedEAConfig, run_screened_ea
from tmo.viz import plots
from tmo.viz.legend import place_legend

THROUGHPUT = "throughput (tasks per timestep)"
PROBLEM = "sortation_small, N = 6, 20 robots, T = 100"


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, 100)


@pytest.fixture(scope="module")
def runs(problem: tmo.Problem, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One short run of each optimiser that needs no extra, by its method's name in a picture."""
    root = tmp_path_factory.mktemp("runs")
    out = {
        "EA": root / "ea-run",
        "EA w/ greedy init": root / "ea-greedy-run",
        "screened EA": root / "screened-run",
        "factorial screening": root / "factorial-run",
    }
    run_ea(problem, EAConfig(lam=10, n_sims=2, n_evals=40), out=out["EA"], progress=False)
    config = EAConfig(lam=10, n_sims=2, n_evals=40, greedy_init=True)
    run_ea(problem, config, out=out["EA w/ greedy init"], progress=False)
    run_screened_ea(problem, ScreenedEAConfig(budget=60_000), out=out["screened EA"], progress=False)
    factorial = FactorialConfig(budget=60_000, n_moves=8, n_start=6, n_sims=3, rescore=6)
    run_factorial(problem, factorial, out=out["factorial screening"], progress=False)
    return out


@pytest.fixture(scope="module")
def qd_run(problem: tmo.Problem, tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("ribs")
    from tmo.optim.map_elites import MapElitesConfig, run_map_elites

    out = tmp_path_factory.mktemp("qd") / "qd-run"
    run_map_elites(
        problem, MapElitesConfig(lam=10, n_sims=1, n_evals=60, dims=(5, 5)), out=out, progress=False
    )
    return out


def _last_best(run: Path) -> float:
    rows = list(csv.DictReader((run / "history.csv").read_text().splitlines()))
    return float(rows[-1]["best"])


def _texts(ax: Axes) -> list[str]:
    """Every word of a picture: titles, axis and colour-bar labels, legend entries, annotations."""
    fig = ax.get_figure(root=True)
    assert fig is not None
    out = []
    for a in fig.axes:
        out += [a.get_title(), a.get_xlabel(), a.get_ylabel(), *(t.get_text() for t in a.texts)]
        legend = a.get_legend()
        if legend is not None:
            out += [t.get_text() for t in legend.get_texts()]
    return out


def _assert_tmo_words(ax: Axes) -> None:
    words = " ".join(_texts(ax))
    assert "packages" not in words
    assert "/ step" not in words
    assert "per step" not in words


# --- legends clear of the data -----------------------------------------------------------------------------


def _plotted_points(ax: Axes) -> np.ndarray:
    """Display coordinates of every plotted point, with 20 points sampled along each line segment."""
    pts: list[np.ndarray] = []

    def along(xy: np.ndarray, joined: bool) -> None:
        xy = xy[np.isfinite(xy).all(axis=1)]
        pts.append(xy)
        if joined and len(xy) > 1:
            t = np.linspace(0.0, 1.0, 21)[:, None, None]
            pts.append((xy[:-1] + t * (xy[1:] - xy[:-1])).reshape(-1, 2))

    for line in ax.get_lines():
        xy = np.asarray(line.get_transform().transform(line.get_xydata()), dtype=float).reshape(-1, 2)
        along(xy, line.get_linestyle() not in ("None", "none", "", " "))
    for coll in ax.collections:
        if isinstance(coll, PathCollection):
            pts.append(np.asarray(coll.get_offset_transform().transform(coll.get_offsets()), dtype=float))
        else:
            for path in coll.get_paths():
                along(np.asarray(coll.get_transform().transform(path.vertices), dtype=float), True)
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def _assert_legend_clear(ax: Axes, tmp_path: Path) -> None:
    fig = ax.get_figure(root=True)
    assert fig is not None
    fig.savefig(tmp_path / "picture.png", dpi=100, bbox_inches="tight")  # drawn as a user sees it
    legend = ax.get_legend()
    assert legend is not None
    box = legend.get_window_extent()
    pts = _plotted_points(ax)
    assert len(pts)
    inside = (pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1) & (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1)
    assert not inside.any(), f"the legend {box} covers {pts[inside][:3]}"
    for text in ax.texts:
        assert not box.overlaps(text.get_window_extent()), f"the legend covers {text.get_text()!r}"


def _tradeoff_record() -> dict[str, Any]:
    """A trade-off whose full run sits at the right edge, half way up: where 'center right' put the legend."""
    points = [(0, 0, 10.0), (2, 2, 11.0), (5, 5, 11.5), (10, 10, 11.8), (None, 40, 11.0)]
    return {
        "problem": {"floor": "sortation_small", "n_destinations": 6, "n_agents": 20, "horizon": 100},
        "method": "screened-ea",
        "rescore_sims": 20,
        "rescore_seed": 1,
        "points": [
            {"max_changes": k, "changed_chutes": c, "throughput": tp, "throughput_sem": 0.1,
             "gain": tp - 10.0, "gain_low": tp - 10.2, "gain_high": tp - 9.8,
             "run_dir": None if c == 0 else f"/somewhere/trade/k{c:03d}"}
            for k, c, tp in points
        ],
    }  # fmt: skip


def test_tradeoff_legend_covers_no_point(tmp_path: Path) -> None:
    ax = plots.plot_tradeoff(_tradeoff_record())
    _assert_legend_clear(ax, tmp_path)
    # the place it had before covers the full run's point: the check above can fail
    ax.legend(fontsize=8, loc="center right")
    with pytest.raises(AssertionError, match="covers"):
        _assert_legend_clear(ax, tmp_path)


@pytest.mark.parametrize("method", ["EA", "EA w/ greedy init", "screened EA", "factorial screening"])
def test_progress_legend_covers_no_point(runs: dict[str, Path], method: str, tmp_path: Path) -> None:
    _assert_legend_clear(plots.plot_progress(runs[method]), tmp_path)


def test_two_runs_legend_covers_no_point(runs: dict[str, Path], tmp_path: Path) -> None:
    _, ax = plt.subplots(figsize=(7, 4.5))
    plots.plot_progress(runs["EA"], ax=ax)
    plots.plot_progress(runs["screened EA"], ax=ax)
    _assert_legend_clear(ax, tmp_path)


def test_robots_legend_covers_no_point(problem: tmo.Problem, tmp_path: Path) -> None:
    mappings = {"min dist": tmo.mapping.min_dist(problem), "cluster": tmo.mapping.cluster(problem)}
    ax = plots.plot_throughput_vs_robots(problem, mappings, [5, 10, 20], n_sims=2)
    _assert_legend_clear(ax, tmp_path)
    assert ax.get_ylabel() == THROUGHPUT
    assert ax.get_title().startswith("sortation_small, N = 6, T = 100: mean and 95% interval")
    _assert_tmo_words(ax)


def test_a_legend_with_no_free_place_goes_beside_the_axes(tmp_path: Path) -> None:
    _, ax = plt.subplots()
    grid = np.stack(np.meshgrid(np.linspace(0, 1, 40), np.linspace(0, 1, 40)), axis=-1).reshape(-1, 2)
    ax.scatter(grid[:, 0], grid[:, 1], s=4, label="everywhere")
    legend = place_legend(ax)
    ax.figure.savefig(tmp_path / "full.png", bbox_inches="tight")
    assert legend.get_window_extent().x0 > ax.get_window_extent().x1
    _assert_legend_clear(ax, tmp_path)


def test_floor_legends_are_beside_the_floor(problem: tmo.Problem, tmp_path: Path) -> None:
    for ax in (plots.plot_mapping(tmo.mapping.cluster(problem)), plots.plot_floor(problem.floor)):
        ax.figure.savefig(tmp_path / "floor.png", bbox_inches="tight")
        legend = ax.get_legend()
        assert legend is not None
        assert not legend.get_window_extent().overlaps(ax.get_images()[0].get_window_extent())


# --- titles and axis words ---------------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["EA", "EA w/ greedy init", "screened EA", "factorial screening"])
def test_progress_title_names_method_run_and_best(runs: dict[str, Path], method: str) -> None:
    run = runs[method]
    ax = plots.plot_progress(run)
    first, second = ax.get_title().split("\n")
    assert first == f"{method}, run {run.name}: best {_last_best(run):.3f} tasks per timestep"
    assert second == PROBLEM
    assert ax.get_ylabel() == THROUGHPUT
    assert ax.get_xlabel() == "simulated timesteps"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert all(label.startswith(f"{method}: ") for label in labels)
    _assert_tmo_words(ax)
    # from its history.csv too
    assert plots.plot_progress(run / "history.csv").get_title() == ax.get_title()


def test_progress_title_of_two_runs(runs: dict[str, Path]) -> None:
    ax = plots.plot_progress(runs["EA"])
    plots.plot_progress(runs["screened EA"], ax=ax, label="screened")
    lines = ax.get_title().split("\n")
    assert lines == [
        PROBLEM,
        f"EA, run ea-run: best {_last_best(runs['EA']):.3f} tasks per timestep",
        f"screened, run screened-run: best {_last_best(runs['screened EA']):.3f} tasks per timestep",
    ]


def test_progress_title_of_rows() -> None:
    rows = [{"evaluations": 10.0, "best": 1.25, "mean": 1.0}, {"evaluations": 20.0, "best": 1.5, "mean": 1.2}]
    ax = plots.plot_progress(rows, label="mine", x="evaluations")
    assert ax.get_title() == "mine: best 1.500 tasks per timestep"
    assert plots.plot_progress(rows, x="evaluations").get_title() == "best 1.500 tasks per timestep"


@pytest.mark.parametrize("method", ["EA", "screened EA", "factorial screening"])
def test_best_mapping_title(runs: dict[str, Path], problem: tmo.Problem, method: str) -> None:
    run = runs[method]
    ax = plots.plot_best(run)
    first, second = ax.get_title().split("\n")
    assert first == f"{method}'s best mapping, run {run.name}: {_last_best(run):.3f} tasks per timestep"
    assert second == "sortation_small: 6 destinations on 40 chutes, 20 robots, T = 100"
    best = tmo.Mapping.load(run / "best.json", problem)
    flat = np.asarray(ax.get_images()[0].get_array()).reshape(-1, 4)
    np.testing.assert_allclose(flat[problem.floor.chutes], plots.chute_colors(best))


def test_mapping_title_names_method_and_throughput(problem: tmo.Problem) -> None:
    m = tmo.mapping.min_dist(problem)
    assert (
        plots.plot_mapping(m).get_title()
        == "sortation_small: 6 destinations on 40 chutes, 20 robots, T = 100"
    )
    ax = plots.plot_mapping(m, method="min-dist", throughput=1.23456)
    assert ax.get_title().split("\n")[0] == "min-dist mapping: 1.235 tasks per timestep"
    ax = plots.plot_mapping(m, method="min-dist", run="r1")
    assert ax.get_title().split("\n")[0] == "min-dist mapping, run r1"


def test_archive_title_and_words(qd_run: Path) -> None:
    ax = plots.plot_archive(qd_run)
    rows = list(csv.DictReader((qd_run / "archive.csv").read_text().splitlines()))
    best = max(float(r["throughput"]) for r in rows)
    first, second = ax.get_title().split("\n")
    assert first == f"MAP-Elites, run {qd_run.name}: best {best:.3f} tasks per timestep"
    assert second == f"{len(rows)} of 25 archive cells filled; {PROBLEM}"
    assert ax.figure.axes[1].get_ylabel() == THROUGHPUT  # the colour bar
    _assert_tmo_words(ax)
    # the picture the run wrote itself is drawn the same way
    assert (qd_run / "archive.png").stat().st_size > 1000
    # an archive.csv outside a run folder: no run to name
    bare = qd_run.parent / "bare"
    bare.mkdir()
    (bare / "archive.csv").write_bytes((qd_run / "archive.csv").read_bytes())
    assert plots.plot_archive(bare, dims=(5, 5)).get_title() == (
        f"MAP-Elites archive: best {best:.3f} tasks per timestep\n{len(rows)} of 25 archive cells filled"
    )


def test_tradeoff_title_and_words(tmp_path: Path) -> None:
    ax = plots.plot_tradeoff(_tradeoff_record())
    assert ax.get_title().split("\n") == [
        "screened EA, runs in trade: best 11.800 tasks per timestep (10 chutes changed)",
        f"today's mapping 10.000; {PROBLEM}",
        "each point re-scored with 20 simulations",
    ]
    assert ax.get_ylabel() == THROUGHPUT
    assert ax.get_xlabel() == "chutes changed from today's mapping"
    _assert_tmo_words(ax)
    # tmo tradeoff --plot draws the same picture
    from tmo.cli.tradeoff import plot_tradeoff

    plot_tradeoff(_tradeoff_record(), tmp_path / "t.png")
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
    record = _tradeoff_record()
    del record["points"][1]["gain"]
    with pytest.raises(tmo.InputError, match="point 1 lacks 'gain'"):
        plots.plot_tradeoff(record)


def test_tmo_plot_titles(runs: dict[str, Path], tmp_path: Path) -> None:
    """``tmo plot`` writes the pictures whose titles are checked above."""
    from tmo.cli.main import cli

    run = runs["screened EA"]
    result = CliRunner().invoke(cli, ["plot", str(run), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert {p.name for p in tmp_path.iterdir()} == {"progress.png", "best_mapping.png"}


# --- progress bars ---------------------------------------------------------------------------------------

_BAR = re.compile(r"(\d+)%\|[^|]*\| *([\d.]+[kMG]?)/([\d.]+[kMG]?)")


@pytest.mark.parametrize("method", ["screened-ea", "factorial"])
def test_optimize_bar_ends_at_100_percent(method: str, tmp_path: Path) -> None:
    from tmo.cli.main import cli

    args = ["optimize", "--method", method, "--evals", "60", "--horizon", "100", "--out", str(tmp_path / "r")]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    bars = [_BAR.search(s) for s in re.split(r"[\r\n]", result.stderr)]
    shown = [m for m in bars if m is not None]
    assert len(shown) >= 2  # the bar moved during the run
    last = shown[-1]
    assert last.group(1) == "100"
    assert last.group(2) == last.group(3)
