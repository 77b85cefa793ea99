"""The study's steps: optimisation runs, Table II cells, sweep points, MAP-Elites, speed and repair timings.

Every step is resumable. The EA and MAP-Elites runs live in their own run folders under the output folder
(``<out>/<setup>/ea``, ``ea-greedy``, ``qd``), created by :func:`tmo.optim.ea.run_ea` /
:func:`tmo.optim.map_elites.run_map_elites` and resumed with their ``resume=``; every evaluation step is one
JSON file
(:func:`tmo.study.cache.cached`). Optimisation uses master seed :data:`OPT_SEED`; every re-evaluation (Table
II, sweep, MAP-Elites' best, speed) uses :data:`EVAL_SEED`, so the reported figures are not biased by the
selection the optimisers made on their own simulations. Each mapping is evaluated on its own with index 0:
all mappings see the same random streams (common random numbers).
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import time
from collections.abc import Callable
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo._core import Problem
from tmo.evaluate import evaluate_batch
from tmo.mapping import Mapping, cluster, find_cbc, is_valid, min_dist, repair
from tmo.optim.ea import EAConfig, run_ea
from tmo.problem import problem_to_dict
from tmo.runs import RunFolder
from tmo.study.budgets import Budget
from tmo.study.cache import cached, theta_sha
from tmo.study.published import METHODS
from tmo.study.setups import CONFIGS, Setup
from tmo.study.stats import fisher_interval, spearman

__all__ = [
    "EVAL_SEED",
    "OPT_SEED",
    "Step",
    "ea_config",
    "ea_run",
    "qd_config",
    "qd_run",
    "qd_summary",
    "repair_timing",
    "speed",
    "sweep_point",
    "sweep_robots",
    "table_cell",
]

#: Master seed of every optimisation run (the study's seed 0).
OPT_SEED = 0
#: Master seed of every re-evaluation: differs from :data:`OPT_SEED`, so re-scores are unbiased.
EVAL_SEED = 20_251_214

#: Reports one finished step (its description) to the progress display.
Step = Callable[[str], None]


def _problem_sha(problem: Problem) -> str:
    text = json.dumps(problem_to_dict(problem), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _summary(res: Any) -> dict[str, Any]:
    """Mean, standard error and per-simulation values of throughput and recirculation rate."""
    return {
        "n_sims": int(res.n_sims),
        "throughput": float(res.mean("throughput")[0]),
        "throughput_se": float(res.sem("throughput")[0]),
        "recirculation": float(res.mean("recirculation_rate")[0]),
        "recirculation_se": float(res.sem("recirculation_rate")[0]),
        "throughput_sims": [float(x) for x in res.throughput[0]],
        "recirculation_sims": [float(x) for x in res.recirculation_rate[0]],
    }


# --- optimisation runs --------------------------------------------------------------------------------------


def _finished_run(
    folder: Path, *, kind: str, config: dict[str, Any], seed: int, problem: Problem, n_evals: int
) -> tuple[dict[str, Any], list[dict[str, Any]]] | None:
    """The checkpoint of a finished run in ``folder`` (checked to be the requested run), else None.

    Reading a finished run this way leaves its folder untouched (resuming it would rewrite some files).

    Raises:
        ConfigError: If ``folder`` holds another run (:meth:`tmo.runs.RunFolder.check_matches`).
    """
    if not (folder / "config.json").exists():
        return None
    run = RunFolder.open(folder)
    run.check_matches(kind=kind, config=config, seed=seed, problem=problem, ignore=("n_threads",))
    loaded = run.load_checkpoint()
    if loaded is None or int(loaded.state.get("n_evals", -1)) < n_evals:
        return None
    return loaded.state, [dict(row) for row in loaded.history]


def _run_record(
    theta: Any,
    best: float,
    n_evals: int,
    elapsed_s: float,
    config: dict[str, Any],
    folder: Path,
    **extra: float | int,
) -> dict[str, Any]:
    """What a task reports of an optimisation run: its best mapping and estimate, size, time and folder."""
    head = {"theta": [int(x) for x in theta], "best_throughput": float(best), "n_evals": int(n_evals)}
    return head | extra | {"elapsed_s": float(elapsed_s), "config": config, "run_dir": str(folder)}


def _elapsed(res: Any) -> float:
    """The wall time a finished run's history records (0 for a run with no iteration)."""
    return float(res.history[-1]["elapsed_s"]) if res.history else 0.0


def ea_config(setup: Setup, budget: Budget, *, greedy: bool, threads: int | None) -> EAConfig:
    """The EA's configuration: the budget's lambda, N_e and N_eval (by floor size), seed :data:`OPT_SEED`."""
    return EAConfig(
        lam=budget.ea_lam,
        n_sims=budget.ea_sims,
        n_evals=budget.ea_evals_for(setup.large),
        greedy_init=greedy,
        seed=OPT_SEED,
        n_threads=threads,
    )


def ea_run(
    setup: Setup,
    budget: Budget,
    folder: Path,
    *,
    greedy: bool,
    threads: int | None,
    progress: bool,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Runs, resumes or (when finished) reads the EA run in ``folder``, under preset ``published``.

    A folder with a ``config.json`` is resumed (:func:`tmo.optim.ea.run_ea` with ``resume=``), so a finished
    run
    copied there (e.g. made by ``tmo optimize --method ea-greedy --setup 2 --preset published --evals 10000
    --lam 100 --sims 5 --seed 0``) is picked up as done; otherwise the run starts in ``folder``. With
    ``executor`` its batches run there (:mod:`tmo.parallel`; the result is the same).

    Returns:
        ``theta`` (the best mapping), ``best_throughput`` (the run's own estimate), ``n_evals``, ``elapsed_s``
        (wall time of all its sessions), ``config`` and ``run_dir``.

    Raises:
        ConfigError: If ``folder`` holds another run (other budget, seed or problem).
    """
    problem = setup.problem("published", budget.horizon)
    config = ea_config(setup, budget, greedy=greedy, threads=threads)
    cfg = config.to_dict() | {"n_threads": None}
    done = _finished_run(
        folder, kind="ea", config=cfg, seed=OPT_SEED, problem=problem, n_evals=config.n_evals
    )
    if done is not None and "best_theta" in done[0]:
        state = done[0]
        return _run_record(
            state["best_theta"], state["best_throughput"], state["n_evals"], state["elapsed_s"], cfg, folder
        )
    resume = folder if (folder / "config.json").exists() else None
    res = run_ea(
        problem, config, out=None if resume else folder, resume=resume, progress=progress, executor=executor
    )
    return _run_record(res.best.theta, res.best_throughput, res.n_evals, _elapsed(res), cfg, folder)


def qd_config(budget: Budget, threads: int | None) -> Any:
    """MAP-Elites' configuration: the budget's lambda, N_e, N_eval and dims, seed :data:`OPT_SEED`."""
    from tmo.optim.map_elites import MapElitesConfig

    return MapElitesConfig(
        lam=budget.qd_lam,
        n_sims=budget.qd_sims,
        n_evals=budget.qd_evals,
        dims=budget.qd_dims,
        seed=OPT_SEED,
        n_threads=threads,
    )


def qd_run(
    setup: Setup,
    budget: Budget,
    folder: Path,
    *,
    threads: int | None,
    progress: bool,
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Runs, resumes or reads the MAP-Elites run in ``folder`` (AMDW x ACD, preset ``published``).

    With ``executor`` its batches run there (:mod:`tmo.parallel`; the result is the same).

    Returns:
        ``theta`` (the archive's best), ``best_throughput``, ``n_evals``, ``archive_size``, ``coverage``,
        ``elapsed_s``, ``config`` and ``run_dir``.
    """
    from tmo.optim.map_elites import default_ranges, run_map_elites

    problem = setup.problem("published", budget.horizon)
    config = qd_config(budget, threads)
    cfg = config.to_dict() | {"n_threads": None}
    resolved = cfg | {"ranges": default_ranges(problem, config.top_share)}
    done = _finished_run(
        folder, kind="map-elites", config=resolved, seed=OPT_SEED, problem=problem, n_evals=config.n_evals
    )
    if done is not None and done[1]:
        state, history = done
        last = history[-1]
        theta = np.load(folder / "best.npy")
        archive = {"archive_size": int(last["archive_size"]), "coverage": float(last["coverage"])}
        return _run_record(theta, last["best"], state["n_evals"], state["elapsed_s"], cfg, folder, **archive)
    resume = folder if (folder / "config.json").exists() else None
    res = run_map_elites(
        problem, config, out=None if resume else folder, resume=resume, progress=progress, executor=executor
    )
    archive = {"archive_size": int(res.archive_size), "coverage": float(res.coverage)}
    best = res.best_throughput
    return _run_record(res.best.theta, best, res.n_evals, _elapsed(res), cfg, folder, **archive)


def qd_summary(folder: Path) -> dict[str, Any]:
    """Rank correlations over the elites of a MAP-Elites run's ``archive.csv`` (numpy only).

    Returns:
        ``n_elites``, Spearman's rho of ACD and of AMDW with the elites' throughput (their run estimates)
        with approximate 95% intervals, and the throughput range.
    """
    with (folder / "archive.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    amdw = np.array([float(r["amdw"]) for r in rows])
    acd = np.array([float(r["acd"]) for r in rows])
    tp = np.array([float(r["throughput"]) for r in rows])
    rho_acd, rho_amdw = spearman(acd, tp), spearman(amdw, tp)
    return {
        "n_elites": len(rows),
        "rho_acd": rho_acd,
        "rho_acd_ci": list(fisher_interval(rho_acd, len(rows))),
        "rho_amdw": rho_amdw,
        "rho_amdw_ci": list(fisher_interval(rho_amdw, len(rows))),
        "throughput_min": float(tp.min()) if tp.size else float("nan"),
        "throughput_max": float(tp.max()) if tp.size else float("nan"),
        "acd_min": float(acd.min()) if acd.size else float("nan"),
        "acd_max": float(acd.max()) if acd.size else float("nan"),
    }


def greedy_theta(setup: Setup, budget: Budget, method: str) -> list[int]:
    """The cluster or min-dist greedy mapping under preset ``published`` (the EA's problem)."""
    problem = setup.problem("published", budget.horizon)
    m = cluster(problem) if method == "cluster" else min_dist(problem)
    return [int(x) for x in m.theta]


# --- evaluation steps ---------------------------------------------------------------------------------------


def table_cell(
    setup: Setup,
    budget: Budget,
    out: Path,
    *,
    config: str,
    method: str,
    theta: list[int],
    threads: int | None,
) -> dict[str, Any]:
    """One Table II cell: ``budget.table_sims`` simulations of ``theta`` at N_a under ``config`` (cached)."""
    problem = setup.problem(config, budget.horizon)
    key = {
        "step": "table2",
        "setup": setup.key,
        "config": config,
        "method": method,
        "problem": _problem_sha(problem),
        "theta": theta_sha(theta),
        "n_sims": budget.table_sims,
        "seed": EVAL_SEED,
    }

    def compute() -> dict[str, Any]:
        res = evaluate_batch(
            [Mapping(np.asarray(theta), problem)], n_sims=budget.table_sims, seed=EVAL_SEED, n_threads=threads
        )
        return _summary(res)

    return cached(out / setup.folder / "table2" / f"{config}-{method}.json", key, compute)


def sweep_robots(setup: Setup, budget: Budget) -> list[int]:
    """The sweep's robot counts: the setup's range, or ``budget.sweep_points`` of it evenly spread."""
    full = setup.robots_range()
    if budget.sweep_points is None or budget.sweep_points >= len(full):
        return full
    idx = np.unique(np.round(np.linspace(0, len(full) - 1, budget.sweep_points)).astype(int))
    return [full[i] for i in idx]


def sweep_point(
    setup: Setup,
    budget: Budget,
    out: Path,
    *,
    method: str,
    theta: list[int],
    robots: int,
    threads: int | None,
) -> dict[str, Any]:
    """One sweep point: ``budget.sweep_sims`` simulations with ``robots`` robots, preset ``published``.

    The same streams as :func:`tmo.viz.plots.plot_throughput_vs_robots` with ``seed=EVAL_SEED`` (each mapping
    on
    its own, index 0), so its figure would show the same numbers.
    """
    problem = setup.problem("published", budget.horizon).replace(n_agents=robots)
    key = {
        "step": "sweep",
        "setup": setup.key,
        "method": method,
        "robots": robots,
        "problem": _problem_sha(problem),
        "theta": theta_sha(theta),
        "n_sims": budget.sweep_sims,
        "seed": EVAL_SEED,
    }

    def compute() -> dict[str, Any]:
        m = Mapping(np.asarray(theta), problem)
        return _summary(
            evaluate_batch([m], problem, n_sims=budget.sweep_sims, seed=EVAL_SEED, n_threads=threads)
        )

    return cached(out / setup.folder / "sweep" / f"{method}-{robots}.json", key, compute)


def qd_best_eval(
    setup: Setup, budget: Budget, out: Path, *, theta: list[int], threads: int | None
) -> dict[str, Any]:
    """Re-evaluates MAP-Elites' best mapping like a Table II cell (preset ``published``, fresh seed)."""
    problem = setup.problem("published", budget.horizon)
    key = {
        "step": "qd-best",
        "setup": setup.key,
        "problem": _problem_sha(problem),
        "theta": theta_sha(theta),
        "n_sims": budget.table_sims,
        "seed": EVAL_SEED,
    }

    def compute() -> dict[str, Any]:
        m = Mapping(np.asarray(theta), problem)
        return _summary(evaluate_batch([m], n_sims=budget.table_sims, seed=EVAL_SEED, n_threads=threads))

    return cached(out / setup.folder / "qd-best.json", key, compute)


def speed(setup: Setup, budget: Budget, out: Path, *, n_threads: int) -> dict[str, Any]:
    """Simulations per second of the min-dist mapping at N_a with ``n_threads`` threads (cached).

    One untimed simulation first warms the caches; then ``budget.speed_sims`` simulations are timed in one
    :func:`tmo.evaluate_batch` call. The load average at the time is recorded (the machine may be shared).
    """
    problem = setup.problem("published", budget.horizon)
    theta = greedy_theta(setup, budget, "min-dist")
    key = {
        "step": "speed",
        "setup": setup.key,
        "problem": _problem_sha(problem),
        "theta": theta_sha(theta),
        "n_sims": budget.speed_sims,
        "n_threads": n_threads,
        "seed": EVAL_SEED,
    }

    def compute() -> dict[str, Any]:
        m = Mapping(np.asarray(theta), problem)
        evaluate_batch([m], n_sims=1, seed=EVAL_SEED, n_threads=1)
        t0 = time.perf_counter()
        evaluate_batch([m], n_sims=budget.speed_sims, seed=EVAL_SEED, n_threads=n_threads)
        dt = time.perf_counter() - t0
        return {
            "n_sims": budget.speed_sims,
            "n_threads": n_threads,
            "seconds": dt,
            "per_sim_s": dt / budget.speed_sims,
            "sims_per_s": budget.speed_sims / dt,
            "robot_steps_per_s": budget.speed_sims * problem.n_agents * problem.horizon / dt,
            "loadavg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        }

    return cached(out / setup.folder / "speed" / f"threads{n_threads}.json", key, compute)


def repair_timing(setup: Setup, budget: Budget, out: Path) -> dict[str, Any]:
    """Times ``tmo.repair(theta, problem, method="flow")`` and ``"milp"`` on random invalid mappings (cached).

    The mappings are uniform random destinations per chute (seeded by :data:`EVAL_SEED`), redrawn until
    invalid. Both methods must change the same (fewest) number of chutes; ``agree`` says whether they did.
    """
    problem = setup.problem("published", budget.horizon)
    key = {
        "step": "repair",
        "setup": setup.key,
        "problem": _problem_sha(problem),
        "n_flow": budget.repair_flow,
        "n_milp": budget.repair_milp,
        "seed": EVAL_SEED,
    }

    def compute() -> dict[str, Any]:
        rng = np.random.default_rng(EVAL_SEED)
        thetas: list[npt.NDArray[np.int64]] = []
        while len(thetas) < budget.repair_flow:
            theta = rng.integers(0, problem.n_destinations, problem.n_chutes).astype(np.int64)
            if not is_valid(theta, problem):
                thetas.append(theta)
        flow_s, flow_changed = [], []
        for theta in thetas:
            t0 = time.perf_counter()
            fixed = repair(theta, problem, method="flow")
            flow_s.append(time.perf_counter() - t0)
            assert isinstance(fixed, Mapping)
            flow_changed.append(int((fixed.theta != theta).sum()))
        milp_s: list[float] = []
        milp_changed: list[int] = []
        cbc = find_cbc()
        if cbc is not None:
            for theta in thetas[: budget.repair_milp]:
                t0 = time.perf_counter()
                fixed = repair(theta, problem, method="milp")
                milp_s.append(time.perf_counter() - t0)
                assert isinstance(fixed, Mapping)
                milp_changed.append(int((fixed.theta != theta).sum()))
        return {
            "n_flow": len(flow_s),
            "flow_s": flow_s,
            "flow_changed": flow_changed,
            "n_milp": len(milp_s),
            "milp_s": milp_s,
            "milp_changed": milp_changed,
            "milp_available": cbc is not None,
            "agree": milp_changed == flow_changed[: len(milp_changed)],
        }

    return cached(out / setup.folder / "repair.json", key, compute)


def all_configs() -> tuple[str, ...]:
    """Table II's configurations, in page order."""
    return tuple(CONFIGS)


def all_methods() -> tuple[str, ...]:
    """Table II's mappings, in the study's order."""
    return METHODS
