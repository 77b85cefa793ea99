"""Day-to-day operations of a sortation floor, above the optimisers.

Re-optimisation within a change budget with its work order, and the throughput / changes trade-off. (The chute
rules, volume scenarios and their objective belong to the problem: :mod:`tmo.problem`.)

Modules: :mod:`~tmo.operations.work_order` (the changes from today's mapping, ordered by their gain),
:mod:`~tmo.operations.tradeoff` (throughput against the number of changed chutes).
"""
