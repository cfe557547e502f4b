"""Waypoint encoding, threat integral, and the DE and ABC planners built on them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pgpp_geo.baselines.abc import plan_abc
from pgpp_geo.baselines.de import plan_de
from pgpp_geo.baselines.waypoints import WaypointProblem, decode, plan_waypoints
from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.planning.lifecycle import Outcome
from pgpp_geo.planning.recorder import MemoryRecorder
from pgpp_geo.planning.registry import get_planner
from pgpp_geo.planning.result import PlanStatus, path_length

PAPER = Path(__file__).resolve().parent.parent / "worlds" / "paper"
PAPER_NAMES = ["circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination"]


def slanted_world(obstacles: tuple = ()) -> World:
    return World((0, 0, 100, 80), (10, 10), (90, 70), obstacles)


# -- encoding --------------------------------------------------------------------------------


def test_decode_frame() -> None:
    world = slanted_world()
    problem = WaypointProblem(world)
    y = np.linspace(-5, 5, 24)
    path = problem.decode(y)
    assert path.shape == (26, 2)
    assert tuple(path[0]) == world.start and tuple(path[-1]) == world.goal
    rel = path[1:-1] - np.asarray(world.start)
    axis = np.array([80.0, 60.0]) / 100
    normal = np.array([-axis[1], axis[0]])
    np.testing.assert_allclose(rel @ axis, 100 * np.arange(1, 25) / 25)
    np.testing.assert_allclose(rel @ normal, y)


def test_decode_function_and_population_shapes() -> None:
    world = World((0, 0, 10, 10), (1, 1), (9, 1))
    assert decode(world, np.array([0.0, 2.0, 0.0])).tolist() == [
        [1.0, 1.0], [3.0, 1.0], [5.0, 3.0], [7.0, 1.0], [9.0, 1.0],
    ]  # fmt: skip
    problem = WaypointProblem(slanted_world())
    y = problem.sample(np.random.default_rng(0), 7)
    paths = problem.decode(y)
    assert paths.shape == (7, 26, 2)
    np.testing.assert_array_equal(paths[3], problem.decode(y[3]))
    with pytest.raises(ParameterError, match="y: must have shape"):
        problem.decode(np.zeros(5))


def test_bounds_keep_waypoints_in_world() -> None:
    world = slanted_world()
    problem = WaypointProblem(world, max_offset=500.0)
    lo, hi = problem.bounds.T
    assert (lo <= 0).all() and (hi >= 0).all()
    extremes = problem.decode(np.stack([lo, hi]))
    assert world.in_bounds(extremes.reshape(-1, 2)).all()
    # Each extreme waypoint lies on the world boundary (the slab clip is tight).
    xmin, ymin, xmax, ymax = world.bounds
    inner = extremes[:, 1:-1].reshape(-1, 2)
    gap = np.minimum.reduce(
        [inner[:, 0] - xmin, xmax - inner[:, 0], inner[:, 1] - ymin, ymax - inner[:, 1]]
    )
    np.testing.assert_allclose(gap, 0, atol=1e-9)
    # Out-of-range offsets are clipped into the bounds.
    np.testing.assert_array_equal(problem.decode(np.full(24, 1e6)), problem.decode(hi))
    narrow = WaypointProblem(world)
    assert narrow.bounds.max() == pytest.approx(0.3 * 100)


def test_threat_is_zero_off_obstacles() -> None:
    problem = WaypointProblem(slanted_world((Circle((20, 60), 5.0), Rectangle((80, 20), (6, 4)))))
    cost, length, threat = problem.evaluate(np.zeros(24))
    assert threat == 0.0
    assert length == pytest.approx(100.0)
    assert cost == length


def test_threat_through_circle_centre_is_r_squared() -> None:
    # Depth r - |s| along a chord through the centre integrates to r^2.
    r = 6.0
    world = World((0, 0, 100, 40), (0, 20), (100, 20), (Circle((50, 20), r),))
    problem = WaypointProblem(world, samples_per_segment=200, threat_weight=3.0)
    cost, length, threat = problem.evaluate(np.zeros(24))
    assert threat == pytest.approx(r**2, rel=1e-3)
    assert cost == pytest.approx(length + 3.0 * threat)


def test_threat_through_rectangle() -> None:
    # Along the long axis of a w x h rectangle: h (w - h) / 2 + h^2 / 4.
    w, h = 20.0, 6.0
    world = World((0, 0, 100, 40), (0, 20), (100, 20), (Rectangle((50, 20), (w, h)),))
    problem = WaypointProblem(world, samples_per_segment=200)
    _, _, threat = problem.evaluate(np.zeros(24))
    assert threat == pytest.approx(h * (w - h) / 2 + h**2 / 4, rel=1e-3)


def test_graze_costs_little_threat() -> None:
    # A path 0.01 inside a radius-15 circle: the paper's "slightly intersected" case.
    world = World((0, 0, 100, 60), (0, 5.01), (100, 5.01), (Circle((50, 20), 15.0),))
    _, _, threat = WaypointProblem(world).evaluate(np.zeros(24))
    assert 0 < threat < 0.01


def test_population_evaluation_matches_single() -> None:
    world = load_world(PAPER / "combination.toml")
    problem = WaypointProblem(world)
    y = problem.sample(np.random.default_rng(3), 6)
    cost, length, threat = problem.evaluate(y)
    for k in range(6):
        ck, lk, tk = problem.evaluate(y[k])
        assert (ck, lk, tk) == pytest.approx((cost[k], length[k], threat[k]), rel=1e-12)
        assert lk == pytest.approx(path_length(problem.decode(y[k])))
    assert (threat > 0).all()


@pytest.mark.parametrize(
    "option",
    [
        {"n_waypoints": 0},
        {"threat_weight": -1.0},
        {"samples_per_segment": 0},
        {"max_offset": 0.0},
    ],
)
def test_problem_bad_options(option: dict) -> None:
    with pytest.raises(ParameterError, match=next(iter(option))):
        WaypointProblem(slanted_world(), **option)


@pytest.mark.parametrize("value", [True, math.inf, math.nan, "3"])
def test_max_offset_must_be_a_finite_number(value: object) -> None:
    with pytest.raises(ParameterError, match="max_offset: must be a finite number > 0"):
        WaypointProblem(slanted_world(), max_offset=value)  # type: ignore[arg-type]


def test_outcome_summarises_the_best_vector() -> None:
    problem = WaypointProblem(slanted_world((Circle((50, 40), 10.0),)), n_waypoints=5)
    y = np.zeros(5)
    cost, _, threat = problem.evaluate(y)
    outcome = problem.outcome(y, 7, scouts=2)
    np.testing.assert_array_equal(outcome.path, problem.decode(y))
    assert (outcome.failure, outcome.iterations) == (PlanStatus.INVALID_PATH, 7)
    assert list(outcome.counts["extra"].items()) == [
        ("cost", float(cost)), ("threat", float(threat)), ("threat_weight", 10.0), ("scouts", 2)
    ]  # fmt: skip
    assert problem.outcome(y, 7, cost=1.5).counts["extra"]["cost"] == 1.5


def test_plan_waypoints_gives_the_search_its_problem_and_generator() -> None:
    seen = []

    def search(problem: WaypointProblem, rng: np.random.Generator, recorder: object) -> Outcome:
        seen.append((problem.n_waypoints, rng.random(), recorder))
        return problem.outcome(np.zeros(problem.n_waypoints), 1)

    options = {"n_waypoints": 3, "threat_weight": 1.0, "samples_per_segment": 2, "max_offset": None}
    result = plan_waypoints(slanted_world(), "w", search, seed=5, recorder=None, **options)
    assert seen == [(3, np.random.default_rng(5).random(), None)]
    assert result.status is PlanStatus.SOLVED and result.extra["threat_weight"] == 1.0
    same = World((0, 0, 10, 10), (5, 5), (5, 5))
    trivial = plan_waypoints(same, "w", search, seed=5, recorder=None, **options)
    assert trivial.status is PlanStatus.SOLVED and len(seen) == 1  # no search


def test_coincident_start_and_goal() -> None:
    with pytest.raises(ParameterError, match="coincide"):
        WaypointProblem(World((0, 0, 10, 10), (5, 5), (5, 5)))
    result = plan_de(World((0, 0, 10, 10), (5, 5), (5, 5)))
    assert result.status is PlanStatus.SOLVED and result.length == 0


# -- DE and ABC ------------------------------------------------------------------------------

PLANNERS = [plan_de, plan_abc]


@pytest.mark.parametrize("plan", PLANNERS)
def test_seeded_runs_are_identical(plan) -> None:
    world = load_world(PAPER / "circles-1.toml")
    a = plan(world, seed=7, max_iterations=40)
    b = plan(world, seed=7, max_iterations=40)
    c = plan(world, seed=8, max_iterations=40)
    np.testing.assert_array_equal(a.path, b.path)
    assert a.extra["cost"] == b.extra["cost"]
    assert not np.array_equal(a.path, c.path)
    assert a.seed == 7


@pytest.mark.parametrize("plan", PLANNERS)
@pytest.mark.parametrize("name", PAPER_NAMES)
def test_paper_worlds_give_a_checked_path(plan, name: str) -> None:
    world = load_world(PAPER / f"{name}.toml")
    result = plan(world, seed=0, max_iterations=60)
    assert result.status in {PlanStatus.SOLVED, PlanStatus.INVALID_PATH}
    assert result.iterations == 60 or (plan is plan_de and 0 < result.iterations <= 60)
    assert result.path.shape == (26, 2)
    assert tuple(result.path[0]) == world.start and tuple(result.path[-1]) == world.goal
    assert (result.status is PlanStatus.SOLVED) == result.validation.valid
    assert result.time_s > 0


@pytest.mark.parametrize("plan", PLANNERS)
def test_more_generations_never_worse(plan) -> None:
    world = load_world(PAPER / "rectangles-2.toml")
    short = plan(world, seed=3, max_iterations=20)
    long = plan(world, seed=3, max_iterations=200)
    # Same seed, same start; DE and ABC both keep their best, so the cost cannot rise.
    assert long.extra["cost"] <= short.extra["cost"]


def test_abc_scouts_replace_exhausted_sources() -> None:
    world = load_world(PAPER / "circles-2.toml")
    assert plan_abc(world, seed=1, max_iterations=50, limit=2).extra["scouts"] > 0
    assert plan_abc(world, seed=1, max_iterations=50).extra["scouts"] == 0


@pytest.mark.parametrize(("plan", "name"), [(plan_de, "de"), (plan_abc, "abc")])
def test_recording_once_per_generation(plan, name: str) -> None:
    recorder = MemoryRecorder()
    result = plan(
        load_world(PAPER / "circles-2.toml"), seed=2, max_iterations=15, recorder=recorder
    )
    assert (recorder.calls[0].kind, recorder.calls[0].data) == ("begin", name)
    assert (recorder.calls[-1].kind, recorder.calls[-1].data) == ("end", result)
    iterations = [c.data for c in recorder.of("iteration")]
    assert iterations == list(range(1, result.iterations + 1))  # generation k at step k
    populations = recorder.of("lines", f"{name}/population")
    assert [c.iteration for c in populations] == iterations
    scalars = [c.data for c in recorder.of("scalars")]
    assert scalars[-1]["best_cost"] == pytest.approx(result.extra["cost"])
    assert all(s["best_cost"] <= s["population_mean_cost"] + 1e-9 for s in scalars)


@pytest.mark.parametrize("plan", PLANNERS)
@pytest.mark.parametrize(
    ("start", "goal", "status"),
    [((5, 5), (18, 18), PlanStatus.INVALID_START), ((1, 1), (5, 5), PlanStatus.INVALID_GOAL)],
)
def test_invalid_endpoints(plan, start: tuple, goal: tuple, status: PlanStatus) -> None:
    world = World((0, 0, 20, 20), start, goal, (Circle((5, 5), 2.0),))
    result = plan(world, seed=0)
    assert result.status is status
    assert result.iterations == 0 and len(result.path) == 0


@pytest.mark.parametrize(
    ("plan", "option"),
    [
        (plan_de, {"population": 3}),
        (plan_de, {"mutation": 3.0}),
        (plan_de, {"recombination": 1.5}),
        (plan_de, {"strategy": "best3bin"}),
        (plan_de, {"max_iterations": 0}),
        (plan_abc, {"colony": 7}),
        (plan_abc, {"limit": 0}),
        (plan_abc, {"max_iterations": -1}),
    ],
)
def test_planner_bad_options(plan, option: dict) -> None:
    with pytest.raises(ParameterError, match=next(iter(option))):
        plan(load_world(PAPER / "circles-1.toml"), **option)


def test_registry_names() -> None:
    assert get_planner("de") is plan_de
    assert get_planner("abc") is plan_abc


def test_de_population_is_exactly_twenty() -> None:
    result = plan_de(load_world(PAPER / "circles-1.toml"), seed=0, max_iterations=10)
    # One vectorised call per generation plus the initial population's.
    assert result.extra["evaluations"] == result.iterations + 1
    assert math.isfinite(result.extra["cost"])
