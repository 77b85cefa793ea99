"""The run loop every optimiser shares: an ask/tell optimiser over tmo's simulator, in a run folder.

:func:`run` makes or reopens the run folder (:class:`tmo.optim.session.Session`), restores the optimiser from
its last checkpoint, and then, until the budget is spent, asks for a batch, evaluates it with
:func:`tmo.evaluate_batch` as the optimiser's :attr:`~tmo.optim.asktell.Optimizer.request` says, tells the
result, and after every iteration appends the history row, checkpoints the optimiser's state (written at most
every :data:`~tmo.optim.session.CHECKPOINT_EVERY_S` seconds, and always at the end) and writes its files. A
resumed run therefore ends with exactly the result of an uninterrupted one.
"""

from __future__ import annotations

from concurrent.futures import Executor
from pathlib import Path
from typing import TypeVar

from tmo._core import Problem
from tmo.optim.asktell import Optimizer, OptimizerState
from tmo.optim.config import OptimConfig
from tmo.optim.result import OptimResult
from tmo.optim.session import Session, resume_config
from tmo.optim.space import SearchSpace

__all__ = ["run"]

_C = TypeVar("_C", bound=OptimConfig)


def run(
    cls: type[Optimizer[_C]],
    problem: Problem,
    config: _C,
    *,
    out: Path | str | None,
    resume: Path | str | None,
    progress: bool,
    executor: Executor | None,
) -> OptimResult:
    """Runs optimiser class ``cls`` with ``config`` on ``problem`` until its budget is spent.

    Args:
        cls: The optimiser (a subclass of :class:`tmo.optim.asktell.Optimizer`).
        problem: The problem.
        config: Its configuration; with ``resume``, the default means the run's own.
        out: The run folder to create (None: ``runs/<kind>-<floor>-<UTC time>``).
        resume: An existing run folder to continue from its last checkpoint.
        progress: Show a tqdm bar over the budget on stderr.
        executor: Evaluate each batch in chunks on this executor (None: here).

    Returns:
        The optimiser's result.

    Raises:
        ConfigError: If the configuration cannot run on ``problem``, or the run folder arguments are wrong.
        ClusterError: If ``executor`` cannot run a batch; the message names the run folder to resume.
        TmoIOError: If the run folder cannot be read or written.
    """
    config = cls.prepare(problem, resume_config(config, resume, kind=cls.KIND))
    space = SearchSpace.for_config(problem, config)  # refuses an infeasible budget before any folder exists
    with Session.start(
        cls.KIND, config, problem, out=out, resume=resume, state_keys=cls.STATE_KEYS, executor=executor
    ) as session:
        state = None if session.state is None else OptimizerState(session.state, session.arrays)
        opt = cls(problem, config, state=state, space=space, clock=session.elapsed)
        seed, objective = int(config.seed), str(config.objective)  # type: ignore[attr-defined]
        desc, unit = opt.describe(), cls.UNIT
        with session.progress(opt.total, opt.spent, unit=unit, desc=desc, enabled=progress) as bar:
            while not opt.finished:
                spent = opt.spent
                while True:  # the batches of one iteration
                    thetas = opt.ask()
                    request = opt.request
                    assert request is not None
                    res = session.evaluate(
                        thetas,
                        problem,
                        n_sims=request.n_sims,
                        seed=seed,
                        index_offset=request.index_offset,
                        record_usage=request.record_usage,
                        objective=objective,
                    )
                    opt.tell(res)
                    if opt.request is None:
                        break
                assert opt.last_row is not None
                session.history.append({"iteration": len(session.history), **opt.last_row})
                checkpoint = opt.state()
                session.checkpoint(checkpoint.data, checkpoint.arrays or None)
                opt.write_outputs(session.folder, final=False)
                bar.update(opt.spent - spent)
                bar.set_postfix(opt.postfix(), refresh=False)
            bar.update(opt.total - opt.spent)  # the budget is spent: what is left cannot pay for an iteration
        session.save_held()  # the last iteration's checkpoint, if it came too soon after the one before
        opt.write_outputs(session.folder, final=True)
        session.folder.sync()  # the finished run's files are all on disk
        return opt.result(session.folder.path, session.history)
