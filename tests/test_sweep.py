"""pgpp sweep: the grid, identical rows in this process, on a local Dask cluster and on a
scheduler started apart; kill and resume; the report of the rows."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pgpp_geo.cli import main
from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.provenance import WorldSource, planner_settings
from pgpp_geo.experiments.records import MEASURED_COLUMNS, RUN_COLUMNS, read_runs
from pgpp_geo.experiments.report import bench_tables, group_summary, load_runs, write_report
from pgpp_geo.experiments.sweep import run_sweep, sweep_specs
from pgpp_geo.io.resources import world_files
from pgpp_geo.pgpp.params import PGPPParams

PAPER = [WorldSource.read(f) for f in world_files("paper")]
# The grid: 5 paper worlds x 2 presets x 10 seeds = 100 runs.
CONFIGS = {"pgpp": [{"params": PGPPParams.preset(p)} for p in ("default", "extended")]}
SEEDS = range(10)
SWEEP_ARGS = ["--family", "paper", "--presets", "default,extended", "--seeds", "10", "--quiet"]


def _rows(path: Path) -> dict[tuple, dict[str, str]]:
    """Rows by run key, without the measured columns; a key twice fails."""
    out: dict[tuple, dict[str, str]] = {}
    with path.open(newline="", encoding="utf-8") as fh:
        for r in csv.DictReader(fh):
            key = (r["world"], r["world_sha256"], r["planner"], r["config"], r["seed"])
            assert key not in out, f"run {key} done twice"
            out[key] = {c: v for c, v in r.items() if c not in MEASURED_COLUMNS}
    return out


@pytest.fixture(scope="module")
def sequential(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("seq")
    specs = sweep_specs(PAPER, CONFIGS, SEEDS)
    result = run_sweep(specs, out, jobs=1)
    assert (result.total, result.skipped, len(result.new), result.workers) == (100, 0, 100, 1)
    return out / "runs.csv"


def test_grid_expands_and_deterministic_planners_run_once():
    specs = sweep_specs(PAPER[:2], {"pgpp": [{}, {"branch_probability": 0.3}], "astar8": [{}]},
                        [0, 1, 2])  # fmt: skip
    assert len(specs) == 2 * (2 * 3 + 1)
    assert {s.seed for s in specs if s.planner == "astar8"} == {None}
    pgpp = [s for s in specs if s.planner == "pgpp"]
    assert {s.settings["branch_probability"] for s in pgpp} == {0.2, 0.3}
    assert len({s.config for s in pgpp}) == 2
    # The same run named twice is one run.
    assert len(sweep_specs([PAPER[0], PAPER[0]], {"astar8": [{}]}, [0])) == 1
    clash = WorldSource(PAPER[1].path, PAPER[1].text.replace("circles-2", "circles-1"), "toml",
                        "other")  # fmt: skip
    with pytest.raises(ParameterError, match="two different world files are named 'circles-1'"):
        sweep_specs([PAPER[0], clash], {"astar8": [{}]}, [0])
    with pytest.raises(ParameterError, match="unknown"):
        sweep_specs(PAPER, {"pgpp": [{"nope": 1}]}, [0])


def test_rows_carry_the_provenance(sequential):
    rows = read_runs(sequential)
    assert len(rows) == 100
    assert {r.preset for r in rows} == {"default", "extended"}
    assert len({r.config for r in rows}) == 2  # two configurations told apart
    for r in rows:
        assert r.status == "solved" and r.valid and r.workers == 1
        assert r.version and len(r.world_sha256) == 64 and r.optimum > 0
        assert json.loads(r.params) == planner_settings("pgpp", {"params": PGPPParams.preset(
            r.preset)})  # fmt: skip
        assert r.length >= r.optimum - 1e-3


def test_local_cluster_gives_the_same_rows(sequential, tmp_path):
    out = tmp_path / "par"
    code = main(["sweep", *SWEEP_ARGS, "--jobs", "2", "--out", str(out)])
    assert code == 0
    assert _rows(out / "runs.csv") == _rows(sequential)
    assert {r.workers for r in read_runs(out / "runs.csv")} == {2}  # parallel times say so
    assert json.loads((out / "sweep.json").read_text())["calls"][0]["workers"] == 2


def test_a_scheduler_started_apart_gives_the_same_rows(sequential, tmp_path):
    from dask.distributed import Client

    import pgpp_geo

    bin_dir = Path(sys.executable).parent
    # The workers import the very pgpp_geo this test imports (not another install of it).
    env = {**os.environ, "PYTHONPATH": str(Path(pgpp_geo.__file__).resolve().parents[1])}
    # Port 0: the scheduler binds a free port itself and writes its address to the file.
    info = tmp_path / "scheduler.json"
    scheduler = subprocess.Popen(
        [str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
         "--scheduler-file", str(info), "--no-dashboard", "--dashboard-address",
         "127.0.0.1:0"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
    )  # fmt: skip
    address = None
    while address is None:
        assert scheduler.poll() is None, "the scheduler ended before writing its address"
        try:
            address = json.loads(info.read_text())["address"]
        except (OSError, ValueError, KeyError):  # not written yet, or half written
            time.sleep(0.01)
    port = int(address.rsplit(":", 1)[1])
    workers = subprocess.Popen(
        [str(bin_dir / "dask"), "worker", "--scheduler-file", str(info), "--nworkers", "2",
         "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
    )  # fmt: skip
    try:
        with Client(f"tcp://127.0.0.1:{port}", timeout=30) as client:
            client.wait_for_workers(2, timeout=60)  # the cluster is up before the sweep
        out = tmp_path / "ext"
        args = ["sweep", *SWEEP_ARGS, "--scheduler", f"tcp://127.0.0.1:{port}"]
        assert main([*args, "--out", str(out)]) == 0
        assert _rows(out / "runs.csv") == _rows(sequential)
        assert {r.workers for r in read_runs(out / "runs.csv")} == {2}
    finally:
        try:  # the quick way down: the scheduler tells its workers to close
            with Client(f"tcp://127.0.0.1:{port}", timeout=5) as client:
                client.shutdown()
        except OSError:
            pass
        for proc in (workers, scheduler):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in (workers, scheduler):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)


def test_killed_halfway_and_resumed_ends_with_every_run_once(sequential, tmp_path):
    out = tmp_path / "k"
    results = out / "runs.csv"
    cmd = [sys.executable, "-m", "pgpp_geo", "sweep", *SWEEP_ARGS, "--jobs", "1", "--out",
           str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and results.read_bytes().count(b"\n") > 40:
                break
            time.sleep(0.002)
        proc.kill()  # SIGKILL: no handler, no clean-up
    finally:
        proc.wait(timeout=10)
    kept = len(read_runs(results))
    # What the kill left: whole rows, each run once and each the very row of the sequential
    # sweep (a subset of it, whenever the kill came; the last may be torn, read_runs skips it).
    complete = results.read_bytes().rsplit(b"\n", 1)[0] + b"\n"
    whole = tmp_path / "whole.csv"
    whole.write_bytes(complete)
    left = _rows(whole)  # fails on a run done twice
    reference = _rows(sequential)
    assert len(left) == kept and all(left[key] == reference[key] for key in left)
    # A row torn by a kill mid-write is cut off on resume.
    with results.open("a", encoding="utf-8") as fh:
        fh.write("circles-1,pgpp,9,sol")
    assert main(["sweep", *SWEEP_ARGS, "--jobs", "1", "--out", str(out)]) == 2  # no --resume
    assert main(["sweep", *SWEEP_ARGS, "--jobs", "1", "--out", str(out), "--resume"]) == 0
    rows = _rows(results)
    assert len(rows) == 100 and rows == _rows(sequential)
    calls = json.loads((out / "sweep.json").read_text())["calls"]
    assert calls[-1]["already_done"] == kept
    # Resumed again: nothing left to plan.
    again = run_sweep(sweep_specs(PAPER, CONFIGS, SEEDS), out, resume=True)
    assert (again.skipped, len(again.new)) == (100, 0)


def test_a_failing_run_is_a_row_and_the_sweep_goes_on(tmp_path, monkeypatch):
    import pgpp_geo.experiments.runner as runner

    specs = sweep_specs(PAPER[:1], {"astar8": [{}], "pgpp": [{}]}, [0])
    real = runner.execute

    def flaky(spec, world, **kw):
        if spec.planner == "astar8":
            raise RuntimeError("boom")
        return real(spec, world, **kw)

    monkeypatch.setattr(runner, "execute", flaky)
    result = run_sweep(specs, tmp_path, jobs=1)
    by_planner = {r.planner: r for r in result.new}
    assert by_planner["astar8"].status == "error" and "RuntimeError: boom" in (
        by_planner["astar8"].error
    )
    assert by_planner["pgpp"].status == "solved" and result.errors == 1


def test_cli_grid_of_params_options_and_a_random_family(tmp_path, capsys):
    out = tmp_path / "g"
    code = main(["sweep", "--random", "60x40:4:2", "--planners", "pgpp,astar8",
                 "--param", "branch_probability=0.1:0.3:0.1", "--option",
                 "astar8.corner_cutting=true,false", "--seeds", "2", "--jobs", "1",
                 "--out", str(out), "--quiet"])  # fmt: skip
    assert code == 0
    rows = read_runs(out / "runs.csv")
    worlds = sorted((out / "worlds").iterdir())
    assert len(worlds) == 2 and {r.world for r in rows} == {w.stem for w in worlds}
    assert len(rows) == 2 * (3 * 2 + 2)
    bp = {json.loads(r.params)["branch_probability"] for r in rows if r.planner == "pgpp"}
    assert bp == {0.1, 0.2, 0.3}
    assert main(["sweep", "--param", "branch_probability=1:0:1", "--out", str(out)]) == 2
    assert main(["sweep", "--planners", "astar8", "--presets", "paper", "--out", str(out)]) == 2
    # The report: grouped by a setting, and bench's tables per world.
    capsys.readouterr()
    assert main(["report", str(out), "--by", "planner,branch_probability", "--quiet"]) == 0
    assert (out / "report" / "summary.csv").is_file()
    assert main(["report", str(out), "--by", "nope"]) == 2


def test_report_makes_bench_tables_from_rows(sequential, tmp_path):
    rows = load_runs([sequential])
    groups = group_summary(rows, ["preset"])
    assert [(g.key, g.runs, g.valid) for g in groups] == [(("default",), 50, 50),
                                                           (("extended",), 50, 50)]  # fmt: skip
    # The extended preset is within 2 % of the optimum on the paper's maps (docs/algorithm.md).
    assert groups[1].ratio[0] < 1.02 < groups[0].ratio[2]
    bench = bench_tables(rows, ["world", "planner", "preset"])
    assert bench is not None and bench.planners == ["pgpp [default]", "pgpp [extended]"]
    assert "| pgpp [extended] |" in bench.table7()
    assert bench.summary("circles-1", "pgpp [default]").paper is not None  # the paper's row
    files = write_report(rows, tmp_path / "r", figures=False)
    assert {"summary.md", "table7.md", "table8.md", "circles-1.md", "report.md"} <= set(files)
    assert "every time measured sequentially" in files["report.md"].read_text()
    assert list(RUN_COLUMNS)[:3] == ["world", "planner", "seed"]
