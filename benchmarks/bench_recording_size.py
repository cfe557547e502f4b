"""How a PGPP recording's file grows with the iterations (issue 11), on 2000 x 2000 worlds.

Each world is planned on the unit grid (``cell_size="unit"``) with the same seed and
``max_iterations`` 250 and 500, so the 250-iteration plan is the first half of the
500-iteration one; both are recorded to a .rrd file. Besides the file sizes the table
gives what the plant itself grew: its cells, and the bud-iterations (the sum over the
iterations of the buds that grew, each of which logs its light sectors and vectors). A
recording that logs only what is new grows like those, not like their square.

``--viewer-memory`` also opens each 500-iteration file in a headless rerun viewer (needs a
Vulkan driver) and reports the viewer's resident memory once it has loaded.

Usage: python benchmarks/bench_recording_size.py [--worlds random-n100,walled] [--viewer-memory]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rerun.chunk import RrdReader

from pgpp_geo.geometry import Rectangle
from pgpp_geo.pgpp import plan_pgpp
from pgpp_geo.pgpp.params import PGPPParams
from pgpp_geo.rerun_recorder import RerunRecorder
from pgpp_geo.world import World
from pgpp_geo.worldgen import random_world

BOUNDS = (0.0, 0.0, 2000.0, 2000.0)
ITERATIONS = (250, 500)
PLAN_SEED = 1


def _walled() -> World:
    """The light in a closed square of walls far from the start: the plan never ends early."""
    walls = (
        Rectangle((1800, 1700), (220, 10), 0, id="south"),
        Rectangle((1800, 1900), (220, 10), 0, id="north"),
        Rectangle((1700, 1800), (10, 220), 0, id="west"),
        Rectangle((1900, 1800), (10, 220), 0, id="east"),
    )
    return World(
        bounds=BOUNDS, start=(100.0, 100.0), goal=(1800.0, 1800.0), obstacles=walls, name="walled"
    )


WORLDS = {
    "random-n100": lambda: random_world(BOUNDS, 100, seed=0, name="random-2000-n100-s0"),
    "random-n300": lambda: random_world(BOUNDS, 300, seed=1, name="random-2000-n300-s1"),
    "random-n1000": lambda: random_world(BOUNDS, 1000, seed=0, name="random-2000-n1000-s0"),
    "walled": _walled,
}


def content(path: Path) -> tuple[int, int]:
    """(sector outlines, branch points) logged in ``path``: bud-iterations, and cells + pieces."""
    outlines = points = 0
    for chunk in RrdReader(path).stream().filter(has_timeline="iteration"):
        if chunk.entity_path not in ("/world/light/sectors", "/world/plant/branches"):
            continue
        batch = chunk.to_record_batch()
        if "LineStrips2D:strips" not in batch.schema.names:
            continue  # the clear at the final time
        rows = [row for row in batch.column("LineStrips2D:strips").to_pylist() if row is not None]
        if chunk.entity_path == "/world/light/sectors":
            outlines += sum(len(row) for row in rows)
        else:
            points += sum(len(strip) for row in rows for strip in row)
    return outlines, points


def viewer_memory_mib(path: Path) -> float:
    """Resident memory of a headless viewer that has loaded ``path``, MiB."""
    import psutil
    from rerun.experimental import ViewerClient

    from pgpp_geo.rerun_view import _free_port, _wait_loaded, viewer_executable

    client = ViewerClient.spawn(
        headless=True, port=_free_port(), hide_welcome_screen=True,
        executable_path=viewer_executable(),
    )  # fmt: skip
    try:
        client.open(str(path.resolve()))
        _wait_loaded(client, 120)
        time.sleep(3)
        client.set_time("iteration", sequence=250, play_state="paused")
        client.save_screenshot(str(path.with_suffix(".png").resolve()))
        return psutil.Process(client._pid).memory_info().rss / 2**20
    finally:
        client.quit()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", default=",".join(WORLDS), help="comma-separated names")
    parser.add_argument("--viewer-memory", action="store_true")
    parser.add_argument("--keep", type=Path, default=None, help="keep the .rrd files here")
    args = parser.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="rrd-size-"))
    folder.mkdir(parents=True, exist_ok=True)
    print(
        "| world | iterations | status | plant cells | bud-iterations | file MB "
        "| file 500/250 | cells 500/250 | bud-its 500/250 | viewer MiB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in args.worlds.split(","):
        world = WORLDS[name]()
        rows = []
        for limit in ITERATIONS:
            path = folder / f"{name}-{limit}.rrd"
            params = PGPPParams(cell_size="unit", max_iterations=limit)
            result = plan_pgpp(world, seed=PLAN_SEED, params=params, recorder=RerunRecorder(path))
            outlines, _ = content(path)
            rows.append((limit, result, outlines, path.stat().st_size, path))
        (_, r0, b0, s0, _), (_, r1, b1, s1, p1) = rows
        memory = f"{viewer_memory_mib(p1):.0f}" if args.viewer_memory else ""
        for limit, result, outlines, size, _ in rows:
            last = limit == ITERATIONS[-1]
            ratios = (
                f"{s1 / s0:.2f} | {r1.extra['plant_cells'] / r0.extra['plant_cells']:.2f} "
                f"| {b1 / b0:.2f}"
                if last
                else " | | "
            )
            print(
                f"| {world.name} | {result.iterations} | {result.status.value} "
                f"| {result.extra['plant_cells']} | {outlines} | {size / 1e6:.2f} | {ratios} "
                f"| {memory if last else ''} |"
            )
    print(f"\nfiles in {folder}")


if __name__ == "__main__":
    main()
