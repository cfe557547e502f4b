"""Point checks, path validation, RRTConnect and the exact optimum as the obstacles grow.

Run from the repository root::

    .venv/bin/python benchmarks/bench_checks.py [--counts 10,100,1000,2000] [--seed 0]
        [--rrt-seeds 5] [--optimum-counts 300,1000] [--circle-counts 1000,2000,2300]
        [--skip-optimum]

Worlds: 1000 x 1000, ``n`` random obstacles (half circles of radius 5-15, half rotated
rectangles of half-size 5-15) from a seeded generator, start and goal free; for the optimum
also 130 x 90 worlds of small circles (radius 0.2-0.8). Everything is measured in one
process, the indexed code beside a brute-force loop over every obstacle (what the code did
before the index), so the ratios hold on a shared, noisy machine:

- point check: one ``(x, y)`` through ``CollisionChecker.point_free`` (what OMPL's validity
  checker calls) against the loop of ``contains_points`` over every obstacle; median
  microseconds over 2000 random points;
- ``validate`` of a 300-segment random walk with clearance 0 and 5: wall time (median of 5,
  interleaved) and tracemalloc peak, against every segment x every obstacle in one call;
  the results must be equal (checked, to the bit). Under 256 obstacle sites (about 100
  obstacles) both columns run the same code: validate then takes every obstacle;
- OMPL RRTConnect + simplify with its default 1 s budget, a few seeds: solved and time, with
  the indexed point checker and with the brute-force one patched in;
- ``shortest_path`` (the exact optimum), each world in a fresh process: time, VmHWM before
  and after, candidate segments; beyond ``MAX_CANDIDATE_SEGMENTS`` the refusal. No before
  column: the dense version asked for 19.6 GiB at 1000 obstacles (MemoryError), and for
  2.78 GiB more after 63 s and 9.6 GB at 300 (ulimit -v 10 GB).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

from pgpp_geo import Circle, Rectangle, World
from pgpp_geo.geometry.collision import CollisionChecker, PathValidation, checker_for


def random_world(n: int, size: float = 1000.0, seed: int = 0) -> World:
    """``n`` circles and rotated rectangles, radius / half-size 5-15, start and goal free."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for k in range(n):
        centre = tuple(rng.uniform(0, size, 2))
        if k % 2:
            obstacles.append(Circle(centre, rng.uniform(5, 15)))
        else:
            half = rng.uniform(5, 15, 2)
            obstacles.append(Rectangle(centre, tuple(2 * half), rng.uniform(-90, 90)))
    ends = np.array([[0.01 * size, 0.01 * size], [0.99 * size, 0.99 * size]])
    free = [o for o in obstacles if not o.contains_points(ends).any()]
    return World((0, 0, size, size), tuple(ends[0]), tuple(ends[1]), tuple(free), f"random-{n}")


def small_circles(n: int, seed: int = 0) -> World:
    """``n`` circles of radius 0.2-0.8 in the paper's 130 x 90, start and goal free."""
    rng = np.random.default_rng(seed)
    obstacles = [
        Circle(tuple(rng.uniform((0, 0), (130, 90))), rng.uniform(0.2, 0.8)) for _ in range(n)
    ]
    ends = np.array([[2.0, 2.0], [128.0, 88.0]])
    free = [o for o in obstacles if not o.contains_points(ends).any()]
    return World((0, 0, 130, 90), (2, 2), (128, 88), tuple(free), f"small-circles-{n}")


def brute_point_free(world: World, xy: tuple[float, float]) -> bool:
    """The point check before the index: bounds, then every obstacle's contains_points."""
    p = np.asarray(xy, dtype=float).reshape(1, 2)
    free = world.in_bounds(p)
    for o in world.obstacles:
        free &= ~o.contains_points(p)
    return bool(free[0])


def brute_validate(checker: CollisionChecker, path: np.ndarray, clearance: float) -> PathValidation:
    """``validate`` before the index: one (segments x obstacles) call of the exact distances."""
    p = np.asarray(path, dtype=float)
    starts, ends = p[:-1], p[1:]
    columns = np.arange(len(checker.world.obstacles))
    gaps, ts = checker._gaps(starts, ends - starts)
    hits, min_clear = [], math.inf
    for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
        colliding = checker._colliding(a, b)
        seg_hits, seg_clear = checker._segment_hits(
            i, a, b, clearance, colliding, columns, gaps[i], ts[i]
        )
        hits += seg_hits
        min_clear = min(min_clear, seg_clear)
    hits.sort(key=lambda h: (h.segment, ["collision", "clearance", "bounds"].index(h.kind)))
    return PathValidation(
        not hits and min_clear >= clearance, tuple(hits), min_clear, clearance, len(p) - 1
    )


def median_us(fn: Callable[[tuple[float, float]], object], points: np.ndarray) -> float:
    times = []
    for x, y in points.tolist():
        t0 = time.perf_counter_ns()
        fn((x, y))
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / 1e3


def interleaved(
    fns: list[Callable[[], object]], rounds: int = 5
) -> list[tuple[float, float, object]]:
    """Per function: (median seconds over ``rounds``, the calls interleaved so that load on a
    shared machine hits all alike; tracemalloc peak MB of one more call; its result)."""
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(rounds):
        for fn, spent in zip(fns, times, strict=True):
            t0 = time.perf_counter()
            fn()
            spent.append(time.perf_counter() - t0)
    out = []
    for fn, spent in zip(fns, times, strict=True):
        tracemalloc.start()
        result = fn()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        out.append((statistics.median(spent), peak / 1e6, result))
    return out


def points_section(counts: list[int], seed: int) -> None:
    print("\n## Point check (CollisionChecker.point_free), median us per call")
    print("obstacles   indexed   brute force   brute / indexed   answers differ")
    rng = np.random.default_rng(seed + 1)
    for n in counts:
        world = random_world(n, seed=seed)
        checker = checker_for(world)
        points = rng.uniform(0, 1000, (2000, 2))
        checker.point_free(points[0])  # builds the grid
        fast = median_us(checker.point_free, points)
        slow = median_us(lambda xy, w=world: brute_point_free(w, xy), points[:500])
        differ = sum(checker.point_free(p) != brute_point_free(world, p) for p in points[:500])
        ratio = slow / fast
        print(f"{len(world.obstacles):9d}  {fast:8.1f}  {slow:12.1f}  {ratio:15.1f}  {differ:5d}")


def validate_section(counts: list[int], seed: int) -> None:
    print("\n## validate, 300-segment random walk: time (median of 5) and tracemalloc peak")
    print("obstacles  clearance   indexed ms    MB   brute ms      MB   time ratio  same")
    rng = np.random.default_rng(seed + 2)
    walk = np.cumsum(np.vstack([[500.0, 500.0], rng.normal(0, 20, (300, 2))]), 0).clip(0, 1000)
    for n in counts:
        world = random_world(n, seed=seed)
        checker = CollisionChecker(world)
        checker.validate(walk[:3])  # trees and polygons built lazily: not the path's cost
        for clearance in (0.0, 5.0):
            (t_fast, mb_fast, v_fast), (t_slow, mb_slow, v_slow) = interleaved(
                [
                    lambda c=clearance, ch=checker: ch.validate(walk, c),
                    lambda c=clearance, ch=checker: brute_validate(ch, walk, c),
                ]
            )
            print(
                f"{len(world.obstacles):9d}  {clearance:9.1f}  {t_fast * 1e3:11.1f}"
                f"  {mb_fast:5.1f}  {t_slow * 1e3:9.1f}  {mb_slow:6.1f}  {t_slow / t_fast:11.2f}"
                f"  {v_fast == v_slow}"
            )


def rrt_section(n: int, seeds: int, seed: int) -> None:
    from pgpp_geo.baselines.ompl_peers import ompl_available, plan_ompl_rrtconnect

    if not ompl_available():
        print("\n## RRTConnect: ompl is not installed, skipped")
        return
    world = random_world(n, seed=seed)
    print(
        f"\n## OMPL RRTConnect + simplify, {len(world.obstacles)} obstacles, default budget (1 s)"
    )
    print("checker      seed  status           time s  motion checks")
    checker = checker_for(world)
    indexed = checker.point_free
    for label in ("indexed", "brute force"):
        if label == "brute force":
            checker.point_free = lambda xy: brute_point_free(world, xy)  # type: ignore[method-assign]
        try:
            for s in range(seeds):
                r = plan_ompl_rrtconnect(world, seed=s)
                print(
                    f"{label:11s}  {s:4d}  {r.status.value:15s}  {r.time_s:6.2f}"
                    f"  {r.extra['motion_checks']:8d}"
                )
        finally:
            checker.point_free = indexed  # type: ignore[method-assign]


def _vmhwm_mb() -> float:
    """Peak resident set of this process so far (VmHWM), MB."""
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return math.nan


def _optimum_child(kind: str, n: int, seed: int) -> tuple[str, int, int, float, float, float, str]:
    """One shortest_path in a fresh process: name, obstacles, candidates, seconds, VmHWM
    before and after (MB), outcome."""
    from pgpp_geo.baselines.optimum import GraphTooLarge, candidate_segments, shortest_path

    world = random_world(n, seed=seed) if kind == "random" else small_circles(n, seed=seed)
    count = candidate_segments(world)
    before = _vmhwm_mb()
    t0 = time.perf_counter()
    try:
        _, length = shortest_path(world)
        outcome = f"{length:.2f}"
    except GraphTooLarge as exc:
        outcome = f"refused ({str(exc).split(';')[1].strip()})"
    elapsed = time.perf_counter() - t0
    return world.name, len(world.obstacles), count, elapsed, before, _vmhwm_mb(), outcome


def optimum_section(counts: list[int], circle_counts: list[int], seed: int) -> None:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    print("\n## shortest_path (exact optimum): one run each in a fresh process, VmHWM")
    print("world                obstacles  candidates   time s  RSS before  peak RSS  length")
    jobs = [("random", n) for n in counts] + [("circles", n) for n in circle_counts]
    spawn = multiprocessing.get_context("spawn")
    for kind, n in jobs:
        with ProcessPoolExecutor(max_workers=1, mp_context=spawn) as pool:
            name, m, count, elapsed, before, peak, outcome = pool.submit(
                _optimum_child, kind, n, seed
            ).result()
        print(
            f"{name:20s} {m:9d}  {count:10,d}  {elapsed:7.2f}  {before:7.0f} MB"
            f"  {peak:5.0f} MB  {outcome}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", default="10,100,1000,2000")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rrt-obstacles", type=int, default=1000)
    parser.add_argument("--rrt-seeds", type=int, default=5)
    parser.add_argument("--optimum-counts", default="300,1000")
    parser.add_argument("--circle-counts", default="1000,2000,2300")
    parser.add_argument("--skip-optimum", action="store_true")
    args = parser.parse_args()
    counts = [int(c) for c in args.counts.split(",")]
    points_section(counts, args.seed)
    validate_section(counts, args.seed)
    rrt_section(args.rrt_obstacles, args.rrt_seeds, args.seed)
    if not args.skip_optimum:
        optimum_section(
            [int(c) for c in args.optimum_counts.split(",")],
            [int(c) for c in args.circle_counts.split(",")],
            args.seed,
        )


if __name__ == "__main__":
    main()
