"""``pgpp plan`` with the rerun options: serving after everything is saved, opening at N."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import psutil
import pytest
from net_helpers import TRIES, free_ports
from rerun.chunk import RrdReader

from pgpp_geo.cli import main

ROOT = Path(__file__).resolve().parents[1]
CIRCLES = str(ROOT / "worlds" / "paper" / "circles-1.toml")
PGPP = "import sys; from pgpp_geo.cli import main; sys.exit(main(sys.argv[1:]))"


def _serve(out: Path) -> tuple[subprocess.Popen, list[str], int, int]:
    """``pgpp plan --rerun-serve`` on free ports, read up to the line that says it serves;
    started again on other ports when one was taken before rerun bound it ("is in use")."""
    for _ in range(TRIES):
        grpc_port, web_port = free_ports(2)
        command = [
            sys.executable, "-c", PGPP, "plan", CIRCLES, "--seed", "1", "--out", str(out),
            "--rerun", str(out / "plan.rrd"), "--rerun-serve", "--rerun-grpc-port",
            str(grpc_port), "--rerun-web-port", str(web_port),
        ]  # fmt: skip
        process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT
        )
        lines: list[str] = []
        while line := process.stderr.readline():  # '' once it ends without serving
            lines.append(line)
            if "rerun web viewer:" in line:
                return process, lines, grpc_port, web_port
            if "is in use" in line:
                break
        process.kill()
        process.communicate()
        assert any("is in use" in line for line in lines), lines
    raise AssertionError(f"no free pair of ports in {TRIES} tries")


@pytest.mark.slow  # a process and its servers
@pytest.mark.matplotlib  # plan.png
def test_serve_saves_everything_before_serving_and_stops_on_sigterm(tmp_path: Path) -> None:
    out = tmp_path / "out"
    process, lines, grpc_port, web_port = _serve(out)
    try:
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
    assert f"-m pgpp_geo.recording.viewer {rrd} --at 7" in err


@pytest.mark.parametrize("value", ["-1", "x"])
def test_open_at_must_be_an_iteration(value: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["plan", CIRCLES, "--rerun-open-at", value])
    assert "must be an iteration" in capsys.readouterr().err


def test_rerun_view_names_a_missing_file(tmp_path: Path) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pgpp_geo.recording.viewer",
            str(tmp_path / "none.rrd"),
            "--at",
            "3",
        ],
        capture_output=True,
        text=True,
        env=dict(os.environ),
        check=False,
    )
    assert done.returncode == 2
    assert "none.rrd: no such file" in done.stderr


@pytest.mark.parametrize("limit", [2, 0])
def test_overlay_limit_reaches_the_recording(tmp_path: Path, limit: int) -> None:
    """At most ``limit`` sector outlines an iteration (0: one per cluster of nearby growing
    buds, fewer than the buds here)."""
    from rrd_helpers import temporal_rows

    path = tmp_path / "plan.rrd"
    argv = ["plan", CIRCLES, "--seed", "1", "--rerun", str(path)]
    assert main([*argv, "--rerun-overlay-limit", str(limit)]) == 0
    rows = temporal_rows(path)
    drawn = [len(row.get("LineStrips2D:strips") or []) for _, row in rows["/world/light/sectors"]]
    live = max(row["Scalars:scalars"][0] for _, row in rows["/scalars/buds"])
    assert 1 <= max(drawn) <= (limit or live) <= live
    if limit:
        assert max(drawn) == limit


def test_overlay_limit_must_be_a_count(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["plan", CIRCLES, "--rerun-overlay-limit", "-1"])
    assert "must be a count (an int >= 0), got '-1'" in capsys.readouterr().err
