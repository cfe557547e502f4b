"""What the comparators share: option checks and the outcome with nothing to search."""

from __future__ import annotations

import math
from typing import TypeGuard

import numpy as np

from pgpp_geo.errors import ParameterError
from pgpp_geo.lifecycle import Outcome
from pgpp_geo.result import PlanStatus
from pgpp_geo.world import World

__all__ = ["check_int", "check_number", "check_positive", "trivial_outcome"]


def check_int(name: str, value: object, low: int) -> int:
    """``value`` as an int >= ``low``; a bool or anything else is a ParameterError."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ParameterError(f"{name}: must be an int >= {low}, got {value!r}")
    return int(value)


def _finite(value: object) -> TypeGuard[float]:
    """True for a finite int or float that is not a bool."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def check_number(name: str, value: object, low: float, high: float) -> float:
    """``value`` as a finite float in [low, high]; anything else is a ParameterError."""
    if not (_finite(value) and low <= value <= high):
        raise ParameterError(f"{name}: must be a number in [{low}, {high}], got {value!r}")
    return float(value)


def check_positive(name: str, value: object) -> float:
    """``value`` as a finite float > 0; a bool or anything else is a ParameterError."""
    if not (_finite(value) and value > 0):
        raise ParameterError(f"{name}: must be a finite number > 0, got {value!r}")
    return float(value)


def trivial_outcome(world: World) -> Outcome | None:
    """The outcome when there is nothing to search (start == goal), else None.

    The two-point path from start to goal; :func:`pgpp_geo.lifecycle.run_plan` has already
    ended a plan whose start or goal is not free.
    """
    if world.start != world.goal:
        return None
    return Outcome(np.array([world.start, world.goal]), PlanStatus.SOLVED, 0)
