"""The optimisers, the ask/tell interface they share, and the one table that names them.

- :mod:`tmo.optim.asktell`: :class:`Optimizer`, the ask/tell interface every optimiser implements
  (``ask()`` a batch of valid mappings, ``tell(values)``, ``best``, ``state()``).
- :mod:`tmo.optim.screened`: the screened EA, tmo's default (:class:`ScreenedEA`, :func:`run_screened_ea`).
- :mod:`tmo.optim.ea`: the study's (1 + lambda) EA (:class:`EA`, :func:`run_ea`).
- :mod:`tmo.optim.map_elites`: the study's MAP-Elites (:class:`MapElites`, :func:`run_map_elites`; needs
  the ``qd`` extra, pyribs, which :mod:`tmo.optim.emitter` loads when a MAP-Elites optimiser is made).
- :mod:`tmo.optim.factorial`: factorial move screening (:class:`FactorialScreening`, :func:`run_factorial`).
- :mod:`tmo.optim.mutation`: the study's initial population and mutation, used by all three.
- The scaffold: :mod:`tmo.optim.config` (parameter checks, budgets, the JSON round trip),
  :mod:`tmo.runs` (run folders), :mod:`tmo.optim.session` (creating or resuming a run, evaluation,
  progress, checkpoints), :mod:`tmo.optim.runner` (the run loop over an ask/tell optimiser) and
  :mod:`tmo.optim.result` (:class:`OptimResult`).

:data:`METHODS` names every optimiser (``tmo optimize --method``); :func:`optimizer` makes one by name::

    opt = tmo.optim.optimizer("screened-ea", problem, seed=0)
"""

import dataclasses as _dataclasses
from collections.abc import Callable as _Callable
from collections.abc import Mapping as _Mapping
from dataclasses import dataclass as _dataclass
from typing import Any as _Any

from tmo._core import Problem as _Problem
from tmo.errors import ConfigError as _ConfigError
from tmo.optim.asktell import Best, Optimizer, OptimizerState, Request
from tmo.optim.config import OptimConfig, StudyBudget
from tmo.optim.ea import EA, EAConfig, run_ea
from tmo.optim.factorial import FactorialConfig, FactorialScreening, run_factorial
from tmo.optim.map_elites import MapElites, MapElitesConfig, QDResult, run_map_elites
from tmo.optim.result import OptimResult
from tmo.optim.screened import ScreenedEA, ScreenedEAConfig, ScreenedResult, run_screened_ea
from tmo.runs import RunFolder

__all__ = [
    "DEFAULT_METHOD",
    "EA",
    "METHODS",
    "Best",
    "EAConfig",
    "FactorialConfig",
    "FactorialScreening",
    "MapElites",
    "MapElitesConfig",
    "Method",
    "OptimConfig",
    "OptimResult",
    "Optimizer",
    "OptimizerState",
    "QDResult",
    "Request",
    "RunFolder",
    "ScreenedEA",
    "ScreenedEAConfig",
    "ScreenedResult",
    "StudyBudget",
    "method",
    "method_of_run",
    "optimizer",
    "run_ea",
    "run_factorial",
    "run_map_elites",
    "run_screened_ea",
]


@_dataclass(frozen=True)
class Method:
    """One optimiser as ``tmo optimize --method`` names it.

    Attributes:
        name: Its ``--method`` name.
        optimizer: Its ask/tell class.
        config: Its configuration class.
        run: Its run function (``run(problem, config, *, out, resume, progress, executor)``).
        fixed: Configuration fields the name fixes (``ea-greedy``: ``greedy_init=True``).
        study: The study's budget for it (``--setup`` and ``--floor`` runs).
        small: Its budget on the bundled small floor (``tmo optimize`` alone).
        summary: One line for ``--help``.
    """

    name: str
    optimizer: type[Optimizer[_Any]]
    config: type[OptimConfig]
    run: _Callable[..., OptimResult]
    fixed: _Mapping[str, _Any]
    study: StudyBudget
    small: StudyBudget
    summary: str

    @property
    def kind(self) -> str:
        """Its run folder kind."""
        return self.optimizer.KIND

    def make_config(self, **fields: _Any) -> OptimConfig:
        """Its configuration with ``fields`` (and the fields its name fixes).

        Raises:
            ConfigError: If a field is unknown or out of range, or contradicts the name.
        """
        for name, value in self.fixed.items():
            if name in fields and fields[name] != value:
                raise _ConfigError(f"--method {self.name} means {name} = {value!r}; got {fields[name]!r}")
        known = {f.name for f in _dataclasses.fields(self.config)}  # type: ignore[arg-type]
        unknown = sorted(set(fields) - known)
        if unknown:
            known_text = ", ".join(sorted(known))
            raise _ConfigError(
                f"{', '.join(unknown)}: not a parameter of {self.name}; its parameters: {known_text}"
            )
        return self.config(**{**fields, **self.fixed})

    def for_budget(self, horizon: int, budget: StudyBudget, **fields: _Any) -> OptimConfig:
        """Its configuration spending ``budget`` (see :meth:`tmo.optim.config.OptimConfig.from_budget`)."""
        return self.config.from_budget(horizon, budget, **{**fields, **self.fixed})

    def has_field(self, name: str) -> bool:
        """Whether its configuration has field ``name``."""
        return name in {f.name for f in _dataclasses.fields(self.config)}  # type: ignore[arg-type]


_STUDY_EA, _SMALL = StudyBudget(10_000, 5, 100), StudyBudget(5000, 3, 20)

#: Every optimiser by ``--method`` name, the default (the screened EA) first.
METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "screened-ea",
            ScreenedEA,
            ScreenedEAConfig,
            run_screened_ea,
            {},
            StudyBudget(10_000, 5, None),
            StudyBudget(5000, 3, None),
            "tmo's screened EA (docs/optimisers.md) with the timestep budget of the EA at --evals",
        ),
        Method("ea", EA, EAConfig, run_ea, {}, _STUDY_EA, _SMALL, "the (1+lambda) EA from sampled mappings"),
        Method(
            "ea-greedy",
            EA,
            EAConfig,
            run_ea,
            {"greedy_init": True},
            _STUDY_EA,
            _SMALL,
            "the EA with the greedy mappings in its initial population",
        ),
        Method(
            "map-elites",
            MapElites,
            MapElitesConfig,
            run_map_elites,
            {},
            StudyBudget(100_000, 5, 100),
            _SMALL,
            "MAP-Elites over (AMDW, ACD)",
        ),
        Method(
            "factorial",
            FactorialScreening,
            FactorialConfig,
            run_factorial,
            {},
            StudyBudget(10_000, 5, None),
            StudyBudget(5000, 3, None),
            "factorial move screening (docs/optimisers.md) with the timestep budget of the EA at --evals",
        ),
    )
}
#: The method ``tmo optimize`` runs when none is named.
DEFAULT_METHOD = "screened-ea"


def method(name: str) -> Method:
    """The optimiser named ``name`` (a ``--method`` name or a run folder kind).

    Raises:
        ConfigError: If there is none (the message lists the names).
    """
    try:
        return METHODS[name]
    except KeyError:
        raise _ConfigError(f"no optimiser named {name!r}; known: {', '.join(METHODS)}") from None


def method_of_run(kind: str, config: _Mapping[str, _Any]) -> Method:
    """The method of a run folder: its kind and the fields a name fixes (``greedy_init``: ``ea-greedy``).

    Raises:
        ConfigError: If no method has that kind.
    """
    matches = [
        m for m in METHODS.values() if m.kind == kind and all(config.get(k) == v for k, v in m.fixed.items())
    ]
    if not matches:
        raise _ConfigError(f"no optimiser writes run folders of kind {kind!r}; known: {', '.join(METHODS)}")
    return max(matches, key=lambda m: len(m.fixed))


def optimizer(
    name: str,
    problem: _Problem,
    config: OptimConfig | None = None,
    *,
    state: OptimizerState | None = None,
    **fields: _Any,
) -> Optimizer[_Any]:
    """An ask/tell optimiser by name, e.g. ``optimizer("screened-ea", problem, seed=0)``.

    Args:
        name: A :data:`METHODS` name.
        problem: The problem.
        config: Its configuration (None: the defaults with ``fields``).
        state: A :meth:`Optimizer.state` to continue from.
        **fields: Configuration fields (with ``config``: replaced in it).

    Returns:
        The optimiser, ready for :meth:`Optimizer.ask`.

    Raises:
        ConfigError: If ``name`` is unknown, a field is unknown or out of range, or the configuration cannot
            run on ``problem``.
    """
    m = method(name)
    if config is None:
        config = m.make_config(**fields)
    elif fields:
        config = _dataclasses.replace(config, **fields)  # type: ignore[type-var]
    return m.optimizer(problem, m.optimizer.prepare(problem, config), state=state)
