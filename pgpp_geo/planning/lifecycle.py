"""One plan's frame, shared by every planner: recording, the endpoint check, timing, validation.

A planner checks its options, then hands :func:`run_plan` its search: a function of the
enabled recorder (or None) that returns an :class:`Outcome`. The frame begins the recording,
ends a plan whose start or goal is not free before any search, times the search (its setup
included), validates the path exactly (:func:`pgpp_geo.planning.result.validated_result`) and ends
the recording with the result, so a planner module holds only its search and its options.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pgpp_geo.geometry.world import World
from pgpp_geo.planning.recorder import Recorder
from pgpp_geo.planning.result import PlanResult, PlanStatus, endpoint_status, validated_result

__all__ = ["Outcome", "run_plan"]


@dataclass
class Outcome:
    """What a search found.

    Attributes
    ----------
    path : (n, 2) float or None
        From exactly the start to exactly the goal, or None.
    failure : PlanStatus
        The status when ``path`` is None.
    iterations : int
        The planner's own count (PGPP iterations, A* expansions, generations...).
    counts : dict
        ``cell_divisions``, ``buds``, ``branches``, ``extra`` and ``explored`` of
        :class:`~pgpp_geo.planning.result.PlanResult`, as the planner has them.
    """

    path: np.ndarray | None
    failure: PlanStatus
    iterations: int = 0
    counts: dict[str, Any] = field(default_factory=dict)


def run_plan(
    world: World,
    name: str,
    search: Callable[[Recorder | None], Outcome],
    *,
    seed: int | None,
    recorder: Recorder | None,
    extra: dict[str, Any] | None = None,
    setup_s: float = 0.0,
) -> PlanResult:
    """Run ``search`` inside the common frame of a plan.

    Parameters
    ----------
    world : World
    name : str
        The planner's registry name.
    search : callable (recorder or None) -> Outcome
        Called only when the start and the goal are free; it gets the recorder when one
        is enabled (already begun), else None.
    seed : int or None
        Echoed in the result.
    recorder : Recorder, optional
    extra : dict, optional
        Entries of ``PlanResult.extra`` that hold whatever the outcome, an endpoint failure
        included (the planner's resolved options); the search's own ``extra`` follows them.
    setup_s : float
        Seconds the planner spent on this plan before the frame (work that must precede the
        recording, such as refusing too large a problem), added to ``time_s``.

    Returns
    -------
    PlanResult
        ``INVALID_START`` / ``INVALID_GOAL`` without a search; otherwise ``SOLVED`` only when
        the path passes the exact check.
    """
    active = recorder if recorder is not None and recorder.enabled else None
    if active is not None:
        active.begin(world, name)
    t0 = time.perf_counter()
    status = endpoint_status(world)
    outcome = Outcome(None, status) if status is not None else search(active)
    elapsed = setup_s + time.perf_counter() - t0
    counts = outcome.counts
    if extra:
        counts = {**counts, "extra": {**extra, **counts.get("extra", {})}}
    result = validated_result(
        world, name, outcome.path, failure=outcome.failure, iterations=outcome.iterations,
        time_s=elapsed, seed=seed, **counts,
    )  # fmt: skip
    if active is not None:
        active.end(result)
    return result
