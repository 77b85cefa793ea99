"""Run folders: what an optimisation run writes, and reading it back.

:class:`RunFolder` creates, opens and resumes a run's folder (:mod:`tmo.runs.folder`, which lists its files)
and reads it back: the problem, the history as columns, the best mapping and MAP-Elites' archive. The
checkpoint's format and the run's identity are in :mod:`tmo.runs.checkpoint`; the problem a folder of any
format records in :mod:`tmo.runs.record`; the history and the archive files in :mod:`tmo.runs.history` and
:mod:`tmo.runs.archive`; versions and the git revision in :mod:`tmo.runs.provenance`.

Run folders sit below the optimisers and the pictures: the optimisers write them (:mod:`tmo.optim`), the
pictures, the study and the command line read them.

Example:
    >>> import tmo
    >>> res = tmo.run_ea(problem, tmo.EAConfig(lam=4, n_evals=40), out="runs/demo")  # doctest: +SKIP
    >>> run = tmo.RunFolder.open("runs/demo")  # doctest: +SKIP
    >>> run.history_columns()["best"], run.best()  # doctest: +SKIP
"""

from tmo.runs.archive import Archive
from tmo.runs.checkpoint import Checkpoint
from tmo.runs.folder import FORMAT, HISTORY_COLUMNS, READABLE_FORMATS, RESUMABLE_FORMATS, History, RunFolder
from tmo.runs.provenance import git_revision, package_versions
from tmo.runs.record import problem_record, recorded_problem

__all__ = [
    "FORMAT",
    "HISTORY_COLUMNS",
    "READABLE_FORMATS",
    "RESUMABLE_FORMATS",
    "Archive",
    "Checkpoint",
    "History",
    "RunFolder",
    "git_revision",
    "package_versions",
    "problem_record",
    "recorded_problem",
]
