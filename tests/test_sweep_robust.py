"""pgpp sweep on a real cluster: a lost scheduler, a second sweep on one folder, a resume of
another grid, a failed start, no workers, a full disk, a run timeout, progress lines, and
the machine's provenance in every row."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pgpp_geo.cli import main
from pgpp_geo.experiments.provenance import WorldSource
from pgpp_geo.experiments.records import (
    LEGACY_COLUMNS,
    MACHINE_COLUMNS,
    RUN_COLUMNS,
    RunRecord,
    is_infrastructure_error,
    read_runs,
)
from pgpp_geo.experiments.sweep import diff_specs, grid_spec, run_sweep, sweep_specs
from pgpp_geo.io.resources import world_files

PAPER = [WorldSource.read(f) for f in world_files("paper")]
# A fast grid: astar8 once per world, pgpp with 3 seeds, on two paper worlds: 8 runs.
FAST = ["--family", "paper", "--planners", "pgpp,astar8", "--seeds", "3", "--jobs", "1",
        "--quiet"]  # fmt: skip
BIN = Path(sys.executable).parent
ENV = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}


def _keys(path: Path) -> list[tuple[str, ...]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return [
            (r["world"], r["world_sha256"], r["planner"], r["config"], r["seed"])
            for r in csv.DictReader(fh)
        ]


def _wait_for(condition, what: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"waited {timeout:g} s for {what}")
        time.sleep(0.02)


def test_rows_carry_the_machine_and_old_files_still_load(tmp_path):
    out = tmp_path / "m"
    assert main(["sweep", *FAST, "--out", str(out)]) == 0
    rows = read_runs(out / "runs.csv")
    assert len(rows) == 5 * 4
    for r in rows:
        assert r.host and r.cpu and r.python and r.numpy and r.numba and r.shapely
        assert r.started.endswith("Z") and r.worker == "local"
    assert list(RUN_COLUMNS[-len(MACHINE_COLUMNS) :]) == list(MACHINE_COLUMNS)  # appended
    spec = json.loads((out / "sweep.json").read_text())["spec"]
    assert spec["runs"] == 20 and spec["seeds"] == [0, 1, 2]
    assert set(spec["worlds"]) == {r.world for r in rows}
    assert all(len(w["sha256"]) == 64 for w in spec["worlds"].values())
    # A runs.csv of the columns before the machine columns: read, and upgraded by --resume.
    text = (out / "runs.csv").read_text().splitlines()
    with (out / "runs.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        for line in csv.reader(text):
            w.writerow(line[: len(LEGACY_COLUMNS)])
    old = read_runs(out / "runs.csv")
    assert len(old) == 20 and all(r.host == "" for r in old)
    assert main(["sweep", *FAST, "--out", str(out), "--resume"]) == 0
    header = (out / "runs.csv").read_text().splitlines()[0]
    assert header == ",".join(RUN_COLUMNS) and len(read_runs(out / "runs.csv")) == 20


def test_a_second_sweep_on_the_folder_is_refused_at_once(tmp_path, capsys):
    out = tmp_path / "l"
    ready = tmp_path / "ready"
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys; from pgpp_geo.experiments.sweep import lock_out_dir\n"
         f"with lock_out_dir({str(out)!r}):\n"
         f"    open({str(ready)!r}, 'w').close(); sys.stdin.read()"],
        stdin=subprocess.PIPE, env=ENV,
    )  # fmt: skip
    try:
        _wait_for(ready.exists, "the first sweep's lock")
        assert main(["sweep", *FAST, "--out", str(out), "--resume"]) == 2
        err = capsys.readouterr().err
        assert "another sweep is writing into this folder" in err and f"pid {holder.pid}" in err
        assert not (out / "runs.csv").exists()  # nothing written
    finally:
        holder.communicate(b"", timeout=30)
    assert main(["sweep", *FAST, "--out", str(out)]) == 0  # the lock went with its holder


def test_resume_of_another_grid_is_refused_naming_the_difference(tmp_path, capsys):
    worlds = tmp_path / "worlds"
    worlds.mkdir()
    for f in world_files("paper")[:2]:
        (worlds / f.name).write_text(f.read_text())
    out = tmp_path / "s"
    base = ["sweep", str(worlds), "--planners", "pgpp,astar8", "--jobs", "1", "--quiet"]
    assert main([*base, "--seeds", "2", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main([*base, "--seeds", "3", "--out", str(out), "--resume"]) == 2
    assert "seeds: 0,1 in the folder, 0..2 here" in capsys.readouterr().err
    assert main([*base, "--seeds", "2", "--presets", "extended", "--out", str(out),
                 "--resume"]) == 2  # fmt: skip
    assert "pgpp settings differ" in capsys.readouterr().err
    first = sorted(worlds.iterdir())[0]
    first.write_text(first.read_text() + "\n# edited\n")
    assert main([*base, "--seeds", "2", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"world {first.stem}: another file (SHA-256" in err
    # A folder of an older sweep (no specification recorded): told from its rows.
    data = json.loads((out / "sweep.json").read_text())
    del data["spec"]
    (out / "sweep.json").write_text(json.dumps(data))
    assert main([*base, "--seeds", "2", "--out", str(out), "--resume"]) == 2
    assert f"world {first.stem}: another file" in capsys.readouterr().err
    assert len(read_runs(out / "runs.csv")) == 2 * 3  # untouched


def test_diff_specs_names_worlds_planners_and_budgets():
    a = grid_spec(sweep_specs(PAPER[:2], {"astar8": [{}]}, [0]))
    b = grid_spec(sweep_specs(PAPER[1:3], {"astar8": [{}], "pgpp": [{}]}, [0, 1],
                              max_iterations=50))  # fmt: skip
    text = "; ".join(diff_specs(a, b))
    assert "worlds only in the folder: circles-1" in text
    assert "worlds only here: rectangles-1" in text
    assert "planners only here: pgpp" in text and "max_iterations: [None] in the folder" in text
    assert diff_specs(a, a) == []


def test_failed_start_leaves_nothing_that_blocks_the_same_command(tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a port with nobody behind it once closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "f"
    args = ["sweep", *FAST, "--out", str(out)]
    assert main([*args, "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"]) == 2
    assert "no Dask scheduler answered" in capsys.readouterr().err
    assert main(args) == 0  # the same command, without --resume
    assert len(read_runs(out / "runs.csv")) == 20


def test_a_scheduler_without_workers_says_so(tmp_path, capsys):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=0, processes=False, scheduler_port=0,
                      dashboard_address=None) as cluster:  # fmt: skip
        code = main(["sweep", *FAST, "--scheduler", cluster.scheduler_address,
                     "--connect-timeout", "1", "--out", str(tmp_path / "n")])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "the scheduler has no workers" in err and "dask worker" in err


def test_a_full_disk_names_the_file(tmp_path, capsys):
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full here")
    out = tmp_path / "d"
    out.mkdir()
    (out / "runs.csv").symlink_to("/dev/full")  # every write: ENOSPC
    assert main(["sweep", *FAST, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"pgpp: error: {out / 'runs.csv'}: No space left on device"


def _edit(path: Path, row: int, **cells: str) -> None:
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    rows[row].update(cells)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(RUN_COLUMNS))
        w.writeheader()
        w.writerows(rows)


def test_resume_plans_infrastructure_errors_and_retry_errors_the_rest(tmp_path, capsys):
    out = tmp_path / "r"
    args = ["sweep", *FAST, "--out", str(out)]
    assert main(args) == 0
    before = sorted(_keys(out / "runs.csv"))
    # As sweeps before issue 20 wrote a run cancelled by a lost scheduler, and a planner's error.
    lost = ("FutureCancelledError: pgpp-run-01d288bc76fd72f0 cancelled for reason: "
            "scheduler-connection-lost.")  # fmt: skip
    _edit(out / "runs.csv", 3, status="error", valid="False", length="", error=lost)
    _edit(out / "runs.csv", 5, status="error", valid="False", length="",
          error="ValueError: boom at planner.py:12")  # fmt: skip
    rows = read_runs(out / "runs.csv")
    assert [is_infrastructure_error(r) for r in (rows[3], rows[5])] == [True, False]
    assert main([*args, "--resume"]) == 0  # the lost run planned again; the error row stays
    rows = read_runs(out / "runs.csv")
    assert sorted(r.key for r in rows) == before
    assert sum(r.status == "error" for r in rows) == 1
    assert [r.error for r in read_runs(out / "replaced.csv")] == [lost]
    assert main([*args, "--resume", "--retry-errors"]) == 0
    rows = read_runs(out / "runs.csv")
    assert sorted(r.key for r in rows) == before and {r.status for r in rows} == {"solved"}
    assert len(read_runs(out / "replaced.csv")) == 2
    assert main([*args, "--retry-errors"]) == 2  # only with --resume


def test_progress_lines_when_not_on_a_terminal(tmp_path):
    log = io.StringIO()
    specs = sweep_specs(PAPER[:2], {"astar8": [{}], "pgpp": [{}]}, [0, 1, 2])
    run_sweep(specs, tmp_path, log=log, log_every_runs=3, log_every_s=0)
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("sweep: 3/8 runs (37.5%)") and "runs/s" in lines[0]
    assert "ETA" in lines[0] and lines[-1].startswith("sweep: 8/8 runs (100.0%)")
    assert len(lines) == 3


def test_infrastructure_error_rows_are_told_from_planner_errors():
    def row(error: str) -> RunRecord:
        return RunRecord("w", "pgpp", 0, "error", False, float("nan"), 0, float("nan"),
                         error=error)  # fmt: skip

    assert is_infrastructure_error(row("CommClosedError: in <TCP (closed)>: Stream is closed"))
    assert is_infrastructure_error(row("KilledWorker: Attempted to run task pgpp-run-1"))
    assert not is_infrastructure_error(row("OSError: no such file at worldfile.py:88"))
    assert not is_infrastructure_error(row("RuntimeError: diverged at de.py:40"))


# A world and planner that run long: DE with a large population and budget.
LONG = ["--planners", "astar8,de", "--option", "de.population=200", "--max-iterations",
        "100000", "--seeds", "1", "--quiet"]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_run_timeout_gives_timeout_rows_and_the_sweep_finishes(tmp_path, jobs):
    world = str(world_files("paper")[0])
    out = tmp_path / "t"
    code = main(["sweep", world, *LONG, "--run-timeout", "1", "--jobs", jobs, "--out", str(out)])
    assert code == 0
    rows = {r.planner: r for r in read_runs(out / "runs.csv")}
    assert rows["astar8"].status == "solved"
    assert rows["de"].status == "timeout" and "timed out after 1 s" in rows["de"].error
    assert rows["de"].worker == ("local" if jobs == "1" else rows["de"].worker)
    if jobs == "2":
        assert rows["de"].worker.startswith("tcp://")


def _scheduler(tmp_path: Path, name: str) -> tuple[subprocess.Popen, str]:
    """A dask scheduler on a free port (read back from its scheduler file)."""
    file = tmp_path / f"{name}.json"
    proc = subprocess.Popen(
        [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
         "--no-dashboard", "--scheduler-file", str(file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV,
    )  # fmt: skip
    _wait_for(lambda: file.exists() and "address" in file.read_text(), "the scheduler file")
    return proc, json.loads(file.read_text())["address"]


def _workers(address: str) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / "dask"), "worker", address, "--nworkers", "2", "--nthreads", "1",
         "--host", "127.0.0.1", "--no-dashboard"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV,
    )  # fmt: skip


def _stop(*procs: subprocess.Popen) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=10)


@pytest.mark.slow
def test_a_killed_scheduler_then_resume_gives_exactly_the_expected_rows(tmp_path):
    from dask.distributed import Client

    grid = ["--family", "paper", "--presets", "default,extended", "--seeds", "7"]
    expected = tmp_path / "expected"
    assert main(["sweep", *grid, "--jobs", "1", "--quiet", "--out", str(expected)]) == 0
    scheduler, address = _scheduler(tmp_path, "first")
    workers = _workers(address)
    procs = [scheduler, workers]
    out = tmp_path / "k"
    try:
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        cmd = [sys.executable, "-m", "pgpp_geo", "sweep", *grid, "--scheduler", address,
               "--reconnect", "2", "--out", str(out)]  # fmt: skip
        sweep = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV)
        rows = out / "runs.csv"
        _wait_for(lambda: rows.exists() and rows.read_bytes().count(b"\n") > 10, "10 rows")
        scheduler.kill()  # SIGKILL: the scheduler is gone, in-flight runs with it
        _, err = sweep.communicate(timeout=120)
        kept = read_runs(rows)
        if sweep.returncode == 3:  # stopped: one line, no traceback
            lines = err.decode().strip().splitlines()
            assert "Traceback" not in err.decode()
            assert lines[-1].startswith("pgpp sweep: stopped: lost the Dask scheduler")
            assert "--resume continues" in lines[-1]
        else:  # the sweep ran out before the loss was seen
            assert sweep.returncode == 0
        assert {r.status for r in kept} == {"solved"}  # no infrastructure error rows
        _stop(workers)
        scheduler, address = _scheduler(tmp_path, "second")
        workers = _workers(address)
        procs = [scheduler, workers]
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        again = main(["sweep", *grid, "--scheduler", address, "--quiet", "--out", str(out),
                      "--resume"])  # fmt: skip
        assert again == 0
        assert sorted(_keys(rows)) == sorted(_keys(expected / "runs.csv"))  # each run once
        assert {r.status for r in read_runs(rows)} == {"solved"}
    finally:
        _stop(*procs)


@pytest.mark.slow
def test_a_scheduler_restarted_within_the_window_is_reconnected_to(tmp_path):
    from dask.distributed import Client

    grid = ["--family", "paper", "--presets", "default,extended", "--seeds", "7"]
    scheduler, address = _scheduler(tmp_path, "first")
    workers = _workers(address)
    procs = [scheduler, workers]
    out = tmp_path / "r"
    try:
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        cmd = [sys.executable, "-m", "pgpp_geo", "sweep", *grid, "--scheduler", address,
               "--reconnect", "120", "--log-every", "10", "--out", str(out)]  # fmt: skip
        sweep = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV)
        rows = out / "runs.csv"
        _wait_for(lambda: rows.exists() and rows.read_bytes().count(b"\n") > 10, "10 rows")
        scheduler.kill()
        workers.wait(timeout=60)  # Dask workers end with their scheduler
        port = address.rsplit(":", 1)[1]  # the same address, read back from the first
        file = tmp_path / "second.json"
        scheduler = subprocess.Popen(
            [str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", port,
             "--no-dashboard", "--scheduler-file", str(file)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV,
        )  # fmt: skip
        _wait_for(lambda: file.exists() and "address" in file.read_text(), "the scheduler")
        workers = _workers(address)
        procs = [scheduler, workers]
        _, err = sweep.communicate(timeout=180)
        text = err.decode()
        assert sweep.returncode == 0, text
        # The kill came with at most ~20 of the 70 rows written: the loss was seen.
        assert "lost the scheduler" in text and "reconnected to" in text, text
        assert "Traceback" not in text
        keys = _keys(rows)
        assert len(keys) == len(set(keys)) == 70
        assert {r.status for r in read_runs(rows)} == {"solved"}
    finally:
        _stop(*procs)


def test_a_progress_line_comes_on_time_while_a_long_run_plans(tmp_path):
    log = io.StringIO()
    world = WorldSource.read(world_files("paper")[0])
    # DE with a large population and budget: one run far longer than the line interval.
    specs = sweep_specs([world], {"de": [{"population": 200}]}, [0], max_iterations=100000)
    run_sweep(specs, tmp_path, log=log, log_every_runs=0, log_every_s=0.2, run_timeout=2.0,
              warmup=False)  # fmt: skip
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("sweep: 0/1 runs (0.0%)")  # before the run ended
    assert lines[-1].startswith("sweep: 1/1 runs (100.0%); 1 not solved (0 errors, 1 timeouts)")


def test_seeds_zero_says_that_n_is_a_count() -> None:
    import argparse

    from pgpp_geo.cli.sweep import parse_seeds

    assert parse_seeds("0-0") == [0]
    assert parse_seeds("3") == [0, 1, 2]
    with pytest.raises(argparse.ArgumentTypeError, match="for seed 0 alone write 0-0"):
        parse_seeds("0")
