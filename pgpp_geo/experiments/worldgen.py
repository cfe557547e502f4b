"""Seeded random worlds of circles, rotated rectangles and polygons, each with a proved free path.

A world is drawn from one ``numpy.random.Generator``: obstacle kinds, sizes, aspect ratios,
angles and centres (uniform over the bounds, so obstacles may overlap each other and be cut
by the border). The start and goal sit a fixed ``margin`` in from the lower-left and the
upper-right corner; obstacles that come within ``clearance`` of either are moved. A world is
returned only once a free path from start to goal is *proved* by
:func:`free_path_proved`; otherwise the next seed stream is drawn, up to ``max_attempts``.

Sizes follow from the requested coverage: with ``n`` obstacles placed independently and
uniformly, the expected covered fraction of the area ``A`` is ``1 - exp(-T / A)`` for a
total obstacle area ``T`` (the Boolean model, ignoring the border), so the drawn linear
sizes ``sqrt(area)`` are scaled to give ``T = -ln(1 - coverage) * A`` exactly.

:func:`random_polygon_world` draws simple polygons the same way (convex ones, star-shaped
non-convex ones, axis-aligned L and U shapes), optionally among circles and rectangles, and
proves its path on the exact free space (:func:`free_space_connects`), not on a raster.

Examples
--------
>>> world = random_world((130, 90), 10, seed=1)
>>> len(world.obstacles), world.start, world.goal
(10, (5.0, 5.0), (125.0, 85.0))
>>> free_path_proved(world)
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import shapely

from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.exact import point_gaps, polygon_gap_at
from pgpp_geo.geometry.raster import Raster, connects
from pgpp_geo.geometry.shapes import Circle, Obstacle, Polygon, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import save_world
from pgpp_geo.limits import check_above, check_int, to_float, world_size
from pgpp_geo.text import shown

__all__ = [
    "DEFAULT_COVERAGE",
    "POLYGON_KINDS",
    "PROOF_CELL_LIMIT",
    "SCALE_WORLDS",
    "WorldGenerationError",
    "free_path_proved",
    "free_space_connects",
    "proof_cell_size",
    "random_polygon_world",
    "random_world",
    "scale_world",
    "write_random_world",
]

# Expected fraction of the bounds covered by the random obstacles (their union).
DEFAULT_COVERAGE = 0.15

# Ratio of the largest to the smallest linear size sqrt(area) drawn (uniform in between).
DEFAULT_SIZE_SPREAD = 3.0

# Largest side ratio of a rectangle; ratios are drawn log-uniform in [1, this].
DEFAULT_MAX_ASPECT = 3.0

# Start and goal sit this fraction of the shorter side in from their corners (rounded to a
# whole unit when >= 1, so on the paper's unit grid they are cell centres).
DEFAULT_MARGIN_FRACTION = 0.05

# Default clearance of start and goal from every random obstacle, as a fraction of margin.
DEFAULT_CLEARANCE_FRACTION = 0.5

# Most cells of the conservative raster the path proof builds (int8 + bool + int32 labels:
# about 24 MB at 4e6 cells, and 0.3 s with 2000 obstacles).
PROOF_CELL_LIMIT = 4_000_000

# Tile side of the proof raster: larger tiles mean fewer Python steps per tile.
_PROOF_TILE = 64

# Seed streams tried before giving up on a path.
DEFAULT_MAX_ATTEMPTS = 20
# Most random obstacles in one world: a million take about a minute and 4 GB to plan on (a
# plan's obstacle structures are linear in them: 100,000 took 5 s and 470 MB).
MAX_OBSTACLES = 10**6
# Largest size spread and aspect ratio: beyond, the obstacles' sides overflow or fall below
# the resolution (size_spread=1e308 overflowed the area normalisation).
MAX_RATIO = 1e6

# Rounds of moving the obstacles that crowd the start or goal, per attempt.
_KEEP_OUT_ROUNDS = 200

_KINDS = ("circle", "rectangle")

# Polygon kinds of random_polygon_world: convex (corners on an ellipse), star-shaped and
# non-convex (sorted random angles and radii about a centre), and axis-aligned L and U shapes
# on a lattice (every lattice point of a side a vertex: straight corners on purpose).
POLYGON_KINDS = ("convex", "star", "ell", "you")
# Corners of a convex or star-shaped polygon: uniform in this range (at least 5, so that no
# gap between consecutive angles reaches half a turn).
_POLYGON_CORNERS = (5, 12)
# Star-shaped radii, relative to the largest: uniform in [this, 1].
_STAR_INNER = 0.3
# The L and U shapes on the unit lattice, counter-clockwise, and their areas in cells.
_LATTICE_RINGS = {
    "ell": (((0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (2, 1), (1, 1), (1, 2), (1, 3), (0, 3),
             (0, 2), (0, 1)), 5),
    "you": (((0, 0), (1, 0), (2, 0), (3, 0), (3, 1), (3, 2), (3, 3), (2, 3), (2, 2), (2, 1),
             (1, 1), (1, 2), (1, 3), (0, 3), (0, 2), (0, 1)), 7),
}  # fmt: skip
# Growth of the obstacles in the exact path proof, in world sizes: a gap narrower than twice
# this is closed (ten times the optimum's default margin, so that one sees the gap too).
PROOF_GROWTH_FRACTION = 1e-5
# Sides of the polygon that stands for a circle in the exact proof (circumscribed, so larger).
_PROOF_CIRCLE_SIDES = 64

# name -> (bounds, n_obstacles): the world family of the scale benchmark (issue 8).
SCALE_WORLDS: dict[str, tuple[tuple[float, float, float, float], int]] = {
    "random-130x90-n10": ((0, 0, 130, 90), 10),
    "random-130x90-n1000": ((0, 0, 130, 90), 1000),
    "random-1000-n10": ((0, 0, 1000, 1000), 10),
    "random-1000-n100": ((0, 0, 1000, 1000), 100),
    "random-1000-n1000": ((0, 0, 1000, 1000), 1000),
    "random-10000-n100": ((0, 0, 10000, 10000), 100),
    "random-10000-n2000": ((0, 0, 10000, 10000), 2000),
}


class WorldGenerationError(ParameterError):
    """No world with a proved free path came from the parameters within the attempts."""


def _bounds4(bounds: Sequence[float]) -> tuple[float, float, float, float]:
    b = tuple(to_float(v) for v in bounds)
    if len(b) == 2:
        b = (0.0, 0.0, *b)
    if len(b) != 4 or not all(math.isfinite(v) for v in b) or not (b[0] < b[2] and b[1] < b[3]):
        raise ParameterError(
            f"bounds: must be (width, height) > 0 or (xmin, ymin, xmax, ymax) with "
            f"xmin < xmax and ymin < ymax, got {shown(repr(bounds))}"
        )
    return b[0], b[1], b[2], b[3]


def proof_cell_size(bounds: Sequence[float], max_cells: int = PROOF_CELL_LIMIT) -> float:
    """Finest cell size whose raster of ``bounds`` has at most ``max_cells`` cells.

    The raster has ``(W / s + 1) (H / s + 1)`` cells for a cell size ``s`` (cells centred on
    the closed bounds), so ``s`` is the positive root of ``(N - 1) s^2 - (W + H) s - W H``.

    Parameters
    ----------
    bounds : (4,) float or (2,) float
        ``(xmin, ymin, xmax, ymax)`` or ``(width, height)``.
    max_cells : int
        >= 4.

    Returns
    -------
    float
    """
    xmin, ymin, xmax, ymax = _bounds4(bounds)
    n = check_int("max_cells", max_cells, 4)
    w, h = xmax - xmin, ymax - ymin
    s = ((w + h) + math.sqrt((w + h) ** 2 + 4 * (n - 1) * w * h)) / (2 * (n - 1))
    return s * (1 + 1e-9)  # float slack: never one row more than asked


def free_path_proved(
    world: World, *, cell_size: float | None = None, max_cells: int = PROOF_CELL_LIMIT
) -> bool:
    """Whether a collision-free path from start to goal is proved on a conservative raster.

    A cell of :class:`~pgpp_geo.geometry.raster.Raster` in ``"conservative"`` mode is free only when
    its closed square touches no obstacle. The straight move between the centres of two
    8-neighbours lies in the union of their closed squares, and the start (goal) lies in
    the closed square of its nearest cell, so an 8-connected chain of free cells from the
    start's cell to the goal's cell is a true free path. The test is one-sided: False means
    none was found at this resolution (gaps narrower than about two cells are closed), not
    that none exists.

    Parameters
    ----------
    world : World
    cell_size : float, optional
        Side of the raster cells; default :func:`proof_cell_size` of the bounds.
    max_cells : int
        Cap on the cells used for the default cell size (the raster, its labels and the
        copies cost about 6 bytes a cell).

    Returns
    -------
    bool
    """
    size = proof_cell_size(world.bounds, max_cells) if cell_size is None else cell_size
    raster = Raster(world, size, "conservative", tile_size=_PROOF_TILE)
    return connects(raster, world.start, world.goal)


def _ends(
    b: tuple[float, float, float, float], margin: float | None, clearance: float | None
) -> tuple[tuple[float, float], tuple[float, float], float]:
    """Start, goal and clearance from the ``margin`` and ``clearance`` options, checked."""
    width, height = b[2] - b[0], b[3] - b[1]
    if margin is None:
        margin = DEFAULT_MARGIN_FRACTION * min(width, height)
        margin = float(math.floor(margin + 0.5)) if margin >= 1 else margin
    margin = check_above("margin", margin, 0.0, strict=False)
    if 2 * margin >= min(width, height):
        raise ParameterError(
            f"margin: must be < half the shorter side {min(width, height) / 2:g}, got {margin!r}"
        )
    clearance = margin * DEFAULT_CLEARANCE_FRACTION if clearance is None else clearance
    clearance = check_above("clearance", clearance, 0.0, strict=False)
    return (b[0] + margin, b[1] + margin), (b[2] - margin, b[3] - margin), clearance


def _draw(
    rng: np.random.Generator,
    bounds: tuple[float, float, float, float],
    n: int,
    kinds: tuple[str, ...],
    total_area: float,
    size_spread: float,
    max_aspect: float,
    ends: np.ndarray,
    clearance: float,
) -> list[Obstacle] | None:
    """One draw of ``n`` obstacles clear of ``ends`` (2, 2); None if they cannot be moved off."""
    if n == 0:
        return []
    xmin, ymin, xmax, ymax = bounds
    is_circle = np.array(kinds)[rng.integers(len(kinds), size=n)] == "circle"
    linear = rng.uniform(1.0, size_spread, n)
    linear *= math.sqrt(total_area / float(np.sum(linear * linear)))  # sqrt(area) each
    aspect = np.exp(rng.uniform(0.0, math.log(max_aspect), n))
    angles = rng.uniform(0.0, 180.0, n)
    radii = linear / math.sqrt(math.pi)
    half = 0.5 * np.column_stack([linear * np.sqrt(aspect), linear / np.sqrt(aspect)])
    low, high = np.array([xmin, ymin]), np.array([xmax, ymax])
    centers = rng.uniform(low, high, (n, 2))
    cos, sin = np.cos(np.radians(angles)), np.sin(np.radians(angles))
    for _ in range(_KEEP_OUT_ROUNDS):
        crowd = np.zeros(n, dtype=bool)
        for p in ends:
            gaps = np.maximum(point_gaps(p, centers, is_circle, radii, half, cos, sin), 0.0)
            crowd |= gaps < clearance
        if not crowd.any():
            break
        centers[crowd] = rng.uniform(low, high, (int(crowd.sum()), 2))
    else:
        return None
    obstacles: list[Obstacle] = []
    for k in range(n):
        center = (float(centers[k, 0]), float(centers[k, 1]))
        if is_circle[k]:
            obstacles.append(Circle(center, float(radii[k]), id=f"c{k}"))
        else:
            size = (float(2 * half[k, 0]), float(2 * half[k, 1]))
            obstacles.append(Rectangle(center, size, float(angles[k]), id=f"r{k}"))
    return obstacles


def random_world(
    bounds: Sequence[float],
    n_obstacles: int,
    seed: int,
    *,
    coverage: float = DEFAULT_COVERAGE,
    kinds: Sequence[str] = _KINDS,
    size_spread: float = DEFAULT_SIZE_SPREAD,
    max_aspect: float = DEFAULT_MAX_ASPECT,
    margin: float | None = None,
    clearance: float | None = None,
    fixed_obstacles: Sequence[Obstacle] = (),
    proof_cells: int = PROOF_CELL_LIMIT,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    name: str | None = None,
) -> World:
    """A seeded random world with a proved free path from start to goal.

    Parameters
    ----------
    bounds : (4,) float or (2,) float
        ``(xmin, ymin, xmax, ymax)``, or ``(width, height)`` from the origin.
    n_obstacles : int
        Random obstacles, >= 0; ids ``c<k>`` (circles) and ``r<k>`` (rectangles), ``k`` the
        index among them.
    seed : int
        >= 0. Attempt ``a`` draws from ``SeedSequence(seed).spawn(max_attempts)[a]``: the
        same arguments give the same world.
    coverage : float
        Expected covered fraction of the bounds, in [0, 1); sets the total obstacle area
        (module notes). Obstacles cut by the border and overlaps make the realised union a
        little smaller than ``T`` alone, not smaller than ``coverage`` on average.
    kinds : sequence of {"circle", "rectangle"}
        Each obstacle's kind is drawn uniformly from these.
    size_spread : float
        >= 1: linear sizes ``sqrt(area)`` are uniform in ``[m, size_spread * m]``, ``m``
        set by the coverage. Sizes are not given directly: with ``coverage`` and
        ``n_obstacles`` fixed, the mean area is fixed.
    max_aspect : float
        >= 1: rectangle side ratios, log-uniform in ``[1, max_aspect]``; angles uniform in
        [0, 180) degrees.
    margin : float, optional
        Start at ``(xmin + margin, ymin + margin)``, goal at ``(xmax - margin, ymax -
        margin)``; default 5 % of the shorter side, rounded to a whole unit when >= 1.
    clearance : float, optional
        Least distance from start and goal to every random obstacle (crowding ones are
        moved); default ``margin / 2``.
    fixed_obstacles : sequence of Circle or Rectangle
        Obstacles placed as given, before the random ones (walls, a ring); their ids must
        not clash with ``c<k>`` / ``r<k>``. Not counted in the coverage, not moved.
    proof_cells : int
        Cell cap of the path proof (:func:`free_path_proved`).
    max_attempts : int
        Seed streams tried, >= 1.
    name : str, optional
        Default ``random-<W>x<H>-n<n>-s<seed>``, with ``-a<attempt>`` after a redraw.

    Returns
    -------
    World

    Raises
    ------
    ParameterError
        For a value outside the ranges above, or start/goal not free of the fixed
        obstacles.
    WorldGenerationError
        When no attempt gave a proved path (or could keep the obstacles off the ends).

    Examples
    --------
    >>> w = random_world((0, 0, 1000, 1000), 100, seed=3, coverage=0.2)
    >>> w.name, w.start, w.goal, w.obstacles[0].id
    ('random-1000x1000-n100-s3', (50.0, 50.0), (950.0, 950.0), 'r0')
    """
    b = _bounds4(bounds)
    n = check_int("n_obstacles", n_obstacles, 0, MAX_OBSTACLES)
    seed = check_int("seed", seed, 0, 2**64 - 1)
    coverage = check_above("coverage", coverage, 0.0, strict=False)
    if coverage >= 1:
        raise ParameterError(f"coverage: must be in [0, 1), got {coverage!r}")
    kinds = tuple(kinds)
    if not kinds or any(k not in _KINDS for k in kinds):
        raise ParameterError(f"kinds: must be a non-empty subset of {_KINDS}, got {kinds!r}")
    size_spread = check_above("size_spread", size_spread, 1.0, strict=False, high=MAX_RATIO)
    max_aspect = check_above("max_aspect", max_aspect, 1.0, strict=False, high=MAX_RATIO)
    width, height = b[2] - b[0], b[3] - b[1]
    start, goal, clearance = _ends(b, margin, clearance)
    proof_cells = check_int("proof_cells", proof_cells, 4)
    max_attempts = check_int("max_attempts", max_attempts, 1)
    fixed = tuple(fixed_obstacles)
    ends = np.array([start, goal])
    probe = World(b, start, goal, fixed)
    free = probe.points_free(ends)
    for label, point, ok in (("start", start, free[0]), ("goal", goal, free[1])):
        if not ok:
            raise ParameterError(
                f"fixed_obstacles: the {label} {point} lies in {probe.obstacles_containing(point)}"
            )
    total_area = -math.log1p(-coverage) * width * height
    base = name if name is not None else f"random-{width:g}x{height:g}-n{n}-s{seed}"
    crowded = 0
    for attempt in range(max_attempts):
        # SeedSequence(seed).spawn(max_attempts)[attempt], made when needed: spawning them
        # all first held max_attempts objects (2**31 asked for is not a world).
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(attempt,)))
        drawn = _draw(rng, b, n, kinds, total_area, size_spread, max_aspect, ends, clearance)
        if drawn is None:
            crowded += 1
            continue
        label = base if attempt == 0 or name is not None else f"{base}-a{attempt}"
        world = World(b, start, goal, fixed + tuple(drawn), name=label)
        if free_path_proved(world, max_cells=proof_cells):
            return world
    cell = proof_cell_size(b, proof_cells)
    raise WorldGenerationError(
        f"random_world: no free path proved from start {start} to goal {goal} in "
        f"{max_attempts} attempt(s) (seed {seed}, n_obstacles {n}, coverage {coverage:g}, "
        f"{len(fixed)} fixed obstacle(s), proof cell size {cell:.4g}; {crowded} attempt(s) "
        f"could not keep obstacles {clearance:g} clear of the start and goal): lower the "
        "coverage, raise max_attempts or proof_cells, or open the fixed obstacles"
    )


def free_space_connects(world: World, growth: float) -> bool:
    """Whether start and goal lie in one part of the free space around the grown obstacles.

    The free space is the bounds less the union of the obstacles, each grown by ``growth``
    (> 0): rectangles and polygons exactly (shapely's buffer, its arcs circumscribed so that
    the buffer holds the true grown shape), circles as circumscribed polygons of
    ``_PROOF_CIRCLE_SIDES`` sides. A part of that polygonal space is connected (shapely's
    validity), so start and goal in one part is a free path, at least ``growth`` from every
    obstacle less the overlay's rounding (far below ``growth``). One-sided, as
    :func:`free_path_proved`: gaps narrower than ``2 growth`` are closed.

    Parameters
    ----------
    world : World
    growth : float

    Returns
    -------
    bool
    """
    growth = check_above("growth", growth, 0.0)
    quad = _PROOF_CIRCLE_SIDES // 4
    cover = 1 / math.cos(math.pi / (4 * quad))  # buffer arcs' chords lie at growth, not inside
    grown = []
    for o in world.obstacles:
        if isinstance(o, Circle):
            grown.append(shapely.Point(o.center).buffer((o.radius + growth) * cover, quad))
        else:
            grown.append(o.to_shapely().buffer(growth * cover, quad))
    space = shapely.box(*world.bounds).difference(shapely.union_all(grown))
    ends = shapely.points([world.start, world.goal])
    return any(shapely.covers(part, ends).all() for part in getattr(space, "geoms", [space]))


def _lattice_polygon(
    rng: np.random.Generator, kind: str, area: float, center: np.ndarray, ident: str
) -> Polygon:
    """An L or U shape of about ``area``, turned by a multiple of 90 degrees about ``center``.

    On whole units (cell and corner rounded) when the cell is at least one unit.
    """
    ring, cells = _LATTICE_RINGS[kind]
    cell = math.sqrt(area / cells)
    unit = cell >= 1
    if unit:
        cell = float(math.floor(cell + 0.5))
    # About the shape's middle (1.5 cells in), by a whole number of units when on them.
    middle = math.floor(1.5 * cell + 0.5) if unit else 1.5 * cell
    local = np.array(ring, dtype=float) * cell - middle
    for _ in range(int(rng.integers(4))):
        local = np.column_stack([-local[:, 1], local[:, 0]])
    origin = np.floor(center + 0.5) if unit else center
    return Polygon([tuple(v) for v in (local + origin).tolist()], id=ident)


def _radial_polygon(
    rng: np.random.Generator, kind: str, area: float, center: np.ndarray, max_aspect: float,
    ident: str,
) -> Polygon:  # fmt: skip
    """A convex polygon (corners on an ellipse) or a star-shaped one, of exactly ``area``."""
    corners = int(rng.integers(_POLYGON_CORNERS[0], _POLYGON_CORNERS[1] + 1))
    # One angle in each of ``corners`` equal sectors, away from the sectors' edges: no two
    # corners nearly together, and no gap of half a turn (a star-shaped ring is then simple).
    theta = 2 * math.pi / corners * (np.arange(corners) + rng.uniform(0.1, 0.9, corners))
    if kind == "convex":
        aspect = math.exp(rng.uniform(0.0, math.log(max_aspect)))
        turn = rng.uniform(0.0, math.pi)
        ax, ay = math.sqrt(aspect) * np.cos(theta), np.sin(theta) / math.sqrt(aspect)
        x = ax * math.cos(turn) - ay * math.sin(turn)
        y = ax * math.sin(turn) + ay * math.cos(turn)
    else:
        radius = rng.uniform(_STAR_INNER, 1.0, corners)
        x, y = radius * np.cos(theta), radius * np.sin(theta)
    # Shoelace area of the unit shape, then scaled to the area asked for.
    unit_area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    scale = math.sqrt(area / unit_area)
    return Polygon(list(zip((center[0] + scale * x).tolist(), (center[1] + scale * y).tolist(),
                            strict=True)), id=ident)  # fmt: skip


def _moved(o: Obstacle, to: np.ndarray) -> Obstacle:
    """``o`` translated so that its centre is at ``to``; a lattice shape to whole units."""
    if isinstance(o, Circle):
        return Circle((float(to[0]), float(to[1])), o.radius, id=o.id)
    if isinstance(o, Rectangle):
        return Rectangle((float(to[0]), float(to[1])), o.size, o.angle, id=o.id)
    shift = to - np.asarray(o.center)
    if all(float(v).is_integer() for v in o.points.ravel()):
        shift = np.floor(shift + 0.5)
    return Polygon([tuple(v) for v in (o.points + shift).tolist()], id=o.id)


def _gap(o: Obstacle, p: np.ndarray) -> float:
    """Exact distance from the point ``p`` (2,) to the closed obstacle ``o`` (0 inside)."""
    if isinstance(o, Polygon):
        xs, ys = o.points.T.tolist()
        return polygon_gap_at(float(p[0]), float(p[1]), 0.0, 0.0, xs, ys, 0, len(xs))[0]
    if isinstance(o, Circle):
        cos, sin, radius, half = 1.0, 0.0, o.radius, (0.0, 0.0)
    else:
        (cos, sin), radius, half = o.axes[0].tolist(), 0.0, (o.size[0] / 2, o.size[1] / 2)
    gap = point_gaps(
        p, np.array([o.center], dtype=float), np.array([isinstance(o, Circle)]),
        np.array([radius]), np.array([half], dtype=float), np.array([cos]), np.array([sin]),
    )  # fmt: skip
    return max(float(gap[0]), 0.0)


def _draw_polygons(
    rng: np.random.Generator,
    bounds: tuple[float, float, float, float],
    n: int,
    kinds: tuple[str, ...],
    total_area: float,
    size_spread: float,
    max_aspect: float,
    ends: np.ndarray,
    clearance: float,
) -> list[Obstacle] | None:
    """One draw of ``n`` obstacles of ``kinds`` clear of ``ends`` (2, 2), or None (crowded)."""
    if n == 0:
        return []
    kind = np.array(kinds)[rng.integers(len(kinds), size=n)]
    linear = rng.uniform(1.0, size_spread, n)
    linear *= math.sqrt(total_area / float(np.sum(linear * linear)))
    low, high = np.array(bounds[:2]), np.array(bounds[2:])
    centers = rng.uniform(low, high, (n, 2))
    obstacles: list[Obstacle] = []
    for k in range(n):
        area = float(linear[k] ** 2)
        if kind[k] == "circle":
            c = centers[k]
            obstacles.append(Circle((float(c[0]), float(c[1])), linear[k] / math.sqrt(math.pi),
                                    id=f"c{k}"))  # fmt: skip
        elif kind[k] == "rectangle":
            aspect = math.exp(rng.uniform(0.0, math.log(max_aspect)))
            size = (linear[k] * math.sqrt(aspect), linear[k] / math.sqrt(aspect))
            obstacles.append(Rectangle(tuple(centers[k].tolist()), size,
                                       float(rng.uniform(0.0, 180.0)), id=f"r{k}"))  # fmt: skip
        elif kind[k] in _LATTICE_RINGS:
            obstacles.append(_lattice_polygon(rng, str(kind[k]), area, centers[k], f"p{k}"))
        else:
            obstacles.append(
                _radial_polygon(rng, str(kind[k]), area, centers[k], max_aspect, f"p{k}")
            )
    for _ in range(_KEEP_OUT_ROUNDS):
        crowd = [k for k, o in enumerate(obstacles) if min(_gap(o, p) for p in ends) < clearance]
        if not crowd:
            return obstacles
        for k in crowd:
            obstacles[k] = _moved(obstacles[k], rng.uniform(low, high))
    return None


def random_polygon_world(
    bounds: Sequence[float],
    n_obstacles: int,
    seed: int,
    *,
    coverage: float = DEFAULT_COVERAGE,
    kinds: Sequence[str] = POLYGON_KINDS,
    size_spread: float = DEFAULT_SIZE_SPREAD,
    max_aspect: float = DEFAULT_MAX_ASPECT,
    margin: float | None = None,
    clearance: float | None = None,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    name: str | None = None,
) -> World:
    """A seeded random world of simple polygons (circles, rectangles if asked), path proved.

    Drawn as :func:`random_world` draws (kinds, sizes from the coverage, centres uniform over
    the bounds, overlaps and the border allowed, obstacles crowding the start or goal moved,
    one seed stream an attempt), and proved by :func:`free_space_connects` with the
    obstacles grown by :data:`PROOF_GROWTH_FRACTION` world sizes: exact for polygons and
    rectangles.

    Parameters
    ----------
    bounds : (4,) float or (2,) float
        ``(xmin, ymin, xmax, ymax)``, or ``(width, height)`` from the origin.
    n_obstacles : int
        Random obstacles, >= 0; ids ``p<k>`` (polygons), ``c<k>``, ``r<k>``, ``k`` the index
        among them.
    seed : int
        >= 0; attempt ``a`` draws from ``SeedSequence(seed, spawn_key=(a,))``.
    coverage : float
        Expected covered fraction of the bounds, in [0, 1) (the module notes); each convex
        or star-shaped polygon has exactly its drawn area, an L or U shape on whole units
        about it.
    kinds : sequence of {"convex", "star", "ell", "you", "circle", "rectangle"}
        Each obstacle's kind, drawn uniformly from these. ``"convex"``: 5-12 corners on an
        ellipse of aspect ratio up to ``max_aspect``, turned at random. ``"star"``: 5-12
        corners at sorted random angles and radii in [0.3, 1] about a centre (star-shaped,
        mostly not convex). ``"ell"``, ``"you"``: axis-aligned L (five cells) and U (seven
        cells) shapes, every lattice point of a side a vertex (collinear corners), turned
        by a multiple of 90 degrees; on whole units when a cell is at least one.
    size_spread : float
        >= 1: linear sizes ``sqrt(area)`` uniform in ``[m, size_spread * m]``.
    max_aspect : float
        >= 1: ellipses' and rectangles' side ratios, log-uniform in ``[1, max_aspect]``.
    margin, clearance : float, optional
        As :func:`random_world`: the start and goal ``margin`` in from their corners, every
        obstacle at least ``clearance`` from them (distances exact).
    max_attempts : int
        Seed streams tried, >= 1.
    name : str, optional
        Default ``polygons-<W>x<H>-n<n>-s<seed>``, with ``-a<attempt>`` after a redraw.

    Returns
    -------
    World

    Raises
    ------
    ParameterError
        For a value outside the ranges above.
    WorldGenerationError
        When no attempt gave a proved path.

    Examples
    --------
    >>> w = random_polygon_world((130, 90), 12, seed=2)
    >>> w.name, w.start, w.goal, {o.kind for o in w.obstacles}
    ('polygons-130x90-n12-s2', (5.0, 5.0), (125.0, 85.0), {'polygon'})
    """
    b = _bounds4(bounds)
    n = check_int("n_obstacles", n_obstacles, 0, MAX_OBSTACLES)
    seed = check_int("seed", seed, 0, 2**64 - 1)
    coverage = check_above("coverage", coverage, 0.0, strict=False)
    if coverage >= 1:
        raise ParameterError(f"coverage: must be in [0, 1), got {coverage!r}")
    known = POLYGON_KINDS + _KINDS
    kinds = tuple(kinds)
    if not kinds or any(k not in known for k in kinds):
        raise ParameterError(f"kinds: must be a non-empty subset of {known}, got {kinds!r}")
    size_spread = check_above("size_spread", size_spread, 1.0, strict=False, high=MAX_RATIO)
    max_aspect = check_above("max_aspect", max_aspect, 1.0, strict=False, high=MAX_RATIO)
    max_attempts = check_int("max_attempts", max_attempts, 1)
    start, goal, clearance = _ends(b, margin, clearance)
    width, height = b[2] - b[0], b[3] - b[1]
    total_area = -math.log1p(-coverage) * width * height
    base = name if name is not None else f"polygons-{width:g}x{height:g}-n{n}-s{seed}"
    growth = PROOF_GROWTH_FRACTION * world_size(b)
    ends = np.array([start, goal])
    for attempt in range(max_attempts):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(attempt,)))
        drawn = _draw_polygons(
            rng, b, n, kinds, total_area, size_spread, max_aspect, ends, clearance
        )
        if drawn is None:
            continue
        label = base if attempt == 0 or name is not None else f"{base}-a{attempt}"
        world = World(b, start, goal, tuple(drawn), name=label)
        if free_space_connects(world, growth):
            return world
    raise WorldGenerationError(
        f"random_polygon_world: no free path proved from start {start} to goal {goal} in "
        f"{max_attempts} attempt(s) (seed {seed}, n_obstacles {n}, coverage {coverage:g}, "
        f"kinds {kinds}): lower the coverage or raise max_attempts"
    )


def scale_world(name: str, seed: int = 0, **options: object) -> World:
    """A world of the scale family :data:`SCALE_WORLDS` by name.

    Parameters
    ----------
    name : str
        A key of :data:`SCALE_WORLDS`, e.g. ``"random-10000-n2000"``.
    seed : int
    **options
        Keyword arguments of :func:`random_world`.

    Returns
    -------
    World
    """
    try:
        bounds, n = SCALE_WORLDS[name]
    except KeyError:
        raise ParameterError(
            f"scale world: unknown name {name!r}; known: {', '.join(SCALE_WORLDS)}"
        ) from None
    return random_world(bounds, n, seed, **options)  # type: ignore[arg-type]


def write_random_world(
    path: str | Path, bounds: Sequence[float], n_obstacles: int, seed: int, **options: object
) -> World:
    """Generate :func:`random_world` and save it to ``path`` (TOML, or JSON for ``.json``).

    Returns
    -------
    World
        The world written; :func:`pgpp_geo.io.worldfile.load_world` reads back an equal one.
    """
    world = random_world(bounds, n_obstacles, seed, **options)  # type: ignore[arg-type]
    save_world(world, path)
    return world
