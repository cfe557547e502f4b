"""docs/rerun.md's snippets run as written, and the pictures its screenshot snippet takes show
what the page says (the growing plant and its light mid-plan, the path in the final frame).

The snippets run in a scratch directory that holds a link to ``worlds/``, as from a fresh
clone's root; ``.venv/bin/`` stands for this interpreter's ``bin/``. Lines that open a
window or serve until stopped are left out (``tests/test_cli_rerun.py`` covers serving).
Rendering needs a Vulkan driver: without one the pictures are not checked, and the test
says why.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from rerun.chunk import RrdReader

from pgpp_geo.pgpp.record import BEST_COLOR, BRANCH_COLOR
from pgpp_geo.recording.rerun_recorder import PATH_OK_COLOR
from pgpp_geo.recording.viewer import render_problem

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "rerun.md"
BIN = Path(sys.executable).parent
PROBLEM = render_problem()
# Shell lines that need a display, serve until stopped, or only render (the python
# snippet renders already).
UNATTENDED = ("--rerun-spawn", "--rerun-serve", "--web-viewer", "--screenshot")


def blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", DOC.read_text(), flags=re.S)


def shell_lines() -> list[str]:
    lines = []
    for block in blocks("sh"):
        for line in block.splitlines():
            command = line.split("  #")[0].strip()
            if not command or any(flag in command for flag in UNATTENDED):
                continue
            if command.startswith(".venv/bin/rerun ") and " rrd " not in command:
                continue  # opens the viewer window
            if "recording.viewer" in command and "--screenshot" not in command:
                continue  # opens the viewer window
            lines.append(command)
    return lines


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("docs")
    (folder / "worlds").symlink_to(ROOT / "worlds")
    (folder / "out").mkdir()
    return folder


def run(command: list[str], cwd: Path) -> subprocess.CompletedProcess:
    done = subprocess.run(command, cwd=cwd, capture_output=True, text=True, check=False)
    assert done.returncode == 0, f"{command}\n{done.stdout}\n{done.stderr}"
    return done


@pytest.fixture(scope="module")
def snippets_ran(scratch: Path) -> Path:
    """The page's Python snippets, run in order in ``scratch``."""
    snippets = blocks("python")
    assert len(snippets) >= 3
    # Each in a namespace of its own, all in one interpreter (imports are paid once).
    each = "import sys\nfor code in sys.argv[1:]:\n    exec(compile(code, 'rerun.md', 'exec'), {})"
    run([sys.executable, "-c", each, *snippets], scratch)
    return scratch


@pytest.mark.slow  # the snippets render two frames: ~12 s, 6 of them the viewer's start-up
def test_python_snippets_run(snippets_ran: Path) -> None:
    for name in ("run.rrd", "shot.rrd"):
        assert RrdReader(snippets_ran / name).recordings(), name


@pytest.mark.slow  # runs the page, renders the viewer
@pytest.mark.skipif(PROBLEM is not None, reason=f"cannot render headless here: {PROBLEM}")
def test_screenshot_snippet_pictures_show_the_plan(snippets_ran: Path) -> None:
    mid, final = (picture(snippets_ran / name) for name in ("shot-20.png", "shot-final.png"))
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


def test_render_problem_names_what_is_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    import pgpp_geo.recording.viewer as view

    monkeypatch.setattr(view.sys, "platform", "linux")
    monkeypatch.setattr(view.ctypes.util, "find_library", lambda name: None)
    assert "mesa-vulkan-drivers" in view.render_problem()
    monkeypatch.setattr(view, "viewer_executable", lambda: None)
    assert "no rerun viewer executable" in view.render_problem()


@pytest.mark.slow  # runs the page, renders the viewer
def test_shell_lines_run(scratch: Path) -> None:
    lines = shell_lines()
    assert any(line.startswith(".venv/bin/pgpp plan") for line in lines)
    assert any("rrd verify" in line for line in lines)
    for line in lines:
        words = shlex.split(line)
        words[0] = str(BIN / words[0].removeprefix(".venv/bin/"))
        run(words, scratch)


def picture(png: Path) -> np.ndarray:
    """The world view of a 1920 x 1080 viewer screenshot (the upper two thirds of the left
    three fifths), (h, w, 3) int."""
    image = np.asarray(Image.open(png).convert("RGB"), dtype=np.int32)
    h, w = image.shape[:2]
    assert h >= 600 and w >= 1000
    packed = (image[..., 0] << 16) | (image[..., 1] << 8) | image[..., 2]
    assert len(np.unique(packed)) > 50, f"{png.name} is blank"
    # Left of the plots, below the menu bar (whose "Software rasterizer" notice is
    # orange) and above the key and the events (whose INFO levels are green).
    return image[int(0.06 * h) : int(0.64 * h), : int(0.58 * w)]


def pixels_near(image: np.ndarray, color: tuple[int, ...], tolerance: float = 40) -> int:
    """Pixels of ``image`` (h, w, 3) within ``tolerance`` of ``color`` (RGB distance)."""
    gaps = image - np.asarray(color[:3], dtype=np.int32)
    return int(((gaps * gaps).sum(axis=2) < tolerance**2).sum())


def test_rerun_analytics_are_off_for_what_the_suite_starts(tmp_path: Path) -> None:
    """tests/conftest.py's ``CI``: a ``rerun`` started with the suite's environment says its
    analytics are off, and queues no event (its config and data folders redirected into
    ``tmp_path``, so the user's own are not touched). The page says how a user does it."""
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp_path / "c"), XDG_DATA_HOME=str(tmp_path / "d"))
    env["RUST_LOG"] = "debug"
    done = subprocess.run(
        [str(BIN / "rerun"), "analytics", "config"], env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert "Analytics disabled on CI" in done.stdout + done.stderr
    assert not list((tmp_path / "d").rglob("*.json")), "an analytics event was queued"
    assert "rerun analytics disable`" in DOC.read_text()
