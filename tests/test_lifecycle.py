"""The common frame of a plan (pgpp_geo.planning.lifecycle.run_plan)."""

from __future__ import annotations

import numpy as np

from pgpp_geo.geometry.shapes import Circle
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.lifecycle import Outcome, run_plan
from pgpp_geo.planning.recorder import MemoryRecorder, Recorder
from pgpp_geo.planning.result import PlanStatus

FREE = World((0, 0, 20, 20), (1, 1), (19, 1), ())
START_IN_OBSTACLE = World((0, 0, 20, 20), (5, 5), (18, 18), (Circle((5, 5), 2.0),))


def straight(recorder: Recorder | None) -> Outcome:
    path = np.array([FREE.start, FREE.goal])
    return Outcome(path, PlanStatus.INVALID_PATH, 3, {"extra": {"cost": 18.0}})


def test_search_outcome_is_validated_and_recorded() -> None:
    recorder = MemoryRecorder()
    result = run_plan(FREE, "straight", straight, seed=4, recorder=recorder)
    assert result.status is PlanStatus.SOLVED
    assert (result.iterations, result.seed, result.extra) == (3, 4, {"cost": 18.0})
    assert (recorder.calls[0].kind, recorder.calls[0].data) == ("begin", "straight")
    assert (recorder.calls[-1].kind, recorder.calls[-1].data) == ("end", result)


def test_endpoint_failure_skips_the_search() -> None:
    def never(recorder: Recorder | None) -> Outcome:
        raise AssertionError("searched although the start is not free")

    result = run_plan(START_IN_OBSTACLE, "never", never, seed=None, recorder=None)
    assert result.status is PlanStatus.INVALID_START
    assert (result.iterations, result.extra) == (0, {})


def test_options_extra_holds_whatever_the_outcome() -> None:
    options = {"cell_size": 1.0}
    solved = run_plan(FREE, "straight", straight, seed=None, recorder=None, extra=options)
    assert list(solved.extra.items()) == [("cell_size", 1.0), ("cost", 18.0)]
    failed = run_plan(
        START_IN_OBSTACLE, "straight", straight, seed=None, recorder=None, extra=options
    )
    assert failed.extra == {"cell_size": 1.0}
    failed.extra["reason"] = "changed"
    assert options == {"cell_size": 1.0}  # the result holds its own dict
