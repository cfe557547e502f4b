"""The reference OMPL wiring: RRTConnect + simplify, wired the way a careful Python user wires it.

This is the yardstick of issue 17 (item 4) for the package's own ``ompl-rrtconnect``
(:mod:`pgpp_geo.baselines.ompl_peers`): standalone, it takes only the obstacle data of a
:class:`~pgpp_geo.World` and, for the final verdict, :func:`pgpp_geo.validate_path`; none of
the package's checkers or planners take part in the search.

The wiring:

- **Point checker**: a pure-Python closure over a bucket grid of the obstacles. The bounds
  are cut into ``B x B`` buckets, ``B = round(BUCKETS_PER_SQRT_N * sqrt(n))`` (at least 1),
  plus one row and one column for points on the far edges, so a point in the bounds finds
  its bucket with two ``math.floor`` calls and no clamping. Each bucket holds a tuple of
  the circles ``(cx, cy, r^2)`` and a tuple of the rotated rectangles ``(cx, cy, cos, sin,
  hx, hy)`` whose bounding box meets it (boxes padded by 1e-9 of the coordinates, so
  rounding never drops one). Circles are tested by squared distance, rectangles in their
  own frame (two products a coordinate); no numpy in the per-state call.
- **Motions**: OMPL's own discrete motion checks,
  ``si.setStateValidityCheckingResolution(r)`` with ``r = min(0.002, 0.5 * s / extent)``,
  ``s`` the smallest obstacle half size (a circle's radius, a rectangle's shorter half side)
  and ``extent`` the space's maximum extent (its diagonal): consecutive checked states are
  at most a quarter of the smallest obstacle apart.
- **Plan**: ``RRTConnect`` with OMPL's defaults, ``ompl.util.RNG.setSeed`` first (the seed
  mapped as the package maps it, ``seed % (2**32 - 1) + 1``: OMPL refuses 0), a time budget,
  then ``ss.simplifySolution()``.
- **Verdict**: discrete checks can clip an obstacle between two checked states (a simplified
  path runs tangent to obstacles, where the chord between two free states cuts in), so the
  final path is checked exactly with :func:`pgpp_geo.validate_path`.

Times: ``setup_seconds`` is the bucket grid's construction, ``solve_seconds`` everything from
seeding OMPL to the extracted path (space, problem, solve, simplify). A *cold* plan costs
both; a *warm* plan, whose world's grid a user would keep, costs ``solve_seconds``. The exact
check is in neither (the package's ``PlanResult.time_s`` excludes validation too).

Variants measured here (the worlds of benchmarks/bench_peer.py's families, seeds 1-3, one
process, median per-run ratios of ``solve_seconds`` to this wiring's; the machine is shared,
so each is good to a few per cent), and why the wiring is this one:

- buckets a side: ``0.25 sqrt(n)`` 1.34-4.17x; ``0.5 sqrt(n)`` (the usual rule of thumb)
  1.38-1.68x; ``sqrt(n)`` 1.13-1.22x; ``1.5 sqrt(n)`` 1.04-1.12x; ``2 sqrt(n)`` 1.01-1.07x;
  ``4`` and ``5 sqrt(n)`` 0.96-0.99x, for 1.4-2.4x the set-up. Kept: ``3 sqrt(n)``, where a
  bucket holds about one obstacle and the call itself is most of a check;
- exact disk-meets-bucket registration of circles instead of their boxes: no difference;
- ``int()`` instead of ``math.floor`` for the bucket: 1.14-1.26x (``int`` is a type, its
  call the slow path); the bounds tested on the bucket indices instead of the coordinates
  (wrong by up to a bucket beyond the far edges): no faster;
- the checker as a method of an object (``self`` look-ups) instead of a closure: 1.13-1.15x;
- an ``ompl.base.StateValidityChecker`` subclass overriding ``isValid`` instead of a plain
  callable: 1.18-1.20x;
- obstacles grown by half the checking step, so that a motion between free tree states
  cannot clip one: 0.89-1.07x and every run valid on these worlds, but not airtight (OMPL's
  shortcutting starts motions at unchecked points of the path) and no longer the issue's
  wiring; grown by the whole step (airtight): 0.97-1.41x.

Usage::

    import sys; sys.path.insert(0, "benchmarks")
    from peer_wiring import plan_reference
    path, solve_s, setup_s, valid = plan_reference(world, seed=1)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from pgpp_geo import Circle, World, validate_path

__all__ = ["BUCKETS_PER_SQRT_N", "make_point_checker", "plan_reference", "resolution"]

# Buckets a side per square root of the obstacle count (see the module notes).
BUCKETS_PER_SQRT_N = 3.0

# OMPL's state validity checking resolution: at most this fraction of the space's extent ...
MAX_RESOLUTION = 0.002
# ... and at most this fraction of the smallest obstacle half size (over the extent).
HALF_SIZE_FRACTION = 0.5


def make_point_checker(world: World) -> Callable[[Any], bool]:
    """The reference's validity checker: a closure ``valid(state) -> bool`` over a bucket grid.

    Parameters
    ----------
    world : World
        Only its bounds and obstacles are read.

    Returns
    -------
    callable
        ``valid(s)`` for anything indexable as ``s[0], s[1]`` (an OMPL state, a (2,) float
        tuple): True when ``(s[0], s[1])`` is in the closed bounds and in no closed obstacle.
    """
    x0, y0, x1, y1 = world.bounds
    n = len(world.obstacles)
    buckets = max(1, round(BUCKETS_PER_SQRT_N * math.sqrt(n)))
    inv_x = buckets / (x1 - x0)
    inv_y = buckets / (y1 - y0)
    side = buckets + 1  # the extra row and column hold points on the far edges
    pad = 1e-9 * max(abs(v) for v in world.bounds)
    circles: list[list[tuple[float, ...]]] = [[] for _ in range(side * side)]
    rects: list[list[tuple[float, ...]]] = [[] for _ in range(side * side)]

    def span(lo: float, hi: float, origin: float, inv: float) -> range:
        # floor((v - origin) * inv) is monotone in v: a point inside [lo, hi] lands within.
        first = math.floor((lo - origin) * inv)
        last = math.floor((hi - origin) * inv)
        return range(max(0, first), min(buckets, last) + 1)

    for o in world.obstacles:
        cx, cy = o.center
        if isinstance(o, Circle):
            r = o.radius
            entry: tuple[float, ...] = (cx, cy, r * r)
            ext_x = ext_y = r + pad
            target = circles
        else:
            t = math.radians(o.angle)
            c, s = math.cos(t), math.sin(t)
            hx, hy = o.size[0] / 2, o.size[1] / 2
            entry = (cx, cy, c, s, hx, hy)
            ext_x = abs(c) * hx + abs(s) * hy + pad
            ext_y = abs(s) * hx + abs(c) * hy + pad
            target = rects
        for i in span(cx - ext_x, cx + ext_x, x0, inv_x):
            for j in span(cy - ext_y, cy + ext_y, y0, inv_y):
                target[i * side + j].append(entry)
    circle_buckets = [tuple(b) for b in circles]
    rect_buckets = [tuple(b) for b in rects]

    floor = math.floor  # a closure variable: no module attribute look-up a call

    def valid(s: Any) -> bool:
        x = s[0]
        y = s[1]
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return False
        k = floor((x - x0) * inv_x) * side + floor((y - y0) * inv_y)
        for cx, cy, r2 in circle_buckets[k]:
            dx = x - cx
            dy = y - cy
            if dx * dx + dy * dy <= r2:
                return False
        for cx, cy, c, sn, hx, hy in rect_buckets[k]:
            dx = x - cx
            dy = y - cy
            if abs(dx * c + dy * sn) <= hx and abs(dy * c - dx * sn) <= hy:
                return False
        return True

    return valid


def resolution(world: World) -> float:
    """OMPL's validity checking resolution for ``world``: a fraction of the space's extent.

    ``min(MAX_RESOLUTION, HALF_SIZE_FRACTION * s / extent)``, ``s`` the smallest obstacle
    half size, ``extent`` the bounds' diagonal (OMPL's ``getMaximumExtent`` of the space).
    """
    x0, y0, x1, y1 = world.bounds
    extent = math.hypot(x1 - x0, y1 - y0)
    halves = [o.radius if isinstance(o, Circle) else min(o.size) / 2 for o in world.obstacles]
    if not halves:
        return MAX_RESOLUTION
    return min(MAX_RESOLUTION, HALF_SIZE_FRACTION * min(halves) / extent)


def plan_reference(
    world: World, seed: int, time_limit: float = 1.0
) -> tuple[np.ndarray | None, float, float, bool]:
    """Plan with the reference wiring (see the module notes).

    Parameters
    ----------
    world : World
    seed : int
        Seeds OMPL's global generator (as ``seed % (2**32 - 1) + 1``).
    time_limit : float
        RRTConnect's wall-time budget (s); the simplifier runs to completion after it.

    Returns
    -------
    path : (n, 2) float or None
        The simplified path, None when RRTConnect found no exact solution in time.
    solve_seconds : float
        From seeding OMPL to the extracted path.
    setup_seconds : float
        Building the point checker's bucket grid.
    valid : bool
        Whether ``path`` passed :func:`pgpp_geo.validate_path` (False without a path).
    """
    t0 = time.perf_counter()
    valid_state = make_point_checker(world)
    setup_seconds = time.perf_counter() - t0
    ou.setLogLevel(ou.LOG_NONE)  # OMPL logs to stdout, and warns on every re-seed
    t0 = time.perf_counter()
    ou.RNG.setSeed(int(seed) % (2**32 - 1) + 1)
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    x0, y0, x1, y1 = world.bounds
    bounds.setLow(0, x0)
    bounds.setLow(1, y0)
    bounds.setHigh(0, x1)
    bounds.setHigh(1, y1)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(valid_state)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(resolution(world))
    start, goal = space.allocState(), space.allocState()
    start[0], start[1] = world.start
    goal[0], goal[1] = world.goal
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(si))
    ss.setup()
    ss.solve(float(time_limit))
    path = None
    if ss.haveExactSolutionPath():
        ss.simplifySolution()
        solution = ss.getSolutionPath()
        states = [solution.getState(i) for i in range(solution.getStateCount())]
        path = np.array([(s[0], s[1]) for s in states])
    solve_seconds = time.perf_counter() - t0
    valid = path is not None and validate_path(world, path).valid
    return path, solve_seconds, setup_seconds, valid
