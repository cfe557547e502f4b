"""Compiled point and segment checks (numba, built ahead of time) for :mod:`.bucket_grid`.

OMPL asks :class:`~pgpp_geo.geometry.bucket_grid.BucketChecks` about one state or one motion per
call,
hundreds of thousands of times a plan. The kernels here are its plain-Python closures'
arithmetic written out over two packed arrays (:func:`pack`): the same bounds test, the same
column-by-column cell walk, the same float filters with the same margin. They return
:data:`FREE`, :data:`BLOCKED` or :data:`IN_DOUBT` (a query within the margin of some
obstacle's boundary); ``BucketChecks`` hands an in-doubt query to its plain-Python closure,
which asks the package's exact test, so the verdicts are bucket_grid's, never approximations
of them (tests/test_bucket_kernel.py).

They run only from the module built ahead of time (:mod:`pgpp_geo.compiled`: found in this
file's numba cache folder, or built inside :func:`~pgpp_geo.compiled.building_ahead`, which
``pgpp_geo.pgpp.planner.load_kernels`` enters), never under numba's own compiler at plan
time: starting numba costs 0.5-1 s a process, more than most OMPL plans. Without the module
(no C compiler, ``NUMBA_DISABLE_JIT``, nothing built yet), :func:`compiled_checks` is None and
``BucketChecks`` keeps the plain-Python closures. The module's functions are called directly
(no type dispatch per call) with floats and the buffer's address.

A polygon has no float filter: past its box grown by the margin (where no rounding of the
exact test reaches), the kernels run :func:`~pgpp_geo.geometry.exact.polygon_contains_at` and
:func:`~pgpp_geo.geometry.exact.polygon_span_at` themselves, compiled from
:mod:`pgpp_geo.geometry.exact`'s source as the light kernel compiles the circles' (the same
operations in the same order: the same floats as the plain-Python closures' calls), so a
polygon never puts a query in doubt. They come after the circles and rectangles (a segment's
on a second walk over its cells), and only when the header counts polygons: a world without
any computes what it did before, at the same cost.

The packed buffer (:func:`pack`), one int64 array the kernels read at its address (an int:
no array to unbox and reference-count a call, ~90 ns less than two arrays on this machine):
a header ``(nx, ny, circles, rectangles, ints, floats, polygons, vertices)``, the CSR arrays
of the grid's cells per kind (the circles' starts and their own indices, then the
rectangles', then the polygons'), the polygons' first vertices (``polygons + 1``: polygon
``k``'s are ``start[k]:start[k + 1]``), then ``floats`` float64 values: ``(xmin, ymin, xmax,
ymax, x0, y0, cell, margin)``, the circles' rows ``(cx, cy, (r + m)^2, (r - m)^2 or -1,
r^2)``, the rectangles' ``(cx, cy, cos, sin, hx, hy)``, the polygons' boxes grown by the
margin ``(cx, cy, hx, hy)``, then every polygon's vertices' x, then their y.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from pgpp_geo import compiled
from pgpp_geo.geometry import exact

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from pgpp_geo.geometry.world import BoxGrid

__all__ = [
    "BLOCKED",
    "CIRCLE",
    "FREE",
    "IN_DOUBT",
    "POLYGON",
    "RECTANGLE",
    "compiled_checks",
    "load_checks",
    "pack",
]

BLOCKED, FREE, IN_DOUBT = 0, 1, 2
# The obstacles' kinds in :func:`pack` (and bucket_grid's cells).
CIRCLE, RECTANGLE, POLYGON = 0, 1, 2
# The buffer's header: nx, ny, circles, rectangles, ints (with it), floats, polygons, vertices.
_HEAD = 8

_KERNELS = compiled.Kernels(__name__, "bucket", depends=("pgpp_geo.geometry.exact",))
_kernel = _KERNELS.kernel


# numba.carray and pointers from an address for it (numba's intrinsics), bound when numba
# starts (compiled.Kernels.on_jit).
carray: Any = None
_i64_ptr: Any = None
_f64_ptr: Any = None


def _pointers() -> dict[str, Any]:
    import numba
    from numba import types
    from numba.extending import intrinsic

    def pointer(kind: Any) -> Any:
        @intrinsic
        def to_pointer(typingctx: Any, address: Any) -> Any:
            sig = types.CPointer(kind)(types.intp)

            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

            return sig, codegen

        return to_pointer

    return {
        "carray": numba.carray,
        "_i64_ptr": pointer(types.int64),
        "_f64_ptr": pointer(types.float64),
    }


_KERNELS.on_jit.append(_pointers)


@_kernel(inline="always")
def _unpack(address):
    """Views of the packed buffer at ``address`` (module notes).

    Ints ``i``, floats ``f``, the circles' and rectangles' rows, and the two kinds' CSR arrays.
    """
    h = carray(_i64_ptr(address), (_HEAD,))
    nc, nr, ni, nf = h[2], h[3], h[4], h[5]
    ncell = h[0] * h[1]
    i = carray(_i64_ptr(address), (ni,))
    f = carray(_f64_ptr(address + 8 * ni), (nf,))
    circ = f[8 : 8 + 5 * nc].reshape((nc, 5))
    rect = f[8 + 5 * nc : 8 + 5 * nc + 6 * nr].reshape((nr, 6))
    o = _HEAD
    cst = i[o : o + ncell + 1]
    o += ncell + 1
    cit = i[o : o + cst[ncell]]
    o += cst[ncell]
    rst = i[o : o + ncell + 1]
    o += ncell + 1
    rit = i[o : o + rst[ncell]]
    return i, f, circ, rect, cst, cit, rst, rit


@_kernel(inline="always")
def _unpack_polygons(i, f, cst, rst):
    """The polygons' views (module notes), after the circles' and rectangles' in ``i`` and ``f``.

    Their rows, their CSR arrays, their first vertices, and the vertices' x and y.
    """
    npoly, nv = i[6], i[7]
    ncell = i[0] * i[1]
    o = 8 + 5 * i[2] + 6 * i[3]
    poly = f[o : o + 4 * npoly].reshape((npoly, 4))
    o += 4 * npoly
    vx = f[o : o + nv]
    vy = f[o + nv : o + 2 * nv]
    o = _HEAD + 2 * (ncell + 1) + cst[ncell] + rst[ncell]
    pst = i[o : o + ncell + 1]
    o += ncell + 1
    pit = i[o : o + pst[ncell]]
    o += pst[ncell]
    vst = i[o : o + npoly + 1]
    return poly, pst, pit, vst, vx, vy


@_kernel(inline="always")
def _cell_of(x, y, f, i):
    """The grid cell of the point ``(x, y)`` in the bounds (BoxGrid.cell_of's)."""
    last_x, ny = i[0] - 1, i[1]
    last_y = ny - 1
    ix = math.floor((x - f[4]) / f[6])
    iy = math.floor((y - f[5]) / f[6])
    return (ix if ix < last_x else last_x) * ny + (iy if iy < last_y else last_y)


@_kernel(inline="always")
def _point(x, y, f, i, circ, rect, cst, cit, rst, rit):
    """bucket_grid's point_free: FREE, BLOCKED, or IN_DOUBT where it asks World.point_free."""
    if not (f[0] <= x <= f[2] and f[1] <= y <= f[3]):
        return BLOCKED
    margin = f[7]
    c = _cell_of(x, y, f, i)
    for j in range(cst[c], cst[c + 1]):
        k = cit[j]
        dx = x - circ[k, 0]
        dy = y - circ[k, 1]
        if dx * dx + dy * dy <= circ[k, 4]:  # in_disk's arithmetic: no margin needed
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
        return IN_DOUBT
    if i[6] == 0:  # no polygons: the circles' and rectangles' verdict
        return FREE
    poly, pst, pit, vst, vx, vy = _unpack_polygons(i, f, cst, rst)
    for j in range(pst[c], pst[c + 1]):
        k = pit[j]
        if abs(x - poly[k, 0]) > poly[k, 2] or abs(y - poly[k, 1]) > poly[k, 3]:
            continue
        if polygon_contains_at(x, y, vx, vy, vst[k], vst[k + 1]):
            return BLOCKED
    return FREE


# The box slabs are geometry.exact's, compiled here (bucket_grid's filter uses them too), and
# the polygons' exact tests, with the globals they read here (Kernels.jit compiles another
# module's function with this module's).
box_span_at = _kernel(inline="always")(exact.box_span_at)
box_meets_at = _kernel(inline="always")(exact.box_meets_at)
polygon_contains_at = _kernel()(exact.polygon_contains_at)
polygon_span_at = _kernel()(exact.polygon_span_at)
VERTEX_ULPS, _EPS = exact.VERTEX_ULPS, exact._EPS


@_kernel()
def _polygon_meets(ax, ay, bx, by, dx, dy, vx, vy, start, stop):
    """Whether ``a + t d`` meets the polygon: exact.polygon_entry's two spans, its operands.

    From ``a``, and back from the end ``b`` as the caller has it (not ``a + d``).
    """
    t0, t1 = polygon_span_at(ax, ay, dx, dy, vx, vy, start, stop)
    if t0 <= t1:
        return True
    s0, s1 = polygon_span_at(bx, by, -dx, -dy, vx, vy, start, stop)
    return s0 <= s1


@_kernel(inline="always")
def _columns(ax, ay, bx, by, dx, dy, f, i):
    """The segment's walk: from the end with the smaller x, its step, its first and last column.

    The columns of its x extent widened by the margin, clamped to the grid.
    """
    x0, cell, margin = f[4], f[6], f[7]
    last_x = i[0] - 1
    if dx >= 0.0:
        sx, sy, ex, step_x, step_y = ax, ay, bx, dx, dy
    else:
        sx, sy, ex, step_x, step_y = bx, by, ax, -dx, -dy
    first = math.floor((sx - margin - x0) / cell)
    first = 0 if first < 0 else (last_x if first > last_x else first)
    last = math.floor((ex + margin - x0) / cell)
    last = last_x if last > last_x else last
    return sx, sy, step_x, step_y, first, last


@_kernel(inline="always")
def _column_cells(col, first, last, sx, sy, step_x, step_y, f, i):
    """The first and last cell of column ``col`` the walk visits.

    The rows of the segment's extent within the column's slab, widened by the margin.
    """
    x0, y0, cell, margin = f[4], f[5], f[6], f[7]
    last_y = i[1] - 1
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
    base = col * i[1]
    return base + row_lo, base + row_hi


@_kernel()
def point_check(x, y, address):
    """The point ``(x, y)``: FREE, BLOCKED or IN_DOUBT (the packed buffer at ``address``)."""
    i, f, circ, rect, cst, cit, rst, rit = _unpack(address)
    return _point(x, y, f, i, circ, rect, cst, cit, rst, rit)


@_kernel()
def segment_check(ax, ay, bx, by, address):
    """The closed segment ``a -> b``: FREE, BLOCKED or IN_DOUBT (bucket_grid's walk).

    The circles and rectangles first, then (in a world with polygons) the polygons on a
    second walk over the same cells.
    """
    i, f, circ, rect, cst, cit, rst, rit = _unpack(address)
    xmin, ymin, xmax, ymax = f[0], f[1], f[2], f[3]
    if not (
        xmin <= ax <= xmax and ymin <= ay <= ymax and xmin <= bx <= xmax and ymin <= by <= ymax
    ):
        return BLOCKED
    dx = bx - ax
    dy = by - ay
    dd = dx * dx + dy * dy
    if dd == 0.0:
        return _point(ax, ay, f, i, circ, rect, cst, cit, rst, rit)
    margin = f[7]
    sx, sy, step_x, step_y, first, last = _columns(ax, ay, bx, by, dx, dy, f, i)
    in_doubt = False
    for col in range(first, last + 1):
        c0, c1 = _column_cells(col, first, last, sx, sy, step_x, step_y, f, i)
        for c in range(c0, c1 + 1):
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
                in_doubt = True
            for j in range(rst[c], rst[c + 1]):
                k = rit[j]
                fx = ax - rect[k, 0]
                fy = ay - rect[k, 1]
                cs, sn, hx, hy = rect[k, 2], rect[k, 3], rect[k, 4], rect[k, 5]
                px = fx * cs + fy * sn
                py = fy * cs - fx * sn
                qx = dx * cs + dy * sn
                qy = dy * cs - dx * sn
                if not box_meets_at(px, py, qx, qy, hx + margin, hy + margin):
                    continue
                if (
                    hx > margin
                    and hy > margin
                    and box_meets_at(px, py, qx, qy, hx - margin, hy - margin)
                ):
                    return BLOCKED
                in_doubt = True
    verdict = IN_DOUBT if in_doubt else FREE
    if i[6] == 0:  # no polygons
        return verdict
    poly, pst, pit, vst, vx, vy = _unpack_polygons(i, f, cst, rst)
    for col in range(first, last + 1):
        c0, c1 = _column_cells(col, first, last, sx, sy, step_x, step_y, f, i)
        for c in range(c0, c1 + 1):
            for j in range(pst[c], pst[c + 1]):
                k = pit[j]
                px = ax - poly[k, 0]
                py = ay - poly[k, 1]
                if box_meets_at(px, py, dx, dy, poly[k, 2], poly[k, 3]) and _polygon_meets(
                    ax, ay, bx, by, dx, dy, vx, vy, vst[k], vst[k + 1]
                ):
                    return BLOCKED
    return verdict


def pack(
    bounds: Sequence[float],
    grid: BoxGrid,
    margin: float,
    params: Sequence[tuple[Any, ...]],
    kind: np.ndarray,
) -> np.ndarray:
    """The packed buffer of bucket_grid's per-obstacle ``params`` over its ``grid``.

    ``kind`` (n,) int: each obstacle's, :data:`CIRCLE`, :data:`RECTANGLE` or :data:`POLYGON`.
    See the module notes: int64, its float part viewed as float64; of ``params``, the circles'
    first five floats, the rectangles' first six, the polygons' first four and their vertices'
    x and y (lists, the fifth and sixth). The kernels read it at its address
    (``buf.ctypes.data``): keep it alive, unchanged, while they may.
    """
    order = (CIRCLE, RECTANGLE, POLYGON)
    kinds = kind.tolist()
    rows = [[p for p, k in zip(params, kinds, strict=True) if k == of] for of in order]
    circles, rects, polygons = rows
    local = np.empty(len(params), dtype=np.int64)  # each obstacle's index within its kind
    for of, chosen in zip(order, rows, strict=True):
        local[kind == of] = np.arange(len(chosen))

    def csr(chosen_kind: int) -> list[np.ndarray]:
        chosen = kind[grid.items] == chosen_kind
        starts = np.concatenate(([0], np.cumsum(chosen)))[grid.starts]
        return [starts.astype(np.int64), local[grid.items[chosen]].astype(np.int64)]

    xs = [x for p in polygons for x in p[4]]
    ys = [y for p in polygons for y in p[5]]
    floats = np.concatenate(
        (
            np.array([*bounds, grid.x0, grid.y0, grid.cell, margin], dtype=np.float64),
            np.array([p[:5] for p in circles], dtype=np.float64).ravel(),
            np.array([p[:6] for p in rects], dtype=np.float64).ravel(),
            np.array([p[:4] for p in polygons], dtype=np.float64).ravel(),
            np.array(xs + ys, dtype=np.float64),
        )
    )
    first = np.concatenate(([0], np.cumsum([len(p[4]) for p in polygons], dtype=np.int64)))
    ints = np.concatenate((*csr(CIRCLE), *csr(RECTANGLE), *csr(POLYGON), first))
    ni = _HEAD + len(ints)
    head = [grid.nx, grid.ny, len(circles), len(rects), ni, len(floats), len(polygons), len(xs)]
    buf = np.empty(ni + len(floats), dtype=np.int64)
    buf[:_HEAD] = head
    buf[_HEAD:ni] = ints
    buf[ni:] = floats.view(np.int64)
    return buf


# The types the checks are built for: a point or segment's floats, the buffer's address.
_EXPORTS = {"point_check": (0.0, 0.0, 0), "segment_check": (0.0, 0.0, 0.0, 0.0, 0)}


def compiled_checks() -> tuple[Callable[..., int], Callable[..., int]] | None:
    """``(point_check, segment_check)`` from the module built ahead of time, None without one.

    The module is built first inside :func:`~pgpp_geo.compiled.building_ahead` if it can be.
    """
    module = _KERNELS.prebuilt("checks", _EXPORTS)
    return None if module is None else (module.point_check, module.segment_check)


def load_checks() -> bool:
    """Load the compiled checks now; whether they are loaded.

    Their prebuilt module takes about a millisecond, built first if this machine has none
    (5-20 s once). The ``pgpp`` command calls it first for the OMPL planners
    (``pgpp_geo.pgpp.planner.load_kernels`` does too).
    """
    with compiled.building_ahead():
        return compiled_checks() is not None
