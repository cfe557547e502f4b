"""Steps 3-5 (paper Sects. 3.2-3.4): branching, auxin, growth vector and cell division.

Written per bud, for reading: the compiled kernel (:mod:`pgpp_geo.pgpp.kernel`) runs the same
steps for all buds at once and is held to these functions by ``tests/test_pgpp_kernel.py``;
the planner calls :func:`gravity_vector` itself.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pgpp_geo.pgpp.params import PGPPParams

__all__ = [
    "DIVISION_DEAD",
    "DIVISION_DONE",
    "DIVISION_REACHED",
    "auxin_concentration",
    "divide",
    "division_budget",
    "gravity_vector",
    "growth_end_cell",
    "growth_rate",
    "growth_vector",
    "should_branch",
]

DIVISION_DONE = "done"  # the bud grew its share of this iteration
DIVISION_DEAD = "dead"  # no free direction: the bud dies (Fig. 5c)
DIVISION_REACHED = "reached"  # a new cell reached the light


def should_branch(branch_age: int, params: PGPPParams, rng: np.random.Generator) -> bool:
    """Eq. 11 and P_Bran-off: branch when Age_Bud >= Age_Bran-off, with that probability."""
    if branch_age < params.branch_age_threshold:
        return False
    return bool(rng.random() < params.branch_probability)


def auxin_concentration(
    li_max: np.ndarray, age: np.ndarray, age_max: float, params: PGPPParams
) -> np.ndarray:
    """Eq. 13: the auxin concentration A_c of each bud.

    Parameters
    ----------
    li_max : (n,) float
        Each bud's brightest sector sum (Eq. 10).
    age : (n,) float
        Each bud's age.
    age_max : float
        The largest age among the live buds.

    Returns
    -------
    (n,) float
        ``K_a1 Li_max + K_a2 (Age_max - Age)`` while ``K_a1 Li_max`` is at most the best
        auxin point, ``AC_best + K_a2 (Age_max - Age)`` above it.
    """
    # K_a1 = 0 takes no light into account, also from a sector holding the light (Li = inf).
    li = np.asarray(li_max, dtype=float)
    light = np.where(params.auxin_light_coefficient == 0, 0.0, params.auxin_light_coefficient * li)
    transport = params.auxin_transport_coefficient * (age_max - np.asarray(age, dtype=float))
    return np.minimum(light, params.best_auxin) + transport


def growth_rate(auxin: np.ndarray, params: PGPPParams) -> np.ndarray:
    """Eq. 14: |G_L| from the auxin concentration, (n,) float -> (n,) float.

    Rises as ``K_G1 A_c + K_G2`` up to the best auxin point, then falls as
    ``K_G3 A_c + (G_rmax - K_G3 AC_best)``; a negative rate is taken as zero (the bud
    rests this iteration).
    """
    a = np.asarray(auxin, dtype=float)
    rising = params.rate_rise_slope * a + params.rate_rise_intercept
    falling = params.rate_fall_slope * a + (
        params.growth_rate_max - params.rate_fall_slope * params.best_auxin
    )
    return np.maximum(np.where(a <= params.best_auxin, rising, falling), 0.0)


def gravity_vector(
    start: np.ndarray,
    goal: np.ndarray,
    length: str = "unit",
    cell_size: float = 1.0,
    radius: float = 1.0,
) -> np.ndarray:
    """Eq. 15: G_R along (x_T - x_S, y_T - y_S), in cells; (2,) float.

    ``length`` (``PGPPParams.gravity_length``): ``"raw"`` is Eq. 15 as printed, the
    start-to-goal vector (``cell_size`` converts it to cells); ``"unit"`` its direction;
    ``"radius"`` its direction scaled to ``radius`` cells (R). A start on the goal gives 0.
    """
    g = np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)
    if length == "raw":
        return g / cell_size
    norm = float(np.hypot(*g))
    if norm == 0:
        return g
    return g / norm * (radius if length == "radius" else 1.0)


def growth_vector(
    light_direction: np.ndarray,
    light_rate: np.ndarray,
    gravity: np.ndarray,
    last: np.ndarray,
    params: PGPPParams,
) -> np.ndarray:
    """Eq. 12: G_New = K_n1 G_L + K_n2 G_R + K_n3 G_Last.

    Parameters
    ----------
    light_direction : (n, 2) float
        Unit vectors along each bud's brightest sector.
    light_rate : (n,) float
        |G_L| (Eq. 14).
    gravity : (2,) float
        G_R (Eq. 15).
    last : (n, 2) float
        Each bud's growth vector of the last iteration (zero for a new bud).

    Returns
    -------
    (n, 2) float
    """
    g_light = np.asarray(light_direction, float) * np.asarray(light_rate, float)[:, None]
    return (
        params.light_weight * g_light
        + params.gravity_weight * np.asarray(gravity, float)[None, :]
        + params.last_weight * np.asarray(last, float)
    )


def growth_end_cell(bud_cell: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """Eq. 16: the growth end cell, floor(x_B + rho_G cos(theta_G + alpha) + 0.5) per axis.

    ``bud_cell`` (2,) or (n, 2) int and ``vector`` G_New of the same shape, in cells;
    returns the end cells, int64 of that shape.
    """
    return np.floor(np.asarray(bud_cell) + np.asarray(vector) + 0.5).astype(np.int64)


def division_budget(start: np.ndarray, end: np.ndarray) -> int:
    """Most divisions one growth may take: |dx| + |dy|, every diagonal replaced by two steps.

    Fig. 5a grows max(|dx|, |dy|) cells; Fig. 5b, where obstacles force axis steps, grows
    up to |dx| + |dy| (its five-cell example becomes seven).
    """
    d = np.abs(np.asarray(end) - np.asarray(start))
    return int(d[0] + d[1])


def divide(
    start: tuple[int, int],
    end: tuple[int, int],
    preferred: np.ndarray,
    is_free: Callable[[int, int], bool],
    diagonal_ok: Callable[[int, int, int, int], bool],
    reached: Callable[[int, int], bool],
    slide: bool = False,
) -> tuple[list[tuple[int, int]], str]:
    """Cell division from ``start`` towards ``end`` (Sect. 3.4, Fig. 5).

    Each division steps to a neighbouring cell: along the axis of the larger remaining
    difference, diagonally once the two are equal (Fig. 5a). If that cell is not free, the
    other axis is taken (Fig. 5b): first towards ``end`` (or along ``preferred`` when the
    other difference is zero), then away. With no free direction the bud dies (Fig. 5c).
    Growth stops at ``end``, after :func:`division_budget` divisions, or when a new cell
    reaches the light.

    Parameters
    ----------
    start, end : (int, int)
        Current cell and growth end cell (Eq. 16).
    preferred : (2,) float
        The growth vector, to choose a side when the geometry does not.
    is_free : callable (i, j) -> bool
        True for a cell that is neither an obstacle nor part of the plant.
    diagonal_ok : callable (i, j, di, dj) -> bool
        Extra condition for a diagonal step from (i, j) (e.g. no corner clipping).
    reached : callable (i, j) -> bool
        True when the cell reaches the light.
    slide : bool
        Beyond the paper: when the three directions above are all blocked, try the other
        neighbours that still lead forwards (positive component along ``preferred``),
        most forward first, before the bud dies; it then slides along the obstacle.

    Returns
    -------
    cells : list of (int, int)
        The new cells, in order.
    outcome : str
        ``DIVISION_DONE``, ``DIVISION_DEAD`` or ``DIVISION_REACHED``.
    """
    i, j = start
    cells: list[tuple[int, int]] = []
    grown: set[tuple[int, int]] = set()  # this growth's own cells block it too
    budget = division_budget(np.array(start), np.array(end))
    side_x = 1 if preferred[0] >= 0 else -1
    side_y = 1 if preferred[1] >= 0 else -1
    while len(cells) < budget and (i, j) != tuple(end):
        dx, dy = end[0] - i, end[1] - j
        sx = (dx > 0) - (dx < 0)
        sy = (dy > 0) - (dy < 0)
        if abs(dx) > abs(dy):
            candidates = [(sx, 0), (0, sy or side_y), (0, -(sy or side_y))]
        elif abs(dy) > abs(dx):
            candidates = [(0, sy), (sx or side_x, 0), (-(sx or side_x), 0)]
        else:
            axis_first = [(sx, 0), (0, sy)]
            if abs(preferred[1]) > abs(preferred[0]):
                axis_first.reverse()
            candidates = [(sx, sy), *axis_first]
        if slide:
            candidates += _forward_moves(preferred, candidates)
        for di, dj in candidates:
            ni, nj = i + di, j + dj
            if (ni, nj) in grown or not is_free(ni, nj):
                continue
            if di and dj and not diagonal_ok(i, j, di, dj):
                continue
            break
        else:
            return cells, DIVISION_DEAD
        i, j = ni, nj
        cells.append((i, j))
        grown.add((i, j))
        if reached(i, j):
            return cells, DIVISION_REACHED
    return cells, DIVISION_DONE


# The eight neighbour steps.
_MOVES = [(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if a or b]


def _forward_moves(preferred: np.ndarray, taken: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Steps not in ``taken`` with a positive cosine to ``preferred``, largest first."""
    px, py = float(preferred[0]), float(preferred[1])
    cosine = {m: (m[0] * px + m[1] * py) / np.hypot(*m) for m in _MOVES if m not in taken}
    return sorted((m for m, c in cosine.items() if c > 0), key=lambda m: -cosine[m])
