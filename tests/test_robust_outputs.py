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
from pgpp_geo.rundir import MANIFEST_NAME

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
    import pgpp_geo.plot

    def broken(*args, **kwargs):
        raise PlotError("plot: image size too large")

    monkeypatch.setattr(pgpp_geo.plot, "plot_results", broken)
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


@pytest.mark.slow
def test_an_interrupted_plan_leaves_the_previous_run_or_the_new_one(tmp_path: Path) -> None:
    """SIGINT and SIGTERM from the planning to the writing: exit 130 with one line and the
    old run, or (after the commit) the new run; never a mix, never a torn recording."""
    out = tmp_path / "D"
    spans = []
    for _ in range(2):  # the faster of two: a first run may pay a busy machine or cold caches
        t0 = time.monotonic()
        assert _plan(out, 1).wait() == 0
        spans.append(time.monotonic() - t0)
    span = min(spans)
    old = consistent(out)
    seen = set()
    # None: as soon as the run's staging folder appears (it plans next), whatever the
    # machine's speed; then fractions of a whole run, from the imports to after the end.
    for k, fraction in enumerate((None, 0.3, 0.5, 0.8, 0.95, 1.1)):
        sig = (signal.SIGINT, signal.SIGTERM)[k % 2]
        process = _plan(out, 2)
        if fraction is None:
            while process.poll() is None and not any(out.glob(".pgpp-staging-*")):
                time.sleep(0.002)
        else:
            time.sleep(fraction * span)
        process.send_signal(sig)
        _, err = process.communicate(timeout=60)
        now = consistent(out)
        if process.returncode == 130:
            assert len(err.strip().splitlines()) == 1, err
            assert err.startswith("pgpp: "), err
            assert "Traceback" not in err
        else:  # finished before the signal, or it came after the commit (then ignored)
            assert process.returncode == 0, (process.returncode, err)
            assert "Traceback" not in err
        assert now["seed"] in (old["seed"], 2)
        if fraction is None:
            assert (process.returncode, now["seed"]) == (130, old["seed"]), err
        seen.add(now["seed"])
    assert seen == {old["seed"], 2}


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["pgpp", "astar"])
def test_a_signal_at_any_time_of_the_start_ends_in_one_line(tmp_path: Path, planner: str) -> None:
    """From pgpp's first line on (Python's own start, ~50 ms, is before it): the imports,
    numba's kernels loading and matplotlib's import used to print tracebacks, turn the
    interrupt into an ImportError (exit 1), or swallow it (exit 0 after a traceback)."""
    out = tmp_path / "D"
    for k, delay in enumerate((0.3, 0.45, 0.6, 0.8, 1.0, 1.3, 1.7, 2.2)):
        sig = (signal.SIGINT, signal.SIGTERM)[k % 2]
        process = _pgpp(["plan", WORLD, "--planner", planner, "--out", str(out)])
        time.sleep(delay)
        process.send_signal(sig)
        _, err = process.communicate(timeout=60)
        assert "Traceback" not in err and "Exception ignored" not in err, err
        if process.returncode == 130:
            assert len(err.strip().splitlines()) == 1 and err.startswith("pgpp: "), err
        else:
            assert (process.returncode, err) == (0, ""), (delay, process.returncode, err)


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
