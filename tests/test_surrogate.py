"""The surrogate of the screened EA (:mod:`tmo.surrogate`) and its use with ``surrogate_pool``."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tmo
import tmo.screened_ea
from tmo.mapping import repair_array
from tmo.mutation import initial_population
from tmo.screened_ea import ScreenedEAConfig, run_screened_ea
from tmo.screened_ops import OPERATORS, Operators
from tmo.surrogate import FEATURES, GeoFeatures, RidgeSurrogate

T = 200


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, T)


@pytest.fixture(scope="module")
def feats(problem: tmo.Problem) -> GeoFeatures:
    return GeoFeatures(problem)


def _mapping(problem: tmo.Problem, seed: int) -> np.ndarray:
    return initial_population(problem, 3, greedy_init=False, rng=np.random.default_rng(seed))[0]


def test_features_of_single_chutes_and_the_recirculation_destination(
    problem: tmo.Problem, feats: GeoFeatures
) -> None:
    theta = _mapping(problem, 0)
    rows = feats.per_destination(theta)
    assert rows.shape == (problem.n_destinations, len(FEATURES))
    assert (rows[problem.n_destinations - 1] == 0).all()
    cfg = problem.config
    counts = np.bincount(theta, minlength=problem.n_destinations)
    for d in range(problem.n_destinations - 1):
        near1, near3, closed, per_chute, share = rows[d]
        assert 0 < near1 <= near3
        assert per_chute == pytest.approx(1.0 / counts[d])
        assert share == pytest.approx(closed / counts[d])
        base = cfg.closed_base + cfg.closed_noise_mean
        assert closed == pytest.approx(base) if counts[d] == 1 else closed > base
    np.testing.assert_allclose(feats.total(rows), feats.v @ rows)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), op=st.sampled_from(OPERATORS))
def test_incremental_child_features_equal_a_full_recomputation(seed: int, op: str) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 6, 20, T)
    feats = GeoFeatures(problem)
    rng = np.random.default_rng(seed)
    parent = _mapping(problem, seed)
    child = repair_array(Operators(problem).mutate(parent, op, rng), problem)
    rows = feats.per_destination(parent)
    full = feats.total(feats.per_destination(child)) - feats.total(rows)
    np.testing.assert_allclose(feats.child_delta(parent, rows, child), full, atol=1e-9)
    np.testing.assert_array_equal(feats.child_delta(parent, rows, parent), np.zeros(len(FEATURES)))


def test_moving_a_chute_nearer_the_workstations_lowers_near1(
    problem: tmo.Problem, feats: GeoFeatures
) -> None:
    theta = _mapping(problem, 1)
    d = 0
    own = np.flatnonzero(theta == d)
    near = np.argsort(feats.dist.mean(axis=0))  # chutes by mean walking distance from the workstations
    best = next(int(c) for c in near if theta[c] != d)
    child = theta.copy()
    child[best] = d
    delta = feats.child_delta(theta, feats.per_destination(theta), child)
    if feats.dist[:, best].mean() < feats.dist[:, own].min(axis=1).mean():
        assert delta[0] < 0


def test_ridge_learns_a_linear_rule() -> None:
    rng = np.random.default_rng(0)
    model = RidgeSurrogate(alpha=0.1, min_rows=20)
    assert not model.ready()
    np.testing.assert_array_equal(model.predict(np.ones((3, 5))), np.zeros(3))
    for _ in range(400):
        x = rng.normal(size=5)
        model.add(x, 2.0 * x[0] - x[3] + 0.5 + rng.normal(scale=0.1))
    assert model.ready()
    test = rng.normal(size=(50, 5))
    truth = 2.0 * test[:, 0] - test[:, 3] + 0.5
    np.testing.assert_allclose(model.predict(test), truth, atol=0.1)
    again = RidgeSurrogate(alpha=0.1, min_rows=20)
    again.load(model.state())
    np.testing.assert_array_equal(again.predict(test), model.predict(test))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"alpha": 0.0}, "alpha = 0.0"),
        ({"alpha": float("nan")}, "alpha = nan"),
        ({"min_rows": 3}, "min_rows = 3"),
    ],
)
def test_bad_surrogate_parameters(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(tmo.ConfigError, match=match):
        RidgeSurrogate(**kwargs)  # type: ignore[arg-type]


def test_surrogate_pool_must_exceed_lam() -> None:
    with pytest.raises(tmo.ConfigError, match=r"surrogate_pool = 20: use 0 \(off\) or more than lam = 20"):
        ScreenedEAConfig(lam=20, surrogate_pool=20)
    assert ScreenedEAConfig.from_dict(ScreenedEAConfig(surrogate_pool=60).to_dict()).surrogate_pool == 60


def test_the_ranker_screens_the_children_it_predicts_best(problem: tmo.Problem) -> None:
    config = ScreenedEAConfig(lam=5, surrogate_pool=20)
    ranker = tmo.screened_ea._Ranker(problem, config)
    ops, rng = Operators(problem), np.random.default_rng(3)
    parent = _mapping(problem, 2)

    def kids(n: int) -> np.ndarray:
        return np.stack([repair_array(ops.mutate(parent, OPERATORS[i % 4], rng), problem) for i in range(n)])

    first = kids(20)
    picked, used, deltas = ranker.select(parent, first, list(range(20)))
    np.testing.assert_array_equal(picked, first[:5])  # not fitted yet: the first lam, in order
    assert used == [0, 1, 2, 3, 4]
    # teach it "throughput falls with near1": children nearer the workstations are better
    for _ in range(5):
        batch = kids(20)
        _, _, d = ranker.select(parent, batch, list(range(20)))
        ranker.learn(d, 10.0 - 3.0 * d[:, 0], 10.0)
    assert ranker.model.ready()
    batch = kids(20)
    picked, used, deltas = ranker.select(parent, batch, list(range(20)))
    all_d = np.array(
        [ranker.feats.child_delta(parent, ranker.feats.per_destination(parent), k) for k in batch]
    )
    # the picked children have the five lowest near1 differences (children can tie on it)
    np.testing.assert_allclose(np.sort(all_d[used, 0]), np.sort(all_d[:, 0])[:5], atol=1e-9)
    assert used == sorted(used)
    np.testing.assert_array_equal(picked, batch[used])
    np.testing.assert_allclose(deltas, all_d[used])


def test_a_run_with_a_surrogate_screens_lam_children_per_iteration(
    problem: tmo.Problem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = dataclasses.replace(
        ScreenedEAConfig(budget=60 * T * 5, lam=6, n_start=None, n_promote=2, max_incumbent_sims=8, seed=3),
        surrogate_pool=18,
    )
    rows: list[int] = []
    real = tmo.screened_ea.evaluate_batch

    def counting(thetas: np.ndarray, prob: tmo.Problem, **kwargs: object) -> tmo.BatchResult:
        rows.append(len(thetas))
        return real(thetas, prob, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(tmo.screened_ea, "evaluate_batch", counting)
    res = run_screened_ea(problem, config, out=tmp_path / "run", progress=False)
    assert res.timesteps <= config.budget
    assert max(rows) == config.lam  # 18 children made per iteration, 6 screened
    state = tmo.runs.RunFolder.open(tmp_path / "run").load_checkpoint()
    assert state is not None
    learned = state[0]["surrogate"]
    assert len(learned["y"]) == config.lam * (len(res.history) - 1)  # every screened child, start excluded
