"""The bucket checks (pgpp_geo.geometry.bucket_grid, bucket_kernel) on polygon obstacles, and the
planners they serve (the OMPL peers, DE and ABC) on polygon worlds.

The checks' verdicts are held to the exact kernels (polygon_contains_at, polygon_entry,
circle_entry, rectangle_entry over every obstacle), to shapely's away from touching, and the
compiled kernels to the plain-Python closures, on random worlds of convex and non-convex
polygons (star-shaped rings, axis-aligned L and U shapes with integer and collinear vertices)
among circles and rectangles, with queries on and within ulps of vertices and edges, along
edges and through vertices. Until validation knows polygons, the planners' paths are checked
here with shapely.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from pgpp_geo import Circle, Rectangle, get_planner
from pgpp_geo.baselines.waypoints import WaypointProblem, _polygon_depth
from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry import bucket_kernel, collision
from pgpp_geo.geometry.bucket_grid import BucketChecks
from pgpp_geo.geometry.bucket_kernel import FREE, IN_DOUBT
from pgpp_geo.geometry.collision import PathValidation
from pgpp_geo.geometry.exact import (
    circle_entry,
    polygon_contains_at,
    polygon_entry,
    rectangle_entry,
)
from pgpp_geo.geometry.shapes import Polygon
from pgpp_geo.geometry.world import World
from pgpp_geo.pgpp.planner import load_kernels
from pgpp_geo.planning.smoothing import shortcut_path

WORLDS = 24  # random worlds; each gets about 1,200 point and segment queries


@pytest.fixture(scope="module")
def kernels() -> tuple:
    """The prebuilt module's (point_check, segment_check), built first if there is none."""
    load_kernels()
    found = bucket_kernel.compiled_checks()
    if found is None:
        pytest.skip("the compiled bucket checks could not be built here")
    return found


# -- worlds ----------------------------------------------------------------------------------


def _star(rng: np.random.Generator, centre: np.ndarray, size: float) -> Polygon:
    """A star-shaped ring about ``centre`` (sorted random angles and radii): simple, often
    not convex."""
    while True:
        n = int(rng.integers(3, 13))
        angles = np.sort(rng.uniform(0, 2 * math.pi, n))
        radii = size * rng.uniform(0.25, 1.0, n)
        ring = centre + np.c_[radii * np.cos(angles), radii * np.sin(angles)]
        try:
            return Polygon([tuple(p) for p in ring.tolist()])
        except GeometryError:  # angles too close together: a degenerate ring
            continue


def _regular(rng: np.random.Generator, centre: np.ndarray, size: float) -> Polygon:
    """A rotated regular polygon (convex, irrational vertices)."""
    n = int(rng.integers(3, 9))
    angles = rng.uniform(0, 2 * math.pi) + 2 * math.pi * np.arange(n) / n
    return Polygon((centre + size * np.c_[np.cos(angles), np.sin(angles)]).tolist())


def _l_or_u(rng: np.random.Generator, x: int, y: int, s: int) -> Polygon:
    """An axis-aligned L or U of integer vertices, some sides split by collinear vertices,
    the U opening to a random side."""
    t = max(1, s // 4)
    if rng.random() < 0.5:
        ring = [(0, 0), (s, 0), (s, t), (t, t), (t, s), (0, s)]  # an L
    else:
        ring = [(0, 0), (s, 0), (s, s), (s - t, s), (s - t, t), (t, t), (t, s), (0, s)]  # a U
    # Collinear vertices: each side split at its integer middle with probability 1/2.
    split = []
    for k, (p, q) in enumerate(zip(ring, ring[1:] + ring[:1], strict=True)):
        split.append(p)
        mid = ((p[0] + q[0]) // 2, (p[1] + q[1]) // 2)
        if mid not in (p, q) and rng.random() < 0.5 and k % 2 == 0:
            split.append(mid)
    turns = int(rng.integers(4))
    for _ in range(turns):  # quarter turns about the origin: integers stay integers
        split = [(-b, a) for a, b in split]
    return Polygon([(x + a, y + b) for a, b in split])


def _world(seed: int) -> World:
    """Polygons of every kind among circles and rectangles, some overlapping, on a map that
    is sometimes far from the origin."""
    rng = np.random.default_rng(seed)
    x0, y0 = (0, 0) if seed % 3 else (1000, -500)
    w, h = 100, 80
    obstacles: list = []
    for _ in range(int(rng.integers(4, 12))):
        c = rng.uniform((x0 + 5, y0 + 5), (x0 + w - 5, y0 + h - 5))
        obstacles.append((_star if rng.random() < 0.6 else _regular)(rng, c, rng.uniform(2, 12)))
    for _ in range(int(rng.integers(2, 6))):
        x, y = rng.integers((x0 + 5, y0 + 5), (x0 + w - 5, y0 + h - 5))
        obstacles.append(_l_or_u(rng, int(x), int(y), int(rng.integers(4, 20))))
    for _ in range(int(rng.integers(1, 5))):
        c = tuple(rng.uniform((x0, y0), (x0 + w, y0 + h)).tolist())
        if rng.random() < 0.5:
            obstacles.append(Circle(c, float(rng.uniform(0.5, 6))))
        else:
            size = tuple(rng.uniform(0.5, 10, 2).tolist())
            obstacles.append(Rectangle(c, size, float(rng.choice([0.0, rng.uniform(-90, 90)]))))
    return World((x0, y0, x0 + w, y0 + h), (x0, y0), (x0 + w, y0 + h), tuple(obstacles))


# -- queries ---------------------------------------------------------------------------------


def _nudged(p: np.ndarray) -> np.ndarray:
    """``p`` (n, 2), a float step either way of each coordinate, and 1e-12 relative steps."""
    scale = 1e-12 * max(1.0, float(np.abs(p).max()))
    steps = [p + s * np.array(d) for s in (-scale, scale) for d in ((1, 0), (0, 1), (1, 1))]
    return np.vstack([p, np.nextafter(p, np.inf), np.nextafter(p, -np.inf), *steps])


def _queries(world: World, seed: int) -> tuple[list, list]:
    """Points (random, on and near every polygon's vertices and edges) and segments (random,
    vertex to vertex, along edges and beyond them, through vertices, across collinear runs,
    between boundary points, zero-length)."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = world.bounds
    lo, hi = np.array([x0, y0]), np.array([x1, y1])
    rings = [o.points for o in world.obstacles if isinstance(o, Polygon)]
    vertices = np.vstack(rings)
    on_edges = np.vstack([r + rng.uniform(0, 1, (len(r), 1)) * (np.roll(r, -1, 0) - r)
                          for r in rings])  # fmt: skip
    edge = np.vstack([_nudged(vertices), _nudged(on_edges)])
    around = rng.uniform(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo), (250, 2))
    points = np.vstack([around, edge[rng.choice(len(edge), min(len(edge), 350), replace=False)]])

    a = rng.uniform(lo, hi, (200, 2))
    segments = list(zip(a, a + rng.exponential(8, (200, 1)) * rng.normal(size=(200, 2)),
                        strict=True))  # fmt: skip
    for r in rings:
        n = len(r)
        for k in range(n):
            p, q = r[k], r[(k + 1) % n]
            e = q - p
            segments += [(p, q), (q, p), (p - e, p), (q, q + 0.5 * e), (p - e, q + e),
                         (p + 0.25 * e, p + 0.75 * e), (q + 1e-9 * e, q + e)]  # fmt: skip
            f = r[(k + 2) % n] - q
            if e[0] * f[1] == e[1] * f[0]:  # a collinear run: across it, and beyond
                segments += [(p, r[(k + 2) % n]), (p - e, r[(k + 2) % n] + e)]
        for k in rng.choice(n, min(n, 3), replace=False):  # through a vertex, any direction
            u = rng.normal(size=2)
            segments.append((r[k] - u, r[k] + u))
            # Passing it at a few ulps, about exact.VERTEX_ULPS's reach, either side.
            ulp = np.finfo(float).eps * (np.abs(r[k]).sum() + np.abs(u).sum())
            for m in (-40, -17, -16, -15, -8, -1, 1, 8, 15, 16, 17, 20, 40, 64):
                off = r[k] + m * ulp * np.array([-u[1], u[0]]) / np.hypot(*u)
                segments.append((off - u, off + u))
        i, j = rng.integers(0, n, (2, 4))  # diagonals (and edges, and points)
        segments += list(zip(r[i], r[j], strict=True))
    i, j = rng.integers(0, len(edge), (2, 200))
    segments += list(zip(edge[i], edge[j], strict=True))
    segments += [(p, p) for p in edge[rng.choice(len(edge), 30)]]
    return (
        [tuple(map(float, p)) for p in points],
        [(tuple(map(float, p)), tuple(map(float, q))) for p, q in segments],
    )


# -- oracles ---------------------------------------------------------------------------------


def _in_bounds(world: World, p: tuple) -> bool:
    x0, y0, x1, y1 = world.bounds
    return x0 <= p[0] <= x1 and y0 <= p[1] <= y1


def _point_oracle(world: World, p: tuple) -> bool:
    """Free by the exact kernels, every obstacle tried."""
    if not _in_bounds(world, p):
        return False
    for o in world.obstacles:
        if isinstance(o, Polygon):
            xs, ys = o.points.T.tolist()
            if polygon_contains_at(p[0], p[1], xs, ys, 0, len(xs)):
                return False
        elif o.contains_points(np.array([p]))[0]:
            return False
    return True


def _hits(o, a: np.ndarray, d: np.ndarray) -> bool:
    if isinstance(o, Polygon):
        xs, ys = o.points.T.tolist()
        return polygon_entry(a, a + d, d, xs, ys) is not None
    if isinstance(o, Circle):
        return circle_entry(a, d, o.center, o.radius) is not None
    return rectangle_entry(a, d, o.center, o.axes, (o.size[0] / 2, o.size[1] / 2)) is not None


def _segment_oracle(world: World, a: tuple, b: tuple) -> bool:
    """Free by the exact kernels, every obstacle tried (a point when ``a == b``)."""
    if not (_in_bounds(world, a) and _in_bounds(world, b)):
        return False
    if a == b:
        return _point_oracle(world, a)
    pa = np.array(a)
    d = np.array(b) - pa
    return not any(_hits(o, pa, d) for o in world.obstacles)


def _without_polygons(world: World) -> World:
    return World(world.bounds, world.start, world.goal,
                 tuple(o for o in world.obstacles if not isinstance(o, Polygon)))  # fmt: skip


def _shapely_verdicts(world: World, geoms: np.ndarray, others_free: list[bool]) -> np.ndarray:
    """Free (1), blocked (0) or undecided (-1) for each of ``geoms`` (n,).

    The polygons by shapely away from touching: met by the polygon shrunk by 1e-9 of the
    coordinates, or farther than that from it; the rest by ``others_free`` (the bounds,
    circles and rectangles by the exact kernels).
    """
    tol = 1e-9 * max(abs(v) for v in world.bounds)
    hit = ~np.array(others_free, dtype=bool)
    unclear = np.zeros(len(geoms), dtype=bool)
    for o in world.obstacles:
        if isinstance(o, Polygon):
            shape = o.to_shapely()
            meets = shapely.intersects(geoms, shape.buffer(-tol))
            hit |= meets
            unclear |= ~meets & (shapely.distance(geoms, shape) <= tol)
    return np.where(hit, 0, np.where(unclear, -1, 1))


# -- the checks ------------------------------------------------------------------------------


def test_polygon_checks_are_the_exact_kernels_and_shapely(kernels: tuple) -> None:
    """>= 20,000 queries over 24 random worlds: bucket verdicts (compiled and plain) equal to
    the exact kernels', to shapely's away from touching; the raw compiled kernel never wrong
    (and in doubt only near circles and rectangles: it decides polygons itself)."""
    point_check, segment_check = kernels
    totals = {"queries": 0, "shapely": 0, "blocked": 0, "doubts": 0}
    for seed in range(WORLDS):
        world = _world(seed)
        checks = BucketChecks(world)
        assert checks.compiled
        address = checks.point_free.buffer.ctypes.data  # type: ignore[attr-defined]
        points, segments = _queries(world, seed + 100)
        point_truth = [_point_oracle(world, p) for p in points]
        segment_truth = [_segment_oracle(world, a, b) for a, b in segments]
        for p, truth in zip(points, point_truth, strict=True):
            assert checks.plain_point_free(p) == truth, (seed, p)
            assert checks.point_free(p) == truth, (seed, p)
            assert world.point_free(p) == truth, (seed, p)
            raw = point_check(p[0], p[1], address)
            assert raw == IN_DOUBT or (raw == FREE) == truth, (seed, p, raw)
        for (a, b), truth in zip(segments, segment_truth, strict=True):
            assert checks.plain_segment_free(a, b) == truth, (seed, a, b)
            assert checks.segment_free(a, b) == truth, (seed, a, b)
            raw = segment_check(a[0], a[1], b[0], b[1], address)
            assert raw == IN_DOUBT or (raw == FREE) == truth, (seed, a, b, raw)
            totals["doubts"] += raw == IN_DOUBT
        # Shapely, where no polygon is within 1e-9 of touching the query.
        others = _without_polygons(world)
        lines = [Point(a) if a == b else LineString([a, b]) for a, b in segments]
        for truth, geoms, others_free in (
            (point_truth, shapely.points(points), [_point_oracle(others, p) for p in points]),
            (segment_truth, np.array(lines), [_segment_oracle(others, a, b) for a, b in segments]),
        ):
            said = _shapely_verdicts(world, geoms, others_free)
            decided = said >= 0
            assert np.array_equal(said[decided] == 1, np.array(truth)[decided]), seed
            totals["shapely"] += int(decided.sum())
        totals["queries"] += len(points) + len(segments)
        totals["blocked"] += point_truth.count(False) + segment_truth.count(False)
    assert totals["queries"] >= 20_000, totals
    # Shapely decides where no polygon is within 1e-9 of touching: not the queries put on or
    # a float step from the boundaries (about 40 %).
    assert totals["shapely"] >= 20_000, totals
    # Both verdicts, many times (most queries are put on the polygons' boundaries).
    assert 0.5 * totals["queries"] < totals["blocked"] < 0.9 * totals["queries"], totals
    assert totals["doubts"] < 0.1 * totals["queries"], totals  # circles' and rectangles' only


def test_polygon_boundaries_touch() -> None:
    """Closed polygons: a vertex, an edge and a collinear vertex are blocked; a float step
    outside a side, or along an edge's line short of it, is free (plain Python, and the
    module's). A segment within exact.VERTEX_ULPS ulps of a vertex meets it."""
    u = Polygon([(2, 2), (8, 2), (8, 8), (6, 8), (6, 4), (4, 4), (4, 8), (2, 8), (2, 5)])
    world = World((0, 0, 10, 10), (1, 1), (5, 9), (u,))
    checks = BucketChecks(world)
    for point_free, segment_free in (
        (checks.point_free, checks.segment_free),
        (checks.plain_point_free, checks.plain_segment_free),
    ):
        assert not point_free((2, 2)) and not point_free((5, 4)) and not point_free((2, 5))
        assert point_free((math.nextafter(2, 0), 5)) and point_free((5, math.nextafter(4, 5)))
        assert point_free((5, 6))  # in the U's gap
        assert not segment_free((1, 6), (math.nextafter(2, 3), 6))  # reaches the side
        assert segment_free((1, 6), (math.nextafter(2, 0), 6))
        assert not segment_free((1, 5), (math.nextafter(2, 0), 5))  # an ulp from a vertex
        assert segment_free((1, 5), (2 - 1e-9, 5))
        assert segment_free((0, 2), (2 - 1e-9, 2))  # on the bottom edge's line, short of it
        assert not segment_free((0, 2), (2, 2))  # touches the corner
        assert not segment_free((2, 0), (2, 10))  # along the side, across the collinear vertex
        assert segment_free((5, 9), (5, math.nextafter(4, 5)))  # down into the U, stops short
        assert not segment_free((5, 9), (5, 4))
        assert not segment_free((1, 9), (9, 1))  # across a wall
        assert not segment_free((4, 8), (6, 8))  # the gap's mouth, corner to corner
        assert segment_free((4.5, 8), (5.5, 8))
        assert segment_free((5, 5), (5, 5)) and not segment_free((6, 6), (6, 6))


def test_plain_checks_alone_on_polygons(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the module, the plain-Python closures give the exact kernels' verdicts."""
    monkeypatch.setattr(bucket_kernel, "compiled_checks", lambda: None)
    for seed in (3, 4):
        world = _world(seed)
        checks = BucketChecks(world)
        assert not checks.compiled
        points, segments = _queries(world, seed)
        assert all(checks.point_free(p) == _point_oracle(world, p) for p in points)
        assert all(checks.segment_free(a, b) == _segment_oracle(world, a, b) for a, b in segments)


def test_shortcuts_stay_free_of_polygons() -> None:
    """shortcut_path on the U's outline keeps only segments the exact kernels find free."""
    u = Polygon([(3, 3), (7, 3), (7, 7), (6, 7), (6, 4), (4, 4), (4, 7), (3, 7)])
    world = World((0, 0, 10, 10), (5, 5), (5, 9), (u,))
    path = np.array([(5, 5), (5, 4.5), (5.5, 4.5), (5.5, 6), (5.5, 7.5), (6.5, 7.5),
                     (8, 7.5), (8, 9), (5, 9)])  # fmt: skip
    short = shortcut_path(world, path)
    assert len(short) < len(path)
    line = LineString(short)
    assert not line.intersects(u.to_shapely()), short.tolist()


# -- the planners ----------------------------------------------------------------------------


def _u_trap() -> World:
    """A U (non-convex) whose mouth faces the start, between it and the goal."""
    u = Polygon([(42, 38), (58, 38), (58, 62), (42, 62), (42, 58), (50, 58), (50, 42), (42, 42)])
    return World((0, 0, 100, 100), (10, 50), (90, 50), (u,))


def _u_inside() -> World:
    """The start inside a U, among a rectangle, a star and an L."""
    rng = np.random.default_rng(5)
    u = Polygon([(40, 20), (60, 20), (60, 80), (40, 80), (40, 75), (55, 75), (55, 25), (40, 25)])
    star = _star(rng, np.array([75.0, 50.0]), 10)
    ell = Polygon([(15, 60), (30, 60), (30, 65), (20, 65), (20, 85), (15, 85)])
    rect = Rectangle((25, 30), (8, 20), 30.0)
    return World((0, 0, 100, 100), (47, 50), (95, 50), (u, star, ell, rect))


def _stars() -> World:
    """Random stars and regular polygons across the start -> goal line, one circle."""
    rng = np.random.default_rng(11)
    obstacles: list = [_star(rng, np.array([x, 50.0 + y]), 9)
                       for x, y in ((30, -4), (50, 6), (70, -3))]  # fmt: skip
    obstacles += [_regular(rng, np.array([50.0, 25.0]), 6), Circle((50, 75), 5)]
    return World((0, 0, 100, 100), (5, 50), (95, 50), tuple(obstacles))


PLAN_WORLDS = {"u-trap": _u_trap, "u-inside": _u_inside, "stars": _stars}


def _shapely_free(world: World, path: np.ndarray) -> bool:
    """The path meets no obstacle: shapely for polygons and rectangles (exact there), the
    exact kernel for circles (shapely's are inscribed polygons)."""
    line = LineString(path)
    for o in world.obstacles:
        if isinstance(o, Circle):
            if any(circle_entry(a, b - a, o.center, o.radius) is not None
                   for a, b in itertools.pairwise(path)):  # fmt: skip
                return False
        elif shapely.intersects(line, o.to_shapely()):
            return False
    return True


@pytest.fixture
def shapely_validation(monkeypatch: pytest.MonkeyPatch) -> None:
    """Validation by shapely (:func:`_shapely_free`), standing in for geometry.collision's,
    which does not know polygons yet (another change of issue 19)."""

    def validate(world: World, path: np.ndarray, clearance: float = 0.0) -> PathValidation:
        free = _shapely_free(world, np.asarray(path, dtype=float))
        return PathValidation(free, (), math.nan, clearance, len(path) - 1)

    monkeypatch.setattr(collision, "validate_path", validate)


@pytest.mark.parametrize("world_name", sorted(PLAN_WORLDS))
@pytest.mark.parametrize("planner", ["ompl-rrtconnect", "ompl-bitstar"])
def test_ompl_peers_plan_round_polygons(
    planner: str, world_name: str, kernels: tuple, shapely_validation: None
) -> None:
    pytest.importorskip("ompl")
    world = PLAN_WORLDS[world_name]()
    options = {"max_iterations": 300, "time_limit": 60.0} if planner == "ompl-bitstar" else {}
    for seed in (1, 2):
        result = get_planner(planner)(world, seed=seed, **options)
        assert result.path is not None and len(result.path), (planner, world_name, seed)
        path = result.path
        assert tuple(path[0]) == world.start and tuple(path[-1]) == world.goal
        assert _shapely_free(world, path), (planner, world_name, seed, path.tolist())
        assert result.status.name == "SOLVED"


@pytest.mark.parametrize("world_name", ["stars", "u-trap"])
@pytest.mark.parametrize("planner", ["de", "abc"])
def test_waypoint_planners_plan_round_polygons(
    planner: str, world_name: str, shapely_validation: None
) -> None:
    """DE and ABC pass round polygons: the threat sees their depth (without it they go
    straight through). Not on every seed: they stall crossing a wall, or graze a corner
    between the threat's samples (the paper's picture), so one of three seeds must do it.
    (A start inside the U is beyond the waypoint encoding, offsets across one axis.)"""
    world = PLAN_WORLDS[world_name]()
    for seed in (1, 2, 3):
        result = get_planner(planner)(world, seed=seed, max_iterations=300)
        if _shapely_free(world, result.path):
            assert result.status.name == "SOLVED" and result.extra["threat"] == 0.0
            break
    else:
        pytest.fail(f"{planner} crossed or grazed a polygon on {world_name} at every seed")


def test_compiled_checks_plan_as_the_plain_ones_round_polygons(
    kernels: tuple, monkeypatch: pytest.MonkeyPatch, shapely_validation: None
) -> None:
    """RRTConnect finds the same path with the same motion checks either way (fresh worlds:
    the checks are cached on a World)."""
    pytest.importorskip("ompl")
    found = bucket_kernel.compiled_checks
    for name in ("u-inside", "stars"):
        plans = []
        for use in (found, lambda: None):
            monkeypatch.setattr(bucket_kernel, "compiled_checks", use)
            plans.append(get_planner("ompl-rrtconnect")(PLAN_WORLDS[name](), seed=3))
        a, b = plans
        assert np.array_equal(a.path, b.path), name
        assert a.extra["motion_checks"] == b.extra["motion_checks"], name


def test_waypoint_threat_is_the_depth_in_polygons() -> None:
    """A sample's depth in a polygon is shapely's distance to its boundary inside, 0 outside;
    the indexed sum (64 obstacles and more) is the dense one."""
    world = _world(7)
    rng = np.random.default_rng(2)
    x0, y0, x1, y1 = world.bounds
    points = rng.uniform((x0, y0), (x1, y1), (4000, 2))
    for o in world.obstacles:
        if isinstance(o, Polygon):
            shape = o.to_shapely()
            inside = shapely.contains_xy(shape, points[:, 0], points[:, 1])
            to_edge = shapely.distance(shape.boundary, shapely.points(points))
            expected = np.where(inside, to_edge, 0.0)
            np.testing.assert_allclose(_polygon_depth(points, o.points), expected, atol=1e-12)
    stars = tuple(_star(rng, rng.uniform((x0, y0), (x1, y1)), 4) for _ in range(80))
    many = World(world.bounds, world.start, world.goal, stars)
    problem = WaypointProblem(many)
    y = problem.sample(np.random.default_rng(0), 20)
    indexed = problem.evaluate(y)
    assert problem._grids is not None and indexed[2].min() > 0  # every path meets a star
    problem._grids = None
    for a, b in zip(indexed, problem.evaluate(y), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12)
