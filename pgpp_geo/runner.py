"""The runner that ``pgpp bench`` and ``pgpp sweep`` share: one run spec -> one record.

A :class:`RunSpec` names a run completely and travels as plain data (the world as its
file's text, the planner's every setting, the seed), so it can be shipped to a worker
process. :func:`execute` plans it on a loaded world and makes its :class:`RunRecord` with
the provenance; :func:`run_task` is the worker's entry: it loads (and keeps, per process)
the world, computes (and keeps) the world's exact optimum, pays one discarded warm-up plan
per world and configuration in the process (imports, compiled kernels loaded from the
cache, the world's collision model and raster), then plans, and turns an exception into a
record of status :data:`~pgpp_geo.runs.ERROR` so a sweep goes on.
"""

from __future__ import annotations

import math
import statistics
import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from pgpp_geo.errors import ParameterError, PGPPError
from pgpp_geo.planners import get_planner, planner_names
from pgpp_geo.provenance import WorldSource, planner_call, settings_json, settings_key
from pgpp_geo.result import PlanResult
from pgpp_geo.runs import ERROR, REFUSED, RunRecord
from pgpp_geo.world import World

__all__ = [
    "DETERMINISTIC",
    "RunSpec",
    "check_planners",
    "execute",
    "progress_bar",
    "repeat_timing",
    "run_task",
    "world_optimum",
]

# Planners whose result does not depend on the seed: run once per world (seed None).
DETERMINISTIC = frozenset({"astar", "astar8", "optimal"})

# Worlds a worker process keeps loaded (their caches: collision model, raster).
_WORLD_CACHE_SIZE = 16


@dataclass(frozen=True)
class RunSpec:
    """One run, as plain data.

    Attributes
    ----------
    source : WorldSource
        The world file's text and hash.
    world : str
        The world's name (its ``name`` key, or the file's stem).
    planner : str
    settings : dict
        Every setting (:func:`pgpp_geo.provenance.planner_settings`).
    seed : int or None
    max_iterations : int or None
    """

    source: WorldSource
    world: str
    planner: str
    settings: dict[str, Any]
    seed: int | None
    max_iterations: int | None = None

    @property
    def config(self) -> str:
        return settings_key(self.planner, self.settings, self.max_iterations)

    @property
    def key(self) -> tuple[str, str, str, str, str]:
        """As :attr:`RunRecord.key`: world, hash, planner, config, seed."""
        seed = "" if self.seed is None else str(self.seed)
        return (self.world, self.source.sha256, self.planner, self.config, seed)

    def provenance_fields(self, *, workers: int, optimum: float) -> dict[str, Any]:
        """The :class:`RunRecord` fields beyond the result's."""
        return {
            "workers": workers,
            "optimum": optimum,
            "config": self.config,
            "params": settings_json(self.settings),
            "max_iterations": self.max_iterations,
            "world_sha256": self.source.sha256,
            "world_file": self.source.path,
        }

    def plan(self, world: World) -> PlanResult:
        """Plan this run on ``world`` (the loaded :attr:`source`)."""
        planner = get_planner(self.planner)
        return planner(
            world,
            seed=self.seed,
            max_iterations=self.max_iterations,
            **planner_call(self.planner, self.settings),
        )


def check_planners(planners: Sequence[str]) -> list[str]:
    """The distinct planner names, in order; unknown names and OMPL planners without the
    ``ompl`` package are a ParameterError."""
    names = list(dict.fromkeys(planners))
    if not names:
        raise ParameterError("planners: expected at least one planner name, got none")
    unknown = [n for n in names if n not in planner_names()]  # installed planners too
    if unknown:
        raise ParameterError(
            f"planners: unknown name(s) {unknown}; known: {', '.join(planner_names())}"
        )
    if any(n.startswith("ompl-") for n in names):
        from pgpp_geo.peers import PEERS_HINT, ompl_available

        if not ompl_available():
            raise ParameterError(
                f"planners: {[n for n in names if n.startswith('ompl-')]} need the ompl "
                f"package; {PEERS_HINT}"
            )
    return names


def world_optimum(world: World) -> tuple[float, str]:
    """The exact shortest length on ``world`` and, when refused, why (else "")."""
    from pgpp_geo.optimum import GraphTooLarge, shortest_path

    try:
        return float(shortest_path(world)[1]), ""
    except GraphTooLarge as exc:
        return math.nan, str(exc)


def execute(
    spec: RunSpec,
    world: World,
    *,
    workers: int = 1,
    optimum: float = math.nan,
    timing_repeats: int = 1,
) -> tuple[RunRecord, PlanResult | None]:
    """Plan ``spec`` on ``world``; its record (with provenance) and result.

    A deterministic planner plans ``timing_repeats`` times (each must give the same path)
    and its record keeps the median time. A world beyond the planner's limit (the exact
    optimum's graph) gives one record of status :data:`~pgpp_geo.runs.REFUSED` and no
    result.
    """
    from pgpp_geo.optimum import GraphTooLarge

    fields = spec.provenance_fields(workers=workers, optimum=optimum)
    try:
        result = spec.plan(world)
    except GraphTooLarge:
        preset = str(spec.settings.get("preset_name", "")) if spec.planner == "pgpp" else ""
        refused = RunRecord(
            spec.world, spec.planner, spec.seed, REFUSED, False, math.nan, 0, math.nan, preset
        )
        return replace(refused, **fields), None
    record = RunRecord.from_result(spec.world, result, **fields)
    if spec.planner in DETERMINISTIC and timing_repeats > 1:
        record = repeat_timing(record, result, timing_repeats, lambda: spec.plan(world))
    return record, result


def repeat_timing(
    record: RunRecord, first: PlanResult, repeats: int, plan: Callable[[], PlanResult]
) -> RunRecord:
    """``record`` (of the plan ``first``) with the median time of it and ``repeats - 1`` more
    calls of ``plan``, each of which must return ``first``'s path."""
    times = [record.time_s]
    for _ in range(repeats - 1):
        again = plan()
        if not np.array_equal(again.path, first.path):
            raise PGPPError(
                f"bench: planner {record.planner!r} on world {record.world!r} is not "
                f"deterministic: a timing repeat returned a different path "
                f"({len(again.path)} points, length {again.length:.6g}; first: "
                f"{len(first.path)} points, length {first.length:.6g})"
            )
        times.append(float(again.time_s))
    return replace(record, time_s=float(statistics.median(times)))


# --- the worker's side: per-process caches ----------------------------------------------

_worlds: dict[str, World] = {}
_optima: dict[str, float] = {}
_warm: set[tuple[str, str, str]] = set()


def _world(source: WorldSource) -> World:
    world = _worlds.get(source.sha256 + source.path)
    if world is None:
        if len(_worlds) >= _WORLD_CACHE_SIZE:
            _worlds.pop(next(iter(_worlds)))
        world = source.load(require_free_endpoints=False)
        _worlds[source.sha256 + source.path] = world
    return world


def run_task(
    spec: RunSpec,
    *,
    workers: int = 1,
    warmup: bool = True,
    timing_repeats: int = 1,
    with_optimum: bool = True,
) -> RunRecord:
    """Run ``spec`` in this process (a Dask worker's task, or the sequential loop).

    Never raises for a failing run: an exception becomes a record of status
    :data:`~pgpp_geo.runs.ERROR` with the exception in ``error``.
    """
    try:
        world = _world(spec.source)
        optimum = math.nan
        if with_optimum:
            if spec.source.sha256 not in _optima:
                _optima[spec.source.sha256] = world_optimum(world)[0]
            optimum = _optima[spec.source.sha256]
        warm_key = (spec.source.sha256, spec.planner, spec.config)
        if warmup and warm_key not in _warm:
            try:
                spec.plan(world)  # discarded: pays the one-time costs of this configuration
            except Exception:  # the timed plan below reports it
                pass
            _warm.add(warm_key)
        record, _ = execute(
            spec, world, workers=workers, optimum=optimum, timing_repeats=timing_repeats
        )
        return record
    except Exception as exc:  # a failing run is a row, not the end of a sweep
        preset = str(spec.settings.get("preset_name", "")) if spec.planner == "pgpp" else ""
        last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
        where = f" at {last[0].filename.rsplit('/', 1)[-1]}:{last[0].lineno}" if last else ""
        failed = RunRecord(
            spec.world, spec.planner, spec.seed, ERROR, False, math.nan, 0, math.nan, preset
        )
        fields = spec.provenance_fields(workers=workers, optimum=math.nan)
        return replace(failed, **fields, error=f"{type(exc).__name__}: {exc}{where}"[:2000])


# --- progress ----------------------------------------------------------------------------


class NoBar:
    """What the loops need of a tqdm bar, doing nothing (no progress wanted)."""

    def set_description(self, text: str) -> None:
        return None

    def set_postfix_str(self, text: str) -> None:
        return None

    def update(self, n: int = 1) -> None:
        return None

    def close(self) -> None:
        return None


def progress_bar(total: int, progress: bool, *, initial: int = 0) -> Any:
    """A tqdm bar on stderr (with an ETA) when ``progress``, else a :class:`NoBar`."""
    if not progress:
        return NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, file=sys.stderr, unit="run", leave=False)
