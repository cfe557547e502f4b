"""The planners the paper's is compared with, behind the common planner interface.

The paper's comparators: A* (step 4 and 8-connected), DE and ABC over a shared waypoint
encoding (:mod:`.waypoints`); the exact shortest path (:mod:`.optimum`); the OMPL peers
(:mod:`.ompl_peers`); and what their searches record (:mod:`.search_record`).

Each planner module is imported on its own (the registry does it lazily), so using A* never
loads scipy.
"""

from __future__ import annotations

__all__: list[str] = []
