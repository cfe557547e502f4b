"""The benchmark (tables, CSVs, CLI) and the OMPL peers behind the planner interface."""

from __future__ import annotations

import csv
import math
import sys
from dataclasses import replace

import numpy as np
import pytest

from pgpp_geo.cli import main
from pgpp_geo.errors import ParameterError, PGPPError
from pgpp_geo.experiments.bench import (
    PAPER,
    RUN_COLUMNS,
    SUMMARY_COLUMNS,
    RunRecord,
    _repeat_timing,
    paper_world_files,
    run_benchmark,
)
from pgpp_geo.geometry.collision import validate_path
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.planning.registry import PLANNERS, get_planner
from pgpp_geo.planning.result import PlanStatus

# The optimum is the shortest path around obstacles grown by 1e-4, so it exceeds the true
# infimum by O(1e-4); a valid path may come that close to the obstacles.
OPTIMUM_SLACK = 1e-3

WORLDS = {p.stem: p for p in paper_world_files()}


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    worlds = [WORLDS["circles-2"], WORLDS["rectangles-1"]]
    return run_benchmark(worlds, ["pgpp", "astar8", "optimal"], [0, 1], out_dir=out), out


def _read(path):
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow  # the benchmark fixture (3 planners, 2 worlds, 2 seeds)
def test_tables_have_a_row_per_planner_and_runs_per_seed(bench):
    result, _ = bench
    assert result.worlds == ["circles-2", "rectangles-1"]
    assert [(s.world, s.planner) for s in result.summaries] == [
        (w, p) for w in result.worlds for p in ("pgpp", "astar8", "optimal")
    ]
    for s in result.summaries:
        # Deterministic planners run once, PGPP once per seed.
        assert s.runs == (2 if s.planner == "pgpp" else 1)
        assert s.deterministic == (s.planner != "pgpp")
        assert s.paper == PAPER[s.world].get(s.planner)
    assert len(result.runs) == 2 * (2 + 1 + 1)
    assert {r.seed for r in result.runs if r.planner == "pgpp"} == {0, 1}
    assert {r.seed for r in result.runs if r.planner != "pgpp"} == {None}


@pytest.mark.slow  # the benchmark fixture (3 planners, 2 worlds, 2 seeds)
def test_valid_column_is_each_runs_fcl_verdict(bench):
    result, _ = bench
    for name in ("circles-2", "rectangles-1"):
        world = load_world(WORLDS[name])
        for planner in ("pgpp", "astar8", "optimal"):
            runs = [r for r in result.runs if r.world == name and r.planner == planner]
            verdicts = []
            for r in runs:
                # Re-plan (same seed -> same path) and check the path with fcl directly.
                again = get_planner(planner)(world, seed=r.seed)
                assert again.length == pytest.approx(r.length)
                verdicts.append(validate_path(world, again.path).valid)
            assert [r.valid for r in runs] == verdicts
            assert result.summary(name, planner).valid_runs == sum(verdicts)


@pytest.mark.slow  # the benchmark fixture (3 planners, 2 worlds, 2 seeds)
def test_optimum_is_below_every_valid_length(bench):
    result, _ = bench
    for r in result.runs:
        if r.valid:
            assert result.optimum[r.world] <= r.length + OPTIMUM_SLACK
    for s in result.summaries:
        assert s.gap >= -OPTIMUM_SLACK / s.optimum
        assert s.gap == pytest.approx(s.length[0] / s.optimum - 1)
    assert result.summary("circles-2", "optimal").gap == pytest.approx(0, abs=1e-5)


@pytest.mark.slow  # the benchmark fixture (3 planners, 2 worlds, 2 seeds)
def test_files_exist_and_csvs_parse_back(bench):
    result, out = bench
    for name in ("runs.csv", "report.md", "table7.md", "table7.csv", "table8.md", "table8.csv"):
        assert (out / name).is_file(), name
    for w in result.worlds:
        for ext in ("md", "csv", "png"):
            assert (out / f"{w}.{ext}").stat().st_size > 0
    runs = _read(out / "runs.csv")
    assert list(runs[0]) == list(RUN_COLUMNS)
    assert len(runs) == len(result.runs)
    for row, rec in zip(runs, result.runs, strict=True):
        assert row["world"] == rec.world and row["planner"] == rec.planner
        assert row["seed"] == ("" if rec.seed is None else str(rec.seed))
        assert row["status"] == rec.status
        assert (row["valid"] == "True") == rec.valid
        assert float(row["length"]) == rec.length
        assert int(row["iterations"]) == rec.iterations
        assert float(row["time_s"]) == rec.time_s
    for w in result.worlds:
        rows = _read(out / f"{w}.csv")
        assert list(rows[0]) == list(SUMMARY_COLUMNS)
        for row in rows:
            s = result.summary(w, row["planner"])
            assert int(row["runs"]) == s.runs and int(row["valid_runs"]) == s.valid_runs
            assert float(row["time_median"]) == s.time_s[0]
            assert float(row["length_median"]) == s.length[0]
            assert (float(row["length_min"]), float(row["length_max"])) == s.length[1:]
            assert float(row["optimum"]) == result.optimum[w]
            assert float(row["gap"]) == s.gap
            paper = PAPER[w].get(s.planner)
            if paper is None:
                assert row["paper_length"] == row["paper_valid"] == ""
            else:
                assert float(row["paper_length"]) == paper.length
                assert float(row["paper_time_s"]) == paper.time_s
                assert row["paper_valid"] == str(paper.valid)
            # The medians in the CSV can be recomputed from runs.csv.
            lengths = sorted(
                float(r["length"]) for r in runs if r["world"] == w and r["planner"] == s.planner
            )
            assert float(row["length_median"]) == pytest.approx(float(np.median(lengths)))
    markdown = (out / f"{result.worlds[0]}.md").read_text()
    for planner in ("pgpp", "astar8", "optimal"):
        assert f"| {planner} |" in markdown
    ratios = {r["planner"]: float(r["ratio_to_pgpp"]) for r in _read(out / "table8.csv")}
    assert ratios["pgpp"] == 1.0


@pytest.mark.slow  # the benchmark fixture (3 planners, 2 worlds, 2 seeds)
def test_summary_tables_count_valid_runs(bench):
    result, _ = bench
    table7 = result.table7()
    for w in result.worlds:
        line = next(x for x in table7.splitlines() if x.startswith(f"| {w} |"))
        s = result.summary(w, "pgpp")
        assert f"{s.valid_runs}/{s.runs}" in line
    total = sum(s.valid_runs for s in result.summaries if s.planner == "pgpp")
    assert result.success_rate("pgpp") == total / 4
    assert result.reference == "pgpp"
    assert result.time_ratio("circles-2", "pgpp") == 1.0


def test_deterministic_planners_plan_once_timed_over_repeats():
    result = run_benchmark([WORLDS["circles-2"]], ["astar8", "optimal"], [0, 1], timing_repeats=3)
    # One record per world and planner, whatever the seeds and repeats.
    assert [(r.planner, r.seed) for r in result.runs] == [("astar8", None), ("optimal", None)]
    assert all(s.runs == 1 and s.deterministic for s in result.summaries)
    assert result.timing_repeats == 3
    assert "one plan (the seed does not change it), time the median of 3 repeats" in (
        result.world_table("circles-2")
    )
    assert "median of 3 repeats" in result.to_markdown()
    world = load_world(WORLDS["circles-2"])
    for r in result.runs:
        again = get_planner(r.planner)(world, seed=None)
        assert (r.length, r.iterations, r.valid) == (again.length, again.iterations, again.valid)


def test_repeat_timing_takes_the_median_and_catches_a_changed_path():
    world = load_world(WORLDS["rectangles-1"])
    first = get_planner("astar8")(world, seed=None)
    record = replace(RunRecord.from_result("rectangles-1", first), time_s=0.5)
    # The repeats' results are the real plan with times set, so the median is known.
    repeats = iter([replace(first, time_s=0.1), replace(first, time_s=0.3)])
    timed = _repeat_timing(record, first, 3, lambda: next(repeats))
    assert timed == replace(record, time_s=0.3)
    assert _repeat_timing(record, first, 1, lambda: pytest.fail("no repeat wanted")) == record
    # PGPP with another seed grows another path: not deterministic.
    pgpp = get_planner("pgpp")
    seed0 = pgpp(world, seed=0)
    with pytest.raises(PGPPError, match="'pgpp' on world 'rectangles-1' is not deterministic"):
        _repeat_timing(
            RunRecord.from_result("rectangles-1", seed0), seed0, 2, lambda: pgpp(world, seed=1)
        )


def test_bad_arguments_raise_before_running():
    with pytest.raises(ParameterError, match="unknown name"):
        run_benchmark([WORLDS["circles-1"]], ["pgpp", "nope"], [0])
    with pytest.raises(ParameterError, match="seeds"):
        run_benchmark([WORLDS["circles-1"]], ["pgpp"], [])
    with pytest.raises(ParameterError, match="reference"):
        run_benchmark([WORLDS["circles-1"]], ["pgpp"], [0], reference="astar")
    with pytest.raises(ParameterError, match="do not run"):
        run_benchmark([WORLDS["circles-1"]], ["pgpp"], [0], options={"de": {"population": 9}})
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ParameterError, match="timing_repeats"):
            run_benchmark([WORLDS["circles-1"]], ["astar"], [0], timing_repeats=bad)


def test_bench_completes_on_a_world_whose_optimum_is_refused(tmp_path, capsys, monkeypatch):
    """The exact optimum's graph limit refuses the world: the report says so, the other
    planners' results stand, and nothing dies (here with the limit lowered to 10)."""
    import pgpp_geo.baselines.optimum as optimum

    monkeypatch.setattr(optimum, "MAX_CANDIDATE_SEGMENTS", 10)
    out = tmp_path / "b"
    argv = ["bench", str(WORLDS["circles-2"]), "--seeds", "1", "--planners", "astar8,optimal"]
    assert main([*argv, "--timing-repeats", "1", "--out", str(out), "--quiet"]) == 0
    rows = {r["planner"]: r for r in _read(out / "runs.csv")}
    assert rows["optimal"]["status"] == "refused" and rows["optimal"]["valid"] == "False"
    assert rows["optimal"]["length"] == "" and rows["optimal"]["time_s"] == ""
    assert rows["astar8"]["status"] == "solved"
    report = (out / "report.md").read_text()
    assert "Exact optimum: refused (optimal: world 'circles-2' needs" in report
    assert "the limit is MAX_CANDIDATE_SEGMENTS = 10 " in report
    assert "| optimal |  | 1* | refused |" in report
    summary = {r["planner"]: r for r in _read(out / "circles-2.csv")}
    assert summary["astar8"]["optimum"] == "" and summary["astar8"]["gap"] == ""
    result = run_benchmark([WORLDS["circles-2"]], ["astar8", "optimal"], [0], timing_repeats=1)
    assert math.isnan(result.optimum["circles-2"])
    assert result.summary("circles-2", "optimal").refused
    assert result.summary("circles-2", "astar8").valid_runs == 1
    assert "refused" in result.table7()


def test_cli_bench_writes_tables(tmp_path, capsys):
    out = tmp_path / "b"
    code = main(
        [
            "bench",
            str(WORLDS["rectangles-2"]),
            "--seeds",
            "1",
            "--planners",
            "astar8,optimal",
            "--timing-repeats",
            "2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    assert "wrote" in capsys.readouterr().out
    rows = _read(out / "runs.csv")
    assert [r["planner"] for r in rows] == ["astar8", "optimal"]
    assert all(r["valid"] == "True" for r in rows)
    markdown = (out / "rectangles-2.md").read_text()
    assert "| astar8 |" in markdown and "time the median of 2 repeats" in markdown
    assert main(["bench", "--seeds", "0", "--out", str(out)]) == 2
    assert main(["bench", "--option", "bad", "--out", str(out)]) == 2
    assert main(["bench", "--timing-repeats", "0", "--out", str(out)]) == 2
    assert "--timing-repeats: must be >= 1, got 0" in capsys.readouterr().err


# --- OMPL peers ----------------------------------------------------------------------------

PEERS = ("ompl-rrtconnect", "ompl-bitstar")
ENDED = {PlanStatus.SOLVED, PlanStatus.INVALID_PATH, PlanStatus.ITERATION_LIMIT}


def test_peers_are_registered():
    for name in PEERS:
        assert name in PLANNERS
        assert callable(get_planner(name))


@pytest.mark.parametrize("name", PEERS)
@pytest.mark.parametrize("world_name", ["circles-1", "combination"])
@pytest.mark.ompl
def test_peer_paths_pass_the_fcl_check(name, world_name):
    world = load_world(WORLDS[world_name])
    result = get_planner(name)(world, seed=3, max_iterations=2000, time_limit=2.0)
    assert result.status in ENDED
    if result.solved:
        assert validate_path(world, result.path).valid
        np.testing.assert_array_equal(result.path[0], world.start)
        np.testing.assert_array_equal(result.path[-1], world.goal)
        assert result.length >= shortest_path_length(world) - OPTIMUM_SLACK


def shortest_path_length(world):
    from pgpp_geo.baselines.optimum import shortest_path

    return shortest_path(world)[1]


@pytest.mark.ompl
def test_rrtconnect_on_a_thousand_obstacles():
    """The peers' point and segment checks scale: RRTConnect + simplify on a 1000 x 1000
    world of 1000 random circles and rotated rectangles finds a valid path. A generous
    budget, so the test does not time anything (benchmarks/bench_checks.py does: 0.1-0.4 s
    within the default 1 s; the loop over every obstacle solved nothing in 10 s)."""
    from pgpp_geo import Circle, Rectangle, World
    from pgpp_geo.geometry.collision import checker_for

    rng = np.random.default_rng(0)
    obstacles = []
    for k in range(1000):
        centre = tuple(rng.uniform(0, 1000, 2))
        if k % 2:
            obstacles.append(Circle(centre, rng.uniform(5, 15)))
        else:
            obstacles.append(Rectangle(centre, tuple(rng.uniform(10, 30, 2)), rng.uniform(-90, 90)))
    ends = np.array([[10.0, 10.0], [990.0, 990.0]])
    free = tuple(o for o in obstacles if not o.contains_points(ends).any())
    world = World((0, 0, 1000, 1000), (10, 10), (990, 990), free)
    result = get_planner("ompl-rrtconnect")(world, seed=0, max_iterations=50_000, time_limit=60)
    assert result.solved and result.extra["simplified"]
    assert validate_path(world, result.path).valid
    checker = checker_for(world)
    assert all(checker.point_free(p) for p in result.path)


@pytest.mark.parametrize("name", PEERS)
@pytest.mark.ompl
def test_peers_same_seed_same_path(name):
    # OMPL reseeds its global generator per plan: reproducible in one process. BIT* only
    # under an iteration budget (a time budget stops after however many iterations fit).
    world = load_world(WORLDS["rectangles-1"])
    plan = get_planner(name)
    a, b = (plan(world, seed=7, max_iterations=1500, time_limit=5.0) for _ in range(2))
    c = plan(world, seed=8, max_iterations=1500, time_limit=5.0)
    assert a.solved and b.solved
    np.testing.assert_array_equal(a.path, b.path)
    assert a.iterations == b.iterations
    assert a.extra["ompl_seed"] == 8 and c.extra["ompl_seed"] == 9
    assert not np.array_equal(a.path, c.path)


@pytest.mark.ompl
def test_peer_budget_and_endpoints():
    world = load_world(WORLDS["combination"])
    tiny = get_planner("ompl-bitstar")(world, seed=1, max_iterations=1)
    assert tiny.status is PlanStatus.ITERATION_LIMIT and len(tiny.path) == 0
    inside = replace(world, start=(40.0, 40.0))  # centre of circle 12
    assert get_planner("ompl-rrtconnect")(inside, seed=1).status is PlanStatus.INVALID_START
    with pytest.raises(ParameterError, match="time_limit"):
        get_planner("ompl-rrtconnect")(world, seed=1, time_limit=0)


def test_peers_without_ompl_name_the_extra(monkeypatch):
    # A None entry in sys.modules makes `import ompl` raise ImportError, as if not installed.
    monkeypatch.setitem(sys.modules, "ompl", None)
    world = load_world(WORLDS["circles-1"])
    for name in PEERS:
        with pytest.raises(ParameterError, match=r"pip install -e '\.\[peers\]'"):
            get_planner(name)(world, seed=0)
    with pytest.raises(ParameterError, match="peers"):
        run_benchmark([WORLDS["circles-1"]], ["ompl-bitstar"], [0])


def test_bench_preset_labels_pgpp_in_every_table(tmp_path) -> None:
    from pgpp_geo.cli import main

    out = tmp_path / "b"
    world = "worlds/paper/circles-2.toml"
    code = main(["bench", world, "--planners", "pgpp,astar8", "--seeds", "2", "--preset",
                 "extended", "--out", str(out), "--quiet", "--no-warmup",
                 "--timing-repeats", "1"])  # fmt: skip
    assert code == 0
    rows = _read(out / "runs.csv")
    assert {r["preset"] for r in rows if r["planner"] == "pgpp"} == {"extended"}
    assert {r["preset"] for r in rows if r["planner"] == "astar8"} == {""}
    assert "| pgpp | extended |" in (out / "circles-2.md").read_text()
    assert "| pgpp [extended] |" in (out / "table7.md").read_text()
    assert "| pgpp [extended] |" in (out / "table8.md").read_text()
    refused = ["bench", world, "--planners", "astar8", "--preset", "paper", "--quiet"]
    assert main([*refused, "--out", str(tmp_path / "refused")]) == 2
