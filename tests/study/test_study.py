"""``tmo study``: the tiny end-to-end run on the small floor, caching and resuming, kept sections, data."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pytest

import tmo
from tests.helpers import REPO
from tmo.errors import ConfigError, InputError
from tmo.stats import t_quantile
from tmo.study import TINY, Budget, parse_setups, run_study
from tmo.study.cache import cached
from tmo.study.keep import extract_kept, merge_kept
from tmo.study.published import METHODS, TABLE_II
from tmo.study.report import agreement
from tmo.study.setups import CONFIGS, Setup
from tmo.study.stats import fisher_interval, rankdata, spearman, spearman_interval
from tmo.study.tasks import EVAL_SEED, OPT_SEED

matplotlib.use("Agg")

SPEC = REPO.parent / "shared" / "SPEC.md"
SMALL = parse_setups("small")


def study_cli(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tmo.study", *args], capture_output=True, text=True, cwd=cwd, check=False
    )


def snapshot(folder: Path) -> dict[str, tuple[int, str]]:
    """Every file under ``folder``: modification time and content hash."""
    return {
        str(p.relative_to(folder)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "sessions.json"
    }


def numbers(page: str) -> list[str]:
    """The page without its one line that changes on every invocation."""
    return [line for line in page.splitlines() if not line.startswith("- This invocation:")]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("study")
    out, docs = root / "out", root / "docs"
    outcome = run_study(TINY, SMALL, out=out, docs=docs, threads=1, progress=False)
    return {"root": root, "out": out, "docs": docs, "outcome": outcome, "page": outcome.page.read_text()}


def test_tiny_run_writes_the_page_and_figures(tiny: dict[str, Any]) -> None:
    docs, out, page = tiny["docs"], tiny["out"], tiny["page"]
    assert tiny["outcome"].page == docs / "results.md"
    pngs = sorted(p.name for p in (docs / "img" / "results").iterdir())
    assert pngs == ["qd-small.png", "sweep-small.png"]
    for name in pngs:
        assert (docs / "img" / "results" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"](img/results/{name})" in page
    for folder in ("ea", "ea-greedy", "qd"):
        assert (out / "small" / folder / "config.json").is_file()
    for heading in (
        "## Table II",
        "## Summary statistics",
        "## Throughput against",
        "## Quality",
        "## Speed",
    ):
        assert heading in page
    assert "Budget `tiny`" in page
    assert "tmo study --budget tiny --setups 'small'" in page
    assert "2 cores" in page or "cores (" in page
    # every Table II row of the small floor: 3 configurations x 4 mappings, the study's figures n/a
    rows = [
        line for line in page.splitlines() if line.startswith("| small floor | ") and "n/a | n/a |" in line
    ]
    assert len(rows) >= len(CONFIGS) * len(METHODS)
    assert "<!-- keep:discussion -->" in page
    # the page names its output folder without this machine's folders (tmp_path is outside the working dir)
    assert f"(output folder `{tiny['out'].name}`)" in page
    assert str(tiny["out"].parent) not in page
    assert "keep:scale-out" not in page  # records such as the full-budget run are kept sections of their own


def test_page_numbers_are_the_cached_ones(tiny: dict[str, Any]) -> None:
    res = tiny["outcome"].results["small"]
    cell = json.loads((tiny["out"] / "small" / "table2" / "paper-ea.json").read_text())
    assert cell["key"]["seed"] == EVAL_SEED != OPT_SEED
    assert res["table"]["paper"]["ea"] == cell["result"]
    c = cell["result"]
    assert f"| small floor | EA | {c['throughput']:.2f} ± {c['throughput_se']:.2f} |" in tiny["page"]
    # the table's EA mapping is the EA run's best, re-evaluated with the evaluation seed
    best = np.load(tiny["out"] / "small" / "ea" / "best.npy")
    assert res["mappings"]["ea"] == [int(x) for x in best]
    problem = Setup("small").problem("paper", TINY.horizon)
    again = tmo.evaluate_batch([tmo.Mapping(best, problem)], n_sims=TINY.table_sims, seed=EVAL_SEED)
    assert float(again.mean()[0]) == c["throughput"]


def test_rerun_reuses_every_cache(tiny: dict[str, Any]) -> None:
    before = snapshot(tiny["out"])
    outcome = run_study(TINY, SMALL, out=tiny["out"], docs=tiny["docs"], threads=2, progress=False)
    assert snapshot(tiny["out"]) == before  # no run folder or cache file touched
    assert numbers(outcome.page.read_text()) == numbers(tiny["page"])


def test_interrupted_steps_are_recomputed_identically(tiny: dict[str, Any], tmp_path: Path) -> None:
    out = tmp_path / "out"
    shutil.copytree(tiny["out"], out)
    victims = [out / "small" / "table2" / "published-cluster.json", out / "small" / "sweep" / "ea-20.json"]
    old = [json.loads(v.read_text()) for v in victims]
    for v in victims:
        v.unlink()
    (out / "small" / "ea" / "checkpoint.npz").unlink()  # with its history gone too, the EA run restarts
    (out / "small" / "ea" / "history.csv").unlink()
    run_study(TINY, SMALL, out=out, docs=tmp_path / "docs", threads=1, progress=False)
    for v, o in zip(victims, old, strict=True):
        assert json.loads(v.read_text())["result"] == o["result"]
    new = (tmp_path / "docs" / "results.md").read_text()
    assert new[new.index("## Table II") :] == tiny["page"][tiny["page"].index("## Table II") :]


def test_kept_sections_survive_regeneration(tiny: dict[str, Any], tmp_path: Path) -> None:
    docs = tmp_path / "docs"
    docs.mkdir()
    page = tiny["page"].replace(
        "<!-- keep:discussion -->\n",
        "<!-- keep:discussion -->\nOur own words, **kept**.\n\n| a | b |\n",
    )
    page += "\n<!-- keep:notes -->\nA section the template has no slot for.\n<!-- /keep:notes -->\n"
    (docs / "results.md").write_text(page)
    run_study(TINY, SMALL, out=tiny["out"], docs=docs, threads=1, progress=False)
    new = (docs / "results.md").read_text()
    kept = extract_kept(new)
    assert list(kept) == ["discussion", "notes"]
    assert "Our own words, **kept**.\n\n| a | b |\n" in kept["discussion"]
    assert new.index("## Discussion") < new.index("Our own words") < new.index("A section the template")
    assert new.rstrip().endswith("<!-- /keep:notes -->")
    assert new.count("Our own words") == 1


def test_malformed_kept_sections_are_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="never closed"):
        extract_kept("x\n<!-- keep:a -->\ntext\n")
    with pytest.raises(InputError, match="closes 'a'"):
        extract_kept("<!-- keep:a -->\n<!-- /keep:b -->\n")
    with pytest.raises(InputError, match="not opened"):
        extract_kept("<!-- /keep:a -->\n")
    with pytest.raises(InputError, match="appears twice"):
        extract_kept("<!-- keep:a -->\n<!-- /keep:a -->\n<!-- keep:a -->\n<!-- /keep:a -->\n")
    template = "# t\n<!-- keep:a -->\ndefault\n<!-- /keep:a -->\nend\n"
    assert merge_kept(template, {}) == template
    merged = merge_kept(template, {"a": "<!-- keep:a -->\nmine\n<!-- /keep:a -->"})
    assert merged == "# t\n<!-- keep:a -->\nmine\n<!-- /keep:a -->\nend\n"


def test_a_copied_optimize_run_is_picked_up_as_done(tiny: dict[str, Any], tmp_path: Path) -> None:
    run = tmp_path / "made-by-optimize"
    cli = subprocess.run(
        [
            *(sys.executable, "-m", "tmo.cli", "optimize", "--method", "ea-greedy", "--preset", "published"),
            *("--horizon", str(TINY.horizon), "--evals", str(TINY.ea_evals), "--lam", str(TINY.ea_lam)),
            *(
                "--sims",
                str(TINY.ea_sims),
                "--seed",
                "0",
                "--threads",
                "1",
                "--no-progress",
                "--out",
                str(run),
            ),
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
    )
    assert cli.returncode == 0, cli.stderr
    out = tmp_path / "out"
    shutil.copytree(run, out / "small" / "ea-greedy")
    before = snapshot(out / "small" / "ea-greedy")
    outcome = run_study(TINY, SMALL, out=out, docs=tmp_path / "docs", threads=1, progress=False)
    assert snapshot(out / "small" / "ea-greedy") == before
    best = np.load(run / "best.npy")
    assert outcome.results["small"]["mappings"]["ea-greedy"] == [int(x) for x in best]
    assert outcome.results["small"]["ea"]["ea-greedy"] == tiny["outcome"].results["small"]["ea"][
        "ea-greedy"
    ] | {
        "run_dir": str(out / "small" / "ea-greedy"),
        "elapsed_s": outcome.results["small"]["ea"]["ea-greedy"]["elapsed_s"],
    }


def test_another_run_in_a_run_folder_is_refused(tiny: dict[str, Any], tmp_path: Path) -> None:
    out = tmp_path / "out"
    shutil.copytree(tiny["out"], out)
    other = Budget(**(TINY.to_dict() | {"qd_dims": (10, 10), "ea_lam": 15, "name": "tiny"}))
    (out / "study.json").unlink()
    with pytest.raises(ConfigError, match=r"differing: config\.lam"):
        run_study(other, SMALL, out=out, docs=tmp_path / "docs", progress=False)


def test_sweep_matches_plot_throughput_vs_robots(tiny: dict[str, Any]) -> None:
    from tmo.viz.plots import plot_throughput_vs_robots

    res = tiny["outcome"].results["small"]
    problem = Setup("small").problem("published", TINY.horizon)
    m = tmo.Mapping(np.asarray(res["mappings"]["min-dist"]), problem)
    robots = [p["robots"] for p in res["sweep"]["min-dist"]]
    ax = plot_throughput_vs_robots(problem, {"min-dist": m}, robots, n_sims=TINY.sweep_sims, seed=EVAL_SEED)
    drawn = list(ax.get_lines()[0].get_ydata())
    assert drawn == [p["throughput"] for p in res["sweep"]["min-dist"]]


def test_qd_correlation_is_over_the_archive(tiny: dict[str, Any]) -> None:
    qd = tiny["outcome"].results["small"]["qd"]
    rows = (tiny["out"] / "small" / "qd" / "archive.csv").read_text().splitlines()[1:]
    acd = [float(r.split(",")[3]) for r in rows]
    tp = [float(r.split(",")[4]) for r in rows]
    assert qd["stats"]["n_elites"] == len(rows) == qd["archive_size"]
    rho = spearman(acd, tp)
    assert qd["stats"]["rho_acd"] == rho or (np.isnan(rho) and np.isnan(qd["stats"]["rho_acd"]))


def test_spearman_interval_uses_the_spearman_standard_error() -> None:
    lo, hi = spearman_interval(0.5, 50)
    z, se = np.arctanh(0.5), 1.06 / np.sqrt(47)
    assert (lo, hi) == pytest.approx(
        (np.tanh(z - 1.959963984540054 * se), np.tanh(z + 1.959963984540054 * se))
    )
    assert fisher_interval(0.5, 50) == (lo, hi)
    assert all(np.isnan(spearman_interval(0.5, 3)))
    assert t_quantile(0.975, 9) == pytest.approx(2.2621571627)


def test_spearman_matches_scipy() -> None:
    assert rankdata([3.0, 1.0, 2.0, 1.0]).tolist() == [4.0, 1.5, 3.0, 1.5]
    x = np.arange(10.0)
    assert spearman(x, x**3) == pytest.approx(1.0)
    assert spearman(x, -x) == pytest.approx(-1.0)
    assert np.isnan(spearman([1.0, 2.0], [2.0, 1.0]))
    assert np.isnan(spearman([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]))
    stats = pytest.importorskip("scipy.stats")
    rng = np.random.default_rng(0)
    a, b = rng.integers(0, 5, 40).astype(float), rng.normal(size=40)
    assert spearman(a, b) == pytest.approx(float(stats.spearmanr(a, b).statistic), abs=1e-12)


def _spec_table() -> dict[int, dict[str, tuple[float, float, float, float]]]:
    if not SPEC.is_file():
        pytest.skip(f"{SPEC} is not here")
    text = SPEC.read_text()
    section = text[text.index("## 9.") :]
    labels = {"Cluster Greedy": "cluster", "Min-dist Greedy": "min-dist", "EA": "ea"}
    labels["EA w/ Greedy Initialization"] = "ea-greedy"
    row = re.compile(r"^\| (\d) \| ([^|]+?) \| ([\d.]+) ± ([\d.]+) \| ([\d.]+)% ± ([\d.]+)% \|$", re.M)
    table: dict[int, dict[str, tuple[float, float, float, float]]] = {}
    for k, name, tp, tps, rr, rrs in row.findall(section):
        table.setdefault(int(k), {})[labels[name]] = (float(tp), float(tps), float(rr), float(rrs))
    return table


def test_published_table_is_spec_section_9() -> None:
    spec = _spec_table()
    assert sorted(spec) == [1, 2, 3, 4]
    for k, methods in spec.items():
        assert list(methods) == list(METHODS)
        for m, (tp, tps, rr, rrs) in methods.items():
            p = TABLE_II[k][m]
            assert (p.throughput, p.throughput_se) == (tp, tps)
            assert (p.recirculation, p.recirculation_se) == pytest.approx((rr / 100, rrs / 100), abs=1e-12)


def test_agreement_counts() -> None:
    setups = parse_setups("1 2 3 4")

    def cells(scale_tp: float, scale_rr: float) -> dict[str, dict[str, Any]]:
        out: dict[str, dict[str, Any]] = {}
        for s in setups:
            pub = TABLE_II[s.number or 0]
            one = {
                m: {
                    "throughput": pub[m].throughput * scale_tp,
                    "recirculation": pub[m].recirculation * scale_rr,
                }
                for m in METHODS
            }
            out[s.key] = {"table": dict.fromkeys(CONFIGS, one)}
        return out

    a = agreement(cells(1.07, 0.95), setups)["published"]
    assert (a["n"], a["tp_5"], a["tp_10"], a["rr_10"], a["winner_same"]) == (16, 0, 16, 16, 4)
    assert a["mean_abs_tp"] == pytest.approx(7.0)
    b = agreement(cells(0.97, 1.2), setups)["paper"]
    assert (b["tp_5"], b["tp_10"], b["rr_10"]) == (16, 16, 0)


def test_cache_refuses_another_computation(tmp_path: Path) -> None:
    path = tmp_path / "cell.json"
    first = cached(path, {"n_sims": 2}, lambda: {"x": 1.5})
    assert cached(path, {"n_sims": 2}, lambda: pytest.fail("recomputed"))["result"] == first["result"]
    with pytest.raises(ConfigError, match=r"n_sims \(file 2, requested 3\)"):
        cached(path, {"n_sims": 3}, lambda: {"x": 0.0})
    path.write_text("{not json")
    with pytest.raises(tmo.TmoIOError, match="delete it"):
        cached(path, {"n_sims": 2}, lambda: {"x": 0.0})


def test_budgets_check_their_fields() -> None:
    with pytest.raises(ConfigError, match="table_sims = 0"):
        Budget(**(TINY.to_dict() | {"table_sims": 0, "qd_dims": (10, 10)}))
    with pytest.raises(ConfigError, match="repair_milp = 3 exceeds"):
        Budget(**(TINY.to_dict() | {"repair_milp": 3, "qd_dims": (10, 10)}))
    with pytest.raises(ConfigError, match="unknown setup '5'"):
        parse_setups("1 5")
    with pytest.raises(ConfigError, match="twice"):
        parse_setups("1,1")


def test_bad_command_line_arguments(tmp_path: Path) -> None:
    out = study_cli("--budget", "huge", cwd=tmp_path)
    assert out.returncode == 2
    assert "Invalid value for '--budget'" in out.stderr
    assert "'huge'" in out.stderr
    out = study_cli("--setups", "1 7", cwd=tmp_path)
    assert out.returncode == 2
    assert "--setups" in out.stderr
    assert "unknown setup '7'" in out.stderr
    # an output folder made with another budget
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "study.json").write_text(json.dumps({"format": 1, "budget": {"name": "full"}}))
    out = study_cli("--budget", "tiny", "--setups", "small", "--out", "o", cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr.startswith("error: o holds a study with budget 'full', not 'tiny'")
    assert not (tmp_path / "docs").exists()


def test_registered_in_the_tmo_group() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "tmo.cli", "study", "--help"],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "--budget [smoke|full|tiny]" in out.stdout
    assert "--setups" in out.stdout
    assert "--docs" in out.stdout


def test_a_malformed_page_fails_before_any_work(tmp_path: Path) -> None:
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "results.md").write_text("# old\n<!-- keep:discussion -->\nunfinished\n")
    with pytest.raises(InputError, match="never closed"):
        run_study(TINY, SMALL, out=tmp_path / "out", docs=docs, progress=False)
    assert not (tmp_path / "out").exists()
    assert (docs / "results.md").read_text() == "# old\n<!-- keep:discussion -->\nunfinished\n"


def test_table_scatter_draws_every_published_cell() -> None:
    from matplotlib.figure import Figure

    from tmo.study.figures import draw_table_scatter

    setups = parse_setups("1 3")
    results: dict[str, Any] = {}
    for s in setups:
        pub = TABLE_II[s.number or 0]
        one = {m: {"throughput": pub[m].throughput, "throughput_se": 0.1} for m in METHODS}
        results[s.key] = {"table": dict.fromkeys(CONFIGS, one)}
    axes = draw_table_scatter(Figure(), results, setups)
    assert len(axes) == len(CONFIGS)
    for ax in axes:
        points = [line for line in ax.get_lines() if line.get_linestyle() == "None"]
        assert len(points) == 2 * len(METHODS)
        assert all(line.get_xdata()[0] == line.get_ydata()[0] for line in points)  # on the diagonal
