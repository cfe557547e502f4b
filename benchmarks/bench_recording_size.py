"""How a PGPP recording's file grows with the iterations (issue 11), on 2000 x 2000 worlds.

Each world is planned on the unit grid (``cell_size="unit"``) with each plan seed and
``max_iterations`` 250 and 500, so the 250-iteration plan is the first half of the
500-iteration one; both are recorded to a .rrd file. Besides the file sizes the table
gives what the plant itself grew: its cells, the bud-iterations (the sum over the
iterations of the live buds) and the overlays drawn (light-sector outlines in the file: at
most ``--overlay-limit`` an iteration). Issue 11 asks for a 500-iteration file of at most
2.5 times the 250-iteration one and under 15 MB; the last line says whether every pair is.

``--viewer-memory`` also opens each 500-iteration file in a headless rerun viewer (needs a
Vulkan driver) and reports the viewer's resident memory once it has loaded.

Usage: python benchmarks/bench_recording_size.py [--worlds random-n100,walled] [--seeds 1,2]
       [--overlay-limit 16] [--viewer-memory] [--keep DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rerun.chunk import RrdReader

from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.geometry.shapes import Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.pgpp import plan_pgpp
from pgpp_geo.pgpp.params import PGPPParams
from pgpp_geo.planning.recorder import DEFAULT_OVERLAY_LIMIT
from pgpp_geo.recording.rerun_recorder import RerunRecorder

BOUNDS = (0.0, 0.0, 2000.0, 2000.0)
ITERATIONS = (250, 500)
PLAN_SEEDS = (1, 2, 3)
MAX_RATIO = 2.5  # issue 11: file(500) <= 2.5 x file(250)
MAX_MB = 15.0  # and under 15 MB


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
    """(light-sector outlines, live bud-iterations) in ``path``: the overlays drawn, and the
    sum over the iterations of the ``scalars/buds`` series."""
    outlines = buds = 0
    for chunk in RrdReader(path).stream().filter(has_timeline="iteration"):
        batch = chunk.to_record_batch()
        names = batch.schema.names
        # The clear at the final time has no strips.
        if chunk.entity_path == "/world/light/sectors" and "LineStrips2D:strips" in names:
            strips = batch.column("LineStrips2D:strips").to_pylist()
            outlines += sum(len(row) for row in strips if row)
        elif chunk.entity_path == "/scalars/buds":
            buds += int(sum(row[0] for row in batch.column("Scalars:scalars").to_pylist()))
    return outlines, buds


def viewer_memory_mib(path: Path) -> float:
    """Resident memory of a headless viewer that has loaded ``path``, MiB."""
    import psutil
    from rerun.experimental import ViewerClient

    from pgpp_geo.recording.viewer import _free_port, _wait_loaded, viewer_executable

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
    parser.add_argument(
        "--seeds", default=",".join(map(str, PLAN_SEEDS)), help="comma-separated plan seeds"
    )
    parser.add_argument("--overlay-limit", type=int, default=DEFAULT_OVERLAY_LIMIT)
    parser.add_argument("--viewer-memory", action="store_true")
    parser.add_argument("--keep", type=Path, default=None, help="keep the .rrd files here")
    args = parser.parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="rrd-size-"))
    folder.mkdir(parents=True, exist_ok=True)
    print(
        "| world | seed | iterations | status | plant cells | bud-iterations | overlays "
        "| file MB | file 500/250 | cells 500/250 | bud-its 500/250 | viewer MiB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    worst_ratio = worst_mb = 0.0
    for name in args.worlds.split(","):
        world = WORLDS[name]()
        for seed in map(int, args.seeds.split(",")):
            rows = []
            for limit in ITERATIONS:
                path = folder / f"{name}-s{seed}-{limit}.rrd"
                params = PGPPParams(cell_size="unit", max_iterations=limit)
                recorder = RerunRecorder(path, overlay_limit=args.overlay_limit)
                result = plan_pgpp(world, seed=seed, params=params, recorder=recorder)
                rows.append((limit, result, *content(path), path.stat().st_size, path))
            (_, r0, _, b0, s0, _), (_, r1, _, b1, s1, p1) = rows
            worst_ratio, worst_mb = max(worst_ratio, s1 / s0), max(worst_mb, s1 / 1e6)
            memory = f"{viewer_memory_mib(p1):.0f}" if args.viewer_memory else ""
            cells = r1.extra["plant_cells"] / r0.extra["plant_cells"]
            for limit, result, outlines, buds, size, _ in rows:
                last = limit == ITERATIONS[-1]
                ratios = f"{s1 / s0:.2f} | {cells:.2f} | {b1 / b0:.2f}" if last else " | | "
                print(
                    f"| {world.name} | {seed} | {result.iterations} | {result.status.value} "
                    f"| {result.extra['plant_cells']} | {buds} | {outlines} | {size / 1e6:.2f} "
                    f"| {ratios} | {memory if last else ''} |",
                    flush=True,
                )
    met = worst_ratio <= MAX_RATIO and worst_mb < MAX_MB
    print(
        f"\nlargest 500/250 ratio {worst_ratio:.2f} (at most {MAX_RATIO}), largest 500-iteration "
        f"file {worst_mb:.2f} MB (under {MAX_MB:g}): {'met' if met else 'NOT met'}"
    )
    print(f"files in {folder}")


if __name__ == "__main__":
    main()
