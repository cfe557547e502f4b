"""Peak memory of a PGPP plan as the world grows around the same obstacles, as ratios.

The same start, goal and obstacles are placed in bounds from the paper's 130 x 90 up to
1e6 x 1e6 (7e11 cells), on the paper's unit grid (``cell_size="unit"``; "auto" would make
the cells grow with the bounds). The raster computes only the tiles the plant touches, and
the plant keeps a window of the grid around itself, so the peak (tracemalloc, in the same
process, after a warm-up plan) should not grow with the bounds; the one exception is by
design: grids of up to 4e6 cells keep a flat int8 lookup array (at most 4 MB) for speed, so
a 1000-wide world peaks higher than a huge one.

Usage: python benchmarks/bench_memory.py
"""

from __future__ import annotations

import tracemalloc

from pgpp_geo import Circle, Rectangle, World, plan_pgpp

OBSTACLES = (Circle((40, 40), 15), Circle((80, 60), 15), Rectangle((80, 20), (12, 20), 20))
SIZES = (130, 1_000, 100_000, 1_000_000)


def world(size: float) -> World:
    return World((0, 0, size, size * 90 / 130), (7, 7), (110, 71), OBSTACLES, name=f"{size}")


def peak_bytes(size: float) -> tuple[int, bool, int]:
    w = world(size)
    tracemalloc.start()
    result = plan_pgpp(w, seed=1, cell_size="unit")
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak, result.solved, result.extra["plant_cells"]


def main() -> None:
    plan_pgpp(world(130), seed=1, cell_size="unit")  # warm-up: imports and caches are not charged
    base, *_ = peak_bytes(SIZES[0])
    print("bounds (cells)          peak traced    ratio to 130 x 90   solved  plant cells")
    for size in SIZES:
        peak, solved, cells = peak_bytes(size)
        cells_total = size * size * 90 / 130
        print(
            f"{cells_total:14.3g}      {peak / 1e6:8.2f} MB     {peak / base:8.2f}"
            f"            {solved!s:6s}  {cells}"
        )


if __name__ == "__main__":
    main()
