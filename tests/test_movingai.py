"""MovingAI maps and scenarios as worlds (pgpp_geo/io/movingai.py, `pgpp world import`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pgpp_geo import load_world, validate_path
from pgpp_geo.cli import main
from pgpp_geo.errors import WorldFileError
from pgpp_geo.io.movingai import (
    MapGrid,
    blocked_rectangles,
    map_world,
    parse_map,
    parse_scenarios,
    read_map,
)

# A 6 x 4 map: row 0 is the top of the world.
MAP = "type octile\nheight 4\nwidth 6\nmap\n......\n.@@@..\n.@T...\n....W.\n"
SCEN = "version 1\n0\tt.map\t6\t4\t0\t3\t5\t0\t6.24264069\n1\tt.map\t6\t4\t5\t3\t0\t0\t5.0\n"


def _cells_of(rectangles: list[tuple[int, int, int, int]], height: int, width: int) -> np.ndarray:
    """How many rectangles hold each cell's centre, (height, width) int, row 0 at the top."""
    count = np.zeros((height, width), dtype=int)
    for x0, y0, x1, y1 in rectangles:
        # World y in [y0, y1] is rows height - y1 .. height - y0 - 1.
        count[height - y1 : height - y0, x0:x1] += 1
    return count


def _octile(blocked: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> float:
    """The octile optimum by Dijkstra over the cells (an oracle of its own: a diagonal move
    needs both cells beside it free, as MovingAI's scenarios count it)."""
    import heapq
    import math

    height, width = blocked.shape
    best = {start: 0.0}
    queue = [(0.0, start)]
    while queue:
        d, (c, r) = heapq.heappop(queue)
        if (c, r) == goal:
            return d
        if d > best[(c, r)]:
            continue
        for dc in (-1, 0, 1):
            for dr in (-1, 0, 1):
                n = (c + dc, r + dr)
                if (dc, dr) == (0, 0) or not (0 <= n[0] < width and 0 <= n[1] < height):
                    continue
                if blocked[n[1], n[0]] or (dc and dr and (blocked[r, n[0]] or blocked[n[1], c])):
                    continue
                nd = d + (math.sqrt(2) if dc and dr else 1.0)
                if nd < best.get(n, math.inf):
                    best[n] = nd
                    heapq.heappush(queue, (nd, n))
    return math.inf


@settings(max_examples=150, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12))))
def test_the_rectangles_cover_exactly_the_blocked_cells(blocked: np.ndarray) -> None:
    rectangles = blocked_rectangles(blocked)
    count = _cells_of(rectangles, *blocked.shape)
    assert (count == blocked).all()  # every blocked cell once, no free cell
    assert all(x1 > x0 and y1 > y0 for x0, y0, x1, y1 in rectangles)


def test_a_row_run_merges_with_the_same_run_below() -> None:
    blocked = np.array([[1, 1, 0], [1, 1, 0], [1, 0, 0]], dtype=bool)
    assert blocked_rectangles(blocked) == [(0, 1, 2, 3), (0, 0, 1, 1)]


def test_the_world_has_y_up_and_cells_at_unit_squares() -> None:
    grid = parse_map(MAP, "t.map")
    assert (grid.width, grid.height, grid.name) == (6, 4, "t")
    world = map_world(grid, (0, 3), (5, 0))
    assert world.bounds == (0.0, 0.0, 6.0, 4.0)
    assert (world.start, world.goal) == ((0.5, 0.5), (5.5, 3.5))
    for row in range(4):
        for column in range(6):
            centre = grid.cell_centre(column, row)
            assert world.point_free(centre) == (not grid.blocked[row, column])
    # A blocked cell's square is closed: its corner and sides are in the world's obstacles.
    assert not world.point_free((1.0, 2.0)) and not world.point_free((4.0, 3.0))


@pytest.mark.parametrize(
    ("text", "key", "says"),
    [
        ("height 2\nwidth 2\n", "map", "missing: the line 'map'"),
        ("height 2\nwidth 2\n..\n..\n", "header", "expected 'type octile'"),
        ("type octile\nwidth 2\nmap\n..\n", "height", "missing from the header"),
        ("type hex\nheight 1\nwidth 1\nmap\n.\n", "type", "must be octile"),
        ("height 1\nheight 1\nwidth 1\nmap\n.\n", "height", "given twice"),
        ("height x\nwidth 1\nmap\n.\n", "height", "must be an int in [1, 32768]"),
        ("height 0\nwidth 1\nmap\n", "height", "must be an int in [1, 32768]"),
        ("height 2\nwidth 2\nmap\n..\n", "map", "2 rows expected, got 1"),
        ("height 1\nwidth 2\nmap\n..\n..\n", "map", "more than the 1 rows"),
        ("height 2\nwidth 3\nmap\n...\n..\n", "map row 1", "3 characters expected, got 2"),
        ("height 1\nwidth 3\nmap\n.x.\n", "map row 0", "column 1: 'x' is no terrain"),
        ("size 3\nmap\n", "header", "expected 'type octile'"),
    ],
)
def test_a_bad_map_is_an_error_naming_the_key(text: str, key: str, says: str) -> None:
    with pytest.raises(WorldFileError) as info:
        parse_map(text, "bad.map")
    assert info.value.file == "bad.map" and info.value.key == key
    assert says in info.value.message


def test_a_start_on_a_blocked_cell_or_off_the_map_is_an_error() -> None:
    grid = parse_map(MAP, "t.map")
    with pytest.raises(WorldFileError, match=r"start: cell \(column 1, row 1\) is blocked"):
        map_world(grid, (1, 1), (5, 0))
    with pytest.raises(WorldFileError, match=r"goal: cell \(column 6, row 0\) is off the 6 x 4"):
        map_world(grid, (0, 0), (6, 0))


def test_scenarios_are_read_with_their_fields() -> None:
    problems = parse_scenarios(SCEN, "t.scen")
    assert [(p.bucket, p.start, p.goal, p.optimal) for p in problems] == [
        (0, (0, 3), (5, 0), 6.24264069),
        (1, (5, 3), (0, 0), 5.0),
    ]
    # Space-separated files (some tools write them) split the same.
    assert parse_scenarios(SCEN.replace("\t", " "), "t.scen") == problems


@pytest.mark.parametrize(
    ("text", "key", "says"),
    [
        ("0\tt.map\t6\t4\t0\t3\t5\t0\t6\n", "version", "missing"),
        ("version 1\n0\tt.map\t6\t4\t0\t3\t5\t0\n", "problem", "8 fields, expected 9"),
        ("version 1\n0\tt.map\t6\t4\tx\t3\t5\t0\t6\n", "start column", "must be an int"),
        ("version 1\n0\tt.map\t6\t4\t0\t3\t5\t0\t-1\n", "optimal length", "finite number >= 0"),
    ],
)
def test_a_bad_scenario_file_is_an_error_naming_the_field(text: str, key: str, says: str) -> None:
    with pytest.raises(WorldFileError) as info:
        parse_scenarios(text, "bad.scen")
    assert info.value.key == key and says in info.value.message


def test_world_import_writes_a_world_every_planner_can_read(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "t.map").write_text(MAP)
    (tmp_path / "t.scen").write_text(SCEN)
    out = tmp_path / "w" / "t.toml"
    argv = ["world", "import", str(tmp_path / "t.map"), "--out", str(out)]
    assert main([*argv, "--scen", str(tmp_path / "t.scen"), "--problem", "0"]) == 0
    assert "6 blocked cells as 3 rectangles" in capsys.readouterr().out
    world = load_world(out)
    assert (world.start, world.goal) == ((0.5, 0.5), (5.5, 3.5))
    for planner in ("astar8", "optimal", "pgpp"):
        assert main(["plan", str(out), "--planner", planner, "--seed", "1", "--json"]) == 0
        result = json.loads(capsys.readouterr().out)
        assert result["status"] == "solved"
        assert validate_path(world, np.array(result["path"])).valid
    # The grid's 8-connected moves between cell centres (no corner cut) are a free path of
    # the world: the shortest one is no longer, and no shorter than the straight line.
    octile = _octile(parse_map(MAP).blocked, (0, 3), (5, 0))
    assert main(["plan", str(out), "--planner", "optimal", "--json"]) == 0
    shortest = json.loads(capsys.readouterr().out)["length"]
    assert np.hypot(5.0, 3.0) < shortest < octile


def test_world_import_refuses_what_it_cannot_use(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "t.map").write_text(MAP)
    (tmp_path / "other.scen").write_text("version 1\n0\to.map\t8\t8\t0\t0\t1\t1\t1.4\n")
    base = ["world", "import", str(tmp_path / "t.map"), "--out", str(tmp_path / "w.toml")]
    assert main(base) == 2
    assert "give --start and --goal" in capsys.readouterr().err
    assert main([*base, "--scen", str(tmp_path / "other.scen")]) == 2
    assert "is for a 8 x 8 map" in capsys.readouterr().err
    assert main([*base, "--start", "0,3", "--goal", "1,1"]) == 2
    assert "goal: cell (column 1, row 1) is blocked" in capsys.readouterr().err
    assert main([*base[:-1], str(tmp_path / "w.txt"), "--start", "0,3", "--goal", "5,0"]) == 2
    assert not (tmp_path / "w.toml").exists()


def test_read_map_names_a_file_it_cannot_read(tmp_path: Path) -> None:
    with pytest.raises(WorldFileError, match="no such file"):
        read_map(tmp_path / "none.map")
    with pytest.raises(WorldFileError, match="is a directory, not a map file"):
        read_map(tmp_path)
    (tmp_path / "latin.map").write_bytes(b"height 1\nwidth 1\nmap\n\xe9\n")
    with pytest.raises(
        WorldFileError, match=r"latin.map:4: not UTF-8 text \(byte 0xe9 at offset 21\)"
    ):
        read_map(tmp_path / "latin.map")


def test_a_map_grid_reports_its_size() -> None:
    grid = MapGrid("g", np.zeros((3, 5), dtype=bool))
    assert (grid.width, grid.height, grid.cell_centre(4, 0)) == (5, 3, (4.5, 2.5))


_MAP_TEXT = st.lists(
    st.one_of(
        st.sampled_from(["type octile", "type hex", "height 3", "width 3", "height -1", "map",
                         "width 99999", "...", ".@.", "@@@", "..", "T.W", ".x.", "", "\r"]),
        st.text(max_size=8),
    ),
    max_size=10,
).map("\n".join)  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(_MAP_TEXT)
def test_any_text_is_a_map_or_a_precise_error(text: str) -> None:
    try:
        grid = parse_map(text, "fuzz.map")
    except WorldFileError as exc:
        assert exc.file == "fuzz.map" and exc.key and exc.message
        return
    assert grid.blocked.shape == (grid.height, grid.width)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.text(max_size=12), max_size=6).map("\n".join))
def test_any_text_is_a_scenario_file_or_a_precise_error(text: str) -> None:
    try:
        problems = parse_scenarios("version 1\n" + text, "fuzz.scen")
    except WorldFileError as exc:
        assert exc.file == "fuzz.scen" and exc.key and exc.message
        return
    assert all(p.optimal >= 0 for p in problems)


def test_world_import_writes_a_world_per_problem_into_a_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "t.map").write_text(MAP)
    (tmp_path / "t.scen").write_text(SCEN)
    folder = tmp_path / "worlds"
    argv = ["world", "import", str(tmp_path / "t.map"), "--out", str(folder)]
    assert main([*argv, "--scen", str(tmp_path / "t.scen")]) == 0
    assert "wrote 2 worlds" in capsys.readouterr().out
    assert sorted(p.name for p in folder.iterdir()) == ["t-0.toml", "t-1.toml"]
    assert load_world(folder / "t-1.toml").start == (5.5, 0.5)
    assert main([*argv, "--scen", str(tmp_path / "t.scen"), "--bucket", "1"]) == 0
    assert main([*argv, "--scen", str(tmp_path / "t.scen"), "--problems", "5-9"]) == 2
    assert "no problem is selected" in capsys.readouterr().err
    assert main([*argv, "--start", "0,3", "--goal", "5,0"]) == 2
    assert "a folder takes a world per --scen problem" in capsys.readouterr().err
    # The folder is a sweep's worlds.
    assert main(["world", "check", *map(str, sorted(folder.iterdir()))]) == 0
