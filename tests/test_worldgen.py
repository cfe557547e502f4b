"""Tests for pgpp_geo.experiments.worldgen: seeded random worlds with a proved free path."""

from __future__ import annotations

import math
import tracemalloc
from collections import deque
from pathlib import Path

import numpy as np
import pytest
import shapely

from pgpp_geo import Circle, ParameterError, Rectangle, World, load_world, validate_path
from pgpp_geo.experiments.worldgen import (
    SCALE_WORLDS,
    WorldGenerationError,
    free_path_proved,
    free_space_connects,
    proof_cell_size,
    random_polygon_world,
    random_world,
    scale_world,
    write_random_world,
)
from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.shapes import Polygon

WORLDS = Path(__file__).resolve().parent.parent / "worlds"

# A coarser path proof where the test is not about it.
FAST = 250_000


def exact_gap(o: Circle | Rectangle, p: tuple[float, float]) -> float:
    """Distance from ``p`` to the closed shape (0 inside), without worldgen's own formula."""
    if isinstance(o, Circle):
        return max(math.dist(o.center, p) - o.radius, 0.0)
    return shapely.Polygon(o.corners).distance(shapely.Point(p))


def covered_fraction(world: World) -> float:
    box = shapely.box(*world.bounds)
    return shapely.union_all(world.shapes).intersection(box).area / box.area


def raster_path(world: World, cell_size: float) -> np.ndarray:
    """A polyline start -> free cell centres -> goal by BFS on the conservative raster."""
    raster = Raster(world, cell_size, "conservative")
    free = ~raster.dense()
    nx, ny = free.shape
    a, b = (tuple(int(v) for v in c) for c in raster.cell_of(np.array([world.start, world.goal])))
    parent = {a: a}
    queue = deque([a])
    steps = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]
    while queue and b not in parent:
        i, j = queue.popleft()
        for di, dj in steps:
            c = (i + di, j + dj)
            if 0 <= c[0] < nx and 0 <= c[1] < ny and free[c] and c not in parent:
                parent[c] = (i, j)
                queue.append(c)
    assert b in parent, "no raster path"
    cells = [b]
    while cells[-1] != a:
        cells.append(parent[cells[-1]])
    centres = raster.cell_centers(np.array(cells[::-1]))
    return np.vstack([world.start, centres, world.goal])


def test_same_seed_same_world_and_seeds_differ() -> None:
    one = random_world((130, 90), 12, seed=4, proof_cells=FAST)
    assert random_world((0, 0, 130, 90), 12, seed=4, proof_cells=FAST) == one
    assert random_world((130, 90), 12, seed=5, proof_cells=FAST).obstacles != one.obstacles


def test_count_ids_and_kinds() -> None:
    world = random_world((0, 0, 1000, 1000), 100, seed=0, proof_cells=FAST)
    assert len(world.obstacles) == 100
    assert world.obstacle_ids == [f"{o.kind[0]}{k}" for k, o in enumerate(world.obstacles)]
    assert {o.kind for o in world.obstacles} == {"circle", "rectangle"}
    circles = random_world((130, 90), 20, seed=0, kinds=("circle",), proof_cells=FAST)
    assert all(isinstance(o, Circle) for o in circles.obstacles)


def test_endpoints_near_corners_free_with_clearance() -> None:
    world = random_world((-50, 0, 950, 500), 300, seed=2, margin=20, clearance=8, proof_cells=FAST)
    assert world.start == (-30.0, 20.0) and world.goal == (930.0, 480.0)
    assert world.points_free(np.array([world.start, world.goal])).all()
    for p in (world.start, world.goal):
        assert min(exact_gap(o, p) for o in world.obstacles) >= 8 - 1e-9
    default = random_world((130, 90), 10, seed=0)
    assert default.start == (5.0, 5.0) and default.goal == (125.0, 85.0)


def test_proved_path_is_a_true_free_path() -> None:
    world = random_world((130, 90), 300, seed=7, coverage=0.25, proof_cells=60_000)
    assert free_path_proved(world, cell_size=0.5)
    path = raster_path(world, 0.5)
    assert validate_path(world, path).valid


@pytest.mark.slow  # searches all the free space
def test_walled_in_goal_raises_a_clear_error() -> None:
    gx, gy = 125, 85
    wall = (
        Rectangle((gx, gy - 3), (8, 1), id="south"),
        Rectangle((gx, gy + 3), (8, 1), id="north"),
        Rectangle((gx - 3, gy), (1, 8), id="west"),
        Rectangle((gx + 3, gy), (1, 8), id="east"),
    )
    with pytest.raises(WorldGenerationError, match=r"no free path proved .* in 3 attempt"):
        random_world((130, 90), 5, seed=0, fixed_obstacles=wall, max_attempts=3, proof_cells=FAST)
    assert not free_path_proved(load_world(WORLDS / "more" / "walled-goal.toml"))
    assert free_path_proved(load_world(WORLDS / "paper" / "circles-1.toml"))


def test_fixed_obstacle_on_the_start_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError, match=r"start \(5.0, 5.0\) lies in \['block'\]"):
        random_world((130, 90), 5, seed=0, fixed_obstacles=(Circle((5, 5), 2, id="block"),))


@pytest.mark.parametrize("coverage", [0.15, 0.3])
def test_coverage_near_target(coverage: float) -> None:
    world = random_world((1000, 1000), 1000, seed=1, coverage=coverage, proof_cells=FAST)
    assert covered_fraction(world) == pytest.approx(coverage, abs=0.02)


@pytest.mark.slow  # the largest world
def test_largest_world_is_cheap_in_memory() -> None:
    tracemalloc.start()
    world = scale_world("random-10000-n2000", seed=0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert len(world.obstacles) == 2000 and world.bounds == (0, 0, 10000, 10000)
    assert peak < 80e6  # the 4e6-cell proof raster and its labels: about 30 MB


def test_proof_cell_size_caps_the_cells() -> None:
    for bounds in [(130, 90), (0, 0, 10000, 10000), (0, 0, 3, 1000)]:
        size = proof_cell_size(bounds, 100_000)
        nx, ny = Raster(World(bounds if len(bounds) == 4 else (0, 0, *bounds), (0, 0), (0, 0)),
                        size).shape  # fmt: skip
        assert 90_000 <= nx * ny <= 100_000  # whole cells: a thin strip loses a few %


def test_written_world_loads_back_equal(tmp_path: Path) -> None:
    world = write_random_world(tmp_path / "w.toml", (130, 90), 50, seed=3, proof_cells=FAST)
    assert load_world(tmp_path / "w.toml") == world
    assert scale_world("random-130x90-n10", seed=3) == random_world((130, 90), 10, 3)
    assert set(SCALE_WORLDS) >= {"random-130x90-n1000", "random-1000-n100"}


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"coverage": 1.0}, r"coverage: must be in \[0, 1\), got 1.0"),
        ({"kinds": ("triangle",)}, r"kinds: .* got \('triangle',\)"),
        ({"size_spread": 0.5}, r"size_spread: must be a finite number >= 1.0 and <= 1e\+06, "),
        ({"size_spread": 1e308}, r"size_spread: must be .* <= 1e\+06, got 1e\+308"),
        ({"max_attempts": 10**400}, r"max_attempts: must be an int <= 2147483647, got 1000"),
        ({"proof_cells": 10**14}, r"proof_cells: must be an int <= 2147483647"),
        ({"margin": 45}, r"margin: must be < half the shorter side 45, got 45"),
        ({"max_attempts": 0}, r"max_attempts: must be an int >= 1, got 0"),
    ],
)
def test_bad_parameters_name_the_value(options: dict[str, object], message: str) -> None:
    """Also the edges a hostile pass found: a 1e308 spread overflowed with a warning, 10**400
    attempts were spawned up front, 10**14 proof cells overflowed a float conversion."""
    with pytest.raises(ParameterError, match=message):
        random_world((130, 90), 5, 0, **options)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"n_obstacles: must be an int <= 1000000"):
        random_world((130, 90), 10**19, 0)
    with pytest.raises(ParameterError, match="unknown name 'nope'"):
        scale_world("nope")


# -- polygon worlds ----------------------------------------------------------------------------


def polygon_gap(o: object, p: tuple[float, float]) -> float:
    """Shapely's exact distance from ``p`` to the obstacle (circles exact)."""
    if isinstance(o, Circle):
        return max(math.dist(o.center, p) - o.radius, 0.0)
    return o.to_shapely().distance(shapely.Point(p))


def test_polygon_worlds_are_seeded_and_of_every_kind() -> None:
    w = random_polygon_world((130, 90), 40, seed=5)
    assert w == random_polygon_world((130, 90), 40, seed=5)
    assert w != random_polygon_world((130, 90), 40, seed=6)
    assert w.name == "polygons-130x90-n40-s5" and len(w.obstacles) == 40
    assert all(isinstance(o, Polygon) and o.id == f"p{k}" for k, o in enumerate(w.obstacles))
    convex = [o.convex for o in w.obstacles]
    assert any(convex) and not all(convex)
    lattice = [o for o in w.obstacles if len(o.vertices) in (12, 16)
               and all(float(v).is_integer() for p in o.vertices for v in p)]  # fmt: skip
    assert lattice  # L and U shapes on whole units, straight corners among their vertices
    straight = [o for o in lattice if not o.convex and len(o.vertices) > 8]
    assert straight
    mixed = random_polygon_world((130, 90), 30, seed=1, kinds=("circle", "rectangle", "star"))
    assert {o.kind for o in mixed.obstacles} == {"circle", "rectangle", "polygon"}
    assert {o.id[0] for o in mixed.obstacles} == {"c", "r", "p"}


@pytest.mark.parametrize("seed", range(4))
def test_polygon_worlds_keep_clear_of_the_ends_and_have_a_path(seed: int) -> None:
    w = random_polygon_world((60, 40), 15, seed=seed, coverage=0.3)
    clearance = 0.5 * 2.0  # half the default margin (5 % of 40)
    for o in w.obstacles:
        assert polygon_gap(o, w.start) >= clearance and polygon_gap(o, w.goal) >= clearance
    assert free_space_connects(w, 1e-3)
    # The proof is a true free path: the exact optimum around the obstacles finds one.
    from pgpp_geo.baselines.optimum import shortest_path

    assert shortest_path(w)[0] is not None


def test_polygon_coverage_is_near_the_target() -> None:
    w = random_polygon_world((100, 100), 200, seed=2, kinds=("convex", "star"), coverage=0.2)
    assert 0.16 < covered_fraction(w) < 0.22


def test_free_space_connects_sees_walls_and_gaps() -> None:
    block = Polygon([(4, 4), (16, 4), (16, 16), (4, 16)])
    assert free_space_connects(World((0, 0, 20, 20), (1, 1), (19, 19), (block,)), 1e-6)
    ring = (
        Polygon([(4, 4), (16, 4), (16, 5), (4, 5)]),
        Polygon([(15, 4), (16, 4), (16, 16), (15, 16)]),
        Polygon([(4, 15), (16, 15), (16, 16), (4, 16)]),
        Polygon([(4, 4), (5, 4), (5, 16), (4, 16)]),
    )
    inside = World((0, 0, 20, 20), (1, 1), (10, 10), ring)
    assert not free_space_connects(inside, 1e-6)
    opened = (*ring[:3], Polygon([(4, 4), (5, 4), (5, 9.999), (4, 9.999)]),
              Polygon([(4, 10.001), (5, 10.001), (5, 16), (4, 16)]))  # fmt: skip
    world = World((0, 0, 20, 20), (1, 1), (10, 10), opened)
    assert free_space_connects(world, 1e-4) and not free_space_connects(world, 1e-3)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"kinds": ("hexagon",)}, "kinds"),
        ({"kinds": ()}, "kinds"),
        ({"coverage": 1.0}, "coverage"),
        ({"max_attempts": 0}, "max_attempts"),
    ],
)
def test_polygon_world_bad_parameters(options: dict[str, object], message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        random_polygon_world((60, 40), 5, seed=0, **options)


def test_no_polygon_world_path_raises_a_clear_error() -> None:
    with pytest.raises(WorldGenerationError, match="random_polygon_world: no free path"):
        random_polygon_world((60, 40), 200, seed=0, coverage=0.9, max_attempts=2)
