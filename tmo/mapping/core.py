"""The :class:`Mapping` type: a destination per chute, bound to its problem, with the study's JSON format.

A mapping is an integer array ``theta[M]``: ``theta[i]`` is the destination of chute ``i`` (chute-index order,
i.e. ascending cell id), ``-1`` for a disabled chute. The study's JSON format is
``{"<destination>": [chute cell id, ...], ...}``; a disabled chute is in no list.

Where the problem's destinations have codes (:attr:`tmo.Problem.destination_codes`), a mapping file may name
them by code (``{"LON": [35, 37], ...}``) or by index, never some of each; tmo writes the indices, which the
study's readers take, and adds the codes as one more entry, ``"destination_codes": {"0": "LON", ...}``, which
tmo checks against the problem's when it reads the file back.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from collections.abc import Mapping as MappingABC
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo._core import Problem, mapping_violations
from tmo.errors import ConfigError, MappingError, TmoError, TmoIOError
from tmo.problem.codes import DestinationNames, destination_label, destination_name, is_index
from tmo.textfile import check_regular_file, parse_json, read_text

__all__ = ["CODES_KEY", "Mapping", "destination_entries", "random_valid"]

#: The entry of a JSON mapping that holds the destinations' codes, ``{"<index>": "<code>", ...}``.
CODES_KEY = "destination_codes"


def _check_stated_codes(stated: object, problem: Problem) -> None:
    """Refuses a mapping's ``destination_codes`` that are malformed or name the destinations otherwise."""
    if not isinstance(stated, MappingABC) or not all(isinstance(v, str) for v in stated.values()):
        raise MappingError(
            f'a mapping\'s "{CODES_KEY}" is an object {{"<index>": "<code>", ...}}, got {stated!r}'
        )
    codes = problem.destination_codes
    if codes is None:
        return  # the problem has no codes to compare them with: they only label the file
    mine = {str(d): code for d, code in enumerate(codes)}
    for key, code in stated.items():
        if mine.get(str(key)) != code:
            theirs = mine.get(str(key), "no destination")
            raise MappingError(
                f"the mapping's {CODES_KEY} name destination {key} {code!r}, but the problem names it "
                f"{theirs!r}: is the mapping for another problem (another volumes file)?"
            )


def destination_entries(data: MappingABC[Any, Any], problem: Problem) -> list[tuple[int, Any, Any]]:
    """The entries of a JSON mapping as ``(destination index, key, cells)``, in the file's order.

    Keys are destination indices (an ``int`` or a decimal string) or, where the problem has codes, codes; one
    mapping uses one of the two. The ``destination_codes`` entry is checked against the problem's codes and
    left out. Indices are not checked against N here.

    Raises:
        MappingError: For a key that is neither, a mapping that names destinations both ways, an unknown code
            or a ``destination_codes`` entry that disagrees with the problem.
    """
    codes = problem.destination_codes
    names = DestinationNames(problem.n_destinations, codes, check_range=False)
    out = []
    for key, cells in data.items():
        if key == CODES_KEY:
            _check_stated_codes(cells, problem)
            continue
        text = str(key) if isinstance(key, int) and not isinstance(key, bool) else key
        if not isinstance(text, str) or (codes is None and not is_index(text)):
            raise MappingError(
                f"mapping key {key!r} is not a destination index, and the problem names no destination by "
                "code"
            )
        try:
            out.append((names.index(text, f"mapping key {key!r}"), key, cells))
        except ConfigError as e:
            raise MappingError(str(e)) from None
    return out


def _describe(problem: Problem, theta: npt.NDArray[np.int64]) -> str | None:
    """Returns a description of the first problems of ``theta``, or None if it is valid."""
    found = mapping_violations(problem, theta)
    if not found:
        return None
    kind, a, b = found[0]
    if kind == "length":
        return f"mapping has {a} entries but the floor has {b} chutes; give one destination per chute"
    bad = [f"chute {c} -> {d}" for k, c, d in found if k == "out_of_range"]
    if bad:
        more = f" ... ({len(bad) - 5} more)" if len(bad) > 5 else ""
        n = problem.n_destinations
        return f"destinations out of range (use 0 to {n - 1}, N = {n}): {', '.join(bad[:5])}{more}"
    broken = [
        f"disabled chute {c} -> {d} (use -1)" if k == "disabled_assigned" else f"pinned chute {c} -> {d}"
        for k, c, d in found
        if k in ("disabled_assigned", "pin_moved")
    ]
    if broken:
        more = f" ... ({len(broken) - 5} more)" if len(broken) > 5 else ""
        pins = ", ".join(f"{c} -> {d}" for c, d in sorted(problem.pinned.items())[:5])
        return f"it breaks the chute rules: {', '.join(broken[:5])}{more} (pins: {pins or 'none'}); repair it"
    missing = [d for k, _, d in found if k == "no_chute"]
    more = f" ... ({len(missing) - 8} more)" if len(missing) > 8 else ""
    if problem.destination_codes is not None:
        named = ", ".join(destination_label(problem, d) for d in missing[:8])
        return f"{named}{more} have no chute; every destination needs at least one (repair the mapping)"
    return (
        f"destination(s) {', '.join(map(str, missing[:8]))}{more} have no chute; every destination needs at "
        "least one (repair the mapping)"
    )


class Mapping:
    """A valid destination-to-chute mapping bound to its :class:`tmo.Problem`.

    Args:
        theta: Integer array ``[M]``: the destination (``0..N-1``, ``N-1`` = recirculation) of each chute,
            ``-1`` for the problem's disabled chutes.
        problem: The problem the mapping belongs to.

    Raises:
        MappingError: If ``theta`` has the wrong length, out-of-range entries, leaves a destination without
            chute, or breaks the problem's chute rules (a disabled chute with a destination, a pinned chute
            moved).
    """

    __slots__ = ("_problem", "_theta")

    def __init__(self, theta: npt.ArrayLike, problem: Problem) -> None:
        arr = np.asarray(theta)
        if arr.ndim != 1 or not (np.issubdtype(arr.dtype, np.integer) or arr.size == 0):
            raise MappingError(
                "a mapping is a 1-D integer array of destinations, "
                f"got shape {arr.shape} and dtype {arr.dtype}"
            )
        arr = arr.astype(np.int64, copy=True)
        problem_msg = _describe(problem, arr)
        if problem_msg is not None:
            raise MappingError(f"invalid mapping: {problem_msg}")
        arr.setflags(write=False)
        self._theta = arr
        self._problem = problem

    @property
    def theta(self) -> npt.NDArray[np.int64]:
        """Read-only ``[M]`` array of destinations, in chute-index order."""
        return self._theta

    @property
    def problem(self) -> Problem:
        """The problem this mapping belongs to."""
        return self._problem

    def to_array(self) -> npt.NDArray[np.int64]:
        """Returns a writable copy of the ``[M]`` destination array."""
        return self._theta.copy()

    def chutes_of(self, destination: int) -> npt.NDArray[np.int64]:
        """Chute indices assigned to ``destination``, ascending."""
        return np.flatnonzero(self._theta == destination)

    def to_dict(self, *, codes: bool = True) -> dict[str, Any]:
        """The study's JSON object: destination (as a string key) to chute cell ids, ascending.

        Args:
            codes: Where the problem's destinations have codes, add them as the last entry,
                ``"destination_codes": {"<index>": "<code>", ...}`` (module docs); False leaves them out.
        """
        chutes = self._problem.floor.chutes
        out: dict[str, Any] = {
            str(d): chutes[self.chutes_of(d)].tolist() for d in range(self._problem.n_destinations)
        }
        named = self._problem.destination_codes if codes else None
        if named is not None:
            out[CODES_KEY] = {str(d): code for d, code in enumerate(named)}
        return out

    def to_json(self, *, codes: bool = True) -> str:
        """The study's JSON text (see :meth:`to_dict`)."""
        return json.dumps(self.to_dict(codes=codes))

    def save(self, path: str | Path) -> None:
        """Writes the mapping: ``.npy`` as an array, anything else as the study's JSON (:meth:`to_dict`)."""
        path = Path(path)
        try:
            if path.suffix == ".npy":
                np.save(path, self._theta)
            else:
                path.write_text(self.to_json() + "\n")
        except OSError as e:
            raise TmoIOError(f"cannot write mapping to {path}: {e}") from e

    @classmethod
    def from_dict(cls, data: MappingABC[Any, Any], problem: Problem) -> Mapping:
        """Builds a mapping from the study's JSON object ``{"<destination>": [chute cell id, ...]}``.

        Args:
            data: Destination index (an ``int`` or a decimal string) or, where the problem has codes, code to
                the cell ids of its chutes (module docs); a ``destination_codes`` entry must agree with the
                problem's codes.
            problem: The problem the mapping belongs to.

        Returns:
            The mapping.

        Raises:
            MappingError: If a key is not a destination of ``problem``, keys name destinations both by index
                and by code, a cell id is not a chute of the floor, a chute is listed twice or not at all, or
                the result is not a valid mapping for ``problem``.
        """
        floor = problem.floor
        theta = np.zeros(floor.n_chutes, dtype=np.int64)
        assigned = np.zeros(floor.n_chutes, dtype=bool)
        not_chutes: list[int] = []
        for dest, key, cells in destination_entries(data, problem):
            if not 0 <= dest < problem.n_destinations:
                n = problem.n_destinations
                this = f"floor {floor.name}, {floor.n_chutes} chutes, N = {n}"
                raise MappingError(
                    f"mapping key {key!r} is out of range: destinations are 0 to {n - 1}; is the mapping for "
                    f"another problem? (this one: {this})"
                )
            if isinstance(cells, (str, bytes)) or not isinstance(cells, Iterable):
                raise MappingError(f"mapping entry {key!r} must be a list of chute cell ids, got {cells!r}")
            for cell in cells:
                cell_id = _cell_id(key, cell)
                idx = floor.chute_index(cell_id) if 0 <= cell_id < 2**63 else None
                if idx is None:
                    not_chutes.append(cell_id)
                    continue
                if assigned[idx]:
                    twice = " and ".join(destination_name(problem, int(d)) for d in (theta[idx], dest))
                    raise MappingError(f"chute cell {cell_id} is listed for destinations {twice}")
                theta[idx] = dest
                assigned[idx] = True
        if not_chutes:
            shown = ", ".join(map(str, not_chutes[:8])) + (" ..." if len(not_chutes) > 8 else "")
            raise MappingError(
                f"mapping names cell id(s) {shown} that are not chutes of floor {floor.name}; is the mapping "
                "for another floor?"
            )
        off = np.zeros(floor.n_chutes, dtype=bool)
        off[problem.disabled] = True
        theta[off & ~assigned] = -1
        missing = np.flatnonzero(~assigned & ~off)
        if missing.size:
            cells = floor.chutes[missing[:8]].tolist()
            raise MappingError(f"mapping gives no destination to {missing.size} chute(s), e.g. cells {cells}")
        return cls(theta, problem)

    @classmethod
    def from_json(cls, text: str, problem: Problem, *, source: str = "<text>") -> Mapping:
        """Parses the study's JSON text (see :meth:`from_dict`).

        Args:
            text: The JSON text.
            problem: The problem the mapping belongs to.
            source: Where the text came from, for messages (a file name).

        Raises:
            MappingError: If the text is not JSON (nested too deep, NaN, huge integers included), not an
                object, or not a valid mapping of ``problem``.
        """
        try:
            data = parse_json(text, "mapping", source)
        except TmoError as e:
            raise MappingError(str(e)) from None
        if not isinstance(data, dict):
            raise MappingError('a JSON mapping is an object {"<destination>": [chute cell ids]}')
        return cls.from_dict(data, problem)

    @classmethod
    def load(cls, path: str | Path, problem: Problem) -> Mapping:
        """Reads a mapping file: ``.npy`` as an array, anything else as the study's JSON.

        Args:
            path: The file (a regular file: a folder, a FIFO or a device is refused before it is opened).
            problem: The problem the mapping belongs to.

        Returns:
            The mapping.

        Raises:
            TmoIOError: If the file cannot be read or is not a regular file.
            MappingError: If it is larger than a mapping of ``problem`` can be, is not UTF-8 JSON or a valid
                ``.npy`` array of integers (damaged or empty header, pickled objects), or is not a valid
                mapping of ``problem``.
        """
        path = Path(path)
        if path.suffix == ".npy":
            return cls(load_npy(path, problem.n_chutes), problem)
        try:
            text = read_text(path, "mapping")
        except TmoIOError:
            raise
        except TmoError as e:
            raise MappingError(str(e)) from None
        return cls.from_json(text, problem, source=str(path))

    def __len__(self) -> int:
        return int(self._theta.size)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Mapping):
            return NotImplemented
        return bool(np.array_equal(self._theta, other._theta)) and self._problem.floor == other._problem.floor

    def __hash__(self) -> int:
        return hash(self._theta.tobytes())

    def __repr__(self) -> str:
        p = self._problem
        return f"Mapping(M={self._theta.size}, N={p.n_destinations}, floor={p.floor.name!r})"


def _cell_id(key: object, cell: object) -> int:
    """A chute cell id from a JSON mapping: an integer (an integral float is accepted, others refused)."""
    if isinstance(cell, bool):
        raise MappingError(f"mapping entry {key!r} holds {cell!r}, which is not a cell id")
    if isinstance(cell, float):
        if not cell.is_integer():
            raise MappingError(f"mapping entry {key!r} holds {cell!r}: cell ids are whole numbers")
        return int(cell)
    try:
        return int(cell)  # type: ignore[call-overload, no-any-return]
    except (TypeError, ValueError):
        raise MappingError(f"mapping entry {key!r} holds {cell!r}, which is not a cell id") from None


#: The most bytes a ``.npy`` header may take (numpy writes 128 for a mapping; it reads at most 10,000).
_NPY_HEADER_BYTES = 10_000


def load_npy(path: str | Path, n_chutes: int) -> npt.NDArray[Any]:
    """A ``.npy`` mapping's array, read without pickles and only if its size fits a mapping of ``n_chutes``.

    The file is checked to be a regular file and no larger than ``n_chutes`` 8-byte entries and a header
    before it is opened; any damage numpy reports (a bad or empty header, a short file) is a
    :class:`tmo.MappingError`. The array's shape and dtype are the caller's to check.

    Args:
        path: The file.
        n_chutes: The chutes of the mapping's floor.

    Raises:
        TmoIOError: If the file cannot be read or is not a regular file.
        MappingError: If it is too large or not a ``.npy`` array numpy can read without pickles.
    """
    path = Path(path)
    size = check_regular_file(path, "mapping")
    limit = _NPY_HEADER_BYTES + 16 * max(n_chutes, 1)
    if size > limit:
        raise MappingError(
            f"mapping {path} has {size} bytes, more than a .npy mapping of {n_chutes} chutes can have "
            f"({limit}); is it the right file?"
        )
    try:
        with path.open("rb") as f:  # numpy leaves a file it opened open when the header is damaged
            loaded = np.load(f, allow_pickle=False)
            if not isinstance(loaded, np.ndarray):
                raise MappingError(f"mapping {path} is an .npz archive, not a .npy array; save one array")
            return loaded
    except MappingError:
        raise
    except OSError as e:
        raise TmoIOError(f"cannot read mapping {path}: {e}") from e
    except Exception as e:  # numpy's header parser raises many kinds on a damaged header
        detail = str(e) or type(e).__name__
        raise MappingError(
            f"mapping {path} is not a valid .npy array ({detail}); write it again with numpy.save or "
            "Mapping.save"
        ) from None


def random_valid(problem: Problem, seed: int = 0) -> Mapping:
    """A random valid mapping: one chute per destination at random places, the rest drawn from the weights.

    This is valid by construction and needs no repair; the study's *sampled* mapping (independent draws, then
    repair) is :func:`tmo.mapping.sampled` once repair is available.

    Args:
        problem: The problem.
        seed: Seed of the ``numpy`` generator used.
    """
    rng = np.random.default_rng(seed)
    m, n = problem.n_chutes, problem.n_destinations
    theta = rng.choice(n, size=m, p=problem.weights)
    if not problem.disabled and not problem.pinned:
        first = rng.permutation(m)[:n]
        theta[first] = np.arange(n)
        return Mapping(theta, problem)
    free = np.ones(m, dtype=bool)
    free[problem.disabled] = False
    theta[problem.disabled] = -1
    for c, d in problem.pinned.items():
        theta[c], free[c] = d, False
    uncovered = np.setdiff1d(np.arange(n), list(problem.pinned.values()))
    first = rng.permutation(np.flatnonzero(free))[: uncovered.size]
    if first.size < uncovered.size:
        raise ConfigError(
            f"no valid mapping: {uncovered.size} destinations have no pinned chute but only {first.size} "
            "chutes are in service and free"
        )
    theta[first] = uncovered
    return Mapping(theta, problem)
