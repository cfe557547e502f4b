"""Provenance in result.json and runs.csv, `pgpp plan --replay`, the packaged worlds,
the version, `pgpp world random`, and bench's file names (issue 10)."""

from __future__ import annotations

import csv
import hashlib
import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pgpp_geo
from pgpp_geo.baselines.optimum import plan_optimal
from pgpp_geo.cli import main
from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.provenance import planner_call, planner_settings
from pgpp_geo.io.resources import world_file, world_files
from pgpp_geo.io.worldfile import load_world

CIRCLES = world_file("paper/circles-1")


@pytest.mark.parametrize(
    ("planner", "extra"),
    [
        ("pgpp", ["--param", "branch_probability=0.3", "--preset", "extended"]),
        ("de", ["--param", "population=12", "--max-iterations", "30"]),
        ("astar8", ["--param", "cell_size=0.5"]),
    ],
)
def test_result_json_round_trips_to_the_identical_path(tmp_path, capsys, planner, extra):
    first = tmp_path / "a"
    argv = ["plan", str(CIRCLES), "--planner", planner, "--seed", "3", *extra]
    assert main([*argv, "--out", str(first)]) == 0
    data = json.loads((first / "result.json").read_text())
    prov = data["provenance"]
    assert prov["planner"] == planner and prov["seed"] == 3
    assert prov["version"] == pgpp_geo.__version__
    assert prov["world"]["sha256"] == hashlib.sha256(CIRCLES.read_bytes()).hexdigest()
    if planner == "pgpp":
        assert prov["preset"] == "extended"
        assert prov["settings"]["branch_probability"] == 0.3
        assert prov["settings"]["path_output"] == "taut"  # every value, the preset's too
    if planner == "de":
        assert prov["settings"]["population"] == 12 and prov["max_iterations"] == 30
        assert prov["settings"]["mutation"] == 0.5  # a default, filled in
    capsys.readouterr()
    again = tmp_path / "b"
    assert main(["plan", "--replay", str(first / "result.json"), "--out", str(again)]) == 0
    assert "replay: identical path" in capsys.readouterr().err
    redo = json.loads((again / "result.json").read_text())
    assert redo["path"] == data["path"] and len(data["path"]) > 1
    assert redo["provenance"]["settings"] == prov["settings"]


def test_replay_refuses_a_changed_world_and_conflicting_flags(tmp_path, capsys):
    out = tmp_path / "a"
    assert main(["plan", str(CIRCLES), "--seed", "1", "--out", str(out)]) == 0
    result = str(out / "result.json")
    moved = tmp_path / "w.toml"
    moved.write_text(CIRCLES.read_text() + "\n# edited\n")
    capsys.readouterr()
    assert main(["plan", str(moved), "--replay", result]) == 2
    assert "not the same world" in capsys.readouterr().err
    assert main(["plan", "--replay", result, "--seed", "2"]) == 2
    assert main(["plan", "--replay", result, "--param", "branch_probability=0.1"]) == 2
    assert main(["plan"]) == 2
    (tmp_path / "old.json").write_text(json.dumps({"planner": "pgpp", "path": []}))
    assert main(["plan", "--replay", str(tmp_path / "old.json")]) == 2
    assert "no provenance" in capsys.readouterr().err


def test_settings_call_back_exactly():
    world = load_world(CIRCLES)
    from pgpp_geo.planning.registry import get_planner

    for name, options in (("pgpp", {"branch_probability": 0.4}), ("astar", {"step": 8})):
        settings = planner_settings(name, options)
        a = get_planner(name)(world, seed=5, **options)
        b = get_planner(name)(world, seed=5, **planner_call(name, settings))
        assert np.array_equal(a.path, b.path)
    with pytest.raises(ParameterError, match="unknown"):
        planner_settings("astar", {"nope": 1})


def test_bench_rows_carry_the_provenance(tmp_path):
    out = tmp_path / "b"
    argv = ["bench", str(CIRCLES), "--planners", "pgpp,astar8", "--seeds", "2",
            "--option", "pgpp.branch_probability=0.3", "--timing-repeats", "1", "--no-warmup",
            "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    with (out / "runs.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3
    for r in rows:
        assert r["version"] == pgpp_geo.__version__ and r["workers"] == "1"
        assert r["world_sha256"] == hashlib.sha256(CIRCLES.read_bytes()).hexdigest()
        assert float(r["optimum"]) > 0 and r["config"]
    pgpp = [r for r in rows if r["planner"] == "pgpp"]
    assert {json.loads(r["params"])["branch_probability"] for r in pgpp} == {0.3}
    assert {r["seed"] for r in pgpp} == {"0", "1"}


@pytest.mark.slow  # a benchmark of six worlds
def test_bench_world_names_never_write_outside_out_nor_over_its_files(tmp_path):
    worlds = tmp_path / "w"
    worlds.mkdir()
    names = ["../../x", str(tmp_path / "abs" / "y"), "runs", "report", "sub/dir", "table7"]
    files = []
    for k, name in enumerate(names):
        f = worlds / f"w{k}.toml"
        text = world_file("paper/circles-2").read_text()
        f.write_text(f"name = {json.dumps(name)}\n" + text.replace('name = "circles-2"\n', ""))
        files.append(str(f))
    out = tmp_path / "deep" / "out"
    argv = ["bench", *files, "--planners", "astar8", "--seeds", "1", "--timing-repeats", "1",
            "--no-warmup", "--out", str(out), "--quiet"]  # fmt: skip
    assert main(argv) == 0
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert all(p.parts[0] in ("w", "deep") for p in written), written
    assert all(p.parent == Path("deep/out") for p in written if p.parts[0] == "deep")
    with (out / "runs.csv").open(newline="") as fh:
        assert [r["world"] for r in csv.DictReader(fh)] == names  # runs.csv kept whole
    assert (out / "report.md").read_text().startswith("# Benchmark")
    tables = {p.name for p in out.iterdir()}
    assert {"x.md", "world-runs.md", "world-report.md", "sub_dir.md",
            "world-table7.md"} <= tables  # fmt: skip
    # The absolute name (a folder of tmp_path, never a system path) in one flat name.
    assert len([t for t in tables if t.endswith("_abs_y.md") and "/" not in t]) == 1


def test_bench_unwritable_out_is_found_before_planning(tmp_path, capsys, monkeypatch):
    import pgpp_geo.experiments.runner as runner

    monkeypatch.setattr(runner, "execute", lambda *a, **k: pytest.fail("planned"))
    blocker = tmp_path / "file"
    blocker.write_text("")
    argv = ["bench", str(CIRCLES), "--planners", "astar8", "--seeds", "1", "--quiet"]
    assert main([*argv, "--out", str(blocker / "out")]) == 2
    assert "cannot write there" in capsys.readouterr().err


def test_packaged_worlds_version_and_module_entry(tmp_path):
    assert world_files("paper")[0].stem == "circles-1"
    assert all(p.is_file() for p in world_files("more"))
    assert pgpp_geo.__version__ == importlib.metadata.version("pgpp_geo")
    with pytest.raises(ParameterError, match="known: paper/circles-1"):
        world_file("paper/nope")
    # From another folder: `python -m pgpp_geo` and --version.
    done = subprocess.run([sys.executable, "-m", "pgpp_geo", "--version"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)  # fmt: skip
    assert done.returncode == 0 and done.stdout.strip() == f"pgpp {pgpp_geo.__version__}"


@pytest.mark.slow  # generates and proves worlds
def test_world_random_writes_checked_solvable_worlds(tmp_path, capsys):
    folder = tmp_path / "fam"
    assert main(["world", "random", str(folder), "--size", "80x60", "--obstacles", "8",
                 "--count", "3", "--seed", "4", "--coverage", "0.25"]) == 0  # fmt: skip
    files = sorted(folder.iterdir())
    assert len(files) == 3
    assert main(["world", "check", *map(str, files)]) == 0
    for f in files:
        world = load_world(f)
        assert len(world.obstacles) == 8 and world.bounds == (0.0, 0.0, 80.0, 60.0)
        assert plan_optimal(world).solved  # a path, by the exact optimum
    # Same seeds, same files.
    again = tmp_path / "again"
    assert main(["world", "random", str(again), "--size", "80x60", "--obstacles", "8",
                 "--count", "3", "--seed", "4", "--coverage", "0.25"]) == 0  # fmt: skip
    assert [f.read_text() for f in files] == [f.read_text() for f in sorted(again.iterdir())]
    one = tmp_path / "one.json"
    assert main(["world", "random", str(one), "--kinds", "circle"]) == 0
    assert {o.kind for o in load_world(one).obstacles} == {"circle"}
    assert main(["world", "random", str(one), "--count", "2"]) == 2
    with pytest.raises(SystemExit) as usage:
        main(["world", "random", str(one), "--size", "0x5"])
    assert usage.value.code == 2


def test_the_package_loads_its_names_on_first_use() -> None:
    """``import pgpp_geo`` (and the command's start) loads no numpy; every public name
    still resolves, and ``__all__`` lists exactly the lazily loaded ones."""
    code = (
        "import sys, pgpp_geo, pgpp_geo.cli\n"
        "assert 'numpy' not in sys.modules, 'numpy loaded'\n"
        "assert sorted(pgpp_geo.__all__) == sorted([*pgpp_geo._SOURCES, '__version__'])\n"
        "assert all(getattr(pgpp_geo, n) is not None for n in pgpp_geo.__all__)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
