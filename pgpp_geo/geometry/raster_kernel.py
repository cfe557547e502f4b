"""Compiled raster tiles (numba, built ahead of time) for :mod:`.raster`: the same cell tests.

:meth:`pgpp_geo.geometry.raster.Raster._compute_block` tests each obstacle against the cells
of its bounding box, in numpy batches; :func:`fill_block` makes the same tests cell by cell in
one compiled loop, written with the same operations in the same order (a cell's closed test
square against a circle's centre, clamped per axis; against a rectangle's bounding box, then
its four edges as separating axes; against a polygon's grown bounding box, then each edge as a
segment by separating axes, then the centre by :func:`~pgpp_geo.geometry.exact.polygon_contains_at`,
compiled here), so every cell gets the same bit. The numpy path stays
where the prebuilt module is not found (:func:`compiled_filler` is None): numba is never
started for the raster.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from pgpp_geo import compiled
from pgpp_geo.geometry import exact

if TYPE_CHECKING:
    from collections.abc import Callable

__all__ = ["compiled_filler", "fill_block", "load_filler"]

_KERNELS = compiled.Kernels(__name__, "raster", depends=("pgpp_geo.geometry.exact",))
_kernel = _KERNELS.kernel

polygon_contains_at = _kernel()(exact.polygon_contains_at)


@_kernel(inline="always")
def _span(low, high, origin, s, h, start, n):
    """Raster._cell_span for one obstacle along one axis: (first, last) cell, float math."""
    lo = min(max(np.floor((low - h - origin) / s) - 1.0, float(start)), float(start + n))
    hi = min(max(np.ceil((high + h - origin) / s) + 1.0, float(start - 1)), float(start + n - 1))
    return int(lo), int(hi)


@_kernel()
def fill_block(
    out, i0, j0, f, circ_center, circ_r2, circ_bounds, rect_bounds, rect_start, rect_edge,
    rect_reach, poly_bounds, poly_half, poly_start, poly_x, poly_y,
):  # fmt: skip
    """Mark in ``out`` (ni, nj) bool the cells ``(i0 + a, j0 + b)`` a shape's test meets.

    ``f`` = (origin x, origin y, cell size, half test square); per circle its centre (k, 2),
    squared radius (k,) and bounding box (k, 4); per rectangle its bounding box (m, 4), its
    edges' starts and vectors (m, 4, 2) and their reaches (m, 4); per polygon its bounding
    box grown by its slack (p, 4), its test square's half side (p,) and its vertices
    ``poly_x[poly_start[k]:poly_start[k + 1]]``, ``poly_y[...]`` (``shapes.polygon_rings``).
    Each shape meets the cells of its bounding box in the block (``Raster._cell_span``'s).
    """
    ox, oy, s, h = f[0], f[1], f[2], f[3]
    ni, nj = out.shape
    for k in range(len(circ_r2)):
        i_lo, i_hi = _span(circ_bounds[k, 0], circ_bounds[k, 2], ox, s, h, i0, ni)
        j_lo, j_hi = _span(circ_bounds[k, 1], circ_bounds[k, 3], oy, s, h, j0, nj)
        cx, cy, r2 = circ_center[k, 0], circ_center[k, 1], circ_r2[k]
        for i in range(i_lo, i_hi + 1):
            x = ox + i * s
            dx = min(max(cx, x - h), x + h) - cx
            for j in range(j_lo, j_hi + 1):
                y = oy + j * s
                dy = min(max(cy, y - h), y + h) - cy
                if dx * dx + dy * dy <= r2:
                    out[i - i0, j - j0] = True
    for k in range(len(rect_reach)):
        b0, b1, b2, b3 = rect_bounds[k, 0], rect_bounds[k, 1], rect_bounds[k, 2], rect_bounds[k, 3]
        i_lo, i_hi = _span(b0, b2, ox, s, h, i0, ni)
        j_lo, j_hi = _span(b1, b3, oy, s, h, j0, nj)
        for i in range(i_lo, i_hi + 1):
            x = ox + i * s
            if not (x + h >= b0 and x - h <= b2):
                continue
            for j in range(j_lo, j_hi + 1):
                y = oy + j * s
                if not (y + h >= b1 and y - h <= b3):
                    continue
                inside = True
                for e in range(4):
                    ax, ay = rect_start[k, e, 0], rect_start[k, e, 1]
                    ex, ey = rect_edge[k, e, 0], rect_edge[k, e, 1]
                    if not (ex * (y - ay) - ey * (x - ax) + h * rect_reach[k, e] >= 0):
                        inside = False
                        break
                if inside:
                    out[i - i0, j - j0] = True
    for k in range(len(poly_half)):
        _fill_polygon(out, i0, j0, f, poly_bounds[k], poly_half[k], poly_start[k],
                      poly_start[k + 1], poly_x, poly_y)  # fmt: skip


@_kernel()
def _fill_polygon(out, i0, j0, f, bounds, hp, first, stop, poly_x, poly_y):
    """fill_block's cells of one polygon: its vertices ``first .. stop - 1``, ``bounds`` grown.

    A cell meets it when its square (half side ``hp``) meets an edge, by separating axes:
    the square's two axes, then the edge's normal (the square's farthest corner gains
    ``hp (|ex| + |ey|)``); else when its centre lies inside (no edge meeting the square, the
    square lies wholly inside or wholly outside). Raster._polygon_hits makes the same tests.
    Two shortcuts give the same bits: a column tests only the edges whose x range meets its
    squares' (the first separating axis), and in conservative mode (``h > 0``) a run of cells
    down a column that meet no edge is inside or outside as a whole (their squares, grown by
    the slack, overlap, and no edge comes near them), so its first cell's centre decides.
    """
    ox, oy, s, h = f[0], f[1], f[2], f[3]
    ni, nj = out.shape
    b0, b1, b2, b3 = bounds[0], bounds[1], bounds[2], bounds[3]
    i_lo, i_hi = _span(b0, b2, ox, s, h, i0, ni)
    j_lo, j_hi = _span(b1, b3, oy, s, h, j0, nj)
    near = np.empty(stop - first, dtype=np.int64)
    for i in range(i_lo, i_hi + 1):
        x = ox + i * s
        if not (x + h >= b0 and x - h <= b2):
            continue
        m = 0
        for e in range(first, stop):
            n = e + 1 if e + 1 < stop else first
            if x + hp >= min(poly_x[e], poly_x[n]) and x - hp <= max(poly_x[e], poly_x[n]):
                near[m] = e
                m += 1
        run = -1  # the inside verdict of the run of cells meeting no edge (-1: no run)
        for j in range(j_lo, j_hi + 1):
            y = oy + j * s
            if out[i - i0, j - j0] or not (y + h >= b1 and y - h <= b3):
                run = -1  # set already (the bits are an "or"), or outside the box
                continue
            met = False
            for c in range(m):
                e = near[c]
                n = e + 1 if e + 1 < stop else first
                x0, y0, x1, y1 = poly_x[e], poly_y[e], poly_x[n], poly_y[n]
                ex, ey = x1 - x0, y1 - y0
                if (
                    y + hp >= min(y0, y1) and y - hp <= max(y0, y1)
                    and abs(ex * (y - y0) - ey * (x - x0)) <= hp * (abs(ex) + abs(ey))
                ):  # fmt: skip
                    met = True
                    break
            if met:
                out[i - i0, j - j0] = True
                run = -1
                continue
            if run < 0 or h == 0.0:  # centre mode: the centres' points do not touch
                run = 1 if polygon_contains_at(x, y, poly_x, poly_y, first, stop) else 0
            if run == 1:
                out[i - i0, j - j0] = True


# Arguments of the types fill_block is built for (C-contiguous arrays).
_EXPORTS = {
    "fill_block": (
        np.zeros((1, 1), dtype=bool), 0, 0, np.zeros(4), np.zeros((1, 2)), np.zeros(1),
        np.zeros((1, 4)), np.zeros((1, 4)), np.zeros((1, 4, 2)), np.zeros((1, 4, 2)),
        np.zeros((1, 4)), np.zeros((1, 4)), np.zeros(1), np.zeros(2, dtype=np.int64),
        np.zeros(3), np.zeros(3),
    )
}  # fmt: skip


def compiled_filler() -> Callable[..., Any] | None:
    """``fill_block`` from the module built ahead of time, None without one.

    The module is built first inside :func:`~pgpp_geo.compiled.building_ahead` if it can be.
    """
    module = _KERNELS.prebuilt("tiles", _EXPORTS)
    return None if module is None else module.fill_block


def load_filler() -> bool:
    """Load the compiled raster now; whether it is loaded.

    About a millisecond; built first if this machine has none (5-20 s once).
    """
    with compiled.building_ahead():
        return compiled_filler() is not None
