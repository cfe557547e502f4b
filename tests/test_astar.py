"""Grid A* (step 4 and 8-connected): paper worlds, grid optimality, failures, recording."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from pgpp_geo.baselines.astar import plan_astar, plan_astar8
from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.shapes import Circle, Rectangle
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
