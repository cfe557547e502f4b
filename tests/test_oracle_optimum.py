"""The optimum (pgpp_geo.baselines.optimum) against an oracle of its own: shapely's geometry.

The exact shortest path around closed obstacles has an infimum length ``L*``. The optimum
returns the shortest path around the obstacles grown by a margin ``m``, so its length lies in
``[L*, L*(grown by m)]``. Both ends are bracketed here by the shortest path in a polygonal
free space, which is a visibility graph over the free space's vertices (a straight segment
between two vertices is an edge when the closed free space covers it), searched by a small
Dijkstra of this file; nothing of the optimum's own kernels is used:

- from below, with *inscribed* polygons (a polygon inside each obstacle: the rectangle
  itself, a regular polygon on the circle): fewer obstacles, so ``L_in <= L*``;
- from above, with *circumscribed* polygons of the obstacles grown by the margin (the
  rectangle grown by ``m`` and a hair, a regular polygon around the circle of radius
  ``r + m`` and a hair): a path around them avoids the grown shapes, so the optimum on the
  grown shapes is no longer, ``length <= L_out``.

Rectangles are exact polygons, so on worlds of rectangles the bracket is as narrow as the
margin's effect (well under 1e-3 here): an optimum 1e-3 too long or too short fails. Circles
are polygons of :data:`SIDES` sides, a bracket of a few percent of an arc.

"No path" is confirmed by the free space's connected components (box minus the union of the
obstacles): start and goal in different components of the inscribed free space (the larger
one) means no path exists; in one component of the circumscribed free space (the smaller)
means one does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_oracle import (
    EPS_FRACTION,
    bracket,
    circumscribed,
    connected,
    free_space,
    inscribed,
    margin_of,
)
from shapely.geometry import LineString, Point

from pgpp_geo.baselines.optimum import plan_optimal, shortest_path
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.result import PlanStatus

SIZE = 40.0
MARGIN = margin_of(World((0, 0, SIZE, SIZE), (1, 1), (2, 2)))
EPS = EPS_FRACTION * SIZE


def random_world(seed: int, kinds: tuple[str, ...]) -> World:
    """4-9 random obstacles of ``kinds`` in 40 x 40; each pair overlaps or stands >= 2
    apart (no gap where the polygon's few-percent cut of a circle could decide)."""
    rng = np.random.default_rng(seed)
    ends = np.array([[1.0, 1.0], [39.0, 39.0]])
    obstacles: list = []
    target = int(rng.integers(4, 10))
    while len(obstacles) < target:
        center = tuple(rng.uniform(4, 36, size=2))
        if rng.choice(kinds) == "circle":
            shape = Circle(center, float(rng.uniform(1, 6)), id=str(len(obstacles)))
        else:
            size = tuple(rng.uniform(1, 16, size=2))
            shape = Rectangle(center, size, float(rng.uniform(0, 180)), id=str(len(obstacles)))
        far = shape.to_shapely().buffer(2.5)
        if far.contains(Point(ends[0])) or far.contains(Point(ends[1])):
            continue
        gaps = [shape.to_shapely().distance(o.to_shapely()) for o in obstacles]
        if not any(0 < g < 2 for g in gaps):
            obstacles.append(shape)
    return World((0, 0, SIZE, SIZE), tuple(ends[0]), tuple(ends[1]), tuple(obstacles))


def check_bracketed(world: World, slack: float) -> tuple[float, float, float]:
    low, high = bracket(world)
    path, length = shortest_path(world, margin=MARGIN)
    assert math.isfinite(low) == math.isfinite(high), "a gap the polygons decide"
    if math.isinf(low):
        assert path is None and math.isinf(length)
        return low, length, high
    assert path is not None
    assert low - EPS <= length <= high + EPS, (low, length, high)
    assert high - low <= slack, (low, high)
    # The polyline follows the exact length (arcs by circumscribed pieces, a hair longer).
    polyline = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert length - EPS <= polyline <= length + 1e-5 * SIZE
    return low, length, high


@pytest.mark.parametrize("seed", range(8))
def test_optimum_on_rectangles_is_bracketed_to_a_thousandth(seed: int) -> None:
    """Rectangles are their own polygons: the bracket is the margin's width only."""
    check_bracketed(random_world(seed, ("rectangle",)), slack=5e-4)


@pytest.mark.parametrize("seed", range(8))
def test_optimum_with_circles_is_bracketed(seed: int) -> None:
    """Circles as 48-gons: within 1 % of the length (an arc's polygon cut)."""
    low, _, high = check_bracketed(random_world(100 + seed, ("circle", "rectangle")), slack=1.0)
    if math.isfinite(low):
        assert high <= 1.01 * low


def walled(gap: float, seed: int) -> World:
    """The goal in a box of four walls, one of them with an opening ``gap`` wide (closed
    for 0: the walls overlap at the corners), turned by a random angle."""
    rng = np.random.default_rng(seed)
    theta = float(rng.uniform(0, 360))
    c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))

    def turned(x: float, y: float) -> tuple[float, float]:
        return (20 + c * x - s * y, 20 + s * x + c * y)

    half, t = 6.0, 1.0  # inner half width, wall thickness
    walls = [
        Rectangle(turned(0, half + t / 2), (2 * half + 2 * t, t), theta, id="n"),
        Rectangle(turned(-half - t / 2, 0), (t, 2 * half + 2 * t), theta, id="w"),
        Rectangle(turned(half + t / 2, 0), (t, 2 * half + 2 * t), theta, id="e"),
    ]
    if gap == 0:
        walls.append(Rectangle(turned(0, -half - t / 2), (2 * half + 2 * t, t), theta, id="s"))
    else:  # the south wall in two pieces, the opening between them
        piece = half + t - gap / 2
        for side, k in ((-1, "s1"), (1, "s2")):
            x = side * (gap / 2 + piece / 2)
            walls.append(Rectangle(turned(x, -half - t / 2), (piece, t), theta, id=k))
    goal = turned(float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
    return World((0, 0, SIZE, SIZE), (2, 2), goal, tuple(walls))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("gap", [0.0, 0.05, 1.5])
def test_no_path_is_confirmed_by_the_free_spaces_components(gap: float, seed: int) -> None:
    world = walled(gap, seed)
    inside = free_space(world, [inscribed(o) for o in world.obstacles])
    outside = free_space(world, [circumscribed(o, 2 * MARGIN) for o in world.obstacles])
    result = plan_optimal(world)
    if not connected(world, inside):  # no path, even around smaller obstacles
        assert gap == 0
        assert result.status is PlanStatus.NO_PATH, result.status
        assert shortest_path(world) == (None, math.inf)
    else:
        assert connected(world, outside), "a gap the polygons decide"
        assert result.status is PlanStatus.SOLVED, result.status
        check_bracketed(world, slack=5e-4)


@pytest.mark.parametrize("seed", range(12))
def test_random_worlds_components_agree_with_the_optimum(seed: int) -> None:
    """The optimum says "no path" exactly where the free space's components do."""
    world = random_world(200 + seed, ("circle", "rectangle", "rectangle"))
    inside = free_space(world, [inscribed(o) for o in world.obstacles])
    outside = free_space(world, [circumscribed(o, 2 * MARGIN) for o in world.obstacles])
    solvable = connected(world, inside)
    assert solvable == connected(world, outside), "a gap the polygons decide"
    status = plan_optimal(world).status
    assert status is (PlanStatus.SOLVED if solvable else PlanStatus.NO_PATH)


def test_the_bracket_sees_a_known_detour() -> None:
    """Sanity of the oracle itself: around one square, the closed form."""
    world = World((0, 0, SIZE, SIZE), (5, 20), (35, 20), (Rectangle((20, 20), (10, 10)),))
    low, high = bracket(world)
    expected = 2 * math.hypot(10, 5) + 10  # to a corner, along the side, to the goal
    assert low == pytest.approx(expected, abs=1e-9)
    assert expected < high < expected + 4 * MARGIN
    assert LineString([world.start, world.goal]).crosses(inscribed(world.obstacles[0]))
