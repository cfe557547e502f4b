"""The OMPL peers' options (their plans are tested with the benchmark, tests/test_bench.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgpp_geo.errors import ParameterError
from pgpp_geo.peers import plan_ompl_bitstar, plan_ompl_rrtconnect
from pgpp_geo.result import PlanStatus
from pgpp_geo.world import World

OPEN = World((0, 0, 20, 20), (1, 1), (19, 19), ())


@pytest.mark.parametrize(
    ("plan", "option", "value"),
    [
        (plan_ompl_rrtconnect, "time_limit", True),
        (plan_ompl_rrtconnect, "time_limit", math.inf),
        (plan_ompl_bitstar, "time_limit", "1"),
        (plan_ompl_rrtconnect, "extension_range", 0),
        (plan_ompl_rrtconnect, "extension_range", True),
        (plan_ompl_rrtconnect, "extension_range", math.inf),
        (plan_ompl_rrtconnect, "extension_range", math.nan),
        (plan_ompl_bitstar, "samples_per_batch", 0),
        (plan_ompl_bitstar, "samples_per_batch", 2.0),
        (plan_ompl_bitstar, "samples_per_batch", True),
        (plan_ompl_bitstar, "max_iterations", 0),
    ],
)
def test_bad_options(plan, option: str, value: object) -> None:
    pytest.importorskip("ompl")
    with pytest.raises(ParameterError, match=f"{option}: must be"):
        plan(OPEN, seed=1, **{option: value})


def test_numeric_options_of_numpy_types() -> None:
    pytest.importorskip("ompl")
    bit = plan_ompl_bitstar(OPEN, seed=1, samples_per_batch=np.int64(20), max_iterations=50)
    rrt = plan_ompl_rrtconnect(OPEN, seed=1, extension_range=np.float64(5.0), time_limit=1)
    assert bit.status is rrt.status is PlanStatus.SOLVED
