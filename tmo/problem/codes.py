"""Destination codes: the names a floor team gives its destinations (``LON``, ``Leeds 2``), kept by problems.

Inside tmo a destination is an index ``0 .. N-1`` (``N-1`` is recirculation): the position of its volume. A
volumes file may name its destinations by code instead of by index; then row ``k`` is destination ``k`` and
the last row is recirculation, and the problem carries the codes. Files a person writes for that problem
(pinned chutes, volume scenarios, mappings) may name destinations by code or by index, and every output a
person reads (work orders, legends, the replay page, ``--json``, mapping files) shows the codes.

The rules for codes are the same in every file:

- a code is a non-empty string without leading or trailing spaces (``LON``, ``Leeds 2``, ``D-17``);
- no two destinations share a code (codes are case-sensitive: ``lon`` and ``LON`` are two codes);
- a code is never a whole number: ``7`` is destination index 7, so a code ``7`` could not be told from it
  (write ``D7``);
- one file names every destination by code or every one by index, never some of each.

The native :class:`tmo.Problem` holds no codes: this module keeps them beside the problem object they were
given to (:func:`with_codes`) for as long as that object lives. ``Problem.replace`` and
``Problem.scenario_problem`` give new problems without them; :func:`replace_problem` keeps them. The problem
record (:mod:`tmo.problem.record`) writes them as ``"destination_codes"`` and reads them back, so problem
files and run folders carry them.

Example:
    >>> import tmo
    >>> from tmo.problem.codes import destination_label, replace_problem, with_codes
    >>> problem = with_codes(tmo.Problem(tmo.Floor.small(), 3, 10, 50), ["LON", "MAN", "REC"])
    >>> destination_label(problem, 0), destination_label(replace_problem(problem, horizon=20), 2)
    ('destination LON', 'destination REC')
    >>> destination_label(tmo.Problem(tmo.Floor.small(), 3, 10, 50), 0)
    'destination 0'
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Sequence
from typing import Any

from tmo._core import Problem
from tmo.errors import ConfigError

__all__ = [
    "DestinationNames",
    "check_codes",
    "destination_codes",
    "destination_label",
    "destination_name",
    "is_index",
    "replace_problem",
    "with_codes",
]

#: The problems that have codes, by ``id``: ``(problem, codes)``; the entry holds the problem, so an ``id`` is
#: never reused while its entry exists, and :func:`_forget_unused` drops entries that only this table holds.
_KEPT: dict[int, tuple[Problem, tuple[str, ...]]] = {}
_LOCK = threading.Lock()


def _refs(entry: tuple[Any, ...]) -> int:
    return sys.getrefcount(entry[0])


#: What :func:`_refs` counts for an object only its entry holds (measured, not assumed: interpreters differ).
_ONLY_KEPT = _refs((object(),))


def _forget_unused() -> None:
    """Drops the entries whose problem nothing but :data:`_KEPT` holds (nobody can look them up any more)."""
    for key, entry in list(_KEPT.items()):
        if _refs(entry) <= _ONLY_KEPT:
            del _KEPT[key]


def is_index(text: str) -> bool:
    """Whether ``text`` reads as a whole number (``"7"``, ``"-1"``, ``"007"``): an index, never a code."""
    try:
        int(text)
    except ValueError:
        return False
    return True


def check_codes(codes: Sequence[object], n_destinations: int | None, where: str) -> tuple[str, ...]:
    """``codes`` as a tuple if they follow the rules of codes (module docs), one per destination.

    Args:
        codes: The codes, in destination order.
        n_destinations: N, if known: there must be N codes.
        where: Where the codes come from, for messages (``"a problem's destination_codes"``).

    Raises:
        ConfigError: For a code that is not a string, is empty, has leading or trailing spaces or is a whole
            number, a code given twice, or the wrong number of codes.
    """
    if isinstance(codes, str) or not isinstance(codes, Sequence):
        raise ConfigError(f"{where} must be a list of N strings, got {codes!r}")
    seen: dict[str, int] = {}
    for k, code in enumerate(codes):
        if not isinstance(code, str):
            raise ConfigError(f"{where}: code {k} is {code!r}, not a string")
        if not code or code != code.strip():
            raise ConfigError(
                f"{where}: code {k} is {code!r}; a code is a non-empty string without leading or trailing "
                "spaces"
            )
        if is_index(code):
            raise ConfigError(
                f"{where}: code {k} is {code!r}, a whole number, which reads as a destination index; give "
                f"codes that are not numbers (e.g. 'D{code}')"
            )
        if code in seen:
            raise ConfigError(f"{where}: destinations {seen[code]} and {k} both have the code {code!r}")
        seen[code] = k
    if n_destinations is not None and len(codes) != n_destinations:
        raise ConfigError(
            f"{where}: {len(codes)} codes for N = {n_destinations} destinations; give one code per "
            "destination, recirculation last"
        )
    return tuple(seen)


def _keep(problem: Problem, codes: tuple[str, ...]) -> Problem:
    with _LOCK:
        _forget_unused()
        _KEPT[id(problem)] = (problem, codes)
    return problem


def with_codes(problem: Problem, codes: Sequence[str] | None, where: str = "destination codes") -> Problem:
    """A problem equal to ``problem`` whose destinations have ``codes`` (None: ``problem`` itself).

    ``problem`` is not changed: the codes belong to the copy returned.

    Args:
        problem: The problem.
        codes: N codes in destination order, recirculation last (the rules in the module docs), or None.
        where: Where the codes come from, for messages.

    Raises:
        ConfigError: If the codes break the rules or are not N.
    """
    if codes is None:
        return problem
    checked = check_codes(codes, problem.n_destinations, where)
    return _keep(problem.replace(), checked)


def destination_codes(problem: Problem) -> tuple[str, ...] | None:
    """The codes of ``problem``'s destinations in destination order, or None if it has none."""
    entry = _KEPT.get(id(problem))
    return entry[1] if entry is not None and entry[0] is problem else None


def replace_problem(problem: Problem, **changes: Any) -> Problem:
    """``problem.replace(**changes)``, keeping ``problem``'s destination codes.

    Raises:
        ConfigError: If a new value is invalid (as ``Problem.replace``).
    """
    new = problem.replace(**changes)
    codes = destination_codes(problem)
    return new if codes is None else _keep(new, codes)


def destination_name(problem: Problem, d: int) -> str:
    """Destination ``d`` as a person names it: its code, or its index where the problem has no codes."""
    codes = destination_codes(problem)
    return codes[d] if codes is not None and 0 <= d < len(codes) else str(d)


def destination_label(problem: Problem, d: int) -> str:
    """``destination LON`` (with codes) or ``destination 3``: what messages, legends and pages call ``d``."""
    return f"destination {destination_name(problem, d)}"


class DestinationNames:
    """Reads the destinations that one file names, by index or by code, into destination indices.

    One file names every destination by index or every one by code (module docs): call :meth:`index` for
    each name of the file, in order; a name the other way than an earlier one is refused.

    Args:
        n_destinations: N (None: unknown; then indices are not checked).
        codes: The problem's codes, or None if it has none (then every name must be an index).
        check_range: Whether an index must lie in ``0 .. N-1`` (pinned chutes leave that to the problem).
    """

    def __init__(
        self,
        n_destinations: int | None,
        codes: tuple[str, ...] | None,
        *,
        check_range: bool = True,
    ) -> None:
        self._n, self._codes, self._check = n_destinations, codes, check_range
        self._lookup = {code: d for d, code in enumerate(codes or ())}
        #: Where the file first named a destination by index, and by code.
        self._first: dict[bool, str] = {}

    def index(self, text: str, where: str) -> int:
        """The destination index of the name ``text``, found at ``where`` (``"pinned chutes FILE, row 3"``).

        Raises:
            ConfigError: For an empty name, a name that is not an index where the
                problem has no codes, a name the other way than an earlier one of the file, an index outside
                ``0 .. N-1`` (if checked) or an unknown code.
        """
        if not text:
            raise ConfigError(f"{where}: the destination is empty; give its index or its code")
        by_index = is_index(text)
        if not by_index and self._codes is None:
            span = "" if self._n is None else f" (0 to {self._n - 1})"
            raise ConfigError(
                f"{where}: {text!r} is not an integer destination index{span}, and the problem names no "
                "destination by code (a volumes file with rows such as 'LON,4200' gives codes)"
            )
        self._first.setdefault(by_index, where)
        if (not by_index) in self._first:
            way, other = ("index", "code") if by_index else ("code", "index")
            raise ConfigError(
                f"{where}: {text!r} names a destination by {way}, but {self._first[not by_index]} names one "
                f"by {other}; name every destination of the file by code or every one by index"
            )
        if by_index:
            d = int(text)
            if self._check and self._n is not None and not 0 <= d < self._n:
                raise ConfigError(f"{where}: unknown destination {d} (N = {self._n}: use 0 to {self._n - 1})")
            return d
        if text not in self._lookup:
            codes = list(self._lookup)
            shown = ", ".join(codes[:12]) + (" ..." if len(codes) > 12 else "")
            raise ConfigError(
                f"{where}: unknown destination code {text!r}; the problem's codes are {shown} "
                "(codes are case-sensitive)"
            )
        return self._lookup[text]
