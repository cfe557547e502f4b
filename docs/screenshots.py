"""The screenshots of docs/rerun.md: circles-1 recorded, rendered by a headless rerun viewer.

Plans circles-1 (seed 3, the default parameters), records it, and renders iteration 20 and
the final frame with :func:`pgpp_geo.rerun_view.screenshots` (needs a Vulkan driver; on
Debian ``apt-get install mesa-vulkan-drivers`` gives a software one). Writes
``docs/img/rerun-circles-1-iteration-20.png`` and ``docs/img/rerun-circles-1-final.png``.

Usage: .venv/bin/python docs/screenshots.py [--out docs/img]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from PIL import Image

from pgpp_geo.pgpp import plan_pgpp
from pgpp_geo.rerun_recorder import RerunRecorder
from pgpp_geo.rerun_view import screenshots
from pgpp_geo.worldfile import load_world

ROOT = Path(__file__).resolve().parents[1]
WORLD = ROOT / "worlds" / "paper" / "circles-1.toml"
SEED = 3
MIDDLE = 20  # three buds, a shadow and their labels
# Long enough for the viewer's start-up notices to fade before the first picture.
SETTLE_S = 6.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "circles-1.rrd"
        recorder = RerunRecorder(rrd)
        result = plan_pgpp(load_world(WORLD), seed=SEED, recorder=recorder)
        print(f"circles-1 seed {SEED}: {result.status.value} in {result.iterations} iterations")
        pngs = [
            (MIDDLE, args.out / f"rerun-circles-1-iteration-{MIDDLE}.png"),
            (None, args.out / "rerun-circles-1-final.png"),
        ]
        for png in screenshots(rrd, pngs, settle=SETTLE_S):
            Image.open(png).convert("RGB").save(png, optimize=True)  # smaller, same pixels
            print(f"wrote {png.relative_to(ROOT) if png.is_relative_to(ROOT) else png}")


if __name__ == "__main__":
    main()
