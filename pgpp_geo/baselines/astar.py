"""Grid A*: the paper's step-4 A* and the classic 8-connected A* (the grid optimum).

Both search a lattice over the conservative raster (a cell is blocked when its closed square
touches an obstacle), with a binary heap; ties in ``f`` go to the node nearer the goal.

``plan_astar`` is the paper's comparator ("uses the distance between the extended node and
the target point as the heuristic information. The step is set to 4"): nodes are the points
``start + step * cell_size * (a, b)``, moves go ``step`` cells in the 8 directions, a move is
valid when its end cell is free and its straight segment is free by the exact check, and any
expanded node within one step of the goal (Chebyshev distance at most ``step`` cells) with a
free segment to it links to the goal. Cost and heuristic are Euclidean.

``plan_astar8`` is the textbook 8-connected A* on the cells: unit and sqrt(2) moves between
free cells, octile heuristic. On a conservative raster every such move is collision-free
without an exact check: the segment between two neighbouring centres lies in the union of
their two closed squares (a diagonal crosses exactly at their shared corner), and a free
square touches no obstacle. So a diagonal between two blocked side cells is safe, and
allowing it (``corner_cutting=True``, the default) gives the true grid optimum;
``corner_cutting=False`` is the stricter rule that also wants both side cells free. The
start and the goal join the cell they lie in (inside its free square), so both cells must
be free: otherwise the grid has no path and the status is NO_PATH with ``extra["reason"]``
saying which end.

``iterations`` counts expanded nodes. When a recorder is enabled, one recorded step is a
batch of ``record_every`` expansions (default 50; a timeline step per expansion would be
thousands), logged at the time of the expansions so far (50, 100, ..., ``iterations``):
the batch's expanded nodes go to ``<planner>/expanded`` (accumulating: a viewer shows all
of them up to the cursor), the path to the last node expanded to ``<planner>/current``,
and ``expanded``, ``open`` and ``f`` to the scalars
(:func:`pgpp_geo.baselines.search_record.astar_layout`).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

import numpy as np

from pgpp_geo.baselines.search_record import BEST_COLOR, SEARCH_COLOR, astar_layout
from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.collision import checker_for
from pgpp_geo.geometry.raster import auto_cell_size, check_grid_size, raster_for
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import check_int, to_float
from pgpp_geo.planning.lifecycle import Outcome, run_plan
from pgpp_geo.planning.recorder import Recorder
from pgpp_geo.planning.result import PlanResult, PlanStatus, endpoint_status
from pgpp_geo.text import shown

__all__ = ["DEFAULT_MAX_EXPANSIONS", "plan_astar", "plan_astar8", "resolve_cell_size"]

# The 8 moves, axis moves first.
MOVES = np.array([[1, 0], [0, 1], [-1, 0], [0, -1], [1, 1], [-1, 1], [-1, -1], [1, -1]])
MOVE_LENGTH = np.hypot(MOVES[:, 0], MOVES[:, 1])

Node = tuple[int, int]
_GOAL: Node = (2**62, 2**62)  # stands for the goal point itself in the search


# Expansion budget when the caller gives none: the lattice is finite, but a fine explicit
# cell_size over a large world makes it astronomically large. A million expansions take
# 20-60 s here; the automatic grid of any world (at most 4 million cells) rarely needs it.
DEFAULT_MAX_EXPANSIONS = 1_000_000
# Most lattice nodes or grid cells a plan may address: beyond it a cell_size is refused
# (ParameterError) before the search, as the index arithmetic and the raster stop being sane.
MAX_GRID_CELLS = 10**12


def _key(f: float, unit: float) -> float:
    """``f`` rounded to 1e-9 of a cell ``unit``.

    Sums of the same moves in another order then tie exactly, at any world scale.
    """
    return round(f / unit, 9)


def _check_common(max_iterations: int | None, record_every: int) -> int:
    """The expansion budget (:data:`DEFAULT_MAX_EXPANSIONS` for None), options checked."""
    check_int("record_every", record_every, 1)
    if max_iterations is None:
        return DEFAULT_MAX_EXPANSIONS
    return check_int("max_iterations", max_iterations, 1)


def resolve_cell_size(world: World, cell_size: float | str) -> float:
    """``cell_size`` in world units.

    ``"auto"``: the grid PGPP picks for ``world``
    (:func:`pgpp_geo.geometry.raster.auto_cell_size`; the paper's maps get 1); ``"unit"``: 1;
    or a number > 0. A grid of more than :data:`MAX_GRID_CELLS` cells is a ParameterError.
    """
    if cell_size == "auto":
        return auto_cell_size(world)
    size = 1.0 if cell_size == "unit" else cell_size
    if isinstance(size, bool) or not (
        isinstance(size, int | float) and math.isfinite(to_float(size)) and size > 0
    ):
        raise ParameterError(
            f"cell_size: must be auto, unit or a finite number > 0, got {shown(repr(cell_size))}"
        )
    check_grid_size(world, size, MAX_GRID_CELLS, "cell_size")
    return float(size)


def _grid_cell_size(world: World, cell_size: float | str) -> float:
    """``cell_size`` resolved (:func:`resolve_cell_size`), or 1.0 when an end is not free.

    When the start or the goal is not free, the frame ends the plan before any search, and
    ``"auto"`` would refine its grid towards an end it cannot free.
    """
    return resolve_cell_size(world, cell_size) if endpoint_status(world) is None else 1.0


def _drop_collinear(path: np.ndarray) -> np.ndarray:
    """Remove repeated points and the middle points of straight runs; (m, 2) float."""
    keep = np.ones(len(path), dtype=bool)
    step = np.diff(path, axis=0)
    keep[1:] = np.hypot(step[:, 0], step[:, 1]) > 0
    p = path[keep]
    if len(p) < 3:
        return p
    d = np.diff(p, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = np.einsum("ij,ij->i", d[:-1], d[1:])
    scale = np.hypot(d[:-1, 0], d[:-1, 1]) * np.hypot(d[1:, 0], d[1:, 1])
    straight = (np.abs(cross) <= 1e-12 * scale) & (dot > 0)
    return p[np.concatenate([[True], ~straight, [True]])]


class _Search:
    """A* over integer lattice nodes; the planner supplies moves, heuristic and goal links.

    Parameters
    ----------
    world : World
        Its start and goal end the path.
    name : str
        The planner's registry name, the root of its recorded entities.
    unit : float
        One move's length in world units, the scale of the rounded ``f`` keys.
    position : callable
        Node -> world point, (2,) float.
    moves : callable
        Node -> (neighbours (k, 2) int, costs (k,) float) of its valid moves.
    heuristic : callable
        Node -> admissible, consistent estimate of the cost to the goal.
    goal_link : callable
        Node -> cost of its direct link to the goal point, or None.
    """

    def __init__(
        self,
        world: World,
        name: str,
        unit: float,
        position: Callable[[Node], np.ndarray],
        moves: Callable[[Node], tuple[np.ndarray, np.ndarray]],
        heuristic: Callable[[Node], float],
        goal_link: Callable[[Node], float | None],
    ) -> None:
        self.world = world
        self.name = name
        self.unit = unit
        self.position = position
        self.moves = moves
        self.heuristic = heuristic
        self.goal_link = goal_link
        self.parent: dict[Node, Node | None] = {}
        self.expanded = 0

    def chain(self, node: Node) -> list[Node]:
        """Nodes from the start to ``node``."""
        out = []
        cur: Node | None = node
        while cur is not None:
            out.append(cur)
            cur = self.parent[cur]
        return out[::-1]

    def run(
        self,
        start: Node,
        max_iterations: int,
        recorder: Recorder | None,
        record_every: int,
        no_path: str,
    ) -> Outcome:
        """Search from ``start``.

        Returns
        -------
        Outcome
            The path from the world's start through the nodes found to its goal (straight
            runs merged), or None; ``iterations`` = expanded nodes; ``extra``: ``cost`` and,
            with NO_PATH, ``reason`` = ``no_path``.
        """
        name, unit = self.name, self.unit
        g: dict[Node, float] = {start: 0.0}
        self.parent = {start: None}
        closed: set[Node] = set()
        counter = 0
        h0 = self.heuristic(start)
        # Entries (f, h, -push order, node): among equal f the node nearer the goal, then the
        # newest, so an open field is crossed without a breadth-first fan of equal-f nodes.
        heap: list[tuple[float, float, int, Node]] = [(_key(h0, unit), h0, counter, start)]
        batch: list[Node] = []
        last: Node = start
        f = h0

        if recorder is not None:
            recorder.declare(astar_layout(name, record_every))

        def flush() -> None:
            assert recorder is not None  # flushed only when recording
            recorder.set_iteration(self.expanded)
            recorder.points(
                f"{name}/expanded",
                np.array([self.position(n) for n in batch]),
                colors=SEARCH_COLOR,
            )
            recorder.lines(
                f"{name}/current",
                [np.array([self.position(n) for n in self.chain(last)])],
                colors=BEST_COLOR,
            )
            recorder.scalars({"expanded": float(self.expanded), "open": float(len(heap)), "f": f})
            batch.clear()

        status = PlanStatus.NO_PATH
        found: Node | None = None  # the node that links to the goal, once the goal is popped
        while heap:
            f, _, _, node = heapq.heappop(heap)
            if node in closed:
                continue
            if node == _GOAL:
                found = self.parent[_GOAL]
                assert found is not None  # the goal was pushed with its parent
                status = PlanStatus.SOLVED
                break
            if self.expanded >= max_iterations:
                status = PlanStatus.ITERATION_LIMIT
                break
            closed.add(node)
            self.expanded += 1
            gn = g[node]
            link = self.goal_link(node)
            if link is not None and gn + link < g.get(_GOAL, math.inf):
                g[_GOAL] = gn + link
                self.parent[_GOAL] = node
                counter -= 1
                heapq.heappush(heap, (_key(gn + link, unit), 0.0, counter, _GOAL))
            neighbours, costs = self.moves(node)
            for (i, j), cost in zip(neighbours.tolist(), costs.tolist(), strict=True):
                nb = (i, j)
                if nb in closed:
                    continue
                gnew = gn + cost
                if gnew < g.get(nb, math.inf):
                    g[nb] = gnew
                    self.parent[nb] = node
                    h = self.heuristic(nb)
                    counter -= 1
                    heapq.heappush(heap, (_key(gnew + h, unit), h, counter, nb))
            if recorder is not None:
                batch.append(node)
                last = node
                if self.expanded % record_every == 0:
                    flush()
        if recorder is not None and batch:
            flush()
        extra: dict = {"cost": g[_GOAL] if found is not None else None}
        if status is PlanStatus.NO_PATH:
            extra["reason"] = no_path
        path = None
        if found is not None:
            points = [self.world.start, *(self.position(n) for n in self.chain(found))]
            path = _drop_collinear(np.array([*points, self.world.goal]))
        return Outcome(path, status, self.expanded, {"extra": extra})


def plan_astar(
    world: World,
    *,
    seed: int | None = None,
    max_iterations: int | None = None,
    recorder: Recorder | None = None,
    step: int = 4,
    cell_size: float | str = "auto",
    record_every: int = 50,
) -> PlanResult:
    """The paper's A*: moves of ``step`` cells in 8 directions, each checked exactly.

    Parameters
    ----------
    world : World
    seed : int, optional
        Echoed in the result; the search is deterministic.
    max_iterations : int, optional
        Expansion budget; ITERATION_LIMIT when it runs out. Default
        :data:`DEFAULT_MAX_EXPANSIONS`.
    recorder : Recorder, optional
    step : int
        Cells per move, >= 1 (the paper: 4).
    cell_size : float or {"auto", "unit"}
        Raster cell side: ``"auto"`` (default) the grid PGPP picks for the world, which is
        the paper's grid of 1 on its maps and follows the world's scale elsewhere;
        ``"unit"`` 1 (see :func:`resolve_cell_size`).
    record_every : int
        Expansions per recorded iteration.

    Returns
    -------
    PlanResult
        ``iterations`` = expanded nodes; ``extra``: ``step``, ``cell_size``, ``cost``; with
        ``NO_PATH``, ``reason``: the lattice has no path at this resolution (a finer
        ``cell_size`` may find one), which is not a proof that none exists.
    """
    step = check_int("step", step, 1)
    budget = _check_common(max_iterations, record_every)
    cell = _grid_cell_size(world, cell_size)
    name = "astar"

    def search(recorder: Recorder | None) -> Outcome:
        raster = raster_for(world, cell)
        checker = checker_for(world)
        start = np.asarray(world.start, dtype=float)
        goal = np.asarray(world.goal, dtype=float)
        stride = step * cell
        reach = stride * (1 + 1e-9)  # one step in Chebyshev distance, with float slack

        def position(node: Node) -> np.ndarray:
            return start + stride * np.asarray(node, dtype=float)

        def moves(node: Node) -> tuple[np.ndarray, np.ndarray]:
            cand = np.asarray(node) + MOVES
            pts = start + stride * cand
            ok = world.in_bounds(pts) & ~raster.blocked(raster.cell_of(pts))
            a = position(node)
            ok[ok] = [checker.segment_free(a, b) for b in pts[ok]]
            return cand[ok], stride * MOVE_LENGTH[ok]

        def heuristic(node: Node) -> float:
            return float(np.hypot(*(position(node) - goal)))

        def goal_link(node: Node) -> float | None:
            p = position(node)
            if np.abs(p - goal).max() <= reach and checker.segment_free(p, goal):
                return float(np.hypot(*(p - goal)))
            return None

        lattice = _Search(world, name, stride, position, moves, heuristic, goal_link)
        no_path = (
            f"no path on the lattice of step {step} x cell_size {cell:g} (each move checked "
            "exactly); a finer cell_size may find one"
        )
        return lattice.run((0, 0), budget, recorder, record_every, no_path)

    options = {"step": step, "cell_size": cell}
    return run_plan(world, name, search, seed=seed, recorder=recorder, extra=options)


def plan_astar8(
    world: World,
    *,
    seed: int | None = None,
    max_iterations: int | None = None,
    recorder: Recorder | None = None,
    cell_size: float | str = "auto",
    corner_cutting: bool = True,
    record_every: int = 50,
) -> PlanResult:
    """Classic 8-connected A* on the conservative raster: the grid optimum.

    Parameters
    ----------
    world : World
    seed, max_iterations, recorder
        As for :func:`plan_astar`.
    cell_size : float or {"auto", "unit"}
        Raster cell side, as for :func:`plan_astar` (default ``"auto"``: 1 on the paper's
        maps).
    corner_cutting : bool
        Allow a diagonal between two blocked side cells (safe on a conservative raster).
    record_every : int
        Expansions per recorded iteration.

    Returns
    -------
    PlanResult
        ``iterations`` = expanded cells; ``extra``: ``cell_size``, ``corner_cutting``,
        ``cost`` and, with ``NO_PATH``, ``reason``: an end's cell is blocked, or the
        conservative raster has no path at this resolution (not a proof that none exists).
    """
    budget = _check_common(max_iterations, record_every)
    if not isinstance(corner_cutting, bool):
        raise ParameterError(f"corner_cutting: must be True or False, got {corner_cutting!r}")
    cell = _grid_cell_size(world, cell_size)
    name = "astar8"

    def search(recorder: Recorder | None) -> Outcome:
        raster = raster_for(world, cell)
        start_cell, goal_cell = raster.cell_of(np.array([world.start, world.goal]))
        ends_blocked = raster.blocked(np.array([start_cell, goal_cell]))
        if ends_blocked.any():
            which = "start" if ends_blocked[0] else "goal"
            reason = (
                f"the {which}'s cell touches an obstacle in the conservative raster at "
                f"cell_size {cell:g}; a finer cell_size may free it"
            )
            return Outcome(None, PlanStatus.NO_PATH, 0, {"extra": {"reason": reason}})
        goal = np.asarray(world.goal, dtype=float)
        gi, gj = (int(v) for v in goal_cell)
        goal_offset = float(np.hypot(*(raster.cell_centers(goal_cell) - goal)))
        # Without corner cutting, diagonal move k needs the cells of its two axis components
        # free.
        win = MOVES + 1  # index into the 3 x 3 window around the node
        side_a = np.stack([MOVES[:, 0], np.zeros(8, dtype=int)], axis=1) + 1
        side_b = np.stack([np.zeros(8, dtype=int), MOVES[:, 1]], axis=1) + 1

        def position(node: Node) -> np.ndarray:
            return raster.cell_centers(np.asarray(node))

        def moves(node: Node) -> tuple[np.ndarray, np.ndarray]:
            i, j = node
            w = raster.blocked_window(i - 1, j - 1, i + 1, j + 1)
            ok = ~w[win[:, 0], win[:, 1]]
            if not corner_cutting:
                ok &= ~w[side_a[:, 0], side_a[:, 1]] & ~w[side_b[:, 0], side_b[:, 1]]
            return np.asarray(node) + MOVES[ok], cell * MOVE_LENGTH[ok]

        def heuristic(node: Node) -> float:
            dx, dy = abs(node[0] - gi), abs(node[1] - gj)
            return cell * (max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy))

        def goal_link(node: Node) -> float | None:
            return goal_offset if node == (gi, gj) else None

        lattice = _Search(world, name, cell, position, moves, heuristic, goal_link)
        no_path = (
            f"no path on the conservative raster at cell_size {cell:g}; a finer cell_size may "
            "find one"
        )
        start = (int(start_cell[0]), int(start_cell[1]))
        return lattice.run(start, budget, recorder, record_every, no_path)

    options = {"cell_size": cell, "corner_cutting": corner_cutting}
    return run_plan(world, name, search, seed=seed, recorder=recorder, extra=options)
