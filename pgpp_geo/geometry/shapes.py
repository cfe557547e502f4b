"""Exact 2-D obstacle shapes: circles and rotated rectangles."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry.exact import box_local, in_box, in_disk
from pgpp_geo.limits import to_float
from pgpp_geo.text import shown

__all__ = ["Circle", "Obstacle", "Rectangle"]

# Polygon resolution for circles where a polygon is unavoidable (shadows, plots); exact
# tests (points, segments, raster cells) use the true circle instead.
CIRCLE_QUAD_SEGS = 64


def _finite_pair(name: str, value: tuple[float, float]) -> tuple[float, float]:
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

    def to_shapely(self, quad_segs: int = CIRCLE_QUAD_SEGS) -> Polygon:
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

    def to_shapely(self, quad_segs: int = CIRCLE_QUAD_SEGS) -> Polygon:
        """The exact polygon (``quad_segs`` is accepted for a common signature)."""
        del quad_segs
        return Polygon(self.corners)


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


Obstacle = Circle | Rectangle
