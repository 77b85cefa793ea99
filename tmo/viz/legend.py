"""Legends placed clear of the data: in a free corner of the axes where there is one, else beside them.

:func:`place_legend` tries the corners and edges of the axes in turn and keeps the first where the legend
covers no plotted point, no segment of a line between its points, and no text; when every place inside
covers something (or the axes show an image, such as a floor), the legend goes outside on the right.
:func:`covers` is the test it applies, on the figure as it would be drawn now.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.collections import Collection, PathCollection
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.transforms import Bbox

__all__ = ["INSIDE", "covers", "place_legend"]

#: The places inside the axes that :func:`place_legend` tries, in order.
INSIDE = (
    "upper left",
    "lower right",
    "upper right",
    "lower left",
    "center left",
    "center right",
    "upper center",
    "lower center",
)
#: The margin (pixels at the figure's dpi) kept between the legend and the data: a marker's radius and more.
MARGIN_PX = 6.0

Segments = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]


def _no_line(style: Any) -> bool:
    return style in ("None", "none", "", " ", None)


def _polyline(xy: npt.NDArray[np.float64], joined: bool) -> Segments:
    """The segments of a polyline in display coordinates (each point alone when not ``joined``)."""
    xy = xy[np.isfinite(xy).all(axis=1)] if not joined else xy
    if not joined or len(xy) < 2:
        return xy, xy
    a, b = xy[:-1], xy[1:]
    keep = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)  # a NaN breaks the line
    return a[keep], b[keep]


def _collection_segments(coll: Collection) -> list[Segments]:
    if isinstance(coll, PathCollection):  # markers (scatter): their centres
        pts = np.asarray(coll.get_offset_transform().transform(coll.get_offsets()), dtype=np.float64)
        return [_polyline(pts.reshape(-1, 2), joined=False)]
    transform = coll.get_transform()
    vertices = [np.asarray(path.vertices, dtype=np.float64).reshape(-1, 2) for path in coll.get_paths()]
    return [
        _polyline(np.asarray(transform.transform(v), dtype=np.float64), joined=True)
        for v in vertices
        if len(v)
    ]


def data_segments(ax: Axes, *, exclude: Sequence[Any] = ()) -> Segments:
    """Every plotted point and line segment of ``ax`` in display coordinates, as segment ends ``[K, 2]``.

    Lines give their segments (points alone when drawn without a line), collections their paths' edges
    (bands, error bars) or their markers' centres (scatter plots).
    """
    parts: list[Segments] = []
    for line in ax.lines:
        if line in exclude or not line.get_visible():
            continue
        assert isinstance(line, Line2D)
        xy = np.asarray(line.get_transform().transform(line.get_xydata()), dtype=np.float64)
        parts.append(_polyline(xy.reshape(-1, 2), joined=not _no_line(line.get_linestyle())))
    for coll in ax.collections:
        if coll not in exclude and coll.get_visible():
            parts.extend(_collection_segments(coll))
    if not parts:
        empty = np.empty((0, 2), dtype=np.float64)
        return empty, empty
    return np.concatenate([a for a, _ in parts]), np.concatenate([b for _, b in parts])


def segments_hit(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], box: Bbox) -> npt.NDArray[np.bool_]:
    """Which segments ``a[k] -> b[k]`` (``[K, 2]`` each; a point when ``a[k] == b[k]``) meet ``box``."""
    lo = np.zeros(len(a))
    hi = np.ones(len(a))
    d = b - a
    for axis, (low, high) in enumerate(((box.x0, box.x1), (box.y0, box.y1))):
        p, v = a[:, axis], d[:, axis]
        flat = v == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t0 = np.where(flat, -np.inf, (low - p) / v)
            t1 = np.where(flat, np.inf, (high - p) / v)
        inside = (p >= low) & (p <= high)
        enter = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t0, t1))
        leave = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t0, t1))
        lo = np.maximum(lo, enter)
        hi = np.minimum(hi, leave)
    return np.asarray(lo <= hi, dtype=np.bool_)


def covers(ax: Axes, legend: Legend, *, margin: float = MARGIN_PX) -> bool:
    """Whether ``legend`` covers a plotted point, a line segment, a text or an image of ``ax``.

    Args:
        ax: The Axes.
        legend: Its legend (or any legend drawn over it).
        margin: Pixels around the legend that count as covered.
    """
    box = legend.get_window_extent().padded(margin)
    if any(image.get_visible() for image in ax.images):
        return bool(box.overlaps(ax.get_window_extent()))
    a, b = data_segments(ax)
    if len(a) and bool(segments_hit(a, b, box).any()):
        return True
    return any(t.get_visible() and t.get_text() and box.overlaps(t.get_window_extent()) for t in ax.texts)


def place_legend(
    ax: Axes,
    handles: Sequence[Any] | None = None,
    labels: Sequence[str] | None = None,
    *,
    outside: bool = False,
    **kwargs: Any,
) -> Legend:
    """Adds the legend of ``ax`` where it covers none of the data.

    Call it after everything is drawn and titled: the places are judged on the axes as they are now.

    Args:
        ax: The Axes.
        handles: The legend's handles (None: those of the labelled artists).
        labels: Their labels (with ``handles``; None: the artists' own).
        outside: Put it beside the axes at once (on the right, top aligned).
        **kwargs: Passed to :meth:`matplotlib.axes.Axes.legend` (``fontsize`` defaults to ``"small"``).

    Returns:
        The legend.
    """
    kwargs.setdefault("fontsize", "small")
    if handles is not None:
        kwargs["handles"] = list(handles)
    if labels is not None:
        kwargs["labels"] = list(labels)
    fig = ax.get_figure(root=True)
    if not outside and not ax.images:
        if fig is not None and fig.get_layout_engine() is not None:
            fig.draw_without_rendering()  # settle the layout before judging places
        ax.get_xlim()  # settle the data limits
        for loc in INSIDE:
            legend: Legend = ax.legend(**{**kwargs, "loc": loc})
            if not covers(ax, legend):
                return legend
    kwargs.setdefault("frameon", False)
    beside: Legend = ax.legend(
        **{**kwargs, "loc": "upper left", "bbox_to_anchor": (1.02, 1.0), "borderaxespad": 0.0}
    )
    return beside
