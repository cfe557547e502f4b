"""The raster's cost over polygon obstacles, against circles of the same places and sizes.

Run from the repository root::

    .venv/bin/python benchmarks/bench_polygon_raster.py [--repeats 3]

For random worlds of star-shaped polygons (sorted random angles and radii, ``--vertices``
of them a ring on average) and of circles at the same centres with the same outer radius,
times ``Raster(world, cell).dense()`` on a fresh conservative raster, best of ``--repeats``,
with ``geometry/raster_kernel.py``'s prebuilt module and with the numpy path (the module
hidden), and prints the time per 1000 cells near an obstacle (cells of the obstacles'
bounding boxes, counted with multiplicity: the cells the tests visit) and whether the two
paths give the same bits.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pgpp_geo.errors import GeometryError
from pgpp_geo.geometry import raster_kernel
from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.shapes import Circle, Polygon
from pgpp_geo.geometry.world import World

# (label, world side, obstacles, obstacle diameter, cell size)
CASES = [
    ("130 x 90, 60 polygons of 8", 130.0, 60, 8.0, 1.0),
    ("1000 x 1000, 200 polygons of 40", 1000.0, 200, 40.0, 1.0),
    ("1000 x 1000, 200 polygons of 40", 1000.0, 200, 40.0, 0.3),
    ("10000 x 10000, 2000 polygons of 100", 10000.0, 2000, 100.0, 10.0),
]


def worlds(side: float, n: int, size: float, vertices: int, seed: int) -> tuple[World, World]:
    """A world of ``n`` star polygons of outer diameter ``size``, and one of circles there."""
    rng = np.random.default_rng(seed)
    polygons, circles = [], []
    while len(polygons) < n:
        cx, cy = rng.uniform(0, side, 2)
        k = max(3, int(rng.poisson(vertices)))
        angles = np.sort(rng.uniform(0, 2 * np.pi, k))
        radii = rng.uniform(0.3, 0.5, k) * size
        try:
            ring = np.stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)], axis=1)
            polygons.append(Polygon(ring.tolist()))
        except GeometryError:  # two angles too close to tell apart
            continue
        circles.append(Circle((float(cx), float(cy)), float(radii.max())))
    bounds = (0.0, 0.0, side, side)
    return World(bounds, (0, 0), (side, side), tuple(polygons)), World(
        bounds, (0, 0), (side, side), tuple(circles)
    )


def near_cells(world: World, cell: float) -> int:
    """Cells of the obstacles' bounding boxes within the bounds, summed over obstacles."""
    total = 0
    xmin, ymin, xmax, ymax = world.bounds
    for o in world.obstacles:
        b = o.bounds
        nx = (
            np.floor((min(b[2], xmax) - xmin) / cell + 0.5)
            - np.floor((max(b[0], xmin) - xmin) / cell + 0.5)
            + 1
        )
        ny = (
            np.floor((min(b[3], ymax) - ymin) / cell + 0.5)
            - np.floor((max(b[1], ymin) - ymin) / cell + 0.5)
            + 1
        )
        total += int(max(nx, 0) * max(ny, 0))
    return total


def best_dense(world: World, cell: float, repeats: int) -> tuple[float, np.ndarray]:
    """The best wall time of a fresh raster's ``dense()``, and its grid."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        grid = Raster(world, cell).dense()
        times.append(time.perf_counter() - t0)
    return min(times), grid.copy()


def main() -> int:
    """Print the table (see the module's docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--vertices", type=int, default=10)
    args = parser.parse_args()
    if not raster_kernel.load_filler():
        print("the compiled raster could not be built here")
        return 1
    compiled = raster_kernel.compiled_filler
    print(
        "| world | cell | near cells | polygons: compiled, numpy (ms / 1000 near cells) "
        "| circles: compiled, numpy | same bits |\n|---|---|---|---|---|---|"
    )
    for label, side, n, size, cell in CASES:
        polys, circles = worlds(side, n, size, args.vertices, 5)
        row = []
        same = True
        for world in (polys, circles):
            near = near_cells(world, cell) / 1000
            fast, a = best_dense(world, cell, args.repeats)
            raster_kernel.compiled_filler = lambda: None  # type: ignore[assignment]
            slow, b = best_dense(world, cell, args.repeats)
            raster_kernel.compiled_filler = compiled
            same &= bool(np.array_equal(a, b))
            row.append(f"{fast * 1e3 / near:.3f}, {slow * 1e3 / near:.3f}")
        print(f"| {label} | {cell:g} | {near_cells(polys, cell)} | {row[0]} | {row[1]} | {same} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
