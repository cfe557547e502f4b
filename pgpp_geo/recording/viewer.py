"""Looking at a recording in the real rerun viewer: open it at an iteration, or render it to PNG.

``python -m pgpp_geo.recording.viewer run.rrd --at 13`` opens the native viewer on ``run.rrd``
at iteration 13 (needs a display); ``--screenshot shot.png`` renders that frame with a
headless viewer instead (needs a Vulkan driver, a software one such as Mesa's lavapipe
will do; no display). The viewer executable is found beside this interpreter, so a
virtual environment's ``bin/`` need not be on ``PATH``.
"""

from __future__ import annotations

import argparse
import ctypes.util
import glob
import importlib.util
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rerun.experimental import ViewerClient

__all__ = [
    "ViewerProcess",
    "main",
    "open_at",
    "render_problem",
    "screenshots",
    "viewer_executable",
]

# Seconds to wait for a viewer to load a file, and after moving its time cursor before a
# screenshot (the software rasteriser paints a 1920 x 1080 frame in about a second; the
# viewer's start-up notices fade after about five).
LOAD_TIMEOUT_S = 60.0
SETTLE_S = 1.5
# Seconds from the viewer's start until its start-up notices (pop-ups over the plots)
# have faded: no screenshot is taken earlier.
STARTUP_S = 6.0
# The viewer's window size in logical points for screenshots.
WINDOW_SIZE = (1920, 1080)
# Seconds for a viewer process to start listening.
START_TIMEOUT_S = 20.0

# Where the Vulkan loader looks for drivers (ICD manifests) on Linux.
_ICD_DIRS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")


def viewer_executable() -> str | None:
    """The rerun viewer executable.

    The binary shipped in the ``rerun_cli`` package, else ``rerun`` on PATH, else the one
    beside this interpreter (a venv's ``bin/`` is often not on PATH).
    """
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.submodule_search_locations:
        for folder in spec.submodule_search_locations:
            binary = Path(folder) / ("rerun.exe" if sys.platform == "win32" else "rerun")
            if binary.is_file() and os.access(binary, os.X_OK):
                return str(binary)
    found = shutil.which("rerun")
    if found is None:
        beside = Path(sys.executable).with_name("rerun")
        found = str(beside) if beside.is_file() else None
    return found


def render_problem() -> str | None:
    """Why a headless viewer cannot render here, or None if it should.

    Checks for the viewer executable and, on Linux, for a Vulkan loader and driver: the
    viewer renders with wgpu on Vulkan (its GL backend cannot draw its R32Float targets).
    """
    if viewer_executable() is None:
        return "no rerun viewer executable (pip install rerun-sdk)"
    if sys.platform.startswith("linux"):
        if ctypes.util.find_library("vulkan") is None:
            return "no Vulkan loader (Debian: apt-get install mesa-vulkan-drivers)"
        manifests = [f for d in _ICD_DIRS for f in glob.glob(f"{d}/*.json")]
        if not (manifests or os.environ.get("VK_ICD_FILENAMES")):
            return "no Vulkan driver (Debian: apt-get install mesa-vulkan-drivers)"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening(port: int) -> bool:
    """Something accepts TCP connections on ``127.0.0.1:port``."""
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


class ViewerProcess:
    """The rerun viewer executable run as a child, its servers bound to 127.0.0.1 only.

    ``rr.spawn``, ``rr.serve_web_viewer`` and ``ViewerClient.spawn`` of rerun 0.41 all
    listen on 0.0.0.0 and take no bind address; the executable's ``--bind`` applies to
    every server it starts, so the recorder and the screenshots run it themselves.

    Parameters
    ----------
    options : list of str
        Viewer arguments besides ``--bind`` (e.g. ``["--serve-web", "--port", "9876"]``).
    ports : list of int
        The ports it must listen on before this returns; each must be free.
    detach : bool
        Start it in a session of its own, so that it outlives this process (a window).

    Raises
    ------
    RuntimeError
        No executable, a port in use, or it exits or stays silent for ``START_TIMEOUT_S``.
    """

    def __init__(self, options: Sequence[str], ports: Sequence[int], detach: bool = False):
        exe = viewer_executable()
        if exe is None:
            raise RuntimeError("no rerun viewer executable found (pip install rerun-sdk)")
        for port in ports:
            if listening(port):
                raise RuntimeError(f"port {port} is in use")
        self.log = tempfile.TemporaryFile()
        env = dict(os.environ, RUST_LOG=os.environ.get("RUST_LOG", "warn"))
        self.process = subprocess.Popen(
            [exe, "--bind", "127.0.0.1", "--hide-welcome-screen", *options],
            stdin=subprocess.DEVNULL,
            stdout=self.log,
            stderr=self.log,
            env=env,
            start_new_session=detach,
        )
        deadline = time.monotonic() + START_TIMEOUT_S
        while not all(listening(port) for port in ports):
            if self.process.poll() is not None or time.monotonic() > deadline:
                output = self.output()
                self.stop()
                raise RuntimeError(f"the rerun viewer did not start: {output or 'no answer'}")
            time.sleep(0.05)

    @property
    def pid(self) -> int:
        """The viewer's process id."""
        return self.process.pid

    def output(self) -> str:
        """What it printed so far (the last 2,000 characters)."""
        if self.log.closed:
            return ""
        self.log.seek(0)
        return self.log.read().decode(errors="replace").strip()[-2000:]

    def stop(self) -> None:
        """End it (SIGTERM, then SIGKILL after 5 s); safe to repeat."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.log.close()


def _wait_loaded(client: ViewerClient, timeout: float) -> int:
    """Wait until the active recording has an ``iteration`` timeline and nothing is loading.

    Returns the last iteration on that timeline (the final frame).
    """
    deadline = time.monotonic() + timeout
    while True:
        state = client.get_state()
        ends = [t.end for r in state.recordings for t in r.timelines if t.name == "iteration"]
        if not state.loading and ends and ends[0] is not None:
            return int(ends[0])
        if time.monotonic() > deadline:
            raise TimeoutError(f"the viewer did not load the recording in {timeout:.0f} s")
        time.sleep(0.25)


def screenshots(
    rrd: str | os.PathLike,
    shots: Sequence[tuple[int | None, str | os.PathLike]],
    settle: float = SETTLE_S,
    startup: float = STARTUP_S,
    size: tuple[int, int] = WINDOW_SIZE,
) -> list[Path]:
    """Render ``rrd`` in a headless rerun viewer, one PNG per ``(iteration, png)``.

    Parameters
    ----------
    rrd : path
        The recording.
    shots : sequence of (int or None, path)
        The iteration to show (None: the last one, the final frame) and the PNG to write.
    settle : float
        Seconds between moving the time cursor and the screenshot (a screenshot waits for
        a painted frame anyway; the wait lets plots finish).
    startup : float
        Seconds after the viewer's start before the first screenshot, so that its
        start-up notices have faded (they cover the plots for about five seconds).
    size : (int, int)
        The viewer's window, width x height in logical points (the PNG's pixels).

    Returns
    -------
    list of Path
        The PNGs written.

    Raises
    ------
    RuntimeError
        The viewer cannot start or render (see :func:`render_problem`), or times out.
    """
    from rerun.experimental import ViewerClient

    problem = render_problem()
    if problem is not None:
        raise RuntimeError(f"cannot render a recording here: {problem}")
    port = _free_port()
    started = time.monotonic()
    window = f"{int(size[0])}x{int(size[1])}"
    viewer = ViewerProcess(["--headless", "--window-size", window, "--port", str(port)], [port])
    written = []
    try:
        client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
        client.open(str(Path(rrd).resolve()))
        final = _wait_loaded(client, LOAD_TIMEOUT_S)
        for iteration, png in shots:
            at = final if iteration is None else int(iteration)
            client.set_time("iteration", sequence=at, play_state="paused")
            time.sleep(max(settle, startup - (time.monotonic() - started)))
            target = Path(png).resolve()
            client.save_screenshot(str(target))
            written.append(target)
    except RuntimeError as exc:
        raise RuntimeError(f"{exc}\n{viewer.output()}") from exc
    finally:
        viewer.stop()
    return written


def open_at(rrd: str | os.PathLike, iteration: int | None = None) -> None:
    """Open ``rrd`` in a native viewer (a window; it stays open) at ``iteration``, paused.

    Raises
    ------
    RuntimeError
        No display, or the viewer does not start.
    """
    from rerun.experimental import ViewerClient

    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise RuntimeError("no DISPLAY or WAYLAND_DISPLAY: use --screenshot to render headless")
    port = _free_port()
    ViewerProcess(["--port", str(port), str(Path(rrd).resolve())], [port], detach=True)
    if iteration is not None:
        client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
        _wait_loaded(client, LOAD_TIMEOUT_S)
        client.set_time("iteration", sequence=int(iteration), play_state="paused")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m pgpp_geo.recording.viewer FILE.rrd [--at N] [--screenshot PNG]``."""
    parser = argparse.ArgumentParser(
        prog="python -m pgpp_geo.recording.viewer",
        description="open a pgpp recording in the rerun viewer at an iteration, or render it",
    )
    parser.add_argument("rrd", type=Path, metavar="FILE.rrd")
    parser.add_argument("--at", type=int, default=None, metavar="N", help="iteration to show")
    parser.add_argument(
        "--screenshot", type=Path, default=None, metavar="PNG", help="render headless to PNG"
    )
    args = parser.parse_args(argv)
    if not args.rrd.is_file():
        parser.error(f"{args.rrd}: no such file")
    try:
        if args.screenshot is not None:
            (png,) = screenshots(args.rrd, [(args.at, args.screenshot)])
            print(f"wrote {png}")
        else:
            open_at(args.rrd, args.at)
    except (RuntimeError, TimeoutError) as exc:
        print(f"rerun_view: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
