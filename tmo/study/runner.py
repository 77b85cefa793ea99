"""Runs the whole study (every step resumable), then writes the page and its figures.

:func:`run_study` goes setup by setup: the four mappings (two greedy ones, two EA runs), Table II in three
configurations, the robots sweep, MAP-Elites (setups 1 and 2), speed and repair timings. Every finished step
is in the output folder, so calling it again skips finished work and continues an interrupted run.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from tmo.atomic import atomic_write
from tmo.errors import ConfigError
from tmo.runs import git_revision, package_versions
from tmo.study import tasks
from tmo.study.budgets import Budget
from tmo.study.keep import extract_kept
from tmo.study.setups import CONFIGS, Setup

__all__ = ["StudyOutcome", "collect_setup", "run_study"]


@dataclass(frozen=True)
class StudyOutcome:
    """What :func:`run_study` did.

    Attributes:
        page: The page written (``<docs>/results.md``).
        figures: The figures written.
        results: Per setup key, everything the page shows (JSON data).
        wall_s: Wall time of this call.
        compute_s: Compute time of every step, summed over all sessions that made them.
    """

    page: Path
    figures: list[Path]
    results: dict[str, dict[str, Any]]
    wall_s: float
    compute_s: float


def _check_study_record(out: Path, budget: Budget) -> dict[str, Any]:
    """Writes ``<out>/study.json`` or checks that the folder holds a study of this budget; returns the record.

    The record holds the budget and the git revision and versions of the code that started the folder.
    """
    path = out / "study.json"
    want = budget.to_dict()
    if path.exists():
        try:
            stored = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            raise ConfigError(
                f"{path} is not readable study data ({e}); delete it or use another --out"
            ) from e
        if stored.get("budget") != want:
            raise ConfigError(
                f"{out} holds a study with budget {stored.get('budget', {}).get('name')!r}, not "
                f"{budget.name!r} (or another version of it); use another --out folder (default "
                f"runs/study-{budget.name})"
            )
        return dict(stored)
    record = {"format": 1, "budget": want, "git_revision": git_revision(), "versions": package_versions()}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(path, (json.dumps(record, indent=1) + "\n").encode())
    return record


def _record_session(
    out: Path, budget: Budget, setups: Sequence[Setup], wall_s: float, threads: int | None
) -> list[dict[str, Any]]:
    """Appends this invocation to ``<out>/sessions.json`` (atomically) and returns every invocation so far."""
    path = out / "sessions.json"
    try:
        sessions = json.loads(path.read_text()) if path.exists() else []
    except (OSError, ValueError):
        sessions = []  # the record is informative only; a damaged one starts over
    if not isinstance(sessions, list):
        sessions = []
    sessions.append(
        {
            "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "wall_s": wall_s,
            "setups": [s.key for s in setups],
            "threads": threads,
            "git_revision": git_revision(),
        }
    )
    atomic_write(path, (json.dumps(sessions, indent=1) + "\n").encode())
    return sessions


def _steps(setup: Setup, budget: Budget) -> int:
    n = 2 + len(CONFIGS) * 4 + 4 * len(tasks.sweep_robots(setup, budget)) + 2 + 1
    return n + (2 if setup.has_qd else 0)


class _Steps:
    """The progress over one setup's steps, and the compute time of the steps done."""

    def __init__(self, bar: Any) -> None:
        self.bar, self.compute = bar, 0.0

    def label(self, text: str) -> None:
        self.bar.set_postfix_str(text, refresh=True)

    def done(self, record: dict[str, Any]) -> dict[str, Any]:
        self.compute += float(record.get("elapsed_s", 0.0))
        self.bar.update(1)
        return record


def _ea_runs(
    setup: Setup,
    budget: Budget,
    base: Path,
    steps: _Steps,
    thetas: dict[str, Any],
    threads: int | None,
    progress: bool,
    executor: Executor | None,
) -> dict[str, dict[str, Any]]:
    """The two EA runs (their records; their best mappings go into ``thetas``)."""
    ea: dict[str, dict[str, Any]] = {}
    for method, greedy in (("ea", False), ("ea-greedy", True)):
        steps.label(method)
        rec = steps.done(
            tasks.ea_run(
                setup,
                budget,
                base / method,
                greedy=greedy,
                threads=threads,
                progress=progress,
                executor=executor,
            )
        )
        ea[method] = {k: v for k, v in rec.items() if k != "theta"}
        thetas[method] = rec["theta"]
    return ea


def _table(
    setup: Setup, budget: Budget, out: Path, steps: _Steps, thetas: dict[str, Any], threads: int | None
) -> dict[str, dict[str, Any]]:
    """Table II's cells: every configuration x method."""
    table: dict[str, dict[str, Any]] = {}
    for config in CONFIGS:
        steps.label(f"table II, {config}")
        table[config] = {
            m: steps.done(
                tasks.table_cell(
                    setup, budget, out, config=config, method=m, theta=thetas[m], threads=threads
                )
            )["result"]
            for m in tasks.all_methods()
        }
    return table


def _sweep(
    setup: Setup, budget: Budget, out: Path, steps: _Steps, thetas: dict[str, Any], threads: int | None
) -> dict[str, list[dict[str, Any]]]:
    """The robots sweep of every method."""
    steps.label("robots sweep")
    return {
        m: [
            {"robots": k}
            | steps.done(
                tasks.sweep_point(setup, budget, out, method=m, theta=thetas[m], robots=k, threads=threads)
            )["result"]
            for k in tasks.sweep_robots(setup, budget)
        ]
        for m in tasks.all_methods()
    }


def _qd(
    setup: Setup,
    budget: Budget,
    out: Path,
    steps: _Steps,
    threads: int | None,
    progress: bool,
    executor: Executor | None,
) -> dict[str, Any]:
    """The MAP-Elites run, its archive's statistics and its best elite re-evaluated."""
    steps.label("MAP-Elites")
    qd_folder = out / setup.folder / "qd"
    run = steps.done(
        tasks.qd_run(setup, budget, qd_folder, threads=threads, progress=progress, executor=executor)
    )
    best = steps.done(tasks.qd_best_eval(setup, budget, out, theta=run["theta"], threads=threads))
    return run | {"stats": tasks.qd_summary(qd_folder), "best_eval": best["result"]}


def collect_setup(
    setup: Setup,
    budget: Budget,
    out: Path,
    *,
    threads: int | None,
    progress: bool,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Runs (or reads) every step of one setup and returns what the page shows.

    Args:
        setup: The setup.
        budget: The budget.
        out: The study's output folder.
        threads: Threads of the optimisers and evaluations (None: all cores); the speed section always
            measures 1 and 2 threads.
        progress: Show tqdm bars (the optimisers' and one over this setup's steps) on stderr.
        executor: Where the EA and MAP-Elites runs evaluate their batches (None: here); the re-evaluations
            and timings always run here.

    Returns:
        JSON data: ``problem``, ``mappings`` (method -> theta), ``ea``, ``table`` (config -> method ->
        cell), ``sweep`` (method -> points), ``qd`` (or None), ``speed`` (threads -> record), ``repair``,
        ``compute_s``.
    """
    base = out / setup.folder
    prob = setup.problem("published", budget.horizon)
    steps = _Steps(
        tqdm(
            total=_steps(setup, budget),
            desc=f"study {setup.label}",
            unit="step",
            file=sys.stderr,
            disable=not progress,
            dynamic_ncols=True,
        )
    )
    try:
        thetas = {m: tasks.greedy_theta(setup, budget, m) for m in ("cluster", "min-dist")}
        ea = _ea_runs(setup, budget, base, steps, thetas, threads, progress, executor)
        table = _table(setup, budget, out, steps, thetas, threads)
        sweep = _sweep(setup, budget, out, steps, thetas, threads)
        qd = _qd(setup, budget, out, steps, threads, progress, executor) if setup.has_qd else None
        steps.label("speed")
        speed = {str(t): steps.done(tasks.speed(setup, budget, out, n_threads=t))["result"] for t in (1, 2)}
        steps.label("repair")
        repair = steps.done(tasks.repair_timing(setup, budget, out))["result"]
    finally:
        steps.bar.close()
    compute = steps.compute
    return {
        "setup": setup.key,
        "problem": {
            "floor": prob.floor.name,
            "n_chutes": prob.n_chutes,
            "n_destinations": prob.n_destinations,
            "n_agents": prob.n_agents,
            "horizon": prob.horizon,
        },
        "mappings": thetas,
        "ea": ea,
        "table": table,
        "sweep": sweep,
        "qd": qd,
        "speed": speed,
        "repair": repair,
        "compute_s": compute,
    }


def machine_info() -> dict[str, Any]:
    """Cores, CPU model, tmo and package versions, git revision of the code that ran."""
    import os
    import platform

    model = None
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cores = os.cpu_count()
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cores
    return {
        "cores": cores,
        "usable_cores": usable,
        "cpu": model or platform.processor() or "unknown",
        "platform": platform.platform(),
        "versions": package_versions(),
        "git_revision": git_revision(),
    }


def run_study(
    budget: Budget,
    setups: Sequence[Setup],
    *,
    out: Path,
    docs: Path,
    threads: int | None = None,
    progress: bool = True,
    executor: Executor | None = None,
) -> StudyOutcome:
    """Runs (or resumes) the study and writes ``<docs>/results.md`` and its figures.

    Args:
        budget: The budget (:data:`tmo.study.budgets.BUDGETS`).
        setups: The setups to run, in page order.
        out: The output folder (run folders and cached steps); a folder made with another budget is refused.
        docs: The documentation folder: the page is ``<docs>/results.md``, figures go to
            ``<docs>/img/results/``. Hand-written ``<!-- keep:NAME -->`` sections of an existing page are
            kept.
        threads: Threads of optimisers and evaluations (None: all cores); results do not depend on it.
        progress: Show progress bars on stderr.
        executor: Where the optimisers evaluate their batches (e.g. a Dask ``Client.get_executor()``;
            None: here). Results do not depend on it.

    Returns:
        The :class:`StudyOutcome`.

    Raises:
        ConfigError: If ``out`` holds a study of another budget, or a run or cached step there differs from
            the one requested.
        TmoIOError: If a file cannot be read or written.
    """
    from tmo.study.figures import write_figures
    from tmo.study.report import write_page

    t0 = time.perf_counter()
    if not setups:
        raise ConfigError("no setups to run; give at least one (e.g. --setups '1 2 3 4')")
    out = Path(out)
    page_path = Path(docs) / "results.md"
    if page_path.exists():  # a malformed kept section fails now, not after hours of work
        extract_kept(page_path.read_text(), str(page_path))
    record = _check_study_record(out, budget)
    results = {
        s.key: collect_setup(s, budget, out, threads=threads, progress=progress, executor=executor)
        for s in setups
    }
    figures = write_figures(results, setups, Path(docs) / "img" / "results", budget)
    compute_s = sum(float(r["compute_s"]) for r in results.values())
    wall_s = time.perf_counter() - t0
    sessions = _record_session(out, budget, setups, wall_s, threads)
    page = write_page(
        Path(docs) / "results.md",
        results=results,
        setups=setups,
        budget=budget,
        machine=machine_info() | {"started_revision": record.get("git_revision")},
        figures=figures,
        out=out,
        wall_s=wall_s,
        compute_s=compute_s,
        threads=threads,
        sessions=sessions,
    )
    return StudyOutcome(page=page, figures=figures, results=results, wall_s=wall_s, compute_s=compute_s)
