"""Planners at any scale: tolerances relative to the world, budgets by default, honest no_path.

Issue 10, classes 4 and 5: the optimum's absolute margin, A*'s absolute unit grid, DE and ABC
whose objective cost grew with every obstacle, ``max_iterations`` checks.
"""

from __future__ import annotations

import numpy as np
import pytest

from pgpp_geo.baselines.astar import plan_astar, plan_astar8
from pgpp_geo.baselines.optimum import plan_optimal
from pgpp_geo.baselines.waypoints import WaypointProblem
from pgpp_geo.errors import GeometryError, ParameterError
from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.geometry.collision import validate_path
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.planning.registry import get_planner
from pgpp_geo.planning.result import PlanStatus

PAPER = "worlds/paper/combination.toml"


def scaled(world: World, s: float) -> World:
    obstacles = [
        Circle((o.center[0] * s, o.center[1] * s), o.radius * s, id=o.id)
        if isinstance(o, Circle)
        else Rectangle(
            (o.center[0] * s, o.center[1] * s), (o.size[0] * s, o.size[1] * s), o.angle, id=o.id
        )
        for o in world.obstacles
    ]
    return World(
        tuple(v * s for v in world.bounds),
        (world.start[0] * s, world.start[1] * s),
        (world.goal[0] * s, world.goal[1] * s),
        tuple(obstacles),
    )


@pytest.mark.parametrize("exponent", [-9, -6, 0, 6, 20])
def test_the_optimum_has_the_same_shape_at_every_scale(exponent: int) -> None:
    """An absolute margin of 1e-4 made the optimum 19 % long at 1e-6 and invalid at 1e-9."""
    base = plan_optimal(load_world(PAPER))
    s = 10.0**exponent
    result = plan_optimal(scaled(load_world(PAPER), s))
    assert result.status is PlanStatus.SOLVED and result.valid
    assert result.length / s == pytest.approx(base.length, rel=1e-6)
    assert result.extra["margin"] == pytest.approx(base.extra["margin"] * s)


def test_a_subnormal_world_is_refused_not_solved_with_one_point() -> None:
    """It used to report `solved` with a one-point path that missed the goal."""
    with pytest.raises(GeometryError, match="below the supported range"):
        World((0, 0, 5e-320, 5e-320), (1e-320, 1e-320), (4e-320, 4e-320))


@pytest.mark.parametrize("plan", [plan_astar, plan_astar8])
def test_astar_on_a_tiny_world_finds_the_detour(plan) -> None:
    """A 0.001-wide world: the unit grid had one cell, so astar said `no_path`."""
    world = scaled(load_world(PAPER), 0.001 / 130)
    result = plan(world)
    assert result.status is PlanStatus.SOLVED and result.valid
    # The grid follows the scale (126.5 on the unit grid of the 130-wide map): within 10 % of
    # the exact optimum, 118.9.
    assert 118.9 < result.length / (0.001 / 130) < 1.1 * 118.9


@pytest.mark.parametrize("plan", [plan_astar, plan_astar8])
def test_astar_on_a_huge_world_ends_fast(plan) -> None:
    """A 1e6-wide world on a unit grid (1e12 cells) ran without end: the grid follows the
    world's scale, so the search is the size of the 130-wide map's (~1e4 cells)."""
    world = scaled(load_world(PAPER), 1e6 / 130)
    result = plan(world)
    assert result.solved
    xmin, ymin, xmax, ymax = world.bounds
    cells = (xmax - xmin) * (ymax - ymin) / result.extra["cell_size"] ** 2
    assert cells <= 4 * 130 * 90
    assert result.iterations <= cells


@pytest.mark.slow  # searches all the free space
def test_no_path_says_what_was_searched() -> None:
    walled = World(
        (0, 0, 20, 20),
        (2, 2),
        (10, 10),
        (
            Rectangle((10, 6), (10, 2)), Rectangle((10, 14), (10, 2)),
            Rectangle((6, 10), (2, 10)), Rectangle((14, 10), (2, 10)),
        ),
    )  # fmt: skip
    for plan in (plan_astar, plan_astar8, plan_optimal):
        result = plan(walled)
        assert result.status is PlanStatus.NO_PATH
        reason = result.extra["reason"]
        assert "cell_size" in reason or "margin" in reason, reason


def test_a_fine_explicit_grid_is_refused_or_bounded() -> None:
    world = load_world("worlds/paper/circles-1.toml")
    with pytest.raises(ParameterError, match="cell_size: 1e-09 makes a grid of"):
        plan_astar8(world, cell_size=1e-9)
    # A subnormal cell: the cell counts are inf (an OverflowError once; found by the fuzz).
    for plan in (plan_astar, plan_astar8, get_planner("pgpp")):
        with pytest.raises(ParameterError, match=r"cell_size: 4\.94066e-324 makes a grid of inf"):
            plan(world, cell_size=5e-324)
    result = plan_astar8(world, cell_size=0.01, max_iterations=500)
    assert result.status is PlanStatus.ITERATION_LIMIT and result.iterations == 500


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_optimal_checks_max_iterations_like_the_others(bad) -> None:
    world = load_world("worlds/paper/circles-1.toml")
    for name in ("optimal", "astar8", "de"):
        with pytest.raises(ParameterError, match="max_iterations"):
            get_planner(name)(world, max_iterations=bad)


def test_the_waypoint_objective_is_indexed_for_many_obstacles(monkeypatch) -> None:
    """DE at 2,000 obstacles: 640 ms a generation over every obstacle; now the same costs
    from each sample's candidates, in a fraction of the time."""
    world = random_world((0, 0, 1000, 1000), 2000, seed=1)
    problem = WaypointProblem(world)
    y = problem.sample(np.random.default_rng(0), 20)
    indexed = problem.evaluate(y)
    assert problem._grids is not None
    problem._grids = None
    dense = problem.evaluate(y)
    for a, b in zip(indexed, dense, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12)

    # The planner's own problem takes the indexed costs: the dense ones are never asked for.
    def dense(*args, **kwargs):
        raise AssertionError("the dense depth at 2,000 obstacles")

    monkeypatch.setattr(WaypointProblem, "_dense_depth", dense)
    result = get_planner("de")(world, seed=1, max_iterations=20)
    assert result.iterations == 20


@pytest.mark.parametrize(
    ("param", "says"),
    [
        ("cell_size=1e-9", "param cell_size: 1e-09 makes a grid of 1.17e+22 cells"),
        ("reference_radius=1e308", "reference_radius: must be in [1, 1000] (cells)"),
        ("reference_radius=1e-9", "reference_radius: must be in [1, 1000] (cells)"),
        ("goal_tolerance=1e308", "param goal_tolerance: 1e+308 spans"),
        ("light_weight=1e9", "growth step: up to 3.33e+09 cells an iteration"),
        ("last_weight=1", "last_weight: must be < 1"),
    ],
)
def test_pgpp_parameters_too_large_for_memory_are_refused(param: str, says: str, capsys) -> None:
    """MemoryError, 'Maximum allowed size exceeded', 169 GiB asked: now a usage error."""
    from pgpp_geo.cli import main

    assert main(["plan", "worlds/paper/circles-1.toml", "--param", param]) == 2
    assert says in capsys.readouterr().err


def test_the_python_api_refuses_a_grid_too_fine_for_the_world() -> None:
    """The check once lived in the CLI alone: plan_pgpp(cell_size=1e-9) exhausted memory."""
    from pgpp_geo.pgpp import plan_pgpp

    world = load_world("worlds/paper/circles-1.toml")
    with pytest.raises(ParameterError, match="param cell_size: 1e-09 makes a grid"):
        plan_pgpp(world, cell_size=1e-9)
    with pytest.raises(ParameterError, match="param goal_tolerance"):
        plan_pgpp(world, goal_tolerance=1e6)


def test_pgpp_reach_tolerance_is_relative_to_the_cell() -> None:
    """An absolute 1e-9 spanned 1000 cells at D = 1e-10 (13 s instead of 0.4 s)."""
    from pgpp_geo.pgpp import PGPPParams

    for cell in (1e-14, 1e-6, 1.0, 1e40):
        tolerance = PGPPParams().reach_tolerance(cell)
        assert cell * 2**0.5 < tolerance < cell * 2**0.5 * (1 + 1e-8)


@pytest.mark.parametrize("planner", ["de", "abc"])
def test_a_huge_threat_weight_ranks_penetrating_paths_last_without_a_warning(
    planner: str,
) -> None:
    """threat_weight=1e308 overflowed to inf with a RuntimeWarning on stderr (the fuzz hunt)."""
    import warnings

    world = load_world("worlds/paper/circles-1.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = get_planner(planner)(world, seed=1, max_iterations=5, threat_weight=1e308)
    assert result.extra["threat_weight"] == 1e308
    assert result.status in (PlanStatus.SOLVED, PlanStatus.INVALID_PATH)


@pytest.mark.parametrize(
    ("planner", "options", "says"),
    [
        # Ints beyond the float range, where math.isfinite raised OverflowError.
        ("abc", {"threat_weight": 10**400}, "threat_weight: must be a finite number >= 0"),
        ("de", {"max_offset": 10**400}, "max_offset: must be a finite number > 0"),
        ("de", {"tol": 10**400}, "tol: must be a number in [0.0, 1.0]"),
        ("optimal", {"margin": 10**400}, "margin: must be a finite number >= 0"),
        pytest.param(
            "ompl-rrtconnect",
            {"time_limit": 10**400},
            "time_limit: must be a finite number",
            marks=pytest.mark.ompl,
        ),
        ("astar", {"cell_size": 10**400}, "cell_size: must be auto, unit or a finite number"),
        # Counts beyond arrays and OMPL's ints (numpy's ValueErrors, a TypeError).
        ("de", {"population": 2**63}, "population: must be an int <= 2147483647"),
        ("abc", {"n_waypoints": 10**400}, "n_waypoints: must be an int <= 2147483647, got 1000"),
        pytest.param(
            "ompl-bitstar",
            {"samples_per_batch": 2**63},
            "samples_per_batch: must be an int <=",
            marks=pytest.mark.ompl,
        ),
        ("de", {"population": 2000, "samples_per_segment": 100}, "threat samples a batch"),
        ("abc", {"colony": 10**6}, "threat samples a batch, more than 262,144"),
        # Floats at the edges: overflow warnings, scipy's own ValueError.
        ("de", {"max_offset": 5e-324}, "max_offset: must be in [1.3e-07, 1.3e+07]"),
        ("de", {"tol": 1e308}, "tol: must be a number in [0.0, 1.0]"),
        ("de", {"mutation": 2}, "mutation: must be a number in [0, 2)"),
        ("astar", {"cell_size": 1e308}, "cell_size: must be at most the world's size 130"),
        ("astar8", {"cell_size": 1e308}, "cell_size: must be at most the world's size 130"),
        ("pgpp", {"cell_size": 1e308}, "param cell_size: must be at most the world's size"),
    ],
)
def test_planner_options_at_the_edges_are_refused(planner: str, options: dict, says: str) -> None:
    """Found by trying every option of every planner with hostile values (huge ints, 1e308,
    5e-324): tracebacks and warnings, now each a ParameterError naming the option."""
    import warnings

    world = load_world("worlds/paper/circles-1.toml")
    with warnings.catch_warnings(), pytest.raises(ParameterError) as info:
        warnings.simplefilter("error")
        get_planner(planner)(world, seed=1, max_iterations=5, **options)
    assert says in str(info.value)
    assert len(str(info.value)) < 300  # a 400-digit value is shown cut


@pytest.mark.ompl
def test_ompl_takes_a_numpy_budget() -> None:
    """np.int64 reached OMPL's binding: RuntimeError std::bad_cast."""
    world = load_world("worlds/paper/circles-1.toml")
    result = get_planner("ompl-rrtconnect")(world, seed=1, max_iterations=np.int64(50))
    # Seeded: solved within the budget, with a valid path.
    assert result.status is PlanStatus.SOLVED and result.valid
    assert 0 < result.iterations <= 50


@pytest.mark.parametrize(
    "make",
    [
        lambda w: Circle((0, 0), 10**400),
        lambda w: Rectangle((0, 0), (10**400, 1)),
        lambda w: Rectangle((0, 0), (1, 1), -(10**400)),
        lambda w: World((0, 0, 10**400, 1), (0, 0), (1, 1)),
        lambda w: World((0, 0, 10, 10), (10**400, 0), (1, 1)),
        lambda w: validate_path(w, np.array([[7, 7], [8, 8]]), clearance=10**400),
        lambda w: validate_path(w, [[7, 7], [10**400, 8]]),
        lambda w: get_planner("pgpp")(w, light_weight=10**400),
        lambda w: get_planner("pgpp")(w, goal_tolerance=10**400),
        lambda w: get_planner("pgpp")(w, max_iterations=2**63),
        lambda w: random_world((0, 0, 10**400, 1), 3, seed=0),
    ],
)
def test_the_python_api_refuses_ints_beyond_the_float_range(make) -> None:
    """float(10**400) raises OverflowError: every check now reads it as inf and refuses it
    with its own message (a GeometryError or ParameterError), shown cut."""
    world = load_world("worlds/paper/circles-1.toml")
    with pytest.raises((GeometryError, ParameterError)) as info:
        make(world)
    assert len(str(info.value)) < 300


@pytest.mark.parametrize(
    ("name", "value", "says"),
    [
        ("reference_radius", None, "reference_radius: must be a number, got None"),
        ("light_weight", "x", "light_weight: must be a number, got 'x'"),
        ("shadow_coefficient", [1], "shadow_coefficient: must be a number, got [1]"),
        ("branch_age_threshold", 1e308, "branch_age_threshold: must be an int, got 1e+308"),
        ("branch_age_threshold", 2**63, "branch_age_threshold: must be in [1, 2147483647]"),
        ("max_iterations", 1e308, "max_iterations: must be an int, got 1e+308"),
        ("max_iterations", True, "max_iterations: must be an int, got True"),
        ("shortcut", 1, "shortcut: must be True or False, got 1"),
        ("cell_size", None, "cell_size: must be a number, got None"),
        ("light_coefficient", 10**400, "light_coefficient: must be > 0, got 1000"),
    ],
)
def test_pgpp_params_from_python_check_their_types(name: str, value: object, says: str) -> None:
    """The range checks compared whatever came: None or a list was a TypeError, a float budget
    of 1e308 ran on, 2**63 overflowed a C long."""
    from pgpp_geo.pgpp import PGPPParams

    with pytest.raises(ParameterError) as info:
        PGPPParams(**{name: value})
    assert str(info.value).startswith(says)
    # numpy numbers are numbers
    assert PGPPParams(light_weight=np.float64(2.0), max_iterations=np.int64(5)).max_iterations == 5


def test_a_world_names_an_obstacle_that_is_not_a_shape() -> None:
    """A dict or a tuple among the obstacles was an AttributeError ('no attribute center')."""
    with pytest.raises(
        GeometryError, match=r"obstacles\[1\]: must be a Circle, a Rectangle or a Polygon"
    ):
        World((0, 0, 10, 10), (1, 1), (9, 9), (Circle((5, 5), 1), {"center": (2, 2)}))  # type: ignore[arg-type]
