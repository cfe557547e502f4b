"""Indexed validation against shapely on worlds of 300-2,000 obstacles.

From :data:`pgpp_geo.geometry.collision.INDEX_MIN_SITES` obstacles (and enough segment-obstacle
pairs) the checker takes each segment's candidates from an index and fcl's broad phase; the
tests of tests/test_collision.py compare that with a brute force of the checker's own
functions, and with shapely on at most 10 obstacles. Here shapely alone decides, on random
segments through large worlds: each segment's verdict, the obstacles it touches, the first
contact along it, the obstacles closer than the clearance and the smallest distance, to
1e-9 of the world's size. The rectangles' corners are computed here from their centre, size
and angle, the circles are exact (a distance to the centre, not a polygon).

A pair whose answer rounding could decide (a distance within 1e-9 of the world's size of 0
or of the clearance) is left out of the comparison; there are a few in a hundred thousand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon

from pgpp_geo.geometry.collision import INDEX_MIN_PAIRS, INDEX_MIN_SITES, CollisionChecker
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World

SIZE = 1000.0
EPS = 1e-9 * SIZE


def scene(n: int, seed: int) -> World:
    """``n`` random circles and rotated rectangles over a 1000 x 1000 world (about a fifth
    of it covered; overlaps allowed)."""
    rng = np.random.default_rng(seed)
    scale = math.sqrt(0.2 * SIZE * SIZE / n / math.pi)
    obstacles: list = []
    for k in range(n):
        center = tuple(rng.uniform(0, SIZE, 2))
        if rng.random() < 0.5:
            obstacles.append(Circle(center, float(scale * rng.uniform(0.5, 1.5)), id=f"c{k}"))
        else:
            size = tuple(scale * rng.uniform(0.6, 2.4, 2))
            obstacles.append(Rectangle(center, size, float(rng.uniform(-180, 180)), id=f"r{k}"))
    return World((0, 0, SIZE, SIZE), (0, 0), (SIZE, SIZE), tuple(obstacles))


def corners(r: Rectangle) -> np.ndarray:
    t = math.radians(r.angle)
    u, v = np.array([math.cos(t), math.sin(t)]), np.array([-math.sin(t), math.cos(t)])
    w, h = r.size[0] / 2, r.size[1] / 2
    c = np.asarray(r.center, float)
    return np.array([c - w * u - h * v, c + w * u - h * v, c + w * u + h * v, c - w * u + h * v])


def walk(world: World, seed: int, steps: int) -> np.ndarray:
    """A random walk inside the bounds: segments of a few obstacle sizes."""
    rng = np.random.default_rng(seed)
    points = np.cumsum(np.vstack([rng.uniform(100, 900, 2), rng.normal(0, 25, (steps, 2))]), 0)
    return np.clip(points, 0, SIZE)


class Shapely:
    """Every segment-obstacle pair: signed distance (negative: how deep a circle is cut),
    touching, gap, and which answers rounding could decide."""

    def __init__(self, world: World, path: np.ndarray, clearance: float) -> None:
        self.ids = np.array(world.obstacle_ids)
        segs = shapely.linestrings(np.stack([path[:-1], path[1:]], axis=1))
        self.segs = segs
        is_circle = np.array([isinstance(o, Circle) for o in world.obstacles])
        self.circles = [o for o in world.obstacles if isinstance(o, Circle)]
        n = len(world.obstacles)
        touch = np.zeros((len(segs), n), bool)
        gap = np.zeros((len(segs), n))
        unsure = np.zeros((len(segs), n), bool)
        ci, ri = np.flatnonzero(is_circle), np.flatnonzero(~is_circle)
        centres = shapely.points([world.obstacles[k].center for k in ci])
        radii = np.array([world.obstacles[k].radius for k in ci])
        d = shapely.distance(segs[:, None], centres[None, :]) - radii[None, :]
        touch[:, ci], gap[:, ci], unsure[:, ci] = d <= 0, np.maximum(d, 0), np.abs(d) <= EPS
        self.polys = {k: Polygon(corners(world.obstacles[k])) for k in ri}
        polys = np.array([self.polys[k] for k in ri], dtype=object)
        inner = shapely.buffer(polys, -EPS, join_style="mitre")
        meets = shapely.intersects(segs[:, None], polys[None, :])
        deep = shapely.intersects(segs[:, None], inner[None, :])
        g = shapely.distance(segs[:, None], polys[None, :])
        touch[:, ri], gap[:, ri] = meets, np.where(meets, 0.0, g)
        unsure[:, ri] = (meets & ~deep) | (~meets & (g <= EPS))
        if clearance > 0:
            unsure |= ~touch & (np.abs(gap - clearance) <= EPS)
        self.world, self.path, self.touch, self.gap, self.unsure = world, path, touch, gap, unsure
        self.clearance = clearance

    def entry(self, i: int, k: int) -> float:
        """Where along segment i (0 to 1) it first meets obstacle k."""
        a, b = self.path[i], self.path[i + 1]
        d = b - a
        o = self.world.obstacles[k]
        if isinstance(o, Circle):
            f = a - np.asarray(o.center)
            qa, qb, qc = d @ d, 2 * f @ d, f @ f - o.radius**2
            if qc <= 0:
                return 0.0
            return (-qb - math.sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)
        seg = LineString([a, b])
        if self.polys[k].covers(Point(a)):
            return 0.0
        cut = seg.intersection(self.polys[k])
        return min(seg.project(Point(p)) for p in shapely.get_coordinates(cut)) / seg.length


@pytest.mark.parametrize("clearance", [0.0, 2.0])
@pytest.mark.parametrize(("n", "seed"), [(300, 0), (900, 1), (2000, 2)])
def test_indexed_validation_agrees_with_shapely(n: int, seed: int, clearance: float) -> None:
    world = scene(n, seed)
    path = walk(world, seed, 160)
    segments = len(path) - 1
    # The indexed route: enough obstacles, and enough pairs for the index to pay.
    assert n >= INDEX_MIN_SITES and segments * n > INDEX_MIN_PAIRS
    got = CollisionChecker(world).validate(path, clearance)
    ref = Shapely(world, path, clearance)
    assert ref.unsure.sum() <= 1e-4 * ref.unsure.size + 2
    collisions = {h.segment: h for h in got.hits if h.kind == "collision"}
    near = {h.segment: h for h in got.hits if h.kind == "clearance"}
    assert not [h for h in got.hits if h.kind == "bounds"]
    index = {oid: k for k, oid in enumerate(world.obstacle_ids)}
    hit_segments = 0
    for i in range(segments):
        sure = ~ref.unsure[i]
        expected = set(ref.ids[ref.touch[i] & sure])
        hit = collisions.get(i)
        ids = set(hit.obstacle_ids) if hit else set()
        assert ids - set(ref.ids[~sure]) == expected, i
        if hit is not None and ids == expected:
            hit_segments += 1
            first = min(ref.entry(i, index[oid]) for oid in ids)
            a, b = path[i], path[i + 1]
            assert np.hypot(*(np.asarray(hit.contact) - (a + first * (b - a)))) <= 1e-6 * SIZE
        if clearance > 0:
            closer = ~ref.touch[i] & (ref.gap[i] < clearance)
            expected = set(ref.ids[closer & sure])
            hit = near.get(i)
            ids = set(hit.obstacle_ids) if hit else set()
            assert ids - set(ref.ids[~sure]) == expected, i
            if hit is not None:
                assert hit.distance == pytest.approx(ref.gap[i][closer].min(), abs=EPS)
    # A real mix: many segments hit, many do not.
    assert segments / 10 < hit_segments < segments * 0.9
    assert got.min_clearance == pytest.approx(ref.gap.min(), abs=EPS)
    assert got.valid == (not ref.touch.any() and (ref.gap >= clearance).all())
