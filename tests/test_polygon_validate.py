"""Exact validation with polygon obstacles, against shapely's exact predicates.

Random worlds of 1000 x 1000 mix circles, rotated rectangles and polygons: convex ones (the
hull of random points), star-shaped ones (sorted random angles and radii: simple, rarely
convex) and axis-aligned L and U shapes with integer vertices, some of them collinear. Each
world's path runs through random points and through the touching cases: segments through
polygon vertices, ending on them, and along edges. Shapely decides (GEOS's predicates are
exact on the doubles): each segment's verdict and the obstacles it touches, where it first
meets them, the obstacles closer than the clearance and every distance. A pair within
:data:`BAND` of touching (or of the clearance) may go either way and is left out of the
verdicts; the touching cases built exactly (integer vertices, a segment ending on a vertex)
must be collisions, and a segment passing through a vertex within rounding too.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry.collision import (
    INDEX_MIN_PAIRS,
    INDEX_MIN_SITES,
    CollisionChecker,
    validate_path,
)
from pgpp_geo.geometry.exact import polygon_gap_at, polygon_gaps, polygon_span_at
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle, polygon_rings
from pgpp_geo.geometry.world import World

SIZE = 1000.0
# Within this of touching (or of the clearance), in world units, either verdict is right.
BAND = 1e-12 * SIZE
# Contacts and distances agree to this, in world units.
TOL = 1e-9 * SIZE
CLEARANCE = 6.0
WORLDS = 24
RANDOM_POINTS = 400  # per world: with the touching cases, about 450 segments


def star(rng: np.random.Generator, centre: np.ndarray, radius: float, n: int) -> Polygon:
    """A star-shaped ring about ``centre``: sorted random angles, random radii."""
    while True:
        angles = np.sort(rng.uniform(0, 2 * math.pi, n))
        radii = radius * rng.uniform(0.25, 1.0, n)
        ring = centre + radii[:, None] * np.c_[np.cos(angles), np.sin(angles)]
        try:
            return Polygon([tuple(v) for v in ring.tolist()])
        except GeometryError:  # two angles within rounding: the ring touched itself
            continue


def convex(rng: np.random.Generator, centre: np.ndarray, radius: float) -> Polygon:
    """The convex hull of a few random points about ``centre``."""
    points = shapely.MultiPoint(centre + radius * rng.uniform(-1, 1, (int(rng.integers(3, 12)), 2)))
    hull = np.asarray(points.convex_hull.exterior.coords)[:-1]
    return Polygon([tuple(v) for v in hull.tolist()])


def l_or_u(rng: np.random.Generator, centre: np.ndarray, radius: float) -> Polygon:
    """An axis-aligned L or U with integer vertices, some collinear (midpoints of sides)."""
    x, y = (int(v) for v in centre - radius)
    w = max(2, int(radius * 2 / 3)) // 2 * 2
    if rng.random() < 0.5:
        ring = [(x, y), (x + w, y), (x + 2 * w, y), (x + 2 * w, y + w), (x + w, y + w),
                (x + w, y + 3 * w), (x, y + 3 * w), (x, y + w)]  # fmt: skip
    else:
        ring = [(x, y), (x + 3 * w, y), (x + 3 * w, y + 3 * w), (x + 2 * w, y + 3 * w),
                (x + 2 * w, y + w), (x + w, y + w), (x + w, y + 3 * w), (x, y + 3 * w),
                (x, y + 3 * w // 2)]  # fmt: skip
    return Polygon([(float(a), float(b)) for a, b in ring])


def scene(seed: int, n: int) -> World:
    """``n`` obstacles, a fifth each circles, rectangles, convex, star and L/U polygons."""
    rng = np.random.default_rng(seed)
    scale = math.sqrt(0.2 * SIZE * SIZE / n / math.pi)
    obstacles: list = []
    for k in range(n):
        centre = rng.uniform(0.05 * SIZE, 0.95 * SIZE, 2)
        radius = float(scale * rng.uniform(0.5, 1.5))
        kind = k % 5
        if kind == 0:
            obstacles.append(Circle(tuple(centre), radius, id=f"c{k}"))
        elif kind == 1:
            size = tuple(scale * rng.uniform(0.6, 2.4, 2))
            angle = float(rng.choice([0.0, 90.0, rng.uniform(-180, 180)]))
            obstacles.append(Rectangle(tuple(centre), size, angle, id=f"r{k}"))
        else:
            shape = {2: convex, 3: star, 4: l_or_u}[kind]
            args = (rng, centre, radius) + ((int(rng.integers(3, 15)),) if kind == 3 else ())
            obstacles.append(Polygon(shape(*args).vertices, id=f"p{k}"))
    return World((0, 0, SIZE, SIZE), (0, 0), (SIZE, SIZE), tuple(obstacles))


def shape_of(o) -> ShapelyPolygon:
    """The exact shapely polygon of a rectangle or polygon (corners computed here)."""
    if isinstance(o, Polygon):
        return ShapelyPolygon(o.vertices)
    t = math.radians(o.angle)
    u, v = np.array([math.cos(t), math.sin(t)]), np.array([-math.sin(t), math.cos(t)])
    w, h = o.size[0] / 2, o.size[1] / 2
    c = np.asarray(o.center, float)
    return ShapelyPolygon(
        [c - w * u - h * v, c + w * u - h * v, c + w * u + h * v, c - w * u + h * v]
    )


def touching_cases(rng: np.random.Generator, world: World) -> tuple[list, list]:
    """Segments that touch one of 20 polygons exactly or within rounding of a vertex.

    Returns ``(segments, must)``: (a, b) pairs, and for each the polygon index it must be
    reported touching.
    """
    segments, must = [], []
    polygons = [k for k, o in enumerate(world.obstacles) if isinstance(o, Polygon)]
    for k in sorted(rng.permutation(polygons)[:20].tolist()):
        o = world.obstacles[k]
        p = o.points
        n = len(p)
        j = int(rng.integers(n))
        v, nxt, prev = p[j], p[(j + 1) % n], p[j - 1]
        away = v + rng.uniform(-60, 60, 2)
        segments += [(away, v.copy()), (v.copy(), nxt.copy())]  # ending on a vertex; an edge
        # Through the vertex and on: the line rounds off it by ulps.
        segments.append((away, v + (v - away) * rng.uniform(0.2, 1.5)))
        # Tangent at a convex vertex (the line along the bisector's normal meets only v).
        e0, e1 = (v - prev) / np.hypot(*(v - prev)), (nxt - v) / np.hypot(*(nxt - v))
        if e0[0] * e1[1] - e0[1] * e1[0] > 1e-3:
            along = e0 + e1
            segments.append((v - 20 * along, v + 30 * along))
        # Points: a vertex, a point inside.
        inner = np.array(ShapelyPolygon(o.vertices).representative_point().coords[0])
        segments += [(v.copy(), v.copy()), (inner, inner.copy())]
        if o.vertices[0][0] == int(o.vertices[0][0]):  # an integer L or U: exact cases
            x, y = o.vertices[0]  # the lower left corner, convex
            segments.append((np.array([x - 5, y + 5]), np.array([x + 5, y - 5])))
            (x0, y0), (x1, _) = o.vertices[0], o.vertices[1]
            segments.append((np.array([x0 - 7, y0]), np.array([x1 + 7, y0])))  # along the base
            segments.append((np.array([x0 + 1, y0]), np.array([x0 + 2, y0])))  # inside it
            xl = o.bounds[0]
            segments.append((np.array([xl, o.bounds[1] - 3]), np.array([xl, o.bounds[3] + 3])))
        must += [k] * (len(segments) - len(must))
    return segments, must


def in_bounds(p: np.ndarray) -> np.ndarray:
    return np.clip(p, 0, SIZE)


class Reference:
    """Shapely's answers for every segment of ``path`` against every obstacle of ``world``."""

    def __init__(self, world: World, path: np.ndarray) -> None:
        self.world, self.path = world, path
        segs = shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))
        still = (path[:-1] == path[1:]).all(axis=1)
        segs[still] = shapely.points(path[:-1][still])  # GEOS on a zero-length line: no
        self.segs = segs
        n = len(world.obstacles)
        self.touch = np.zeros((len(segs), n), bool)
        self.gap = np.zeros((len(segs), n))
        self.unsure = np.zeros((len(segs), n), bool)
        # Each polygon, shrunk by BAND and grown by 2 BAND.
        self.shapes: dict[int, ShapelyPolygon] = {}
        self.inner: dict[int, ShapelyPolygon] = {}
        self.grown: dict[int, ShapelyPolygon] = {}
        for k, o in enumerate(world.obstacles):
            if isinstance(o, Circle):
                d = shapely.distance(segs, Point(o.center)) - o.radius
                self.touch[:, k], self.gap[:, k] = d <= 0, np.maximum(d, 0.0)
                self.unsure[:, k] = np.abs(d) <= BAND
                continue
            shape = self.shapes[k] = shape_of(o)
            inner = self.inner[k] = shape.buffer(-BAND, join_style="mitre")
            self.grown[k] = shape.buffer(2 * BAND)
            meets = shapely.intersects(segs, shape)
            g = shapely.distance(segs, shape)
            self.touch[:, k], self.gap[:, k] = meets, np.where(meets, 0.0, g)
            self.unsure[:, k] = (meets & ~shapely.intersects(segs, inner)) | (~meets & (g <= BAND))

    def window(self, i: int, k: int) -> tuple[float, float]:
        """Where (0 to 1) segment ``i`` may first meet obstacle ``k``: from the first point
        within ``2 BAND`` of it to the first point ``BAND`` deep (or the last near one)."""
        a, b = self.path[i], self.path[i + 1]
        o = self.world.obstacles[k]
        if isinstance(o, Circle):
            lo, last = disk_span(a, b, o.center, o.radius + 2 * BAND)
            deep, _ = disk_span(a, b, o.center, o.radius - BAND)
            return lo, last if math.isnan(deep) else deep
        seg = LineString([a, b])
        lo, last = line_span(seg, self.grown[k])
        deep, _ = line_span(seg, self.inner[k])
        return lo, last if math.isnan(deep) else deep


def disk_span(a: np.ndarray, b: np.ndarray, centre, r: float) -> tuple[float, float]:
    """First and last t in [0, 1] of ``a + t (b - a)`` in the disk; nan when it misses."""
    d, f = b - a, a - np.asarray(centre)
    qa, qb, qc = d @ d, 2 * f @ d, f @ f - r * r
    disc = qb * qb - 4 * qa * qc
    if disc < 0:
        return math.nan, math.nan
    t0, t1 = (-qb - math.sqrt(disc)) / (2 * qa), (-qb + math.sqrt(disc)) / (2 * qa)
    if t1 < 0 or t0 > 1:
        return math.nan, math.nan
    return max(t0, 0.0), min(t1, 1.0)


def line_span(seg: LineString, shape) -> tuple[float, float]:
    """First and last t in [0, 1] of ``seg`` in ``shape``; nan when it misses."""
    cut = seg.intersection(shape)
    if cut.is_empty:
        return math.nan, math.nan
    ts = [seg.project(Point(p)) / seg.length for p in shapely.get_coordinates(cut)]
    return min(ts), max(ts)


def world_path(seed: int, n: int) -> tuple[World, np.ndarray, dict[int, int]]:
    """World ``seed``, a path through random points and its touching cases, and which
    segment must touch which polygon."""
    world = scene(seed, n)
    rng = np.random.default_rng(seed + 1000)
    points = [rng.uniform(0, SIZE, 2)]
    must: dict[int, int] = {}
    specials, polygons = touching_cases(rng, world)
    inside = [all(((p >= 0) & (p <= SIZE)).all() for p in ab) for ab in specials]
    specials = [ab for ab, ok in zip(specials, inside, strict=True) if ok]
    polygons = [k for k, ok in zip(polygons, inside, strict=True) if ok]
    order = rng.permutation(len(specials))
    per_gap = max(1, RANDOM_POINTS // max(1, len(specials)))
    for pos in order.tolist():
        for _ in range(per_gap):
            # Long segments across the world and short ones among the obstacles.
            far = rng.random() < 0.2
            step = rng.uniform(0, SIZE, 2) if far else points[-1] + rng.normal(0, 20, 2)
            points.append(in_bounds(step))
        a, b = specials[pos]
        points.append(a)
        must[len(points) - 1] = polygons[pos]
        points.append(b)
    while len(points) < RANDOM_POINTS + 2 * len(specials) + 1:
        points.append(in_bounds(points[-1] + rng.normal(0, 20, 2)))
    path = np.array(points, dtype=float)
    assert (path >= 0).all() and (path <= SIZE).all()
    return world, path, must


def check_world(seed: int, n: int) -> int:
    """Every check of the module's docstring on world ``seed``; returns its segment count."""
    world, path, must = world_path(seed, n)
    ref = Reference(world, path)
    segments = len(path) - 1
    ids = np.array(world.obstacle_ids)
    index = {oid: k for k, oid in enumerate(ids)}
    got = validate_path(world, path, CLEARANCE)
    collisions = {h.segment: h for h in got.hits if h.kind == "collision"}
    near = {h.segment: h for h in got.hits if h.kind == "clearance"}
    assert not [h for h in got.hits if h.kind == "bounds"]
    # Random segments (no end on a touching case): few answers within the band of touching.
    random_rows = np.setdiff1d(np.arange(segments), [j + s for j in must for s in (-1, 0, 1)])
    assert ref.unsure[random_rows].mean() < 1e-3
    checker = CollisionChecker(world)
    for i in range(segments):
        a, b = path[i], path[i + 1]
        sure = ~ref.unsure[i]
        hit = collisions.get(i)
        reported = {index[oid] for oid in hit.obstacle_ids} if hit else set()
        expected = set(np.flatnonzero(ref.touch[i] & sure).tolist())
        assert reported - set(np.flatnonzero(~sure).tolist()) == expected, (seed, i)
        if i in must:
            assert must[i] in reported, (seed, i, "a touching case")
        assert checker.segment_free(a, b) == (not reported), (seed, i)
        d = b - a
        length = math.hypot(*d)
        if reported and length == 0:
            assert hit.contact == (a[0], a[1])
        elif reported:
            windows = [ref.window(i, k) for k in reported]
            lo, hi = min(w[0] for w in windows), min(w[1] for w in windows)
            c = np.asarray(hit.contact) - a
            t = float(c @ d) / (length * length)
            assert abs(float(c[0] * d[1] - c[1] * d[0])) / length <= TOL  # on the segment
            assert lo * length - TOL <= t * length <= hi * length + TOL, (seed, i, t, lo, hi)
        # The clearance: the obstacles closer than it, the nearest one, where.
        close = ~ref.touch[i] & (ref.gap[i] < CLEARANCE)
        unsure_near = ~sure | (np.abs(ref.gap[i] - CLEARANCE) <= BAND)
        hit = near.get(i)
        reported_near = {index[oid] for oid in hit.obstacle_ids} if hit else set()
        expected = set(np.flatnonzero(close & ~unsure_near).tolist())
        assert reported_near - set(np.flatnonzero(unsure_near).tolist()) == expected, (seed, i)
        if hit is not None:
            nearest = min(reported_near, key=lambda k: ref.gap[i, k])
            assert hit.distance == pytest.approx(ref.gap[i, nearest], abs=TOL)
            # The contact is the segment's point nearest that obstacle.
            o = world.obstacles[nearest]
            if isinstance(o, Circle):
                off = math.hypot(*(np.asarray(hit.contact) - o.center)) - o.radius
            else:
                off = shapely.distance(Point(hit.contact), ref.shapes[nearest])
            assert off == pytest.approx(hit.distance, abs=TOL)
        clear = checker.segment_clearance(a, b)
        assert clear == pytest.approx(ref.gap[i].min(), abs=TOL), (seed, i)
    assert got.min_clearance == pytest.approx(ref.gap.min(), abs=TOL)
    # A real mix: many segments hit polygons, many are free, many pass within the clearance.
    polygon = np.array([isinstance(o, Polygon) for o in world.obstacles])
    assert 0.2 < ref.touch[:, polygon].any(axis=1).mean() and len(collisions) < 0.9 * segments
    assert len(near) > 0.05 * segments
    return segments


@pytest.mark.parametrize("seed", range(WORLDS))
def test_validate_agrees_with_shapely_on_polygon_worlds(seed: int) -> None:
    # Small worlds take every obstacle for every segment; large ones the index.
    n = 25 if seed % 3 else 150
    world = scene(seed, n)
    sites = CollisionChecker(world)._site_count
    if n == 150:
        assert sites >= INDEX_MIN_SITES and RANDOM_POINTS * sites > INDEX_MIN_PAIRS
    else:
        assert sites < INDEX_MIN_SITES
    assert sum(isinstance(o, Polygon) and not o.convex for o in world.obstacles) >= n // 5
    assert check_world(seed, n) >= 10_000 / WORLDS


def test_polygon_gaps_equal_polygon_gap_at() -> None:
    """The numpy form against the scalar one on every pair the segment does not meet: the
    same t, the same distance up to the last bit of hypot; 0 for a point inside."""
    rng = np.random.default_rng(7)
    world = scene(7, 60)
    polygons = [o for o in world.obstacles if isinstance(o, Polygon)]
    xs, ys, start = polygon_rings(polygons)
    a = rng.uniform(0, SIZE, (200, 2))
    d = rng.normal(0, 40, (200, 2))
    d[::10] = 0.0  # points
    d[5::10] = 0.5 * rng.uniform(-1, 1, (20, 2)) * 1e-300  # subnormal-length segments
    a[::20] = [o.points.mean(axis=0) for o in polygons[:10]]  # points inside (convex ones)
    n, m = len(a), len(polygons)
    pair_gaps, pair_ts = polygon_gaps(
        np.repeat(a, m, axis=0), np.repeat(d, m, axis=0), xs, ys,
        np.tile(start[:-1], n), np.tile(start[1:], n),
    )  # fmt: skip
    gaps, ts = pair_gaps.reshape(n, m), pair_ts.reshape(n, m)
    met = compared = 0
    for k, o in enumerate(polygons):
        ring_xs, ring_ys = o.points.T.tolist()
        for i in range(len(a)):
            args = (a[i, 0], a[i, 1], d[i, 0], d[i, 1], ring_xs, ring_ys, 0, len(ring_xs))
            gap, t = polygon_gap_at(*args)
            t0, t1 = polygon_span_at(*args)
            if t0 <= t1:
                met += 1
                if not d[i].any():
                    assert (gaps[i, k], ts[i, k]) == (0.0, 0.0)
                continue
            compared += 1
            assert gaps[i, k] == pytest.approx(gap, rel=4e-16)
            assert ts[i, k] == t
    assert met > 20 and compared > 5000


def test_broad_phase_box_holds_the_polygon() -> None:
    """fcl's box of a polygon misses no segment that touches it (GEOS decides exactly),
    touching cases included, at scales from 1e-6 to 1e6 and away from the origin."""
    rng = np.random.default_rng(11)
    for scale, offset in [(1.0, 0.0), (1e-6, 0.0), (1e6, 0.0), (1.0, 3e4)]:
        base = scene(int(rng.integers(1000)), 40)
        polygons = tuple(
            Polygon([(x * scale + offset, y * scale + offset) for x, y in o.vertices])
            for o in base.obstacles
            if isinstance(o, Polygon)
        )
        lo, hi = offset, offset + SIZE * scale
        world = World((lo, lo, hi, hi), (lo, lo), (hi, hi), polygons)
        checker = CollisionChecker(world)
        checker._touches = lambda k, a, b, d: True  # fcl's candidates, unconfirmed
        shapes = [ShapelyPolygon(o.vertices) for o in polygons]
        path, _ = touching_cases(rng, world)
        random = [(rng.uniform(lo, hi, 2), rng.uniform(lo, hi, 2)) for _ in range(300)]
        for a, b in [*path, *random]:
            if (a == b).all():
                continue
            fcl_hits = set(checker._colliding(a, b))
            truth = {k for k, s in enumerate(shapes) if s.intersects(LineString([a, b]))}
            assert truth <= fcl_hits, (scale, offset, a, b)


def one_polygon(vertices) -> World:
    return World((0, 0, 20, 20), (0, 0), (20, 20), (Polygon(vertices, id="p"),))


U = [(2, 2), (11, 2), (11, 11), (8, 11), (8, 5), (5, 5), (5, 11), (2, 11), (2, 6.5)]


@pytest.mark.parametrize(
    ("a", "b", "contact"),
    [
        ((1, 1), (3, 0), None),  # misses
        ((0, 4), (4, 0), (2, 2)),  # through a convex corner only
        ((0, 2), (15, 2), (2, 2)),  # along the base
        ((3, 2), (4, 2), (3, 2)),  # inside the base
        ((2, 0), (2, 15), (2, 2)),  # along the left side, over its collinear vertex
        ((2, 6.5), (0, 8), (2, 6.5)),  # ending on the collinear vertex
        ((6.5, 15), (6.5, 5), (6.5, 5)),  # down the U's slot onto its floor
        ((5, 15), (5, 12), None),  # stops short of the slot's corner
        ((3, 12), (7, 12), None),  # over the slot's arms, above them
        ((0, 11), (15, 11), (2, 11)),  # along the arms' tops, across the slot's mouth
        ((6.5, 11), (6.5, 6), None),  # inside the slot
        ((5.5, 11), (7.5, 5.5), None),  # inside the slot, diagonally
        ((4, 12), (9, 7), (5, 11)),  # through the slot's corner
    ],
)
def test_touching_a_polygon_is_a_collision(a, b, contact) -> None:
    world = one_polygon(U)
    report = validate_path(world, np.array([a, b], dtype=float))
    hits = [h for h in report.hits if h.kind == "collision"]
    shape = ShapelyPolygon(U)
    assert shape.intersects(LineString([a, b])) == (contact is not None)  # GEOS agrees
    if contact is None:
        assert report.valid and report.min_clearance > 0
        return
    assert [h.obstacle_ids for h in hits] == [("p",)]
    assert hits[0].contact == pytest.approx(contact, abs=1e-12)
    assert report.min_clearance == 0.0 and not report.valid


def test_tangent_through_a_rounded_vertex_is_a_collision() -> None:
    """A short segment tangent at a star's convex vertex (its ends rounded off the line
    through it) touches it there; moved 1e-9 of the world away, it is free."""
    rng = np.random.default_rng(3)
    tangents = 0
    while tangents < 200:
        p = star(rng, rng.uniform(40, 60, 2), 30.0, int(rng.integers(3, 12)))
        world = World((0, 0, 100, 100), (0, 0), (100, 100), (p,))
        j = int(rng.integers(len(p.vertices)))
        prev, v, nxt = p.points[j - 1], p.points[j], p.points[(j + 1) % len(p.vertices)]
        e0, e1 = (v - prev) / np.hypot(*(v - prev)), (nxt - v) / np.hypot(*(nxt - v))
        if e0[0] * e1[1] - e0[1] * e1[0] < 0.05:
            continue  # not convex enough for the tangent to stay clear of the sides
        tangents += 1
        along = (e0 + e1) / np.hypot(*(e0 + e1))
        out = np.array([along[1], -along[0]])  # outward: the interior is on the left of e0
        a, b = v - rng.uniform(0.01, 0.1) * along, v + rng.uniform(0.01, 0.1) * along
        report = validate_path(world, np.array([a, b]))
        (hit,) = report.hits
        assert hit.contact == pytest.approx(tuple(v), abs=1e-9 * 100)
        assert validate_path(world, np.array([a, b]) + 1e-7 * out).valid


def test_ending_on_a_sloping_edge_is_a_collision() -> None:
    """An end exactly on an edge between vertices (integer edge, representable points): in
    about one segment in ten ``a + (b - a)`` rounds off ``b``, and the test from ``a`` alone
    missed 2 % of them; the test from ``b`` itself sees each (exact.polygon_entry's ``b``)."""
    rng = np.random.default_rng(5)
    triangle = Polygon([(0.0, 0.0), (400.0, 200.0), (0.0, 300.0)], id="t")
    world = World((-2000, -2000, 1000, 1000), (-2000, -2000), (1000, 1000), (triangle,))
    checker = CollisionChecker(world)
    rounded = 0
    for _ in range(1000):
        x = float(rng.integers(1, 400)) + rng.choice([0.0, 0.5])
        b = np.array([x, x / 2])  # on the edge y = x / 2
        a = np.array([rng.uniform(-1000, 1000), rng.uniform(-1900.3, -1300.3)])
        rounded += bool((a + (b - a) != b).any())
        for path in ([a, b], [b, a]):
            report = validate_path(world, np.array(path))
            (hit,) = report.hits
            assert hit.obstacle_ids == ("t",)
            assert hit.contact == pytest.approx(tuple(b), abs=1e-12 * 1000)
            assert not checker.segment_free(*path)
    assert rounded > 30


def test_cli_validates_a_polygon_world(capsys, tmp_path) -> None:
    from pgpp_geo.cli import main

    world = tmp_path / "u.toml"
    world.write_text(
        "bounds = [0, 0, 20, 20]\nstart = [1, 1]\ngoal = [19, 19]\n\n[[obstacles]]\n"
        f'type = "polygon"\nid = "u"\nvertices = {[list(v) for v in U]}\n'
    )
    into, onto = tmp_path / "into.csv", tmp_path / "onto.csv"
    into.write_text("6.5,15\n6.5,6\n")  # down the slot, stopping above its floor
    onto.write_text("6.5,15\n6.5,5\n")
    assert main(["validate", str(world), str(into), "--clearance", "0.9"]) == 0
    assert capsys.readouterr().out.startswith("VALID")
    assert main(["validate", str(world), str(onto)]) == 1
    assert "    collides with u, first contact at (6.5, 5)" in capsys.readouterr().out.splitlines()


# -- any scale: exact rational geometry on the very doubles the checker gets -----------------


def _orient(p, q, r) -> Fraction:
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def _on_box(p, q, r) -> bool:
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])


def _segments_meet(a, b, p, q) -> bool:
    d1, d2, d3, d4 = _orient(p, q, a), _orient(p, q, b), _orient(a, b, p), _orient(a, b, q)
    if ((d1 > 0) != (d2 > 0) and d1 != 0 and d2 != 0) and (
        (d3 > 0) != (d4 > 0) and d3 != 0 and d4 != 0
    ):
        return True
    return any(
        d == 0 and _on_box(s, t, r)
        for d, (s, t, r) in ((d1, (p, q, a)), (d2, (p, q, b)), (d3, (a, b, p)), (d4, (a, b, q)))
    )


def _point_segment_dist2(p, a, b) -> Fraction:
    dx, dy = b[0] - a[0], b[1] - a[1]
    dd = dx * dx + dy * dy
    t = min(Fraction(1), max(Fraction(0), ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / dd))
    ex, ey = a[0] + t * dx - p[0], a[1] + t * dy - p[1]
    return ex * ex + ey * ey


def _inside(p, ring) -> bool:
    """Strictly inside or on the boundary (crossing rule, exact)."""
    inside = False
    for k, s in enumerate(ring):
        t = ring[(k + 1) % len(ring)]
        if _orient(s, t, p) == 0 and _on_box(s, t, p):
            return True
        if (s[1] <= p[1]) != (t[1] <= p[1]) and (_orient(s, t, p) > 0) == (t[1] > s[1]):
            inside = not inside
    return inside


def _edges(ring):
    return [(s, ring[(k + 1) % len(ring)]) for k, s in enumerate(ring)]


def _exact_gap2(a, b, ring) -> Fraction:
    """Squared distance from segment a-b to the closed polygon ``ring`` (0 when they meet)."""
    if _inside(a, ring) or any(_segments_meet(a, b, p, q) for p, q in _edges(ring)):
        return Fraction(0)
    return min(
        min(_point_segment_dist2(v, a, b) for v in ring),
        min(_point_segment_dist2(e, p, q) for p, q in _edges(ring) for e in (a, b)),
    )


def _depth2(q, ring) -> Fraction:
    """Squared depth of ``q`` in the polygon (0 outside)."""
    if not _inside(q, ring):
        return Fraction(0)
    return min(_point_segment_dist2(q, p, r) for p, r in _edges(ring))


@pytest.mark.slow  # exact-Fraction reference
def test_polygon_verdicts_agree_with_exact_geometry_at_any_scale() -> None:
    """A segment 1.5e-9 to 1e-2 world sizes outside a polygon (parallel to an edge, or past a
    convex vertex) is valid, and as far inside collides, in worlds of size 1e-8 to 1e90
    offset up to 1e4 sizes: decided in Fractions on the doubles given, with ``delta = 1e-9
    D`` (docs/worldfile.md, "Tolerances")."""
    rng = np.random.default_rng(19)
    free = collide = 0
    for _ in range(600):
        size = 10.0 ** rng.uniform(-7.9, 90)
        offset = float(rng.choice([0.0, 1.0, -30.0, 1e3, -1e4])) * size
        centre = np.array([offset + size / 2, offset / 3 + size / 2])
        if rng.random() < 0.5:
            shape = star(rng, centre, 0.3 * size, int(rng.integers(3, 12)))
        else:
            unit = l_or_u(rng, np.array([50.0, 50.0]), 30.0)
            shape = Polygon(
                [tuple(centre + (np.array(v) - 50) * size / 100) for v in unit.vertices]
            )
        p = shape.points
        n = len(p)
        j = int(rng.integers(n))
        gap = size * 10.0 ** rng.uniform(math.log10(1.5e-9), -2) * rng.choice([1.0, -1.0])
        v, nxt, prev = p[j], p[(j + 1) % n], p[j - 1]
        edge = (nxt - v) / np.hypot(*(nxt - v))
        if rng.random() < 0.5:
            # Parallel to an edge, about its middle, at the gap outward (the interior is on
            # the left of a counter-clockwise edge).
            out = np.array([edge[1], -edge[0]])
            half = 0.3 * np.hypot(*(nxt - v))
            mid = (v + nxt) / 2 + gap * out
            a, b = mid - half * rng.uniform(0.2, 1) * edge, mid + half * rng.uniform(0.2, 1) * edge
        else:
            e0 = (v - prev) / np.hypot(*(v - prev))
            if e0[0] * edge[1] - e0[1] * edge[0] <= 0.05:
                continue  # reflex or flat: no tangent line past it
            along = (e0 + edge) / np.hypot(*(e0 + edge))
            out = np.array([along[1], -along[0]])
            reach = 0.05 * min(np.hypot(*(v - prev)), np.hypot(*(nxt - v)))
            a, b = v + gap * out - reach * along, v + gap * out + reach * along
        world = World((offset, offset / 3, offset + size, offset / 3 + size), (offset, offset / 3),
                      (offset + size, offset / 3 + size), (shape,))  # fmt: skip
        ring = [tuple(Fraction(c) for c in w) for w in shape.vertices]
        fa, fb = tuple(Fraction(c) for c in a), tuple(Fraction(c) for c in b)
        delta2 = Fraction(1e-9 * size) ** 2
        checker = CollisionChecker(world)
        report = validate_path(world, np.array([a, b]))
        if _exact_gap2(fa, fb, ring) > delta2:
            assert checker.segment_free(a, b) and report.valid and report.min_clearance > 0
            free += 1
        else:
            # A point of the segment (its midpoint, exactly) at least delta deep.
            mid = tuple((s + t) / 2 for s, t in zip(fa, fb, strict=True))
            if _depth2(mid, ring) >= delta2:
                assert not checker.segment_free(a, b)
                assert not report.valid and report.min_clearance == 0.0
                assert report.hits[0].kind == "collision"
                collide += 1
    assert free > 200 and collide > 200, (free, collide)
