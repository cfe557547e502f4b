"""The one registry of planners, name -> function, used by the CLI and the benchmark.

Every planner is a :class:`Planner`: ``plan(world, *, seed=None, max_iterations=None,
recorder=None, **options) -> PlanResult``, imported only when asked for. The built-in ones
are :data:`PLANNERS`; an installed package adds its own through the entry-point group
:data:`ENTRY_POINT_GROUP` (``pgpp_geo.planners``), e.g. in its ``pyproject.toml``::

    [project.entry-points."pgpp_geo.planners"]
    straight = "my_package.straight:plan_straight"

after which ``get_planner("straight")``, ``pgpp plan --planner straight`` and ``pgpp bench
--planners straight`` run it. A built-in name cannot be replaced.
"""

from __future__ import annotations

import importlib
import inspect
from typing import TYPE_CHECKING, Any, Protocol

from pgpp_geo.errors import ParameterError

if TYPE_CHECKING:
    from pgpp_geo.geometry.world import World
    from pgpp_geo.planning.recorder import Recorder
    from pgpp_geo.planning.result import PlanResult

__all__ = [
    "ENTRY_POINT_GROUP",
    "PLANNERS",
    "Planner",
    "check_options",
    "get_planner",
    "planner_names",
]

# Where installed packages register planners (importlib.metadata entry points).
ENTRY_POINT_GROUP = "pgpp_geo.planners"


class Planner(Protocol):
    """What every planner is: a function of a world, keyword options, returning a result.

    A planner validates its options (a bad one is a ParameterError), returns a failed plan
    as a status, never raises for it, and reports ``SOLVED`` only for a path that passed
    the exact check (:func:`pgpp_geo.planning.lifecycle.run_plan` gives it that frame).
    """

    def __call__(
        self,
        world: World,
        *,
        seed: int | None = None,
        max_iterations: int | None = None,
        recorder: Recorder | None = None,
        **options: Any,
    ) -> PlanResult: ...


# name -> "module:function"; lazily imported so `pgpp world check` never loads scipy.
PLANNERS: dict[str, str] = {
    "pgpp": "pgpp_geo.pgpp.planner:plan_pgpp",
    "astar": "pgpp_geo.baselines.astar:plan_astar",
    "astar8": "pgpp_geo.baselines.astar:plan_astar8",
    "de": "pgpp_geo.baselines.de:plan_de",
    "abc": "pgpp_geo.baselines.abc:plan_abc",
    "optimal": "pgpp_geo.baselines.optimum:plan_optimal",
    # OMPL peers: registered always; without the `ompl` package they raise a ParameterError.
    "ompl-rrtconnect": "pgpp_geo.baselines.ompl_peers:plan_ompl_rrtconnect",
    "ompl-bitstar": "pgpp_geo.baselines.ompl_peers:plan_ompl_bitstar",
}


def _installed() -> dict[str, Any]:
    """Entry points of :data:`ENTRY_POINT_GROUP` by name, built-in names left out."""
    from importlib.metadata import entry_points  # 20 ms: a built-in planner needs none

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in PLANNERS}


def planner_names() -> list[str]:
    """Every planner name, built-in and installed, sorted."""
    return sorted({*PLANNERS, *_installed()})


def get_planner(name: str) -> Planner:
    """The planner registered as ``name``, built in or installed through an entry point.

    Raises
    ------
    ParameterError
        For an unknown name (the message lists the known ones), or an installed entry
        point that does not load.
    """
    if name in PLANNERS:
        module, func = PLANNERS[name].split(":")
        return getattr(importlib.import_module(module), func)
    installed = _installed()
    if name not in installed:
        known = ", ".join(planner_names())
        raise ParameterError(f"planner: unknown name {name!r}; known: {known}")
    try:
        return installed[name].load()
    except Exception as exc:  # an installed package's import error, named for the user
        raise ParameterError(
            f"planner {name!r}: entry point {installed[name].value!r} does not load: {exc}"
        ) from exc


# Keywords every planner takes; the rest of its signature are its own options.
COMMON_KEYWORDS = frozenset({"seed", "max_iterations", "recorder"})


def check_options(name: str, options: dict[str, object]) -> None:
    """Raise a ParameterError naming the options ``name``'s planner does not take.

    A planner that takes ``**overrides`` (PGPP) checks its own names.
    """
    parameters = inspect.signature(get_planner(name)).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        return
    known = sorted(
        n for n, p in parameters.items()
        if p.kind is inspect.Parameter.KEYWORD_ONLY and n not in COMMON_KEYWORDS
    )  # fmt: skip
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ParameterError(f"{name}: unknown option(s) {unknown}; known: {', '.join(known)}")
