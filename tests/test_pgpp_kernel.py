"""The compiled PGPP kernel against its references: the light, the division, the vectors, plans."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import PGPPParams, kernel, plan_pgpp
from pgpp_geo.pgpp.growth import (
    DIVISION_DEAD,
    DIVISION_DONE,
    DIVISION_REACHED,
    auxin_concentration,
    divide,
    growth_rate,
    growth_vector,
)
from pgpp_geo.pgpp.light import LightModel, sector_mid_angles
from pgpp_geo.pgpp.plant import Plant

PAPER = ("circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination")


def random_world(rng: np.random.Generator, n: int = 8, size: float = 60.0) -> World:
    obstacles = []
    for k in range(n):
        c = tuple(rng.uniform(5, size - 5, 2))
        if k % 2:
            obstacles.append(Circle(c, rng.uniform(1, 6)))
        else:
            obstacles.append(Rectangle(c, tuple(rng.uniform(1, 10, 2)), rng.uniform(0, 180)))
    return World((0, 0, size, size * 0.75), (1, 1), tuple(rng.uniform(5, size * 0.7, 2)), obstacles)


def whole_grid_plant(raster: Raster, plant_cells: np.ndarray) -> Plant:
    """A plant whose window is the whole grid, with ``plant_cells`` (k, 2) marked as plant."""
    plant = Plant(tuple(plant_cells[0]), raster, (0, 0, raster.shape[0] - 1, raster.shape[1] - 1))
    rows = plant_cells - plant.window0
    plant.index[rows[:, 0], rows[:, 1]] = np.arange(len(plant_cells))
    return plant


@pytest.mark.slow  # the reference light model
@pytest.mark.parametrize("weighting", ["area", "count"])
@pytest.mark.parametrize("seed", range(6))
def test_compiled_light_equals_the_numpy_reference(seed: int, weighting: str) -> None:
    # Every free cell of a random world as a bud, some cells of a plant in the way: the
    # compiled sums are the reference's to the last bit (same cells, same order).
    rng = np.random.default_rng(seed)
    world = random_world(rng)
    p = PGPPParams(cell_size="unit", sector_weighting=weighting)
    raster = Raster(world, 1.0)
    free = np.argwhere(~raster.dense())
    plant_cells = free[rng.choice(len(free), 40, replace=False)]
    plant = whole_grid_plant(raster, plant_cells)
    alpha, sums, best = kernel.LightKernel(world, raster, p).fields(free, plant)
    reference = LightModel(world, raster, p)
    keys = np.sort((plant_cells[:, 0] << 32) + plant_cells[:, 1])
    for k in range(0, len(free), 5):
        field = reference.field(free[k], keys, np.random.default_rng(0))
        np.testing.assert_array_equal(sums[k], field.sums)
        assert alpha[k] == field.alpha
        if best[k] >= 0:
            assert best[k] == field.best
        else:  # an exact tie, left to the generator: both ends of it are the nearest
            top = np.flatnonzero(field.sums >= field.sums.max() - 1e-12)
            assert field.best in top and len(top) > 1


@pytest.mark.slow  # the reference light model
@pytest.mark.parametrize("offset", [0.0, 1e5])
def test_compiled_light_equals_the_reference_in_clutter_far_from_the_origin(offset: float) -> None:
    # Many small circles and rotated rectangles, also far from the origin: the kernel's
    # rejections before the exact shadow tests (padded bounding disks) change no sum.
    rng = np.random.default_rng(11)
    obstacles: list[Circle | Rectangle] = []
    for k in range(120):
        c = (offset + rng.uniform(0, 60), offset + rng.uniform(0, 45))
        if k % 2:
            obstacles.append(Circle(c, rng.uniform(0.2, 1.5)))
        else:
            obstacles.append(Rectangle(c, tuple(rng.uniform(0.2, 3, 2)), rng.uniform(0, 180)))
    goal = (offset + rng.uniform(5, 55), offset + rng.uniform(5, 40))
    world = World((offset, offset, offset + 60, offset + 45), (offset, offset), goal, obstacles)
    p = PGPPParams(cell_size=0.5)
    raster = Raster(world, 0.5)
    free = np.argwhere(~raster.dense())
    plant = whole_grid_plant(raster, free[rng.choice(len(free), 40, replace=False)])
    alpha, sums, _ = kernel.LightKernel(world, raster, p).fields(free, plant)
    reference = LightModel(world, raster, p)
    rows = plant.index >= 0
    cells = np.argwhere(rows) + plant.window0
    keys = np.sort((cells[:, 0] << 32) + cells[:, 1])
    for k in range(0, len(free), 7):
        field = reference.field(free[k], keys, np.random.default_rng(0))
        np.testing.assert_array_equal(sums[k], field.sums)
        assert alpha[k] == field.alpha


@pytest.mark.slow  # the reference light model
def test_exact_shadows_differ_from_polygons_only_at_their_edges() -> None:
    # The exact disk and circle against shapely's 64-segment arc and 256-gon: over every
    # free cell of circles-1 as a bud, few shaded cells differ (46 of 1.38e6 measured).
    world = load_world("worlds/paper/circles-1.toml")
    raster = Raster(world, 1.0)
    exact = LightModel(world, raster, PGPPParams(cell_size="unit"))
    polygon = LightModel(world, raster, PGPPParams(cell_size="unit", shadow_model="polygon"))
    no_plant = np.empty(0, np.int64)
    differ = total = 0
    for cell in np.argwhere(~raster.dense())[::9]:
        a = exact.field(cell, no_plant, np.random.default_rng(0))
        b = polygon.field(cell, no_plant, np.random.default_rng(0))
        differ += int((a.shaded != b.shaded).sum())
        total += len(a.shaded)
    assert total > 100_000
    assert differ <= total * 1e-4


def reference_division(occupied, plant_cells, start, end, vector, reach, slide, diagonal):
    """growth.divide on the same grid (the readable reference); the bud's cell is the plant's."""
    plant = {tuple(c) for c in plant_cells} | {start}
    nx, ny = occupied.shape

    def obstacle(i, j):
        return not (0 <= i < nx and 0 <= j < ny) or bool(occupied[i, j])

    def free(i, j):
        return (i, j) not in plant and not obstacle(i, j)

    def diagonal_ok(i, j, di, dj):
        return not diagonal or not (obstacle(i + di, j) or obstacle(i, j + dj))

    return divide(start, end, vector, free, diagonal_ok, lambda i, j: (i, j) in reach, slide)


@pytest.mark.slow  # the reference division, 64 cases
@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    slide=st.booleans(),
    diagonal=st.booleans(),
    vector=st.tuples(st.floats(-7, 7), st.floats(-7, 7)),
)
def test_compiled_division_equals_the_reference(seed, slide, diagonal, vector) -> None:
    # Random obstacle and plant cells on a 24 x 24 grid, a bud in the middle: the compiled
    # Fig. 5 division takes the same cells, to the same outcome, as growth.divide.
    rng = np.random.default_rng(seed)
    occupied = rng.random((24, 24)) < 0.25
    start = (12, 12)
    occupied[start] = False
    plant_cells = np.argwhere(rng.random((24, 24)) < 0.1)
    plant_cells = plant_cells[~occupied[plant_cells[:, 0], plant_cells[:, 1]]]
    plant_cells = plant_cells[(plant_cells != start).any(axis=1)]
    v = np.array(vector)
    end = tuple(int(e) for e in np.floor(np.array(start) + v + 0.5))
    reach_cells = np.argwhere(rng.random((24, 24)) < 0.05)
    reach = {tuple(c) for c in reach_cells}
    cells, outcome = reference_division(
        occupied, plant_cells, start, end, v, reach, slide, diagonal
    )
    # The same grid as a kernel window (with its ring of blocked cells around it).
    world = World((0, 0, 23, 23), start, (0, 0))
    window = np.ones((26, 26), dtype=np.int8)
    window[1:-1, 1:-1] = occupied
    index = np.full((26, 26), -1, dtype=np.int64)
    index[plant_cells[:, 0] + 1, plant_cells[:, 1] + 1] = np.arange(1, len(plant_cells) + 1)
    index[start[0] + 1, start[1] + 1] = 0
    cap = len(plant_cells) + 40
    state = (
        np.array([start], dtype=np.int64), np.ones(1, np.int64), np.ones(1, bool),
        np.full(1, -1, np.int64), np.zeros(1, np.int64), np.zeros((1, 2)),
        np.full(1, -1, np.int64), np.zeros((cap, 2), np.int64), np.zeros(cap, np.int64),
        np.zeros(cap, np.int64), np.zeros(cap, bool), window, index,
        np.array([-1, -1], dtype=np.int64),
        np.array([len(plant_cells) + 1, 1, 0, 0, 0, 0], dtype=np.int64),
        reach_cells.astype(np.int64),
    )  # fmt: skip
    # Every cell within one diagonal reaches when it is a reach cell (tolerance 1e9).
    f = kernel.fparams_for(PGPPParams(), world, 1.0, np.zeros(2), 1e9)
    i = np.zeros(kernel.I_COUNT, dtype=np.int64)
    i[kernel.I_SLIDE], i[kernel.I_DIAGONAL] = slide, diagonal
    candidates = np.empty((11, 2), np.int64)
    got, grown = kernel._divide(0, end[0], end[1], v[0], v[1], state, f, i, candidates)
    expected = {
        DIVISION_DONE: kernel.DONE,
        DIVISION_DEAD: kernel.DEAD,
        DIVISION_REACHED: kernel.REACHED,
    }
    assert got == expected[outcome]
    first = len(plant_cells) + 1
    assert state[7][first : first + grown].tolist() == [list(c) for c in cells]


def test_compiled_growth_vectors_follow_the_reference_equations() -> None:
    # One iteration on circles-1 recorded in the kernel's scratch: auxin (Eq. 13), rate
    # (Eq. 14) and the growth vector (Eq. 12) equal growth.py's functions on its inputs.
    world = load_world("worlds/paper/circles-1.toml")
    p = PGPPParams(cell_size="unit")
    raster = Raster(world, 1.0)
    seed = tuple(raster.cell_of(np.array(world.start)))
    plant = Plant(seed, raster, (0, 0, raster.shape[0] - 1, raster.shape[1] - 1))
    # Three buds of different ages and last vectors, as if grown for a while.
    for b, (cell, age, last) in enumerate(
        [((20, 20), 9, (1.0, 2.0)), ((40, 10), 3, (0.0, -1.0)), ((60, 70), 14, (2.5, 0.5))]
    ):
        plant._bud_cell[b], plant._bud_age[b], plant._bud_last[b] = cell, age, last
        plant.index[cell[0] - plant.window0[0], cell[1] - plant.window0[1]] = b
    plant.counts[kernel.C_BUDS] = 3
    gravity = np.array([0.6, 0.8])
    scratch = (
        *[np.zeros(8, np.int64) for _ in range(3)], np.zeros((8, 12)), np.zeros(8),
        np.zeros(8, np.int64), np.zeros(8, np.int64), np.zeros(8), np.zeros(8),
        np.zeros((8, 2)), np.zeros(8, np.int64), np.zeros(8, np.int64),
        np.zeros((8, 2), np.int64), np.zeros((8, 2)),
    )  # fmt: skip
    reach = np.empty((0, 2), np.int64)
    f = kernel.fparams_for(p, world, 1.0, gravity, p.reach_tolerance(1.0))
    i = np.array([8, 5, 0, 0, 9, *raster.shape, 0, 0, 0], dtype=np.int64)
    light = kernel.LightKernel(world, raster, p).light_inputs(plant)
    code, _ = kernel.grow(
        plant.kernel_state(reach), light, f, i, np.random.default_rng(3), 1, False, scratch,
        np.zeros(kernel.NEED_COUNT, np.int64), np.empty((0, 2)),
    )  # fmt: skip
    assert code == kernel.BUDGET
    g = int(plant.counts[kernel.C_GROWING])
    growing, rows, sums, alpha = scratch[1][:g], scratch[2][:g], scratch[3], scratch[4]
    sectors, auxin, rate = scratch[6][:g], scratch[7][:g], scratch[8][:g]
    vectors, last = scratch[9][:g], scratch[13][:g]
    assert g >= 3
    # The ages Eq. 13 saw: a new bud and the bud it branched from restart at 1 (Sect. 3.2).
    branched = set(plant.bud_parent[growing[growing >= 3]].tolist())
    before = {0: 9.0, 1: 3.0, 2: 14.0}
    ages = np.array([1.0 if b >= 3 or b in branched else before[b] for b in growing])
    li = sums[rows, sectors]
    np.testing.assert_array_equal(auxin, auxin_concentration(li, ages, ages.max(), p))
    np.testing.assert_array_equal(rate, growth_rate(auxin, p))
    angles = alpha[rows] + sector_mid_angles()[sectors]
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    expected = growth_vector(directions, rate, gravity, last, p)
    np.testing.assert_allclose(vectors, expected, atol=1e-15)


# The previous, per-bud implementation (shapely polygon shadows, Python division) on the
# paper maps, Table 1 parameters: (iterations, buds, divisions, length) for seeds 0-2.
PREVIOUS = {
    "circles-1": [
        (28, 8, 220, 126.489011409), (27, 7, 187, 124.975265991), (27, 10, 272, 126.546429208),
    ],
    "circles-2": [
        (25, 15, 398, 115.038914076), (25, 8, 240, 108.803011533), (23, 6, 206, 108.034420539),
    ],
    "rectangles-1": [
        (24, 8, 296, 114.212104167), (25, 5, 166, 111.816786145), (22, 8, 212, 113.692620663),
    ],
    "rectangles-2": [
        (29, 15, 368, 126.897680254), (29, 12, 359, 127.299993919), (26, 19, 457, 126.006441314),
    ],
    "combination": [
        (26, 7, 227, 122.960092895), (29, 14, 408, 124.160134331), (27, 10, 273, 122.236496213),
    ],
}  # fmt: skip


@pytest.mark.parametrize("name", PAPER)
def test_compiled_planner_reproduces_the_previous_implementation(name: str) -> None:
    # With the previous default's polygon shadows the compiled plan is the same plan.
    world = load_world(f"worlds/paper/{name}.toml")
    for seed, (iterations, buds, divisions, length) in enumerate(PREVIOUS[name]):
        r = plan_pgpp(world, seed=seed, shadow_model="polygon", cell_size="unit", shortcut=False)
        assert (r.iterations, r.buds, r.cell_divisions) == (iterations, buds, divisions)
        assert math.isclose(r.length, length, abs_tol=1e-8)
