"""The extra worlds of worlds/more/: a walled-in goal, a narrow gap, rotated obstacles, polygons."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from pgpp_geo.cli import main
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import plan_pgpp
from pgpp_geo.planning.registry import get_planner
from pgpp_geo.planning.result import PlanStatus

MORE = Path(__file__).resolve().parents[1] / "worlds" / "more"


def test_all_load(capsys: pytest.CaptureFixture[str]) -> None:
    files = sorted(str(p) for p in MORE.glob("*.toml"))
    assert len(files) == 4
    assert main(["world", "check", *files]) == 0


def test_the_polygon_world_has_its_trap_on_the_way_and_a_free_path() -> None:
    world = load_world(MORE / "polygons.toml")
    assert {o.kind for o in world.obstacles} == {"polygon"}
    assert not all(o.convex for o in world.obstacles)
    union = world.obstacle_union
    assert union.intersects(shapely.LineString([world.start, world.goal]))
    # The inside of the U, open toward the start, is free: a plant can grow into it.
    assert world.point_free((40.0, 30.0))
    over = np.array([world.start, (28, 46), (52, 46), (86, 47), world.goal], dtype=float)
    assert union.distance(shapely.LineString(over)) > 1


@pytest.mark.slow  # searches all the free space
@pytest.mark.parametrize(
    ("planner", "statuses"),
    [
        ("pgpp", {PlanStatus.NO_LIVE_BUDS, PlanStatus.ITERATION_LIMIT}),
        ("astar", {PlanStatus.NO_PATH}),
        ("astar8", {PlanStatus.NO_PATH}),
        ("optimal", {PlanStatus.NO_PATH}),
    ],
)
def test_walled_in_goal_is_a_status(planner: str, statuses: set[PlanStatus]) -> None:
    result = get_planner(planner)(load_world(MORE / "walled-goal.toml"), seed=0)
    assert result.status in statuses
    assert len(result.path) == 0 and not result.valid


@pytest.mark.parametrize("name", ["narrow-gap", "rotated"])
def test_every_solved_plan_is_valid_and_slide_helps(name: str) -> None:
    world = load_world(MORE / f"{name}.toml")
    solved = {}
    for rule in ("die", "slide"):
        runs = [plan_pgpp(world, seed=s, stuck_rule=rule) for s in range(20)]
        assert all(r.valid for r in runs if r.solved)
        assert all(r.solved or r.status is PlanStatus.NO_LIVE_BUDS for r in runs)
        solved[rule] = sum(r.solved for r in runs)
    # Measured (seeds 0-19): narrow-gap 16 and 16, rotated 9 and 18.
    assert solved["slide"] >= solved["die"]
    assert solved["slide"] >= 14
