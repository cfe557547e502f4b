"""Would numba-compiled state and motion checks make the OMPL peer faster? A measurement.

It did (2-3.5x warm, identical paths), and the package now has them:
:mod:`pgpp_geo.bucket_kernel` is this script's ``packed`` variant, built ahead of time
(:mod:`pgpp_geo.compiled`, no numba at run time) and called with one packed buffer's address
instead of two arrays; benchmarks/bench_compiled_checks.py measures it against the
plain-Python checks. This script stays as the record of the measurement and of the
per-call variants; its ``package`` column is now the compiled checks wherever their module
is loaded (``pgpp_geo.pgpp.planner.load_kernels``, which this script does not call, so in
a process of its own the package runs the plain-Python checks unless the module is built).

When it was written, the package's ``ompl-rrtconnect`` (:mod:`pgpp_geo.peers`) answered
OMPL's one-state and one-motion questions with the plain-Python exact tests of
:mod:`pgpp_geo.bucket_grid`. This script wires the same plan (``RealVectorStateSpace(2)``,
RRTConnect, ``simplifySolution()``, ``ompl.util.RNG.setSeed(seed % (2**32 - 1) + 1)``, a
1 s search budget, the result built by :func:`pgpp_geo.lifecycle.run_plan`, so exact
validation by :func:`pgpp_geo.collision.validate_path` and the same frame and clock) with
the checks compiled by numba instead:

- **arrays** of one world (:func:`build_arrays`): circles ``(nc, 5)`` (centre, ``(r + m)^2``,
  ``(r - m)^2`` or -1, ``r^2``), rectangles ``(nr, 6)`` (centre, cos, sin, half sizes), and
  per-kind CSR buckets cut from the same :class:`~pgpp_geo.world.BoxGrid` that
  :class:`~pgpp_geo.bucket_grid.BucketChecks` builds (boxes padded by the margin ``m`` =
  :func:`~pgpp_geo.exact.box_slack` of the world's coordinates);
- **kernels**: the arithmetic of ``bucket_grid`` written out (its column-by-column cell
  walk, its float filters), returning 0 (blocked), 1 (free) or 2 (some obstacle within the
  margin of its boundary): a 2 defers that query to the package's exact test
  (``bucket_checks_for(world).segment_free`` / ``.point_free``), so the verdicts are
  bucket_grid's, never approximations of them (``--agree`` checks that).

Per-call overhead variants (``--overhead``: the same segment queries through each):
separate array arguments, a tuple of arrays, two packed arrays, a closure over the world's
arrays compiled per world (numba freezes them as constants), a ``numba.cfunc`` through
ctypes, and the compiled entry point of a dispatcher's one overload
(``dispatcher.overloads[sig].entry_point``: numba's CPython wrapper without its argument
typing, the call an ahead-of-time module would make). The planner calls either the per-world
closure through its entry point (``closure``: the cheapest call, but numba compiles it anew
for every world, 5-8 s here, and cannot cache it) or the packed arrays through theirs
(``packed``: compiled once per process, cacheable with ``cache=True``).

The table (default mode): for every family of ``families.py`` (``--worlds`` worlds each) and
seeds, in one process after warm-up, planners interleaved (alternating which goes first):

- **warm**: a repeated plan on a loaded World, after one untimed plan of each of the
  package, ``packed`` and ``closure`` on it (the package caches its bucket grid on the
  World; the numba wiring keeps its arrays and compiled closure per world the same way);
- **cold**: the first plan on a World freshly loaded from its saved file (bucket grid /
  arrays built inside the timed call) of the package and ``packed`` (compiled once per
  process at start-up, outside the timings; a per-world closure would compile inside every
  cold plan).

Times are wall seconds around the whole call, validation included. Ratios are numba /
package per (world, seed), median per family; success is status ``solved`` (so valid);
length ratio is numba / package where both solved; "same path" counts numba plans with the
package's length and motion-check count for that (world, seed). numba's own import and
compile (and a cached load, ``NUMBA_CACHE_DIR`` under /tmp) are measured in fresh children
(``--startup``).

Usage::

    python benchmarks/peer_numba.py --worlds 5 --seeds 1 2 3      # the table
    python benchmarks/peer_numba.py --agree 20000                   # verdict agreement
    python benchmarks/peer_numba.py --overhead                      # per-call costs
    python benchmarks/peer_numba.py --startup                       # numba import/compile
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

T_IMPORT0 = time.perf_counter()
import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import cfunc, njit, types  # noqa: E402

T_NUMBA_IMPORT = time.perf_counter() - T_IMPORT0

sys.path.insert(0, str(Path(__file__).resolve().parent))

from families import FAMILIES, family_worlds  # noqa: E402

from pgpp_geo import Circle, World, get_planner, load_world, save_world  # noqa: E402
from pgpp_geo.bucket_grid import bucket_checks_for  # noqa: E402
from pgpp_geo.exact import box_slack  # noqa: E402
from pgpp_geo.lifecycle import Outcome, run_plan  # noqa: E402
from pgpp_geo.result import PlanResult, PlanStatus  # noqa: E402
from pgpp_geo.world import BoxGrid  # noqa: E402

__all__ = ["WorldArrays", "build_arrays", "numba_checks", "plan_numba_rrtconnect"]

# cache=True only when asked (it writes beside this file unless NUMBA_CACHE_DIR says where).
CACHE = os.environ.get("PEER_NUMBA_CACHE") == "1"
TIME_LIMIT = 1.0  # s, the package's DEFAULT_RRTCONNECT_TIME
BLOCKED, FREE, DEFER = 0, 1, 2


# -- kernels -------------------------------------------------------------------------------
# fs = (xmin, ymin, xmax, ymax, x0, y0, cell, margin); iscal = (nx, ny).


@njit(cache=CACHE, inline="always")
def _point_core(x, y, circ, rect, cst, cit, rst, rit, fs, iscal):  # type: ignore[no-untyped-def]
    if not (fs[0] <= x <= fs[2] and fs[1] <= y <= fs[3]):
        return BLOCKED
    x0, y0, cell, margin = fs[4], fs[5], fs[6], fs[7]
    last_x, ny = iscal[0] - 1, iscal[1]
    last_y = ny - 1
    ix = math.floor((x - x0) / cell)
    iy = math.floor((y - y0) / cell)
    c = (ix if ix < last_x else last_x) * ny + (iy if iy < last_y else last_y)
    for j in range(cst[c], cst[c + 1]):
        k = cit[j]
        dx = x - circ[k, 0]
        dy = y - circ[k, 1]
        if dx * dx + dy * dy <= circ[k, 4]:  # bucket_grid's (World.point_free's) arithmetic
            return BLOCKED
    for j in range(rst[c], rst[c + 1]):
        k = rit[j]
        dx = x - rect[k, 0]
        dy = y - rect[k, 1]
        cs, sn, hx, hy = rect[k, 2], rect[k, 3], rect[k, 4], rect[k, 5]
        lx = abs(dx * cs + dy * sn)
        ly = abs(dy * cs - dx * sn)
        if lx > hx + margin or ly > hy + margin:
            continue
        if lx < hx - margin and ly < hy - margin:
            return BLOCKED
        return DEFER
    return FREE


@njit(cache=CACHE, inline="always")
def _inner_slabs(px, py, qx, qy, hx, hy):  # type: ignore[no-untyped-def]
    """bucket_grid._slabs: whether p + t q, t in [0, 1], meets |x| <= hx, |y| <= hy."""
    t0 = 0.0
    t1 = 1.0
    if qx == 0.0:
        if abs(px) > hx:
            return False
    else:
        ta = (-hx - px) / qx
        tb = (hx - px) / qx
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
        if t0 > t1:
            return False
    if qy == 0.0:
        if abs(py) > hy:
            return False
    else:
        ta = (-hy - py) / qy
        tb = (hy - py) / qy
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
        if t0 > t1:
            return False
    return True


@njit(cache=CACHE, inline="always")
def _segment_core(ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal):  # type: ignore[no-untyped-def]
    xmin, ymin, xmax, ymax = fs[0], fs[1], fs[2], fs[3]
    if not (
        xmin <= ax <= xmax and ymin <= ay <= ymax and xmin <= bx <= xmax and ymin <= by <= ymax
    ):
        return BLOCKED
    dx = bx - ax
    dy = by - ay
    dd = dx * dx + dy * dy
    if dd == 0.0:
        return _point_core(ax, ay, circ, rect, cst, cit, rst, rit, fs, iscal)
    x0, y0, cell, margin = fs[4], fs[5], fs[6], fs[7]
    last_x, ny = iscal[0] - 1, iscal[1]
    last_y = ny - 1
    if dx >= 0.0:
        sx, sy, ex, step_x, step_y = ax, ay, bx, dx, dy
    else:
        sx, sy, ex, step_x, step_y = bx, by, ax, -dx, -dy
    first = math.floor((sx - margin - x0) / cell)
    first = 0 if first < 0 else (last_x if first > last_x else first)
    last = math.floor((ex + margin - x0) / cell)
    last = last_x if last > last_x else last
    deferred = False
    for col in range(first, last + 1):
        if step_x == 0.0 or first == last:
            t0, t1 = 0.0, 1.0
        else:
            t0 = 0.0 if col == first else (x0 + col * cell - margin - sx) / step_x
            t1 = 1.0 if col == last else (x0 + (col + 1) * cell + margin - sx) / step_x
            t0 = 0.0 if t0 < 0.0 else t0
            t1 = 1.0 if t1 > 1.0 else t1
        y_lo = sy + t0 * step_y
        y_hi = sy + t1 * step_y
        if y_lo > y_hi:
            y_lo, y_hi = y_hi, y_lo
        row_lo = math.floor((y_lo - margin - y0) / cell)
        row_lo = 0 if row_lo < 0 else (last_y if row_lo > last_y else row_lo)
        row_hi = math.floor((y_hi + margin - y0) / cell)
        row_hi = last_y if row_hi > last_y else row_hi
        base = col * ny
        for c in range(base + row_lo, base + row_hi + 1):
            for j in range(cst[c], cst[c + 1]):
                k = cit[j]
                fx = ax - circ[k, 0]
                fy = ay - circ[k, 1]
                t = -(fx * dx + fy * dy) / dd
                t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                gx = fx + t * dx
                gy = fy + t * dy
                g2 = gx * gx + gy * gy
                if g2 > circ[k, 2]:
                    continue
                if g2 < circ[k, 3]:
                    return BLOCKED
                deferred = True
            for j in range(rst[c], rst[c + 1]):
                k = rit[j]
                fx = ax - rect[k, 0]
                fy = ay - rect[k, 1]
                cs, sn, hx, hy = rect[k, 2], rect[k, 3], rect[k, 4], rect[k, 5]
                px = fx * cs + fy * sn
                py = fy * cs - fx * sn
                qx = dx * cs + dy * sn
                qy = dy * cs - dx * sn
                if not _inner_slabs(px, py, qx, qy, hx + margin, hy + margin):
                    continue
                if (
                    hx > margin
                    and hy > margin
                    and _inner_slabs(px, py, qx, qy, hx - margin, hy - margin)
                ):
                    return BLOCKED
                deferred = True
    return DEFER if deferred else FREE


# Dispatch variants of the same kernels (see the module notes).


@njit(cache=CACHE)
def segment_args(ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal):  # type: ignore[no-untyped-def]
    return _segment_core(ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal)


@njit(cache=CACHE)
def segment_tuple(ax, ay, bx, by, arrays):  # type: ignore[no-untyped-def]
    circ, rect, cst, cit, rst, rit, fs, iscal = arrays
    return _segment_core(ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal)


@njit(cache=CACHE, inline="always")
def _unpack(f, i):  # type: ignore[no-untyped-def]
    """Views of the packed arrays: f = fs (8) + circles + rectangles, i = counts + CSR."""
    nx, ny, nc, nr = i[0], i[1], i[2], i[3]
    ncell = nx * ny
    circ = f[8 : 8 + 5 * nc].reshape((nc, 5))
    rect = f[8 + 5 * nc : 8 + 5 * nc + 6 * nr].reshape((nr, 6))
    o = 4
    cst = i[o : o + ncell + 1]
    o += ncell + 1
    cit = i[o : o + cst[ncell]]
    o += cst[ncell]
    rst = i[o : o + ncell + 1]
    o += ncell + 1
    rit = i[o : o + rst[ncell]]
    return circ, rect, cst, cit, rst, rit, f[:8], i[:2]


@njit(cache=CACHE)
def segment_packed(ax, ay, bx, by, f, i):  # type: ignore[no-untyped-def]
    circ, rect, cst, cit, rst, rit, fs, iscal = _unpack(f, i)
    return _segment_core(ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal)


@njit(cache=CACHE)
def point_packed(x, y, f, i):  # type: ignore[no-untyped-def]
    circ, rect, cst, cit, rst, rit, fs, iscal = _unpack(f, i)
    return _point_core(x, y, circ, rect, cst, cit, rst, rit, fs, iscal)


def entry(dispatcher: Any) -> Callable[..., int]:
    """The compiled CPython wrapper of ``dispatcher``'s one overload (no argument typing)."""
    (cres,) = dispatcher.overloads.values()
    return cres.entry_point


# -- one world's arrays and checks ---------------------------------------------------------


class WorldArrays:
    """The kernels' arrays of one world (see the module notes), and the packed pair."""

    def __init__(self, world: World) -> None:
        obstacles = world.obstacles
        boxes = np.array([o.bounds for o in obstacles], dtype=float).reshape(-1, 4)
        margin = box_slack(*world.bounds, *boxes.ravel().tolist())
        grid = BoxGrid(boxes + np.array([-margin, -margin, margin, margin]), world.bounds)
        is_circle = np.array([isinstance(o, Circle) for o in obstacles], dtype=bool)
        circ = np.empty((int(is_circle.sum()), 5))
        rect = np.empty((len(obstacles) - len(circ), 6))
        local = np.empty(len(obstacles), dtype=np.int64)  # index within its kind
        nc = nr = 0
        for k, o in enumerate(obstacles):
            cx, cy = o.center
            if isinstance(o, Circle):
                r = o.radius
                inner2 = (r - margin) ** 2 if r > margin else -1.0
                circ[nc] = (cx, cy, (r + margin) ** 2, inner2, r**2)
                local[k] = nc
                nc += 1
            else:
                t = math.radians(o.angle)
                rect[nr] = (cx, cy, math.cos(t), math.sin(t), o.size[0] / 2, o.size[1] / 2)
                local[k] = nr
                nr += 1

        def csr(kind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            chosen = kind[grid.items]
            starts = np.concatenate(([0], np.cumsum(chosen)))[grid.starts].astype(np.int64)
            return starts, local[grid.items[chosen]].astype(np.int64)

        cst, cit = csr(is_circle)
        rst, rit = csr(~is_circle)
        fs = np.array([*world.bounds, grid.x0, grid.y0, grid.cell, margin], dtype=float)
        iscal = np.array([grid.nx, grid.ny], dtype=np.int64)
        self.arrays = (circ, rect, cst, cit, rst, rit, fs, iscal)
        self.packed_f = np.concatenate((fs, circ.ravel(), rect.ravel()))
        self.packed_i = np.concatenate(
            (np.array([grid.nx, grid.ny, nc, nr], dtype=np.int64), cst, cit, rst, rit)
        )
        self._closure: tuple[Any, Any] | None = None

    def closure(self) -> tuple[Callable[..., int], Callable[..., int]]:
        """``(point, segment)`` entry points compiled for this world (arrays as constants)."""
        if self._closure is None:
            circ, rect, cst, cit, rst, rit, fs, iscal = self.arrays

            @njit
            def point(x, y):  # type: ignore[no-untyped-def]
                return _point_core(x, y, circ, rect, cst, cit, rst, rit, fs, iscal)

            @njit
            def segment(ax, ay, bx, by):  # type: ignore[no-untyped-def]
                return _segment_core(ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal)

            point(fs[0], fs[1])
            segment(fs[0], fs[1], fs[0], fs[1])
            self._closure = (point, segment)
        return entry(self._closure[0]), entry(self._closure[1])


def build_arrays(world: World) -> WorldArrays:
    """The :class:`WorldArrays` of ``world``, built once and cached on the world instance."""
    arrays = world.__dict__.get("_numba_arrays")
    if arrays is None:
        arrays = WorldArrays(world)
        world.__dict__["_numba_arrays"] = arrays
    return arrays


def warm_up() -> float:
    """Compile the once-per-process kernels on a tiny world; seconds it took."""
    from pgpp_geo import Rectangle

    t0 = time.perf_counter()
    w = World((0, 0, 10, 10), (1, 1), (9, 9), (Circle((5, 5), 1), Rectangle((3, 7), (1, 2), 30)))
    a = WorldArrays(w)
    segment_packed(1.0, 1.0, 9.0, 9.0, a.packed_f, a.packed_i)
    point_packed(1.0, 1.0, a.packed_f, a.packed_i)
    return time.perf_counter() - t0


def numba_checks(world: World, variant: str = "closure") -> tuple[Callable, Callable]:
    """``(point_free(s), segment_free(a, b))`` for OMPL: numba's verdict, the package's exact
    test for a query the kernel defers (bucket_grid's verdicts either way)."""
    arrays = build_arrays(world)
    if variant == "closure":
        point_k, segment_k = arrays.closure()
        pf = sf = None
    else:
        point_k, segment_k = entry(point_packed), entry(segment_packed)
        pf, sf = arrays.packed_f, arrays.packed_i
    exact: list[Any] = []  # the package's checks, built only when a query defers

    def exact_checks() -> Any:
        if not exact:
            exact.append(bucket_checks_for(world))
        return exact[0]

    if variant == "closure":

        def point_free(s: Any) -> bool:
            r = point_k(s[0], s[1])
            return r == FREE or (r == DEFER and exact_checks().point_free(s))

        def segment_free(a: Any, b: Any) -> bool:
            r = segment_k(a[0], a[1], b[0], b[1])
            return r == FREE or (r == DEFER and exact_checks().segment_free(a, b))

    else:

        def point_free(s: Any) -> bool:
            r = point_k(s[0], s[1], pf, sf)
            return r == FREE or (r == DEFER and exact_checks().point_free(s))

        def segment_free(a: Any, b: Any) -> bool:
            r = segment_k(a[0], a[1], b[0], b[1], pf, sf)
            return r == FREE or (r == DEFER and exact_checks().segment_free(a, b))

    return point_free, segment_free


# -- the planner ---------------------------------------------------------------------------


def plan_numba_rrtconnect(
    world: World, seed: int, *, variant: str = "closure", time_limit: float = TIME_LIMIT
) -> PlanResult:
    """OMPL RRTConnect + simplify as :func:`pgpp_geo.peers.plan_ompl_rrtconnect` wires it,
    with the numba checks of :func:`numba_checks`; validated by the same frame."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    name = f"numba-rrtconnect-{variant}"
    ompl_seed = int(seed) % (2**32 - 1) + 1

    def search(active: Any) -> Outcome:
        point_free, segment_free = numba_checks(world, variant)
        motions = [0]

        class NumbaMotionValidator(ob.MotionValidator):  # type: ignore[misc]
            def checkMotion(self, a: Any, b: Any, *last_valid: Any) -> bool:
                motions[0] += 1
                return segment_free(a, b)

        previous_level = ou.getLogLevel()
        ou.setLogLevel(ou.LOG_NONE)
        try:
            ou.RNG.setSeed(ompl_seed)
            space = ob.RealVectorStateSpace(2)
            bounds = ob.RealVectorBounds(2)
            xmin, ymin, xmax, ymax = world.bounds
            bounds.setLow(0, xmin)
            bounds.setLow(1, ymin)
            bounds.setHigh(0, xmax)
            bounds.setHigh(1, ymax)
            space.setBounds(bounds)
            ss = og.SimpleSetup(space)
            si = ss.getSpaceInformation()
            ss.setStateValidityChecker(point_free)
            validator = NumbaMotionValidator(ob.SpaceInformation(space))  # no C++ cycle
            si.setMotionValidator(validator)
            start, goal = space.allocState(), space.allocState()
            start[0], start[1] = world.start
            goal[0], goal[1] = world.goal
            ss.setStartAndGoalStates(start, goal)
            ss.setPlanner(og.RRTConnect(si))
            ss.setup()
            ss.solve(ob.timedPlannerTerminationCondition(float(time_limit)))
            planner_checks = motions[0]  # the simplifier's excluded, as the package counts
            path = None
            if ss.haveExactSolutionPath():
                ss.simplifySolution()
                sol = ss.getSolutionPath()
                path = np.array(
                    [(s[0], s[1]) for s in (sol.getState(i) for i in range(sol.getStateCount()))]
                )
        finally:
            ou.setLogLevel(previous_level)
        extra = {"ompl_seed": ompl_seed, "motion_checks": planner_checks}
        return Outcome(path, PlanStatus.ITERATION_LIMIT, planner_checks, {"extra": extra})

    return run_plan(world, name, search, seed=seed, recorder=None)


# -- verdict agreement ---------------------------------------------------------------------


def random_segments(world: World, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 4) segments: a third anywhere, a third short, a third on obstacle boundaries
    (tangent to circles, along or ending on rectangles' edges), where the kernels defer."""
    x0, y0, x1, y1 = world.bounds
    span = max(x1 - x0, y1 - y0)
    lo, hi = np.array([x0, y0]), np.array([x1, y1])
    k = n // 3
    anywhere = np.hstack((rng.uniform(lo, hi, size=(k, 2)), rng.uniform(lo, hi, size=(k, 2))))
    a = rng.uniform(lo, hi, size=(k, 2))
    step = rng.normal(size=(k, 2)) * span * 10.0 ** rng.uniform(-3, -1, size=(k, 1))
    short = np.hstack((a, np.clip(a + step, lo, hi)))
    rows = []
    obstacles = world.obstacles
    for _ in range(n - 2 * k):
        o = obstacles[rng.integers(len(obstacles))] if obstacles else None
        if o is None:
            rows.append(rng.uniform(np.tile(lo, 2), np.tile(hi, 2)))
            continue
        length = span * 10.0 ** rng.uniform(-3, -1)
        if isinstance(o, Circle):
            th = rng.uniform(0, 2 * math.pi)
            u = np.array([math.cos(th), math.sin(th)])
            p = np.asarray(o.center) + o.radius * u
            d = np.array([-u[1], u[0]]) * length
        else:
            axes = np.asarray(o.axes)
            half = np.array(o.size) / 2
            sx, sy = rng.choice([-1.0, 1.0], size=2)
            corner = np.asarray(o.center) + sx * half[0] * axes[0] + sy * half[1] * axes[1]
            along = axes[rng.integers(2)] * length
            # The corner itself or a point of the edge running from it along the x axis.
            p = corner - rng.uniform(0, 1) * rng.integers(2) * sx * 2 * half[0] * axes[0]
            d = along if rng.random() < 0.5 else rng.normal(size=2) * length
        if rng.random() < 0.5:  # ending on the boundary instead of passing it
            rows.append(np.concatenate((p, p - d)))
        else:
            rows.append(np.concatenate((p - d, p + d)))
    near = np.clip(np.array(rows).reshape(-1, 4), np.tile(lo, 2), np.tile(hi, 2))
    return np.vstack((anywhere, short, near))


def agreement(n: int, n_worlds: int) -> list[dict[str, Any]]:
    """Per family: segments and points where numba's verdict and bucket_grid's agree."""
    rows = []
    for family in FAMILIES:
        stats = {"family": family, "segments": 0, "agree": 0, "deferred": 0,
                 "points": 0, "points_agree": 0}  # fmt: skip
        for w, world in enumerate(family_worlds(family, n_worlds)):
            checks = bucket_checks_for(world)
            arrays = WorldArrays(world)
            point_free, segment_free = numba_checks(world, "packed")
            seg_k = entry(segment_packed)
            pf, pi = arrays.packed_f, arrays.packed_i
            rng = np.random.default_rng(1000 + w)
            for ax, ay, bx, by in random_segments(world, n, rng).tolist():
                ours = segment_free((ax, ay), (bx, by))
                stats["segments"] += 1
                stats["agree"] += ours == checks.segment_free((ax, ay), (bx, by))
                stats["deferred"] += seg_k(ax, ay, bx, by, pf, pi) == DEFER
            for ax, ay, _, _ in random_segments(world, n // 4, rng).tolist():
                stats["points"] += 1
                stats["points_agree"] += point_free((ax, ay)) == checks.point_free((ax, ay))
        log(f"agree {stats}")
        rows.append(stats)
    return rows


# -- per-call overhead ---------------------------------------------------------------------


def overhead(n_queries: int = 20000, repeats: int = 5) -> list[tuple[str, str, float]]:
    """ns per segment query through each variant, on the first world of some families."""
    out = []
    for family in ("paper", "1000-n100", "10000-n2000", "cluttered"):
        out += _overhead_world(family, n_queries, repeats)
    return out


def _overhead_world(family: str, n_queries: int, repeats: int) -> list[tuple[str, str, float]]:
    out = []
    world = family_worlds(family, 1)[0]
    checks = bucket_checks_for(world)
    arrays = WorldArrays(world)
    circ, rect, cst, cit, rst, rit, fs, iscal = arrays.arrays
    tup = arrays.arrays
    pf, pi = arrays.packed_f, arrays.packed_i
    # Short segments, like RRTConnect's motions (a few hundredths of the extent).
    segs = random_segments(world, 3 * n_queries, np.random.default_rng(5))[n_queries:-n_queries]
    segs = segs.tolist()
    t0 = time.perf_counter()
    _, seg_c = arrays.closure()
    compile_closure = time.perf_counter() - t0
    (_, seg_closure_disp) = arrays._closure  # type: ignore[misc]
    cf = _cfunc_for(arrays)
    segment_args(*segs[0], circ, rect, cst, cit, rst, rit, fs, iscal)  # compile
    segment_tuple(*segs[0], tup)
    seg_args_e, seg_tuple_e, seg_packed_e = (
        entry(segment_args), entry(segment_tuple), entry(segment_packed)
    )  # fmt: skip
    sf = checks.segment_free
    variants: dict[str, Callable[[float, float, float, float], Any]] = {
        "python bucket_grid segment_free": lambda ax, ay, bx, by: sf((ax, ay), (bx, by)),
        "numba separate arrays (12 args)": lambda ax, ay, bx, by: segment_args(
            ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal
        ),
        "numba separate arrays, entry point": lambda ax, ay, bx, by: seg_args_e(
            ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal
        ),
        "numba tuple of arrays": lambda ax, ay, bx, by: segment_tuple(ax, ay, bx, by, tup),
        "numba tuple of arrays, entry point": lambda ax, ay, bx, by: seg_tuple_e(
            ax, ay, bx, by, tup
        ),
        "numba packed (2 arrays)": lambda ax, ay, bx, by: segment_packed(ax, ay, bx, by, pf, pi),
        "numba packed, entry point": lambda ax, ay, bx, by: seg_packed_e(ax, ay, bx, by, pf, pi),
        "numba closure per world (4 floats)": lambda ax, ay, bx, by: seg_closure_disp(
            ax, ay, bx, by
        ),
        "numba closure per world, entry point": lambda ax, ay, bx, by: seg_c(ax, ay, bx, by),
        "numba cfunc via ctypes": lambda ax, ay, bx, by: cf(ax, ay, bx, by),
        "empty Python function (floor)": lambda ax, ay, bx, by: 1,
    }
    # Warm every variant (the dispatchers compile on first call).
    for fn in variants.values():
        fn(*segs[0])
    for label, fn in variants.items():
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            for ax, ay, bx, by in segs:
                fn(ax, ay, bx, by)
            best = min(best, (time.perf_counter() - t0) / len(segs))
        out.append((family, label, best * 1e9))
        log(f"{family}: {label}: {best * 1e9:.0f} ns")
    out.append((family, "closure compile per world (ms)", compile_closure * 1e3))
    log(f"{family}: closure compile {compile_closure:.2f} s")
    return out


def _cfunc_for(arrays: WorldArrays) -> Callable[..., int]:
    circ, rect, cst, cit, rst, rit, fs, iscal = arrays.arrays

    @cfunc(types.int64(types.float64, types.float64, types.float64, types.float64))
    def segment(ax, ay, bx, by):  # type: ignore[no-untyped-def]
        return _segment_core(ax, ay, bx, by, circ, rect, cst, cit, rst, rit, fs, iscal)

    proto = ctypes.CFUNCTYPE(ctypes.c_int64, *[ctypes.c_double] * 4)
    fn = proto(segment.address)
    fn._keep = segment  # type: ignore[attr-defined]
    return fn


# -- the table -----------------------------------------------------------------------------


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def one(world: World, column: str, seed: int) -> dict[str, Any]:
    """One timed plan of ``column``: "package", or a numba variant ("packed", "closure")."""
    t0 = time.perf_counter()
    if column == "package":
        result = get_planner("ompl-rrtconnect")(world, seed=seed)
    else:
        result = plan_numba_rrtconnect(world, seed, variant=column)
    wall = time.perf_counter() - t0
    ok = result.status == PlanStatus.SOLVED
    return {"wall": wall, "ok": ok, "status": result.status.value,
            "length": result.length if ok else None,
            "checks": result.extra.get("motion_checks")}  # fmt: skip


WARM = ("package", "packed", "closure")
COLD = ("package", "packed")  # a per-world closure would compile inside every cold plan


def _median(values: list[float]) -> str:
    return f"{np.median(values):.2f}" if values else "-"


def table(n_worlds: int, seeds: list[int], families: list[str]) -> list[str]:
    """Every run, interleaved; one Markdown row a family."""
    runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="peer-numba-", dir="/tmp") as tmp:
        for family in families:
            for world in family_worlds(family, n_worlds):
                path = Path(tmp) / f"{family}-{world.name}.toml"
                save_world(world, path)
                tag = {"family": family, "world": world.name}
                for k, seed in enumerate(seeds):  # cold: a freshly loaded World each
                    for column in COLD if k % 2 == 0 else COLD[::-1]:
                        r = one(load_world(path), column, seed)
                        runs.append({**r, **tag, "seed": seed, "column": column, "mode": "cold"})
                for column in WARM:  # warm-up (the closure compiles here), untimed
                    one(world, column, seeds[0])
                for k, seed in enumerate(seeds):
                    for column in WARM if k % 2 == 0 else WARM[::-1]:
                        r = one(world, column, seed)
                        runs.append({**r, **tag, "seed": seed, "column": column, "mode": "warm"})
                mine = [r for r in runs if r["world"] == world.name and r["family"] == family]
                log(f"{family} {world.name} ({len(world.obstacles)}): " + ", ".join(
                    f"{r['mode'][0]}-{r['column']}-{r['seed']} {r['wall'] * 1e3:.0f}ms"
                    f"{'' if r['ok'] else ' FAIL'}" for r in mine))  # fmt: skip
    lines = [
        "| family | runs | package warm ms | packed warm ms | closure warm ms "
        "| packed/package warm | closure/package warm | package cold ms | packed cold ms "
        "| packed/package cold | ok package | ok packed | ok closure "
        "| length numba/package | same path |",
        "|" + "---|" * 15,
    ]
    for family in families:
        by: dict[tuple[str, str], dict[tuple[str, int], dict[str, Any]]] = {}
        for r in runs:
            if r["family"] == family:
                by.setdefault((r["mode"], r["column"]), {})[r["world"], r["seed"]] = r

        def ms(mode: str, column: str, by: dict = by) -> str:
            return f"{np.median([r['wall'] for r in by[mode, column].values()]) * 1e3:.1f}"

        def ratio(mode: str, column: str, by: dict = by) -> str:
            base, mine = by[mode, "package"], by[mode, column]
            return _median([mine[k]["wall"] / base[k]["wall"] for k in base])

        def ok(column: str, by: dict = by) -> str:
            warm = by["warm", column].values()
            return f"{sum(r['ok'] for r in warm)}/{len(warm)}"

        base = by["warm", "package"]
        numba_runs = [r for c in ("packed", "closure") for r in by["warm", c].items()]
        lengths = [r["length"] / base[k]["length"] for k, r in numba_runs
                   if r["ok"] and base[k]["ok"]]  # fmt: skip
        same = sum(r["length"] == base[k]["length"] and r["checks"] == base[k]["checks"]
                   for k, r in numba_runs)  # fmt: skip
        cells = [
            family, str(len(base)), ms("warm", "package"), ms("warm", "packed"),
            ms("warm", "closure"), ratio("warm", "packed"), ratio("warm", "closure"),
            ms("cold", "package"), ms("cold", "packed"), ratio("cold", "packed"),
            ok("package"), ok("packed"), ok("closure"),
            f"{np.median(lengths):.4f}" if lengths else "-", f"{same}/{len(numba_runs)}",
        ]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return lines


# -- numba's start-up cost -----------------------------------------------------------------


STARTUP_CHILD = """
import os, sys, time, json
t0 = time.perf_counter()
sys.argv = ["x"]
sys.path.insert(0, {bench!r})
import peer_numba as p
t1 = time.perf_counter()
c = p.warm_up()
t2 = time.perf_counter()
w = p.family_worlds("paper", 1)[0]
a = p.WorldArrays(w)
t3 = time.perf_counter()
a.closure()
t4 = time.perf_counter()
print("RESULT " + json.dumps({{"numba_import": p.T_NUMBA_IMPORT, "module_import": t1 - t0,
      "packed_compile": c, "arrays": t3 - t2, "closure_compile": t4 - t3}}))
"""


def startup() -> list[str]:
    cache_dir = tempfile.mkdtemp(prefix="numba-cache-", dir="/tmp/peer-scratch")
    code = STARTUP_CHILD.format(bench=str(Path(__file__).resolve().parent))
    lines = []
    for label, env in (
        ("no cache", {}),
        ("cache=True, first (writes)", {"PEER_NUMBA_CACHE": "1", "NUMBA_CACHE_DIR": cache_dir}),
        ("cache=True, cached", {"PEER_NUMBA_CACHE": "1", "NUMBA_CACHE_DIR": cache_dir}),
    ):
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              env={**os.environ, **env}, cwd="/tmp/peer-scratch")  # fmt: skip
        res = [json.loads(x[7:]) for x in done.stdout.splitlines() if x.startswith("RESULT ")]
        lines.append(f"{label}: {res[0] if res else done.stderr[-500:]}")
        log(lines[-1])
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worlds", type=int, default=5)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--family", action="append", help=f"one of {', '.join(FAMILIES)}")
    ap.add_argument("--agree", type=int, metavar="N", help="check N segments a world")
    ap.add_argument("--overhead", action="store_true", help="per-call costs of the variants")
    ap.add_argument("--startup", action="store_true", help="numba import/compile in children")
    args = ap.parse_args()
    log(f"numba {numba.__version__}, import {T_NUMBA_IMPORT:.2f} s; warm-up {warm_up():.2f} s")
    if args.startup:
        print("\n".join(startup()))
    elif args.overhead:
        for family, label, ns in overhead():
            print(f"| {family} | {label} | {ns:.0f} |")
    elif args.agree:
        for row in agreement(args.agree, args.worlds):
            print(json.dumps(row))
    else:
        print("\n".join(table(args.worlds, args.seeds, args.family or list(FAMILIES))))


if __name__ == "__main__":
    main()
