"""Polygon obstacles: the shape's normalisation and errors, and its exact kernels against shapely.

The kernels (pgpp_geo/geometry/exact.py) test a polygon on its edges; shapely's predicates
are exact for polygons, so away from touching every verdict must agree, and entries and
gaps agree to rounding. Segments through two vertices are built on purpose: they meet the
polygon at its vertices (shapely may see them miss by an ulp, so they are checked alone).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from pgpp_geo import GeometryError, Polygon, World
from pgpp_geo.geometry.exact import (
    in_polygon,
    polygon_contains_at,
    polygon_entry,
    polygon_gap_at,
    polygon_span_at,
)
from pgpp_geo.geometry.shapes import polygon_rings

SCALE = 50.0
FAR = 1e-9 * SCALE  # a gap or depth below this may round either way


def star(rng: np.random.Generator, center: np.ndarray, size: float) -> Polygon:
    """A simple ring: sorted random angles, random radii (non-convex in general)."""
    m = int(rng.integers(3, 12))
    angles = np.sort(rng.uniform(0.0, 2 * math.pi, m))
    radii = rng.uniform(0.3, 1.0, m) * size
    ring = center + np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    return Polygon([tuple(v) for v in (ring if rng.random() < 0.5 else ring[::-1])])


def u_shape() -> Polygon:
    """A U of integer corners with collinear runs: an open side up, a trap for a segment."""
    return Polygon(
        [(0, 0), (6, 0), (12, 0), (12, 10), (9, 10), (9, 3), (3, 3), (3, 10), (0, 10), (0, 5)]
    )


def polygons(seed: int, count: int) -> list[Polygon]:
    rng = np.random.default_rng(seed)
    out = [u_shape()]
    while len(out) < count:
        try:
            out.append(star(rng, rng.uniform(-SCALE, SCALE, 2), rng.uniform(2.0, 15.0)))
        except GeometryError:
            continue  # a rare collinear draw
    return out


def lists(p: Polygon) -> tuple[list[float], list[float]]:
    xs, ys = p.points.T.tolist()
    return xs, ys


def test_vertices_are_normalised() -> None:
    clockwise = [(0, 0), (0, 2), (2, 2), (2, 0), (0, 0)]
    p = Polygon([*clockwise, (0, 0)])
    assert p.vertices == ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))
    repeated = Polygon([(0, 0), (1, 0), (1, 0), (1, 1)])
    assert repeated.vertices == ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0))
    assert p.bounds == (0.0, 0.0, 2.0, 2.0) and p.center == (1.0, 1.0)
    assert p.convex and not u_shape().convex
    assert p == Polygon(p.vertices) and hash(p) == hash(Polygon(p.vertices))


@pytest.mark.parametrize(
    ("vertices", "message"),
    [
        ([(0, 0), (1, 1), (0, 1), (1, 0)], "crosses or touches itself near"),
        ([(0, 0), (2, 0), (2, 2), (1, 0), (0, 2)], "crosses or touches itself"),
        ([(0, 0), (1, 0), (2, 0)], "encloses no area"),
        ([(0, 0), (1, 0), (0, 0)], "at least 3 distinct vertices, got 2"),
        ([(0, 0), (math.nan, 1), (1, 1)], "vertices[1]: must be two finite numbers"),
        ([(0, 0), (1,), (1, 1)], "vertices[1]: must be two finite numbers"),
        (5, "must be a list of [x, y] pairs"),
    ],
)
def test_bad_rings_are_precise_errors(vertices: object, message: str) -> None:
    with pytest.raises(GeometryError) as info:
        Polygon(vertices)  # type: ignore[arg-type]
    assert message in str(info.value)


def test_membership_agrees_with_shapely() -> None:
    rng = np.random.default_rng(1)
    for p in polygons(1, 40):
        shape = p.to_shapely()
        x0, y0, x1, y1 = p.bounds
        pts = rng.uniform((x0 - 1, y0 - 1), (x1 + 1, y1 + 1), (300, 2))
        pts[:10] = p.points[rng.integers(0, len(p.vertices), 10)]  # on vertices: inside
        depth = shapely.distance(shapely.points(pts), shape.exterior)
        clear = depth > FAR
        expected = shapely.intersects(shapely.points(pts), shape)
        got = in_polygon(pts[:, 0], pts[:, 1], p.points)
        xs, ys = lists(p)
        scalar = [polygon_contains_at(x, y, xs, ys, 0, len(xs)) for x, y in pts.tolist()]
        assert (got == scalar).all()
        assert (got[clear] == expected[clear]).all()
        assert got[:10].all()


def test_segments_agree_with_shapely() -> None:
    rng = np.random.default_rng(2)
    checked = 0
    for p in polygons(2, 60):
        shape = p.to_shapely()
        xs, ys = lists(p)
        x0, y0, x1, y1 = p.bounds
        for _ in range(60):
            a, b = rng.uniform((x0 - 3, y0 - 3), (x1 + 3, y1 + 3), (2, 2))
            d = b - a
            line = shapely.LineString([a, b])
            gap = shapely.distance(line, shape)
            inside = shapely.intersection(line, shape)
            t0, t1 = polygon_span_at(a[0], a[1], d[0], d[1], xs, ys, 0, len(xs))
            got_gap, at = polygon_gap_at(a[0], a[1], d[0], d[1], xs, ys, 0, len(xs))
            assert got_gap == pytest.approx(gap, abs=FAR)
            point = a + at * d
            assert shapely.distance(shapely.Point(point), shape) == pytest.approx(gap, abs=FAR)
            if gap > FAR:
                assert t0 > t1 and polygon_entry(a, b, d, xs, ys) is None
                continue
            if inside.length > FAR:  # crosses: first and last points agree
                ts = (shapely.get_coordinates(inside) - a) @ d / (d @ d)
                assert t0 == pytest.approx(ts.min(), abs=1e-9)
                assert t1 == pytest.approx(ts.max(), abs=1e-9)
                assert polygon_entry(a, b, d, xs, ys) == pytest.approx(ts.min(), abs=1e-9)
                checked += 1
    assert checked > 500


def test_segments_through_vertices_and_along_edges_meet() -> None:
    rng = np.random.default_rng(3)
    for p in polygons(3, 40):
        xs, ys = lists(p)
        n = len(xs)
        for _ in range(20):
            i, j = rng.choice(n, 2, replace=False)
            u, v = p.points[i], p.points[j]
            # Beyond both vertices, on their line: meets at least at the two vertices.
            a = u + (u - v) * rng.uniform(0.01, 1.0)
            b = v + (v - u) * rng.uniform(0.01, 1.0)
            d = b - a
            t0, t1 = polygon_span_at(a[0], a[1], d[0], d[1], xs, ys, 0, n)
            assert t0 <= t1
            assert polygon_gap_at(a[0], a[1], d[0], d[1], xs, ys, 0, n)[0] == 0.0
        # Inside one edge, both ends on it: touches (closed shape).
        k = int(rng.integers(0, n))
        u, v = p.points[k], p.points[(k + 1) % n]
        a, b = u + 0.25 * (v - u), u + 0.75 * (v - u)
        assert (
            polygon_entry(a, b, b - a, xs, ys) is not None
            or not (in_polygon(np.array([a[0]]), np.array([a[1]]), p.points)[0])
        )


def test_a_diagonal_through_the_interior_meets() -> None:
    """Corner to corner through a square: both edges at each corner may round out of [0, 1]."""
    rng = np.random.default_rng(4)
    for _ in range(2000):
        c = rng.uniform(-1e3, 1e3, 2)
        h = rng.uniform(0.1, 10.0)
        t = rng.uniform(0, 2 * math.pi)
        axes = np.array([[math.cos(t), math.sin(t)], [-math.sin(t), math.cos(t)]])
        corners = c + np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) @ axes
        p = Polygon([tuple(v) for v in corners])
        xs, ys = lists(p)
        u, v = p.points[0], p.points[2]
        a, b = u + (u - v), v + (v - u)
        t0, t1 = polygon_span_at(a[0], a[1], *(b - a), xs, ys, 0, 4)
        assert t0 <= t1
        assert t0 == pytest.approx(1 / 3, abs=1e-9) and t1 == pytest.approx(2 / 3, abs=1e-9)


def test_rings_end_to_end() -> None:
    ps = polygons(5, 4)
    xs, ys, start = polygon_rings(ps)
    assert start.tolist()[0] == 0 and start[-1] == len(xs) == sum(len(p.vertices) for p in ps)
    for k, p in enumerate(ps):
        assert np.array_equal(np.column_stack([xs, ys])[start[k] : start[k + 1]], p.points)
    empty = polygon_rings([])
    assert len(empty[0]) == 0 and empty[2].tolist() == [0]


def test_world_points_in_polygons() -> None:
    ps = polygons(6, 8)
    world = World((-80, -80, 80, 80), (-79, -79), (79, 79), tuple(ps))
    rng = np.random.default_rng(6)
    pts = rng.uniform(-80, 80, (4000, 2))
    union = shapely.union_all([p.to_shapely() for p in ps])
    far = shapely.distance(shapely.points(pts), union.boundary) > FAR
    expected = ~shapely.intersects(shapely.points(pts), union)
    free = world.points_free(pts)
    assert (free[far] == expected[far]).all()
    assert [world.point_free(q) for q in pts[:300]] == free[:300].tolist()
