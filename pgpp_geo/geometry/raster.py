"""On-demand occupancy grid over a world's exact shapes, rasterised tile by tile when touched.

Cell ``(i, j)`` is centred on ``(xmin + i * cell_size, ymin + j * cell_size)``, so with the
paper's unit grid its integer start and goal points are cell centres. A cell is blocked in
``"center"`` mode when its centre lies in a closed obstacle, and in ``"conservative"`` mode
when its closed square touches a closed obstacle at all (only this mode makes moves between
free cells collision-free). Circles and rectangles are tested exactly; a polygon's edges are
tested against the square (or the centre) grown by the rounding slack of the coordinates
(:func:`~pgpp_geo.geometry.exact.box_slack`, 1e-9 of them), so rounding never frees a cell
that touches one, and a cell within the slack of a polygon is blocked too. Cells whose
centre is outside the closed bounds are outside the grid and always blocked; the part of a
border cell's square beyond the bounds does not block.

Examples
--------
>>> from pgpp_geo import Circle, World
>>> world = World((0, 0, 130, 90), (7, 7), (120, 80), (Circle((20, 20), 3.0),))
>>> raster = Raster(world)
>>> raster.shape
(131, 91)
>>> raster.blocked(np.array([[7, 7], [23, 20], [24, 20], [-1, 0]])).tolist()
[False, True, False, True]
"""

from __future__ import annotations

import heapq
import math
import operator
from typing import Literal

import numpy as np
import shapely

from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry import raster_kernel
from pgpp_geo.geometry.exact import box_slack, in_polygon
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle, polygon_rings
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import to_float

__all__ = [
    "AUTO_CELLS_ACROSS",
    "AUTO_GAP_CELLS",
    "AUTO_MAX_CELLS",
    "AUTO_REFINEMENTS",
    "CONNECT_SEARCH_CELLS",
    "DENSE_CELL_LIMIT",
    "DENSE_RESULT_LIMIT",
    "Raster",
    "auto_cell_size",
    "check_grid_size",
    "connects",
    "obstacle_gaps",
    "raster_for",
]

# Grids with at most this many cells (after padding to whole tiles) keep one int8 array of
# -1 unknown / 0 free / 1 blocked, so lookups are pure fancy indexing; 4e6 cells is 4 MB.
# Larger grids keep a dict of computed tiles and allocate nothing proportional to the grid.
DENSE_CELL_LIMIT = 4_000_000

# dense() refuses grids larger than this (100 MB of bool): it would rasterise everything.
DENSE_RESULT_LIMIT = 100_000_000

# Relative slack in the cell count: (xmax - xmin) / cell_size is often a whole number that
# floating point lands just below (1.0 / 0.1 is fine, 0.3 / 0.1 = 2.9999999999999996).
_COUNT_SLACK = 1e-9

# Obstacles tested together in one broadcast: bounds the (k, tile, tile) temporaries.
_OBSTACLE_CHUNK = 64

# connects' best-first search expands at most this many cells (about 0.2 s) before it
# labels the whole grid with scipy instead.
CONNECT_SEARCH_CELLS = 2**16

# Cells of one vectorised step of _compute_block (obstacles x their windows): about 10 MB
# of temporaries.
_BLOCK_CELLS = 2**18
# _fill_dense rasterises a batch of at least this many tiles obstacle by obstacle
# (_compute_block) when they fill at least half of their bounding block of tiles.
_BLOCK_MIN_TILES = 16
# ... and a grid of at most this many cells (padded) whole, on its first query.
_BLOCK_WHOLE_CELLS = 2**16

_MODES = ("center", "conservative")

# cell_size="auto" (auto_cell_size): at least this many cells along the longer side (100 to
# 250 with nice sizes), the scale of the paper's 130 x 90 grid, so that R = 10 cells sees a
# similar share of the world.
AUTO_CELLS_ACROSS = 100
# ... but fine enough that the median gap between neighbouring obstacles spans this many
# cells, so the conservative raster leaves typical gaps open and the buds room to turn
# (connectivity decides the rest). 3 while the plant died with its last bud (2 cells killed
# 1 plan in 8 of 8-obstacle clutter); with dormant buds, 2 loses no plan, halves to thirds
# the time on large worlds and costs 1-2 % of length before the shortcut (issue 17).
AUTO_GAP_CELLS = 2.0
# ... and never finer than a grid of this many cells over the bounds (bounded memory).
AUTO_MAX_CELLS = 4_000_000
# Nice steps tried below that size for a start-goal connection (1 -> 0.5 -> 0.2 -> 0.1).
AUTO_REFINEMENTS = 3

# "Nice" cell sizes: 1, 2 and 5 times a power of ten, so a world's grid lines fall on
# round coordinates.
_NICE = (1.0, 2.0, 5.0)


def _as_cells(cells: np.ndarray, name: str = "cells") -> np.ndarray:
    """Integer (n, 2) view of ``cells``; a single (2,) cell becomes (1, 2)."""
    arr = np.asarray(cells)
    if arr.dtype.kind not in "iu":
        raise ParameterError(
            f"{name}: must be integer cell indices (use Raster.cell_of for world points), "
            f"got dtype {arr.dtype}"
        )
    if arr.shape[-1:] != (2,):
        raise ParameterError(f"{name}: must have shape (n, 2) or (2,), got {arr.shape}")
    return arr.reshape(-1, 2).astype(np.int64, copy=False)


class Raster:
    """Occupancy grid of a world, computed lazily in square tiles.

    Parameters
    ----------
    world : World
        Bounds and exact obstacles to rasterise.
    cell_size : float
        Side of a cell in world units, > 0; 1.0 is the paper's grid.
    mode : {"conservative", "center"}
        ``"conservative"``: a cell is blocked iff its closed square touches a closed
        obstacle. ``"center"``: iff its centre lies in a closed obstacle. A polygon also
        blocks the cells within its rounding slack (the module's docstring).
    tile_size : int
        Side of a tile in cells, >= 1; a tile is rasterised the first time any of its cells
        is queried.
    dense_limit : int
        Grids of at most this many cells (padded to whole tiles) keep one flat lookup array;
        larger grids keep computed tiles in a dict. Only speed and memory differ.

    Attributes
    ----------
    world : World
    cell_size : float
    mode : str
    shape : (int, int)
        ``(nx, ny)``, with ``nx = floor((xmax - xmin) / cell_size + 1e-9) + 1``: exactly the
        cells whose centre lies in the closed bounds (up to that float slack).
    """

    def __init__(
        self,
        world: World,
        cell_size: float = 1.0,
        mode: Literal["center", "conservative"] = "conservative",
        tile_size: int = 32,
        *,
        dense_limit: int = DENSE_CELL_LIMIT,
    ) -> None:
        size = to_float(cell_size)
        if not math.isfinite(size) or size <= 0:
            raise ParameterError(f"cell_size: must be a finite number > 0, got {cell_size!r}")
        if mode not in _MODES:
            raise ParameterError(f"mode: must be one of {_MODES}, got {mode!r}")
        if isinstance(tile_size, bool) or not isinstance(tile_size, int | np.integer):
            raise ParameterError(f"tile_size: must be an int >= 1, got {tile_size!r}")
        if tile_size < 1:
            raise ParameterError(f"tile_size: must be an int >= 1, got {tile_size!r}")
        self.world = world
        self.cell_size = size
        self.mode = mode
        self.tile_size = int(tile_size)
        xmin, ymin, xmax, ymax = world.bounds
        self._origin = (xmin, ymin)
        nx = math.floor((xmax - xmin) / size + _COUNT_SLACK) + 1
        ny = math.floor((ymax - ymin) / size + _COUNT_SLACK) + 1
        self.shape = (nx, ny)
        # Half side of the square tested against the obstacles: a point in centre mode.
        self._half = size / 2 if mode == "conservative" else 0.0
        self._tiles_shape = (-(-nx // self.tile_size), -(-ny // self.tile_size))
        self._tiles_computed = 0
        # Cells rasterised by the numpy path (none once raster_kernel's module is loaded).
        self.numpy_cells = 0
        self._prepare_obstacles()
        padded = self._tiles_shape[0] * self._tiles_shape[1] * self.tile_size**2
        if padded <= dense_limit:
            t = self.tile_size
            self._grid: np.ndarray | None = np.full(
                (self._tiles_shape[0] * t, self._tiles_shape[1] * t), -1, dtype=np.int8
            )
            self._tiles: dict[tuple[int, int], np.ndarray] | None = None
        else:
            self._grid = None
            self._tiles = {}

    def _prepare_obstacles(self) -> None:
        """Arrays of circle, rectangle and polygon parameters, for tests broadcast over cells."""
        circles = [o for o in self.world.obstacles if isinstance(o, Circle)]
        rects = [o for o in self.world.obstacles if isinstance(o, Rectangle)]
        polygons = [o for o in self.world.obstacles if isinstance(o, Polygon)]
        self._circ_center = np.array([c.center for c in circles], dtype=np.float64).reshape(-1, 2)
        self._circ_r2 = np.array([c.radius**2 for c in circles], dtype=np.float64)
        self._circ_bounds = np.array([c.bounds for c in circles], dtype=np.float64).reshape(-1, 4)
        # Rectangles as the same corner polygons shapely sees (to_shapely uses .corners):
        # counter-clockwise, so the inside is left of every edge.
        corners = np.array([r.corners for r in rects], dtype=np.float64).reshape(-1, 4, 2)
        self._rect_start = corners
        self._rect_edge = np.roll(corners, -1, axis=1) - corners
        # Largest growth of the edge cross product over a square of half side 1.
        self._rect_reach = np.abs(self._rect_edge).sum(axis=2)
        self._rect_bounds = np.concatenate([corners.min(axis=1), corners.max(axis=1)], axis=1)
        # A polygon's edges are tested against the cell's square grown by the rounding slack
        # of its coordinates and the grid's (box_slack), so that rounding never frees a cell
        # touching it (cells within the slack of one are blocked); its bounding box is grown
        # by the same slack.
        self._poly_x, self._poly_y, self._poly_start = polygon_rings(polygons)
        # Each vertex's successor on its ring: the other end of the edge it starts.
        self._poly_next = np.arange(1, len(self._poly_x) + 1)
        self._poly_next[self._poly_start[1:] - 1] = self._poly_start[:-1]
        slack = np.array([box_slack(*self.world.bounds, *p.bounds) for p in polygons])
        bounds = np.array([p.bounds for p in polygons], dtype=np.float64).reshape(-1, 4)
        self._poly_bounds = bounds + np.outer(slack, [-1.0, -1.0, 1.0, 1.0])
        self._poly_half = self._half + slack

    # ----------------------------------------------------------------- coordinates

    def cell_centers(self, cells: np.ndarray) -> np.ndarray:
        """World coordinates of cell centres.

        Parameters
        ----------
        cells : (n, 2) int or (2,) int

        Returns
        -------
        (n, 2) float or (2,) float
            ``(xmin + i * cell_size, ymin + j * cell_size)``, same leading shape as ``cells``.
        """
        arr = np.asarray(cells)
        flat = _as_cells(arr)
        out = np.asarray(self._origin) + flat * self.cell_size
        return out.reshape(arr.shape)

    def cell_of(self, points: np.ndarray) -> np.ndarray:
        """Nearest cell of world points, ties rounded up: ``floor((x - xmin) / s + 0.5)``.

        Parameters
        ----------
        points : (n, 2) float or (2,) float

        Returns
        -------
        (n, 2) int64 or (2,) int64
            May lie outside the grid; see :meth:`in_grid`.
        """
        p = np.asarray(points, dtype=float)
        if p.shape[-1:] != (2,):
            raise ParameterError(f"points: must have shape (n, 2) or (2,), got {p.shape}")
        rel = (p - np.asarray(self._origin)) / self.cell_size
        return np.floor(rel + 0.5).astype(np.int64)

    def in_grid(self, cells: np.ndarray) -> np.ndarray:
        """Whether cells lie in the grid, ``0 <= i < nx`` and ``0 <= j < ny``.

        Parameters
        ----------
        cells : (n, 2) int or (2,) int

        Returns
        -------
        (n,) bool
        """
        c = _as_cells(cells)
        return (
            (c[:, 0] >= 0) & (c[:, 0] < self.shape[0]) & (c[:, 1] >= 0) & (c[:, 1] < self.shape[1])
        )

    # ----------------------------------------------------------------- queries

    @property
    def tiles_computed(self) -> int:
        """How many tiles have been rasterised so far."""
        return self._tiles_computed

    def blocked(self, cells: np.ndarray) -> np.ndarray:
        """Occupancy of cells, rasterising the tiles they fall in when first touched.

        Parameters
        ----------
        cells : (n, 2) int or (2,) int

        Returns
        -------
        (n,) bool
            True for blocked cells and for cells outside the grid.
        """
        c = _as_cells(cells)
        inside = self.in_grid(c)
        out = np.ones(len(c), dtype=bool)
        if not inside.all():
            c = c[inside]
        i, j = c[:, 0], c[:, 1]
        if self._grid is not None:
            values = self._grid[i, j]
            missing = values < 0
            if missing.any():
                t = self.tile_size
                tiles = np.unique(np.stack([i[missing] // t, j[missing] // t], axis=1), axis=0)
                self._fill_dense(tiles)
                values[missing] = self._grid[i[missing], j[missing]]
            hits = values == 1
        else:
            hits = self._lookup_tiles(i, j)
        if len(out) == len(hits):
            return hits
        out[inside] = hits
        return out

    def blocked_window(self, i0: int, j0: int, i1: int, j1: int) -> np.ndarray:
        """Occupancy of the cells ``i0 <= i <= i1``, ``j0 <= j <= j1``.

        Parameters
        ----------
        i0, j0, i1, j1 : int
            Inclusive index ranges, ``i1 >= i0`` and ``j1 >= j0``; they may leave the grid.

        Returns
        -------
        (i1 - i0 + 1, j1 - j0 + 1) bool
            Element ``[a, b]`` is cell ``(i0 + a, j0 + b)``; cells outside the grid are True.
        """
        i0, j0, i1, j1 = (operator.index(v) for v in (i0, j0, i1, j1))
        if i1 < i0 or j1 < j0:
            raise ParameterError(
                f"window: need i1 >= i0 and j1 >= j0, got i0={i0}, i1={i1}, j0={j0}, j1={j1}"
            )
        out = np.ones((i1 - i0 + 1, j1 - j0 + 1), dtype=bool)
        nx, ny = self.shape
        a0, a1, b0, b1 = max(i0, 0), min(i1, nx - 1), max(j0, 0), min(j1, ny - 1)
        if a0 > a1 or b0 > b1:
            return out
        target = out[a0 - i0 : a1 - i0 + 1, b0 - j0 : b1 - j0 + 1]
        t = self.tile_size
        if self._grid is not None:
            view = self._grid[a0 : a1 + 1, b0 : b1 + 1]
            if (view < 0).any():
                gi, gj = np.meshgrid(
                    np.arange(a0 // t, a1 // t + 1), np.arange(b0 // t, b1 // t + 1), indexing="ij"
                )
                self._fill_dense(np.stack([gi.ravel(), gj.ravel()], axis=1))
            np.equal(view, 1, out=target)
            return out
        for ti in range(a0 // t, a1 // t + 1):
            for tj in range(b0 // t, b1 // t + 1):
                tile = self._tile(ti, tj)
                # Overlap of this tile with the clipped window, in global cell indices.
                c0, c1 = max(a0, ti * t), min(a1, ti * t + t - 1)
                d0, d1 = max(b0, tj * t), min(b1, tj * t + t - 1)
                out[c0 - i0 : c1 - i0 + 1, d0 - j0 : d1 - j0 + 1] = tile[
                    c0 - ti * t : c1 - ti * t + 1, d0 - tj * t : d1 - tj * t + 1
                ]
        return out

    def dense(self) -> np.ndarray:
        """The whole grid, rasterising every tile (for plots and tests on small worlds).

        Returns
        -------
        (nx, ny) bool
            Element ``[i, j]`` is cell ``(i, j)``.
        """
        nx, ny = self.shape
        if nx * ny > DENSE_RESULT_LIMIT:
            raise ParameterError(
                f"dense: grid of {nx} x {ny} cells exceeds {DENSE_RESULT_LIMIT} cells; "
                "query cells with blocked() or blocked_window() instead"
            )
        return self.blocked_window(0, 0, nx - 1, ny - 1)

    # ----------------------------------------------------------------- tile store

    def _fill_dense(self, tiles: np.ndarray) -> None:
        """Rasterise the not yet computed ones of ``tiles`` (k, 2) into the flat array.

        Many tiles at once (a whole grid, for :func:`connects`) go obstacle by obstacle
        (:meth:`_compute_block`): 1024 tiles of a 1000 x 1000 grid with 2000 obstacles took
        0.4 s tile by tile, each tile testing every cell against each obstacle near it.
        """
        grid = self._grid
        assert grid is not None
        t = self.tile_size
        whole = grid.size <= _BLOCK_WHOLE_CELLS and self._tiles_computed == 0
        if whole:
            # A small grid: all of it in one pass (the paper's maps: 1 ms, against 4 ms for
            # the 15 tiles a plan touches one by one).
            tiles = np.argwhere(np.ones(self._tiles_shape, dtype=bool))
        todo = [(ti, tj) for ti, tj in tiles.tolist() if grid[ti * t, tj * t] < 0]
        if whole or len(todo) >= _BLOCK_MIN_TILES:
            lo, hi = np.min(todo, axis=0), np.max(todo, axis=0)
            span = hi - lo + 1
            if 2 * len(todo) >= span[0] * span[1]:
                block = self._compute_block(lo[0] * t, lo[1] * t, span[0] * t, span[1] * t)
                for ti, tj in todo:
                    a, b = (ti - lo[0]) * t, (tj - lo[1]) * t
                    grid[ti * t : ti * t + t, tj * t : tj * t + t] = block[a : a + t, b : b + t]
                self._tiles_computed += len(todo)
                return
        for ti, tj in todo:
            grid[ti * t : ti * t + t, tj * t : tj * t + t] = self._compute_tile(ti, tj)

    def _tile(self, ti: int, tj: int) -> np.ndarray:
        """Tile ``(ti, tj)`` from the dict store, rasterised on first use: (t, t) bool."""
        assert self._tiles is not None
        tile = self._tiles.get((ti, tj))
        if tile is None:
            tile = self._tiles[(ti, tj)] = self._compute_tile(ti, tj)
        return tile

    def _lookup_tiles(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Occupancy of in-grid cells from the dict store, one Python step per tile."""
        t = self.tile_size
        if len(i) == 0:
            return np.zeros(0, dtype=bool)
        ti, tj = i // t, j // t
        keys, inverse = np.unique(ti * self._tiles_shape[1] + tj, return_inverse=True)
        stack = np.stack([self._tile(*divmod(int(k), self._tiles_shape[1])) for k in keys])
        return stack[inverse, i - ti * t, j - tj * t]

    def _cell_span(
        self, low: np.ndarray, high: np.ndarray, origin: float, start: int, n: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per obstacle, the cells along one axis whose test square may meet ``[low, high]``.

        Among the cells ``start .. start + n - 1``, with one cell of slack each side (the exact
        test decides); an empty span has ``lo > hi``. (k,) int64 each.
        """
        s, h = self.cell_size, self._half
        lo = np.clip(np.floor((low - h - origin) / s) - 1, start, start + n)
        hi = np.clip(np.ceil((high + h - origin) / s) + 1, start - 1, start + n - 1)
        return lo.astype(np.int64), hi.astype(np.int64)

    def _compute_block(self, i0: int, j0: int, ni: int, nj: int) -> np.ndarray:
        """Rasterise cells ``i0 <= i < i0 + ni``, ``j0 <= j < j0 + nj``: (ni, nj) bool.

        The tests of :meth:`_compute_tile`, written the same way cell for cell (so the same
        bits), but each obstacle meets only the cells of its own bounding box, in batches of
        obstacles of similar window sizes (sorted by area, at most :data:`_BLOCK_CELLS`
        cells a batch; a window larger than that goes in strips of rows).
        """
        s, h = self.cell_size, self._half
        ox, oy = self._origin
        out = np.zeros((ni, nj), dtype=bool)
        fill = raster_kernel.compiled_filler()
        if fill is not None:
            fill(
                out, i0, j0, np.array([ox, oy, s, h], dtype=np.float64), self._circ_center,
                self._circ_r2, self._circ_bounds, self._rect_bounds, self._rect_start,
                self._rect_edge, self._rect_reach, self._poly_bounds, self._poly_half,
                self._poly_start, self._poly_x, self._poly_y,
            )  # fmt: skip
            return out
        self.numpy_cells += ni * nj
        for is_circle, bounds in ((True, self._circ_bounds), (False, self._rect_bounds)):
            lo_i, hi_i = self._cell_span(bounds[:, 0], bounds[:, 2], ox, i0, ni)
            lo_j, hi_j = self._cell_span(bounds[:, 1], bounds[:, 3], oy, j0, nj)
            keep = np.flatnonzero((lo_i <= hi_i) & (lo_j <= hi_j))
            width_j = hi_j[keep] - lo_j[keep] + 1
            rows = np.maximum(1, _BLOCK_CELLS // width_j)  # rows of a strip
            pieces = -(-(hi_i[keep] - lo_i[keep] + 1) // rows)
            obs = np.repeat(keep, pieces)
            first = np.repeat(np.cumsum(pieces) - pieces, pieces)
            p_lo = lo_i[obs] + (np.arange(len(obs)) - first) * np.repeat(rows, pieces)
            p_hi = np.minimum(p_lo + np.repeat(rows, pieces) - 1, hi_i[obs])
            order = np.argsort((p_hi - p_lo + 1) * (hi_j[obs] - lo_j[obs] + 1), kind="stable")
            obs, p_lo, p_hi = obs[order], p_lo[order], p_hi[order]
            w_all, h_all = p_hi - p_lo + 1, hi_j[obs] - lo_j[obs] + 1
            start = 0
            while start < len(obs):
                # Grow the batch while it stays within the cell budget (sorted by area, the
                # last piece has the largest window).
                stop = start + 1
                while (
                    stop < len(obs)
                    and (stop + 1 - start) * w_all[start : stop + 1].max()
                    * h_all[start : stop + 1].max() <= _BLOCK_CELLS
                ):  # fmt: skip
                    stop += 1
                sel = obs[start:stop]
                ii = p_lo[start:stop, None] + np.arange(w_all[start:stop].max())
                jj = lo_j[sel, None] + np.arange(h_all[start:stop].max())
                valid = (ii <= p_hi[start:stop, None])[:, :, None] & (jj <= hi_j[sel, None])[
                    :, None, :
                ]
                xs = ox + ii * s
                ys = oy + jj * s
                x_lo, x_hi = (xs - h)[:, :, None], (xs + h)[:, :, None]
                y_lo, y_hi = (ys - h)[:, None, :], (ys + h)[:, None, :]
                if is_circle:
                    hit = self._circle_hits(sel, x_lo, x_hi, y_lo, y_hi)
                else:
                    hit = self._rect_hits(
                        sel, x_lo, x_hi, y_lo, y_hi, xs[:, :, None], ys[:, None, :]
                    )
                k, a, c = np.nonzero(hit & valid)
                out[ii[k, a] - i0, jj[k, c] - j0] = True
                start = stop
        # Polygons one by one (each has its own edges), in strips of rows within the budget.
        spans = zip(
            *self._cell_span(self._poly_bounds[:, 0], self._poly_bounds[:, 2], ox, i0, ni),
            *self._cell_span(self._poly_bounds[:, 1], self._poly_bounds[:, 3], oy, j0, nj),
            strict=True,
        )
        for poly, (first_i, last_i, first_j, last_j) in enumerate(spans):
            if first_i > last_i or first_j > last_j:
                continue
            ys = oy + np.arange(first_j, last_j + 1) * s
            rows = max(1, _BLOCK_CELLS // len(ys))
            for row in range(first_i, last_i + 1, rows):
                strip = np.arange(row, min(row + rows, last_i + 1))
                hit = self._polygon_hits(poly, ox + strip * s, ys)
                out[strip[0] - i0 : strip[-1] - i0 + 1, first_j - j0 : last_j - j0 + 1] |= hit
        return out

    def _compute_tile(self, ti: int, tj: int) -> np.ndarray:
        """Rasterise tile ``(ti, tj)``: (t, t) bool (cells past the grid edge are never read)."""
        t, s, h = self.tile_size, self.cell_size, self._half
        if raster_kernel.compiled_filler() is not None:
            self._tiles_computed += 1
            return self._compute_block(ti * t, tj * t, t, t)  # the same bits, compiled
        self.numpy_cells += t * t
        i = ti * t + np.arange(t)
        j = tj * t + np.arange(t)
        xs = self._origin[0] + i * s
        ys = self._origin[1] + j * s
        # Closed extent of the tile's test squares: obstacles whose bounding box misses it
        # cannot touch any of its cells.
        lo_x, hi_x, lo_y, hi_y = xs[0] - h, xs[-1] + h, ys[0] - h, ys[-1] + h
        tile = np.zeros((t, t), dtype=bool)

        def near(bounds: np.ndarray) -> np.ndarray:
            return np.flatnonzero(
                (bounds[:, 0] <= hi_x)
                & (bounds[:, 2] >= lo_x)
                & (bounds[:, 1] <= hi_y)
                & (bounds[:, 3] >= lo_y)
            )

        x_lo, x_hi = (xs - h)[None, :, None], (xs + h)[None, :, None]
        y_lo, y_hi = (ys - h)[None, None, :], (ys + h)[None, None, :]
        circles = near(self._circ_bounds)
        for k in range(0, len(circles), _OBSTACLE_CHUNK):
            sel = circles[k : k + _OBSTACLE_CHUNK]
            tile |= self._circle_hits(sel, x_lo, x_hi, y_lo, y_hi).any(axis=0)
        rects = near(self._rect_bounds)
        x_mid, y_mid = xs[None, :, None], ys[None, None, :]
        for k in range(0, len(rects), _OBSTACLE_CHUNK):
            sel = rects[k : k + _OBSTACLE_CHUNK]
            tile |= self._rect_hits(sel, x_lo, x_hi, y_lo, y_hi, x_mid, y_mid).any(axis=0)
        for k in near(self._poly_bounds).tolist():
            tile |= self._polygon_hits(k, xs, ys)
        self._tiles_computed += 1
        return tile

    def _circle_hits(
        self, sel: np.ndarray, x_lo: np.ndarray, x_hi: np.ndarray, y_lo: np.ndarray,
        y_hi: np.ndarray,
    ) -> np.ndarray:  # fmt: skip
        """Whether each closed test square ``[x_lo, x_hi] x [y_lo, y_hi]`` meets each circle.

        The circles of ``sel`` (k,): (k, ., .) bool, broadcast from (., ., .) float bounds.
        """
        cx = self._circ_center[sel, 0][:, None, None]
        cy = self._circ_center[sel, 1][:, None, None]
        # Nearest point of each closed square to the centre, per axis (separable).
        dx = np.clip(cx, x_lo, x_hi) - cx
        dy = np.clip(cy, y_lo, y_hi) - cy
        return dx * dx + dy * dy <= self._circ_r2[sel][:, None, None]

    def _rect_hits(
        self, sel: np.ndarray, x_lo: np.ndarray, x_hi: np.ndarray, y_lo: np.ndarray,
        y_hi: np.ndarray, x_mid: np.ndarray, y_mid: np.ndarray,
    ) -> np.ndarray:  # fmt: skip
        """:meth:`_circle_hits` for the rectangles of ``sel``.

        The squares are centred on ``(x_mid, y_mid)``.
        """
        h = self._half
        b = self._rect_bounds[sel][:, :, None, None]
        # Separating axes: the square's own axes (bounding boxes) ...
        hit = (x_hi >= b[:, 0]) & (x_lo <= b[:, 2]) & (y_hi >= b[:, 1]) & (y_lo <= b[:, 3])
        # ... and each rectangle edge: separated iff the whole square is strictly right of
        # it; the square's most-left point gains h * (|ex| + |ey|) over its centre.
        for e in range(4):
            ax = self._rect_start[sel, e, 0][:, None, None]
            ay = self._rect_start[sel, e, 1][:, None, None]
            ex = self._rect_edge[sel, e, 0][:, None, None]
            ey = self._rect_edge[sel, e, 1][:, None, None]
            reach = h * self._rect_reach[sel, e][:, None, None]
            hit &= ex * (y_mid - ay) - ey * (x_mid - ax) + reach >= 0
        return hit

    def _polygon_hits(self, k: int, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Whether each cell's test square meets polygon ``k``: (a, b) bool.

        The cells centred on ``(xs[a], ys[b])``, xs (a,), ys (b,) float. The square, of half
        side ``_poly_half[k]``, meets the closed polygon iff it meets an edge (separating
        axes: the square's own, then the edge's normal) or lies inside it (its centre by
        :func:`~pgpp_geo.geometry.exact.in_polygon`); only cells whose unpadded square meets
        the grown bounding box count.
        """
        h, hp = self._half, self._poly_half[k]
        b0, b1, b2, b3 = self._poly_bounds[k].tolist()
        near_x = (xs + h >= b0) & (xs - h <= b2)
        near_y = (ys + h >= b1) & (ys - h <= b3)
        hit = np.zeros((len(xs), len(ys)), dtype=bool)
        if not (near_x.any() and near_y.any()):
            return hit
        a, c = np.flatnonzero(near_x), np.flatnonzero(near_y)
        x, y = xs[a, None], ys[None, c]
        first, stop = self._poly_start[k], self._poly_start[k + 1]
        x0, y0 = self._poly_x[first:stop], self._poly_y[first:stop]
        after = self._poly_next[first:stop]
        x1, y1 = self._poly_x[after], self._poly_y[after]
        ex, ey = x1 - x0, y1 - y0
        reach = hp * (np.abs(ex) + np.abs(ey))
        lo_x, hi_x = np.minimum(x0, x1), np.maximum(x0, x1)
        lo_y, hi_y = np.minimum(y0, y1), np.maximum(y0, y1)
        met = np.zeros((len(a), len(c)), dtype=bool)
        # Edges in chunks: at most about _BLOCK_CELLS (edge, cell) pairs at once.
        chunk = max(1, _BLOCK_CELLS // met.size)
        for e0 in range(0, len(ex), chunk):
            e = slice(e0, e0 + chunk)
            box = (
                (x + hp >= lo_x[e, None, None]) & (x - hp <= hi_x[e, None, None])
                & (y + hp >= lo_y[e, None, None]) & (y - hp <= hi_y[e, None, None])
            )  # fmt: skip
            cross = ex[e, None, None] * (y - y0[e, None, None]) - ey[e, None, None] * (
                x - x0[e, None, None]
            )
            met |= (box & (np.abs(cross) <= reach[e, None, None])).any(axis=0)
        rest = ~met  # squares meeting no edge: wholly inside or wholly outside
        if rest.any():
            gx, gy = np.broadcast_arrays(x, y)
            met[rest] = in_polygon(gx[rest], gy[rest], np.stack([x0, y0], axis=1))
        hit[np.ix_(a, c)] = met
        return hit


def _nice(x: float, up: bool) -> float:
    """The nearest of 1, 2, 5 x 10^k above (``up``) or below ``x`` > 0."""
    exponent = math.floor(math.log10(x))
    candidates = [m * 10.0**e for e in (exponent - 1, exponent, exponent + 1) for m in _NICE]
    if up:
        return min(c for c in candidates if c >= x * (1 - 1e-12))
    return max(c for c in candidates if c <= x * (1 + 1e-12))


def obstacle_gaps(world: World) -> np.ndarray:
    """Each obstacle's gap to its nearest neighbour, for those not touching one.

    Among the obstacles whose bounding box meets the world's bounds.

    Overlapping or touching obstacles (gap 0) form one barrier and are left out; obstacles
    wholly outside the bounds shape no path (100,000 of them beside 100 inside took 13 s
    and set a grid 20 times too fine). Circles are measured as 16-gons (gaps up to 2 % of
    the radius too wide), ample for choosing a grid and fast for thousands of obstacles;
    rectangles and polygons as themselves (a concave polygon's gap is its exact distance,
    not its bounding box's).

    Returns
    -------
    (k,) float
    """
    xmin, ymin, xmax, ymax = world.bounds
    near = [
        o
        for o in world.obstacles
        if (b := o.bounds)[0] <= xmax and b[2] >= xmin and b[1] <= ymax and b[3] >= ymin
    ]
    if len(near) < 2:
        return np.empty(0)
    is_circle = np.array([isinstance(o, Circle) for o in near])
    is_rect = np.array([isinstance(o, Rectangle) for o in near])
    shapes = np.empty(len(near), dtype=object)
    circles = [o for o in near if isinstance(o, Circle)]
    rects = [o for o in near if isinstance(o, Rectangle)]
    if circles:
        centres = shapely.points([o.center for o in circles])
        shapes[is_circle] = shapely.buffer(centres, [o.radius for o in circles], quad_segs=4)
    if rects:
        shapes[is_rect] = shapely.polygons(np.array([o.corners for o in rects]))
    for k in np.flatnonzero(~is_circle & ~is_rect).tolist():
        shapes[k] = near[k].to_shapely()
    # Each obstacle's nearest other one as STRtree.query_nearest(exclusive=True) gives it,
    # ties repeated (tested equal): from the pairs whose boxes come within `reach`, where
    # most nearest neighbours are, and from the tree's nearest query only for the obstacles
    # with none there. Querying the nearest of every obstacle took 0.15 s for 2000 of them.
    tree = shapely.STRtree(shapes)
    box = shapely.bounds(shapes)
    reach = 0.5 * math.sqrt((xmax - xmin) * (ymax - ymin) / len(shapes))
    a, b = tree.query(
        shapely.box(box[:, 0] - reach, box[:, 1] - reach, box[:, 2] + reach, box[:, 3] + reach)
    )
    a, b = a[a != b], b[a != b]
    d = shapely.distance(shapes[a], shapes[b])
    keep = (d <= reach) & ~shapely.equals(shapes[a], shapes[b])
    a, d = a[keep], d[keep]
    best = np.full(len(shapes), np.inf)
    np.minimum.at(best, a, d)
    far = np.flatnonzero(np.isinf(best))
    _, rest = tree.query_nearest(shapes[far], exclusive=True, return_distance=True)
    gaps = np.concatenate([d[d == best[a]], rest])
    return gaps[gaps > 0]


def auto_cell_size(world: World) -> float:
    """The grid resolution ``cell_size="auto"`` picks for ``world`` (docs/algorithm.md).

    Start from the coarsest nice size (1, 2, 5 x 10^k) that puts at least
    :data:`AUTO_CELLS_ACROSS` cells along the longer side and :data:`AUTO_GAP_CELLS`
    cells across the median gap between an obstacle and its nearest neighbour;
    then refine, one nice step at a time and at most :data:`AUTO_REFINEMENTS` steps, until
    the start's and the goal's cells are free and connected on the conservative raster
    (:func:`connects`), but never below the size of a grid of :data:`AUTO_MAX_CELLS`
    cells; with no connection within those steps, keep the first size. The paper's
    130 x 90 maps get 1, the paper's own grid. Cached on the world; the rasters it makes
    serve the plans after it.

    Examples
    --------
    >>> from pgpp_geo import Circle, World
    >>> auto_cell_size(World((0, 0, 130, 90), (7, 7), (110, 71), (Circle((40, 40), 15),)))
    1.0
    >>> auto_cell_size(World((0, 0, 10000, 10000), (1, 1), (9000, 9000)))
    100.0
    """
    return world.derived.get("auto_cell_size", lambda: _auto_cell_size(world))


def _auto_cell_size(world: World) -> float:
    xmin, ymin, xmax, ymax = world.bounds
    size = _nice(max(xmax - xmin, ymax - ymin) / AUTO_CELLS_ACROSS, up=False)
    gaps = obstacle_gaps(world)
    if len(gaps):
        size = min(size, _nice(float(np.median(gaps)) / AUTO_GAP_CELLS, up=False))
    finest = _nice(math.sqrt((xmax - xmin) * (ymax - ymin) / AUTO_MAX_CELLS), up=True)
    first = size = max(size, finest)
    for _ in range(AUTO_REFINEMENTS + 1):
        if connects(raster_for(world, size), world.start, world.goal):
            break
        size = max(_nice(size * (1 - 1e-9), up=False), finest)
    else:
        size = first  # no connection close to it (a walled-in goal?): keep the first size
    return size


def check_grid_size(world: World, cell_size: float, limit: float, name: str) -> None:
    """Raise a ParameterError naming ``name`` for a grid of ``cell_size`` too fine or too coarse.

    When a grid of ``cell_size`` over the world's bounds would have more than ``limit`` cells,
    or the cell is larger than the world.

    Counted in floats: a subnormal cell makes the counts inf (A* with ``cell_size=5e-324``
    ended in an OverflowError from ``math.floor``).
    """
    xmin, ymin, xmax, ymax = world.bounds
    width, height = xmax - xmin, ymax - ymin
    if cell_size > max(width, height):  # one cell holds the world; 1e308 overflowed
        raise ParameterError(
            f"{name}: must be at most the world's size {max(width, height):g}, got {cell_size:g}"
        )
    cells = (width / cell_size + 1) * (height / cell_size + 1)
    if cells > limit:
        raise ParameterError(
            f"{name}: {cell_size:g} makes a grid of {cells:.3g} cells over this {width:g} x "
            f"{height:g} world, more than {limit:.0e}; use auto or at least "
            f"{math.sqrt(width * height / limit):.3g}"
        )


def connects(raster: Raster, a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether the cells of points ``a`` and ``b`` are free and 8-connected on ``raster``.

    On a conservative raster that proves a free path from ``a`` to ``b`` (each lies in its
    cell's closed square, and the move between two free 8-neighbours stays in their
    squares); False means none at this resolution, not that none exists.

    A best-first search from ``a``'s cell, nearest to ``b``'s first, reading the raster tile
    by tile, answers most worlds after a few hundred cells (paper maps: 100-140, under a
    millisecond); one that expands :data:`CONNECT_SEARCH_CELLS` cells without an answer (a
    walled-in goal) hands over to scipy's labels of the whole grid. Labelling every world's
    grid cost scipy's import (0.25-0.3 s, most of a small world's first plan from the
    command line) and the whole raster.
    """
    ends = raster.cell_of(np.array([a, b], dtype=float))
    if not raster.in_grid(ends).all() or raster.blocked(ends).any():
        return False
    found = _best_first(
        raster, (int(ends[0, 0]), int(ends[0, 1])), (int(ends[1, 0]), int(ends[1, 1]))
    )
    if found is not None:
        return found
    from scipy import ndimage

    labels, _ = ndimage.label(~raster.dense(), structure=np.ones((3, 3), dtype=bool))
    return bool(labels[ends[0, 0], ends[0, 1]] == labels[ends[1, 0], ends[1, 1]])


def _best_first(raster: Raster, a: tuple[int, int], b: tuple[int, int]) -> bool | None:
    """Whether free cell ``b`` is 8-connected to free cell ``a``, by a best-first search.

    The search goes by squared distance to ``b``; None after :data:`CONNECT_SEARCH_CELLS`
    expansions.
    """
    nx, ny = raster.shape
    t = raster.tile_size
    tiles_across = -(-ny // t)
    tiles: dict[int, bytes] = {}  # each tile's blocked flags, row-major, by tile number
    blocked_window = raster.blocked_window
    push, pop = heapq.heappush, heapq.heappop
    bi, bj = b
    start, target = a[0] * ny + a[1], bi * ny + bj
    # Cells looked at, free or blocked: a blocked cell is read from its tile once (most of
    # a small world's first plan went to these look-ups, written with tuple keys).
    seen = {start}
    heap = [(0, start)]
    for _ in range(CONNECT_SEARCH_CELLS):
        if not heap:
            return False
        c = pop(heap)[1]
        if c == target:
            return True
        i, j = divmod(c, ny)
        for ii in (i - 1, i, i + 1):
            if not 0 <= ii < nx:
                continue
            ti = ii // t
            row = (ii - ti * t) * t
            base = ii * ny
            di2 = (ii - bi) ** 2
            for jj in (j - 1, j, j + 1):
                k = base + jj
                if not 0 <= jj < ny or k in seen:
                    continue
                seen.add(k)
                tj = jj // t
                tile = tiles.get(ti * tiles_across + tj)
                if tile is None:
                    window = blocked_window(ti * t, tj * t, ti * t + t - 1, tj * t + t - 1)
                    tile = tiles[ti * tiles_across + tj] = window.tobytes()
                if not tile[row + jj - tj * t]:
                    push(heap, (di2 + (jj - bj) ** 2, k))
    return None


def raster_for(
    world: World, cell_size: float, mode: Literal["conservative", "center"] = "conservative"
) -> Raster:
    """The raster of ``world`` at this resolution, built once and cached on the world.

    Tiles once rasterised serve every later plan on the same world (as
    :func:`pgpp_geo.geometry.collision.checker_for` keeps one fcl tree per world).
    """
    return world.derived.get(
        "raster", lambda: Raster(world, cell_size, mode), key=(float(cell_size), mode)
    )
