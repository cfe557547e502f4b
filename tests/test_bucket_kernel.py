"""The compiled bucket checks (pgpp_geo.geometry.bucket_kernel) against the plain-Python ones of
pgpp_geo.geometry.bucket_grid they stand in for: the same verdicts, the same OMPL plans, and the
plain-Python checks alone when the prebuilt module is absent."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pgpp_geo import Circle, Rectangle, compiled
from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.geometry import bucket_kernel
from pgpp_geo.geometry.bucket_grid import BucketChecks
from pgpp_geo.geometry.bucket_kernel import BLOCKED, FREE, IN_DOUBT
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp.planner import load_kernels

ROOT = Path(__file__).resolve().parents[1]
PAPER = ("circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination")


@pytest.fixture(scope="module")
def kernels() -> tuple:
    """The prebuilt module's (point_check, segment_check), built first if there is none."""
    load_kernels()
    found = bucket_kernel.compiled_checks()
    if found is None:
        folder = bucket_kernel._KERNELS.folder()
        why = "; ".join(p.read_text().strip() for p in folder.glob("bucket_checks_*.failed"))
        pytest.skip(f"the compiled bucket checks could not be built here: {why or 'no module'}")
    return found


def _mixed() -> World:
    """Circles, axis-aligned and rotated rectangles, some across the bounds, some tiny
    (near the smallest size a world takes), away from the origin."""
    x0, y0 = 1000.0, -500.0
    obstacles = (
        Circle((x0 + 20, y0 + 20), 5),
        Circle((x0 + 60.5, y0 + 40.25), 0.001),
        Circle((x0 + 70.5, y0 + 40.25), 2e-7),
        Circle((x0 + 129, y0 + 45), 8),
        Rectangle((x0 + 50, y0 + 60), (20, 10)),
        Rectangle((x0 + 90, y0 + 25), (30, 4), 30.0),
        Rectangle((x0 + 100, y0 + 70), (6, 6), -45.0),
        Rectangle((x0 + 110, y0 + 10), (2e-7, 5), 60.0),
        Rectangle((x0 + 10, y0 + 85), (12, 30), 10.0),
    )
    return World((x0, y0, x0 + 130, y0 + 90), (x0 + 2, y0 + 2), (x0 + 128, y0 + 88), obstacles)


def _rotated(n: int, seed: int) -> World:
    """``n`` rectangles at random angles and circles, overlapping, on a 200 x 100 map."""
    rng = np.random.default_rng(seed)
    obstacles: list = []
    for k in range(n):
        c = tuple(rng.uniform((0, 0), (200, 100)).tolist())
        if k % 3:
            size = tuple(rng.uniform(0.5, 6, 2).tolist())
            obstacles.append(Rectangle(c, size, float(rng.uniform(-180, 180))))
        else:
            obstacles.append(Circle(c, float(rng.uniform(0.2, 3))))
    return World((0, 0, 200, 100), (0, 0), (200, 100), tuple(obstacles))


WORLDS = {
    "mixed": _mixed,
    "random-300": lambda: random_world((0, 0, 130, 90), 300, 7),
    "rotated-400": lambda: _rotated(400, 1),
    "rotated-2000": lambda: _rotated(2000, 2),
    "empty": lambda: World((0, 0, 20, 20), (1, 1), (19, 19), ()),
}


def _boundary_points(world: World, grid) -> np.ndarray:
    """Points on and within a few ulps of the bounds, the obstacles' boundaries and corners
    and the grid's cell lines."""
    x0, y0, x1, y1 = world.bounds
    pts = [(x0, y0), (x1, y1), (x0, y1), (x1, y0), ((x0 + x1) / 2, y0), (x1, (y0 + y1) / 2)]
    for o in world.obstacles[:300]:
        cx, cy = o.center
        if isinstance(o, Circle):
            r = o.radius
            pts += [(cx + r * math.cos(t), cy + r * math.sin(t)) for t in (0, 0.3, 2.0, 4.1)]
        else:
            c = o.corners
            pts += [tuple(p) for p in c] + [tuple((c[k] + c[(k + 1) % 4]) / 2) for k in range(4)]
    pts += [(grid.x0 + k * grid.cell, (y0 + y1) / 3) for k in range(grid.nx + 1)]
    p = np.array(pts, dtype=float)
    nudged = [p + s * np.array(d) for s in (-1e-12, 1e-12) for d in ((1, 0), (0, 1))]
    return np.vstack([p, np.nextafter(p, np.inf), np.nextafter(p, -np.inf), *nudged])


def _queries(world: World, grid, seed: int) -> tuple[list, list]:
    """Points (random, around the bounds, on boundaries) and segments (random of every
    length, between boundary points, along rectangles' sides, tangent to circles,
    zero-length, leaving the bounds)."""
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = world.bounds
    span = np.array([x1 - x0, y1 - y0])
    edge = _boundary_points(world, grid)
    around = rng.uniform((x0, y0) - 0.05 * span, (x1, y1) + 0.05 * span, (3000, 2))
    points = np.vstack([around, edge]).tolist()
    a = rng.uniform((x0, y0), (x1, y1), (3000, 2))
    b = a + rng.exponential(0.05 * span.max(), (3000, 1)) * rng.normal(size=(3000, 2))
    i, j = rng.integers(0, len(edge), (2, 2000))
    segments = [*zip(a, b, strict=True), *zip(edge[i], edge[j], strict=True)]
    for o in world.obstacles[:300]:
        if isinstance(o, Circle):
            cx, cy = o.center
            for s in (-1e-12, 0.0, 1e-12):
                y = cy + o.radius + s
                segments.append(((cx - 3, y), (cx + 3, y)))
        else:
            c = o.corners
            for k in range(4):
                segments.append((c[k], c[(k + 1) % 4]))
                segments.append((2 * c[k] - c[(k + 1) % 4], c[k]))
    segments += [(p, p) for p in edge[:50]]
    return points, [(tuple(map(float, p)), tuple(map(float, q))) for p, q in segments]


@pytest.mark.parametrize("name", sorted(WORLDS))
def test_compiled_verdicts_are_the_plain_ones(name: str, kernels: tuple) -> None:
    point_check, segment_check = kernels
    world = WORLDS[name]()
    checks = BucketChecks(world)
    assert checks.compiled
    address = checks.point_free.buffer.ctypes.data  # type: ignore[attr-defined]
    points, segments = _queries(world, checks.grid, len(name))
    for p in points:
        plain = checks.plain_point_free(p)
        assert checks.point_free(p) == plain, p
        # The kernel alone: FREE and BLOCKED are never wrong, IN_DOUBT is deferred.
        assert point_check(p[0], p[1], address) in ((FREE, IN_DOUBT) if plain else (BLOCKED,
               IN_DOUBT)), p  # fmt: skip
    doubts = 0
    for a, b in segments:
        plain = checks.plain_segment_free(a, b)
        assert checks.segment_free(a, b) == plain, (a, b)
        verdict = segment_check(a[0], a[1], b[0], b[1], address)
        assert verdict == IN_DOUBT or (verdict == FREE) == plain, (a, b, verdict)
        doubts += verdict == IN_DOUBT
    assert doubts < len(segments) / 4  # the boundary cases, not the kernel giving up
    verdicts = [checks.segment_free(a, b) for a, b in segments]
    assert 0 < sum(verdicts) < len(verdicts) or not world.obstacles


def test_compiled_checks_take_ompl_states_ints_and_arrays(kernels: tuple) -> None:
    world = _mixed()
    checks = BucketChecks(world)
    inside, free = world.obstacles[0].center, world.start
    for convert in (tuple, list, np.array, lambda p: tuple(np.float64(v) for v in p)):
        assert not checks.point_free(convert(inside)) and checks.point_free(convert(free))
        assert not checks.segment_free(convert(inside), convert(free))
    small = World((0, 0, 10, 10), (1, 1), (9, 9), (Circle((5, 5), 1),))
    checks = BucketChecks(small)
    assert not checks.point_free((5, 5)) and checks.point_free((1, 1))
    assert checks.segment_free((1, 3), (9, 3)) and not checks.segment_free((1, 4), (9, 4))
    ob = pytest.importorskip("ompl.base")
    space = ob.RealVectorStateSpace(2)
    a, b = space.allocState(), space.allocState()
    (a[0], a[1]), (b[0], b[1]) = (5.0, 5.5), (1.0, 1.0)
    assert not checks.point_free(a) and checks.point_free(b)
    assert not checks.segment_free(a, b) and checks.segment_free(b, (b[0] + 1, b[1]))


def test_without_the_module_the_checks_are_plain_python(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bucket_kernel, "compiled_checks", lambda: None)
    checks = BucketChecks(_mixed())
    assert not checks.compiled
    assert checks.point_free is checks.plain_point_free
    assert checks.segment_free is checks.plain_segment_free


def test_numba_disabled_loads_no_module(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    monkeypatch.setattr(bucket_kernel._KERNELS, "_prebuilt", {})  # nothing loaded yet
    with compiled.building_ahead():
        assert bucket_kernel.compiled_checks() is None
    assert not BucketChecks(_mixed()).compiled


@pytest.mark.parametrize("planner", ["ompl-rrtconnect", "ompl-bitstar"])
def test_compiled_checks_plan_as_the_plain_ones(
    planner: str, kernels: tuple, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same paths on the paper maps (fresh worlds: the checks are cached on a World).
    BIT* under an iteration budget (under a time budget its path depends on the clock)."""
    pytest.importorskip("ompl")
    from pgpp_geo import get_planner

    plan = get_planner(planner)
    options = {"max_iterations": 300, "time_limit": 60.0} if planner == "ompl-bitstar" else {}
    found = bucket_kernel.compiled_checks
    for name in PAPER if planner == "ompl-rrtconnect" else PAPER[:2]:
        plans = []
        for use in (found, lambda: None):
            monkeypatch.setattr(bucket_kernel, "compiled_checks", use)
            world = load_world(ROOT / "worlds" / "paper" / f"{name}.toml")
            plans.append(plan(world, seed=3, **options))
        a, b = plans
        assert a.status == b.status, name
        assert np.array_equal(a.path, b.path), name
        assert a.extra["motion_checks"] == b.extra["motion_checks"], name
