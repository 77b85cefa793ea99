"""Chutes out of service in the pictures and the browser replay: their own colour and a legend entry."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.colors import to_rgba

import tmo
from tmo.viz.colors import DISABLED_COLOR, RECIRCULATION_COLOR
from tmo.viz.html import page_data
from tmo.viz.trace import trace

plots = pytest.importorskip("tmo.viz.plots")


@pytest.fixture
def mapping() -> tmo.Mapping:
    problem = tmo.Problem(tmo.Floor.small(), 4, 10, 60).replace(disabled=[0, 5], pinned={1: 2})
    return tmo.mapping.min_dist(problem)


def test_disabled_chutes_get_their_own_colour(mapping: tmo.Mapping) -> None:
    colors = plots.chute_colors(mapping)
    off = mapping.theta == -1
    assert off.sum() == 2
    assert np.allclose(colors[off], to_rgba(DISABLED_COLOR))
    assert not np.allclose(colors[~off], to_rgba(DISABLED_COLOR))
    recirc = mapping.theta == mapping.problem.n_destinations - 1
    assert np.allclose(colors[recirc], to_rgba(RECIRCULATION_COLOR))
    ax = plots.plot_mapping(mapping)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "out of service" in labels


def test_the_replay_page_knows_disabled_chutes(mapping: tmo.Mapping) -> None:
    data = page_data(trace(mapping, horizon=20))
    assert data["disabledColor"] == DISABLED_COLOR
    assert any(item["label"] == "out of service" for item in data["legend"])
    assert data["theta"][0] == -1
    assert data["theta"][5] == -1
