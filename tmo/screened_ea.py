"""The screened EA: a (1 + lambda) EA with screening, honest re-evaluation and a timestep budget.

An improvement on the study's EA (Zhang, Barbosa, Pecora, Li, MRS 2025; :mod:`tmo.ea`), built from standard
ideas for noisy evolutionary search: re-evaluating the incumbent so that its estimate is not the maximum of
noisy draws (Arnold and Beyer, "A general noise model and its effects on evolution strategy performance",
IEEE TEC 2006), and racing, i.e. spending few simulations on every child and more only on promising ones
(Heidrich-Meisner and Igel, "Hoeffding and Bernstein races for selecting policies in evolutionary direct
policy search", ICML 2009), and control variates: with ``control_variates`` every throughput has the part
explained by the closed-time noise its simulation drew taken out (:mod:`tmo.controls`; Glasserman, "Monte
Carlo Methods in Financial Engineering", Springer 2004, ch. 4.1), so every step below works on estimates
with less variance and no bias.

1. **Start**: the min-dist and cluster greedy mappings (``greedy_init``) plus sampled ones (striped ones,
   :mod:`tmo.mapping.striped`, with ``striped_start``), ``n_start`` in all, go through steps 3-4 below; the
   best promoted one is the incumbent.
2. **Children**: ``lam`` children of the incumbent, each by one operator of :mod:`tmo.screened_ops` drawn
   with probabilities ``operator_weights``, repaired; a child equal to the parent or to a sibling is drawn
   again (up to 20 times).
3. **Screening**: every child gets ``screen_sims`` simulations at horizon ``screen_horizon`` (None: the
   problem's T).
4. **Promotion**: the ``n_promote`` best by screening mean get ``n_sims`` fresh full-horizon simulations;
   their estimates are the means of these only (the screening selected them, so its draws are biased
   upwards), unless ``reuse_screen`` and the screening ran at the full horizon.
5. **Incumbent**: gets ``incumbent_sims`` fresh full-horizon simulations each iteration while it has fewer
   than ``max_incumbent_sims``; its estimate is the mean of all of them.
   With ``merge_top``, one more candidate gets ``n_sims`` fresh simulations: the incumbent with the changes
   of the ``merge_top`` best-screened children applied together (:func:`tmo.screened_ops.merge_changes`),
   repaired.
6. **Replacement**: the best promoted child (or the merged one) replaces the incumbent if its mean is
   higher; when the lead is below ``close_z`` standard errors, the child first gets ``close_sims`` more
   simulations and must still lead. With ``elite_pool``, the replaced incumbent is kept with its
   simulations (the ``elite_pool - 1`` best-estimated ones are), and whenever a kept one's mean is above
   the incumbent's (a challenger that won by a lucky draw falls back as its re-evaluations come in), the
   two trade places: the search returns to the better-supported mapping.
7. **Budget**: every simulation the method runs costs its horizon in *simulated timesteps*; an iteration
   starts only if its worst-case cost fits into what is left of ``budget``.

Seeds: one ``np.random.default_rng(seed)`` draws the population, operators and mutations; every call of
:func:`tmo.evaluate_batch` uses master seed ``seed`` and a fresh range of mapping indices (``index_offset``
= rows simulated before), so no random stream is ever used twice. The state is checkpointed after every
iteration and a resumed run ends with exactly the result of an uninterrupted one.
"""

from __future__ import annotations

import math
import sys
import time
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from tqdm import tqdm

from tmo._core import Problem
from tmo.controls import ControlVariate, noise_controls
from tmo.ea import OptimResult
from tmo.errors import ClusterError, ConfigError, TmoIOError
from tmo.evaluate import evaluate_batch
from tmo.mapping import Mapping, check_feasible, repair_array
from tmo.mutation import initial_population
from tmo.runs import RunFolder, resume_config
from tmo.screened_config import ScreenedEAConfig
from tmo.screened_ops import MERGED, OPERATORS, Operators, merge_changes
from tmo.surrogate import GeoFeatures, RidgeSurrogate

__all__ = ["KIND", "ScreenedEAConfig", "ScreenedResult", "run_screened_ea"]

#: The run folder kind of screened-EA runs.
KIND = "screened-ea"
#: Configuration keys that do not change a run's result.
RESULT_NEUTRAL = ("n_threads",)
_STATE_KEYS = (
    "incumbent",
    "incumbent_sims",
    "rng_state",
    "next_index",
    "timesteps",
    "n_evals",
    "elapsed_s",
    "incumbents",
    "credit",
)
#: Per-iteration decay of the operators' counts with ``adaptive``.
ADAPT_DECAY = 0.95
#: Tries to draw a child that differs from the parent and its siblings.
_REDRAWS = 20

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class ScreenedResult(OptimResult):
    """The result of :func:`run_screened_ea`: an :class:`tmo.ea.OptimResult` with the budget spent.

    ``best_throughput`` is the incumbent's estimate: the mean of all full-horizon simulations it got, every
    one from a fresh stream. ``n_evals`` counts the mappings screened (start population included).

    Attributes:
        timesteps: Simulated timesteps spent (never more than the configured budget).
        incumbents: ``(timesteps, evaluations, theta)`` each time the incumbent changed (the first entry is
            the start's incumbent): the incumbent after ``timesteps`` spent is the last entry at or below it.
    """

    timesteps: int = 0
    incumbents: tuple[tuple[int, int, IntArray], ...] = ()


class _Sims:
    """Runs batches of simulations on fresh streams and counts the timesteps they cost."""

    def __init__(
        self,
        problem: Problem,
        config: ScreenedEAConfig,
        next_index: int,
        timesteps: int,
        executor: Executor | None,
    ) -> None:
        self.full, self.executor = problem, executor
        h = config.screen_horizon
        self.screen = problem if h is None or h == problem.horizon else problem.replace(horizon=h)
        self.config = config
        self.next_index, self.timesteps, self.sim_s = next_index, timesteps, 0.0
        # without closure noise the controls are all 0: nothing to record or adjust
        noisy = problem.config.closed_noise_mean > 0
        self.cv = ControlVariate() if config.control_variates and noisy else None

    def run(self, thetas: IntArray, n_sims: int, *, screen: bool = False) -> npt.NDArray[np.float64]:
        prob = self.screen if screen else self.full
        t0 = time.monotonic()
        res = evaluate_batch(
            thetas,
            prob,
            n_sims=n_sims,
            seed=self.config.seed,
            index_offset=self.next_index,
            n_threads=self.config.n_threads,
            executor=self.executor,
            record_usage=self.cv is not None,
        )
        self.sim_s += time.monotonic() - t0
        self.next_index += len(thetas)
        self.timesteps += len(thetas) * n_sims * prob.horizon
        tp = np.asarray(res.throughput, dtype=np.float64)
        if self.cv is None or (screen and prob is not self.full):
            return tp
        assert res.chute_noise_excess is not None
        assert res.chute_noise_excess_late is not None
        x = noise_controls(prob, thetas, res.chute_noise_excess, res.chute_noise_excess_late)
        adjusted = self.cv.adjust(tp, x)  # with the coefficients fitted before this batch
        self.cv.update(tp, x)
        return adjusted


class _Ranker:
    """The surrogate of ``surrogate_pool``: picks the children to screen and learns from their screening."""

    def __init__(self, problem: Problem, config: ScreenedEAConfig) -> None:
        self.feats, self.lam = GeoFeatures(problem), config.lam
        self.model = RidgeSurrogate(min_rows=4 * config.lam)
        self._key: bytes | None = None
        self._rows = np.zeros(0)

    def select(
        self, parent: IntArray, thetas: IntArray, ops_used: list[int]
    ) -> tuple[IntArray, list[int], npt.NDArray[np.float64]]:
        """The ``lam`` children ranked best (the first ``lam`` until the model is fitted), in row order.

        Returns them with their operators and feature differences to ``parent``.
        """
        if parent.tobytes() != self._key:
            self._key, self._rows = parent.tobytes(), self.feats.per_destination(parent)
        deltas = np.array([self.feats.child_delta(parent, self._rows, t) for t in thetas])
        if self.model.ready() and len(thetas) > self.lam:
            keep = np.sort(np.argsort(-self.model.predict(deltas), kind="stable")[: self.lam])
        else:
            keep = np.arange(min(self.lam, len(thetas)))
        return thetas[keep], [ops_used[int(i)] for i in keep], deltas[keep]

    def learn(
        self, deltas: npt.NDArray[np.float64], screened: npt.NDArray[np.float64], parent: float
    ) -> None:
        """Adds the screened children: feature differences against throughput differences to the parent."""
        for d, y in zip(deltas, screened, strict=True):
            self.model.add(d, float(y) - parent)


def _worst_cost(problem: Problem, config: ScreenedEAConfig, first: bool) -> int:
    """The most timesteps one iteration (``first``: the start) can spend."""
    t = problem.horizon
    ts = t if config.screen_horizon is None else config.screen_horizon
    extra = config.n_sims - (config.screen_sims if ts == t and config.reuse_screen else 0)
    rows = config.start_size if first else config.lam
    cost = rows * config.screen_sims * ts + config.n_promote * max(extra, 0) * t
    if not first:
        cost += (config.incumbent_sims + config.close_sims + (config.n_sims if config.merge_top else 0)) * t
    return cost


def _children(
    parent: IntArray,
    problem: Problem,
    config: ScreenedEAConfig,
    ops: Operators,
    weights: list[float],
    rng: np.random.Generator,
    count: int | None = None,
) -> tuple[IntArray, list[int]]:
    """``count`` (None: ``lam``) distinct repaired children of ``parent`` and their operators.

    Fewer if redrawing fails.
    """
    seen = {parent.tobytes()}
    kids: list[IntArray] = []
    used: list[int] = []
    for _ in range(config.lam if count is None else count):
        for _try in range(_REDRAWS):
            op = ops.choose(weights, rng)
            child = ops.mutate(parent, OPERATORS[op], rng)
            child = repair_array(child, problem, delta=config.delta, n_threads=config.n_threads)
            if child.tobytes() not in seen:
                seen.add(child.tobytes())
                kids.append(child)
                used.append(op)
                break
    if not kids:
        kids, used = [parent.copy()], [0]
    return np.stack(kids).astype(np.int64), used


def _op_weights(config: ScreenedEAConfig, credit: list[list[float]], spent: float) -> list[float]:
    """The operators' weights once a share ``spent`` of the budget is used.

    As configured (moving towards ``late_weights`` if given), times their promotion rates with ``adaptive``.
    """
    base = list(config.operator_weights)
    if config.late_weights is not None:
        f = min(max(spent, 0.0), 1.0)
        base = [(1.0 - f) * a + f * b for a, b in zip(base, config.late_weights, strict=True)]
    if not config.adaptive:
        return base
    return [w * (p + 1.0) / (t + 2.0) for w, (t, p) in zip(base, credit, strict=True)]


def _update_credit(
    credit: list[list[float]], ops_used: list[int], promoted: npt.NDArray[np.int64]
) -> list[list[float]]:
    """Decays the (tried, promoted) counts and adds this iteration's children (start population: none)."""
    out = [[t * ADAPT_DECAY, p * ADAPT_DECAY] for t, p in credit]
    for op in ops_used:
        if op >= 0:
            out[op][0] += 1.0
    for i in promoted:
        if ops_used[int(i)] >= 0:
            out[ops_used[int(i)]][1] += 1.0
    return out


def _ranked(screen: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """Row indices by screening mean, best first (ties in row order)."""
    return np.argsort(-screen.mean(axis=1), kind="stable")


def _promote(
    thetas: IntArray, screen: npt.NDArray[np.float64], sims: _Sims, config: ScreenedEAConfig
) -> tuple[npt.NDArray[np.int64], list[list[float]]]:
    """The promoted rows (best screening means first) and their full-horizon simulation throughputs."""
    order = _ranked(screen)[: config.n_promote]
    reuse = config.reuse_screen and sims.screen is sims.full
    extra = config.n_sims - (config.screen_sims if reuse else 0)
    runs: list[list[float]] = [list(screen[i]) if reuse else [] for i in order]
    if extra > 0:
        more = sims.run(thetas[order], extra)
        for r, row in zip(runs, more, strict=True):
            r.extend(float(x) for x in row)
    return order, runs


def _merged(
    inc: IntArray,
    thetas: IntArray,
    screen: npt.NDArray[np.float64],
    promoted: IntArray,
    problem: Problem,
    config: ScreenedEAConfig,
) -> IntArray | None:
    """The repaired merge of the ``merge_top`` best-screened children; None if none or not new."""
    ranked = thetas[_ranked(screen)]
    merged = merge_changes(inc, ranked, config.merge_top)
    if merged is None:
        return None
    merged = repair_array(merged, problem, delta=config.delta, n_threads=config.n_threads)
    if np.array_equal(merged, inc) or any(np.array_equal(merged, row) for row in promoted):
        return None
    return merged.astype(np.int64)


Pool = list[tuple[IntArray, list[float]]]


def _keep(pool: Pool, theta: IntArray, runs: list[float], size: int) -> None:
    """Adds a replaced incumbent to ``pool``, keeping its ``size - 1`` best means (ties: the newer)."""
    pool.insert(0, (theta, runs))
    pool.sort(key=lambda m: -float(np.mean(m[1])))
    del pool[max(size - 1, 0) :]


def _fall_back(
    inc: IntArray, inc_sims: list[float], pool: Pool, size: int
) -> tuple[IntArray, list[float], bool]:
    """The incumbent after comparing it with the pool: the pool's best if its mean is higher."""
    if not pool or float(np.mean(pool[0][1])) <= float(np.mean(inc_sims)):
        return inc, inc_sims, False
    theta, runs = pool.pop(0)
    _keep(pool, inc, inc_sims, size)
    return theta, runs, True


def _se(values: list[float], pooled_var: float) -> float:
    return math.sqrt(pooled_var / max(len(values), 1))


def _incumbents_csv(incumbents: list[tuple[int, int, IntArray]]) -> str:
    lines = ["timesteps,evaluations,theta"]
    lines += [f"{t},{e},{' '.join(str(int(x)) for x in th)}" for t, e, th in incumbents]
    return "\n".join(lines) + "\n"


def run_screened_ea(
    problem: Problem,
    config: ScreenedEAConfig = ScreenedEAConfig(),
    *,
    out: Path | None = None,
    resume: Path | None = None,
    progress: bool = True,
    executor: Executor | None = None,
) -> ScreenedResult:
    """Runs the screened EA within ``config.budget`` simulated timesteps, checkpointing every iteration.

    Args:
        problem: The problem (its horizon T is the full horizon).
        config: The method's parameters.
        out: The run folder to create (None: ``runs/screened-ea-<floor>-<UTC time>``).
        resume: An existing run folder to continue from its last checkpoint (kind, configuration except
            ``n_threads``, seed and problem must match; with the default ``config`` the run's own is used).
            A resumed run ends with exactly the result of an uninterrupted one.
        progress: Show a tqdm bar over the budget (in timesteps) on stderr.
        executor: Run each batch of simulations in chunks on this executor (e.g. a Dask
            ``Client.get_executor()``; see :mod:`tmo.parallel`); None runs them here. The result does not
            depend on it.

    Returns:
        The incumbent, its estimate, the mappings screened, the history, the run folder, the timesteps
        spent and the incumbents over time. The run folder also gets ``incumbents.csv``.

    Raises:
        ConfigError: If the repair is infeasible, the budget does not cover the start population, the screen
            horizon exceeds T, or the run folder arguments are wrong (see :func:`tmo.ea.run_ea`).
        ClusterError: If ``executor`` cannot run a batch; the message names the run folder to resume.
        TmoIOError: If the run folder cannot be read or written.
    """
    config = resume_config(config, resume, kind=KIND)
    check_feasible(problem, config.delta)
    if config.screen_horizon is not None and config.screen_horizon > problem.horizon:
        raise ConfigError(
            f"invalid screened-EA parameter screen_horizon = {config.screen_horizon}: it exceeds the "
            f"problem's horizon T = {problem.horizon}; use at most T, or None"
        )
    first_cost = _worst_cost(problem, config, first=True)
    if first_cost > config.budget:
        raise ConfigError(
            f"invalid screened-EA parameter budget = {config.budget}: the start population alone may cost "
            f"{first_cost} simulated timesteps; raise the budget or lower lam, n_sims or n_promote"
        )
    folder = RunFolder.create_or_resume(
        out,
        resume,
        kind=KIND,
        config=config.to_dict(),
        seed=config.seed,
        problem=problem,
        ignore=RESULT_NEUTRAL,
        defaults=ScreenedEAConfig.folder_defaults(),
    )
    ops = Operators(problem, neighbours=config.neighbours, p=config.p_mutation)
    rng = np.random.default_rng(config.seed)
    start = time.monotonic()
    loaded = folder.load_checkpoint() if resume is not None else None
    history: list[dict[str, float | int]] = []
    inc = np.zeros(problem.n_chutes, dtype=np.int64)
    inc_sims: list[float] = []
    pool: Pool = []
    incumbents: list[tuple[int, int, IntArray]] = []
    done, prior_s, next_index, timesteps = 0, 0.0, 0, 0
    credit = [[0.0, 0.0] for _ in OPERATORS]  # (tried, promoted) per operator, decaying
    ranker = _Ranker(problem, config) if config.surrogate_pool else None
    deltas = np.zeros((0, 0))
    if loaded is not None:
        state, history = loaded
        missing = [k for k in _STATE_KEYS if k not in state]
        if missing:
            raise TmoIOError(f"the checkpoint in {folder.path} is not a screened-EA one: it lacks {missing}")
        rng.bit_generator.state = state["rng_state"]
        inc = np.asarray(state["incumbent"], dtype=np.int64)
        inc_sims = [float(x) for x in state["incumbent_sims"]]
        done, prior_s = int(state["n_evals"]), float(state["elapsed_s"])
        next_index, timesteps = int(state["next_index"]), int(state["timesteps"])
        incumbents = [(int(t), int(e), np.asarray(th, dtype=np.int64)) for t, e, th in state["incumbents"]]
        credit = [[float(a), float(b)] for a, b in state["credit"]]
        pool = [(np.asarray(th, dtype=np.int64), [float(x) for x in r]) for th, r in state.get("pool", [])]
        if ranker is not None and state.get("surrogate") is not None:
            ranker.model.load(state["surrogate"])
        folder.write_history(history)
    sims = _Sims(problem, config, next_index, timesteps, executor)
    if loaded is not None and sims.cv is not None and loaded[0].get("controls") is not None:
        sims.cv.load(loaded[0]["controls"])
    bar = tqdm(
        total=config.budget,
        initial=timesteps,
        unit="step",
        unit_scale=True,
        desc="screened EA",
        file=sys.stderr,
        disable=not progress,
        dynamic_ncols=True,
    )
    try:
        while True:
            first = not history
            if sims.timesteps + _worst_cost(problem, config, first) > config.budget:
                break
            t0, sim_s0, ts0 = time.monotonic(), sims.sim_s, sims.timesteps
            accepted, op_won, reverted = 0, -1, False
            if first:
                thetas = initial_population(
                    problem,
                    config.start_size,
                    greedy_init=config.greedy_init,
                    rng=rng,
                    delta=config.delta,
                    n_threads=config.n_threads,
                    striped=config.striped_start,
                )
                ops_used = [-1] * len(thetas)
            else:
                thetas, ops_used = _children(
                    inc,
                    problem,
                    config,
                    ops,
                    _op_weights(config, credit, sims.timesteps / config.budget),
                    rng,
                    count=config.surrogate_pool or None,
                )
                if ranker is not None:
                    thetas, ops_used, deltas = ranker.select(inc, thetas, ops_used)
            screen = sims.run(thetas, config.screen_sims, screen=True)
            if ranker is not None and not first:
                ranker.learn(deltas, screen.mean(axis=1), float(np.mean(inc_sims)))
            done += len(thetas)
            order, runs = _promote(thetas, screen, sims, config)
            cands, cand_ops = thetas[order], [ops_used[int(i)] for i in order]
            if not first and config.merge_top:
                merged = _merged(inc, thetas, screen, cands, problem, config)
                if merged is not None:
                    runs.append([float(x) for x in sims.run(merged[None, :], config.n_sims)[0]])
                    cands, cand_ops = np.vstack([cands, merged[None, :]]), [*cand_ops, MERGED]
            if not first and config.incumbent_sims > 0 and len(inc_sims) < config.max_incumbent_sims:
                inc_sims.extend(float(x) for x in sims.run(inc[None, :], config.incumbent_sims)[0])
            if not first and config.elite_pool > 1:
                inc, inc_sims, reverted = _fall_back(inc, inc_sims, pool, config.elite_pool)
            credit = _update_credit(credit, ops_used, order)
            means = [float(np.mean(r)) for r in runs]
            c = int(np.argmax(means))
            if first:
                inc, inc_sims, accepted = cands[c].copy(), runs[c], 1
            else:
                inc_mean = float(np.mean(inc_sims))
                lead = means[c] - inc_mean
                if lead > 0 and config.close_sims > 0 and config.close_z > 0:
                    pooled = [x - np.mean(r) for r in (*runs, inc_sims) for x in r]
                    var = float(np.var(pooled, ddof=1)) if len(pooled) > 1 else 0.0
                    se = math.hypot(_se(runs[c], var), _se(inc_sims, var))
                    if lead < config.close_z * se:
                        runs[c].extend(float(x) for x in sims.run(cands[c][None, :], config.close_sims)[0])
                        lead = float(np.mean(runs[c])) - inc_mean
                if lead > 0:
                    if config.elite_pool > 1:
                        _keep(pool, inc, inc_sims, config.elite_pool)
                    inc, inc_sims, accepted = cands[c].copy(), runs[c], 1
                    op_won = cand_ops[c]
            if accepted or reverted:
                incumbents.append((sims.timesteps, done, inc.copy()))
            now = time.monotonic()
            elapsed = prior_s + (now - start)
            best = float(np.mean(inc_sims))
            history.append(
                {
                    "iteration": len(history),
                    "evaluations": done,
                    "best": best,
                    "mean": float(screen.mean()),
                    "evals_per_s": len(thetas) / max(now - t0, 1e-9),
                    "elapsed_s": elapsed,
                    "timesteps": sims.timesteps,
                    "incumbent_sims": len(inc_sims),
                    "accepted": accepted,
                    "operator": op_won,
                    "reverted": int(reverted),
                    "sim_s": sims.sim_s - sim_s0,
                    "iteration_s": now - t0,
                }
            )
            state = {
                "incumbent": [int(x) for x in inc],
                "incumbent_sims": list(inc_sims),
                "rng_state": rng.bit_generator.state,
                "next_index": sims.next_index,
                "timesteps": sims.timesteps,
                "n_evals": done,
                "elapsed_s": elapsed,
                "incumbents": [(t, e, [int(x) for x in th]) for t, e, th in incumbents],
                "credit": credit,
                "pool": [([int(x) for x in th], list(r)) for th, r in pool],
                "surrogate": None if ranker is None else ranker.model.state(),
                "controls": None if sims.cv is None else sims.cv.state(),
            }
            folder.save_checkpoint(state, history)
            if accepted or reverted:
                folder.write_text("incumbents.csv", _incumbents_csv(incumbents))
            folder.write_best(Mapping(inc, problem), best)
            bar.update(sims.timesteps - ts0)
            bar.set_postfix(best=f"{best:.4f}", refresh=False)
    except ClusterError as e:
        saved = int(history[-1]["evaluations"]) if history else 0
        raise ClusterError(f"{e}; {folder.resume_hint(saved)}") from e
    finally:
        bar.close()
    best_tp = float(np.mean(inc_sims)) if inc_sims else -math.inf
    best_map = Mapping(inc, problem)
    folder.write_best(best_map, best_tp)
    folder.write_text("incumbents.csv", _incumbents_csv(incumbents))
    return ScreenedResult(
        best=best_map,
        best_throughput=best_tp,
        n_evals=done,
        history=history,
        run_dir=folder.path,
        timesteps=sims.timesteps,
        incumbents=tuple(incumbents),
    )
