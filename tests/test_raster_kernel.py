"""The compiled raster tiles (geometry/raster_kernel.py) give the numpy path's bits."""

from __future__ import annotations

import numpy as np
import pytest

from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.geometry import raster_kernel
from pgpp_geo.geometry.raster import Raster


@pytest.fixture(scope="module")
def filler():
    if not raster_kernel.load_filler():
        pytest.skip("the compiled raster could not be built here (no C compiler?)")
    return raster_kernel.compiled_filler()


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("mode", ["conservative", "center"])
def test_compiled_tiles_equal_the_numpy_path(filler, seed: int, mode: str, monkeypatch) -> None:
    size = (130.0, 90.0) if seed % 2 else (1000.0, 700.0)
    world = random_world(size, 40 + 60 * seed, seed, coverage=0.3)
    cell = [0.5, 1.0, 7.0][seed % 3]
    compiled = Raster(world, cell, mode=mode)
    got = compiled.dense().copy()
    assert compiled.numpy_cells == 0  # every cell by the compiled loop
    monkeypatch.setattr(raster_kernel, "compiled_filler", lambda: None)
    plain = Raster(world, cell, mode=mode)
    want = plain.dense()
    assert plain.numpy_cells > 0
    assert got.any() and (~got).any()
    assert np.array_equal(got, want)


def test_tile_by_tile_equals_the_numpy_path(filler, monkeypatch) -> None:
    world = random_world((1000.0, 1000.0), 300, 7, coverage=0.3)
    raster = Raster(world, 2.0, dense_limit=0)  # the dict store: one tile at a time
    cells = np.argwhere(np.ones((120, 90), dtype=bool)) + np.array([200, 300])
    got = raster.blocked(cells)
    monkeypatch.setattr(raster_kernel, "compiled_filler", lambda: None)
    plain = Raster(world, 2.0, dense_limit=0)
    assert np.array_equal(got, plain.blocked(cells)) and got.any()
