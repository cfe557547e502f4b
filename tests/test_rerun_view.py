"""The recording in the real rerun viewer, rendered headless: the picture is what we meant.

Needs a Vulkan driver (Mesa's lavapipe renders in software: Debian package
``mesa-vulkan-drivers``); without one the test is skipped and says so. About 8 s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pgpp_geo.pgpp import plan_pgpp
from pgpp_geo.pgpp.record import BEST_COLOR, BRANCH_COLOR
from pgpp_geo.rerun_recorder import PATH_OK_COLOR, RerunRecorder
from pgpp_geo.rerun_view import render_problem, screenshots
from pgpp_geo.worldfile import load_world

PAPER = Path(__file__).resolve().parents[1] / "worlds" / "paper"
PROBLEM = render_problem()


def pixels_near(image: np.ndarray, color: tuple[int, ...], tolerance: float = 40) -> int:
    """Pixels of ``image`` (h, w, 3) within ``tolerance`` of ``color`` (RGB distance)."""
    rgb = np.asarray(color[:3], dtype=float)
    return int((np.linalg.norm(image - rgb, axis=2) < tolerance).sum())


@pytest.mark.skipif(PROBLEM is not None, reason=f"cannot render headless here: {PROBLEM}")
def test_viewer_shows_the_growing_plant_then_the_path(tmp_path: Path) -> None:
    rrd = tmp_path / "plan.rrd"
    recorder = RerunRecorder(rrd)
    result = plan_pgpp(load_world(PAPER / "circles-1.toml"), seed=3, recorder=recorder)
    middle = result.iterations // 2
    shots = screenshots(rrd, [(middle, tmp_path / "middle.png"), (None, tmp_path / "final.png")])
    images = {}
    for png in shots:
        image = np.asarray(Image.open(png).convert("RGB"), dtype=float)
        assert image.shape[0] >= 600 and image.shape[1] >= 1000
        assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50, f"{png.name} is blank"
        # The world view: left of the plots, below the menu bar (whose "Software
        # rasterizer" notice is orange) and above the time panel.
        h, w = image.shape[:2]
        images[png.stem] = image[int(0.06 * h) : int(0.95 * h), : int(0.58 * w)]
    mid, final = images["middle"], images["final"]
    # Mid-plan: the plant so far and the sector each growing bud follows, no path yet.
    assert pixels_near(mid, BRANCH_COLOR) > 300
    assert pixels_near(mid, BEST_COLOR) > 300
    assert pixels_near(mid, PATH_OK_COLOR) < 50
    # The final frame: the path, over the whole plant (more of it than mid-plan: the
    # viewer shows every branch piece logged so far, not only the last iteration's), and
    # none of the last iteration's sectors and labels.
    assert pixels_near(final, PATH_OK_COLOR) > 1000
    assert pixels_near(final, BRANCH_COLOR) > pixels_near(mid, BRANCH_COLOR) * 0.8
    assert pixels_near(final, BEST_COLOR) < pixels_near(mid, BEST_COLOR) / 5
