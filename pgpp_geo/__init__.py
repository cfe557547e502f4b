"""pgpp_geo: plant-growth path planning (Zhou et al. 2016) over exact 2-D geometry.

The public names load on first use (PEP 562), so ``import pgpp_geo`` and the ``pgpp``
command's start import no numpy, numba, shapely or fcl: the command imports those inside its
Ctrl-C handling, where an interrupt ends with one line instead of a traceback.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from pgpp_geo._version import __version__

if TYPE_CHECKING:
    from pgpp_geo.errors import (
        GeometryError,
        ParameterError,
        PathFileError,
        PGPPError,
        RecordingError,
        WorldFileError,
    )
    from pgpp_geo.geometry.collision import PathValidation, SegmentHit, validate_path
    from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle
    from pgpp_geo.geometry.world import World
    from pgpp_geo.io.worldfile import load_world, save_world
    from pgpp_geo.pgpp import PGPPParams, plan_pgpp
    from pgpp_geo.planning.registry import PLANNERS, get_planner
    from pgpp_geo.planning.result import PlanResult, PlanStatus, path_length

# Public name -> the module that defines it.
_SOURCES = {
    "PathValidation": "geometry.collision",
    "SegmentHit": "geometry.collision",
    "validate_path": "geometry.collision",
    "GeometryError": "errors",
    "ParameterError": "errors",
    "PathFileError": "errors",
    "PGPPError": "errors",
    "RecordingError": "errors",
    "WorldFileError": "errors",
    "Circle": "geometry.shapes",
    "Polygon": "geometry.shapes",
    "Rectangle": "geometry.shapes",
    "PGPPParams": "pgpp",
    "plan_pgpp": "pgpp",
    "PLANNERS": "planning.registry",
    "get_planner": "planning.registry",
    "PlanResult": "planning.result",
    "PlanStatus": "planning.result",
    "path_length": "planning.result",
    "World": "geometry.world",
    "load_world": "io.worldfile",
    "save_world": "io.worldfile",
}

__all__ = [
    "PLANNERS",
    "Circle",
    "GeometryError",
    "PGPPError",
    "PGPPParams",
    "ParameterError",
    "PathFileError",
    "PathValidation",
    "PlanResult",
    "PlanStatus",
    "Polygon",
    "RecordingError",
    "Rectangle",
    "SegmentHit",
    "World",
    "WorldFileError",
    "__version__",
    "get_planner",
    "load_world",
    "path_length",
    "plan_pgpp",
    "save_world",
    "validate_path",
]


def __getattr__(name: str) -> Any:
    source = _SOURCES.get(name)
    if source is None:
        raise AttributeError(f"module 'pgpp_geo' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"pgpp_geo.{source}"), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_SOURCES])
