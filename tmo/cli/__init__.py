"""The ``tmo`` command line (``tmo --help``; ``docs/cli.md``).

One module per command group:

- :mod:`tmo.cli.main`: the ``tmo`` group and the ``floors``, ``evaluate``, ``greedy`` and ``repair`` commands;
- :mod:`tmo.cli.optimize`: ``optimize`` (optimisation runs, new or resumed) and ``plot`` (their pictures);
- :mod:`tmo.cli.compare`: ``compare``, mappings side by side on the same random streams;
- :mod:`tmo.cli.tradeoff`: ``tradeoff``, throughput against the number of changed chutes;
- :mod:`tmo.cli.replay`: ``replay``, one simulation as an HTML page, a GIF or a PlanViz export;
- :mod:`tmo.cli.study`: ``study``, the study reproduced and its page written;
- :mod:`tmo.cli.common`: the options and helpers the commands share (problem and scheduler options, running a
  command as a program);
- :mod:`tmo.cli.jsonout`: the ``--json`` output of ``evaluate``, ``greedy`` and ``repair``;
- :mod:`tmo.cli.outputs`: the files the commands write, checked first (none replaces an input, or a file tmo
  did not write, without ``--force``);
- :mod:`tmo.cli.today`: today's mapping as the commands report it (chute names, volume-bound warnings, the
  reasons of a repair's changes).
"""

from tmo.cli.main import main

__all__ = ["main"]
