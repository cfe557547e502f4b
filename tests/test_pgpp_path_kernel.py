"""Step 6 in the compiled kernel (kernel._finish_path) against the Python step 6 it replaces."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pgpp_geo.experiments.worldgen import random_polygon_world, random_world
from pgpp_geo.geometry.bucket_grid import bucket_checks_for
from pgpp_geo.geometry.raster import Raster
from pgpp_geo.geometry.shapes import Circle, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import PGPPParams, kernel, plan_pgpp
from pgpp_geo.pgpp.plant import Plant

PAPER = ("circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination")

# Every way step 6 can be asked for: the presets, and the path options on their own.
VARIANTS = {
    "paper": PGPPParams.preset("paper"),
    "default": PGPPParams.preset("default"),
    "extended": PGPPParams.preset("extended"),
    "chords only": PGPPParams(shortcut=False),
    "cells + shortcut": PGPPParams(path_output="cells", shortcut=True),
    "taut": PGPPParams(path_output="taut"),
}


def _python_step6(monkeypatch: pytest.MonkeyPatch) -> None:
    # No room for the kernel's path: the kernel says PATH_NO_ROOM and the planner reads the
    # path back in Python, as before the kernel did it.
    monkeypatch.setattr(Plant, "capacity", property(lambda self: -2))


def _worlds() -> list[tuple[str, World]]:
    worlds = [(name, load_world(f"worlds/paper/{name}.toml")) for name in PAPER]
    worlds += [(f"small-{s}", random_world((130, 90), 8, seed=s)) for s in (3, 4, 5)]
    worlds += [("cluttered", random_world((130, 90), 400, seed=6, coverage=0.2))]
    # Polygons: step 6's chords and shortcut decide them in the kernel's filter or leave them
    # to the exact test, as the Python step 6 does.
    worlds += [("polygons", load_world("worlds/more/polygons.toml"))]
    worlds += [(f"polygons-{s}", random_polygon_world((0, 0, 130, 90), 12, seed=s)) for s in (7, 8)]
    return worlds


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_the_kernels_step6_is_the_python_step6(
    variant: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    params = VARIANTS[variant]
    compiled = {}
    for (name, world), seed in itertools.product(_worlds(), (0, 1)):
        compiled[name, seed] = plan_pgpp(world, seed=seed, params=params)
    _python_step6(monkeypatch)
    solved = 0
    for (name, world), seed in itertools.product(_worlds(), (0, 1)):
        a, b = compiled[name, seed], plan_pgpp(world, seed=seed, params=params)
        assert a.status == b.status, (name, seed)
        assert a.path.tobytes() == b.path.tobytes(), (name, seed)
        solved += a.solved
    assert solved >= 14  # most of the 18 plans reach the light: step 6 ran


def _verdict_inputs(world: World, cell: float) -> tuple:
    """The light tuple and parameters of a kernel whose window covers the whole grid."""
    params = PGPPParams(cell_size=cell)
    raster = Raster(world, cell)
    nx, ny = raster.shape
    plant = Plant((0, 0), raster, (0, 0, nx - 1, ny - 1))
    light = kernel.LightKernel(world, raster, params).light_inputs(plant)
    f = kernel.fparams_for(params, world, cell, np.zeros(2), 0.0)
    ox, oy = world.bounds[:2]
    w0, shape = plant.window0, plant.occupied.shape
    cover = np.array(
        [
            ox + w0[0] * cell - cell,
            oy + w0[1] * cell - cell,
            ox + (w0[0] + shape[0]) * cell + cell,
            oy + (w0[1] + shape[1]) * cell + cell,
        ]
    )
    return light, f, cover


def test_the_compiled_segment_verdict_is_the_exact_tests() -> None:
    # FREE and BLOCKED are the exact test's own verdicts; doubt only within rounding.
    verdict = kernel._jit()["_segment_verdict"]
    world = random_world((130, 90), 300, seed=11, coverage=0.3)
    light, f, cover = _verdict_inputs(world, 0.5)
    exact = bucket_checks_for(world).segment_free
    rng = np.random.default_rng(5)
    ends = rng.uniform((0, 0, 0, 0), (130, 90, 130, 90), (4000, 4))
    short = ends[:2000, :2] + rng.normal(0, 3, (2000, 2))  # short ones meet few obstacles
    ends[:2000, 2:] = np.clip(short, 0, (130, 90))
    got = {kernel.FREE: 0, kernel.BLOCKED: 0, kernel.IN_DOUBT: 0}
    for ax, ay, bx, by in ends.tolist():
        v = verdict(ax, ay, bx, by, light, f, cover)
        got[v] += 1
        if v != kernel.IN_DOUBT:
            assert (v == kernel.FREE) == exact((ax, ay), (bx, by)), (ax, ay, bx, by)
    assert got[kernel.IN_DOUBT] == 0
    assert min(got[kernel.FREE], got[kernel.BLOCKED]) > 500


def test_a_segment_within_rounding_of_a_boundary_is_in_doubt() -> None:
    verdict = kernel._jit()["_segment_verdict"]
    world = World(
        (0, 0, 20, 20), (1, 1), (19, 19), (Circle((10, 10), 2), Rectangle((5, 15), (2, 2), 0))
    )
    light, f, cover = _verdict_inputs(world, 0.5)
    cases = {
        (1.0, 12.0, 19.0, 12.0): kernel.IN_DOUBT,  # tangent to the circle
        (1.0, 16.0, 19.0, 16.0): kernel.IN_DOUBT,  # along the square's top edge
        (1.0, 12.5, 19.0, 12.5): kernel.FREE,
        (1.0, 11.5, 19.0, 11.5): kernel.BLOCKED,
        (3.0, 3.0, 3.0, 3.0): kernel.IN_DOUBT,  # a point: the exact test decides
        (1.0, 1.0, 21.0, 1.0): kernel.BLOCKED,  # leaves the bounds
    }
    for (ax, ay, bx, by), expected in cases.items():
        assert verdict(ax, ay, bx, by, light, f, cover) == expected, (ax, ay, bx, by)
    # Outside the bucketed window nothing is known.
    narrower = cover + np.array([3.0, 0, 0, 0])
    assert verdict(1.0, 1.0, 5.0, 1.0, light, f, narrower) == kernel.IN_DOUBT
