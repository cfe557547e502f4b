"""``pgpp plan`` with the rerun options: serving after everything is saved, opening at N."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from rerun.chunk import RrdReader

from pgpp_geo.cli import main

ROOT = Path(__file__).resolve().parents[1]
CIRCLES = str(ROOT / "worlds" / "paper" / "circles-1.toml")
PGPP = "import sys; from pgpp_geo.cli import main; sys.exit(main(sys.argv[1:]))"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.matplotlib  # plan.png
def test_serve_saves_everything_before_serving_and_stops_on_sigterm(tmp_path: Path) -> None:
    out = tmp_path / "out"
    grpc_port, web_port = free_port(), free_port()
    command = [
        sys.executable, "-c", PGPP, "plan", CIRCLES, "--seed", "1", "--out", str(out),
        "--rerun", str(out / "plan.rrd"), "--rerun-serve", "--rerun-grpc-port", str(grpc_port),
        "--rerun-web-port", str(web_port),
    ]  # fmt: skip
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT
    )
    try:
        deadline = time.monotonic() + 120
        lines = []
        while not any("rerun web viewer:" in line for line in lines):
            assert time.monotonic() < deadline, lines
            line = process.stderr.readline()
            assert line or process.poll() is None, lines
            lines.append(line)
        # Serving now: the result and every --out file are already there, and said.
        for name in ("result.json", "path.csv", "path.json", "plan.png"):
            assert (out / name).is_file(), name
        assert RrdReader(out / "plan.rrd").recordings(), "the recording has its footer"
        assert f"http://127.0.0.1:{web_port}/?url=" in lines[-1]
        servers = [p for p in psutil.Process(process.pid).children() if p.name() == "rerun"]
        (server,) = servers
        listening = {
            (c.laddr.ip, c.laddr.port)
            for c in server.net_connections(kind="tcp")
            if c.status == psutil.CONN_LISTEN
        }
        assert listening == {("127.0.0.1", grpc_port), ("127.0.0.1", web_port)}
        process.send_signal(signal.SIGTERM)
        stdout, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 0  # solved
    assert "wrote" in stdout and "result.json" in stdout
    assert not server.is_running() or server.status() == psutil.STATUS_ZOMBIE


def test_open_at_without_a_viewer_says_how(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rrd = tmp_path / "p.rrd"
    assert main(["plan", CIRCLES, "--seed", "1", "--rerun", str(rrd), "--rerun-open-at", "7"]) == 0
    err = capsys.readouterr().err
    assert f"-m pgpp_geo.rerun_view {rrd} --at 7" in err


@pytest.mark.parametrize("value", ["-1", "x"])
def test_open_at_must_be_an_iteration(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["plan", CIRCLES, "--rerun-open-at", value])
    assert "must be an iteration" in capsys.readouterr().err


def test_rerun_view_names_a_missing_file(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "pgpp_geo.rerun_view", str(tmp_path / "none.rrd"), "--at", "3"],
        capture_output=True,
        text=True,
        env=dict(os.environ),
        check=False,
    )
    assert done.returncode == 2
    assert "none.rrd: no such file" in done.stderr


@pytest.mark.parametrize("limit", [2, 0])
def test_overlay_limit_reaches_the_recording(tmp_path: Path, limit: int) -> None:
    """At most ``limit`` sector outlines an iteration (0: one per growing bud, up to 5 here)."""
    from rrd_helpers import temporal_rows

    path = tmp_path / "plan.rrd"
    argv = ["plan", CIRCLES, "--seed", "1", "--rerun", str(path)]
    assert main([*argv, "--rerun-overlay-limit", str(limit)]) == 0
    rows = temporal_rows(path)
    drawn = [len(row.get("LineStrips2D:strips") or []) for _, row in rows["/world/light/sectors"]]
    live = max(row["Scalars:scalars"][0] for _, row in rows["/scalars/buds"])
    assert max(drawn) == (limit or 5) <= live


def test_overlay_limit_must_be_a_count(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["plan", CIRCLES, "--rerun-overlay-limit", "-1"])
    assert "must be a count (an int >= 0), got '-1'" in capsys.readouterr().err
