"""Run folders (tmo.runs): config.json, atomic checkpoints, history.csv, the best mapping, open's errors,
reading a folder back as arrays and a mapping, and folders written by an earlier tmo."""

from __future__ import annotations

import csv
import json
import os
import pickle
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import tmo
import tmo.runs.folder
import tmo.runs.history
from tmo.problem import problem_to_dict
from tmo.runs import FORMAT, HISTORY_COLUMNS, RunFolder, git_revision

CONFIG = {"lam": 4, "n_sims": 2, "dims": (3, 3), "n_threads": None}


@pytest.fixture(scope="module")
def problem() -> tmo.Problem:
    return tmo.Problem(tmo.Floor.small(), 6, 20, 200)


@pytest.fixture
def folder(tmp_path: Path, problem: tmo.Problem) -> RunFolder:
    return RunFolder.create(tmp_path / "run", kind="test", config=CONFIG, seed=7, problem=problem)


def _rows(i: int) -> list[dict[str, float | int]]:
    return [
        {"iteration": k, "evaluations": 4 * (k + 1), "best": 1.0 + k, "mean": 0.5 + k / 3,
         "evals_per_s": 10.0, "elapsed_s": 0.1 * k}
        for k in range(i)
    ]  # fmt: skip


def test_create_writes_config_json(folder: RunFolder, problem: tmo.Problem) -> None:
    data = json.loads((folder.path / "config.json").read_text())
    assert data == folder.config
    assert data["format"] == FORMAT == 3
    assert data["kind"] == "test"
    assert data["seed"] == 7
    assert data["config"] == {"lam": 4, "n_sims": 2, "dims": [3, 3], "n_threads": None}
    # the problem in its one JSON form, the one problem files hold
    assert data["problem"] == problem_to_dict(problem)
    assert data["problem"]["schema"] == 1
    assert data["problem"]["floor"]["name"] == "sortation_small"
    assert data["problem"]["floor"]["layout"] == list(problem.floor.layout)
    assert data["problem"]["n_destinations"] == 6
    assert data["problem"]["n_agents"] == 20
    assert data["problem"]["horizon"] == 200
    assert data["problem"]["weights"] == pytest.approx(list(problem.weights))
    assert data["problem"]["config"] == problem.config.to_dict()
    assert re.fullmatch(r"[0-9a-f]{64}", data["problem"]["floor"]["layout_sha256"])
    assert data["versions"]["tmo"] == tmo.__version__
    assert data["versions"]["numpy"] == np.__version__
    assert set(data["versions"]) == {"tmo", "numpy", "ribs", "python"}
    rev = data["git_revision"]
    assert rev is None or re.fullmatch(r"[0-9a-f]{40}", rev)
    assert rev == git_revision()


def test_check_matches_names_what_differs(folder: RunFolder, problem: tmo.Problem) -> None:
    same = tmo.Problem(tmo.Floor.small(), 6, 20, 200)
    folder.check_matches(kind="test", config=CONFIG, seed=7, problem=same)
    with pytest.raises(tmo.ConfigError, match=r"differing: problem\.horizon \(folder 200, requested 300\)"):
        folder.check_matches(kind="test", config=CONFIG, seed=7, problem=problem.replace(horizon=300))
    moved = tmo.Floor.from_layout([r[::-1] for r in problem.floor.layout], name="sortation_small")
    other = tmo.Problem(moved, 6, 20, 200)
    with pytest.raises(
        tmo.ConfigError, match=r"problem\.floor\.layout \(folder '\.\.\.', requested '\.\.\.'\)"
    ) as e:
        folder.check_matches(kind="test", config=CONFIG, seed=7, problem=other)
    assert "problem.floor.layout_sha256" in str(e.value)
    with pytest.raises(tmo.ConfigError, match=r"seed \(folder 7, requested 8\); problem\.disabled"):
        folder.check_matches(kind="test", config=CONFIG, seed=8, problem=problem.replace(disabled=[1]))
    assert folder.problem().to_dict() == problem.to_dict()


def test_default_path_is_under_runs(
    tmp_path: Path, problem: tmo.Problem, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    a = RunFolder.create(None, kind="ea", config=CONFIG, seed=0, problem=problem)
    b = RunFolder.create(None, kind="ea", config=CONFIG, seed=0, problem=problem)
    assert a.path.parent == Path("runs")
    assert re.fullmatch(r"ea-sortation_small-\d{8}T\d{6}Z(-\d+)?", a.path.name)
    assert a.path != b.path
    assert (tmp_path / a.path / "config.json").is_file()
    assert (tmp_path / b.path / "config.json").is_file()


def test_create_refuses_a_folder_holding_a_run(folder: RunFolder, problem: tmo.Problem) -> None:
    with pytest.raises(tmo.ConfigError, match="already holds a run"):
        RunFolder.create(folder.path, kind="test", config=CONFIG, seed=7, problem=problem)


def test_create_refuses_config_that_is_not_json(tmp_path: Path, problem: tmo.Problem) -> None:
    with pytest.raises(tmo.ConfigError, match="JSON"):
        RunFolder.create(tmp_path / "x", kind="t", config={"f": object()}, seed=0, problem=problem)


def test_checkpoint_round_trip_and_history_csv(folder: RunFolder) -> None:
    assert folder.load_checkpoint() is None
    rng = np.random.default_rng(3)
    state = {"rng_state": rng.bit_generator.state, "theta": [0, 1, 2, 3, 4], "n": 12}
    folder.save_checkpoint(state, _rows(3), {"grid": np.arange(6.0).reshape(2, 3)})
    loaded = folder.load_checkpoint()
    assert loaded is not None
    got, history = loaded.state, loaded.history
    assert got["n"] == 12
    assert got["theta"] == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(loaded.arrays["grid"], np.arange(6.0).reshape(2, 3))
    assert got["rng_state"] == rng.bit_generator.state
    assert history == _rows(3)
    with open(folder.path / "history.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == HISTORY_COLUMNS
    assert len(rows) == 4
    assert [float(x) for x in rows[2]] == [float(v) for v in _rows(3)[1].values()]
    assert rows[1][0] == "0"
    # floats keep full precision
    assert float(rows[2][3]) == _rows(3)[1]["mean"]
    # the checkpoint is data: an npz that numpy reads without pickle, its state as JSON; it counts the
    # history's rows and bytes in history.csv instead of carrying them
    with np.load(folder.path / "checkpoint.npz", allow_pickle=False) as npz:
        meta = json.loads(npz["__meta__"].tobytes().decode())
    assert "history" not in meta
    assert meta["history_rows"] == 3
    assert meta["history_bytes"] == (folder.path / "history.csv").stat().st_size
    assert meta["schema"] == 2
    assert meta["kind"] == "test"
    assert not list(folder.path.glob("*.tmp"))


def test_extra_history_columns_follow_the_standard_ones(folder: RunFolder) -> None:
    rows = _rows(2)
    for r in rows:
        r["archive_size"] = 3
        r["coverage"] = 0.5
    folder.save_checkpoint({}, rows)
    header = (folder.path / "history.csv").read_text().splitlines()[0].split(",")
    assert header == [*HISTORY_COLUMNS, "archive_size", "coverage"]


def test_history_csv_is_appended_to_and_cut_back_to_the_checkpoint(folder: RunFolder) -> None:
    rows = _rows(6)
    written: list[bytes] = []
    real = tmo.runs.folder.append_bytes

    def spy(path: Path, data: bytes, *, durable: bool) -> None:
        written.append(data)
        real(path, data, durable=durable)

    tmo.runs.folder.append_bytes = spy  # type: ignore[assignment]
    try:
        for k in range(1, 5):
            folder.save_checkpoint({"k": k}, rows[:k])
    finally:
        tmo.runs.folder.append_bytes = real  # type: ignore[assignment]
    # after the first checkpoint, each one appends its one new row and nothing else
    assert [len(d.splitlines()) for d in written] == [1, 1, 1]
    assert (folder.path / "history.csv").read_text() == tmo.runs.history.history_csv(rows[:4])
    # a run killed after appending rows, before the checkpoint that counts them: resuming cuts them off
    with open(folder.path / "history.csv", "a") as f:
        f.write("4,20,5.0,1.8333,10.0,0.4\n5,2")
    again = RunFolder.open(folder.path)
    loaded = again.load_checkpoint()
    assert loaded is not None
    assert loaded.state == {"k": 4}
    assert loaded.history == rows[:4]
    again.restore_history(loaded)
    assert (folder.path / "history.csv").read_text() == tmo.runs.history.history_csv(rows[:4])
    again.save_checkpoint({"k": 6}, [*loaded.history, *rows[4:]])
    assert (folder.path / "history.csv").read_text() == tmo.runs.history.history_csv(rows)


def test_a_history_cut_short_or_edited_is_refused(folder: RunFolder) -> None:
    folder.save_checkpoint({"k": 1}, _rows(3))
    path = folder.path / "history.csv"
    text = path.read_text()
    path.write_text(text[:-5])
    with pytest.raises(tmo.TmoIOError, match=r"history\.csv lacks rows that the checkpoint stands for"):
        folder.load_checkpoint()
    path.write_text(text.replace("0.5", "0.50", 1)[:-1] + "\n")
    with pytest.raises(tmo.TmoIOError, match="was not written by tmo or was edited"):
        folder.load_checkpoint()
    path.unlink()
    with pytest.raises(tmo.TmoIOError, match=r"cannot read .*history\.csv"):
        folder.load_checkpoint()
    assert folder.load_checkpoint(history=False) is not None  # the state alone (MAP-Elites' archive)


def test_a_checkpoint_costs_the_same_at_the_start_and_the_end_of_a_run(
    folder: RunFolder, monkeypatch: pytest.MonkeyPatch
) -> None:
    rows = [{**r, "archive_size": 3} for r in _rows(400)]
    folder.save_checkpoint({"k": 0}, rows[:1])
    syncs: list[int] = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (syncs.append(fd), real(fd))[1])
    counts, sizes = [], {}
    for k in range(2, 401):
        before = len(syncs)
        folder.save_checkpoint({"k": 0}, rows[:k])
        counts.append(len(syncs) - before)
        sizes[k] = (folder.path / "checkpoint.npz").stat().st_size
    # one fsync per checkpoint (before it replaces the last one); the appended rows once every TAIL_ROWS + 1
    every = tmo.runs.folder.TAIL_ROWS + 1
    assert counts.count(2) == 399 // every
    assert set(counts) == {1, 2}
    # the checkpoint carries at most the rows not yet forced to disk, not the history: its size does not grow
    first, last = 1 + every, 1 + every * (399 // every)  # just after the rows were forced to disk
    assert sizes[first] <= sizes[last] <= sizes[first] + 6  # only the digits of the counts grow
    assert max(sizes.values()) <= 1.1 * max(sizes[k] for k in range(2, 2 + every + 1))


def test_rows_a_power_cut_lost_are_written_again_from_the_checkpoint(folder: RunFolder) -> None:
    rows = _rows(12)
    for k in range(1, 13):
        folder.save_checkpoint({"k": k}, rows[:k])
    path = folder.path / "history.csv"
    full = path.read_bytes()
    # the last rows were appended but not yet forced to disk: a power cut can lose them
    path.write_bytes(full[: full.index(b"\n9,")])
    again = RunFolder.open(folder.path)
    loaded = again.load_checkpoint()
    assert loaded is not None
    assert loaded.history == rows
    again.restore_history(loaded)
    assert path.read_bytes() == full
    # with more lost than the checkpoint carries, the history is refused
    path.write_bytes(full[: full.index(b"\n1,")])
    with pytest.raises(tmo.TmoIOError, match="lacks rows that the checkpoint stands for"):
        RunFolder.open(folder.path).load_checkpoint()


def test_failed_write_keeps_the_old_file(folder: RunFolder, monkeypatch: pytest.MonkeyPatch) -> None:
    folder.save_checkpoint({"k": 1}, _rows(1))

    def boom(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(tmo.TmoIOError, match="disk full"):
        folder.save_checkpoint({"k": 2}, _rows(2))
    monkeypatch.undo()
    loaded = folder.load_checkpoint()
    assert loaded is not None
    assert loaded.state == {"k": 1}
    assert loaded.history == _rows(1)
    assert not list(folder.path.glob("*.tmp"))  # the failed write removed its temporary file
    (folder.path / "checkpoint.npz.123.ab.tmp").write_bytes(b"left by a killed writer")
    assert folder.remove_stale_tmp() == [folder.path / "checkpoint.npz.123.ab.tmp"]


def test_write_best_and_write_text(folder: RunFolder, problem: tmo.Problem) -> None:
    best = tmo.mapping.sampled(problem, seed=1)
    folder.write_best(best, 3.25)
    assert tmo.Mapping.load(folder.path / "best.json", problem) == best
    assert json.loads((folder.path / "best.json").read_text()) == best.to_dict()
    np.testing.assert_array_equal(np.load(folder.path / "best.npy"), best.theta)
    assert json.loads((folder.path / "summary.json").read_text())["best_throughput"] == 3.25
    folder.write_text("archive.csv", "a,b\n1,2\n")
    assert (folder.path / "archive.csv").read_text() == "a,b\n1,2\n"
    for bad in ("", "sub/archive.csv", "..", "/etc/x"):
        with pytest.raises(tmo.ConfigError, match="plain file name"):
            folder.write_text(bad, "x")
    assert not list(folder.path.glob("*.tmp"))


def test_open_reads_the_folder(folder: RunFolder) -> None:
    again = RunFolder.open(folder.path)
    assert again.config == folder.config
    assert again.path == folder.path
    assert "test" in repr(again)


def test_open_errors(tmp_path: Path, folder: RunFolder) -> None:
    with pytest.raises(tmo.TmoIOError, match="no run folder"):
        RunFolder.open(tmp_path / "missing")
    (tmp_path / "file").write_text("x")
    with pytest.raises(tmo.TmoIOError, match="not a directory"):
        RunFolder.open(tmp_path / "file")
    (tmp_path / "empty").mkdir()
    with pytest.raises(tmo.TmoIOError, match=r"not a run folder: it has no config\.json"):
        RunFolder.open(tmp_path / "empty")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "config.json").write_text("{not json")
    with pytest.raises(
        tmo.TmoIOError, match=r"run configuration .*config\.json is damaged: is not valid JSON"
    ):
        RunFolder.open(bad)
    (bad / "config.json").write_bytes(b"{\xff}")
    with pytest.raises(tmo.TmoIOError, match=r"is damaged: is not UTF-8 text .*restore config\.json"):
        RunFolder.open(bad)
    (bad / "config.json").write_text("[1, 2]")
    with pytest.raises(tmo.ConfigError, match="expected a JSON object"):
        RunFolder.open(bad)
    (bad / "config.json").write_text('{"kind": "ea"}')
    with pytest.raises(tmo.ConfigError, match="lacks format, config, seed"):
        RunFolder.open(bad)
    data = dict(folder.config, format=99)
    (bad / "config.json").write_text(json.dumps(data))
    with pytest.raises(tmo.ConfigError, match="format 99"):
        RunFolder.open(bad)
    # both are ValueError / OSError for callers that catch the builtin ones
    with pytest.raises(OSError, match="no run folder"):
        RunFolder.open(tmp_path / "missing")


def test_damaged_checkpoint_is_an_io_error(folder: RunFolder) -> None:
    (folder.path / "checkpoint.npz").write_bytes(b"not an npz")
    with pytest.raises(tmo.TmoIOError, match="damaged or not a tmo checkpoint"):
        folder.load_checkpoint()
    np.savez(folder.path / "checkpoint.npz", other=np.arange(3))
    with pytest.raises(tmo.TmoIOError, match="not a tmo checkpoint"):
        folder.load_checkpoint()
    # an object array inside the npz would need pickle to load: refused, not unpickled
    np.savez(folder.path / "checkpoint.npz", __meta__=np.array([{"a": 1}], dtype=object))
    with pytest.raises(tmo.TmoIOError, match="damaged or not a tmo checkpoint"):
        folder.load_checkpoint()


class _Payload:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (os.system, (f"touch {self.marker}",))


def test_a_crafted_pickle_checkpoint_is_refused_and_never_loaded(folder: RunFolder, tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    (folder.path / "checkpoint.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    with pytest.raises(tmo.ConfigError, match="does not load pickles"):
        folder.load_checkpoint()
    assert not marker.exists()


def test_a_checkpoint_of_another_run_or_an_edited_config_is_refused(
    folder: RunFolder, tmp_path: Path, problem: tmo.Problem
) -> None:
    folder.save_checkpoint({"k": 1}, _rows(1))
    other = RunFolder.create(
        tmp_path / "other", kind="test", config={**CONFIG, "lam": 99}, seed=7, problem=problem
    )
    shutil.copy(folder.path / "checkpoint.npz", other.path / "checkpoint.npz")
    with pytest.raises(tmo.ConfigError, match=r"belongs to another run.*differing: config\.lam"):
        other.load_checkpoint()
    stored = json.loads((folder.path / "config.json").read_text())
    stored["problem"]["config"]["alpha"] = 2.0
    (folder.path / "config.json").write_text(json.dumps(stored))
    with pytest.raises(tmo.ConfigError, match=r"differing: problem\.config\.alpha"):
        RunFolder.open(folder.path).load_checkpoint()


def test_a_history_without_its_checkpoint_is_refused(folder: RunFolder) -> None:
    folder.save_checkpoint({"k": 1}, _rows(2))
    (folder.path / "checkpoint.npz").unlink()
    with pytest.raises(tmo.ConfigError, match=r"has a history .* but no checkpoint\.npz"):
        folder.load_checkpoint()
    # one row is what a run killed between its first row and its first checkpoint leaves: it starts over
    (folder.path / "history.csv").write_text(tmo.runs.history.history_csv(_rows(1)))
    assert folder.load_checkpoint() is None
    (folder.path / "history.csv").unlink()
    assert folder.load_checkpoint() is None


def test_create_refuses_a_non_empty_folder_and_sanitises_floor_names(
    tmp_path: Path, problem: tmo.Problem, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    with pytest.raises(tmo.ConfigError, match="not an empty folder"):
        RunFolder.create(tmp_path / "mine", kind="t", config=CONFIG, seed=0, problem=problem)
    evil = tmo.Problem(
        tmo.Floor.from_layout(problem.floor.layout, name="x/../../../escaped"),
        problem.n_destinations,
        problem.n_agents,
        problem.horizon,
    )
    monkeypatch.chdir(tmp_path)
    made = RunFolder.create(None, kind="t", config=CONFIG, seed=0, problem=evil)
    assert made.path.parent == Path("runs")
    assert "/" not in made.path.name
    assert ".." not in made.path.name


# --- reading a run folder back ------------------------------------------------------------------------------

DATA = Path(__file__).resolve().parents[1] / "data" / "runs"
#: The run of tests/data/runs/format2-ea, written by tmo before run folder format 3 (its config.json records
#: the revision): cut after its initial population and two iterations (their checkpoint, history and best), to
#: be resumed. format2-ea.expected.json holds what that tmo's uninterrupted run gave; format2-map-elites is a
#: finished MAP-Elites run of the same tmo (its archive.png left out).
OLD_EA = tmo.EAConfig(lam=4, n_sims=2, n_evals=24, seed=7, n_threads=1)
OLD_EA_PROBLEM = tmo.Problem(tmo.Floor.small(), 10, 40, 300, disabled=[0], pinned={1: 2})
TIMING = ("evals_per_s", "elapsed_s", "sim_s", "iteration_s")


def test_history_columns_are_arrays(folder: RunFolder) -> None:
    rows = _rows(3)
    rows[1]["archive_size"] = 2  # a column a row lacks is NaN there
    folder.save_checkpoint({}, rows)
    cols = folder.history_columns()
    assert list(cols) == [*HISTORY_COLUMNS, "archive_size"]
    assert cols["iteration"].dtype == np.int64
    assert cols["iteration"].tolist() == [0, 1, 2]
    assert cols["evaluations"].tolist() == [4, 8, 12]
    assert cols["mean"].dtype == np.float64
    assert cols["mean"].tolist() == [r["mean"] for r in rows]  # exactly: the CSV keeps full precision
    assert cols["archive_size"].dtype == np.float64
    np.testing.assert_array_equal(cols["archive_size"], [np.nan, 2.0, np.nan])


def test_a_damaged_history_names_the_row(folder: RunFolder) -> None:
    folder.save_checkpoint({}, _rows(2))
    path = folder.path / "history.csv"
    path.write_text(path.read_text().replace("0.5", "x", 1))
    with pytest.raises(tmo.TmoIOError, match=r"history .* is damaged: row 2, column 'mean' holds 'x'"):
        folder.history_columns()
    path.write_text(",".join(HISTORY_COLUMNS) + "\n1,2\n")
    with pytest.raises(tmo.TmoIOError, match="row 2 has 2 cells, the header 6; restore it from a copy"):
        folder.history_columns()
    path.write_bytes(b"iteration\n\xff\n")
    with pytest.raises(tmo.TmoIOError, match="is damaged: is not UTF-8 text"):
        folder.history_columns()


def test_best_is_a_mapping_of_the_runs_problem(folder: RunFolder, problem: tmo.Problem) -> None:
    with pytest.raises(tmo.TmoIOError, match="holds no best mapping yet"):
        folder.best()
    best = tmo.mapping.sampled(problem, seed=1)
    folder.write_best(best, 3.25)
    got = folder.best()
    assert isinstance(got, tmo.Mapping)
    assert got == best
    assert repr(got.problem) == repr(problem)
    (folder.path / "best.npy").unlink()  # best.json alone (as an earlier tmo wrote it) is enough
    assert folder.best() == best
    np.save(folder.path / "best.npy", np.zeros(3, dtype=np.int64))
    with pytest.raises(tmo.MappingError):
        folder.best()


def test_only_map_elites_has_an_archive(folder: RunFolder) -> None:
    with pytest.raises(
        tmo.ConfigError, match=r"is a test run; only MAP-Elites runs \(kind map-elites\) have an archive"
    ):
        folder.archive()


def _old(name: str, tmp_path: Path) -> Path:
    """A copy of a run folder that an earlier tmo wrote (tests/data/runs), safe to resume."""
    return Path(shutil.copytree(DATA / name, tmp_path / name))


def test_a_format_2_folder_opens_and_reads(tmp_path: Path) -> None:
    run = RunFolder.open(_old("format2-ea", tmp_path))
    assert run.config["format"] == 2
    assert "sim_config" in run.config["problem"]  # the earlier description of the problem
    problem = run.problem()
    assert problem.to_dict() == OLD_EA_PROBLEM.to_dict()
    cols = run.history_columns()
    assert cols["iteration"].tolist() == [0, 1, 2]
    assert cols["evaluations"].tolist() == [4, 8, 12]
    best = run.best()
    assert best.problem.disabled == [0]
    assert best.theta[0] == -1  # the rules hold
    assert best.theta[1] == 2
    assert float(cols["best"][-1]) == json.loads((run.path / "summary.json").read_text())["best_throughput"]
    run.check_matches(
        kind="ea", config=OLD_EA.to_dict(), seed=7, problem=OLD_EA_PROBLEM, ignore=("n_threads",)
    )
    with pytest.raises(tmo.ConfigError, match=r"problem\.pinned"):
        run.check_matches(
            kind="ea", config=OLD_EA.to_dict(), seed=7, problem=OLD_EA_PROBLEM.replace(pinned={})
        )


def test_a_format_2_folder_resumes_to_the_result_its_tmo_gave(tmp_path: Path) -> None:
    path = _old("format2-ea", tmp_path)
    want = json.loads((DATA / "format2-ea.expected.json").read_text())
    before = RunFolder.open(path).config
    res = tmo.run_ea(OLD_EA_PROBLEM, OLD_EA, resume=path, progress=False)
    assert res.best.theta.tolist() == want["best_theta"]
    assert res.best_throughput == want["best_throughput"]
    assert res.n_evals == want["n_evals"] == 24
    strip = [{k: v for k, v in row.items() if k not in TIMING} for row in want["history"]]
    assert [{k: v for k, v in row.items() if k not in TIMING} for row in res.history] == strip
    # the folder stays a format 2 folder (its checkpoints keep its identity) and reads on
    assert RunFolder.open(path).config == before
    assert RunFolder.open(path).history_columns()["evaluations"].tolist() == [4, 8, 12, 16, 20, 24]
    again = tmo.run_ea(OLD_EA_PROBLEM, resume=path, progress=False)  # the run's own configuration
    assert again.best == res.best


def test_format_2_folders_plot(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from click.testing import CliRunner

    from tmo.cli.main import cli

    for name in ("format2-ea", "format2-map-elites"):
        out = tmp_path / f"pictures-{name}"
        result = CliRunner().invoke(cli, ["plot", str(_old(name, tmp_path)), "--out", str(out)])
        assert result.exit_code == 0, result.output
        assert (out / "progress.png").stat().st_size > 0
        assert (out / "best_mapping.png").stat().st_size > 0
    assert (out / "archive.png").stat().st_size > 0


def test_the_archive_from_its_csv_and_from_the_checkpoint(tmp_path: Path) -> None:
    pytest.importorskip("ribs")
    run = RunFolder.open(_old("format2-map-elites", tmp_path))
    archive = run.archive()
    assert len(archive) == 2
    assert archive.dims == (4, 4)
    assert archive.ranges is not None
    assert archive.cells.tolist() == [[1, 1], [1, 2]]
    assert archive.mappings.shape == (2, tmo.Floor.small().n_chutes)
    assert archive.objectives.tolist() == [5.083333333333333, 5.37]
    assert float(archive.objectives.max()) == run.history_columns()["best"][-1]
    grid = archive.grid()
    assert grid.shape == (4, 4)
    assert grid[1, 2] == 5.37
    assert int(np.isfinite(grid).sum()) == 2
    for theta in archive.mappings:
        tmo.Mapping(theta, run.problem())  # every elite is a valid mapping of the run's problem
    (run.path / "archive.csv").unlink()
    again = run.archive()  # from the checkpoint's arrays, placed in cells as pyribs places them
    for field in ("cells", "objectives", "measures", "mappings"):
        np.testing.assert_array_equal(getattr(again, field), getattr(archive, field))
    assert (again.dims, again.ranges) == (archive.dims, archive.ranges)


def test_the_archive_of_a_new_run_matches_its_checkpoint(tmp_path: Path) -> None:
    pytest.importorskip("ribs")
    problem = tmo.Problem(tmo.Floor.small(), 10, 40, 200)
    config = tmo.MapElitesConfig(lam=8, n_sims=1, n_evals=40, dims=(5, 5), seed=3, n_threads=1)
    res = tmo.run_map_elites(problem, config, out=tmp_path / "qd", progress=False)
    run = RunFolder.open(tmp_path / "qd")
    archive = run.archive()
    assert len(archive) == int(run.history_columns()["archive_size"][-1]) >= 2
    assert float(archive.objectives.max()) == res.best_throughput
    assert run.best() == res.best
    (run.path / "archive.csv").unlink()
    again = run.archive()
    np.testing.assert_array_equal(again.cells, archive.cells)
    np.testing.assert_array_equal(again.mappings, archive.mappings)
    (run.path / "checkpoint.npz").unlink()
    (run.path / "history.csv").unlink()
    with pytest.raises(tmo.TmoIOError, match="holds no archive yet"):
        run.archive()
