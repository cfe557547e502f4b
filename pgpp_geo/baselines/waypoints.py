"""The waypoint encoding and objective that the paper's DE and ABC share (Section 4).

The frame has the start at its origin and the start -> goal segment as its X axis. ``N``
waypoints (the paper: 24) sit at the X coordinates that divide the segment into ``N + 1``
equal parts; a decision vector holds their Y offsets. Each offset lies within
``+-max_offset`` (the paper prints no range; the default is 0.3 times the start-goal
distance, see :data:`DEFAULT_OFFSET_FRACTION`) and, further, keeps its waypoint inside the
world bounds; the bounds are convex, so the whole polyline then stays inside them too.

Objective: ``length + threat_weight * threat``. The threat integrates the penetration depth
along the path: each segment is sampled at ``samples_per_segment`` midpoints, and each sample
adds its depth inside every obstacle (circle: ``r - distance to centre``; rectangle and
polygon: the distance to its nearest edge, from inside), times the segment length it stands
for. A path that only grazes an obstacle therefore costs little threat, which is how the
paper explains DE's and ABC's invalid paths ("tangent to or slightly intersected with the
obstacles contribute little to the integral objective function").

The encoding and the objective are vectorised over a population: ``y`` may be ``(N,)`` or
``(P, N)``.

:func:`plan_waypoints` is the frame both planners search in (the problem, the plan's
generator, the trivial plan when start and goal coincide), :meth:`WaypointProblem.outcome`
the result of their best vector.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pgpp_geo.baselines.common import trivial_outcome
from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.exact import in_polygon
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle
from pgpp_geo.geometry.world import BoxGrid, World, box_slack
from pgpp_geo.limits import (
    MAX_SPAN,
    MIN_FEATURE,
    check_int,
    check_nonnegative,
    check_positive,
    world_size,
)
from pgpp_geo.planning.lifecycle import Outcome, run_plan
from pgpp_geo.planning.recorder import Recorder
from pgpp_geo.planning.result import PlanResult, PlanStatus, seeded_rng

__all__ = [
    "DEFAULT_OFFSET_FRACTION",
    "DEFAULT_SAMPLES_PER_SEGMENT",
    "DEFAULT_THREAT_WEIGHT",
    "DEFAULT_WAYPOINTS",
    "MAX_BATCH_SAMPLES",
    "WaypointProblem",
    "check_batch",
    "decode",
    "plan_waypoints",
]

# The paper's dimension: "The dimension N needing to be optimized is 24."
DEFAULT_WAYPOINTS = 24
# Weight of the threat integral against the length (the paper tunes it per map and prints
# none). With it, crossing a radius-15 circle through its centre costs 10 * 15^2 = 2250,
# while a graze 0.1 deep over a 3-long chord costs about 2: grazes survive, as in the paper.
DEFAULT_THREAT_WEIGHT = 10.0
# Default offset range, as a fraction of the start-goal distance (about +-35 on the paper's
# maps, enough to pass round their largest obstacles). With 20 individuals in 24 dimensions,
# wider ranges (half the world diagonal, about +-79) leave DE and ABC with zigzag paths of
# 1.3-1.6 times the optimum after 1000 generations; 0.15-0.3 gives 1.0-1.1 times.
DEFAULT_OFFSET_FRACTION = 0.3
# Samples per segment for the threat integral (segments are about 5 long on the paper's maps,
# so samples are about 0.5 apart).
DEFAULT_SAMPLES_PER_SEGMENT = 10
# From this many obstacles on, each sample's depth is summed over the obstacles whose boxes
# hold it (a BoxGrid) instead of over all: the cost of a generation no longer grows with the
# obstacles (2,000 obstacles: 640 ms a DE generation over all of them). Below it the dense
# sum is cheaper, and the paper's maps keep their exact arithmetic.
INDEX_MIN_OBSTACLES = 64
# Most threat samples in one batch of candidates (candidates x (n_waypoints + 1) segments x
# samples_per_segment): 52 times the defaults' 5,000; the dense depth sum holds a few arrays
# of that many samples times up to 63 obstacles (132 MB each at the limit).
MAX_BATCH_SAMPLES = 2**18


class WaypointProblem:
    """The Y-offset encoding of a world, with its bounds and objective.

    Parameters
    ----------
    world : World
        Start and goal must differ.
    n_waypoints : int
        Waypoints between the start and the goal, >= 1 (the paper: 24).
    threat_weight : float
        Weight of the threat integral in the objective, >= 0.
    samples_per_segment : int
        Midpoint samples per path segment for the threat integral, >= 1.
    max_offset : float, optional
        Largest |Y offset|, > 0; default ``DEFAULT_OFFSET_FRACTION`` times the start-goal
        distance.

    Attributes
    ----------
    origin : (2,) float
        The start.
    axis_x, axis_y : (2,) float
        Unit vectors of the frame: towards the goal, and 90 degrees counter-clockwise.
    xs : (N,) float
        Waypoint X coordinates in the frame.
    bounds : (N, 2) float
        Lower and upper Y offset of each waypoint.
    """

    def __init__(
        self,
        world: World,
        n_waypoints: int = DEFAULT_WAYPOINTS,
        threat_weight: float = DEFAULT_THREAT_WEIGHT,
        samples_per_segment: int = DEFAULT_SAMPLES_PER_SEGMENT,
        max_offset: float | None = None,
    ) -> None:
        check_int("n_waypoints", n_waypoints, 1)
        check_int("samples_per_segment", samples_per_segment, 1)
        threat_weight = check_nonnegative("threat_weight", threat_weight)
        start = np.asarray(world.start, dtype=float)
        goal = np.asarray(world.goal, dtype=float)
        span = float(np.hypot(*(goal - start)))
        if span == 0:
            raise ParameterError(
                f"world: start and goal coincide at {world.start}; nothing to encode"
            )
        self.world = world
        self.n_waypoints = int(n_waypoints)
        self.threat_weight = float(threat_weight)
        self.samples_per_segment = int(samples_per_segment)
        self.origin = start
        self.axis_x = (goal - start) / span
        self.axis_y = np.array([-self.axis_x[1], self.axis_x[0]])
        self.span = span
        self.xs = span * np.arange(1, self.n_waypoints + 1) / (self.n_waypoints + 1)
        if max_offset is None:
            max_offset = DEFAULT_OFFSET_FRACTION * span
        self.max_offset = check_positive("max_offset", max_offset)
        # Within the world's scale: a subnormal range overflowed DE's normalisation, a huge
        # one the coordinates.
        size = world_size(world.bounds)
        if not MIN_FEATURE * size <= self.max_offset <= MAX_SPAN * size:
            raise ParameterError(
                f"max_offset: must be in [{MIN_FEATURE * size:.3g}, {MAX_SPAN * size:.3g}] "
                f"({MIN_FEATURE:g} to {MAX_SPAN:g} world sizes), got {self.max_offset:g}"
            )
        self.bounds = self._offset_bounds()
        self._prepare_obstacles()

    def _offset_bounds(self) -> np.ndarray:
        """(N, 2): the offsets keeping each waypoint in the world and within max_offset."""
        xmin, ymin, xmax, ymax = self.world.bounds
        base = self.origin + self.xs[:, None] * self.axis_x  # (N, 2) points at offset 0
        lo = np.full(self.n_waypoints, -self.max_offset)
        hi = np.full(self.n_waypoints, self.max_offset)
        # Slab clipping of the line base + t * axis_y against each pair of bound lines.
        for dim, (low, high) in enumerate(((xmin, xmax), (ymin, ymax))):
            a = self.axis_y[dim]
            if abs(a) < 1e-15:
                continue
            t1 = (low - base[:, dim]) / a
            t2 = (high - base[:, dim]) / a
            lo = np.maximum(lo, np.minimum(t1, t2))
            hi = np.minimum(hi, np.maximum(t1, t2))
        # The start -> goal segment lies in the bounds, so offset 0 is always feasible; only
        # rounding can push lo a hair above 0 on a boundary segment.
        return np.stack([np.minimum(lo, 0.0), np.maximum(hi, 0.0)], axis=1)

    def _prepare_obstacles(self) -> None:
        circles = [o for o in self.world.obstacles if isinstance(o, Circle)]
        rects = [o for o in self.world.obstacles if isinstance(o, Rectangle)]
        polygons = [o for o in self.world.obstacles if isinstance(o, Polygon)]
        self._polygons = [o.points for o in polygons]
        self._circle_centers = np.array([c.center for c in circles], dtype=float).reshape(-1, 2)
        self._circle_radii = np.array([c.radius for c in circles], dtype=float)
        self._rect_centers = np.array([r.center for r in rects], dtype=float).reshape(-1, 2)
        self._rect_axes = np.array([r.axes for r in rects], dtype=float).reshape(-1, 2, 2)
        self._rect_half = np.array([r.size for r in rects], dtype=float).reshape(-1, 2) / 2
        self._grids: tuple[BoxGrid, BoxGrid, BoxGrid] | None = None
        if len(self.world.obstacles) >= INDEX_MIN_OBSTACLES:
            b = self.world.bounds

            def grid(shapes: list) -> BoxGrid:
                boxes = np.array([o.bounds for o in shapes], dtype=float).reshape(-1, 4)
                # A sample inside a shape lies in its box; pad for the corners' rounding.
                pad = box_slack(*b, *boxes.ravel().tolist())
                return BoxGrid(boxes + np.array([-pad, -pad, pad, pad]), b)

            self._grids = (grid(circles), grid(rects), grid(polygons))

    def clip(self, y: np.ndarray) -> np.ndarray:
        """``y`` (N,) or (P, N) clipped into :attr:`bounds`."""
        return np.clip(y, self.bounds[:, 0], self.bounds[:, 1])

    def sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` decision vectors uniform in :attr:`bounds`, (count, N) float."""
        return rng.uniform(self.bounds[:, 0], self.bounds[:, 1], size=(count, self.n_waypoints))

    def decode(self, y: np.ndarray) -> np.ndarray:
        """Paths of decision vectors.

        Parameters
        ----------
        y : (N,) or (P, N) float
            Y offsets; values outside :attr:`bounds` are clipped first.

        Returns
        -------
        (N + 2, 2) or (P, N + 2, 2) float
            From exactly the start, through the waypoints, to exactly the goal.
        """
        y = np.asarray(y, dtype=float)
        if y.shape[-1:] != (self.n_waypoints,) or y.ndim > 2:
            raise ParameterError(
                f"y: must have shape ({self.n_waypoints},) or (P, {self.n_waypoints}), "
                f"got {y.shape}"
            )
        yc = self.clip(y)
        inner = (
            self.origin + self.xs[:, None] * self.axis_x + yc[..., :, None] * self.axis_y
        )  # (..., N, 2)
        # An offset at its bound puts the waypoint on the world boundary, up to rounding.
        xmin, ymin, xmax, ymax = self.world.bounds
        inner = np.clip(inner, (xmin, ymin), (xmax, ymax))
        lead = inner.shape[:-2]
        start = np.broadcast_to(np.asarray(self.world.start, dtype=float), (*lead, 1, 2))
        goal = np.broadcast_to(np.asarray(self.world.goal, dtype=float), (*lead, 1, 2))
        return np.concatenate([start, inner, goal], axis=-2)

    def evaluate(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Objective parts of decision vectors.

        Parameters
        ----------
        y : (N,) or (P, N) float

        Returns
        -------
        cost, length, threat : () or (P,) float
            ``cost = length + threat_weight * threat``.
        """
        paths = self.decode(y)
        single = paths.ndim == 2
        p = paths[None] if single else paths  # (P, N + 2, 2)
        seg = np.diff(p, axis=1)  # (P, N + 1, 2)
        seg_len = np.hypot(seg[..., 0], seg[..., 1])  # (P, N + 1)
        length = seg_len.sum(axis=1)
        k = self.samples_per_segment
        t = (np.arange(k) + 0.5) / k
        samples = p[:, :-1, None, :] + t[None, None, :, None] * seg[:, :, None, :]  # (P, S, k, 2)
        if self._grids is not None:
            depth = self._indexed_depth(samples)
        else:
            depth = self._dense_depth(samples)
        threat = (depth.sum(axis=2) * seg_len / k).sum(axis=1)
        # A weight near the float maximum makes a penetrating path's cost inf: the limit of
        # the weight (that path is worse than any free one), not an error to warn about.
        with np.errstate(over="ignore"):
            cost = length + self.threat_weight * threat
        if single:
            return cost[0], length[0], threat[0]
        return cost, length, threat

    def _indexed_depth(self, samples: np.ndarray) -> np.ndarray:
        """:meth:`_dense_depth` over each sample's candidate obstacles only.

        The same terms: an obstacle whose box does not hold a sample adds 0 to it.
        """
        assert self._grids is not None
        pts = samples.reshape(-1, 2)
        depth = np.zeros(len(pts))
        circle_grid, rect_grid, polygon_grid = self._grids
        if len(self._circle_radii):
            pt, ob = circle_grid.point_pairs(pts)
            d = np.hypot(pts[pt, 0] - self._circle_centers[ob, 0],
                         pts[pt, 1] - self._circle_centers[ob, 1])  # fmt: skip
            inside = np.maximum(self._circle_radii[ob] - d, 0.0)
            depth += np.bincount(pt, weights=inside, minlength=len(pts))
        if len(self._rect_half):
            pt, ob = rect_grid.point_pairs(pts)
            rx = pts[pt, 0] - self._rect_centers[ob, 0]
            ry = pts[pt, 1] - self._rect_centers[ob, 1]
            ax = self._rect_axes[ob]
            in_x = self._rect_half[ob, 0] - np.abs(rx * ax[:, 0, 0] + ry * ax[:, 0, 1])
            in_y = self._rect_half[ob, 1] - np.abs(rx * ax[:, 1, 0] + ry * ax[:, 1, 1])
            inside = np.maximum(np.minimum(in_x, in_y), 0.0)
            depth += np.bincount(pt, weights=inside, minlength=len(pts))
        if self._polygons:
            pt, ob = polygon_grid.point_pairs(pts)
            order = np.argsort(ob, kind="stable")
            keys, first = np.unique(ob[order], return_index=True)
            for k, chunk in zip(keys.tolist(), np.split(pt[order], first[1:]), strict=True):
                depth[chunk] += _polygon_depth(pts[chunk], self._polygons[k])
        return depth.reshape(samples.shape[:3])

    def _dense_depth(self, samples: np.ndarray) -> np.ndarray:
        """Summed penetration depth of every sample (P, S, k, 2) in every obstacle."""
        sx, sy = samples[..., 0, None], samples[..., 1, None]  # (P, S, k, 1) each
        depth = np.zeros(samples.shape[:3])
        if len(self._circle_radii):
            d = np.hypot(sx - self._circle_centers[:, 0], sy - self._circle_centers[:, 1])
            depth += np.maximum(self._circle_radii - d, 0.0).sum(axis=-1)
        if len(self._rect_half):
            rx, ry = sx - self._rect_centers[:, 0], sy - self._rect_centers[:, 1]
            ax = self._rect_axes
            # Depth inside a rectangle: distance to its nearest edge (negative outside).
            in_x = self._rect_half[:, 0] - np.abs(rx * ax[:, 0, 0] + ry * ax[:, 0, 1])
            in_y = self._rect_half[:, 1] - np.abs(rx * ax[:, 1, 0] + ry * ax[:, 1, 1])
            depth += np.maximum(np.minimum(in_x, in_y), 0.0).sum(axis=-1)
        if self._polygons:
            pts = samples.reshape(-1, 2)
            flat = depth.reshape(-1)
            for ring in self._polygons:
                flat += _polygon_depth(pts, ring)
        return depth

    def cost(self, y: np.ndarray) -> np.ndarray:
        """``length + threat_weight * threat`` of ``y`` (N,) or (P, N): () or (P,) float."""
        return self.evaluate(y)[0]

    def outcome(
        self, y: np.ndarray, iterations: int, cost: float | None = None, **extra: object
    ) -> Outcome:
        """The search's best vector ``y`` (N,) as its outcome.

        Parameters
        ----------
        y : (N,) float
        iterations : int
            Generations.
        cost : float, optional
            The cost the search has for ``y``; default :meth:`evaluate`'s.
        **extra
            The search's own entries of ``PlanResult.extra``.

        Returns
        -------
        Outcome
            The path of ``y`` (INVALID_PATH unless the exact check passes); ``extra``:
            ``cost``, ``threat``, ``threat_weight``, then ``extra``.
        """
        evaluated, _, threat = self.evaluate(y)
        summary = {
            "cost": float(evaluated if cost is None else cost),
            "threat": float(threat),
            "threat_weight": self.threat_weight,
            **extra,
        }
        return Outcome(self.decode(y), PlanStatus.INVALID_PATH, iterations, {"extra": summary})


def _polygon_depth(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Depth of ``points`` (m, 2) in the polygon of vertices ``ring`` (v, 2): (m,) float.

    The distance to the nearest edge for a point inside the closed polygon
    (:func:`~pgpp_geo.geometry.exact.in_polygon`), 0 outside.
    """
    depth = np.zeros(len(points))
    x, y = points[:, 0], points[:, 1]
    (x0, y0), (x1, y1) = ring.min(axis=0), ring.max(axis=0)
    boxed = np.flatnonzero((x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1))  # in_polygon's cost
    inside = boxed[in_polygon(x[boxed], y[boxed], ring)]
    if not len(inside):
        return depth
    q = points[inside, None, :]  # (k, 1, 2) against every edge ring[j] + t e[j]
    e = np.roll(ring, -1, axis=0) - ring
    t = np.clip(((q - ring) * e).sum(axis=-1) / (e * e).sum(axis=-1), 0.0, 1.0)
    gap = q - (ring + t[..., None] * e)
    depth[inside] = np.hypot(gap[..., 0], gap[..., 1]).min(axis=1)
    return depth


def check_batch(name: str, size: int, n_waypoints: object, samples_per_segment: object) -> None:
    """Raise a ParameterError for a batch of more than :data:`MAX_BATCH_SAMPLES` threat samples.

    The batch is ``size`` candidates (the option ``name``); the two counts (``n_waypoints``,
    ``samples_per_segment``) are checked too.
    """
    segments = check_int("n_waypoints", n_waypoints, 1) + 1
    per_segment = check_int("samples_per_segment", samples_per_segment, 1)
    samples = size * segments * per_segment
    if samples > MAX_BATCH_SAMPLES:
        raise ParameterError(
            f"{name}, n_waypoints, samples_per_segment: {size} candidates x {segments} "
            f"segments x {per_segment} samples is {samples:,} threat samples a batch, more "
            f"than {MAX_BATCH_SAMPLES:,}"
        )


def plan_waypoints(
    world: World,
    name: str,
    search: Callable[[WaypointProblem, np.random.Generator, Recorder | None], Outcome],
    *,
    seed: int | None,
    recorder: Recorder | None,
    n_waypoints: int,
    threat_weight: float,
    samples_per_segment: int,
    max_offset: float | None,
) -> PlanResult:
    """Run a search over waypoint offsets inside :func:`pgpp_geo.planning.lifecycle.run_plan`.

    With the start on the goal the plan is the two-point path, without a search (there is
    no frame to encode); otherwise ``search(problem, rng, recorder)`` gets the world's
    :class:`WaypointProblem` and the plan's generator (``seeded_rng(seed)``).

    Parameters
    ----------
    world : World
    name : str
        The planner's registry name.
    search : callable (WaypointProblem, Generator, recorder or None) -> Outcome
    seed : int or None
    recorder : Recorder, optional
    n_waypoints, threat_weight, samples_per_segment, max_offset
        See :class:`WaypointProblem`.

    Returns
    -------
    PlanResult
    """

    def frame(active: Recorder | None) -> Outcome:
        trivial = trivial_outcome(world)
        if trivial is not None:
            return trivial
        problem = WaypointProblem(
            world, n_waypoints, threat_weight, samples_per_segment, max_offset
        )
        return search(problem, seeded_rng(seed), active)

    return run_plan(world, name, frame, seed=seed, recorder=recorder)


def decode(world: World, y: np.ndarray) -> np.ndarray:
    """Path of the Y offsets ``y`` (N,) or (P, N) in ``world``'s start -> goal frame.

    Returns
    -------
    (N + 2, 2) or (P, N + 2, 2) float

    Examples
    --------
    >>> w = World((0, 0, 10, 10), (1, 1), (9, 1))
    >>> decode(w, np.array([0.0, 2.0, 0.0])).tolist()
    [[1.0, 1.0], [3.0, 1.0], [5.0, 3.0], [7.0, 1.0], [9.0, 1.0]]
    """
    y = np.asarray(y, dtype=float)
    return WaypointProblem(world, n_waypoints=y.shape[-1]).decode(y)
