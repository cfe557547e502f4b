"""`pgpp plan`: JSON result, files written, statuses as exit codes, bad input as errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pgpp_geo.cli import main
from pgpp_geo.io.pathfile import load_path

PAPER = Path(__file__).resolve().parents[1] / "worlds" / "paper"
CIRCLES = str(PAPER / "circles-1.toml")


def test_json_result_has_the_documented_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", CIRCLES, "--seed", "4", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("status", "path", "length", "iterations", "time_s", "valid"):
        assert key in result
    assert result["status"] == "solved" and result["valid"] is True
    assert result["seed"] == 4
    path = np.array(result["path"])
    assert path[0].tolist() == [7.0, 7.0] and path[-1].tolist() == [110.0, 71.0]
    assert result["length"] == pytest.approx(np.hypot(*np.diff(path, axis=0).T).sum())


def test_same_seed_same_json_path(capsys: pytest.CaptureFixture[str]) -> None:
    main(["plan", CIRCLES, "--seed", "9", "--json"])
    first = json.loads(capsys.readouterr().out)["path"]
    main(["plan", CIRCLES, "--seed", "9", "--json"])
    assert json.loads(capsys.readouterr().out)["path"] == first


@pytest.mark.matplotlib  # plan.png
def test_out_writes_path_result_picture_and_recording(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code = main(["plan", CIRCLES, "--seed", "1", "--out", str(out), "--rerun", str(out / "p.rrd")])
    assert code == 0
    for name in ("path.csv", "path.json", "result.json", "plan.png", "p.rrd"):
        assert (out / name).stat().st_size > 0, name
    result = json.loads((out / "result.json").read_text())
    np.testing.assert_array_equal(load_path(out / "path.csv"), np.array(result["path"]))
    np.testing.assert_array_equal(load_path(out / "path.json"), np.array(result["path"]))
    assert (out / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_unwritable_recording_is_an_error_but_the_result_is_saved(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    bad = tmp_path / "no" / "such" / "dir" / "p.rrd"
    assert main(["plan", CIRCLES, "--seed", "1", "--out", str(out), "--rerun", str(bad)]) == 2
    captured = capsys.readouterr()
    assert "recording not written" in captured.err and str(bad) in captured.err
    assert json.loads((out / "result.json").read_text())["status"] == "solved"


# Budgets that solve circles-1 from seed 0 (the searches' own defaults, DE 100 generations,
# ABC 200 cycles: at 30 ABC's best path still crosses an obstacle).
BUDGETS = {"astar": [], "astar8": [], "optimal": [], "de": ["100"], "abc": ["200"]}


@pytest.mark.parametrize("planner", sorted(BUDGETS))
def test_every_paper_planner_solves_from_the_command_line(
    planner: str, capsys: pytest.CaptureFixture[str]
) -> None:
    budget = [f"--max-iterations={n}" for n in BUDGETS[planner]]
    code = main(["plan", CIRCLES, "--planner", planner, "--seed", "0", "--json", *budget])
    result = json.loads(capsys.readouterr().out)
    assert (code, result["planner"], result["status"]) == (0, planner, "solved")
    # `valid` is the fcl verdict, and it passed.
    assert result["valid"] and result["validation"]["valid"]
    assert result["validation"]["hits"] == []
    # None shorter than the optimum (its exact length, 122.86), none absurdly long.
    assert 122.86 - 1e-2 <= result["length"] <= 2 * 122.86
    if budget:
        assert result["iterations"] <= int(BUDGETS[planner][0])


def test_start_inside_an_obstacle_is_a_status_not_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    world = tmp_path / "blocked.toml"
    world.write_text(
        "bounds = [0, 0, 50, 50]\nstart = [10, 10]\ngoal = [40, 40]\n\n"
        '[[obstacles]]\ntype = "circle"\ncenter = [10, 10]\nradius = 3\n'
    )
    assert main(["plan", str(world), "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["status"] == "invalid_start"


@pytest.mark.slow  # searches all the free space
def test_walled_in_goal_ends_with_a_status(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    walls = "".join(
        f'\n[[obstacles]]\ntype = "rectangle"\ncenter = [{x}, {y}]\nsize = [{w}, {h}]\n'
        for x, y, w, h in ((40, 30, 22, 2), (40, 50, 22, 2), (30, 40, 2, 22), (50, 40, 2, 22))
    )
    world = tmp_path / "walled.toml"
    world.write_text(f"bounds = [0, 0, 60, 60]\nstart = [5, 5]\ngoal = [40, 40]\n{walls}")
    assert main(["plan", str(world), "--seed", "0", "--max-iterations", "300", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["status"] in ("no_live_buds", "iteration_limit")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--param", "branch_probability=2"], "branch_probability: must be in [0, 1], got 2.0"),
        (["--param", "no_such=1"], "param 'no_such': unknown"),
        (["--param", "novalue"], "expected NAME=VALUE"),
        (["--param", "shadow_model=sharp"], "shadow_model: must be exact, polygon or grid"),
        (["--param", "max_iterations=ten"], "cannot read 'ten' as int"),
        (["--planner", "astar", "--param", "nosuch=1"], "astar: unknown option(s) ['nosuch']"),
        (["--planner", "de", "--param", "mutation=abc"], "mutation: must be a number"),
    ],
)
def test_bad_parameters_are_clear_errors(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plan", CIRCLES, *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pgpp: error: ") and message in err


def test_missing_world_file_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", "no/such/world.toml"]) == 2
    assert "no/such/world.toml" in capsys.readouterr().err


def test_bench_rejects_an_unknown_planner_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["bench", CIRCLES, "--planners", "astar", "--option", "astar.nosuch=1"]
    assert main([*args, "--out", str(tmp_path), "--quiet"]) == 2
    assert "astar: unknown option(s) ['nosuch']; known: cell_size" in capsys.readouterr().err


@pytest.mark.parametrize("seed", ["-1", "abc", "1.5"])
def test_bad_seed_is_a_usage_error(seed: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["plan", CIRCLES, "--seed", seed])
    assert info.value.code == 2
    assert f"argument --seed: must be an int >= 0, got '{seed}'" in capsys.readouterr().err


@pytest.mark.parametrize("planner", ["pgpp", "de", "abc"])
def test_negative_seed_in_python_is_a_parameter_error(planner: str) -> None:
    from pgpp_geo.errors import ParameterError
    from pgpp_geo.io.worldfile import load_world
    from pgpp_geo.planning.registry import get_planner

    with pytest.raises(ParameterError, match="seed: must be an int >= 0 or None, got -1"):
        get_planner(planner)(load_world(CIRCLES), seed=-1, max_iterations=2)


def test_preset_flag_sets_the_pgpp_preset(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", CIRCLES, "--preset", "extended", "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["extra"]["preset"] == "extended"
    assert out["extra"]["params"]["path_output"] == "taut"
    assert main(["plan", CIRCLES, "--planner", "astar", "--preset", "paper"]) == 2
    assert (
        "--preset: only for planners with presets (pgpp), got --planner astar"
        in capsys.readouterr().err
    )
