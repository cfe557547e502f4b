"""The runner that ``pgpp bench`` and ``pgpp sweep`` share: one run spec -> one record.

A :class:`RunSpec` names a run completely and travels as plain data (the world as its
file's text, the planner's every setting, the seed), so it can be shipped to a worker
process. :func:`execute` plans it on a loaded world and makes its :class:`RunRecord` with
the provenance; :func:`run_task` is the worker's entry: it loads (and keeps, per process)
the world, computes (and keeps) the world's exact optimum, pays one discarded warm-up plan
per world and configuration in the process (imports, compiled kernels loaded from the
cache, the world's collision model and raster), then plans, and turns an exception into a
record of status :data:`~pgpp_geo.experiments.records.ERROR` so a sweep goes on.

:class:`IsolatedRunner` runs tasks in a child process of its own, so that a run can be
stopped at a wall-clock limit (a thread cannot be): the child is killed, the run becomes a
record of status :data:`~pgpp_geo.experiments.records.TIMEOUT`, and the next task starts a new
child.
"""

from __future__ import annotations

import math
import os
import signal
import statistics
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from typing import Any

import numpy as np

from pgpp_geo.errors import ParameterError, PGPPError
from pgpp_geo.experiments.provenance import (
    WorldSource,
    machine,
    planner_call,
    settings_json,
    settings_key,
)
from pgpp_geo.experiments.records import ERROR, REFUSED, TIMEOUT, RunRecord
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.registry import (
    get_planner,
    is_deterministic,
    planner_names,
    planner_spec,
)
from pgpp_geo.planning.result import PlanResult

__all__ = [
    "IsolatedRunner",
    "RunSpec",
    "check_planners",
    "execute",
    "progress_bar",
    "repeat_timing",
    "run_task",
    "world_optimum",
]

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
        Every setting (:func:`pgpp_geo.experiments.provenance.planner_settings`).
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
        """The config's short hash (:func:`~pgpp_geo.experiments.provenance.settings_key`)."""
        return settings_key(self.planner, self.settings, self.max_iterations)

    @property
    def key(self) -> tuple[str, str, str, str, str]:
        """As :attr:`RunRecord.key`: world, hash, planner, config, seed."""
        seed = "" if self.seed is None else str(self.seed)
        return (self.world, self.source.sha256, self.planner, self.config, seed)

    def provenance_fields(
        self, *, workers: int, optimum: float, worker: str = "local", started: str = ""
    ) -> dict[str, Any]:
        """The :class:`RunRecord` fields beyond the result's (the machine's included)."""
        return {
            **machine(),
            "started": started or utc_now(),
            "worker": worker,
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


def utc_now() -> str:
    """Now, UTC, ISO 8601 to the millisecond (``2026-12-19T00:41:58.070Z``)."""
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def preset_of(spec: RunSpec) -> str:
    """The preset ``spec``'s settings started from; empty for a planner without presets."""
    return planner_spec(spec.planner).preset_of(spec.settings)


def failed_record(
    spec: RunSpec, status: str, error: str, *, workers: int, worker: str, time_s: float = math.nan
) -> RunRecord:
    """The record of a run without a result: status ``error`` or ``timeout``, and why."""
    failed = RunRecord(spec.world, spec.planner, spec.seed, status, False, math.nan, 0, time_s,
                       preset_of(spec))  # fmt: skip
    fields = spec.provenance_fields(workers=workers, optimum=math.nan, worker=worker)
    return replace(failed, **fields, error=error[:2000])


def check_planners(planners: Sequence[str]) -> list[str]:
    """The distinct planner names, in order.

    Unknown names and OMPL planners without the ``ompl`` package are a ParameterError.
    """
    names = list(dict.fromkeys(planners))
    if not names:
        raise ParameterError("planners: expected at least one planner name, got none")
    unknown = [n for n in names if n not in planner_names()]  # installed planners too
    if unknown:
        raise ParameterError(
            f"planners: unknown name(s) {unknown}; known: {', '.join(planner_names())}"
        )
    missing = {n: planner_spec(n).unavailable() for n in names}
    missing = {n: why for n, why in missing.items() if why}
    if missing:
        raise ParameterError(
            "planners: " + "; ".join(f"{n} cannot run here: {why}" for n, why in missing.items())
        )
    return names


def world_optimum(world: World) -> tuple[float, str]:
    """The exact shortest length on ``world`` and, when refused, why (else "")."""
    from pgpp_geo.baselines.optimum import GraphTooLarge, shortest_path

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
    worker: str = "local",
) -> tuple[RunRecord, PlanResult | None]:
    """Plan ``spec`` on ``world``; its record (with provenance) and result.

    A deterministic planner plans ``timing_repeats`` times (each must give the same path)
    and its record keeps the median time. A world beyond the planner's limit (the exact
    optimum's graph) gives one record of status :data:`~pgpp_geo.experiments.records.REFUSED` and no
    result.
    """
    from pgpp_geo.baselines.optimum import GraphTooLarge

    fields = spec.provenance_fields(workers=workers, optimum=optimum, worker=worker)
    try:
        result = spec.plan(world)
    except GraphTooLarge:
        refused = RunRecord(spec.world, spec.planner, spec.seed, REFUSED, False, math.nan, 0,
                            math.nan, preset_of(spec))  # fmt: skip
        return replace(refused, **fields), None
    record = RunRecord.from_result(spec.world, result, **fields)
    if is_deterministic(spec.planner) and timing_repeats > 1:
        record = repeat_timing(record, result, timing_repeats, lambda: spec.plan(world))
    return record, result


def repeat_timing(
    record: RunRecord, first: PlanResult, repeats: int, plan: Callable[[], PlanResult]
) -> RunRecord:
    """``record`` (of the plan ``first``) with the median time of ``repeats`` plans.

    The times of ``first`` and of ``repeats - 1`` more calls of ``plan``, each of which must
    return ``first``'s path.
    """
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
    worker: str = "local",
    on_phase: Callable[[str], None] | None = None,
) -> RunRecord:
    """Run ``spec`` in this process (a Dask worker's task, or the sequential loop).

    Never raises for a failing run: an exception becomes a record of status
    :data:`~pgpp_geo.experiments.records.ERROR` with the exception in ``error``. ``on_phase`` is
    told
    when each step begins: ``prepare`` (the world and its optimum), ``warmup``, ``plan``.
    """

    def phase(name: str) -> None:
        if on_phase is not None:
            on_phase(name)

    try:
        phase("prepare")
        world = _world(spec.source)
        optimum = math.nan
        if with_optimum:
            if spec.source.sha256 not in _optima:
                _optima[spec.source.sha256] = world_optimum(world)[0]
            optimum = _optima[spec.source.sha256]
        warm_key = (spec.source.sha256, spec.planner, spec.config)
        if warmup and warm_key not in _warm:
            phase("warmup")
            try:
                spec.plan(world)  # discarded: pays the one-time costs of this configuration
            except Exception:  # the timed plan below reports it
                pass
            _warm.add(warm_key)
        phase("plan")
        record, _ = execute(
            spec,
            world,
            workers=workers,
            optimum=optimum,
            timing_repeats=timing_repeats,
            worker=worker,
        )
        return record
    except Exception as exc:  # a failing run is a row, not the end of a sweep
        last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
        where = f" at {last[0].filename.rsplit('/', 1)[-1]}:{last[0].lineno}" if last else ""
        return failed_record(
            spec, ERROR, f"{type(exc).__name__}: {exc}{where}", workers=workers, worker=worker
        )


# --- a killable run: a child process ------------------------------------------------------

# What a timed-out run was doing, for its row's ``error``.
_PHASES = {
    "start": "starting its process",
    "prepare": "loading the world and its exact optimum",
    "warmup": "its discarded warm-up plan",
    "plan": "the timed plan",
}


# Seconds a new child may take to start (its imports) before its first step.
_START_S = 60.0


class IsolatedRunner:
    """Runs :func:`run_task` in a child process that is killed when a run exceeds a limit.

    The child (``python -m pgpp_geo.experiments.runner``) stays up between runs, keeping its worlds
    and compiled kernels, and tells the parent when each step of a run begins; each step
    gets ``timeout`` seconds. A step that exceeds it: the child is killed (SIGKILL), the
    run's record has status :data:`~pgpp_geo.experiments.records.TIMEOUT`, and the next run starts
    a new
    child. A child that dies under a run (a crash in compiled code) gives a record of
    status :data:`~pgpp_geo.experiments.records.ERROR` saying so. The child ends on its own when its
    parent does.
    """

    def __init__(self) -> None:
        self._proc: subprocess.Popen[bytes] | None = None
        self._to: Any = None
        self._from: Any = None

    def _start(self) -> None:
        from multiprocessing.connection import Connection

        to_read, to_write = os.pipe()
        from_read, from_write = os.pipe()
        try:
            self._proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "pgpp_geo.experiments.runner",
                    str(to_read),
                    str(from_write),
                ],
                pass_fds=(to_read, from_write),
                stdin=subprocess.DEVNULL,
                env={**os.environ, "PGPP_PARENT_PID": str(os.getpid())},
            )
        finally:
            os.close(to_read)
            os.close(from_write)
        self._to = Connection(to_write, readable=False)
        self._from = Connection(from_read, writable=False)

    def run(
        self,
        spec: RunSpec,
        *,
        timeout: float,
        workers: int = 1,
        warmup: bool = True,
        worker: str = "local",
    ) -> RunRecord:
        """Plan ``spec`` in the child, each step within ``timeout`` seconds."""
        if self._proc is None or self._proc.poll() is not None:
            self.close()
            self._start()
        step, began = "start", time.monotonic()
        try:
            self._to.send((spec, workers, warmup, worker))
            while True:
                # A new child's imports are not the run's: they get a minute at least.
                limit = max(timeout, _START_S) if step == "start" else timeout
                if not self._from.poll(max(0.0, began + limit - time.monotonic())):
                    self.close()
                    elapsed = time.monotonic() - began
                    return failed_record(
                        spec,
                        TIMEOUT,
                        f"timed out after {limit:g} s in {_PHASES[step]}",
                        workers=workers,
                        worker=worker,
                        time_s=elapsed if step == "plan" else math.nan,
                    )
                kind, value = self._from.recv()
                if kind == "phase":
                    step, began = value, time.monotonic()
                    continue
                record: RunRecord = value
                return record
        except (EOFError, OSError):  # the child died under the run
            code = None if self._proc is None else self._proc.wait()
            self.close()
            how = (
                f"signal {signal.Signals(-code).name}"
                if code is not None and code < 0
                else f"exit {code}"
            )
            return failed_record(
                spec,
                ERROR,
                f"ChildProcessError: the run's process died ({how}) in {_PHASES[step]}",
                workers=workers,
                worker=worker,
            )

    def close(self) -> None:
        """Kill the child (if any) and forget it."""
        for conn in (self._to, self._from):
            if conn is not None:
                conn.close()
        self._to = self._from = None
        if self._proc is not None:
            if self._proc.poll() is None:
                self._proc.kill()
            self._proc.wait()
            self._proc = None


def _child_main(read_fd: int, write_fd: int) -> None:
    """The child of an :class:`IsolatedRunner`: runs tasks until its parent goes."""
    from multiprocessing.connection import Connection

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; Ctrl-C reaches both
    parent = int(os.environ.get("PGPP_PARENT_PID", os.getppid()))
    incoming = Connection(read_fd, writable=False)
    outgoing = Connection(write_fd, readable=False)

    def watch() -> None:  # a parent killed mid-plan: leave, rather than plan on for nobody
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(0)

    threading.Thread(target=watch, daemon=True).start()
    while True:
        try:
            spec, workers, warmup, worker = incoming.recv()
        except (EOFError, OSError):
            return
        record = run_task(
            spec,
            workers=workers,
            warmup=warmup,
            worker=worker,
            on_phase=lambda name: outgoing.send(("phase", name)),
        )
        outgoing.send(("done", record))


# --- progress ----------------------------------------------------------------------------


class NoBar:
    """What the loops need of a tqdm bar, doing nothing (no progress wanted)."""

    def set_description(self, text: str) -> None:
        return None

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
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


if __name__ == "__main__":
    _child_main(int(sys.argv[1]), int(sys.argv[2]))
