"""pgpp report: the same rows in any order give the same files; times over the solved runs
(a planner that fails fast is not fast); success with its Wilson interval; labels without
stray commas; the figures, the heat maps at many worlds, and the exports."""

from __future__ import annotations

import math
import random
import shutil
import sqlite3
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from pgpp_geo.cli import main
from pgpp_geo.experiments.records import RUN_COLUMNS, RunRecord
from pgpp_geo.experiments.report import (
    bench_tables,
    group_label,
    group_summary,
    sort_records,
    wilson_interval,
    write_ompl_logs,
    write_parquet,
    write_report,
)

DATA = Path(__file__).parent / "data"


def _rows() -> list[RunRecord]:
    """Three planners on twelve worlds: pgpp solves slowly, astar8 fails fast on half the
    worlds, rrt solves fast; deterministic values (no planning)."""
    out = []
    for w in range(12):
        world, sha = f"w-{w}", f"{w:064d}"
        for seed in range(4):
            out.append(RunRecord(world, "pgpp", seed, "solved", True, 110.0 + seed, 30, 0.5,
                                 "default", optimum=100.0, config="p1", world_sha256=sha,
                                 params='{"branch_probability": 0.2}'))  # fmt: skip
            out.append(RunRecord(world, "rrt", seed, "solved", True, 130.0, 9, 0.02, "",
                                 optimum=100.0, config="r1", world_sha256=sha))  # fmt: skip
        failed = w % 2 == 0
        out.append(RunRecord(world, "astar8", None, "no_path" if failed else "solved",
                             not failed, math.nan if failed else 105.0, 1,
                             0.0001 if failed else 2.0, "", optimum=100.0, config="a1",
                             world_sha256=sha))  # fmt: skip
    return out


def test_the_same_rows_in_any_order_give_the_same_report(tmp_path):
    rows = _rows()
    shuffled = rows[:]
    random.Random(4).shuffle(shuffled)
    assert sort_records(shuffled) == sort_records(rows)
    a = write_report(rows, tmp_path / "a", figures=False)
    b = write_report(shuffled, tmp_path / "b", figures=False)
    for name in a:
        assert a[name].read_bytes() == b[name].read_bytes(), name
    # Natural order: w-2 before w-10.
    worlds = [g.key[0] for g in group_summary(rows, ["world"])]
    assert worlds[:3] == ["w-0", "w-1", "w-2"] and worlds[-1] == "w-11"


def test_times_are_over_solved_runs_unless_failures_are_included():
    rows = _rows()
    (astar,) = [g for g in group_summary(rows, ["planner"]) if g.key == ("astar8",)]
    assert astar.time_s[0] == 2.0  # the six fast failures do not count
    (every,) = [
        g for g in group_summary(rows, ["planner"], include_failures=True) if g.key == ("astar8",)
    ]
    assert every.time_s[1] == 0.0001
    bench = bench_tables(rows, ["world", "planner", "preset"])
    assert bench is not None
    assert math.isnan(bench.summary("w-0", "astar8").time_s[0])  # no solved run: no time
    assert bench.summary("w-1", "astar8").time_s[0] == 2.0
    assert bench.planners == ["astar8", "pgpp [default]", "rrt"]  # sorted, no "astar8, "


def test_success_has_a_wilson_interval():
    low, high = wilson_interval(0, 10)
    assert low == 0.0 and 0.27 < high < 0.28  # not the normal interval's [0, 0]
    low, high = wilson_interval(5, 10)
    assert low == pytest.approx(0.2366, abs=1e-4) and high == pytest.approx(0.7634, abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    (astar,) = [g for g in group_summary(_rows(), ["planner"]) if g.key == ("astar8",)]
    assert astar.success_interval == wilson_interval(6, 12)


def test_labels_leave_empty_values_out():
    assert group_label(["planner", "preset"], ("astar8", "")) == "astar8"
    assert group_label(["planner", "preset"], ("pgpp", "extended")) == "pgpp [extended]"
    assert group_label(["planner", "preset", "branch_probability"], ("pgpp", "", 0.3)) == (
        "pgpp [branch_probability=0.3]"
    )


def test_figures_name_the_groups_and_heat_maps_cover_every_world(tmp_path):
    files = write_report(_rows(), tmp_path)
    for name in ("success.png", "time.png", "length_ratio.png", "time_to_solve.png",
                 "world_success.png", "world_length_ratio.png"):  # fmt: skip
        assert files[name].stat().st_size > 5000, name
    from matplotlib.image import imread

    # One row a world: the heat map grows with the worlds instead of squeezing them.
    tall = imread(files["world_success.png"]).shape[0]
    wide = imread(files["success.png"]).shape[0]
    assert tall > wide
    assert "![time_to_solve.png](time_to_solve.png)" in files["report.md"].read_text()
    assert "Times over the solved runs only" in files["report.md"].read_text()


def _ompl_script() -> str | None:
    return shutil.which("ompl_benchmark_statistics") or shutil.which(
        "ompl_benchmark_statistics", path=str(Path(sys.executable).parent)
    )


def _load_ompl(logs: list[Path], db: Path, how: str) -> None:
    """OMPL's ompl_benchmark_statistics on ``logs``: the installed script, or the vendored
    copy of what it calls (tests/data, BSD)."""
    script = _ompl_script()
    if how == "installed":
        if script is None:
            pytest.skip("OMPL's ompl_benchmark_statistics is not installed here")
        subprocess.run([script, *map(str, logs), "-d", str(db)], check=True,
                       capture_output=True)  # fmt: skip
        return
    import runpy

    ompl = runpy.run_path(str(DATA / "ompl_benchmark_statistics.py.txt"))
    ompl["readBenchmarkLog"](str(db), [str(p) for p in logs], False)
    ompl["computeViews"](str(db), False)


@pytest.mark.parametrize("how", ["installed", "vendored"])
def test_the_ompl_log_loads_into_ompls_database_with_every_run(tmp_path, how):
    rows = _rows()
    rows[0] = replace(rows[0], status="error", valid=False, error="ValueError: a; b at x.py:1")
    logs = write_ompl_logs(rows, tmp_path / "logs")
    assert len(logs) == 12
    db = tmp_path / "benchmark.db"
    _load_ompl(logs, db, how)
    con = sqlite3.connect(db)
    assert con.execute("SELECT COUNT(*) FROM experiments").fetchone() == (12,)
    assert con.execute("SELECT COUNT(*) FROM runs").fetchone() == (len(rows),)
    names = {n for (n,) in con.execute("SELECT name FROM plannerConfigs")}
    assert names == {"astar8", "pgpp [default]", "rrt"}
    columns = {c[1] for c in con.execute("PRAGMA table_info(runs)")}
    assert {
        "time",
        "solved",
        "correct_solution",
        "solution_length",
        "status",
        "seed",
        "iterations",
        "length_over_optimum",
        "workers",
        "host",
        "error",
    } <= columns
    solved = con.execute("SELECT SUM(solved), SUM(correct_solution) FROM runs").fetchone()
    assert solved == (sum(r.status == "solved" for r in rows), sum(r.valid for r in rows))
    (error,) = con.execute("SELECT error FROM runs WHERE pgpp_status = 'error'").fetchone()
    assert error == "ValueError: a, b at x.py:1"
    sha = con.execute("SELECT world_sha256 FROM experiments WHERE name = 'w-3'").fetchone()
    assert sha == (f"{3:064d}",)
    # Planner Arena's views are made.
    assert con.execute("SELECT COUNT(*) FROM bestPlannerConfigs").fetchone()[0] == 3


def test_parquet_export_has_every_row_and_typed_columns(tmp_path, capsys):
    pq = pytest.importorskip("pyarrow.parquet")
    rows = _rows()
    path = write_parquet(rows, tmp_path / "runs.parquet")
    table = pq.read_table(path)
    assert table.num_rows == len(rows) and table.column_names == list(RUN_COLUMNS)
    assert str(table.schema.field("time_s").type) == "double"
    assert str(table.schema.field("valid").type) == "bool"
    assert table.column("seed").null_count == 12  # astar8: no seed


def test_cli_report_exports(tmp_path, capsys):
    from pgpp_geo.experiments.records import RunsWriter

    with RunsWriter(tmp_path / "runs.csv") as w:
        w.write_all(_rows())
    code = main(["report", str(tmp_path), "--quiet", "--no-figures", "--include-failures",
                 "--ompl-log", str(tmp_path / "ompl")])  # fmt: skip
    assert code == 0
    out = capsys.readouterr().out
    assert "wrote 12 OMPL benchmark logs" in out and "ompl_benchmark_statistics" in out
    assert "Times over every run with a time" in (tmp_path / "report" / "report.md").read_text()


def test_rows_of_a_run_twice_are_reported(tmp_path, capsys):
    from pgpp_geo.experiments.records import RunsWriter

    rows = _rows()
    with RunsWriter(tmp_path / "runs.csv") as w:
        w.write_all(rows + rows[:3])
    assert main(["report", str(tmp_path), "--quiet", "--no-figures"]) == 0
    assert "warning: 3 rows repeat a run" in capsys.readouterr().err
    assert "**3 rows repeat a run" in (tmp_path / "report" / "report.md").read_text()
