"""Exact shortest collision-free path: a visibility graph of corners, circle tangents and arcs.

Obstacles are closed and touching one is a collision, so the true infimum path (which grazes
circles and corners) is not itself valid. The graph is therefore built over obstacles grown
by a small ``margin``: circles of radius ``r + margin``, rectangles of size
``(w + 2 margin, h + 2 margin)`` (a rectangle is its own visibility polygon, so the corners
are exact) and polygons grown by a disk of radius ``margin`` (each side moved out by it,
an arc of that radius about each convex corner). On the grown shapes a path may touch but
not enter (tested with a tolerance of ``margin * 1e-3``), which keeps it at least about
``margin`` away from the true shapes.

A shortest path bends only at convex corners: a polygon's strictly convex corners are
circles of radius ``margin`` for the tangents (its reflex and straight corners are no nodes),
the grown sides are the outer bitangents of consecutive ones, and an arc about a corner
stays within the corner's cone of outward normals. A segment is blocked by a polygon when
its exact distance to it (:func:`~pgpp_geo.geometry.exact.polygon_gaps`, on the polygon's
edges, so a diagonal between two of its corners is blocked) is at most ``margin - tol``.

``margin = 0`` (asked for explicitly) is the infimum itself: the nodes are the true corners
and tangent points, and every shape is shrunk by the touch tolerance of the smallest margin
(``1e-13`` world sizes; a polygon's sides moved in, bevelled at reflex corners), so a path
may run along a side and through a corner but not through an interior, nor along a passage
of width 0 (a side that another obstacle's side or a bound line touches back to back:
closed for any margin > 0 too). Its path touches obstacles, which validation calls a
collision.

Nodes: start, goal, the grown rectangle corners (with margin 0, the polygons' convex corners
too) and the tangent points on each grown circle
(point-to-circle tangents and the four bitangents of every circle pair). Edges: straight
segments between them that enter no grown obstacle, and arcs along each circle between its
angularly consecutive nodes that leave the bounds nowhere and enter no other obstacle (tested
exactly: no crossing of the circle with another shape's boundary inside the arc, and the arc's
midpoint free). The bounds are walls; since the bounded region is convex, a segment between
two in-bounds nodes stays inside it. Dijkstra gives the shortest graph path, which is the
shortest path around the grown shapes.

The polyline returned follows each arc by its circumscribed polygon (every piece tangent to
the grown circle), so it never cuts into the grown circle; the pieces are chosen so that each
arc's polyline is at most ``arc_tolerance`` longer than the arc.

Scale: every obstacle is registered in a :class:`~pgpp_geo.geometry.world.BoxGrid` of its grown box.
A candidate segment is tested against the obstacles whose boxes meet it, one grid cell's
length of it at a time from its start, and is dropped at its first blocking obstacle: in a
cluttered world most candidates are blocked within a few cells, so the cost follows the
obstacles near each candidate instead of (candidates x obstacles). The candidates are made
and tested in blocks, so memory follows the kept graph. Each pair's test is the same
arithmetic as testing every obstacle at once, so the graph is the same. A world whose
candidate count exceeds :data:`MAX_CANDIDATE_SEGMENTS` is refused before anything large is
allocated (:class:`GraphTooLarge`).

The planner ``plan_optimal`` runs the graph search inside the common frame of a plan
(:func:`pgpp_geo.planning.lifecycle.run_plan`), after growing the obstacles and checking the graph's
size. It records, when a recorder is enabled, one iteration: the graph nodes, the kept
segment edges and the final path (the search itself is too small to animate).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.exact import (
    TOUCH_FRACTION,
    box_slack,
    circle_entries,
    in_box,
    in_disk,
    pair_local,
    point_gaps,
    polygon_gap_at,
    polygon_gaps,
    rectangle_entries,
)
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle, polygon_rings
from pgpp_geo.geometry.world import BoxGrid, World
from pgpp_geo.limits import check_int, check_nonnegative, check_positive, world_size
from pgpp_geo.planning.lifecycle import Outcome, run_plan
from pgpp_geo.planning.recorder import Recorder
from pgpp_geo.planning.result import PlanResult, PlanStatus, endpoint_status

__all__ = ["MAX_CANDIDATE_SEGMENTS", "GraphTooLarge", "candidate_segments", "plan_optimal",
           "shortest_path"]  # fmt: skip

# Default growth of the obstacles and default arc tolerance, in world sizes (the longer side
# of the bounds): 1.3e-4 on the paper's 130 x 90 maps, and the same relative path at any
# scale (an absolute 1e-4 made the "optimum" of a world scaled by 1e-6 19 % too long).
MARGIN_FRACTION = 1e-6
ARC_TOLERANCE_FRACTION = 1e-6
# Smallest margin or arc tolerance accepted, in world sizes: near the rounding of coordinates
# (up to 1e5 world sizes: 2e-11), where a smaller one changes nothing.
MIN_TOLERANCE_FRACTION = 1e-10
# Angular tolerance (rad) for "a crossing lies strictly inside an arc".
_ANGLE_TOL = 1e-12
# How far (rad) an arc round a polygon's corner may run past the corner's cone of outward
# normals: the rounding of tangent angles on a circle as small as the margin (up to about
# 1e-6 rad at the smallest margin), while the overrun enters the grown polygon by only
# margin * (1 - cos) = 5e-7 margins, far inside the touch tolerance.
_CONE_SLACK = 1e-3
# Refuse a world with more candidate segments than this (start, goal and free corners
# pairwise, point-circle tangents, circle-pair bitangents): beyond it the graph takes more
# than about a minute here (memory stays far lower: the candidates are tested in blocks).
# 1000 random circles and rectangles give 2.6 million (10 s, 220 MB peak RSS); 2000 small
# circles 8 million (32-42 s, 280 MB).
MAX_CANDIDATE_SEGMENTS = 10_000_000
# Candidate segments made and tested together: bounds the block's arrays (~100 B each).
_SEGMENT_BLOCK = 2**16
# (segment, obstacle) pairs given one exact test together: bounds its temporaries (~400 B);
# for polygons, (segment, polygon edge) rows.
_PAIR_BLOCK = 2**16


class GraphTooLarge(ParameterError):
    """The world's visibility graph would exceed :data:`MAX_CANDIDATE_SEGMENTS`."""


@dataclass(frozen=True)
class _Grown:
    """Grown obstacles as arrays, and the tests against their open interiors.

    Items of ``grid``: circles ``0 .. C-1``, then rectangles ``C .. C+R-1``, then polygons
    ``C+R .. C+R+P-1``. The tangent circles (``centers``, ``radii``) are the ``C`` circles
    and then, with a margin, one circle of radius margin at each strictly convex polygon
    corner (the grown polygon's arcs).

    A polygon ``P`` grown by ``m > 0`` is ``P`` plus a disk of radius ``m`` (arcs at the
    convex corners, each side moved out by ``m``): a point or segment enters it deeper than
    ``tol`` when its distance to ``P`` is at most ``m - tol`` (``ring`` is ``P``, ``pad``
    ``m - tol``). With ``m = 0``, ``ring`` is ``P`` shrunk by ``tol`` (sides moved in,
    mitred at convex corners and bevelled at reflex ones) and ``pad`` is 0: a path may run
    along a side or through a corner, not through the interior.
    """

    centers: np.ndarray  # (C + K, 2) tangent circle centres
    radii: np.ndarray  # (C + K,) grown radii
    n_circles: int  # C, the circles among them (the rest are polygon corners)
    rect_centers: np.ndarray  # (R, 2)
    rect_axes: np.ndarray  # (R, 2, 2) rows: own x, own y
    rect_half: np.ndarray  # (R, 2) grown half extents
    bounds: tuple[float, float, float, float]
    tol: float
    rect_corners: np.ndarray  # (R, 4, 2) grown corners, counter-clockwise
    ring_xs: np.ndarray  # (V,) the polygons' tested rings end to end (polygon_rings' CSR)
    ring_ys: np.ndarray  # (V,)
    ring_start: np.ndarray  # (P + 1,) int64
    pad: float  # a polygon blocks where the distance to its ring is at most this
    poly_corners: np.ndarray  # (k, 2) the polygons' convex corners as point nodes (m = 0)
    cone: np.ndarray  # (K, 2) each corner circle's outward normals: first angle, width
    corner_vertex: np.ndarray  # (K,) each corner circle's vertex (a row of piece_centers)
    piece_centers: np.ndarray  # (W, 2) the grown polygons' boundary: circles of radius pad
    piece_prev: np.ndarray  # (W,) the vertex before each, in its polygon
    piece_a: np.ndarray  # (E, 2) ... and segments (with m > 0 edge k starts at vertex k)
    piece_b: np.ndarray  # (E, 2)
    side_a: np.ndarray  # (S, 2) with m = 0, the true sides of rectangles and polygons,
    side_b: np.ndarray  # (S, 2) counter-clockwise (for the passages of width 0)
    side_start: np.ndarray  # (items + 1,) int64: grid item k's sides side_start[k]:[k + 1]
    grid: BoxGrid  # over the grown boxes
    slack: float  # rounding pad of the grid's boxes and of the pieces of a segment

    def in_bounds(self, p: np.ndarray) -> np.ndarray:
        xmin, ymin, xmax, ymax = self.bounds
        t = self.tol
        return (
            (p[:, 0] >= xmin - t)
            & (p[:, 0] <= xmax + t)
            & (p[:, 1] >= ymin - t)
            & (p[:, 1] <= ymax + t)
        )

    def points_blocked(self, p: np.ndarray, polygons: bool = True) -> np.ndarray:
        """(n,) bool: inside the open interior (less ``tol``) of a grown shape, or out of bounds.

        ``p`` : (n, 2) float. Only the shapes whose boxes hold a point are tested; the polygons
        only with ``polygons`` (their segment test blocks every segment with an end they block,
        in the same arithmetic, so the ends of candidate segments need not be).
        """
        blocked = ~self.in_bounds(p)
        pt, item = self.grid.point_pairs(p)
        nc = self.n_circles
        on_circle = item < nc
        cp, ck = pt[on_circle], item[on_circle]
        rel = p[cp] - self.centers[ck]
        inner = self.radii[ck] - self.tol
        blocked[cp[in_disk(rel[:, 0], rel[:, 1], inner * inner, strict=True)]] = True
        first_polygon = nc + len(self.rect_half)
        on_rect = ~on_circle if len(self.ring_start) == 1 else ~on_circle & (item < first_polygon)
        rp, rk = pt[on_rect], item[on_rect] - nc
        local = pair_local(p[rp] - self.rect_centers[rk], self.rect_axes[rk])  # (k, 2)
        inner = self.rect_half[rk] - self.tol
        blocked[rp[in_box(local[:, 0], local[:, 1], inner[:, 0], inner[:, 1], strict=True)]] = True
        if polygons and len(self.ring_start) > 1:
            on_polygon = item >= first_polygon
            pp = pt[on_polygon]
            hit = self._polygon_pairs_blocked(p[pp], np.zeros((len(pp), 2)), item[on_polygon])
            blocked[pp[hit]] = True
        return blocked

    def segments_blocked(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(n,) bool: segment ``a[k] b[k]`` enters some grown shape deeper than ``tol``.

        ``a, b`` : (n, 2) float. Each segment is walked in pieces of one grid cell from its
        start; the shapes whose boxes meet a piece are tested (against the whole segment),
        and a segment found blocked is not walked further.
        """
        n = len(a)
        blocked = np.zeros(n, dtype=bool)
        if not len(self.grid.boxes) or not n:
            return blocked
        d = b - a
        length2 = np.einsum("ni,ni->n", d, d)
        length = np.sqrt(length2)
        pieces = np.maximum(1, np.ceil(length / self.grid.cell)).astype(np.int64)
        live = np.arange(n)
        step = 0
        while live.size:
            t0 = step / pieces[live]
            t1 = np.minimum((step + 1) / pieces[live], 1.0)
            p0 = a[live] + t0[:, None] * d[live]
            p1 = a[live] + t1[:, None] * d[live]
            boxes = np.hstack([np.minimum(p0, p1) - self.slack, np.maximum(p0, p1) + self.slack])
            which, item = self.grid.box_pairs(boxes)
            seg = live[which]
            for lo in range(0, len(seg), _PAIR_BLOCK):
                sl = slice(lo, lo + _PAIR_BLOCK)
                hit = self._pairs_blocked(seg[sl], item[sl], a, b)
                blocked[seg[sl][hit]] = True
            step += 1
            live = live[~blocked[live] & (pieces[live] > step)]
        if len(self.side_a):
            free = np.flatnonzero(~blocked)
            blocked[free[self._slits(a[free], b[free])]] = True
        return blocked

    def _slits(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(n,) bool: with margin 0, segment ``a[k] b[k]`` runs along a passage of width 0.

        That is, along a stretch (longer than ``tol``) where it lies within ``tol`` of one
        obstacle's side with that obstacle on its left and of another's (or a bound line's
        outside) on its right: the shapes shrunk by ``tol`` leave it open, the free space
        does not. ``a, b`` : (n, 2) float.
        """
        out = np.zeros(len(a), dtype=bool)
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        boxes = np.hstack([np.minimum(a, b) - self.slack, np.maximum(a, b) + self.slack])
        which, item = self.grid.box_pairs(boxes)
        count = self.side_start[item + 1] - self.side_start[item]
        seg = np.repeat(which, count)
        before = np.cumsum(count) - count
        side = np.repeat(self.side_start[item] - before, count) + np.arange(len(seg))
        q0, q1 = self.side_a[side], self.side_b[side]
        ds, ls, s_a = d[seg], length[seg], a[seg]

        def offset(q: np.ndarray) -> np.ndarray:  # signed distance from the segment's line
            return (ds[:, 0] * (q[:, 1] - s_a[:, 1]) - ds[:, 1] * (q[:, 0] - s_a[:, 0])) / ls

        def along(q: np.ndarray) -> np.ndarray:  # parameter of the projection on the segment
            return np.einsum("ni,ni->n", q - s_a, ds) / (ls * ls)

        with np.errstate(divide="ignore", invalid="ignore"):
            near = (np.abs(offset(q0)) <= self.tol) & (np.abs(offset(q1)) <= self.tol)
            t0, t1 = along(q0), along(q1)
        lo, hi = np.maximum(np.minimum(t0, t1), 0.0), np.minimum(np.maximum(t0, t1), 1.0)
        rows = np.flatnonzero(near & ((hi - lo) * ls > self.tol))
        left = np.einsum("ni,ni->n", q1 - q0, ds) > 0  # the obstacle's interior on the left
        stretches: dict[int, list[tuple[bool, float, float]]] = {}
        for r in rows.tolist():
            stretches.setdefault(int(seg[r]), []).append((bool(left[r]), lo[r], hi[r]))
        xmin, ymin, xmax, ymax = self.bounds
        for k, found in stretches.items():
            (ax, ay), (bx, by), (dx, dy) = a[k], b[k], d[k]
            for value, u, v, outside_left in (
                (xmin, ax, bx, dy > 0), (xmax, ax, bx, dy < 0),
                (ymin, ay, by, dx < 0), (ymax, ay, by, dx > 0),
            ):  # fmt: skip
                if abs(u - value) <= self.tol and abs(v - value) <= self.tol:
                    found.append((bool(outside_left), 0.0, 1.0))
            tol = self.tol / length[k]
            out[k] = any(
                min(h1, h2) - max(l1, l2) > tol
                for s1, l1, h1 in found
                for s2, l2, h2 in found
                if s1 and not s2
            )
        return out

    def _pairs_blocked(
        self, seg: np.ndarray, item: np.ndarray, a: np.ndarray, b: np.ndarray
    ) -> np.ndarray:
        """(k,) bool: segment ``seg[j]`` enters grid item ``item[j]`` deeper than ``tol``.

        That is, it meets the grown shape shrunk by ``tol`` (closed): the pairwise entry
        kernels of :mod:`pgpp_geo.geometry.exact`, whose answer for a pair is the same in any
        batch, so
        the index gives the verdicts of testing every segment against every shape.
        """
        out = np.zeros(len(seg), dtype=bool)
        nc = self.n_circles
        on_circle = item < nc
        if on_circle.any():
            s, k = seg[on_circle], item[on_circle]
            entry = circle_entries(a[s], b[s] - a[s], self.centers[k], self.radii[k], -self.tol)
            out[on_circle] = ~np.isnan(entry)
        first_polygon = nc + len(self.rect_half)
        on_rect = ~on_circle if len(self.ring_start) == 1 else ~on_circle & (item < first_polygon)
        if on_rect.any():
            s, r = seg[on_rect], item[on_rect] - nc
            entry = rectangle_entries(
                a[s], b[s] - a[s], self.rect_centers[r], self.rect_axes[r], self.rect_half[r],
                -self.tol,
            )  # fmt: skip
            out[on_rect] = ~np.isnan(entry)
        if len(self.ring_start) > 1:
            on_polygon = item >= first_polygon
            s = seg[on_polygon]
            out[on_polygon] = self._polygon_pairs_blocked(a[s], b[s] - a[s], item[on_polygon])
        return out

    def _polygon_pairs_blocked(self, a: np.ndarray, d: np.ndarray, item: np.ndarray) -> np.ndarray:
        """(k,) bool: segment ``a[j] + t d[j]`` comes within ``pad`` of polygon ``item[j]``.

        ``a``, ``d`` (k, 2) float (``d[j]`` 0 for a point); ``item`` (k,) grid items.

        :func:`~pgpp_geo.geometry.exact.polygon_gaps`, in blocks of about ``_PAIR_BLOCK``
        (segment, edge) rows; each pair's verdict is the same in any block.
        """
        out = np.zeros(len(item), dtype=bool)
        q = item - self.n_circles - len(self.rect_half)
        start, stop = self.ring_start[q], self.ring_start[q + 1]
        rows_before = np.cumsum(stop - start) - (stop - start)
        lo = 0
        while lo < len(q):
            hi = int(np.searchsorted(rows_before, rows_before[lo] + _PAIR_BLOCK))
            sl = slice(lo, max(hi, lo + 1))
            gaps, _ = polygon_gaps(a[sl], d[sl], self.ring_xs, self.ring_ys, start[sl], stop[sl])
            out[sl] = gaps <= self.pad
            lo = sl.stop
        return out

    def circle_crossings(self, k: int) -> np.ndarray:
        """Angles (rad) where tangent circle ``k`` crosses another shape's boundary or a bound.

        A grown polygon's boundary is among its pieces: the circles of radius ``pad`` about
        its vertices and its sides moved out by ``pad`` (with ``m = 0``, its ring's sides).
        A polygon corner's own circle leaves out itself and the two sides at its corner: it
        touches them where its cone of outward normals ends (the arcs are held to the cone).
        """
        c, r = self.centers[k], self.radii[k]
        nc = self.n_circles
        angles: list[np.ndarray] = []
        # Other circles.
        others = np.arange(nc) != k
        angles += _circle_crossings(c, r, self.centers[:nc][others], self.radii[:nc][others])
        # Rectangle edges.
        if len(self.rect_half):
            corners = self.rect_corners
            a = corners.reshape(-1, 2)
            b = np.roll(corners, -1, axis=1).reshape(-1, 2)
            angles += _segment_crossings(c, r, a, b)
        if len(self.ring_start) > 1:
            circles = np.ones(len(self.piece_centers), dtype=bool)
            sides = np.ones(len(self.piece_a), dtype=bool)
            if k >= nc:
                vertex = self.corner_vertex[k - nc]
                circles[vertex] = False
                sides[[vertex, self.piece_prev[vertex]]] = False
            radii = np.full(int(circles.sum()), self.pad)
            angles += _circle_crossings(c, r, self.piece_centers[circles], radii)
            angles += _segment_crossings(c, r, self.piece_a[sides], self.piece_b[sides])
        # Bound lines x = const and y = const.
        xmin, ymin, xmax, ymax = self.bounds
        for x in (xmin, xmax):
            s = (x - c[0]) / r
            if abs(s) < 1:
                angles.append(np.array([math.acos(s), -math.acos(s)]))
        for y in (ymin, ymax):
            s = (y - c[1]) / r
            if abs(s) < 1:
                angles.append(np.array([math.asin(s), math.pi - math.asin(s)]))
        return np.concatenate(angles) if angles else np.empty(0)


def _circle_crossings(
    c: np.ndarray, r: float, centers: np.ndarray, radii: np.ndarray
) -> list[np.ndarray]:
    """Angles (rad) where the circle ``(c, r)`` crosses circles ``centers`` (n, 2), ``radii``."""
    rel = centers - c
    d = np.linalg.norm(rel, axis=1)
    hit = (d > np.abs(r - radii)) & (d < r + radii)
    if not hit.any():
        return []
    phi = np.arctan2(rel[hit, 1], rel[hit, 0])
    gamma = np.arccos(np.clip((d[hit] ** 2 + r**2 - radii[hit] ** 2) / (2 * d[hit] * r), -1.0, 1.0))
    return [phi + gamma, phi - gamma]


def _segment_crossings(c: np.ndarray, r: float, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """Angles (rad) where the circle ``(c, r)`` crosses segments ``a``-``b`` (n, 2) each.

    The roots of ``|a + t (b - a) - c| = r`` in t in [0, 1].
    """
    e = b - a
    f = a - c
    qa = np.einsum("ni,ni->n", e, e)
    qb = 2 * np.einsum("ni,ni->n", e, f)
    qc = np.einsum("ni,ni->n", f, f) - r**2
    disc = qb**2 - 4 * qa * qc
    ok = disc > 0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    angles = []
    for sign in (-1.0, 1.0):
        t = (-qb + sign * sq) / (2 * qa)
        sel = ok & (t >= 0) & (t <= 1)
        p = a[sel] + t[sel, None] * e[sel] - c
        angles.append(np.arctan2(p[:, 1], p[:, 0]))
    return angles


def _shrunk_ring(points: np.ndarray, tol: float, name: str) -> np.ndarray:
    """A counter-clockwise ring ``points`` (n, 2) with every side moved in by ``tol``.

    Mitred at the convex corners (there exactly the points ``tol`` deep), bevelled at the
    reflex ones (two points, so nothing deeper than ``tol`` is left out). Returns (n', 2);
    a ring whose features are finer than ``tol`` does not shrink to a simple one, which is
    a ParameterError naming the polygon ``name``.
    """
    e_in = points - np.roll(points, 1, axis=0)  # side into each vertex
    e_out = np.roll(e_in, -1, axis=0)
    n_in = np.stack([-e_in[:, 1], e_in[:, 0]], axis=1) / np.hypot(*e_in.T)[:, None]  # inward
    n_out = np.stack([-e_out[:, 1], e_out[:, 0]], axis=1) / np.hypot(*e_out.T)[:, None]
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    mitre = points + tol * (n_in + n_out) / (1 + np.einsum("ni,ni->n", n_in, n_out))[:, None]
    reflex = cross < 0
    ring = np.where(reflex[:, None, None], np.stack([points + tol * n_in, points + tol * n_out], 1),
                    np.stack([mitre, mitre], 1))  # fmt: skip
    keep = np.stack([np.ones(len(points), dtype=bool), reflex], axis=1)
    ring = ring[keep]
    shape = shapely.Polygon(ring)
    if not (shape.exterior.is_simple and shape.exterior.is_ccw and shape.area > 0):
        raise ParameterError(
            f"optimal: polygon {name} has features finer than the touch tolerance {tol:.3g} "
            "of margin 0; give a margin > 0"
        )
    return ring


def _grow_polygons(polygons: list[Polygon], margin: float, tol: float) -> dict[str, Any]:
    """The polygons' fields of :class:`_Grown` (see there) and their grown boxes, (P, 4)."""
    xs, ys, start = polygon_rings(polygons)
    points = np.column_stack([xs, ys])
    count = np.diff(start)
    index = np.arange(len(xs))
    first, last = np.repeat(start[:-1], count), np.repeat(start[1:] - 1, count)
    prev = np.where(index == first, last, index - 1)
    following = np.where(index == last, first, index + 1)
    e_in, e_out = points - points[prev], points[following] - points
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    convex = cross > 0  # strictly: a straight corner is no bend
    boxes = np.array([o.bounds for o in polygons], dtype=float).reshape(-1, 4)
    empty, no_index = np.empty((0, 2)), np.empty(0, dtype=np.int64)
    if margin == 0:
        rings = [_shrunk_ring(o.points, tol, o.id or str(k)) for k, o in enumerate(polygons)]
        ring_start = np.cumsum([0] + [len(r) for r in rings])
        ring = np.concatenate(rings) if rings else empty
        ends = np.concatenate([np.roll(r, -1, axis=0) for r in rings]) if rings else empty
        return {
            "ring_xs": ring[:, 0].copy(), "ring_ys": ring[:, 1].copy(), "ring_start": ring_start,
            "pad": 0.0, "poly_corners": points[convex], "cone": empty, "corner_vertex": no_index,
            "piece_centers": empty, "piece_prev": no_index, "piece_a": ring, "piece_b": ends,
            "boxes": boxes,
        }  # fmt: skip
    # Outward normals of the sides (counter-clockwise rings: to the right).
    normal = np.stack([e_out[:, 1], -e_out[:, 0]], axis=1) / np.hypot(*e_out.T)[:, None]
    angle_out = np.arctan2(normal[:, 1], normal[:, 0])
    dot = np.einsum("ni,ni->n", e_in, e_out)
    pad = margin - tol
    return {
        "ring_xs": xs, "ring_ys": ys, "ring_start": start, "pad": pad, "poly_corners": empty,
        "cone": np.column_stack([angle_out[prev], np.arctan2(cross, dot)])[convex],
        "corner_vertex": index[convex], "piece_centers": points, "piece_prev": prev,
        "piece_a": points + pad * normal, "piece_b": points[following] + pad * normal,
        "boxes": boxes + np.array([-margin, -margin, margin, margin]),
    }  # fmt: skip


def _grow(world: World, margin: float) -> _Grown:
    circles = [o for o in world.obstacles if isinstance(o, Circle)]
    rects = [o for o in world.obstacles if isinstance(o, Rectangle)]
    polygons = [o for o in world.obstacles if isinstance(o, Polygon)]
    # With margin 0, tangents touch and sides are walked along: the tolerance is that of the
    # smallest margin accepted.
    tol = margin * TOUCH_FRACTION if margin > 0 else (
        TOUCH_FRACTION * MIN_TOLERANCE_FRACTION * world_size(world.bounds))  # fmt: skip
    grown = _grow_polygons(polygons, margin, tol)
    poly_boxes = grown.pop("boxes")
    centers = np.array([o.center for o in circles], dtype=float).reshape(-1, 2)
    radii = np.array([o.radius + margin for o in circles], dtype=float)
    rect_centers = np.array([o.center for o in rects], dtype=float).reshape(-1, 2)
    rect_axes = np.array([o.axes for o in rects], dtype=float).reshape(-1, 2, 2)
    rect_half = np.array([o.size for o in rects], dtype=float).reshape(-1, 2) / 2 + margin
    signs = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    local = signs[None, :, :] * rect_half[:, None, :]  # (R, 4, 2)
    corners = rect_centers[:, None, :] + np.einsum("rkj,rji->rki", local, rect_axes)
    boxes = np.vstack(
        [
            np.hstack([centers - radii[:, None], centers + radii[:, None]]),
            np.hstack([corners.min(axis=1), corners.max(axis=1)]),
            poly_boxes,
        ]
    )
    slack = box_slack(*world.bounds, *boxes.ravel().tolist())
    # The exact tests round within a few ulps of the true shapes: pad the boxes well above.
    grid = BoxGrid(boxes + np.array([-slack, -slack, slack, slack]), world.bounds)
    corner_centers = grown["piece_centers"][grown["corner_vertex"]]
    # With margin 0, every side of a rectangle or polygon, by grid item (circles have none).
    side_a = np.empty((0, 2))
    side_start = np.zeros(1, dtype=np.int64)
    if margin == 0 and (rects or polygons):
        side_a = np.vstack([corners.reshape(-1, 2), *(o.points for o in polygons)])
        counts = [0] * len(circles) + [4] * len(rects) + [len(o.vertices) for o in polygons]
        side_start = np.cumsum([0, *counts])
    ends = [np.roll(corners, -1, axis=1).reshape(-1, 2)]
    ends += [np.roll(o.points, -1, axis=0) for o in polygons]
    side_b = np.vstack(ends) if len(side_a) else side_a
    return _Grown(
        centers=np.vstack([centers, corner_centers]) if len(corner_centers) else centers,
        radii=np.concatenate([radii, np.full(len(corner_centers), margin)]),
        n_circles=len(circles),
        rect_centers=rect_centers,
        rect_axes=rect_axes,
        rect_half=rect_half,
        bounds=world.bounds,
        tol=tol,
        rect_corners=corners,
        grid=grid,
        slack=slack,
        side_a=side_a,
        side_b=side_b,
        side_start=side_start,
        **grown,
    )


def _clearance(world: World, point: tuple[float, float]) -> float:
    """Exact distance from ``point`` to the nearest obstacle (inf without obstacles)."""
    shapes = [o for o in world.obstacles if not isinstance(o, Polygon)]
    polygons = [o for o in world.obstacles if isinstance(o, Polygon)]
    gap = math.inf
    if shapes:
        circle = np.array([isinstance(o, Circle) for o in shapes])
        axes = np.array([(1.0, 0.0) if isinstance(o, Circle) else o.axes[0] for o in shapes])
        gaps = point_gaps(
            np.asarray(point, dtype=float),
            np.array([o.center for o in shapes], dtype=float),
            circle,
            np.array([o.radius if isinstance(o, Circle) else 0.0 for o in shapes]),
            np.array([(0.0, 0.0) if isinstance(o, Circle) else o.size for o in shapes]) / 2,
            axes[:, 0],
            axes[:, 1],
        )
        gap = float(gaps.min())
    x, y = float(point[0]), float(point[1])
    for o in polygons:
        xs, ys = o.points.T.tolist()
        gap = min(gap, polygon_gap_at(x, y, 0.0, 0.0, xs, ys, 0, len(xs))[0])
    return gap


def _unit(theta: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


@dataclass
class _Graph:
    """Visibility graph: node coordinates, each node's circle (or -1) and angle, edges.

    Edge ``e`` joins ``edge_u[e]`` and ``edge_v[e]``; segments come first, in candidate
    order, then the arcs circle by circle.
    """

    xy: np.ndarray  # (n, 2)
    circle: np.ndarray  # (n,) int, -1 for start, goal and corners
    angle: np.ndarray  # (n,) float, angle on its circle (nan otherwise)
    edge_u: np.ndarray  # (e,) int
    edge_v: np.ndarray  # (e,) int
    edge_length: np.ndarray  # (e,) float
    edge_arc: np.ndarray  # (e,) float: the arc's angle, nan for a segment

    @property
    def edge_count(self) -> int:
        return len(self.edge_u)

    def edge(self, e: int) -> tuple[int, int, float, float]:
        """``(u, v, length, arc angle or nan)`` of edge ``e``."""
        return (
            int(self.edge_u[e]),
            int(self.edge_v[e]),
            float(self.edge_length[e]),
            float(self.edge_arc[e]),
        )


def _free_points(g: _Grown, world: World) -> np.ndarray:
    """Point nodes, (p, 2) float: 0 the start, 1 the goal, then the free grown corners.

    The rectangles' corners, then (with margin 0) the polygons' convex corners.
    """
    corners = g.rect_corners.reshape(-1, 2)
    if len(g.poly_corners):
        corners = np.vstack([corners, g.poly_corners])
    corners = corners[~g.points_blocked(corners)]
    return np.vstack([np.asarray(world.start, dtype=float), np.asarray(world.goal, float), corners])


def candidate_segments(world: World, margin: float | None = None) -> int:
    """How many candidate segments the visibility graph of ``world`` tests, at most.

    The obstacles are grown by ``margin`` (default :data:`MARGIN_FRACTION` world sizes).

    Start, goal and the free grown corners pairwise (``p (p - 1) / 2``), each of them to each
    grown circle's two tangent points (``2 p c``), and the four bitangents of every circle
    pair (``2 c (c - 1)``; fewer where circles overlap). A polygon's convex corners count as
    circles (with margin 0, as corners). Cheap: no candidate is built.
    """
    margin, _ = _resolve(world, margin, None)
    return _candidate_count(world, _grow(world, margin))


def _candidate_count(world: World, g: _Grown) -> int:
    p, c = len(_free_points(g, world)), len(g.radii)
    return p * (p - 1) // 2 + 2 * p * c + 2 * c * (c - 1)


# One block of candidate segments: (point id or -1, circle or -1, angle or nan) of each end.
_Ends = tuple[np.ndarray, np.ndarray, np.ndarray]


def _candidate_groups(points: np.ndarray, g: _Grown) -> Iterator[tuple[_Ends, _Ends]]:
    """Candidate segments in groups of at most about ``_SEGMENT_BLOCK``, as ``(a, b)`` ends.

    The order is fixed (it numbers the graph's nodes): point pairs row by row, then for each
    circle its tangents from every point (one side, then the other), then for each circle
    its bitangents to every later circle (outer +, outer -, inner +, inner -).
    """
    nan = np.nan
    n_points = len(points)
    rows_per_group = max(1, _SEGMENT_BLOCK // max(n_points, 1))
    for i0 in range(0, n_points, rows_per_group):
        i1 = min(n_points, i0 + rows_per_group)
        iu = np.repeat(np.arange(i0, i1), n_points - 1 - np.arange(i0, i1))
        ju = np.concatenate([np.arange(i + 1, n_points) for i in range(i0, i1)])
        if len(iu):
            none = np.full(len(iu), -1)
            yield (iu, none, np.full(len(iu), nan)), (ju, none, np.full(len(iu), nan))
    n_circles = len(g.radii)
    for k in range(n_circles):
        rel = points - g.centers[k]
        d = np.linalg.norm(rel, axis=1)
        ok = d > g.radii[k]
        phi = np.arctan2(rel[ok, 1], rel[ok, 0])
        gamma = np.arccos(g.radii[k] / d[ok])
        ids = np.flatnonzero(ok)
        for sign in (-1.0, 1.0):
            yield (
                (ids, np.full(len(ids), -1), np.full(len(ids), nan)),
                (np.full(len(ids), -1), np.full(len(ids), k), phi + sign * gamma),
            )
    for k in range(n_circles - 1):
        m = np.arange(k + 1, n_circles)
        rel = g.centers[m] - g.centers[k]
        # sqrt(rel . rel) by BLAS dot, and libm's atan2 and acos: pair by pair the same
        # numbers as np.linalg.norm and math on one pair (numpy's own einsum, arctan2 and
        # arccos round differently in the last bit).
        d = np.sqrt(np.vecdot(rel, rel))
        rk, rm = g.radii[k], g.radii[m]
        outer = d > np.abs(rk - rm)  # outer bitangents: same normal on both circles
        if not outer.any():
            continue
        inner = (d > rk + rm)[outer]  # inner bitangents (opposite normals): a subset
        m, rel, d, rm = m[outer], rel[outer], d[outer], rm[outer]
        phi = np.array(list(map(math.atan2, rel[:, 1].tolist(), rel[:, 0].tolist())))
        go = np.array(list(map(math.acos, ((rk - rm) / d).tolist())))
        gi = np.zeros(len(m))
        gi[inner] = list(map(math.acos, ((rk + rm[inner]) / d[inner]).tolist()))
        ang_k = np.stack([phi + go, phi - go, phi + gi, phi - gi], axis=1)  # (m, 4)
        ang_m = np.stack([phi + go, phi - go, phi + gi + math.pi, phi - gi + math.pi], axis=1)
        valid = np.stack([np.ones_like(inner), np.ones_like(inner), inner, inner], axis=1)
        count = int(valid.sum())
        none = np.full(count, -1)
        yield (
            (none, np.full(count, k), ang_k[valid]),
            (none, np.repeat(m, valid.sum(axis=1)), ang_m[valid]),
        )


def _build_graph(world: World, g: _Grown) -> _Graph:
    points = _free_points(g, world)  # point nodes: 0 start, 1 goal, then corners
    n_points = len(points)
    nan = np.nan

    def coords(pid: np.ndarray, cir: np.ndarray, ang: np.ndarray) -> np.ndarray:
        on_circle = cir >= 0
        xy = np.empty((len(pid), 2))
        xy[~on_circle] = points[pid[~on_circle]]
        c = cir[on_circle]
        xy[on_circle] = g.centers[c] + g.radii[c, None] * _unit(ang[on_circle])
        return xy

    # Test the candidates block by block; keep only the visible ones (in order).
    kept: list[tuple[_Ends, _Ends, np.ndarray, np.ndarray]] = []
    pending: list[tuple[_Ends, _Ends]] = []
    pending_size = 0

    def flush() -> None:
        nonlocal pending, pending_size
        if not pending:
            return
        ends_a = tuple(np.concatenate(x) for x in zip(*(e[0] for e in pending), strict=True))
        ends_b = tuple(np.concatenate(x) for x in zip(*(e[1] for e in pending), strict=True))
        xa, xb = coords(*ends_a), coords(*ends_b)
        keep = ~(g.points_blocked(xa, polygons=False) | g.points_blocked(xb, polygons=False))
        keep[keep] = ~g.segments_blocked(xa[keep], xb[keep])
        kept.append(
            (tuple(x[keep] for x in ends_a), tuple(x[keep] for x in ends_b), xa[keep], xb[keep])
        )
        pending, pending_size = [], 0

    for ends_a, ends_b in _candidate_groups(points, g):
        pending.append((ends_a, ends_b))
        pending_size += len(ends_a[0])
        if pending_size >= _SEGMENT_BLOCK:
            flush()
    flush()
    pid_a, cir_a, ang_a = (np.concatenate(x) for x in zip(*(k[0] for k in kept), strict=True))
    pid_b, cir_b, ang_b = (np.concatenate(x) for x in zip(*(k[1] for k in kept), strict=True))
    xa = np.concatenate([k[2] for k in kept])
    xb = np.concatenate([k[3] for k in kept])

    # Nodes: point nodes, then one node per kept tangent end.
    xy = [points]
    circle = [np.full(n_points, -1)]
    angle = [np.full(n_points, nan)]
    next_id = n_points

    def node_ids(pid: np.ndarray, cir: np.ndarray, ang: np.ndarray, xyz: np.ndarray) -> np.ndarray:
        nonlocal next_id
        ids = pid.copy()
        on_circle = cir >= 0
        count = int(on_circle.sum())
        ids[on_circle] = np.arange(next_id, next_id + count)
        next_id += count
        xy.append(xyz[on_circle])
        circle.append(cir[on_circle])
        angle.append(np.mod(ang[on_circle], 2 * math.pi))
        return ids

    ua = node_ids(pid_a, cir_a, ang_a, xa)
    ub = node_ids(pid_b, cir_b, ang_b, xb)
    lengths = np.linalg.norm(xa - xb, axis=1)
    edge_u, edge_v, edge_length = [ua], [ub], [lengths]
    edge_arc = [np.full(len(ua), nan)]

    all_xy = np.vstack(xy)
    all_circle = np.concatenate(circle)
    all_angle = np.concatenate(angle)
    two_pi = 2 * math.pi
    # The nodes of each circle, ascending (a stable sort keeps the node order within one).
    by_circle = np.argsort(all_circle, kind="stable")
    cuts = np.searchsorted(all_circle[by_circle], np.arange(len(g.radii) + 1))
    for k in range(len(g.radii)):
        ids = by_circle[cuts[k] : cuts[k + 1]]
        if len(ids) < 2:
            continue
        ids = ids[np.argsort(all_angle[ids], kind="stable")]
        theta = all_angle[ids]
        delta = np.mod(np.roll(theta, -1) - theta, two_pi)
        delta[-1] = np.mod(theta[0] - theta[-1], two_pi)  # wrap-around arc
        crossings = g.circle_crossings(k)
        rel = np.mod(crossings[None, :] - theta[:, None], two_pi)  # (arcs, crossings)
        crossed = ((rel > _ANGLE_TOL) & (rel < delta[:, None] - _ANGLE_TOL)).any(axis=1)
        mid = g.centers[k] + g.radii[k] * _unit(theta + delta / 2)
        ok = ~crossed & ~g.points_blocked(mid)
        if k >= g.n_circles:  # a polygon's corner: the arc within its outward normals
            first, width = g.cone[k - g.n_circles]
            offset = np.mod(theta - first + _CONE_SLACK, two_pi) - _CONE_SLACK
            ok &= offset + delta <= width + _CONE_SLACK
        edge_u.append(ids[ok])
        edge_v.append(np.roll(ids, -1)[ok])
        edge_length.append(g.radii[k] * delta[ok])
        edge_arc.append(delta[ok])
    return _Graph(
        all_xy,
        all_circle,
        all_angle,
        np.concatenate(edge_u).astype(np.int64),
        np.concatenate(edge_v).astype(np.int64),
        np.concatenate(edge_length),
        np.concatenate(edge_arc),
    )


def _dijkstra(graph: _Graph) -> tuple[list[int] | None, float, int]:
    """Shortest path 0 -> 1 as a list of edge indices; its length; nodes settled."""
    n = len(graph.xy)
    # Adjacency in CSR form, each node's entries in edge order (u's side before v's), as
    # appending edge by edge would give: ties then break the same way.
    m = graph.edge_count
    src = np.empty(2 * m, dtype=np.int64)
    dst = np.empty(2 * m, dtype=np.int64)
    src[0::2], src[1::2] = graph.edge_u, graph.edge_v
    dst[0::2], dst[1::2] = graph.edge_v, graph.edge_u
    order = np.argsort(src, kind="stable")
    offsets = np.searchsorted(src[order], np.arange(n + 1)).tolist()
    neighbours = dst[order].tolist()
    weights = np.repeat(graph.edge_length, 2)[order].tolist()
    edge_of = (order // 2).tolist()
    dist = [math.inf] * n
    via = [-1] * n
    done = [False] * n
    dist[0] = 0.0
    heap = [(0.0, 0)]
    settled = 0
    while heap:
        du, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        settled += 1
        if u == 1:
            break
        for j in range(offsets[u], offsets[u + 1]):
            v, w = neighbours[j], weights[j]
            if du + w < dist[v]:
                dist[v] = du + w
                via[v] = edge_of[j]
                heapq.heappush(heap, (du + w, v))
    if not done[1]:
        return None, math.inf, settled
    route: list[int] = []
    node = 1
    while node != 0:
        e = via[node]
        route.append(e)
        u, v = int(graph.edge_u[e]), int(graph.edge_v[e])
        node = u if v == node else v
    route.reverse()
    return route, float(dist[1]), settled


def _arc_polyline(
    center: np.ndarray, radius: float, theta0: float, delta: float, arc_tolerance: float
) -> np.ndarray:
    """Inner vertices of the circumscribed polygon of an arc, (k, 2) float.

    The arc runs counter-clockwise from ``theta0`` by ``delta``. With ``n`` pieces of angle
    ``s = delta / n``, the polyline consists of tangents at ``theta0 + j s`` meeting at radius
    ``radius / cos(s / 2)``; it exceeds the arc by ``radius (2 n tan(s/2) - delta)``, about
    ``radius delta s^2 / 12``, so ``n`` is chosen to keep that below ``arc_tolerance``.
    """
    if delta <= 0:
        return np.empty((0, 2))
    n = max(1, math.ceil(delta * math.sqrt(radius * delta / (12 * arc_tolerance))))
    while radius * (2 * n * math.tan(delta / (2 * n)) - delta) > arc_tolerance:
        n += 1
    s = delta / n
    theta = theta0 + s * (np.arange(n) + 0.5)
    return center + radius / math.cos(s / 2) * _unit(theta)


def _polyline(
    world: World, graph: _Graph, route: list[int], g: _Grown, arc_tolerance: float
) -> np.ndarray:
    pieces = [np.asarray(world.start, dtype=float)[None]]
    node = 0
    for e in route:
        u, v, _, delta = graph.edge(e)
        other = v if u == node else u
        if not math.isnan(delta):
            k = int(graph.circle[u])
            inner = _arc_polyline(g.centers[k], g.radii[k], graph.angle[u], delta, arc_tolerance)
            pieces.append(inner if node == u else inner[::-1])
        pieces.append(graph.xy[other][None])
        node = other
    path = np.vstack(pieces)
    path[-1] = world.goal  # exactly the goal (node 1 is the goal itself; guard against rounding)
    # Duplicate consecutive points come from zero-length edges; drop them.
    step = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return np.vstack([path[:1], path[1:][step > 0]]) if len(path) > 1 else path


def _resolve(
    world: World, margin: float | None, arc_tolerance: float | None
) -> tuple[float, float]:
    """``margin`` and ``arc_tolerance`` checked, None replaced by the world-relative default."""
    size = world_size(world.bounds)
    margin = MARGIN_FRACTION * size if margin is None else margin
    if arc_tolerance is None:
        arc_tolerance = ARC_TOLERANCE_FRACTION * size
    checked: dict[str, float] = {}
    for name, value in (("margin", margin), ("arc_tolerance", arc_tolerance)):
        # Margin 0 is the infimum itself (a path touching obstacles); between 0 and the
        # smallest margin, nothing is gained below rounding, and an arc tolerance of 5e-324
        # asked for 1e162 polyline pieces.
        value = check_nonnegative(name, value) if name == "margin" else check_positive(name, value)
        if 0 < value < MIN_TOLERANCE_FRACTION * size:
            raise ParameterError(
                f"{name}: must be >= {MIN_TOLERANCE_FRACTION:g} world sizes "
                f"({MIN_TOLERANCE_FRACTION * size:.3g} here), got {value!r}"
            )
        checked[name] = value
    return checked["margin"], checked["arc_tolerance"]


def _prepare(world: World, margin: float) -> tuple[_Grown, float]:
    """The grown obstacles and the margin used; GraphTooLarge for a graph beyond the limit.

    Needs a free start and goal.
    """
    # A start or goal closer than 2 margins to an obstacle would sit inside a grown shape:
    # shrink the margin so both stay outside, by half their clearance.
    clearance = min(_clearance(world, world.start), _clearance(world, world.goal))
    used_margin = min(margin, clearance / 2)
    g = _grow(world, used_margin)
    _check_size(world, g)
    return g, used_margin


def _solve(
    world: World, g: _Grown, used_margin: float, arc_tolerance: float
) -> tuple[np.ndarray | None, float, int, _Graph, float]:
    graph = _build_graph(world, g)
    route, length, settled = _dijkstra(graph)
    if route is None:
        return None, math.inf, settled, graph, used_margin
    return _polyline(world, graph, route, g, arc_tolerance), length, settled, graph, used_margin


def _check_size(world: World, g: _Grown) -> None:
    """Refuse, before building anything large, a graph beyond MAX_CANDIDATE_SEGMENTS."""
    count = _candidate_count(world, g)
    if count > MAX_CANDIDATE_SEGMENTS:
        name = f"world {world.name!r}" if world.name else "world"
        points, circles = len(_free_points(g, world)), len(g.radii)
        corners = circles - g.n_circles
        grown = f", of them {corners:,} polygon corners grown by the margin" if corners else ""
        raise GraphTooLarge(
            f"optimal: {name} needs {count:,} candidate segments ({points:,} endpoints and "
            f"free corners, {circles:,} circles{grown}); the limit is MAX_CANDIDATE_SEGMENTS = "
            f"{MAX_CANDIDATE_SEGMENTS:,} (refused before building the graph)"
        )


def shortest_path(
    world: World, *, margin: float | None = None, arc_tolerance: float | None = None
) -> tuple[np.ndarray | None, float]:
    """The shortest collision-free path, on obstacles grown by ``margin``.

    Parameters
    ----------
    world : World
    margin : float, optional
        Growth of every obstacle (circle radius, rectangle half extents, a disk about a
        polygon); reduced to half the start's or goal's clearance when either is closer than
        that. Default :data:`MARGIN_FRACTION` times the world's size (the longer side of the
        bounds). 0 for the infimum (paths touching obstacles; module notes), else at least
        :data:`MIN_TOLERANCE_FRACTION` world sizes.
    arc_tolerance : float, optional
        Largest excess length of the polyline over each arc it replaces. Default
        :data:`ARC_TOLERANCE_FRACTION` times the world's size.

    Returns
    -------
    path : (n, 2) float or None
        Polyline from exactly the start to exactly the goal, or None when the start or goal
        is not free or no path exists.
    length : float
        Exact length of the shortest path around the grown obstacles (arcs as arcs), which
        exceeds the true infimum by O(margin); ``inf`` without a path.

    Raises
    ------
    GraphTooLarge
        (a ParameterError) The graph would test more than :data:`MAX_CANDIDATE_SEGMENTS`
        candidate segments (10 million: about 2,200 circles alone, or about 4,500 free
        rectangle corners; :func:`candidate_segments` counts them); checked before anything
        large is allocated. Here 1,000 random circles and rectangles (2.6 million candidates)
        take about 10 s and 220 MB, 2,000 small circles (8 million) 32-42 s and 280 MB;
        polygons cost more a candidate (an exact test an edge): 50 random polygons in
        130 x 90 (210,000 candidates) about 7 s.
    ParameterError
        With margin 0, a polygon with features finer than the touch tolerance (its sides
        moved in by it cross).

    Examples
    --------
    >>> from pgpp_geo.geometry.shapes import Circle
    >>> w = World((-20, -20, 20, 20), (-10, 0), (10, 0), (Circle((0, 0), 5),))
    >>> path, length = shortest_path(w)
    >>> round(length, 2)  # 2 sqrt(10^2 - 5^2) + 5 (pi - 2 arccos(1/2)) = 22.5565
    22.56
    """
    margin, arc_tolerance = _resolve(world, margin, arc_tolerance)
    if endpoint_status(world) is not None:
        return None, math.inf
    path, length, *_ = _solve(world, *_prepare(world, margin), arc_tolerance)
    return path, length


def plan_optimal(
    world: World,
    *,
    seed: int | None = None,
    max_iterations: int | None = None,
    recorder: Recorder | None = None,
    margin: float | None = None,
    arc_tolerance: float | None = None,
) -> PlanResult:
    """Planner wrapper around :func:`shortest_path` (deterministic; ``seed`` is only echoed).

    ``iterations`` counts the nodes Dijkstra settled. ``max_iterations`` is accepted for the
    common signature (an int >= 1, as for every planner) and ignored: the search is complete
    and its size is bounded before it starts (:class:`GraphTooLarge`). ``extra`` holds
    ``exact_length`` (arcs as arcs), ``margin`` (as used), ``nodes`` and ``edges``; with
    ``NO_PATH``, ``reason``: what was searched (obstacles grown by the margin close gaps
    narrower than twice it, so it is not a proof for the exact world). ``time_s`` includes
    the growth and the size check, which precede the recording.

    Raises
    ------
    GraphTooLarge
        As :func:`shortest_path`; before the recorder hears of the plan.
    """
    if max_iterations is not None:
        check_int("max_iterations", max_iterations, 1)
    margin, arc_tolerance = _resolve(world, margin, arc_tolerance)
    # Grow (and maybe refuse) before the frame begins the recording: a refused plan records
    # nothing. The frame itself ends a plan whose start or goal is not free. The growth is
    # part of the plan's time.
    t0 = time.perf_counter()
    prepared = _prepare(world, margin) if endpoint_status(world) is None else None
    setup_s = time.perf_counter() - t0

    def search(recorder: Recorder | None) -> Outcome:
        assert prepared is not None  # run_plan searches only between free ends
        path, length, settled, graph, used_margin = _solve(world, *prepared, arc_tolerance)
        if recorder is not None:
            recorder.set_iteration(0)
            recorder.points("optimal/nodes", graph.xy)
            segments = np.isnan(graph.edge_arc)
            pairs = np.stack([graph.edge_u[segments], graph.edge_v[segments]], axis=1)
            recorder.lines("optimal/visibility", [graph.xy[pair] for pair in pairs])
            recorder.scalars({"nodes": float(len(graph.xy)), "settled": float(settled)})
        extra: dict[str, object] = {
            "exact_length": None if path is None else length,
            "margin": used_margin,
            "nodes": len(graph.xy),
            "edges": graph.edge_count,
        }
        if path is None:
            extra["reason"] = (
                f"no path around the obstacles grown by the margin {used_margin:.3g} "
                f"(gaps narrower than {2 * used_margin:.3g} are closed)"
            )
        return Outcome(path, PlanStatus.NO_PATH, settled, {"extra": extra})

    return run_plan(world, "optimal", search, seed=seed, recorder=recorder, setup_s=setup_s)
