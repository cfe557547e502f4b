"""Step 2, light intensity (paper Sect. 3.1): polar frame, Eq. 6, shadows, Eqs. 9-10 sectors."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from pgpp_geo.geometry.exact import box_slack, circle_entries, polygon_span_at, rectangle_entries
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.pgpp.params import BOUNDARY_EPS, SECTOR_WIDTH, SECTORS, TIE_EPS

if TYPE_CHECKING:
    from pgpp_geo.geometry.raster import Raster
    from pgpp_geo.geometry.shapes import Obstacle
    from pgpp_geo.geometry.world import World
    from pgpp_geo.pgpp.params import PGPPParams

__all__ = [
    "LightField",
    "LightModel",
    "best_sector",
    "cell_keys",
    "disk_offsets",
    "grid_shadow_cells",
    "in_sorted",
    "initial_intensity",
    "is_convex",
    "offset_angles",
    "polar_axis_angle",
    "reference_half_disk",
    "sector_area",
    "sector_mid_angles",
    "sector_sums",
    "segments_meet",
    "shadow_polygon",
    "shadow_segments",
    "to_polar",
    "wrap_angle",
]


def polar_axis_angle(bud: np.ndarray, target: np.ndarray) -> float:
    """Eq. 3: the angle alpha of the polar axis from the bud to the target.

    ``atan2`` gives Eq. 3's two branches and also the case x_T = x_b it leaves out.
    """
    return math.atan2(float(target[1] - bud[1]), float(target[0] - bud[0]))


def to_polar(points: np.ndarray, bud: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. 1, 2 and 4: points in the bud's polar frame.

    Parameters
    ----------
    points : (n, 2) float
    bud : (2,) float
    alpha : float
        Polar axis angle (Eq. 3).

    Returns
    -------
    rho : (n,) float
    theta : (n,) float
        In (-pi, pi], zero along the axis towards the target.
    """
    d = np.asarray(points, dtype=float).reshape(-1, 2) - bud
    rho = np.hypot(d[:, 0], d[:, 1])
    return rho, wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - alpha)


def initial_intensity(
    points: np.ndarray, bud: np.ndarray, target: np.ndarray, coefficient: float
) -> np.ndarray:
    """Eq. 6: Li = K_L1 |T - B|^2 / |P - T|^2 for points ``points`` (n, 2); returns (n,).

    A point on the target itself gets +inf (it is the light).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    bud_d2 = float(np.sum((target - bud) ** 2))
    d2 = np.sum((p - target) ** 2, axis=1)
    with np.errstate(divide="ignore"):
        return coefficient * bud_d2 / d2


def sector_sums(theta: np.ndarray, light: np.ndarray) -> np.ndarray:
    """Eqs. 9-10: sum of ``light`` (n,) over the twelve sectors by polar angle ``theta`` (n,).

    Sector i (1-based in the paper) spans theta in [pi/2 - i*pi/12, pi/2 - (i-1)*pi/12];
    index 0 here is the paper's sector 1, on the left of the axis. Eq. 9 closes both
    ends of every sector, so a cell exactly on a shared boundary would count twice: it
    counts half in each instead.

    Returns
    -------
    (12,) float
    """
    u = (math.pi / 2 - np.asarray(theta, dtype=float)) / SECTOR_WIDTH
    edge = np.rint(u)
    on_boundary = (np.abs(u - edge) < BOUNDARY_EPS) & (edge > 0) & (edge < SECTORS)
    index = np.clip(np.where(on_boundary, edge, np.floor(u)).astype(int), 0, SECTORS - 1)
    weight = np.where(on_boundary, 0.5, 1.0) * light
    sums = np.bincount(index, weights=weight, minlength=SECTORS)
    below = np.clip(index - 1, 0, SECTORS - 1)
    sums += np.bincount(below[on_boundary], weights=weight[on_boundary], minlength=SECTORS)
    return sums


def sector_mid_angles() -> np.ndarray:
    """Polar angle of each sector's symmetry axis, (12,) float (paper's sector 1 first)."""
    return math.pi / 2 - (np.arange(SECTORS) + 0.5) * SECTOR_WIDTH


def reference_half_disk(
    bud: np.ndarray, alpha: float, radius: float, arc_points: int = 64
) -> Polygon:
    """The reference range (Eq. 5) as a polygon, for clipping obstacles before shadows."""
    angles = alpha + np.linspace(-math.pi / 2, math.pi / 2, arc_points + 1)
    arc = np.column_stack([np.cos(angles), np.sin(angles)]) * radius + bud
    return Polygon(np.vstack([bud, arc]))


def shadow_polygon(
    obstacle: BaseGeometry,
    half_disk: Polygon,
    target: np.ndarray,
    reach: float,
    convex: bool = True,
) -> BaseGeometry | None:
    """The shadow the part of ``obstacle`` inside ``half_disk`` casts, lit from ``target``.

    The points whose segment to the light crosses the part C, less C itself (Sect. 3.1 C:
    only obstacles inside the reference range cast shadows that matter), out to ``reach``
    beyond C: the homothety about the light that pushes C that far away takes each point
    of C to C', and the shadow is swept by the segments between them. A ``convex``
    obstacle's part is convex (cut by a convex range): its shadow is ``hull(C, C') - C``.
    Any other part's is the union of the sweeps of its edges (each a convex quadrilateral
    between the rays through the edge's ends) less C: the region between the rays through
    its two extreme vertices, as seen from the light, behind the near side of C.

    Returns
    -------
    shapely geometry or None
        None when the obstacle does not reach into the range.
    """
    part = obstacle.intersection(half_disk)
    if part.is_empty or part.area <= 0:
        return None
    d = part.distance(shapely.Point(target))
    if d <= 0:
        return None  # the light inside the obstacle: the planner rejects such goals earlier
    factor = 1.0 + reach / d
    if convex:
        far = shapely.affinity.scale(part, factor, factor, origin=(target[0], target[1]))
        return shapely.union(part, far).convex_hull.difference(part)
    rings = [
        np.asarray(ring.coords)
        for piece in getattr(part, "geoms", [part])
        if isinstance(piece, Polygon)
        for ring in (piece.exterior, *piece.interiors)
    ]
    near = np.concatenate([ring[:-1] for ring in rings])
    ahead = np.concatenate([ring[1:] for ring in rings])
    quads = np.stack(
        [near, ahead, target + factor * (ahead - target), target + factor * (near - target)],
        axis=1,
    )  # (edges, 4, 2): each edge, then its image pushed away, backwards
    sweeps = shapely.polygons(quads)
    sweeps = sweeps[shapely.area(sweeps) > 0]  # an edge along a ray sweeps nothing
    return shapely.union_all([part, *sweeps]).difference(part)


def is_convex(obstacle: Obstacle) -> bool:
    """Whether ``obstacle`` is convex (circles and rectangles are; a polygon may not be)."""
    return isinstance(obstacle, Circle | Rectangle) or obstacle.convex


def grid_shadow_cells(
    bud: np.ndarray, target: np.ndarray, obstacle_cells: np.ndarray
) -> set[tuple[int, int]]:
    """Eq. 7: cells the shadow lines of obstacle cells cross, on an integer grid.

    For each obstacle cell o, the shadow line runs from the target through o and on, away
    from the light, until it meets the diameter of the reference half disk (the line
    through the bud perpendicular to the polar axis). Eq. 7's x range is the columns
    between that crossing and o; its y range, for column x, is the rows the line crosses
    between x - 1/2 and x + 1/2. Eq. 7 divides by x_o - x_T and by x_T - x_b: a vertical
    shadow line walks rows instead, and the crossing is found geometrically, which equals
    Eq. 7's expression wherever that is defined.

    Parameters
    ----------
    bud, target : (2,) float
        In grid units (cell centres on integers).
    obstacle_cells : (m, 2) int
        Obstacle cells inside the reference range.

    Returns
    -------
    set of (int, int)
        Shadowed cells (obstacle cells themselves included if crossed).
    """
    axis = np.asarray(target, float) - np.asarray(bud, float)
    shaded: set[tuple[int, int]] = set()
    xt, yt = float(target[0]), float(target[1])
    for xo, yo in np.asarray(obstacle_cells, dtype=int).reshape(-1, 2):
        direction = np.array([xo - xt, yo - yt], dtype=float)  # from the light through o
        denom = float(direction @ axis)
        if denom >= 0:
            continue  # the line never meets the diameter behind o (o beyond the light)
        # Crossing of T + t*direction with (P - B).axis = 0.
        t_cross = float((np.asarray(bud, float) - target) @ axis) / denom
        cross = np.asarray(target, float) + t_cross * direction
        if xo != xt:
            slope = (yo - yt) / (xo - xt)
            intercept = (xo * yt - yo * xt) / (xo - xt)
            x_end = math.floor(cross[0] + 0.5)
            step = -1 if x_end < xo else 1
            for x in range(xo + step, x_end + step, step):
                ya = math.floor(slope * (x - 0.5) + intercept + 0.5)
                yb = math.floor(slope * (x + 0.5) + intercept + 0.5)
                for y in range(min(ya, yb), max(ya, yb) + 1):
                    shaded.add((x, y))
        else:
            y_end = math.floor(cross[1] + 0.5)
            step = -1 if y_end < yo else 1
            for y in range(yo + step, y_end + step, step):
                shaded.add((xo, y))
    return shaded


@dataclass(frozen=True)
class LightField:
    """One bud's light in its reference range (the output of step 2).

    Attributes
    ----------
    alpha : float
        Polar axis angle (Eq. 3), world frame.
    cells : (n, 2) int
        Blank cells inside the reference range.
    intensity : (n,) float
        Their light after the shadow correction (Eq. 8).
    shaded : (n,) bool
        Which of them a shadow corrected.
    sums : (12,) float
        Eq. 10 sector sums, the paper's sector 1 first.
    best : int
        Index of the brightest sector (Li_max = sums[best]).
    shadows : list of shapely geometry
        Shadow polygons in the range (polygon model; empty for the grid model).
    """

    alpha: float
    cells: np.ndarray
    intensity: np.ndarray
    shaded: np.ndarray
    sums: np.ndarray
    best: int
    shadows: list

    @property
    def li_max(self) -> float:
        """Li_max, the light of the brightest sector: ``sums[best]``."""
        return float(self.sums[self.best])

    def sector_direction(self, sector: int) -> np.ndarray:
        """Unit vector (2,) along a sector's symmetry axis, world frame."""
        angle = self.alpha + sector_mid_angles()[sector]
        return np.array([math.cos(angle), math.sin(angle)])

    def brightest(self, count: int) -> np.ndarray:
        """Indices of the ``count`` brightest sectors, brightest first, (count,) int."""
        return np.argsort(-self.sums, kind="stable")[:count]


class LightModel:
    """Step 2 for one plan: the light of a bud, with what is fixed for the plan built once.

    Parameters
    ----------
    world : World
    raster : Raster
        The growth grid (its blocked cells are the obstacles the light sees).
    params : PGPPParams
    """

    def __init__(self, world: World, raster: Raster, params: PGPPParams) -> None:
        self.world = world
        self.raster = raster
        self.params = params
        self.target = np.asarray(world.goal, dtype=float)
        self.origin = np.asarray(world.bounds[:2], dtype=float)
        self.cell_size = raster.cell_size
        # R counts cells (docs/algorithm.md, "Units and the grid"); shadows need it in world units.
        self.radius = params.reference_radius * self.cell_size
        self.offsets = disk_offsets(params.reference_radius)  # (m, 2) int
        self.offset_angles = offset_angles(self.offsets)
        k = self.window = int(np.abs(self.offsets).max(initial=0))
        self.offset_index = (self.offsets + k).T  # rows/cols into a blocked_window
        if params.shadow_model == "exact":
            self._obstacle_bounds = np.array(
                [o.bounds for o in world.obstacles], dtype=float
            ).reshape(-1, 4)

    def field(
        self,
        bud_cell: np.ndarray,
        plant_keys: np.ndarray,
        rng: np.random.Generator,
    ) -> LightField:
        """The light field of the bud at ``bud_cell`` (2,) int.

        Parameters
        ----------
        bud_cell : (2,) int
        plant_keys : (p,) int64
            Sorted :func:`cell_keys` of the plant's cells, which are not blank grids.
        rng : numpy.random.Generator
            Breaks an exact tie between two brightest sectors mirrored about the axis.
        """
        p = self.params
        bud_cell = np.asarray(bud_cell, dtype=int)
        bud = self.raster.cell_centers(bud_cell.reshape(1, 2))[0]
        alpha = polar_axis_angle(bud, self.target)
        cells = bud_cell + self.offsets
        centres = self.origin + cells * self.cell_size
        theta = wrap_angle(self.offset_angles - alpha)  # Eqs. 1-4: the cells' polar angles
        in_range = np.abs(theta) <= math.pi / 2 + BOUNDARY_EPS  # Eq. 5 half disk
        k = self.window
        blocked = self.raster.blocked_window(
            bud_cell[0] - k, bud_cell[1] - k, bud_cell[0] + k, bud_cell[1] + k
        )[self.offset_index[0], self.offset_index[1]]
        is_plant = in_sorted(cell_keys(cells), plant_keys)
        blank = in_range & ~blocked & ~is_plant
        cells_b, centres_b, theta_b = cells[blank], centres[blank], theta[blank]
        light = initial_intensity(centres_b, bud, self.target, p.light_coefficient)
        shadows: list = []
        if p.shadow_model == "exact":
            shaded = self._exact_shadows(bud, centres_b)
        elif p.shadow_model == "polygon":
            shaded, shadows = self._polygon_shadows(bud, alpha, centres_b)
        else:
            obstacle_cells = cells[in_range & blocked & self.raster.in_grid(cells)]
            shaded = self._grid_shadows(bud, obstacle_cells, cells_b)
        light = np.where(shaded, light * (1.0 - p.shadow_coefficient), light)  # Eq. 8, once
        sums = sector_sums(theta_b, light)
        if p.sector_weighting == "area":
            # Equal sectors hold 11 to 15 cell centres by their angle to the grid: weigh
            # each sector's sum by its area over its cell count (docs/algorithm.md, Eq. 10).
            counts = sector_sums(theta[in_range], np.ones(int(in_range.sum())))
            area = sector_area(p.reference_radius)
            sums = sums * np.divide(area, counts, out=np.zeros(SECTORS), where=counts > 0)
        return LightField(alpha, cells_b, light, shaded, sums, best_sector(sums, rng), shadows)

    def shadows(self, bud: np.ndarray, alpha: float) -> list:
        """Shadow polygons (shapely) in the range of a bud at ``bud`` (2,), for drawing."""
        return self._polygon_shadows(bud, alpha, np.empty((0, 2)))[1]

    def _exact_shadows(self, bud: np.ndarray, centres: np.ndarray) -> np.ndarray:
        """Which of ``centres`` (n, 2) lie in the shadow of an obstacle's part in range.

        The pure-numpy reference of the compiled kernel (kernel.light_fields).
        """
        r = self.radius
        b = self._obstacle_bounds
        near = np.flatnonzero(
            (b[:, 0] <= bud[0] + r)
            & (b[:, 2] >= bud[0] - r)
            & (b[:, 1] <= bud[1] + r)
            & (b[:, 3] >= bud[1] - r)
        )
        shaded = np.zeros(len(centres), dtype=bool)
        if not len(near) or not len(centres):
            return shaded
        steps = shadow_segments(centres, bud, self.target, r)
        for k in near:
            shaded |= segments_meet(self.world.obstacles[k], centres, steps)
        return shaded

    def _polygon_shadows(
        self, bud: np.ndarray, alpha: float, centres: np.ndarray
    ) -> tuple[np.ndarray, list]:
        radius = self.radius
        half_disk = reference_half_disk(bud, alpha, radius)
        reach = float(np.hypot(*(bud - self.target))) + 2 * radius  # past the whole range
        shadows = []
        for index in self.world.tree.query(half_disk):
            shadow = shadow_polygon(
                self.world.shapes[index], half_disk, self.target, reach,
                is_convex(self.world.obstacles[index]),
            )  # fmt: skip
            if shadow is not None and not shadow.is_empty:
                shadows.append(shadow)
        if not shadows or len(centres) == 0:
            return np.zeros(len(centres), dtype=bool), shadows
        region = shapely.union_all(shadows)
        shaded = shapely.intersects_xy(region, centres[:, 0], centres[:, 1])
        return shaded, shadows

    def _grid_shadows(
        self, bud: np.ndarray, obstacle_cells: np.ndarray, cells: np.ndarray
    ) -> np.ndarray:
        s = self.cell_size
        shaded_set = grid_shadow_cells(
            (bud - self.origin) / s, (self.target - self.origin) / s, obstacle_cells
        )
        if not shaded_set or len(cells) == 0:
            return np.zeros(len(cells), dtype=bool)
        shaded_keys = np.sort(cell_keys(np.array(list(shaded_set), dtype=int)))
        return in_sorted(cell_keys(cells), shaded_keys)


@functools.lru_cache(maxsize=16)
def disk_offsets(radius: float) -> np.ndarray:
    """Cell offsets of the full disk 0 < rho < R around a bud (Eq. 9), (m, 2) int.

    ``radius`` is R in cells; the order (row-major over the square) fixes the order of
    the sums. Read-only, made once per radius (every plan asked for it twice: 0.3 ms of
    a 3 ms plan on the paper's maps).
    """
    k = math.ceil(radius)
    di, dj = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
    offsets = np.column_stack([di.ravel(), dj.ravel()])
    rho = np.hypot(offsets[:, 0], offsets[:, 1])
    inside = offsets[(rho > 0) & (rho < radius)]
    inside.flags.writeable = False
    return inside


def offset_angles(offsets: np.ndarray) -> np.ndarray:
    """Polar angle of each cell offset (m, 2) int from the bud, (m,) float (Eq. 2).

    A cell's angle from its bud depends only on the offset (cells are a grid of one size),
    so it is computed once per plan; Eq. 4 then subtracts alpha.
    """
    return np.arctan2(offsets[:, 1], offsets[:, 0]).astype(float)


def wrap_angle(theta: np.ndarray) -> np.ndarray:
    """Angles (n,) float brought into (-pi, pi] (one turn at most off)."""
    theta = np.where(theta <= -math.pi, theta + 2 * math.pi, theta)
    return np.where(theta > math.pi, theta - 2 * math.pi, theta)


def sector_area(radius: float) -> float:
    """Area of one 15-degree sector of the reference disk, in cells (R in cells)."""
    return radius**2 * SECTOR_WIDTH / 2


def shadow_segments(
    centres: np.ndarray, bud: np.ndarray, target: np.ndarray, radius: float
) -> np.ndarray:
    """From each cell centre towards the light, up to where the ray leaves the bud's disk.

    A cell in the half disk lies in the shadow of an obstacle's part inside the range iff
    this segment meets the obstacle (the shadow ``hull(C, C') - C`` of a convex part C is
    the set of points whose segment to the light crosses C).

    Parameters
    ----------
    centres : (n, 2) float
        Points inside the disk of radius ``radius`` around ``bud``.
    bud, target : (2,) float
    radius : float
        R in world units.

    Returns
    -------
    (n, 2) float
        Step vectors ``d``: the segment is ``centre + t d``, t in [0, 1]; it ends at the
        light when the light is inside the disk.
    """
    e = target - centres
    f = centres - bud
    qa = (e * e).sum(axis=1)
    qb = 2.0 * (f * e).sum(axis=1)
    qc = (f * f).sum(axis=1) - radius * radius
    root = -qb + np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))
    # A centre on the light itself (qa = 0) has a segment of length zero: no shadow.
    t = np.divide(root, 2.0 * qa, out=np.zeros(len(qa)), where=qa > 0)
    return np.minimum(t, 1.0)[:, None] * e


def segments_meet(obstacle: Obstacle, starts: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Whether each closed segment ``starts + t steps`` meets the closed ``obstacle``.

    geometry.exact's pairwise entries for a circle or a rectangle, and its
    :func:`~pgpp_geo.geometry.exact.polygon_span_at` segment by segment for a polygon: the
    kernels the compiled light test shares.

    Parameters
    ----------
    obstacle : Circle, Rectangle or Polygon
    starts, steps : (n, 2) float

    Returns
    -------
    (n,) bool
    """
    if not isinstance(obstacle, Circle | Rectangle):
        return _segments_meet_polygon(obstacle.points, starts, steps)
    n = len(starts)
    centers = np.broadcast_to(np.asarray(obstacle.center, dtype=float), (n, 2))
    if isinstance(obstacle, Circle):
        entries = circle_entries(starts, steps, centers, np.full(n, float(obstacle.radius)))
    else:
        axes = np.broadcast_to(obstacle.axes, (n, 2, 2))
        half = np.broadcast_to(np.asarray(obstacle.size, dtype=float) / 2, (n, 2))
        entries = rectangle_entries(starts, steps, centers, axes, half)
    return ~np.isnan(entries)


def _segments_meet_polygon(points: np.ndarray, starts: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """:func:`segments_meet` for the polygon of vertices ``points`` (m, 2) float.

    Only segments whose box, padded far above a vertex's pass (``VERTEX_ULPS`` ulps), meets
    the polygon's are tested: the rest miss it.
    """
    ends = starts + steps
    low, high = np.minimum(starts, ends), np.maximum(starts, ends)
    x0, y0 = points.min(axis=0)
    x1, y1 = points.max(axis=0)
    pad = box_slack(float(np.abs(points).max()), float(np.abs([low, high]).max(initial=0.0)))
    near = np.flatnonzero(
        (low[:, 0] <= x1 + pad)
        & (high[:, 0] >= x0 - pad)
        & (low[:, 1] <= y1 + pad)
        & (high[:, 1] >= y0 - pad)
    )
    xs, ys = points[:, 0].tolist(), points[:, 1].tolist()
    meets = np.zeros(len(starts), dtype=bool)
    for k, (px, py, dx, dy) in zip(
        near.tolist(), np.column_stack([starts[near], steps[near]]).tolist(), strict=True
    ):
        t0, t1 = polygon_span_at(px, py, dx, dy, xs, ys, 0, len(xs))
        meets[k] = t0 <= t1
    return meets


def best_sector(sums: np.ndarray, rng: np.random.Generator) -> int:
    """The brightest sector; ties go to the one nearest the polar axis, then at random."""
    top = np.flatnonzero(sums >= sums.max() - TIE_EPS)
    if len(top) == 1:
        return int(top[0])
    nearest = np.abs(sector_mid_angles()[top])
    top = top[nearest <= nearest.min() + TIE_EPS]
    return int(top[0] if len(top) == 1 else rng.choice(top))


def in_sorted(keys: np.ndarray, sorted_keys: np.ndarray) -> np.ndarray:
    """Membership of ``keys`` (n,) in ``sorted_keys`` (m,), ascending; returns (n,) bool.

    A binary search per key: cheaper than ``np.isin`` for a window of cells against a
    plant of thousands, which it would sort again on every call.
    """
    if len(sorted_keys) == 0:
        return np.zeros(len(keys), dtype=bool)
    index = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return sorted_keys[index] == keys


def cell_keys(cells: np.ndarray) -> np.ndarray:
    """One int64 key per cell, (n, 2) int -> (n,) int64, for set membership in numpy."""
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    return (c[:, 0] << 32) + (c[:, 1] & 0xFFFFFFFF)
