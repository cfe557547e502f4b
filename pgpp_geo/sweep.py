"""Sweeps: a grid of worlds x planners x configurations x seeds, run on Dask, resumable.

:func:`sweep_specs` expands the grid into :class:`~pgpp_geo.runner.RunSpec` objects
(plain data: a world travels as its file's text, never as a World with caches).
:func:`run_sweep` executes those not yet in the results file and appends each row as it
finishes (:class:`~pgpp_geo.runs.RunsWriter`, flushed per row), so an interrupted sweep
resumes where it stopped and never plans a finished run twice:

- ``jobs=1`` without a scheduler: in this process, one run after another;
- ``jobs=N``: a ``dask.distributed.LocalCluster`` of N single-threaded worker processes
  on 127.0.0.1, made for the sweep and closed after it;
- ``scheduler="tcp://HOST:PORT"``: an existing Dask cluster (its workers need pgpp_geo).

Every row records ``workers``, the plans that ran at once while it was timed, so times
measured in parallel (which share the machine's cores and memory bandwidth) say so. Rows
are otherwise identical whichever way they were executed (:data:`~pgpp_geo.runs.
MEASURED_COLUMNS` are the only columns that may differ).

Examples
--------
>>> from pgpp_geo.provenance import WorldSource
>>> from pgpp_geo.resources import world_file
>>> source = WorldSource.read(world_file("paper/circles-2"))
>>> specs = sweep_specs([source], {"pgpp": [{}], "astar8": [{}]}, seeds=[0, 1])
>>> [(s.planner, s.seed) for s in specs]
[('pgpp', 0), ('pgpp', 1), ('astar8', None)]
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import signal
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from itertools import islice
from pathlib import Path
from typing import Any

from pgpp_geo._version import __version__
from pgpp_geo.errors import ParameterError
from pgpp_geo.provenance import WorldSource, planner_settings
from pgpp_geo.runner import DETERMINISTIC, RunSpec, check_planners, progress_bar, run_task
from pgpp_geo.runs import ERROR, RunRecord, open_runs
from pgpp_geo.tables import prepare_out_dir
from pgpp_geo.text import shown

__all__ = [
    "MAX_JOBS",
    "RESULTS_FILE",
    "SweepInterrupted",
    "SweepResult",
    "run_sweep",
    "sweep_specs",
]

# The results file inside a sweep's folder.
RESULTS_FILE = "runs.csv"
# Most workers of a local cluster: four a core (planning is CPU-bound; each worker is a
# process of its own, about 200 MB with numba and shapely loaded).
MAX_JOBS = 4 * (os.cpu_count() or 1)

# Tasks kept submitted per worker: enough to keep every worker busy, few enough that the
# scheduler never holds the whole grid (a sweep of 100,000 runs stays small in memory).
_IN_FLIGHT_PER_WORKER = 4

# How long to wait for an existing scheduler to answer (seconds).
_CONNECT_TIMEOUT_S = 20


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM during a sweep; the rows written so far are kept."""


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
        Plans that ran at once (an existing cluster: its threads when the sweep began;
        each row has the count when its run was submitted).
    elapsed_s : float
    """

    path: Path
    total: int
    skipped: int
    new: list[RunRecord]
    workers: int
    elapsed_s: float

    @property
    def errors(self) -> int:
        """New rows whose run raised (status ``error``)."""
        return sum(r.status == ERROR for r in self.new)

    @property
    def unsolved(self) -> int:
        """New rows not ``solved`` (errors included)."""
        return sum(r.status != "solved" for r in self.new)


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
        Seeds of the stochastic planners; a planner of
        :data:`~pgpp_geo.runner.DETERMINISTIC` runs once per world and configuration (seed
        None).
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
                for seed in [None] if planner in DETERMINISTIC else seeds:
                    spec = RunSpec(source, name, planner, s, seed, max_iterations)
                    specs.setdefault(spec.key, spec)
    return list(specs.values())


def _spec_key_text(spec: RunSpec) -> str:
    return hashlib.sha256(json.dumps(spec.key).encode()).hexdigest()[:16]


def run_sweep(
    specs: Sequence[RunSpec],
    out_dir: str | Path,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    warmup: bool = True,
    progress: bool = False,
    describe: Mapping[str, Any] | None = None,
) -> SweepResult:
    """Run every spec not yet in ``out_dir/runs.csv``, appending each row as it finishes.

    Parameters
    ----------
    specs : sequence of RunSpec
        :func:`sweep_specs`.
    out_dir : str or Path
        Made (and proved writable) first; holds ``runs.csv`` and ``sweep.json`` (one
        entry per call: the grid's description, the workers, the counts).
    jobs : int
        Worker processes of a local cluster; 1 runs in this process.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://127.0.0.1:8786``); ``jobs`` is then
        ignored, and ``workers`` is the cluster's thread count when the sweep starts.
    resume : bool
        Continue a results file that holds rows (without it such a file is an error).
    warmup : bool
        One discarded plan per world and configuration in each process before its first
        timed run (imports, compiled kernels, the world's caches).
    progress : bool
        A progress bar on stderr: runs done of all, failed runs, the ETA.
    describe : mapping, optional
        What to record of the grid in ``sweep.json`` (the command line, the axes).

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError
        ``jobs`` < 1, an unwritable ``out_dir``, a results file with rows and no
        ``resume``, or a scheduler that does not answer.
    SweepInterrupted
        On Ctrl-C or SIGTERM, after closing the file (every finished row is in it).
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError(f"--jobs: must be an int >= 1, got {shown(repr(jobs))}")
    if scheduler is None and jobs > MAX_JOBS:  # 1,000 local workers on 2 cores never started
        raise ParameterError(
            f"--jobs: at most {MAX_JOBS} local workers here (4 a core), got {shown(repr(jobs))}"
        )
    out = prepare_out_dir(out_dir)
    path = out / RESULTS_FILE
    writer, done = open_runs(path, resume=resume)
    done_keys = {r.key for r in done}
    todo = [s for s in specs if s.key not in done_keys]
    skipped = len(specs) - len(todo)
    new: list[RunRecord] = []
    started = time.perf_counter()
    workers = 1
    bar = progress_bar(len(specs), progress, initial=skipped)
    counts = {"unsolved": 0, "errors": 0}

    def record(r: RunRecord) -> None:
        writer.write(r)
        new.append(r)
        counts["unsolved"] += r.status != "solved"
        counts["errors"] += r.status == ERROR
        bar.set_postfix_str(f"failed {counts['unsolved']} (errors {counts['errors']})")
        bar.update()

    previous = signal.getsignal(signal.SIGTERM)

    def stop(signum: int, frame: object) -> None:
        raise SweepInterrupted

    try:
        signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread: no handler, Ctrl-C still works
        previous = None
    try:
        if not todo or (scheduler is None and jobs == 1):
            _describe(out, describe, len(specs), skipped, workers, None)
            for spec in todo:
                record(run_task(spec, workers=1, warmup=warmup))
        else:
            with _client(scheduler, jobs) as client:
                workers = _thread_count(client)
                _describe(out, describe, len(specs), skipped, workers, scheduler)
                for r in _run_on_dask(client, todo, workers, warmup):
                    record(r)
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
    return SweepResult(path, len(specs), skipped, new, workers, time.perf_counter() - started)


class _client:
    """A Dask client on an existing scheduler, or on a local cluster made for the sweep."""

    def __init__(self, scheduler: str | None, jobs: int) -> None:
        self.scheduler, self.jobs = scheduler, jobs
        self.cluster: Any = None
        self.client: Any = None

    def __enter__(self) -> Any:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ParameterError(
                "sweep: --jobs > 1 and --scheduler need dask.distributed; "
                "pip install 'dask[distributed]'"
            ) from None
        if self.scheduler is not None:
            try:
                self.client = Client(self.scheduler, timeout=_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                raise ParameterError(
                    f"--scheduler {self.scheduler}: no Dask scheduler answered ({exc})"
                ) from None
            if not self.client.scheduler_info().get("workers"):
                self.client.wait_for_workers(1, timeout=_CONNECT_TIMEOUT_S)
            versions = self.client.run(_worker_version)
            other = {w: v for w, v in versions.items() if v != __version__}
            if other:
                self.client.close()
                raise ParameterError(
                    f"--scheduler {self.scheduler}: workers run other pgpp_geo versions "
                    f"{other}, this is {__version__}: rows would not be comparable"
                )
            return self.client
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
        return self.client

    def __exit__(self, *exc: object) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _worker_version() -> str:
    """The pgpp_geo version a worker imports (run on each worker)."""
    import pgpp_geo

    return pgpp_geo.__version__


def _thread_count(client: Any) -> int:
    """Plans the cluster runs at once: the sum of its workers' threads."""
    return max(1, sum(int(n) for n in client.nthreads().values()))


def _run_on_dask(
    client: Any, todo: Sequence[RunSpec], workers: int, warmup: bool
) -> Iterator[RunRecord]:
    """Each spec's record, as it finishes; at most a few tasks per worker in flight.

    A task carries the cluster's thread count when it is submitted (re-read at most once
    a second: workers may join or leave an existing cluster), which its row records."""
    from dask.distributed import as_completed

    pending: dict[str, RunSpec] = {}
    specs = iter(todo)
    counted = time.monotonic()

    def submit(spec: RunSpec) -> Any:
        nonlocal workers, counted
        if time.monotonic() - counted > 1.0:
            workers, counted = _thread_count(client), time.monotonic()
        key = f"pgpp-run-{_spec_key_text(spec)}"
        pending[key] = spec
        # Positional: `workers=` would be Dask's own (which workers may run the task).
        return client.submit(_task, spec, workers, warmup, key=key, pure=False)

    window = max(2, _IN_FLIGHT_PER_WORKER * workers)
    finished = as_completed([submit(s) for s in islice(specs, window)])
    for future in finished:
        spec = pending.pop(future.key)
        try:
            yield future.result()
        except Exception as exc:  # a worker died under the task (KilledWorker...)
            yield _error_record(spec, workers, exc)
        finally:
            future.release()
        nxt = next(specs, None)
        if nxt is not None:
            finished.add(submit(nxt))


def _task(spec: RunSpec, workers: int, warmup: bool) -> RunRecord:
    """A Dask task: :func:`~pgpp_geo.runner.run_task` in the worker's process."""
    return run_task(spec, workers=workers, warmup=warmup)


def _error_record(spec: RunSpec, workers: int, exc: BaseException) -> RunRecord:
    from dataclasses import replace

    preset = str(spec.settings.get("preset_name", "")) if spec.planner == "pgpp" else ""
    failed = RunRecord(spec.world, spec.planner, spec.seed, ERROR, False, float("nan"), 0,
                       float("nan"), preset)  # fmt: skip
    fields = spec.provenance_fields(workers=workers, optimum=float("nan"))
    return replace(failed, **fields, error=f"{type(exc).__name__}: {exc}"[:2000])


def _describe(
    out: Path,
    describe: Mapping[str, Any] | None,
    total: int,
    skipped: int,
    workers: int,
    scheduler: str | None,
) -> None:
    """Append this call's entry to ``sweep.json`` (written whole, then renamed)."""
    path = out / "sweep.json"
    try:
        entries = json.loads(path.read_text(encoding="utf-8")).get("calls", [])
    except (OSError, ValueError, AttributeError):
        entries = []
    entries.append(
        {
            "version": __version__,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "argv": sys.argv[1:],
            "grid": dict(describe or {}),
            "runs": total,
            "already_done": skipped,
            "workers": workers,
            "scheduler": scheduler or ("local cluster" if workers > 1 else "this process"),
        }
    )
    tmp = path.with_suffix(f".json.{os.getpid()}.tmp")
    tmp.write_text(json.dumps({"calls": entries}, indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)
