"""Compiled raster tiles (numba, built ahead of time) for :mod:`.raster`: the same cell tests.

:meth:`pgpp_geo.geometry.raster.Raster._compute_block` tests each obstacle against the cells
of its bounding box, in numpy batches; :func:`fill_block` makes the same tests cell by cell in
one compiled loop, written with the same operations in the same order (a cell's closed test
square against a circle's centre, clamped per axis; against a rectangle's bounding box, then
its four edges as separating axes), so every cell gets the same bit. The numpy path stays
where the prebuilt module is not found (:func:`compiled_filler` is None): numba is never
started for the raster.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from pgpp_geo import compiled

if TYPE_CHECKING:
    from collections.abc import Callable

__all__ = ["compiled_filler", "fill_block", "load_filler"]

_KERNELS = compiled.Kernels(__name__, "raster")
_kernel = _KERNELS.kernel


@_kernel(inline="always")
def _span(low, high, origin, s, h, start, n):
    """Raster._cell_span for one obstacle along one axis: (first, last) cell, float math."""
    lo = min(max(np.floor((low - h - origin) / s) - 1.0, float(start)), float(start + n))
    hi = min(max(np.ceil((high + h - origin) / s) + 1.0, float(start - 1)), float(start + n - 1))
    return int(lo), int(hi)


@_kernel()
def fill_block(
    out, i0, j0, f, circ_center, circ_r2, circ_bounds, rect_bounds, rect_start, rect_edge,
    rect_reach,
):  # fmt: skip
    """Mark in ``out`` (ni, nj) bool the cells ``(i0 + a, j0 + b)`` a shape's test meets.

    ``f`` = (origin x, origin y, cell size, half test square); per circle its centre (k, 2),
    squared radius (k,) and bounding box (k, 4); per rectangle its bounding box (m, 4), its
    edges' starts and vectors (m, 4, 2) and their reaches (m, 4). Each shape meets the cells
    of its bounding box in the block (``Raster._cell_span``'s).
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


# Arguments of the types fill_block is built for (C-contiguous arrays).
_EXPORTS = {
    "fill_block": (
        np.zeros((1, 1), dtype=bool), 0, 0, np.zeros(4), np.zeros((1, 2)), np.zeros(1),
        np.zeros((1, 4)), np.zeros((1, 4)), np.zeros((1, 4, 2)), np.zeros((1, 4, 2)),
        np.zeros((1, 4)),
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
