"""Run identity and resume with the day-to-day fields: runs without them keep the identity they had before the
fields existed, and runs with rules, a start and a budget resume to the same result."""

from __future__ import annotations

import json
from collections.abc import Mapping as MappingABC
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import tmo
from tests.helpers import RULES_BARE as BARE
from tests.helpers import RULES_PROBLEM, RULES_START
from tmo.optim.config import OPERATIONS_DEFAULTS
from tmo.optim.session import Session
from tmo.runs.checkpoint import RESULT_NEUTRAL, identity_hash, run_identity

RULES = RULES_PROBLEM.replace(scenarios=[("a", 1, [3, 2, 1, 1]), ("b", 1, [1, 1, 3, 1])])
START = tuple(int(x) for x in RULES_START)
TINY = {"lam": 4, "n_start": 4, "n_promote": 1, "n_sims": 1, "seed": 5}
OPS = ("start", "max_changes", "objective")
#: Of the runs with rules (their two scenarios double the cost of every simulation).
BUDGET = 8000


def identity_before_the_fields(record: MappingABC[str, Any]) -> dict[str, Any]:
    """:func:`run_identity` as tmo had it before ``start``, ``max_changes`` and ``objective`` existed."""
    config = record.get("config")
    config = (
        {k: v for k, v in config.items() if k not in RESULT_NEUTRAL} if isinstance(config, dict) else config
    )
    return {
        "kind": record.get("kind"),
        "seed": record.get("seed"),
        "config": config,
        "problem": record.get("problem"),
    }


def without_ops(record: MappingABC[str, Any]) -> dict[str, Any]:
    """A config.json record as tmo wrote it before the fields existed."""
    out = json.loads(json.dumps(record))
    for key in OPS:
        del out["config"][key]
    return out


def checkpoint_meta(run_dir: Path) -> dict[str, Any]:
    with np.load(run_dir / "checkpoint.npz", allow_pickle=False) as npz:
        return dict(json.loads(npz["__meta__"].tobytes().decode()))


def test_defaults_are_left_out_of_the_identity() -> None:
    assert OPERATIONS_DEFAULTS == {"start": None, "max_changes": None, "objective": "mean"}
    for cfg in (tmo.EAConfig(), tmo.ScreenedEAConfig(n_threads=3)):
        record = {"kind": "x", "seed": 0, "config": cfg.to_dict(), "problem": {"n": 1}}
        identity = run_identity(record)
        assert not set(OPS + RESULT_NEUTRAL) & set(identity["config"])
        assert identity == identity_before_the_fields(without_ops(record))
        assert identity_hash(identity) == identity_hash(identity_before_the_fields(without_ops(record)))


@pytest.mark.parametrize(
    ("field", "value"), [("start", list(START)), ("max_changes", 6), ("objective", "worst")]
)
def test_a_field_off_its_default_is_kept(field: str, value: Any) -> None:
    fields: dict[str, Any] = {field: value}
    if field == "max_changes":
        fields["start"] = list(START)
    config = tmo.EAConfig().to_dict() | fields
    identity = run_identity({"kind": "ea", "seed": 0, "config": config, "problem": {}})
    assert identity["config"][field] == value
    plain = run_identity({"kind": "ea", "seed": 0, "config": tmo.EAConfig().to_dict(), "problem": {}})
    assert identity_hash(identity) != identity_hash(plain)
    # every value off the default is kept, a falsy one too
    kept = run_identity({"kind": "ea", "seed": 0, "config": config | {"max_changes": 0}, "problem": {}})
    assert kept["config"]["max_changes"] == 0


def test_a_plain_run_folder_has_the_identity_of_before(tmp_path: Path) -> None:
    cfg = tmo.ScreenedEAConfig(budget=2000, **TINY)
    res = tmo.run_screened_ea(BARE, cfg, out=tmp_path / "run", progress=False)
    assert res.run_dir is not None
    record = tmo.RunFolder.open(res.run_dir).config
    assert {"disabled", "pinned", "scenarios"}.isdisjoint(record["problem"])
    old = identity_before_the_fields(without_ops(record))
    meta = checkpoint_meta(res.run_dir)
    assert meta["run"] == identity_hash(old)
    assert meta["identity"] == json.loads(json.dumps(old))


@pytest.mark.parametrize("kind", ["screened-ea", "ea"])
def test_a_run_folder_written_before_the_fields_resumes(kind: str, tmp_path: Path) -> None:
    run = tmp_path / "run"
    if kind == "ea":
        res = tmo.run_ea(BARE, tmo.EAConfig(lam=4, n_evals=8, n_sims=1, seed=2), out=run, progress=False)
    else:
        res = tmo.run_screened_ea(BARE, tmo.ScreenedEAConfig(budget=2000, **TINY), out=run, progress=False)
    path = run / "config.json"
    path.write_text(json.dumps(without_ops(json.loads(path.read_text())), indent=2))
    again = (
        tmo.run_ea(BARE, resume=run, progress=False)
        if kind == "ea"
        else tmo.run_screened_ea(BARE, resume=run, progress=False)
    )
    assert again.best == res.best
    assert again.best_throughput == res.best_throughput
    assert again.n_evals == res.n_evals


def run_with_rules(out: Path | None, resume: Path | None = None, **more: Any) -> Any:
    cfg = tmo.ScreenedEAConfig(
        budget=BUDGET, start=START, max_changes=7, objective="cvar:0.5", **TINY, **more
    )
    return tmo.run_screened_ea(RULES, cfg, out=out, resume=resume, progress=False)


def test_resuming_a_finished_run_with_rules(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    run = tmp_path / "run"
    res = run_with_rules(run)
    assert res.run_dir == run
    calls: list[int] = []
    original = Session.evaluate

    def evaluate(self: Session, thetas: np.ndarray, problem: tmo.Problem, **kwargs: Any) -> Any:
        calls.append(len(thetas))
        return original(self, thetas, problem, **kwargs)

    monkeypatch.setattr(Session, "evaluate", evaluate)
    for again in (
        run_with_rules(None, resume=run),
        tmo.run_screened_ea(RULES, resume=run, progress=False),  # the run's own config
    ):
        assert again.best == res.best
        assert again.best_throughput == res.best_throughput
        assert (again.n_evals, again.timesteps) == (res.n_evals, res.timesteps)
    assert calls == []  # a finished run evaluates nothing
    # the identity holds the fields: another budget, start or objective is another run
    with pytest.raises(tmo.ConfigError, match=r"config\.max_changes"):
        tmo.run_screened_ea(
            RULES,
            tmo.ScreenedEAConfig(budget=BUDGET, start=START, max_changes=8, objective="cvar:0.5", **TINY),
            resume=run,
            progress=False,
        )
    with pytest.raises(tmo.ConfigError, match=r"config\.objective"):
        tmo.run_screened_ea(
            RULES,
            tmo.ScreenedEAConfig(budget=BUDGET, start=START, max_changes=7, **TINY),
            resume=run,
            progress=False,
        )
    # and so are the rules: the same run on the problem without them is refused
    with pytest.raises(tmo.ConfigError, match=r"problem\.disabled"):
        tmo.run_screened_ea(
            RULES.replace(disabled=[]),
            tmo.ScreenedEAConfig(budget=BUDGET, start=START, max_changes=7, objective="cvar:0.5", **TINY),
            resume=run,
            progress=False,
        )


def test_an_interrupted_run_with_rules_resumes_to_the_same_result(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    whole = run_with_rules(tmp_path / "whole")
    assert len(whole.history) >= 3
    original = Session.checkpoint
    saved = [0]

    def checkpoint(self: Session, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        saved[0] += 1
        if saved[0] == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(Session, "checkpoint", checkpoint)
    with pytest.raises(tmo.Interrupted):
        run_with_rules(tmp_path / "cut")
    monkeypatch.setattr(Session, "checkpoint", original)
    kept = tmo.RunFolder.open(tmp_path / "cut").load_checkpoint()
    assert kept is not None
    # the second checkpoint stands for the first two rows of history.csv (it counts them, not carries them)
    assert checkpoint_meta(tmp_path / "cut")["history_rows"] == len(kept.history) == 2
    again = run_with_rules(None, resume=tmp_path / "cut")
    assert again.history[:2] == kept.history  # the checkpoint's rows are kept as they were
    assert again.best == whole.best
    assert again.best_throughput == whole.best_throughput
    assert (again.n_evals, again.timesteps) == (whole.n_evals, whole.timesteps)
    timing = ("evals_per_s", "elapsed_s", "sim_s", "iteration_s")
    strip = [{k: v for k, v in r.items() if k not in timing} for r in whole.history]
    assert [{k: v for k, v in r.items() if k not in timing} for r in again.history] == strip
