"""Where the default ``tmo optimize`` spends its time: the core's simulations against everything else.

Runs ``tmo optimize`` (no options but ``--out`` and ``--no-progress``: the demo on the bundled small floor)
in this process and prints the run's wall time, the time inside the core's ``evaluate_batch`` (the
simulations) and its share. By default under :mod:`cProfile`, which also lists the functions that took the
most time of their own (and slows Python code down, not the core); with ``--timer``, with a clock around the
core's ``evaluate_batch`` alone. Extra arguments after ``--`` are passed on to ``tmo optimize``.

Example::

    .venv/bin/python benches/profile_demo.py
    .venv/bin/python benches/profile_demo.py --timer
    .venv/bin/python benches/profile_demo.py --top 30 -- --evals 2000
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import tempfile
import time
from pathlib import Path
from typing import Any

from tmo import _core
from tmo.cli.main import cli as tmo_cli


def _core_seconds(stats: pstats.Stats) -> float:
    """Cumulative seconds of the core's ``evaluate_batch`` (a builtin of ``tmo._core``)."""
    total = 0.0
    for (_file, _line, name), (_cc, _nc, _tt, ct, _callers) in stats.stats.items():  # type: ignore[attr-defined]
        if "evaluate_batch" in name and "tmo._core" in name:
            total += ct
    return total


def _timed(cli: list[str]) -> tuple[float, float]:
    """Runs ``tmo`` with ``cli``, a clock around the core's ``evaluate_batch``: wall and core seconds."""
    real = _core.evaluate_batch
    spent = [0.0]

    def timed(*args: Any, **kwargs: Any) -> Any:
        t = time.perf_counter()
        try:
            return real(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - t

    _core.evaluate_batch = timed  # tmo.evaluate calls it through the module
    t0 = time.perf_counter()
    try:
        tmo_cli.main(cli, standalone_mode=False)
    finally:
        _core.evaluate_batch = real
    return time.perf_counter() - t0, spent[0]


def main_profile(argv: list[str] | None = None) -> None:
    """Profiles one ``tmo optimize`` run and prints the share of its time spent simulating."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timer", action="store_true", help="a clock around the core, not cProfile")
    parser.add_argument("--top", type=int, default=15, help="functions to list by their own time")
    parser.add_argument("--dump", type=Path, help="also write the raw profile here (for snakeviz, pstats)")
    parser.add_argument("optimize_args", nargs="*", help="arguments for tmo optimize (after --)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cli = ["optimize", "--out", str(out), "--no-progress", *args.optimize_args]
        if args.timer:
            wall, core = _timed(cli)
            print(f"\ntmo {' '.join(cli[:1] + args.optimize_args)}: {wall:.1f} s wall")
            print(f"core evaluate_batch: {core:.1f} s = {100 * core / wall:.1f}% of the run")
            return
        profiler = cProfile.Profile()
        t0 = time.perf_counter()
        profiler.enable()
        try:
            tmo_cli.main(cli, standalone_mode=False)
        finally:
            profiler.disable()
        wall = time.perf_counter() - t0
        stats = pstats.Stats(profiler)
        if args.dump is not None:
            stats.dump_stats(args.dump)
    core = _core_seconds(stats)
    print(f"\ntmo {' '.join(cli[:1] + args.optimize_args)}: {wall:.1f} s wall (profiled)")
    print(f"core evaluate_batch: {core:.1f} s = {100 * core / wall:.1f}% of the run")
    print(f"\nthe {args.top} functions with the most time of their own:")
    stats.sort_stats("tottime").print_stats(args.top)


if __name__ == "__main__":
    main_profile()
