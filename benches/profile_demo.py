"""Where the default ``tmo optimize`` spends its time: the core's simulations against everything else.

Runs ``tmo optimize`` (no options but ``--out`` and ``--no-progress``: the demo on the bundled small floor)
in this process under :mod:`cProfile`, then prints the run's wall time, the time inside the core's
``evaluate_batch`` (the simulations) and its share, and the functions that took the most time of their own
outside it. Extra arguments are passed on to ``tmo optimize``.

Example::

    .venv/bin/python benches/profile_demo.py
    .venv/bin/python benches/profile_demo.py --top 30 -- --evals 2000
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import tempfile
import time
from pathlib import Path

from tmo.cli.main import cli as tmo_cli


def _core_seconds(stats: pstats.Stats) -> float:
    """Cumulative seconds of the core's ``evaluate_batch`` (a builtin of ``tmo._core``)."""
    total = 0.0
    for (_file, _line, name), (_cc, _nc, _tt, ct, _callers) in stats.stats.items():  # type: ignore[attr-defined]
        if "evaluate_batch" in name and "tmo._core" in name:
            total += ct
    return total


def main_profile(argv: list[str] | None = None) -> None:
    """Profiles one ``tmo optimize`` run and prints the share of its time spent simulating."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--top", type=int, default=15, help="functions to list by their own time")
    parser.add_argument("--dump", type=Path, help="also write the raw profile here (for snakeviz, pstats)")
    parser.add_argument("optimize_args", nargs="*", help="arguments for tmo optimize (after --)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cli = ["optimize", "--out", str(out), "--no-progress", *args.optimize_args]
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
