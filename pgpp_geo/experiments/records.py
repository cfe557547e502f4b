"""Run records: one row of ``runs.csv`` per plan, with its provenance, and the CSV file.

``pgpp bench`` writes the file and ``pgpp sweep`` appends to it as runs finish.

A row says what was planned (world, its file and SHA-256, planner, preset, every setting
as JSON, the configuration's short hash, seed, budget, package version) and what came of
it (status, validity, length, iterations, time, the exact optimum of the world). ``time_s``
and ``workers`` are the measurements of the machine: ``workers`` is how many plans ran at
once when this one was timed (1 in ``pgpp bench``, which is sequential). Every other column
is the same whichever way the run was executed.

The file is appended row by row and flushed, so a killed sweep keeps every finished row;
a torn last line (killed mid-write) is cut off when the file is opened again
(:func:`open_runs`).
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from pgpp_geo._version import __version__
from pgpp_geo.errors import ParameterError

if TYPE_CHECKING:
    from pgpp_geo.planning.result import PlanResult

__all__ = [
    "ERROR",
    "INFRASTRUCTURE_ERRORS",
    "LEGACY_COLUMNS",
    "MACHINE_COLUMNS",
    "MEASURED_COLUMNS",
    "REFUSED",
    "RUN_COLUMNS",
    "TIMEOUT",
    "RunRecord",
    "RunsWriter",
    "cell",
    "is_infrastructure_error",
    "open_runs",
    "read_runs",
    "rewrite_runs",
]

# RunRecord.status of a plan the planner refused to attempt (the world exceeds its limit).
REFUSED = "refused"
# RunRecord.status of a run whose planner raised (the message is in ``error``).
ERROR = "error"
# RunRecord.status of a run stopped at the sweep's --run-timeout (the limit is in ``error``).
TIMEOUT = "timeout"

# Exception names of a lost scheduler, worker or connection: not a planner's failure. Rows
# of status ``error`` with one of these (as sweeps wrote them before they retried such
# failures) are planned again by ``--resume``.
INFRASTRUCTURE_ERRORS = (
    "CancelledError",
    "FutureCancelledError",
    "CommClosedError",
    "KilledWorker",
    "ConnectionPool",
    "StreamClosedError",
    "ConnectionRefusedError",
    "ConnectionResetError",
    "BrokenPipeError",
    "TimeoutError",
    "OSError",
    "RuntimeError",
)


@dataclass(frozen=True)
class RunRecord:
    """One plan: a row of ``runs.csv``.

    Attributes
    ----------
    world, planner : str
    seed : int or None
        None for a deterministic planner's single plan.
    status : str
        ``PlanStatus`` value; :data:`REFUSED` when the planner refused the world (the
        exact optimum's graph limit: no path, nan time); :data:`ERROR` when it raised.
    valid : bool
        The exact fcl verdict on the path (False without one).
    length : float
        Path length; nan without a path.
    iterations : int
    time_s : float
        Planning wall time (validation excluded); for a deterministic planner in ``pgpp
        bench``, the median over its ``timing_repeats`` identical plans.
    preset : str
        PGPP's preset (``PGPPParams.preset_name``); empty for the other planners.
    workers : int
        Plans running at once on the machine when this one was timed (1: sequential).
    optimum : float
        Exact shortest length on the world (nan when refused or not computed).
    config : str
        Short hash of the planner, every setting and the budget
        (:func:`pgpp_geo.experiments.provenance.settings_key`): two configurations differ here.
    params : str
        Every setting the planner planned with, as one line of JSON.
    max_iterations : int or None
        The budget given to the planner (None: its default).
    world_sha256 : str
        SHA-256 of the world file's text.
    world_file : str
        The world file as given (or where a generated world was written).
    version : str
        The pgpp_geo version that planned.
    error : str
        Why a run of status :data:`ERROR` failed (the exception), or the limit a run of
        status :data:`TIMEOUT` reached; else empty.
    host : str
        The machine's host name.
    cpu : str
        Its CPU model (``/proc/cpuinfo``'s model name, or ``platform.processor()``).
    python, numpy, numba, shapely, fcl, ompl : str
        The versions that planned (empty: not installed).
    started : str
        When the timed plan began, UTC, ISO 8601 to the millisecond.
    worker : str
        Which process planned: a Dask worker's address, or ``local`` (this process or its
        run-timeout child).
    """

    world: str
    planner: str
    seed: int | None
    status: str
    valid: bool
    length: float
    iterations: int
    time_s: float
    preset: str = ""
    workers: int = 1
    optimum: float = math.nan
    config: str = ""
    params: str = ""
    max_iterations: int | None = None
    world_sha256: str = ""
    world_file: str = ""
    version: str = __version__
    error: str = ""
    host: str = ""
    cpu: str = ""
    python: str = ""
    numpy: str = ""
    numba: str = ""
    shapely: str = ""
    fcl: str = ""
    ompl: str = ""
    started: str = ""
    worker: str = ""

    @classmethod
    def from_result(cls, world: str, result: PlanResult, **provenance: Any) -> RunRecord:
        """The record of ``result`` on ``world``; ``provenance``: the other fields."""
        return cls(
            world,
            result.planner,
            result.seed,
            result.status.value,
            result.valid,
            result.length,
            int(result.iterations),
            float(result.time_s),
            str(result.extra.get("preset", "")),
            **provenance,
        )

    @property
    def key(self) -> tuple[str, str, str, str, str]:
        """What identifies the run (not its outcome): world, its hash, planner, config, seed."""
        seed = "" if self.seed is None else str(self.seed)
        return (self.world, self.world_sha256, self.planner, self.config, seed)

    def row(self) -> list[str]:
        """The CSV cells, in :data:`RUN_COLUMNS` order."""
        return [cell(getattr(self, c)) for c in RUN_COLUMNS]

    @classmethod
    def from_row(cls, row: dict[str, str]) -> RunRecord:
        """A record from a ``runs.csv`` row (:meth:`row` read back)."""

        def num(text: str) -> float:
            return float(text) if text else math.nan

        def opt_int(text: str) -> int | None:
            return int(text) if text else None

        return cls(
            world=row["world"],
            planner=row["planner"],
            seed=opt_int(row["seed"]),
            status=row["status"],
            valid=row["valid"] == "True",
            length=num(row["length"]),
            iterations=int(row["iterations"] or 0),
            time_s=num(row["time_s"]),
            preset=row["preset"],
            workers=int(row["workers"] or 1),
            optimum=num(row["optimum"]),
            config=row["config"],
            params=row["params"],
            max_iterations=opt_int(row["max_iterations"]),
            world_sha256=row["world_sha256"],
            world_file=row["world_file"],
            version=row["version"],
            error=row["error"],
            **{c: row.get(c) or "" for c in MACHINE_COLUMNS},
        )


# runs.csv columns: the run's identity and outcome first, then its provenance.
RUN_COLUMNS = tuple(f.name for f in fields(RunRecord))
# The machine and the moment of a run (appended after ``error``, issue 20).
MACHINE_COLUMNS = RUN_COLUMNS[RUN_COLUMNS.index("error") + 1 :]
# The columns of a runs.csv written before the machine columns: still read (their cells
# empty), and upgraded in place by ``pgpp sweep --resume``.
LEGACY_COLUMNS = RUN_COLUMNS[: RUN_COLUMNS.index("error") + 1]
# Columns that measure the machine, not the plan: they may differ between executions.
MEASURED_COLUMNS = ("time_s", "workers", *MACHINE_COLUMNS)


def is_infrastructure_error(record: RunRecord) -> bool:
    """Whether an ``error`` row records a lost scheduler, worker or connection.

    Not an exception inside the planner: sweeps wrote such rows before they retried such
    failures.

    A planner's exception ends with where it was raised (``... at astar.py:120``);
    an infrastructure failure has no such place and names one of
    :data:`INFRASTRUCTURE_ERRORS`.
    """
    if record.status != ERROR or _PLANNER_SITE.search(record.error):
        return False
    return record.error.split(":", 1)[0].strip() in INFRASTRUCTURE_ERRORS


# The tail pgpp_geo.experiments.runner gives a planner's exception: where it was raised.
_PLANNER_SITE = re.compile(r" at [^ :]+\.py:\d+$")


def cell(value: Any) -> str:
    """A CSV cell: repr precision for floats (so they parse back equal), empty for None/nan.

    Line breaks become spaces (one row, one line).
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float):
        return repr(value)
    return " ".join(str(value).splitlines())


def read_runs(path: str | Path) -> list[RunRecord]:
    """Every complete row of a ``runs.csv`` (a torn last line is skipped).

    A file of the older columns (:data:`LEGACY_COLUMNS`, without the machine columns) is
    read too, its machine cells empty.

    Raises
    ------
    ParameterError
        For a file that is not a ``runs.csv`` of this version's (or the legacy) columns.
    """
    return _read(Path(path))[0]


def _read(p: Path) -> tuple[list[RunRecord], tuple[str, ...] | None]:
    """The rows of ``p`` and its header (None for an empty file)."""
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    reader = csv.DictReader(io.StringIO(text, newline=""))
    if reader.fieldnames is None:
        return [], None
    header = tuple(reader.fieldnames)
    if header not in (RUN_COLUMNS, LEGACY_COLUMNS):
        missing = [c for c in RUN_COLUMNS if c not in header]
        raise ParameterError(
            f"{p}: not a runs.csv of pgpp_geo {__version__}: columns {list(header)}, "
            f"expected {list(RUN_COLUMNS)} (missing: {missing or 'none'}; the order differs)"
        )
    try:
        return [RunRecord.from_row(r) for r in reader], header
    except (KeyError, TypeError, ValueError) as exc:
        raise ParameterError(f"{p}: a malformed row ({exc})") from None


def rewrite_runs(path: str | Path, records: Iterable[RunRecord]) -> None:
    """Write ``records`` as the whole of ``path``, in the current columns.

    A new file beside it, flushed to disk, then renamed over it: a reader or a kill sees the
    old file or the new one, never a part.
    """
    p = Path(path)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(RUN_COLUMNS)
            for r in records:
                w.writerow(r.row())
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise OSError(exc.errno, exc.strerror, str(p)) from None


def open_runs(
    path: str | Path,
    *,
    resume: bool,
    drop: Callable[[RunRecord], bool] | None = None,
) -> tuple[RunsWriter, list[RunRecord], list[RunRecord]]:
    """Open ``path`` to append runs; returns the writer, the rows kept and the rows dropped.

    A file of a header alone (a sweep that failed to start) holds no runs. Without
    ``resume`` the file must not hold rows yet. With it, a torn last line (a run killed
    mid-write) is cut off first, so every row in the file is whole; the rows ``drop``
    selects (to be planned again) are moved to ``replaced.csv`` beside it, and a file of
    the legacy columns is rewritten in the current ones.

    Raises
    ------
    ParameterError
        An existing file with rows and no ``resume``; a file of other columns.
    """
    p = Path(path)
    done: list[RunRecord] = []
    dropped: list[RunRecord] = []
    if p.exists() and p.stat().st_size > 0:
        done, header = _read(p)
        if done and not resume:
            raise ParameterError(
                f"{p}: already holds {len(done)} runs; --resume to continue it, or choose "
                "another --out"
            )
        if not done and not resume:
            header = None  # a header alone: written again below, as for a new file
            p.unlink()
        raw = p.read_bytes() if p.exists() else b""
        if raw and not raw.endswith(b"\n"):
            with p.open("r+b") as fh:
                fh.truncate(raw.rfind(b"\n") + 1)
        if drop is not None:
            dropped = [r for r in done if drop(r)]
            done = [r for r in done if not drop(r)]
        if dropped:
            old = p.with_name("replaced.csv")
            kept_before = read_runs(old) if old.exists() else []
            rewrite_runs(old, [*kept_before, *dropped])
        if dropped or (header is not None and header != RUN_COLUMNS):
            rewrite_runs(p, done)
    writer = RunsWriter(p)
    return writer, done, dropped


class RunsWriter:
    """Appends :class:`RunRecord` rows to a ``runs.csv``, each flushed to the OS at once."""

    def __init__(self, path: Path) -> None:
        self.path = path
        new = not path.exists() or path.stat().st_size == 0
        self._fh: TextIO = path.open("a", newline="", encoding="utf-8")
        self._csv = csv.writer(self._fh)
        if new:
            try:
                self._csv.writerow(RUN_COLUMNS)
                self._fh.flush()
            except OSError as exc:
                raise OSError(exc.errno, exc.strerror, str(path)) from None

    def write(self, record: RunRecord) -> None:
        """Append one row and flush it (one ``write`` of the whole line).

        Raises
        ------
        OSError
            Naming this file (a full disk: ``runs.csv: No space left on device``).
        """
        buffer = io.StringIO(newline="")
        csv.writer(buffer).writerow(record.row())
        try:
            self._fh.write(buffer.getvalue())
            self._fh.flush()
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None

    def write_all(self, records: Iterable[RunRecord]) -> None:
        """Write each of ``records`` as a row (:meth:`write`), in order."""
        for r in records:
            self.write(r)

    def close(self) -> None:
        """Flush to disk (fsync) and close."""
        if not self._fh.closed:
            try:
                self._fh.flush()
                os.fsync(self._fh.fileno())
            except OSError:
                pass  # the row that failed was reported when it was written
            finally:
                with contextlib.suppress(OSError):
                    self._fh.close()

    def __enter__(self) -> RunsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
