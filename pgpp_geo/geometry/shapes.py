"""Exact 2-D obstacle shapes: circles, rotated rectangles and simple polygons."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon as ShapelyPolygon

from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry.exact import box_local, in_box, in_disk, in_polygon
from pgpp_geo.limits import to_float
from pgpp_geo.text import shown

__all__ = ["Circle", "Obstacle", "Polygon", "Rectangle", "polygon_rings"]

# Polygon resolution for circles where a polygon is unavoidable (shadows, plots); exact
# tests (points, segments, raster cells) use the true circle instead.
CIRCLE_QUAD_SEGS = 64


def _finite_pair(name: str, value: Sequence[float]) -> tuple[float, float]:
    pair = tuple(to_float(v) for v in value)
    if len(pair) != 2 or not all(math.isfinite(v) for v in pair):
        raise GeometryError(f"{name}: must be two finite numbers, got {shown(repr(value))}")
    return pair[0], pair[1]


@dataclass(frozen=True)
class Circle:
    """A closed disk.

    Parameters
    ----------
    center : (2,) float
        Centre (x, y) in world units.
    radius : float
        Radius, > 0.
    id : str, optional
        Name used in reports; the world's index names it otherwise.
    """

    center: tuple[float, float]
    radius: float
    id: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _finite_pair("center", self.center))
        radius = to_float(self.radius)
        if not math.isfinite(radius) or radius <= 0:
            raise GeometryError(
                f"radius: must be a finite number > 0, got {shown(repr(self.radius))}"
            )
        object.__setattr__(self, "radius", radius)

    @property
    def kind(self) -> str:
        """``"circle"``, the obstacle's ``type`` in a world file."""
        return "circle"

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box (xmin, ymin, xmax, ymax)."""
        cx, cy = self.center
        r = self.radius
        return (cx - r, cy - r, cx + r, cy + r)

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """Closed-disk membership of ``points`` (n, 2) float; returns (n,) bool."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return in_disk(p[:, 0] - self.center[0], p[:, 1] - self.center[1], self.radius**2)

    def to_shapely(self, quad_segs: int = CIRCLE_QUAD_SEGS) -> ShapelyPolygon:
        """Polygon approximation inscribed in the circle (for shadows and plots)."""
        return shapely.Point(self.center).buffer(self.radius, quad_segs=quad_segs)


@dataclass(frozen=True)
class Rectangle:
    """A closed rectangle, rotated about its centre.

    Parameters
    ----------
    center : (2,) float
        Centre (x, y) in world units.
    size : (2,) float
        Extent along the rectangle's own x and y axes (before rotation), both > 0.
    angle : float
        Rotation in degrees, counter-clockwise about the centre.
    id : str, optional
        Name used in reports; the world's index names it otherwise.
    """

    center: tuple[float, float]
    size: tuple[float, float]
    angle: float = 0.0
    id: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _finite_pair("center", self.center))
        size = _finite_pair("size", self.size)
        if size[0] <= 0 or size[1] <= 0:
            raise GeometryError(f"size: both extents must be > 0, got {self.size!r}")
        object.__setattr__(self, "size", size)
        angle = to_float(self.angle)
        if not math.isfinite(angle):
            raise GeometryError(f"angle: must be finite, got {shown(repr(self.angle))}")
        object.__setattr__(self, "angle", angle)

    @property
    def kind(self) -> str:
        """``"rectangle"``, the obstacle's ``type`` in a world file."""
        return "rectangle"

    # Derived once per rectangle (the fields are frozen) and read-only: every exact test,
    # raster and index asked for them again (2000 obstacles: 6,000 corner computations,
    # 0.14 s, in one plan's set-up).
    @functools.cached_property
    def axes(self) -> np.ndarray:
        """Unit axes of the rectangle, (2, 2) float: row 0 its own x, row 1 its own y."""
        t = math.radians(self.angle)
        c, s = math.cos(t), math.sin(t)
        return _read_only(np.array([[c, s], [-s, c]]))

    @functools.cached_property
    def corners(self) -> np.ndarray:
        """Corners counter-clockwise, (4, 2) float."""
        hx, hy = self.size[0] / 2, self.size[1] / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        return _read_only(np.asarray(self.center) + local @ self.axes)

    @functools.cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box (xmin, ymin, xmax, ymax)."""
        # Python's min and max of the same floats: numpy's reductions cost 10 us a box.
        xs, ys = self.corners.T.tolist()
        return (min(xs), min(ys), max(xs), max(ys))

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """Closed-rectangle membership of ``points`` (n, 2) float; returns (n,) bool."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        local = box_local(p, np.asarray(self.center), self.axes)
        return in_box(local[:, 0], local[:, 1], self.size[0] / 2, self.size[1] / 2)

    def to_shapely(self, quad_segs: int = CIRCLE_QUAD_SEGS) -> ShapelyPolygon:
        """The exact polygon (``quad_segs`` is accepted for a common signature)."""
        del quad_segs
        return ShapelyPolygon(self.corners)


@dataclass(frozen=True)
class Polygon:
    """A closed simple polygon, convex or not.

    Parameters
    ----------
    vertices : sequence of (2,) float
        At least three corners in order, either way round. Normalised: a last vertex equal
        to the first (a closed ring) and repeated consecutive vertices are dropped, and the
        order made counter-clockwise from the same first vertex. The ring must not cross or
        touch itself and must enclose an area.
    id : str, optional
        Name used in reports; the world's index names it otherwise.

    Raises
    ------
    GeometryError
        A vertex that is not two finite numbers, fewer than three distinct vertices, a ring
        that crosses or touches itself (with where), or one of zero area.
    """

    vertices: Sequence[Sequence[float]]  # normalised to a tuple of (x, y) tuples
    id: str | None = None

    def __post_init__(self) -> None:
        try:
            raw = list(self.vertices)
        except TypeError:
            raise GeometryError(
                f"vertices: must be a list of [x, y] pairs, got {shown(repr(self.vertices))}"
            ) from None
        points = [_finite_pair(f"vertices[{k}]", v) for k, v in enumerate(raw)]
        ring = [p for k, p in enumerate(points) if k == 0 or p != points[k - 1]]
        while len(ring) > 1 and ring[-1] == ring[0]:
            ring.pop()
        if len(ring) < 3:
            raise GeometryError(
                f"vertices: a polygon needs at least 3 distinct vertices, got {len(ring)}"
            )
        (x0, y0), (x1, y1) = ring[0], ring[1]
        if all((x1 - x0) * (y - y0) == (y1 - y0) * (x - x0) for x, y in ring[2:]):
            raise GeometryError("vertices: the ring encloses no area (its vertices are collinear)")
        shape = ShapelyPolygon(ring)
        # GEOS's arithmetic overflows on coordinates near the float range (a warning each);
        # such a ring is outside every world's range, which the world's check says.
        with np.errstate(over="ignore", invalid="ignore"):
            simple = shape.exterior.is_simple
            reason = "" if simple else shapely.is_valid_reason(shape)
        if not simple:
            where = reason[reason.find("[") :] if "[" in reason else ""
            raise GeometryError(
                f"vertices: the ring crosses or touches itself{' near ' + where if where else ''}"
            )
        if _signed_area(ring) < 0:
            ring = [ring[0], *ring[:0:-1]]  # the same first vertex, the other way round
        object.__setattr__(self, "vertices", tuple(ring))

    @property
    def kind(self) -> str:
        """``"polygon"``, the obstacle's ``type`` in a world file."""
        return "polygon"

    @functools.cached_property
    def points(self) -> np.ndarray:
        """The vertices counter-clockwise, (n, 2) float, read-only."""
        return _read_only(np.array(self.vertices, dtype=float))

    @functools.cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounding box (xmin, ymin, xmax, ymax)."""
        xs = [v[0] for v in self.vertices]
        ys = [v[1] for v in self.vertices]
        return (min(xs), min(ys), max(xs), max(ys))

    @property
    def center(self) -> tuple[float, float]:
        """Centre of the bounding box (where reports and labels place the polygon)."""
        x0, y0, x1, y1 = self.bounds
        return ((x0 + x1) / 2, (y0 + y1) / 2)

    @functools.cached_property
    def convex(self) -> bool:
        """Whether no vertex turns clockwise (collinear vertices allowed)."""
        p = self.points
        e = np.roll(p, -1, axis=0) - p
        turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
        return bool((turn >= 0).all())

    def contains_points(self, points: np.ndarray) -> np.ndarray:
        """Closed-polygon membership of ``points`` (n, 2) float; returns (n,) bool."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return in_polygon(p[:, 0], p[:, 1], self.points)

    def to_shapely(self, quad_segs: int = CIRCLE_QUAD_SEGS) -> ShapelyPolygon:
        """The exact polygon (``quad_segs`` is accepted for a common signature)."""
        del quad_segs
        return ShapelyPolygon(self.vertices)


def polygon_rings(polygons: Sequence[Polygon]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The vertices of ``polygons`` end to end, as the polygon kernels read them.

    Returns
    -------
    xs, ys : (V,) float
        Every polygon's vertices, counter-clockwise, one polygon after another.
    start : (P + 1,) int64
        Polygon ``k``'s vertices are ``xs[start[k]:start[k + 1]]`` (the ``start``, ``stop``
        of :func:`pgpp_geo.geometry.exact.polygon_span_at` and its kin).
    """
    counts = [len(p.vertices) for p in polygons]
    start = np.zeros(len(counts) + 1, dtype=np.int64)
    start[1:] = np.cumsum(counts)
    points = np.concatenate([p.points for p in polygons]) if polygons else np.zeros((0, 2))
    return points[:, 0].copy(), points[:, 1].copy(), start


# Coordinates beyond this are scaled before the shoelace sum, whose products overflowed.
_SHOELACE_LIMIT = 1e150


def _signed_area(ring: list[tuple[float, float]]) -> float:
    """Twice the signed area of ``ring`` (> 0 counter-clockwise), by the shoelace sum.

    A ring with coordinates beyond ``_SHOELACE_LIMIT`` is summed scaled by a power of two
    (exact, the sign kept): unscaled, a vertex at 1e308 made the products infinite and fsum
    raise ValueError, where the caller's range check has a precise message to give.
    """
    m = max(max(abs(x), abs(y)) for x, y in ring)
    scale = 2.0 ** -math.frexp(m)[1] if m > _SHOELACE_LIMIT else 1.0
    r = [(x * scale, y * scale) for x, y in ring] if scale != 1.0 else ring
    return math.fsum(r[k - 1][0] * r[k][1] - r[k][0] * r[k - 1][1] for k in range(len(r)))


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


Obstacle = Circle | Rectangle | Polygon
