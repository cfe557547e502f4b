r"""GIS geometry as worlds: GeoJSON and WKT polygons become polygon obstacles (through shapely).

GeoJSON (RFC 7946; ``.geojson`` or ``.json``): a ``FeatureCollection``, one ``Feature`` or a
bare geometry. Every ``Polygon`` and every part of a ``MultiPolygon`` (also inside a
``GeometryCollection``) is one obstacle, its exterior ring its vertices (the closing
position dropped, the order made counter-clockwise; a third number, an elevation, is
dropped). A feature's ``"id"``, else its ``properties.name``, is the obstacle's id, with
``.0``, ``.1``, ... for the parts of a feature of several polygons; an obstacle of a feature
without either is named by its index, as in a world file. One feature may instead give the
bounds (its bounding box; it is then not an obstacle).

WKT (``.wkt``): one ``POLYGON``, ``MULTIPOLYGON`` or ``GEOMETRYCOLLECTION`` of them, the
same way; WKT has no names.

A polygon with holes is an error (an obstacle is a simple polygon: a hole would be free
space inside it): split it, or fill the hole. So are every other geometry (a point, a line),
a ring that crosses or touches itself, a ring of fewer than three distinct vertices or of no
area, a coordinate that is not a finite number, and a malformed file: each names the file,
the key path of the geometry in it (``features[3].geometry.coordinates[1][0][2]`` in GeoJSON,
``geometries[1].polygons[0].vertices[2]`` in WKT) and what is wrong. See
``docs/worldfile.md``.

Examples
--------
>>> w = world_from_shapely([shapely.box(2, 2, 4, 6)], start=(0, 0), goal=(10, 10))
>>> w.bounds, w.obstacles[0].vertices
((-0.5, -0.5, 10.5, 10.5), ((4.0, 2.0), (4.0, 6.0), (2.0, 6.0), (2.0, 2.0)))
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import shapely
from shapely.errors import GEOSException
from shapely.geometry.base import BaseGeometry

from pgpp_geo.errors import GeometryError, ParameterError, WorldFileError
from pgpp_geo.geometry.shapes import Polygon
from pgpp_geo.geometry.world import World, obstacle_range_problem
from pgpp_geo.io.worldfile import no_duplicate_keys, read_text_file
from pgpp_geo.limits import bounds_problem, world_size
from pgpp_geo.text import shown

__all__ = [
    "GIS_FORMATS",
    "PAD",
    "GisPolygons",
    "Located",
    "gis_world",
    "parse_geojson",
    "parse_wkt",
    "read_gis",
    "world_from_shapely",
]

# File suffix -> format.
GIS_FORMATS = {".geojson": "geojson", ".json": "geojson", ".wkt": "wkt"}
# Bounds taken from the geometry: its bounding box grown on every side by this share of
# its longer side, so that the default start and goal (the corners) are free.
PAD = 0.05
# GeoJSON geometry types that exist but cannot be obstacles.
_OTHER_GEOJSON = ("Point", "MultiPoint", "LineString", "MultiLineString")


class _Bad(Exception):
    """One problem: the key path where it is and what is wrong (``option``: a caller's value)."""

    def __init__(self, key: str, message: str, option: bool = False) -> None:
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key
        self.message = message
        self.option = option


@dataclass(frozen=True)
class Located:
    """A polygon read, the key path of its ring in the file and the feature it is of.

    Attributes
    ----------
    polygon : Polygon
    ring : str
        Its exterior ring's key path; the ring's vertex ``k`` is at ``ring[k]``.
    feature : str or None
        The GeoJSON feature's name (its id or ``properties.name``).
    """

    polygon: Polygon
    ring: str
    feature: str | None = None


@dataclass(frozen=True)
class GisPolygons:
    """The polygons of a GIS file, in file order, before they become a world.

    Attributes
    ----------
    source : str
        The file, as named in messages.
    found : tuple
        Each polygon with where it is in the file (its ring's key path).
    area : (4,) float or None
        The bounding box of the bounds feature, when one was named.
    """

    source: str
    found: tuple[Located, ...]
    area: tuple[float, float, float, float] | None = None

    @property
    def polygons(self) -> tuple[Polygon, ...]:
        """The obstacles, in file order."""
        return tuple(f.polygon for f in self.found)


def _join(key: str, part: str) -> str:
    return f"{key}.{part}" if key else part


def _quoted(name: str) -> str:
    return f'"{shown(name)}"'


def _of(feature: str | None) -> str:
    return f" (feature {_quoted(feature)})" if feature is not None else ""


def _pair(p: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:g}" for v in p) + "]"


def _kind(value: Any) -> str:
    """A JSON value's kind for a message."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, int | float):
        return f"{value!r} (a number)"
    if isinstance(value, str):
        return f"{_quoted(value)} (a string)"
    if isinstance(value, list):
        return f"an array of {len(value)} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, dict):
        return "an object"
    return "null" if value is None else type(value).__name__


def _polygon(
    ring: list[Sequence[float]], key: str, feature: str | None, oid: str | None
) -> Located:
    """The obstacle of an exterior ring whose vertex ``k`` is at key path ``key[k]``."""
    try:
        polygon = Polygon(tuple((p[0], p[1]) for p in ring), id=oid)
    except GeometryError as exc:
        # The shape's message leads with its field: ``vertices[k]`` is the ring's vertex k.
        field, _, message = str(exc).partition(": ")
        where = key + field.removeprefix("vertices") if field.startswith("vertices") else key
        raise _Bad(where, message + _of(feature)) from None
    return Located(polygon, key, feature)


def _holes(shape: shapely.Polygon, key: str, feature: str | None) -> None:
    holes = len(shape.interiors)
    if holes:
        raise _Bad(
            key,
            f"a polygon with {holes} hole{'s' if holes != 1 else ''} (interior "
            f"rings){_of(feature)}: an obstacle is a simple polygon; split it, or fill the hole",
        )


# -- shapely geometries (WKT and Python) -----------------------------------------------------


def _from_shapely(geom: Any, key: str, out: list[tuple[shapely.Polygon, str]]) -> None:
    """Append every polygon of ``geom`` with its key path (``polygons[k]``, ``geometries[k]``)."""
    if not isinstance(geom, BaseGeometry):
        raise _Bad(key, f"must be a shapely geometry, got {shown(repr(geom))}")
    what = geom.geom_type
    if geom.is_empty and what != "GeometryCollection":
        raise _Bad(key, f"an empty {what}: it has no ring")
    if isinstance(geom, shapely.Polygon):
        _holes(geom, key, None)
        out.append((geom, key))
    elif isinstance(geom, shapely.MultiPolygon):
        for k, part in enumerate(geom.geoms):
            _from_shapely(part, _join(key, f"polygons[{k}]"), out)
    elif isinstance(geom, shapely.GeometryCollection):
        for k, member in enumerate(geom.geoms):
            _from_shapely(member, _join(key, f"geometries[{k}]"), out)
    else:
        raise _Bad(
            key,
            f"a {what.upper()}: only polygons are obstacles (a POLYGON, a MULTIPOLYGON, or "
            "a GEOMETRYCOLLECTION of them)",
        )


def _shapely_found(
    geoms: Iterable[Any], keys: Iterable[str], ids: Iterable[str | None]
) -> list[Located]:
    found = []
    for geom, key, oid in zip(geoms, keys, ids, strict=True):
        shapes: list[tuple[shapely.Polygon, str]] = []
        _from_shapely(geom, key, shapes)
        for k, (shape, where) in enumerate(shapes):
            part = oid if oid is None or len(shapes) == 1 else f"{oid}.{k}"
            ring = shapely.get_coordinates(shape.exterior).tolist()
            found.append(_polygon(ring, _join(where, "vertices"), None, part))
    return found


def parse_wkt(text: str, source: str = "<string>") -> GisPolygons:
    """The polygons of a WKT text: one POLYGON, MULTIPOLYGON or GEOMETRYCOLLECTION.

    Raises
    ------
    WorldFileError
        Naming ``source``: WKT that shapely cannot parse (its message), and every geometry
        that is not a simple polygon, with its key path (``geometries[1].polygons[0]``).
    """
    text = text.removeprefix("\ufeff")
    try:
        with warnings.catch_warnings():
            # A NaN or an overflowing number parses (with a warning); the ring check says so.
            warnings.simplefilter("ignore", RuntimeWarning)
            geom = shapely.from_wkt(text)
    except GEOSException as exc:
        raise WorldFileError(source, "", f"not WKT: {_geos_message(exc)}") from None
    try:
        return GisPolygons(source, tuple(_shapely_found([geom], [""], [None])))
    except _Bad as bad:
        raise WorldFileError(source, bad.key, bad.message) from None


def _geos_message(exc: GEOSException) -> str:
    """GEOS's reason without its exception class (``ParseException: ...``)."""
    head, sep, tail = str(exc).partition(": ")
    return tail if sep and head.endswith("Exception") else str(exc)


# -- GeoJSON --------------------------------------------------------------------------------


def _position_problem(p: Any) -> str | None:
    if not isinstance(p, list) or not 2 <= len(p) <= 3:
        return f"must be a position [x, y] (or [x, y, z]), got {_kind(p)}"
    for v in p:
        if isinstance(v, bool) or not isinstance(v, int | float):
            return f"must be numbers, got {_kind(v)}"
        try:
            finite = math.isfinite(float(v))
        except OverflowError:  # an integer of hundreds of digits
            finite = False
        if not finite:
            return f"must be finite numbers, got {shown(repr(v))}"
    return None


def _geojson_polygon(coords: Any, key: str, feature: str | None) -> tuple[list, shapely.Polygon]:
    """The exterior ring of GeoJSON Polygon ``coords`` (at ``key``), checked by shapely."""
    if not isinstance(coords, list):
        raise _Bad(key, f"must be an array of rings, got {_kind(coords)}{_of(feature)}")
    if not coords:
        raise _Bad(key, f"an empty polygon: it has no ring{_of(feature)}")
    for r, ring in enumerate(coords):
        if not isinstance(ring, list):
            raise _Bad(f"{key}[{r}]", f"must be an array of positions, got {_kind(ring)}")
        for k, p in enumerate(ring):
            problem = _position_problem(p)
            if problem:
                raise _Bad(f"{key}[{r}][{k}]", problem + _of(feature))
    try:
        shape = shapely.from_geojson(json.dumps({"type": "Polygon", "coordinates": coords}))
    except GEOSException as exc:  # a ring not closed, or of fewer than four positions
        raise _Bad(key, f"not a valid polygon: {_geos_message(exc)}{_of(feature)}") from None
    _holes(shape, key, feature)
    return coords[0], shape


def _geojson_geometry(
    geom: Any, key: str, feature: str | None, out: list[tuple[list, str]]
) -> None:
    """Append the exterior ring of every polygon of GeoJSON geometry ``geom`` with its key."""
    if geom is None:
        raise _Bad(key, f"null: a feature without geometry{_of(feature)}")
    if not isinstance(geom, dict):
        raise _Bad(key, f"must be a GeoJSON geometry (an object), got {_kind(geom)}")
    kind = geom.get("type")
    if kind == "GeometryCollection":
        members = geom.get("geometries")
        if not isinstance(members, list):
            raise _Bad(_join(key, "geometries"), f"must be an array, got {_kind(members)}")
        for k, member in enumerate(members):
            _geojson_geometry(member, _join(key, f"geometries[{k}]"), feature, out)
        return
    if kind in ("Polygon", "MultiPolygon") and "coordinates" not in geom:
        raise _Bad(_join(key, "coordinates"), f"missing (required for a {kind}){_of(feature)}")
    coords = geom.get("coordinates")
    where = _join(key, "coordinates")
    if kind == "Polygon":
        ring, _ = _geojson_polygon(coords, where, feature)
        out.append((ring, f"{where}[0]"))
    elif kind == "MultiPolygon":
        if not isinstance(coords, list):
            raise _Bad(where, f"must be an array of polygons, got {_kind(coords)}{_of(feature)}")
        for k, part in enumerate(coords):
            ring, _ = _geojson_polygon(part, f"{where}[{k}]", feature)
            out.append((ring, f"{where}[{k}][0]"))
    elif kind in _OTHER_GEOJSON:
        raise _Bad(
            _join(key, "type"),
            f"a {kind}{_of(feature)}: only polygons are obstacles (a Polygon, a MultiPolygon, "
            "or a GeometryCollection of them)",
        )
    else:
        raise _Bad(
            _join(key, "type"),
            f"must be a GeoJSON geometry type, got {_kind(kind)}{_of(feature)}",
        )


def _feature_name(feature: dict, key: str) -> str | None:
    """A feature's ``id``, else its ``properties.name``, as text (None without either)."""
    properties = feature.get("properties")
    for value, where in (
        (feature.get("id"), "id"),
        (properties.get("name") if isinstance(properties, dict) else None, "properties.name"),
    ):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, str | int | float):
            raise _Bad(_join(key, where), f"must be a string or a number, got {_kind(value)}")
        text = value if isinstance(value, str) else json.dumps(value)
        if not text.strip():
            raise _Bad(_join(key, where), "must not be empty")
        return text
    return None


def _features(doc: Any) -> list[tuple[Any, str, str | None]]:
    """``(geometry, key path, name)`` of every feature (a bare geometry: one, unnamed)."""
    if not isinstance(doc, dict):
        raise _Bad("", f"a GeoJSON document must be an object, got {_kind(doc)}")
    if "type" not in doc:
        raise _Bad("type", "missing (a FeatureCollection, a Feature or a geometry)")
    kind = doc["type"]
    if kind == "FeatureCollection":
        items = doc.get("features")
        if not isinstance(items, list):
            raise _Bad("features", f"must be an array of features, got {_kind(items)}")
        pairs = [(f, f"features[{k}]") for k, f in enumerate(items)]
    elif kind == "Feature":
        pairs = [(doc, "")]
    else:
        return [(doc, "", None)]
    out = []
    for feature, key in pairs:
        if not isinstance(feature, dict) or feature.get("type") != "Feature":
            got = _kind(feature.get("type") if isinstance(feature, dict) else feature)
            raise _Bad(_join(key, "type") if isinstance(feature, dict) else key,
                       f'must be a "Feature", got {got}')  # fmt: skip
        if "geometry" not in feature:
            raise _Bad(_join(key, "geometry"), "missing (null for none)")
        out.append((feature["geometry"], _join(key, "geometry"), _feature_name(feature, key)))
    return out


def _area(named: list[tuple[Any, str, str | None]], name: str) -> tuple[float, float, float, float]:
    """The bounding box of the one feature named ``name``."""
    if not named:
        raise _Bad("bounds-feature", f"no feature is named {_quoted(name)}", option=True)
    if len(named) > 1:
        raise _Bad("bounds-feature", f"{len(named)} features are named {_quoted(name)} "
                   f"({', '.join(k for _, k, _ in named)}): name one", option=True)  # fmt: skip
    geom, key, _ = named[0]
    if not isinstance(geom, dict):
        raise _Bad(key, f"the bounds feature needs a geometry, got {_kind(geom)}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            shape = shapely.from_geojson(json.dumps(geom))
    except (GEOSException, ValueError) as exc:  # ValueError: NaN has no JSON form
        raise _Bad(key, f"not a valid GeoJSON geometry: {exc}") from None
    box = tuple(float(v) for v in shape.bounds)
    if shape.is_empty or not all(math.isfinite(v) for v in box):
        raise _Bad(key, "the bounds feature's geometry has no finite bounding box")
    return box  # type: ignore[return-value]


def parse_geojson(
    text: str, source: str = "<string>", bounds_feature: str | None = None
) -> GisPolygons:
    """The polygons of a GeoJSON text (a FeatureCollection, a Feature or a geometry).

    Parameters
    ----------
    text : str
    source : str
        The file as named in messages.
    bounds_feature : str, optional
        The id (or ``properties.name``) of the feature whose bounding box is the bounds;
        that feature is not an obstacle.

    Raises
    ------
    WorldFileError
        Naming ``source`` and the key path: JSON syntax (with the line), a document that is
        not GeoJSON, a geometry that is not a polygon, a polygon with holes, a bad ring.
    ParameterError
        ``bounds_feature`` names no feature, or several.
    """
    text = text.removeprefix("\ufeff")
    try:
        hook = no_duplicate_keys(lambda key: _Bad(shown(key), "duplicate key"))
        doc = json.loads(text, object_pairs_hook=hook)
    except json.JSONDecodeError as exc:
        raise WorldFileError(
            source, "", f"JSON syntax: {exc.msg} (column {exc.colno})", line=exc.lineno
        ) from None
    except _Bad as bad:
        raise WorldFileError(source, bad.key, bad.message) from None
    except RecursionError:
        raise WorldFileError(source, "", "JSON nested too deeply") from None
    except ValueError as exc:  # an integer beyond Python's 4300-digit limit
        raise WorldFileError(source, "", f"cannot parse: {exc}") from None
    try:
        features = _features(doc)
        area = None
        if bounds_feature is not None:
            area = _area([f for f in features if f[2] == bounds_feature], bounds_feature)
            features = [f for f in features if f[2] != bounds_feature]
        found: list[Located] = []
        for geom, key, name in features:
            rings: list[tuple[list, str]] = []
            _geojson_geometry(geom, key, name, rings)
            for k, (ring, where) in enumerate(rings):
                part = name if name is None or len(rings) == 1 else f"{name}.{k}"
                found.append(_polygon(ring, where, name, part))
    except _Bad as bad:
        if bad.option:
            raise ParameterError(f"--{bad.key}: {bad.message}") from None
        raise WorldFileError(source, bad.key, bad.message) from None
    except RecursionError:  # geometry collections nested thousands deep
        raise WorldFileError(source, "", "GeoJSON nested too deeply") from None
    return GisPolygons(source, tuple(found), area)


def read_gis(path: str | Path, bounds_feature: str | None = None) -> GisPolygons:
    """The polygons of a GeoJSON (``.geojson``, ``.json``) or WKT (``.wkt``) file.

    Raises
    ------
    WorldFileError
        Naming the file: missing, unreadable, not UTF-8 (:func:`read_text_file`), another
        suffix, and every problem :func:`parse_geojson` and :func:`parse_wkt` find.
    ParameterError
        ``bounds_feature`` with a WKT file (it has no names), or naming no feature.
    """
    p = Path(path)
    fmt = GIS_FORMATS.get(p.suffix.lower())
    if fmt is None:
        raise WorldFileError(
            str(path), "", f"not a GIS file: expected a suffix {', '.join(GIS_FORMATS)}"
        )
    if fmt == "wkt" and bounds_feature is not None:
        raise ParameterError("--bounds-feature: a WKT file has no feature names; give --bounds")
    text = read_text_file(p, "a GeoJSON file" if fmt == "geojson" else "a WKT file")
    if fmt == "wkt":
        return parse_wkt(text, str(path))
    return parse_geojson(text, str(path), bounds_feature)


# -- the world ------------------------------------------------------------------------------


def _unique_ids(found: Sequence[Located]) -> None:
    """Ids unique, index names included (as a world file requires)."""
    seen: dict[str, str] = {}
    for k, f in enumerate(found):
        oid = f.polygon.id if f.polygon.id is not None else str(k)
        if oid in seen:
            how = "the id" if f.polygon.id is not None else "the index name"
            raise _Bad(
                f.ring, f"{how} {_quoted(oid)} is already the id of the polygon at {seen[oid]}"
            )
        seen[oid] = f.ring


def _numbers(value: Any, n: int, key: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError, OverflowError):
        out = ()
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise _Bad(key, f"must be {n} finite numbers, got {shown(repr(value))}", option=True)
    return out


def _bounds(
    found: Sequence[Located], area: Sequence[float] | None, ends: list[tuple[float, ...]]
) -> tuple[float, float, float, float]:
    """The given bounds, else the bounding box of the polygons and given ends, padded."""
    if area is not None:
        b = _numbers(area, 4, "bounds")
    else:
        boxes = [f.polygon.bounds for f in found] + [(*p, *p) for p in ends]
        if not boxes:
            raise _Bad("bounds", "there is no polygon to take the bounds from: give them",
                       option=True)  # fmt: skip
        x0, y0 = min(b[0] for b in boxes), min(b[1] for b in boxes)
        x1, y1 = max(b[2] for b in boxes), max(b[3] for b in boxes)
        pad = PAD * max(x1 - x0, y1 - y0)
        b = (x0 - pad, y0 - pad, x1 + pad, y1 + pad)
    if not (b[0] < b[2] and b[1] < b[3]):
        raise _Bad("bounds", f"need xmin < xmax and ymin < ymax, got {_pair(b)}", option=True)
    problem = bounds_problem(b)  # type: ignore[arg-type]
    if problem:
        raise _Bad("bounds", problem, option=True)
    return b  # type: ignore[return-value]


def _world(
    found: Sequence[Located],
    area: Sequence[float] | None,
    start: Sequence[float] | None,
    goal: Sequence[float] | None,
    name: str,
) -> World:
    _unique_ids(found)
    ends = {
        key: None if p is None else _numbers(p, 2, key)
        for key, p in (("start", start), ("goal", goal))
    }
    bounds = _bounds(found, area, [p for p in ends.values() if p is not None])
    size = world_size(bounds)
    for f in found:
        problem = obstacle_range_problem(f.polygon, size)
        if problem:
            field, message = problem
            if field.startswith("vertices["):  # the vertex by its value: the ring was normalised
                k = int(field[len("vertices[") :].split("]")[0])
                message = f"the vertex {_pair(f.polygon.vertices[k])}: {message}"
            raise _Bad(f.ring, message + _of(f.feature))
    xmin, ymin, xmax, ymax = bounds
    points: dict[str, tuple[float, float]] = {"start": (xmin, ymin), "goal": (xmax, ymax)}
    for key, p in ends.items():
        if p is not None:
            points[key] = (p[0], p[1])
    said = {
        key: _pair(p) if ends[key] else f"the default, the bounds' corner {_pair(p)},"
        for key, p in points.items()
    }
    for key, p in points.items():
        if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
            raise _Bad(key, f"{said[key]} is outside the bounds {_pair(bounds)}", option=True)
    world = World(
        bounds, points["start"], points["goal"], tuple(f.polygon for f in found), name=name
    )
    for key, p in points.items():
        inside = world.obstacles_containing(p)
        if inside:
            where = found[world.obstacle_ids.index(inside[0])].ring
            raise _Bad(
                key,
                f"{said[key]} lies inside or on the edge of the polygon {_quoted(inside[0])} "
                f"(at {where}): give another {key}",
                option=True,
            )
    return world


def gis_world(
    polygons: GisPolygons,
    *,
    bounds: Sequence[float] | None = None,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    name: str = "",
) -> World:
    """The world of a GIS file's polygons.

    Parameters
    ----------
    polygons : GisPolygons
        From :func:`read_gis`, :func:`parse_geojson` or :func:`parse_wkt`.
    bounds : (4,) float, optional
        ``(xmin, ymin, xmax, ymax)``. Default: the bounds feature's bounding box, else the
        bounding box of every polygon (and of ``start`` and ``goal``) grown by
        :data:`PAD` of its longer side on every side.
    start, goal : (2,) float, optional
        Default: the bounds' lower left and upper right corners.
    name : str

    Returns
    -------
    World
        Its obstacles the polygons, in file order, their ids as read.

    Raises
    ------
    WorldFileError
        A polygon outside the supported range of the world, or two of the same id.
    ParameterError
        Both ``bounds`` and a bounds feature; bounds that are not four finite numbers,
        empty, inverted or outside the range; a start or goal outside the bounds or inside a
        polygon (the message names the option, ``--start``).
    """
    if bounds is not None and polygons.area is not None:
        raise ParameterError("--bounds: the bounds feature gives them already: give one of the two")
    try:
        return _world(polygons.found, bounds if bounds is not None else polygons.area,
                      start, goal, name)  # fmt: skip
    except _Bad as bad:
        if bad.option:
            raise ParameterError(f"--{bad.key}: {bad.message}") from None
        raise WorldFileError(polygons.source, bad.key, bad.message) from None


def world_from_shapely(
    geoms: BaseGeometry | Sequence[BaseGeometry],
    bounds: Sequence[float] | None = None,
    start: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    *,
    ids: Sequence[str | None] | None = None,
    name: str = "",
) -> World:
    """A world whose obstacles are the polygons of shapely geometries.

    Parameters
    ----------
    geoms : shapely geometry or sequence of them
        Polygons, MultiPolygons (one obstacle a part) and GeometryCollections of them.
    bounds, start, goal : optional
        As :func:`gis_world`'s (default: the padded bounding box, its corners).
    ids : sequence of str or None, optional
        One per geometry (``.0``, ``.1``, ... added for the parts of one of several
        polygons); default: the world names obstacles by index.
    name : str

    Returns
    -------
    World

    Raises
    ------
    GeometryError
        Naming the geometry (``geoms[2].polygons[1].vertices[3]``): one that is not a
        polygon, has holes, or whose ring crosses itself, and every bad ``bounds``,
        ``start`` or ``goal``.
    """
    items = [geoms] if isinstance(geoms, BaseGeometry) else list(geoms)
    names = [None] * len(items) if ids is None else list(ids)
    if len(names) != len(items):
        raise GeometryError(f"ids: {len(names)} ids for {len(items)} geometries")
    try:
        found = _shapely_found(items, [f"geoms[{k}]" for k in range(len(items))], names)
        return _world(found, bounds, start, goal, name)
    except _Bad as bad:
        raise GeometryError(str(bad)) from None
