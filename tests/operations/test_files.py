"""A problem's CSV files (tmo.problem.files): disabled chutes, pinned chutes and volume scenarios; and the one
reader (tmo.textfile) every file of a problem goes through."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

import tmo
import tmo.textfile
from tmo.problem import load_problem, read_disabled, read_pinned, read_scenarios, read_volumes
from tmo.textfile import read_csv, read_json, read_text

FLOOR = tmo.Floor.small()
CELLS = [int(c) for c in FLOOR.chutes]


def write(tmp_path: Path, text: str, name: str = "f.csv", *, bom: bool = False) -> Path:
    path = tmp_path / name
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    return path


def assert_refused(read: Callable[[Path], object], path: Path, what: str, message: str) -> None:
    """``read(path)`` raises a ConfigError that names what was read, the file and ``message``."""
    with pytest.raises(tmo.ConfigError, match=what) as e:
        read(path)
    assert message in str(e.value)
    assert str(path) in str(e.value)


# --- disabled chutes ----------------------------------------------------------------------------------------


def test_disabled_by_chute_and_by_cell(tmp_path: Path) -> None:
    assert read_disabled(write(tmp_path, "chute\n3\n\n0\n"), FLOOR) == [3, 0]
    by_cell = write(tmp_path, f"Cell\n{CELLS[7]}\n{CELLS[39]}\n", "c.csv")
    assert read_disabled(by_cell, FLOOR) == [7, 39]


def test_disabled_accepts_a_byte_order_mark(tmp_path: Path) -> None:
    assert read_disabled(write(tmp_path, "chute\n5\n", bom=True), FLOOR) == [5]
    assert read_disabled(write(tmp_path, f"cell\r\n{CELLS[2]}\r\n", "c.csv", bom=True), FLOOR) == [2]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("chutes\n1\n", "the first row must be the header 'chute' or 'cell'"),
        ("destination\n1\n", "the first row must be the header 'chute' or 'cell'"),
        ("", "is empty; it needs a header row"),
        ("chute\n40\n", "row 2: chute 40 does not exist (floor sortation_small has chutes 0 to 39)"),
        ("chute\n-1\n", "row 2: chute -1 does not exist"),
        ("chute\n1\nx\n", "row 3: 'x' is not an integer"),
        ("chute\n1,2\n", "row 2: expected one chute"),
        ("cell\n0\n", "row 2: cell 0 is not a chute of floor sortation_small"),
        ("cell\n-3\n", "row 2: cell -3 is not a chute of floor sortation_small"),
    ],
)
def test_disabled_errors_name_the_file_and_row(tmp_path: Path, text: str, message: str) -> None:
    assert_refused(lambda p: read_disabled(p, FLOOR), write(tmp_path, text), "disabled chutes", message)


def test_disabled_chute_listed_twice_is_refused(tmp_path: Path) -> None:
    # by index, and as the same chute under its cell id
    for text in ("chute\n4\n4\n", f"cell\n{CELLS[4]}\n{CELLS[4]}\n"):
        name = rf"chute 4 \(cell {CELLS[4]}, row \d+, column \d+\)"
        with pytest.raises(tmo.ConfigError, match=f"row 3: {name} is listed twice"):
            read_disabled(write(tmp_path, text), FLOOR)


def test_missing_file_is_an_io_error(tmp_path: Path) -> None:
    with pytest.raises(tmo.TmoIOError, match="cannot read disabled chutes"):
        read_disabled(tmp_path / "missing.csv", FLOOR)
    with pytest.raises(tmo.TmoIOError, match="cannot read pinned chutes"):
        read_pinned(tmp_path / "missing.csv", FLOOR)
    with pytest.raises(tmo.TmoIOError, match="cannot read volume scenarios"):
        read_scenarios(tmp_path / "missing.csv", 3)


def test_non_utf8_is_a_config_error(tmp_path: Path) -> None:
    path = tmp_path / "latin1.csv"
    path.write_bytes(b"chute\n\xe9\n")
    with pytest.raises(tmo.ConfigError, match="is not UTF-8 text"):
        read_disabled(path, FLOOR)


# --- pinned chutes ------------------------------------------------------------------------------------------


def test_pinned_by_chute_and_by_cell(tmp_path: Path) -> None:
    assert read_pinned(write(tmp_path, "chute,destination\n5,0\n17, 2\n"), FLOOR) == {5: 0, 17: 2}
    text = f"cell,Destination\n{CELLS[1]},3\n\n{CELLS[30]},0\n"
    assert read_pinned(write(tmp_path, text, "c.csv", bom=True), FLOOR) == {1: 3, 30: 0}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("chute\n1\n", "the first row must be the header 'chute,destination' or 'cell,destination'"),
        ("destination,chute\n1,2\n", "the first row must be the header"),
        ("chute,destination\n1\n", "row 2: expected 'chute,destination'"),
        ("chute,destination\n1,2,3\n", "row 2: expected 'chute,destination'"),
        ("chute,destination\n99,0\n", "row 2: chute 99 does not exist"),
        ("cell,destination\n1,0\n", "row 2: cell 1 is not a chute of floor sortation_small"),
        ("chute,destination\n1,a\n", "row 2: 'a' is not an integer"),
        ("chute,destination\n1,0\n2,1\n1,1\n", "row 4: chute 1 (cell 98, row 4, column 6) is pinned twice"),
    ],
)
def test_pinned_errors_name_the_file_and_row(tmp_path: Path, text: str, message: str) -> None:
    assert_refused(lambda p: read_pinned(p, FLOOR), write(tmp_path, text), "pinned chutes", message)


def test_pinned_twice_by_index_and_by_cell(tmp_path: Path) -> None:
    # the same chute as a cell id and again: still the same chute
    path = write(tmp_path, f"cell,destination\n{CELLS[6]},0\n{CELLS[6]},1\n")
    with pytest.raises(tmo.ConfigError, match=rf"row 3: chute 6 \(cell {CELLS[6]}, row \d+, column \d+\) is"):
        read_pinned(path, FLOOR)


def test_pinned_destination_is_checked_by_the_problem(tmp_path: Path) -> None:
    pins = read_pinned(write(tmp_path, "chute,destination\n2,7\n"), FLOOR)
    assert pins == {2: 7}  # the reader does not know N
    with pytest.raises(tmo.ConfigError, match="chute 2 is pinned to destination 7"):
        tmo.Problem(FLOOR, 4, 10, 50, pinned=pins)


# --- volume scenarios ---------------------------------------------------------------------------------------


def test_scenarios_with_probabilities(tmp_path: Path) -> None:
    text = "destination,weekday,peak\nprobability,5,2\n0,120,300\n1,80,90\n2,10,10\n"
    got = read_scenarios(write(tmp_path, text, bom=True), 3)
    assert got == [("weekday", 5.0, [120.0, 80.0, 10.0]), ("peak", 2.0, [300.0, 90.0, 10.0])]
    # the problem normalises probabilities and weights
    problem = tmo.Problem(FLOOR, 3, 10, 50, scenarios=got)
    (n0, p0, w0), (n1, p1, w1) = problem.scenarios
    assert (n0, n1) == ("weekday", "peak")
    assert p0 == pytest.approx(5 / 7)
    assert p1 == pytest.approx(2 / 7)
    assert w0.tolist() == pytest.approx([120 / 210, 80 / 210, 10 / 210])
    assert w1.tolist() == pytest.approx([300 / 400, 90 / 400, 10 / 400])


def test_scenarios_without_probability_row_are_equally_likely(tmp_path: Path) -> None:
    # rows in any order, blank rows skipped, a zero volume allowed
    text = "Destination, a ,b,c\n\n2,1,1,1\n0,3,0.5,2\n1,0,2,1e1\n"
    got = read_scenarios(write(tmp_path, text), 3)
    assert got == [
        ("a", 1.0, [3.0, 0.0, 1.0]),
        ("b", 1.0, [0.5, 2.0, 1.0]),
        ("c", 1.0, [2.0, 10.0, 1.0]),
    ]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("dest,a\n0,1\n1,1\n", "the first row must be 'destination,<scenario>,<scenario>,...'"),
        ("destination\n0\n1\n", "the first row must be 'destination,<scenario>"),
        ("destination,a,\n0,1,1\n1,1,1\n", "the first row must be 'destination,<scenario>"),
        ("destination,a,a\n0,1,1\n1,1,1\n", "scenario names must be unique"),
        ("destination,a,b\n0,1,1\n1,1,1\n3,1,1\n", "row 4: unknown destination 3 (N = 3: use 0 to 2)"),
        ("destination,a,b\n0,1,1\n-1,1,1\n", "row 3: unknown destination -1 (N = 3: use 0 to 2)"),
        ("destination,a,b\n0,1,1\n2,1,1\n", "destinations [1] have no row (give every 0 to 2)"),
        ("destination,a,b\n0,1,1\n1,1,1\n1,2,2\n2,1,1\n", "row 4: destination 1 is listed twice"),
        ("destination,a,b\n0,1,1\n1,x,1\n2,1,1\n", "row 3: 'x' is not a number"),
        ("destination,a,b\n0,1,1\n1,-1,1\n2,1,1\n", "row 3: '-1' is not a finite number >= 0"),
        ("destination,a,b\n0,1,1\n1,nan,1\n2,1,1\n", "row 3: 'nan' is not a finite number >= 0"),
        ("destination,a,b\n0,1,1\n1,1\n2,1,1\n", "row 3: expected 3 cells (one per scenario), got 2"),
        ("destination,a,b\nprobability,1,0\n0,1,1\n1,1,1\n2,1,1\n", "row 2: '0' is not a finite number > 0"),
        ("destination,a,b\nprobability,1,p\n0,1,1\n1,1,1\n2,1,1\n", "row 2: 'p' is not a number"),
        ("destination,a,b\nprobability,1\n0,1,1\n1,1,1\n2,1,1\n", "row 2: expected 3 cells"),
        ("destination,a,b\n0,1,1\nprobability,1,1\n1,1,1\n2,1,1\n", "row 3: 'probability' is not an integer"),
    ],
)
def test_scenario_errors_name_the_file_and_row(tmp_path: Path, text: str, message: str) -> None:
    assert_refused(lambda p: read_scenarios(p, 3), write(tmp_path, text), "volume scenarios", message)


def test_problem_file_reads_the_csv_files_relative_to_it(tmp_path: Path) -> None:
    write(tmp_path, "chute\n3\n", "disabled.csv")
    write(tmp_path, "chute,destination\n4,1\n", "pinned.csv")
    write(tmp_path, "destination,a,b\nprobability,1,3\n0,1,2\n1,1,1\n2,1,0\n", "scenarios.csv")
    data = tmo.Problem(FLOOR, 3, 10, 50).to_dict()
    data |= {"disabled": "disabled.csv", "pinned": "pinned.csv", "scenarios": "scenarios.csv"}
    problem = tmo.Problem.from_dict(data, base=tmp_path)
    assert problem.disabled == [3]
    assert problem.pinned == {4: 1}
    assert [(n, p) for n, p, _ in problem.scenarios] == [("a", 0.25), ("b", 0.75)]
    write(tmp_path, "destination,a\n0,1\n1,1\n2,1\n3,1\n", "scenarios.csv")
    with pytest.raises(tmo.ConfigError, match="row 5: unknown destination 3"):
        tmo.Problem.from_dict(data, base=tmp_path)


# --- the one reader -----------------------------------------------------------------------------------------

#: Every reader of a problem's files, with what its messages call the file and a valid file.
READERS: list[tuple[str, Callable[[Path], object], str]] = [
    ("problem", load_problem, '{"setup": 1}'),
    ("volumes", read_volumes, "destination,volume\n0,1\n1,1\n"),
    ("disabled chutes", lambda p: read_disabled(p, FLOOR), "chute\n1\n"),
    ("pinned chutes", lambda p: read_pinned(p, FLOOR), "chute,destination\n1,0\n"),
    ("volume scenarios", lambda p: read_scenarios(p, 2), "destination,a\n0,1\n1,1\n"),
]


@pytest.mark.parametrize(("what", "read", "valid"), READERS, ids=[r[0] for r in READERS])
def test_every_reader_refuses_the_same_damage_alike(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, what: str, read: Callable[[Path], object], valid: str
) -> None:
    path = write(tmp_path, valid, bom=True)
    read(path)  # the valid file, with a byte-order mark, reads
    with pytest.raises(tmo.TmoIOError, match=f"cannot read {what} {tmp_path / 'missing'}"):
        read(tmp_path / "missing")
    with pytest.raises(tmo.TmoIOError, match=f"cannot read {what}"):
        read(tmp_path)  # a folder
    path.write_bytes(valid.encode()[:-2] + b"\xe9\n")
    assert_refused(read, path, what, "is not UTF-8 text")
    assert_refused(read, path, what, "save it as UTF-8")
    path.write_text(valid)
    monkeypatch.setattr(tmo.textfile, "MAX_TEXT_BYTES", len(valid) - 1)
    assert_refused(read, path, what, f"is larger than {len(valid) - 1} bytes; is it the right file?")
    monkeypatch.setattr(tmo.textfile, "MAX_TEXT_BYTES", len(valid))
    read(path)


def test_a_damaged_file_of_tmo_is_an_io_error_with_the_fix(tmp_path: Path) -> None:
    path = write(tmp_path, "{not json", "cache.json")
    with pytest.raises(tmo.ConfigError, match="is not valid JSON") as e:
        read_json(path, "study step")
    assert "fix the JSON syntax" in str(e.value)
    with pytest.raises(tmo.TmoIOError, match=r"study step .*cache\.json is damaged: is not valid JSON") as f:
        read_json(path, "study step", damaged="delete it and re-run")
    assert str(f.value).endswith("; delete it and re-run")
    path.write_bytes(b"\xff\xfe")
    with pytest.raises(tmo.TmoIOError, match="is damaged: is not UTF-8 text"):
        read_text(path, "history", damaged="resume the run to rewrite it")
    with pytest.raises(tmo.TmoIOError, match="is damaged: is larger than 1 bytes"):
        read_text(path, "history", max_bytes=1, damaged="resume the run to rewrite it")


def test_read_csv_gives_the_rows_with_their_line_numbers(tmp_path: Path) -> None:
    path = write(tmp_path, "a, b\n\n , \n1,2\n", bom=True)
    assert read_csv(path, "table") == [(1, ["a", "b"]), (4, ["1", "2"])]
    write(tmp_path, "chute\n" + "1" * 200_000 + "\n", "huge.csv")
    huge = tmp_path / "huge.csv"
    assert_refused(lambda p: read_disabled(p, FLOOR), huge, "disabled chutes", "is not CSV text")
