"""MAP-Elites' archive as a run folder holds it, read back as arrays.

A MAP-Elites run writes its archive twice every iteration: ``archive.csv`` (one row per filled cell, in cell
order: ``index_0, index_1, amdw, acd, throughput, theta``) and the checkpoint's arrays (each elite's solution,
objective and measures). :func:`read_archive_csv` reads the first; :func:`archive_from_checkpoint` rebuilds
the same rows from the second, placing each elite in its cell the way pyribs' grid archive does.
"""

from __future__ import annotations

from collections.abc import Mapping as MappingABC
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from tmo.errors import ConfigError, TmoIOError
from tmo.textfile import read_csv

__all__ = ["ARCHIVE", "ARCHIVE_COLUMNS", "Archive", "archive_from_checkpoint", "read_archive_csv"]

#: The archive's file name in a run folder.
ARCHIVE = "archive.csv"
#: ``archive.csv``'s columns, in order.
ARCHIVE_COLUMNS = ("index_0", "index_1", "amdw", "acd", "throughput", "theta")
#: pyribs' grid archive adds this to a scaled measure before cutting it to a cell index.
_EPSILON = 1e-6
_REWRITE = "a resumed run rewrites it"

Ranges = tuple[tuple[float, float], tuple[float, float]]


@dataclass(frozen=True, eq=False)
class Archive:
    """A MAP-Elites archive: one row per filled cell, in cell order (``index_0`` major).

    Attributes:
        cells: int64 ``[K, 2]``: each elite's cell along AMDW and along ACD.
        objectives: float64 ``[K]``: each elite's throughput estimate.
        measures: float64 ``[K, 2]``: each elite's (AMDW, ACD).
        mappings: int64 ``[K, M]``: each elite's destination of every chute.
        dims: Cells along AMDW and ACD, when the run folder records them (else None).
        ranges: ``((amdw_lo, amdw_hi), (acd_lo, acd_hi))``, when the run folder records them (else None).
    """

    cells: npt.NDArray[np.int64]
    objectives: npt.NDArray[np.float64]
    measures: npt.NDArray[np.float64]
    mappings: npt.NDArray[np.int64]
    dims: tuple[int, int] | None = None
    ranges: Ranges | None = None

    def __len__(self) -> int:
        return len(self.objectives)

    def grid(self) -> npt.NDArray[np.float64]:
        """The objectives on the grid, ``[dims[0], dims[1]]``, NaN where a cell is empty.

        Raises:
            ConfigError: If the archive's dims are not known.
        """
        if self.dims is None:
            raise ConfigError("the archive's dims are not recorded; index its cells with Archive.cells")
        out = np.full(self.dims, np.nan)
        out[self.cells[:, 0], self.cells[:, 1]] = self.objectives
        return out


def archive_shape(config: MappingABC[str, Any]) -> tuple[tuple[int, int] | None, Ranges | None]:
    """The ``dims`` and ``ranges`` a MAP-Elites configuration (``config.json``'s ``config``) records."""
    dims, ranges = config.get("dims"), config.get("ranges")
    try:
        d = (int(dims[0]), int(dims[1])) if dims is not None and len(dims) == 2 else None
        r = (
            ((float(ranges[0][0]), float(ranges[0][1])), (float(ranges[1][0]), float(ranges[1][1])))
            if ranges is not None and len(ranges) == 2
            else None
        )
    except (TypeError, ValueError, IndexError):
        return None, None
    return d, r


def read_archive_csv(
    path: Path, dims: tuple[int, int] | None = None, ranges: Ranges | None = None
) -> Archive:
    """The archive of an ``archive.csv``.

    Args:
        path: The file.
        dims: The archive's dims, if known (kept in the result).
        ranges: Its measure ranges, if known (kept in the result).

    Raises:
        TmoIOError: If the file cannot be read or is damaged (the message names the row).
    """
    rows = read_csv(path, "archive", damaged=_REWRITE)
    if tuple(c.lower() for c in rows[0][1]) != ARCHIVE_COLUMNS:
        raise TmoIOError(
            f"archive {path} is damaged: its header is not {','.join(ARCHIVE_COLUMNS)}; {_REWRITE}"
        )
    cells, values, thetas = [], [], []
    for line, row in rows[1:]:
        try:
            if len(row) != len(ARCHIVE_COLUMNS):
                raise ValueError(f"{len(row)} cells")
            cells.append((int(row[0]), int(row[1])))
            values.append((float(row[2]), float(row[3]), float(row[4])))
            thetas.append([int(x) for x in row[5].split()])
        except ValueError as e:
            raise TmoIOError(f"archive {path} is damaged: row {line} ({e}); {_REWRITE}") from None
    if len({len(t) for t in thetas}) > 1:
        raise TmoIOError(f"archive {path} is damaged: its mappings differ in length; {_REWRITE}")
    v = np.array(values, dtype=np.float64).reshape(-1, 3)
    m = len(thetas[0]) if thetas else 0
    return Archive(
        cells=np.array(cells, dtype=np.int64).reshape(-1, 2),
        objectives=v[:, 2].copy(),
        measures=v[:, :2].copy(),
        mappings=np.array(thetas, dtype=np.int64).reshape(-1, m),
        dims=dims,
        ranges=ranges,
    )


def archive_from_checkpoint(
    arrays: MappingABC[str, npt.NDArray[Any]], dims: tuple[int, int], ranges: Ranges
) -> Archive:
    """The archive of a MAP-Elites checkpoint's arrays, its elites placed in cells as pyribs places them.

    Args:
        arrays: The checkpoint's ``archive_solution`` ``[K, M]``, ``archive_objective`` ``[K]`` and
            ``archive_measures`` ``[K, 2]``.
        dims: The archive's dims.
        ranges: Its measure ranges.

    Raises:
        ConfigError: If the arrays are missing or do not fit together.
    """
    try:
        sol, obj, meas = (np.asarray(arrays[f"archive_{k}"]) for k in ("solution", "objective", "measures"))
    except KeyError as e:
        raise ConfigError(f"the checkpoint holds no MAP-Elites archive (it lacks {e})") from None
    if not (len(sol) == len(obj) == len(meas)) or meas.shape[1:] != (2,):
        raise ConfigError("the checkpoint's archive arrays do not fit together")
    measures = np.asarray(meas, dtype=np.float64)
    n = np.asarray(dims, dtype=np.int64)
    lower = np.array([ranges[0][0], ranges[1][0]], dtype=np.float64)
    width = np.array([ranges[0][1], ranges[1][1]], dtype=np.float64) - lower
    cells = np.clip(((n * (measures - lower) + _EPSILON) / width).astype(np.int32), 0, n - 1).astype(np.int64)
    order = np.argsort(cells[:, 0] * n[1] + cells[:, 1], kind="stable")
    return Archive(
        cells=cells[order],
        objectives=np.asarray(obj, dtype=np.float64)[order],
        measures=measures[order],
        mappings=np.asarray(sol, dtype=np.int64)[order],
        dims=(int(dims[0]), int(dims[1])),
        ranges=ranges,
    )
