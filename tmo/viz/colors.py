"""Colours shared by every picture of tmo, without matplotlib: cells, destinations and robots.

The pictures (:mod:`tmo.viz.plots`, the GIF of :mod:`tmo.viz.replay`, the HTML page of :mod:`tmo.viz.html`)
use these, so that one destination has one colour everywhere, and robots never take a chute's colour.
"""

from __future__ import annotations

import colorsys

import numpy as np
import numpy.typing as npt

from tmo._core import Problem

__all__ = [
    "CELL_COLORS",
    "DISABLED_COLOR",
    "RECIRCULATION_COLOR",
    "ROBOT_EDGE",
    "ROBOT_EMPTY",
    "TOP_COLORS_HEX",
    "destination_colors",
    "top_destinations",
]

#: Cell colours of the floor (``T`` obstacle, ``.`` floor, ``e`` endpoint, ``w`` workstation, ``@`` unmapped
#: chute).
CELL_COLORS = {
    "T": "#2b2b2b",
    ".": "#f7f7f4",
    "e": "#dde6f0",
    "w": "#f2b134",
    "@": "#9a9a9a",
}
#: Colour of recirculation chutes (drawn with a white cross on top).
RECIRCULATION_COLOR = "#000000"
#: Colour of chutes out of service (disabled; mapping entry -1).
DISABLED_COLOR = "#f2b8b5"
#: Distinct colours of the top destinations: matplotlib's tab10 with its grey (which would read as "other
#: destination") replaced by a dark plum.
TOP_COLORS_HEX = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#8c0a5a", "#bcbd22", "#17becf",
)  # fmt: skip
#: Fill of a robot that carries nothing (white: in no chute palette, and apart from the floor by its edge).
ROBOT_EMPTY = "#ffffff"
#: Edge of every robot: a black ring that no chute has.
ROBOT_EDGE = "#000000"
# greys of the other destinations: light enough to stay apart from the dark obstacles and black recirculation
GREYS = np.linspace(0.42, 0.82, 7)


def top_destinations(problem: Problem, top: int = 10) -> npt.NDArray[np.int64]:
    """The ``min(top, N - 1)`` package destinations of largest weight, heaviest first (ties by index).

    Args:
        problem: The problem (its weights; recirculation, destination ``N - 1``, is never among them).
        top: How many to return at most.

    Returns:
        ``[min(top, N - 1)]`` destination indices.
    """
    w = problem.weights[: problem.n_destinations - 1]
    order = np.argsort(-w, kind="stable")
    return np.asarray(order[: max(0, min(top, w.size))], dtype=np.int64)


def _hex(rgb: tuple[float, float, float]) -> str:
    return "#" + "".join(f"{round(255 * min(1.0, max(0.0, x))):02x}" for x in rgb)


def wide_palette_hex(k: int) -> list[str]:
    """``k`` distinct colours: tab10 for up to 10, evenly spaced hues beyond.

    Args:
        k: How many.

    Returns:
        ``k`` ``#rrggbb`` strings.
    """
    if k <= len(TOP_COLORS_HEX):
        return list(TOP_COLORS_HEX[:k])
    return [_hex(colorsys.hsv_to_rgb(i / k, 0.75, 0.85)) for i in range(k)]


def destination_colors(problem: Problem, top: int = 10) -> list[str]:
    """The colour of every destination, as the pictures draw its chutes.

    The ``top`` heaviest destinations get one distinct colour each (:data:`TOP_COLORS_HEX` for up to 10),
    the other package destinations greys (by destination index), recirculation black.

    Args:
        problem: The problem.
        top: How many destinations to distinguish.

    Returns:
        ``N`` ``#rrggbb`` strings, indexed by destination.
    """
    n = problem.n_destinations
    out = [_hex((g, g, g)) for g in (GREYS[d % GREYS.size] for d in range(n))]
    tops = top_destinations(problem, top)
    for rank, color in zip(tops.tolist(), wide_palette_hex(tops.size), strict=True):
        out[rank] = color
    out[n - 1] = RECIRCULATION_COLOR
    return out
