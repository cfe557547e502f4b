"""Grid A* (step 4 and 8-connected): paper worlds, polygon worlds, grid optimality, failures,
recording."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from pgpp_geo.baselines.astar import plan_astar, plan_astar8
from pgpp_geo.errors import GeometryError, ParameterError
from pgpp_geo.geometry import collision
from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.planning.recorder import MemoryRecorder
from pgpp_geo.planning.registry import get_planner
from pgpp_geo.planning.result import PlanStatus

PAPER = Path(__file__).resolve().parent.parent / "worlds" / "paper"
# Grid optimum (8-connected, conservative unit raster) measured once and checked by hand
# against an independent Dijkstra below.
ASTAR8_LENGTHS = {
    "circles-1": 131.9,
    "circles-2": 110.5,
    "rectangles-1": 115.7,
    "rectangles-2": 123.3,
    "combination": 126.5,
}


def paper(name: str) -> World:
    return load_world(PAPER / f"{name}.toml")


@pytest.mark.parametrize("name", sorted(ASTAR8_LENGTHS))
def test_astar8_paper_lengths(name: str) -> None:
    world = paper(name)
    result = plan_astar8(world)
    assert result.status is PlanStatus.SOLVED
    assert result.length == pytest.approx(ASTAR8_LENGTHS[name], abs=0.5)
    assert result.length == pytest.approx(result.extra["cost"], abs=1e-9)
    assert tuple(result.path[0]) == world.start and tuple(result.path[-1]) == world.goal
    strict = plan_astar8(world, corner_cutting=False)
    assert strict.status is PlanStatus.SOLVED
    assert strict.length >= result.length - 1e-9


@pytest.mark.parametrize("name", sorted(ASTAR8_LENGTHS))
def test_astar_step4_paper_worlds(name: str) -> None:
    world = paper(name)
    result = plan_astar(world)
    assert result.status is PlanStatus.SOLVED, result.validation
    assert result.iterations > 0
    assert tuple(result.path[0]) == world.start and tuple(result.path[-1]) == world.goal
    # Every inner vertex lies on the step-4 lattice through the start.
    offsets = (result.path[1:-1] - np.asarray(world.start)) / 4
    assert np.allclose(offsets, np.round(offsets))
    assert result.length == pytest.approx(result.extra["cost"], abs=1e-9)


def grid_dijkstra(world: World, corner_cutting: bool) -> float:
    """Grid optimum by scipy's Dijkstra over the dense conservative raster (independent)."""
    raster = Raster(world)
    blocked = raster.dense()
    nx, ny = blocked.shape
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, weights = [], [], []
    for dx, dy in [(1, 0), (0, 1), (1, 1), (1, -1)]:
        # Source cells (xs, ys), their targets shifted by (dx, dy) at (xt, yt).
        xs, xt = slice(max(0, -dx), nx - max(0, dx)), slice(max(0, dx), nx - max(0, -dx))
        ys, yt = slice(max(0, -dy), ny - max(0, dy)), slice(max(0, dy), ny - max(0, -dy))
        ok = ~blocked[xs, ys] & ~blocked[xt, yt]
        if dx and dy and not corner_cutting:
            ok &= ~blocked[xt, ys] & ~blocked[xs, yt]
        rows.append(index[xs, ys][ok])
        cols.append(index[xt, yt][ok])
        weights.append(np.full(ok.sum(), math.hypot(dx, dy)))
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(nx * ny, nx * ny),
    )
    (si, sj), (gi, gj) = raster.cell_of(np.array([world.start, world.goal]))
    dist = dijkstra(graph, directed=False, indices=index[si, sj])
    return float(dist[index[gi, gj]])


@pytest.mark.parametrize("corner_cutting", [True, False])
@pytest.mark.parametrize("name", ["circles-1", "combination"])
def test_astar8_matches_independent_dijkstra(name: str, corner_cutting: bool) -> None:
    world = paper(name)
    result = plan_astar8(world, corner_cutting=corner_cutting)
    assert result.extra["cost"] == pytest.approx(grid_dijkstra(world, corner_cutting), abs=1e-9)


def test_astar8_empty_world_is_octile() -> None:
    world = World((0, 0, 30, 20), (2, 3), (27, 11))
    result = plan_astar8(world, cell_size="unit")
    assert result.length == pytest.approx(25 - 8 + 8 * math.sqrt(2))
    steps = np.diff(result.path, axis=0)
    assert (steps[:, 0] >= 0).all() and (steps[:, 1] >= 0).all()  # never a step back
    # An admissible, tight heuristic goes straight for the goal in an empty grid.
    assert result.iterations <= 26


def test_astar_off_lattice_goal_links_directly() -> None:
    world = World((0, 0, 30, 30), (1, 1), (14.5, 1))
    result = plan_astar(world)
    assert result.status is PlanStatus.SOLVED
    # Three steps to (13, 1), then the link; collinear vertices are merged.
    assert result.path.tolist() == [[1.0, 1.0], [14.5, 1.0]]
    assert result.extra["cost"] == pytest.approx(13.5, abs=1e-9)
    # Off the lattice's line, the link comes from the nearest node within one step.
    skew = plan_astar(World((0, 0, 30, 30), (1, 1), (14.5, 2.5)))
    assert skew.length == pytest.approx(12 + math.hypot(1.5, 1.5), abs=1e-9)


def walled_in_goal() -> World:
    walls = (
        Rectangle((20, 26), (14, 2)),
        Rectangle((20, 14), (14, 2)),
        Rectangle((14, 20), (2, 14)),
        Rectangle((26, 20), (2, 14)),
    )
    return World((0, 0, 40, 40), (2, 2), (20, 20), walls)


@pytest.mark.slow  # searches all the free space
@pytest.mark.parametrize("plan", [plan_astar, plan_astar8])
def test_walled_in_goal_is_no_path(plan) -> None:
    result = plan(walled_in_goal())
    assert result.status is PlanStatus.NO_PATH
    assert len(result.path) == 0
    # It ends by running out of cells, not of budget: each lattice node expanded once at
    # most (astar's lattice is every step-th cell of the grid).
    step = result.extra.get("step", 1)
    nodes = (math.floor(40 / (step * result.extra["cell_size"])) + 1) ** 2
    assert 0 < result.iterations <= nodes


@pytest.mark.parametrize("plan", [plan_astar, plan_astar8])
def test_iteration_limit(plan) -> None:
    result = plan(paper("circles-1"), max_iterations=20)
    assert result.status is PlanStatus.ITERATION_LIMIT
    assert result.iterations == 20


@pytest.mark.parametrize("plan", [plan_astar, plan_astar8])
@pytest.mark.parametrize(
    ("start", "goal", "status"),
    [((5, 5), (18, 18), PlanStatus.INVALID_START), ((1, 1), (5, 5), PlanStatus.INVALID_GOAL)],
)
def test_invalid_endpoints(plan, start: tuple, goal: tuple, status: PlanStatus) -> None:
    world = World((0, 0, 20, 20), start, goal, (Circle((5, 5), 2.0),))
    result = plan(world)
    assert result.status is status
    assert result.iterations == 0


def test_astar8_blocked_start_cell_is_reported() -> None:
    # The start is free but its cell's square touches the circle.
    world = World((0, 0, 20, 20), (5, 7.2), (15, 15), (Circle((5, 5), 2.0),))
    result = plan_astar8(world, cell_size="unit")
    assert result.status is PlanStatus.NO_PATH
    assert "start" in result.extra["reason"]


@pytest.mark.parametrize(
    ("plan", "option"),
    [
        (plan_astar, {"step": 0}),
        (plan_astar, {"max_iterations": 0}),
        (plan_astar8, {"cell_size": -1.0}),
        (plan_astar8, {"record_every": 0}),
        (plan_astar8, {"corner_cutting": "yes"}),
    ],
)
def test_bad_options(plan, option: dict) -> None:
    with pytest.raises(ParameterError, match=next(iter(option))):
        plan(paper("circles-2"), **option)


def test_registry_names() -> None:
    assert get_planner("astar") is plan_astar
    assert get_planner("astar8") is plan_astar8


def test_recording_in_batches() -> None:
    recorder = MemoryRecorder()
    result = plan_astar8(paper("circles-2"), recorder=recorder, record_every=100)
    assert (recorder.calls[0].kind, recorder.calls[0].data) == ("begin", "astar8")
    assert (recorder.calls[-1].kind, recorder.calls[-1].data) == ("end", result)
    # One step per batch of 100, at the expansions so far: 100, 200, ..., iterations.
    iterations = [c.data for c in recorder.of("iteration")]
    batches = math.ceil(result.iterations / 100)
    assert iterations == [min(100 * k, result.iterations) for k in range(1, batches + 1)]
    points = recorder.of("points")
    assert sum(len(c.data) for c in points) == result.iterations
    assert {c.name for c in points} == {"astar8/expanded"}  # accumulating, each node once
    assert "astar8/expanded" in recorder.layout.accumulating
    assert recorder.of("scalars")[-1].data["expanded"] == result.iterations


# -- polygon worlds ------------------------------------------------------------------------


def shapely_clearance(world: World, path: np.ndarray) -> float:
    """Distance from ``path`` (n, 2) to the nearest obstacle by shapely (0: it touches one),
    -1 when it leaves the closed bounds."""
    line = shapely.LineString(path) if len(path) > 1 else shapely.Point(path[0])
    if not shapely.covers(shapely.box(*world.bounds), line):
        return -1.0
    gaps = [
        shapely.distance(line, shapely.Point(o.center)) - o.radius
        if isinstance(o, Circle)
        else shapely.distance(line, o.to_shapely())
        for o in world.obstacles
    ]
    return max(0.0, min(gaps, default=math.inf))


class ShapelyChecker:
    """A stand-in for collision.checker_for's ``segment_free``, by shapely's predicates."""

    def __init__(self, world: World) -> None:
        self.bounds = shapely.box(*world.bounds)
        circles = [o for o in world.obstacles if isinstance(o, Circle)]
        self.centres = shapely.points(np.array([o.center for o in circles]).reshape(-1, 2))
        self.radii = np.array([o.radius for o in circles])
        self.tree = shapely.STRtree([o.to_shapely() for o in world.obstacles
                                     if not isinstance(o, Circle)])  # fmt: skip

    def segment_free(self, a, b) -> bool:
        line = shapely.LineString([a, b])
        return bool(
            shapely.covers(self.bounds, line)
            and len(self.tree.query(line, predicate="intersects")) == 0
            and (shapely.distance(line, self.centres) > self.radii).all()
        )


@pytest.fixture
def polygon_checks(monkeypatch):
    """collision.py's checks where they know polygons, shapely's stand-ins where not yet."""
    probe = World((0, 0, 4, 4), (0, 0), (4, 4), (Polygon([(1, 1), (2, 1), (1, 2)]),))
    try:
        knows = not collision.checker_for(probe).segment_free((0, 1.5), (3, 1.5))
    except (AttributeError, TypeError):
        knows = False
    if knows:
        return
    monkeypatch.setattr("pgpp_geo.baselines.astar.checker_for", ShapelyChecker)

    def validate(world: World, path: np.ndarray, clearance: float = 0.0):
        gap = shapely_clearance(world, path)
        return collision.PathValidation(
            gap > clearance, (), max(gap, 0.0), clearance, len(path) - 1
        )

    monkeypatch.setattr(collision, "validate_path", validate)


def u_trap() -> World:
    """A U open towards the start, which lies inside it; the goal is behind its floor."""
    u = Polygon([(20, 5), (40, 5), (40, 35), (20, 35), (20, 31), (36, 31), (36, 9), (20, 9)])
    return World((0, 0, 60, 40), (28, 20), (50, 20), (u,))


def star(rng: np.random.Generator, cx: float, cy: float, size: float) -> Polygon:
    """A star-shaped ring: sorted random angles, random radii (convex one time in three)."""
    while True:
        n = int(rng.integers(3, 12))
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
        radii = size * (np.full(n, 0.5) if rng.random() < 1 / 3 else rng.uniform(0.2, 0.5, n))
        points = np.stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)], axis=1)
        try:
            return Polygon(points.tolist())
        except GeometryError:
            continue


def polygon_world(seed: int) -> World:
    """60 x 40 with 4-7 star polygons, an integer L, a circle and a rectangle; ends clear."""
    rng = np.random.default_rng(seed)
    obstacles: list = [star(rng, *rng.uniform((12, 3), (48, 37)), rng.uniform(4, 12))
                       for _ in range(int(rng.integers(4, 8)))]  # fmt: skip
    x, y = (int(v) for v in rng.integers((15, 5), (40, 25)))
    obstacles.append(Polygon([(x, y), (x + 8, y), (x + 8, y + 2), (x + 2, y + 2), (x + 2, y + 10),
                              (x, y + 10)]))  # fmt: skip
    obstacles.append(Circle(tuple(rng.uniform((15, 5), (45, 35))), float(rng.uniform(1, 4))))
    obstacles.append(Rectangle(tuple(rng.uniform((15, 5), (45, 35))), (3.0, 8.0), 30.0))
    start, goal = (3.0, float(rng.integers(5, 35))), (57.0, float(rng.integers(5, 35)))
    return World((0, 0, 60, 40), start, goal, tuple(obstacles))


@pytest.mark.parametrize("plan", [plan_astar, plan_astar8])
def test_astar_leaves_the_u_trap(plan, polygon_checks) -> None:
    world = u_trap()
    result = plan(world, cell_size="unit")
    assert result.status is PlanStatus.SOLVED, result.extra
    assert shapely_clearance(world, result.path) > 0
    # Out of the mouth at x = 20 and round a corner: at least 8 + 2 * 15 + 30 ... far
    # longer than the 22 straight through the floor.
    assert result.path[:, 0].min() < 20 and result.length > 50


@pytest.mark.parametrize(("plan", "cell_size"), [(plan_astar, 0.5), (plan_astar8, "auto")])
def test_astar_on_random_polygon_worlds(plan, cell_size, polygon_checks) -> None:
    # auto_cell_size picks 0.05 to 0.5 here (step 4 checks each move, at 0.5 for speed).
    solved = 0
    for seed in range(12):
        world = polygon_world(seed)
        result = plan(world, cell_size=cell_size)
        assert result.status in (PlanStatus.SOLVED, PlanStatus.NO_PATH), (seed, result.status)
        if result.status is PlanStatus.SOLVED:
            assert shapely_clearance(world, result.path) > 0, seed
            solved += 1
    assert solved == 12


@pytest.mark.parametrize("corner_cutting", [True, False])
def test_astar8_on_polygons_matches_independent_dijkstra(corner_cutting: bool, polygon_checks):
    for world in (u_trap(), polygon_world(3)):
        result = plan_astar8(world, cell_size="unit", corner_cutting=corner_cutting)
        assert result.status is PlanStatus.SOLVED
        want = grid_dijkstra(world, corner_cutting)
        assert result.extra["cost"] == pytest.approx(want, abs=1e-9)
