"""Every planner on worlds of polygon obstacles: a path reported solved is free by shapely too.

The judge here is independent of the package's validation: shapely's exact predicates on
the true polygons and rectangles, and the exact distance to a circle's centre. A path may
not touch an obstacle (closed shapes) nor leave the bounds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from pgpp_geo import Circle, Polygon, Rectangle, World
from pgpp_geo.planning.registry import SPECS, get_planner
from pgpp_geo.planning.result import PlanStatus

U_TRAP = Polygon([(40, 20), (70, 20), (70, 70), (62, 70), (62, 28), (48, 28), (48, 70), (40, 70)])
L_WALL = Polygon([(80, 40), (110, 40), (110, 48), (88, 48), (88, 85), (80, 85)])
TRIANGLE = Polygon([(15, 50), (30, 60), (12, 72)])

WORLDS = {
    # The goal sits inside the U's mouth: a path must go round a side and in from the top.
    "u-trap": World((0, 0, 130, 90), (8, 8), (55, 50), (U_TRAP, TRIANGLE), name="u-trap"),
    "mixed": World(
        (0, 0, 130, 90),
        (7, 7),
        (120, 80),
        (U_TRAP, L_WALL, TRIANGLE, Circle((100, 20), 8), Rectangle((25, 25), (10, 6), 30)),
        name="mixed",
    ),
}


def free_by_shapely(world: World, path: np.ndarray) -> bool:
    """Whether ``path`` (n, 2) stays in the bounds and meets no obstacle, by shapely alone."""
    line = shapely.LineString(path) if len(path) > 1 else shapely.Point(path[0])
    if not shapely.box(*world.bounds).covers(line):
        return False
    for o in world.obstacles:
        if isinstance(o, Circle):
            if shapely.distance(line, shapely.Point(o.center)) <= o.radius:
                return False
        elif shapely.intersects(line, o.to_shapely()):
            return False
    return True


def available() -> list[str]:
    """The planners that can run here (an OMPL peer needs OMPL installed)."""
    return [name for name, spec in SPECS.items() if not spec.unavailable()]


@pytest.mark.parametrize("world_name", sorted(WORLDS))
@pytest.mark.parametrize("planner", available())
def test_solved_paths_are_free_by_shapely(planner: str, world_name: str) -> None:
    world = WORLDS[world_name]
    seeds = range(1 if SPECS[planner].deterministic else 3)
    runs = [get_planner(planner)(world, seed=s) for s in seeds]
    for r in runs:
        assert r.status in set(PlanStatus)
        if r.solved:
            assert r.valid
            assert free_by_shapely(world, r.path), (planner, world_name, r.seed)
        else:
            assert not r.valid
    if planner in ("pgpp", "astar", "astar8", "optimal"):
        assert any(r.solved for r in runs), [r.status for r in runs]


def test_the_trap_is_real() -> None:
    """The straight line to the goal crosses the U: a planner that ignored it would fail here."""
    world = WORLDS["u-trap"]
    assert not free_by_shapely(world, np.array([world.start, world.goal]))
    optimal = get_planner("optimal")(world)
    assert optimal.solved
    assert optimal.length > 1.3 * math.dist(world.start, world.goal)
