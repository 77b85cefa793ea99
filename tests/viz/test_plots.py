"""tmo.viz.plots: every picture renders to a PNG without a display and returns its Axes."""

from __future__ import annotations

import csv
import itertools
import json
from collections.abc import Iterator
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
import scipy.stats
from matplotlib.axes import Axes
from matplotlib.colors import to_rgba

import tmo
from tmo.viz import plots


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, 100)


def _save(ax: Axes, path: Path) -> None:
    ax.figure.savefig(path)
    assert path.stat().st_size > 1000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --- plot_mapping ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 6, 11, 30])
def test_top_destination_colours_are_distinct(n: int) -> None:
    problem = tmo.Problem(tmo.Floor.small(), n, 20, 100)
    mapping = tmo.mapping.sampled(problem, seed=1)
    colors = plots.chute_colors(mapping)
    tops = plots.top_destinations(problem)
    assert tops.size == min(10, n - 1)
    assert n - 1 not in tops  # recirculation is never a top destination
    top_chutes = np.isin(mapping.theta, tops)
    # every top destination has a chute in a valid mapping, so its colour shows
    assert len({tuple(c) for c in colors[top_chutes]}) == min(10, n - 1)
    # one colour per destination: chutes of one destination share it
    for d in tops:
        assert len({tuple(c) for c in colors[mapping.theta == d]}) == 1
    # the other destinations are greys, recirculation black, and neither reuses a top colour
    top_set = {tuple(c) for c in colors[top_chutes]}
    for c in colors[~top_chutes & (mapping.theta != n - 1)]:
        assert c[0] == c[1] == c[2]
        assert tuple(c) not in top_set
    assert all(tuple(c) == to_rgba("black") for c in colors[mapping.theta == n - 1])


def test_top_destinations_by_weight() -> None:
    weights = [1, 5, 3, 5, 2, 9]  # recirculation last, heaviest of all, never listed
    problem = tmo.Problem(tmo.Floor.small(), 6, 20, 100, weights=weights)
    assert plots.top_destinations(problem).tolist() == [1, 3, 2, 4, 0]
    assert plots.top_destinations(problem, top=2).tolist() == [1, 3]


def test_plot_mapping_renders(problem: tmo.Problem, tmp_path: Path) -> None:
    mapping = tmo.mapping.cluster(problem)
    ax = plots.plot_mapping(mapping)
    assert isinstance(ax, Axes)
    _save(ax, tmp_path / "mapping.png")
    floor = problem.floor
    image = ax.get_images()[0].get_array()
    assert image is not None
    assert image.shape[:2] == (floor.rows, floor.cols)
    # the chute cells carry the chute colours; row 0 is drawn at the top
    colors = plots.chute_colors(mapping)
    flat = np.asarray(image).reshape(-1, 4)
    np.testing.assert_allclose(flat[floor.chutes], colors)
    assert ax.get_ylim()[0] > ax.get_ylim()[1]
    assert ax.get_aspect() == 1.0
    legend = ax.get_legend()
    assert legend is not None
    labels = [t.get_text() for t in legend.get_texts()]
    assert sum(label.startswith("destination ") for label in labels) == 5
    assert {"recirculation", "workstation", "endpoint", "obstacle"} <= set(labels)


def test_plot_mapping_into_given_axes(problem: tmo.Problem) -> None:
    _, (a, b) = plt.subplots(1, 2)
    assert plots.plot_mapping(tmo.mapping.min_dist(problem), ax=b, legend=False) is b
    assert b.get_legend() is None
    assert not a.get_images()


def test_plot_mapping_study_floor(tmp_path: Path) -> None:
    problem = tmo.Problem.setup(1)
    ax = plots.plot_mapping(tmo.mapping.min_dist(problem))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert sum(label.startswith("destination ") for label in labels) == 10
    assert "other destinations" in labels
    _save(ax, tmp_path / "setup1.png")


def test_floor_image_checks_colours(problem: tmo.Problem) -> None:
    with pytest.raises(tmo.InputError, match="shape"):
        plots.floor_image(problem.floor, np.zeros((3, 4)))


# --- plot_progress --------------------------------------------------------------------------------------

COLUMNS = ["iteration", "evaluations", "best", "mean", "evals_per_s", "elapsed_s"]


def _history() -> list[dict[str, float]]:
    best = [1.0, 1.2, 1.2, 1.5]
    return [
        {"iteration": i, "evaluations": 100 * (i + 1), "best": b, "mean": b - 0.3, "evals_per_s": 50.0,
         "elapsed_s": 2.0 * (i + 1)}
        for i, b in enumerate(best)
    ]  # fmt: skip


def _write_history(path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(_history())


def test_plot_progress_from_rows_file_and_folder(tmp_path: Path) -> None:
    ax = plots.plot_progress(_history(), label="EA", x="evaluations")
    assert isinstance(ax, Axes)
    best, _ = ax.get_lines()
    assert list(best.get_ydata()) == [1.0, 1.2, 1.2, 1.5]
    assert list(best.get_xdata()) == [100, 200, 300, 400]
    assert best.get_label() == "EA: best so far"
    _save(ax, tmp_path / "progress.png")

    run = tmp_path / "run"
    run.mkdir()
    _write_history(run / "history.csv")
    for source in (run, run / "history.csv", str(run)):
        ax = plots.plot_progress(source, x="evaluations")
        assert list(ax.get_lines()[0].get_ydata()) == [1.0, 1.2, 1.2, 1.5]
        np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), [0.7, 0.9, 0.9, 1.2])


def test_plot_progress_two_runs_share_axes() -> None:
    ax = plots.plot_progress(_history(), label="EA", x="evaluations")
    assert plots.plot_progress(_history(), label="MAP-Elites", ax=ax, x="evaluations") is ax
    assert len(ax.get_lines()) == 4


def test_plot_progress_on_timesteps(tmp_path: Path) -> None:
    """The EA's x is evaluations x N_e x T; the screened EA's its own timesteps, with the incumbent's band."""
    from tmo.optim.ea import EAConfig, run_ea
    from tmo.optim.screened import ScreenedEAConfig, run_screened_ea

    problem = tmo.Problem(tmo.Floor.small(), 6, 20, 100)
    run_ea(problem, EAConfig(lam=10, n_sims=2, n_evals=40), out=tmp_path / "ea", progress=False)
    run_screened_ea(problem, ScreenedEAConfig(budget=100_000), out=tmp_path / "sc", progress=False)
    ax = plots.plot_progress(tmp_path / "ea", label="EA")
    evals = [
        float(r["evaluations"])
        for r in csv.DictReader((tmp_path / "ea" / "history.csv").read_text().splitlines())
    ]
    assert list(ax.get_lines()[0].get_xdata()) == [e * 2 * 100 for e in evals]
    assert ax.get_xlabel() == "simulated timesteps"
    assert ax.get_ylabel() == "throughput (tasks per timestep)"
    ax = plots.plot_progress(tmp_path / "sc", label="screened EA", ax=ax)
    rows = list(csv.DictReader((tmp_path / "sc" / "history.csv").read_text().splitlines()))
    assert list(ax.get_lines()[2].get_xdata()) == [float(r["timesteps"]) for r in rows]
    assert len(ax.collections) == 1  # the incumbent's band
    with pytest.raises(tmo.InputError, match="timesteps"):
        plots.plot_progress(_history())


def test_plot_progress_errors(tmp_path: Path) -> None:
    with pytest.raises(tmo.TmoIOError, match="history"):
        plots.plot_progress(tmp_path)
    with pytest.raises(tmo.InputError, match="best"):
        plots.plot_progress([{"evaluations": 1.0, "mean": 2.0}])


# --- plot_archive ---------------------------------------------------------------------------------------


def _write_archive(path: Path, cells: list[tuple[int, int, float]]) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["index_0", "index_1", "amdw", "acd", "throughput", "theta"])
        for i0, i1, tp in cells:
            w.writerow([i0, i1, 10.0 + i0, 3.0 + i1, tp, "0 1 2 3 4 5"])


CELLS = [(0, 0, 1.0), (3, 1, 2.0), (2, 4, 1.5)]


def test_plot_archive_infers_dims(tmp_path: Path) -> None:
    _write_archive(tmp_path / "archive.csv", CELLS)
    ax = plots.plot_archive(tmp_path)
    assert isinstance(ax, Axes)
    data = ax.get_images()[0].get_array()
    assert data is not None
    assert data.shape == (5, 4)  # [ACD cells, AMDW cells]
    assert int(np.ma.count(data)) == 3  # the other cells stay blank
    assert data[1, 3] == 2.0
    assert data[4, 2] == 1.5
    assert ax.get_xlabel().startswith("AMDW")
    assert ax.get_ylabel().startswith("ACD")
    assert len(ax.figure.axes) == 2  # the colour bar
    _save(ax, tmp_path / "archive.png")


def test_plot_archive_dims_and_ranges(tmp_path: Path) -> None:
    """A MAP-Elites run folder records its dims and ranges; the picture reads them through the run folder."""
    pytest.importorskip("ribs")
    from tmo.optim.map_elites import MapElitesConfig, run_map_elites

    run = tmp_path / "run"
    config = MapElitesConfig(lam=10, n_sims=1, n_evals=20, dims=(25, 25), ranges=((5.0, 25.0), (1.0, 9.0)))
    run_map_elites(tmo.Problem(tmo.Floor.small(), 6, 20, 60), config, out=run, progress=False)
    _write_archive(run / "archive.csv", CELLS)
    recorded = json.loads((run / "config.json").read_text())["config"]
    assert recorded["dims"] == [25, 25]
    ax = plots.plot_archive(run / "archive.csv")
    data = ax.get_images()[0].get_array()
    assert data is not None
    assert data.shape == (25, 25)
    assert int(np.ma.count(data)) == 3
    assert ax.get_images()[0].get_extent() == [5.0, 25.0, 1.0, 9.0]
    assert ax.get_xlabel() == "AMDW"
    # other dims than the run's: cell indices, not values
    ax = plots.plot_archive(run, dims=(30, 30))
    assert ax.get_xlabel() == "AMDW (archive cell)"
    with pytest.raises(tmo.InputError, match="dims"):
        plots.plot_archive(run, dims=(3, 3))
    with pytest.raises(tmo.TmoIOError, match="archive"):
        plots.plot_archive(tmp_path / "missing")


def test_plot_archive_of_another_method(tmp_path: Path) -> None:
    from tmo.optim.ea import EAConfig, run_ea

    problem = tmo.Problem(tmo.Floor.small(), 6, 20, 60)
    run_ea(problem, EAConfig(lam=4, n_sims=1, n_evals=8), out=tmp_path / "ea", progress=False)
    _write_archive(tmp_path / "ea" / "archive.csv", CELLS)
    with pytest.raises(tmo.ConfigError, match="only MAP-Elites runs"):
        plots.plot_archive(tmp_path / "ea")


# --- plot_throughput_vs_robots --------------------------------------------------------------------------


def test_plot_throughput_vs_robots(tmp_path: Path) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 6, 10, 60)
    mappings = {"min dist": tmo.mapping.min_dist(problem), "cluster": tmo.mapping.cluster(problem)}
    ax = plots.plot_throughput_vs_robots(problem, mappings, [5, 15], n_sims=3)
    assert isinstance(ax, Axes)
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == ["min dist", "cluster"]
    assert list(lines[0].get_xdata()) == [5, 15]
    # the means are those of evaluate_batch on the replaced problem
    p15 = problem.replace(n_agents=15)
    res = tmo.evaluate_batch([tmo.Mapping(mappings["cluster"].theta, p15)], p15, n_sims=3, seed=0)
    assert lines[1].get_ydata()[1] == pytest.approx(res.mean()[0])
    assert len(ax.collections) == 2  # one interval band per mapping
    _save(ax, tmp_path / "robots.png")


def test_t_quantile() -> None:
    assert plots.t_quantile_975(9) == pytest.approx(2.262, abs=5e-4)
    assert plots.t_quantile_975(1) == pytest.approx(12.706, abs=5e-4)
    # exact: the quantile, not a table or an approximation below it
    for df in (31, 73, 500, 2000):
        assert plots.t_quantile_975(df) == pytest.approx(float(scipy.stats.t.ppf(0.975, df)), rel=1e-12)
    qs = [plots.t_quantile_975(df) for df in range(1, 200)]
    assert all(a >= b for a, b in itertools.pairwise(qs))
    assert qs[-1] > 1.96
    with pytest.raises(tmo.InputError, match="degrees"):
        plots.t_quantile_975(0)
