"""pgpp_geo: plant-growth path planning (Zhou et al. 2016) over exact 2-D geometry."""

from pgpp_geo._version import __version__
from pgpp_geo.collision import PathValidation, SegmentHit, validate_path
from pgpp_geo.errors import (
    GeometryError,
    ParameterError,
    PathFileError,
    PGPPError,
    RecordingError,
    WorldFileError,
)
from pgpp_geo.geometry import Circle, Rectangle
from pgpp_geo.pgpp import PGPPParams, plan_pgpp
from pgpp_geo.planners import PLANNERS, get_planner
from pgpp_geo.result import PlanResult, PlanStatus, path_length
from pgpp_geo.world import World
from pgpp_geo.worldfile import load_world, save_world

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
