"""The five maps of the paper's Section 4 load, match its text, and pass ``pgpp world check``."""

from __future__ import annotations

from pathlib import Path

import pytest
from shapely import LineString

from pgpp_geo.cli import main
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.io.worldfile import load_world

PAPER = Path(__file__).resolve().parent.parent / "worlds" / "paper"
NAMES = ("circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination")

# Start, goal and (id, centre) of each obstacle as printed in Section 4.
PRINTED = {
    "circles-1": ((7, 7), (110, 71), {"1": (40, 40), "2": (80, 60), "3": (80, 20)}),
    "circles-2": ((14, 45), (110, 56), {"1": (40, 40), "2": (80, 60), "3": (80, 20)}),
    "rectangles-1": (
        (15, 70),
        (110, 20),
        {"4": (36, 48), "5": (64, 28), "6": (92, 48), "7": (64, 68)},
    ),
    "rectangles-2": (
        (5, 55),
        (125, 55),
        {"8": (30, 48), "9": (65, 24), "10": (100, 48), "11": (65, 70)},
    ),
    "combination": (
        (20, 80),
        (120, 16),
        {
            "12": (40, 40),
            "13": (80, 20),
            "14": (95, 60),
            "15": (54, 70),
            "16": (68, 41),
            "17": (105, 30),
        },
    ),
}

# Circle radii and rectangle (length, width) as printed; the files choose the orientation.
RADII = {"1": 15, "2": 15, "3": 10, "12": 15, "13": 10, "14": 15}
LENGTH_WIDTH = {
    "4": (25, 12),
    "5": (25, 14),
    "6": (25, 12),
    "7": (25, 14),
    "8": (20, 8),
    "9": (20, 8),
    "10": (20, 8),
    "11": (20, 8),
    "15": (20, 12),
    "16": (14, 8),
    "17": (12, 6),
}


def _world(name: str):
    return load_world(PAPER / f"{name}.toml")


@pytest.mark.parametrize("name", NAMES)
def test_paper_world_matches_the_printed_values(name: str) -> None:
    world = _world(name)
    start, goal, centres = PRINTED[name]
    assert world.name == name
    assert world.bounds == (0.0, 0.0, 130.0, 90.0)
    assert world.start == start
    assert world.goal == goal
    assert world.obstacle_ids == list(centres)
    for oid, o in zip(world.obstacle_ids, world.obstacles, strict=True):
        assert o.center == centres[oid]
        if isinstance(o, Circle):
            assert o.radius == RADII[oid]
        else:
            assert isinstance(o, Rectangle)
            assert o.angle == 0.0
            assert sorted(o.size, reverse=True) == list(LENGTH_WIDTH[oid])


def test_check_command_accepts_all_five(capsys: pytest.CaptureFixture[str]) -> None:
    files = [str(PAPER / f"{name}.toml") for name in NAMES]
    assert main(["world", "check", *files]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out[:5]] == ["OK"] * 5
    assert out[-1] == "5 of 5 files OK"


def _crossed(name: str) -> list[str]:
    world = _world(name)
    line = LineString([world.start, world.goal])
    return [
        oid for oid, s in zip(world.obstacle_ids, world.shapes, strict=True) if line.intersects(s)
    ]


def test_rectangles2_straight_line_is_blocked() -> None:
    # Obstacles 8 and 10 stand upright across y = 55.
    assert _crossed("rectangles-2") == ["8", "10"]


def test_rectangles1_straight_line_crosses_only_obstacle_4() -> None:
    # The text: DE's (near straight) path "is located in obstacle 4".
    assert _crossed("rectangles-1") == ["4"]


def test_ring_orientation_of_rectangle_maps() -> None:
    for name, upright, flat in (
        ("rectangles-1", {"4", "6"}, {"5", "7"}),
        ("rectangles-2", {"8", "10"}, {"9", "11"}),
    ):
        world = _world(name)
        for oid, o in zip(world.obstacle_ids, world.obstacles, strict=True):
            along_y = o.size[1] > o.size[0]
            assert along_y == (oid in upright), (name, oid)
            assert (not along_y) == (oid in flat), (name, oid)


def test_readme_covers_each_map() -> None:
    text = (PAPER / "README.md").read_text(encoding="utf-8")
    for name, table in zip(
        NAMES, ("Table 2", "Table 3", "Table 4", "Table 5", "Table 6"), strict=True
    ):
        assert f"{name}.toml" in text
        assert table in text


def test_check_command_on_the_whole_directory_skips_the_readme(
    capsys: pytest.CaptureFixture[str],
) -> None:
    files = sorted(str(p) for p in PAPER.iterdir())  # what `worlds/paper/*` expands to
    assert main(["world", "check", *files]) == 0
    out = capsys.readouterr().out.splitlines()
    assert f"SKIP  {PAPER / 'README.md'} (not a .toml or .json world file)" in out
    assert out[-1] == "5 of 5 files OK"


def test_check_command_with_no_world_file_is_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["world", "check", str(PAPER / "README.md")]) == 2
    assert "no .toml or .json world file given" in capsys.readouterr().out
