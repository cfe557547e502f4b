"""Exact point and segment tests in plain Python, one query at a time, for callers such as OMPL.

OMPL (:mod:`pgpp_geo.baselines.ompl_peers`) asks from C++ about one state or one motion per call,
so the
cost of a query is the cost of a Python call: numpy's per-call overhead (microseconds for a
(1, 2) array) and fcl's (building a segment object, one Python callback per broad-phase
pair) dominate it. The tests here are plain float arithmetic over a bucket grid of the
obstacles: a :class:`~pgpp_geo.geometry.world.BoxGrid` over their bounding boxes, padded by
:func:`~pgpp_geo.geometry.exact.box_slack`, whose cells hold each obstacle's parameters as tuples of
floats, split into circles, rectangles and polygons so the inner loops do not branch on the
kind.

The verdicts are those of the package's exact tests, not approximations of them:

- a point is free as :meth:`World.point_free` says (closed shapes, closed bounds);
- a segment is free as :meth:`CollisionChecker.segment_free
  <pgpp_geo.geometry.collision.CollisionChecker.segment_free>` and validation say: both ends in the
  bounds, and no obstacle for which the exact kernels :func:`~pgpp_geo.geometry.exact.circle_entry`
  /
  :func:`~pgpp_geo.geometry.exact.rectangle_entry` /
  :func:`~pgpp_geo.geometry.exact.polygon_entry` find an entry.

The plain-float test of an obstacle is a filter around those: it decides alone when the
query is farther than a margin (:func:`~pgpp_geo.geometry.exact.box_slack` of the world's
coordinates, about 1e-9 of them) from the obstacle's boundary, on either side, since both
computations are within a few ulps of the truth; a query within the margin goes to the
package's own test. A polygon's filter is its box grown by the margin, no closer: within it
the exact kernels (:func:`~pgpp_geo.geometry.exact.polygon_contains_at`,
:func:`~pgpp_geo.geometry.exact.polygon_entry`) decide every query. A segment visits the
cells it crosses column by column (the rows of its extent within each column's slab, widened
by the margin), so its cost grows with its length in cells and the obstacles met there, not
with the obstacle count.

Examples
--------
>>> from pgpp_geo import Circle, World
>>> world = World((0, 0, 10, 10), (1, 1), (9, 9), (Circle((5, 5), 1),))
>>> checks = bucket_checks_for(world)
>>> checks.point_free((5, 6)), checks.point_free((5, 6.5))
(False, True)
>>> checks.segment_free((1, 3.5), (9, 3.5)), checks.segment_free((1, 4), (9, 4))  # touches
(True, False)
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from pgpp_geo.geometry import bucket_kernel
from pgpp_geo.geometry.bucket_kernel import CIRCLE, FREE, IN_DOUBT, POLYGON, RECTANGLE
from pgpp_geo.geometry.exact import (
    box_meets_at,
    box_slack,
    circle_entry,
    polygon_contains_at,
    polygon_entry,
    rectangle_entry,
)
from pgpp_geo.geometry.shapes import Circle, Obstacle, Polygon, Rectangle
from pgpp_geo.geometry.world import BoxGrid, World

__all__ = ["BucketChecks", "bucket_checks_for"]

# Anything indexable as p[0], p[1]: a tuple, a (2,) array, an OMPL state.
Point = Sequence[float] | np.ndarray


class BucketChecks:
    """Exact point and segment tests of one world, as plain-Python closures.

    Parameters
    ----------
    world : World

    Attributes
    ----------
    point_free : callable (p) -> bool
        Whether the point ``p`` (``p[0], p[1]``: a (2,) float sequence, array or OMPL
        state) is in the closed bounds and in no obstacle: :meth:`World.point_free`'s answer.
    segment_free : callable (a, b) -> bool
        Whether the closed segment ``a -> b`` (each as ``p`` above) stays in the bounds and
        meets no obstacle: :meth:`CollisionChecker.segment_free
        <pgpp_geo.geometry.collision.CollisionChecker.segment_free>`'s answer.
    plain_point_free, plain_segment_free : callable
        The same tests in plain Python (what ``point_free`` and ``segment_free`` are when
        the compiled checks are not loaded).
    compiled : bool
        Whether ``point_free`` and ``segment_free`` run the compiled kernels of
        :mod:`pgpp_geo.geometry.bucket_kernel` (their prebuilt module was loaded when these checks
        were made): the same verdicts, a query within the margin of a boundary handed to
        the plain-Python test.
    grid : BoxGrid
        The cells (over the world's bounds) of the obstacles' padded boxes.
    margin : float
        Distance from a boundary within which the package's own test decides.

    Notes
    -----
    The tests are closures over local variables rather than methods: OMPL calls them
    hundreds of thousands of times a plan, and attribute look-ups cost about a seventh of a
    point test (measured with benchmarks/peer_wiring.py's checker). The compiled kernels
    cut a short segment test's time 5-10x and a point test's 1.5-2.5x (the call itself,
    with numba's argument unboxing, is most of what is left;
    benchmarks/bench_compiled_checks.py --calls).
    """

    def __init__(self, world: World) -> None:
        obstacles = world.obstacles
        xmin, ymin, xmax, ymax = world.bounds
        boxes = np.array([o.bounds for o in obstacles], dtype=float).reshape(-1, 4)
        margin = box_slack(*world.bounds, *boxes.ravel().tolist())
        self.margin = margin
        self.grid = grid = BoxGrid(
            boxes + np.array([-margin, -margin, margin, margin]), world.bounds
        )
        # Per obstacle, the floats of its plain test and the obstacle itself (for the exact
        # kernel): circles (cx, cy, (r + m)^2, (r - m)^2 or -1, r^2, o), rectangles (cx, cy,
        # cos, sin, hx, hy, o), polygons (cx, cy, hx, hy, xs, ys, n): their box grown by the
        # margin, and the vertices as lists (the exact kernels index them one by one); each
        # cell's circles, rectangles and polygons as three tuples of those, cut from the
        # grid's CSR arrays kind by kind.
        params: list[tuple[Any, ...]] = []
        kinds: list[int] = []
        for o in obstacles:
            cx, cy = o.center
            if isinstance(o, Circle):
                r = o.radius
                inner2 = (r - margin) ** 2 if r > margin else -1.0
                params.append((cx, cy, (r + margin) ** 2, inner2, r**2, o))
                kinds.append(CIRCLE)
            elif isinstance(o, Polygon):
                left, bottom, right, top = o.bounds
                xs, ys = o.points.T.tolist()
                hx, hy = (right - left) / 2 + margin, (top - bottom) / 2 + margin
                params.append((cx, cy, hx, hy, xs, ys, len(xs)))
                kinds.append(POLYGON)
            else:
                t = math.radians(o.angle)  # Rectangle.axes's own cos and sin
                params.append((cx, cy, math.cos(t), math.sin(t), o.size[0] / 2, o.size[1] / 2, o))
                kinds.append(RECTANGLE)
        kind = np.array(kinds, dtype=np.int8)

        def plain_closures() -> tuple[Callable[[Point], bool], Callable[[Point, Point], bool]]:
            """The plain-Python closures, built when first asked for.

            With the compiled kernels, they are asked for only when a query is in doubt.
            """

            def per_cell(of_kind: int) -> list[tuple[tuple[Any, ...], ...]]:
                chosen = kind[grid.items] == of_kind
                items = grid.items[chosen].tolist()
                starts = np.concatenate(([0], np.cumsum(chosen)))[grid.starts].tolist()
                entries = [params[k] for k in items]
                return [tuple(entries[s:e]) for s, e in itertools.pairwise(starts)]

            circle_cells = per_cell(CIRCLE)
            rect_cells = per_cell(RECTANGLE)
            poly_cells = per_cell(POLYGON)
            # Tested before the polygons' loops: an empty cell's loop costs a few % of a query.
            polygons = POLYGON in kinds
            x0, y0, cell, nx, ny = grid.x0, grid.y0, grid.cell, grid.nx, grid.ny
            last_x, last_y = nx - 1, ny - 1
            exact_point = world.point_free
            # math.floor, not int(): int is a type and its call the slow path (1.2x a point
            # test, benchmarks/peer_wiring.py); the same cells for the coordinates in the bounds.
            floor = math.floor

            def point_free(p: Point) -> bool:
                x = p[0]
                y = p[1]
                if not (xmin <= x <= xmax and ymin <= y <= ymax):
                    return False
                # BoxGrid.cell_of, written out: a call costs as much as the rest of a free point.
                ix = floor((x - x0) / cell)
                iy = floor((y - y0) / cell)
                c = (ix if ix < last_x else last_x) * ny + (iy if iy < last_y else last_y)
                for cx, cy, _, _, r2, _ in circle_cells[c]:
                    dx = x - cx
                    dy = y - cy
                    # in_disk's arithmetic (World.point_free's): the same answer, no margin needed.
                    if dx * dx + dy * dy <= r2:
                        return False
                for cx, cy, cs, sn, hx, hy, _ in rect_cells[c]:
                    dx = x - cx
                    dy = y - cy
                    lx = abs(dx * cs + dy * sn)
                    ly = abs(dy * cs - dx * sn)
                    if lx > hx + margin or ly > hy + margin:
                        continue
                    if lx < hx - margin and ly < hy - margin:
                        return False
                    # Within rounding of the boundary, where World rounds its own way.
                    return bool(exact_point((x, y)))
                if not polygons:
                    return True
                for cx, cy, hx, hy, xs, ys, n in poly_cells[c]:
                    if abs(x - cx) > hx or abs(y - cy) > hy:
                        continue
                    if polygon_contains_at(x, y, xs, ys, 0, n):
                        return False
                return True

            def exact_hit(ax: float, ay: float, dx: float, dy: float, o: Obstacle) -> bool:
                # The package's kernels on validation's operands (a, b - a), for a segment
                # within the margin of the obstacle's boundary.
                a, d = np.array((ax, ay)), np.array((dx, dy))
                if isinstance(o, Circle):
                    return circle_entry(a, d, o.center, o.radius) is not None
                assert isinstance(o, Rectangle), "polygons are tested on their own cells"
                half = (o.size[0] / 2, o.size[1] / 2)
                return rectangle_entry(a, d, o.center, o.axes, half) is not None

            def segment_free(a: Point, b: Point) -> bool:
                # Python floats: numpy's scalars (a caller's array rows) are slower, and warn
                # where a near-zero direction overflows t, which is clamped anyway.
                ax = float(a[0])
                ay = float(a[1])
                bx = float(b[0])
                by = float(b[1])
                # The bounds are convex: the segment stays inside iff both ends do.
                if not (
                    xmin <= ax <= xmax
                    and ymin <= ay <= ymax
                    and xmin <= bx <= xmax
                    and ymin <= by <= ymax
                ):
                    return False
                dx = bx - ax
                dy = by - ay
                dd = dx * dx + dy * dy
                if dd == 0.0:
                    return point_free((ax, ay))
                # Columns from the end with the smaller x; in each, the rows the segment's slab
                # of x covers, everything widened by the margin so rounding never skips a cell.
                # (One function, clamps written out: a call per cell cost a third of the test.)
                if dx >= 0.0:
                    sx, sy, ex, step_x, step_y = ax, ay, bx, dx, dy
                else:
                    sx, sy, ex, step_x, step_y = bx, by, ax, -dx, -dy
                first = floor((sx - margin - x0) / cell)
                first = 0 if first < 0 else (last_x if first > last_x else first)
                last = floor((ex + margin - x0) / cell)
                last = last_x if last > last_x else last
                for col in range(first, last + 1):
                    if step_x == 0.0 or first == last:
                        t0, t1 = 0.0, 1.0
                    else:
                        t0 = 0.0 if col == first else (x0 + col * cell - margin - sx) / step_x
                        t1 = 1.0 if col == last else (x0 + (col + 1) * cell + margin - sx) / step_x
                        t0 = 0.0 if t0 < 0.0 else t0
                        t1 = 1.0 if t1 > 1.0 else t1
                    y_lo = sy + t0 * step_y
                    y_hi = sy + t1 * step_y
                    if y_lo > y_hi:
                        y_lo, y_hi = y_hi, y_lo
                    row_lo = floor((y_lo - margin - y0) / cell)
                    row_lo = 0 if row_lo < 0 else (last_y if row_lo > last_y else row_lo)
                    row_hi = floor((y_hi + margin - y0) / cell)
                    row_hi = last_y if row_hi > last_y else row_hi
                    base = col * ny
                    for c in range(base + row_lo, base + row_hi + 1):
                        for cx, cy, outer2, inner2, _, o in circle_cells[c]:
                            fx = ax - cx
                            fy = ay - cy
                            t = -(fx * dx + fy * dy) / dd  # the segment's point nearest the centre
                            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                            gx = fx + t * dx
                            gy = fy + t * dy
                            g2 = gx * gx + gy * gy
                            if g2 > outer2:
                                continue
                            if g2 < inner2 or exact_hit(ax, ay, dx, dy, o):
                                return False
                        for cx, cy, cs, sn, hx, hy, o in rect_cells[c]:
                            fx = ax - cx
                            fy = ay - cy
                            # Start and direction in the rectangle's frame, then slabs.
                            px = fx * cs + fy * sn
                            py = fy * cs - fx * sn
                            qx = dx * cs + dy * sn
                            qy = dy * cs - dx * sn
                            # The slabs of the box grown by the margin, written out (the
                            # common case: most candidates are missed).
                            gx = hx + margin
                            gy = hy + margin
                            if qx == 0.0:
                                if abs(px) > gx:
                                    continue
                                t0, t1 = 0.0, 1.0
                            else:
                                t0 = (-gx - px) / qx
                                t1 = (gx - px) / qx
                                if t0 > t1:
                                    t0, t1 = t1, t0
                                t0 = 0.0 if t0 < 0.0 else t0
                                t1 = 1.0 if t1 > 1.0 else t1
                                if t0 > t1:
                                    continue
                            if qy == 0.0:
                                if abs(py) > gy:
                                    continue
                            else:
                                ta = (-gy - py) / qy
                                tb = (gy - py) / qy
                                if ta > tb:
                                    ta, tb = tb, ta
                                if (t0 if t0 > ta else ta) > (t1 if t1 < tb else tb):
                                    continue
                            if (
                                hx > margin
                                and hy > margin
                                and box_meets_at(px, py, qx, qy, hx - margin, hy - margin)
                            ) or exact_hit(ax, ay, dx, dy, o):
                                return False
                        if not polygons:
                            continue
                        for cx, cy, hx, hy, xs, ys, n in poly_cells[c]:
                            if box_meets_at(ax - cx, ay - cy, dx, dy, hx, hy) and (
                                polygon_entry((ax, ay), (bx, by), (dx, dy), xs, ys, 0, n)
                                is not None
                            ):
                                return False
                return True

            return point_free, segment_free

        plain: list[tuple[Callable[[Point], bool], Callable[[Point, Point], bool]]] = []

        def plain_checks() -> tuple[Callable[[Point], bool], Callable[[Point, Point], bool]]:
            if not plain:
                plain.append(plain_closures())
            return plain[0]

        self._plain_checks = plain_checks
        self.point_free: Callable[[Point], bool]
        self.segment_free: Callable[[Point, Point], bool]
        kernels = bucket_kernel.compiled_checks()
        self.compiled = kernels is not None
        if kernels is None:
            self.point_free, self.segment_free = plain_checks()
        else:
            buffer = bucket_kernel.pack(world.bounds, grid, margin, params, kind)
            self.point_free, self.segment_free = _compiled(buffer, *kernels, plain_checks)

    @property
    def plain_point_free(self) -> Callable[[Point], bool]:
        """The plain-Python point test (module notes)."""
        return self._plain_checks()[0]

    @property
    def plain_segment_free(self) -> Callable[[Point, Point], bool]:
        """The plain-Python segment test (module notes)."""
        return self._plain_checks()[1]


def _compiled(
    buffer: np.ndarray,
    point_check: Callable[..., int],
    segment_check: Callable[..., int],
    plain_checks: Callable[[], tuple[Callable[[Point], bool], Callable[[Point, Point], bool]]],
) -> tuple[Callable[[Point], bool], Callable[[Point, Point], bool]]:
    """``point_free`` and ``segment_free`` by the compiled kernels over the packed ``buffer``.

    The buffer is :func:`pgpp_geo.geometry.bucket_kernel.pack`'s; the closures keep it alive.
    An in-doubt query goes to the plain-Python closures (which ask the exact tests;
    ``plain_checks()`` builds them the first time).
    """
    address = buffer.ctypes.data

    def point_free(p: Point) -> bool:
        r = point_check(p[0], p[1], address)
        if r == IN_DOUBT:
            return plain_checks()[0](p)
        return r == FREE

    def segment_free(a: Point, b: Point) -> bool:
        r = segment_check(a[0], a[1], b[0], b[1], address)
        if r == IN_DOUBT:
            return plain_checks()[1](a, b)
        return r == FREE

    point_free.buffer = segment_free.buffer = buffer  # type: ignore[attr-defined]
    return point_free, segment_free


def bucket_checks_for(world: World) -> BucketChecks:
    """The :class:`BucketChecks` of ``world``, built once and kept in :attr:`World.derived`."""
    return world.derived.get("bucket_checks", lambda: BucketChecks(world))
