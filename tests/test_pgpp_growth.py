"""PGPP steps 3-5 (Sects. 3.2-3.4): Eqs. 11-16 and the Fig. 5 cell division, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgpp_geo.pgpp.growth import (
    DIVISION_DEAD,
    DIVISION_DONE,
    DIVISION_REACHED,
    auxin_concentration,
    divide,
    division_budget,
    gravity_vector,
    growth_end_cell,
    growth_rate,
    growth_vector,
    should_branch,
)
from pgpp_geo.pgpp.params import PGPPParams

TABLE1 = PGPPParams()


# --- Eq. 11 -------------------------------------------------------------------------------


def test_should_branch_needs_the_age():
    rng = np.random.default_rng(0)
    # Age_Bud < Age_Bran-off = 8: never, even with P_Bran-off = 1.
    always = PGPPParams(branch_probability=1.0)
    assert not any(should_branch(7, always, rng) for _ in range(50))
    assert all(should_branch(8, always, rng) for _ in range(50))
    never = PGPPParams(branch_probability=0.0)
    assert not any(should_branch(100, never, rng) for _ in range(50))


def test_should_branch_probability():
    # P_Bran-off = 0.2 over 4000 draws: mean 800, sd sqrt(4000 * 0.2 * 0.8) = 25.3.
    rng = np.random.default_rng(1)
    hits = sum(should_branch(8, TABLE1, rng) for _ in range(4000))
    assert 800 - 5 * 25.3 < hits < 800 + 5 * 25.3


# --- Eq. 13 -------------------------------------------------------------------------------


def test_auxin_below_the_best_point():
    # K_a1 Li_max = 0.8 <= 2: A_c = 0.8 + K_a2 (Age_max - Age) = 0.8 + 0.1 * (10 - 3) = 1.5.
    got = auxin_concentration(np.array([0.8]), np.array([3.0]), 10.0, TABLE1)
    assert got[0] == pytest.approx(1.5, rel=1e-14)


def test_auxin_above_the_best_point():
    # K_a1 Li_max = 2.5 > 2: A_c = AC_best + transport = 2 + 0.1 * 7 = 2.7.
    got = auxin_concentration(np.array([2.5]), np.array([3.0]), 10.0, TABLE1)
    assert got[0] == pytest.approx(2.7, rel=1e-14)


def test_auxin_vectorised_with_coefficients():
    p = PGPPParams(auxin_light_coefficient=2.0, auxin_transport_coefficient=0.5, best_auxin=3)
    # Bud 1: 2 * 1.2 = 2.4 <= 3 -> 2.4 + 0.5 * (6 - 6) = 2.4.
    # Bud 2: 2 * 1.6 = 3.2 > 3 -> 3 + 0.5 * (6 - 2) = 5.
    # Bud 3: 2 * 1.5 = 3.0, on the edge: both branches give 3 -> 3 + 0.5 * 5 = 5.5.
    got = auxin_concentration(np.array([1.2, 1.6, 1.5]), np.array([6.0, 2.0, 1.0]), 6.0, p)
    np.testing.assert_allclose(got, [2.4, 5.0, 5.5], rtol=1e-14)


# --- Eq. 14 -------------------------------------------------------------------------------


def test_growth_rate_both_sides_of_the_best_point():
    # G_rmax = K_G1 * BAP + K_G2 = 3 (continuous). Rising: A + 1. Falling:
    # -1.5 A + (3 + 1.5 * 2) = -1.5 A + 6.
    #   A = 0 -> 1;  A = 1 -> 2;  A = 2 -> 3 (both branches);  A = 3 -> -4.5 + 6 = 1.5;
    #   A = 4 -> 0;  A = 5 -> -1.5, clamped to 0.
    got = growth_rate(np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0]), TABLE1)
    np.testing.assert_allclose(got, [1.0, 2.0, 3.0, 1.5, 0.0, 0.0], atol=1e-14)


def test_growth_rate_continuous_at_the_best_point():
    eps = 1e-9
    below, at, above = growth_rate(np.array([2 - eps, 2.0, 2 + eps]), TABLE1)
    assert at == pytest.approx(3.0, abs=1e-14)
    assert below == pytest.approx(3.0, abs=1e-8) and above == pytest.approx(3.0, abs=1e-8)
    assert below < at and above < at  # the best auxin point is the peak


def test_growth_rate_with_given_maximum():
    # G_rmax = 4: falling branch -1.5 A + (4 + 3) = -1.5 A + 7; A = 3 -> 2.5,
    # A = 2.5 -> 3.25; the rising branch still gives A = 1 -> 2 (Eq. 14 then jumps from 3
    # to 4 just above the best auxin point).
    p = PGPPParams(max_growth_rate=4.0)
    assert p.growth_rate_max == 4.0
    np.testing.assert_allclose(growth_rate(np.array([3.0, 2.5, 1.0]), p), [2.5, 3.25, 2.0])
    assert TABLE1.growth_rate_max == 3.0


# --- Eq. 15 -------------------------------------------------------------------------------


def test_gravity_vector_raw_unit_and_radius():
    # G_R = (x_T - x_S, y_T - y_S) = (3, 4) from (1, 2) to (4, 6); unit: (0.6, 0.8).
    start, goal = np.array([1.0, 2.0]), np.array([4.0, 6.0])
    np.testing.assert_allclose(gravity_vector(start, goal, "raw"), [3.0, 4.0])
    # In cells: on a grid of 0.5 the raw vector is twice as many cells long.
    np.testing.assert_allclose(gravity_vector(start, goal, "raw", cell_size=0.5), [6.0, 8.0])
    np.testing.assert_allclose(gravity_vector(start, goal, "unit"), [0.6, 0.8])
    np.testing.assert_allclose(gravity_vector(start, goal, "radius", radius=10), [6.0, 8.0])
    # circles-1: (110 - 7, 71 - 7) = (103, 64), |G_R| = sqrt(10609 + 4096) = sqrt(14705).
    g = gravity_vector(np.array([7.0, 7.0]), np.array([110.0, 71.0]), "unit")
    np.testing.assert_allclose(g, np.array([103.0, 64.0]) / math.sqrt(14705))


@pytest.mark.parametrize("length", ["raw", "unit", "radius"])
def test_gravity_vector_zero_stays_zero(length):
    g = gravity_vector(np.array([5.0, 5.0]), np.array([5.0, 5.0]), length, radius=10)
    np.testing.assert_array_equal(g, [0.0, 0.0])


# --- Eq. 12 -------------------------------------------------------------------------------


def test_growth_vector_weights():
    # K_n1 = 2, K_n2 = 0.1, K_n3 = 0.1 (Table 1).
    # Bud 1: 2 * 2 * (1, 0) + 0.1 * (0.6, 0.8) + 0.1 * (1, -1) = (4.16, -0.02).
    # Bud 2: 2 * 1.5 * (0, -1) + 0.1 * (0.6, 0.8) + 0.1 * (0, 0) = (0.06, -2.92).
    directions = np.array([[1.0, 0.0], [0.0, -1.0]])
    rates = np.array([2.0, 1.5])
    last = np.array([[1.0, -1.0], [0.0, 0.0]])
    got = growth_vector(directions, rates, np.array([0.6, 0.8]), last, TABLE1)
    np.testing.assert_allclose(got, [[4.16, -0.02], [0.06, -2.92]], atol=1e-14)


def test_growth_vector_other_weights():
    # K_n1 = 1, K_n2 = 0.5, K_n3 = 0.75 (< 1, or steps compound): 1 * 3 * (0.6, 0.8)
    # + 0.5 * (1, 0) + 0.75 * (0, 1) = (1.8 + 0.5, 2.4 + 0.75) = (2.3, 3.15).
    p = PGPPParams(light_weight=1.0, gravity_weight=0.5, last_weight=0.75)
    got = growth_vector(
        np.array([[0.6, 0.8]]), np.array([3.0]), np.array([1.0, 0.0]), np.array([[0.0, 1.0]]), p
    )
    np.testing.assert_allclose(got, [[2.3, 3.15]], atol=1e-14)


# --- Eq. 16 -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("bud", "vector", "end"),
    [
        ((3, 4), (2.4, -1.6), (5, 2)),  # floor(5.4 + 0.5) = 5, floor(2.4 + 0.5) = 2
        ((0, 0), (2.5, 0.5), (3, 1)),  # floor(3.0) = 3, floor(1.0) = 1
        ((0, 0), (-2.5, -0.5), (-2, 0)),  # floor(-2.0) = -2, floor(0.0) = 0
        ((0, 0), (-2.6, -0.6), (-3, -1)),  # floor(-2.1) = -3, floor(-0.1) = -1
        ((10, -5), (-0.4, 0.49), (10, -5)),  # floor(10.1) = 10, floor(-4.01) = -5
        ((0, 0), (2.4, -1.4), (2, -1)),  # floor(2.9) = 2; floor(-0.9) = -1
    ],
)
def test_growth_end_cell_eq16(bud, vector, end):
    # G_New counts cells (the growth vector follows the grid, docs/algorithm.md).
    got = growth_end_cell(np.array(bud), np.array(vector))
    assert tuple(int(v) for v in got) == end
    many = growth_end_cell(np.array([bud, bud]), np.array([vector, vector]))
    assert many.tolist() == [list(end), list(end)]


def test_division_budget():
    # |dx| + |dy|: Fig. 5a's (5, 2) step gives 7; (3, -1) -> (-2, 4) gives 5 + 5.
    assert division_budget(np.array([0, 0]), np.array([5, 2])) == 7
    assert division_budget(np.array([3, -1]), np.array([-2, 4])) == 10
    assert division_budget(np.array([3, 3]), np.array([3, 3])) == 0


# --- Fig. 5: cell division ----------------------------------------------------------------


def always(*_):
    return True


def never(*_):
    return False


def free_except(blocked):
    return lambda i, j: (i, j) not in blocked


def is_chain(start, cells):
    """Each cell an 8-neighbour of the one before, starting next to ``start``."""
    previous = start
    for c in cells:
        if max(abs(c[0] - previous[0]), abs(c[1] - previous[1])) != 1:
            return False
        previous = c
    return True


def test_divide_fig5a_free():
    # From (0, 0) to (5, 2): dx = 5 > dy = 2, so x steps until both differences are 2
    # (three steps), then two diagonals. Five divisions.
    cells, outcome = divide((0, 0), (5, 2), np.array([5.0, 2.0]), always, always, never)
    assert cells == [(1, 0), (2, 0), (3, 0), (4, 1), (5, 2)]
    assert outcome == DIVISION_DONE


def test_divide_fig5a_mirrored():
    # The same growth towards (-2, -5): y steps first (|dy| > |dx|), then diagonals.
    cells, outcome = divide((0, 0), (-2, -5), np.array([-2.0, -5.0]), always, always, never)
    assert cells == [(0, -1), (0, -2), (0, -3), (-1, -4), (-2, -5)]
    assert outcome == DIVISION_DONE


def test_divide_fig5b_obstacle_on_the_diagonal():
    # (4, 1) blocked. At (3, 0) the differences are equal (2, 2) but the diagonal is
    # blocked: the x axis goes first (the vector leans to x) -> (4, 0). At (4, 0),
    # dy = 2 > dx = 1: (4, 1) is blocked, the other direction x -> (5, 0), then y twice.
    # Seven divisions, |dx| + |dy| (the paper's five-step example becomes seven).
    blocked = {(4, 1)}
    cells, outcome = divide(
        (0, 0), (5, 2), np.array([5.0, 2.0]), free_except(blocked), always, never
    )
    assert cells == [(1, 0), (2, 0), (3, 0), (4, 0), (5, 0), (5, 1), (5, 2)]
    assert outcome == DIVISION_DONE
    assert len(cells) <= division_budget(np.array([0, 0]), np.array([5, 2]))
    assert not blocked & set(cells)
    assert is_chain((0, 0), cells)


def test_divide_fig5b_wall_across_the_axis():
    # A wall x = 2 for y in -1..1 in the way of (0, 0) -> (4, 0): the bud steps aside on
    # the side the vector leans to (+y) and climbs past the wall, and stays within
    # |dx| + |dy| = 4 divisions: it stops short of (4, 0).
    blocked = {(2, -1), (2, 0), (2, 1)}
    cells, outcome = divide(
        (0, 0), (4, 0), np.array([4.0, 0.5]), free_except(blocked), always, never
    )
    # (1, 0); at (1, 0) dx = 3: (2, 0) blocked -> +y (the vector's side) -> (1, 1);
    # dx = 3 > |dy| = 1: (2, 1) blocked -> y towards the end (0, -1) -> (1, 0) is the
    # growth's own cell -> away, (1, 2); then x -> (2, 2). Budget 4 reached.
    assert cells == [(1, 0), (1, 1), (1, 2), (2, 2)]
    assert outcome == DIVISION_DONE
    assert not blocked & set(cells)
    assert is_chain((0, 0), cells)


def test_divide_fig5c_boxed_in_dies():
    cells, outcome = divide((0, 0), (5, 2), np.array([5.0, 2.0]), never, always, never)
    assert cells == []
    assert outcome == DIVISION_DEAD


def test_divide_dies_in_a_dead_end():
    # Only (1, 0) and (2, 0) are free: two divisions, then no free direction.
    free = {(1, 0), (2, 0)}
    cells, outcome = divide(
        (0, 0), (5, 2), np.array([5.0, 2.0]), lambda i, j: (i, j) in free, always, never
    )
    assert cells == [(1, 0), (2, 0)]
    assert outcome == DIVISION_DEAD


def test_divide_never_revisits_its_own_cells():
    # A dead-end corridor (0, 1..3) off the start, towards (5, 0). is_free still says
    # True for the cells this growth made (the plant records them only afterwards):
    # at (0, 1) x and the way back (0, 0) are closed, so (0, 2); at (0, 2) the way back
    # (0, 1) is the growth's own cell, so (0, 3); at (0, 3) the only free neighbour is
    # its own (0, 2): dead, no cell twice.
    free = {(0, 1), (0, 2), (0, 3)}
    cells, outcome = divide(
        (0, 0), (5, 0), np.array([5.0, 0.0]), lambda i, j: (i, j) in free, always, never
    )
    assert cells == [(0, 1), (0, 2), (0, 3)]
    assert outcome == DIVISION_DEAD
    assert len(set(cells)) == len(cells)


def test_divide_stops_on_reaching_the_light():
    cells, outcome = divide(
        (0, 0), (5, 2), np.array([5.0, 2.0]), always, always, lambda i, j: (i, j) == (2, 0)
    )
    assert cells == [(1, 0), (2, 0)]
    assert outcome == DIVISION_REACHED


def test_divide_refused_diagonal_takes_axis_steps():
    # diagonal_ok refuses every diagonal (a corner to clip): (0, 0) -> (2, 2) goes
    # x (the vector does not lean to y), y, x, y: four divisions, |dx| + |dy|.
    cells, outcome = divide((0, 0), (2, 2), np.array([1.0, 1.0]), always, never, never)
    assert cells == [(1, 0), (1, 1), (2, 1), (2, 2)]
    assert outcome == DIVISION_DONE


def test_divide_axis_choice_follows_the_vector():
    # Equal differences with the diagonal blocked: the axis the vector leans to first.
    blocked = {(1, 1)}
    cells, _ = divide((0, 0), (1, 1), np.array([0.2, 1.0]), free_except(blocked), always, never)
    assert cells[0] == (0, 1)
    cells, _ = divide((0, 0), (1, 1), np.array([1.0, 0.2]), free_except(blocked), always, never)
    assert cells[0] == (1, 0)


def test_divide_zero_growth():
    cells, outcome = divide((3, 3), (3, 3), np.array([0.0, 0.0]), always, always, never)
    assert cells == [] and outcome == DIVISION_DONE


def test_divide_slide_takes_a_forward_diagonal_where_the_paper_dies():
    # From (0, 0) towards (3, 0): x is blocked, and so are both y steps. The paper's bud
    # dies (Fig. 5c); with slide it takes the forward neighbour closest to the vector
    # (3, 0.1): (1, 1), cosine 0.73, before (1, -1), cosine 0.68.
    blocked = {(1, 0), (0, 1), (0, -1)}
    preferred = np.array([3.0, 0.1])
    cells, outcome = divide((0, 0), (3, 0), preferred, free_except(blocked), always, never)
    assert (cells, outcome) == ([], DIVISION_DEAD)
    cells, outcome = divide(
        (0, 0), (3, 0), preferred, free_except(blocked), always, never, slide=True
    )
    assert cells[0] == (1, 1)
    assert outcome == DIVISION_DONE
    assert not blocked & set(cells)
    assert is_chain((0, 0), cells)


def test_divide_slide_never_steps_backwards():
    # Everything ahead and beside is blocked; only backward cells are free: even with
    # slide the bud dies rather than grow away from its growth vector.
    forward_or_side = {(1, -1), (1, 0), (1, 1), (0, 1), (0, -1)}
    cells, outcome = divide(
        (0, 0), (3, 0), np.array([3.0, 0.0]), free_except(forward_or_side), always, never,
        slide=True,
    )  # fmt: skip
    assert (cells, outcome) == ([], DIVISION_DEAD)
