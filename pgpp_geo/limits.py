"""The numeric range the package supports, and the checks that hold a world to it.

Every exact test (point in shape, segment against shape, the optimum's visibility graph)
works in double precision on absolute coordinates. Its rounding error is a few units in the
last place of the largest coordinate involved, about ``1e-16 * |x|``. The verdicts the
package promises (``validate`` agrees with exact geometry on every gap of at least
:data:`GAP_RESOLUTION` times the world's size) therefore need the coordinates to stay within
a fixed multiple of the world's size, and squares of lengths (closed-form distances square
them) to stay far from overflow and underflow. The range below keeps the rounding at least
50 times under the promised resolution and every square inside the normal doubles:

- the world's size ``D`` (the longer side of the bounds) in ``[1e-8, 1e100]`` (the lower
  end keeps a margin from where A* and OMPL fail, see :data:`MIN_WORLD_SIZE`);
- the shorter side at least :data:`MIN_ASPECT` ``* D`` (grids stay about 2 million cells
  along the longer side at most);
- every coordinate and length (bounds, start, goal, obstacle centres, radii, sizes) at most
  :data:`MAX_SPAN` ``* D`` in magnitude: ``1e5 * D * 2.2e-16`` is ``2e-11 * D``;
- every obstacle extent (radius, both sides) at least :data:`MIN_FEATURE` ``* D``.

The world file loader rejects a file outside this range with the key and the value
(:mod:`pgpp_geo.io.worldfile`); :class:`~pgpp_geo.geometry.world.World` raises a GeometryError for
one
built in Python.

Examples
--------
>>> world_size((0, 0, 130, 90))
130.0
>>> coordinate_problem(1e160, 130.0)
'1e+160 is outside the supported range: |value| <= 1.3e+07 (1e5 times the world size 130)'
"""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import TypeGuard

from pgpp_geo.errors import ParameterError
from pgpp_geo.text import shown

__all__ = [
    "GAP_RESOLUTION",
    "MAX_COUNT",
    "MAX_SPAN",
    "MAX_WORLD_SIZE",
    "MIN_ASPECT",
    "MIN_FEATURE",
    "MIN_WORLD_SIZE",
    "at_least",
    "bounds_problem",
    "check_above",
    "check_int",
    "check_nonnegative",
    "check_number",
    "check_positive",
    "coordinate_problem",
    "extent_problem",
    "is_finite_number",
    "to_float",
    "world_size",
]

# Largest count option of any planner (sizes, steps, iteration budgets): beyond it numpy's
# arrays, numba's int64 counters and OMPL's unsigned ints overflow (2**63 population
# members, 10**400 waypoints), and no plan would end.
MAX_COUNT = 2**31 - 1
# Largest world size D (the longer side of the bounds): squares of coordinates up to
# MAX_SPAN * D (1e210) stay far from overflow; every planner was checked on the paper's
# combination map scaled to 1e90.
MAX_WORLD_SIZE = 1e100
# Smallest world size. The exact checks alone would go to 1e-100. On the paper's combination
# map scaled down (tests/test_robust_planners.py's `scaled`, seed 1) every planner ends as
# at D = 1 (the same statuses, the deterministic planners the same lengths) to D = 1.3e-13;
# at 1.3e-18 A* returns an invalid path and OMPL refuses a longest valid segment under its
# machine epsilon. PGPP, whose goal tolerance once added
# an absolute 1e-9 (13 s at D = 1.3e-10), is relative now and unchanged down to 1.3e-28.
# 1e-8 keeps five orders of magnitude from the first failure.
MIN_WORLD_SIZE = 1e-8
# Largest |coordinate| or length, in world sizes: rounding at 1e5 D is 2e-11 D, 50 times
# under GAP_RESOLUTION.
MAX_SPAN = 1e5
# Smallest obstacle extent (radius, side), in world sizes: the promised resolution.
MIN_FEATURE = 1e-9
# Smallest ratio of the bounds' shorter side to the longer one.
MIN_ASPECT = 1e-6
# Gaps of at least this many world sizes get the exact verdict from `validate`.
GAP_RESOLUTION = 1e-9


def check_int(name: str, value: object, low: int, high: int = MAX_COUNT) -> int:
    """``value`` as an int in [``low``, ``high``] (numpy ints too, returned as int).

    A bool or anything else is a ParameterError.
    """
    if isinstance(value, bool) or not isinstance(value, Integral) or int(value) < low:
        raise ParameterError(f"{name}: must be an int >= {low}, got {shown(repr(value))}")
    if int(value) > high:
        raise ParameterError(f"{name}: must be an int <= {high}, got {shown(repr(value))}")
    return int(value)


def to_float(value: object) -> float:
    """``float(value)``, but an int beyond the float range becomes +-inf.

    ``float(10**400)`` raises OverflowError; as +-inf, the caller's finiteness check refuses it
    with its own message. Anything ``float`` cannot take still raises TypeError or ValueError.
    """
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        return math.inf if value > 0 else -math.inf  # type: ignore[operator]


def is_finite_number(value: object) -> TypeGuard[float]:
    """True for a finite real number (numpy's too) that is not a bool.

    False for an int beyond the float range (``math.isfinite(10**400)`` raises OverflowError).
    """
    # numpy's bool is no Real; Python's bool is an int, so it is refused by name.
    if isinstance(value, bool) or not isinstance(value, Real):
        return False
    return math.isfinite(to_float(value))


def check_number(name: str, value: object, low: float, high: float) -> float:
    """``value`` as a finite float in [low, high]; anything else is a ParameterError."""
    if not (is_finite_number(value) and low <= value <= high):
        raise ParameterError(
            f"{name}: must be a number in [{low}, {high}], got {shown(repr(value))}"
        )
    return float(value)


def check_positive(name: str, value: object) -> float:
    """``value`` as a finite float > 0; a bool or anything else is a ParameterError."""
    if not (is_finite_number(value) and value > 0):
        raise ParameterError(f"{name}: must be a finite number > 0, got {shown(repr(value))}")
    return float(value)


def check_nonnegative(name: str, value: object) -> float:
    """``value`` as a finite float >= 0; a bool or anything else is a ParameterError."""
    if not (is_finite_number(value) and value >= 0):
        raise ParameterError(f"{name}: must be a finite number >= 0, got {shown(repr(value))}")
    return float(value)


def check_above(
    name: str, value: object, low: float = 0.0, strict: bool = True, high: float = math.inf
) -> float:
    """``value`` as a finite float above ``low`` and at most ``high``.

    Above is ``>`` with ``strict``, else ``>=``; a bool or anything else is a ParameterError
    saying the range.
    """
    if not (
        is_finite_number(value) and (value > low if strict else value >= low) and value <= high
    ):
        relation = ">" if strict else ">="
        top = f" and <= {high:g}" if math.isfinite(high) else ""
        raise ParameterError(
            f"{name}: must be a finite number {relation} {low}{top}, got {shown(repr(value))}"
        )
    return to_float(value)


def at_least(option: str, value: int | None, minimum: int, maximum: int = MAX_COUNT) -> None:
    """Refuse a command's int option outside [``minimum``, ``maximum``]; None passes.

    argparse takes any int, 10**400 too; None is an option not given.

    Raises
    ------
    ParameterError
        ``--count: must be >= 1, got 0`` when ``value`` < ``minimum``; ``--seeds: must be <=
        1000000, got ...`` above ``maximum``.
    """
    if value is not None and value < minimum:
        raise ParameterError(f"{option}: must be >= {minimum}, got {value}")
    if value is not None and value > maximum:
        raise ParameterError(f"{option}: must be <= {maximum}, got {shown(repr(value))}")


def _g(x: float) -> str:
    return f"{x:.6g}"


def world_size(bounds: tuple[float, float, float, float]) -> float:
    """The world's size ``D``: the longer side of ``bounds`` (xmin, ymin, xmax, ymax)."""
    xmin, ymin, xmax, ymax = bounds
    return float(max(xmax - xmin, ymax - ymin))


def bounds_problem(bounds: tuple[float, float, float, float]) -> str | None:
    """What puts valid (finite, non-empty, ordered) ``bounds`` outside the range, or None."""
    xmin, ymin, xmax, ymax = bounds
    size = world_size(bounds)
    if not math.isfinite(size):
        return f"the world size (longer side) overflows: {_g(size)}"
    if size < MIN_WORLD_SIZE:
        return (
            f"the world size (longer side) {size!r} is below the supported range "
            f"(>= {MIN_WORLD_SIZE:g})"
        )
    if size > MAX_WORLD_SIZE:
        return (
            f"the world size (longer side) {_g(size)} is above the supported range "
            f"(<= {MAX_WORLD_SIZE:g})"
        )
    short = min(xmax - xmin, ymax - ymin)
    if short < MIN_ASPECT * size:
        return (
            f"the shorter side {_g(short)} is under {MIN_ASPECT:g} times the longer side "
            f"{_g(size)}: outside the supported range"
        )
    for v in bounds:
        problem = coordinate_problem(v, size)
        if problem:
            return problem
    return None


def coordinate_problem(value: float, size: float) -> str | None:
    """Why coordinate ``value`` is outside the range of a world of size ``size``, or None."""
    limit = MAX_SPAN * size
    if abs(value) <= limit:
        return None
    return (
        f"{_g(value)} is outside the supported range: |value| <= {_g(limit)} "
        f"(1e5 times the world size {_g(size)})"
    )


def extent_problem(value: float, size: float) -> str | None:
    """Why obstacle extent ``value`` (> 0) is outside the range for world size ``size``."""
    if value < MIN_FEATURE * size:
        return (
            f"{value!r} is below the supported range: >= {_g(MIN_FEATURE * size)} "
            f"(1e-9 times the world size {_g(size)})"
        )
    return coordinate_problem(value, size)
