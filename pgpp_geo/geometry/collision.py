"""Exact path validation with python-fcl: point and segment checks, clearance, first contact.

Every 2-D shape is modelled as a prism of the same z-extent: circles as ``fcl.Sphere`` (its
cross-section at z = 0 is the circle, and a prism meets a sphere first at z = 0), rectangles
as ``fcl.Box`` rotated about z, polygons as the box of their bounds (a conservative stand-in,
see :meth:`CollisionChecker._geometry`), and a path segment as a thin box lying along it.
fcl finds the obstacles a segment may meet; the rest is exact closed form (the kernels of
:mod:`pgpp_geo.geometry.exact`): each fcl hit confirmed or rejected, the first point of
contact along a segment, which fcl does not report (ray-circle, slabs for rectangles, edge
crossings and vertex passes for polygons); leaving the bounds; and the clearance, because
fcl's box-box distance is unreliable for a segment parallel to a rectangle's side (it can
return a corner's distance instead of a face's: axis-parallel segments on a 0.1 grid
against axis-aligned boxes gave 468 wrong of 707 on the box's symmetry axis and 14 of 1,738
off it, errors up to 1.3), while fcl's collision verdict held on every one of 16,355 such
degenerate cases.

Scale: fcl's broad-phase tree finds the obstacles a segment touches; a point is tested
against the obstacles whose boxes hold it (the world's grid, :meth:`World.point_free`); and
the exact clearance of a path's segment is computed only to its candidate obstacles (an
STRtree of the obstacles' boxes, queried within the required clearance or an upper bound on
the nearest gap, whichever is larger), in blocks of bounded size. The results are those of
every segment against every obstacle, to the last bit (tests/test_collision.py checks it).

Examples
--------
>>> from pgpp_geo import Circle, World
>>> world = World((0, 0, 10, 10), (1, 1), (9, 9), (Circle((5, 5), 1, id="c"),))
>>> checker = checker_for(world)
>>> checker.segment_free((1, 1), (9, 1))
True
>>> v = validate_path(world, np.array([[1.0, 5.0], [9.0, 5.0]]))
>>> v.valid, v.hits[0].obstacle_ids, v.hits[0].contact
(False, ('c',), (4.0, 5.0))

A polygon need not be convex; touching its boundary is a collision:

>>> from pgpp_geo.geometry.shapes import Polygon
>>> u = Polygon([(2, 2), (8, 2), (8, 8), (6, 8), (6, 4), (4, 4), (4, 8), (2, 8)], id="u")
>>> world = World((0, 0, 10, 10), (1, 1), (9, 9), (u,))
>>> validate_path(world, np.array([[5.0, 9.0], [5.0, 5.0]])).valid  # into the U's slot
True
>>> validate_path(world, np.array([[5.0, 9.0], [5.0, 4.0]])).hits[0].contact  # onto its floor
(5.0, 4.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import fcl
import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry.exact import (
    box_slack,
    circle_entry,
    polygon_entry,
    polygon_gaps,
    rectangle_entry,
    segment_gaps,
)
from pgpp_geo.geometry.shapes import Circle, Obstacle, Polygon, Rectangle, polygon_rings
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import MAX_SPAN, coordinate_problem, to_float, world_size

__all__ = [
    "CheckCounts",
    "CollisionChecker",
    "PathValidation",
    "SegmentHit",
    "checker_for",
    "validate_path",
]

# z-extent H shared by every box prism, in world sizes. Any value works for the verdicts as
# long as the segment box and the rectangles share it (a segment box thinner in z than an
# obstacle prism lets GJK stop at a z corner), and relative to the world it keeps fcl's
# numbers of one magnitude at any scale. It must be far below every obstacle's size in x
# and y: fcl's AABB tree splits each node along its longest extent, so prisms as tall as
# the world made it split along z, where every centre is 0, and the tree degenerated into
# a list (2000 obstacles: every segment query called back for about 1,600 of them, 11x
# slower plans; benchmarks/guard.py counts the callbacks).
PRISM_HEIGHT = 1e-6
# Thickness of the box that models a segment, in world sizes (docs/worldfile.md,
# "Tolerances"): fcl reports every obstacle within half of it, a broad phase only; the exact
# closed-form test then confirms or rejects each hit. 5e-9 world sizes is far above fcl's
# rounding (about 1e-16 of the largest coordinate, at most 1e-11 world sizes in the supported
# range) and costs no more exact tests than fcl's own hits.
SEGMENT_EPS = 1e-8

# Upper bound on contacts collected per query: box-box pairs give up to 4 each.
MAX_CONTACTS = 10_000

# Order of the hit kinds within one segment in a report.
_KIND_ORDER = {"collision": 0, "clearance": 1, "bounds": 2}

# Largest (segments x obstacle sites) block of the exact distance arrays in one go; each pair
# costs about 80 bytes of temporaries, so a block stays near 20 MB however long the path.
GAP_BLOCK_PAIRS = 2**18
# Below this many obstacle sites (a circle is one, a rectangle four) every segment simply
# takes every obstacle as a candidate: the index's queries cost more than they save there
# (bench_checks: equal at 100 random obstacles, about 250 sites; 1.7x slower at 10).
INDEX_MIN_SITES = 256
# ... and a path of at most this many (segments x sites) pairs does too: the short paths
# planners return (2000 x 2000, 300 obstacles, 8 segments: 2.7 -> 2.1 ms a validation;
# 15 segments of 2548 sites, 38k pairs, are faster with the index).
INDEX_MIN_PAIRS = 2**14


@dataclass(frozen=True)
class SegmentHit:
    """One reason a path segment is invalid.

    Attributes
    ----------
    segment : int
        Index ``i`` of the segment ``path[i] -> path[i + 1]`` (0 for a one-point path).
    obstacle_ids : tuple of str
        Ids from ``world.obstacle_ids``, in world order; ``("bounds",)`` when the segment
        leaves the bounds.
    contact : (2,) float
        ``kind == "collision"``: the first point along the segment inside any of the
        obstacles; ``"bounds"``: the point where the segment leaves the bounds (its start
        when that is already outside); ``"clearance"``: the point of the segment closest to
        the nearest listed obstacle.
    kind : str
        ``"collision"``, ``"clearance"`` (closer than the required clearance without
        touching) or ``"bounds"``.
    distance : float
        Distance from the segment to the nearest listed obstacle (0 unless ``"clearance"``).
    """

    segment: int
    obstacle_ids: tuple[str, ...]
    contact: tuple[float, float]
    kind: str = "collision"
    distance: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "segment": self.segment,
            "kind": self.kind,
            "obstacle_ids": list(self.obstacle_ids),
            "contact": [self.contact[0], self.contact[1]],
            "distance": self.distance,
        }


@dataclass(frozen=True)
class PathValidation:
    """The exact verdict on a path.

    Attributes
    ----------
    valid : bool
        No hit of any kind, hence also ``min_clearance >= clearance_required`` (touching an
        obstacle is a collision).
    hits : tuple of SegmentHit
        Ordered by segment, then collision, clearance, bounds.
    min_clearance : float
        Smallest distance from the path to any obstacle: 0.0 when it touches one, ``inf``
        in a world without obstacles. The bounds do not count.
    clearance_required : float
    segments : int
        Number of segments (``len(path) - 1``).
    """

    valid: bool
    hits: tuple[SegmentHit, ...]
    min_clearance: float
    clearance_required: float
    segments: int

    @property
    def invalid_segments(self) -> tuple[int, ...]:
        """Indices of the segments with at least one hit, ascending."""
        return tuple(sorted({h.segment for h in self.hits}))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``min_clearance`` is None for ``inf``)."""
        return {
            "valid": self.valid,
            "segments": self.segments,
            "min_clearance": None if math.isinf(self.min_clearance) else self.min_clearance,
            "clearance_required": self.clearance_required,
            "invalid_segments": list(self.invalid_segments),
            "hits": [h.to_dict() for h in self.hits],
        }


@dataclass
class CheckCounts:
    """Work a checker has done since it was built: deterministic counters for benchmarks.

    ``benchmarks/guard.py`` compares them per plan with committed baselines, so a change that
    makes the same plan do several times the work fails CI on any machine, however noisy its
    clock. Each is one integer increment on a path that costs microseconds.

    Attributes
    ----------
    points : int
        :meth:`CollisionChecker.point_free` calls.
    segments : int
        Segment queries (free, clearance, validation) that reached fcl's broad phase.
    pairs : int
        Candidate pairs fcl's broad phase handed back (one narrow-phase call each).
    exact : int
        Exact closed-form confirmations of an fcl hit.
    """

    points: int = 0
    segments: int = 0
    pairs: int = 0
    exact: int = 0


class _FirstExactHit:
    """Broad-phase state: the segment, and whether an fcl hit has been confirmed exactly."""

    def __init__(
        self, checker: CollisionChecker, a: np.ndarray, b: np.ndarray, d: np.ndarray
    ) -> None:
        self.checker = checker
        self.a = a
        self.b = b
        self.d = d
        self.hit = False
        self.request = fcl.CollisionRequest(num_max_contacts=1)
        self.interrupt: BaseException | None = None


def _first_exact_hit(o1: fcl.CollisionObject, o2: fcl.CollisionObject, state: Any) -> bool:
    # Broad-phase callback: narrow-phase one candidate pair with fcl; confirm a hit with the
    # exact test; stop the traversal at the first confirmed one. (python-fcl takes only a
    # plain function here, and hands back geometries, not the registered objects.)
    try:
        state.checker.counts.pairs += 1
        result = fcl.CollisionResult()
        if fcl.collide(o1, o2, state.request, result) and result.contacts:
            c = result.contacts[0]
            ids = state.checker._id_of
            k = ids.get(id(c.o1), ids.get(id(c.o2)))
            if k is not None and state.checker._touches(k, state.a, state.b, state.d):
                state.hit = True
    except KeyboardInterrupt as exc:
        # fcl's C++ traversal would print and swallow it ("Exception ignored in
        # CollisionCallBack") and go on: kept, the traversal stopped, raised by the caller.
        state.interrupt = exc
        return True
    return state.hit


class _AllContacts:
    """Broad-phase state: python-fcl's collision data, and an interrupt kept for the caller."""

    def __init__(self, data: fcl.CollisionData, counts: CheckCounts) -> None:
        self.data = data
        self.counts = counts
        self.interrupt: BaseException | None = None


def _all_contacts(o1: fcl.CollisionObject, o2: fcl.CollisionObject, state: Any) -> bool:
    # python-fcl's own callback, with a Ctrl-C kept as in _first_exact_hit (the traversal
    # would swallow it).
    try:
        state.counts.pairs += 1
        return bool(fcl.defaultCollisionCallback(o1, o2, state.data))
    except KeyboardInterrupt as exc:
        state.interrupt = exc
        return True


class CollisionChecker:
    """Exact point and segment checks against one world, on one fcl broad-phase tree.

    Parameters
    ----------
    world : World
    eps : float, optional
        Thickness of the box that models a segment for fcl (default :data:`SEGMENT_EPS`
        times the world's size); it is also ``eps`` longer than the segment, so fcl reports
        every obstacle within ``eps / 2``. That is a broad phase only: each hit is confirmed
        or rejected by the exact closed-form test (:meth:`_touches`), so the verdict does not
        depend on ``eps``. Distances are exact (closed form), not fcl's.

    Notes
    -----
    Bounds are closed: a segment on the boundary line is inside. A zero-length segment is
    tested as a point, exactly, without fcl.
    """

    def __init__(self, world: World, eps: float | None = None) -> None:
        size = world_size(world.bounds)
        if eps is None:
            eps = SEGMENT_EPS * size
        if not (isinstance(eps, int | float) and math.isfinite(to_float(eps)) and eps > 0):
            raise GeometryError(f"eps: must be a finite number > 0, got {eps!r}")
        self.world = world
        self.counts = CheckCounts()
        self.eps = float(eps)
        self._height = PRISM_HEIGHT * size
        self._obstacles = world.obstacles
        self._ids = tuple(world.obstacle_ids)
        self._geoms = [self._geometry(o) for o in self._obstacles]
        self._id_of = {id(g): k for k, g in enumerate(self._geoms)}
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        if self._geoms:
            self._manager.registerObjects(
                [
                    fcl.CollisionObject(g, self._placement(o))
                    for g, o in zip(self._geoms, self._obstacles, strict=True)
                ]
            )
        self._manager.setup()
        # Obstacle parameters as arrays, for the exact vectorised distances: every circle
        # centre (with its radius) and every rectangle corner (radius 0) is one "site".
        circles = [k for k, o in enumerate(self._obstacles) if isinstance(o, Circle)]
        rects = [k for k, o in enumerate(self._obstacles) if isinstance(o, Rectangle)]
        self._circle_idx = np.array(circles, dtype=int)
        self._rect_idx = np.array(rects, dtype=int)
        circle_obs = [o for o in self._obstacles if isinstance(o, Circle)]  # order of circles
        rect_obs = [o for o in self._obstacles if isinstance(o, Rectangle)]  # order of rects
        sites = [o.center for o in circle_obs]
        sites += [tuple(c) for o in rect_obs for c in o.corners]
        self._sites = np.array(sites, dtype=float).reshape(-1, 2)
        self._site_radii = np.concatenate(
            [[o.radius for o in circle_obs], np.zeros(4 * len(rects))]
        )
        centres = np.array([o.center for o in rect_obs]).reshape(-1, 2)
        axes = np.array([o.axes for o in rect_obs]).reshape(-1, 2, 2)
        # Local coordinate of p along a rectangle axis u: u . p - u . centre.
        self._rect_ux, self._rect_uy = axes[:, 0].copy(), axes[:, 1].copy()
        self._rect_cx = (self._rect_ux * centres).sum(axis=1)
        self._rect_cy = (self._rect_uy * centres).sum(axis=1)
        self._rect_half = np.array([o.size for o in rect_obs]).reshape(-1, 2) / 2
        # Where each obstacle lives in those arrays: its position among the circles, the
        # rectangles (rectangle j owns sites nc + 4 j .. nc + 4 j + 3) or, below, the polygons.
        self._is_circle = np.array([isinstance(o, Circle) for o in self._obstacles], dtype=bool)
        self._kind_pos = np.zeros(len(self._obstacles), dtype=np.int64)
        self._kind_pos[self._circle_idx] = np.arange(len(circles))
        self._kind_pos[self._rect_idx] = np.arange(len(rects))
        # Polygons: each one's vertices as lists for the scalar entry test, all of them end to
        # end for the numpy distances; an obstacle costs its sites (a polygon its vertices) in
        # the distance blocks.
        polygons = {k: o for k, o in enumerate(self._obstacles) if isinstance(o, Polygon)}
        polys = list(polygons)
        self._is_polygon = np.zeros(len(self._obstacles), dtype=bool)
        self._is_polygon[polys] = True
        self._rings = {k: tuple(o.points.T.tolist()) for k, o in polygons.items()}
        rings = polygon_rings(list(polygons.values()))
        self._ring_xs, self._ring_ys, self._ring_start = rings
        self._kind_pos[polys] = np.arange(len(polys))
        self._obstacle_sites = np.where(self._is_circle, 1, 4)
        self._obstacle_sites[polys] = np.diff(self._ring_start)
        self._site_count = len(self._sites) + len(self._ring_xs)
        # Candidate obstacles of a segment come from an STRtree over the obstacles' bounding
        # boxes, padded for rounding (see _candidates).
        boxes = np.array([o.bounds for o in self._obstacles], dtype=float).reshape(-1, 4)
        self._scale = max((abs(v) for v in (*world.bounds, *boxes.ravel().tolist())), default=0.0)
        pad = box_slack(self._scale)
        # Shapely polygons of the obstacles that have been some segment's nearest box, made
        # as first needed: all of them (world.shapes) cost 6 s and 600 MB for 100,000 circles.
        self._polygons: dict[int, BaseGeometry] = {}
        self._box_tree = shapely.STRtree(
            shapely.box(boxes[:, 0] - pad, boxes[:, 1] - pad, boxes[:, 2] + pad, boxes[:, 3] + pad)
        )

    def _geometry(self, o: Obstacle) -> fcl.CollisionGeometry:
        if isinstance(o, Circle):
            return fcl.Sphere(o.radius)
        if isinstance(o, Polygon):
            # Its bounding box, padded for the rounding of its centre and size: fcl's box-box
            # verdicts are the trusted ones, and every hit is confirmed by the exact test. The
            # convex hull as an fcl.Convex prism would pass fewer false hits, but GJK missed
            # true ones (3 in 10,000 segments against random hulls, 0 for the box;
            # tests/test_polygon_validate.py checks the box).
            x0, y0, x1, y1 = o.bounds
            pad = box_slack(x0, y0, x1, y1)
            return fcl.Box(x1 - x0 + 2 * pad, y1 - y0 + 2 * pad, self._height)
        return fcl.Box(o.size[0], o.size[1], self._height)

    @staticmethod
    def _placement(o: Obstacle) -> fcl.Transform:
        centre = np.array([o.center[0], o.center[1], 0.0])
        if isinstance(o, Circle | Polygon):
            return fcl.Transform(centre)
        half = math.radians(o.angle) / 2
        return fcl.Transform(np.array([math.cos(half), 0.0, 0.0, math.sin(half)]), centre)

    def _segment_object(self, a: np.ndarray, b: np.ndarray) -> fcl.CollisionObject:
        ax, ay = float(a[0]), float(a[1])
        bx, by = float(b[0]), float(b[1])
        dx, dy = bx - ax, by - ay
        half = math.atan2(dy, dx) / 2
        obj = fcl.CollisionObject(fcl.Box(math.hypot(dx, dy) + self.eps, self.eps, self._height))
        # The setters (each recomputes the AABB) cost half of an fcl.Transform's construction,
        # the larger part of a segment query (10 -> 4.5 us).
        obj.setQuatRotation(np.array([math.cos(half), 0.0, 0.0, math.sin(half)]))
        obj.setTranslation(np.array([(ax + bx) / 2, (ay + by) / 2, 0.0]))
        return obj

    def _in_bounds(self, p: np.ndarray) -> bool:
        xmin, ymin, xmax, ymax = self.world.bounds
        return bool(xmin <= p[0] <= xmax and ymin <= p[1] <= ymax)

    # -- points ------------------------------------------------------------------------------

    def point_free(self, xy: np.ndarray | tuple[float, float]) -> bool:
        """True when ``xy`` (2,) float is inside the closed bounds and in no obstacle.

        Exact (closed shapes), through the world's grid of obstacle boxes
        (:meth:`World.point_free`): the cost grows with the obstacles near ``xy``.
        """
        self.counts.points += 1
        return self.world.point_free(xy)

    # -- segments ----------------------------------------------------------------------------

    def segment_free(
        self, a: np.ndarray | tuple[float, float], b: np.ndarray | tuple[float, float]
    ) -> bool:
        """True when the closed segment ``a -> b`` stays in the bounds and touches nothing.

        Parameters
        ----------
        a, b : (2,) float

        Returns
        -------
        bool
        """
        a = np.asarray(a, dtype=float).reshape(2)
        b = np.asarray(b, dtype=float).reshape(2)
        # The bounds are convex: the segment stays inside iff both ends do.
        if not (self._in_bounds(a) and self._in_bounds(b)):
            return False
        if a[0] == b[0] and a[1] == b[1]:
            return self.point_free(a)
        if not self._geoms:
            return True
        return not self._segment_touches(a, b)

    def _entry(self, k: int, a: np.ndarray, b: np.ndarray, d: np.ndarray) -> float | None:
        """Smallest t in [0, 1] with ``a + t d`` in the closed obstacle ``k``, or None.

        ``d`` is ``b - a``. By the exact kernels of :mod:`pgpp_geo.geometry.exact`.
        """
        o = self._obstacles[k]
        if isinstance(o, Circle):
            return circle_entry(a, d, o.center, o.radius)
        if isinstance(o, Rectangle):
            return rectangle_entry(a, d, o.center, o.axes, (o.size[0] / 2, o.size[1] / 2))
        xs, ys = self._rings[k]
        return polygon_entry(a, b, d, xs, ys)

    def _touches(self, k: int, a: np.ndarray, b: np.ndarray, d: np.ndarray) -> bool:
        """The exact verdict: whether the closed segment ``a -> b`` (``d = b - a``) meets ``k``.

        ``k`` is a closed obstacle; closed form: ray-circle, slabs in the rectangle's frame,
        or a polygon's edge crossings and vertex passes.
        """
        self.counts.exact += 1
        return self._entry(k, a, b, d) is not None

    def _segment_touches(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether the segment ``a -> b`` (``a != b``) meets any obstacle.

        fcl's hits, each confirmed by :meth:`_touches`.
        """
        self.counts.segments += 1
        state = _FirstExactHit(self, a, b, b - a)
        self._manager.collide(self._segment_object(a, b), state, _first_exact_hit)
        if state.interrupt is not None:
            raise state.interrupt
        return state.hit

    def _colliding(self, a: np.ndarray, b: np.ndarray) -> list[int]:
        """Indices, ascending, of the obstacles the segment ``a -> b`` meets.

        Every fcl hit of its thin box (a broad phase), kept when the exact test confirms it.
        """
        seg = self._segment_object(a, b)
        data = fcl.CollisionData(
            fcl.CollisionRequest(num_max_contacts=MAX_CONTACTS), fcl.CollisionResult()
        )
        self.counts.segments += 1
        state = _AllContacts(data, self.counts)
        self._manager.collide(seg, state, _all_contacts)
        if state.interrupt is not None:
            raise state.interrupt
        hit = set()
        for c in data.result.contacts:
            for g in (c.o1, c.o2):
                k = self._id_of.get(id(g))
                if k is not None:
                    hit.add(k)
        d = b - a
        return [k for k in sorted(hit) if self._touches(k, a, b, d)]

    def _gaps(
        self, starts: np.ndarray, steps: np.ndarray, obstacles: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Exact distance from each segment ``a + t d`` to each of ``obstacles``, and where.

        By :func:`pgpp_geo.geometry.exact.segment_gaps`, whose notes on rounding
        :meth:`_gap_blocks` follows, and :func:`~pgpp_geo.geometry.exact.polygon_gaps`.

        Parameters
        ----------
        starts, steps : (n, 2) float
            Segment starts ``a`` and direction vectors ``d = b - a`` (zero for a point).
        obstacles : (k,) int, optional
            World indices, ascending; every obstacle when None.

        Returns
        -------
        gaps, ts : (n, k) float
            Distance to each listed obstacle (may be > 0 for a rectangle or a polygon the
            segment crosses, so the caller takes the colliding ones from fcl) and the
            parameter in [0, 1] of the segment point at that distance.
        """
        obs = np.arange(len(self._obstacles)) if obstacles is None else obstacles
        if not self._rings:
            return self._circle_rectangle_gaps(starts, steps, obs)
        on_polygon = self._is_polygon[obs]
        flat_col, poly_col = np.flatnonzero(~on_polygon), np.flatnonzero(on_polygon)
        gaps = np.empty((len(starts), len(obs)))
        ts = np.empty_like(gaps)
        if flat_col.size:
            gaps[:, flat_col], ts[:, flat_col] = self._circle_rectangle_gaps(
                starts, steps, obs[flat_col]
            )
        if poly_col.size:
            # Only the listed polygons' rings, end to end: their vertices' indices in order.
            # Every (segment, listed polygon) pair, segment-major: the (n, m) blocks.
            pos = self._kind_pos[obs[poly_col]]
            n, m = len(starts), len(pos)
            first = np.tile(self._ring_start[pos], n)
            stop = np.tile(self._ring_start[pos + 1], n)
            pair_gaps, pair_ts = polygon_gaps(
                np.repeat(starts, m, axis=0), np.repeat(steps, m, axis=0),
                self._ring_xs, self._ring_ys, first, stop,
            )  # fmt: skip
            gaps[:, poly_col] = pair_gaps.reshape(n, m)
            ts[:, poly_col] = pair_ts.reshape(n, m)
        return gaps, ts

    def _circle_rectangle_gaps(
        self, starts: np.ndarray, steps: np.ndarray, obs: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_gaps` over circles and rectangles ``obs`` (k,) int, ascending."""
        on_circle = self._is_circle[obs]
        circ_col, rect_col = np.flatnonzero(on_circle), np.flatnonzero(~on_circle)
        circ = self._kind_pos[obs[circ_col]]
        rect = self._kind_pos[obs[rect_col]]
        nc = len(circ)
        site_rows = np.concatenate(
            [circ, len(self._circle_idx) + (4 * rect[:, None] + np.arange(4)).ravel()]
        )
        frame = (
            self._rect_ux[rect], self._rect_uy[rect], self._rect_cx[rect], self._rect_cy[rect],
            self._rect_half[rect],
        )  # fmt: skip
        by_kind, t_by_kind = segment_gaps(
            starts, steps, self._sites[site_rows], self._site_radii[site_rows], nc, frame
        )
        gaps = np.empty((len(starts), len(obs)))
        ts = np.empty_like(gaps)
        gaps[:, circ_col], gaps[:, rect_col] = by_kind[:, :nc], by_kind[:, nc:]
        ts[:, circ_col], ts[:, rect_col] = t_by_kind[:, :nc], t_by_kind[:, nc:]
        return gaps, ts

    def _candidates(
        self,
        starts: np.ndarray,
        ends: np.ndarray,
        clearance: float,
        colliding: list[list[int]],
    ) -> list[np.ndarray]:
        """The obstacles that can matter to each segment's hits and clearance.

        Parameters
        ----------
        starts, ends : (n, 2) float
        clearance : float
        colliding : list of n lists of int
            The obstacles each segment touches (fcl); always included.

        Returns
        -------
        list of n (k_i,) int
            World indices, ascending: every obstacle closer than ``max(clearance, U)``, where
            ``U`` is the distance to the polygon of the obstacle with the nearest box (circles
            are inscribed polygons, rectangles and polygons exact, so ``U`` is at least the
            true nearest gap). Hence the nearest obstacle, ties included, and every obstacle
            within the clearance are among them, and :meth:`_gaps` over them gives the same
            minimum and the same clearance hits as over every obstacle.
        """
        n = len(starts)
        length = np.hypot(*(ends - starts).T)
        slack = box_slack(self._scale, float(np.abs(starts).max()), float(np.abs(ends).max()))
        # GEOS distances to a segment of subnormal or rounding-level length are wrong (seen:
        # 1.5 or inf for a true 0.5): query from its start, reaching its length further.
        tiny = length <= slack
        geoms = shapely.linestrings(np.stack([starts, ends], axis=1))
        geoms[tiny] = shapely.points(starts[tiny])
        # Any obstacle's distance bounds the nearest one's: take the obstacle of the nearest
        # box, and its polygon's distance (cheaper than a nearest search over polygons).
        which, nearest_box = self._box_tree.query_nearest(geoms, all_matches=False)
        upper = np.full(n, math.inf)
        upper[which] = shapely.distance(geoms[which], self._polygons_of(nearest_box))
        reach = np.maximum(upper, clearance) + np.where(tiny, length, 0.0) + 4 * slack
        seg, obs = self._box_tree.query(geoms, predicate="dwithin", distance=reach)
        order = np.lexsort((obs, seg))
        seg, obs = seg[order], obs[order]
        cuts = np.searchsorted(seg, np.arange(n + 1))
        out = []
        for i in range(n):
            mine = obs[cuts[i] : cuts[i + 1]]
            if not mine.size:
                # Not in practice (the nearest box's obstacle is within reach); every
                # obstacle would be the safe answer if it ever were.
                mine = np.arange(len(self._obstacles))
            elif colliding[i]:
                mine = np.array(sorted({*mine.tolist(), *colliding[i]}), dtype=np.int64)
            out.append(mine)
        return out

    def _polygons_of(self, indices: np.ndarray) -> np.ndarray:
        """Shapely polygons of obstacles ``indices`` ((m,) int): (m,) object.

        As ``world.shapes`` has them.
        """
        out = np.empty(len(indices), dtype=object)
        for pos, k in enumerate(indices.tolist()):
            polygon = self._polygons.get(k)
            if polygon is None:
                polygon = self._polygons[k] = self._obstacles[k].to_shapely()
            out[pos] = polygon
        return out

    def _gap_blocks(
        self, n: int, candidates: list[np.ndarray]
    ) -> list[tuple[int, int, np.ndarray]]:
        """Split segments ``0 .. n-1`` into consecutive blocks for :meth:`_gaps`.

        Returns ``(first, stop, obstacles)`` per block: the union of its segments' candidates,
        with at most about :data:`GAP_BLOCK_PAIRS` (segment, site) pairs. The blocks keep the
        shapes of the all-at-once call's products (see :meth:`_gaps`): two segments or more
        each when there are two or more, two rectangles or more when the world has two or
        more, and never a single circle alone in a world of several obstacles.
        """
        sites = self._obstacle_sites
        if all(c is candidates[0] for c in candidates) and len(candidates[0]) == len(sites):
            # Every segment takes every obstacle (a small world): rows only.
            rows = max(2, GAP_BLOCK_PAIRS // int(sites.sum()))
            spans = [(f, min(n, f + rows)) for f in range(0, n, rows)]
            if len(spans) > 1 and spans[-1][1] - spans[-1][0] == 1:
                spans[-2:] = [(spans[-2][0], n)]
            return [(f, stop, candidates[0]) for f, stop in spans]
        blocks: list[tuple[int, int, set[int]]] = []
        first, union_sites = 0, 0
        union: set[int] = set()
        for i in range(n):
            new = set(candidates[i].tolist()) - union
            grown_sites = union_sites + int(sites[list(new)].sum())
            if union and i - first >= 2 and (i - first + 1) * grown_sites > GAP_BLOCK_PAIRS:
                blocks.append((first, i, union))
                first, union, union_sites = i, set(), 0
                new = set(candidates[i].tolist())
                grown_sites = int(sites[list(new)].sum())
            union |= new
            union_sites = grown_sites
        blocks.append((first, n, union))
        if len(blocks) > 1 and blocks[-1][1] - blocks[-1][0] == 1:
            (f0, _, u0), (_, s1, u1) = blocks[-2], blocks[-1]
            blocks[-2:] = [(f0, s1, u0 | u1)]
        return [(f, stop, self._padded(u)) for f, stop, u in blocks]

    def _padded(self, obstacles: set[int]) -> np.ndarray:
        """``obstacles`` as a sorted array, with one more added where needed.

        One more where a lone rectangle or a lone circle would change numpy's kernel (see
        :meth:`_gaps`; polygons take no matrix product, and do not count).
        """
        chosen = set(obstacles)
        # The shapes of segment_gaps: the circles and rectangles.
        flat = {k for k in chosen if not self._is_polygon[k]} if self._rings else chosen
        rects = [k for k in flat if not self._is_circle[k]]
        if len(rects) == 1 and len(self._rect_idx) >= 2:
            k = int(next(k for k in self._rect_idx.tolist() if k not in chosen))
            chosen.add(k)
            flat.add(k)
        if len(flat) == 1 and len(self._obstacles) - len(self._rings) >= 2:
            polygon = self._is_polygon.tolist()
            chosen.add(next(k for k in range(len(polygon)) if not polygon[k] and k not in chosen))
        return np.array(sorted(chosen), dtype=np.int64)

    def segment_clearance(
        self, a: np.ndarray | tuple[float, float], b: np.ndarray | tuple[float, float]
    ) -> float:
        """Distance from the segment ``a -> b`` to the nearest obstacle.

        Parameters
        ----------
        a, b : (2,) float

        Returns
        -------
        float
            0.0 when it touches an obstacle, ``inf`` without obstacles; bounds ignored.
        """
        a = np.asarray(a, dtype=float).reshape(2)
        b = np.asarray(b, dtype=float).reshape(2)
        if not self._geoms:
            return math.inf
        if not (a[0] == b[0] and a[1] == b[1]) and self._segment_touches(a, b):
            return 0.0
        if self._site_count < INDEX_MIN_SITES:
            return float(self._gaps(a[None], (b - a)[None])[0].min())
        (near,) = self._candidates(a[None], b[None], 0.0, [[]])
        return float(self._gaps(a[None], (b - a)[None], self._padded(set(near.tolist())))[0].min())

    # -- paths -------------------------------------------------------------------------------

    def _check_range(self, p: np.ndarray) -> None:
        """A GeometryError for a point outside the world's supported numeric range.

        The range is :mod:`pgpp_geo.limits`'s: the exact tests square coordinates, and fcl
        crashes on coordinates near 1e155.
        """
        size = world_size(self.world.bounds)
        far = np.flatnonzero((np.abs(p) > MAX_SPAN * size).any(axis=1))
        if far.size:
            k = int(far[0])
            j = int(np.argmax(np.abs(p[k])))
            problem = coordinate_problem(float(p[k, j]), size)
            raise GeometryError(f"path: point {k}[{j}]: {problem}")

    def _segment_hits(
        self,
        i: int,
        a: np.ndarray,
        b: np.ndarray,
        clearance: float,
        colliding: list[int],
        columns: np.ndarray,
        gaps: np.ndarray,
        ts: np.ndarray,
    ) -> tuple[list[SegmentHit], float]:
        """Hits of segment ``i`` (``a == b`` for a point) and its clearance.

        ``colliding``: the obstacles it touches, ascending. ``columns`` (k,) int: the world
        indices of ``gaps``, ``ts`` (k,) float, its row of :meth:`_gaps` over its candidates
        (:meth:`_candidates`, which include ``colliding``).
        """
        hits: list[SegmentHit] = []
        d = b - a
        if not self._geoms:
            seg_clear = math.inf
        else:
            gaps = gaps.copy()
            gaps[np.searchsorted(columns, colliding)] = 0.0
            seg_clear = float(gaps.min())
        if colliding:
            entries = []
            for k in colliding:
                # not None: colliding holds confirmed hits only
                entry = self._entry(k, a, b, d)
                entries.append(ts[np.searchsorted(columns, k)] if entry is None else entry)
            ids = tuple(self._ids[k] for k in colliding)
            hits.append(SegmentHit(i, ids, _xy(a + min(entries) * d)))
        if clearance > 0 and seg_clear < clearance:
            near = np.flatnonzero((gaps > 0) & (gaps < clearance))
            if near.size:
                k = near[np.argmin(gaps[near])]
                ids = tuple(self._ids[j] for j in columns[near].tolist())
                hits.append(SegmentHit(i, ids, _xy(a + ts[k] * d), "clearance", float(gaps[k])))
        if not (self._in_bounds(a) and self._in_bounds(b)):
            hits.append(SegmentHit(i, ("bounds",), _xy(self._bounds_exit(a, d)), "bounds"))
        return hits, seg_clear

    def _bounds_exit(self, a: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Where ``a + t d`` leaves the closed bounds (``a`` itself when already outside)."""
        if not self._in_bounds(a):
            return a
        xmin, ymin, xmax, ymax = self.world.bounds
        # Python floats: a subnormal direction gives t = inf without an overflow warning.
        ax, ay = a.tolist()
        dx, dy = d.tolist()
        t = 1.0
        for start, step, lo, hi in ((ax, dx, xmin, xmax), (ay, dy, ymin, ymax)):
            if step > 0:
                t = min(t, (hi - start) / step)
            elif step < 0:
                t = min(t, (lo - start) / step)
        # Clip: the exit point lies on the boundary exactly, not a rounding off it.
        return np.clip(a + t * d, (xmin, ymin), (xmax, ymax))

    def validate(self, path: np.ndarray, clearance: float = 0.0) -> PathValidation:
        """Check every segment of ``path`` exactly.

        Parameters
        ----------
        path : (n, 2) float
            n >= 1; a single point is validated as a point.
        clearance : float
            Required distance to every obstacle; 0 means only touching is invalid.

        Returns
        -------
        PathValidation

        Raises
        ------
        GeometryError
            ``path`` is not (n, 2) with n >= 1 finite points, or ``clearance`` is negative.
        """
        p = _as_path(path)
        self._check_range(p)
        clearance = to_float(clearance)
        if not (math.isfinite(clearance) and clearance >= 0):
            raise GeometryError(f"clearance: must be a finite number >= 0, got {clearance!r}")
        starts, ends = (p, p) if len(p) == 1 else (p[:-1], p[1:])
        n = len(starts)
        hits: list[SegmentHit] = []
        min_clear = math.inf
        if not self._geoms:
            for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
                seg_hits, _ = self._segment_hits(i, a, b, clearance, [], *[np.empty(0)] * 3)
                hits.extend(seg_hits)
        else:
            # fcl decides the contacts; the exact distances are only needed to the obstacles
            # near each segment (its candidates), computed in bounded blocks of segments.
            colliding = [
                self.world.obstacles_at(a)
                if a[0] == b[0] and a[1] == b[1]
                else self._colliding(a, b)
                for a, b in zip(starts, ends, strict=True)
            ]
            if self._site_count < INDEX_MIN_SITES or n * self._site_count <= INDEX_MIN_PAIRS:
                candidates = [np.arange(len(self._obstacles))] * n
            else:
                candidates = self._candidates(starts, ends, clearance, colliding)
            for first, stop, obstacles in self._gap_blocks(n, candidates):
                gaps, ts = self._gaps(
                    starts[first:stop], ends[first:stop] - starts[first:stop], obstacles
                )
                for i in range(first, stop):
                    if candidates[i] is obstacles:
                        row_gaps, row_ts = gaps[i - first], ts[i - first]
                    else:
                        cols = np.searchsorted(obstacles, candidates[i])
                        row_gaps, row_ts = gaps[i - first, cols], ts[i - first, cols]
                    seg_hits, seg_clear = self._segment_hits(
                        i, starts[i], ends[i], clearance, colliding[i],
                        candidates[i], row_gaps, row_ts,
                    )  # fmt: skip
                    hits.extend(seg_hits)
                    min_clear = min(min_clear, seg_clear)
        hits.sort(key=lambda h: (h.segment, _KIND_ORDER[h.kind]))
        return PathValidation(
            valid=not hits and min_clear >= clearance,
            hits=tuple(hits),
            min_clearance=min_clear,
            clearance_required=clearance,
            segments=len(p) - 1,
        )


def _xy(p: np.ndarray) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def _as_path(path: np.ndarray) -> np.ndarray:
    try:
        p = np.asarray(path, dtype=float)
    except OverflowError:  # an int beyond the float range: numpy will not make it inf
        p = np.array([[to_float(v) for v in point] for point in path], dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise GeometryError(f"path: must be an (n, 2) array of points, got shape {p.shape}")
    if len(p) == 0:
        raise GeometryError("path: needs at least one point, got an empty (0, 2) array")
    bad = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if bad.size:
        raise GeometryError(f"path: point {bad[0]} must be finite, got {p[bad[0]].tolist()}")
    return p


def checker_for(world: World) -> CollisionChecker:
    """The checker of ``world``, built once and kept in :attr:`World.derived`."""
    return world.derived.get("collision_checker", lambda: CollisionChecker(world))


def validate_path(world: World, path: np.ndarray, clearance: float = 0.0) -> PathValidation:
    """Exact verdict on ``path`` (n, 2) float in ``world`` (:meth:`CollisionChecker.validate`)."""
    return checker_for(world).validate(path, clearance)
