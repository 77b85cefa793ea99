"""Floors: parsing, cells, chutes, endpoints, workstations, file formats, pickling, the generator."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import tmo
from tests.helpers import FOUR, SHUTTLE, STUDY, TINY


@pytest.fixture
def tiny() -> tmo.Floor:
    return tmo.Floor.from_layout(TINY, name="tiny")


def test_layout_and_sizes(tiny: tmo.Floor) -> None:
    assert tiny.name == "tiny"
    assert (tiny.rows, tiny.cols) == (5, 5)
    assert tiny.layout == TINY
    assert tiny.n_traversable == sum(ch in ".ew" for row in TINY for ch in row) == 23


def test_chutes_are_ascending_cell_ids(tiny: tmo.Floor) -> None:
    assert tiny.chutes.tolist() == [11, 13]
    assert tiny.chutes.dtype == np.int64
    assert tiny.n_chutes == 2
    assert tiny.chute_index(11) == 0
    assert tiny.chute_index(13) == 1
    assert tiny.chute_index(12) is None
    assert tiny.chute_index(-1) is None
    assert tiny.chute_index(10**6) is None


def test_workstations_and_endpoints(tiny: tmo.Floor) -> None:
    assert tiny.workstations.tolist() == [0, 24]
    # every `e` beside a chute, ascending, the shared endpoint 12 once
    assert tiny.endpoints.tolist() == [6, 8, 10, 12, 14, 16, 18]


def test_endpoints_of_is_east_north_west_south(tiny: tmo.Floor) -> None:
    # chute 11 at (2, 1): east 12, north 6, west 10, south 16
    assert tiny.endpoints_of(0) == [12, 6, 10, 16]
    assert tiny.endpoints_of(1) == [14, 8, 12, 18]
    with pytest.raises(IndexError, match="chute index 2"):
        tiny.endpoints_of(2)


def test_endpoints_of_skips_non_endpoint_neighbours() -> None:
    # chute at (1, 1): east '.', north 'e', west 'w', south 'e'
    f = tmo.Floor.from_layout(["Te..", "w@..", ".e.."])
    assert f.chutes.tolist() == [5]
    assert f.endpoints_of(0) == [1, 9]
    # an `e` touching no chute is not an endpoint of the floor
    g = tmo.Floor.from_layout(["w.e@e", "....e"])
    assert g.endpoints.tolist() == [2, 4]


def test_endpoints_of_every_generated_chute_in_order() -> None:
    f = tmo.Floor.small()
    cols = f.cols
    for i, c in enumerate(f.chutes.tolist()):
        expected = [n for n in (c + 1, c - cols, c - 1, c + cols) if f.layout[n // cols][n % cols] == "e"]
        assert f.endpoints_of(i) == expected


def test_coords_and_cell_ids(tiny: tmo.Floor) -> None:
    assert tiny.coords(13) == (2, 3)
    assert tiny.coords(24) == (4, 4)
    with pytest.raises(IndexError, match="25"):
        tiny.coords(25)


def test_distance_is_grid_shortest_path(tiny: tmo.Floor) -> None:
    assert tiny.distance(0, 0) == 0
    assert tiny.distance(0, 24) == 8
    assert tiny.distance(0, 12) == 4  # around the chutes: (0,0) -> (1,2) -> (2,2)
    assert tiny.distance(11, 12) is None  # a chute cannot reach anything
    with pytest.raises(ValueError, match="workstation or chute endpoint"):
        tiny.distance(0, 1)


def test_distance_on_a_detour() -> None:
    f = tmo.Floor.from_layout(["w.T.e", "..T.e", "....@"])
    # from the workstation (0,0) to the endpoint (1,4) of the chute (2,4): around the wall, not 5 (Manhattan)
    assert f.distance(0, 9) == 7
    assert f.distance(4, 9) == 1
    assert f.table_bytes() > 0


def test_equality_and_hash(tiny: tmo.Floor) -> None:
    same = tmo.Floor.from_layout(TINY, name="tiny")
    assert same == tiny
    assert hash(same) == hash(tiny)
    assert tmo.Floor.from_layout(TINY, name="other") != tiny
    assert tmo.Floor.from_layout(TINY[::-1], name="tiny") != tiny
    assert tiny != "tiny"
    assert len({tiny, same}) == 1


def test_repr(tiny: tmo.Floor) -> None:
    assert repr(tiny) == 'Floor(name="tiny", rows=5, cols=5, chutes=2, workstations=2)'


def test_json_round_trip(tiny: tmo.Floor) -> None:
    text = tiny.to_json()
    data = json.loads(text)
    assert data["layout"] == TINY
    assert (data["n_row"], data["n_col"], data["name"]) == (5, 5, "tiny")
    assert data["n_endpoint"] == 7
    assert tmo.Floor.from_json(text) == tiny


def test_from_json_ignores_study_keys_and_defaults_the_name() -> None:
    text = json.dumps(
        {"weight": False, "n_endpoint": 999, "n_agent_loc": 0, "maxtime": 1000, "layout": SHUTTLE}
    )
    f = tmo.Floor.from_json(text, name="shuttle")
    assert f.name == "shuttle"
    assert f.layout == SHUTTLE


def test_load_floor_json(tmp_path: Path, tiny: tmo.Floor) -> None:
    path = tmp_path / "mine.json"
    path.write_text(tiny.to_json())
    assert tmo.load_floor(path) == tiny
    assert tmo.load_floor(str(path)) == tiny
    # without a name the file stem names the floor
    nameless = tmp_path / "nameless.json"
    nameless.write_text(json.dumps({"layout": TINY}))
    assert tmo.load_floor(nameless).name == "nameless"


def test_load_floor_movingai(tmp_path: Path) -> None:
    path = tmp_path / "four.map"
    path.write_text("type octile\nheight 3\nwidth 4\nmap\n" + "\n".join(FOUR) + "\n")
    f = tmo.load_floor(path)
    assert f.name == "four"
    assert f.layout == FOUR
    assert f.chutes.tolist() == [1, 2, 4, 7]
    # and tmo's own writer reads back
    small = tmo.Floor.small()
    out = tmp_path / "sortation_small.map"
    out.write_text(small.to_movingai())
    assert tmo.load_floor(out) == small


def test_load_floor_movingai_header_errors(tmp_path: Path) -> None:
    path = tmp_path / "bad.map"
    path.write_text("type octile\nheight 4\nwidth 4\nmap\n" + "\n".join(FOUR) + "\n")
    with pytest.raises(tmo.FloorError, match="height 4"):
        tmo.load_floor(path)
    path.write_text("type octile\nmap\n" + "\n".join(FOUR) + "\n")
    with pytest.raises(tmo.FloorError, match="height"):
        tmo.load_floor(path)


@pytest.mark.parametrize(
    "floor",
    [tmo.Floor.from_layout(TINY, name="tiny"), tmo.Floor.small(), tmo.Floor.study(2)],
    ids=["tiny", "small", "study2"],
)
def test_floor_pickles(floor: tmo.Floor) -> None:
    back = pickle.loads(pickle.dumps(floor))
    assert back == floor
    assert back.name == floor.name
    assert np.array_equal(back.chutes, floor.chutes)
    assert [back.endpoints_of(i) for i in range(back.n_chutes)] == [
        floor.endpoints_of(i) for i in range(floor.n_chutes)
    ]


def test_small_floor() -> None:
    f = tmo.Floor.small()
    assert f.name == "sortation_small"
    assert (f.rows, f.cols, f.n_chutes) == (17, 23, 40)
    assert len(f.workstations) == 14


def test_generate_parameters() -> None:
    f = tmo.Floor.generate(
        20,
        24,
        pitch=3,
        name="custom",
        margin=3,
        chute_rows=2,
        chute_cols=3,
        corner=2,
        ws_offset=2,
        ws_spacing=4,
    )
    assert f.name == "custom"
    assert (f.rows, f.cols) == (20, 24)
    # chutes: a 2 x 3 block from (3, 3) with pitch 3
    assert f.chutes.tolist() == [r * 24 + c for r in (3, 6) for c in (3, 6, 9)]
    # corner blocks of 2 x 2 obstacles
    for r, c in [(0, 0), (1, 1), (0, 23), (1, 22), (19, 0), (18, 1), (19, 23), (18, 22)]:
        assert f.layout[r][c] == "T"
    assert f.layout[2][2] != "T"
    # workstations: bottom row from column 2 every 4, left column from row 2 every 4, and their rotations
    bottom = [c for c in range(24) if f.layout[19][c] == "w"]
    top = [c for c in range(24) if f.layout[0][c] == "w"]
    left = [r for r in range(20) if f.layout[r][0] == "w"]
    right = [r for r in range(20) if f.layout[r][23] == "w"]
    assert bottom == [2, 6, 10, 14, 18]
    assert top == [23 - c for c in reversed(bottom)]
    assert left == [2, 6, 10, 14]
    assert right == [19 - r for r in reversed(left)]
    assert len(f.workstations) == 18
    # every chute's 4-neighbours are endpoints
    for i, c in enumerate(f.chutes.tolist()):
        assert sorted(f.endpoints_of(i)) == sorted([c + 1, c - 24, c - 1, c + 24])


def test_generate_defaults_fill_the_floor() -> None:
    f = tmo.Floor.generate(21, 25)
    assert f.name == "sortation_21_25_p2"
    # margin 6, pitch 2: chute rows 6, 8, ..., 14 and columns 6, 8, ..., 18
    assert f.n_chutes == 5 * 7
    assert f.chutes[0] == 6 * 25 + 6
    assert tmo.Floor.generate(21, 25, pitch=3).n_chutes == 3 * 5


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_generate_with_study_sizes_is_the_study_floor(k: int) -> None:
    rows, cols = (33, 57) if k <= 2 else (50, 86)
    f = tmo.Floor.generate(rows, cols, pitch=2 if k % 2 else 3, name=STUDY[k][0])
    assert f == tmo.Floor.study(k)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"pitch": 1}, "pitch"),
        ({"margin": 0}, "margin"),
        ({"margin": 20}, "margin"),
        ({"corner": 12}, "corner"),
        ({"ws_spacing": 0}, "ws_spacing"),
        ({"chute_rows": 50}, "chute_rows"),
        ({"chute_cols": 0}, "chute_cols"),
    ],
)
def test_generate_bad_parameters(kwargs: dict[str, int], name: str) -> None:
    with pytest.raises(tmo.ConfigError, match=name) as info:
        tmo.Floor.generate(24, 24, **kwargs)
    assert isinstance(info.value, ValueError)
