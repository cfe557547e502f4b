"""The exact kernels (pgpp_geo/geometry/exact.py) against shapely, and their edge cases.

Shapely's distances are exact for polygons (a rectangle is one) and for a point, so a circle
is measured from its centre. Away from touching (a true gap or depth above 1e-9 of the
coordinates) every verdict must agree; the entry points and gaps agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from pgpp_geo.geometry.collision import validate_path
from pgpp_geo.geometry.exact import (
    box_local,
    box_slack,
    circle_entries,
    circle_entry,
    in_box,
    in_disk,
    pair_local,
    point_gaps,
    rectangle_entries,
    rectangle_entry,
    segment_gaps,
)
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World

SCALE = 100.0
FAR = 1e-9 * SCALE  # a gap or depth below this may round either way

coord = st.floats(-SCALE, SCALE, allow_nan=False, allow_infinity=False)
extent = st.floats(0.01 * SCALE, 0.5 * SCALE, allow_nan=False, allow_infinity=False)
angle = st.one_of(st.sampled_from([0.0, 90.0, 45.0, -30.0]), st.floats(-180.0, 180.0))
pad = st.sampled_from([0.0, 0.0, 0.01 * SCALE, -0.001 * SCALE])


def circles() -> st.SearchStrategy[Circle]:
    return st.builds(Circle, st.tuples(coord, coord), extent)


def rectangles() -> st.SearchStrategy[Rectangle]:
    return st.builds(Rectangle, st.tuples(coord, coord), st.tuples(extent, extent), angle)


def segments() -> st.SearchStrategy[tuple[np.ndarray, np.ndarray]]:
    """``(a, b)``; about one in four a point (``a == b``)."""
    point = st.tuples(coord, coord).map(lambda p: np.array(p, dtype=float))
    pair = st.tuples(point, point)
    return st.one_of(pair, pair, pair, point.map(lambda p: (p, p.copy())))


def grown_polygon(r: Rectangle, pad_: float) -> shapely.Polygon:
    half = np.array(r.size) / 2 + pad_
    local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
    return shapely.Polygon(np.asarray(r.center) + local @ r.axes)


def line(a: np.ndarray, b: np.ndarray) -> shapely.Geometry:
    """The segment for shapely: a point when shorter than rounding (GEOS distances to a
    segment of subnormal length are wrong: seen inf for 0)."""
    tiny = math.dist(a, b) <= 1e-6 * FAR
    return shapely.Point(a) if tiny else shapely.LineString([a, b])


def first_t(geom: shapely.Geometry, a: np.ndarray, b: np.ndarray) -> float:
    """The smallest parameter along ``a -> b`` of the points of ``geom`` (part of the line)."""
    coords = shapely.get_coordinates(geom)
    d = b - a
    dd = float(d @ d)
    return float(min(((c - a) @ d) / dd for c in coords)) if dd else 0.0


# -- points ----------------------------------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(c=circles(), x=coord, y=coord, pad_=pad)
def test_in_disk_against_the_distance(c: Circle, x: float, y: float, pad_: float) -> None:
    gap = shapely.Point(x, y).distance(shapely.Point(c.center)) - (c.radius + pad_)
    if abs(gap) > FAR:
        r2 = (c.radius + pad_) ** 2
        dx, dy = x - c.center[0], y - c.center[1]
        assert bool(in_disk(dx, dy, r2)) == (gap < 0)
        assert bool(in_disk(dx, dy, r2, strict=True)) == (gap < 0)
        # Floats and arrays give one answer.
        assert in_disk(np.array([dx]), np.array([dy]), r2)[0] == in_disk(dx, dy, r2)


@settings(max_examples=300, deadline=None)
@given(r=rectangles(), x=coord, y=coord, pad_=pad)
def test_in_box_against_shapely(r: Rectangle, x: float, y: float, pad_: float) -> None:
    poly = grown_polygon(r, pad_)
    p = shapely.Point(x, y)
    gap = p.distance(poly.exterior) * (-1 if poly.contains(p) else 1)
    if abs(gap) > FAR:
        hx, hy = r.size[0] / 2 + pad_, r.size[1] / 2 + pad_
        local = box_local(np.array([[x, y], [x, y]]), np.asarray(r.center), r.axes)
        assert bool(in_box(local[0, 0], local[0, 1], hx, hy)) == (gap < 0)
        pairs = pair_local(np.array([[x, y]]) - r.center, r.axes[None])
        assert bool(in_box(pairs[0, 0], pairs[0, 1], hx, hy, strict=True)) == (gap < 0)


def test_points_on_the_boundary() -> None:
    # Closed: the boundary is inside; open (strict): outside.
    assert in_disk(3.0, 4.0, 25.0) and not in_disk(3.0, 4.0, 25.0, strict=True)
    assert in_box(2.0, -1.0, 2.0, 1.0) and not in_box(2.0, -1.0, 2.0, 1.0, strict=True)
    assert in_box(2.0, 0.0, 2.0, 1.0) and not in_box(2.0, 0.0, 2.0, 1.0, strict=True)
    # A 45-degree square of half side 1: its corner lies on the x axis at sqrt(2).
    r = Rectangle((0.0, 0.0), (2.0, 2.0), 45.0)
    inside = r.contains_points(np.array([[math.sqrt(2) - 1e-12, 0.0], [1.0, 0.0]]))
    outside = r.contains_points(np.array([[math.sqrt(2) + 1e-12, 0.0], [1.0, 1.0]]))
    assert inside.all() and not outside.any()


def test_box_local_and_pair_local_agree_to_rounding() -> None:
    rng = np.random.default_rng(0)
    r = Rectangle((3.0, -2.0), (4.0, 1.0), 33.0)
    p = rng.uniform(-10, 10, (50, 2))
    batch = box_local(p, np.asarray(r.center), r.axes)
    pairs = pair_local(p - r.center, np.broadcast_to(r.axes, (50, 2, 2)))
    np.testing.assert_allclose(batch, pairs, rtol=0, atol=1e-14)
    # Pair by pair, the answer does not depend on the batch.
    assert np.array_equal(pair_local(p[:1] - r.center, r.axes[None]), pairs[:1])


# -- segment entry ---------------------------------------------------------------------------


@pytest.mark.slow  # hypothesis against shapely
@settings(max_examples=400, deadline=None)
@given(c=circles(), seg=segments(), pad_=pad)
def test_circle_entry_against_shapely(c: Circle, seg, pad_: float) -> None:
    a, b = seg
    d = b - a
    r = c.radius + pad_
    gap = line(a, b).distance(shapely.Point(c.center)) - r
    t = circle_entry(a, d, c.center, c.radius, pad_)
    (tv,) = circle_entries(a[None], d[None], np.array([c.center]), np.array([c.radius]), pad_)
    if abs(gap) > FAR:
        assert (t is not None) == (gap < 0) == (not math.isnan(tv))
    if t is not None and not math.isnan(tv):
        assert tv == pytest.approx(t, abs=1e-12)
        # Where it enters: on the grown circle, or the start when that is inside already.
        depth = math.dist(a + t * d, c.center) - r
        assert depth <= FAR and (t == 0.0 or depth >= -FAR)
        if t > 0:
            assert line(a, a + max(0.0, t - 1e-6) * d).distance(shapely.Point(c.center)) > r - FAR


@pytest.mark.slow  # hypothesis against shapely
@settings(max_examples=400, deadline=None)
@given(rect=rectangles(), seg=segments(), pad_=pad)
def test_rectangle_entry_against_shapely(rect: Rectangle, seg, pad_: float) -> None:
    a, b = seg
    d = b - a
    poly = grown_polygon(rect, pad_)
    geom = line(a, b)
    half = (rect.size[0] / 2, rect.size[1] / 2)
    t = rectangle_entry(a, d, rect.center, rect.axes, half, pad_)
    (tv,) = rectangle_entries(
        a[None], d[None], np.array([rect.center]), rect.axes[None], np.array([half]), pad_
    )
    meets = geom.intersects(poly)
    near = geom.distance(poly.exterior) <= FAR  # touching, or crossing a side
    if not near or (meets and (geom.within(poly) or poly.contains(shapely.Point(a)))):
        assert (t is not None) == meets == (not math.isnan(tv))
    if t is not None and not math.isnan(tv):
        assert tv == pytest.approx(t, abs=1e-12)
    if t is not None and meets and not near:
        assert t == pytest.approx(first_t(geom.intersection(poly), a, b), abs=1e-9)


def test_entry_edge_cases() -> None:
    c = (0.0, 0.0)
    a, d = np.array([-5.0, 1.0]), np.array([10.0, 0.0])
    # Tangent: the line y = 1 touches the unit circle at (0, 1), half way.
    assert circle_entry(a, d, c, 1.0) == 0.5
    assert circle_entry(a, d, c, 1.0 - 1e-9) is None
    # A pad grows the circle: the segment enters radius 2 where x = -sqrt(3).
    assert circle_entry(a, d, c, 1.0, 1.0) == pytest.approx((5 - math.sqrt(3)) / 10)
    # Zero length: a point, inside or not.
    assert circle_entry(np.array([0.5, 0.0]), np.zeros(2), c, 1.0) == 0.0
    assert circle_entry(np.array([1.5, 0.0]), np.zeros(2), c, 1.0) is None
    entries = circle_entries(
        np.array([[0.5, 0.0], [1.5, 0.0], [-5.0, 1.0]]),
        np.array([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0]]),
        np.zeros((3, 2)),
        np.ones(3),
    )
    assert entries[0] == 0.0 and math.isnan(entries[1]) and entries[2] == 0.5
    # Along a rectangle's side (closed): enters at the corner; a shrunk one is missed.
    axes, half = np.eye(2), (1.0, 1.0)
    assert rectangle_entry(np.array([-3.0, 1.0]), np.array([6.0, 0.0]), c, axes, half) == (
        pytest.approx(2 / 6)
    )
    assert rectangle_entry(np.array([-3.0, 1.0]), np.array([6.0, 0.0]), c, axes, half, -1e-9) is (
        None
    )
    # A rotated square (45 degrees) met at its corner on the x axis.
    r = Rectangle((0.0, 0.0), (2.0, 2.0), 45.0)
    t = rectangle_entry(np.array([3.0, 0.0]), np.array([-6.0, 0.0]), r.center, r.axes, half)
    assert t == pytest.approx((3 - math.sqrt(2)) / 6)
    # A subnormal direction is a point for the slabs: no warning, no nan.
    with np.errstate(all="raise"):
        got = rectangle_entries(
            np.array([[0.5, 0.5], [3.0, 3.0]]),
            np.array([[5e-324, 0.0], [0.0, 5e-324]]),
            np.zeros((2, 2)),
            np.broadcast_to(axes, (2, 2, 2)),
            np.ones((2, 2)),
        )
    assert got[0] == 0.0 and math.isnan(got[1])
    with np.errstate(over="raise", divide="raise", invalid="raise"):
        got = circle_entries(
            np.array([[0.0, 0.5], [0.0, 2.0]]),
            np.array([[3e-160, 0.0], [3e-160, 0.0]]),
            np.zeros((2, 2)),
            np.ones(2),
        )
    assert got[0] == 0.0 and math.isnan(got[1])
    assert rectangle_entry(np.array([0.5, 0.5]), np.array([5e-324, 0.0]), c, axes, half) == 0.0


# -- distances -------------------------------------------------------------------------------


def gaps_of(shapes: list[Circle | Rectangle], starts: np.ndarray, ends: np.ndarray):
    """:func:`segment_gaps` over ``shapes`` (circles first, then rectangles, as given)."""
    circles_ = [o for o in shapes if isinstance(o, Circle)]
    rects = [o for o in shapes if isinstance(o, Rectangle)]
    sites = [o.center for o in circles_] + [tuple(c) for o in rects for c in o.corners]
    radii = [o.radius for o in circles_] + [0.0] * (4 * len(rects))
    axes = np.array([o.axes for o in rects]).reshape(-1, 2, 2)
    centres = np.array([o.center for o in rects]).reshape(-1, 2)
    frame = (
        axes[:, 0].copy(),
        axes[:, 1].copy(),
        (axes[:, 0] * centres).sum(axis=1),
        (axes[:, 1] * centres).sum(axis=1),
        np.array([o.size for o in rects]).reshape(-1, 2) / 2,
    )
    return segment_gaps(
        starts,
        ends - starts,
        np.array(sites, dtype=float).reshape(-1, 2),
        np.array(radii),
        len(circles_),
        frame,
    )


@pytest.mark.slow  # hypothesis against shapely
@settings(max_examples=150, deadline=None)
@given(
    shapes=st.lists(st.one_of(circles(), rectangles()), min_size=1, max_size=5),
    segs=st.lists(segments(), min_size=2, max_size=5),
)
def test_segment_gaps_against_shapely(shapes, segs) -> None:
    shapes = sorted(shapes, key=lambda o: isinstance(o, Rectangle))  # circles first
    starts = np.array([s[0] for s in segs])
    ends = np.array([s[1] for s in segs])
    gaps, ts = gaps_of(shapes, starts, ends)
    for i, (a, b) in enumerate(segs):
        geom = line(a, b)
        for k, o in enumerate(shapes):
            if isinstance(o, Circle):
                true = max(0.0, geom.distance(shapely.Point(o.center)) - o.radius)
            else:
                true = geom.distance(o.to_shapely())
            if true > 0:  # a crossed rectangle may report > 0 (the callers know it collides)
                assert gaps[i, k] == pytest.approx(true, abs=1e-12 * SCALE)
                p = a + ts[i, k] * (b - a)
                assert o_distance(o, p) == pytest.approx(true, abs=1e-12 * SCALE)
            assert 0.0 <= ts[i, k] <= 1.0


def o_distance(o: Circle | Rectangle, p: np.ndarray) -> float:
    if isinstance(o, Circle):
        return max(0.0, math.dist(p, o.center) - o.radius)
    return float(shapely.Point(p).distance(o.to_shapely()))


def test_gap_edge_cases() -> None:
    c = Circle((0.0, 0.0), 1.0)
    r = Rectangle((5.0, 0.0), (2.0, 2.0), 0.0)
    starts = np.array([[-5.0, 1.0], [0.0, 3.0], [4.0, 1.0], [5.0, 3.0]])
    ends = np.array([[5.0, 1.0], [0.0, 3.0], [6.0, 1.0], [5.0, 3.0]])
    gaps, ts = gaps_of([c, r], starts, ends)
    # Tangent to the circle: 0, half way; a point 2 above it; along the box's side: 0.
    assert gaps[0, 0] == 0.0 and ts[0, 0] == 0.5
    assert gaps[1, 0] == 2.0 and ts[1, 0] == 0.0
    assert gaps[2, 1] == 0.0
    # A point above the box: 2 to its top side.
    assert gaps[3, 1] == 2.0


def test_box_slack_is_relative_and_never_zero() -> None:
    assert box_slack(1e5, -3.0) == pytest.approx(1e-4)
    assert box_slack(1e-12) == pytest.approx(1e-21)
    assert box_slack() > 0 and box_slack(0.0) > 0


@pytest.mark.slow  # hypothesis against shapely
@settings(max_examples=300, deadline=None)
@given(
    shapes=st.lists(st.one_of(circles(), rectangles()), min_size=1, max_size=6), x=coord, y=coord
)
def test_point_gaps_against_shapely(shapes, x: float, y: float) -> None:
    """Outside: shapely's distance to the shape; inside: minus its distance to the boundary."""
    circle = np.array([isinstance(o, Circle) for o in shapes])
    axes = np.array([(1.0, 0.0) if isinstance(o, Circle) else o.axes[0] for o in shapes])
    gaps = point_gaps(
        np.array([x, y]),
        np.array([o.center for o in shapes]),
        circle,
        np.array([o.radius if isinstance(o, Circle) else 0.0 for o in shapes]),
        np.array([(0.0, 0.0) if isinstance(o, Circle) else o.size for o in shapes]) / 2,
        axes[:, 0],
        axes[:, 1],
    )
    point = shapely.Point(x, y)
    for o, gap in zip(shapes, gaps, strict=True):
        if isinstance(o, Circle):
            expected = point.distance(shapely.Point(o.center)) - o.radius
        else:
            polygon = o.to_shapely()
            inside = polygon.contains(point)
            expected = -polygon.exterior.distance(point) if inside else polygon.distance(point)
        assert gap == pytest.approx(expected, abs=FAR), (o, gap, expected)


def test_a_segment_ending_on_a_side_meets_the_rectangle() -> None:
    """An end exactly on a side touches the closed rectangle, whichever end and whatever the
    start: from the start alone, ``a - centre`` rounds and missed 1 in 16 of these."""
    rng = np.random.default_rng(3)
    center, axes, half = (0.6, 1.0), np.eye(2), (0.6, 0.5)  # x in [0, 1.2], y in [0.5, 1.5]
    for _ in range(4000):
        b = np.array([0.0, rng.uniform(0.5, 1.5)])  # on the side x = 0, exactly
        a = np.array([-rng.uniform(1e-3, 5.0), rng.uniform(-5.0, 5.0)])
        assert rectangle_entry(a, b - a, center, axes, half) is not None, (a, b)
        t = rectangle_entry(b, a - b, center, axes, half)  # the touching end first
        assert t == 0.0, (a, b)


def test_a_start_rounded_onto_a_side_is_seen_from_the_other_end() -> None:
    """(eps, 0) -> (0, 1) crosses the strip 0 <= x <= eps/2 of the rectangle's side x = 0
    from y = 0.5: ``eps - 0.6`` rounds to ``-0.6`` for eps <= 1e-17, and the start then
    seemed to leave along the side."""
    rect = Rectangle((0.6, 1.0), (1.2, 1.0), 0.0)
    half = (rect.size[0] / 2, rect.size[1] / 2)
    world = World((0, 0, 10, 10), (5, 5), (9, 9), (rect,))
    for eps in (1e-15, 1e-17, 1e-20, 5e-324):
        a, b = np.array([eps, 0.0]), np.array([0.0, 1.0])
        assert rectangle_entry(a, b - a, rect.center, rect.axes, half) == 0.5
        verdict = validate_path(world, np.array([a, b]))
        assert not verdict.valid and verdict.hits[0].obstacle_ids == ("0",)


def test_the_scalar_and_pairwise_forms_give_the_same_verdicts_near_the_boundary() -> None:
    """One kernel in two forms: the pairwise numpy verdicts are the scalar ones, bit for bit,
    on segments that end within a few ulps of the boundary (where a formula written twice
    would part)."""
    from pgpp_geo.geometry.exact import circle_meets_at, rectangle_span_at

    rng = np.random.default_rng(11)
    n = 4000
    centers = rng.uniform(-50, 50, (n, 2))
    radii = rng.uniform(0.5, 20, n)
    theta = rng.uniform(0, 2 * np.pi, n)
    # Ends on the circle, nudged by a few ulps in or out; starts anywhere.
    ends = centers + (radii * (1 + rng.integers(-4, 5, n) * 2.2e-16))[:, None] * np.stack(
        [np.cos(theta), np.sin(theta)], axis=1
    )
    starts = rng.uniform(-80, 80, (n, 2))
    steps = ends - starts
    pairwise = ~np.isnan(circle_entries(starts, steps, centers, radii))
    scalar = [circle_meets_at(*(starts[k] - centers[k]), *steps[k], radii[k]) for k in range(n)]
    assert pairwise.tolist() == scalar
    assert 0 < sum(scalar) < n  # both verdicts occur
    angles = rng.uniform(0, 2 * np.pi, n)
    axes = np.stack(
        [
            np.stack([np.cos(angles), np.sin(angles)], 1),
            np.stack([-np.sin(angles), np.cos(angles)], 1),
        ],
        axis=1,
    )
    half = rng.uniform(0.5, 20, (n, 2))
    corners = centers + (half[:, 0:1] * axes[:, 0] + half[:, 1:2] * axes[:, 1])
    entries = rectangle_entries(starts, corners - starts, centers, axes, half)
    spans = [
        rectangle_span_at(*(starts[k] - centers[k]), *(corners[k] - starts[k]),
                          *axes[k, 0], *axes[k, 1], *half[k])
        for k in range(n)
    ]  # fmt: skip
    assert [t0 <= t1 for t0, t1 in spans] == (~np.isnan(entries)).tolist()
    hit = ~np.isnan(entries)
    assert [t0 for (t0, t1), h in zip(spans, hit, strict=True) if h] == entries[hit].tolist()
