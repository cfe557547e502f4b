"""Time the fcl segment checks against a pure shapely/numpy exact check, in one process.

Run from the repository root::

    .venv/bin/python benchmarks/bench_collision.py [--obstacles 10] [--segments 5000] [--seed 0]

Builds a 100 x 100 world of random circles and rotated rectangles, then times, per segment
(median over all segments, microseconds), for two segment mixes: "short" (length <= 5, what
planners ask) and "long" (both ends uniform over the world):

- ``segment_free``: fcl broad phase + first-hit collide (the planners' fast path);
- ``validate``: ``CollisionChecker.validate`` on the two-point path (all ids, first contact,
  exact clearance), and the mean per segment of one polyline made of the same segments;
- the baseline: an exact shapely/numpy check (numpy segment-circle distance, shapely
  ``intersects`` on prepared rectangle polygons), and the same plus the distance to every
  obstacle (what ``validate`` also reports).

It also counts the segments on which the fcl and baseline verdicts differ.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
import shapely
from shapely.geometry import LineString

from pgpp_geo import Circle, Rectangle, World
from pgpp_geo.geometry.collision import CollisionChecker


def random_world(rng: np.random.Generator, n: int) -> World:
    obstacles = []
    for k in range(n):
        centre = tuple(rng.uniform(10, 90, 2))
        if k % 2:
            obstacles.append(Circle(centre, rng.uniform(3, 10)))
        else:
            size = tuple(rng.uniform(4, 20, 2))
            obstacles.append(Rectangle(centre, size, rng.uniform(-90, 90)))
    return World((0, 0, 100, 100), (1, 1), (99, 99), tuple(obstacles))


class ShapelyReference:
    """Exact check without fcl: numpy for circles, shapely polygons for rectangles."""

    def __init__(self, world: World) -> None:
        circles = [o for o in world.obstacles if isinstance(o, Circle)]
        self.centres = np.array([c.center for c in circles]).reshape(-1, 2)
        self.radii = np.array([c.radius for c in circles])
        self.polys = [o.to_shapely() for o in world.obstacles if isinstance(o, Rectangle)]
        for p in self.polys:
            shapely.prepare(p)
        self.bounds = world.bounds

    def _circle_gaps(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = b - a
        dd = d @ d
        rel = self.centres - a
        t = np.clip(rel @ d / dd, 0, 1) if dd else np.zeros(len(rel))
        return np.hypot(*(a + t[:, None] * d - self.centres).T) - self.radii

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        xmin, ymin, xmax, ymax = self.bounds
        if not all(xmin <= p[0] <= xmax and ymin <= p[1] <= ymax for p in (a, b)):
            return False
        if np.any(self._circle_gaps(a, b) <= 0):
            return False
        line = LineString([a, b])
        return not any(p.intersects(line) for p in self.polys)

    def verdict_and_clearance(self, a: np.ndarray, b: np.ndarray) -> tuple[bool, float]:
        line = LineString([a, b])
        gaps = [*np.maximum(self._circle_gaps(a, b), 0), *(p.distance(line) for p in self.polys)]
        return self.segment_free(a, b), min(gaps)


def per_call_us(fn: Callable[[np.ndarray, np.ndarray], object], segs: np.ndarray) -> float:
    """Median wall time of one ``fn(a, b)`` over the (k, 2, 2) segments, microseconds."""
    times = []
    for a, b in segs:
        t0 = time.perf_counter_ns()
        fn(a, b)
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--obstacles", type=int, default=10)
    parser.add_argument("--segments", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    world = random_world(rng, args.obstacles)
    checker = CollisionChecker(world)
    ref = ShapelyReference(world)

    starts = rng.uniform(0, 100, (1, 2))
    step = rng.uniform(0, 5, args.segments)[:, None] * np.array(
        [(np.cos(t), np.sin(t)) for t in rng.uniform(0, 2 * np.pi, args.segments)]
    )
    # Short: a random walk of steps <= 5, folded back into the world at its walls.
    walk = starts[0] + np.cumsum(np.vstack([np.zeros(2), step]), axis=0)
    walk = 100 - np.abs(100 - np.mod(walk, 200))
    long_points = rng.uniform(0, 100, (args.segments + 1, 2))
    mixes = {
        "short": np.stack([walk[:-1], walk[1:]], axis=1),
        "long": np.stack([long_points[:-1], long_points[1:]], axis=1),
    }
    print(
        f"{args.obstacles} obstacles, {args.segments} segments per mix, seed {args.seed}; "
        "median microseconds per segment"
    )
    for name, segs in mixes.items():
        free = per_call_us(checker.segment_free, segs)
        validate = per_call_us(lambda a, b: checker.validate(np.stack([a, b])), segs)
        polyline = np.vstack([segs[:, 0], segs[-1:, 1]])  # the same segments, chained
        t0 = time.perf_counter()
        checker.validate(polyline)
        chain = (time.perf_counter() - t0) / (len(polyline) - 1) * 1e6
        base_free = per_call_us(ref.segment_free, segs)
        base_full = per_call_us(ref.verdict_and_clearance, segs)
        differ = sum(checker.segment_free(a, b) != ref.segment_free(a, b) for a, b in segs)
        blocked = sum(not checker.segment_free(a, b) for a, b in segs)
        print(f"\n[{name}] {blocked} of {len(segs)} segments blocked; verdicts differ: {differ}")
        print(f"  segment_free (fcl)                   {free:8.1f} us")
        print(f"  shapely/numpy verdict                {base_free:8.1f} us")
        print(f"  validate, 2-point path               {validate:8.1f} us")
        print(f"  validate, per segment of a polyline  {chain:8.1f} us (mean)")
        print(f"  shapely/numpy verdict + clearance    {base_full:8.1f} us")
        print(
            f"  ratios baseline / fcl: verdict {base_free / free:.2f}, "
            f"with clearance {base_full / validate:.2f} (2-point), "
            f"{base_full / chain:.2f} (polyline)"
        )


if __name__ == "__main__":
    main()
