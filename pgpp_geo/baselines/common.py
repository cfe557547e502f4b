"""What the comparators share: option checks and the outcome with nothing to search."""

from __future__ import annotations

import math
from numbers import Real
from typing import TypeGuard

import numpy as np

from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import to_float
from pgpp_geo.planning.lifecycle import Outcome
from pgpp_geo.planning.result import PlanStatus
from pgpp_geo.text import shown

__all__ = [
    "check_nonnegative",
    "check_number",
    "check_positive",
    "trivial_outcome",
]


def _finite(value: object) -> TypeGuard[float]:
    """True for a finite real number (numpy's too) that is not a bool.

    False for an int beyond the float range (``math.isfinite(10**400)`` raises OverflowError).
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, Real):
        return False
    return math.isfinite(to_float(value))


def check_number(name: str, value: object, low: float, high: float) -> float:
    """``value`` as a finite float in [low, high]; anything else is a ParameterError."""
    if not (_finite(value) and low <= value <= high):
        raise ParameterError(
            f"{name}: must be a number in [{low}, {high}], got {shown(repr(value))}"
        )
    return float(value)


def check_positive(name: str, value: object) -> float:
    """``value`` as a finite float > 0; a bool or anything else is a ParameterError."""
    if not (_finite(value) and value > 0):
        raise ParameterError(f"{name}: must be a finite number > 0, got {shown(repr(value))}")
    return float(value)


def check_nonnegative(name: str, value: object) -> float:
    """``value`` as a finite float >= 0; a bool or anything else is a ParameterError."""
    if not (_finite(value) and value >= 0):
        raise ParameterError(f"{name}: must be a finite number >= 0, got {shown(repr(value))}")
    return float(value)


def trivial_outcome(world: World) -> Outcome | None:
    """The outcome when there is nothing to search (start == goal), else None.

    The two-point path from start to goal; :func:`pgpp_geo.planning.lifecycle.run_plan` has already
    ended a plan whose start or goal is not free.
    """
    if world.start != world.goal:
        return None
    return Outcome(np.array([world.start, world.goal]), PlanStatus.SOLVED, 0)
