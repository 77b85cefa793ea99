"""Pictures of floors, mappings, runs and replays (import the modules explicitly).

:mod:`tmo.viz.plots` draws floors and mappings, optimisation runs, MAP-Elites archives, robot-count sweeps and
change budgets (matplotlib, the ``viz`` extra; the run pictures live in :mod:`tmo.viz.runplots`);
:mod:`tmo.viz.words` holds the words of their titles and axes, :mod:`tmo.viz.legend` places their legends
clear of the data; :mod:`tmo.viz.trace` traces one simulation step by step; :mod:`tmo.viz.html` writes it as
a self-contained HTML replay; :mod:`tmo.viz.replay` animates it as a GIF (``viz`` extra) or exports it for
PlanViz; :mod:`tmo.viz.colors` holds the colours they share.
"""
