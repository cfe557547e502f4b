"""World files: the schema, one precise error per broken file, exact save/load round trips."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pgpp_geo.cli import main
from pgpp_geo.errors import GeometryError, WorldFileError
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle
from pgpp_geo.geometry.world import World, obstacle_range_problem
from pgpp_geo.io.worldfile import dumps_world, load_world, loads_world, save_world

BROKEN = Path(__file__).parent / "broken_worlds"

EXAMPLE = """\
name = "circles-1"
bounds = [0, 0, 130, 90]          # xmin, ymin, xmax, ymax
start = [7, 7]
goal = [110, 71]                  # the light source

[[obstacles]]
type = "circle"
center = [40, 40]
radius = 15

[[obstacles]]
type = "rectangle"
center = [36, 48]
size = [12, 25]                   # extent along x, along y
angle = 0                         # degrees counter-clockwise about the centre; optional
"""

# file -> (key path, what the message must say after "<file>: <key>: ").
BROKEN_EXPECTED = {
    "bool_radius.toml": ("obstacles[0].radius", "must be a number, got true (a boolean)"),
    "duplicate_id.toml": ("obstacles[2].id", 'duplicate id "2" (obstacles[1] has the same id)'),
    "duplicate_key.json": ("start", "duplicate key"),
    "empty_bounds.toml": ("bounds", "empty along y: ymin = ymax = 5"),
    "goal_on_obstacle_edge.toml": (
        "goal",
        '[110, 71] lies inside or on the edge of obstacle "wall" (obstacles[0], a rectangle)',
    ),
    "id_same_as_index.toml": (
        "obstacles[1].id",
        'duplicate id "0" (obstacles[0] is named so by its index)',
    ),
    "infinite_center.toml": ("obstacles[0].center[0]", "must be a finite number, got inf"),
    "inverted_bounds.toml": ("bounds", "inverted along x: xmin 130 > xmax 0"),
    "json_syntax_error.json": ("", "JSON syntax: Expecting property name"),
    "missing_goal.toml": ("goal", "missing (required)"),
    "missing_radius.toml": ("obstacles[0].radius", "missing (required for a circle)"),
    "missing_type.toml": (
        "obstacles[0].type",
        'missing (expected "circle", "rectangle" or "polygon")',
    ),
    "nan_radius.json": ("obstacles[0].radius", "must be a finite number, got nan"),
    "negative_radius.toml": ("obstacles[1].radius", "must be > 0, got -3"),
    "not_utf8.toml": ("", "not UTF-8 text (byte 0xe9 at offset 11)"),
    "numeric_id.toml": ("obstacles[0].id", "must be a string, got 3"),
    "obstacles_single_table.toml": (
        "obstacles",
        "must be an array of tables ([[obstacles]]), got a table",
    ),
    "short_bounds.toml": (
        "bounds",
        "must be an array of 4 numbers [xmin, ymin, xmax, ymax], got 3 items",
    ),
    "size_on_circle.toml": ("obstacles[0].size", "unknown key for a circle"),
    "start_in_obstacle.toml": (
        "start",
        '[40, 40] lies inside or on the edge of obstacle "1" (obstacles[0], a circle)',
    ),
    "start_outside_bounds.toml": (
        "start",
        "must lie inside bounds [0, 0, 130, 90], got [140, 7]",
    ),
    "string_coordinate.toml": ("start[0]", 'must be a number, got "7" (a string)'),
    "syntax_error.toml": ("", "TOML syntax: Unclosed array"),
    "unknown_key.toml": ("boundz", "unknown key; did you mean 'bounds'?"),
    "unknown_obstacle_key.toml": (
        "obstacles[0].radious",
        "unknown key for a circle; did you mean 'radius'?",
    ),
    "unknown_type.toml": ("obstacles[0].type", 'unknown obstacle type "hexagon"'),
    "zero_size.toml": ("obstacles[0].size[1]", "must be > 0, got 0"),
}

# Syntax and encoding errors carry the line the parser stopped at.
BROKEN_LINES = {"syntax_error.toml": 4, "json_syntax_error.json": 5, "not_utf8.toml": 1}


def test_example_shape_loads_exactly() -> None:
    world = loads_world(EXAMPLE)
    assert world.name == "circles-1"
    assert world.bounds == (0.0, 0.0, 130.0, 90.0)
    assert world.start == (7.0, 7.0)
    assert world.goal == (110.0, 71.0)
    assert world.obstacles == (
        Circle((40.0, 40.0), 15.0),
        Rectangle((36.0, 48.0), (12.0, 25.0), 0.0),
    )
    assert world.obstacle_ids == ["0", "1"]


def test_json_with_same_schema(tmp_path: Path) -> None:
    toml_world = loads_world(EXAMPLE)
    doc = {
        "name": "circles-1",
        "bounds": [0, 0, 130, 90],
        "start": [7, 7],
        "goal": [110, 71],
        "obstacles": [
            {"type": "circle", "center": [40, 40], "radius": 15},
            {"type": "rectangle", "center": [36, 48], "size": [12, 25], "angle": 0},
        ],
    }
    path = tmp_path / "example.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert load_world(path) == toml_world


def test_name_defaults_to_file_stem_and_angle_to_zero(tmp_path: Path) -> None:
    path = tmp_path / "my-map.toml"
    text = EXAMPLE.replace('name = "circles-1"\n', "").replace("angle = 0", "")
    path.write_text(text, encoding="utf-8")
    world = load_world(path)
    assert world.name == "my-map"
    assert world.obstacles[1].angle == 0.0


def test_no_obstacles_is_a_valid_world() -> None:
    world = loads_world("bounds = [0, 0, 10, 10]\nstart = [0, 0]\ngoal = [10, 10]\n")
    assert world.obstacles == ()


@pytest.mark.parametrize("name", sorted(BROKEN_EXPECTED))
def test_broken_world_gives_its_precise_error(name: str) -> None:
    key, problem = BROKEN_EXPECTED[name]
    path = BROKEN / name
    with pytest.raises(WorldFileError) as info:
        load_world(path)
    exc = info.value
    assert exc.file == str(path)
    assert exc.key == key
    assert exc.line == BROKEN_LINES.get(name)
    where = str(path) if exc.line is None else f"{path}:{exc.line}"
    prefix = f"{where}: {key}: " if key else f"{where}: "
    assert str(exc).startswith(prefix + problem)


def test_every_broken_file_has_an_expectation() -> None:
    assert sorted(p.name for p in BROKEN.iterdir()) == sorted(BROKEN_EXPECTED)


def test_free_endpoint_check_can_be_switched_off() -> None:
    world = load_world(BROKEN / "start_in_obstacle.toml", require_free_endpoints=False)
    assert world.obstacles_containing(world.start) == ["1"]
    edge = load_world(BROKEN / "goal_on_obstacle_edge.toml", require_free_endpoints=False)
    assert edge.obstacles_containing(edge.goal) == ["wall"]


def test_missing_file_and_directory(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(WorldFileError, match=r"nope\.toml: no such file$"):
        load_world(missing)
    with pytest.raises(WorldFileError, match="is a directory"):
        load_world(tmp_path)


def test_loads_world_names_its_source() -> None:
    with pytest.raises(WorldFileError) as info:
        loads_world("bounds = [0, 0, 1, 1]\nstart = [0, 0]\ngoal = [2, 0]", source="inline")
    assert str(info.value) == "inline: goal: must lie inside bounds [0, 0, 1, 1], got [2, 0]"


HEAD = "bounds = [0, 0, 1, 1]\nstart = [0, 0]\ngoal = [1, 1]\n"


@pytest.mark.parametrize(
    ("text", "fmt", "message"),
    [
        (HEAD + "name = 1979-05-27\n", "toml", "name: must be a string, got datetime.date"),
        (HEAD + "obstacles = [1]\n", "toml", "obstacles[0]: must be a table, got 1"),
        (HEAD + "[[obstacles]]\ntype = 3\n", "toml", "obstacles[0].type: must be a string"),
        (HEAD + "[[obstacles]]\ntype = 'Circle'\n", "toml", "did you mean 'circle'?"),
        (
            HEAD + "[[obstacles]]\ntype = 'circle'\nid = ' '\ncenter = [0.5, 0.5]\nradius = 0.1",
            "toml",
            "obstacles[0].id: must be a non-empty string",
        ),
        (
            '{"bounds": [0, 0, 1, ' + "9" * 400 + '], "start": [0, 0], "goal": [1, 1]}',
            "json",
            "bounds[3]: must be a finite number, got an integer of 400 digits",
        ),
        ('{"bounds": [0, 0, 1, ' + "9" * 5000 + "]}", "json", "cannot parse: Exceeds the limit"),
        ('{"obstacles": [{"type": "circle", "type": "circle"}]}', "json", "type: duplicate key"),
        (
            HEAD + "[[obstacles]]\ntype = 'circle'\nid = '1'\ncenter = [0.2, 0.2]\nradius = 0.1\n"
            "[[obstacles]]\ntype = 'circle'\ncenter = [0.6, 0.6]\nradius = 0.1\n",
            "toml",
            'w: obstacles[1]: has no id, and its index name "1" is already the id of obstacles[0]',
        ),
        ("a = 1\na = 2", "toml", "w:2: TOML syntax: Cannot overwrite a value (at end of document)"),
    ],
)
def test_inline_problems(text: str, fmt: str, message: str) -> None:
    with pytest.raises(WorldFileError) as info:
        loads_world(text, source="w", fmt=fmt)
    assert str(info.value).startswith("w")
    assert message in str(info.value)


POLYGON_HEAD = (
    "bounds = [0, 0, 10, 10]\nstart = [1, 1]\ngoal = [9, 9]\n[[obstacles]]\ntype = 'polygon'\n"
)


@pytest.mark.parametrize(
    ("vertices", "key", "message"),
    [
        ("[[2, 2], [4, 4], [4, 2], [2, 4]]", "vertices", "the ring crosses or touches itself"),
        ("[[2, 2], [4, 2]]", "vertices", "must be an array of at least 3 [x, y] vertices, got 2"),
        ("[[2, 2], [4, 2], [4, 2], [2, 2]]", "vertices", "a polygon needs at least 3 distinct"),
        ("[[2, 2], [3, 2], [4, 2]]", "vertices", "the ring encloses no area (its vertices are"),
        ("[[2, 2], [4, 2], ['a', 3]]", "vertices[2][0]", 'must be a number, got "a" (a string)'),
        ("[[2, 2], [4, 2], [3, nan]]", "vertices[2][1]", "must be a finite number, got nan"),
        ("[[2, 2], [2, 2.000000000001], [2.000000000001, 2]]", "vertices", "the polygon's extent"),
        # The file's index of the vertex, though the shape dropped a repeat and reversed the
        # ring (clockwise in the file): a shape's index named a vertex that was not out.
        ("[[3, 1e160], [4, 2], [2, 2]]", "vertices[0][1]", "1e+160 is outside the supported range"),
        ("[[2, 2], [2, 2], [4, 2], [3, 1e160]]", "vertices[3][1]", "1e+160 is outside"),
        ("[[2, 2], [2, 2], [3, 1e160], [4, 2]]", "vertices[2][1]", "1e+160 is outside"),
        # Found by test_fuzz: the orientation's products overflowed ("internal error").
        ("[[-1e308, 2], [5, 2], [5, 4], [3, 4]]", "vertices[0][0]", "-1e+308 is outside"),
        ("[[0, 0], [0, 1.7e308], [1.7e308, 0]]", "vertices[2][0]", "1.7e+308 is outside"),
    ],
)  # fmt: skip
def test_polygon_problems_name_the_vertex_of_the_file(
    vertices: str, key: str, message: str
) -> None:
    with pytest.raises(WorldFileError) as info:
        loads_world(POLYGON_HEAD + f"vertices = {vertices}\n", source="p.toml")
    assert info.value.key == f"obstacles[0].{key}"
    assert info.value.message.startswith(message), info.value.message


def test_unknown_format_is_a_programming_error() -> None:
    with pytest.raises(ValueError, match="fmt: expected 'toml' or 'json', got 'yaml'"):
        loads_world(HEAD, fmt="yaml")
    with pytest.raises(ValueError, match="got 'yaml'"):
        dumps_world(loads_world(HEAD), fmt="yaml")


def test_top_level_json_array_is_rejected() -> None:
    with pytest.raises(WorldFileError, match="the document must be a table of keys"):
        loads_world("[1, 2]", fmt="json")


def test_integral_values_are_written_as_integers() -> None:
    text = dumps_world(loads_world(EXAMPLE))
    assert "radius = 15\n" in text
    assert "size = [12, 25]\n" in text
    assert "id =" not in text


def test_check_command_reports_one_error_per_broken_file(
    capsys: pytest.CaptureFixture[str],
) -> None:
    files = sorted(str(p) for p in BROKEN.iterdir())
    assert main(["world", "check", *files]) == 1
    lines = capsys.readouterr().out.splitlines()
    fails = [line for line in lines if line.startswith("FAIL  ")]
    assert len(fails) == len(files)
    for line, path in zip(fails, files, strict=True):
        key, problem = BROKEN_EXPECTED[Path(path).name]
        assert line.startswith(f"FAIL  {path}")
        assert f"{key}: {problem}" in line if key else problem in line
    assert lines[-1] == f"0 of {len(files)} files OK"


def test_check_command_ok_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "good.toml"
    path.write_text(EXAMPLE, encoding="utf-8")
    assert main(["world", "check", str(path)]) == 0
    assert capsys.readouterr().out == f"OK  {path} (circles-1: 2 obstacles)\n"


def test_check_command_allow_blocked_endpoints(capsys: pytest.CaptureFixture[str]) -> None:
    path = str(BROKEN / "start_in_obstacle.toml")
    assert main(["world", "check", "--allow-blocked-endpoints", path]) == 0
    assert capsys.readouterr().out.startswith(f"OK  {path}")


def test_show_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "good.toml"
    path.write_text(EXAMPLE.replace("angle = 0", "angle = 30"), encoding="utf-8")
    assert main(["world", "show", str(path)]) == 0
    out = capsys.readouterr().out
    assert "circles-1" in out
    assert f"straight  {math.hypot(103, 64):.3f}" in out
    rows = [line.split() for line in out.splitlines() if line.startswith("  ")]
    assert rows[1] == ["0", "circle", "(40,", "40)", "r", "15"]
    assert rows[2] == ["1", "rectangle", "(36,", "48)", "12", "x", "25", "30", "deg"]
    polygons = Path(__file__).resolve().parents[1] / "worlds" / "more" / "polygons.toml"
    assert main(["world", "show", str(polygons)]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("  ")]
    assert rows[1] == ["u-trap", "polygon", "(40,", "30)", "8", "vertices"]


def test_show_command_broken_file_is_an_error_not_a_traceback(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["world", "show", str(BROKEN / "negative_radius.toml")]) == 2
    err = capsys.readouterr().err
    assert "negative_radius.toml: obstacles[1].radius: must be > 0, got -3" in err


# Round trips ------------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)
positive = st.floats(min_value=1e-9, max_value=1e9, allow_nan=False, allow_infinity=False)
ids = st.one_of(st.none(), st.text(min_size=1, max_size=8).filter(str.strip))


@st.composite
def worlds(draw: st.DrawFn) -> World:
    x0, y0 = draw(finite), draw(finite)
    w, h = draw(positive), draw(positive)
    # Inside the supported numeric range (pgpp_geo.limits): the aspect, and coordinates
    # within 1e5 world sizes.
    w = max(w, 2e-8)  # the smallest world size is 1e-8
    w, h = max(w, h * 2e-6), max(h, w * 2e-6)
    x0, y0 = (max(-1e4 * max(w, h), min(1e4 * max(w, h), v)) for v in (x0, y0))
    # Keep xmax > xmin after rounding: widths tiny next to a huge xmin would vanish.
    x1, y1 = x0 + max(w, abs(x0) * 1e-9 + 1e-9), y0 + max(h, abs(y0) * 1e-9 + 1e-9)

    def inside() -> tuple[float, float]:
        tx, ty = draw(st.floats(0, 1)), draw(st.floats(0, 1))
        return (min(x1, x0 + tx * (x1 - x0)), min(y1, y0 + ty * (y1 - y0)))

    obstacles = []
    used: set[str] = set()
    for k in range(draw(st.integers(0, 5))):
        oid = draw(ids)
        name = oid if oid is not None else str(k)
        if name in used:
            continue
        used.add(name)
        kind = draw(st.sampled_from(["circle", "rectangle", "polygon"]))
        if kind == "circle":
            o = Circle((draw(finite), draw(finite)), draw(positive), id=oid)
        elif kind == "polygon":
            # A star about a centre (simple); rounding far from the origin may fold it.
            (cx, cy), r = (draw(finite), draw(finite)), draw(positive)
            n = draw(st.integers(3, 9))
            turns = [2 * math.pi * j / n for j in range(n)]
            radii = [r * draw(st.floats(0.3, 1)) for _ in turns]
            ring = [
                (cx + q * math.cos(t), cy + q * math.sin(t))
                for q, t in zip(radii, turns, strict=True)
            ]
            try:
                o = Polygon(ring[:: draw(st.sampled_from([1, -1]))], id=oid)
            except GeometryError:
                continue
        else:
            angle = draw(st.floats(-720, 720))
            size = (draw(positive), draw(positive))
            o = Rectangle((draw(finite), draw(finite)), size, angle, id=oid)
        if obstacle_range_problem(o, max(x1 - x0, y1 - y0)) is None:
            obstacles.append(o)
    # An id-less obstacle is named by its index, so a later explicit id may not reuse it.
    names = [o.id if o.id is not None else str(k) for k, o in enumerate(obstacles)]
    if len(set(names)) != len(names):
        obstacles = [o for o in obstacles if o.id is not None]
    return World(
        (x0, y0, x1, y1), inside(), inside(), tuple(obstacles), name=draw(st.text(max_size=12))
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=worlds(), fmt=st.sampled_from(["toml", "json"]))
def test_round_trip_text(world: World, fmt: str) -> None:
    back = loads_world(dumps_world(world, fmt), fmt=fmt, require_free_endpoints=False)
    assert back == world
    assert [o.id for o in back.obstacles] == [o.id for o in world.obstacles]


@settings(max_examples=20, deadline=None)
@given(world=worlds())
def test_round_trip_files(tmp_path_factory: pytest.TempPathFactory, world: World) -> None:
    folder = tmp_path_factory.mktemp("rt")
    for name in ("w.toml", "w.json"):
        save_world(world, folder / name)
        assert load_world(folder / name, require_free_endpoints=False) == world
    assert json.loads((folder / "w.json").read_text(encoding="utf-8"))["name"] == world.name


def test_round_trip_keeps_negative_zero_and_large_values() -> None:
    # The edges of the supported range (pgpp_geo.limits): world sizes near 1e100 and 1e-8.
    world = World(
        (-0.0, -4e99, 5e99, 4e99),
        (-0.0, 0.0),
        (2.0**60, 0.5),
        (Circle((2e99, -3e99), 1e91, id="large"),),
    )
    small = World(
        (-0.0, 0.0, 1e-8, 1e-8),
        (-0.0, 0.0),
        (1e-9, 5e-9),
        (Circle((5e-9, -0.0), 1.5e-17, id="tiny"),),
    )
    for fmt in ("toml", "json"):
        back = loads_world(dumps_world(world, fmt), fmt=fmt)
        assert math.copysign(1.0, back.bounds[0]) == -1.0
        assert back.goal[0] == 2.0**60
        assert back == world
        assert loads_world(dumps_world(small, fmt), fmt=fmt) == small
