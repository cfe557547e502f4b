"""Plan status and result, shared by every planner."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    from pgpp_geo.geometry.collision import PathValidation
    from pgpp_geo.geometry.world import World

__all__ = [
    "PlanResult",
    "PlanStatus",
    "endpoint_status",
    "path_length",
    "seeded_rng",
    "validated_result",
]


class PlanStatus(enum.Enum):
    """How a plan ended (OMPL's ``PlannerStatus`` in spirit)."""

    SOLVED = "solved"  # a path that passed the exact fcl check
    INVALID_PATH = "invalid_path"  # the planner's path fails the exact check (DE, ABC may)
    NO_LIVE_BUDS = "no_live_buds"  # every bud died (e.g. the goal is walled in)
    ITERATION_LIMIT = "iteration_limit"  # the iteration budget ran out first
    INVALID_START = "invalid_start"  # start outside the bounds or inside an obstacle
    INVALID_GOAL = "invalid_goal"  # goal outside the bounds or inside an obstacle
    # The planner's complete search found none at its own resolution: A* on its lattice or
    # raster (a finer cell_size may find one), the optimum around obstacles grown by its
    # margin. Not a proof that no path exists in the exact world (extra["reason"] says which).
    NO_PATH = "no_path"


def endpoint_status(world: World) -> PlanStatus | None:
    """``INVALID_START`` / ``INVALID_GOAL`` when that point is not free, None when both are.

    Not free: outside the bounds or inside an obstacle (exact test). Every planner checks this
    first.
    """
    # World.point_free: points_free's answers without its arrays (4 % of a paper-map plan).
    if not world.point_free(world.start):
        return PlanStatus.INVALID_START
    if not world.point_free(world.goal):
        return PlanStatus.INVALID_GOAL
    return None


def seeded_rng(seed: int | None) -> np.random.Generator:
    """The plan's only source of randomness, from ``seed``.

    A seed that is not an int >= 0 (or None) is a ParameterError.
    """
    from pgpp_geo.errors import ParameterError

    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0
    ):
        raise ParameterError(f"seed: must be an int >= 0 or None, got {seed!r}")
    return np.random.default_rng(seed)


def path_length(path: np.ndarray) -> float:
    """Euclidean length of a polyline ``path`` (n, 2) float; 0 for fewer than two points."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0


@dataclass(frozen=True)
class PlanResult:
    """What any planner returns.

    Attributes
    ----------
    planner : str
        Registry name of the planner (``pgpp``, ``astar``, ...).
    status : PlanStatus
    path : (n, 2) float
        World coordinates from exactly the start to exactly the goal; empty (0, 2)
        when there is none.
    iterations : int
        PGPP iterations, A* expansions, DE/ABC generations.
    time_s : float
        Wall time of the planning itself (validation excluded).
    validation : PathValidation or None
        The fcl verdict on ``path`` against the exact shapes; None without a path.
    seed : int or None
    cell_divisions, buds, branches : int
        PGPP growth counts (0 for other planners).
    extra : dict
        Planner-specific figures, JSON-serialisable.
    explored : sequence of (k, 2) float
        Polylines of what the planner grew or searched, for pictures; not part of
        :meth:`to_dict`. PGPP's (the plant's branches) are made when first read
        (:class:`~pgpp_geo.pgpp.plant.BranchLines`).
    provenance : dict
        What produced the plan (world file hash, planner, every setting, seed, package
        version: :func:`pgpp_geo.experiments.provenance.provenance`), set by whoever ran the planner
        (``pgpp plan``, the runner of bench and sweep); empty when planned directly.
    """

    planner: str
    status: PlanStatus
    path: np.ndarray
    iterations: int
    time_s: float
    validation: PathValidation | None = None
    seed: int | None = None
    cell_divisions: int = 0
    buds: int = 0
    branches: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    explored: Sequence[np.ndarray] = ()
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def solved(self) -> bool:
        """True when the status is ``SOLVED`` (a path that passed the exact check)."""
        return self.status is PlanStatus.SOLVED

    @property
    def valid(self) -> bool:
        """True when there is a path and it passed the exact check."""
        return self.validation is not None and self.validation.valid

    @property
    def length(self) -> float:
        """Length of ``path`` in world units; nan when there is none."""
        return path_length(self.path) if len(self.path) else float("nan")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (``status``, ``path``, ``length``, ``valid`` ...)."""
        length = self.length
        return {
            "planner": self.planner,
            "status": self.status.value,
            "valid": self.valid,
            "path": np.asarray(self.path, dtype=float).tolist(),
            "length": None if np.isnan(length) else length,
            "iterations": self.iterations,
            "time_s": self.time_s,
            "seed": self.seed,
            "cell_divisions": self.cell_divisions,
            "buds": self.buds,
            "branches": self.branches,
            "validation": None if self.validation is None else self.validation.to_dict(),
            "extra": self.extra,
            "provenance": self.provenance,
        }


def validated_result(
    world: World,
    planner: str,
    path: np.ndarray | None,
    *,
    failure: PlanStatus,
    iterations: int,
    time_s: float,
    seed: int | None = None,
    **counts: Any,
) -> PlanResult:
    """Build a result whose status follows the exact fcl check of ``path``.

    Parameters
    ----------
    world : World
    planner : str
    path : (n, 2) float or None
        The planner's path, or None when it found none.
    failure : PlanStatus
        The status to report when ``path`` is None.
    iterations : int
    time_s : float
    seed : int, optional
    **counts
        ``cell_divisions``, ``buds``, ``branches``, ``extra``.

    Returns
    -------
    PlanResult
        ``SOLVED`` only if the path runs from exactly the start to exactly the goal and
        passes :func:`pgpp_geo.geometry.collision.validate_path`; ``INVALID_PATH`` (path kept, for
        inspection) if it does not (``extra["invalid_reason"]`` says so when the ends are
        wrong).
    """
    from pgpp_geo.geometry.collision import validate_path

    if path is None or len(path) == 0:
        return PlanResult(
            planner, failure, np.empty((0, 2)), iterations, time_s, None, seed, **counts
        )
    path = np.asarray(path, dtype=float).reshape(-1, 2)
    validation = validate_path(world, path)
    status = PlanStatus.SOLVED if validation.valid else PlanStatus.INVALID_PATH
    ends = (tuple(path[0].tolist()), tuple(path[-1].tolist()))
    if ends != (world.start, world.goal):
        # A valid path that does not join the start to the goal is not a solution.
        status = PlanStatus.INVALID_PATH
        extra = dict(counts.get("extra") or {})
        extra["invalid_reason"] = (
            f"the path begins at {list(ends[0])}, not at the start {list(world.start)}"
            if ends[0] != world.start
            else f"the path ends at {list(ends[1])}, not at the goal {list(world.goal)}"
        )
        counts = {**counts, "extra": extra}
    return PlanResult(planner, status, path, iterations, time_s, validation, seed, **counts)
