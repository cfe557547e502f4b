"""``plan --out D``: one run's files or the previous run's, never a mix (issue 10, class 3).

Interrupts and concurrent runs are real processes (SIGINT, SIGTERM, two plans at once);
the rest runs in this process.
"""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pgpp_geo.cli import main
from pgpp_geo.errors import PlotError
from pgpp_geo.io.run_folder import MANIFEST_NAME

sys.path.insert(0, str(Path(__file__).parent))
from rrd_helpers import temporal_rows

ROOT = Path(__file__).resolve().parents[1]
WORLD = str(ROOT / "worlds" / "paper" / "circles-1.toml")
PGPP = [sys.executable, "-m", "pgpp_geo"]


def consistent(out: Path) -> dict:
    """The run in ``out``: every file agrees with result.json (path, recording)."""
    result = json.loads((out / "result.json").read_text())
    if result["path"]:
        rows = list(csv.reader((out / "path.csv").open()))[1:]
        assert [[float(x), float(y)] for x, y in rows] == result["path"]
        assert json.loads((out / "path.json").read_text())["path"] == result["path"]
    else:
        assert not (out / "path.csv").exists() and not (out / "path.json").exists()
    if (out / "plan.rrd").exists():
        (status,) = [row["TextLog:text"] for _, row in temporal_rows(out / "plan.rrd")["/status"]]
        assert f"{result['iterations']} iterations; {result['time_s']:.3f} s" in status[0]
    assert not [p for p in out.iterdir() if p.name.startswith(".pgpp-staging")]
    assert not [p for p in out.iterdir() if ".partial" in p.name]
    return result


@pytest.mark.matplotlib  # plan.png
def test_a_failed_plan_removes_the_solved_runs_files(tmp_path: Path, capsys) -> None:
    out = tmp_path / "D"
    argv = ["plan", WORLD, "--seed", "1", "--out", str(out), "--rerun", str(out / "plan.rrd")]
    assert main(argv) == 0
    assert consistent(out)["status"] == "solved"
    assert main(["plan", WORLD, "--planner", "astar8", "--max-iterations", "1", "--out", str(out)])
    result = consistent(out)
    assert result["status"] == "iteration_limit"
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST_NAME, "plan.png", "result.json"]
    assert "wrote" in capsys.readouterr().out


def test_an_empty_or_unusable_out_is_refused_before_planning(tmp_path: Path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(["plan", WORLD, "--out", ""])
    assert info.value.code == 2
    assert "--out: must be a folder, got an empty path" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    import pgpp_geo.baselines.de

    def planned(*args, **kwargs):
        raise AssertionError("planned before the --out folder was made")

    monkeypatch.setattr(pgpp_geo.baselines.de, "plan_de", planned)  # found before planning
    assert main(["plan", WORLD, "--planner", "de", "--out", "file/sub"]) == 2
    assert "Not a directory" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_failed_picture_is_a_warning_not_a_failed_plan(tmp_path: Path, capsys, monkeypatch):
    import pgpp_geo.recording.plot

    def broken(*args, **kwargs):
        raise PlotError("plot: image size too large")

    monkeypatch.setattr(pgpp_geo.recording.plot, "plot_results", broken)
    out = tmp_path / "D"
    assert main(["plan", WORLD, "--seed", "1", "--out", str(out)]) == 0
    assert "warning: plan.png not written: plot: image size too large" in capsys.readouterr().err
    assert consistent(out)["status"] == "solved" and not (out / "plan.png").exists()


def test_an_interrupt_in_process_writes_nothing_and_says_one_line(tmp_path, capsys, monkeypatch):
    out = tmp_path / "D"
    assert main(["plan", WORLD, "--seed", "1", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    import pgpp_geo.baselines.astar

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pgpp_geo.baselines.astar, "plan_astar8", interrupted)
    assert main(["plan", WORLD, "--planner", "astar8", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.splitlines() == [f"pgpp: interrupted; nothing written: {out} keeps the previous run"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def _default_sigint() -> None:
    # A suite started in the background (`cmd &` without job control) ignores SIGINT, and a
    # child would inherit that: Python keeps an ignored SIGINT ignored.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _pgpp(argv: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [*PGPP, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
        preexec_fn=_default_sigint,
    )  # fmt: skip


def _plan(out: Path, seed: int) -> subprocess.Popen:
    argv = ["plan", WORLD, "--seed", str(seed), "--out", str(out), "--rerun", str(out / "plan.rrd")]
    return _pgpp(argv)


def _signal_when(process: subprocess.Popen, seen, sig: int) -> bool:
    """Send ``sig`` to ``process`` as soon as ``seen()`` is true (polled); False when the
    process ended first (nothing sent)."""
    while process.poll() is None:
        if seen():
            process.send_signal(sig)
            return True
        time.sleep(0.001)
    return False


def _seed_of(out: Path) -> int | None:
    try:
        return json.loads((out / "result.json").read_text())["seed"]
    except (OSError, ValueError, KeyError):  # not there yet, or caught mid-rename
        return None


@pytest.mark.slow
def test_an_interrupted_plan_leaves_the_previous_run_or_the_new_one(tmp_path: Path) -> None:
    """SIGINT and SIGTERM at each stage from the planning to the writing, each sent when the
    stage's file appears (not after a time): exit 130 with one line and the old run before
    the commit; the new run once it is committed; never a mix, never a torn recording."""
    out = tmp_path / "D"
    assert _plan(out, 1).wait() == 0
    old = consistent(out)

    def staging(name: str = ""):
        return lambda: any(p.exists() for p in out.glob(f".pgpp-staging-*/{name}"))

    stages = [
        ("staging", staging(), True),  # the folder: the plan starts next
        ("recording", lambda: any(out.glob(".plan.*.partial.rrd")), True),  # planning
        ("writing", staging("path.csv"), False),  # the results being written
        ("picture", staging("plan.png"), False),  # the last file before the commit
        ("committed", lambda: _seed_of(out) == 2, False),  # the new run in place
    ]
    seen = set()
    for k, (stage, reached, before_the_commit) in enumerate(stages):
        sig = (signal.SIGINT, signal.SIGTERM)[k % 2]
        process = _plan(out, 2)
        sent = _signal_when(process, reached, sig)
        _, err = process.communicate(timeout=120)
        now = consistent(out)
        if process.returncode == 130:
            assert len(err.strip().splitlines()) == 1, err
            assert err.startswith("pgpp: "), err
            assert "Traceback" not in err
        else:  # finished before the signal, or it came after the commit (then ignored)
            assert process.returncode == 0, (stage, process.returncode, err)
            assert "Traceback" not in err
        assert now["seed"] in (old["seed"], 2)
        if before_the_commit:
            assert sent and (process.returncode, now["seed"]) == (130, old["seed"]), (stage, err)
        if stage == "committed":
            assert now["seed"] == 2, err
        seen.add(now["seed"])
        if now["seed"] == 2:  # back to the old run for the next stage
            assert _plan(out, 1).wait() == 0
            assert consistent(out)["seed"] == old["seed"]
    assert seen == {old["seed"], 2}


# The libraries a plan loads, in the order it loads them (numpy, shapely, fcl, matplotlib,
# numpy's random and PGPP's kernel): a signal as each appears in the process's memory map
# lands in that import, whatever the machine's speed.
LOADS = [
    "_multiarray_umath", "shapely/lib.", "fcl.cpython", "matplotlib/_c_internal_utils",
    "ft2font", "_backend_agg", "numpy/random/_generator", "pgpp_grow",
]  # fmt: skip


def _loaded(process: subprocess.Popen, name: str):
    def seen() -> bool:
        try:
            return name in Path(f"/proc/{process.pid}/maps").read_text()
        except OSError:  # ended
            return False

    return seen


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc/PID/maps")
@pytest.mark.parametrize("planner", ["pgpp", "astar"])
def test_a_signal_at_any_time_of_the_start_ends_in_one_line(tmp_path: Path, planner: str) -> None:
    """From pgpp's first line on (Python's own start, ~50 ms, is before it): the imports,
    numba's kernels loading and matplotlib's import used to print tracebacks, turn the
    interrupt into an ImportError (exit 1), or swallow it (exit 0 after a traceback). Each
    signal is sent as a library of the start appears in the process (not after a time)."""
    out = tmp_path / "D"
    sent = 0
    for k, name in enumerate(LOADS):
        sig = (signal.SIGINT, signal.SIGTERM)[k % 2]
        process = _pgpp(["plan", WORLD, "--planner", planner, "--out", str(out)])
        sent += _signal_when(process, _loaded(process, name), sig)
        _, err = process.communicate(timeout=120)
        assert "Traceback" not in err and "Exception ignored" not in err, err
        if process.returncode == 130:
            assert len(err.strip().splitlines()) == 1 and err.startswith("pgpp: "), err
        else:
            assert (process.returncode, err) == (0, ""), (name, process.returncode, err)
    assert sent >= 6  # astar loads no PGPP kernel; the rest are loaded by both


@pytest.mark.slow
@pytest.mark.matplotlib  # plan.png
def test_two_runs_into_one_folder_leave_one_whole_run(tmp_path: Path) -> None:
    out = tmp_path / "D"
    for k in range(2):
        processes = [_plan(out, 10 + k), _plan(out, 20 + k)]
        assert [p.wait(timeout=120) for p in processes] == [0, 0]
        assert consistent(out)["seed"] in (10 + k, 20 + k)
        assert sorted(p.name for p in out.iterdir()) == [
            MANIFEST_NAME, "path.csv", "path.json", "plan.png", "plan.rrd", "result.json",
        ]  # fmt: skip


def test_the_manifest_never_removes_anything_but_plain_names(tmp_path: Path) -> None:
    out = tmp_path / "D"
    out.mkdir()
    (tmp_path / "precious").write_text("keep")
    (out / "mine.txt").write_text("keep")
    # An absolute name: a sentinel of this test's own, never a file of the machine.
    sentinel = tmp_path / "elsewhere" / "sentinel"
    sentinel.parent.mkdir()
    sentinel.write_text("keep")
    names = ["../precious", str(sentinel), "a/b"]
    (out / MANIFEST_NAME).write_text(json.dumps({"files": names}))
    assert main(["plan", WORLD, "--seed", "1", "--out", str(out)]) == 0
    assert (tmp_path / "precious").read_text() == "keep"
    assert (out / "mine.txt").read_text() == "keep"
    assert sentinel.read_text() == "keep"
