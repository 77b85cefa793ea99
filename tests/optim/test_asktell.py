"""Ask/tell optimisers: the run functions are exactly their loop, states restore anywhere, bad calls fail."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tmo
from tests.golden_runs import TIMING
from tests.helpers import REPO, markdown_doctest, run_doctest
from tmo.optim import Optimizer, OptimizerState, optimizer
from tmo.optim.screened.config import INCUMBENT_SIMS, SCREEN_SIMS

#: Small configurations of each method (as the golden runs), by ``--method`` name.
CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "ea": ("paper", {"lam": 6, "n_evals": 30, "n_sims": 2, "seed": 3}),
    "ea-greedy": ("published", {"lam": 5, "n_evals": 20, "n_sims": 2, "seed": 1}),
    "map-elites": ("paper", {"lam": 8, "n_evals": 40, "n_sims": 2, "seed": 5, "dims": (6, 6)}),
    "screened-ea": ("published", {"budget": 300 * 2 * 40 * 5, "seed": 7}),
    "factorial": ("published", {"budget": 300 * 300, "n_moves": 8, "n_start": 6, "rescore": 6, "seed": 2}),
}


def _problem(preset: str) -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 10, 40, 300, config=tmo.SimConfig.preset(preset))


def _tell_simulated(opt: Optimizer[Any]) -> None:
    """Asks one batch and tells its simulations, evaluated as the request says."""
    thetas = opt.ask()
    req = opt.request
    assert req is not None
    res = tmo.evaluate_batch(
        thetas,
        opt.problem,
        n_sims=req.n_sims,
        seed=opt.config.seed,
        index_offset=req.index_offset,
        record_usage=req.record_usage,
        objective=opt.config.objective,
    )
    opt.tell(res)


def _drive(opt: Optimizer[Any], tells: int | None = None) -> list[dict[str, Any]]:
    """Runs ``opt`` to the end of its budget (or for ``tells`` tells); the rows of the iterations ended."""
    rows: list[dict[str, Any]] = []
    done = 0
    while not opt.finished and (tells is None or done < tells):
        _tell_simulated(opt)
        done += 1
        if opt.request is None:
            assert opt.last_row is not None
            rows.append({k: v for k, v in opt.last_row.items() if k not in TIMING})
    return rows


@pytest.mark.parametrize("name", list(CASES))
def test_the_run_function_is_the_ask_tell_loop(name: str, tmp_path: Path) -> None:
    preset, fields = CASES[name]
    problem = _problem(preset)
    m = tmo.optim.method(name)
    result = m.run(problem, m.make_config(**fields), out=tmp_path / "run", resume=None, progress=False)
    opt = optimizer(name, problem, **fields)
    rows = _drive(opt)
    assert opt.best.mapping.theta.tolist() == result.best.theta.tolist()
    assert opt.best.estimate == result.best_throughput
    assert opt.evaluated == result.n_evals
    assert rows == [{k: v for k, v in r.items() if k not in (*TIMING, "iteration")} for r in result.history]


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("tells", [1, 2, 3, 5])
def test_a_state_taken_between_any_two_calls_continues_exactly(name: str, tells: int) -> None:
    preset, fields = CASES[name]
    problem = _problem(preset)
    whole = optimizer(name, problem, **fields)
    rows = _drive(whole)
    first = optimizer(name, problem, **fields)
    before = _drive(first, tells)
    if not first.finished:
        first.ask()  # a pending batch is not part of the state: the restored optimiser asks it again
    state = first.state()
    data = json.loads(json.dumps(state.data))  # plain data
    again = optimizer(name, problem, state=OptimizerState(data, dict(state.arrays)), **fields)
    if not first.finished:
        assert (again.ask() == first.ask()).all()
    after = _drive(again)
    assert again.best.mapping.theta.tolist() == whole.best.mapping.theta.tolist()
    assert again.best.estimate == whole.best.estimate
    assert before + after == rows


def test_the_screened_ea_asks_several_batches_per_iteration() -> None:
    opt = optimizer("screened-ea", _problem("published"), **CASES["screened-ea"][1])
    asked: list[list[tuple[int, int]]] = [[]]
    while len(asked) < 3:
        thetas = opt.ask()
        assert opt.request is not None
        asked[-1].append((len(thetas), opt.request.n_sims))
        opt.tell(np.zeros((len(thetas), opt.request.n_sims)))
        if opt.request is None:
            asked.append([])
    # the start: screening and promotion; then also the incumbent's re-evaluation (no close challenger: all 0)
    assert asked[0] == [(opt.config.start_size, SCREEN_SIMS), (2, 5)]
    assert asked[1] == [(10, SCREEN_SIMS), (2, 5), (1, INCUMBENT_SIMS)]


def test_values_per_mapping_an_own_objective() -> None:
    problem = _problem("paper")
    opt = optimizer("ea", problem, lam=4, n_evals=12, n_sims=3, seed=0)
    target = opt.ask()[0].copy()
    while not opt.finished:
        thetas = opt.ask()
        opt.tell(-(thetas != target).sum(axis=1))
    assert opt.best.estimate == 0.0
    assert opt.best.mapping.theta.tolist() == target.tolist()


def test_map_elites_takes_measures() -> None:
    problem = _problem("paper")
    opt = optimizer("map-elites", problem, lam=4, n_evals=8, n_sims=1, dims=(2, 2), ranges=((0, 1), (0, 1)))
    thetas = opt.ask()
    opt.tell(np.arange(4.0), measures=[[0.1, 0.1], [0.9, 0.1], [0.1, 0.9], [0.9, 0.9]])
    assert opt.last_row is not None
    assert opt.last_row["archive_size"] == 4
    assert opt.best.mapping.theta.tolist() == thetas[3].tolist()
    opt.ask()
    with pytest.raises(tmo.InputError, match=r"measures of shape \(4, 2\)"):
        opt.tell(np.zeros(4), measures=[[0.0, 0.0]])


def test_bad_calls_are_input_errors() -> None:
    problem = _problem("paper")
    opt = optimizer("ea", problem, lam=3, n_evals=3, n_sims=1)
    with pytest.raises(tmo.InputError, match="call ask"):
        opt.tell([1.0, 2.0, 3.0])
    opt.ask()
    with pytest.raises(tmo.InputError, match="values for 2 mappings; the batch has 3"):
        opt.tell([1.0, 2.0])
    with pytest.raises(tmo.InputError, match="not finite"):
        opt.tell([1.0, float("nan"), 2.0])
    with pytest.raises(tmo.InputError, match="numbers"):
        opt.tell(["a", "b", "c"])
    opt.tell([1.0, 2.0, 3.0])
    assert opt.finished
    with pytest.raises(tmo.InputError, match="budget is spent"):
        opt.ask()


def test_unknown_names_and_fields_and_foreign_states() -> None:
    problem = _problem("paper")
    with pytest.raises(tmo.ConfigError, match="no optimiser named 'sa'"):
        optimizer("sa", problem)
    with pytest.raises(tmo.ConfigError, match="budget: not a parameter of ea"):
        optimizer("ea", problem, budget=10)
    with pytest.raises(tmo.ConfigError, match="greedy_init = True"):
        optimizer("ea-greedy", problem, greedy_init=False)
    state = optimizer("ea", problem).state()
    with pytest.raises(tmo.TmoIOError, match="not a state of the screened-EA optimiser"):
        optimizer("screened-ea", problem, state=state)


def test_methods_table_and_run_folders() -> None:
    assert next(iter(tmo.optim.METHODS)) == tmo.optim.DEFAULT_METHOD == "screened-ea"
    assert tmo.optim.method_of_run("ea", {"greedy_init": True}).name == "ea-greedy"
    assert tmo.optim.method_of_run("ea", {"greedy_init": False}).name == "ea"
    for m in tmo.optim.METHODS.values():
        horizon = 300
        config = m.for_budget(horizon, tmo.optim.StudyBudget(200, 3, 4))
        back = config.study_budget(horizon)
        assert (back.n_evals, back.n_sims) == (200, 3)
        assert back.lam == 4 or not m.has_field("lam")


def test_the_ask_tell_page_runs() -> None:
    test = markdown_doctest((REPO / "docs" / "asktell.md").read_text(), "docs/asktell.md")
    assert len(test.examples) >= 10
    run_doctest(test)
