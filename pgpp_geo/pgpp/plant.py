"""The plant: its cells with their parents, its buds, and the grid window it grows in (arrays).

Cells and buds are rows of arrays, not objects, so the compiled kernels
(:mod:`pgpp_geo.pgpp.kernel`) read and extend them in place. The plant also keeps a local
window of the grid around itself: ``occupied`` (1 = obstacle or off the grid) copied from the
raster, and ``index`` (the plant cell on each grid cell, -1 if none). The window grows as the
plant does, so memory follows the plant's extent, not the world's.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from typing import Any, overload

import numpy as np

from pgpp_geo.geometry.raster import Raster
from pgpp_geo.pgpp import kernel

__all__ = ["BranchLines", "Plant", "branch_pieces"]

Cell = tuple[int, int]

# Initial capacity of the cell and bud arrays; they double when full. Each time the kernel
# returns for room, its light of unmoved buds is computed again: a cluttered plan made 11
# calls with 1024 and 64 (4 with these), at a few microseconds' allocation on any plan.
_INITIAL_CELLS = 4096
_INITIAL_BUDS = 256
# Extra cells on every side when the window grows, besides doubling.
_WINDOW_MARGIN = 32


def _grown(array: np.ndarray, size: int) -> np.ndarray:
    """``array`` with room for at least ``size`` rows (doubling), contents kept."""
    if len(array) >= size:
        return array
    out = np.empty((max(size, 2 * len(array)), *array.shape[1:]), dtype=array.dtype)
    out[: len(array)] = array
    return out


class Plant:
    """Cells of the plant and their parents, and its buds; a plant cell blocks every branch.

    The compiled :func:`pgpp_geo.pgpp.kernel.grow` grows it in place through
    :meth:`kernel_state`.

    Parameters
    ----------
    seed_cell : (int, int)
        Where the first bud germinates.
    raster : Raster
        The growth grid the window is copied from.
    box : (4,) int
        ``(i0, j0, i1, j1)``: the window to start with (inclusive), e.g. around the start
        and the goal; it grows when the plant needs more.
    window : (window0, occupied), optional
        The first window of a plant made with the same raster and box (its
        :attr:`window0` and :attr:`occupied` before it grew): copied rather than read from
        the raster again.

    Attributes
    ----------
    cells : (n, 2) int64
        Every plant cell, in the order it grew; row 0 is the seed.
    parent : (n,) int64
        Row of each cell's parent (-1 for the seed).
    grower : (n,) int64
        Bud that grew each cell (0 for the seed).
    knot : (n,) bool
        Growth points: the seed and every cell where a bud ended an iteration's growth.
    bud_cell : (b, 2) int64
        The cell each bud is on.
    bud_age : (b,) int64
        Divisions since the bud's branch last germinated (Sect. 3.2): Eq. 11 and the Age
        of Eq. 13.
    bud_alive : (b,) bool
    bud_parent : (b,) int64
        The bud each branched from (-1 for the first).
    bud_origin : (b,) int64
        Row of the cell each bud germinated on.
    bud_last : (b, 2) float
        Each bud's growth vector of the last iteration (G_Last, Eq. 12), in cells.
    bud_inherited : (b,) int64
        For a bud that has just germinated, the sector of its parent's light it takes
        (Sect. 3.2), else -1.
    """

    def __init__(
        self,
        seed_cell: Cell,
        raster: Raster,
        box: tuple[int, int, int, int],
        window: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.raster = raster
        # Running totals the kernel updates in place (kernel.C_*): plant cells, buds,
        # iterations, branches, and the live and growing buds of the last iteration.
        self.counts = np.zeros(6, dtype=np.int64)
        self.counts[kernel.C_PLANT] = 1
        self.counts[kernel.C_BUDS] = 1
        self._cells = np.zeros((_INITIAL_CELLS, 2), dtype=np.int64)
        self._parent = np.full(_INITIAL_CELLS, -1, dtype=np.int64)
        self._grower = np.zeros(_INITIAL_CELLS, dtype=np.int64)
        self._knot = np.zeros(_INITIAL_CELLS, dtype=bool)
        self._cells[0] = seed_cell
        self._knot[0] = True
        self._bud_cell = np.zeros((_INITIAL_BUDS, 2), dtype=np.int64)
        self._bud_cell[0] = seed_cell
        self._bud_age = np.ones(_INITIAL_BUDS, dtype=np.int64)
        self._bud_alive = np.ones(_INITIAL_BUDS, dtype=bool)
        self._bud_parent = np.full(_INITIAL_BUDS, -1, dtype=np.int64)
        self._bud_origin = np.zeros(_INITIAL_BUDS, dtype=np.int64)
        self._bud_last = np.zeros((_INITIAL_BUDS, 2))
        self._bud_inherited = np.full(_INITIAL_BUDS, -1, dtype=np.int64)
        if window is None:
            self.window0 = np.zeros(2, dtype=np.int64)
            self.occupied = np.zeros((0, 0), dtype=np.int8)
            self.index = np.zeros((0, 0), dtype=np.int64)
            self.ensure_window(*box)
        else:
            self.window0, self.occupied = window[0].copy(), window[1].copy()
            self.index = np.full(self.occupied.shape, -1, dtype=np.int64)
        self.index[seed_cell[0] - self.window0[0], seed_cell[1] - self.window0[1]] = 0

    @property
    def size(self) -> int:
        """Number of plant cells."""
        return int(self.counts[kernel.C_PLANT])

    @property
    def capacity(self) -> int:
        """Plant cells the arrays hold before :meth:`reserve` must grow them."""
        return len(self._cells)

    @property
    def n_buds(self) -> int:
        """Number of buds, live and dead (``b``)."""
        return int(self.counts[kernel.C_BUDS])

    # -- views of the used rows ------------------------------------------------------------

    @property
    def cells(self) -> np.ndarray:
        """Every plant cell, in the order it grew, (n, 2) int64; row 0 is the seed."""
        return self._cells[: self.size]

    @property
    def parent(self) -> np.ndarray:
        """Row of each cell's parent (-1 for the seed), (n,) int64."""
        return self._parent[: self.size]

    @property
    def grower(self) -> np.ndarray:
        """Bud that grew each cell (0 for the seed), (n,) int64."""
        return self._grower[: self.size]

    @property
    def knot(self) -> np.ndarray:
        """Growth points, (n,) bool.

        The seed and every cell where a bud ended an iteration's growth.
        """
        return self._knot[: self.size]

    @property
    def bud_cell(self) -> np.ndarray:
        """The cell each bud is on, (b, 2) int64."""
        return self._bud_cell[: self.n_buds]

    @property
    def bud_age(self) -> np.ndarray:
        """Divisions since each bud's branch last germinated (Sect. 3.2), (b,) int64."""
        return self._bud_age[: self.n_buds]

    @property
    def bud_alive(self) -> np.ndarray:
        """Whether each bud is alive, (b,) bool."""
        return self._bud_alive[: self.n_buds]

    @property
    def bud_parent(self) -> np.ndarray:
        """The bud each branched from (-1 for the first), (b,) int64."""
        return self._bud_parent[: self.n_buds]

    @property
    def bud_origin(self) -> np.ndarray:
        """Row of the cell each bud germinated on, (b,) int64."""
        return self._bud_origin[: self.n_buds]

    @property
    def bud_last(self) -> np.ndarray:
        """Each bud's last-iteration growth vector in cells (G_Last, Eq. 12), (b, 2) float."""
        return self._bud_last[: self.n_buds]

    @property
    def bud_inherited(self) -> np.ndarray:
        """The sector of its parent's light a just germinated bud takes, else -1, (b,) int64."""
        return self._bud_inherited[: self.n_buds]

    @property
    def seed_cell(self) -> Cell:
        """The seed's cell (i, j), where the first bud germinated."""
        return int(self._cells[0, 0]), int(self._cells[0, 1])

    @property
    def divisions(self) -> int:
        """Cell divisions so far (every cell but the seed)."""
        return self.size - 1

    def __len__(self) -> int:
        return self.size

    def live_buds(self) -> np.ndarray:
        """Indices of the live buds in order of germination, (k,) int64."""
        return np.flatnonzero(self.bud_alive)

    # -- growth ----------------------------------------------------------------------------

    def reserve(self, buds: int, cells: int) -> None:
        """Room for ``buds`` buds and ``cells`` cells in all (doubling the arrays)."""
        for name in ("_cells", "_parent", "_grower", "_knot"):
            setattr(self, name, _grown(getattr(self, name), cells))
        for name in (
            "_bud_cell", "_bud_age", "_bud_alive", "_bud_parent", "_bud_origin", "_bud_last",
            "_bud_inherited",
        ):  # fmt: skip
            setattr(self, name, _grown(getattr(self, name), buds))

    def kernel_state(self, reach_cells: np.ndarray) -> tuple:
        """The ``state`` tuple of :func:`pgpp_geo.pgpp.kernel.grow` (its arrays, not copies)."""
        return (
            self._bud_cell, self._bud_age, self._bud_alive, self._bud_parent, self._bud_origin,
            self._bud_last, self._bud_inherited, self._cells, self._parent, self._grower,
            self._knot, self.occupied, self.index, self.window0, self.counts, reach_cells,
        )  # fmt: skip

    def ensure_window(self, i0: int, j0: int, i1: int, j1: int) -> None:
        """Make the window cover cells ``i0..i1`` x ``j0..j1`` (inclusive), growing it if not.

        A grown window takes the union with the old one, doubles and adds a margin, so the
        copies cost amortised time proportional to the final window.
        """
        w0, shape = self.window0, self.occupied.shape
        if (
            shape[0]
            and i0 >= w0[0]
            and j0 >= w0[1]
            and i1 < w0[0] + shape[0]
            and j1 < w0[1] + shape[1]
        ):
            return
        if shape[0]:
            pad_i, pad_j = shape[0] // 2 + _WINDOW_MARGIN, shape[1] // 2 + _WINDOW_MARGIN
            i0, j0 = min(i0, w0[0]) - pad_i, min(j0, w0[1]) - pad_j
            i1, j1 = max(i1, w0[0] + shape[0] - 1) + pad_i, max(j1, w0[1] + shape[1] - 1) + pad_j
        else:
            i0, j0, i1, j1 = i0 - 1, j0 - 1, i1 + 1, j1 + 1
        # Nothing to gain beyond the grid and one blocked ring around it.
        nx, ny = self.raster.shape
        i0, j0 = max(i0, -1), max(j0, -1)
        i1, j1 = min(i1, nx), min(j1, ny)
        occupied = self.raster.blocked_window(int(i0), int(j0), int(i1), int(j1)).view(np.int8)
        index: np.ndarray = np.full(occupied.shape, -1, dtype=np.int64)
        if shape[0]:
            a, b = w0[0] - i0, w0[1] - j0
            index[a : a + shape[0], b : b + shape[1]] = self.index
        self.window0 = np.array([i0, j0], dtype=np.int64)
        self.occupied = occupied
        self.index = index

    # -- reading back ----------------------------------------------------------------------

    def lineage(self, row: int) -> np.ndarray:
        """Cells from the seed to cell ``row`` through the parents (step 6), (k,) int64 rows."""
        out = [row]
        parent = self._parent
        while (row := int(parent[row])) >= 0:
            out.append(row)
        return np.array(out[::-1], dtype=np.int64)

    def branches(self) -> list[np.ndarray]:
        """Each bud's cells from its germination cell, (k, 2) int64, for buds that grew."""
        return self.branch_pieces(self.cells)

    def branch_rows(self) -> list[np.ndarray]:
        """:meth:`branches` as plant-cell rows, (k,) int64 each."""
        return self.branch_pieces(np.arange(self.size))

    def branch_pieces(self, per_cell: np.ndarray) -> list[np.ndarray]:
        """:meth:`branch_rows` with each row replaced by ``per_cell[row]``.

        Parameters
        ----------
        per_cell : (n, ...) array
            One entry per plant cell (n = :attr:`size`), such as the cells' centres.

        Returns
        -------
        list of (k, ...) array
            Views into one gathered copy of ``per_cell``.
        """
        return branch_pieces(self.grower, self.bud_origin, per_cell)


def branch_pieces(
    grower: np.ndarray, bud_origin: np.ndarray, per_cell: np.ndarray
) -> list[np.ndarray]:
    """Each bud's entries of ``per_cell``, from its germination cell's, for buds that grew.

    Parameters
    ----------
    grower : (n,) int64
        :attr:`Plant.grower`.
    bud_origin : (b,) int64
        :attr:`Plant.bud_origin`.
    per_cell : (n, ...) array
        One entry per plant cell, such as the cells' centres.

    Returns
    -------
    list of (k, ...) array
        Views into one gathered copy of ``per_cell``.
    """
    # Rows grouped by bud, ascending within each (a stable sort), each group led by its
    # bud's germination cell, gathered once and sliced (a concatenation per bud cost
    # 2.7 ms of a cluttered plan, and np.split or a gather per bud 1-2 ms). Row 0, the
    # seed, is bud 0's germination cell.
    rows = np.argsort(grower[1:], kind="stable") + 1
    grew, first = np.unique(grower[rows], return_index=True)
    if not len(grew):
        return []  # only the seed: no bud grew
    items = np.insert(rows, first, bud_origin[grew])
    gathered = per_cell[items]
    cuts = [*(first + np.arange(len(grew))).tolist(), len(items)]
    return [gathered[a:b] for a, b in itertools.pairwise(cuts)]


class BranchLines(Sequence[np.ndarray]):
    """A grown plant's branches as world polylines, (k, 2) float each, made when first read.

    What a PGPP plan's :attr:`~pgpp_geo.planning.result.PlanResult.explored` holds: only
    pictures read it, and making it on every plan cost a tenth of a small world's plan. It
    keeps the few plant arrays it needs (not the plant, whose window may be large), pickles
    as them, and equals the tuple of polylines it stands for.

    Parameters
    ----------
    cells : (n, 2) int64
        :attr:`Plant.cells` (kept, not copied).
    grower : (n,) int64
        :attr:`Plant.grower` (kept).
    bud_origin : (b,) int64
        :attr:`Plant.bud_origin` (kept).
    origin : (2,) float
        World coordinates of cell (0, 0): the raster's ``(xmin, ymin)``.
    cell_size : float
    """

    __slots__ = ("_bud_origin", "_cell_size", "_cells", "_grower", "_lines", "_origin")

    def __init__(
        self,
        cells: np.ndarray,
        grower: np.ndarray,
        bud_origin: np.ndarray,
        origin: np.ndarray,
        cell_size: float,
    ) -> None:
        self._cells = cells
        self._grower = grower
        self._bud_origin = bud_origin
        self._origin = origin
        self._cell_size = cell_size
        self._lines: tuple[np.ndarray, ...] | None = None

    def lines(self) -> tuple[np.ndarray, ...]:
        """Each bud's cells from its germination cell, as world polylines (k, 2) float."""
        if self._lines is None:
            # Raster.cell_centers' arithmetic, for all cells at once (a call per branch cost
            # 2 ms a plan).
            centres = np.asarray(self._origin) + self._cells * self._cell_size
            self._lines = tuple(branch_pieces(self._grower, self._bud_origin, centres))
        return self._lines

    def __len__(self) -> int:
        return len(self.lines())

    @overload
    def __getitem__(self, index: int) -> np.ndarray: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[np.ndarray, ...]: ...

    def __getitem__(self, index: int | slice) -> np.ndarray | tuple[np.ndarray, ...]:
        return self.lines()[index]

    def __iter__(self) -> Iterator[np.ndarray]:
        return iter(self.lines())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, BranchLines):
            other = other.lines()
        return self.lines() == other if isinstance(other, tuple) else NotImplemented

    def __repr__(self) -> str:
        return f"BranchLines({len(self)} branches)"

    def __reduce__(self) -> tuple[Any, ...]:
        args = (self._cells, self._grower, self._bud_origin, self._origin, self._cell_size)
        return BranchLines, args
