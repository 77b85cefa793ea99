"""Optional dependencies: which extra of tmo brings each, and one clear error when one is missing.

``pip install tmo`` gives simulation, mappings, repair and the EAs. The extras add the rest:

| extra | brings | for |
|---|---|---|
| ``qd`` | ribs | MAP-Elites (``tmo.run_map_elites``, ``tmo optimize --method map-elites``) |
| ``milp`` | pulp (with CBC) | the MILP reference repair (``tmo.mapping.exact_repair``) |
| ``ops`` | scipy | change budgets (``--max-changes``), ``tmo compare``, ``tmo tradeoff``, work orders |
| ``distributed`` | dask, distributed | ``executor=`` on a Dask cluster, ``--scheduler`` |
| ``viz`` | matplotlib, pillow | plots, ``tmo plot``, ``tmo floors --plot``, ``tmo replay --gif`` |
| ``study`` | the ``qd``, ``milp``, ``ops`` and ``viz`` extras | ``tmo study`` and its statistics |
| ``all`` | every extra | |
"""

from __future__ import annotations

import importlib.util

from tmo.errors import TmoError

__all__ = ["EXTRAS", "MissingExtraError", "require"]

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


def require(module: str, what: str) -> None:
    """Raises :class:`MissingExtraError` unless ``module`` can be imported.

    Args:
        module: The top-level module needed, a key of :data:`EXTRAS` (e.g. ``"matplotlib"``).
        what: What needs it, for the message (e.g. ``"a GIF replay"``).

    Raises:
        MissingExtraError: If the module is missing; the message says ``pip install 'tmo[EXTRA]'``.
    """
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a module set to None in sys.modules, or a broken parent package
        found = False
    if not found:
        extra = EXTRAS.get(module, "all")
        raise MissingExtraError(
            f"{what} needs {module}, which is not installed: pip install 'tmo[{extra}]' (or 'tmo[all]')"
        )
