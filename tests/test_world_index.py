"""The world's point index (BoxGrid) against the brute-force loop over every obstacle."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pgpp_geo import Circle, Rectangle, World
from pgpp_geo.geometry.world import BoxGrid

BOUNDS = (0.0, 0.0, 20.0, 12.0)


def brute_free(world: World, points: np.ndarray) -> np.ndarray:
    """The loop World.points_free was before the index: every obstacle, every point."""
    free = world.in_bounds(points)
    for o in world.obstacles:
        free &= ~o.contains_points(points)
    return free


def boundary_points(world: World) -> np.ndarray:
    """Points on the obstacles' boundaries, where rounding decides: corners, circle poles."""
    pts = [np.zeros((0, 2))]
    for o in world.obstacles:
        if isinstance(o, Rectangle):
            pts.append(o.corners)
            pts.append((o.corners + np.roll(o.corners, -1, axis=0)) / 2)  # edge midpoints
        else:
            (cx, cy), r = o.center, o.radius
            pts.append(np.array([[cx + r, cy], [cx - r, cy], [cx, cy + r], [cx, cy - r]]))
    return np.vstack(pts)


coord = st.floats(-2, 22, allow_nan=False)
circles = st.builds(
    Circle, center=st.tuples(st.floats(-1, 21), st.floats(-1, 13)), radius=st.floats(0.05, 6)
)
rectangles = st.builds(
    Rectangle,
    center=st.tuples(st.floats(-1, 21), st.floats(-1, 13)),
    size=st.tuples(st.floats(0.05, 12), st.floats(0.05, 12)),
    angle=st.one_of(st.sampled_from([0.0, 30.0, 45.0, 90.0, -90.0]), st.floats(-180, 180)),
)
worlds = st.lists(st.one_of(circles, rectangles), max_size=25).map(
    lambda obs: World(BOUNDS, (0.0, 0.0), (20.0, 12.0), tuple(obs))
)


@pytest.mark.slow  # hypothesis, 200 worlds
@settings(max_examples=200, deadline=None)
@given(world=worlds, extra=st.lists(st.tuples(coord, coord), max_size=40), seed=st.integers(0, 99))
def test_indexed_points_agree_with_brute_force(world, extra, seed) -> None:
    rng = np.random.default_rng(seed)
    pts = np.vstack(
        [
            boundary_points(world),
            np.array(extra, dtype=float).reshape(-1, 2),
            rng.uniform((-2, -2), (22, 14), (60, 2)),
        ]
    )
    # A batch and single points: numpy rounds them differently (see world._Membership), and
    # the indexed version must give each answer the loop gives.
    assert np.array_equal(world.points_free(pts), brute_free(world, pts))
    for p in pts:
        single = brute_free(world, p[None])[0]
        assert world.point_free(p) == single
        assert world.points_free(p[None])[0] == single
        expected = [
            oid
            for oid, o in zip(world.obstacle_ids, world.obstacles, strict=True)
            if o.contains_points(p[None])[0]
        ]
        assert world.obstacles_containing(tuple(p)) == expected


def test_points_free_shapes_and_empty_batches() -> None:
    world = World(BOUNDS, (1, 1), (2, 2), (Circle((5, 5), 1),))
    assert world.points_free(np.zeros((0, 2))).shape == (0,)
    assert world.points_free(np.array([[5.0, 6.0], [1.0, 1.0]])).tolist() == [False, True]
    assert not world.point_free((5.0, 6.0))  # closed: on the circle
    assert not world.point_free((float("nan"), 1.0))
    assert not world.point_free((25.0, 1.0))  # out of bounds
    assert World(BOUNDS, (1, 1), (2, 2)).point_free((3.0, 3.0))


def test_obstacles_outside_the_bounds_still_found() -> None:
    """The grid covers the bounds; points and obstacles outside are clamped into the border."""
    far = Rectangle((-50, 5), (10, 10))
    world = World(BOUNDS, (1, 1), (2, 2), (far, Circle((30, 30), 2)))
    assert world.obstacles_containing((-50.0, 5.0)) == ["0"]
    assert world.obstacles_containing((30.0, 31.0)) == ["1"]
    assert world.obstacles_containing((10.0, 5.0)) == []


@settings(max_examples=100, deadline=None)
@given(
    boxes=st.lists(
        st.tuples(st.floats(-5, 25), st.floats(-5, 25), st.floats(0, 30), st.floats(0, 8)),
        min_size=1,
        max_size=40,
    ),
    seed=st.integers(0, 99),
)
def test_box_grid_misses_nothing(boxes, seed) -> None:
    b = np.array([(x, y, x + w, y + h) for x, y, w, h in boxes])
    grid = BoxGrid(b, (0.0, 0.0, 20.0, 20.0))
    rng = np.random.default_rng(seed)
    pts = np.vstack([rng.uniform(-10, 30, (50, 2)), b[:, :2], b[:, 2:]])
    pt, item = grid.point_pairs(pts)
    inside = (
        (pts[:, None, 0] >= b[None, :, 0])
        & (pts[:, None, 0] <= b[None, :, 2])
        & (pts[:, None, 1] >= b[None, :, 1])
        & (pts[:, None, 1] <= b[None, :, 3])
    )
    found = np.zeros_like(inside)
    found[pt, item] = True
    assert not (inside & ~found).any()
    lo = rng.uniform(-10, 30, (30, 2))
    q = np.hstack([lo, lo + rng.uniform(0, 10, (30, 2))])
    qi, item = grid.box_pairs(q)
    meets = (
        (b[None, :, 0] <= q[:, None, 2])
        & (b[None, :, 2] >= q[:, None, 0])
        & (b[None, :, 1] <= q[:, None, 3])
        & (b[None, :, 3] >= q[:, None, 1])
    )
    got = np.zeros_like(meets)
    got[qi, item] = True
    assert np.array_equal(got, meets)  # box_pairs filters to the boxes that meet
    assert len(set(zip(qi.tolist(), item.tolist(), strict=True))) == len(qi)  # no repeats


def test_box_grid_stays_small_with_a_wall_across_the_world() -> None:
    """Many tiny items and a few huge ones: the cells grow instead of the entries."""
    rng = np.random.default_rng(0)
    small = np.hstack([lo := rng.uniform(0, 1000, (500, 2)), lo + 1])
    walls = np.array([[0, 500, 1000, 501]] * 50, dtype=float)
    grid = BoxGrid(np.vstack([small, walls]), (0.0, 0.0, 1000.0, 1000.0))
    assert len(grid.items) <= 16 * 550 + 64
    assert grid.nx * grid.ny <= 2 * 4 * 550  # about CELLS_PER_ITEM per item, rounded up
