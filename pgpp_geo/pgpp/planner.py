"""The six steps of PGPP (paper Fig. 2) in order, over a world of exact shapes."""

from __future__ import annotations

import copy
import dataclasses
import functools
import itertools
import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np

from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry import bucket_kernel, raster_kernel
from pgpp_geo.geometry.bucket_grid import bucket_checks_for
from pgpp_geo.geometry.raster import Raster, auto_cell_size, check_grid_size, raster_for
from pgpp_geo.geometry.world import World
from pgpp_geo.pgpp import kernel
from pgpp_geo.pgpp.growth import gravity_vector
from pgpp_geo.pgpp.kernel import LightKernel, fparams_for
from pgpp_geo.pgpp.light import (
    LightModel,
    cell_keys,
    disk_offsets,
)
from pgpp_geo.pgpp.params import PGPPParams
from pgpp_geo.pgpp.plant import BranchLines, Plant
from pgpp_geo.pgpp.record import IterationRecorder
from pgpp_geo.planning.lifecycle import Outcome, run_plan
from pgpp_geo.planning.recorder import Recorder
from pgpp_geo.planning.result import PlanResult, PlanStatus, seeded_rng
from pgpp_geo.planning.smoothing import shortcut_path, taut_path

__all__ = [
    "MAX_GOAL_TOLERANCE_CELLS",
    "MAX_GRID_CELLS",
    "check_for_world",
    "load_kernels",
    "plan_pgpp",
    "resolve_cell_size",
    "summary_lines",
]

# Most cells a PGPP grid may have: the raster and the plant's window are arrays over it,
# about 13 bytes a cell (1e8 cells on circles-1: 750 MB, 3.7 s for 3 iterations).
MAX_GRID_CELLS = 10**8
# Largest goal tolerance in cells: the cells within it are tested one by one, each with an
# exact segment check (100 cells: about 31,000 checks, well under a second).
MAX_GOAL_TOLERANCE_CELLS = 100

NAME = "pgpp"

# Cells beyond R around the seed and the goal in the plant's first window.
_FIRST_WINDOW_PAD = 16


def plan_pgpp(
    world: World,
    *,
    seed: int | None = None,
    max_iterations: int | None = None,
    recorder: Recorder | None = None,
    params: PGPPParams | None = None,
    **overrides: Any,
) -> PlanResult:
    """Plan with the plant-growth algorithm.

    Parameters
    ----------
    world : World
    seed : int, optional
        Seed of the plan's ``numpy.random.Generator``: the same world, parameters and
        seed give the identical path.
    max_iterations : int, optional
        Overrides ``params.max_iterations``.
    recorder : Recorder, optional
        Receives every iteration when ``recorder.enabled``.
    params : PGPPParams, optional
        Table 1 defaults when omitted.
    **overrides
        Any :class:`PGPPParams` field, e.g. ``branch_probability=0.3``.

    Returns
    -------
    PlanResult
        ``SOLVED`` with a path that passed the exact check, or a failure status.

    Raises
    ------
    ParameterError
        An unknown parameter, or a grid or goal tolerance too fine or too large for this
        world (:func:`check_for_world`).
    """
    params = params or _default_params()
    if max_iterations is not None:
        overrides["max_iterations"] = max_iterations
    if overrides:
        names = {f.name for f in dataclasses.fields(PGPPParams)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise ParameterError(f"pgpp: unknown parameter(s) {unknown}; known: {sorted(names)}")
        params = dataclasses.replace(params, **overrides)
    check_for_world(world, params)
    rng = seeded_rng(seed)
    return run_plan(
        world, NAME, lambda active: _Growth(world, params, rng, active).run(), seed=seed,
        recorder=recorder,
    )  # fmt: skip


# Table 1's parameters, checked once (a frozen PGPPParams; checking its fields on every
# plan cost 0.15 ms, a tenth of a small world's plan).
_default_params = functools.cache(PGPPParams)


def summary_lines(result: PlanResult) -> list[str]:
    """What ``pgpp plan`` prints of a PGPP result beyond every planner's lines: the plant."""
    return [
        f"plant: {result.cell_divisions} divisions, {result.buds} buds, {result.branches} branches"
    ]


def load_kernels() -> None:
    """Load the compiled PGPP kernels now, by planning an empty 4 x 4 world.

    The module of :func:`pgpp_geo.pgpp.kernel.grow` built ahead of time (about a millisecond),
    built first if this machine has none (:func:`pgpp_geo.pgpp.kernel.building_ahead`, 5-20 s
    once); numba's compiled kernels where it cannot be built (read from numba's cache:
    0.5-1 s). And the module of the compiled bucket checks
    (:mod:`pgpp_geo.geometry.bucket_kernel`, which the OMPL peers and PGPP's step 6 call
    through :class:`pgpp_geo.geometry.bucket_grid.BucketChecks`), built first in the same way;
    without it they stay plain Python (numba is not started for them).

    For a caller that must not be interrupted while they load: the ``pgpp`` command calls it
    with SIGINT held, because a Ctrl-C that lands in llvmlite's callbacks is printed and
    swallowed, and the run went on as if nothing had happened.
    """
    bucket_kernel.load_checks()
    raster_kernel.load_filler()
    with kernel.building_ahead():
        plan_pgpp(World((0.0, 0.0, 4.0, 4.0), (0.5, 0.5), (3.5, 3.5)), seed=0, max_iterations=2)


def check_for_world(world: World, params: PGPPParams) -> None:
    """Raise a ParameterError, naming the parameter, when it is too fine or too large for ``world``.

    The parameters checked: the grid (``cell_size``) and the goal tolerance.

    ``PGPPParams`` checks its values alone, before any world is known; a value that is only
    too large for *this* world is caught here: ``cell_size=1e-9`` on a 130 x 90 map asked
    for 10^22 cells and ended in a MemoryError.
    """
    if isinstance(params.cell_size, int | float):  # names are resolved from the world itself
        check_grid_size(world, float(params.cell_size), MAX_GRID_CELLS, "param cell_size")
    if params.goal_tolerance is not None:
        cell = resolve_cell_size(world, params)
        if params.goal_tolerance > MAX_GOAL_TOLERANCE_CELLS * cell:
            raise ParameterError(
                f"param goal_tolerance: {params.goal_tolerance:g} spans "
                f"{params.goal_tolerance / cell:.3g} cells of {cell:g}; at most "
                f"{MAX_GOAL_TOLERANCE_CELLS} cells ({MAX_GOAL_TOLERANCE_CELLS * cell:g}) here"
            )


def resolve_cell_size(world: World, params: PGPPParams) -> float:
    """The grid's cell size in world units: ``params.cell_size`` with its names resolved."""
    if params.cell_size == "auto":
        return auto_cell_size(world)
    if params.cell_size == "unit":
        return 1.0
    return float(params.cell_size)


@dataclasses.dataclass(frozen=True)
class _Setup:
    """What a plan derives from its world and parameters alone, shared by their plans.

    Made by the first plan of a world with these parameters and kept in ``world.derived``
    (making it on every plan cost about 0.1 ms of a small world's 1.3 ms). The plans and the
    kernel only read its arrays.
    """

    cell_size: float
    raster: Raster
    budget: int
    start: np.ndarray
    goal: np.ndarray
    origin: np.ndarray
    # Where the seed germinates (None: nowhere) and the first window around it and the goal.
    seed_cell: tuple[int, int] | None
    box: tuple[int, int, int, int]
    reach_cells: np.ndarray
    # Whether the seed's cell reaches the light already.
    seed_reaches: bool
    gravity: np.ndarray
    fparams: np.ndarray
    iparams: np.ndarray
    # The plant's first window (window0, occupied), copied by each plan's plant.
    window: tuple[np.ndarray, np.ndarray] | None
    # Copied by each plan: the copy's light inputs are its own plant's.
    light: LightKernel


def _make_setup(
    world: World, params: PGPPParams, segment_free: Callable[[Any, Any], bool]
) -> _Setup:
    """The :class:`_Setup` of ``world`` and ``params`` (``segment_free``: the exact test)."""
    p = params
    start = np.asarray(world.start, dtype=float)
    goal = np.asarray(world.goal, dtype=float)
    cell_size = resolve_cell_size(world, p)
    raster = raster_for(world, cell_size, p.raster_mode)
    tolerance = p.reach_tolerance(cell_size)
    reach = int(np.abs(disk_offsets(p.reference_radius)).max(initial=0))
    seed_cell = world.derived.get(
        "pgpp_seed_cell", lambda: _find_seed_cell(raster, start, segment_free),
        key=(cell_size, p.raster_mode),
    )  # fmt: skip
    reach_cells = world.derived.get(
        "pgpp_reach_cells", lambda: _find_reach_cells(raster, goal, tolerance, segment_free),
        key=(cell_size, tolerance),
    )  # fmt: skip
    box = (0, 0, 0, 0)
    window = None
    if seed_cell is not None:
        # Room for the first iterations' ranges and growths (a default growth moves at
        # most about 11 cells), so the kernel rarely asks for a bigger window.
        pad = reach + _FIRST_WINDOW_PAD
        goal_cell = raster.cell_of(goal)
        lo = np.minimum(seed_cell, goal_cell) - pad
        hi = np.maximum(seed_cell, goal_cell) + pad
        box = (*lo.tolist(), *hi.tolist())
        window = world.derived.get(
            "pgpp_window", lambda: _first_window(seed_cell, raster, box),
            key=(cell_size, p.raster_mode, box),
        )  # fmt: skip
    gravity = gravity_vector(start, goal, p.gravity_length, cell_size, p.reference_radius)
    fparams = fparams_for(p, world, cell_size, gravity, tolerance)
    iparams = np.array(
        [
            p.branch_age_threshold, p.branch_top_sectors, p.raster_mode != "conservative",
            p.stuck_rule == "slide", reach, *raster.shape, p.exhausted_rule == "resprout",
            p.path_output in ("growth_points", "taut"), p.shortcut and p.path_output != "taut",
        ],
        dtype=np.int64,
    )  # fmt: skip
    return _Setup(
        cell_size, raster, p.iteration_budget(raster.shape), start, goal,
        np.asarray(world.bounds[:2], dtype=float), seed_cell, box, reach_cells,
        seed_cell is not None and bool((reach_cells == seed_cell).all(axis=1).any()), gravity,
        fparams, iparams, window, LightKernel(world, raster, p, fparams),
    )  # fmt: skip


def _first_window(
    seed_cell: tuple[int, int], raster: Raster, box: tuple[int, int, int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """A new plant's first window (window0, occupied) over ``box``.

    Kept on the world under the grid and the box alone (not all the parameters): on a large
    grid it is as large as the grid.
    """
    plant = Plant(seed_cell, raster, box)
    return plant.window0, plant.occupied


def _find_seed_cell(
    raster: Raster, start: np.ndarray, segment_free: Callable[[Any, Any], bool]
) -> tuple[int, int] | None:
    """Where the seed germinates: the nearest free cell whose centre the start sees.

    Normally the start's own cell. A start off the cell centres, near an obstacle or near
    the edge of the grid, may have its nearest cell blocked, off the grid, or behind an
    obstacle; the 5 x 5 cells around it are tried, nearest first.
    """
    base = raster.cell_of(start[None])[0]
    di, dj = np.meshgrid(np.arange(-2, 3), np.arange(-2, 3), indexing="ij")
    cells = base + np.column_stack([di.ravel(), dj.ravel()])
    centres = raster.cell_centers(cells)
    blocked = raster.blocked(cells)
    for k in np.argsort(np.hypot(*(centres - start).T), kind="stable"):
        if not blocked[k] and segment_free(start, centres[k]):
            return int(cells[k, 0]), int(cells[k, 1])
    return None


def _find_reach_cells(
    raster: Raster, goal: np.ndarray, tolerance: float, segment_free: Callable[[Any, Any], bool]
) -> np.ndarray:
    """Cells whose centre reaches the light: within the tolerance, free segment, (r, 2)."""
    k = math.ceil(tolerance / raster.cell_size) + 1
    base = raster.cell_of(goal)
    di, dj = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
    cells = base + np.column_stack([di.ravel(), dj.ravel()])
    keep = [
        c
        for c, centre in zip(cells, raster.cell_centers(cells), strict=True)
        if math.dist(centre, goal) <= tolerance and segment_free(centre, goal)
    ]
    return np.array(keep, dtype=np.int64).reshape(-1, 2)


# PGPPParams' fields, in order, for the copy of their values each result holds.
_PARAM_NAMES = tuple(f.name for f in dataclasses.fields(PGPPParams))
_param_values = operator.attrgetter(*_PARAM_NAMES)


class _Growth:
    """One plan's state: the plant, the light and the counters.

    Steps 2 and 5 run in the compiled kernels (:mod:`pgpp_geo.pgpp.kernel`) for all live
    buds at once; the generator is drawn from here, in the order the paper's steps use
    it, so a seed gives the same plan whichever light model is used.
    """

    def __init__(
        self,
        world: World,
        params: PGPPParams,
        rng: np.random.Generator,
        recorder: Recorder | None,
    ) -> None:
        self.world = world
        self.params = params
        self.rng = rng
        self.recorder = recorder
        # The plain-Python exact segment test: fcl's verdicts at a fifth of its cost a query.
        # Looked up on every plan: the benchmark guard counts its calls by replacing it.
        self.segment_free = bucket_checks_for(world).segment_free
        setup = world.derived.get(
            "pgpp_setup", lambda: _make_setup(world, params, self.segment_free), key=params
        )
        self.setup = setup
        self.goal, self.start, self.origin = setup.goal, setup.start, setup.origin
        self.cell_size, self.raster = setup.cell_size, setup.raster
        self.budget = setup.budget
        self.plant: Plant | None = None  # until the seed germinates
        self.iterations = 0
        self.branches = 0
        # The reference light model (per bud, numpy and shapely) for the polygon and grid
        # shadows, and for drawing shadow outlines in a recording.
        self.light: LightModel | None = None
        if params.shadow_model != "exact" or recorder is not None:
            self.light = LightModel(world, self.raster, params)
        self.recording: IterationRecorder | None = None
        # Step 6's path when the kernel found it (else _path_to reads it back in Python).
        self.kernel_path: np.ndarray | None = None

    # -- step 1 --------------------------------------------------------------------------

    def run(self) -> Outcome:
        """Steps 1-6 on a world whose start and goal are free (lifecycle.run_plan checks)."""
        path = None
        status = None
        setup = self.setup
        if setup.seed_cell is None:
            status = PlanStatus.NO_LIVE_BUDS  # no free cell in sight of the start: no seed
        else:
            self.plant = Plant(setup.seed_cell, self.raster, setup.box, window=setup.window)
            if self.recorder is not None:
                self.recording = IterationRecorder(
                    self.recorder, self.raster, self.lit, self.params, setup.gravity
                )
            status, reached = self._grow()
            if reached is not None:
                path = self._path_to(reached)  # step 6
        plant = self.plant
        return Outcome(
            path,
            status or PlanStatus.NO_LIVE_BUDS,
            self.iterations,
            {
                "cell_divisions": plant.divisions if plant is not None else 0,
                "buds": plant.n_buds if plant is not None else 0,
                "branches": self.branches,
                "extra": {
                    "plant_cells": len(plant) if plant is not None else 0,
                    "cell_size": self.cell_size,
                    "iteration_budget": self.budget,
                    "preset": self.params.preset_name,
                    # Flat fields: asdict's deep copy of each cost 0.25 ms a plan.
                    "params": dict(zip(_PARAM_NAMES, _param_values(self.params), strict=True)),
                },
                "explored": self._branches() if plant is not None else (),
            },
        )

    @property
    def grown(self) -> Plant:
        """The plant, for the steps after the seed has germinated."""
        assert self.plant is not None, "the seed has not germinated"
        return self.plant

    @property
    def lit(self) -> LightModel:
        """The reference light model, made for the polygon and grid shadows and recordings."""
        assert self.light is not None, "no reference light model for exact shadows"
        return self.light

    def _branches(self) -> BranchLines:
        """Each bud's cells from its germination cell, as world polylines, made when read."""
        plant = self.grown
        return BranchLines(
            plant.cells.copy(), plant.grower.copy(), plant.bud_origin.copy(), self.origin,
            self.cell_size,
        )  # fmt: skip

    def _grow(self) -> tuple[PlanStatus | None, int | None]:
        setup = self.setup
        if setup.seed_reaches:
            return None, 0
        plant, p = self.grown, self.params
        fparams, iparams = setup.fparams, setup.iparams
        # A copy: its window's light inputs are this plan's own.
        light = copy.copy(setup.light)
        scratch = _scratch(64)
        need = np.zeros(kernel.NEED_COUNT, dtype=np.int64)
        path = np.empty((0, 2))
        # One iteration per call when each is recorded or lit by the reference model.
        stepwise = self.recorder is not None or p.shadow_model != "exact"
        given = None
        while True:
            left = self.budget - int(plant.counts[kernel.C_ITERATIONS])
            if left <= 0:
                live = plant.bud_alive.any()
                return (PlanStatus.ITERATION_LIMIT if live else PlanStatus.NO_LIVE_BUDS), None
            if p.shadow_model != "exact" and given is None:
                given = self._reference_light()
            if given is not None:
                n = len(given[0])
                scratch[3][:n], scratch[4][:n], scratch[5][:n] = given
            if len(path) < plant.capacity + 2:  # room for step 6's path in the kernel
                path = np.empty((plant.capacity + 2, 2))
            code, row = kernel.grow(
                plant.kernel_state(setup.reach_cells), light.light_inputs(plant), fparams,
                iparams, self.rng, 1 if stepwise else left, given is not None, scratch, need,
                path,
            )  # fmt: skip
            self.iterations = int(plant.counts[kernel.C_ITERATIONS])
            self.branches = int(plant.counts[kernel.C_BRANCHES])
            if code == kernel.ROOM:
                plant.ensure_window(*need[:4].tolist())
                plant.reserve(int(need[4]), int(need[5]))
                if need[6] > len(scratch[1]):
                    scratch = _scratch(max(int(need[6]), 2 * len(scratch[1])))
                continue
            given = None
            if self.recording is not None and code != kernel.NO_LIVE_BUDS:
                self.recording.iteration(
                    plant, scratch, row if code == kernel.REACHED_LIGHT else -1
                )
            if code == kernel.REACHED_LIGHT:
                if need[kernel.NEED_PATH] >= 0:
                    self.kernel_path = path[: need[kernel.NEED_PATH]].copy()
                return None, row
            if code == kernel.NO_LIVE_BUDS:
                return PlanStatus.NO_LIVE_BUDS, None

    def _reference_light(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Step 2 by the per-bud reference model (polygon or grid shadows) for the live buds.

        Returns sums (n, 12), alpha (n,) and best (n,) (the order of the kernel's scratch),
        ties already broken by the generator.
        """
        plant = self.grown
        keys = np.sort(cell_keys(plant.cells))
        cells = plant.bud_cell[plant.live_buds()]
        fields = [self.lit.field(c, keys, self.rng) for c in cells]
        return (
            np.array([f.sums for f in fields]).reshape(-1, 12),
            np.array([f.alpha for f in fields]),
            np.array([f.best for f in fields], dtype=np.int64),
        )

    # -- step 6 --------------------------------------------------------------------------

    def _path_to(self, row: int) -> np.ndarray:
        if self.kernel_path is not None:
            # The kernel's step 6 (kernel._finish_path): these same steps, compiled.
            path = self.kernel_path
            return taut_path(self.world, path) if self.params.path_output == "taut" else path
        plant = self.grown
        lineage = plant.lineage(row)
        points = self.raster.cell_centers(plant.cells[lineage])
        if self.params.path_output in ("growth_points", "taut"):
            points = self._chords(points, plant.knot[lineage].copy())
        if not np.array_equal(points[0], self.start):
            points = np.vstack([self.start, points])
        if not np.array_equal(points[-1], self.goal):
            points = np.vstack([points, self.goal])
        if self.params.path_output == "taut":
            points = taut_path(self.world, points)
        elif self.params.shortcut:
            points = shortcut_path(self.world, points)
        return points

    def _chords(self, points: np.ndarray, knots: np.ndarray) -> np.ndarray:
        """Straight segments between growth points, where the exact check finds them free.

        A piece whose chord is not free (a bud slid round an obstacle, Fig. 5b) keeps
        its cells.
        """
        knots[-1] = True
        index = np.flatnonzero(knots)
        out = [points[0]]
        for a, b in itertools.pairwise(index):
            if self.segment_free(points[a], points[b]):
                out.append(points[b])
            else:
                out.extend(points[a + 1 : b + 1])
        return np.array(out)


def _scratch(capacity: int) -> tuple:
    """Work and output arrays of :func:`pgpp_geo.pgpp.kernel.grow` for ``capacity`` buds."""
    ints = [np.zeros(capacity, dtype=np.int64) for _ in range(3)]
    return (
        *ints,
        np.zeros((capacity, 12)),  # sums
        np.zeros(capacity),  # alpha
        np.zeros(capacity, dtype=np.int64),  # best
        np.zeros(capacity, dtype=np.int64),  # sector
        np.zeros(capacity),  # auxin
        np.zeros(capacity),  # rate
        np.zeros((capacity, 2)),  # vectors
        np.zeros(capacity, dtype=np.int64),  # outcome
        np.zeros(capacity, dtype=np.int64),  # new cells
        np.zeros((capacity, 2), dtype=np.int64),  # cell each grew from
        np.zeros((capacity, 2)),  # G_Last before the growth
    )
