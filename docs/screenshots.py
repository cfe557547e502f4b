"""The screenshots of docs/rerun.md: plans recorded, rendered by a headless rerun viewer.

Each shot plans a world with one planner, records it to a temporary .rrd and renders one
iteration with :func:`pgpp_geo.recording.viewer.screenshots` (needs a Vulkan driver; on Debian
``apt-get install mesa-vulkan-drivers`` gives a software one). The viewer is given
``STARTUP_S`` seconds from its start before the picture, so that its start-up notices
have faded, and ``SETTLE_S`` after the time cursor moved. The PNGs (1920 x 1080, as the
recordings' labels are laid out for) are stored with a 256-colour palette: about a
third of the size, the text as sharp (a 1280 x 720 downscale came out larger and its
labels unreadable). One viewer runs at a time: the software rasteriser takes both cores.

Usage: .venv/bin/python docs/screenshots.py [--out docs/img] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from PIL import Image

from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp.params import PGPPParams
from pgpp_geo.planning.registry import get_planner
from pgpp_geo.recording.rerun_recorder import RerunRecorder
from pgpp_geo.recording.viewer import screenshots

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "worlds" / "paper"
# Seconds after the viewer's start before the first picture (its notices fade after ~5),
# and after moving the time cursor.
STARTUP_S = 7.0
SETTLE_S = 3.0


@dataclass(frozen=True)
class Shot:
    """One picture: ``planner`` on ``world()`` with ``seed`` and ``options``, at ``iteration``
    (None: the final frame; several for one recording)."""

    name: str
    world: Callable[[], World]
    planner: str
    seed: int
    iterations: tuple[int | None, ...]
    options: dict[str, Any] = field(default_factory=dict)


def _paper(name: str) -> Callable[[], World]:
    return lambda: load_world(PAPER / f"{name}.toml")


SHOTS = (
    Shot("circles-1", _paper("circles-1"), "pgpp", 3, (20, None)),
    # Crowded buds: clusters, placed labels.
    Shot("pgpp-combination", _paper("combination"), "pgpp", 2, (13,)),
    Shot(
        "pgpp-paper-combination",
        _paper("combination"),
        "pgpp",
        2,
        (27,),
        {"params": PGPPParams.preset("paper")},
    ),
    # A large world: ids hidden, fans at least 45 px.
    Shot(
        "pgpp-random-2000-n300",
        lambda: random_world((0, 0, 2000, 2000), 300, seed=1),
        "pgpp",
        1,
        (40,),
    ),
    Shot("astar8", _paper("combination"), "astar8", 2, (60,), {"record_every": 10}),
    Shot("ompl-rrtconnect", _paper("combination"), "ompl-rrtconnect", 2, (8,)),
    Shot("de", _paper("combination"), "de", 2, (60,), {"max_iterations": 120}),
    Shot("abc", _paper("combination"), "abc", 2, (60,), {"max_iterations": 120}),
)


def png_name(shot: Shot, iteration: int | None) -> str:
    """``rerun-<name>-iteration-<n>.png``, or ``rerun-<name>-final.png``."""
    when = "final" if iteration is None else f"iteration-{iteration}"
    return f"rerun-{shot.name}-{when}.png"


def take(shot: Shot, out: Path, folder: Path) -> list[Path]:
    """Plan, record and render ``shot`` into ``out``; the recording goes to ``folder``."""
    rrd = folder / f"{shot.name}.rrd"
    with RerunRecorder(rrd) as recorder:
        result = get_planner(shot.planner)(
            shot.world(), seed=shot.seed, recorder=recorder, **shot.options
        )
    print(f"{shot.name}: {result.status.value} in {result.iterations} iterations")
    pngs = [(it, out / png_name(shot, it)) for it in shot.iterations]
    written = screenshots(rrd, pngs, settle=SETTLE_S, startup=STARTUP_S)
    for png in written:
        Image.open(png).convert("RGB").quantize(256).save(png, optimize=True)
        print(f"wrote {png.relative_to(ROOT) if png.is_relative_to(ROOT) else png}")
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "img")
    parser.add_argument("--only", nargs="*", default=None, metavar="NAME")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for shot in SHOTS:
            if args.only is None or shot.name in args.only:
                take(shot, args.out, Path(tmp))


if __name__ == "__main__":
    main()
