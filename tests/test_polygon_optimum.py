"""The optimum (pgpp_geo.baselines.optimum) on polygon obstacles, against shapely.

Polygons are exact polygons in shapely, so tests/geometry_oracle.py's visibility graph over
the free space (the bounds less the union of the obstacles) gives the infimum ``L0`` of a
world of polygons and rectangles exactly: the optimum with margin 0 must equal it (1e-9
relative). With a margin ``m > 0`` the optimum is the shortest path around the polygons
grown by a disk of radius ``m``; it lies in ``[L0, L_out]``, ``L_out`` the oracle's shortest
path around polygons that hold the grown ones (shapely's buffer, widened to hold its arcs):
a path around the grown shapes avoids the true ones, and one around the larger polygons
avoids the grown ones. That is the margin's whole effect, about ``m`` times the turning of
the path (measured: up to 3.4 m on these worlds).

The lattice shapes (L, U: whole units, straight corners) often share a stretch of side
(:func:`shares_a_side`: 8 of the 120 worlds here): a passage of width 0, which the oracle's
union closes and so must margin 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from geometry_oracle import EPS_FRACTION, bracket, margin_of

from pgpp_geo.baselines.optimum import (
    ARC_TOLERANCE_FRACTION,
    _build_graph,
    _grow,
    candidate_segments,
    shortest_path,
)
from pgpp_geo.experiments.worldgen import random_polygon_world
from pgpp_geo.geometry.exact import polygon_gap_at, polygon_gaps
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle, polygon_rings
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import world_size

# Half-unit bounds: the lattice shapes (whole units) never lie on a bound line.
BOUNDS = ((0.5, 0.5, 40.5, 40.5), (0.5, 0.5, 60.5, 40.5))
KINDS = (
    ("convex",),
    ("star",),
    ("ell", "you"),
    ("convex", "star", "ell", "you"),
    ("star", "rectangle", "you"),
)


def generated(seed: int) -> World:
    """Worlds of 4-12 polygons (and rectangles), convex and not, of every kind."""
    return random_polygon_world(
        BOUNDS[seed % 2], 4 + seed % 9, seed=seed, kinds=KINDS[seed % 5], coverage=0.2
    )


def shares_a_side(world: World) -> bool:
    """Whether two obstacles touch along a stretch of their sides (not only overlap)."""
    shapes = [o.to_shapely() for o in world.obstacles]
    for i, a in enumerate(shapes):
        for b in shapes[i + 1 :]:
            meet = a.intersection(b)
            if any(g.geom_type.endswith("LineString") for g in getattr(meet, "geoms", [meet])):
                return True
    return False


def path_clear(world: World, path: np.ndarray) -> float:
    """Shapely's least distance from the path to an obstacle (circles exact); asserts bounds."""
    line = shapely.LineString(path)
    assert shapely.box(*world.bounds).covers(line)
    gaps = [
        line.distance(shapely.Point(o.center)) - o.radius
        if isinstance(o, Circle)
        else line.distance(o.to_shapely())
        for o in world.obstacles
    ]
    return min(gaps)


# -- the pairwise kernel ---------------------------------------------------------------------


def rings(rng: np.random.Generator) -> list[Polygon]:
    """Convex, star-shaped and lattice (L, U: integer, collinear) polygons."""
    out = []
    for k in range(12):
        n = int(rng.integers(5, 12))
        theta = 2 * math.pi / n * (np.arange(n) + rng.uniform(0.1, 0.9, n))
        radius = np.ones(n) if k % 3 == 0 else rng.uniform(0.3, 1.0, n)
        c = rng.uniform(-5, 5, 2)
        out.append(Polygon(list(zip(c[0] + 4 * radius * np.cos(theta),
                                    c[1] + 4 * radius * np.sin(theta), strict=True))))  # fmt: skip
    ell = [(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1), (1, 1), (1, 2), (1, 3), (0, 3), (0, 2),
           (0, 1)]  # fmt: skip
    you = [(0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (3, 2), (3, 3), (2, 3), (2, 2), (2, 1), (1, 1),
           (1, 2), (1, 3), (0, 3), (0, 2), (0, 1)]  # fmt: skip
    out += [Polygon([(2 * x - 3, 2 * y - 3) for x, y in ell]), Polygon(you)]
    return out


def segments(rng: np.random.Generator, polygon: Polygon, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Random segments and points, vertex to vertex, through vertices and along the sides."""
    p = polygon.points
    k = len(p)
    i, j = rng.integers(k, size=n), rng.integers(k, size=n)
    a = rng.uniform(-7, 7, (n, 2))
    b = rng.uniform(-7, 7, (n, 2))
    kind = np.arange(n) % 6
    b[kind == 1] = a[kind == 1]  # points
    a[kind == 2], b[kind == 2] = p[i[kind == 2]], p[j[kind == 2]]  # vertex to vertex
    a[kind == 3] = p[i[kind == 3]]  # from a vertex
    side = kind == 4  # along a side, beyond its ends or within it
    e = p[(i + 1) % k] - p[i]
    s0, s1 = rng.uniform(-0.5, 1.5, n), rng.uniform(-0.5, 1.5, n)
    a[side] = p[i[side]] + s0[side, None] * e[side]
    b[side] = p[i[side]] + s1[side, None] * e[side]
    through = kind == 5  # through a vertex
    a[through] = p[i[through]] - (b[through] - p[i[through]])
    return a, b


def test_polygon_gaps_equal_the_scalar_kernel_and_shapely() -> None:
    rng = np.random.default_rng(19)
    polygons = rings(rng)
    xs, ys, start = polygon_rings(polygons)
    ax, bx, which = [], [], []
    for q, polygon in enumerate(polygons):
        a, b = segments(rng, polygon, 300)
        ax.append(a)
        bx.append(b)
        which.append(np.full(len(a), q))
    a, b, q = np.vstack(ax), np.vstack(bx), np.concatenate(which)
    got, _ = polygon_gaps(a, b - a, xs, ys, start[q], start[q + 1])
    xl, yl = xs.tolist(), ys.tolist()
    scalar = np.array([
        polygon_gap_at(*a[m], *(b[m] - a[m]), xl, yl, int(start[q[m]]), int(start[q[m] + 1]))[0]
        for m in range(len(a))
    ])  # fmt: skip
    assert len(a) == 4200
    assert np.array_equal(got == 0, scalar == 0)
    assert np.allclose(got, scalar, rtol=4e-16, atol=0)  # numpy's hypot, in the last bit
    geoms = [shapely.LineString([u, v]) if (u != v).any() else shapely.Point(u)
             for u, v in zip(a, b, strict=True)]  # fmt: skip
    truth = shapely.distance(geoms, [polygons[k].to_shapely() for k in q])
    met = shapely.intersects(geoms, [polygons[k].to_shapely() for k in q])
    near = np.minimum(got, truth) <= 1e-12  # within rounding of touching
    assert np.array_equal((got == 0)[~near], met[~near])
    assert np.allclose(got, truth, rtol=1e-12, atol=1e-12)
    assert 0.2 < met.mean() < 0.8 and near.sum() > 300  # both verdicts, and many touches


# -- closed forms and the graph ----------------------------------------------------------------


def test_a_square_polygon_is_the_rectangle() -> None:
    square = Polygon([(15, 15), (25, 15), (25, 25), (15, 25)])
    poly = World((0, 0, 40, 40), (5, 20), (35, 20), (square,))
    rect = World((0, 0, 40, 40), (5, 20), (35, 20), (Rectangle((20, 20), (10, 10)),))
    closed = 2 * math.hypot(10, 5) + 10  # to a corner, along the side, to the goal
    assert shortest_path(poly, margin=0.0)[1] == shortest_path(rect, margin=0.0)[1] == closed
    # Grown: the rectangle's corners are square, the polygon's round (shorter, by less than
    # the two corners' 2 m (1 - pi / 4) each way round).
    m = margin_of(poly)
    grown, squared = shortest_path(poly)[1], shortest_path(rect)[1]
    assert closed < grown < squared < closed + 4 * m


def test_l_and_u_shapes_closed_forms() -> None:
    ell = Polygon([(10, 10), (30, 10), (30, 15), (15, 15), (15, 30), (10, 30)])
    world = World((0, 0, 40, 40), (5, 5), (35, 35), (ell,))
    closed = math.hypot(25, 5) + math.hypot(5, 25)  # over the corner (30, 10)
    path, length = shortest_path(world, margin=0.0)
    assert length == pytest.approx(closed, rel=1e-15)
    assert path.tolist() == [[5, 5], [30, 10], [35, 35]]
    assert closed < shortest_path(world)[1] < closed + 2 * margin_of(world)
    # The goal in a U's notch: along the top of its left arm (a side, allowed at margin 0).
    you = Polygon([(10, 10), (25, 10), (25, 25), (20, 25), (20, 15), (15, 15), (15, 25), (10, 25)])
    world = World((0, 0, 40, 40), (5, 5), (17.5, 20), (you,))
    path, length = shortest_path(world, margin=0.0)
    assert path.tolist() == [[5, 5], [10, 25], [15, 25], [17.5, 20]]
    assert length == pytest.approx(math.hypot(5, 20) + 5 + math.hypot(2.5, 5), rel=1e-15)
    path, grown = shortest_path(world)
    assert length < grown < length + 4 * margin_of(world)
    assert path_clear(world, path) > 0


def node_pairs_visible(world: World, nodes: np.ndarray) -> set[tuple[int, int]]:
    """Node pairs whose segment meets the interior of the obstacles' union nowhere (shapely:
    a side two obstacles share is inside the union). The bounds are off every side here."""
    union = shapely.union_all([o.to_shapely() for o in world.obstacles])
    i, j = np.triu_indices(len(nodes), 1)
    lines = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    inside = shapely.relate_pattern(lines, union, "T********")
    return {(int(u), int(v)) for u, v, bad in zip(i, j, inside, strict=True) if not bad}


@pytest.mark.parametrize("seed", range(6))
def test_margin_0_edges_are_exactly_the_segments_entering_no_interior(seed: int) -> None:
    """Diagonals and other chords through a polygon are refused; sides and tangents kept."""
    world = random_polygon_world((0.5, 0.5, 30.5, 30.5), 6, seed=seed, kinds=("star", "you"))
    graph = _build_graph(world, _grow(world, 0.0))
    segment = np.isnan(graph.edge_arc)
    got = {tuple(sorted(e)) for e in zip(graph.edge_u[segment].tolist(),
                                         graph.edge_v[segment].tolist(), strict=True)}  # fmt: skip
    expected = node_pairs_visible(world, graph.xy)
    assert got == expected
    corners = {tuple(v) for o in world.obstacles for v in o.vertices}
    same_polygon = [
        (u, v)
        for o in world.obstacles
        for u in range(2, len(graph.xy))
        for v in range(u + 1, len(graph.xy))
        if {tuple(graph.xy[u]), tuple(graph.xy[v])} <= set(o.vertices)
    ]
    assert all(tuple(x) in corners for x in graph.xy[2:])  # nodes: the true corners
    # Chords through its own polygon occur, and are refused.
    assert any((u, v) not in got for u, v in same_polygon)


def test_grown_corners_and_the_candidate_count() -> None:
    pentagon = Polygon([(40, 40), (60, 40), (65, 55), (50, 65), (35, 55)])
    notch = Polygon([(10, 70), (30, 70), (30, 90), (20, 80), (10, 90)])  # one reflex corner
    world = World((0, 0, 100, 100), (1, 1), (99, 99), (pentagon, notch))
    # Margin > 0: 5 + 4 convex corners are circles, start and goal the points.
    assert candidate_segments(world) == 1 + 2 * 2 * 9 + 2 * 9 * 8
    # Margin 0: the corners are points (the reflex one is none).
    assert candidate_segments(world, margin=0.0) == 11 * 10 // 2


@pytest.mark.parametrize("turn", [0, 1, 2, 3])
def test_sides_touching_back_to_back_are_no_passage_at_margin_0(turn: int) -> None:
    """A side on a bound line, and two obstacles sharing part of a side: closed (a path may
    run along a side only where the other side of it is free)."""

    def turned(points: list) -> list:
        for _ in range(turn):
            points = [(40 - y, x) for x, y in points]
        return points

    def world(*obstacles: object, start=(5, 1), goal=(35, 1)) -> World:
        return World((0, 0, 40, 40), *turned([start, goal]), obstacles)

    wall = Polygon(turned([(10, 0), (30, 0), (30, 20), (10, 20)]))
    over = 2 * math.hypot(5, 19) + 20  # over the top
    assert shortest_path(world(wall), margin=0.0)[1] == pytest.approx(over, rel=1e-12)
    free = Polygon(turned([(10, 0.5), (30, 0.5), (30, 20), (10, 20)]))  # a gap of 0.5
    along = shortest_path(world(free, start=(5, 0.5), goal=(35, 0.5)), margin=0.0)[1]
    assert along == pytest.approx(30)
    # Two obstacles, one below and one above y = 10, sharing its stretch x in [15, 25].
    low = Polygon(turned([(10, 2), (25, 2), (25, 10), (10, 10)]))
    ends = {"start": (5, 10), "goal": (38, 10)}
    high = Rectangle(turned([(20, 15)])[0], (10, 10), 90 * turn)
    assert shortest_path(world(low, high, **ends), margin=0.0)[1] > 33 + 1
    # Touching at the corner (25, 10) only: along y = 10 through it (the oracle's too).
    pinch = Rectangle(turned([(30, 15)])[0], (10, 10), 90 * turn)
    assert shortest_path(world(low, pinch, **ends), margin=0.0)[1] == pytest.approx(33)


def test_blocks_of_any_size_build_the_same_graph(monkeypatch) -> None:
    import pgpp_geo.baselines.optimum as optimum

    worlds = [random_polygon_world((0.5, 0.5, 30.5, 30.5), 4, seed=1, kinds=("star", "you"))]
    expected = [[shortest_path(w, margin=m) for m in (0.0, None)] for w in worlds]
    monkeypatch.setattr(optimum, "_SEGMENT_BLOCK", 7)
    monkeypatch.setattr(optimum, "_PAIR_BLOCK", 5)  # fewer rows than a polygon's edges
    for w, e in zip(worlds, expected, strict=True):
        for (path, length), m in zip(e, (0.0, None), strict=True):
            again, again_length = shortest_path(w, margin=m)
            assert np.array_equal(again, path) and again_length == length


# -- random worlds against the oracle ------------------------------------------------------


def check_against_oracle(world: World) -> tuple[float, float]:
    """Margin 0 equals the oracle's infimum; the default margin lies in its bracket and its
    path is clear of every obstacle. Returns (L0, (Lm - L0) / m)."""
    low, high = bracket(world)
    size = world_size(world.bounds)
    eps = EPS_FRACTION * size
    exact_path, exact = shortest_path(world, margin=0.0)
    path, length = shortest_path(world)
    if math.isinf(low):
        assert exact_path is None and path is None
        return math.inf, 0.0
    assert exact == pytest.approx(low, rel=1e-9, abs=0)
    assert low - eps <= length <= high + eps, (low, length, high)
    assert path_clear(world, path) > 0
    # The polyline follows the arcs from outside: longer by at most the arc tolerance an arc.
    polyline = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert length - eps <= polyline <= length + len(path) * ARC_TOLERANCE_FRACTION * size
    return exact, (length - exact) / margin_of(world)


@pytest.mark.parametrize("seed", range(10))
def test_random_polygon_worlds_against_the_oracle(seed: int) -> None:
    check_against_oracle(generated(seed))


@pytest.mark.slow  # 120 worlds, about 0.5 s each
def test_many_random_polygon_worlds_against_the_oracle() -> None:
    shared, excess = 0, []
    for seed in range(120):
        world = generated(seed)
        shared += shares_a_side(world)
        excess.append(check_against_oracle(world)[1])
    assert shared >= 3  # passages of width 0 among them
    assert 0 < max(excess) < 10  # the margin's effect: a few margins


@pytest.mark.parametrize("seed", range(6))
def test_polygons_among_circles_are_solved_clear_of_everything(seed: int) -> None:
    """Circles are not exact in the oracle: the bracket is wide, the path still clear."""
    world = random_polygon_world(
        (0.5, 0.5, 40.5, 40.5), 8, seed=seed, kinds=("circle", "star", "convex", "you")
    )
    low, high = bracket(world)
    path, length = shortest_path(world)
    assert path is not None and math.isfinite(low)
    assert low <= length <= high + 1e-9 and high <= 1.01 * low
    assert path_clear(world, path) > 0


@pytest.mark.parametrize("margin", [0.0, None])
def test_indexed_polygon_tests_equal_every_polygon_at_once(margin: float | None) -> None:
    """The grid's pairs give the verdicts of testing every point and segment against every
    polygon, bit for bit (candidate tangents that graze grown corners included)."""
    from pgpp_geo.baselines.optimum import MARGIN_FRACTION, _candidate_groups, _free_points

    world = generated(3)  # polygons only
    m = MARGIN_FRACTION * 60 if margin is None else margin
    g = _grow(world, m)
    rng = np.random.default_rng(3)
    points = _free_points(g, world)
    extra = rng.uniform(0, 61, (400, 2))
    a, b = [], []
    for ends_a, ends_b in _candidate_groups(points, g):
        for (pid, cir, ang), out in ((ends_a, a), (ends_b, b)):
            xy = np.empty((len(pid), 2))
            xy[cir < 0] = points[pid[cir < 0]]
            on = cir >= 0
            xy[on] = g.centers[cir[on]] + g.radii[cir[on], None] * np.stack(
                [np.cos(ang[on]), np.sin(ang[on])], axis=1
            )
            out.append(xy)
    a = np.vstack([*a, extra[:200]])[:20000]
    b = np.vstack([*b, extra[200:]])[:20000]
    polygons = len(g.ring_start) - 1

    def dense(p: np.ndarray, d: np.ndarray) -> np.ndarray:
        n = len(p)
        q = np.tile(np.arange(polygons), n)
        k = np.repeat(np.arange(n), polygons)
        gaps, _ = polygon_gaps(
            p[k], d[k], g.ring_xs, g.ring_ys, g.ring_start[q], g.ring_start[q + 1]
        )
        return (gaps <= g.pad).reshape(n, polygons).any(axis=1)

    assert polygons == len(world.obstacles)
    probe = np.vstack([extra, a[:2000]])
    expected = dense(probe, np.zeros_like(probe)) | ~g.in_bounds(probe)
    assert np.array_equal(g.points_blocked(probe), expected)
    got = g.segments_blocked(a, b)
    expected = dense(a, b - a)
    if margin == 0:  # the passages of width 0 besides
        expected |= g._slits(a, b)
    assert np.array_equal(got, expected)
    assert 0 < got.mean() < 1
