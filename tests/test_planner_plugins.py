"""A planner added by another package through the ``pgpp_geo.planners`` entry point."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pgpp_geo import load_world
from pgpp_geo.cli import main
from pgpp_geo.errors import ParameterError
from pgpp_geo.planning.registry import ENTRY_POINT_GROUP, get_planner, planner_names

WORLD = str(Path(__file__).parent.parent / "worlds" / "paper" / "circles-1.toml")

# A whole installed distribution: its module and its dist-info with the entry point.
PLUGIN = '''
"""The straight line from start to goal: valid only when nothing is in the way."""
import numpy as np
from pgpp_geo.planning.lifecycle import Outcome, run_plan
from pgpp_geo.planning.result import PlanStatus


def plan_straight(world, *, seed=None, max_iterations=None, recorder=None):
    def search(active):
        return Outcome(np.array([world.start, world.goal]), PlanStatus.NO_PATH, 1)

    return run_plan(world, "straight", search, seed=seed, recorder=recorder)
'''


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    (tmp_path / "straight_planner.py").write_text(PLUGIN)
    info = tmp_path / "straight_planner-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: straight-planner\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        f"[{ENTRY_POINT_GROUP}]\nstraight = straight_planner:plan_straight\n"
        "pgpp = straight_planner:plan_straight\nbroken = straight_planner:nosuch\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    return "straight"


def test_an_installed_planner_is_registered(plugin: str) -> None:
    assert plugin in planner_names()
    result = get_planner(plugin)(load_world("worlds/paper/rectangles-2.toml"), seed=0)
    assert result.planner == "straight"
    # The straight line crosses obstacles there: the exact check, not the plugin, decides.
    assert result.status.value == "invalid_path"
    # A built-in name is never replaced by an installed one.
    assert get_planner("pgpp").__module__ == "pgpp_geo.pgpp.planner"
    with pytest.raises(ParameterError, match="entry point 'straight_planner:nosuch'"):
        get_planner("broken")


def test_an_installed_planner_runs_in_plan_and_bench(
    plugin: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plan", WORLD, "--planner", plugin, "--json"]) in (0, 1)
    out = json.loads(capsys.readouterr().out)
    assert out["planner"] == "straight" and out["iterations"] == 1
    bench = tmp_path / "bench"
    args = ["--seeds", "1", "--out", str(bench), "--quiet", "--no-warmup", "--timing-repeats", "1"]
    code = main(["bench", WORLD, "--planners", f"{plugin},astar8", *args])
    assert code == 0
    assert "| straight |" in (bench / "circles-1.md").read_text()
