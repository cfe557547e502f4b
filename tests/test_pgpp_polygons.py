"""PGPP over polygon obstacles: the compiled light and segment tests against the references.

The reference light model (light.py) against shapely's exact predicates, the compiled light
(kernel._bud_light) against the reference bit for bit, and step 6's segment filter
(kernel._segment_verdict) against geometry.exact's polygon kernel and shapely, on random
worlds of convex and non-convex polygons (star-shaped rings, integer L and U shapes with
collinear vertices) among circles and rectangles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from test_pgpp_kernel import whole_grid_plant
from test_pgpp_path_kernel import _verdict_inputs

from pgpp_geo.geometry import exact
from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.pgpp import PGPPParams, kernel
from pgpp_geo.pgpp.light import LightModel, segments_meet, shadow_segments
from pgpp_geo.pgpp.record import IterationRecorder
from pgpp_geo.planning.recorder import MemoryRecorder

NO_PLANT = np.empty(0, dtype=np.int64)


def star(rng: np.random.Generator, center: tuple[float, float], r0: float, r1: float) -> Polygon:
    """A star-shaped ring (sorted random angles, random radii): simple, mostly not convex."""
    n = int(rng.integers(5, 12))
    angles = np.sort(rng.uniform(0, 2 * math.pi, n))
    radii = rng.uniform(r0, r1, n)
    return Polygon(np.column_stack([center[0] + radii * np.cos(angles),
                                    center[1] + radii * np.sin(angles)]).tolist())  # fmt: skip


def convex(rng: np.random.Generator, center: tuple[float, float], r: float) -> Polygon:
    """A convex ring: sorted random angles on one circle."""
    angles = np.sort(rng.uniform(0, 2 * math.pi, int(rng.integers(3, 9))))
    return Polygon([(center[0] + r * math.cos(a), center[1] + r * math.sin(a)) for a in angles])


def l_shape(x: int, y: int, w: int, h: int, t: int) -> Polygon:
    """An L of integer vertices, with a collinear vertex in the middle of its long side."""
    return Polygon([(x, y), (x + w, y), (x + w, y + t), (x + t, y + t), (x + t, y + h),
                    (x, y + h), (x, y + h // 2)])  # fmt: skip


def u_shape(x: int, y: int, w: int, h: int, t: int) -> Polygon:
    """A U of integer vertices opening upwards, with a collinear vertex on its base."""
    return Polygon([(x, y), (x + w // 2, y), (x + w, y), (x + w, y + h), (x + w - t, y + h),
                    (x + w - t, y + t), (x + t, y + t), (x + t, y + h), (x, y + h)])  # fmt: skip


def polygon_world(seed: int, size: float = 60.0) -> World:
    """Circles, rectangles, star-shaped, convex and integer L/U polygons, a free goal."""
    rng = np.random.default_rng(seed)
    height = size * 0.75

    def centre() -> tuple[float, float]:
        return float(rng.uniform(6, size - 6)), float(rng.uniform(6, height - 6))

    obstacles: list[Circle | Rectangle | Polygon] = [
        Circle(centre(), rng.uniform(1, 4)),
        Rectangle(centre(), tuple(rng.uniform(1, 8, 2)), rng.uniform(0, 180)),
        star(rng, centre(), 1.0, 7.0),
        star(rng, centre(), 2.0, 6.0),
        star(rng, centre(), 0.5, 4.0),
        convex(rng, centre(), rng.uniform(2, 5)),
    ]
    x, y = (int(v) for v in rng.integers(4, (size - 16, height - 16)))
    shape = l_shape if seed % 2 else u_shape
    obstacles.append(shape(x, y, int(rng.integers(6, 12)), int(rng.integers(6, 12)), 2))
    while True:
        goal = (float(rng.uniform(5, size - 5)), float(rng.uniform(5, height - 5)))
        world = World((0, 0, size, height), (1, 1), goal, obstacles)
        if world.point_free(goal):
            return world


def test_polygon_worlds_hold_convex_and_non_convex_polygons() -> None:
    polygons = [o for s in range(12) for o in polygon_world(s).obstacles if o.kind == "polygon"]
    assert sum(p.convex for p in polygons) >= 12  # the convex rings at least
    assert sum(not p.convex for p in polygons) >= 24  # the L/U shapes and most stars


def shapely_meets(polygon: Polygon, starts: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """shapely.intersects of each closed segment with the polygon (a point for a zero step)."""
    lines = shapely.linestrings(np.stack([starts, starts + steps], axis=1))
    return shapely.intersects(lines, polygon.to_shapely())


def touching(polygon: Polygon, starts: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Segments within rounding of the polygon's boundary (shapely's exact distance)."""
    lines = shapely.linestrings(np.stack([starts, starts + steps], axis=1))
    return shapely.distance(lines, polygon.to_shapely().boundary) <= 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_the_reference_segment_test_is_shapelys(seed: int) -> None:
    # light.segments_meet on polygons (geometry.exact's polygon_span_at) against shapely,
    # on the shadow segments of buds and on segments through vertices and along edges.
    world = polygon_world(seed)
    rng = np.random.default_rng(100 + seed)
    target = np.array(world.goal)
    checked = met = 0
    for polygon in (o for o in world.obstacles if o.kind == "polygon"):
        x0, y0, x1, y1 = polygon.bounds
        centres = rng.uniform((x0 - 5, y0 - 5), (x1 + 5, y1 + 5), (500, 2))
        # Towards the light, as a shadow's segment, and anywhere.
        steps = np.concatenate([
            rng.uniform(0, 1, (250, 1)) * (target - centres[:250]),
            rng.normal(0, 4, (250, 2)),
        ])  # fmt: skip
        # Through vertex pairs (diagonals and edges, extended past both ends) and from vertices.
        p = polygon.points
        i, j = rng.integers(0, len(p), (2, 200))
        i, j = i[i != j], j[i != j]
        run = rng.uniform(-0.5, 1.5, (2, len(i), 1))
        a = p[i] + run[0] * (p[j] - p[i])
        b = p[i] + run[1] * (p[j] - p[i])
        starts = np.concatenate([centres, a, p[i]])
        steps = np.concatenate([steps, b - a, centres[: len(i)] - p[i]])
        got = segments_meet(polygon, starts, steps)
        expected = shapely_meets(polygon, starts, steps)
        near = touching(polygon, starts, steps)
        assert (got == expected)[~near].all()
        assert got[near & expected].all()  # a touch shapely sees is never missed
        checked += int((~near).sum())
        met += int(got[~near].sum())
    assert checked > 2000
    assert 0.05 * checked < met < 0.9 * checked


@pytest.mark.slow  # the reference light model on 12 worlds
@pytest.mark.parametrize("weighting", ["area", "count"])
def test_compiled_light_equals_the_reference_on_polygon_worlds(weighting: str) -> None:
    # Every ninth free cell of 12 random worlds as a bud (>= 2,000 buds), some plant cells
    # in the way: the compiled sums, alpha and best are the reference's to the last bit.
    buds = polygon_shaded = 0
    for seed in range(12):
        world = polygon_world(seed)
        rng = np.random.default_rng(seed)
        p = PGPPParams(cell_size="unit", sector_weighting=weighting)
        raster = Raster(world, 1.0)
        free = np.argwhere(~raster.dense())
        plant_cells = free[rng.choice(len(free), 40, replace=False)]
        plant = whole_grid_plant(raster, plant_cells)
        alpha, sums, best = kernel.LightKernel(world, raster, p).fields(free, plant)
        reference = LightModel(world, raster, p)
        keys = np.sort((plant_cells[:, 0] << 32) + plant_cells[:, 1])
        polygons = [o for o in world.obstacles if o.kind == "polygon"]
        for k in range(seed % 9, len(free), 9):
            field = reference.field(free[k], keys, np.random.default_rng(0))
            np.testing.assert_array_equal(sums[k], field.sums)
            assert alpha[k] == field.alpha
            if best[k] >= 0:
                assert best[k] == field.best
            else:  # an exact tie, left to the generator
                top = np.flatnonzero(field.sums >= field.sums.max() - 1e-12)
                assert field.best in top and len(top) > 1
            buds += 1
            if k % 45 == seed % 9:  # how much of the light the polygons shade
                bud = raster.cell_centers(free[k].reshape(1, 2))[0]
                centres = raster.cell_centers(field.cells)
                steps = shadow_segments(centres, bud, np.array(world.goal), reference.radius)
                for polygon in polygons:
                    polygon_shaded += int(segments_meet(polygon, centres, steps).sum())
    assert buds >= 2000
    assert polygon_shaded > 1000  # the polygons' shadows are in the sums


# A U opening towards a light at (40, 20): base x 20..22, arms y 14..16 and 24..26.
U_TO_THE_LIGHT = Polygon([(20, 14), (30, 14), (30, 16), (22, 16), (22, 24), (30, 24),
                          (30, 26), (20, 26)])  # fmt: skip


def test_a_u_opening_to_the_light_shades_behind_its_base_not_its_cavity() -> None:
    # Its cavity sees the light, the cells behind its base do not, in both exact light
    # models (a hull of the U would shade the cavity too).
    world = World((0, 0, 50, 40), (14, 20), (40, 20), (U_TO_THE_LIGHT,))
    raster = Raster(world, 1.0)
    bud = np.array([14, 20])
    for model in ("exact", "polygon"):
        light = LightModel(world, raster, PGPPParams(cell_size="unit", shadow_model=model))
        field = light.field(bud, NO_PLANT, np.random.default_rng(0))
        shaded = {tuple(c) for c in field.cells[field.shaded].tolist()}
        lit = {tuple(c) for c in field.cells[~field.shaded].tolist()}
        assert {(23, 20), (23, 18), (23, 22)} <= lit, model  # in the cavity
        assert {(17, 20), (18, 22), (19, 18)} <= shaded, model  # behind the base
    # The kernel's light is the reference's.
    plant = whole_grid_plant(raster, bud.reshape(1, 2))
    p = PGPPParams(cell_size="unit")
    _, sums, _ = kernel.LightKernel(world, raster, p).fields(bud.reshape(1, 2), plant)
    keys = np.array([(14 << 32) + 20])
    field = LightModel(world, raster, p).field(bud, keys, np.random.default_rng(0))
    np.testing.assert_array_equal(sums[0], field.sums)


@pytest.mark.slow  # the shapely light model
def test_polygon_shadows_differ_from_the_exact_ones_only_at_their_edges() -> None:
    # shapely's polygons (the sweep of a non-convex part's edges) against the exact segment
    # test, on the cells outside every obstacle: the arc's 64 chords alone differ.
    differ = total = 0
    for seed in range(4):
        world = polygon_world(seed)
        raster = Raster(world, 1.0)
        exact_light = LightModel(world, raster, PGPPParams(cell_size="unit"))
        polygon_light = LightModel(
            world, raster, PGPPParams(cell_size="unit", shadow_model="polygon")
        )
        for cell in np.argwhere(~raster.dense())[seed::7]:
            a = exact_light.field(cell, NO_PLANT, np.random.default_rng(0))
            b = polygon_light.field(cell, NO_PLANT, np.random.default_rng(0))
            outside = world.points_free(raster.cell_centers(a.cells))
            differ += int((a.shaded != b.shaded)[outside].sum())
            total += int(outside.sum())
    assert total > 100_000
    assert differ <= total * 2e-4


# The first segments of _random_segments: random floats, never within rounding of a boundary.
RANDOM_SEGMENTS = 1500


def _random_segments(world: World, rng: np.random.Generator) -> np.ndarray:
    """Segments a -> b, (n, 4) float: random, then on the unit grid, then through vertices.

    The last: through pairs of the polygons' vertices (diagonals and edges), extended past
    them or not, and from vertex to vertex.
    """
    x1, y1 = world.bounds[2:]
    ends = rng.uniform((0, 0, 0, 0), (x1, y1, x1, y1), (RANDOM_SEGMENTS, 4))
    short = np.clip(ends[:, :2] + rng.normal(0, 3, (RANDOM_SEGMENTS, 2)), 0, (x1, y1))
    ends[RANDOM_SEGMENTS // 2 :, 2:] = short[RANDOM_SEGMENTS // 2 :]
    grid = rng.integers(0, (int(x1) + 1, int(y1) + 1), (1000, 2)).astype(float)
    pieces = [ends, np.column_stack([grid, np.clip(grid + rng.integers(-6, 7, (1000, 2)), 0,
                                                   (x1, y1))])]  # fmt: skip
    for polygon in (o for o in world.obstacles if o.kind == "polygon"):
        p = polygon.points
        i, j = rng.integers(0, len(p), (2, 150))
        i, j = i[i != j], j[i != j]
        run = rng.uniform(-0.5, 1.5, (2, len(i), 1))
        a = np.clip(p[i] + run[0] * (p[j] - p[i]), 0, (x1, y1))
        b = np.clip(p[i] + run[1] * (p[j] - p[i]), 0, (x1, y1))
        pieces.append(np.column_stack([a, b]))
        pieces.append(np.column_stack([p[i], p[j]]))  # diagonals and edges, vertex to vertex
    segments = np.concatenate(pieces)
    return segments[(segments[:, :2] != segments[:, 2:]).any(axis=1)]


@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_segment_verdict_on_polygons_is_the_exact_tests(seed: int) -> None:
    # Polygons alone, so shapely is exact for every shape: FREE and BLOCKED are
    # exact.polygon_entry's and shapely's verdicts; doubt only within rounding of a boundary.
    world = polygon_world(seed)
    polygons = [o for o in world.obstacles if o.kind == "polygon"]
    world = World(world.bounds, world.start, world.goal, polygons)
    verdict = kernel._jit()["_segment_verdict"]
    light, f, cover = _verdict_inputs(world, 0.5)
    union = shapely.union_all([o.to_shapely() for o in polygons])
    rings = [(o.points[:, 0].tolist(), o.points[:, 1].tolist()) for o in polygons]
    got = {kernel.FREE: 0, kernel.BLOCKED: 0, kernel.IN_DOUBT: 0}
    segments = _random_segments(world, np.random.default_rng(seed))
    lines = shapely.linestrings(segments.reshape(-1, 2, 2))
    meets_shapely = shapely.intersects(lines, union)
    # Within a few margins of a boundary (box_slack of the world: 6e-8 here).
    near = shapely.distance(lines, union.boundary) <= 4 * f[kernel.F_MARGIN]
    for n, ((ax, ay, bx, by), expected, close) in enumerate(
        zip(segments.tolist(), meets_shapely.tolist(), near.tolist(), strict=True)
    ):
        v = verdict(ax, ay, bx, by, light, f, cover)
        got[v] += 1
        if v == kernel.IN_DOUBT:
            assert close, (ax, ay, bx, by)  # doubt only near a boundary
            assert n >= RANDOM_SEGMENTS  # never on random segments
            continue
        a, b = np.array([ax, ay]), np.array([bx, by])
        met = any(exact.polygon_entry(a, b, b - a, xs, ys) is not None for xs, ys in rings)
        assert (v == kernel.BLOCKED) == met, (ax, ay, bx, by)
        if not close:
            assert (v == kernel.BLOCKED) == expected, (ax, ay, bx, by)
    assert min(got[kernel.FREE], got[kernel.BLOCKED]) > 500
    assert got[kernel.IN_DOUBT] > 100  # the segments through vertices and along edges


def test_the_compiled_segment_verdict_near_a_polygon() -> None:
    verdict = kernel._jit()["_segment_verdict"]
    u = u_shape(6, 4, 8, 8, 2)  # x 6..14, y 4..12, cavity x 8..12, y 6..12
    world = World((0, 0, 20, 20), (1, 1), (19, 19), (u,))
    light, f, cover = _verdict_inputs(world, 0.5)
    cases = {
        (1.0, 2.0, 19.0, 2.0): kernel.FREE,  # below the base
        (1.0, 5.0, 19.0, 5.0): kernel.BLOCKED,  # through the base
        (10.0, 8.0, 10.0, 15.0): kernel.FREE,  # out of the cavity, upwards
        (9.0, 9.0, 11.0, 10.0): kernel.FREE,  # wholly in the cavity
        (6.5, 4.5, 7.5, 11.5): kernel.BLOCKED,  # wholly inside an arm
        (1.0, 13.0, 19.0, 13.0): kernel.FREE,  # above the arms
        (1.0, 12.0, 19.0, 12.0): kernel.IN_DOUBT,  # along the arms' tops
        (8.0, 12.0, 8.0, 15.0): kernel.IN_DOUBT,  # from a vertex
        (16.0, 10.0, 12.0, 14.0): kernel.IN_DOUBT,  # through the corner (14, 12) only
        (2.0, 0.0, 16.0, 14.0): kernel.BLOCKED,  # through three vertices and across an arm
        (2.0, 8.0, 6.0, 8.0): kernel.IN_DOUBT,  # up to the left side
    }
    for (ax, ay, bx, by), expected in cases.items():
        assert verdict(ax, ay, bx, by, light, f, cover) == expected, (ax, ay, bx, by)


def test_recorded_shadows_of_a_u_leave_its_cavity_lit() -> None:
    # The outlines a recording draws: the U's shadow seen from (14, 20), not its hull's.
    world = World((0, 0, 50, 40), (14, 20), (40, 20), (U_TO_THE_LIGHT,))
    raster = Raster(world, 1.0)
    params = PGPPParams(cell_size="unit")
    recording = IterationRecorder(
        MemoryRecorder(), raster, LightModel(world, raster, params), params, np.zeros(2)
    )
    strips = recording._shadows(np.array([[14.0, 20.0]]), np.array([0.0]), 10.0)
    assert len(strips) == 1
    shadow = shapely.Polygon(strips[0])
    assert shadow.contains(shapely.Point(17, 20))
    assert not shadow.intersects(shapely.Point(23, 20))
