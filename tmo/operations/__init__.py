"""Day-to-day operations of a sortation floor.

Chute rules and volume scenarios from files, the robust objective, re-optimisation within a change budget with
its work order, and the throughput / changes trade-off.

Modules: :mod:`~tmo.operations.files` (the CSV files), :mod:`~tmo.operations.objective` (mean, worst or CVaR
over scenarios), :mod:`~tmo.operations.work_order` (the changes from today's mapping, ordered by their gain),
:mod:`~tmo.operations.tradeoff` (throughput against the number of changed chutes).
"""
