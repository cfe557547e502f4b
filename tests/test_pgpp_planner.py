"""plan_pgpp: determinism, statuses, parameters, options, random worlds and the paper's maps."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.bench import PAPER as PAPER_TABLES
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import PGPPParams, plan_pgpp
from pgpp_geo.planning.result import PlanStatus

PAPER = Path(__file__).resolve().parent.parent / "worlds" / "paper"
# Route lengths PGPP printed in Tables 2-6.
# The paper's PGPP route lengths (Tables 2-6): 131, 111, 115, 133, 129.
PAPER_LENGTHS = {name: rows["pgpp"].length for name, rows in PAPER_TABLES.items()}
FAILURES = {PlanStatus.NO_LIVE_BUDS, PlanStatus.ITERATION_LIMIT}


@pytest.fixture(scope="module")
def circles1() -> World:
    return load_world(PAPER / "circles-1.toml")


def densely_free(world: World, path: np.ndarray, step: float = 0.05) -> bool:
    """Independent check of a path: points every ``step`` along it are free (exact shapes)."""
    pieces = [np.asarray(path, float)]  # the vertices (a start-is-goal path has one)
    for a, b in itertools.pairwise(np.asarray(path, float)):
        n = max(2, math.ceil(np.hypot(*(b - a)) / step) + 1)
        pieces.append(a + np.linspace(0, 1, n)[:, None] * (b - a))
    return bool(world.points_free(np.vstack(pieces)).all())


def assert_sound(world: World, result, max_iterations: int) -> None:
    """What every plan must satisfy, solved or not."""
    assert result.iterations <= max_iterations
    if result.status is PlanStatus.SOLVED:
        assert result.valid and result.validation.valid
        assert result.path[0].tolist() == list(world.start)
        assert result.path[-1].tolist() == list(world.goal)
        assert densely_free(world, result.path)
    else:
        assert result.status in FAILURES, result.status
        assert len(result.path) == 0


# --- determinism --------------------------------------------------------------------------


def test_same_seed_same_path(circles1):
    a = plan_pgpp(circles1, seed=7)
    b = plan_pgpp(circles1, seed=7)
    assert a.status is PlanStatus.SOLVED
    assert np.array_equal(a.path, b.path)
    assert (a.iterations, a.cell_divisions, a.buds, a.branches) == (
        b.iterations,
        b.cell_divisions,
        b.buds,
        b.branches,
    )


def test_different_seeds_usually_differ(circles1):
    paths = [plan_pgpp(circles1, seed=s).path for s in range(5)]
    distinct = {p.tobytes() for p in paths}
    assert len(distinct) >= 3


# --- endpoints, validity, iteration budget ------------------------------------------------


def test_solved_path_is_exact_and_valid(circles1):
    result = plan_pgpp(circles1, seed=0, max_iterations=300)
    assert result.status is PlanStatus.SOLVED
    assert_sound(circles1, result, 300)
    assert result.seed == 0 and result.planner == "pgpp"
    assert result.cell_divisions > 0 and result.buds >= 1
    # No path is shorter than the straight line from (7, 7) to (110, 71): sqrt(14705).
    assert result.length >= math.sqrt(14705)


def test_free_world_is_nearly_straight():
    # Nothing in the way from (5, 5) to (45, 35): the plant grows towards the light; the
    # growth-point chords make the path close to the straight 50 (3-4-5 triangle).
    world = World((0, 0, 50, 40), (5, 5), (45, 35))
    result = plan_pgpp(world, seed=3)
    assert result.status is PlanStatus.SOLVED
    assert 50.0 <= result.length < 50.0 * 1.05


def test_explored_is_the_plants_branches_made_when_read_and_pickles(circles1):
    import pickle

    from pgpp_geo.geometry.raster import raster_for
    from pgpp_geo.pgpp.plant import branch_pieces

    result = plan_pgpp(circles1, seed=1)
    lines = result.explored
    assert lines._lines is None  # nothing made until read
    raster = raster_for(circles1, result.extra["cell_size"])
    # The cells the lines cover, each a plant cell's centre (Raster.cell_centers exactly).
    cells = lines._cells
    expected = branch_pieces(lines._grower, lines._bud_origin, raster.cell_centers(cells))
    assert len(lines) == len(expected) > 1
    for got, want in zip(lines, expected, strict=True):
        assert got.tobytes() == want.tobytes()
    assert lines == tuple(lines) and lines[:2] == tuple(lines)[:2]
    copy = pickle.loads(pickle.dumps(result))
    assert [a.tobytes() for a in copy.explored] == [a.tobytes() for a in lines]


def test_start_next_to_goal():
    # On the unit grid the seed cell is already within one diagonal step of the light:
    # zero iterations.
    world = World((0, 0, 20, 20), (5, 5), (6, 6))
    result = plan_pgpp(world, seed=0, cell_size="unit")
    assert result.status is PlanStatus.SOLVED
    assert result.iterations == 0
    np.testing.assert_array_equal(result.path, [[5, 5], [6, 6]])
    assert result.explored == ()  # no bud grew: no branch to draw


# --- statuses -----------------------------------------------------------------------------


def test_start_in_obstacle():
    world = World((0, 0, 60, 40), (5, 5), (40, 25), (Circle((5, 5), 2),))
    assert plan_pgpp(world, seed=0).status is PlanStatus.INVALID_START


def test_goal_in_obstacle():
    world = World((0, 0, 60, 40), (5, 5), (40, 25), (Rectangle((40, 25), (4, 2), 30),))
    assert plan_pgpp(world, seed=0).status is PlanStatus.INVALID_GOAL


def test_start_outside_bounds():
    world = World((0, 0, 60, 40), (-5, 5), (40, 25))
    result = plan_pgpp(world, seed=0)
    assert result.status is PlanStatus.INVALID_START
    assert len(result.path) == 0 and result.validation is None


def test_goal_outside_bounds():
    world = World((0, 0, 60, 40), (5, 5), (40, 45))
    assert plan_pgpp(world, seed=0).status is PlanStatus.INVALID_GOAL


@pytest.mark.slow  # searches all the free space
def test_walled_in_goal_fails_in_bounded_time():
    ring = (
        Rectangle((40, 31), (14, 1)),
        Rectangle((40, 19), (14, 1)),
        Rectangle((33, 25), (1, 14)),
        Rectangle((47, 25), (1, 14)),
    )
    world = World((0, 0, 60, 40), (5, 5), (40, 25), ring)
    for seed in range(3):
        result = plan_pgpp(world, seed=seed, max_iterations=200)
        assert result.status in FAILURES
        assert result.iterations <= 200
        assert len(result.path) == 0


def test_iteration_limit(circles1):
    # One iteration grows a few cells; the light is over 100 away.
    result = plan_pgpp(circles1, seed=0, max_iterations=1)
    assert result.status is PlanStatus.ITERATION_LIMIT
    assert result.iterations == 1
    assert len(result.path) == 0


@pytest.mark.parametrize("path_output", ["growth_points", "cells"])
@pytest.mark.parametrize(
    ("start", "obstacle"),
    [
        # 0.45 from the centre of a circle of radius 0.3: free, but its cell (10, 10) has
        # its centre inside the circle.
        ((10.45, 10.0), Circle((10.0, 10.0), 0.3)),
        ((10.4, 10.4), Circle((10.0, 10.0), 0.3)),
        # A thin rotated bar between the start and its cell centre (10, 10).
        ((10.4, 10.0), Rectangle((10.2, 10.0), (0.1, 3.0), 10.0)),
    ],
)
def test_free_start_next_to_an_obstacle(start, obstacle, path_output):
    world = World((0, 0, 40, 40), start, (30, 30), (obstacle,))
    assert world.points_free(np.array([start])).all()
    result = plan_pgpp(world, seed=0, path_output=path_output)
    # An open 40 x 40 world: solved, with a valid path that leaves the start's blocked cell.
    assert result.status is PlanStatus.SOLVED and result.valid
    assert_sound(world, result, result.iterations)


def test_free_start_at_the_edge_of_non_integer_bounds():
    # INVALID_START means outside the bounds or inside an obstacle (result.py); (59.8, 5)
    # is neither. The same point as the goal is reached fine.
    world = World((0, 0, 59.9, 40), (59.8, 5), (10, 10))
    assert world.points_free(np.array([world.start])).all()
    assert plan_pgpp(World((0, 0, 59.9, 40), (10, 10), (59.8, 5)), seed=0).solved
    assert plan_pgpp(world, seed=0).status is PlanStatus.SOLVED


# --- parameters ---------------------------------------------------------------------------


def test_unknown_override(circles1):
    with pytest.raises(ParameterError, match="branch_probabilty"):
        plan_pgpp(circles1, seed=0, branch_probabilty=0.3)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("branch_probability", 2),
        ("shadow_coefficient", -0.1),
        ("reference_radius", 0),
        ("max_iterations", 0),
        ("shadow_model", "ray"),
        ("rate_fall_slope", 1.0),
        ("light_weight", math.nan),
    ],
)
def test_bad_value(circles1, name, value):
    with pytest.raises(ParameterError, match=name):
        plan_pgpp(circles1, seed=0, **{name: value})


def test_params_and_overrides_combine(circles1):
    # Overrides apply on top of the given params; the iteration budget follows the keyword.
    params = PGPPParams(branch_probability=0.0)
    result = plan_pgpp(circles1, seed=0, params=params, max_iterations=2, last_weight=0.2)
    assert result.branches == 0
    assert result.iterations == 2


# --- options on a paper world -------------------------------------------------------------


@pytest.mark.parametrize("path_output", ["growth_points", "cells"])
@pytest.mark.parametrize("shadow_model", ["polygon", "grid"])
@pytest.mark.parametrize("raster_mode", ["conservative", "center"])
@pytest.mark.parametrize("sector_weighting", ["area", "count"])
def test_options_run(circles1, path_output, shadow_model, raster_mode, sector_weighting):
    result = plan_pgpp(
        circles1,
        seed=1,
        max_iterations=300,
        path_output=path_output,
        shadow_model=shadow_model,
        raster_mode=raster_mode,
        sector_weighting=sector_weighting,
        shortcut=False,  # the literal chain (the default shortcuts it)
    )
    assert_sound(circles1, result, 300)
    if result.status is PlanStatus.SOLVED and path_output == "cells":
        # Step 6 literally: the parent chain of cells, 8-connected unit steps, from the
        # seed cell (the start, an integer point here) to the cell that reached the light.
        steps = np.abs(np.diff(result.path[:-1], axis=0))
        assert steps.max() == 1 and (steps.sum(axis=1) >= 1).all()
        assert np.hypot(*(result.path[-1] - result.path[-2])) <= math.sqrt(2) + 1e-9


def test_cells_output_is_the_growth_points_path_unchorded(circles1):
    # Same seed, same growth: the chords of "growth_points" only drop cells from the
    # lineage, so every vertex of that path is a vertex of the "cells" path.
    cells = plan_pgpp(circles1, seed=4, path_output="cells", shortcut=False)
    points = plan_pgpp(circles1, seed=4, path_output="growth_points", shortcut=False)
    assert cells.status is points.status is PlanStatus.SOLVED
    vertices = {tuple(p) for p in cells.path}
    assert all(tuple(p) in vertices for p in points.path)
    assert points.length <= cells.length + 1e-9


def test_shortcut_option(circles1):
    plain = plan_pgpp(circles1, seed=2, shortcut=False)
    short = plan_pgpp(circles1, seed=2)
    assert PGPPParams().shortcut and not PGPPParams.preset("paper").shortcut
    assert short.status is PlanStatus.SOLVED and short.valid
    assert short.length <= plain.length + 1e-9
    assert len(short.path) < len(plain.path)
    # A sub-sequence of the unshortened path, with its ends.
    vertices = {tuple(p) for p in plain.path}
    assert all(tuple(p) in vertices for p in short.path)
    assert np.array_equal(short.path[[0, -1]], plain.path[[0, -1]])


# --- random worlds (property test) --------------------------------------------------------

coordinate_x = st.floats(1, 59, allow_nan=False)
coordinate_y = st.floats(1, 39, allow_nan=False)
circles = st.builds(
    Circle, st.tuples(coordinate_x, coordinate_y), st.floats(0.5, 6, allow_nan=False)
)
rectangles = st.builds(
    Rectangle,
    st.tuples(coordinate_x, coordinate_y),
    st.tuples(st.floats(0.5, 14, allow_nan=False), st.floats(0.5, 14, allow_nan=False)),
    st.floats(0, 180, allow_nan=False),
)
worlds = st.builds(
    World,
    st.just((0.0, 0.0, 60.0, 40.0)),
    st.tuples(coordinate_x, coordinate_y),
    st.tuples(coordinate_x, coordinate_y),
    st.lists(st.one_of(circles, rectangles), max_size=6).map(tuple),
)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(world=worlds, seed=st.integers(0, 2**32 - 1))
def test_random_worlds_never_report_an_invalid_path_as_solved(world, seed):
    assume(world.points_free(np.array([world.start, world.goal])).all())
    result = plan_pgpp(world, seed=seed, max_iterations=150)
    assert_sound(world, result, 150)


# --- the paper's maps ---------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PAPER_LENGTHS))
def test_paper_worlds_twenty_seeds(name):
    world = load_world(PAPER / f"{name}.toml")
    lengths = []
    for seed in range(20):
        result = plan_pgpp(world, seed=seed)
        assert result.status is PlanStatus.SOLVED, (seed, result.status)
        assert result.valid
        lengths.append(result.length)
    # Measured (default params): medians 126.6, 109.7, 112.4, 127.1, 124.3 against the
    # printed 131, 111, 115, 133, 129.
    assert np.median(lengths) <= 1.03 * PAPER_LENGTHS[name]


# --- presets (docs/algorithm.md, "Presets") ------------------------------------------------


def test_presets_set_their_values_and_record_them():
    paper = PGPPParams.preset("paper")
    assert (paper.path_output, paper.sector_weighting, paper.cell_size) == ("cells", "count", 0.5)
    assert PGPPParams.preset("default") == PGPPParams()
    extended = PGPPParams.preset("extended", branch_probability=0.3)
    assert extended.exhausted_rule == "resprout" and extended.path_output == "taut"
    assert extended.branch_probability == 0.3 and extended.preset_name == "extended"
    world = load_world("worlds/paper/circles-1.toml")
    result = plan_pgpp(world, seed=1, params=extended)
    assert result.extra["preset"] == "extended"
    assert result.extra["params"]["branch_probability"] == 0.3
    assert result.extra["params"]["cell_size"] == "auto" and result.extra["cell_size"] == 1.0


def test_unknown_preset_is_a_parameter_error():
    with pytest.raises(ParameterError, match="preset: unknown name 'fast'; known: paper"):
        PGPPParams.preset("fast")
    with pytest.raises(ParameterError, match=r"unknown parameter\(s\) \['nosuch'\]"):
        PGPPParams.preset("paper", nosuch=1)


def test_no_light_coefficient_gives_no_nan():
    # K_a1 = 0 with the goal's cell in range used to make 0 x inf = NaN (Eq. 13).
    world = load_world("worlds/paper/circles-1.toml")
    with np.errstate(all="raise"):
        result = plan_pgpp(world, seed=0, auxin_light_coefficient=0.0)
    assert result.solved and result.valid


def _random_worlds(count: int) -> list[World]:
    from pgpp_geo.experiments.worldgen import random_world

    return [random_world((0, 0, 130, 90), 4 + k % 9, seed=500 + k) for k in range(count)]


@pytest.mark.slow
def test_extended_solves_every_world_the_optimum_solves():
    # Completeness on seeded random 130 x 90 worlds of 4-12 circles and rotated rectangles:
    # wherever the exact optimum finds a path, the extended preset does, near its length.
    from pgpp_geo.baselines.optimum import shortest_path

    extended = PGPPParams.preset("extended")
    ratios = []
    for k, world in enumerate(_random_worlds(30)):
        optimum = shortest_path(world)[1]
        if not math.isfinite(optimum):
            continue
        result = plan_pgpp(world, seed=k, params=extended)
        assert result.solved and result.valid, (k, result.status)
        ratios.append(result.length / optimum)
    assert len(ratios) >= 25
    assert np.median(ratios) <= 1.02


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["paper", "default", "extended"])
def test_no_preset_reports_an_invalid_path_as_solved(preset):
    from pgpp_geo.geometry.collision import validate_path

    params = PGPPParams.preset(preset)
    for k, world in enumerate(_random_worlds(12)):
        result = plan_pgpp(world, seed=k, params=params)
        if result.solved:
            assert validate_path(world, result.path).valid
            assert np.array_equal(result.path[0], world.start)
            assert np.array_equal(result.path[-1], world.goal)
        else:
            assert result.status is not PlanStatus.INVALID_PATH, (k, preset)


def test_a_world_that_has_planned_pickles_without_its_caches():
    # Sweeps ship worlds to worker processes: the caches (fcl tree, rasters) stay behind.
    import pickle

    world = load_world("worlds/paper/circles-1.toml")
    first = plan_pgpp(world, seed=2)
    copy = pickle.loads(pickle.dumps(world))
    assert copy == world and "derived" not in copy.__dict__
    np.testing.assert_array_equal(plan_pgpp(copy, seed=2).path, first.path)


def test_default_wakes_dormant_buds_where_the_papers_plant_gives_up():
    # A fresh world (issue 17) where every bud of the paper's plant dies on seed 1.
    from pgpp_geo.experiments.worldgen import random_world

    world = random_world((130, 90), 11, 503)
    stop = plan_pgpp(world, seed=1, exhausted_rule="stop")
    assert stop.status is PlanStatus.NO_LIVE_BUDS
    default = plan_pgpp(world, seed=1)
    assert default.status is PlanStatus.SOLVED and default.valid
    assert PGPPParams().exhausted_rule == "resprout"
    assert PGPPParams.preset("paper").exhausted_rule == "stop"


def test_dormant_buds_leave_a_plan_the_papers_rule_solves_unchanged(circles1):
    for seed in range(5):
        stop = plan_pgpp(circles1, seed=seed, exhausted_rule="stop")
        default = plan_pgpp(circles1, seed=seed)
        assert stop.status is PlanStatus.SOLVED
        assert np.array_equal(stop.path, default.path)
        assert (stop.iterations, stop.cell_divisions) == (
            default.iterations,
            default.cell_divisions,
        )


@pytest.mark.parametrize(
    ("shape", "given", "budget"),
    [((131, 91), None, 500), ((1001, 1001), None, 4004), ((1001, 1001), 7, 7)],
)
def test_iteration_budget_grows_with_the_grid_unless_given(shape, given, budget):
    assert PGPPParams(max_iterations=given).iteration_budget(shape) == budget


def test_the_budget_in_use_is_recorded_and_holds(circles1):
    result = plan_pgpp(circles1, seed=1, max_iterations=3)
    assert result.status is PlanStatus.ITERATION_LIMIT
    assert result.iterations == 3 and result.extra["iteration_budget"] == 3
    assert plan_pgpp(circles1, seed=1).extra["iteration_budget"] == 500
