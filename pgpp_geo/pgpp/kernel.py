"""Compiled PGPP (numba): steps 2-5 of every iteration, all buds at once, in one call.

:func:`grow` runs whole iterations: the light of every live bud (Eqs. 3-10, exact analytic
shadows of the true circles, rectangles and polygons), branching (Eq. 11), growth vectors
(Eqs. 12-15) and cell division (Eq. 16, Fig. 5); a bud that has not moved, with no plant cell
grown in its range since, keeps its last light (the same numbers, not computed again). It is
compiled once per machine (``cache=True`` keeps the machine code beside this file). Its references,
which the tests hold it to, are the readable per-bud code:
:meth:`pgpp_geo.pgpp.light.LightModel.field` with ``shadow_model="exact"`` (identical sector
sums), :func:`pgpp_geo.pgpp.growth.divide`, and the growth-vector functions of
:mod:`pgpp_geo.pgpp.growth`. The plan's generator is drawn here in the order those steps
draw it, so a seed gives the same plan with any light model.

The kernels read a local window of the grid (:class:`pgpp_geo.pgpp.plant.Plant` owns it):
``occupied[a, b]`` (int8, 1 = obstacle or off the grid) and ``index[a, b]`` (int64, the
plant cell there, -1 if none) describe cell ``window0 + (a, b)``. :func:`grow` checks at
the start of every iteration that the window and the arrays hold it, and returns ROOM
(with what it needs) otherwise, before it has drawn or changed anything.

Loading. Importing this module loads no numba: starting numba and reading its cache takes
0.5-1 s, several times a short plan's whole start. Every kernel is compiled (or read from
numba's cache) when one first runs under numba, all at once. :func:`grow`, the one kernel a
plan calls, also runs from an extension module built ahead of time (``numba.pycc``) for the
types of its arguments, in numba's cache folder: a process that finds it loads it in about
a millisecond and never imports numba. :func:`building_ahead` builds a missing one
(``pgpp_geo.pgpp.planner.load_kernels``, which the ``pgpp`` command calls first); anything
it does not cover (other argument types, no C compiler, ``NUMBA_DISABLE_JIT``) runs under
numba as before. The module is machine code of the same source by the same numba, for the
processor's x86-64 level: the same plans, tested against numba's own. The machinery is
:mod:`pgpp_geo.compiled`'s (this module's registry ``_KERNELS``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from pgpp_geo import compiled
from pgpp_geo.compiled import building_ahead
from pgpp_geo.geometry import exact
from pgpp_geo.geometry.exact import box_slack
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle, polygon_rings
from pgpp_geo.pgpp.params import BOUNDARY_EPS, SECTOR_WIDTH, SECTORS, TIE_EPS

if TYPE_CHECKING:
    from pgpp_geo.geometry.raster import Raster
    from pgpp_geo.geometry.world import World
    from pgpp_geo.pgpp.params import PGPPParams
    from pgpp_geo.pgpp.plant import Plant

__all__ = [
    "BUDGET",
    "DEAD",
    "DONE",
    "NO_LIVE_BUDS",
    "REACHED",
    "REACHED_LIGHT",
    "ROOM",
    "KernelObstacles",
    "LightKernel",
    "building_ahead",
    "fparams_for",
    "grow",
    "kernel_obstacles",
    "light_fields",
]


# Outcomes of one bud's division (growth.DIVISION_*).
DONE = 0
DEAD = 1
REACHED = 2

# What grow() returns.
BUDGET = 0  # the iterations asked for ran
REACHED_LIGHT = 1  # a new cell reached the light
NO_LIVE_BUDS = 2  # no live bud is left
ROOM = 3  # the window or the arrays must grow first (nothing of the iteration was done)

# Indices into fparams (floats) ...
F_CELL, F_RADIUS, F_LIGHT, F_SHADOW, F_AREA, F_BUCKET, F_BRANCH = range(7)
F_KA1, F_KA2, F_BAP, F_KG1, F_KG2, F_KG3, F_RATE_TOP, F_RATE_MAX = range(7, 15)
F_KN1, F_KN2, F_KN3, F_GRAVITY_X, F_GRAVITY_Y = range(15, 20)
F_ORIGIN_X, F_ORIGIN_Y, F_GOAL_X, F_GOAL_Y, F_TOLERANCE = range(20, 25)
F_START_X, F_START_Y, F_XMAX, F_YMAX, F_MARGIN = range(25, 30)
F_COUNT = 30
# ... iparams (ints) ...
I_AGE, I_TOP, I_DIAGONAL, I_SLIDE, I_REACH, I_NX, I_NY, I_RESPROUT = range(8)
I_CHORDS, I_SHORTCUT = range(8, 10)
I_COUNT = 10
# need[NEED_PATH] after REACHED_LIGHT: the points of the path written, or one of these.
NEED_PATH = 7
NEED_COUNT = 8
PATH_IN_DOUBT = -1  # a segment within rounding of an obstacle: the exact Python test decides
PATH_NO_ROOM = -2  # the path buffer is too small (or the path leaves the bucketed window)
# Verdicts of _segment_verdict.
FREE, BLOCKED, IN_DOUBT = 0, 1, 2
# exhausted_rule="resprout": dormant buds woken at once when every bud has died.
RESPROUT_BUDS = 4
# ... and counts, the running totals grow() updates.
C_PLANT, C_BUDS, C_ITERATIONS, C_BRANCHES, C_LIVE, C_GROWING = range(6)

# Most windows' buckets KernelObstacles keeps (each a few kB to a few MB on large worlds).
_BUCKET_CACHE = 64

# The eight neighbour steps in growth._MOVES order (stable tie order when sliding).
_MOVES = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if a or b], dtype=np.int64)

# -- loading (module notes; the machinery is pgpp_geo.compiled's) -----------------------------

# This module's kernels: its registry, numba cache folder and prebuilt modules (pgpp_*).
_KERNELS = compiled.Kernels(__name__, "pgpp", depends=("pgpp_geo.geometry.exact",))
_kernel = _KERNELS.kernel
_jit = _KERNELS.jit
_SOURCES = _KERNELS.sources
_type_key = compiled.type_key
_failed = compiled.failed


@_kernel(inline="always")
def _sector(theta: float) -> tuple[int, int, float]:
    """Eq. 9: (sector index, the second sector or -1, weight) of a cell at polar angle theta.

    A cell on a shared edge counts half in each neighbour (light.sector_sums).
    """
    u = (math.pi / 2 - theta) / SECTOR_WIDTH
    edge = math.floor(u + 0.5)
    if abs(u - edge) < BOUNDARY_EPS and 0 < edge < SECTORS:
        index = min(max(int(edge), 0), SECTORS - 1)
        return index, min(max(index - 1, 0), SECTORS - 1), 0.5
    return min(max(math.floor(u), 0), SECTORS - 1), -1, 1.0


# The segment-shape tests are geometry.exact's, compiled here: the same kernel as validation's
# and the optimum's, and the light's numpy reference (light.segments_meet). They run with this
# module's globals: the kernels they call are compiled here too (polygon_contains_at), and
# the constants they read are bound when numba starts.
_KERNELS.on_jit.append(lambda: {"VERTEX_ULPS": exact.VERTEX_ULPS, "_EPS": exact._EPS})
circle_meets_at = _kernel(inline="always")(exact.circle_meets_at)
rectangle_span_at = _kernel(inline="always")(exact.rectangle_span_at)
box_span_at = _kernel(inline="always")(exact.box_span_at)
box_meets_at = _kernel(inline="always")(exact.box_meets_at)
polygon_contains_at = _kernel()(exact.polygon_contains_at)
polygon_span_at = _kernel()(exact.polygon_span_at)


@_kernel()
def _bounding_disks(light, fparams):
    """Each obstacle's bounding disk (centre x, y, radius): circles, rectangles, polygons.

    For the rejections in :func:`_bud_light`: the radius is padded far above the rounding of
    either test. A polygon's disk is centred on its box, through its farthest vertex.
    """
    target, circles, rect_center, rect_half = light[1], light[3], light[4], light[6]
    bounds, poly_xs, poly_ys, poly_start = light[7], light[13], light[14], light[15]
    n_circles = len(circles)
    n_boxes = n_circles + len(rect_center)
    disks = np.empty((len(bounds), 3))
    scale = abs(target[0]) + abs(target[1]) + 8.0 * fparams[F_RADIUS]
    for k in range(len(disks)):
        if k < n_circles:
            x, y, rho = circles[k, 0], circles[k, 1], circles[k, 2]
        elif k < n_boxes:
            j = k - n_circles
            x, y = rect_center[j, 0], rect_center[j, 1]
            rho = math.hypot(rect_half[j, 0], rect_half[j, 1])
        else:
            j = k - n_boxes
            x, y = (bounds[k, 0] + bounds[k, 2]) / 2, (bounds[k, 1] + bounds[k, 3]) / 2
            rho = 0.0
            for v in range(poly_start[j], poly_start[j + 1]):
                rho = max(rho, math.hypot(poly_xs[v] - x, poly_ys[v] - y))
        disks[k, 0], disks[k, 1] = x, y
        disks[k, 2] = rho * (1.0 + 1e-6) + 1e-9 * (2.0 * (abs(x) + abs(y)) + scale + rho)
    return disks


@_kernel(inline="always")
def _towards_light(cx, cy, bx, by, ex, ey, qa, radius):
    """The segment from cell centre (cx, cy) towards the light, ``(ex, ey)`` (``qa`` its square).

    Up to where it leaves the bud's disk (or reaches the light inside it): ``(t, dx, dy)``,
    the segment is ``c + (dx, dy)``, ``t`` its share of the way to the light.
    """
    fx, fy = cx - bx, cy - by
    qb = 2.0 * (fx * ex + fy * ey)
    qc = fx * fx + fy * fy - radius * radius
    t = min((-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa), 1.0)
    return t, t * ex, t * ey


@_kernel(error_model="numpy")
def _polygon_shadows(bi, bj, light, fparams, disks, shaded):
    """Which cells of the bud on (bi, bj) a polygon shades: ``shaded`` (offsets,) bool.

    :func:`_bud_light`'s shadow test (the cell's segment towards the light meets the
    polygon), for every offset of the disk, the polygons whose box and bounding disk meet
    the bud's disk tested. Called before :func:`_bud_light` by its callers, on worlds with
    polygons: a call of a kernel inside it made it 12 % slower on worlds with none.
    """
    origin, target, offsets, bounds = light[0], light[1], light[2], light[7]
    poly_xs, poly_ys, poly_start = light[13:]
    n_boxes = len(light[3]) + len(light[4])
    cell_size, radius = fparams[F_CELL], fparams[F_RADIUS]
    bx = origin[0] + bi * cell_size
    by = origin[1] + bj * cell_size
    around = radius * (1.0 + 1e-6)
    candidates = np.empty(len(bounds) - n_boxes, dtype=np.int64)
    n_poly = 0
    for k in range(n_boxes, len(bounds)):
        if (
            bounds[k, 0] <= bx + radius
            and bounds[k, 2] >= bx - radius
            and bounds[k, 1] <= by + radius
            and bounds[k, 3] >= by - radius
            and (disks[k, 0] - bx) ** 2 + (disks[k, 1] - by) ** 2 <= (disks[k, 2] + around) ** 2
        ):
            candidates[n_poly] = k
            n_poly += 1
    for m in range(len(offsets)):
        shaded[m] = False
        cx = origin[0] + (bi + offsets[m, 0]) * cell_size
        cy = origin[1] + (bj + offsets[m, 1]) * cell_size
        ex, ey = target[0] - cx, target[1] - cy
        qa = ex * ex + ey * ey
        if qa == 0:
            continue
        t, dx, dy = _towards_light(cx, cy, bx, by, ex, ey, qa, radius)
        length = math.sqrt(qa)
        for w in range(n_poly):
            k = candidates[w]
            gx, gy = disks[k, 0] - cx, disks[k, 1] - cy  # as in _bud_light
            reach = disks[k, 2] * length
            along = gx * ex + gy * ey
            if abs(ex * gy - ey * gx) > reach or along < -reach or along > t * qa + reach:
                continue
            j = k - n_boxes
            t0, t1 = polygon_span_at(
                cx, cy, dx, dy, poly_xs, poly_ys, poly_start[j], poly_start[j + 1]
            )
            if t0 <= t1:
                shaded[m] = True
                break


@_kernel(error_model="numpy")
def _bud_light(
    bi, bj, occupied, plant, window0, light, fparams, stamp, candidates, stamp_value, sums, disks,
    tally, polygons, shaded,
):  # fmt: skip
    """Eqs. 3-10 for the bud on cell (bi, bj): fills ``sums`` (12,); returns (alpha, best).

    ``best`` is -1 when two sectors equally near the axis tie exactly (the caller breaks
    the tie with the generator, as light.best_sector does). ``disks``: _bounding_disks;
    ``tally`` (3, 12): work space. With ``polygons``, ``shaded`` (offsets,) bool holds the
    polygons' shadows (:func:`_polygon_shadows`); the circles and rectangles are tested here.
    """
    origin, target, offsets, circles, rect_center, rect_axes, rect_half, bounds = light[:8]
    bucket_origin, bucket_shape, bucket_start, bucket_items, angles = light[8:13]
    cell_size, radius = fparams[F_CELL], fparams[F_RADIUS]
    n_circles = len(circles)
    n_boxes = n_circles + len(rect_center)
    bx = origin[0] + bi * cell_size
    by = origin[1] + bj * cell_size
    alpha = math.atan2(target[1] - by, target[0] - bx)
    bud_d2 = (target[0] - bx) ** 2 + (target[1] - by) ** 2
    # A point of a lit cell's segment is no farther behind the bud, along the way to the
    # light, than the cell (<= R sin(BOUNDARY_EPS)): an obstacle all farther is no candidate.
    bud_distance = math.sqrt(bud_d2)
    behind = 1e-6 * radius
    # Every segment lies in the bud's disk (its ends do): an obstacle must meet the disk.
    around = radius * (1.0 + 1e-6)
    # Circles and rectangles whose box meets the bud's disk, from the buckets the disk's box
    # touches (polygons: _polygon_shadows).
    n_cand = 0
    size = fparams[F_BUCKET]
    q0 = max(math.floor((bx - radius - bucket_origin[0]) / size), 0)
    q1 = min(math.floor((bx + radius - bucket_origin[0]) / size), bucket_shape[0] - 1)
    r0 = max(math.floor((by - radius - bucket_origin[1]) / size), 0)
    r1 = min(math.floor((by + radius - bucket_origin[1]) / size), bucket_shape[1] - 1)
    for q in range(q0, q1 + 1):
        for r in range(r0, r1 + 1):
            bucket = q * bucket_shape[1] + r
            for e in range(bucket_start[bucket], bucket_start[bucket + 1]):
                k = bucket_items[e]
                if stamp[k] == stamp_value:
                    continue
                stamp[k] = stamp_value
                if (
                    bounds[k, 0] <= bx + radius
                    and bounds[k, 2] >= bx - radius
                    and bounds[k, 1] <= by + radius
                    and bounds[k, 3] >= by - radius
                    and (disks[k, 0] - bx) ** 2 + (disks[k, 1] - by) ** 2
                    <= (disks[k, 2] + around) ** 2
                    and not (
                        (disks[k, 0] - bx) * (target[0] - bx)
                        + (disks[k, 1] - by) * (target[1] - by)
                        < -(disks[k, 2] + behind) * bud_distance
                    )
                    and k < n_boxes
                ):
                    candidates[n_cand] = k
                    n_cand += 1
    main, extra, counted = tally[0], tally[1], tally[2]
    tally[:] = 0.0
    half_pi = math.pi / 2
    for m in range(len(offsets)):
        ci = bi + offsets[m, 0]
        cj = bj + offsets[m, 1]
        cx = origin[0] + ci * cell_size
        cy = origin[1] + cj * cell_size
        theta = angles[m] - alpha  # the offset's polar angle (light.offset_angles)
        if theta <= -math.pi:
            theta += 2 * math.pi
        elif theta > math.pi:
            theta -= 2 * math.pi
        if abs(theta) > half_pi + BOUNDARY_EPS:
            continue  # Eq. 5: outside the half disk
        index, second, weight = _sector(theta)
        counted[index] += weight
        if second >= 0:
            counted[second] += weight
        a = ci - window0[0]
        c = cj - window0[1]
        if a < 0 or c < 0 or a >= occupied.shape[0] or c >= occupied.shape[1]:
            continue  # beyond the window's ring around the grid: off the grid, no light
        if occupied[a, c] != 0 or plant[a, c] >= 0:
            continue  # only blank grids get light (Eq. 6)
        value = fparams[F_LIGHT] * bud_d2 / ((cx - target[0]) ** 2 + (cy - target[1]) ** 2)
        ex, ey = target[0] - cx, target[1] - cy
        qa = ex * ex + ey * ey
        if polygons and qa > 0 and shaded[m]:
            value = value * fparams[F_SHADOW]  # Eq. 8, in a polygon's shadow
        elif n_cand and qa > 0:
            # The segment from the cell towards the light, up to where it leaves the disk
            # (or reaches the light inside it): the cell is shaded iff the segment meets an
            # obstacle there, i.e. it lies in the shadow of the obstacle's part in range.
            t, dx, dy = _towards_light(cx, cy, bx, by, ex, ey, qa, radius)
            length = math.sqrt(qa)
            for w in range(n_cand):
                k = candidates[w]
                # The segment misses the obstacle's bounding disk: off its line, or all of it
                # before the segment's start or beyond its end.
                gx, gy = disks[k, 0] - cx, disks[k, 1] - cy
                reach = disks[k, 2] * length
                along = gx * ex + gy * ey
                if abs(ex * gy - ey * gx) > reach or along < -reach or along > t * qa + reach:
                    continue
                if k < n_circles:
                    hit = circle_meets_at(
                        cx - circles[k, 0], cy - circles[k, 1], dx, dy, circles[k, 2]
                    )
                else:
                    j = k - n_circles
                    u, h = rect_axes[j], rect_half[j]
                    t0, t1 = rectangle_span_at(
                        cx - rect_center[j, 0], cy - rect_center[j, 1], dx, dy,
                        u[0, 0], u[0, 1], u[1, 0], u[1, 1], h[0], h[1],
                    )  # fmt: skip
                    hit = t0 <= t1
                if hit:
                    value = value * fparams[F_SHADOW]  # Eq. 8, once per cell
                    break
        if second >= 0:
            main[index] += 0.5 * value
            extra[second] += 0.5 * value
        else:
            main[index] += value
    area = fparams[F_AREA]
    best_value = -math.inf
    for s in range(SECTORS):
        value = main[s] + extra[s]
        if area > 0:
            value = value * (area / counted[s]) if counted[s] > 0 else value * 0.0
        sums[s] = value
        best_value = max(best_value, value)
    # Brightest sector; ties go to the one nearest the polar axis (light.best_sector).
    best = -1
    nearest = math.inf
    ties = 0
    for s in range(SECTORS):
        if sums[s] >= best_value - TIE_EPS:
            off_axis = abs(math.pi / 2 - (s + 0.5) * SECTOR_WIDTH)
            if off_axis < nearest - TIE_EPS:
                nearest, best, ties = off_axis, s, 1
            elif off_axis <= nearest + TIE_EPS:
                ties += 1
    return alpha, best if ties == 1 else -1


@_kernel()
def _tie_break(sums, rng):
    """light.best_sector for an exact tie: one of the tied sectors nearest the axis."""
    best_value = sums.max()
    top = np.flatnonzero(sums >= best_value - TIE_EPS)
    nearest = np.abs(math.pi / 2 - (top + 0.5) * SECTOR_WIDTH)
    top = top[nearest <= nearest.min() + TIE_EPS]
    return top[rng.integers(0, len(top))]  # as rng.choice(top)


@_kernel(error_model="numpy")
def light_fields(cells, occupied, plant, window0, light, fparams, sums_out, alpha_out, best_out):
    """Step 2 for the buds on ``cells`` (n, 2) int64: Eqs. 3-10, exact shadows.

    Parameters
    ----------
    cells : (n, 2) int64
    occupied, plant, window0
        The local window (module notes); it covers the buds' ranges.
    light : tuple
        :meth:`LightKernel.light_inputs`.
    fparams : (F_COUNT,) float
    sums_out : (n, 12) float
        Eq. 10 sector sums (area-weighted or raw), the paper's sector 1 first.
    alpha_out : (n,) float
        Polar axis angles (Eq. 3).
    best_out : (n,) int64
        Brightest sector, -1 for an exact tie the caller breaks.
    """
    n_obstacles = len(light[7])
    stamp = np.full(n_obstacles, -1, dtype=np.int64)
    candidates = np.empty(n_obstacles, dtype=np.int64)
    disks = _bounding_disks(light, fparams)
    tally = np.empty((3, SECTORS))
    polygons = len(light[15]) > 1
    shaded = np.empty(len(light[2]), dtype=np.bool_)
    for b in range(len(cells)):
        if polygons:
            _polygon_shadows(cells[b, 0], cells[b, 1], light, fparams, disks, shaded)
        alpha_out[b], best_out[b] = _bud_light(
            cells[b, 0], cells[b, 1], occupied, plant, window0, light, fparams, stamp,
            candidates, b, sums_out[b], disks, tally, polygons, shaded,
        )  # fmt: skip


@_kernel()
def _add_forward_moves(candidates, px, py):
    """Append to ``candidates[:3]`` the other steps leading forwards, most forward first.

    As growth._forward_moves: a positive cosine to (px, py), ties in _MOVES order.
    """
    n = 3
    cosines = np.empty(len(candidates))
    for m in range(8):
        a, b = _MOVES[m, 0], _MOVES[m, 1]
        taken = False
        for c in range(3):
            if candidates[c, 0] == a and candidates[c, 1] == b:
                taken = True
        cosine = (a * px + b * py) / math.hypot(a, b)
        if taken or not cosine > 0:
            continue
        k = n  # insertion that keeps equal cosines in _MOVES order
        while k > 3 and cosines[k - 1] < cosine:
            candidates[k, 0], candidates[k, 1] = candidates[k - 1, 0], candidates[k - 1, 1]
            cosines[k] = cosines[k - 1]
            k -= 1
        candidates[k, 0], candidates[k, 1] = a, b
        cosines[k] = cosine
        n += 1
    return n


@_kernel()
def _divide(bud, end_i, end_j, px, py, state, fparams, iparams, candidates):
    """Fig. 5 for one bud from its cell to the end cell (growth.divide); returns (outcome, cells).

    New cells join the plant at once, so they block the rest of this growth too.
    """
    bud_cell, bud_age = state[0], state[1]
    cells, parent, grower, knot, occupied, index, window0, counts, reach_cells = state[7:]
    i, j = bud_cell[bud, 0], bud_cell[bud, 1]
    budget = abs(end_i - i) + abs(end_j - j)
    side_x = 1 if px >= 0 else -1
    side_y = 1 if py >= 0 else -1
    previous = index[i - window0[0], j - window0[1]]
    n_plant = counts[C_PLANT]
    grown = 0
    outcome = DONE
    while grown < budget and (i != end_i or j != end_j):
        dx, dy = end_i - i, end_j - j
        sx = (dx > 0) - (dx < 0)
        sy = (dy > 0) - (dy < 0)
        if abs(dx) > abs(dy):
            oy = sy if sy != 0 else side_y
            candidates[0, 0], candidates[0, 1] = sx, 0
            candidates[1, 0], candidates[1, 1] = 0, oy
            candidates[2, 0], candidates[2, 1] = 0, -oy
        elif abs(dy) > abs(dx):
            ox = sx if sx != 0 else side_x
            candidates[0, 0], candidates[0, 1] = 0, sy
            candidates[1, 0], candidates[1, 1] = ox, 0
            candidates[2, 0], candidates[2, 1] = -ox, 0
        else:
            candidates[0, 0], candidates[0, 1] = sx, sy
            if abs(py) > abs(px):
                candidates[1, 0], candidates[1, 1] = 0, sy
                candidates[2, 0], candidates[2, 1] = sx, 0
            else:
                candidates[1, 0], candidates[1, 1] = sx, 0
                candidates[2, 0], candidates[2, 1] = 0, sy
        n_cand = _add_forward_moves(candidates, px, py) if iparams[I_SLIDE] else 3
        chosen = -1
        for c in range(n_cand):
            di, dj = candidates[c, 0], candidates[c, 1]
            a, b = i + di - window0[0], j + dj - window0[1]
            if occupied[a, b] != 0 or index[a, b] >= 0:
                continue  # an obstacle or a plant cell (the plant's or this growth's)
            if (
                iparams[I_DIAGONAL]
                and di != 0
                and dj != 0
                and (occupied[a, j - window0[1]] != 0 or occupied[i - window0[0], b] != 0)
            ):
                continue  # centre raster: a diagonal must not cut an obstacle's corner
            chosen = c
            break
        if chosen < 0:
            outcome = DEAD
            break
        i += candidates[chosen, 0]
        j += candidates[chosen, 1]
        index[i - window0[0], j - window0[1]] = n_plant
        cells[n_plant, 0], cells[n_plant, 1] = i, j
        parent[n_plant] = previous
        grower[n_plant] = bud
        knot[n_plant] = False
        previous = n_plant
        n_plant += 1
        grown += 1
        x = fparams[F_ORIGIN_X] + i * fparams[F_CELL] - fparams[F_GOAL_X]
        y = fparams[F_ORIGIN_Y] + j * fparams[F_CELL] - fparams[F_GOAL_Y]
        if math.sqrt(x * x + y * y) <= fparams[F_TOLERANCE]:
            for r in range(len(reach_cells)):
                if reach_cells[r, 0] == i and reach_cells[r, 1] == j:
                    outcome = REACHED
            if outcome == REACHED:
                break
    if grown:
        knot[previous] = True
        bud_cell[bud, 0], bud_cell[bud, 1] = i, j
        bud_age[bud] += grown
    counts[C_PLANT] = n_plant
    return outcome, grown


@_kernel()
def _room(state, fparams, iparams, scratch, need, n_live):
    """Whether the window and the arrays hold a whole iteration of the ``n_live`` buds.

    When not, ``need`` gets the window box (i0, j0, i1, j1) and the bud, cell and scratch
    capacities the iteration needs, and nothing of it has been done yet.
    """
    bud_cell, bud_last = state[0], state[5]
    cells, occupied, window0, counts = state[7], state[11], state[13], state[14]
    live = scratch[0]
    # A growth moves at most |dx| + |dy| <= sqrt(2) |G_New| + 1 cells, and |G_New| is at most
    # K_n1 G_max + K_n2 |G_R| + K_n3 |G_Last| (Eqs. 12, 14, 16).
    last = 0.0
    for r in range(n_live):
        b = live[r]
        last = max(last, math.hypot(bud_last[b, 0], bud_last[b, 1]))
    bound = (
        fparams[F_KN1] * fparams[F_RATE_MAX]
        + fparams[F_KN2] * math.hypot(fparams[F_GRAVITY_X], fparams[F_GRAVITY_Y])
        + fparams[F_KN3] * last
    )
    margin = max(iparams[I_REACH], math.ceil(math.sqrt(2.0) * bound) + 2)
    i0 = j0 = np.iinfo(np.int64).max
    i1 = j1 = np.iinfo(np.int64).min
    for r in range(n_live):
        b = live[r]
        i0, i1 = min(i0, bud_cell[b, 0] - margin), max(i1, bud_cell[b, 0] + margin)
        j0, j1 = min(j0, bud_cell[b, 1] - margin), max(j1, bud_cell[b, 1] + margin)
    # Off the grid everything is blocked: the window needs no more than one ring of it.
    i0, j0 = max(i0, -1), max(j0, -1)
    i1, j1 = min(i1, iparams[I_NX]), min(j1, iparams[I_NY])
    n_buds, n_plant = counts[C_BUDS], counts[C_PLANT]
    need[0], need[1], need[2], need[3] = i0, j0, i1, j1
    need[4] = n_buds + n_live
    need[5] = n_plant + 2 * n_live * 2 * margin
    need[6] = 2 * n_live
    return (
        i0 >= window0[0]
        and j0 >= window0[1]
        and i1 < window0[0] + occupied.shape[0]
        and j1 < window0[1] + occupied.shape[1]
        and need[4] <= len(bud_last)
        and need[5] <= len(cells)
        and need[6] <= len(scratch[1])
    )


# -- step 6 in the kernel: the path read back, its chords and its shortcuts ------------------


@_kernel()
def _polygon_verdict(ax, ay, bx, by, xs, ys, start, stop, m):
    """FREE, BLOCKED or IN_DOUBT for the segment a -> b against the polygon ``xs[start:stop]``.

    :func:`_segment_verdict`'s filter on the polygon's edges: an edge whose box, grown by
    ``m``, misses the segment's box, or with one of the two wholly farther than ``m`` from
    the other's line, is farther than ``m`` from the segment; a segment and an edge whose
    ends all lie farther than ``m`` on either side of the other's line cross at a point
    inside both, where the segment enters the polygon (BLOCKED). With every edge farther
    than ``m``, the segment is wholly inside or outside, as its start is. Anything else is
    IN_DOUBT. Each side is a cross product against ``m`` times a length, far above its
    rounding.
    """
    dx, dy = bx - ax, by - ay
    lo_x, hi_x = min(ax, bx) - m, max(ax, bx) + m
    lo_y, hi_y = min(ay, by) - m, max(ay, by) + m
    md = m * math.sqrt(dx * dx + dy * dy)
    verdict = FREE
    for k in range(start, stop):
        j = k + 1 if k + 1 < stop else start
        x0, y0, x1, y1 = xs[k], ys[k], xs[j], ys[j]
        if max(x0, x1) < lo_x or min(x0, x1) > hi_x or max(y0, y1) < lo_y or min(y0, y1) > hi_y:
            continue
        ex, ey = x1 - x0, y1 - y0
        me = m * math.hypot(ex, ey)
        sa = ex * (ay - y0) - ey * (ax - x0)  # the segment's ends against the edge's line
        sb = ex * (by - y0) - ey * (bx - x0)
        s0 = dx * (y0 - ay) - dy * (x0 - ax)  # the edge's ends against the segment's line
        s1 = dx * (y1 - ay) - dy * (x1 - ax)
        if (
            (sa > me and sb > me)
            or (sa < -me and sb < -me)
            or (s0 > md and s1 > md)
            or (s0 < -md and s1 < -md)
        ):
            continue
        if ((sa > me and sb < -me) or (sa < -me and sb > me)) and (
            (s0 > md and s1 < -md) or (s0 < -md and s1 > md)
        ):
            return BLOCKED
        verdict = IN_DOUBT
    if verdict == FREE and polygon_contains_at(ax, ay, xs, ys, start, stop):
        return BLOCKED
    return verdict


@_kernel()
def _segment_verdict(ax, ay, bx, by, light, fparams, cover):
    """FREE, BLOCKED or IN_DOUBT for the closed segment a -> b against the exact shapes.

    The plain-float filter of :mod:`pgpp_geo.geometry.bucket_grid`: an obstacle decides when the
    segment is farther than ``fparams[F_MARGIN]`` from its boundary, on either side (both
    computations are within a few ulps of the truth), so FREE and BLOCKED are the exact
    test's verdicts; a segment within the margin of a boundary, a segment of one point or
    an end outside ``cover`` (x0, y0, x1, y1: where the light's buckets hold every obstacle)
    is IN_DOUBT, for the exact test to decide. Both ends in the closed bounds, as there.
    """
    if not (
        fparams[F_ORIGIN_X] <= ax <= fparams[F_XMAX]
        and fparams[F_ORIGIN_Y] <= ay <= fparams[F_YMAX]
        and fparams[F_ORIGIN_X] <= bx <= fparams[F_XMAX]
        and fparams[F_ORIGIN_Y] <= by <= fparams[F_YMAX]
    ):
        return BLOCKED
    if not (
        cover[0] <= min(ax, bx)
        and max(ax, bx) <= cover[2]
        and cover[1] <= min(ay, by)
        and max(ay, by) <= cover[3]
    ):
        return IN_DOUBT
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    if dd == 0.0:
        return IN_DOUBT
    circles, rect_center, rect_axes, rect_half = light[3], light[4], light[5], light[6]
    bucket_origin, shape, start, items = light[8], light[9], light[10], light[11]
    poly_xs, poly_ys, poly_start = light[13], light[14], light[15]
    size, m = fparams[F_BUCKET], fparams[F_MARGIN]
    n_circles = len(circles)
    n_boxes = n_circles + len(rect_center)
    verdict = FREE
    # Columns of buckets from the end with the smaller x; in each, the rows its slab of x
    # covers, widened by the margin so that rounding never skips a bucket.
    if dx >= 0.0:
        sx, sy, ex, step_x, step_y = ax, ay, bx, dx, dy
    else:
        sx, sy, ex, step_x, step_y = bx, by, ax, -dx, -dy
    last_x, last_y = shape[0] - 1, shape[1] - 1
    first = min(max(math.floor((sx - m - bucket_origin[0]) / size), 0), last_x)
    last = min(max(math.floor((ex + m - bucket_origin[0]) / size), 0), last_x)
    for col in range(first, last + 1):
        t0, t1 = 0.0, 1.0
        if step_x != 0.0 and first != last:
            if col != first:
                t0 = max((bucket_origin[0] + col * size - m - sx) / step_x, 0.0)
            if col != last:
                t1 = min((bucket_origin[0] + (col + 1) * size + m - sx) / step_x, 1.0)
        y_lo, y_hi = sy + t0 * step_y, sy + t1 * step_y
        if y_lo > y_hi:
            y_lo, y_hi = y_hi, y_lo
        row_lo = min(max(math.floor((y_lo - m - bucket_origin[1]) / size), 0), last_y)
        row_hi = min(max(math.floor((y_hi + m - bucket_origin[1]) / size), 0), last_y)
        for bucket in range(col * shape[1] + row_lo, col * shape[1] + row_hi + 1):
            for e in range(start[bucket], start[bucket + 1]):
                k = items[e]
                if k < n_circles:
                    fx, fy, r = ax - circles[k, 0], ay - circles[k, 1], circles[k, 2]
                    t = min(max(-(fx * dx + fy * dy) / dd, 0.0), 1.0)
                    gx, gy = fx + t * dx, fy + t * dy
                    g2 = gx * gx + gy * gy
                    if g2 > (r + m) * (r + m):
                        continue
                    if r > m and g2 < (r - m) * (r - m):
                        return BLOCKED
                    verdict = IN_DOUBT
                elif k < n_boxes:
                    j = k - n_circles
                    fx, fy = ax - rect_center[j, 0], ay - rect_center[j, 1]
                    u, v = rect_axes[j, 0], rect_axes[j, 1]
                    px, py = u[0] * fx + u[1] * fy, v[0] * fx + v[1] * fy
                    qx, qy = u[0] * dx + u[1] * dy, v[0] * dx + v[1] * dy
                    hx, hy = rect_half[j, 0], rect_half[j, 1]
                    if not box_meets_at(px, py, qx, qy, hx + m, hy + m):
                        continue
                    if hx > m and hy > m and box_meets_at(px, py, qx, qy, hx - m, hy - m):
                        return BLOCKED
                    verdict = IN_DOUBT
                else:
                    j = k - n_boxes
                    found = _polygon_verdict(
                        ax, ay, bx, by, poly_xs, poly_ys, poly_start[j], poly_start[j + 1], m
                    )
                    if found == BLOCKED:
                        return BLOCKED
                    if found == IN_DOUBT:
                        verdict = IN_DOUBT
    return verdict


@_kernel()
def _finish_path(row, state, light, fparams, iparams, path):
    """Step 6 for the cell ``row`` that reached the light, as ``PGPPPlanner._path_to`` does it.

    The same steps as that Python method: the cell centres from the seed through the parents, the
    chords between growth points where free (``iparams[I_CHORDS]``), the start and the goal at the
    ends, then the galloping shortcuts of :func:`pgpp_geo.planning.smoothing.shortcut_path`
    (``iparams[I_SHORTCUT]``). Writes the points to ``path`` and returns their number, or
    PATH_IN_DOUBT / PATH_NO_ROOM, and the caller does it in Python.
    """
    cells, parent, knot = state[7], state[8], state[10]
    occupied, window0 = state[11], state[13]
    n = 0
    r = row
    while r >= 0:
        n += 1
        r = parent[r]
    if n + 2 > len(path):
        return PATH_NO_ROOM
    cs, ox, oy = fparams[F_CELL], fparams[F_ORIGIN_X], fparams[F_ORIGIN_Y]
    # Where the light's buckets hold every obstacle (LightKernel.light_inputs' box).
    cover = np.empty(4)
    cover[0] = ox + window0[0] * cs - cs
    cover[1] = oy + window0[1] * cs - cs
    cover[2] = ox + (window0[0] + occupied.shape[0]) * cs + cs
    cover[3] = oy + (window0[1] + occupied.shape[1]) * cs + cs
    lineage = np.empty(n, dtype=np.int64)
    r = row
    for k in range(n - 1, -1, -1):
        lineage[k] = r
        r = parent[r]
    points = np.empty((n, 2))
    for k in range(n):
        points[k, 0] = ox + cells[lineage[k], 0] * cs  # Raster.cell_centers
        points[k, 1] = oy + cells[lineage[k], 1] * cs
    m = 0  # points kept in path[1:]
    path[0, 0], path[0, 1] = points[0, 0], points[0, 1]
    if iparams[I_CHORDS]:
        a = 0
        for b in range(1, n):
            if not (knot[lineage[b]] or b == n - 1):
                continue
            verdict = _segment_verdict(
                points[a, 0], points[a, 1], points[b, 0], points[b, 1], light, fparams, cover
            )
            if verdict == IN_DOUBT:
                return PATH_IN_DOUBT
            for c in range(b if verdict == FREE else a + 1, b + 1):
                m += 1
                path[m, 0], path[m, 1] = points[c, 0], points[c, 1]
            a = b
    else:
        for c in range(1, n):
            m += 1
            path[m, 0], path[m, 1] = points[c, 0], points[c, 1]
    count = m + 1
    if not (path[0, 0] == fparams[F_START_X] and path[0, 1] == fparams[F_START_Y]):
        for c in range(count - 1, -1, -1):
            path[c + 1, 0], path[c + 1, 1] = path[c, 0], path[c, 1]
        path[0, 0], path[0, 1] = fparams[F_START_X], fparams[F_START_Y]
        count += 1
    if not (path[count - 1, 0] == fparams[F_GOAL_X] and path[count - 1, 1] == fparams[F_GOAL_Y]):
        path[count, 0], path[count, 1] = fparams[F_GOAL_X], fparams[F_GOAL_Y]
        count += 1
    if not iparams[I_SHORTCUT] or count <= 2:
        return count
    # smoothing.shortcut_path: from each kept vertex, gallop then bisect.
    kept = 1  # path[:kept] are the kept vertices, path[i] the last of them
    i = 0
    while i < count - 1:
        seen, step = i + 1, 1
        while seen + step < count:
            verdict = _segment_verdict(
                path[i, 0], path[i, 1], path[seen + step, 0], path[seen + step, 1], light,
                fparams, cover,
            )  # fmt: skip
            if verdict == IN_DOUBT:
                return PATH_IN_DOUBT
            if verdict != FREE:
                break
            seen += step
            step *= 2
        hidden = min(seen + step, count)
        while hidden - seen > 1:
            mid = (seen + hidden) // 2
            verdict = _segment_verdict(
                path[i, 0], path[i, 1], path[mid, 0], path[mid, 1], light, fparams, cover
            )
            if verdict == IN_DOUBT:
                return PATH_IN_DOUBT
            if verdict == FREE:
                seen = mid
            else:
                hidden = mid
        # Kept vertices go to the front: path[kept] is at or before path[seen], so no
        # vertex still to be read is overwritten.
        path[kept, 0], path[kept, 1] = path[seen, 0], path[seen, 1]
        kept += 1
        i = seen
    return kept


@_kernel(error_model="numpy", prebuilt=True)
def grow(state, light, fparams, iparams, rng, iterations, given, scratch, need, path):
    """Steps 2-5 of PGPP for up to ``iterations`` iterations (paper Fig. 2).

    Parameters
    ----------
    state : tuple
        :meth:`pgpp_geo.pgpp.plant.Plant.kernel_state`: the buds' and cells' arrays, the
        window and ``counts`` (plant cells, buds, iterations, branches, live and growing
        buds of the last iteration), all updated in place.
    light : tuple
        :meth:`LightKernel.light_inputs`.
    fparams : (F_COUNT,) float
    iparams : (I_COUNT,) int64
    rng : numpy.random.Generator
        The plan's generator: branching (Eq. 11), the inherited sector and exact ties draw
        from it in the order the reference planner does.
    iterations : int
        Most iterations to run in this call.
    given : bool
        Step 2's light was computed by the caller (a reference light model) for the live
        buds: ``scratch`` rows 3-5 (sums, alpha, best) hold it; then ``iterations`` is 1.
    scratch : tuple
        Work and output arrays of the last iteration: live buds, growing buds (in order),
        the row of each growing bud's light, sums (rows of the live buds), alpha, best,
        sector, auxin, rate, growth vector, outcome, new cells, the cell each grew from and
        its G_Last before the growth.
    need : (NEED_COUNT,) int64
        Filled when the call returns ROOM (see :func:`_room`); with REACHED_LIGHT,
        ``need[NEED_PATH]`` is what :func:`_finish_path` returned.
    path : (m, 2) float
        With REACHED_LIGHT, step 6's path in its first ``need[NEED_PATH]`` rows.

    Returns
    -------
    code : int
        REACHED_LIGHT, NO_LIVE_BUDS, ROOM (the caller makes room and calls again) or
        BUDGET (``iterations`` ran).
    row : int
        With REACHED_LIGHT, the plant cell that reached the light.
    """
    bud_cell, bud_age, bud_alive, bud_parent, bud_origin, bud_last, bud_inherited = state[:7]
    occupied, index, window0, counts = state[11], state[12], state[13], state[14]
    live, growing, rows, sums, alpha, best = scratch[:6]
    sector, auxin, rate, vectors, outcome, grown, from_cells, previous = scratch[6:]
    n_obstacles = len(light[7])
    stamp = np.full(n_obstacles, -1, dtype=np.int64)
    obstacle_list = np.empty(n_obstacles, dtype=np.int64)
    disks = _bounding_disks(light, fparams)
    tally = np.empty((3, SECTORS))
    polygons = len(light[15]) > 1
    shaded = np.empty(len(light[2]), dtype=np.bool_)
    candidates = np.empty((11, 2), dtype=np.int64)
    mids = math.pi / 2 - (np.arange(SECTORS) + 0.5) * SECTOR_WIDTH
    top_count = iparams[I_TOP]
    # Each bud's last light in this call: its cell, the result, and the plant cells it saw.
    # The light is a function of the bud's cell and the plant cells in its disk only, so a
    # bud that has not moved, with no cell grown in its disk since, gets the same light.
    n_capacity = len(bud_last)
    lit_cell = np.empty((n_capacity, 2), dtype=np.int64)
    lit_sums = np.empty((n_capacity, SECTORS))
    lit_alpha = np.empty(n_capacity)
    lit_best = np.empty(n_capacity, dtype=np.int64)
    lit_plant = np.full(n_capacity, -1, dtype=np.int64)  # plant cells then; -1: not lit
    offsets = light[2]
    reach = 0
    for m in range(len(offsets)):
        reach = max(reach, abs(offsets[m, 0]), abs(offsets[m, 1]))
    for _ in range(iterations):
        n_live = 0
        for b in range(counts[C_BUDS]):
            if bud_alive[b]:
                live[n_live] = b
                n_live += 1
        if n_live == 0 and iparams[I_RESPROUT]:
            if not _room_to_resprout(state, scratch, need):
                return ROOM, -1
            n_live = _resprout(state, fparams, iparams, live)
        counts[C_LIVE] = n_live
        if n_live == 0:
            return NO_LIVE_BUDS, -1
        if not _room(state, fparams, iparams, scratch, need, n_live):
            return ROOM, -1
        counts[C_ITERATIONS] += 1
        # Step 2: light in every live bud's reference range.
        if not given:
            n_plant = counts[C_PLANT]
            for r in range(n_live):
                b = live[r]
                i, j = bud_cell[b, 0], bud_cell[b, 1]
                if (
                    lit_plant[b] >= 0
                    and lit_cell[b, 0] == i
                    and lit_cell[b, 1] == j
                    and not _grown_near(state[7], lit_plant[b], n_plant, i, j, reach)
                ):
                    sums[r, :] = lit_sums[b]
                    alpha[r], best[r] = lit_alpha[b], lit_best[b]
                else:
                    stamp_value = counts[C_ITERATIONS] * len(live) + r
                    if polygons:
                        _polygon_shadows(i, j, light, fparams, disks, shaded)
                    alpha[r], best[r] = _bud_light(
                        i, j, occupied, index, window0, light, fparams, stamp, obstacle_list,
                        stamp_value, sums[r], disks, tally, polygons, shaded,
                    )  # fmt: skip
                    lit_cell[b, 0], lit_cell[b, 1] = i, j
                    lit_sums[b] = sums[r]
                    lit_alpha[b], lit_best[b] = alpha[r], best[r]
                lit_plant[b] = n_plant
                if best[r] < 0:
                    best[r] = _tie_break(sums[r], rng)
        # Step 3: random branching (Eq. 11); a new bud takes one of its parent's brightest
        # sectors and grows right after it.
        g = 0
        for r in range(n_live):
            b = live[r]
            growing[g], rows[g] = b, r
            g += 1
            if bud_age[b] >= iparams[I_AGE] and rng.random() < fparams[F_BRANCH]:
                chosen = rng.integers(0, top_count)  # as rng.choice(top)
                child = counts[C_BUDS]
                counts[C_BUDS] += 1
                counts[C_BRANCHES] += 1
                bud_cell[child, 0], bud_cell[child, 1] = bud_cell[b, 0], bud_cell[b, 1]
                bud_age[child] = 1
                bud_alive[child] = True
                bud_parent[child] = b
                bud_origin[child] = index[bud_cell[b, 0] - window0[0], bud_cell[b, 1] - window0[1]]
                bud_last[child, 0] = bud_last[child, 1] = 0.0
                bud_inherited[child] = _nth_brightest(sums[r], chosen)
                bud_age[b] = 1
                growing[g], rows[g] = child, r
                g += 1
        counts[C_GROWING] = g
        # Step 4: growth vectors (Eqs. 12-15), in cells.
        age_max = 0.0
        for k in range(g):
            age_max = max(age_max, float(bud_age[growing[k]]))
        for k in range(g):
            b = growing[k]
            s = bud_inherited[b] if bud_inherited[b] >= 0 else best[rows[k]]
            sector[k] = s
            li_max = sums[rows[k], s]
            # K_a1 = 0: no light part, also from a sector holding the light (0 x inf).
            light_part = fparams[F_KA1] * li_max if fparams[F_KA1] != 0 else 0.0
            # Eq. 13: the light part is capped at the BAP (a NaN stays, as np.minimum keeps it).
            if not light_part < fparams[F_BAP] and light_part == light_part:
                light_part = fparams[F_BAP]
            a = light_part + fparams[F_KA2] * (age_max - float(bud_age[b]))
            auxin[k] = a
            if a <= fparams[F_BAP]:
                speed = fparams[F_KG1] * a + fparams[F_KG2]
            else:
                speed = fparams[F_KG3] * a + (fparams[F_RATE_TOP] - fparams[F_KG3] * fparams[F_BAP])
            speed = max(speed, 0.0) if speed == speed else speed  # Eq. 14; rest below zero
            rate[k] = speed
            previous[k, 0], previous[k, 1] = bud_last[b, 0], bud_last[b, 1]
            angle = alpha[rows[k]] + mids[s]
            vectors[k, 0] = (
                fparams[F_KN1] * (math.cos(angle) * speed)
                + fparams[F_KN2] * fparams[F_GRAVITY_X]
                + fparams[F_KN3] * bud_last[b, 0]
            )
            vectors[k, 1] = (
                fparams[F_KN1] * (math.sin(angle) * speed)
                + fparams[F_KN2] * fparams[F_GRAVITY_Y]
                + fparams[F_KN3] * bud_last[b, 1]
            )
        # Step 5: cell division (Eq. 16, Fig. 5), buds in order of germination.
        for k in range(g):
            b = growing[k]
            bud_inherited[b] = -1
            from_cells[k, 0], from_cells[k, 1] = bud_cell[b, 0], bud_cell[b, 1]
            vx, vy = vectors[k, 0], vectors[k, 1]
            if not (math.isfinite(vx) and math.isfinite(vy)):
                vx = vy = 0.0  # a growth vector that is not a number (0 x inf): the bud rests
            bud_last[b, 0], bud_last[b, 1] = vectors[k, 0], vectors[k, 1]
            end_i = math.floor((float(bud_cell[b, 0]) + vx) + 0.5)  # Eq. 16, as numpy
            end_j = math.floor((float(bud_cell[b, 1]) + vy) + 0.5)
            outcome[k], grown[k] = _divide(
                b, end_i, end_j, vx, vy, state, fparams, iparams, candidates
            )
            if outcome[k] == DEAD:
                bud_alive[b] = False
            elif outcome[k] == REACHED:
                counts[C_GROWING] = k + 1
                row = counts[C_PLANT] - 1
                need[NEED_PATH] = _finish_path(row, state, light, fparams, iparams, path)
                return REACHED_LIGHT, row
    return BUDGET, -1


@_kernel(inline="always")
def _grown_near(cells, start, stop, i, j, reach):
    """Whether a plant cell of rows ``start:stop`` lies within ``reach`` cells of cell (i, j).

    Within ``reach`` along both axes.
    """
    for row in range(start, stop):
        if abs(cells[row, 0] - i) <= reach and abs(cells[row, 1] - j) <= reach:
            return True
    return False


@_kernel()
def _room_to_resprout(state, scratch, need):
    """Whether the arrays hold RESPROUT_BUDS more buds and cells (else ``need`` says)."""
    bud_last, cells, counts = state[5], state[7], state[14]
    need[:4] = state[13][0], state[13][1], state[13][0], state[13][1]
    need[4] = counts[C_BUDS] + RESPROUT_BUDS
    need[5] = counts[C_PLANT] + RESPROUT_BUDS
    need[6] = 2 * RESPROUT_BUDS
    return need[4] <= len(bud_last) and need[5] <= len(cells) and need[6] <= len(scratch[1])


@_kernel()
def _resprout(state, fparams, iparams, live):
    """Wake dormant buds (exhausted_rule="resprout").

    Up to RESPROUT_BUDS plant cells nearest the light that border a free cell each put out a
    new bud there, one division long.

    Every plant cell may hold a dormant bud, released when no apex is left (the release
    from apical dominance that the plant metaphor gives); each new bud adds a cell, so the
    plant keeps growing while it borders free cells, and the search is complete on the grid.

    Returns
    -------
    int
        The new live buds, listed in ``live``.
    """
    bud_cell, bud_age, bud_alive, bud_parent, bud_origin, bud_last, bud_inherited = state[:7]
    cells, parent, grower, knot, occupied, index, window0, counts = state[7:15]
    n_plant = counts[C_PLANT]
    origin_x, origin_y, s = fparams[F_ORIGIN_X], fparams[F_ORIGIN_Y], fparams[F_CELL]
    gx, gy = fparams[F_GOAL_X], fparams[F_GOAL_Y]
    distance = np.full(n_plant, np.inf)
    for row in range(n_plant):
        if (
            _free_neighbour(
                cells[row, 0], cells[row, 1], occupied, index, window0, iparams, gx, gy, fparams
            )[0]
            >= 0
        ):
            distance[row] = math.hypot(
                origin_x + cells[row, 0] * s - gx, origin_y + cells[row, 1] * s - gy
            )
    n_live = 0
    for row in np.argsort(distance, kind="mergesort"):
        if n_live == RESPROUT_BUDS or not math.isfinite(distance[row]):
            break
        i, j = _free_neighbour(
            cells[row, 0], cells[row, 1], occupied, index, window0, iparams, gx, gy, fparams
        )
        if i < 0:
            continue  # its last free neighbour went to a bud woken just before
        b = counts[C_BUDS]
        n = counts[C_PLANT]
        index[i - window0[0], j - window0[1]] = n
        cells[n, 0], cells[n, 1] = i, j
        parent[n], grower[n], knot[n] = row, b, True
        counts[C_PLANT] = n + 1
        bud_cell[b, 0], bud_cell[b, 1] = i, j
        bud_age[b], bud_alive[b], bud_parent[b], bud_origin[b] = 1, True, grower[row], row
        bud_last[b, 0] = bud_last[b, 1] = 0.0
        bud_inherited[b] = -1
        counts[C_BUDS] = b + 1
        live[n_live] = b
        n_live += 1
    return n_live


@_kernel()
def _free_neighbour(i, j, occupied, index, window0, iparams, gx, gy, fparams):
    """The free 8-neighbour of cell (i, j) nearest the goal, or (-1, -1)."""
    best_i, best_j, best = -1, -1, math.inf
    s = fparams[F_CELL]
    for m in range(8):
        di, dj = _MOVES[m, 0], _MOVES[m, 1]
        a, b = i + di - window0[0], j + dj - window0[1]
        if a < 0 or b < 0 or a >= occupied.shape[0] or b >= occupied.shape[1]:
            continue
        if occupied[a, b] != 0 or index[a, b] >= 0:
            continue
        if (
            iparams[I_DIAGONAL]
            and di != 0
            and dj != 0
            and (occupied[a, j - window0[1]] != 0 or occupied[i - window0[0], b] != 0)
        ):
            continue
        d = math.hypot(
            fparams[F_ORIGIN_X] + (i + di) * s - gx, fparams[F_ORIGIN_Y] + (j + dj) * s - gy
        )
        if d < best:
            best_i, best_j, best = i + di, j + dj, d
    return best_i, best_j


@_kernel()
def _nth_brightest(sums, n):
    """The ``n``-th brightest sector, ties in sector order (np.argsort(-sums, "stable")[n])."""
    taken = np.zeros(SECTORS, dtype=np.bool_)
    pick = 0
    for _ in range(n + 1):
        pick = -1
        for s in range(SECTORS):
            if not taken[s] and (pick < 0 or -sums[s] < -sums[pick]):
                pick = s
        taken[pick] = True
    return pick


@dataclass(frozen=True)
class KernelObstacles:
    """A world's obstacles as the arrays :func:`light_fields` reads: circles, rectangles, polygons.

    Attributes
    ----------
    circles : (c, 3) float
        Centre x, centre y and radius.
    rect_center : (r, 2) float
    rect_axes : (r, 2, 2) float
        Rows: the rectangle's own x and y axes.
    rect_half : (r, 2) float
        Half extents.
    bounds : (c + r + p, 4) float
        Bounding boxes: circles, rectangles, then polygons.
    poly_xs, poly_ys : (v,) float
        The p polygons' vertices end to end (:func:`pgpp_geo.geometry.shapes.polygon_rings`).
    poly_start : (p + 1,) int64
        Polygon ``k``'s vertices are ``poly_xs[poly_start[k]:poly_start[k + 1]]``.
    """

    circles: np.ndarray
    rect_center: np.ndarray
    rect_axes: np.ndarray
    rect_half: np.ndarray
    bounds: np.ndarray
    poly_xs: np.ndarray
    poly_ys: np.ndarray
    poly_start: np.ndarray
    # Buckets by (cell size, box, bucket size): plans on one world start from the same few
    # windows (0.1-0.3 ms each, a tenth of a paper-map plan). Cleared when full.
    _buckets: dict[tuple[float, tuple[int, int, int, int], float], tuple] = field(
        default_factory=dict, compare=False, repr=False
    )

    def buckets(
        self, raster: Raster, box: tuple[int, int, int, int], size: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A uniform grid of buckets of side ``size`` over the cells ``box`` = (i0, j0, i1, j1).

        Returns
        -------
        origin : (2,) float
            World corner of bucket (0, 0).
        shape : (2,) int64
        start : (q + 1,) int64
        items : (e,) int64
            Bucket ``k`` holds ``items[start[k]:start[k + 1]]``: every obstacle whose box
            meets it (CSR). Shared between calls: read, never written.
        """
        key = (raster.cell_size, box, size)
        cached = self._buckets.get(key)
        if cached is None:
            if len(self._buckets) >= _BUCKET_CACHE:
                self._buckets.clear()
            cached = self._buckets[key] = self._make_buckets(raster, box, size)
        return cached

    def _make_buckets(
        self, raster: Raster, box: tuple[int, int, int, int], size: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        lo = raster.cell_centers(np.array(box[:2])) - raster.cell_size
        hi = raster.cell_centers(np.array(box[2:])) + raster.cell_size
        shape = np.maximum(np.ceil((hi - lo) / size).astype(np.int64), 1)
        b = self.bounds
        sel = np.flatnonzero(
            (b[:, 0] <= hi[0]) & (b[:, 2] >= lo[0]) & (b[:, 1] <= hi[1]) & (b[:, 3] >= lo[1])
        )
        q0 = np.clip(np.floor((b[sel, 0] - lo[0]) / size), 0, shape[0] - 1).astype(np.int64)
        q1 = np.clip(np.floor((b[sel, 2] - lo[0]) / size), 0, shape[0] - 1).astype(np.int64)
        r0 = np.clip(np.floor((b[sel, 1] - lo[1]) / size), 0, shape[1] - 1).astype(np.int64)
        r1 = np.clip(np.floor((b[sel, 3] - lo[1]) / size), 0, shape[1] - 1).astype(np.int64)
        width = r1 - r0 + 1
        count = (q1 - q0 + 1) * width
        local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
        q = np.repeat(q0, count) + local // np.repeat(width, count)
        r = np.repeat(r0, count) + local % np.repeat(width, count)
        bucket = q * shape[1] + r
        order = np.argsort(bucket, kind="stable")
        start = np.searchsorted(bucket[order], np.arange(shape[0] * shape[1] + 1))
        return lo, shape, start.astype(np.int64), np.repeat(sel, count)[order]


def kernel_obstacles(world: World) -> KernelObstacles:
    """The kernel arrays of ``world``'s obstacles, built once and kept in ``world.derived``."""

    def build() -> KernelObstacles:
        circles = [o for o in world.obstacles if isinstance(o, Circle)]
        rects = [o for o in world.obstacles if isinstance(o, Rectangle)]
        polygons = [o for o in world.obstacles if isinstance(o, Polygon)]
        xs, ys, start = polygon_rings(polygons)
        shapes = circles + rects + polygons
        return KernelObstacles(
            circles=np.array([(*o.center, o.radius) for o in circles], dtype=float).reshape(-1, 3),
            rect_center=np.array([o.center for o in rects], dtype=float).reshape(-1, 2),
            rect_axes=np.array([o.axes for o in rects], dtype=float).reshape(-1, 2, 2),
            rect_half=np.array([o.size for o in rects], dtype=float).reshape(-1, 2) / 2,
            bounds=np.array([o.bounds for o in shapes], dtype=float).reshape(-1, 4),
            poly_xs=xs,
            poly_ys=ys,
            poly_start=start,
        )

    return world.derived.get("kernel_obstacles", build)


def fparams_for(
    params: PGPPParams, world: World, cell_size: float, gravity: np.ndarray, tolerance: float
) -> np.ndarray:
    """The float parameters :func:`grow` reads, (F_COUNT,) float."""
    from pgpp_geo.pgpp.light import sector_area

    f = np.zeros(F_COUNT)
    f[F_CELL] = cell_size
    f[F_RADIUS] = params.reference_radius * cell_size
    f[F_LIGHT] = params.light_coefficient
    f[F_SHADOW] = 1.0 - params.shadow_coefficient
    f[F_AREA] = sector_area(params.reference_radius) if params.sector_weighting == "area" else 0
    f[F_BUCKET] = 2 * f[F_RADIUS]
    f[F_BRANCH] = params.branch_probability
    f[F_KA1] = params.auxin_light_coefficient
    f[F_KA2] = params.auxin_transport_coefficient
    f[F_BAP] = params.best_auxin
    f[F_KG1] = params.rate_rise_slope
    f[F_KG2] = params.rate_rise_intercept
    f[F_KG3] = params.rate_fall_slope
    f[F_RATE_TOP] = params.growth_rate_max
    f[F_RATE_MAX] = max(params.rate_rise_slope * params.best_auxin + params.rate_rise_intercept,
                        params.growth_rate_max)  # fmt: skip
    f[F_KN1] = params.light_weight
    f[F_KN2] = params.gravity_weight
    f[F_KN3] = params.last_weight
    f[F_GRAVITY_X], f[F_GRAVITY_Y] = gravity
    f[F_ORIGIN_X], f[F_ORIGIN_Y] = world.bounds[:2]
    f[F_GOAL_X], f[F_GOAL_Y] = world.goal
    f[F_TOLERANCE] = tolerance
    f[F_START_X], f[F_START_Y] = world.start
    f[F_XMAX], f[F_YMAX] = world.bounds[2:]
    # bucket_grid's margin: box_slack of the bounds and the obstacles' boxes.
    boxes = kernel_obstacles(world).bounds
    f[F_MARGIN] = box_slack(*world.bounds, float(np.abs(boxes).max(initial=0.0)))
    return f


class LightKernel:
    """The light inputs of one plan for the compiled kernels, bucketed over the plant's window.

    Parameters
    ----------
    world : World
    raster : Raster
        The growth grid.
    params : PGPPParams
        R and the sector weighting are read from it.
    fparams : (F_COUNT,) float, optional
        The plan's :func:`fparams_for` (the light reads only its own entries), when the
        caller has made them already.
    """

    def __init__(
        self,
        world: World,
        raster: Raster,
        params: PGPPParams,
        fparams: np.ndarray | None = None,
    ) -> None:
        from pgpp_geo.pgpp.light import disk_offsets, offset_angles

        self.raster = raster
        self.obstacles = kernel_obstacles(world)
        self.origin = np.asarray(world.bounds[:2], dtype=float)
        self.target = np.asarray(world.goal, dtype=float)
        # A writeable copy: numba types a read-only array apart (another compilation, and
        # no match for the module built ahead of time).
        self.offsets = disk_offsets(params.reference_radius).copy()
        self.angles = offset_angles(self.offsets)
        if fparams is None:
            fparams = fparams_for(params, world, raster.cell_size, np.zeros(2), 0.0)
        self.fparams = fparams
        self._box: tuple[int, int, int, int] | None = None
        self._inputs: tuple = ()

    def light_inputs(self, plant: Plant) -> tuple:
        """The ``light`` tuple of :func:`grow` and :func:`light_fields` for ``plant``'s window.

        The obstacles are bucketed anew only when the window has grown.
        """
        (r0, c0), (r1, c1) = plant.window0.tolist(), (plant.window0 + plant.occupied.shape).tolist()
        box = (int(r0), int(c0), int(r1), int(c1))
        if box != self._box:
            o = self.obstacles
            bucket_origin, shape, start, items = o.buckets(
                self.raster, box, float(self.fparams[F_BUCKET])
            )
            self._inputs = (
                self.origin, self.target, self.offsets, o.circles, o.rect_center, o.rect_axes,
                o.rect_half, o.bounds, bucket_origin, shape, start, items, self.angles,
                o.poly_xs, o.poly_ys, o.poly_start,
            )  # fmt: skip
            self._box = box
        return self._inputs

    def fields(self, cells: np.ndarray, plant: Plant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step 2 for buds on ``cells`` (n, 2) int64 whose ranges ``plant``'s window covers.

        Returns
        -------
        alpha : (n,) float
            Polar axis angles (Eq. 3).
        sums : (n, 12) float
            Sector sums (Eq. 10, weighted as the parameters say).
        best : (n,) int64
            Brightest sector, -1 for an exact tie (light.best_sector breaks it).
        """
        n = len(cells)
        sums = np.empty((n, SECTORS))
        alpha = np.empty(n)
        best = np.empty(n, dtype=np.int64)
        light_fields(
            np.ascontiguousarray(cells, dtype=np.int64), plant.occupied, plant.index,
            plant.window0, self.light_inputs(plant), self.fparams, sums, alpha, best,
        )  # fmt: skip
        return alpha, sums, best
