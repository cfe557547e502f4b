"""The OMPL peers: their options, the exact plain-Python tests they call, and the reference
wiring of benchmarks/peer_wiring.py (their plans are tested with the benchmark too,
tests/test_bench.py)."""

from __future__ import annotations

import importlib.util
import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from pgpp_geo import Circle, Rectangle, validate_path
from pgpp_geo.baselines.ompl_peers import plan_ompl_bitstar, plan_ompl_rrtconnect
from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.geometry.bucket_grid import bucket_checks_for
from pgpp_geo.geometry.collision import checker_for
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.result import PlanStatus

OPEN = World((0, 0, 20, 20), (1, 1), (19, 19), ())


@pytest.mark.parametrize(
    ("plan", "option", "value"),
    [
        (plan_ompl_rrtconnect, "time_limit", True),
        (plan_ompl_rrtconnect, "time_limit", math.inf),
        (plan_ompl_bitstar, "time_limit", "1"),
        (plan_ompl_rrtconnect, "extension_range", 0),
        (plan_ompl_rrtconnect, "extension_range", True),
        (plan_ompl_rrtconnect, "extension_range", math.inf),
        (plan_ompl_rrtconnect, "extension_range", math.nan),
        (plan_ompl_bitstar, "samples_per_batch", 0),
        (plan_ompl_bitstar, "samples_per_batch", 2.0),
        (plan_ompl_bitstar, "samples_per_batch", True),
        (plan_ompl_bitstar, "max_iterations", 0),
    ],
)
@pytest.mark.ompl
def test_bad_options(plan, option: str, value: object) -> None:
    with pytest.raises(ParameterError, match=f"{option}: must be"):
        plan(OPEN, seed=1, **{option: value})


@pytest.mark.ompl
def test_numeric_options_of_numpy_types() -> None:
    bit = plan_ompl_bitstar(OPEN, seed=1, samples_per_batch=np.int64(20), max_iterations=50)
    rrt = plan_ompl_rrtconnect(OPEN, seed=1, extension_range=np.float64(5.0), time_limit=1)
    assert bit.status is rrt.status is PlanStatus.SOLVED


# -- the plain-Python exact tests OMPL calls (pgpp_geo.geometry.bucket_grid) -----------------------


def _mixed_world() -> World:
    """Circles, axis-aligned and rotated rectangles, one across the bounds, one tiny, away
    from the origin (so the grid's origin and the margin are not trivial)."""
    x0, y0 = 1000.0, -500.0
    obstacles = (
        Circle((x0 + 20, y0 + 20), 5),
        Circle((x0 + 60.5, y0 + 40.25), 0.001),
        Circle((x0 + 129, y0 + 45), 8),  # across the right edge
        Rectangle((x0 + 50, y0 + 60), (20, 10)),
        Rectangle((x0 + 90, y0 + 25), (30, 4), 30.0),
        Rectangle((x0 + 100, y0 + 70), (6, 6), -45.0),
        Rectangle((x0 + 10, y0 + 85), (12, 30), 10.0),  # across the top edge
    )
    return World((x0, y0, x0 + 130, y0 + 90), (x0 + 2, y0 + 2), (x0 + 128, y0 + 88), obstacles)


WORLDS = {
    "mixed": _mixed_world,
    "random-300": lambda: random_world((0, 0, 130, 90), 300, 7),
    "empty": lambda: OPEN,
}


def _boundary_points(world: World) -> np.ndarray:
    """Points on (and within a few ulps of) the bounds, the obstacles' boundaries, corners
    and the grid's cell lines: (n, 2) float."""
    x0, y0, x1, y1 = world.bounds
    pts = [(x0, y0), (x1, y1), (x0, y1), (x1, y0), ((x0 + x1) / 2, y0), (x1, (y0 + y1) / 2)]
    for o in world.obstacles:
        cx, cy = o.center
        if isinstance(o, Circle):
            r = o.radius
            pts += [(cx + r, cy), (cx - r, cy), (cx, cy + r), (cx, cy - r)]
            pts += [(cx + r * math.cos(t), cy + r * math.sin(t)) for t in (0.3, 2.0, 4.1)]
        else:
            c = o.corners
            pts += [tuple(p) for p in c] + [tuple((c[k] + c[(k + 1) % 4]) / 2) for k in range(4)]
    grid = bucket_checks_for(world).grid
    pts += [(grid.x0 + k * grid.cell, (y0 + y1) / 3) for k in range(grid.nx + 1)]
    p = np.array(pts, dtype=float)
    nudged = [p + s * np.array(d) for s in (-1e-12, 1e-12) for d in ((1, 0), (0, 1), (1, 1))]
    return np.vstack([p, np.nextafter(p, np.inf), np.nextafter(p, -np.inf), *nudged])


@pytest.mark.parametrize("name", sorted(WORLDS))
def test_bucket_point_test_is_world_point_free(name: str) -> None:
    world = WORLDS[name]()
    checks = bucket_checks_for(world)
    x0, y0, x1, y1 = world.bounds
    rng = np.random.default_rng(3)
    span = np.array([x1 - x0, y1 - y0])
    inside = rng.uniform((x0, y0), (x1, y1), (4000, 2))
    around = rng.uniform((x0, y0) - 0.05 * span, (x1, y1) + 0.05 * span, (1000, 2))
    points = np.vstack([inside, around, _boundary_points(world)])
    for p in points.tolist():
        assert checks.point_free(p) == world.point_free(p), p


def _segments(world: World, rng: np.random.Generator) -> list[tuple[list[float], list[float]]]:
    """Random segments of every length, segments between boundary points (tangent to
    circles, along rectangle sides, through corners, on cell lines), zero-length ones and
    ones leaving the bounds."""
    x0, y0, x1, y1 = world.bounds
    span = np.array([x1 - x0, y1 - y0])
    a = rng.uniform((x0, y0), (x1, y1), (2000, 2))
    step = rng.exponential(0.1 * span.max(), (2000, 1)) * rng.normal(size=(2000, 2))
    b = a + step
    edge = _boundary_points(world)
    i, j = rng.integers(0, len(edge), (2, 1500))
    tangents = []
    for o in world.obstacles:
        cx, cy = o.center
        if isinstance(o, Circle):
            for s in (-1e-12, 0.0, 1e-12):
                y = cy + o.radius + s
                tangents.append(((cx - 7, y), (cx + 7, y)))
        else:
            c = o.corners
            for k in range(4):
                tangents.append((tuple(c[k]), tuple(c[(k + 1) % 4])))
                tangents.append((tuple(2 * c[k] - c[(k + 1) % 4]), tuple(c[k])))
    pairs = [*zip(a, b, strict=True), *zip(edge[i], edge[j], strict=True), *tangents]
    pairs += [(p, p) for p in edge[:50]]
    return [(list(map(float, p)), list(map(float, q))) for p, q in pairs]


@pytest.mark.parametrize("name", sorted(WORLDS))
def test_bucket_segment_test_is_the_exact_segment_test(name: str) -> None:
    world = WORLDS[name]()
    checks = bucket_checks_for(world)
    exact = checker_for(world)
    segments = _segments(world, np.random.default_rng(5))
    verdicts = [checks.segment_free(a, b) for a, b in segments]
    assert verdicts == [exact.segment_free(a, b) for a, b in segments]
    assert 0 < sum(verdicts) < len(verdicts) or not world.obstacles


@pytest.mark.ompl
def test_bucket_checks_take_ompl_states() -> None:
    from ompl import base as ob

    world = _mixed_world()
    space = ob.RealVectorStateSpace(2)
    a, b = space.allocState(), space.allocState()
    (a[0], a[1]), (b[0], b[1]) = world.obstacles[0].center, world.start
    checks = bucket_checks_for(world)
    assert not checks.point_free(a) and checks.point_free(b)
    assert not checks.segment_free(a, b) and checks.segment_free(b, (b[0] + 1, b[1]))


@pytest.mark.ompl
def test_rrtconnect_path_is_exactly_free() -> None:
    """The planner's motions are the exact test, so its simplified path (tangent to
    obstacles) is valid as it stands, every segment and every vertex."""
    world = random_world((0, 0, 130, 90), 300, 11)
    checks = bucket_checks_for(world)
    for seed in (1, 2, 3):
        result = plan_ompl_rrtconnect(world, seed=seed)
        assert result.status is PlanStatus.SOLVED and result.valid
        path = result.path.tolist()
        assert all(checks.segment_free(p, q) for p, q in itertools.pairwise(path))
        assert result.extra["motion_checks"] == result.iterations > 0


# -- the reference wiring of benchmarks/peer_wiring.py ------------------------------------------


def _peer_wiring():
    """benchmarks/peer_wiring.py; a test calling it is marked ``ompl``."""
    path = Path(__file__).resolve().parent.parent / "benchmarks" / "peer_wiring.py"
    spec = importlib.util.spec_from_file_location("peer_wiring", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["mixed", "random-300"])
@pytest.mark.ompl
def test_reference_resolution_is_below_the_smallest_obstacle(name: str) -> None:
    wiring = _peer_wiring()
    world = WORLDS[name]()
    x0, y0, x1, y1 = world.bounds
    extent = math.hypot(x1 - x0, y1 - y0)
    step = wiring.resolution(world) * extent  # OMPL's longest unchecked stretch of a motion
    halves = [o.radius if isinstance(o, Circle) else min(o.size) / 2 for o in world.obstacles]
    assert 0 < step <= 0.5 * min(halves) and step <= 0.002 * extent


@pytest.mark.parametrize("name", sorted(WORLDS))
@pytest.mark.ompl
def test_reference_point_checker_is_world_point_free(name: str) -> None:
    """Away from rounding at the boundaries (random points), the reference's own arithmetic
    answers as World.point_free does."""
    wiring = _peer_wiring()
    world = WORLDS[name]()
    valid = wiring.make_point_checker(world)
    x0, y0, x1, y1 = world.bounds
    rng = np.random.default_rng(9)
    span = np.array([x1 - x0, y1 - y0])
    points = rng.uniform((x0, y0) - 0.05 * span, (x1, y1) + 0.05 * span, (5000, 2)).tolist()
    assert [valid(p) for p in points] == [world.point_free(p) for p in points]


@pytest.mark.ompl
def test_reference_plan_is_checked_exactly() -> None:
    wiring = _peer_wiring()
    world = random_world((0, 0, 130, 90), 100, 3)
    path, solve_s, setup_s, valid = wiring.plan_reference(world, seed=1)
    assert path is not None and solve_s > 0 and setup_s > 0
    assert valid == validate_path(world, path).valid
    assert tuple(path[0]) == world.start and tuple(path[-1]) == world.goal
