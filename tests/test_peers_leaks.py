"""OMPL plans free their C++ objects: no nanobind leak report when the process ends."""

from __future__ import annotations

import subprocess
import sys

import pytest

SCRIPT = """
from pgpp_geo import get_planner, load_world
from pgpp_geo.planning.recorder import MemoryRecorder
world = load_world("worlds/paper/circles-1.toml")
for name in ("ompl-rrtconnect", "ompl-bitstar"):
    plan = get_planner(name)
    assert plan(world, seed=1, max_iterations=200).path is not None
    assert plan(world, seed=2, max_iterations=200, recorder=MemoryRecorder()).path is not None
"""


def test_ompl_plans_leak_nothing_recorded_or_not() -> None:
    # A validator that held the planner (which holds the validator's SpaceInformation) made
    # a cycle through C++: nanobind printed "leaked N instances" at every exit.
    pytest.importorskip("ompl")
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, done.stderr
    assert "leaked" not in done.stderr, done.stderr
