"""Time the on-demand raster on a paper-sized grid against shapely, and its window lookups.

Run from the repository root::

    .venv/bin/python benchmarks/bench_raster.py [--world worlds/paper/combination.toml]

Prints, for the 131 x 91 cells of a 130 x 90 world: the time to rasterise every tile
(conservative mode, fresh raster each run), two shapely baselines in the same process (a
shapely box per cell queried one at a time against the world's STRtree, and one vectorised
STRtree query over all the boxes), the ratios, how many cells each baseline disagrees with
(shapely circles are inscribed polygons, so it misses some grazing cells), and the median
cost of one 21 x 21 ``blocked_window`` call and of ``blocked`` on 1,000 cells once tiles exist.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
import shapely

from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world


def median_seconds(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def cell_boxes(raster: Raster) -> np.ndarray:
    """Shapely box of every cell square, (nx * ny,) in row-major (i, j) order."""
    nx, ny = raster.shape
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    centres = raster.cell_centers(np.stack([ii.ravel(), jj.ravel()], axis=1))
    h = raster.cell_size / 2
    x, y = centres[:, 0], centres[:, 1]
    return shapely.box(x - h, y - h, x + h, y + h)


def shapely_per_cell(world: World, raster: Raster) -> np.ndarray:
    """Baseline: one STRtree intersects query per cell box, (nx, ny) bool."""
    boxes = cell_boxes(raster)
    tree = world.tree
    hits = np.array([tree.query(b, predicate="intersects").size > 0 for b in boxes])
    return hits.reshape(raster.shape)


def shapely_vectorised(world: World, raster: Raster) -> np.ndarray:
    """Baseline: one STRtree intersects query over all cell boxes at once, (nx, ny) bool."""
    boxes = cell_boxes(raster)
    cells, _ = world.tree.query(boxes, predicate="intersects")
    hits = np.zeros(len(boxes), dtype=bool)
    hits[cells] = True
    return hits.reshape(raster.shape)


def window_cost_us(raster: Raster, rng: np.random.Generator, calls: int) -> float:
    """Median microseconds of a 21 x 21 window around random in-grid cells."""
    nx, ny = raster.shape
    centres = np.stack([rng.integers(0, nx, calls), rng.integers(0, ny, calls)], axis=1).tolist()
    times = []
    for i, j in centres:
        t0 = time.perf_counter_ns()
        raster.blocked_window(i - 10, j - 10, i + 10, j + 10)
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="worlds/paper/combination.toml")
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    world = load_world(args.world)
    rng = np.random.default_rng(0)

    exact = Raster(world).dense()
    t_tiles = median_seconds(lambda: Raster(world).dense(), args.repeats)
    t_center = median_seconds(lambda: Raster(world, mode="center").dense(), args.repeats)
    t_loop = median_seconds(lambda: shapely_per_cell(world, Raster(world)), 3)
    t_vec = median_seconds(lambda: shapely_vectorised(world, Raster(world)), args.repeats)
    loop_diff = int((shapely_per_cell(world, Raster(world)) != exact).sum())
    vec_diff = int((shapely_vectorised(world, Raster(world)) != exact).sum())

    nx, ny = exact.shape
    print(f"world {args.world}: {len(world.obstacles)} obstacles, grid {nx} x {ny}")
    print(f"  raster, all {Raster(world).dense().size} cells via tiles (conservative)")
    print(f"    {t_tiles * 1e3:8.3f} ms   (centre mode {t_center * 1e3:.3f} ms)")
    print(
        f"  shapely box per cell, one query each: {t_loop * 1e3:8.2f} ms"
        f"   ratio {t_loop / t_tiles:6.1f}x   cells disagreeing {loop_diff}"
    )
    print(
        f"  shapely boxes, one vectorised query:  {t_vec * 1e3:8.2f} ms"
        f"   ratio {t_vec / t_tiles:6.1f}x   cells disagreeing {vec_diff}"
    )

    for label, limit in (("flat lookup array", 4_000_000), ("dict tile store", 0)):
        raster = Raster(world, dense_limit=limit)
        raster.dense()
        window_us = window_cost_us(raster, rng, 5000)
        cells = np.stack([rng.integers(0, nx, 1000), rng.integers(0, ny, 1000)], axis=1)
        cells_us = median_seconds(lambda r=raster, c=cells: r.blocked(c), 2000) * 1e6
        print(
            f"  {label}: 21 x 21 blocked_window median {window_us:6.1f} us,"
            f" blocked(1000 cells) median {cells_us:6.1f} us"
        )


if __name__ == "__main__":
    main()
