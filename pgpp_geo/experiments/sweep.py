"""Sweeps: a grid of worlds x planners x configurations x seeds, run on Dask, resumable.

:func:`sweep_specs` expands the grid into :class:`~pgpp_geo.experiments.runner.RunSpec` objects
(plain data: a world travels as its file's text, never as a World with caches).
:func:`run_sweep` executes those not yet in the results file and appends each row as it
finishes (:class:`~pgpp_geo.experiments.records.RunsWriter`, flushed per row), so an interrupted
sweep
resumes where it stopped and never plans a finished run twice:

- ``jobs=1`` without a scheduler: in this process, one run after another;
- ``jobs=N``: a ``dask.distributed.LocalCluster`` of N single-threaded worker processes
  on 127.0.0.1, made for the sweep and closed after it;
- ``scheduler="tcp://HOST:PORT"``: an existing Dask cluster (its workers need pgpp_geo).

Every row records ``workers``, the plans that ran at once while it was timed, so times
measured in parallel (which share the machine's cores and memory bandwidth) say so, and
the machine (host, CPU, versions, start time, worker). Rows are otherwise identical
whichever way they were executed (:data:`~pgpp_geo.experiments.records.MEASURED_COLUMNS` are the
only
columns that may differ).

A sweep holds an exclusive lock on its folder (:func:`lock_out_dir`) and records the
grid's specification in ``sweep.json`` (:func:`grid_spec`); ``resume`` refuses a folder of
another grid, naming what differs (:func:`diff_specs`). A row is a planner's outcome,
never the cluster's: a task lost with its worker is submitted again (a bounded number of
times, then left without a row for ``resume``), and a lost scheduler is waited for and
reconnected to, or the sweep stops with :class:`SweepStopped`, resumable. ``run_timeout``
plans each run in a child process that is killed at the limit (a row of status
``timeout``).

Examples
--------
>>> from pgpp_geo.experiments.provenance import WorldSource
>>> from pgpp_geo.io.resources import world_file
>>> source = WorldSource.read(world_file("paper/circles-2"))
>>> specs = sweep_specs([source], {"pgpp": [{}], "astar8": [{}]}, seeds=[0, 1])
>>> [(s.planner, s.seed) for s in specs]
[('pgpp', 0), ('pgpp', 1), ('astar8', None)]
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import logging
import math
import os
import signal
import socket
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from pgpp_geo._version import __version__
from pgpp_geo.errors import ParameterError, PGPPError
from pgpp_geo.experiments.provenance import WorldSource, planner_settings
from pgpp_geo.experiments.records import (
    ERROR,
    TIMEOUT,
    RunRecord,
    is_infrastructure_error,
    open_runs,
)
from pgpp_geo.experiments.runner import (
    IsolatedRunner,
    NoBar,
    RunSpec,
    check_planners,
    progress_bar,
    run_task,
    utc_now,
)
from pgpp_geo.experiments.tables import prepare_out_dir
from pgpp_geo.planning.registry import is_deterministic, planner_spec
from pgpp_geo.text import shown

__all__ = [
    "LOCK_FILE",
    "MAX_JOBS",
    "RESULTS_FILE",
    "SPEC_FILE",
    "SweepInterrupted",
    "SweepResult",
    "SweepStopped",
    "diff_specs",
    "grid_spec",
    "lock_out_dir",
    "run_sweep",
    "sweep_specs",
]

# The results file inside a sweep's folder.
RESULTS_FILE = "runs.csv"
# The sweep's specification and one entry per call, inside its folder.
SPEC_FILE = "sweep.json"
# Held (flock, exclusive) by the sweep writing into the folder; names its holder.
LOCK_FILE = ".pgpp-sweep.lock"
# Most workers of a local cluster: four a core (planning is CPU-bound; each worker is a
# process of its own, about 200 MB with numba and shapely loaded).
MAX_JOBS = 4 * (os.cpu_count() or 1)

# Tasks kept submitted per worker: enough to keep every worker busy, few enough that the
# scheduler never holds the whole grid (a sweep of 100,000 runs stays small in memory).
_IN_FLIGHT_PER_WORKER = 4

# How long to wait for an existing scheduler to answer, and for its first worker (seconds).
_CONNECT_TIMEOUT_S = 20.0
# Times a run is submitted again after a lost worker or connection (not the planner's
# failure) before it is left without a row, for --resume.
_RETRIES = 2
# Reconnections after a lost scheduler, per sweep, each within reconnect_s.
_MAX_RECONNECTS = 5


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM during a sweep; the rows written so far are kept."""


class SweepStopped(PGPPError, RuntimeError):
    """The sweep stopped for a reason outside the planners.

    The scheduler gone and not back, a full disk: every row written is kept and ``--resume``
    continues.
    """


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did.

    Attributes
    ----------
    path : Path
        The results file.
    total : int
        Runs in the grid.
    skipped : int
        Runs already in the file (a resumed sweep): not planned again.
    new : list of RunRecord
        The rows this call appended, in the order they finished.
    workers : int
        Most plans that ran at once (the largest ``workers`` of the new rows; the
        cluster's threads at the start when no row was written).
    elapsed_s : float
    lost : int
        Runs left without a row after their retries (lost workers or connections):
        ``--resume`` plans them.
    retried : int
        Submissions again after an infrastructure failure.
    replanned : int
        Rows of the file planned again (infrastructure ``error`` rows of older sweeps;
        with ``retry_errors`` every ``error`` and ``timeout`` row).
    """

    path: Path
    total: int
    skipped: int
    new: list[RunRecord]
    workers: int
    elapsed_s: float
    lost: int = 0
    retried: int = 0
    replanned: int = 0

    @property
    def errors(self) -> int:
        """New rows whose run raised (status ``error``)."""
        return sum(r.status == ERROR for r in self.new)

    @property
    def timeouts(self) -> int:
        """New rows stopped at the run timeout (status ``timeout``)."""
        return sum(r.status == TIMEOUT for r in self.new)

    @property
    def unsolved(self) -> int:
        """New rows not ``solved`` (errors and timeouts included)."""
        return sum(r.status != "solved" for r in self.new)

    @property
    def worker_counts(self) -> tuple[int, ...]:
        """The distinct ``workers`` of the new rows (more than one: the cluster changed)."""
        return tuple(sorted({r.workers for r in self.new}))


def sweep_specs(
    worlds: Sequence[WorldSource],
    configs: Mapping[str, Sequence[Mapping[str, Any]]],
    seeds: Sequence[int],
    *,
    max_iterations: int | None = None,
) -> list[RunSpec]:
    """The grid, worlds outermost, then planners, configurations and seeds.

    Parameters
    ----------
    worlds : sequence of WorldSource
    configs : mapping
        Planner name -> its configurations, each the planner's keyword options (PGPP:
        ``params`` and/or field overrides); ``[{}]`` is its defaults.
    seeds : sequence of int
        Seeds of the stochastic planners; a deterministic planner (its spec says so) runs
        once per world and configuration (seed None).
    max_iterations : int, optional

    Returns
    -------
    list of RunSpec
        Without duplicates (the same run named twice is one run).

    Raises
    ------
    ParameterError
        Unknown planners or options, no seeds, no worlds, a world that does not parse,
        or two different world files of the same name.
    """
    names = check_planners(list(configs))
    if not worlds:
        raise ParameterError("worlds: expected at least one world, got none")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ParameterError("seeds: expected at least one seed, got none")
    settings = {
        name: [planner_settings(name, c, max_iterations) for c in configs[name]] for name in names
    }
    world_names: dict[str, str] = {}
    specs: dict[tuple[str, ...], RunSpec] = {}
    for source in worlds:
        name = source.load(require_free_endpoints=False).name or Path(source.path).stem
        if world_names.setdefault(name, source.sha256) != source.sha256:
            raise ParameterError(
                f"worlds: two different world files are named {name!r} ({source.path} and "
                "another): rename one (its name key), so that the rows can be told apart"
            )
        for planner in names:
            for s in settings[planner]:
                for seed in [None] if is_deterministic(planner) else seeds:
                    spec = RunSpec(source, name, planner, s, seed, max_iterations)
                    specs.setdefault(spec.key, spec)
    return list(specs.values())


# --- the specification: what a folder's rows are runs of --------------------------------


def grid_spec(specs: Sequence[RunSpec]) -> dict[str, Any]:
    """The specification of a grid, as ``sweep.json`` records it.

    Parameters
    ----------
    specs : sequence of RunSpec

    Returns
    -------
    dict
        ``worlds`` (name -> file and SHA-256), ``planners`` (name -> configuration hash ->
        every setting), ``presets``, ``seeds``, ``max_iterations``, ``runs`` and
        ``grid_sha256`` (of the sorted run keys: equal grids, equal hashes).
    """
    worlds: dict[str, dict[str, str]] = {}
    planners: dict[str, dict[str, Any]] = {}
    seeds: set[int] = set()
    budgets: set[int | None] = set()
    for s in specs:
        worlds.setdefault(s.world, {"file": s.source.path, "sha256": s.source.sha256})
        planners.setdefault(s.planner, {}).setdefault(s.config, s.settings)
        budgets.add(s.max_iterations)
        if s.seed is not None:
            seeds.add(s.seed)
    presets = sorted(
        {planner_spec(p).preset_of(c) for p, configs in planners.items() for c in configs.values()}
        - {""}
    )
    keys = sorted("\x1f".join(s.key) for s in specs)
    return {
        "worlds": dict(sorted(worlds.items())),
        "planners": {p: dict(sorted(c.items())) for p, c in sorted(planners.items())},
        "presets": presets,
        "seeds": sorted(seeds),
        "max_iterations": sorted(budgets, key=lambda b: -1 if b is None else b),
        "runs": len(specs),
        "grid_sha256": hashlib.sha256("\n".join(keys).encode()).hexdigest(),
    }


def _seed_text(seeds: Sequence[int]) -> str:
    if not seeds:
        return "none"
    if list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))) and len(seeds) > 2:
        return f"{seeds[0]}..{seeds[-1]}"
    return ",".join(map(str, seeds[:8])) + (",..." if len(seeds) > 8 else "")


def _names(items: Sequence[str], limit: int = 4) -> str:
    items = list(items)
    head = ", ".join(items[:limit])
    return head + (f" and {len(items) - limit} more" if len(items) > limit else "")


def _setting_diff(a: Mapping[str, Any], b: Mapping[str, Any]) -> str:
    keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    return ", ".join(f"{k} {a.get(k)!r} there, {b.get(k)!r} here" for k in keys[:4])


def diff_specs(folder: Mapping[str, Any], here: Mapping[str, Any]) -> list[str]:
    """What differs between the specification recorded in a folder and this grid's.

    One phrase each (empty: the same grid).

    Examples
    --------
    >>> a = {"worlds": {}, "planners": {}, "seeds": [0, 1, 2], "max_iterations": [None]}
    >>> diff_specs(a, {**a, "seeds": [0, 1, 2, 3, 4]})
    ['seeds: 0..2 in the folder, 0..4 here']
    """
    out: list[str] = []
    fw, hw = folder.get("worlds", {}), here.get("worlds", {})
    gone, added = sorted(set(fw) - set(hw)), sorted(set(hw) - set(fw))
    if gone:
        out.append(f"worlds only in the folder: {_names(gone)}")
    if added:
        out.append(f"worlds only here: {_names(added)}")
    for name in sorted(set(fw) & set(hw)):
        a, b = fw[name].get("sha256", ""), hw[name].get("sha256", "")
        if a != b:
            out.append(
                f"world {name}: another file (SHA-256 {a[:12]}... in the folder, {b[:12]}... "
                f"here, {hw[name].get('file')})"
            )
    fp, hp = folder.get("planners", {}), here.get("planners", {})
    gone, added = sorted(set(fp) - set(hp)), sorted(set(hp) - set(fp))
    if gone:
        out.append(f"planners only in the folder: {_names(gone)}")
    if added:
        out.append(f"planners only here: {_names(added)}")
    for name in sorted(set(fp) & set(hp)):
        a_cfg, b_cfg = fp[name], hp[name]
        only_a = sorted(set(a_cfg) - set(b_cfg))
        only_b = sorted(set(b_cfg) - set(a_cfg))
        if not (only_a or only_b):
            continue
        text = (
            f"{name} configurations: {len(a_cfg)} in the folder, {len(b_cfg)} here "
            f"({len(only_a)} only there, {len(only_b)} only here)"
        )
        if len(only_a) == 1 and len(only_b) == 1:
            diff = _setting_diff(a_cfg[only_a[0]], b_cfg[only_b[0]])
            text = f"{name} settings differ: {diff or 'the budget'}"
        out.append(text)
    if folder.get("seeds") != here.get("seeds"):
        out.append(
            f"seeds: {_seed_text(folder.get('seeds', []))} in the folder, "
            f"{_seed_text(here.get('seeds', []))} here"
        )
    if folder.get("max_iterations") != here.get("max_iterations"):
        out.append(
            f"max_iterations: {folder.get('max_iterations')} in the folder, "
            f"{here.get('max_iterations')} here"
        )
    if not out and folder.get("grid_sha256") not in (None, here.get("grid_sha256")):
        out.append("the runs of the grid differ (same axes)")
    return out


def _records_spec(records: Sequence[RunRecord]) -> dict[str, Any]:
    """The axes of the rows of a folder (of a sweep that wrote no specification)."""
    worlds: dict[str, dict[str, str]] = {}
    planners: dict[str, dict[str, Any]] = {}
    seeds: set[int] = set()
    budgets: set[int | None] = set()
    for r in records:
        worlds.setdefault(r.world, {"file": r.world_file, "sha256": r.world_sha256})
        settings = json.loads(r.params) if r.params else {}
        planners.setdefault(r.planner, {}).setdefault(r.config, settings)
        budgets.add(r.max_iterations)
        if r.seed is not None:
            seeds.add(r.seed)
    return {
        "worlds": worlds,
        "planners": planners,
        "seeds": sorted(seeds),
        "max_iterations": sorted(budgets, key=lambda b: -1 if b is None else b),
    }


def _check_same_grid(
    out: Path,
    recorded: Mapping[str, Any] | None,
    spec: Mapping[str, Any],
    done: Sequence[RunRecord],
    keys: AbstractSet[tuple[str, ...]],
) -> None:
    """Refuse to resume ``out`` when its rows are runs of another grid."""
    if recorded is not None:
        differences = diff_specs(recorded, spec)
    else:
        strays = [r for r in done if r.key not in keys]
        if not strays:
            return
        differences = diff_specs(_records_spec(strays), spec)
        # Of a subset of the folder's rows, only what they have and this grid lacks counts.
        differences = [d for d in differences if "only here" not in d] or [
            f"{len(strays)} rows of runs not in this grid"
        ]
    if differences:
        raise ParameterError(
            f"--resume {out}: its runs are of another sweep: {'; '.join(differences)}. "
            "Resume with the same arguments, or choose another --out"
        )


# --- the lock on the folder ------------------------------------------------------------

_HELD: dict[Path, int] = {}


@contextlib.contextmanager
def lock_out_dir(out_dir: str | Path) -> Iterator[Path]:
    """Make ``out_dir`` (proved writable) and hold an exclusive lock on it meanwhile.

    The lock is an ``fcntl.flock`` on ``out_dir/.pgpp-sweep.lock``, which names its holder
    (host, process, start time). The kernel releases it when the holder ends, however it
    ends (SIGKILL included). Taken again in the same process it is already held: nested
    calls pass.

    Raises
    ------
    ParameterError
        When another process holds it (another sweep writes into the folder), at once.
    """
    out = prepare_out_dir(out_dir)
    key = out.resolve()
    if key in _HELD:
        yield out
        return
    path = out / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.read(fd, 500).decode("utf-8", "replace").strip() or "another process"
        os.close(fd)
        raise ParameterError(
            f"--out {out}: another sweep is writing into this folder ({holder}; lock "
            f"{path}); wait for it to end, or choose another --out"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}, since {utc_now()}\n"
                  .encode(), 0)  # fmt: skip
        _HELD[key] = fd
        yield out
    finally:
        _HELD.pop(key, None)
        os.close(fd)  # releases the lock


# --- progress -----------------------------------------------------------------------------


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(seconds + 0.5)
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    return f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


class _Progress:
    """A tqdm bar on a terminal (counts, rate, ETA); elsewhere progress lines to ``stream``.

    A line every ``every_runs`` runs or ``every_s`` seconds, whichever comes first, and at
    the end.
    """

    def __init__(
        self,
        total: int,
        done: int,
        *,
        bar: bool,
        stream: TextIO | None,
        every_runs: int,
        every_s: float,
    ) -> None:
        self.total, self.done, self.start_done = total, done, done
        self.bar = progress_bar(total, bar, initial=done)
        self.stream = None if bar else stream
        self.every_runs, self.every_s = every_runs, every_s
        self.started = self.last_time = time.monotonic()
        self.last_done = done
        self.counts = {"unsolved": 0, "errors": 0, "timeouts": 0, "retried": 0}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._beat: threading.Thread | None = None
        if self.stream is not None and every_s > 0:
            # A line every every_s seconds even while no run ends (long runs, a lost
            # scheduler): a log that stops means the sweep stopped.
            self._beat = threading.Thread(target=self._heartbeat, daemon=True)
            self._beat.start()

    def _heartbeat(self) -> None:
        while not self._stop.wait(self.every_s / 4):
            if time.monotonic() - self.last_time >= self.every_s:
                self.line()

    def retried(self) -> None:
        self.counts["retried"] += 1

    def update(self, r: RunRecord) -> None:
        self.done += 1
        self.counts["unsolved"] += r.status != "solved"
        self.counts["errors"] += r.status == ERROR
        self.counts["timeouts"] += r.status == TIMEOUT
        c = self.counts
        self.bar.set_postfix_str(
            f"failed {c['unsolved']} (errors {c['errors']}, timeouts {c['timeouts']})"
            + (f", retried {c['retried']}" if c["retried"] else ""),
            refresh=False,  # update() redraws, at most every 0.1 s
        )
        self.bar.update()
        if self.stream is not None and (
            self.every_runs > 0 and self.done - self.last_done >= self.every_runs
        ):
            self.line()

    def line(self) -> None:
        """One line of where the sweep is (to the stream; nothing without one)."""
        if self.stream is None:
            return
        with self._lock:
            self._line()

    def _line(self) -> None:
        assert self.stream is not None
        now = time.monotonic()
        elapsed = now - self.started
        made = self.done - self.start_done
        rate = made / elapsed if elapsed > 0 else math.nan
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        c = self.counts
        share = self.done / self.total if self.total else 1.0
        print(
            f"sweep: {self.done}/{self.total} runs ({share:.1%}); {c['unsolved']} not solved "
            f"({c['errors']} errors, {c['timeouts']} timeouts), {c['retried']} retried; "
            f"{rate:.3g} runs/s, elapsed {_duration(elapsed)}, ETA {_duration(eta)}",
            file=self.stream,
            flush=True,
        )
        self.last_time, self.last_done = now, self.done

    def note(self, text: str) -> None:
        """A line about the sweep itself (a lost scheduler, a reconnection)."""
        if self.stream is not None:
            with self._lock:
                print(f"sweep: {text}", file=self.stream, flush=True)
        elif not isinstance(self.bar, NoBar):
            self.bar.write(f"sweep: {text}", file=sys.stderr)

    def close(self) -> None:
        self._stop.set()
        if self._beat is not None:
            self._beat.join()
        self.bar.close()
        if self.stream is not None and self.done != self.last_done:
            self.line()


def _spec_key_text(spec: RunSpec) -> str:
    return hashlib.sha256(json.dumps(spec.key).encode()).hexdigest()[:16]


def run_sweep(
    specs: Sequence[RunSpec],
    out_dir: str | Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    retry_errors: bool = False,
    run_timeout: float | None = None,
    warmup: bool = True,
    progress: bool = False,
    log: TextIO | None = None,
    log_every_runs: int = 100,
    log_every_s: float = 60.0,
    describe: Mapping[str, Any] | None = None,
    retries: int = _RETRIES,
    reconnect_s: float = 30.0,
    connect_timeout_s: float = _CONNECT_TIMEOUT_S,
) -> SweepResult:
    """Run every spec not yet in ``out_dir/runs.csv``, appending each row as it finishes.

    Parameters
    ----------
    specs : sequence of RunSpec
        :func:`sweep_specs`.
    out_dir : str or Path
        Made (and proved writable) first, and locked (:func:`lock_out_dir`) for the
        sweep's duration; holds ``runs.csv`` and ``sweep.json`` (the grid's specification,
        :func:`grid_spec`, and one entry per call).
    jobs : int
        Worker processes of a local cluster; 1 runs in this process.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://127.0.0.1:8786``); ``jobs`` is then
        ignored.
    resume : bool
        Continue a results file that holds rows (without it such a file is an error). Its
        specification must be this grid's. Rows of infrastructure failures (written by
        older sweeps) are planned again.
    retry_errors : bool
        With ``resume``, plan again the rows of status ``error`` and ``timeout`` too (the
        old rows move to ``replaced.csv``).
    run_timeout : float, optional
        Seconds each step of a run may take (its world's preparation, its warm-up plan,
        its timed plan); each run then plans in a child process that is killed at the
        limit, and the run's row has status ``timeout``.
    warmup : bool
        One discarded plan per world and configuration in each process before its first
        timed run (imports, compiled kernels, the world's caches).
    progress : bool
        A progress bar on stderr: runs done of all, failed runs, the rate and the ETA.
    log : text stream, optional
        Without ``progress``: where to write a progress line every ``log_every_runs`` runs
        or ``log_every_s`` seconds (0 turns either off), and at the end.
    log_every_runs, log_every_s : int, float
    describe : mapping, optional
        What to record of the command in ``sweep.json`` (the command line, the axes).
    retries : int
        Times a run is submitted again after a lost worker or connection; beyond them it
        is left without a row (:attr:`SweepResult.lost`) for ``--resume``.
    reconnect_s : float
        How long to wait for a lost scheduler (``scheduler``) to be back, with workers,
        before the sweep stops (:class:`SweepStopped`).
    connect_timeout_s : float
        How long to wait for the scheduler to answer and for its first worker.

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError
        ``jobs`` < 1, an unwritable or locked ``out_dir``, a results file with rows and no
        ``resume``, a ``resume`` of another grid, a scheduler that does not answer or has
        no workers.
    SweepStopped
        The scheduler was lost and did not come back, or a row could not be written (a
        full disk); every row written is kept.
    SweepInterrupted
        On Ctrl-C or SIGTERM, after closing the file (every finished row is in it).
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError(f"--jobs: must be an int >= 1, got {shown(repr(jobs))}")
    if scheduler is None and jobs > MAX_JOBS:  # 1,000 local workers on 2 cores never started
        raise ParameterError(
            f"--jobs: at most {MAX_JOBS} local workers here (4 a core), got {shown(repr(jobs))}"
        )
    if run_timeout is not None and not (run_timeout > 0 and math.isfinite(run_timeout)):
        raise ParameterError(f"--run-timeout: must be seconds > 0, got {shown(repr(run_timeout))}")
    if retry_errors and not resume:
        raise ParameterError("--retry-errors: only with --resume (it plans rows again)")
    with lock_out_dir(out_dir) as out:
        return _sweep_locked(
            specs, out, jobs=jobs, scheduler=scheduler, resume=resume,
            retry_errors=retry_errors, run_timeout=run_timeout, warmup=warmup,
            progress=progress, log=log, log_every_runs=log_every_runs,
            log_every_s=log_every_s, describe=describe, retries=retries,
            reconnect_s=reconnect_s, connect_timeout_s=connect_timeout_s,
        )  # fmt: skip


def _sweep_locked(
    specs: Sequence[RunSpec],
    out: Path,
    *,
    jobs: int,
    scheduler: str | None,
    resume: bool,
    retry_errors: bool,
    run_timeout: float | None,
    warmup: bool,
    progress: bool,
    log: TextIO | None,
    log_every_runs: int,
    log_every_s: float,
    describe: Mapping[str, Any] | None,
    retries: int,
    reconnect_s: float,
    connect_timeout_s: float,
) -> SweepResult:
    from pgpp_geo.experiments.records import read_runs

    path = out / RESULTS_FILE
    spec = grid_spec(specs)
    keys = {s.key for s in specs}
    if resume and path.exists():
        existing = read_runs(path)
        if existing:
            _check_same_grid(out, _read_sweep_json(out).get("spec"), spec, existing, keys)

    def drop(r: RunRecord) -> bool:
        return is_infrastructure_error(r) or (retry_errors and r.status in (ERROR, TIMEOUT))

    writer, done, dropped = open_runs(path, resume=resume, drop=drop)
    done_keys = {r.key for r in done}
    todo = [s for s in specs if s.key not in done_keys]
    skipped = len(specs) - len(todo)
    new: list[RunRecord] = []
    started = time.perf_counter()
    workers = 1
    bar = _Progress(len(specs), skipped, bar=progress, stream=log, every_runs=log_every_runs,
                    every_s=log_every_s)  # fmt: skip
    written = set(done_keys)
    stats = {"lost": 0, "retried": 0}

    def record(r: RunRecord) -> None:
        if r.key in written:  # a run's row once, whatever a retry or a reconnection did
            return
        try:
            writer.write(r)
        except OSError as exc:
            raise SweepStopped(
                f"{exc.filename}: cannot write a row ({exc.strerror}); {len(new)} new rows "
                "are kept in it; make room, then --resume continues"
            ) from None
        written.add(r.key)
        new.append(r)
        bar.update(r)

    previous = signal.getsignal(signal.SIGTERM)

    def stop(signum: int, frame: object) -> None:
        raise SweepInterrupted

    try:
        signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread: no handler, Ctrl-C still works
        previous = None
    call: dict[str, Any] = {"replanned": len(dropped)}
    try:
        if not todo or (scheduler is None and jobs == 1):
            _describe(out, spec, describe, len(specs), skipped, workers, None, call)
            isolated = IsolatedRunner() if run_timeout is not None else None
            try:
                for s in todo:
                    if isolated is not None and run_timeout is not None:
                        record(isolated.run(s, timeout=run_timeout, warmup=warmup))
                    else:
                        record(run_task(s, workers=1, warmup=warmup))
            finally:
                if isolated is not None:
                    isolated.close()
        else:
            with _Cluster(scheduler, jobs, connect_timeout_s) as cluster:
                workers = _thread_count(cluster.client)
                _describe(out, spec, describe, len(specs), skipped, workers, scheduler, call)

                def retried() -> None:
                    stats["retried"] += 1
                    bar.retried()

                stats["lost"] = _run_on_dask(
                    cluster, todo, warmup=warmup, run_timeout=run_timeout, retries=retries,
                    reconnect_s=reconnect_s, record=record, retried=retried, note=bar.note,
                )  # fmt: skip
    except KeyboardInterrupt as exc:
        raise SweepInterrupted(
            f"interrupted: {len(new)} new row(s) kept in {path} ({skipped + len(new)} of "
            f"{len(specs)} runs done); --resume continues"
        ) from exc
    finally:
        bar.close()
        writer.close()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        if call.get("described"):  # not a call that failed to start
            with contextlib.suppress(OSError):
                _end_call(out, new, stats, started)
    real = max((r.workers for r in new), default=workers)
    return SweepResult(path, len(specs), skipped, new, real, time.perf_counter() - started,
                       lost=stats["lost"], retried=stats["retried"],
                       replanned=len(dropped))  # fmt: skip


class _Cluster:
    """A Dask client on an existing scheduler, or on a local cluster made for the sweep.

    The client on an existing scheduler is reconnected when the scheduler comes back.
    """

    def __init__(self, scheduler: str | None, jobs: int, connect_timeout_s: float) -> None:
        self.scheduler, self.jobs = scheduler, jobs
        self.connect_timeout_s = connect_timeout_s
        self.cluster: Any = None
        self.client: Any = None
        self._levels: dict[str, int] = {}

    def __enter__(self) -> _Cluster:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ParameterError(
                "sweep: --jobs > 1 and --scheduler need dask.distributed; "
                "pip install 'dask[distributed]'"
            ) from None
        # Dask logs a lost connection with tracebacks; the sweep says it in one line.
        known = list(logging.root.manager.loggerDict)
        for name in ["distributed", "tornado", *(n for n in known if n.startswith("distributed."))]:
            logger = logging.getLogger(name)
            self._levels[name] = logger.level
            logger.setLevel(logging.CRITICAL)
        if self.scheduler is not None:
            self._connect(self.connect_timeout_s)
            return self
        self.cluster = LocalCluster(
            n_workers=self.jobs,
            threads_per_worker=1,  # one plan per process at a time: `workers` is honest
            processes=True,
            host="127.0.0.1",
            # Its HTTP routes (health, metrics) on a free loopback port, never a fixed one.
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.ERROR,
        )
        self.client = Client(self.cluster)
        return self

    def _connect(self, timeout_s: float) -> None:
        from dask.distributed import Client

        started = time.monotonic()
        try:
            self.client = Client(self.scheduler, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise ParameterError(
                f"--scheduler {self.scheduler}: no Dask scheduler answered within "
                f"{timeout_s:g} s ({type(exc).__name__}: {str(exc).splitlines()[0][:200]})"
            ) from None
        if not self.client.scheduler_info().get("workers"):
            left = max(1.0, timeout_s - (time.monotonic() - started))
            try:
                self.client.wait_for_workers(1, timeout=left)
            except (OSError, TimeoutError):
                self._close_client()
                raise ParameterError(
                    f"--scheduler {self.scheduler}: the scheduler has no workers (none "
                    f"joined within {timeout_s:g} s); start some, e.g. `dask worker "
                    f"{self.scheduler} --nthreads 1`, or wait longer (--connect-timeout)"
                ) from None
        versions = self.client.run(_worker_version)
        other = {w: v for w, v in versions.items() if v != __version__}
        if other:
            self._close_client()
            raise ParameterError(
                f"--scheduler {self.scheduler}: workers run other pgpp_geo versions "
                f"{other}, this is {__version__}: rows would not be comparable"
            )

    def reconnect(self, within_s: float) -> bool:
        """Wait up to ``within_s`` for the scheduler to be back with a worker; True if so."""
        if self.scheduler is None:
            return False
        self._close_client()
        deadline = time.monotonic() + within_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                self._connect(max(1.0, min(left, 10.0)))
                return True
            except ParameterError:
                time.sleep(min(1.0, max(0.0, deadline - time.monotonic())))

    def _close_client(self) -> None:
        if self.client is not None:
            with contextlib.suppress(Exception):
                self.client.close(timeout=5)
            self.client = None

    def __exit__(self, *exc: object) -> None:
        self._close_client()
        if self.cluster is not None:
            self.cluster.close()
        for name, level in self._levels.items():
            logging.getLogger(name).setLevel(level)


def _worker_version() -> str:
    """The pgpp_geo version a worker imports (run on each worker)."""
    from pgpp_geo._version import __version__

    return __version__


def _thread_count(client: Any) -> int:
    """Plans the cluster runs at once: the sum of its workers' threads."""
    return max(1, sum(int(n) for n in client.nthreads().values()))


class _SchedulerLost(Exception):
    """The connection to the scheduler broke (raised inside :func:`_run_on_dask`)."""


def _lost(client: Any, exc: BaseException) -> bool:
    """Whether ``exc`` (from a future or a call) means the scheduler is gone."""
    if "scheduler-connection-lost" in str(exc) or "ConnectionPool" in str(exc):
        return True
    return getattr(client, "status", "running") != "running"


def _run_on_dask(
    cluster: _Cluster,
    todo: Sequence[RunSpec],
    *,
    warmup: bool,
    run_timeout: float | None,
    retries: int,
    reconnect_s: float,
    record: Callable[[RunRecord], None],
    retried: Callable[[], None],
    note: Callable[[str], None] = lambda text: None,
) -> int:
    """Plan ``todo`` on the cluster; returns how many runs were lost (no row) after retries.

    Each record is handed to ``record`` as it finishes.

    At most a few tasks per worker are in flight. A task carries the cluster's thread count
    when it is submitted (re-read at most once a second: workers may join or leave), which
    its row records. A task that fails for a reason outside the planner (a lost worker, a
    cancelled future) is submitted again, at most ``retries`` times. When the scheduler
    goes, the runs in flight go back to the queue and the sweep waits up to
    ``reconnect_s`` for it to be back.
    """
    from dask.distributed import as_completed

    queue = deque(todo)
    attempts: dict[tuple[str, ...], int] = {}
    lost = 0
    reconnects = 0
    while queue:
        client = cluster.client
        pending: dict[str, RunSpec] = {}
        workers = _thread_count(client)
        counted = time.monotonic()

        def submit(
            spec: RunSpec,
            client: Any = client,
            pending: dict[str, RunSpec] = pending,
            epoch: int = reconnects,
        ) -> Any:
            nonlocal workers, counted
            if time.monotonic() - counted > 1.0:
                workers, counted = _thread_count(client), time.monotonic()
            tries = attempts.get(spec.key, 0)
            key = f"pgpp-run-{_spec_key_text(spec)}-{epoch}-{tries}"
            pending[key] = spec
            # Positional: `workers=` would be Dask's own (which workers may run the task).
            return client.submit(_task, spec, workers, warmup, run_timeout, key=key, pure=False)

        try:
            try:
                window = max(2, _IN_FLIGHT_PER_WORKER * workers)
                first = [submit(queue.popleft()) for _ in range(min(window, len(queue)))]
                finished = as_completed(first)
            except Exception as exc:
                raise _SchedulerLost(exc) from exc
            for future in finished:
                spec = pending.pop(future.key)
                try:
                    r = future.result()
                except Exception as exc:
                    if _lost(client, exc):
                        pending[future.key] = spec
                        raise _SchedulerLost(exc) from exc
                    tries = attempts[spec.key] = attempts.get(spec.key, 0) + 1
                    if tries <= retries:
                        queue.append(spec)  # a lost worker: planned again, not a row
                        retried()
                    else:
                        lost += 1
                else:
                    record(r)
                finally:
                    with contextlib.suppress(Exception):
                        future.release()
                if queue:
                    try:
                        finished.add(submit(queue.popleft()))
                    except Exception as exc:
                        raise _SchedulerLost(exc) from exc
        except _SchedulerLost as exc:
            queue.extendleft(reversed(list(pending.values())))
            reconnects += 1
            cause = exc.__cause__ or exc
            reason = type(cause).__name__
            if cluster.scheduler is not None and reconnects <= _MAX_RECONNECTS:
                note(
                    f"lost the scheduler {cluster.scheduler} ({reason}); {len(queue)} runs to "
                    f"go; waiting up to {reconnect_s:g} s for it and a worker"
                )
            if (
                cluster.scheduler is None
                or reconnects > _MAX_RECONNECTS
                or not cluster.reconnect(reconnect_s)
            ):
                where = cluster.scheduler or "the local cluster"
                raise SweepStopped(
                    f"lost the Dask scheduler {where} ({reason}); it did not come back with "
                    f"workers within {reconnect_s:g} s. {len(queue)} runs are left to plan; "
                    "every finished row is kept: --resume continues once the scheduler and "
                    "its workers are up"
                ) from None
            note(f"reconnected to {cluster.scheduler}; the {len(queue)} runs left go on")
    return lost


_LOCAL = threading.local()


def _task(spec: RunSpec, workers: int, warmup: bool, run_timeout: float | None) -> RunRecord:
    """A Dask task: :func:`~pgpp_geo.experiments.runner.run_task`.

    It runs in the worker's process or, with a ``run_timeout``, in a child of it that is
    killed at the limit.
    """
    try:
        from dask.distributed import get_worker

        worker = str(get_worker().address)
    except (ImportError, ValueError):
        worker = "local"
    if run_timeout is None:
        return run_task(spec, workers=workers, warmup=warmup, worker=worker)
    runner = getattr(_LOCAL, "runner", None)
    if runner is None:
        runner = _LOCAL.runner = IsolatedRunner()
    return runner.run(spec, timeout=run_timeout, workers=workers, warmup=warmup, worker=worker)


def _read_sweep_json(out: Path) -> dict[str, Any]:
    try:
        data = json.loads((out / SPEC_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _write_sweep_json(out: Path, data: Mapping[str, Any]) -> None:
    """Written whole beside it, then renamed over it."""
    path = out / SPEC_FILE
    tmp = path.with_suffix(f".json.{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
        tmp.replace(path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise OSError(exc.errno, exc.strerror, str(path)) from None


def _describe(
    out: Path,
    spec: Mapping[str, Any],
    describe: Mapping[str, Any] | None,
    total: int,
    skipped: int,
    workers: int,
    scheduler: str | None,
    extra: dict[str, Any],
) -> None:
    """Record the grid's specification and append this call's entry to ``sweep.json``.

    ``extra`` is the entry's other fields; ``described`` is set in it once written.
    """
    data = _read_sweep_json(out)
    entries = data.get("calls", []) if isinstance(data.get("calls"), list) else []
    entries.append(
        {
            "version": __version__,
            "started": utc_now(),
            "argv": sys.argv[1:],
            "grid": dict(describe or {}),
            "runs": total,
            "already_done": skipped,
            "workers": workers,
            "scheduler": scheduler or ("local cluster" if workers > 1 else "this process"),
            **extra,
        }
    )
    _write_sweep_json(out, {"spec": spec, "calls": entries})
    extra["described"] = True


def _end_call(out: Path, new: Sequence[RunRecord], stats: Mapping[str, int], t0: float) -> None:
    """Complete this call's entry: when it ended, what it wrote, what was lost."""
    data = _read_sweep_json(out)
    calls = data.get("calls")
    if not isinstance(calls, list) or not calls or "ended" in calls[-1]:
        return
    calls[-1].update(
        {
            "ended": utc_now(),
            "elapsed_s": round(time.perf_counter() - t0, 3),
            "new_rows": len(new),
            "worker_counts": sorted({r.workers for r in new}),
            "lost": stats.get("lost", 0),
            "retried": stats.get("retried", 0),
        }
    )
    _write_sweep_json(out, data)
