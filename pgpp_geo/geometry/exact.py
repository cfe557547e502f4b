"""Exact closed-form kernels: points, segments and distances against circles, rectangles, polygons.

Every exact test of the package is computed here: membership of points (the shapes' own
tests, the world's point index, the optimum's grown shapes), where a segment first enters a
shape (validation's verdicts and contacts, the optimum's visibility tests), the distance from
segments to shapes (validation's clearance) and from a point to shapes (the optimum's start
and goal clearance, the random worlds' keep-out), and the rounding slack that bounding boxes need
around all of them (:func:`box_slack`). A shape is given by arrays of its parameters, so the
kernels serve the true shapes and grown ones alike; ``pad`` grows a shape (or shrinks it,
when negative) by that much on every side.

Each kernel fixes its arithmetic, because verdicts are compared bit for bit (a batch and
its pieces, an index and every obstacle at once, before and after a change):

- Point tests compare squares (``dx*dx + dy*dy <= r2``, the caller passing ``r2``: for a
  Python float, ``r ** 2`` (libm's pow) and ``r * r`` differ in about 1 case in 1,000, so
  each caller keeps the one it has always used), and take rectangle-local
  coordinates either from one matrix product per rectangle (:func:`box_local`: numpy rounds
  a ``(1, 2) @ (2, 2)`` product differently from a taller one, so a caller keeps its batch
  shape) or pair by pair from written-out two-term sums (:func:`pair_local`, the same for
  any batch).
- Segment entry has a scalar form (:func:`circle_span_at`, :func:`rectangle_span_at`:
  floats, for one segment at a time, about ten times faster there than numpy, and compiled
  by numba into the light kernel) and a pairwise numpy form (:func:`circle_entries`,
  :func:`rectangle_entries`) of the same formulas; they differ only in the last bit, where
  numpy's ``hypot`` and Python's round differently (about 0.6 % of calls). Validation's
  :func:`circle_entry` and :func:`rectangle_entry` ask from both ends of a segment (an end on
  the boundary can round off it); the pairwise forms ask from the start, for the optimum
  (whose shapes are shrunk by its touch tolerance, so a touch within rounding decides
  nothing) and the light's reference (the light kernel's verdicts).
- Polygons (simple, convex or not) are tested on their edges, never on convex pieces
  (a point or segment on a diagonal between two pieces could round out of both): membership
  by one cross product an edge (on the edge when it is 0, else the crossing rule of a ray to
  +x), the same products in the scalar (:func:`polygon_contains_at`) and the numpy
  (:func:`in_polygon`) form; a segment by its crossings of the edges and its passes through
  the vertices (:func:`polygon_span_at`), a vertex within :data:`VERTEX_ULPS` ulps of the
  segment counting as met, because both edges at a vertex can round their crossing out of
  [0, 1] and a segment through two vertices (a diagonal) would be missed. :func:`polygon_gaps`
  is :func:`polygon_gap_at`'s distance pair by pair in numpy (the optimum's visibility tests).
- :func:`segment_gaps` computes every segment against every shape in one go; its products
  take numpy's matrix kernels, whose rounding depends on the shapes of the operands (see
  there).

Tolerances are relative to the coordinates (:func:`box_slack`) or to the caller's own scale
(:data:`TOUCH_FRACTION`, of the optimum's margin), never absolute, so a world and the same
world scaled get the same verdicts (docs/worldfile.md, "Tolerances").
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "TOUCH_FRACTION",
    "VERTEX_ULPS",
    "box_local",
    "box_meets_at",
    "box_slack",
    "box_span_at",
    "circle_entries",
    "circle_entry",
    "circle_meets_at",
    "circle_span_at",
    "in_box",
    "in_disk",
    "in_polygon",
    "pair_local",
    "point_gaps",
    "polygon_contains_at",
    "polygon_entry",
    "polygon_gap_at",
    "polygon_gaps",
    "polygon_span_at",
    "rectangle_entries",
    "rectangle_entry",
    "rectangle_span_at",
    "segment_gaps",
]

# How far a path may touch into a grown shape, relative to the growth (the optimum's margin):
# absorbs the rounding of tangent constructions (about 1e-14 of the world size) while staying
# far below the growth.
TOUCH_FRACTION = 1e-3

# A segment passing within this many ulps (of its and the vertex's coordinates) of a polygon's
# vertex meets the polygon there: far below any geometry, far above the rounding of the test.
VERTEX_ULPS = 16.0
_EPS = 2.220446049250313e-16

# A coordinate of the point kernels: a float (one scalar query, no array overhead) or an
# array; mypy cannot type the comparisons of that union, hence Any.
Real = Any


def box_slack(*scales: float) -> float:
    """Padding that covers rounding in a bounding box or distance at coordinates of ``scales``.

    Corners, membership and closed-form distances are all within a few ulps (about 1e-16
    relative) of the truth; 1e-9 relative is far above that and far below any geometry here.
    Relative to the largest scale only, so a world of any size (docs/worldfile.md, "Numeric
    range") gets the same relative padding; never 0.
    """
    return max(1e-9 * max((abs(s) for s in scales), default=0.0), 1e-300)


# -- points --------------------------------------------------------------------------------


def in_disk(dx: Real, dy: Real, r2: Real, strict: bool = False) -> Any:
    """Whether offsets ``(dx, dy)`` from a circle's centre lie in the disk of squared radius ``r2``.

    The disk is closed, or open with ``strict``.

    Floats or arrays of one shape (broadcast), so a scalar query pays no array overhead;
    returns a bool or a bool array of that shape. ``r2`` is the caller's ``(r + pad) ** 2``.
    """
    d2 = dx * dx + dy * dy
    return d2 < r2 if strict else d2 <= r2


def in_box(lx: Real, ly: Real, hx: Real, hy: Real, strict: bool = False) -> Any:
    """Whether rectangle-local coordinates ``(lx, ly)`` lie in the box of half extents ``(hx, hy)``.

    The half extents are already grown by any pad; the box is closed, or open with ``strict``.

    Floats or arrays (broadcast), as :func:`in_disk`.
    """
    if strict:
        return (abs(lx) < hx) & (abs(ly) < hy)
    return (abs(lx) <= hx) & (abs(ly) <= hy)


def in_polygon(x: np.ndarray, y: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Whether points ``(x[i], y[i])`` lie in the closed polygon of vertices ``points`` (m, 2).

    ``x``, ``y`` (n,) float. :func:`polygon_contains_at`'s products, edge by edge over all
    points at once: the same verdict for each point. Returns (n,) bool.
    """
    inside = np.zeros(np.shape(x), dtype=bool)
    on_edge = np.zeros(np.shape(x), dtype=bool)
    ring = points.tolist()
    for k, (x0, y0) in enumerate(ring):
        x1, y1 = ring[k + 1] if k + 1 < len(ring) else ring[0]
        cross = (x1 - x0) * (y - y0) - (y1 - y0) * (x - x0)
        on_edge |= (
            (cross == 0.0)
            & (min(x0, x1) <= x)
            & (x <= max(x0, x1))
            & (min(y0, y1) <= y)
            & (y <= max(y0, y1))
        )
        inside ^= ((y0 <= y) != (y1 <= y)) & ((cross > 0.0) == (y1 > y0))
    return inside | on_edge


def box_local(points: np.ndarray, center: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Coordinates of ``points`` (n, 2) in one rectangle's frame, (n, 2) float.

    ``center`` (2,), ``axes`` (2, 2) rows: the rectangle's own x and y. One matrix product:
    its rounding depends on ``n`` being 1 or more (another BLAS kernel), so a caller that must
    agree with a batch passes a batch.
    """
    return (points - center) @ axes.T


def pair_local(rel: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Vectors ``rel`` (k, 2) in the frames ``axes`` (k, 2, 2), pair by pair: (k, 2) float.

    Two-term sums written out (numpy's einsum rounds them the same, checked to the bit, only
    slower on these short contractions): each pair's answer is the same in any batch.
    """
    return rel[:, None, 0] * axes[..., 0] + rel[:, None, 1] * axes[..., 1]


# -- where a segment enters a shape ----------------------------------------------------------
#
# The one segment-against-shape kernel, in two forms of the same formulas: scalar (the
# ``*_at`` functions: plain floats and ``math`` only, so that Python calls them and numba
# compiles them into the light kernel, :mod:`pgpp_geo.pgpp.kernel`) and pairwise numpy
# (``*_entries``: the optimum, the light's numpy reference). Local coordinates of a rotated
# rectangle are written-out two-term sums in both (the same as :func:`pair_local`), never a
# matrix product, whose rounding differs in a quarter of calls.


def circle_meets_at(fx: float, fy: float, dx: float, dy: float, r: float) -> bool:
    """Whether the closed segment ``(fx, fy) + t (dx, dy)``, t in [0, 1], meets a closed disk.

    The disk has radius ``r`` about the origin: ``(fx, fy)`` is the segment's start less the
    circle's centre, ``r`` the radius grown by any pad. The verdict of
    :func:`circle_span_at` (which calls it): the squared distance from the centre to the
    segment's closest point against ``r * r``, each within a few ulps of the truth; squares
    of lengths stay finite in the numeric range (docs/worldfile.md).
    """
    r2 = r * r
    if fx * fx + fy * fy <= r2:
        return True
    dd = dx * dx + dy * dy
    if dd == 0.0:
        return False
    t = min(1.0, max(0.0, -(fx * dx + fy * dy) / dd))  # the segment's point nearest the centre
    ex, ey = fx + t * dx, fy + t * dy
    return ex * ex + ey * ey <= r2


def circle_span_at(fx: float, fy: float, dx: float, dy: float, r: float) -> tuple[float, float]:
    """The parameters ``(t0, t1)`` in [0, 1] of the segment's part inside a closed disk.

    The disk and the verdict are :func:`circle_meets_at`'s; ``t0 > t1`` when it misses. The
    entry and exit are taken from the line's point nearest the centre, ``sqrt(r^2 - p^2) /
    |d|`` before and after it (``p`` that point's distance, by ``hypot``), never from the
    roots of the quadratic, which would lose ``|a - centre|^2 / r`` to cancellation, far too
    much for a small circle.
    """
    if not circle_meets_at(fx, fy, dx, dy, r):
        return 1.0, 0.0
    dd = dx * dx + dy * dy
    if dd == 0.0:
        return 0.0, 0.0  # a point in the disk
    line_t = -(fx * dx + fy * dy) / dd
    p = math.hypot(fx + line_t * dx, fy + line_t * dy)
    back = math.sqrt(max(0.0, (r - p) * (r + p)) / dd)
    t0 = 0.0 if fx * fx + fy * fy <= r * r else min(1.0, max(0.0, line_t - back))
    return t0, min(1.0, max(t0, line_t + back))


def box_span_at(
    px: float, py: float, qx: float, qy: float, hx: float, hy: float
) -> tuple[float, float]:
    """The parameters ``(t0, t1)`` in [0, 1] of ``p + t q`` in the box ``|x| <= hx, |y| <= hy``.

    In the box's own frame (slabs); ``t0 > t1`` when the segment misses it. A subnormal
    direction gives t = +-inf in a slab, as it should (floats divide without a warning).
    The rectangles' test (:func:`rectangle_span_at`) and the float filters of the bucket
    checks and of PGPP's step 6 (on boxes grown and shrunk by their margins) are this one.
    """
    t0, t1 = 0.0, 1.0
    for k in range(2):
        p, q, h = (px, qx, hx) if k == 0 else (py, qy, hy)
        if q == 0.0:
            if abs(p) > h:
                return 1.0, 0.0
            continue
        ta = (-h - p) / q
        tb = (h - p) / q
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
        if t0 > t1:
            return t0, t1  # the first slab leaves no t: the second need not be tried
    return t0, t1


def box_meets_at(px: float, py: float, qx: float, qy: float, hx: float, hy: float) -> bool:
    """Whether ``p + t q``, t in [0, 1], meets the closed box: :func:`box_span_at`'s verdict."""
    t0, t1 = box_span_at(px, py, qx, qy, hx, hy)
    return t0 <= t1


def rectangle_span_at(
    rx: float,
    ry: float,
    dx: float,
    dy: float,
    ux: float,
    uy: float,
    vx: float,
    vy: float,
    hx: float,
    hy: float,
) -> tuple[float, float]:
    """The parameters ``(t0, t1)`` in [0, 1] of ``(rx, ry) + t (dx, dy)`` in a closed rectangle.

    ``t0 > t1`` when the segment misses it. The rectangle is centred at the origin:
    ``(rx, ry)`` is the segment's start less its centre, ``(ux, uy)`` and ``(vx, vy)`` its
    own unit x and y axes, ``hx``, ``hy`` its half extents grown by any pad; the segment is
    taken into its frame by written-out sums, then :func:`box_span_at`.
    """
    px, py = ux * rx + uy * ry, vx * rx + vy * ry
    qx, qy = ux * dx + uy * dy, vx * dx + vy * dy
    return box_span_at(px, py, qx, qy, hx, hy)


def polygon_contains_at(x: float, y: float, xs: Any, ys: Any, start: int, stop: int) -> bool:
    """Whether ``(x, y)`` lies in the closed polygon of vertices ``xs[start:stop]``, ``ys[...]``.

    ``xs``, ``ys``: lists or float arrays (numba compiles it for arrays). Per edge one cross
    product: 0 with the point inside the edge's box puts it on the edge (inside); otherwise
    an edge that straddles the point's height (half-open) and has the point on its left
    going up, or its right going down, is crossed by the ray to +x.
    """
    inside = False
    for k in range(start, stop):
        j = k + 1 if k + 1 < stop else start
        x0, y0, x1, y1 = xs[k], ys[k], xs[j], ys[j]
        cross = (x1 - x0) * (y - y0) - (y1 - y0) * (x - x0)
        if cross == 0.0 and min(x0, x1) <= x <= max(x0, x1) and min(y0, y1) <= y <= max(y0, y1):
            return True
        if ((y0 <= y) != (y1 <= y)) and ((cross > 0.0) == (y1 > y0)):
            inside = not inside
    return inside


def polygon_span_at(
    px: float, py: float, dx: float, dy: float, xs: Any, ys: Any, start: int, stop: int
) -> tuple[float, float]:
    """The first and last ``t`` in [0, 1] with ``p + t d`` in a closed simple polygon.

    ``(t0, t1)``, ``t0 > t1`` when the segment misses it; between them it may leave and
    re-enter (a polygon need not be convex). The polygon's vertices are ``xs[start:stop]``,
    ``ys[start:stop]`` (lists or float arrays; numba compiles it). The segment's points in
    the polygon begin and end at its ends (when inside) or on the boundary: where it crosses
    an edge at an angle above rounding, or passes through a vertex (within
    :data:`VERTEX_ULPS` ulps).
    """
    lo, hi = math.inf, -math.inf
    if polygon_contains_at(px, py, xs, ys, start, stop):
        lo = 0.0
    if polygon_contains_at(px + dx, py + dy, xs, ys, start, stop):
        hi = 1.0
    if lo == 0.0 and hi == 1.0:
        return 0.0, 1.0
    dd = dx * dx + dy * dy
    reach = VERTEX_ULPS * _EPS * (abs(px) + abs(py) + abs(dx) + abs(dy))
    for k in range(start, stop):
        j = k + 1 if k + 1 < stop else start
        x0, y0 = xs[k], ys[k]
        ex, ey = xs[j] - x0, ys[j] - y0
        wx, wy = x0 - px, y0 - py
        denom = dx * ey - dy * ex
        # Parallel within rounding: the quotients would be noise. An overlap along the edge
        # has a vertex or an end of the segment on it, found below or above.
        if abs(denom) > VERTEX_ULPS * _EPS * (abs(dx) + abs(dy)) * (abs(ex) + abs(ey)):
            t = (wx * ey - wy * ex) / denom
            u = (wx * dy - wy * dx) / denom
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                lo, hi = min(lo, t), max(hi, t)
        s = min(1.0, max(0.0, (wx * dx + wy * dy) / dd)) if dd > 0.0 else 0.0
        gx, gy = s * dx - wx, s * dy - wy
        tol = reach + VERTEX_ULPS * _EPS * (abs(x0) + abs(y0))
        if gx * gx + gy * gy <= tol * tol:
            lo, hi = min(lo, s), max(hi, s)
    if lo > hi:
        if lo == math.inf and hi == -math.inf:
            return 1.0, 0.0
        # One end inside and no crossing found (it can only be rounding): the end alone.
        return (hi, hi) if lo == math.inf else (lo, lo)
    return lo, hi


def polygon_gap_at(
    px: float, py: float, dx: float, dy: float, xs: Any, ys: Any, start: int, stop: int
) -> tuple[float, float]:
    """Distance from the segment ``p + t d`` to a closed polygon, and the ``t`` where it is.

    0 at the entry when the segment meets it (:func:`polygon_span_at`). Otherwise two
    disjoint segments are nearest at an end of one of them: each vertex against the segment,
    the segment's ends against each edge.
    """
    t0, t1 = polygon_span_at(px, py, dx, dy, xs, ys, start, stop)
    if t0 <= t1:
        return 0.0, t0
    dd = dx * dx + dy * dy
    best, best_t = math.inf, 0.0
    for k in range(start, stop):
        j = k + 1 if k + 1 < stop else start
        x0, y0 = xs[k], ys[k]
        ex, ey = xs[j] - x0, ys[j] - y0
        s = min(1.0, max(0.0, ((x0 - px) * dx + (y0 - py) * dy) / dd)) if dd > 0.0 else 0.0
        gap = math.hypot(px + s * dx - x0, py + s * dy - y0)
        if gap < best:
            best, best_t = gap, s
        ee = ex * ex + ey * ey
        for end in range(2):
            qx, qy = (px, py) if end == 0 else (px + dx, py + dy)
            u = min(1.0, max(0.0, ((qx - x0) * ex + (qy - y0) * ey) / ee))
            gap = math.hypot(x0 + u * ex - qx, y0 + u * ey - qy)
            if gap < best:
                best, best_t = gap, float(end)
    return best, best_t


# Validation asks about a segment from both of its ends: ``a - centre`` rounds, and can move
# an end that lies on the boundary just off it (a start ``(1e-17, 0)`` against a side at
# x = 0 becomes exactly ``-half``, and the segment then seems to leave along it); from the
# other end, whose offset rounds afresh, the touch is seen. A segment met from either end
# meets the shape, its entry the first end's, else ``1 - `` the other's exit.


def circle_entry(
    a: np.ndarray, d: np.ndarray, center: tuple[float, float], radius: float, pad: float = 0.0
) -> float | None:
    """Smallest t in [0, 1] with ``a + t d`` in the closed disk grown by ``pad``, or None.

    ``a``, ``d`` (2,) float: :func:`circle_span_at` from ``a``, and from ``a + d`` back.
    """
    ax, ay, dx, dy = float(a[0]), float(a[1]), float(d[0]), float(d[1])
    r = radius + pad
    t0, t1 = circle_span_at(ax - center[0], ay - center[1], dx, dy, r)
    if t0 <= t1:
        return t0
    s0, s1 = circle_span_at(ax + dx - center[0], ay + dy - center[1], -dx, -dy, r)
    return 1.0 - s1 if s0 <= s1 else None


def rectangle_entry(
    a: np.ndarray,
    d: np.ndarray,
    center: tuple[float, float],
    axes: np.ndarray,
    half: tuple[float, float],
    pad: float = 0.0,
) -> float | None:
    """Smallest t in [0, 1] with ``a + t d`` in the closed rectangle grown by ``pad``, or None.

    ``a``, ``d`` (2,) float; ``axes`` (2, 2) rows: the rectangle's own x and y; ``half`` its
    half extents: :func:`rectangle_span_at` from ``a``, and from ``a + d`` back.
    """
    (ux, uy), (vx, vy) = axes.tolist()
    ax, ay, dx, dy = float(a[0]), float(a[1]), float(d[0]), float(d[1])
    cx, cy = float(center[0]), float(center[1])
    hx, hy = half[0] + pad, half[1] + pad
    t0, t1 = rectangle_span_at(ax - cx, ay - cy, dx, dy, ux, uy, vx, vy, hx, hy)
    if t0 <= t1:
        return t0
    s0, s1 = rectangle_span_at(ax + dx - cx, ay + dy - cy, -dx, -dy, ux, uy, vx, vy, hx, hy)
    return 1.0 - s1 if s0 <= s1 else None


def polygon_entry(
    a: Any, b: Any, d: Any, xs: Any, ys: Any, start: int = 0, stop: int | None = None
) -> float | None:
    """Smallest t in [0, 1] with ``a + t d`` in the closed polygon ``xs[start:stop]``, or None.

    ``a``, ``b`` (2,) float: the segment's ends as the caller has them, ``d`` their
    difference ``b - a``: :func:`polygon_span_at` from ``a``, and from ``b`` back. ``b`` is
    asked for, not rebuilt: ``a + (b - a)`` rounds off ``b`` in about one segment in ten, and
    an end on an edge (not at a vertex) is then missed from ``a`` (2 % of segments ending on
    a sloping edge).
    """
    stop = len(xs) if stop is None else stop
    ax, ay, dx, dy = float(a[0]), float(a[1]), float(d[0]), float(d[1])
    t0, t1 = polygon_span_at(ax, ay, dx, dy, xs, ys, start, stop)
    if t0 <= t1:
        return t0
    bx, by = float(b[0]), float(b[1])
    s0, s1 = polygon_span_at(bx, by, -dx, -dy, xs, ys, start, stop)
    return 1.0 - s1 if s0 <= s1 else None


def circle_entries(
    a: np.ndarray, d: np.ndarray, centers: np.ndarray, radii: np.ndarray, pad: float = 0.0
) -> np.ndarray:
    """:func:`circle_entry` pair by pair: segment ``a[j] + t d[j]`` against circle ``j``.

    ``a``, ``d``, ``centers`` (k, 2) float, ``radii`` (k,). Returns (k,) float: the entry
    parameter, nan where the segment misses the grown disk.
    """
    fx, fy = a[:, 0] - centers[:, 0], a[:, 1] - centers[:, 1]
    dx, dy = d[:, 0], d[:, 1]
    r = radii + pad
    r2 = r * r
    start_in = fx * fx + fy * fy <= r2
    dd = dx * dx + dy * dy
    moving = dd > 0
    # A point (dd = 0) is decided by its start alone: line_t = 0 keeps the arithmetic finite.
    line_t = -(fx * dx + fy * dy) / np.where(moving, dd, 1.0)
    t = np.clip(line_t, 0.0, 1.0)
    ex, ey = fx + t * dx, fy + t * dy
    reaches = moving & (ex * ex + ey * ey <= r2)
    p = np.hypot(fx + line_t * dx, fy + line_t * dy)
    # A segment of length near 1e-160 makes this quotient overflow, to inf as in the scalar
    # form: the entry is then its start, clipped to 0.
    with np.errstate(over="ignore"):
        back = np.sqrt(np.maximum(0.0, (r - p) * (r + p)) / np.where(moving, dd, 1.0))
    entry = np.where(reaches, np.clip(line_t - back, 0.0, 1.0), np.nan)
    return np.where(start_in, 0.0, entry)


def polygon_gaps(
    a: np.ndarray,
    d: np.ndarray,
    xs: np.ndarray,
    ys: np.ndarray,
    start: np.ndarray,
    stop: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`polygon_gap_at` pair by pair: segment ``a[j] + t d[j]`` against polygon ``j``.

    Parameters
    ----------
    a, d : (k, 2) float
        Segment starts and direction vectors (zero for a point).
    xs, ys : (V,) float
        Vertices; polygon ``j``'s are ``xs[start[j]:stop[j]]``, ``ys[...]``.
    start, stop : (k,) int
        At least three vertices each.

    Returns
    -------
    gaps : (k,) float
        0 where :func:`polygon_span_at` finds the segment meeting the polygon (an end
        inside by :func:`polygon_contains_at`, an edge crossed, a vertex passed), else the
        least vertex-segment and end-edge distance. Every (pair, edge) is one row of the
        scalar kernels' products, in their order, so a pair's value is the same in any
        batch, and the scalar's but for numpy's ``hypot`` (the last bit).
    ts : (k,) float
        The parameter of the segment point at that distance, as the scalar picks it: where
        the segment meets the polygon, its entry; else the first smallest candidate in the
        scalar's order (the vertex, then the segment's start and end against the edge from
        it).
    """
    if not len(a):
        return np.empty(0), np.empty(0)
    counts = stop - start
    first = np.zeros(len(counts), dtype=np.int64)
    np.cumsum(counts[:-1], out=first[1:])
    pair = np.repeat(np.arange(len(counts)), counts)
    k = start[pair] + np.arange(len(pair)) - first[pair]
    j = np.where(k + 1 < stop[pair], k + 1, start[pair])
    x0, y0 = xs[k], ys[k]
    ex, ey = xs[j] - x0, ys[j] - y0
    px, py, dx, dy = a[pair, 0], a[pair, 1], d[pair, 0], d[pair, 1]

    def contains(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        cross = ex * (y - y0) - ey * (x - x0)
        x1, y1 = xs[j], ys[j]
        on_edge = (
            (cross == 0.0)
            & (np.minimum(x0, x1) <= x)
            & (x <= np.maximum(x0, x1))
            & (np.minimum(y0, y1) <= y)
            & (y <= np.maximum(y0, y1))
        )
        crossed = ((y0 <= y) != (y1 <= y)) & ((cross > 0.0) == (y1 > y0))
        odd = np.add.reduceat(crossed.astype(np.int64), first) % 2 == 1
        return np.logical_or.reduceat(on_edge, first) | odd

    wx, wy = x0 - px, y0 - py
    denom = dx * ey - dy * ex
    steep = np.abs(denom) > VERTEX_ULPS * _EPS * (np.abs(dx) + np.abs(dy)) * (
        np.abs(ex) + np.abs(ey)
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wx * ey - wy * ex) / denom
        u = (wx * dy - wy * dx) / denom
    crosses = steep & (0.0 <= t) & (t <= 1.0) & (0.0 <= u) & (u <= 1.0)
    dd = dx * dx + dy * dy
    moving = dd > 0.0
    s = np.where(moving, np.clip((wx * dx + wy * dy) / np.where(moving, dd, 1.0), 0.0, 1.0), 0.0)
    gx, gy = s * dx - wx, s * dy - wy
    reach = VERTEX_ULPS * _EPS * (np.abs(px) + np.abs(py) + np.abs(dx) + np.abs(dy))
    tol = reach + VERTEX_ULPS * _EPS * (np.abs(x0) + np.abs(y0))
    passes = gx * gx + gy * gy <= tol * tol
    # Three candidates a row, in the scalar's order: the vertex (x0 - px is wx: the same s),
    # then the segment's start and its end against the edge from it.
    ee = ex * ex + ey * ey
    candidates = [np.hypot(px + s * dx - x0, py + s * dy - y0)]
    for qx, qy in ((px, py), (px + dx, py + dy)):
        v = np.clip(((qx - x0) * ex + (qy - y0) * ey) / ee, 0.0, 1.0)
        candidates.append(np.hypot(x0 + v * ex - qx, y0 + v * ey - qy))
    gap = np.stack(candidates, axis=1).ravel()
    at = np.stack([s, np.zeros_like(s), np.ones_like(s)], axis=1).ravel()
    gaps = np.minimum.reduceat(gap, 3 * first)
    index = np.where(gap == np.repeat(gaps, 3 * counts), np.arange(len(gap)), len(gap))
    ts = at[np.minimum.reduceat(index, 3 * first)]
    start_in = contains(a[pair, 0], a[pair, 1])
    end_in = contains(px + dx, py + dy)
    entry = np.minimum(
        np.minimum.reduceat(np.where(crosses, t, np.inf), first),
        np.minimum.reduceat(np.where(passes, s, np.inf), first),
    )
    # As polygon_span_at: an end inside with no crossing found is the end alone.
    entry = np.where(start_in, 0.0, np.where(np.isinf(entry) & end_in, 1.0, entry))
    meets = np.isfinite(entry)
    return np.where(meets, 0.0, gaps), np.where(meets, entry, ts)


def rectangle_entries(
    a: np.ndarray,
    d: np.ndarray,
    centers: np.ndarray,
    axes: np.ndarray,
    half: np.ndarray,
    pad: float = 0.0,
) -> np.ndarray:
    """:func:`rectangle_entry` pair by pair: segment ``a[j] + t d[j]`` against rectangle ``j``.

    ``a``, ``d``, ``centers`` (k, 2) float, ``axes`` (k, 2, 2), ``half`` (k, 2). Local
    coordinates by :func:`pair_local`. Returns (k,) float: the entry parameter, nan where
    the segment misses the grown rectangle.
    """
    p = pair_local(a - centers, axes)  # (k, 2)
    q = pair_local(d, axes)
    grown = half + pad
    still = q == 0.0
    # A subnormal direction gives t = +-inf, as in the scalar form; 0 / 0 cannot occur where
    # it is used (q != 0).
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        ta = (-grown - p) / q
        tb = (grown - p) / q
    # A slab the segment runs along: all of t, or none of it.
    outside = still & (np.abs(p) > grown)
    lo = np.where(still, np.where(outside, np.inf, -np.inf), np.minimum(ta, tb))
    hi = np.where(still, np.inf, np.maximum(ta, tb))
    t0 = np.maximum(0.0, lo.max(axis=1))
    t1 = np.minimum(1.0, hi.min(axis=1))
    return np.where(t0 <= t1, t0, np.nan)


# -- distances -------------------------------------------------------------------------------


def point_gaps(
    point: np.ndarray,
    centers: np.ndarray,
    is_circle: np.ndarray,
    radii: np.ndarray,
    half: np.ndarray,
    cos: np.ndarray,
    sin: np.ndarray,
) -> np.ndarray:
    """Signed distance from ``point`` to each shape: > 0 outside, <= 0 inside.

    Parameters
    ----------
    point : (2,) float
    centers : (n, 2) float
    is_circle : (n,) bool
    radii : (n,) float
        The circles' radii (ignored for rectangles).
    half : (n, 2) float
        The rectangles' half extents (ignored for circles).
    cos, sin : (n,) float
        The rectangles' rotation: their own x axis is ``(cos, sin)``.

    Returns
    -------
    (n,) float
        Exact outside (the distance to the nearest boundary point); inside, minus the
        distance to the boundary for a circle and the largest (least negative) local excess
        for a rectangle, which is minus the distance to its nearest side.
    """
    d = point - centers
    circle_gap = np.hypot(d[:, 0], d[:, 1]) - radii
    local_x = np.abs(cos * d[:, 0] + sin * d[:, 1]) - half[:, 0]
    local_y = np.abs(-sin * d[:, 0] + cos * d[:, 1]) - half[:, 1]
    outside = np.hypot(np.maximum(local_x, 0.0), np.maximum(local_y, 0.0))
    rect_gap = np.where(outside > 0, outside, np.maximum(local_x, local_y))
    return np.where(is_circle, circle_gap, rect_gap)


def segment_gaps(
    starts: np.ndarray,
    steps: np.ndarray,
    sites: np.ndarray,
    site_radii: np.ndarray,
    n_circles: int,
    rect_frame: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Exact distance from every segment ``a + t d`` to every shape, and where.

    Parameters
    ----------
    starts, steps : (n, 2) float
        Segment starts ``a`` and direction vectors ``d = b - a`` (zero for a point).
    sites : (c + 4 r, 2) float
        The ``c = n_circles`` circle centres, then every rectangle's four corners.
    site_radii : (c + 4 r,) float
        The circles' radii, then zeros.
    n_circles : int
    rect_frame : tuple (ux, uy, cx, cy, half)
        The ``r`` rectangles' frames: ``ux``, ``uy`` (r, 2) their own unit x and y axes,
        ``cx``, ``cy`` (r,) the centres' coordinates along them (``ux . centre``,
        ``uy . centre``), ``half`` (r, 2) the half extents.

    Returns
    -------
    gaps : (n, c + r) float
        Distance to each circle, then each rectangle. Exact for a shape the segment does not
        meet (and for a point, always); may be > 0 for a rectangle the segment crosses, so
        the caller takes the colliding ones from its own test.
    ts : (n, c + r) float
        Parameter in [0, 1] of the segment point at that distance.

    Notes
    -----
    Each (segment, shape) value is the same whichever other segments and shapes share the
    call, provided numpy keeps the same kernels: a matrix product with a single row or
    column takes another BLAS path (another rounding), so a caller splitting the work never
    makes a block of one segment or one rectangle where the whole has more.
    """
    ux, uy, cx, cy, half = rect_frame
    n = len(starts)
    dd = (steps * steps).sum(axis=1)[:, None]
    # Each site against each segment: the closest point's parameter, then the gap.
    rel = sites[None] - starts[:, None]  # (n, s, 2)
    proj = (rel @ steps[:, :, None])[..., 0]
    t = np.divide(proj, dd, out=np.zeros_like(proj), where=dd > 0).clip(0.0, 1.0)
    off = t[..., None] * steps[:, None] - rel
    site_gap = np.hypot(off[..., 0], off[..., 1]) - site_radii  # (n, s)
    gaps = np.empty((n, n_circles + len(half)))
    ts = np.empty_like(gaps)
    gaps[:, :n_circles] = np.maximum(site_gap[:, :n_circles], 0.0)
    ts[:, :n_circles] = t[:, :n_circles]
    if len(half):
        # Two disjoint convex polygons are nearest at a vertex of one of them: each corner
        # against the segment (the sites), the segment's ends against the box.
        corner_gap = site_gap[:, n_circles:].reshape(-1, 4)  # (n * r, 4)
        k = np.argmin(corner_gap, axis=1)
        rows = np.arange(len(k))
        best_corner = corner_gap[rows, k].reshape(n, -1)
        corner_t = t[:, n_circles:].reshape(-1, 4)[rows, k].reshape(n, -1)
        ax = starts @ ux.T - cx  # (n, r) local coordinates of a
        ay = starts @ uy.T - cy
        dx, dy = steps @ ux.T, steps @ uy.T
        hx, hy = half[:, 0], half[:, 1]
        gap_a = np.hypot(np.maximum(np.abs(ax) - hx, 0.0), np.maximum(np.abs(ay) - hy, 0.0))
        gap_b = np.hypot(
            np.maximum(np.abs(ax + dx) - hx, 0.0), np.maximum(np.abs(ay + dy) - hy, 0.0)
        )
        best_end = np.minimum(gap_a, gap_b)
        use_end = best_end <= best_corner
        gaps[:, n_circles:] = np.where(use_end, best_end, best_corner)
        ts[:, n_circles:] = np.where(use_end, (gap_b < gap_a).astype(float), corner_t)
    return gaps, ts
