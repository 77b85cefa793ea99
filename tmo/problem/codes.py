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

A problem carries its codes (:attr:`tmo.Problem.destination_codes`, given to the constructor or to
``Problem.replace`` as ``destination_codes=``, which checks them by these rules); ``replace``,
``scenario_problem``, pickling and the problem record (:mod:`tmo.problem.record`, ``"destination_codes"``)
keep them, so problem files and run folders carry them. This module reads the names a file gives
destinations (:class:`DestinationNames`) and names destinations in messages (:func:`destination_label`).

Example:
    >>> import tmo
    >>> from tmo.problem.codes import destination_label
    >>> problem = tmo.Problem(tmo.Floor.small(), 3, 10, 50, destination_codes=["LON", "MAN", "REC"])
    >>> destination_label(problem, 0), destination_label(problem.replace(horizon=20), 2)
    ('destination LON', 'destination REC')
    >>> destination_label(tmo.Problem(tmo.Floor.small(), 3, 10, 50), 0)
    'destination 0'
"""

from __future__ import annotations

from tmo._core import Problem
from tmo.errors import ConfigError

__all__ = ["DestinationNames", "destination_label", "destination_name", "is_index"]


def is_index(text: str) -> bool:
    """Whether ``text`` reads as a whole number (``"7"``, ``"-1"``, ``"007"``): an index, never a code."""
    try:
        int(text)
    except ValueError:
        return False
    return True


def destination_name(problem: Problem, d: int) -> str:
    """Destination ``d`` as a person names it: its code, or its index where the problem has no codes."""
    codes = problem.destination_codes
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
