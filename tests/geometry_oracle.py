"""Shapely oracles for the tests: free space as polygons, its shortest paths and components.

Independent of the code under test (no kernel of pgpp_geo.baselines.optimum or
pgpp_geo.geometry.collision):
shapely's overlay and predicates, a visibility graph over the free space's vertices (a
segment between two vertices is an edge when the closed free space covers it) and a small
Dijkstra. tests/test_oracle_optimum.py says how they bracket the optimum. Rectangles and
polygons are exact polygons here; circles are regular polygons inside or around them.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box

from pgpp_geo.baselines.optimum import MARGIN_FRACTION
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.shapes import Polygon as Ring
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import world_size

SIDES = 48
# Quarter-circle pieces of a polygon's grown corners in circumscribed(): few, so that the
# visibility graph stays small (the buffer is widened to hold the true arcs).
CORNER_QUAD_SEGS = 2
# Covering tests on the free space allow this much rounding (shapely's overlay output and
# the segment's own arithmetic), in world sizes.
EPS_FRACTION = 1e-9


def margin_of(world: World) -> float:
    """The optimum's default margin in ``world`` (pgpp_geo.baselines.optimum.MARGIN_FRACTION)."""
    return MARGIN_FRACTION * world_size(world.bounds)


def inscribed(o: Circle | Rectangle | Ring) -> Polygon:
    """A polygon inside ``o``: ``o`` itself for a rectangle or a polygon (exact)."""
    if isinstance(o, Rectangle):
        return Polygon(o.corners)
    if isinstance(o, Ring):
        return Polygon(o.vertices)
    t = 2 * math.pi * np.arange(SIDES) / SIDES
    return Polygon(np.column_stack([o.center[0] + o.radius * np.cos(t),
                                    o.center[1] + o.radius * np.sin(t)]))  # fmt: skip


def circumscribed(o: Circle | Rectangle | Ring, grow: float) -> Polygon:
    """A polygon holding ``o`` grown by ``grow`` (a rectangle: its sides pushed out by it).

    A polygon grown by a disk: shapely's buffer, widened so that its arcs' chords (inscribed)
    lie at ``grow`` at least.
    """
    if isinstance(o, Ring):
        widen = 1 / math.cos(math.pi / (4 * CORNER_QUAD_SEGS))
        return Polygon(o.vertices).buffer(grow * widen, quad_segs=CORNER_QUAD_SEGS)
    if isinstance(o, Rectangle):
        return Polygon(Rectangle(o.center, (o.size[0] + 2 * grow, o.size[1] + 2 * grow),
                                 o.angle).corners)  # fmt: skip
    # A regular polygon whose apothem is the grown radius.
    t = 2 * math.pi * np.arange(SIDES) / SIDES
    r = (o.radius + grow) / math.cos(math.pi / SIDES)
    return Polygon(np.column_stack([o.center[0] + r * np.cos(t), o.center[1] + r * np.sin(t)]))


def free_space(world: World, polygons: list[Polygon]):
    """The bounds minus the union of ``polygons``: a Polygon or MultiPolygon."""
    return box(*world.bounds).difference(shapely.union_all(polygons))


def vertices(space) -> np.ndarray:
    rings = []
    for part in getattr(space, "geoms", [space]):
        rings.append(np.asarray(part.exterior.coords)[:-1])
        rings.extend(np.asarray(hole.coords)[:-1] for hole in part.interiors)
    return np.vstack(rings) if rings else np.empty((0, 2))


def polygon_shortest(world: World, space) -> float:
    """Length of the shortest path from start to goal in the closed polygonal ``space``
    (inf when none): Dijkstra over its visibility graph."""
    nodes = np.vstack([world.start, world.goal, vertices(space)])
    n = len(nodes)
    covering = space.buffer(EPS_FRACTION * world_size(world.bounds))
    shapely.prepare(covering)
    i, j = np.triu_indices(n, 1)
    lines = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    ok = shapely.covers(covering, lines)
    i, j = i[ok], j[ok]
    w = np.hypot(*(nodes[i] - nodes[j]).T)
    graph: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for a, b, d in zip(i.tolist(), j.tolist(), w.tolist(), strict=True):
        graph[a].append((b, d))
        graph[b].append((a, d))
    best = [math.inf] * n
    best[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == 1:
            return d
        if d > best[u]:
            continue
        for v, step in graph[u]:
            if d + step < best[v]:
                best[v] = d + step
                heapq.heappush(heap, (d + step, v))
    return math.inf


def bracket(world: World) -> tuple[float, float]:
    """(L_in, L_out): the inscribed and circumscribed shortest path lengths."""
    low = polygon_shortest(world, free_space(world, [inscribed(o) for o in world.obstacles]))
    grow = margin_of(world) * (1 + 1e-6)
    high = polygon_shortest(
        world, free_space(world, [circumscribed(o, grow) for o in world.obstacles])
    )
    return low, high


def connected(world: World, space) -> bool:
    """Start and goal lie in one connected component of the closed ``space``."""
    parts = getattr(space, "geoms", [space])
    s, g = Point(world.start), Point(world.goal)
    return any(p.covers(s) and p.covers(g) for p in parts)
