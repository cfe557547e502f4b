"""Exact shortest path: closed forms, walls, overlaps, and a sampled visibility-graph bound."""

from __future__ import annotations

import heapq
import math
from pathlib import Path

import numpy as np
import pytest
from geometry_oracle import circumscribed, connected, free_space, inscribed, margin_of

from pgpp_geo.baselines.optimum import plan_optimal, shortest_path
from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.collision import checker_for
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.planning.registry import get_planner
from pgpp_geo.planning.result import PlanStatus, path_length

# The grown obstacles (margin 1e-4) lengthen the path by O(margin); the closed forms are for
# the true shapes.
CLOSED_FORM_TOL = 1e-3


def around_circle(d: float, h: float, r: float) -> float:
    """Length from (-d, 0) to (d, 0) over the top of the circle centred (0, h), radius r."""
    dist = math.hypot(d, h)
    gamma = math.acos(r / dist)
    return 2 * math.sqrt(dist**2 - r**2) + r * (math.pi + 2 * math.atan(h / d) - 2 * gamma)


def check_solved(world: World, margin: float = 1e-4) -> tuple[np.ndarray, float]:
    result = plan_optimal(world, margin=margin)
    assert result.status is PlanStatus.SOLVED, result.validation
    assert tuple(result.path[0]) == world.start
    assert tuple(result.path[-1]) == world.goal
    exact = result.extra["exact_length"]
    # The polyline replaces arcs by tangent polygons: a little longer, never shorter.
    assert exact - 1e-9 <= result.length <= exact + 1e-3
    return result.path, exact


def test_free_straight_line() -> None:
    world = World((0, 0, 10, 10), (1, 2), (8, 9), (Circle((8, 2), 1.0),))
    path, length = check_solved(world)
    assert len(path) == 2
    assert length == pytest.approx(math.hypot(7, 7), abs=1e-12)


def test_single_circle_closed_form() -> None:
    d, r = 10.0, 5.0
    world = World((-20, -20, 20, 20), (-d, 0), (d, 0), (Circle((0, 0), r),))
    closed = 2 * math.sqrt(d**2 - r**2) + r * (math.pi - 2 * math.acos(r / d))
    _, length = check_solved(world)
    assert length == pytest.approx(closed, abs=CLOSED_FORM_TOL)
    assert length > closed  # the margin only ever lengthens it


def test_off_axis_circle_closed_form() -> None:
    d, h, r = 30.0, -4.0, 10.0  # centre below the line: over the top is the short way
    world = World((-40, -40, 40, 40), (-d, 0), (d, 0), (Circle((0, h), r),))
    _, length = check_solved(world)
    assert length == pytest.approx(around_circle(d, h, r), abs=CLOSED_FORM_TOL)


def test_axis_aligned_rectangle_closed_form() -> None:
    a, hx, hy = 10.0, 2.0, 3.0
    world = World((-20, -20, 20, 20), (-a, 0.5), (a, 0.5), (Rectangle((0, 0), (2 * hx, 2 * hy)),))
    # Start and goal 0.5 above the centre line: over the top edge, corners (-+hx, hy).
    closed = 2 * math.hypot(a - hx, hy - 0.5) + 2 * hx
    path, length = check_solved(world)
    assert length == pytest.approx(closed, abs=CLOSED_FORM_TOL)
    assert path[1, 1] > hy and path[2, 1] > hy


def test_rotated_square_closed_form() -> None:
    # A square of side s rotated 45 degrees is a diamond: the path goes over its top vertex.
    a, s = 10.0, 4.0
    top = s / math.sqrt(2)
    world = World((-20, -20, 20, 20), (-a, 0), (a, 0), (Rectangle((0, 0), (s, s), angle=45),))
    _, length = check_solved(world)
    assert length == pytest.approx(2 * math.hypot(a, top), abs=CLOSED_FORM_TOL)


def test_overlapping_circles_form_one_wall() -> None:
    # Two overlapping discs block the line; the path goes round the far end of one of them.
    d, h, r = 30.0, 6.0, 10.0
    world = World((-40, -40, 40, 40), (-d, 0), (d, 0), (Circle((0, h), r), Circle((0, -h), r)))
    _, length = check_solved(world)
    assert length == pytest.approx(around_circle(d, h, r), abs=CLOSED_FORM_TOL)


def test_bounds_are_walls() -> None:
    # The circle crosses the bottom bound: the short way under it is out of bounds.
    d, h, r = 10.0, 1.0, 5.0
    world = World((-20, 0, 20, 20), (-d, 0), (d, 0), (Circle((0, h), r),))
    path, length = check_solved(world)
    assert length == pytest.approx(around_circle(d, h, r), abs=CLOSED_FORM_TOL)
    assert path[:, 1].min() >= 0
    unbounded = World((-20, -20, 20, 20), (-d, 0), (d, 0), (Circle((0, h), r),))
    _, shorter = shortest_path(unbounded)
    assert shorter == pytest.approx(around_circle(d, -h, r), abs=CLOSED_FORM_TOL)


def test_circle_touching_rectangle_blocks_the_gap() -> None:
    # Circle and rectangle touch: the gap between them is closed, the path goes round.
    world = World(
        (-30, -30, 30, 30),
        (-15, 0),
        (15, 0),
        (Circle((0, 4), 4.0), Rectangle((0, -5), (2, 10))),
    )
    path, length = check_solved(world)
    assert length > 30 + 1.0
    assert path[:, 1].min() < -10 or path[:, 1].max() > 8


def walled_in_goal() -> World:
    walls = (
        Rectangle((10, 14), (10, 1)),
        Rectangle((10, 6), (10, 1)),
        Rectangle((6, 10), (1, 10)),
        Rectangle((14, 10), (1, 10)),
    )
    return World((0, 0, 20, 20), (2, 2), (10, 10), walls)


def test_walled_in_goal_has_no_path() -> None:
    result = plan_optimal(walled_in_goal())
    assert result.status is PlanStatus.NO_PATH
    assert len(result.path) == 0
    # Dijkstra over the visibility graph settles each node once at most, then stops.
    assert 0 < result.iterations <= result.extra["nodes"]
    assert shortest_path(walled_in_goal()) == (None, math.inf)


@pytest.mark.parametrize(
    ("start", "goal", "status"),
    [
        ((5, 5), (18, 18), PlanStatus.INVALID_START),
        ((1, 1), (5, 5), PlanStatus.INVALID_GOAL),
        ((-1, 1), (18, 18), PlanStatus.INVALID_START),
        ((1, 1), (18, 21), PlanStatus.INVALID_GOAL),
    ],
)
def test_invalid_endpoints(start: tuple, goal: tuple, status: PlanStatus) -> None:
    world = World((0, 0, 20, 20), start, goal, (Circle((5, 5), 2.0),))
    assert plan_optimal(world).status is status


def test_start_near_obstacle_shrinks_margin() -> None:
    world = World((-20, -20, 20, 20), (-5.00001, 0), (10, 0), (Circle((0, 0), 5.0),))
    result = plan_optimal(world)
    assert result.status is PlanStatus.SOLVED
    assert result.extra["margin"] == pytest.approx(0.5e-5)


@pytest.mark.parametrize(
    "option",
    [{"margin": -1e-3}, {"margin": 1e-12}, {"arc_tolerance": 0.0}, {"arc_tolerance": -1.0}],
)
def test_bad_options(option: dict) -> None:
    world = World((0, 0, 10, 10), (1, 1), (9, 9))
    with pytest.raises(ParameterError, match=next(iter(option))):
        plan_optimal(world, **option)


def sampled_bound(world: World, rng: np.random.Generator, n: int = 150) -> float:
    """Shortest path through random free points, every hop checked by fcl: an upper bound."""
    checker = checker_for(world)
    xmin, ymin, xmax, ymax = world.bounds
    pts = rng.uniform((xmin, ymin), (xmax, ymax), size=(4 * n, 2))
    pts = pts[world.points_free(pts)][:n]
    nodes = np.vstack([world.start, world.goal, pts])
    dist = np.full(len(nodes), math.inf)
    dist[0] = 0.0
    heap = [(0.0, 0)]
    done = np.zeros(len(nodes), dtype=bool)
    while heap:
        du, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        if u == 1:
            return du
        for v in np.flatnonzero(~done):
            w = float(np.hypot(*(nodes[v] - nodes[u])))
            if du + w < dist[v] and checker.segment_free(nodes[u], nodes[v]):
                dist[v] = du + w
                heapq.heappush(heap, (du + w, v))
    return math.inf


def random_world(rng: np.random.Generator) -> World:
    """5-11 random circles and rotated rectangles, none covering the start or the goal.

    Obstacles either overlap or stand at least 2 apart: random samples rarely fall into a
    narrower gap, and the sampled bound would then miss a shortcut the optimum takes.
    """
    ends = np.array([[1.0, 1.0], [39.0, 39.0]])
    obstacles: list = []
    target = int(rng.integers(5, 12))
    while len(obstacles) < target:
        center = tuple(rng.uniform(3, 37, size=2))
        if rng.random() < 0.5:
            shape = Circle(center, float(rng.uniform(1, 7)), id=str(len(obstacles)))
        else:
            size = tuple(rng.uniform(1, 14, size=2))
            shape = Rectangle(center, size, float(rng.uniform(0, 180)), id=str(len(obstacles)))
        gaps = [shape.to_shapely().distance(o.to_shapely()) for o in obstacles]
        if not shape.contains_points(ends).any() and not any(0 < g < 2 for g in gaps):
            obstacles.append(shape)
    return World((0, 0, 40, 40), tuple(ends[0]), tuple(ends[1]), tuple(obstacles))


@pytest.mark.parametrize("seed", range(12))
def test_random_worlds_against_sampled_bound(seed: int) -> None:
    rng = np.random.default_rng(seed)
    world = random_world(rng)
    bound = sampled_bound(world, rng)
    result = plan_optimal(world)
    # Whether a path exists, from the free space's components (shapely, tests/geometry_oracle):
    # start and goal apart around inscribed polygons means none, together around
    # circumscribed ones means one (the obstacles overlap or stand 2 apart: never between).
    inside = free_space(world, [inscribed(o) for o in world.obstacles])
    outside = free_space(world, [circumscribed(o, 2 * margin_of(world)) for o in world.obstacles])
    solvable = connected(world, inside)
    assert solvable == connected(world, outside)
    if not solvable:
        assert math.isinf(bound)  # no sampled path either
        assert result.status is PlanStatus.NO_PATH, result.status
        return
    assert result.status is PlanStatus.SOLVED, result.validation
    assert result.extra["exact_length"] <= bound + 1e-6
    # 150 random points come within a few percent of the optimum.
    assert bound <= 1.08 * result.extra["exact_length"]
    assert path_length(result.path) == pytest.approx(result.length)


PAPER = Path(__file__).resolve().parent.parent / "worlds" / "paper"


@pytest.mark.slow  # every planner on every paper map
@pytest.mark.parametrize(
    "name", ["circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination"]
)
def test_optimum_is_never_longer_than_other_planners(name: str) -> None:
    world = load_world(PAPER / f"{name}.toml")
    optimum = plan_optimal(world)
    assert optimum.status is PlanStatus.SOLVED
    exact = optimum.extra["exact_length"]
    others = [
        get_planner("astar")(world),
        get_planner("astar8")(world),
        get_planner("de")(world, seed=0, max_iterations=300),
        get_planner("abc")(world, seed=0, max_iterations=300),
    ]
    assert others[1].status is PlanStatus.SOLVED
    for result in others:
        if result.valid:
            # The true infimum is below ``exact`` by O(margin); a valid path is above it.
            assert exact <= result.length + 1e-3, result.planner


# -- scale: the indexed tests, blocks and the refusal ----------------------------------------


def dense_points_blocked(g, p: np.ndarray) -> np.ndarray:
    """_Grown.points_blocked without the index: every point against every grown shape."""
    from pgpp_geo.geometry.exact import in_box, in_disk, pair_local

    blocked = ~g.in_bounds(p)
    n = len(p)
    if len(g.radii):
        rel = p[:, None, :] - g.centers[None]  # (n, c, 2)
        inner = g.radii - g.tol
        blocked |= in_disk(rel[..., 0], rel[..., 1], inner * inner, strict=True).any(axis=1)
    if len(g.rect_half):
        r = len(g.rect_half)
        rel = (p[:, None, :] - g.rect_centers[None]).reshape(-1, 2)
        local = pair_local(rel, np.tile(g.rect_axes, (n, 1, 1))).reshape(n, r, 2)
        inner = g.rect_half - g.tol
        inside = in_box(local[..., 0], local[..., 1], inner[:, 0], inner[:, 1], strict=True)
        blocked |= inside.any(axis=1)
    return blocked


def dense_segments_blocked(g, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """_Grown.segments_blocked without the index: every segment against every grown shape."""
    from pgpp_geo.geometry.exact import circle_entries, rectangle_entries

    n = len(a)
    blocked = np.zeros(n, dtype=bool)
    d = b - a
    for count, entries in (
        (len(g.radii), lambda aa, dd, k: circle_entries(aa, dd, g.centers[k], g.radii[k], -g.tol)),
        (
            len(g.rect_half),
            lambda aa, dd, k: rectangle_entries(
                aa, dd, g.rect_centers[k], g.rect_axes[k], g.rect_half[k], -g.tol
            ),
        ),
    ):
        if count:
            seg, k = np.repeat(np.arange(n), count), np.tile(np.arange(count), n)
            hit = ~np.isnan(entries(a[seg], d[seg], k))
            blocked |= hit.reshape(n, count).any(axis=1)
    return blocked


def cluttered_world(seed: int, n: int, size: float = 60.0) -> World:
    """Overlapping and touching circles and rectangles, some axis-aligned, some rotated."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for k in range(n):
        centre = tuple(rng.uniform(0, size, 2))
        if k % 2:
            obstacles.append(Circle(centre, rng.uniform(0.5, 4)))
        else:
            angle = rng.choice([0.0, 90.0, 45.0, rng.uniform(-180, 180)])
            obstacles.append(Rectangle(centre, tuple(rng.uniform(0.5, 8, 2)), angle))
    if n > 2:  # a circle touching a rectangle's side exactly
        r = obstacles[0]
        obstacles.append(Circle((r.center[0] + r.size[0] / 2 + 1.0, r.center[1]), 1.0))
    keep = [
        o for o in obstacles if not o.contains_points(np.array([[0.5, 0.5], [59.5, 59.5]])).any()
    ]
    return World((0, 0, size, size), (0.5, 0.5), (59.5, 59.5), tuple(keep))


@pytest.mark.parametrize("seed", range(6))
def test_indexed_blocking_tests_equal_the_dense_ones(seed: int) -> None:
    """Every candidate segment of the graph (tangents that graze grown shapes included) and
    random points and segments get the verdict of the all-at-once tests, bit for bit."""
    from pgpp_geo.baselines.optimum import _candidate_groups, _free_points, _grow

    world = cluttered_world(seed, 10 + 8 * seed)
    g = _grow(world, 1e-4)
    points = _free_points(g, world)
    rng = np.random.default_rng(seed)
    extra = rng.uniform(-1, 61, (300, 2))
    corners = g.rect_corners.reshape(-1, 2)
    probe = np.vstack([points, extra, corners, g.centers + g.radii[:, None] * [1.0, 0.0]])
    assert np.array_equal(g.points_blocked(probe), dense_points_blocked(g, probe))
    a, b = [], []
    for ends_a, ends_b in _candidate_groups(points, g):
        for ends, out in ((ends_a, a), (ends_b, b)):
            pid, cir, ang = ends
            xy = np.empty((len(pid), 2))
            xy[cir < 0] = points[pid[cir < 0]]
            c = cir[cir >= 0]
            xy[cir >= 0] = g.centers[c] + g.radii[c, None] * np.stack(
                [np.cos(ang[cir >= 0]), np.sin(ang[cir >= 0])], axis=1
            )
            out.append(xy)
    a = np.vstack([*a, extra[:150], extra[:5]])
    b = np.vstack([*b, extra[150:], extra[:5]])  # the last five: points as segments
    got = g.segments_blocked(a, b)
    assert np.array_equal(got, dense_segments_blocked(g, a, b))
    assert 0 < got.mean() < 1  # both verdicts occur


def test_blocks_of_any_size_build_the_same_graph(monkeypatch) -> None:
    import pgpp_geo.baselines.optimum as optimum

    worlds = [load_world(PAPER / "combination.toml"), cluttered_world(1, 30)]
    expected = [plan_optimal(w) for w in worlds]
    monkeypatch.setattr(optimum, "_SEGMENT_BLOCK", 7)
    monkeypatch.setattr(optimum, "_PAIR_BLOCK", 3)
    for w, e in zip(worlds, expected, strict=True):
        again = plan_optimal(w)
        assert np.array_equal(again.path, e.path)
        assert again.extra == e.extra


def test_candidate_segments_counts_the_graph() -> None:
    from pgpp_geo.baselines.optimum import candidate_segments

    world = World(
        (0, 0, 100, 100),
        (1, 1),
        (99, 99),
        (Circle((20, 20), 2), Circle((60, 60), 3), Rectangle((80, 20), (4, 4), 30)),
    )
    points = 2 + 4  # start, goal, four free corners
    assert candidate_segments(world) == points * (points - 1) // 2 + 2 * points * 2 + 2 * 2 * 1
    square = World(world.bounds, (1, 1), (99, 99), (Rectangle((50, 50), (10, 10)),))
    assert candidate_segments(square) == 15  # six points pairwise, no circle


def test_a_world_beyond_the_limit_is_refused_before_building(monkeypatch) -> None:
    """2,300 circles: 10.6 million candidate bitangents, over MAX_CANDIDATE_SEGMENTS."""
    import pgpp_geo.baselines.optimum as optimum
    from pgpp_geo.baselines.optimum import MAX_CANDIDATE_SEGMENTS, GraphTooLarge
    from pgpp_geo.planning.recorder import MemoryRecorder

    def never(*args, **kwargs):
        raise AssertionError("the graph was built")

    monkeypatch.setattr(optimum, "_build_graph", never)
    rng = np.random.default_rng(0)
    centres = rng.uniform(2, 998, (2300, 2))
    world = World(
        (0, 0, 1000, 1000),
        (0.5, 0.5),
        (999.5, 999.5),
        tuple(Circle(tuple(c), 0.3) for c in centres),
        name="many",
    )
    limit = f"the limit is MAX_CANDIDATE_SEGMENTS = {MAX_CANDIDATE_SEGMENTS:,}"
    with pytest.raises(GraphTooLarge, match=rf"world 'many' needs 10,5\d\d,\d\d\d .*{limit}"):
        shortest_path(world)
    recorder = MemoryRecorder()
    with pytest.raises(ParameterError, match="2,300 circles"):
        plan_optimal(world, recorder=recorder)
    assert recorder.calls == []  # refused before the recorder heard of it
