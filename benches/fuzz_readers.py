"""A long fuzz run of tmo's file readers: how many hostile inputs end in an error that is not a tmo.TmoError.

It feeds every target of ``tests/test_fuzz_readers.py`` (problem files as bytes and as mutated records,
the CSV files, JSON and ``.npy`` mappings, run folders' ``config.json``, checkpoints) ``--examples``
inputs in all, split evenly, and prints, per target, the inputs tried and the untyped errors (with the
first few kinds and where they were raised). The exit status is 1 if any input gave an untyped error.

Run from the repository root::

    .venv/bin/python benches/fuzz_readers.py --examples 20000

Last measured on 2026-12-22: 20,000 inputs (2,500 per target), 0 untyped errors; before the readers were
typed, 326 of 4,000 (benches/README.md, "Fuzzing the readers").
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections import Counter
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hypothesis import HealthCheck, given, settings

from tests.test_fuzz_readers import TARGETS, Target, untyped


def fuzz(name: str, target: Target, n: int) -> tuple[int, Counter[str]]:
    """Feeds ``target`` ``n`` inputs; the count fed and the untyped errors by kind and place."""
    seen = [0]
    kinds: Counter[str] = Counter()

    @settings(
        max_examples=n,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(target.strategy())
    def run(value: Any) -> None:
        seen[0] += 1
        error = untyped(target, value)
        if error is not None:
            frame = traceback.extract_tb(error.__traceback__)[-1]
            kinds[f"{type(error).__name__} at {Path(frame.filename).name}:{frame.lineno}"] += 1

    run()
    return seen[0], kinds


def main() -> int:
    """Runs the fuzzing and prints the counts."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=2000, help="inputs in all, split over the targets")
    parser.add_argument("--only", nargs="*", default=None, help="fuzz only these targets")
    args = parser.parse_args()
    names = sorted(TARGETS) if not args.only else args.only
    per = max(args.examples // len(names), 1)
    total_in, total_bad = 0, 0
    for name in names:
        n, kinds = fuzz(name, TARGETS[name], per)
        bad = sum(kinds.values())
        total_in, total_bad = total_in + n, total_bad + bad
        print(f"{name:18} {n:6} inputs, {bad:5} untyped errors")
        for kind, count in kinds.most_common(6):
            print(f"{'':20}{count:5}  {kind}")
    print(f"{'total':18} {total_in:6} inputs, {total_bad:5} untyped errors")
    return 1 if total_bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
