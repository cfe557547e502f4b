"""PGPP step 2 (Sect. 3.1): Eqs. 1-10 on hand-computed cases, shadows, and the light field."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.shapes import Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.pgpp.light import (
    LightField,
    LightModel,
    grid_shadow_cells,
    initial_intensity,
    polar_axis_angle,
    reference_half_disk,
    sector_mid_angles,
    sector_sums,
    shadow_polygon,
    to_polar,
)
from pgpp_geo.pgpp.params import SECTORS, PGPPParams
from pgpp_geo.pgpp.planner import resolve_cell_size

NO_PLANT = np.empty(0, dtype=np.int64)


def angle_mod(a: float) -> float:
    """An angle folded into [0, 2 pi), to compare directions given in different ranges."""
    return a % (2 * math.pi)


# --- Eq. 3 --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("bud", "target", "alpha"),
    [
        ((0, 0), (10, 0), 0.0),  # arctan(0 / 10) = 0
        ((1, 1), (2, 2), math.pi / 4),  # x_T - x_b > 0: arctan(1 / 1)
        ((0, 0), (-10, 0), math.pi),  # x_T - x_b < 0: pi + arctan(0) = pi
        ((1, 1), (0, 0), 5 * math.pi / 4),  # pi + arctan(-1 / -1) = pi + pi/4
        ((2, 3), (-1, 7), math.pi + math.atan(4 / -3)),  # pi + arctan(4 / -3)
        ((0, 0), (0, 5), math.pi / 2),  # x_T = x_b, left out by Eq. 3: straight up
        ((3, 3), (3, -5), -math.pi / 2),  # x_T = x_b, straight down
    ],
)
def test_polar_axis_angle_eq3(bud, target, alpha):
    got = polar_axis_angle(np.array(bud, float), np.array(target, float))
    assert angle_mod(got) == pytest.approx(angle_mod(alpha), abs=1e-12)


# --- Eqs. 1, 2, 4 -------------------------------------------------------------------------


def test_to_polar_shifted_point():
    # Eq. 1: (5, 7) - (2, 3) = (3, 4); Eq. 2: rho = 5, theta_o = arctan(4/3); alpha = 0.
    rho, theta = to_polar(np.array([[5.0, 7.0]]), np.array([2.0, 3.0]), 0.0)
    assert rho[0] == pytest.approx(5.0, abs=1e-12)
    assert theta[0] == pytest.approx(math.atan(4 / 3), abs=1e-12)


def test_to_polar_rotated_axis():
    # Target straight up (alpha = pi/2, Eq. 4: theta = theta_o - pi/2):
    # right of the bud theta_o = 0 -> -pi/2; above it pi/2 -> 0; left of it pi -> pi/2.
    bud = np.array([4.0, -2.0])
    points = bud + np.array([[3.0, 0.0], [0.0, 2.0], [-1.0, 0.0]])
    rho, theta = to_polar(points, bud, math.pi / 2)
    np.testing.assert_allclose(rho, [3.0, 2.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(theta, [-math.pi / 2, 0.0, math.pi / 2], atol=1e-12)


def test_to_polar_wraps_into_minus_pi_pi():
    # Target down-left, alpha = -3pi/4 (5pi/4 by Eq. 3). Point above the bud: theta_o = pi/2,
    # theta = pi/2 + 3pi/4 = 5pi/4 -> wrapped to -3pi/4. Point up-left: theta_o = 3pi/4,
    # theta = 3pi/2 -> -pi/2. Point down-right: theta_o = -pi/4, theta = pi/2 (no wrap).
    bud = np.array([0.0, 0.0])
    alpha = polar_axis_angle(bud, np.array([-3.0, -3.0]))
    points = np.array([[0.0, 1.0], [-1.0, 1.0], [1.0, -1.0]])
    _, theta = to_polar(points, bud, alpha)
    np.testing.assert_allclose(theta, [-3 * math.pi / 4, -math.pi / 2, math.pi / 2], atol=1e-12)
    assert np.all((theta > -math.pi) & (theta <= math.pi))


def test_to_polar_opposite_direction_is_plus_pi():
    # Straight behind the bud (away from the target): theta_o - alpha = pi exactly, which
    # the docstring's range (-pi, pi] keeps as pi.
    _, theta = to_polar(np.array([[-1.0, 0.0]]), np.array([0.0, 0.0]), 0.0)
    assert theta[0] == pytest.approx(math.pi, abs=1e-12)


# --- Eq. 6 --------------------------------------------------------------------------------


def test_initial_intensity_eq6():
    bud, target = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    points = np.array([[1.0, 0.0], [10.0, 5.0], [4.0, 8.0], [10.0, 0.0]])
    got = initial_intensity(points, bud, target, 0.05)
    # K_L1 |T - B|^2 = 0.05 * 100 = 5, over |P - T|^2: 81, 25, 36 + 64 = 100, 0 (the light).
    assert got[0] == pytest.approx(5 / 81, rel=1e-14)
    assert got[1] == pytest.approx(5 / 25, rel=1e-14)
    assert got[2] == pytest.approx(5 / 100, rel=1e-14)
    assert got[3] == math.inf


# --- Eqs. 9-10 ----------------------------------------------------------------------------


def test_sector_sums_paper_sector_one_is_index_zero():
    # Sector 1 spans [pi/2 - pi/12, pi/2] = [75, 90] degrees: 80 degrees falls in it.
    sums = sector_sums(np.array([math.radians(80)]), np.array([2.5]))
    expected = np.zeros(SECTORS)
    expected[0] = 2.5
    np.testing.assert_array_equal(sums, expected)


def test_sector_sums_axis_splits_half_half():
    # theta = 0 is the shared edge of sector 6 [0, 15] (index 5) and sector 7 [-15, 0]
    # (index 6): Eq. 9 closes both, so the cell counts half in each.
    sums = sector_sums(np.array([0.0]), np.array([3.0]))
    expected = np.zeros(SECTORS)
    expected[5] = expected[6] = 1.5
    np.testing.assert_array_equal(sums, expected)


def test_sector_sums_ends_of_the_half_disk():
    # theta = -pi/2 lies only in sector 12 (index 11), theta = +pi/2 only in sector 1.
    sums = sector_sums(np.array([-math.pi / 2, math.pi / 2]), np.array([1.0, 4.0]))
    expected = np.zeros(SECTORS)
    expected[11], expected[0] = 1.0, 4.0
    np.testing.assert_array_equal(sums, expected)


def test_sector_sums_several_cells():
    # 50 deg: (90 - 50) / 15 = 2.67 -> index 2; -10 deg: 100 / 15 = 6.67 -> index 6;
    # -50 deg: 140 / 15 = 9.33 -> index 9; 10 deg -> index 5; 5 deg -> index 5.
    theta = np.radians([50.0, -10.0, -50.0, 10.0, 5.0])
    sums = sector_sums(theta, np.array([1.0, 2.0, 4.0, 8.0, 16.0]))
    expected = np.zeros(SECTORS)
    expected[2], expected[6], expected[9], expected[5] = 1.0, 2.0, 4.0, 24.0
    np.testing.assert_array_equal(sums, expected)


@pytest.mark.parametrize("k", range(1, SECTORS), ids=lambda k: f"k{k}")
def test_sector_sums_internal_edges_split(k):
    # The edge at 90 - 15 k degrees is shared by indices k - 1 and k (Eq. 9 closes both):
    # a cell on it counts half in each. 45, 0 and -45 degrees (k = 3, 6, 9) are the edges
    # a lattice cell can sit on exactly; for the others this checks the documented
    # contract (a theta within 1e-9 of an edge counts half).
    sums = sector_sums(np.array([math.radians(90 - 15 * k)]), np.array([1.0]))
    expected = np.zeros(SECTORS)
    expected[k - 1] = expected[k] = 0.5
    np.testing.assert_array_equal(sums, expected)


def test_sector_mid_angles():
    # Symmetry axes: 90 - 7.5 = 82.5 deg (index 0), 7.5 (index 5), -7.5 (6), -82.5 (11).
    mids = np.degrees(sector_mid_angles())
    assert mids.shape == (SECTORS,)
    np.testing.assert_allclose(mids[[0, 5, 6, 11]], [82.5, 7.5, -7.5, -82.5], atol=1e-12)
    np.testing.assert_allclose(np.diff(mids), -15.0, atol=1e-12)


# --- Eq. 7 --------------------------------------------------------------------------------


def test_grid_shadow_cells_eq7_literal():
    # Bud (0, 0), target (20, 4), obstacle cell (5, 2).
    # K_b = 4 / 20 = 0.2, K_s = 1.
    # X* numerator: x_T (K_b y_b - K_b y_o + x_b) - x_o y_b K_b - x_o x_b + K_b y_T x_o
    #   = 20 (0 - 0.4 + 0) - 0 - 0 + 0.2 * 4 * 5 = -8 + 4 = -4
    # denominator: K_b (y_T - y_o) + (x_T - x_o) = 0.2 * 2 + 15 = 15.4
    # X* = -0.2597, floor(X* + 0.5) = 0: x in [0, x_o - 1] = [0, 4].
    # Shadow line: slope (y_o - y_T)/(x_o - x_T) = -2/-15 = 2/15,
    # intercept (x_o y_T - y_o x_T)/(x_o - x_T) = (20 - 40)/(-15) = 4/3.
    # y(x) + 0.5 = 2x/15 + 11/6; per column, floor at x - 1/2 and x + 1/2:
    #   x=0: 1.767 -> 1, 1.900 -> 1     {(0, 1)}
    #   x=1: 1.900 -> 1, 2.033 -> 2     {(1, 1), (1, 2)}
    #   x=2: 2.033 -> 2, 2.167 -> 2     {(2, 2)}
    #   x=3: 2.167 -> 2, 2.300 -> 2     {(3, 2)}
    #   x=4: 2.300 -> 2, 2.433 -> 2     {(4, 2)}
    got = grid_shadow_cells(np.array([0.0, 0.0]), np.array([20.0, 4.0]), np.array([[5, 2]]))
    assert got == {(0, 1), (1, 1), (1, 2), (2, 2), (3, 2), (4, 2)}


def test_grid_shadow_cells_obstacle_on_the_axis():
    # Bud (0, 0), target (20, 4), obstacle (5, 1) on the bud-target line y = 0.2 x.
    # X* numerator: 20 (0 - 0.2 + 0) + 0.2 * 4 * 5 = 0, so X* = 0: x in [0, 4].
    # Shadow line y = 0.2 x (intercept (5*4 - 1*20)/(5 - 20) = 0); y + 0.5 per column:
    #   x=0: 0.4, 0.6 -> 0;  x=1: 0.6, 0.8 -> 0;  x=2: 0.8 -> 0, 1.0 -> 1;
    #   x=3: 1.0, 1.2 -> 1;  x=4: 1.2, 1.4 -> 1.
    got = grid_shadow_cells(np.array([0.0, 0.0]), np.array([20.0, 4.0]), np.array([[5, 1]]))
    assert got == {(0, 0), (1, 0), (2, 0), (2, 1), (3, 1), (4, 1)}


def test_grid_shadow_cells_mirrored_target_left_of_bud():
    # x_T < x_b: bud (0, 0), target (-20, -4), obstacle (-5, -2): the first case turned by
    # 180 degrees. Eq. 7 with these numbers: K_b = 0.2, X* numerator
    # -20 (0 + 0.4 + 0) + 0.2 (-4)(-5) = -4, denominator 0.2 (-2) + (-15) = -15.4,
    # X* = 0.2597 -> 0; the columns run from x_o + 1 = -4 up to 0. Line slope 2/15,
    # intercept ((-5)(-4) - (-2)(-20)) / 15 = -4/3; y + 0.5 at the column edges:
    #   x=0: -0.900, -0.767 -> -1;  x=-1: -1.033 -> -2, -0.900 -> -1;
    #   x=-2: -1.167, -1.033 -> -2;  x=-3: -1.300, -1.167 -> -2;  x=-4: -1.433, -1.300 -> -2.
    got = grid_shadow_cells(np.array([0.0, 0.0]), np.array([-20.0, -4.0]), np.array([[-5, -2]]))
    assert got == {(0, -1), (-1, -1), (-1, -2), (-2, -2), (-3, -2), (-4, -2)}


def test_grid_shadow_cells_vertical_shadow_line():
    # x_o = x_T: bud (0, 0), target (5, 20), obstacle (5, 6): the shadow line is x = 5.
    # It meets the diameter 5x + 20y = 0 at y = -25/20 = -1.25, floor(-0.75) = -1:
    # rows 5 down to -1 of column 5.
    got = grid_shadow_cells(np.array([0.0, 0.0]), np.array([5.0, 20.0]), np.array([[5, 6]]))
    assert got == {(5, y) for y in range(-1, 6)}


def test_grid_shadow_cells_target_straight_above():
    # x_T = x_b (K_b undefined in Eq. 7): bud (0, 0), target (0, 20), obstacle (0, 5);
    # the line x = 0 meets the diameter y = 0 at the bud: rows 4 down to 0.
    got = grid_shadow_cells(np.array([0.0, 0.0]), np.array([0.0, 20.0]), np.array([[0, 5]]))
    assert got == {(0, 4), (0, 3), (0, 2), (0, 1), (0, 0)}


def test_grid_shadow_cells_obstacle_beyond_the_light_casts_nothing():
    # (25, 5) lies past the target (20, 4) seen from the bud: its shadow line, from the
    # light through it, runs away from the reference range.
    got = grid_shadow_cells(np.array([0.0, 0.0]), np.array([20.0, 4.0]), np.array([[25, 5]]))
    assert got == set()


# --- shadow polygons ----------------------------------------------------------------------


def test_shadow_polygon_square_in_front_of_bud():
    # Bud (0, 0), light (20, 0), square [4, 6] x [-1, 1]. Seen from the light the square's
    # silhouette runs through its corners (6, +-1), so behind it the shadow is
    # |y| <= (20 - x) / 14: 1.29 at x = 2.
    bud, target = np.array([0.0, 0.0]), np.array([20.0, 0.0])
    half_disk = reference_half_disk(bud, 0.0, 10.0)
    square = Rectangle((5.0, 0.0), (2.0, 2.0)).to_shapely()
    shadow = shadow_polygon(square, half_disk, target, reach=40.0)
    assert shadow is not None

    def inside(x, y):
        return bool(shapely.intersects_xy(shadow, x, y))

    assert inside(2.0, 0.0)  # straight behind the square
    assert inside(2.0, 1.2)  # 1.2 < 18 / 14
    assert not inside(2.0, 1.4)  # 1.4 > 18 / 14
    assert not inside(2.0, 3.0)  # beside it
    assert not inside(5.0, 0.0)  # the obstacle itself
    assert not inside(8.0, 0.0)  # between the square and the light


def test_shadow_polygon_outside_range_is_none():
    # The reference range faces the light (+x): a square behind the bud is not in it.
    half_disk = reference_half_disk(np.array([0.0, 0.0]), 0.0, 10.0)
    square = Rectangle((-5.0, 0.0), (2.0, 2.0)).to_shapely()
    assert shadow_polygon(square, half_disk, np.array([20.0, 0.0]), reach=40.0) is None


def test_reference_half_disk_faces_the_light():
    half_disk = reference_half_disk(np.array([0.0, 0.0]), math.pi / 2, 10.0)
    assert half_disk.contains(shapely.Point(0.0, 9.0))
    assert half_disk.contains(shapely.Point(9.0, 0.5))
    assert not half_disk.contains(shapely.Point(0.0, -1.0))
    # Area of the half disk of radius 10: 50 pi (the arc is a 64-gon, a little less).
    assert half_disk.area == pytest.approx(50 * math.pi, rel=2e-3)


# --- LightField ---------------------------------------------------------------------------


def make_field(sums):
    return LightField(
        alpha=0.0,
        cells=np.empty((0, 2), int),
        intensity=np.empty(0),
        shaded=np.empty(0, bool),
        sums=np.asarray(sums, float),
        best=int(np.argmax(sums)),
        shadows=[],
    )


def test_light_field_brightest_order_and_ties():
    sums = [1.0, 5.0, 3.0, 5.0, 0.0, 2.0, 0.5, 0, 0, 0, 0, 4.0]
    field = make_field(sums)
    # 5 (index 1), 5 (index 3, tie kept in index order), 4 (11), 3 (2), 2 (5).
    np.testing.assert_array_equal(field.brightest(5), [1, 3, 11, 2, 5])
    assert field.li_max == 5.0


def test_light_field_sector_direction():
    field = make_field(np.ones(SECTORS))
    # Index 0's axis is at 82.5 degrees from the polar axis (alpha = 0).
    np.testing.assert_allclose(
        field.sector_direction(0), [math.cos(math.radians(82.5)), math.sin(math.radians(82.5))]
    )


# --- LightModel.field ---------------------------------------------------------------------

BUD = (10, 20)
GOAL = (30.0, 20.0)


def field_for(world, **params):
    p = PGPPParams(**{"cell_size": "unit", **params})  # the paper's grid: cells on integers
    model = LightModel(world, Raster(world, resolve_cell_size(world, p), p.raster_mode), p)
    return model.field(np.array(BUD), NO_PLANT, np.random.default_rng(0))


def half_disk_cells():
    """Cells of the reference range by brute force: 0 < rho < R and dx >= 0 (axis +x)."""
    return {
        (BUD[0] + dx, BUD[1] + dy)
        for dx in range(0, 11)
        for dy in range(-10, 11)
        if 0 < dx * dx + dy * dy < 100
    }


def sector_of_offset(dx, dy):
    """Hand classification for the +x axis: (index, weight) pairs, edges split in two."""
    if dy == 0:
        return [(5, 0.5), (6, 0.5)]  # theta = 0
    if dy == dx:
        return [(2, 0.5), (3, 0.5)]  # 45 degrees
    if dy == -dx:
        return [(8, 0.5), (9, 0.5)]  # -45 degrees
    if dx == 0:
        return [(0, 1.0)] if dy > 0 else [(11, 1.0)]
    deg = math.degrees(math.atan2(dy, dx))
    return [(int((90 - deg) // 15), 1.0)]


@pytest.mark.parametrize("model", ["polygon", "grid"])
def test_field_free_world(model):
    world = World((0, 0, 40, 40), BUD, GOAL)
    field = field_for(world, shadow_model=model, sector_weighting="count")
    cells = {tuple(map(int, c)) for c in field.cells}
    assert cells == half_disk_cells()
    assert not field.shaded.any()
    assert field.shadows == []
    # Eq. 6 with K_L1 |T - B|^2 = 0.05 * 400 = 20.
    d2 = np.sum((field.cells - np.array(GOAL)) ** 2, axis=1)
    np.testing.assert_allclose(field.intensity, 20.0 / d2, rtol=1e-14)
    # Eq. 10 by hand: sum each cell's light into its sector(s).
    expected = np.zeros(SECTORS)
    for (i, j), li in zip(field.cells, field.intensity, strict=True):
        for k, w in sector_of_offset(i - BUD[0], j - BUD[1]):
            expected[k] += w * li
    np.testing.assert_allclose(field.sums, expected, rtol=1e-12)
    # Mirror-symmetric about the axis: the two sectors beside it tie and win.
    assert field.sums[5] == pytest.approx(field.sums[6], rel=1e-12)
    assert field.best in (5, 6)


def test_field_area_weighting():
    world = World((0, 0, 40, 40), BUD, GOAL)
    count = field_for(world, sector_weighting="count")
    area = field_for(world, sector_weighting="area")
    counts = np.zeros(SECTORS)
    for i, j in half_disk_cells():
        for k, w in sector_of_offset(i - BUD[0], j - BUD[1]):
            counts[k] += w
    # Each sector's area R^2 * (pi/12) / 2 = 100 pi / 24, over its cell count.
    np.testing.assert_allclose(area.sums, count.sums * (100 * math.pi / 24) / counts, rtol=1e-12)
    # Sector 1 (75 to 90 degrees) holds the 9 cells (10, 21..29) on the diameter, 6 with
    # dx = 1 (dy > tan 75 = 3.73: 4..9) and 2 with dx = 2 (dy > 7.46: 8, 9): 17, while
    # the sectors beside the axis hold 12.5; the weighting evens that out.
    assert counts[0] == counts[11] == 17
    assert counts[5] == counts[6] == 12.5


def test_field_area_weighting_counts_obstacle_cells_too():
    # The correction is for the lattice, not for obstacles: an obstacle cell still counts
    # in its sector's cell count, so a half-blocked sector is not scaled up.
    world = World((0, 0, 40, 40), BUD, GOAL, (Rectangle((15, 24), (3, 1)),))
    count = field_for(world, sector_weighting="count")
    area = field_for(world, sector_weighting="area")
    counts = np.zeros(SECTORS)
    for i, j in half_disk_cells():
        for k, w in sector_of_offset(i - BUD[0], j - BUD[1]):
            counts[k] += w
    np.testing.assert_allclose(area.sums, count.sums * (100 * math.pi / 24) / counts, rtol=1e-12)


@pytest.mark.parametrize("model", ["polygon", "grid"])
def test_field_obstacle_shadow_correction(model):
    # A 0.8 x 0.8 square on cell (15, 20): the conservative raster blocks that cell only
    # (its square [14.6, 15.4]^2 does not reach the neighbours' edges at 14.5 and 15.5).
    # Polygon model: lit from (30, 20) the silhouette runs through (15.4, +-0.4), so the
    # shadow is |y - 20| <= 0.4 (30 - x) / 14.6 (0.55 at the bud's x = 10): cells
    # (11..14, 20). Grid model (Eq. 7): line y = 20 from (15, 20) back to the diameter
    # x = 10, cells (10..14, 20), the bud itself being no blank cell.
    world = World((0, 0, 40, 40), BUD, GOAL, (Rectangle((15, 20), (0.8, 0.8)),))
    field = field_for(world, shadow_model=model, sector_weighting="count")
    cells = {tuple(map(int, c)): k for k, c in enumerate(field.cells)}
    assert (15, 20) not in cells
    assert set(cells) == half_disk_cells() - {(15, 20)}
    shaded = {c for c, k in cells.items() if field.shaded[k]}
    assert shaded == {(11, 20), (12, 20), (13, 20), (14, 20)}
    # Behind: Eq. 6 then Eq. 8 with K_L2 = 0.3: 0.7 * 20 / 18^2.
    assert field.intensity[cells[(12, 20)]] == pytest.approx(0.7 * 20 / 324, rel=1e-14)
    # Beside: plain Eq. 6, 20 / (18^2 + 1^2).
    assert field.intensity[cells[(12, 21)]] == pytest.approx(20 / 325, rel=1e-14)
    # The brightest sector (ties within 1e-12 go to the one nearest the axis, then at
    # random): here the obstacle and its shadow on the axis dim indices 5 and 6 below 4
    # and 7. Each loses half of (15, 20), 0.5 * 20 / 225 = 0.044, and 0.3 of half of
    # (11..14, 20), 0.15 * 20 * (1/361 + 1/324 + 1/289 + 1/256) = 0.040: 0.084 in all,
    # more than the free world's lead of sector 6 over sector 5 (1.421 - 1.384 = 0.037,
    # the Eq. 10 sums of test_field_free_world).
    assert field.li_max == pytest.approx(field.sums.max(), abs=1e-12)
    assert field.best in (4, 7)
    assert min(field.sums[4], field.sums[7]) > max(field.sums[5], field.sums[6])


@pytest.mark.parametrize("model", ["polygon", "grid"])
@pytest.mark.parametrize("weighting", ["count", "area"])
def test_field_best_sector_on_the_open_side(model, weighting):
    # A wall just left of the axis (x 9..19 at y = 23): the left sectors (indices 0-5,
    # theta > 0) lose cells and lie in its shadow, so the brightest is on the right.
    world = World((0, 0, 40, 40), BUD, GOAL, (Rectangle((14, 23), (10, 1)),))
    field = field_for(world, shadow_model=model, sector_weighting=weighting)
    assert field.best >= 6
    assert field.li_max == pytest.approx(field.sums.max(), abs=1e-12)
    assert field.sums[6] > field.sums[5]
    # The mirrored wall sends it to the left.
    mirrored = World((0, 0, 40, 40), BUD, GOAL, (Rectangle((14, 17), (10, 1)),))
    assert field_for(mirrored, shadow_model=model, sector_weighting=weighting).best <= 5


def test_field_plant_cells_are_not_blank():
    from pgpp_geo.pgpp.light import cell_keys

    world = World((0, 0, 40, 40), BUD, GOAL)
    p = PGPPParams()
    model = LightModel(world, Raster(world), p)
    plant = cell_keys(np.array([[11, 20], [12, 21]]))
    field = model.field(np.array(BUD), plant, np.random.default_rng(0))
    cells = {tuple(map(int, c)) for c in field.cells}
    assert cells == half_disk_cells() - {(11, 20), (12, 21)}


# --- grid (Eq. 7) against polygon shadows -------------------------------------------------

# Unit squares on cells: with the centre raster each blocks exactly its own cell, so both
# models see the same obstacles.
UNIT_OBSTACLES = [
    (18, 18), (18, 19), (19, 19), (22, 24), (23, 24), (24, 24), (24, 25),
    (26, 17), (15, 25), (27, 21), (20, 14), (30, 30), (12, 10),
]  # fmt: skip


def test_grid_and_polygon_shadows_agree_on_unit_squares():
    world = World(
        (0, 0, 50, 40), (5, 5), (40, 22), tuple(Rectangle(c, (1, 1)) for c in UNIT_OBSTACLES)
    )
    raster = Raster(world, 1.0, "center")
    models = {
        m: LightModel(world, raster, PGPPParams(shadow_model=m, raster_mode="center"))
        for m in ("grid", "polygon")
    }
    rng = np.random.default_rng(0)
    inter = union = compared = 0
    jaccards = []
    for i in range(5, 36, 2):
        for j in range(5, 36, 2):
            if (i, j) in UNIT_OBSTACLES:
                continue
            bud = np.array([i, j], float)
            half_disk = reference_half_disk(bud, polar_axis_angle(bud, np.array(world.goal)), 10)
            # Only buds whose range holds every square wholly or not at all: a square cut
            # by the range edge casts a polygon shadow while its centre cell is outside
            # the range, which Eq. 7 never sees.
            if any(s.intersects(half_disk) and not half_disk.contains(s) for s in world.shapes):
                continue
            sets = {}
            for m, model in models.items():
                f = model.field(np.array([i, j]), NO_PLANT, rng)
                sets[m] = {tuple(map(int, c)) for c in f.cells[f.shaded]}
            grid, poly = sets["grid"], sets["polygon"]
            if not grid | poly:
                continue
            compared += 1
            both = grid & poly
            # Eq. 7 follows the centre line of each cell's shadow; the polygon covers the
            # square's whole shadow: the grid set lies inside it, and what only the
            # polygon shades is next to a cell both shade.
            assert grid <= poly, (i, j)
            for c in grid ^ poly:
                assert any(max(abs(c[0] - b[0]), abs(c[1] - b[1])) <= 1 for b in both), (i, j)
            inter += len(both)
            union += len(grid | poly)
            jaccards.append(len(both) / len(grid | poly))
    # Measured: 78 buds compared, 729 grid and 860 polygon shaded cells, pooled Jaccard
    # 0.848, worst bud 0.667, median 0.860.
    assert compared >= 60
    assert inter / union > 0.8
    assert min(jaccards) > 0.6
