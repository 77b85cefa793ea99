"""The command line with bad input, faults and misuse: one `error:` line, exit status 2, nothing clobbered."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import tmo

TINY = ("--lam", "5", "--evals", "20", "--sims", "2", "--horizon", "100", "--threads", "2", "--no-progress")


def run(*args: str, cwd: Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tmo", *args], capture_output=True, text=True, cwd=cwd, check=False, env=env
    )


def one_error(out: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert "Traceback" not in out.stderr, out.stderr
    for needle in needles:
        assert needle in out.stderr, out.stderr


@pytest.fixture(scope="module")
def ea_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("ea")
    out = run("optimize", "--method", "ea", *TINY, "--out", "run", cwd=d)
    assert out.returncode == 0, out.stderr
    return d / "run"


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_a_floor_name_cannot_escape_the_run_folder(tmp_path: Path) -> None:
    evil = tmo.Floor.from_layout(tmo.Floor.small().layout, name="x/../../../escaped")
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "evil.json").write_text(evil.to_json())
    out = run("optimize", "--floor", "evil.json", *TINY, cwd=tmp_path / "work")
    assert out.returncode == 0, out.stderr
    made = list((tmp_path / "work" / "runs").iterdir())
    assert len(made) == 1
    assert made[0].parent == tmp_path / "work" / "runs"
    assert not (tmp_path / "escaped").exists()
    assert not any(p.name.startswith("escaped") for p in tmp_path.iterdir())


def test_an_edited_config_is_not_resumed(ea_run: Path, tmp_path: Path) -> None:
    run_dir = _copy(ea_run, tmp_path / "run")
    cfg = json.loads((run_dir / "config.json").read_text())
    cfg["problem"]["config"]["alpha"] = 2.0
    (run_dir / "config.json").write_text(json.dumps(cfg))
    one_error(run("optimize", "--resume", str(run_dir), cwd=tmp_path), "belongs to another run", "alpha")


def test_another_runs_checkpoint_is_not_resumed(ea_run: Path, tmp_path: Path) -> None:
    out = run("optimize", "--method", "ea", *TINY, "--seed", "9", "--out", "other", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    (tmp_path / "other" / "checkpoint.npz").write_bytes((ea_run / "checkpoint.npz").read_bytes())
    one_error(run("optimize", "--resume", "other", cwd=tmp_path), "belongs to another run", "seed")


def test_a_deleted_checkpoint_is_refused_not_restarted(ea_run: Path, tmp_path: Path) -> None:
    run_dir = _copy(ea_run, tmp_path / "run")
    history = (run_dir / "history.csv").read_text()
    (run_dir / "checkpoint.npz").unlink()
    one_error(run("optimize", "--resume", str(run_dir), cwd=tmp_path), "has a history")
    assert (run_dir / "history.csv").read_text() == history


def test_out_refuses_a_non_empty_folder(tmp_path: Path) -> None:
    (tmp_path / "history.csv").write_text("mine\n")
    one_error(run("optimize", *TINY, "--out", ".", cwd=tmp_path), "not an empty folder")
    assert (tmp_path / "history.csv").read_text() == "mine\n"


def test_repair_does_not_overwrite_its_input_without_force(tmp_path: Path) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 1000)
    tmo.mapping.random_valid(problem, seed=1).save(tmp_path / "m.json")
    before = (tmp_path / "m.json").read_text()
    out = run("repair", "m.json", "--out", "m.json", cwd=tmp_path)
    assert out.returncode == 2
    assert "--force" in out.stderr
    assert (tmp_path / "m.json").read_text() == before
    assert run("repair", "m.json", "--out", "m.json", "--force", cwd=tmp_path).returncode == 0


def test_repair_refuses_a_chute_listed_twice(tmp_path: Path) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 1000)
    data = tmo.mapping.random_valid(problem, seed=1).to_dict()
    keys = sorted(data, key=int)
    data[keys[1]] = [*data[keys[1]], data[keys[0]][0]]
    (tmp_path / "twice.json").write_text(json.dumps(data))
    one_error(run("repair", "twice.json", "--out", "x.json", cwd=tmp_path), "is listed for destinations")


@pytest.mark.parametrize(
    ("name", "content", "needle"),
    [
        ("latin.json", b'\xff\xfe{"0": [1]}', "not UTF-8"),
        ("garbage.npy", b"garbage\n", "not a valid .npy array"),
        ("floats.json", None, "whole numbers"),
        ("other.json", None, "another"),
    ],
)
def test_evaluate_names_a_bad_mapping_file(
    tmp_path: Path, name: str, content: bytes | None, needle: str
) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 1000)
    path = tmp_path / name
    if name == "floats.json":
        data = tmo.mapping.random_valid(problem, seed=1).to_dict()
        first = next(iter(data))
        data[first] = [data[first][0] + 0.5, *data[first][1:]]
        path.write_text(json.dumps(data))
    elif name == "other.json":  # a mapping of setup 1's floor, given for the small floor
        setup1 = tmo.Problem.setup(1)
        tmo.mapping.random_valid(setup1, seed=0).save(path)
    else:
        assert content is not None
        path.write_bytes(content)
    one_error(run("evaluate", name, "--horizon", "50", cwd=tmp_path), needle)


def test_a_floor_file_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    (tmp_path / "bom.json").write_bytes(b"\xef\xbb\xbf" + tmo.Floor.small().to_json().encode())
    out = run("evaluate", "--floor", "bom.json", "--horizon", "50", cwd=tmp_path)
    assert out.returncode == 0, out.stderr


def test_plot_names_a_damaged_history_and_an_unwritable_output(ea_run: Path, tmp_path: Path) -> None:
    run_dir = _copy(ea_run, tmp_path / "run")
    (tmp_path / "afile").write_text("x")
    one_error(run("plot", str(run_dir), "--out", "afile/sub", cwd=tmp_path), "cannot write")
    (run_dir / "history.csv").write_bytes(b"iteration,evaluations\n\xff\xfe,1\n")
    one_error(run("plot", str(run_dir), cwd=tmp_path), "history.csv is damaged")


def test_a_config_missing_a_field_is_one_error(ea_run: Path, tmp_path: Path) -> None:
    run_dir = _copy(ea_run, tmp_path / "run")
    cfg = json.loads((run_dir / "config.json").read_text())
    del cfg["problem"]["n_agents"]
    (run_dir / "config.json").write_text(json.dumps(cfg))
    one_error(run("plot", str(run_dir), cwd=tmp_path), "recorded problem is incomplete")
    one_error(run("optimize", "--resume", str(run_dir), cwd=tmp_path), "recorded problem is incomplete")


def test_huge_archive_dims_are_refused_before_any_folder_is_made(tmp_path: Path) -> None:
    out = run(
        "optimize", "--method", "map-elites", "--dims", "100000", "100000", *TINY, "--out", "qd", cwd=tmp_path
    )
    one_error(out, "dims")
    assert not (tmp_path / "qd").exists()


def test_a_broken_cbc_is_one_error(tmp_path: Path) -> None:
    fake = tmp_path / "cbc"
    fake.write_text("#!/bin/sh\nexit 3\n")
    fake.chmod(0o755)
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 1000)
    tmo.mapping.random_valid(problem, seed=1).save(tmp_path / "m.json")
    env = {**os.environ, "TMO_CBC": str(fake)}
    out = run("repair", "m.json", "--method", "milp", "--out", "r.json", cwd=tmp_path, env=env)
    one_error(out, "CBC")


def test_a_second_process_is_refused_while_the_first_holds_the_run(ea_run: Path, tmp_path: Path) -> None:
    run_dir = _copy(ea_run, tmp_path / "run")
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock = {"pid": holder.pid, "host": os.uname().nodename, "started": "now"}
        (run_dir / "run.lock").write_text(json.dumps(lock))
        one_error(run("optimize", "--resume", str(run_dir), cwd=tmp_path), f"in use by process {holder.pid}")
    finally:
        holder.kill()
        holder.wait()
    # the holder is gone: its lock is stale and taken over
    out = run("optimize", "--resume", str(run_dir), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert not (run_dir / "run.lock").exists()


def test_ctrl_c_prints_the_resume_command_and_leaves_no_temp_file_nor_lock(tmp_path: Path) -> None:
    args = [sys.executable, "-m", "tmo", "optimize", "--method", "ea", "--lam", "4", "--evals", "2000"]
    args += ["--sims", "2", "--horizon", "3000", "--threads", "1", "--no-progress", "--out", "run"]
    proc = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (tmp_path / "run" / "checkpoint.npz").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert (tmp_path / "run" / "checkpoint.npz").exists()
    time.sleep(0.3)  # inside a batch
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "tmo optimize --resume" in err
    assert "Traceback" not in err
    assert not list((tmp_path / "run").glob("*.tmp"))
    assert not (tmp_path / "run" / "run.lock").exists()
    resumed = run("optimize", "--resume", "run", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr


def test_resume_keeps_the_runs_work_order_sims(tmp_path: Path) -> None:
    problem = tmo.Problem(tmo.Floor.small(), 13, 55, 100)
    tmo.mapping.random_valid(problem, seed=4).save(tmp_path / "today.json")
    first = run(
        "optimize", "--from", "today.json", "--work-order-sims", "3", *TINY, "--out", "run", cwd=tmp_path
    )
    assert first.returncode == 0, first.stderr
    assert "(3 simulations per comparison)" in first.stdout
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["outputs"] == {"work_order_sims": 3}
    order = (tmp_path / "run" / "work_order.csv").read_bytes()
    # other simulations would rewrite work_order.csv with other estimates: refused, nothing written
    one_error(
        run("optimize", "--resume", "run", "--work-order-sims", "4", cwd=tmp_path),
        "--work-order-sims 4 conflicts with the run",
        "work_order_sims = 3",
    )
    assert (tmp_path / "run" / "work_order.csv").read_bytes() == order
    again = run("optimize", "--resume", "run", "--no-progress", cwd=tmp_path)  # the run's own: 3
    assert again.returncode == 0, again.stderr
    assert "(3 simulations per comparison)" in again.stdout
    assert (tmp_path / "run" / "work_order.csv").read_bytes() == order
    same = run("optimize", "--resume", "run", "--work-order-sims", "3", "--no-progress", cwd=tmp_path)
    assert same.returncode == 0, same.stderr
