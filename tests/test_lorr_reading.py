"""The LoRR reading of maps in the League of Robot Runners' Start-Kit and PlanViz letters.

The maps are drawn here, by hand and by code, from the format's documentation: ``@`` and ``T`` obstacles,
``S`` service points, ``E`` emitters, ``.`` free. They load with their chutes named, simulate, speak their own
letters in errors, and keep their reading in problem files and on the command line; tmo's own reading
stays the default.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import tmo
from tests.helpers import sim
from tmo.cli.main import cli
from tmo.floors import OBSTACLES_NEXT_TO_ENDPOINTS, read_chute_list, read_floor, write_lorr_map
from tmo.problem import problem_from_dict, problem_to_dict

#: A sortation hall in the Start-Kit's letters: six service points S (the workstations), three chutes @ with
#: emitters E (the endpoints) around them, walls T in the corners.
HALL = [
    "TS..S..ST",
    ".........",
    "..E.E.E..",
    ".E@E@E@E.",
    "..E.E.E..",
    ".........",
    "TS..S..ST",
]
#: The three chutes' cell ids (row 3, columns 2, 4, 6).
HALL_CHUTES = [29, 31, 33]


def write_map(path: Path, rows: list[str]) -> Path:
    """Writes ``rows`` as a MovingAI ``.map`` file."""
    path.write_text(f"type octile\nheight {len(rows)}\nwidth {len(rows[0])}\nmap\n" + "\n".join(rows) + "\n")
    return path


def hall_140_500() -> list[str]:
    """A 140 x 500 hall in the Start-Kit's letters, drawn cell by cell.

    Service points ``S`` every 7 rows along both side walls (38 workstations), three bands of 10 chutes ``@``
    each with emitters ``E`` on their four sides, shelves ``@`` with no emitter beside them (obstacles, not
    chutes) and wall blocks ``T`` in the corners.
    """
    rows, cols = 140, 500
    g = [["."] * cols for _ in range(rows)]
    for r in range(5, rows - 5, 7):
        g[r][0] = g[r][cols - 1] = "S"
    for r in (35, 70, 105):
        for c in range(50, 450, 40):
            g[r][c] = "@"
            for dr, dc in ((0, 1), (0, -1), (1, 0), (-1, 0)):
                g[r + dr][c + dc] = "E"
    for c in range(60, 440, 20):
        g[15][c] = g[125][c] = "@"
    for r0, c0 in ((0, 0), (0, cols - 3), (rows - 3, 0), (rows - 3, cols - 3)):
        for dr in range(3):
            for dc in range(3):
                g[r0 + dr][c0 + dc] = "T"
    return ["".join(row) for row in g]


# --- loading and simulating ---------------------------------------------------------------------------------


def test_a_hand_drawn_start_kit_map_loads_and_simulates(tmp_path: Path) -> None:
    path = write_map(tmp_path / "hall.map", HALL)
    floor = tmo.load_floor(path, reading="lorr", chutes=OBSTACLES_NEXT_TO_ENDPOINTS)
    assert floor.name == "hall"
    assert floor.chutes.tolist() == HALL_CHUTES
    assert floor.workstations.tolist() == [1, 4, 7, 55, 58, 61]
    # the floor read is in tmo's letters: the chutes '@', the walls 'T', workstations 'w', endpoints 'e'
    assert floor.layout[3] == ".e@e@e@e."
    assert floor.layout[0] == "Tw..w..wT"
    problem = tmo.Problem(floor, 3, 12, 200)
    res = sim(tmo.mapping.random_valid(problem, seed=1).theta[None, :], problem, n_sims=3, seed=2)
    assert (res.pickups > 0).all()
    assert (res.sorted > 0).all()


def test_a_140_by_500_start_kit_hall_loads_under_the_lorr_reading_and_is_evaluated(tmp_path: Path) -> None:
    path = write_map(tmp_path / "hall_140_500.map", hall_140_500())
    floor = tmo.load_floor(path, reading="lorr", chutes=OBSTACLES_NEXT_TO_ENDPOINTS)
    assert (floor.rows, floor.cols, floor.n_chutes, len(floor.workstations)) == (140, 500, 30, 38)
    # the shelves touch no emitter: obstacles ('T' in tmo's letters), not chutes
    assert floor.layout[15].count("T") == 19
    # few chutes keep the tables small: 38 workstations and 120 endpoints over 70,000 cells, stated up front
    assert len(floor.endpoints) == 120
    assert floor.table_bytes() < 32 * 2**20
    # the same chutes named by a chute list of (row, column) pairs give the same floor
    listed = tmo.load_floor(
        path, reading="lorr", chutes=[(r, c) for r in (35, 70, 105) for c in range(50, 450, 40)]
    )
    assert listed == floor
    problem = tmo.Problem(floor, 10, 500, 120)
    mappings = [tmo.mapping.random_valid(problem, seed=s) for s in (1, 2)]
    res = tmo.evaluate_batch(mappings, n_sims=2, seed=3, check_plan=True)
    assert res.throughput.shape == (2, 2)
    assert (res.pickups > 0).all()
    # tmo's reading of the same file takes every '@' for a chute: its shelves have no endpoint
    with pytest.raises(tmo.FloorError, match="has no endpoint: mark at least one of its 4-neighbours 'e'"):
        tmo.load_floor(path)


def test_listed_chutes_leave_the_other_obstacles_walls(tmp_path: Path) -> None:
    path = write_map(tmp_path / "hall.map", HALL)
    floor = tmo.load_floor(path, reading="lorr", chutes=[33, (3, 2)])
    assert floor.chutes.tolist() == [29, 33]
    assert floor.layout[3] == ".e@eTe@e."
    (tmp_path / "chutes.csv").write_text("row,column\n3,6\n3,2\n")
    assert read_chute_list(tmp_path / "chutes.csv") == [(3, 6), (3, 2)]
    by_file = read_floor(path, reading="lorr", chutes=tmp_path / "chutes.csv")
    assert by_file == floor
    (tmp_path / "ids.csv").write_text("cell\n29\n33\n")
    assert read_floor(path, reading="lorr", chutes="ids.csv", base=tmp_path) == floor


def test_workstation_letter_e_reads_maps_whose_emitters_line_the_walls(tmp_path: Path) -> None:
    # the Start-Kit's sortation maps draw emitters E along the walls and service points S around the chutes
    rows = ["E.........", "..S...S...", ".S@S.S@S..", "..S...S...", ".........E"]
    path = write_map(tmp_path / "sk.map", rows)
    floor = tmo.load_floor(path, reading="lorr", chutes=OBSTACLES_NEXT_TO_ENDPOINTS, workstation_letter="E")
    assert floor.chutes.tolist() == [22, 26]
    assert floor.workstations.tolist() == [0, 49]
    # read with the default letter, no obstacle touches an endpoint 'E'; the message says which letter fits
    with pytest.raises(tmo.FloorError, match="is read with workstation letter E") as err:
        tmo.load_floor(path, reading="lorr", chutes=OBSTACLES_NEXT_TO_ENDPOINTS, workstation_letter="S")
    assert "no obstacle ('@' or 'T') is next to an endpoint 'E'" in str(err.value)


def test_tmo_reading_stays_the_default(tmp_path: Path) -> None:
    small = tmo.Floor.small()
    path = tmp_path / "sortation_small.map"
    path.write_text(small.to_movingai())
    assert tmo.load_floor(path) == small
    assert tmo.load_floor(path, reading="tmo") == small
    assert read_floor(path) == small
    # a PlanViz map written by tmo reads back with tmo's reading, and with the LoRR one given its chute list
    lorr_map, chute_list = write_lorr_map(small, tmp_path / "small_pv.map")
    assert chute_list.name == "small_pv.chutes.csv"
    assert set("".join(lorr_map.read_text().split("map\n", 1)[1].split())) <= set("@T.SE")
    assert tmo.load_floor(lorr_map).layout == small.layout
    back = read_floor(lorr_map, reading="lorr", chutes=chute_list)
    assert back.layout == small.layout
    assert back.chutes.tolist() == small.chutes.tolist()


# --- errors in the file's letters ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("rows", "chutes", "message"),
    [
        (["....", ".@@.", "...."], OBSTACLES_NEXT_TO_ENDPOINTS, "no 'S' and no 'E' cells"),
        (["E...", "E@..", "...."], OBSTACLES_NEXT_TO_ENDPOINTS, "no workstation: mark at least one cell 'S'"),
        (
            ["S...", ".@..", "...S"],
            OBSTACLES_NEXT_TO_ENDPOINTS,
            "no endpoint: mark the cells beside the chutes",
        ),
        (["S.w.", "E@..", "...."], OBSTACLES_NEXT_TO_ENDPOINTS, "unknown letter 'w' at row 0, column 2"),
        (["S..T", "E@..", "...."], OBSTACLES_NEXT_TO_ENDPOINTS, None),
        (["S...", "E@.@", "...."], [5, 7], "chute 1 (cell 7, row 1, column 3) has no endpoint: none of its"),
        (["S...", "E@..", "...."], [(0, 0)], "chute cell 0 (row 0, column 0) is 'S', not an obstacle"),
        (["S...", "E@..", "...."], [4], "chute cell 4 (row 1, column 0) is 'E', not an obstacle"),
        (["S...", "E@..", "...."], [12], "chute cell 12 is outside the map"),
        (
            ["S...", "..@.", "...E"],
            OBSTACLES_NEXT_TO_ENDPOINTS,
            "no obstacle ('@' or 'T') is next to an endpoint 'E'",
        ),
    ],
)
def test_errors_speak_the_maps_letters(
    tmp_path: Path, rows: list[str], chutes: object, message: str | None
) -> None:
    path = write_map(tmp_path / "m.map", rows)
    if message is None:  # a wall beside nothing is fine
        assert tmo.load_floor(path, reading="lorr", chutes=chutes).n_chutes == 1  # type: ignore[arg-type]
        return
    with pytest.raises(tmo.FloorError) as err:
        tmo.load_floor(path, reading="lorr", chutes=chutes)  # type: ignore[arg-type]
    text = str(err.value)
    assert message in text
    assert f"{path} (LoRR reading)" in text
    # never tmo's letters, but for the unknown letter the file holds
    assert "'e'" not in text
    assert "'w'" not in text or "unknown letter 'w'" in text


def test_a_chute_list_is_named_in_errors_and_checked(tmp_path: Path) -> None:
    path = write_map(tmp_path / "hall.map", HALL)
    (tmp_path / "bad.csv").write_text("cell\n1\n")
    with pytest.raises(tmo.FloorError, match=r"is 'S', not an obstacle.*chute list .*bad\.csv"):
        read_floor(path, reading="lorr", chutes=tmp_path / "bad.csv")
    for text, message in [
        ("chute\n29\n", "the first row must be the header 'cell'"),
        ("cell\n29,1\n", "row 2: expected one cell id"),
        ("row,column\n3\n", "row 2: expected a row and a column"),
        ("cell\n-3\n", "integers >= 0"),
        ("cell\n", "it names no chute"),
    ]:
        (tmp_path / "c.csv").write_text(text)
        with pytest.raises(tmo.ConfigError, match=message):
            read_chute_list(tmp_path / "c.csv")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"reading": "planviz"}, "reading"),
        ({"chutes": OBSTACLES_NEXT_TO_ENDPOINTS}, 'go with reading="lorr"'),
        ({"reading": "lorr"}, "the LoRR reading needs its chutes named"),
        ({"reading": "lorr", "chutes": "all-obstacles"}, "obstacles-next-to-endpoints"),
        ({"reading": "lorr", "chutes": [True]}, "chutes"),
        ({"reading": "lorr", "chutes": [(1, 2, 3)]}, "chutes"),
        (
            {"reading": "lorr", "chutes": OBSTACLES_NEXT_TO_ENDPOINTS, "workstation_letter": "w"},
            "workstation",
        ),
    ],
)
def test_a_reading_must_be_stated_whole(tmp_path: Path, kwargs: dict[str, object], message: str) -> None:
    path = write_map(tmp_path / "hall.map", HALL)
    with pytest.raises(tmo.ConfigError, match=message):
        tmo.load_floor(path, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(tmo.ConfigError):
        read_floor(path, **kwargs)  # type: ignore[arg-type]


# --- problem files ------------------------------------------------------------------------------------------


def test_a_problem_files_reading_round_trips_through_the_record(tmp_path: Path) -> None:
    write_map(tmp_path / "hall.map", HALL)
    (tmp_path / "chutes.csv").write_text("cell\n29\n31\n33\n")
    spec = {
        "floor": {"path": "hall.map", "reading": "lorr", "chutes": "chutes.csv", "n_chutes": 3},
        "n_destinations": 3,
        "n_agents": 10,
        "horizon": 150,
    }
    (tmp_path / "problem.json").write_text(json.dumps(spec))
    problem = tmo.Problem.load(tmp_path / "problem.json")
    assert problem.floor.chutes.tolist() == HALL_CHUTES
    record = problem_to_dict(problem)
    # the record holds the floor as read, in tmo's letters: it reads back with no reading at all
    assert record["floor"]["layout"][3] == ".e@e@e@e."
    again = problem_from_dict(json.loads(json.dumps(record)))
    assert problem_to_dict(again) == record
    theta = tmo.mapping.random_valid(problem, seed=4).theta[None, :]
    a, b = sim(theta, problem, n_sims=2, seed=5), sim(theta, again, n_sims=2, seed=5)
    assert np.array_equal(a.throughput, b.throughput)
    # the same floor inline in the Start-Kit's letters, its chutes as [row, column] pairs, checked by the hash
    inline = {
        "floor": {
            "name": "hall",
            "layout": HALL,
            "reading": "lorr",
            "chutes": [[3, 2], [3, 4], 33],
            "layout_sha256": record["floor"]["layout_sha256"],
        },
        "n_destinations": 3,
        "n_agents": 10,
        "horizon": 150,
    }
    assert problem_to_dict(problem_from_dict(inline)) == record
    saved = tmp_path / "saved.json"
    problem.save(saved)
    assert problem_to_dict(tmo.Problem.load(saved)) == record


@pytest.mark.parametrize(
    ("floor", "message"),
    [
        ({"bundled": "sortation_small", "reading": "lorr"}, "a bundled floor is tmo's own"),
        ({"path": "hall.map", "reading": 3}, "floor.reading must be"),
        (
            {"path": "hall.map", "reading": "lorr"},
            "a problem's floor: the LoRR reading needs the chutes named",
        ),
        ({"path": "hall.map", "reading": "lorr", "chutes": 5}, "floor.chutes must be"),
        (
            {"path": "hall.map", "chutes": [29]},
            "a problem's floor: chutes and the workstation letter go with",
        ),
        (
            {"path": "hall.map", "reading": "lorr", "chutes": [29], "workstation_letter": "X"},
            "workstation letter",
        ),
        (
            {"path": "hall.map", "reading": "lorr", "chutes": "missing.csv"},
            "neither .* nor a chute list file",
        ),
    ],
)
def test_a_problem_files_bad_reading_names_its_floor_field(
    tmp_path: Path, floor: dict[str, object], message: str
) -> None:
    write_map(tmp_path / "hall.map", HALL)
    data = {"floor": floor, "n_destinations": 2, "n_agents": 4}
    with pytest.raises(tmo.ConfigError, match=message):
        problem_from_dict(data, base=tmp_path)


# --- the command line ---------------------------------------------------------------------------------------


def test_the_command_line_reads_a_start_kit_map(tmp_path: Path) -> None:
    path = write_map(tmp_path / "hall.map", HALL)
    (tmp_path / "chutes.csv").write_text("row,column\n3,2\n3,4\n3,6\n")
    common = [
        "--floor",
        str(path),
        "--destinations",
        "3",
        "--agents",
        "10",
        "--horizon",
        "100",
        "--sims",
        "2",
    ]
    runner = CliRunner()
    out = runner.invoke(
        cli, ["evaluate", *common, "--map-reading", "lorr", "--chutes", str(tmp_path / "chutes.csv")]
    )
    assert out.exit_code == 0, out.output
    assert 'Problem(floor="hall", n_destinations=3, n_agents=10, horizon=100)' in out.output
    rule = runner.invoke(
        cli, ["evaluate", *common, "--map-reading", "lorr", "--chutes", OBSTACLES_NEXT_TO_ENDPOINTS]
    )
    assert rule.exit_code == 0, rule.output
    # both name the same chutes: the same simulations
    assert out.output.splitlines()[2] == rule.output.splitlines()[2]
    # tmo's reading of this file takes the same '@' for chutes: the same again, stated or not
    for extra in ([], ["--map-reading", "tmo"]):
        same = runner.invoke(cli, ["evaluate", *common, *extra])
        assert same.exit_code == 0, same.output
        assert same.output.splitlines()[2] == out.output.splitlines()[2]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--map-reading", "lorr"], "--map-reading lorr needs --chutes"),
        (
            ["--chutes", OBSTACLES_NEXT_TO_ENDPOINTS],
            "--chutes and --workstation-letter go with --map-reading lorr",
        ),
        (["--map-reading", "tmo", "--workstation-letter", "E"], "go with --map-reading lorr"),
        (["--setup", "1", "--map-reading", "lorr"], "read a --floor FILE"),
    ],
)
def test_the_command_line_refuses_a_reading_half_stated(
    tmp_path: Path, args: list[str], message: str
) -> None:
    path = write_map(tmp_path / "hall.map", HALL)
    floor = [] if "--setup" in args else ["--floor", str(path)]
    out = CliRunner().invoke(cli, ["evaluate", *floor, *args, "--horizon", "20"])
    assert out.exit_code == 2
    assert message in out.output


def test_a_problem_file_states_the_reading_not_the_command_line(tmp_path: Path) -> None:
    write_map(tmp_path / "hall.map", HALL)
    spec = {"floor": {"path": "hall.map", "reading": "lorr", "chutes": HALL_CHUTES}, "n_destinations": 3,
            "n_agents": 8}  # fmt: skip
    (tmp_path / "p.json").write_text(json.dumps(spec))
    runner = CliRunner()
    ok = runner.invoke(
        cli, ["evaluate", "--problem", str(tmp_path / "p.json"), "--horizon", "50", "--sims", "1"]
    )
    assert ok.exit_code == 0, ok.output
    out = runner.invoke(cli, ["evaluate", "--problem", str(tmp_path / "p.json"), "--map-reading", "lorr"])
    assert out.exit_code == 2
    assert "--problem states its floor's reading in its floor section; drop --map-reading" in out.output


def test_floors_show_reads_a_lorr_map_with_its_chute_list(tmp_path: Path) -> None:
    path = write_map(tmp_path / "hall.map", HALL)
    runner = CliRunner()
    out = runner.invoke(
        cli,
        ["floors", "--show", str(path), "--map-reading", "lorr", "--chute-list", OBSTACLES_NEXT_TO_ENDPOINTS],
    )
    assert out.exit_code == 0, out.output
    assert "7 x 9 = 63 cells" in out.output
    assert "chutes 3, endpoints 10, workstations 6" in out.output
    table = runner.invoke(
        cli,
        [
            "floors",
            "--show",
            str(path),
            "--map-reading",
            "lorr",
            "--chute-list",
            OBSTACLES_NEXT_TO_ENDPOINTS,
            "--chutes",
            "--json",
        ],
    )
    assert table.exit_code == 0, table.output
    assert [r["cell"] for r in json.loads(table.output)["chute_table"]] == HALL_CHUTES


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--map-reading", "lorr"], "needs the chutes"),
        (["--chute-list", OBSTACLES_NEXT_TO_ENDPOINTS], "go with --map-reading lorr"),
        (["--workstation-letter", "E"], "go with --map-reading lorr"),
    ],
)
def test_floors_refuses_incomplete_reading_options(tmp_path: Path, args: list[str], message: str) -> None:
    path = write_map(tmp_path / "hall.map", HALL)
    out = CliRunner().invoke(cli, ["floors", "--show", str(path), *args])
    assert out.exit_code == 2
    assert message in out.output


def test_floors_refuses_reading_options_for_a_bundled_floor_or_without_a_floor() -> None:
    runner = CliRunner()
    lorr = ["--map-reading", "lorr", "--chute-list", OBSTACLES_NEXT_TO_ENDPOINTS]
    bundled = runner.invoke(cli, ["floors", "--show", "sortation_small", *lorr])
    assert bundled.exit_code == 2
    assert "bundled floor" in bundled.output
    bare = runner.invoke(cli, ["floors", *lorr])
    assert bare.exit_code == 2
    assert "--show FILE or --plot FILE" in bare.output


def test_optimize_resume_checks_a_lorr_map_under_its_own_reading(tmp_path: Path) -> None:
    # a shelf '@' with no emitter beside it (row 5, column 0): an obstacle under the LoRR reading, a chute
    # without an endpoint under tmo's
    rows = [*HALL[:5], "@........", HALL[6]]
    path = write_map(tmp_path / "hall.map", rows)
    reading = ["--floor", str(path), "--map-reading", "lorr", "--chutes", OBSTACLES_NEXT_TO_ENDPOINTS]
    run = tmp_path / "run"
    runner = CliRunner()
    tiny = ["--destinations", "3", "--agents", "6", "--horizon", "50", "--lam", "4", "--evals", "60"]
    first = runner.invoke(
        cli, ["optimize", *reading, *tiny, "--sims", "1", "--out", str(run), "--no-progress"]
    )
    assert first.exit_code == 0, first.output
    again = runner.invoke(cli, ["optimize", "--resume", str(run), *reading, "--no-progress"])
    assert again.exit_code == 0, again.output
    plain = runner.invoke(cli, ["optimize", "--resume", str(run), "--floor", str(path), "--no-progress"])
    assert isinstance(plain.exception, tmo.FloorError)
    assert "has no endpoint" in str(plain.exception)
