"""What the comparators share: the outcome with nothing to search.

Their option checks are :mod:`pgpp_geo.limits`'s.
"""

from __future__ import annotations

import numpy as np

from pgpp_geo.geometry.world import World
from pgpp_geo.planning.lifecycle import Outcome
from pgpp_geo.planning.result import PlanStatus

__all__ = [
    "trivial_outcome",
]


def trivial_outcome(world: World) -> Outcome | None:
    """The outcome when there is nothing to search (start == goal), else None.

    The two-point path from start to goal; :func:`pgpp_geo.planning.lifecycle.run_plan` has already
    ended a plan whose start or goal is not free.
    """
    if world.start != world.goal:
        return None
    return Outcome(np.array([world.start, world.goal]), PlanStatus.SOLVED, 0)
