"""The raster over polygon obstacles: every cell against shapely, compiled = numpy, dense = tiles.

Random worlds of convex and non-convex polygons (star-shaped rings from sorted random angles
and radii; axis-aligned L, U and step shapes whose vertices lie on cell lines and cell
centres), circles and rectangles; cell sizes from a tenth of to twice the polygons' size.
A cell may differ from shapely's exact predicate only towards blocked, and only where the
exact answer is a touch within rounding (shapely's distance within the raster's slack).
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from pgpp_geo import Circle, Rectangle, World
from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry import raster_kernel
from pgpp_geo.geometry.exact import box_slack
from pgpp_geo.geometry.raster import Raster, auto_cell_size, connects, obstacle_gaps
from pgpp_geo.geometry.shapes import Polygon

MODES = ("conservative", "center")


def star(rng: np.random.Generator, cx: float, cy: float, size: float, convex: bool) -> Polygon:
    """A ring of sorted random angles about (cx, cy): radii random (or one radius: convex)."""
    while True:
        n = int(rng.integers(3, 14))
        angles = np.sort(rng.uniform(0, 2 * np.pi, n))
        radii = np.full(n, size / 2) if convex else rng.uniform(0.15, 0.5, n) * size
        try:
            return Polygon(
                list(zip(cx + radii * np.cos(angles), cy + radii * np.sin(angles), strict=True))
            )
        except GeometryError:  # two angles too close to tell apart
            continue


# Axis-aligned shapes in half cells (even: a cell centre, odd: a cell line): an L, a U (a
# trap: concave, collinear vertices on its floor), a staircase.
BLOCKY = (
    [(0, 0), (6, 0), (6, 2), (2, 2), (2, 7), (0, 7)],
    [(0, 0), (3, 0), (6, 0), (9, 0), (9, 9), (7, 9), (7, 2), (2, 2), (2, 9), (0, 9)],
    [(0, 0), (5, 0), (5, 1), (4, 1), (4, 3), (2, 3), (2, 5), (0, 5)],
)


def blocky(rng: np.random.Generator, origin: tuple[float, float], cell: float) -> Polygon:
    """One of BLOCKY, scaled, maybe mirrored, placed on the grid's half cells."""
    ring = np.array(BLOCKY[int(rng.integers(len(BLOCKY)))], dtype=float)
    scale = int(rng.integers(1, 4))
    ring *= scale * rng.choice([-1, 1], size=2)
    shift = rng.integers(-4, 50, size=2)
    return Polygon([(origin[0] + (m + shift[0]) * cell / 2, origin[1] + (n + shift[1]) * cell / 2)
                    for m, n in ring])  # fmt: skip


def random_polygon_world(seed: int) -> tuple[World, float]:
    """A world with 2-7 polygons, 0-3 circles and 0-3 rectangles, and a cell size."""
    rng = np.random.default_rng(seed)
    size = float(rng.uniform(2, 8))  # the typical polygon's size
    cell = size * float(rng.choice([0.1, 0.25, 0.5, 1.0, 2.0]))
    if seed % 3 == 0:
        cell = float(rng.choice([0.25, 0.5, 1.0]))  # cell lines on round coordinates
    x0, y0 = (float(v) for v in rng.integers(-20, 20, size=2))
    if seed % 2:
        x0, y0 = x0 + float(rng.uniform(0, 1)), y0 + float(rng.uniform(0, 1))
    w, h = (float(v) + 12 * cell for v in rng.uniform(15, 35, size=2))
    obstacles: list[Circle | Rectangle | Polygon] = []
    for _ in range(int(rng.integers(1, 5))):
        cx, cy = rng.uniform(x0 - 2, x0 + w + 2), rng.uniform(y0 - 2, y0 + h + 2)
        obstacles.append(star(rng, cx, cy, size * float(rng.uniform(0.5, 2)), rng.random() < 0.3))
    for _ in range(int(rng.integers(1, 4))):
        obstacles.append(blocky(rng, (x0, y0), cell))
    for _ in range(int(rng.integers(0, 4))):
        center = (rng.uniform(x0, x0 + w), rng.uniform(y0, y0 + h))
        if rng.random() < 0.5:
            obstacles.append(Circle(center, float(rng.uniform(0.3, size))))
        else:
            dims = tuple(rng.uniform(0.3, size, size=2))
            obstacles.append(Rectangle(center, dims, float(rng.uniform(0, 180))))
    world = World((x0, y0, x0 + w, y0 + h), (x0, y0), (x0 + w, y0 + h), tuple(obstacles))
    return world, cell


def cell_geometry(raster: Raster) -> tuple[np.ndarray, np.ndarray]:
    """Each in-grid cell's test shape for shapely (its closed square, or its centre), (nx ny,)."""
    nx, ny = raster.shape
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    c = raster.cell_centers(np.stack([ii.ravel(), jj.ravel()], axis=1))
    if raster.mode == "center":
        return shapely.points(c), c
    h = raster.cell_size / 2
    return shapely.box(c[:, 0] - h, c[:, 1] - h, c[:, 0] + h, c[:, 1] + h), c


def shapely_check(raster: Raster) -> tuple[int, int, float]:
    """Assert every cell of ``raster`` against shapely.

    Returns the cells blocked, the touches within the slack among them (blocked, shapely's
    predicate false), and the largest distance of such a touch.

    Circles and rectangles must agree exactly; a polygon's cell must be blocked where
    shapely intersects it, and may be blocked besides only within the slack of its square.
    """
    geo, centres = cell_geometry(raster)
    got = raster.dense().ravel()
    exact = np.zeros(len(geo), dtype=bool)  # circles and rectangles
    near = np.zeros(len(geo), dtype=bool)  # within a polygon's slack, not meeting it
    gap = np.full(len(geo), np.inf)  # distance to the nearest polygon
    polys = np.zeros(len(geo), dtype=bool)
    for o in raster.world.obstacles:
        if isinstance(o, Circle):
            exact |= shapely.distance(geo, shapely.Point(o.center)) <= o.radius
        elif isinstance(o, Rectangle):
            exact |= shapely.intersects(geo, shapely.Polygon(o.corners))
        else:
            shape = o.to_shapely()
            meets = shapely.intersects(geo, shape)
            polys |= meets
            slack = box_slack(*raster.world.bounds, *o.bounds)
            distance = shapely.distance(geo, shape)
            near |= ~meets & (distance <= 2 * slack)
            gap = np.minimum(gap, distance)
    want = exact | polys
    freed = np.flatnonzero(want & ~got)
    assert len(freed) == 0, f"cells meeting an obstacle left free: {centres[freed[:5]].tolist()}"
    extra = np.flatnonzero(got & ~want)
    far = extra[~near[extra]]
    assert len(far) == 0, f"cells blocked by no obstacle: {centres[far[:5]].tolist()}"
    return int(got.sum()), len(extra), float(gap[extra].max(initial=0.0))


def test_random_polygon_worlds_match_shapely_cell_for_cell() -> None:
    # By the compiled tiles where they can be built (else numpy's, which the next test holds
    # to them bit for bit).
    raster_kernel.load_filler()
    cells = blocked = touches = 0
    for seed in range(40):
        world, cell = random_polygon_world(seed)
        for mode in MODES:
            raster = Raster(world, cell, mode, tile_size=int(7 + seed % 3 * 12))
            b, t, distance = shapely_check(raster)
            cells += raster.shape[0] * raster.shape[1]
            blocked, touches = blocked + b, touches + t
            # The touches are blocky vertices meant to lie on a cell line and rounded off
            # it by an ulp or two (coordinates below 200 here), not the slack's width.
            assert distance < 1e-13, (seed, mode, distance)
    assert cells > 200_000 and blocked > 15_000 and 0 < touches < 0.01 * blocked


@pytest.mark.parametrize("mode", MODES)
def test_compiled_numpy_dense_and_tiles_agree_bit_for_bit(mode: str, monkeypatch) -> None:
    if not raster_kernel.load_filler():
        pytest.skip("the compiled raster could not be built here (no C compiler?)")
    compiled = raster_kernel.compiled_filler
    for seed in range(40):
        world, cell = random_polygon_world(seed)
        raster = Raster(world, cell, mode)
        got = raster.dense().copy()
        assert raster.numpy_cells == 0
        monkeypatch.setattr(raster_kernel, "compiled_filler", lambda: None)
        plain = Raster(world, cell, mode)
        assert np.array_equal(plain.dense(), got), seed
        assert plain.numpy_cells > 0
        # The dict store, tile by tile in numpy (each tile its own obstacles' tests) ...
        tiles = Raster(world, cell, mode, tile_size=5, dense_limit=0)
        assert np.array_equal(tiles.dense(), got), seed
        # ... and a block cut anywhere, in strips of a few rows.
        monkeypatch.setattr("pgpp_geo.geometry.raster._BLOCK_CELLS", 37)
        nx, ny = raster.shape
        part = Raster(world, cell, mode)._compute_block(1, 2, nx - 2, ny - 3)
        assert np.array_equal(part, got[1:-1, 2:-1]), seed
        monkeypatch.undo()
        monkeypatch.setattr(raster_kernel, "compiled_filler", compiled)
        compiled_tiles = Raster(world, cell, mode, tile_size=5, dense_limit=0)
        assert np.array_equal(compiled_tiles.dense(), got), seed


def test_blocky_shapes_on_cell_lines() -> None:
    # The U of BLOCKY on a unit grid, x and y in [0.5, 5]: its left arm x in [0.5, 1.5] and
    # floor y in [0.5, 1.5] on cell lines, its right arm x in [4, 5] and top y = 5 through
    # cell centres, collinear vertices on the floor.
    ring = [((m + 1) / 2, (n + 1) / 2) for m, n in BLOCKY[1]]
    u = Polygon(ring)
    world = World((0, 0, 8, 8), (0, 0), (8, 8), (u,))
    cons = Raster(world).dense()
    cent = Raster(world, mode="center").dense()
    want_cons = np.zeros((9, 9), dtype=bool)
    want_cons[0:3, 0:6] = want_cons[4:6, 0:6] = want_cons[0:6, 0:3] = True
    want_cent = np.zeros((9, 9), dtype=bool)
    want_cent[1, 1:6] = want_cent[4:6, 1:6] = want_cent[1:6, 1] = True
    np.testing.assert_array_equal(cons, want_cons)
    np.testing.assert_array_equal(cent, want_cent)
    for mode in MODES:
        shapely_check(Raster(world, mode=mode))


def test_square_inside_polygon_and_polygon_inside_square() -> None:
    big = Polygon([(-50, -50), (50, -40), (60, 60), (0, 20), (-40, 55)])  # no vertex near
    tiny = Polygon([(7.1, 7.1), (7.3, 7.15), (7.2, 7.3)])  # inside cell (7, 7)'s square
    sliver = Polygon([(2.0, 8.6), (9.4, 9.1), (2.0, 8.61)])  # thin, crosses rows diagonally
    world = World((0, 0, 10, 10), (0, 0), (10, 10), (big,))
    assert Raster(world).dense().all()  # every square inside: no edge comes near
    world = World((0, 0, 10, 10), (0, 0), (10, 10), (tiny, sliver))
    cons = Raster(world)
    assert cons.blocked(np.array([[7, 7], [6, 7], [7, 8]])).tolist() == [True, False, False]
    assert not Raster(world, mode="center").blocked(np.array([[7, 7]])).any()
    for mode in MODES:
        shapely_check(Raster(world, mode=mode))


def test_obstacle_gaps_measure_polygons_as_themselves() -> None:
    # Two L shapes 0.5 apart, a circle 3 from one of them: the polygons' exact gap, where
    # their bounding boxes overlap (a box's gap would be 0, and the pair left out).
    first = Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 4), (0, 4)])
    second = Polygon([(1.5, 1.5), (4, 1.5), (4, 4), (1.5, 4)])
    far = Circle((10, 0.5), 3.0)  # 3 from the first L's tip at x = 4
    world = World((0, 0, 20, 20), (19, 19), (19.5, 19.5), (first, second, far))
    assert sorted(obstacle_gaps(world).tolist()) == [0.5, 0.5, 3.0]
    assert auto_cell_size(world) == 0.2  # half the median gap 0.5, nice
    assert connects(Raster(world, 0.2), world.start, world.goal)


def test_a_gap_between_polygon_walls_opens_at_the_automatic_size() -> None:
    # Two walls across the world 0.3 apart, with teeth: closed at cell 0.5 (no cell's square
    # fits), open at auto's 0.1 (half the gap, one nice step down).
    low = Polygon([(4.9, 0), (5.1, 0), (5.1, 4.85), (5.0, 4.7), (4.9, 4.85)])
    high = Polygon([(4.9, 10), (4.9, 5.15), (5.0, 5.3), (5.1, 5.15), (5.1, 10)])
    world = World((0, 0, 10, 10), (1, 5), (9, 5), (low, high))
    assert not connects(Raster(world, 0.5), world.start, world.goal)
    assert auto_cell_size(world) == 0.1
    assert connects(Raster(world, 0.1), world.start, world.goal)
    for mode in MODES:
        shapely_check(Raster(world, 0.1, mode))


@pytest.mark.parametrize("compiled", [True, False])
def test_the_slack_blocks_touches_within_rounding_only(compiled: bool, monkeypatch) -> None:
    # A vertex 1e-13 right of cell (0, 5)'s square (x <= 0.5) or cell (2, 5)'s centre, within
    # the slack (1e-9 of the coordinates): blocked, in either path; 1e-6 away: free.
    if not compiled:
        monkeypatch.setattr(raster_kernel, "compiled_filler", lambda: None)
    for d, blocked in ((1e-13, True), (1e-6, False)):
        for mode, tip in (("conservative", 0.5), ("center", 2.0)):
            wedge = Polygon([(tip + d, 5.0), (tip + 3, 4.2), (tip + 3, 5.8)])
            world = World((0, 0, 10, 10), (9, 0), (9, 9), (wedge,))
            raster = Raster(world, mode=mode)
            cell = np.array([[0 if mode == "conservative" else 2, 5]])
            assert raster.blocked(cell).tolist() == [blocked], (d, mode)
            assert shapely_check(raster)[1] == int(blocked)


@pytest.mark.parametrize("mode", MODES)
def test_a_rectangle_as_a_polygon_blocks_the_same_cells(mode: str) -> None:
    # The rectangle's exact test and the polygon's edges on its corners: the same cells but
    # for touches within the polygon's slack, which it blocks besides.
    rng = np.random.default_rng(11)
    extra = 0
    for _ in range(60):
        rect = Rectangle(tuple(rng.uniform(2, 18, 2)), tuple(rng.uniform(0.2, 9, 2)),
                         float(rng.choice([0.0, 90.0, rng.uniform(0, 360)])))  # fmt: skip
        cell = float(rng.choice([0.25, 0.5, 1.0, 1.7]))
        grids = [
            Raster(World((0, 0, 20, 20), (0, 0), (20, 20), (o,)), cell, mode).dense()
            for o in (rect, Polygon(rect.corners.tolist()))
        ]
        assert not (grids[0] & ~grids[1]).any()
        extra += int((grids[1] & ~grids[0]).sum())
    assert extra <= 5
