"""World: bounds, start, goal (the light source) and exact obstacles."""

from __future__ import annotations

import collections
import dataclasses
import itertools
import math
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, TypeVar

import numpy as np
import shapely
from shapely import STRtree
from shapely.geometry.base import BaseGeometry

from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry.exact import box_local, box_slack, in_box, in_disk, polygon_contains_at
from pgpp_geo.geometry.shapes import Circle, Obstacle, Polygon, Rectangle
from pgpp_geo.limits import (
    bounds_problem,
    coordinate_problem,
    extent_problem,
    to_float,
    world_size,
)
from pgpp_geo.text import shown

# box_slack lives with the exact kernels; importable from here too, as before.
__all__ = ["BoxGrid", "Derived", "World", "box_slack", "obstacle_range_problem"]

# BoxGrid sizing: aim at no more than this many cells per item (so an empty world, or one of
# tiny obstacles, still gets a small grid) ...
CELLS_PER_ITEM = 4
# ... and double the cell size until the (cell, item) entries stay below this many per item
# (a few huge items, e.g. walls across the world, would otherwise fill every cell).
ENTRIES_PER_ITEM = 16


def obstacle_range_problem(o: Obstacle, size: float) -> tuple[str, str] | None:
    """``(field, message)`` when obstacle ``o`` lies outside the supported numeric range, else None.

    The range of a world of size ``size`` (:mod:`pgpp_geo.limits`); ``field`` is a key path
    inside the obstacle such as ``center[0]``, ``size[1]`` or ``vertices[3][0]``.
    """
    if isinstance(o, Polygon):
        for k, vertex in enumerate(o.vertices):
            for axis, v in enumerate(vertex):
                problem = coordinate_problem(v, size)
                if problem:
                    return f"vertices[{k}][{axis}]", problem
        x0, y0, x1, y1 = o.bounds
        problem = extent_problem(max(x1 - x0, y1 - y0), size)
        return ("vertices", f"the polygon's extent {problem}") if problem else None
    for k, v in enumerate(o.center):
        problem = coordinate_problem(v, size)
        if problem:
            return f"center[{k}]", problem
    if isinstance(o, Circle):
        problem = extent_problem(o.radius, size)
        return ("radius", problem) if problem else None
    for k, v in enumerate(o.size):
        problem = extent_problem(v, size)
        if problem:
            return f"size[{k}]", problem
    return None


class BoxGrid:
    """A uniform bucket grid over axis-aligned boxes: which boxes may hold a point or meet a box.

    Exact as a filter: every box that holds a point (closed) is among that point's candidates,
    and every box that meets a query box is among its candidates; candidates that do not are
    possible (they share a cell). Points and boxes outside ``extent`` are clamped into the
    border cells, where boxes outside it are registered too, so nothing is ever missed.

    Parameters
    ----------
    boxes : (m, 4) float
        ``(xmin, ymin, xmax, ymax)`` of each item; grow them first by whatever rounding slack
        the caller's exact test needs (:func:`box_slack`).
    extent : (4,) float
        ``(xmin, ymin, xmax, ymax)`` the cells cover, with ``xmin < xmax``, ``ymin < ymax``.

    Attributes
    ----------
    cell : float
        Side of a square cell: the median item extent, raised until there are about
        ``CELLS_PER_ITEM`` cells per item at most (the counts are rounded up to whole cells)
        and ``ENTRIES_PER_ITEM`` (cell, item) entries per item.
    nx, ny : int
        Cells along x and y.
    starts : (nx * ny + 1,) int
        CSR offsets: the items of cell ``c = ix * ny + iy`` are ``items[starts[c]:starts[c+1]]``,
        ascending.
    items : (e,) int
    """

    def __init__(self, boxes: np.ndarray, extent: tuple[float, float, float, float]) -> None:
        self.boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
        x0, y0, x1, y1 = (float(v) for v in extent)
        if not (x0 < x1 and y0 < y1):
            raise GeometryError(f"extent: need xmin < xmax and ymin < ymax, got {extent!r}")
        self.x0, self.y0 = x0, y0
        width, height = x1 - x0, y1 - y0
        m = len(self.boxes)
        sizes = np.maximum(self.boxes[:, 2] - self.boxes[:, 0], self.boxes[:, 3] - self.boxes[:, 1])
        cell = float(np.median(sizes)) if m else max(width, height)
        cell = max(cell, math.sqrt(width * height / (CELLS_PER_ITEM * max(m, 1))))
        # A long thin extent would still get ceil(width / cell) cells along it: bound that too.
        cell = max(cell, max(width, height) / (CELLS_PER_ITEM * max(m, 1)))
        while True:
            self.cell = cell
            self.nx = max(1, math.ceil(width / cell))
            self.ny = max(1, math.ceil(height / cell))
            ix0, iy0 = self._cells(self.boxes[:, 0], self.boxes[:, 1])
            ix1, iy1 = self._cells(self.boxes[:, 2], self.boxes[:, 3])
            spans = (ix1 - ix0 + 1) * (iy1 - iy0 + 1)
            if spans.sum() <= ENTRIES_PER_ITEM * m + 64 or self.nx * self.ny == 1:
                break
            cell *= 2
        self._first_cell = (ix0, iy0)  # each item's lowest cell, for box_pairs
        cells, owners = _expand_ranges(ix0, ix1, iy0, iy1, self.ny)
        order = np.lexsort((owners, cells))  # by cell, items ascending within a cell
        self.items = owners[order]
        self.starts = np.searchsorted(cells[order], np.arange(self.nx * self.ny + 1))

    def _cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell column and row of each coordinate, clamped into the grid, (n,) int each."""
        # floor((x - x0) / cell) is monotone in x, so an ordered pair of coordinates maps to
        # an ordered pair of cells: a point inside a box lands in one of the box's cells.
        ix = np.floor((np.asarray(x, dtype=float) - self.x0) / self.cell)
        iy = np.floor((np.asarray(y, dtype=float) - self.y0) / self.cell)
        return (
            np.clip(ix, 0, self.nx - 1).astype(np.int64),
            np.clip(iy, 0, self.ny - 1).astype(np.int64),
        )

    def cell_of(self, x: float, y: float) -> int:
        """The cell index ``ix * ny + iy`` of one point (scalar fast path of ``_cells``)."""
        fx = (x - self.x0) / self.cell
        fy = (y - self.y0) / self.cell
        ix = 0 if fx < 0 else min(int(fx), self.nx - 1)
        iy = 0 if fy < 0 else min(int(fy), self.ny - 1)
        return ix * self.ny + iy

    def cell_items(self) -> list[tuple[int, ...]]:
        """The items of every cell as Python tuples, for scalar queries."""
        items = self.items.tolist()
        starts = self.starts.tolist()
        return [tuple(items[s:e]) for s, e in itertools.pairwise(starts)]

    def point_pairs(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Candidate (point, item) pairs.

        Parameters
        ----------
        points : (n, 2) float

        Returns
        -------
        point, item : (k,) int
            Ordered by point, items ascending for each point.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        ix, iy = self._cells(p[:, 0], p[:, 1])
        point, item = self._cell_pairs(ix * self.ny + iy)
        return point, item

    def box_pairs(self, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Candidate (query box, item) pairs: every item whose box meets the query box.

        Parameters
        ----------
        boxes : (n, 4) float
            Query boxes ``(xmin, ymin, xmax, ymax)``.

        Returns
        -------
        box, item : (k,) int
            Ordered by query box; each item that meets it once.
        """
        q = np.asarray(boxes, dtype=float).reshape(-1, 4)
        ix0, iy0 = self._cells(q[:, 0], q[:, 1])
        ix1, iy1 = self._cells(q[:, 2], q[:, 3])
        cells, owners = _expand_ranges(ix0, ix1, iy0, iy1, self.ny)
        box, item, cell = self._cell_pairs(cells, owners, with_cells=True)
        # An item spanning several of the query's cells is listed in each: keep it in the
        # lowest cell the two share only (no sort needed), and only if the boxes meet.
        first_x, first_y = self._first_cell
        once = (cell // self.ny == np.maximum(ix0[box], first_x[item])) & (
            cell % self.ny == np.maximum(iy0[box], first_y[item])
        )
        box, item = box[once], item[once]
        b = self.boxes[item]
        meets = (
            (b[:, 0] <= q[box, 2])
            & (b[:, 2] >= q[box, 0])
            & (b[:, 1] <= q[box, 3])
            & (b[:, 3] >= q[box, 1])
        )
        return box[meets], item[meets]

    def _cell_pairs(
        self, cells: np.ndarray, owners: np.ndarray | None = None, with_cells: bool = False
    ) -> tuple[np.ndarray, ...]:
        """(owner, item[, cell]) for every item of every listed cell.

        The owner defaults to the position in ``cells``.
        """
        lo = self.starts[cells]
        counts = self.starts[cells + 1] - lo
        owner = np.repeat(np.arange(len(cells)) if owners is None else owners, counts)
        # Position within each run: a global arange minus the run's first position.
        first = np.repeat(np.cumsum(counts) - counts, counts)
        item = self.items[np.repeat(lo, counts) + np.arange(counts.sum()) - first]
        if with_cells:
            return owner, item, np.repeat(cells, counts)
        return owner, item


def _expand_ranges(
    ix0: np.ndarray, ix1: np.ndarray, iy0: np.ndarray, iy1: np.ndarray, ny: int
) -> tuple[np.ndarray, np.ndarray]:
    """Every cell ``ix * ny + iy`` of each cell rectangle, with the rectangle's index.

    ``ix0 .. ix1`` by ``iy0 .. iy1`` (inclusive), (n,) int each; returns (cells, owner), (k,).
    """
    w = ix1 - ix0 + 1
    h = iy1 - iy0 + 1
    counts = w * h
    owner = np.repeat(np.arange(len(ix0)), counts)
    k = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    hh = h[owner]
    cells = (ix0[owner] + k // hh) * ny + iy0[owner] + k % hh
    return cells, owner


class _Membership:
    """Exact point-in-obstacle tests through a :class:`BoxGrid` over the obstacles' boxes.

    The per-candidate tests are the kernels of the shapes' ``contains_points``
    (:mod:`pgpp_geo.geometry.exact`) on the same operands, so the
    answers are those of testing every obstacle; only obstacles whose box cannot hold the
    point are skipped.
    """

    def __init__(self, bounds: tuple[float, float, float, float], obstacles: tuple) -> None:
        self.obstacles = obstacles
        boxes = np.array([o.bounds for o in obstacles], dtype=float).reshape(-1, 4)
        scale = box_slack(*bounds, *(boxes.ravel() if len(boxes) else ()))
        # Corners and the membership tests round differently: pad each box.
        self.grid = BoxGrid(boxes + np.array([-scale, -scale, scale, scale]), bounds)
        self.cells = self.grid.cell_items()
        self.box_list = [tuple(b) for b in self.grid.boxes.tolist()]
        self.circle_flags = tuple(isinstance(o, Circle) for o in obstacles)
        self.is_circle = np.array(self.circle_flags, dtype=bool).reshape(-1)
        # Per obstacle: circles (cx, cy, r^2), rectangles (centre (2,), axes (2, 2), hx, hy),
        # polygons (xs, ys) as lists (polygon_contains_at indexes them one by one).
        self.params: list[tuple] = []
        self.polygon_flags = tuple(isinstance(o, Polygon) for o in obstacles)
        for o in obstacles:
            if isinstance(o, Circle):
                self.params.append((o.center[0], o.center[1], o.radius**2))
            elif isinstance(o, Polygon):
                xs, ys = o.points.T.tolist()
                self.params.append((xs, ys))
            else:
                half = (o.size[0] / 2, o.size[1] / 2)
                self.params.append((np.asarray(o.center), o.axes, *half))
        circles = np.flatnonzero(self.is_circle)
        self.cx = np.zeros(len(obstacles))
        self.cy = np.zeros(len(obstacles))
        self.r2 = np.zeros(len(obstacles))
        for k in circles:
            self.cx[k], self.cy[k], self.r2[k] = self.params[k]

    def inside(self, k: int, x: float, y: float) -> bool:
        """Whether obstacle ``k`` holds the one point ``(x, y)``.

        As ``contains_points`` on a (1, 2) array decides it.
        """
        par = self.params[k]
        x0, y0, x1, y1 = self.box_list[k]
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return False  # outside the padded box: cheaper than the exact test, same answer
        if self.circle_flags[k]:
            return bool(in_disk(x - par[0], y - par[1], par[2]))
        if self.polygon_flags[k]:
            return polygon_contains_at(x, y, par[0], par[1], 0, len(par[0]))
        # A (1, 2) batch, as contains_points on one point (see exact.box_local).
        local = box_local(np.array([[x, y]]), par[0], par[1])
        return bool(in_box(local[0, 0], local[0, 1], par[2], par[3]))

    def candidates(self, x: float, y: float) -> tuple[int, ...]:
        """Obstacles, ascending, whose box may hold ``(x, y)``."""
        return self.cells[self.grid.cell_of(x, y)]

    def containing(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point, obstacle) pairs with the point inside the obstacle, for n >= 2 points.

        Parameters
        ----------
        points : (n, 2) float

        Returns
        -------
        point, obstacle : (k,) int
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        pt, ob = self.grid.point_pairs(p)
        hit = np.zeros(len(pt), dtype=bool)
        circ = self.is_circle[ob]
        cp, co = pt[circ], ob[circ]
        hit[circ] = in_disk(p[cp, 0] - self.cx[co], p[cp, 1] - self.cy[co], self.r2[co])
        rect_pairs = np.flatnonzero(~circ)
        order = rect_pairs[np.argsort(ob[rect_pairs], kind="stable")]
        if not len(order):
            return pt[hit], ob[hit]
        keys, first = np.unique(ob[order], return_index=True)
        for k, chunk in zip(keys.tolist(), np.split(order, first[1:]), strict=True):
            sub = p[pt[chunk]]
            if self.polygon_flags[k]:
                hit[chunk] = self.obstacles[k].contains_points(sub)
                continue
            centre, axes, hx, hy = self.params[k]
            if len(sub) == 1:
                # A batch of n >= 2 points went through the (n, 2) @ (2, 2) kernel: keep it.
                sub = np.vstack([sub, sub])
            local = box_local(sub, centre, axes)
            hit[chunk] = in_box(local[:, 0], local[:, 1], hx, hy)[: len(chunk)]
        return pt[hit], ob[hit]


_T = TypeVar("_T")


class Derived:
    """What is derived from one :class:`World` and kept for its later plans.

    One owner of every cache, held by the world (:attr:`World.derived`) and dropped when it is
    pickled.

    Each entry is built on first use by the module that knows how, through :meth:`get`,
    under a name and, where one world has several, a key:

    - ``"raster"`` (:func:`pgpp_geo.geometry.raster.raster_for`), keyed by (cell size, mode), and
      ``"auto_cell_size"`` (:func:`pgpp_geo.geometry.raster.auto_cell_size`);
    - ``"collision_checker"`` (:func:`pgpp_geo.geometry.collision.checker_for`): the fcl model;
    - ``"bucket_checks"`` (:func:`pgpp_geo.geometry.bucket_grid.bucket_checks_for`);
    - ``"kernel_obstacles"`` (:func:`pgpp_geo.pgpp.kernel.kernel_obstacles`);
    - ``"pgpp_seed_cell"`` and ``"pgpp_reach_cells"`` (:mod:`pgpp_geo.pgpp.planner`),
      keyed by the grid; ``"pgpp_setup"``, what a plan derives from the world and its
      parameters alone, keyed by the parameters, and ``"pgpp_window"``, the plant's first
      window, keyed by the grid and its box.

    Examples
    --------
    >>> from pgpp_geo import World
    >>> world = World((0, 0, 10, 10), (1, 1), (9, 9))
    >>> world.derived.get("answer", lambda: 42), world.derived.get("answer", lambda: 0)
    (42, 42)
    >>> world.derived.names()
    ['answer']
    """

    def __init__(self) -> None:
        self._entries: dict[tuple[str, Hashable], Any] = {}

    def get(self, name: str, build: Callable[[], _T], key: Hashable = None) -> _T:
        """The entry ``name`` (under ``key``), built by ``build()`` the first time."""
        try:
            return self._entries[name, key]
        except KeyError:
            value = self._entries[name, key] = build()
            return value

    def names(self) -> list[str]:
        """The names of the entries built so far, sorted, each once."""
        return sorted({name for name, _ in self._entries})

    def clear(self) -> None:
        """Drop every entry (they are built again when next asked for)."""
        self._entries.clear()


@dataclass(frozen=True)
class World:
    """A 2-D planning problem over exact shapes.

    Parameters
    ----------
    bounds : (4,) float
        ``(xmin, ymin, xmax, ymax)``, closed; a path must stay inside.
    start : (2,) float
        Where the seed germinates.
    goal : (2,) float
        The light source the plant grows to.
    obstacles : tuple of Circle, Rectangle or Polygon
        Closed shapes; touching one counts as a collision.
    name : str
        Free-form name shown in reports.

    Notes
    -----
    A start or goal inside an obstacle is allowed here (planners return
    ``PlanStatus.INVALID_START`` / ``INVALID_GOAL``); the world file loader rejects
    it by default, since a hand-written file with that is almost always a typo.
    """

    bounds: tuple[float, float, float, float]
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: tuple[Obstacle, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        b = tuple(to_float(v) for v in self.bounds)
        if len(b) != 4 or not all(math.isfinite(v) for v in b):
            raise GeometryError(
                f"bounds: must be four finite numbers, got {shown(repr(self.bounds))}"
            )
        if not (b[0] < b[2] and b[1] < b[3]):
            raise GeometryError(f"bounds: need xmin < xmax and ymin < ymax, got {b!r}")
        problem = bounds_problem(b)
        if problem:
            raise GeometryError(f"bounds: {problem}")
        object.__setattr__(self, "bounds", b)
        for name in ("start", "goal"):
            p = tuple(to_float(v) for v in getattr(self, name))
            if len(p) != 2 or not all(math.isfinite(v) for v in p):
                raise GeometryError(f"{name}: must be two finite numbers, got {p!r}")
            for k, v in enumerate(p):
                problem = coordinate_problem(v, world_size(b))
                if problem:
                    raise GeometryError(f"{name}[{k}]: {problem}")
            object.__setattr__(self, name, p)
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        size = world_size(b)
        for k, o in enumerate(self.obstacles):
            if not isinstance(o, Circle | Rectangle | Polygon):
                raise GeometryError(
                    f"obstacles[{k}]: must be a Circle, a Rectangle or a Polygon, "
                    f"got {shown(repr(o))}"
                )
            found = obstacle_range_problem(o, size)
            if found:
                raise GeometryError(f"obstacles[{k}].{found[0]}: {found[1]}")
        ids = self.obstacle_ids
        if len(set(ids)) != len(ids):
            dup = sorted(i for i, n in collections.Counter(ids).items() if n > 1)
            raise GeometryError(f"obstacles: ids must be unique, repeated: {dup}")

    def __getstate__(self) -> dict[str, object]:
        # The fields only: the caches (fcl tree, rasters, indexes) are rebuilt on first use
        # in the receiving process, so a World that has planned ships to Dask workers.
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __setstate__(self, state: dict[str, object]) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, value)

    @property
    def obstacle_ids(self) -> list[str]:
        """Each obstacle's ``id``, or its index as a string when it has none."""
        return [o.id if o.id is not None else str(k) for k, o in enumerate(self.obstacles)]

    @cached_property
    def derived(self) -> Derived:
        """The caches of what planners derive from this world (:class:`Derived`)."""
        return Derived()

    @cached_property
    def shapes(self) -> list[BaseGeometry]:
        """Shapely polygon of each obstacle, in order (circles as fine polygons)."""
        geoms = [o.to_shapely() for o in self.obstacles]
        for g in geoms:
            shapely.prepare(g)
        return geoms

    @cached_property
    def tree(self) -> STRtree:
        """Spatial index over :attr:`shapes`."""
        return STRtree(self.shapes)

    @cached_property
    def obstacle_union(self) -> BaseGeometry:
        """Union of every obstacle polygon."""
        return shapely.union_all(self.shapes)

    def in_bounds(self, points: np.ndarray) -> np.ndarray:
        """Closed-bounds membership of ``points`` (n, 2) float; returns (n,) bool."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        xmin, ymin, xmax, ymax = self.bounds
        return (p[:, 0] >= xmin) & (p[:, 0] <= xmax) & (p[:, 1] >= ymin) & (p[:, 1] <= ymax)

    @cached_property
    def _membership(self) -> _Membership:
        # Built on first use; World is frozen, cached_property writes to __dict__.
        return _Membership(self.bounds, self.obstacles)

    def obstacles_at(self, point: tuple[float, float] | np.ndarray) -> list[int]:
        """Indices, ascending, of the obstacles whose closed shape contains ``point`` (2,) float.

        Exact; only the obstacles whose bounding box may hold the point are tested.
        """
        x, y = float(point[0]), float(point[1])
        xmin, ymin, xmax, ymax = self.bounds
        index = self._membership
        if xmin <= x <= xmax and ymin <= y <= ymax:
            candidates: tuple[int, ...] | range = index.candidates(x, y)
        else:
            # The grid clamps outside points into its border cells; correct, but a point far
            # outside is rare enough (world-file checks) to just test every obstacle.
            candidates = range(len(self.obstacles))
        return [k for k in candidates if index.inside(k, x, y)]

    def obstacles_containing(self, point: tuple[float, float]) -> list[str]:
        """Ids of the obstacles whose closed shape contains ``point`` (exact)."""
        ids = self.obstacle_ids
        return [ids[k] for k in self.obstacles_at(point)]

    def point_free(self, point: tuple[float, float] | np.ndarray) -> bool:
        """:meth:`points_free` for one point ``(x, y)``, without building arrays.

        The answer is exactly that of ``points_free`` on a (1, 2) array.
        """
        x, y = float(point[0]), float(point[1])
        xmin, ymin, xmax, ymax = self.bounds
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            return False
        index = self._membership
        for k in index.candidates(x, y):
            if index.inside(k, x, y):
                return False
        return True

    def points_free(self, points: np.ndarray) -> np.ndarray:
        """Exact test: inside the bounds and in no obstacle.

        Closed shapes: a point on an obstacle's boundary is not free. Only the obstacles whose
        bounding box may hold a point are tested (a :class:`BoxGrid`), so the cost grows with
        the obstacles near the points, not with all of them; the answers are those of testing
        every obstacle with its ``contains_points``.

        Parameters
        ----------
        points : (n, 2) float

        Returns
        -------
        (n,) bool
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(p) == 1:
            return np.array([self.point_free(p[0])])
        free = self.in_bounds(p)
        inside = np.flatnonzero(free)
        if inside.size and self.obstacles:
            pt, _ = self._membership.containing(p[inside])
            free[inside[pt]] = False
        return free
