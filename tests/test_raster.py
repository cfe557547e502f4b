"""Tests for geometry.raster: exact occupancy against shapely, grid convention, laziness."""

from __future__ import annotations

import dataclasses
import math
import tracemalloc

import numpy as np
import pytest
import shapely

from pgpp_geo import Circle, ParameterError, Rectangle, World
from pgpp_geo.geometry import raster as raster_module
from pgpp_geo.geometry.raster import Raster, connects


def reference_grid(world: World, cell_size: float, mode: str) -> np.ndarray:
    """Occupancy of every in-grid cell from shapely (rectangles) and exact distances (circles).

    Returns
    -------
    (nx, ny) bool
    """
    xmin, ymin, xmax, ymax = world.bounds
    nx = math.floor((xmax - xmin) / cell_size + 1e-9) + 1
    ny = math.floor((ymax - ymin) / cell_size + 1e-9) + 1
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = (xmin + ii * cell_size).ravel()
    y = (ymin + jj * cell_size).ravel()
    h = cell_size / 2
    boxes = shapely.box(x - h, y - h, x + h, y + h)
    points = shapely.points(x, y)
    blocked = np.zeros(x.shape, dtype=bool)
    for o in world.obstacles:
        if isinstance(o, Circle):
            if mode == "center":
                blocked |= np.hypot(x - o.center[0], y - o.center[1]) <= o.radius
            else:
                blocked |= shapely.distance(boxes, shapely.Point(o.center)) <= o.radius
        else:
            poly = shapely.Polygon(o.corners)
            blocked |= shapely.intersects(poly, points if mode == "center" else boxes)
    return blocked.reshape(nx, ny)


def random_world(rng: np.random.Generator) -> World:
    """A small world with 1-6 circles and rotated rectangles, some leaving the bounds."""
    x0, y0 = rng.uniform(-20, 20, size=2)
    w, h = rng.uniform(4, 18, size=2)
    obstacles = []
    for _ in range(rng.integers(1, 7)):
        center = (rng.uniform(x0 - 2, x0 + w + 2), rng.uniform(y0 - 2, y0 + h + 2))
        if rng.random() < 0.5:
            obstacles.append(Circle(center, rng.uniform(0.05, 4)))
        else:
            angle = 0.0 if rng.random() < 0.2 else rng.uniform(-180, 180)
            obstacles.append(Rectangle(center, tuple(rng.uniform(0.05, 7, size=2)), angle))
    return World((x0, y0, x0 + w, y0 + h), (x0, y0), (x0 + w, y0 + h), tuple(obstacles))


@pytest.mark.parametrize("seed", range(300))
def test_every_cell_matches_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    world = random_world(rng)
    cell_size = float(rng.choice([0.5, 1.0, 2.5]))
    tile_size = int(rng.choice([32, 7, 3]))
    # Half the scenes go through the dict tile store instead of the flat lookup array.
    dense_limit = 0 if seed % 2 else 4_000_000
    for mode in ("center", "conservative"):
        raster = Raster(world, cell_size, mode, tile_size, dense_limit=dense_limit)
        expected = reference_grid(world, cell_size, mode)
        assert raster.shape == expected.shape
        got = raster.dense()
        bad = np.argwhere(got != expected)
        assert len(bad) == 0, f"{mode}: cells {bad[:5].tolist()} differ in {world}"


@pytest.mark.parametrize("dense_limit", [0, 4_000_000])
def test_queries_agree_with_dense(dense_limit: int) -> None:
    rng = np.random.default_rng(7)
    world = random_world(rng)
    grid = Raster(world, 0.5, tile_size=5, dense_limit=dense_limit).dense()
    nx, ny = grid.shape
    raster = Raster(world, 0.5, tile_size=5, dense_limit=dense_limit)
    # Random cells, a quarter of them off the grid, queried before any tile exists.
    cells = np.stack(
        [rng.integers(-3, nx + 3, size=2000), rng.integers(-3, ny + 3, size=2000)], axis=1
    )
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < nx) & (cells[:, 1] >= 0) & (cells[:, 1] < ny)
    assert (~inside).sum() > 50
    expected = np.ones(len(cells), dtype=bool)
    expected[inside] = grid[cells[inside, 0], cells[inside, 1]]
    np.testing.assert_array_equal(raster.in_grid(cells), inside)
    np.testing.assert_array_equal(raster.blocked(cells), expected)
    np.testing.assert_array_equal(raster.blocked(cells), expected)  # again, tiles cached
    # Windows, many overlapping the grid edge or wholly outside it, on a fresh raster.
    raster = Raster(world, 0.5, tile_size=5, dense_limit=dense_limit)
    for _ in range(150):
        i0, j0 = rng.integers(-25, nx + 5), rng.integers(-25, ny + 5)
        i1, j1 = i0 + rng.integers(0, 25), j0 + rng.integers(0, 25)
        window = raster.blocked_window(i0, j0, i1, j1)
        assert window.shape == (i1 - i0 + 1, j1 - j0 + 1)
        ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
        cells = np.stack([ii.ravel(), jj.ravel()], axis=1)
        np.testing.assert_array_equal(window.ravel(), raster.blocked(cells))


def test_circle_tangent_to_cell_edge_and_corner() -> None:
    world = World((0, 0, 20, 20), (0, 0), (20, 20), (Circle((5, 3), 1.5), Circle((2.5, 12.5), 5)))
    cons = Raster(world)
    cent = Raster(world, mode="center")
    # (5, 3) r 1.5 reaches x = 6.5 and y = 4.5 exactly: the left edge of cell (7, 3)'s
    # square and the bottom edge of cell (5, 5)'s.
    cells = np.array([[7, 3], [8, 3], [6, 3], [5, 5], [5, 6], [5, 4]])
    np.testing.assert_array_equal(cons.blocked(cells), [True, False, True, True, False, True])
    np.testing.assert_array_equal(cent.blocked(cells), [False, False, True, False, False, True])
    # (2.5, 12.5) r 5 touches only the corner (6.5, 15.5) of cell (7, 16) (a 3-4-5 triangle).
    cells = np.array([[7, 16], [8, 16], [7, 17]])
    np.testing.assert_array_equal(cons.blocked(cells), [True, False, False])
    np.testing.assert_array_equal(cent.blocked(cells), [False, False, False])
    # A circle through a cell centre blocks it in centre mode (closed disk).
    on_centre = World((0, 0, 10, 10), (0, 0), (10, 10), (Circle((5, 3), 2),))
    assert Raster(on_centre, mode="center").blocked(np.array([[7, 3], [8, 3]])).tolist() == [
        True,
        False,
    ]


def test_rectangle_edge_on_cell_boundary() -> None:
    # x in [3.5, 6.5], y in [3.5, 6.5]: edges exactly on cell boundaries.
    world = World((0, 0, 10, 10), (0, 0), (10, 10), (Rectangle((5, 5), (3, 3)),))
    cons = Raster(world).dense()
    cent = Raster(world, mode="center").dense()
    expected_cons = np.zeros((11, 11), dtype=bool)
    expected_cons[3:8, 3:8] = True
    expected_cent = np.zeros((11, 11), dtype=bool)
    expected_cent[4:7, 4:7] = True
    np.testing.assert_array_equal(cons, expected_cons)
    np.testing.assert_array_equal(cent, expected_cent)
    # x in [3, 7]: edges through cell centres, which the closed rectangle contains.
    world = World((0, 0, 10, 10), (0, 0), (10, 10), (Rectangle((5, 5), (4, 4)),))
    expected_cent = np.zeros((11, 11), dtype=bool)
    expected_cent[3:8, 3:8] = True
    np.testing.assert_array_equal(Raster(world, mode="center").dense(), expected_cent)


def test_tiny_obstacle_inside_one_cell() -> None:
    tiny = (Circle((3.2, 4.1), 0.05), Rectangle((7.3, 2.2), (0.1, 0.05), angle=30))
    world = World((0, 0, 10, 10), (0, 0), (10, 10), tiny)
    cons = Raster(world).dense()
    assert sorted(map(tuple, np.argwhere(cons).tolist())) == [(3, 4), (7, 2)]
    assert not Raster(world, mode="center").dense().any()


def test_bounds_rule() -> None:
    # No obstacles: every in-grid cell is free in both modes, border squares included,
    # and a grid whose extent is not a whole number of cells stops at the last centre inside.
    world = World((0, 0, 10.3, 5), (0, 0), (10, 5))
    for mode in ("center", "conservative"):
        raster = Raster(world, mode=mode)
        assert raster.shape == (11, 6)
        assert not raster.dense().any()
        off = np.array([[-1, 0], [11, 0], [0, 6], [0, -1], [11, 6]])
        assert raster.blocked(off).all()
        assert not raster.in_grid(off).any()
    # 1.0 / 0.1 and 0.3 / 0.1 are not whole in floating point; the slack keeps the last cell.
    assert Raster(World((0, 0, 1, 0.3), (0, 0), (1, 0.3)), 0.1).shape == (11, 4)


def test_paper_grid_convention() -> None:
    world = World((0, 0, 130, 90), (7, 7), (120, 80))
    raster = Raster(world)
    assert raster.shape == (131, 91)
    assert raster.cell_of(np.array([7.0, 7.0])).tolist() == [7, 7]
    assert raster.cell_centers(np.array([7, 7])).tolist() == [7.0, 7.0]
    assert raster.blocked(np.array([7, 7])).tolist() == [False]  # a (2,) cell gives (1,)
    assert raster.blocked(np.zeros((0, 2), dtype=int)).shape == (0,)
    assert raster.cell_of(np.array([[7.49, 6.5], [-0.5, 129.51]])).tolist() == [[7, 7], [0, 130]]
    # Offset origin and finer cells: centres and nearest cells invert each other.
    raster = Raster(World((-3.5, 2.0, 10, 12), (0, 3), (9, 11)), 0.5)
    cells = np.array([[0, 0], [4, 7], [27, 20]])
    np.testing.assert_allclose(raster.cell_centers(cells), [[-3.5, 2.0], [-1.5, 5.5], [10, 12]])
    np.testing.assert_array_equal(raster.cell_of(raster.cell_centers(cells)), cells)


def test_huge_world_stays_lazy() -> None:
    obstacles = (
        Circle((20, 20), 4),
        Rectangle((35, 10), (6, 2), angle=30),
        Circle((5e5, 5e5), 1e4),
        Rectangle((9e5, 1e5), (3e4, 1e3), angle=10),
    )
    tracemalloc.start()
    world = World((0, 0, 1e6, 1e6), (2, 2), (9.9e5, 9.9e5), obstacles)
    raster = Raster(world)
    rng = np.random.default_rng(3)
    cells = rng.integers(0, 40, size=(1000, 2))
    got = raster.blocked(cells)
    window = raster.blocked_window(-5, -5, 15, 15)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert raster.shape == (1_000_001, 1_000_001)
    # Only the tiles the queries fell in: cells 0..39 span tiles 0 and 1 on each axis.
    assert raster.tiles_computed == len(np.unique(cells // 32, axis=0)) == 4
    assert peak < 2_000_000, f"peak traced memory {peak} bytes"
    centres = raster.cell_centers(cells)
    h = 0.5
    # Exact reference for the two obstacles near the start.
    box = shapely.box(centres[:, 0] - h, centres[:, 1] - h, centres[:, 0] + h, centres[:, 1] + h)
    expected = (shapely.distance(box, shapely.Point(20, 20)) <= 4) | shapely.intersects(
        shapely.Polygon(obstacles[1].corners), box
    )
    np.testing.assert_array_equal(got, expected)
    assert window[:5, :].all() and window[:, :5].all()  # off the grid
    assert not window[5:, 5:].any()  # near the origin, clear of every obstacle


def test_invalid_arguments_name_the_value() -> None:
    world = World((0, 0, 10, 10), (0, 0), (10, 10))
    with pytest.raises(ParameterError, match="cell_size"):
        Raster(world, cell_size=0)
    with pytest.raises(ParameterError, match="mode"):
        Raster(world, mode="centre")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="tile_size"):
        Raster(world, tile_size=0)
    raster = Raster(world)
    with pytest.raises(ParameterError, match="integer cell indices"):
        raster.blocked(np.array([[1.0, 2.0]]))
    with pytest.raises(ParameterError, match=r"shape \(n, 2\)"):
        raster.blocked(np.array([[1, 2, 3]]))
    with pytest.raises(ParameterError, match="i1 >= i0"):
        raster.blocked_window(3, 0, 2, 5)
    huge = Raster(World((0, 0, 1e6, 1e6), (0, 0), (1, 1)))
    with pytest.raises(ParameterError, match="dense"):
        huge.dense()
    assert huge.tiles_computed == 0


def test_obstacles_outside_the_bounds_do_not_choose_the_grid() -> None:
    """100,000 small circles beyond the bounds set the median gap: a grid 20 times too
    fine, and 13 s to measure their gaps."""
    from pgpp_geo.geometry.raster import auto_cell_size, obstacle_gaps

    rng = np.random.default_rng(0)
    inside = tuple(Circle((float(x), float(y)), 3.0) for x, y in rng.uniform(10, 990, (40, 2)))
    outside = tuple(
        Circle((float(x), float(y)), 1.0) for x, y in rng.uniform(2000, 3000, (2000, 2))
    )
    edge = (Rectangle((1005.0, 500.0), (20.0, 20.0)),)  # reaches into the bounds: counted
    plain = World((0, 0, 1000, 1000), (1, 1), (999, 999), inside + edge)
    crowded = World((0, 0, 1000, 1000), (1, 1), (999, 999), inside + edge + outside)
    np.testing.assert_array_equal(obstacle_gaps(crowded), obstacle_gaps(plain))
    assert len(obstacle_gaps(plain)) == len(inside) + 1
    assert auto_cell_size(crowded) == auto_cell_size(plain)


def _tile_by_tile(raster: Raster) -> np.ndarray:
    nx, ny = raster.shape
    t = raster.tile_size
    rows = [[raster._compute_tile(a, b) for b in range(-(-ny // t))] for a in range(-(-nx // t))]
    return np.block(rows)[:nx, :ny]


@pytest.mark.slow  # large rasters twice
@pytest.mark.parametrize("budget", [None, 3000])
@pytest.mark.parametrize("mode", ["conservative", "center"])
@pytest.mark.parametrize("seed", range(4))
def test_block_rasterisation_equals_tile_by_tile_bit_for_bit(mode, seed, budget, monkeypatch):
    # The whole-grid path (obstacle by obstacle) must give the tiles' verdicts exactly,
    # obstacles cut by the border, rotated, tiny and huge alike; a small cell budget
    # splits every window into strips of rows.
    if budget is not None:
        monkeypatch.setattr(raster_module, "_BLOCK_CELLS", budget)
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(int(rng.integers(1, 40))):
        centre = tuple(rng.uniform(-30, 160, 2))
        if rng.random() < 0.5:
            obstacles.append(Circle(centre, float(rng.choice([0.05, 3.0, 40.0, 300.0]))))
        else:
            size = tuple(rng.choice([0.05, 4.0, 60.0, 500.0], 2))
            obstacles.append(Rectangle(centre, size, angle=float(rng.uniform(0, 360))))
    world = World((0, 0, 130, 90), (-1e3, 0), (0, 0), tuple(obstacles))
    for cell in (1.0, 0.37):
        raster = Raster(world, cell, mode)
        nx, ny = raster.shape
        reference = _tile_by_tile(raster)
        assert np.array_equal(raster._compute_block(0, 0, nx, ny), reference)
        assert np.array_equal(raster._compute_block(5, 3, nx - 9, ny - 4), reference[5:-4, 3:-1])
        assert np.array_equal(Raster(world, cell, mode).dense(), reference)


def test_connects_search_agrees_with_scipys_labels(monkeypatch):
    # The best-first search and scipy's labels (after the search's budget): the same
    # verdicts, connected pairs and separated ones alike; a budget of 40 cells ends some
    # searches early and hands them over.
    verdicts = {True: 0, False: 0}
    for seed in range(6):
        rng = np.random.default_rng(seed)
        obstacles = tuple(
            Circle(tuple(rng.uniform(0, 60, 2)), float(rng.uniform(0.5, 6))) for _ in range(40)
        )
        raster = Raster(World((0, 0, 60, 40), (-1e3, 0), (0, 0), obstacles), 0.5)
        free = np.argwhere(~raster.dense())
        pairs = raster.cell_centers(free[rng.choice(len(free), size=24)]).reshape(-1, 2, 2)
        got = {}
        for budget in (2**16, 40, 0):
            monkeypatch.setattr(raster_module, "CONNECT_SEARCH_CELLS", budget)
            got[budget] = [connects(raster, tuple(p[0]), tuple(p[1])) for p in pairs]
        small = got[2**16]
        assert small == got[40] == got[0]
        for v in small:
            verdicts[v] += 1
    assert verdicts[True] and verdicts[False]


@pytest.mark.parametrize("seed", range(4))
def test_obstacle_gaps_are_the_nearest_neighbour_query(seed):
    # The pairs-within-reach shortcut gives the multiset of shapely's nearest query: ties
    # repeated, an identical twin skipped (exclusive), touching pairs left out.
    rng = np.random.default_rng(seed)
    obstacles = []
    for k in range(int(rng.integers(2, 120))):
        centre = tuple(rng.uniform(0, 100, 2))
        if rng.random() < 0.5:
            obstacles.append(Circle(centre, float(rng.uniform(0.2, 8)), id=f"c{k}"))
        else:
            size = tuple(rng.uniform(0.2, 12, 2))
            obstacles.append(Rectangle(centre, size, angle=float(rng.uniform(0, 90)), id=f"r{k}"))
    twin = obstacles[0]
    obstacles.append(dataclasses.replace(twin, id="twin"))  # a duplicate shape
    world = World((0, 0, 100, 100), (-1e3, 0), (0, 0), tuple(obstacles))
    shapes = [
        shapely.Point(o.center).buffer(o.radius, quad_segs=4)
        if isinstance(o, Circle)
        else o.to_shapely()
        for o in obstacles
    ]
    _, expected = shapely.STRtree(shapes).query_nearest(
        shapes, exclusive=True, return_distance=True
    )
    expected = expected[expected > 0]
    assert np.array_equal(np.sort(raster_module.obstacle_gaps(world)), np.sort(expected))
