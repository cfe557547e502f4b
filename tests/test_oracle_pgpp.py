"""PGPP's whole loop held by properties, not by golden numbers of an earlier implementation.

On the paper's maps and a few seeds, with the paper's cell chain as the output
(``path_output="cells"``, no shortcut) and every bud recorded (``MemoryRecorder`` with no
overlay limit, no clusters):

- the path is a parent chain: the start, then cells each a neighbour (8-connected) of the
  one before, every one a cell the plant grew (in ``explored``), the last within the reach
  tolerance of the goal, then the goal;
- every cell on it, and every cell the plant grew, is free in the exact geometry: its
  closed square meets no obstacle (shapely; the circles exact by their centre's distance,
  the rectangles' corners computed here), and so is every step of the chain;
- each growth vector is Eq. 12 of its recorded terms, ``K_n1 G_L + K_n2 G_R + K_n3 G_Last``
  with the parameters' weights; ``|G_L|`` is within ``[0, G_rmax]`` (Eq. 14), ``G_R`` is
  Eq. 15's start-to-goal direction (the paper preset's unit length) in every iteration, and
  a bud's ``G_Last`` is a vector grown in the iteration before (zero for a new bud).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import plan_pgpp, record
from pgpp_geo.pgpp.params import PGPPParams
from pgpp_geo.planning.recorder import MemoryRecorder
from pgpp_geo.planning.result import PlanStatus

PAPER = ["circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination"]


def corners(r: Rectangle) -> np.ndarray:
    t = math.radians(r.angle)
    u, v = np.array([math.cos(t), math.sin(t)]), np.array([-math.sin(t), math.cos(t)])
    w, h = r.size[0] / 2, r.size[1] / 2
    c = np.asarray(r.center, float)
    return np.array([c - w * u - h * v, c + w * u - h * v, c + w * u + h * v, c - w * u + h * v])


def touching(world: World, geoms: np.ndarray) -> np.ndarray:
    """(n,) bool: each geometry meets a closed obstacle (exact circles, shapely polygons)."""
    hit = np.zeros(len(geoms), bool)
    for o in world.obstacles:
        if isinstance(o, Circle):
            hit |= shapely.distance(geoms, Point(o.center)) <= o.radius
        else:
            hit |= shapely.intersects(geoms, Polygon(corners(o)))
    return hit


@pytest.fixture(scope="module", params=[(name, seed) for name in PAPER for seed in (0, 1)],
                ids=lambda p: f"{p[0]}-{p[1]}")  # fmt: skip
def plan(request):
    name, seed = request.param
    world = load_world(f"worlds/paper/{name}.toml")
    params = PGPPParams.preset("paper", cell_size=1.0)
    recorder = MemoryRecorder(overlay_limit=0)
    # Every growing bud drawn: no cluster of nearby buds shares one overlay (the viewer's
    # readability, docs/rerun.md), so each bud's vectors are in the recording.
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(record, "_CLUSTER", 0.0)
        result = plan_pgpp(world, seed=seed, params=params, recorder=recorder)
    return world, params, result, recorder


def test_the_path_is_a_parent_chain_of_grown_cells(plan) -> None:
    world, params, result, _ = plan
    assert result.status is PlanStatus.SOLVED and result.valid
    path, h = result.path, params.cell_size
    np.testing.assert_array_equal(path[0], world.start)
    np.testing.assert_array_equal(path[-1], world.goal)
    origin = np.array(world.bounds[:2])
    grown = {tuple(p) for strip in result.explored for p in np.asarray(strip).reshape(-1, 2)}
    # The goal closes the path; it is not a cell of the chain unless the plant grew it.
    chain = path if tuple(path[-1]) in grown else path[:-1]
    cells = (chain - origin) / h
    np.testing.assert_array_equal(cells, np.round(cells))  # cell centres, exactly
    steps = np.abs(np.diff(cells, axis=0))
    assert (steps.max(axis=1) == 1).all(), "not a chain of neighbours"
    assert math.dist(chain[-1], world.goal) <= params.reach_tolerance(h)
    assert {tuple(p) for p in chain} <= grown, "a cell the plant never grew"
    assert result.extra["plant_cells"] >= len(chain)


def test_every_cell_and_step_of_the_chain_is_free_in_the_exact_geometry(plan) -> None:
    world, params, result, _ = plan
    h = params.cell_size / 2
    # The chain's cells, and every other cell the plant grew into: all free.
    grown = np.vstack([np.asarray(strip).reshape(-1, 2) for strip in result.explored])
    for cells in (result.path[1:-1], np.unique(grown, axis=0)):
        squares = shapely.box(cells[:, 0] - h, cells[:, 1] - h, cells[:, 0] + h, cells[:, 1] + h)
        blocked = touching(world, squares)
        assert not blocked.any(), cells[blocked][:5]
    steps = shapely.linestrings(np.stack([result.path[:-1], result.path[1:]], axis=1))
    assert not touching(world, steps).any()


def test_each_growth_vector_is_eq_12_of_its_recorded_terms(plan) -> None:
    world, params, result, recorder = plan
    s = params.cell_size  # the arrows are drawn in world units; the vectors count cells
    arrows = {
        name: {c.iteration: c.data for c in recorder.of("arrows", f"plant/vectors/{name}")}
        for name in ("light", "gravity", "last", "new")
    }
    iterations = sorted(arrows["new"])
    assert len(iterations) == result.iterations
    direction = np.subtract(world.goal, world.start) / math.dist(world.start, world.goal)
    grown_before: np.ndarray = np.zeros((0, 2))
    buds = 0
    for it in iterations:
        origins = arrows["new"][it][0]
        for name in ("light", "gravity", "last"):
            np.testing.assert_array_equal(arrows[name][it][0], origins)
        g_light = arrows["light"][it][1] / (2 * s)  # drawn at twice G_L (docs/rerun.md)
        g_gravity = arrows["gravity"][it][1] / s
        g_last = arrows["last"][it][1] / s
        g_new = arrows["new"][it][1] / s
        rate = np.hypot(*g_light.T)
        assert ((rate >= 0) & (rate <= params.growth_rate_max + 1e-12)).all()
        np.testing.assert_allclose(g_gravity, np.tile(direction, (len(origins), 1)), atol=1e-12)
        expected = (
            params.light_weight * g_light
            + params.gravity_weight * g_gravity
            + params.last_weight * g_last
        )
        np.testing.assert_allclose(g_new, expected, atol=1e-9)
        # G_Last: zero for a bud new this iteration, else a vector grown the iteration before.
        for last in g_last[np.hypot(*g_last.T) > 0]:
            assert np.isclose(grown_before, last, atol=1e-9).all(axis=1).any(), (it, last)
        grown_before = g_new
        buds += len(origins)
    assert buds > len(iterations)  # the plant branched
