"""Exact path validation (fcl) against an independent shapely/numpy reference."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from pgpp_geo import Circle, Rectangle, World
from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry.collision import (
    CollisionChecker,
    PathValidation,
    SegmentHit,
    checker_for,
    validate_path,
)
from pgpp_geo.geometry.shapes import Polygon as PolygonObstacle
from pgpp_geo.planning.result import PlanStatus, validated_result

# shapely warns on distances to segments of subnormal length, which hypothesis finds.
pytestmark = pytest.mark.filterwarnings("ignore:divide by zero encountered in distance")

BOUNDS = (0.0, 0.0, 10.0, 10.0)
EPS = 1e-6  # the checker's default segment thickness


# -- the reference: shapely for polygons, numpy for circles, no fcl ---------------------------


def ref_corners(r: Rectangle) -> np.ndarray:
    """Corners of a rotated rectangle, written out independently of geometry.py."""
    t = math.radians(r.angle)
    rot = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    hx, hy = r.size[0] / 2, r.size[1] / 2
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return np.asarray(r.center) + local @ rot.T


class Reference:
    """Exact per-obstacle distance and first entry along a segment."""

    def __init__(self, world: World) -> None:
        self.world = world
        self.polys = [
            Polygon(ref_corners(o)) if isinstance(o, Rectangle) else None for o in world.obstacles
        ]

    @staticmethod
    def geometry(a, b):
        """The segment as shapely geometry; a point when its squared length underflows to 0,
        since GEOS then gives wrong distances (seen: 1.5 or inf for a true 0.5 with
        ``b - a = (0, 5e-324)``)."""
        if (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 == 0:
            return Point(a)
        return LineString([a, b])

    @staticmethod
    def segment_point_distance(a, b, c) -> float:
        a, b, c = (np.asarray(v, dtype=float) for v in (a, b, c))
        d = b - a
        dd = d @ d
        t = 0.0 if dd == 0 else float(np.clip((c - a) @ d / dd, 0, 1))
        return float(np.linalg.norm(a + t * d - c))

    def distances(self, a, b) -> np.ndarray:
        """(m,) exact distance from the segment to each obstacle (0 when touching)."""
        geom = self.geometry(a, b)
        out = []
        for o, poly in zip(self.world.obstacles, self.polys, strict=True):
            if poly is None:
                out.append(max(0.0, self.segment_point_distance(a, b, o.center) - o.radius))
            else:
                out.append(shapely.distance(poly, geom))
        return np.array(out)

    def hits(self, a, b) -> set[str]:
        """Ids of the obstacles the closed segment meets."""
        geom = self.geometry(a, b)
        ids = set()
        for oid, o, poly in zip(
            self.world.obstacle_ids, self.world.obstacles, self.polys, strict=True
        ):
            if poly is None:
                hit = self.segment_point_distance(a, b, o.center) <= o.radius
            else:
                hit = poly.intersects(geom)
            if hit:
                ids.add(oid)
        return ids

    def penetrates(self, a, b, k: int, depth: float = 1e-9) -> bool:
        """Whether the closed segment reaches deeper than ``depth`` into obstacle k."""
        geom = self.geometry(a, b)
        o, poly = self.world.obstacles[k], self.polys[k]
        if poly is None:
            return self.segment_point_distance(a, b, o.center) < o.radius - depth
        return poly.buffer(-depth, join_style="mitre").intersects(geom)

    def boundary_distance(self, p, k: int) -> float:
        o, poly = self.world.obstacles[k], self.polys[k]
        if poly is None:
            return abs(math.dist(p, o.center) - o.radius)
        return poly.exterior.distance(Point(p))

    def ambiguous(self, a, b, dist: np.ndarray) -> bool:
        """A touch decided by rounding: a gap below the model's thickness, or a distance
        and an intersection test that disagree (distance 0 but no intersection)."""
        hit = self.hits(a, b)
        touching = np.array([oid in hit for oid in self.world.obstacle_ids], dtype=bool)
        return bool(np.any((dist > 0) & (dist <= EPS)) or np.any((dist == 0) != touching))

    def in_bounds(self, a, b) -> bool:
        """The bounds are a convex box: the closed segment is inside iff both ends are."""
        xmin, ymin, xmax, ymax = self.world.bounds
        return all(xmin <= p[0] <= xmax and ymin <= p[1] <= ymax for p in (a, b))


# -- strategies -------------------------------------------------------------------------------

coord = st.floats(-0.5, 10.5, allow_nan=False, allow_infinity=False)
points = st.tuples(coord, coord)
circles = st.builds(
    Circle,
    center=st.tuples(st.floats(0, 10), st.floats(0, 10)),
    radius=st.floats(0.2, 2.0),
)
rectangles = st.builds(
    Rectangle,
    center=st.tuples(st.floats(0, 10), st.floats(0, 10)),
    size=st.tuples(st.floats(0.2, 3.0), st.floats(0.2, 3.0)),
    angle=st.one_of(st.sampled_from([0.0, 30.0, 45.0, 90.0]), st.floats(-180, 180)),
)
worlds = st.lists(st.one_of(circles, rectangles), min_size=0, max_size=10).map(
    lambda obs: World(BOUNDS, (0.5, 0.5), (9.5, 9.5), tuple(obs))
)
segments = st.lists(st.tuples(points, points), min_size=8, max_size=30)


def check_contact(ref: Reference, a, b, hit: SegmentHit) -> None:
    """Contact on the segment, on a hit obstacle's boundary, nothing hit before it.

    "Before it" allows rounding: a segment running along an edge is within 1e-16 of it
    everywhere, so the test is that no earlier point is more than 1e-9 inside.
    """
    a, b, p = np.asarray(a, float), np.asarray(b, float), np.asarray(hit.contact)
    d = b - a
    length = np.linalg.norm(d)
    ks = [ref.world.obstacle_ids.index(i) for i in hit.obstacle_ids]
    if length == 0:
        assert np.array_equal(p, a)
        return
    t = (p - a) @ d / (d @ d)
    assert -1e-12 <= t <= 1 + 1e-12
    assert abs(d[0] * (p - a)[1] - d[1] * (p - a)[0]) / length <= 1e-9 * (1 + length)
    if any(ref.penetrates(a, a, k) for k in ks):
        assert np.array_equal(p, a)  # starts inside: the start is the first contact
        return
    assert min(ref.boundary_distance(p, k) for k in ks) <= 1e-6
    assert not any(ref.penetrates(a, p, k) for k in ks)


def check_bounds_exit(ref: Reference, a, b, p) -> None:
    """The exit point is the start when that is outside, else where the segment crosses
    the boundary, with the part before it inside."""
    if not ref.in_bounds(a, a):
        assert p == tuple(a)
        return
    box = shapely.box(*ref.world.bounds)
    assert box.boundary.distance(Point(p)) <= 1e-12
    assert ref.segment_point_distance(a, b, p) <= 1e-12
    assert ref.in_bounds(a, p)


# -- property tests ---------------------------------------------------------------------------


@pytest.mark.slow  # hypothesis, 200-250 worlds against shapely
@settings(max_examples=250, deadline=None)
@given(world=worlds, segs=segments)
def test_validate_agrees_with_reference_per_segment(world, segs):
    checker = CollisionChecker(world)
    ref = Reference(world)
    checked = 0
    for a, b in segs:
        dist = ref.distances(a, b)
        if ref.ambiguous(a, b, dist):
            continue
        checked += 1
        v = checker.validate(np.array([a, b]))
        ref_ids = ref.hits(a, b)
        event(f"obstacles hit: {min(len(ref_ids), 2)}")
        collision = [h for h in v.hits if h.kind == "collision"]
        got_ids = set(collision[0].obstacle_ids) if collision else set()
        assert got_ids == ref_ids, (a, b)
        if collision:  # de-duplicated, in world order
            assert list(collision[0].obstacle_ids) == [
                i for i in world.obstacle_ids if i in got_ids
            ]
        ref_clear = float(dist.min()) if len(dist) else math.inf
        if math.isinf(ref_clear):
            assert math.isinf(v.min_clearance)
        else:
            assert abs(v.min_clearance - ref_clear) <= 1e-5, (a, b, v.min_clearance, ref_clear)
        assert (v.min_clearance == 0.0) == bool(ref_ids)
        inside = ref.in_bounds(a, b)
        bounds = [h for h in v.hits if h.kind == "bounds"]
        assert bool(bounds) == (not inside)
        if bounds:
            check_bounds_exit(ref, a, b, bounds[0].contact)
        assert v.valid == (inside and not ref_ids)
        if collision:
            check_contact(ref, a, b, collision[0])
    assume(checked > 0)


@pytest.mark.slow  # hypothesis, 200-250 worlds against shapely
@settings(max_examples=200, deadline=None)
@given(world=worlds, segs=segments)
def test_segment_free_and_clearance_agree_with_reference(world, segs):
    checker = CollisionChecker(world)
    ref = Reference(world)
    for a, b in segs:
        dist = ref.distances(a, b)
        if ref.ambiguous(a, b, dist):
            continue
        free = ref.in_bounds(a, b) and not ref.hits(a, b)
        assert checker.segment_free(a, b) == free, (a, b)
        clear = checker.segment_clearance(a, b)
        if len(dist):
            assert abs(clear - dist.min()) <= 1e-5
        else:
            assert math.isinf(clear)


@pytest.mark.slow  # hypothesis against shapely
@settings(max_examples=300, deadline=None)
@given(world=worlds, a=points, b=points)
def test_single_segment_verdict(world, a, b):
    ref = Reference(world)
    dist = ref.distances(a, b)
    assume(not ref.ambiguous(a, b, dist))
    v = validate_path(world, np.array([a, b]))
    assert v.segments == 1
    collision = [h for h in v.hits if h.kind == "collision"]
    assert (set(collision[0].obstacle_ids) if collision else set()) == ref.hits(a, b)
    if collision:
        check_contact(ref, a, b, collision[0])


@settings(max_examples=80, deadline=None)
@given(
    world=worlds,
    path=st.lists(points, min_size=1, max_size=8),
    clearance=st.floats(0.0, 1.5),
)
def test_path_with_clearance_agrees_with_reference(world, path, clearance):
    ref = Reference(world)
    p = np.array(path)
    pairs = [(p[0], p[0])] if len(p) == 1 else list(itertools.pairwise(p))
    dists = [ref.distances(a, b) for a, b in pairs]
    for (a, b), dist in zip(pairs, dists, strict=True):
        assume(not ref.ambiguous(a, b, dist))
        # A distance within rounding of the clearance itself is as ambiguous as touching.
        assume(not np.any(np.abs(dist - clearance) <= 1e-5))
    v = validate_path(world, p, clearance=clearance)
    assert v.segments == len(p) - 1
    ids = world.obstacle_ids
    expected_valid = True
    for i, ((a, b), dist) in enumerate(zip(pairs, dists, strict=True)):
        kinds = {h.kind: h for h in v.hits if h.segment == i}
        hit = {ids[k] for k in np.flatnonzero(dist == 0)}
        near = {ids[k] for k in np.flatnonzero((dist > 0) & (dist < clearance))}
        assert set(kinds["collision"].obstacle_ids if "collision" in kinds else ()) == hit
        assert set(kinds["clearance"].obstacle_ids if "clearance" in kinds else ()) == near
        if near:
            h = kinds["clearance"]
            assert abs(h.distance - min(dist[dist > 0])) <= 1e-9
            # The reported point is on the segment, at that distance from the obstacles.
            k = ids.index(min(near, key=lambda oid: dist[ids.index(oid)]))
            assert abs(Reference(world).distances(h.contact, h.contact)[k] - h.distance) <= 1e-9
        assert ("bounds" in kinds) == (not ref.in_bounds(a, b))
        expected_valid &= not hit and not near and ref.in_bounds(a, b)
    assert v.valid == expected_valid
    if world.obstacles:
        assert abs(v.min_clearance - min(float(d.min()) for d in dists)) <= 1e-5
    else:
        assert math.isinf(v.min_clearance)
    assert v.valid == (not v.hits)
    if v.valid:
        assert v.min_clearance >= clearance


# -- edge cases -------------------------------------------------------------------------------

CIRCLE = Circle((5.0, 5.0), 1.0, id="disk")
SQUARE = Rectangle((5.0, 5.0), (2.0, 2.0), 0.0, id="square")


def one(obstacle) -> World:
    return World(BOUNDS, (0.5, 0.5), (9.5, 9.5), (obstacle,))


def collision_of(world, a, b) -> SegmentHit | None:
    v = validate_path(world, np.array([a, b], dtype=float))
    hits = [h for h in v.hits if h.kind == "collision"]
    assert checker_for(world).segment_free(a, b) == (not hits and not v.hits)
    return hits[0] if hits else None


def test_tangent_to_circle_is_a_collision_at_the_tangent_point():
    hit = collision_of(one(CIRCLE), (3.0, 6.0), (7.0, 6.0))
    assert hit is not None and hit.obstacle_ids == ("disk",)
    assert hit.contact == pytest.approx((5.0, 6.0), abs=1e-9)
    assert validate_path(one(CIRCLE), np.array([[3.0, 6.0], [7.0, 6.0]])).min_clearance == 0.0


def test_passing_a_millimetre_from_circle_is_free():
    world = one(CIRCLE)
    assert collision_of(world, (3.0, 6.001), (7.0, 6.001)) is None
    v = validate_path(world, np.array([[3.0, 6.001], [7.0, 6.001]]))
    assert v.valid and v.min_clearance == pytest.approx(1e-3, abs=1e-7)


def test_segment_ending_on_circle_boundary_is_a_collision():
    hit = collision_of(one(CIRCLE), (5.0, 8.0), (5.0, 6.0))
    assert hit is not None and hit.contact == pytest.approx((5.0, 6.0), abs=1e-12)


def test_through_rectangle_corner_exactly():
    hit = collision_of(one(SQUARE), (2.0, 6.0), (6.0, 2.0))
    assert hit is not None and hit.contact == pytest.approx((4.0, 4.0), abs=1e-9)


def test_along_rectangle_edge():
    hit = collision_of(one(SQUARE), (3.0, 4.0), (7.0, 4.0))
    assert hit is not None and hit.contact == pytest.approx((4.0, 4.0), abs=1e-12)
    assert collision_of(one(SQUARE), (3.0, 3.999), (7.0, 3.999)) is None


def test_fully_inside_contact_is_the_start():
    for obstacle in (CIRCLE, SQUARE):
        hit = collision_of(one(obstacle), (4.6, 5.1), (5.4, 4.9))
        assert hit is not None and hit.contact == (4.6, 5.1)


@pytest.mark.parametrize("obstacle", [CIRCLE, SQUARE])
def test_zero_length_segments_are_point_tests(obstacle):
    world = one(obstacle)
    inside = validate_path(world, np.array([[5.2, 5.2], [5.2, 5.2]]))
    assert not inside.valid and inside.hits[0].contact == (5.2, 5.2)
    assert inside.min_clearance == 0.0
    on_boundary = validate_path(world, np.array([[6.0, 5.0], [6.0, 5.0]]))
    assert not on_boundary.valid
    outside = validate_path(world, np.array([[1.0, 1.0], [1.0, 1.0]]))
    assert outside.valid and outside.min_clearance == pytest.approx(
        Reference(world).distances((1.0, 1.0), (1.0, 1.0))[0], abs=1e-12
    )
    assert checker_for(world).segment_free((1.0, 1.0), (1.0, 1.0))
    assert not checker_for(world).segment_free((5.2, 5.2), (5.2, 5.2))


def test_rotated_45_square():
    world = one(Rectangle((5.0, 5.0), (2.0, 2.0), 45.0, id="diamond"))
    r2 = math.sqrt(2.0)
    hit = collision_of(world, (0.0, 5.5), (10.0, 5.5))
    assert hit is not None and hit.contact == pytest.approx((5.5 - r2, 5.5), abs=1e-9)
    # Inside the unrotated square's corner region but outside the diamond.
    assert collision_of(world, (5.9, 5.9), (5.9, 5.85)) is None
    # Grazing the rotated top corner (5, 5 + sqrt 2) counts; 1e-4 above it does not.
    top = world.obstacles[0].corners[:, 1].max()
    hit = collision_of(world, (3.0, top), (7.0, top))
    assert hit is not None and hit.contact == pytest.approx((5.0, 5.0 + r2), abs=1e-6)
    assert collision_of(world, (3.0, top + 1e-4), (7.0, top + 1e-4)) is None
    v = validate_path(world, np.array([[3.0, top + 1e-4], [7.0, top + 1e-4]]))
    assert v.min_clearance == pytest.approx(1e-4, abs=1e-6)


def test_rotated_30_rectangle():
    world = one(Rectangle((5.0, 5.0), (4.0, 1.0), 30.0, id="bar"))
    t = math.radians(30)
    tip = (5 + 1.8 * math.cos(t), 5 + 1.8 * math.sin(t))  # inside only when rotated
    hit = collision_of(world, (tip[0], 9.0), tip)
    assert hit is not None and hit.obstacle_ids == ("bar",)
    check_contact(Reference(world), (tip[0], 9.0), tip, hit)
    # (6.8, 5) would be inside the unrotated bar, not the rotated one.
    assert collision_of(world, (6.8, 4.9), (6.8, 5.0)) is None


def test_rotated_90_rectangle():
    world = one(Rectangle((5.0, 5.0), (4.0, 1.0), 90.0, id="post"))
    assert collision_of(world, (0.0, 6.9), (10.0, 6.9)) is not None
    assert collision_of(world, (5.6, 0.0), (5.6, 10.0)) is None
    hit = collision_of(world, (0.0, 5.0), (10.0, 5.0))
    assert hit.contact == pytest.approx((4.5, 5.0), abs=1e-9)


def test_several_obstacles_ids_in_world_order_and_first_contact():
    box_a = Rectangle((3.0, 5.0), (1.0, 1.0), 10.0, id="a")
    box_b = Rectangle((7.0, 5.0), (1.0, 1.0), 0.0, id="b")
    world = World(BOUNDS, (0.5, 0.5), (9.5, 9.5), (box_b, CIRCLE, box_a))
    hit = collision_of(world, (9.0, 5.0), (1.0, 5.0))
    assert hit.obstacle_ids == ("b", "disk", "a")
    assert hit.contact == pytest.approx((7.5, 5.0), abs=1e-12)


def test_bounds_line_is_inside_and_leaving_is_a_hit():
    world = one(CIRCLE)
    assert validate_path(world, np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])).valid
    assert checker_for(world).segment_free((0.0, 10.0), (0.0, 0.0))
    v = validate_path(world, np.array([[8.0, 8.0], [11.0, 8.0]]))
    assert not v.valid and v.hits == (SegmentHit(0, ("bounds",), (10.0, 8.0), "bounds"),)
    assert v.min_clearance > 0
    v = validate_path(world, np.array([[-1.0, 8.0], [2.0, 8.0]]))
    assert v.hits[0].kind == "bounds" and v.hits[0].contact == (-1.0, 8.0)
    assert not checker_for(world).segment_free((5.0, 9.0), (5.0, 10.5))
    # A point path outside the bounds.
    assert validate_path(world, np.array([[5.0, -0.1]])).hits[0].kind == "bounds"


def test_clearance_violation_reported_with_closest_point():
    world = one(CIRCLE)
    path = np.array([[2.0, 6.5], [8.0, 6.5]])
    assert validate_path(world, path, clearance=0.4).valid
    v = validate_path(world, path, clearance=0.6)
    assert not v.valid
    (hit,) = v.hits
    assert hit.kind == "clearance" and hit.obstacle_ids == ("disk",)
    assert hit.contact == pytest.approx((5.0, 6.5), abs=1e-12)
    assert hit.distance == pytest.approx(0.5, abs=1e-12)
    assert v.min_clearance == pytest.approx(0.5, abs=1e-12)


def test_colliding_and_near_obstacles_are_reported_separately():
    near = Rectangle((5.0, 8.3), (1.0, 0.4), 0.0, id="near")
    world = World(BOUNDS, (0.5, 0.5), (9.5, 9.5), (CIRCLE, near))
    v = validate_path(world, np.array([[5.0, 2.0], [5.0, 7.9]]), clearance=0.25)
    assert [(h.kind, h.obstacle_ids) for h in v.hits] == [
        ("collision", ("disk",)),
        ("clearance", ("near",)),
    ]
    assert v.hits[1].contact == pytest.approx((5.0, 7.9))
    assert v.hits[1].distance == pytest.approx(0.2, abs=1e-12)
    assert v.min_clearance == 0.0


def test_single_point_path_and_bad_paths():
    world = one(CIRCLE)
    v = validate_path(world, np.array([[1.0, 5.0]]))
    assert v.valid and v.segments == 0 and v.min_clearance == pytest.approx(3.0)
    with pytest.raises(GeometryError, match="at least one point"):
        validate_path(world, np.empty((0, 2)))
    with pytest.raises(GeometryError, match=r"\(n, 2\).*got shape \(3,\)"):
        validate_path(world, np.array([1.0, 2.0, 3.0]))
    with pytest.raises(GeometryError, match="point 1 must be finite"):
        validate_path(world, np.array([[1.0, 1.0], [np.nan, 2.0]]))
    with pytest.raises(GeometryError, match="clearance"):
        validate_path(world, np.array([[1.0, 1.0]]), clearance=-1.0)
    with pytest.raises(GeometryError, match="eps"):
        CollisionChecker(world, eps=0.0)


def test_empty_world():
    world = World(BOUNDS, (0.5, 0.5), (9.5, 9.5))
    checker = checker_for(world)
    assert checker.segment_free((0.0, 0.0), (10.0, 10.0))
    assert math.isinf(checker.segment_clearance((0.0, 0.0), (10.0, 10.0)))
    v = validate_path(world, np.array([[0.0, 0.0], [10.0, 10.0]]), clearance=1.0)
    assert v.valid and math.isinf(v.min_clearance)
    assert v.to_dict()["min_clearance"] is None


def test_point_free():
    checker = checker_for(one(SQUARE))
    assert checker.point_free((1.0, 1.0))
    assert not checker.point_free((4.0, 5.0))  # closed: on the edge
    assert not checker.point_free((10.0, 10.5))
    assert checker.point_free((10.0, 10.0))


def test_checker_is_cached_per_world_instance():
    world = one(CIRCLE)
    other = one(CIRCLE)
    assert checker_for(world) is checker_for(world)
    assert checker_for(other) is not checker_for(world)
    assert world == other  # the cache entry does not change equality


def test_to_dict_is_json_ready():
    world = one(CIRCLE)
    v = validate_path(world, np.array([[1.0, 5.0], [9.0, 5.0], [9.0, 11.0]]), clearance=0.1)
    d = json.loads(json.dumps(v.to_dict()))
    assert d["valid"] is False and d["segments"] == 2 and d["invalid_segments"] == [0, 1]
    assert d["hits"][0] == {
        "segment": 0,
        "kind": "collision",
        "obstacle_ids": ["disk"],
        "contact": [4.0, 5.0],
        "distance": 0.0,
    }
    assert d["hits"][1]["kind"] == "bounds" and d["hits"][1]["contact"] == [9.0, 10.0]
    assert isinstance(v, PathValidation)


def test_validated_result_uses_the_exact_check():
    world = one(CIRCLE)
    ok = validated_result(
        world,
        "test",
        np.array([[0.5, 0.5], [9.0, 1.0], [9.5, 9.5]]),
        failure=PlanStatus.ITERATION_LIMIT,
        iterations=1,
        time_s=0.0,
    )
    assert ok.status is PlanStatus.SOLVED and ok.valid
    # A valid path that does not join the start to the goal is no solution.
    short = validated_result(
        world, "test", np.array([[1.0, 1.0], [9.0, 1.0]]), failure=PlanStatus.ITERATION_LIMIT,
        iterations=1, time_s=0.0,
    )  # fmt: skip
    assert short.status is PlanStatus.INVALID_PATH and short.valid
    assert "not at the start" in short.extra["invalid_reason"]
    bad = validated_result(
        world,
        "test",
        np.array([[0.5, 0.5], [1.0, 5.0], [9.0, 5.0], [9.5, 9.5]]),
        failure=PlanStatus.ITERATION_LIMIT,
        iterations=1,
        time_s=0.0,
    )
    assert bad.status is PlanStatus.INVALID_PATH and bad.validation.hits[0].obstacle_ids == (
        "disk",
    )


# -- pgpp validate ----------------------------------------------------------------------------

WORLD_TOML = """
name = "cli-test"
bounds = [0, 0, 10, 10]
start = [5, 5]  # inside the disk: the validator loads blocked worlds too
goal = [9, 9]

[[obstacles]]
type = "circle"
id = "disk"
center = [5, 5]
radius = 1

[[obstacles]]
type = "rectangle"
id = "bar"
center = [8, 3]
size = [2, 1]
angle = 30
"""


@pytest.fixture
def world_file(tmp_path):
    f = tmp_path / "w.toml"
    f.write_text(WORLD_TOML)
    return f


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    from pgpp_geo.cli import main

    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_valid_path(capsys, tmp_path, world_file):
    f = tmp_path / "ok.csv"
    f.write_text("x,y\n1,1\n1,9\n9,9\n")
    code, out, _ = run_cli(capsys, "validate", world_file, f)
    assert code == 0
    assert out.startswith("VALID")
    assert "segments: 2   min clearance: 3\n" in out


def test_cli_invalid_path_report(capsys, tmp_path, world_file):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps({"path": [[1, 1], [1, 5], [9, 5], [11, 5]]}))
    code, out, _ = run_cli(capsys, "validate", world_file, f)
    assert code == 1
    lines = out.splitlines()
    assert lines[0].startswith("INVALID") and "cli-test" in lines[0]
    assert "  segment 1: (1, 5) -> (9, 5)" in lines
    assert "    collides with disk, first contact at (4, 5)" in lines
    assert "  segment 2: (9, 5) -> (11, 5)" in lines
    assert "    leaves the bounds at (10, 5)" in lines
    assert not any("segment 0" in line for line in lines)


def test_cli_json_and_clearance(capsys, tmp_path, world_file):
    f = tmp_path / "near.csv"
    f.write_text("2,6.5\n8,6.5\n")
    code, out, _ = run_cli(capsys, "validate", world_file, f, "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["valid"] is True and doc["world_name"] == "cli-test"
    assert doc["world"] == str(world_file) and doc["path"] == str(f)
    assert doc["min_clearance"] == pytest.approx(0.5)
    code, out, _ = run_cli(capsys, "validate", world_file, f, "--json", "--clearance", "0.6")
    assert code == 1
    doc = json.loads(out)
    assert doc["clearance_required"] == 0.6
    assert doc["hits"] == [
        {
            "segment": 0,
            "kind": "clearance",
            "obstacle_ids": ["disk"],
            "contact": [5.0, 6.5],
            "distance": pytest.approx(0.5),
        }
    ]
    code, out, _ = run_cli(capsys, "validate", world_file, f, "--clearance", "0.6")
    assert "clearance 0.5 to disk, closest at (5, 6.5)" in out and "(required 0.6)" in out


def test_cli_single_point(capsys, tmp_path, world_file):
    f = tmp_path / "pt.csv"
    f.write_text("5.5,5\n")
    code, out, _ = run_cli(capsys, "validate", world_file, f)
    assert code == 1 and "  point (5.5, 5)" in out and "segments: 0" in out


def test_cli_bad_input_exits_2(capsys, tmp_path, world_file):
    f = tmp_path / "bad.csv"
    f.write_text("1,1\n2,oops\n")
    code, _, err = run_cli(capsys, "validate", world_file, f)
    assert code == 2 and f"{f}: line 2: y: expected a number, got 'oops'" in err
    good = tmp_path / "good.csv"
    good.write_text("1,1\n")
    code, _, err = run_cli(capsys, "validate", tmp_path / "absent.toml", good)
    assert code == 2 and "absent.toml" in err
    code, _, err = run_cli(capsys, "validate", world_file, good, "--clearance", "-1")
    assert code == 2 and "clearance" in err


@pytest.mark.parametrize("b", [(0.0, 5e-324), (5e-324, 0.0), (1e-300, 1e-300)])
def test_subnormal_segment_is_a_point(b) -> None:
    # Found by hypothesis: a segment of subnormal length next to a unit box at distance 0.5.
    world = World(BOUNDS, (0.5, 0.5), (9.5, 9.5), (Rectangle((0.0, 1.0), (1.0, 1.0)),))
    v = CollisionChecker(world).validate(np.array([(0.0, 0.0), b]))
    assert v.valid
    assert v.min_clearance == pytest.approx(0.5, abs=1e-12)


# -- the index: candidates and blocks against every obstacle at once --------------------------


def brute_validate(checker: CollisionChecker, path, clearance: float = 0.0) -> PathValidation:
    """``validate`` as it was before the index: every segment against every obstacle in one
    (segments x obstacles) call of the exact distances, every obstacle's point test."""
    p = np.asarray(path, dtype=float)
    starts, ends = (p, p) if len(p) == 1 else (p[:-1], p[1:])
    obstacles = checker.world.obstacles
    columns = np.arange(len(obstacles))
    gaps, ts = checker._gaps(starts, ends - starts)
    hits, min_clear = [], math.inf
    for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
        if not obstacles:
            colliding = []
        elif a[0] == b[0] and a[1] == b[1]:
            colliding = [k for k, o in enumerate(obstacles) if o.contains_points(a[None])[0]]
        else:
            colliding = checker._colliding(a, b)
        seg_hits, seg_clear = checker._segment_hits(
            i, a, b, clearance, colliding, columns, gaps[i], ts[i]
        )
        hits += seg_hits
        min_clear = min(min_clear, seg_clear)
    hits.sort(key=lambda h: (h.segment, ["collision", "clearance", "bounds"].index(h.kind)))
    return PathValidation(
        not hits and min_clear >= clearance, tuple(hits), min_clear, clearance, len(p) - 1
    )


def random_scene(
    rng: np.random.Generator, n: int, size: float = 10.0, polygons: bool = False
) -> World:
    """``n`` small circles and rotated rectangles (some axis-aligned) over a square world;
    with ``polygons``, every third obstacle a star-shaped polygon instead."""
    obstacles = []
    for k in range(n):
        centre = tuple(rng.uniform(0, size, 2))
        if polygons and k % 3 == 2:
            m = int(rng.integers(3, 10))
            # One vertex a sector, less than half a turn apart: the ring is simple.
            angles = (np.arange(m) + rng.uniform(0.3, 0.7, m)) * (2 * math.pi / m)
            radii = rng.uniform(0.02, 0.1, m) * size
            ring = np.asarray(centre) + radii[:, None] * np.c_[np.cos(angles), np.sin(angles)]
            obstacles.append(PolygonObstacle(ring.tolist()))
        elif k % 2:
            obstacles.append(Circle(centre, rng.uniform(0.02, 0.06) * size))
        else:
            angle = rng.choice([0.0, 90.0, 45.0, rng.uniform(-180, 180)])
            obstacles.append(Rectangle(centre, tuple(rng.uniform(0.02, 0.1, 2) * size), angle))
    return World((0, 0, size, size), (0, 0), (size, size), tuple(obstacles))


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(0, 80),
    steps=st.integers(1, 40),
    clearance=st.sampled_from([0.0, 0.05, 0.3, 2.0]),
    block=st.sampled_from([4, 64, 2**18]),
    polygons=st.booleans(),
)
def test_indexed_validate_equals_every_obstacle_at_once(seed, n, steps, clearance, block, polygons):
    """Same verdicts, hits, contacts and clearances, to the last bit: the candidates hold the
    nearest obstacle and all within the clearance, and blocks of any size (here down to a
    handful of pairs) round exactly as the single call over everything."""
    rng = np.random.default_rng(seed)
    world = random_scene(rng, n, polygons=polygons)
    walk = np.cumsum(np.vstack([rng.uniform(0, 10, 2), rng.normal(0, 1.5, (steps, 2))]), 0)
    walk[rng.random(len(walk)) < 0.1] = walk[0]  # some zero-length segments
    if rng.random() < 0.3 and n:
        # Through a corner, a polygon's vertex or a circle's pole exactly.
        o = world.obstacles[2 if polygons and n > 2 else 0]
        if isinstance(o, Rectangle):
            walk[len(walk) // 2] = o.corners[0]
        else:
            walk[len(walk) // 2] = o.points[0] if isinstance(o, PolygonObstacle) else o.center
    checker = CollisionChecker(world)
    import pgpp_geo.geometry.collision as collision

    # The index even for these small worlds (by default they take every obstacle).
    saved = collision.GAP_BLOCK_PAIRS, collision.INDEX_MIN_SITES, collision.INDEX_MIN_PAIRS
    collision.GAP_BLOCK_PAIRS, collision.INDEX_MIN_SITES, collision.INDEX_MIN_PAIRS = block, 0, 0
    try:
        got = checker.validate(walk, clearance)
        a, b = walk[0], walk[-1]
        clear = checker.segment_clearance(a, b)
    finally:
        collision.GAP_BLOCK_PAIRS, collision.INDEX_MIN_SITES, collision.INDEX_MIN_PAIRS = saved
    assert got == brute_validate(checker, walk, clearance)
    brute = math.inf if not n else float(checker._gaps(a[None], (b - a)[None])[0].min())
    if not checker._colliding(a, b) or (a == b).all():
        assert clear == brute


def test_validate_memory_does_not_grow_with_the_obstacles():
    """The exact distances are only computed to each segment's candidates, in blocks."""
    import tracemalloc

    rng = np.random.default_rng(3)
    world = random_scene(rng, 2000, size=1000.0)
    path = np.cumsum(np.vstack([[500.0, 500.0], rng.normal(0, 20, (300, 2))]), 0)
    checker = CollisionChecker(world)
    checker.validate(path[:3])  # lazily built trees and polygons are not the path's cost
    tracemalloc.start()
    checker.validate(path, clearance=5.0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6  # all at once it was 300 x 5000 sites x ~80 bytes, about 135 MB


def test_validate_builds_polygons_only_for_the_nearest_boxes() -> None:
    """Every obstacle's polygon (world.shapes) took 6 s and 600 MB for 100,000 circles that
    no segment comes near; the bound on the nearest gap needs only the nearest boxes'."""
    rng = np.random.default_rng(3)
    far = tuple(Circle((float(x), float(y)), 1.0) for x, y in rng.uniform(500, 900, (3000, 2)))
    world = World((0, 0, 100, 100), (5, 5), (95, 95), (Circle((50, 50), 10.0), *far))
    checker = checker_for(world)
    report = checker.validate(np.array([[5.0, 5.0], [5.0, 95.0], [95.0, 95.0]]))
    assert report.valid
    assert math.isclose(report.min_clearance, 35.0)  # (5, 50) to the circle of radius 10 at x=50
    assert "shapes" not in world.__dict__ and len(checker._polygons) <= 2


def test_a_ctrl_c_inside_fcls_callback_is_not_swallowed(monkeypatch) -> None:
    """fcl's C++ traversal printed 'Exception ignored in CollisionCallBack' and went on (a
    Ctrl-C during an A* plan's segment checks, found by the CI run of the interrupt tests)."""
    world = World((0, 0, 100, 100), (5, 5), (95, 95), (Circle((50, 50), 10.0),))
    checker = checker_for(world)

    def interrupted(*args: object) -> bool:
        raise KeyboardInterrupt

    monkeypatch.setattr(checker, "_touches", interrupted)
    with pytest.raises(KeyboardInterrupt):
        checker._segment_touches(np.array([5.0, 50.0]), np.array([95.0, 50.0]))


def test_a_ctrl_c_inside_the_all_contacts_callback_is_not_swallowed(monkeypatch) -> None:
    import fcl

    world = World((0, 0, 100, 100), (5, 5), (95, 95), (Circle((50, 50), 10.0),))
    checker = checker_for(world)

    def interrupted(*args: object) -> bool:
        raise KeyboardInterrupt

    monkeypatch.setattr(fcl, "defaultCollisionCallback", interrupted)
    with pytest.raises(KeyboardInterrupt):
        checker._colliding(np.array([5.0, 50.0]), np.array([95.0, 50.0]))


def test_broad_phase_hands_back_only_the_obstacles_near_a_segment():
    # fcl's AABB tree splits along a node's longest extent: prisms as tall as the world made
    # it split along z (every centre 0) and hand every obstacle to every query (issue 17).
    # Counted, not timed: a short segment among 400 obstacles meets a handful of boxes.
    obstacles = [
        Circle((10.0 + 20 * i, 10.0 + 20 * j), 3.0, id=f"c{i}-{j}")
        if (i + j) % 2
        else Rectangle((10.0 + 20 * i, 10.0 + 20 * j), (6.0, 4.0), angle=30.0, id=f"r{i}-{j}")
        for i in range(20)
        for j in range(20)
    ]
    world = World((0, 0, 400, 400), (1, 1), (399, 399), tuple(obstacles))
    checker = CollisionChecker(world)
    assert checker.segment_free((0.5, 20.0), (6.0, 20.0))  # between r0-0 and c0-1
    assert not checker.segment_free((195.0, 210.0), (215.0, 210.0))  # through c10-10's row
    assert checker.counts.segments == 2
    assert 1 <= checker.counts.pairs <= 6
    assert checker.counts.exact >= 1
    checker.validate(np.array([[0.5, 20.0], [6.0, 20.0], [6.0, 25.0]]))
    assert checker.counts.pairs <= 12


def test_counts_count_each_kind_of_query():
    world = World((0, 0, 10, 10), (1, 1), (9, 9), (Circle((5, 5), 1, id="c"),))
    checker = CollisionChecker(world)
    checker.point_free((2.0, 2.0))
    checker.point_free((5.0, 5.0))
    checker.segment_free((1.0, 5.0), (9.0, 5.0))
    assert (checker.counts.points, checker.counts.segments) == (2, 1)
    assert (checker.counts.pairs, checker.counts.exact) == (1, 1)
