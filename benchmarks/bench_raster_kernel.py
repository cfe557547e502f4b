"""The compiled raster tiles against the numpy path: the same bits, and how much faster.

Run from the repository root::

    .venv/bin/python benchmarks/bench_raster_kernel.py [--repeats 3]

For four random worlds (``random_world``, coverage 0.35, seed 5) and cell sizes, times
``Raster(world, cell).dense()`` on a fresh raster, best of ``--repeats``, with
``geometry/raster_kernel.py``'s prebuilt module and with the numpy path (the module hidden),
in one process, and says whether the two grids are equal cell for cell.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.geometry import raster_kernel
from pgpp_geo.geometry.raster import Raster

CASES = [
    ("130 x 90, 1000 small obstacles", (130.0, 90.0), 1000, 1.0),
    ("1000 x 1000, 200 obstacles", (1000.0, 1000.0), 200, 1.0),
    ("1000 x 1000, 200 obstacles", (1000.0, 1000.0), 200, 0.3),
    ("10000 x 10000, 2000 obstacles", (10000.0, 10000.0), 2000, 20.0),
]


def best_dense(world: object, cell: float, repeats: int) -> tuple[float, np.ndarray]:
    """The best wall time of a fresh raster's ``dense()``, and its grid."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        grid = Raster(world, cell).dense()  # type: ignore[arg-type]
        times.append(time.perf_counter() - t0)
    return min(times), grid.copy()


def main() -> int:
    """Print the table (see the module's docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    if not raster_kernel.load_filler():
        print("the compiled raster could not be built here")
        return 1
    compiled = raster_kernel.compiled_filler
    print("| world | cell | numpy | compiled | same bits |\n|---|---|---|---|---|")
    for label, size, n, cell in CASES:
        world = random_world(size, n, 5, coverage=0.35)
        fast, a = best_dense(world, cell, args.repeats)
        raster_kernel.compiled_filler = lambda: None  # type: ignore[assignment]
        slow, b = best_dense(world, cell, args.repeats)
        raster_kernel.compiled_filler = compiled
        print(f"| {label} | {cell:g} | {slow * 1e3:.1f} ms | {fast * 1e3:.1f} ms "
              f"| {np.array_equal(a, b)} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
