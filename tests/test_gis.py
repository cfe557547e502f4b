"""GIS import (io/gis.py, ``pgpp world import`` of .geojson/.json/.wkt): round trips and errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from pgpp_geo.cli import main
from pgpp_geo.errors import GeometryError, ParameterError, WorldFileError
from pgpp_geo.geometry.shapes import Polygon
from pgpp_geo.io.gis import PAD, gis_world, parse_geojson, parse_wkt, read_gis, world_from_shapely
from pgpp_geo.io.worldfile import load_world

WORLD = Path(__file__).resolve().parents[1] / "worlds" / "more" / "polygons.toml"

U = [[30, 18], [50, 18], [50, 42], [30, 42], [30, 38], [46, 38], [46, 22], [30, 22]]
L_CW = [[64, 8], [64, 44], [84, 44], [84, 40], [68, 40], [68, 8]]  # clockwise, as GIS files may
WEDGE = [[14, 48], [24, 52], [16, 56]]


def closed(ring: list) -> list:
    return [*ring, ring[0]]


def feature(geometry: dict | None, **keys) -> dict:
    return {
        "type": "Feature",
        "properties": keys.pop("properties", {}),
        "geometry": geometry,
        **keys,
    }


def polygon(*rings: list) -> dict:
    return {"type": "Polygon", "coordinates": [closed(r) for r in rings]}


def collection(*features: dict) -> str:
    return json.dumps({"type": "FeatureCollection", "features": list(features)})


def imported(tmp_path: Path, name: str, text: str, *options: str) -> tuple[int, Path]:
    source = tmp_path / name
    source.write_text(text)
    out = tmp_path / "out" / "w.toml"
    return main(["world", "import", str(source), "--out", str(out), *options]), out


def test_geojson_round_trips_to_a_world_of_the_same_polygons(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Polygon, MultiPolygon and GeometryCollection features, one giving the bounds."""
    text = collection(
        feature(polygon(U), id="u-trap"),
        feature(polygon([[0, 0], [100, 0], [100, 60], [0, 60]]), properties={"name": "area"}),
        feature(
            {"type": "MultiPolygon", "coordinates": [[closed(L_CW)], [closed(WEDGE)]]},
            properties={"name": "walls"},
        ),
        feature(
            {"type": "GeometryCollection", "geometries": [polygon([[90, 2], [95, 2], [92, 6]])]}
        ),
    )
    code, out = imported(
        tmp_path,
        "in.geojson",
        text,
        "--bounds-feature",
        "area",
        "--start",
        "8,30",
        "--goal",
        "92,30",
    )
    assert code == 0, capsys.readouterr().err
    assert "wrote" in capsys.readouterr().out
    world = load_world(out)
    assert world.bounds == (0, 0, 100, 60) and (world.start, world.goal) == ((8, 30), (92, 30))
    assert world.obstacle_ids == ["u-trap", "walls.0", "walls.1", "3"]
    for o, ring in zip(world.obstacles, (U, L_CW, WEDGE, [[90, 2], [95, 2], [92, 6]]), strict=True):
        assert o.kind == "polygon"
        assert o.vertices == Polygon(ring).vertices  # the input's ring, counter-clockwise
        assert sorted(o.vertices) == sorted(map(tuple, ring))
    # The shipped world's obstacles, written as GeoJSON, come back as they are.
    shipped = load_world(WORLD)
    features = [feature(polygon([list(v) for v in o.vertices]), id=o.id) for o in shipped.obstacles]
    again = parse_geojson(collection(*features))
    assert (
        gis_world(
            again, bounds=shipped.bounds, start=shipped.start, goal=shipped.goal, name=shipped.name
        )
        == shipped
    )


def test_wkt_round_trips_to_a_world_of_the_same_polygons(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shipped = load_world(WORLD)
    shapes = [o.to_shapely() for o in shipped.obstacles]
    text = shapely.GeometryCollection([shapes[0], shapely.MultiPolygon(shapes[1:])]).wkt
    code, out = imported(
        tmp_path, "in.wkt", text, "--bounds", "0,0,100,60", "--start", "8,30", "--goal", "92,30"
    )
    assert code == 0, capsys.readouterr().err
    world = load_world(out)
    assert world.obstacles == tuple(Polygon(o.vertices) for o in shipped.obstacles)
    assert (world.bounds, world.start, world.goal) == (shipped.bounds, shipped.start, shipped.goal)
    assert world.name == "in"


def test_a_feature_or_a_bare_geometry_is_a_document_and_z_is_dropped() -> None:
    ring = [[0, 0, 5], [2, 0, 5], [2, 1, 5]]
    for doc in (feature(polygon(ring), id=7), polygon(ring)):
        (found,) = parse_geojson(json.dumps(doc)).found
        assert found.polygon.vertices == ((0, 0), (2, 0), (2, 1))
    assert parse_geojson(json.dumps(feature(polygon(ring), id=7))).polygons[0].id == "7"
    assert parse_geojson(json.dumps(polygon(ring))).polygons[0].id is None


def test_default_bounds_are_the_padded_box_and_the_ends_its_corners() -> None:
    world = gis_world(parse_wkt("MULTIPOLYGON (((10 10, 30 10, 30 20, 10 20, 10 10)))"))
    pad = PAD * 20
    assert world.bounds == (10 - pad, 10 - pad, 30 + pad, 20 + pad)
    assert (world.start, world.goal) == ((10 - pad, 10 - pad), (30 + pad, 20 + pad))
    # Given ends widen the box they are in.
    world = gis_world(
        parse_wkt("POLYGON ((10 10, 30 10, 30 20, 10 20, 10 10))"), start=(0, 15), goal=(40, 15)
    )
    assert world.bounds == (-2, 8, 42, 22)


def test_world_from_shapely() -> None:
    cup = shapely.Polygon(U)
    parts = shapely.MultiPolygon([shapely.Polygon(L_CW), shapely.Polygon(WEDGE)])
    world = world_from_shapely([cup, parts], (0, 0, 100, 60), (8, 30), (92, 30), ids=["u", "w"])
    assert world.obstacle_ids == ["u", "w.0", "w.1"]
    assert world.obstacles[1].vertices == Polygon(L_CW).vertices
    assert world_from_shapely(cup).obstacle_ids == ["0"]
    cases = [
        ([cup, shapely.LineString([(0, 0), (1, 1)])], "geoms[1]: a LINESTRING: only polygons"),
        ([shapely.box(0, 0, 4, 4) - shapely.box(1, 1, 2, 2)], "geoms[0]: a polygon with 1 hole"),
        (
            [shapely.GeometryCollection([cup, shapely.Polygon([(0, 0), (2, 2), (2, 0), (0, 2)])])],
            "geoms[0].geometries[1].vertices: the ring crosses or touches itself",
        ),
        ([shapely.Polygon()], "geoms[0]: an empty Polygon"),
        (["POLYGON ((0 0, 1 0, 1 1, 0 0))"], "geoms[0]: must be a shapely geometry"),
    ]
    for geoms, says in cases:
        with pytest.raises(GeometryError) as info:
            world_from_shapely(geoms)
        assert str(info.value).startswith(says), str(info.value)
    with pytest.raises(
        GeometryError,
        match=r"^start: \[48, 30\] lies inside or on the edge of the "
        r'polygon "0" \(at geoms\[0\].vertices\)',
    ):
        world_from_shapely(cup, start=(48, 30))
    with pytest.raises(GeometryError, match="ids: 1 ids for 2 geometries"):
        world_from_shapely([cup, cup], ids=["a"])


BAD_GEOJSON = [
    ('{"type": "FeatureCollection", "features": [', "", "JSON syntax: Expecting value"),
    ("[1, 2]", "", "a GeoJSON document must be an object, got an array of 2 items"),
    ("{}", "type", "missing (a FeatureCollection, a Feature or a geometry)"),
    ('{"type": "FeatureCollection"}', "features", "must be an array of features, got null"),
    ('{"type": "FeatureCollection", "features": [1]}', "features[0]", 'must be a "Feature"'),
    (
        collection(feature(None, id="x")),
        "features[0].geometry",
        'null: a feature without geometry (feature "x")',
    ),
    (collection({"type": "Feature"}), "features[0].geometry", "missing (null for none)"),
    (
        collection(feature({"type": "LineString", "coordinates": [[0, 0], [1, 1]]}, id="road")),
        "features[0].geometry.type",
        'a LineString (feature "road"): only polygons are obstacles',
    ),
    (
        collection(feature({"type": "Point", "coordinates": [0, 0]})),
        "features[0].geometry.type",
        "a Point",
    ),
    (
        collection(feature({"type": "Polygonn", "coordinates": []})),
        "features[0].geometry.type",
        'must be a GeoJSON geometry type, got "Polygonn" (a string)',
    ),
    (
        collection(
            feature(polygon([[0, 0], [4, 0], [4, 4], [0, 4]], [[1, 1], [2, 1], [2, 2]]), id="lake")
        ),
        "features[0].geometry.coordinates",
        'a polygon with 1 hole (interior rings) (feature "lake")',
    ),
    (
        collection(feature(polygon([[0, 0], [2, 2], [2, 0], [0, 2]]), id="bow")),
        "features[0].geometry.coordinates[0]",
        'the ring crosses or touches itself near [1 1] (feature "bow")',
    ),
    (
        collection(feature({"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 1]]]})),
        "features[0].geometry.coordinates",
        "not a valid polygon: Points of LinearRing do not form a closed",
    ),
    (
        collection(
            feature(
                {
                    "type": "MultiPolygon",
                    "coordinates": [[closed(WEDGE)], [[[0, 0], [1, 0], [0, "1"], [0, 0]]]],
                }
            )
        ),
        "features[0].geometry.coordinates[1][0][2]",
        'must be numbers, got "1" (a string)',
    ),
    (
        collection(
            feature({"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [0, 1e400], [0, 0]]]})
        ),
        "features[0].geometry.coordinates[0][2]",
        "must be finite numbers, got inf",
    ),
    (
        collection(
            feature({"type": "Polygon", "coordinates": [[[0, 0], [1, 0, 2, 3], [0, 1], [0, 0]]]})
        ),
        "features[0].geometry.coordinates[0][1]",
        "must be a position [x, y] (or [x, y, z]), got an array of 4",
    ),
    (
        collection(feature(polygon([[0, 0], [1, 0], [2, 0]]))),
        "features[0].geometry.coordinates[0]",
        "the ring encloses no area",
    ),
    (
        collection(feature({"type": "Polygon"})),
        "features[0].geometry.coordinates",
        "missing (required for a Polygon)",
    ),
    (
        collection(feature({"type": "Polygon", "coordinates": []})),
        "features[0].geometry.coordinates",
        "an empty polygon",
    ),
    (
        collection(feature(polygon(WEDGE), id=[1])),
        "features[0].id",
        "must be a string or a number, got an array",
    ),
    (
        collection(feature(polygon(WEDGE), properties={"name": " "})),
        "features[0].properties.name",
        "must not be empty",
    ),
    ('{"type": "Polygon", "type": "Polygon"}', "type", "duplicate key"),
    (
        collection(feature(polygon(WEDGE), id="a"), feature(polygon(U), id="a")),
        "features[1].geometry.coordinates[0]",
        'the id "a" is already the id of the polygon at features[0]',
    ),
]


@pytest.mark.parametrize(("text", "key", "says"), BAD_GEOJSON)
def test_bad_geojson_is_an_error_naming_the_file_and_the_key(
    tmp_path: Path, text: str, key: str, says: str
) -> None:
    source = tmp_path / "bad.geojson"
    source.write_text(text)
    with pytest.raises(WorldFileError) as info:
        gis_world(read_gis(source))
    assert info.value.file == str(source)
    assert info.value.key == key and info.value.message.startswith(says), info.value


BAD_WKT = [
    ("", "", "not WKT: Expected word but encountered end of stream"),
    (
        "POLYGON ((0 0, 1 0, 1 1, 0 0)) POLYGON ((0 0, 1 0, 1 1, 0 0))",
        "",
        "not WKT: Unexpected text",
    ),
    (
        "POLYGON ((0 0, 1 0, 1 1))",
        "",
        "not WKT: Points of LinearRing do not form a closed linestring",
    ),
    ("LINESTRING (0 0, 1 1)", "", "a LINESTRING: only polygons are obstacles"),
    (
        "GEOMETRYCOLLECTION (POLYGON ((0 0, 1 0, 1 1, 0 0)), POINT (1 1))",
        "geometries[1]",
        "a POINT",
    ),
    (
        "MULTIPOLYGON (((0 0, 1 0, 1 1, 0 0)), ((4 4, 6 6, 6 4, 4 6, 4 4)))",
        "polygons[1].vertices",
        "the ring crosses or touches itself near [5 5]",
    ),
    ("POLYGON ((0 0, 4 0, 4 4, 0 0), (1 0.5, 2 0.5, 2 1, 1 0.5))", "", "a polygon with 1 hole"),
    (
        "POLYGON ((0 0, nan 0, 1 1, 0 0))",
        "vertices[1]",
        "must be two finite numbers, got (nan, 0.0)",
    ),
    ("POLYGON EMPTY", "", "an empty Polygon: it has no ring"),
    (
        "POLYGON ((0 0, 1e160 0, 1 1, 0 0))",
        "vertices",
        "the vertex [1e+160, 0]: 1e+160 is outside the supported range",
    ),
]


@pytest.mark.parametrize(("text", "key", "says"), BAD_WKT)
def test_bad_wkt_is_an_error_naming_the_file_and_the_geometry(
    tmp_path: Path, text: str, key: str, says: str
) -> None:
    source = tmp_path / "bad.wkt"
    source.write_text(text)
    with pytest.raises(WorldFileError) as info:
        gis_world(read_gis(source), bounds=(0, 0, 10, 10), start=(5, 9), goal=(9, 9))
    assert info.value.file == str(source)
    assert info.value.key == key and info.value.message.startswith(says), info.value


def test_bad_options_are_errors_naming_the_option(tmp_path: Path) -> None:
    found = parse_geojson(collection(feature(polygon(U), id="u"), feature(polygon(WEDGE), id="w")))
    cases = [
        ({"start": (48, 30)}, '--start: [48, 30] lies inside or on the edge of the polygon "u"'),
        ({"bounds": (0, 0, 100, 60), "goal": (500, 30)}, "--goal: [500, 30] is outside the bounds"),
        (
            {"bounds": (30, 18, 50, 42)},
            "--start: the default, the bounds' corner [30, 18], lies inside",
        ),
        ({"bounds": (5, 0, 1, 1)}, "--bounds: need xmin < xmax and ymin < ymax, got [5, 0, 1, 1]"),
        ({"bounds": (0, 0, 1e9, 1e-9)}, "--bounds: the shorter side"),
        ({"bounds": (0, 0, math.nan, 1)}, "--bounds: must be 4 finite numbers"),
    ]
    for options, says in cases:
        with pytest.raises(ParameterError) as info:
            gis_world(found, **options)
        assert str(info.value).startswith(says), str(info.value)
    with pytest.raises(ParameterError, match="--bounds: there is no polygon"):
        gis_world(parse_wkt("GEOMETRYCOLLECTION EMPTY"))
    text = collection(feature(polygon(U), id="u"), feature(polygon(WEDGE), id="u"))
    with pytest.raises(ParameterError, match=r'--bounds-feature: 2 features are named "u"'):
        parse_geojson(text, bounds_feature="u")
    with pytest.raises(ParameterError, match='--bounds-feature: no feature is named "v"'):
        parse_geojson(text, bounds_feature="v")
    area = parse_geojson(text.replace('"id": "u"}', '"id": "area"}', 1), bounds_feature="u")
    with pytest.raises(ParameterError, match="--bounds: the bounds feature gives them already"):
        gis_world(area, bounds=(0, 0, 1, 1))
    (tmp_path / "x.wkt").write_text("POLYGON ((0 0, 1 0, 1 1, 0 0))")
    with pytest.raises(ParameterError, match="--bounds-feature: a WKT file has no feature names"):
        read_gis(tmp_path / "x.wkt", bounds_feature="a")
    (tmp_path / "d.geojson").mkdir()
    with pytest.raises(WorldFileError, match="is a directory, not a GeoJSON file"):
        read_gis(tmp_path / "d.geojson")
    with pytest.raises(
        WorldFileError, match=r"not a GIS file: expected a suffix \.geojson, \.json, \.wkt"
    ):
        read_gis(tmp_path / "x.shp")


def test_world_import_refuses_options_of_the_other_kind_of_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = collection(feature(polygon(U), id="u"))
    for options, says in (
        (["--scen", "x.scen"], "--scen: not for a GIS file"),
        (["--problem", "2"], "--problem: not for a GIS file"),
        (["--start", "1,x"], "--start: expected X,Y (2 finite numbers), got '1,x'"),
        (["--start", "48,30"], '--start: [48, 30] lies inside or on the edge of the polygon "u"'),
    ):
        assert imported(tmp_path, "in.json", text, *options)[0] == 2
        assert says in capsys.readouterr().err
    assert main(["world", "import", str(tmp_path / "in.json"), "--out", str(tmp_path / "o")]) == 2
    assert "a GIS file becomes one .toml or .json" in capsys.readouterr().err
    (tmp_path / "m.map").write_text("type octile\nheight 1\nwidth 2\nmap\n..\n")
    argv = ["world", "import", str(tmp_path / "m.map"), "--out", str(tmp_path / "m.toml")]
    assert main([*argv, "--start", "0,0", "--goal", "1,0", "--bounds", "0,0,1,1"]) == 2
    assert "--bounds: not for a .map file" in capsys.readouterr().err
    assert main([*argv, "--start", "0,0", "--goal", "1.5,0"]) == 2
    assert "--goal: expected COL,ROW (two ints >= 0), got '1.5,0'" in capsys.readouterr().err
    assert main([*argv, "--start", "0,0", "--goal", "1,0"]) == 0
    assert not (tmp_path / "out").exists() and not (tmp_path / "o").exists()


@st.composite
def star_rings(draw: st.DrawFn) -> list[list[float]]:
    """A simple ring: a star about a centre, its radii random, either way round."""
    n = draw(st.integers(3, 24))
    radii = draw(st.lists(st.floats(0.5, 10), min_size=n, max_size=n))
    cx, cy = draw(st.floats(-1e3, 1e3)), draw(st.floats(-1e3, 1e3))
    ring = [
        [cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n)]
        for k, r in enumerate(radii)
    ]
    return ring[::-1] if draw(st.booleans()) else ring


@settings(max_examples=60, deadline=None)
@given(
    rings=st.lists(star_rings(), min_size=1, max_size=4), fmt=st.sampled_from(["geojson", "wkt"])
)
def test_any_simple_polygons_round_trip(rings: list, fmt: str) -> None:
    if fmt == "wkt":
        # Written with repr: shapely's writer keeps 16 digits, which do not always read back.
        found = parse_wkt(
            "GEOMETRYCOLLECTION ("
            + ", ".join(
                "POLYGON ((" + ", ".join(f"{x!r} {y!r}" for x, y in closed(r)) + "))" for r in rings
            )
            + ")"
        )
    else:
        found = parse_geojson(collection(*(feature(polygon(r)) for r in rings)))
    world = gis_world(found, start=(-2e3, -2e3), goal=(2e3, 2e3))
    for o, ring in zip(world.obstacles, rings, strict=True):
        assert o.vertices == Polygon(ring).vertices
        assert sorted(o.vertices) == sorted(map(tuple, ring))
