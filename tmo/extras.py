"""Optional dependencies: which extra of tmo brings each, and one clear error when one is missing.

``pip install tmo`` gives simulation, mappings, repair and the EAs. The extras add the rest:

| extra | brings | for |
|---|---|---|
| ``qd`` | ribs | MAP-Elites (``tmo.run_map_elites``, ``tmo optimize --method map-elites``) |
| ``milp`` | pulp (with CBC) | the MILP reference repair (``tmo.mapping.exact_repair``) |
| ``ops`` | scipy | change budgets (``--max-changes``), ``tmo compare``, ``tmo tradeoff``, work orders |
| ``distributed`` | dask, distributed | ``executor=`` on a Dask cluster, ``--scheduler`` |
| ``viz`` | matplotlib, pillow | plots, ``tmo plot``, ``floors --plot``, ``replay --gif``, every ``--plot`` |
| ``study`` | the ``qd``, ``milp``, ``ops`` and ``viz`` extras | ``tmo study`` and its statistics |
| ``all`` | every extra | |

Every command that needs an extra checks for it before it simulates anything or makes a run folder, and
stops with one line naming the extra. MAP-Elites without ``viz`` runs to the end and skips only its
``archive.png``, with one line on stderr (``tmo plot`` draws it once matplotlib is installed).
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Iterable

from tmo.errors import TmoError

__all__ = ["EXTRAS", "MissingExtraError", "installed", "require", "require_all"]

#: The extra that installs each optional top-level module.
EXTRAS = {
    "ribs": "qd",
    "pulp": "milp",
    "dask": "distributed",
    "distributed": "distributed",
    "matplotlib": "viz",
    "PIL": "viz",
    "scipy": "ops",
}


class MissingExtraError(TmoError, ImportError):
    """An optional dependency of tmo is not installed; the message names the extra that brings it.

    A :class:`tmo.TmoError` (so the command line prints it as one line) and an :class:`ImportError`.
    """


def installed(module: str) -> bool:
    """Whether the top-level ``module`` can be imported (without importing it).

    A module set to None in ``sys.modules`` (Python's way of blocking an import) counts as missing.
    """
    if module in sys.modules and sys.modules[module] is None:
        return False
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a finder that refuses the module, or a broken parent package
        return False


def require(module: str, what: str, *, extra: str | None = None) -> None:
    """Raises :class:`MissingExtraError` unless ``module`` can be imported.

    Args:
        module: The top-level module needed, a key of :data:`EXTRAS` (e.g. ``"matplotlib"``).
        what: What needs it, for the message (e.g. ``"a GIF replay"``).
        extra: The extra to name in the message (default: the one that brings ``module``).

    Raises:
        MissingExtraError: If the module is missing; the message says ``pip install 'tmo[EXTRA]'``.
    """
    if not installed(module):
        name = extra if extra is not None else EXTRAS.get(module, "all")
        raise MissingExtraError(
            f"{what} needs {module}, which is not installed: pip install 'tmo[{name}]' (or 'tmo[all]')"
        )


def require_all(modules: Iterable[str], what: str, *, extra: str | None = None) -> None:
    """:func:`require` for each of ``modules``, in order: the first missing one is named.

    Args:
        modules: The top-level modules needed.
        what: What needs them, for the message.
        extra: The extra to name (default: the one of the missing module).

    Raises:
        MissingExtraError: If one of them is missing.
    """
    for module in modules:
        require(module, what, extra=extra)
