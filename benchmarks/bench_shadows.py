"""Exact shadows against shapely's polygons, and the compiled light field against the numpy one.

Every free cell of each paper map is taken as a bud with no plant around it. For each, the
light field of the reference model with exact shadows (``LightModel``,
``shadow_model="exact"``) is compared with the polygon model's (circles as 256-gons, the
half disk's arc as 64 chords): shaded cells that differ, and buds whose brightest sector
differs (the same generator for both, so an exact tie is broken alike). Then the time of one
field: the compiled kernel (``LightKernel.fields``, all buds in one call) against the
numpy exact model and the polygon model, as ratios measured in this process.

Usage: python benchmarks/bench_shadows.py [--every N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pgpp_geo.experiments.bench import DEFAULT_WORLDS
from pgpp_geo.geometry.raster import Raster
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import PGPPParams
from pgpp_geo.pgpp.kernel import LightKernel
from pgpp_geo.pgpp.light import LightModel
from pgpp_geo.pgpp.plant import Plant

NO_PLANT = np.empty(0, dtype=np.int64)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--every", type=int, default=1, help="take every N-th free cell")
    args = ap.parse_args()
    print("| map | fields | shaded cells differing | of cells | best sector differing |")
    print("|---|---:|---:|---:|---:|")
    timing = {"compiled": 0.0, "numpy exact": 0.0, "shapely polygon": 0.0}
    total = [0, 0, 0, 0]
    for name in DEFAULT_WORLDS:
        world = load_world(f"worlds/paper/{name}.toml")
        raster = Raster(world, 1.0)
        exact = LightModel(world, raster, PGPPParams(cell_size="unit"))
        polygon = LightModel(world, raster, PGPPParams(cell_size="unit", shadow_model="polygon"))
        buds = np.argwhere(~raster.dense())[:: args.every]
        cells = differ = best = 0
        t0 = time.perf_counter()
        fields_exact = [exact.field(c, NO_PLANT, np.random.default_rng(0)) for c in buds]
        timing["numpy exact"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        fields_polygon = [polygon.field(c, NO_PLANT, np.random.default_rng(0)) for c in buds]
        timing["shapely polygon"] += time.perf_counter() - t0
        for a, b in zip(fields_exact, fields_polygon, strict=True):
            differ += int((a.shaded != b.shaded).sum())
            cells += len(a.shaded)
            best += a.best != b.best
        plant = Plant(tuple(buds[0]), raster, (0, 0, raster.shape[0] - 1, raster.shape[1] - 1))
        plant.index[:] = -1  # no plant: every bud sees the bare world
        kernel = LightKernel(world, raster, PGPPParams(cell_size="unit"))
        kernel.fields(buds[:1], plant)  # compiled code loaded before the clock starts
        t0 = time.perf_counter()
        _, sums, _ = kernel.fields(buds, plant)
        timing["compiled"] += time.perf_counter() - t0
        assert np.array_equal(sums, np.array([f.sums for f in fields_exact]))
        print(f"| {name} | {len(buds)} | {differ} | {cells} | {best} |")
        for k, v in enumerate((len(buds), differ, cells, best)):
            total[k] += v
    print(f"| all | {total[0]} | {total[1]} | {total[2]} | {total[3]} |")
    base = timing["compiled"]
    print("\nTime of the same fields (the compiled sums equal the numpy exact ones):")
    for label, seconds in timing.items():
        print(f"  {label:16s} {seconds / total[0] * 1e6:8.1f} us a field, x{seconds / base:.0f}")


if __name__ == "__main__":
    main()
