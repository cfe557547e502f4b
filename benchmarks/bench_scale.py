"""Issue 8 scale benchmark: PGPP against OMPL RRTConnect+simplify on worlds up to 10000 x 10000.

Suites (``--suite``, repeatable; default ``scale``):

- ``paper``: the five maps of worlds/paper.
- ``random-130x90``: ``--worlds`` random 130 x 90 worlds (world seed w, 4-12 obstacles).
- ``random-130x90-n1000``, ``random-1000-n10``, ``random-1000-n100``, ``random-1000-n1000``,
  ``random-10000-n100``, ``random-10000-n2000``: :data:`pgpp_geo.experiments.worldgen.SCALE_WORLDS`,
  ``--worlds`` worlds each (world seeds 0, 1, ...; default one).
- groups: ``1000`` and ``10000`` (those sizes), ``scale`` (all of the above).
- ``exponents``: CPU time (``time.process_time`` around the call) against start-goal
  distance (empty square worlds, start and goal on the diagonal) and against the obstacle
  count (1000 x 1000 random worlds at a fixed 15 % coverage), with log-log slopes.

For each world, in this one process: a warm-up (one full plan of each planner on
circles-1 at start-up, so first-call costs such as numba compilation are never timed, then
a short PGPP plan and an RRTConnect plan on the world itself, which build the world's
cached collision model and raster), then for every seed PGPP and RRTConnect interleaved,
which first alternating by seed. Times are each planner's own ``PlanResult.time_s``
(planning, exact validation excluded); the speed figure is the per-seed ratio PGPP /
RRTConnect and its median, since the machine is shared and only same-process ratios mean
anything. When the default RRTConnect (1 s budget) fails on a seed of a world, every seed
is run again with ``time_limit=10`` as a second column. PGPP plans are cut at ``--cap``
wall seconds (status ``timeout``). Peak memory: each (world, planner) plans seed 0 once more
in a fresh child process (``sys.executable``) that reports its own ``VmHWM`` from
/proc/self/status (imports, world load and any first-call compilation included), and its
growth over the ``VmRSS`` it had just before planning. The best known length is
``pgpp_geo.baselines.optimum.shortest_path`` run in a child limited to ``--optimum-timeout`` s and
4 GiB of address space; failing that, the shortest valid path of the run.

Usage::

    python benchmarks/bench_scale.py --suite paper --seeds 10 --out out/scale-paper.md
    python benchmarks/bench_scale.py --suite scale --seeds 10 --out out/scale.md
    python benchmarks/bench_scale.py --suite exponents --out out/exponents.md
    python benchmarks/bench_scale.py --quick            # a smoke run of every suite

``--out FILE.md`` also writes ``FILE.json`` with every run.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import importlib.metadata
import json
import math
import os
import platform
import resource
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import pgpp_geo
from pgpp_geo import World, get_planner, load_world, save_world
from pgpp_geo.experiments.worldgen import SCALE_WORLDS, random_world, scale_world

ROOT = Path(__file__).resolve().parent.parent
PAPER_DIR = ROOT / "worlds" / "paper"

# Planner columns: label -> (registry name, options).
PLANNER_COLUMNS: dict[str, tuple[str, dict[str, Any]]] = {
    "pgpp": ("pgpp", {}),
    "rrt": ("ompl-rrtconnect", {}),
    "rrt10": ("ompl-rrtconnect", {"time_limit": 10.0}),
}

# PGPP options for every PGPP plan of the run (``--pgpp name=value``), e.g. cell_size=1.
PGPP_OPTIONS: dict[str, Any] = {}

# Address-space limit of the optimum's child (it can ask for hundreds of GiB).
OPTIMUM_ADDRESS_LIMIT = 4 * 2**30

# Iterations of the per-world PGPP warm-up plan (enough to touch every growth step).
WARMUP_ITERATIONS = 3

SCALE_SUITES = ["paper", "random-130x90", *SCALE_WORLDS]
GROUPS = {
    "1000": [s for s in SCALE_WORLDS if s.startswith("random-1000-")],
    "10000": [s for s in SCALE_WORLDS if s.startswith("random-10000-")],
    "scale": SCALE_SUITES,
}

# Exponent suite: start-goal distances (empty worlds) and obstacle counts (1000 x 1000).
DISTANCES = (100, 200, 400, 800, 1600, 3200)
OBSTACLE_COUNTS = (10, 30, 100, 300, 1000)
# PGPP's budget there (Table 1's 500 stops the plant before it crosses d = 1600).
EXPONENT_MAX_ITERATIONS = 20_000


class PlanTimeout(Exception):
    """A PGPP plan ran past ``--cap``."""


@contextlib.contextmanager
def wall_cap(seconds: float | None) -> Iterator[None]:
    """Raise PlanTimeout in this (main) thread after ``seconds`` of wall time."""
    if not seconds:
        yield
        return

    def expire(signum: int, frame: Any) -> None:
        raise PlanTimeout

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@dataclass
class Run:
    """One timed plan."""

    world: str
    column: str
    seed: int
    status: str
    valid: bool
    time_s: float  # PlanResult.time_s (planning, validation excluded); the cap on timeout
    cpu_s: float  # process_time around the whole call (validation included)
    wall_s: float  # perf_counter around the whole call
    iterations: int
    length: float | None
    plant_cells: int | None = None

    @property
    def ok(self) -> bool:
        return self.status == "solved" and self.valid


def plan_once(
    world: World, column: str, seed: int, cap: float | None, **extra: Any
) -> Run:  # fmt: skip
    """Plan ``world`` with a planner column; PGPP under the wall cap."""
    name, options = PLANNER_COLUMNS[column]
    if name == "pgpp":
        options = {**options, **PGPP_OPTIONS}
    planner = get_planner(name)
    c0, w0 = time.process_time(), time.perf_counter()
    try:
        with wall_cap(cap if name == "pgpp" else None):
            result = planner(world, seed=seed, **options, **extra)
    except PlanTimeout:
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        return Run(world.name, column, seed, "timeout", False, wall, cpu, wall, -1, None)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    length = result.length if len(result.path) else None
    return Run(
        world.name, column, seed, result.status.value, result.valid, result.time_s, cpu, wall,
        int(result.iterations), length, result.extra.get("plant_cells"),
    )  # fmt: skip


# ----------------------------------------------------------------------------- children


def vm_status() -> dict[str, int]:
    """``VmHWM`` and ``VmRSS`` of this process, in kB (from /proc/self/status)."""
    out = {}
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            key, _, value = line.partition(":")
            if key in ("VmHWM", "VmRSS"):
                out[key] = int(value.split()[0])
    return out


def child_memory(spec: dict[str, Any]) -> dict[str, Any]:
    """In a fresh child: load the world, plan once, report the peak."""
    world = load_world(spec["world"], require_free_endpoints=False)
    PGPP_OPTIONS.update(spec["pgpp_options"])
    name, _options = PLANNER_COLUMNS[spec["column"]]
    get_planner(name)  # import the planner's module before the baseline
    before = vm_status()
    run = plan_once(world, spec["column"], spec["seed"], spec["cap"])
    after = vm_status()
    return {
        "status": run.status, "valid": run.valid, "time_s": run.time_s,
        "hwm_kb": after["VmHWM"], "rss_before_kb": before["VmRSS"],
    }  # fmt: skip


def child_optimum(spec: dict[str, Any]) -> dict[str, Any]:
    from pgpp_geo.baselines.optimum import shortest_path

    world = load_world(spec["world"], require_free_endpoints=False)
    t0 = time.perf_counter()
    _, length = shortest_path(world)
    return {"length": length if math.isfinite(length) else None,
            "time_s": time.perf_counter() - t0}  # fmt: skip


def run_child(
    mode: str, spec: dict[str, Any], timeout: float, address_limit: int | None = None
) -> dict[str, Any]:
    """Run this script in ``mode`` in a child process; ``{"error": ...}`` when it fails."""

    def limit() -> None:
        if address_limit is not None:
            resource.setrlimit(resource.RLIMIT_AS, (address_limit, address_limit))

    cmd = [sys.executable, str(Path(__file__).resolve()), f"--child-{mode}", json.dumps(spec)]
    try:
        done = subprocess.run(
            cmd, capture_output=True, text=True, timeout=timeout, preexec_fn=limit,
            env=os.environ.copy(),
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        return {"error": f"timeout after {timeout:g} s"}
    for line in reversed(done.stdout.splitlines()):
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT ") :])
    tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
    if "MemoryError" in tail:  # the message names the size asked for; keep that part
        tail = "MemoryError: " + tail.partition("allocate ")[2].partition(" for")[0]
    return {"error": f"exit {done.returncode}: {tail[:100]}"}


# ----------------------------------------------------------------------------- scale suites


@dataclass
class WorldReport:
    """Everything measured on one world."""

    suite: str
    world: str
    obstacles: int
    bounds: tuple[float, ...]
    runs: list[Run] = field(default_factory=list)
    best_length: float | None = None
    best_source: str = ""
    optimum: dict[str, Any] = field(default_factory=dict)
    memory: dict[str, dict[str, Any]] = field(default_factory=dict)

    def column(self, label: str) -> list[Run]:
        return [r for r in self.runs if r.column == label]


def suite_worlds(suite: str, n_worlds: int) -> list[World]:
    if suite == "paper":
        return [load_world(p) for p in sorted(PAPER_DIR.glob("*.toml"))]
    if suite == "random-130x90":
        counts = np.random.default_rng(130_90).integers(4, 13, size=n_worlds)
        return [random_world((130, 90), int(n), w) for w, n in enumerate(counts)]
    if suite in SCALE_WORLDS:
        return [scale_world(suite, w) for w in range(n_worlds)]
    raise SystemExit(f"--suite: unknown suite {suite!r}; known: {', '.join(all_suites())}")


def all_suites() -> list[str]:
    return [*SCALE_SUITES, *GROUPS, "exponents"]


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def measure_world(
    suite: str, world: World, seeds: list[int], args: argparse.Namespace, tmp: Path
) -> WorldReport:
    report = WorldReport(suite, world.name, len(world.obstacles), world.bounds)
    path = tmp / f"{world.name}.toml"
    save_world(world, path)
    if args.optimum_timeout > 0:
        report.optimum = run_child(
            "optimum", {"world": str(path)}, args.optimum_timeout, OPTIMUM_ADDRESS_LIMIT
        )
    # Warm-up on this world: the cached collision model, the raster, the OMPL setup.
    plan_once(world, "pgpp", 0, args.cap, max_iterations=WARMUP_ITERATIONS)
    plan_once(world, "rrt", 0, None)
    for k, seed in enumerate(seeds):
        order = ("pgpp", "rrt") if k % 2 == 0 else ("rrt", "pgpp")
        for column in order:
            run = plan_once(world, column, seed, args.cap)
            report.runs.append(run)
            log(f"  {world.name} {column} seed {seed}: {run.status} valid={run.valid} "
                f"{run.time_s:.3f} s it={run.iterations}")  # fmt: skip
    columns = ["pgpp", "rrt"]
    if not all(r.ok for r in report.column("rrt")):
        columns.append("rrt10")
        for seed in seeds:
            run = plan_once(world, "rrt10", seed, None)
            report.runs.append(run)
            log(f"  {world.name} rrt10 seed {seed}: {run.status} {run.time_s:.3f} s")
    if not args.no_memory:
        for column in columns:
            spec = {"world": str(path), "column": column, "seed": seeds[0], "cap": args.cap,
                    "pgpp_options": PGPP_OPTIONS}  # fmt: skip
            report.memory[column] = run_child("memory", spec, (args.cap or 600) + 120)
            log(f"  {world.name} memory {column}: {report.memory[column]}")
    optimum_length = report.optimum.get("length")
    if optimum_length is not None:
        report.best_length, report.best_source = optimum_length, "optimal"
    else:
        valid = [(r.length, r.column) for r in report.runs if r.ok and r.length is not None]
        if valid:
            report.best_length, source = min(valid)
            report.best_source = f"run ({source})"
    return report


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "-" if x is None else format(x, spec)


def ratio_cell(report: WorldReport, other: str) -> str:
    """Median [min-max] over seeds of PGPP time / ``other`` time, same seed."""
    pg = {r.seed: r.time_s for r in report.column("pgpp")}
    ratios = [pg[r.seed] / r.time_s for r in report.column(other) if r.seed in pg and r.time_s]
    if not ratios:
        return "-"
    lo, mid, hi = min(ratios), float(np.median(ratios)), max(ratios)
    return f"{mid:.3g} [{lo:.3g}-{hi:.3g}]"


def success_cell(runs: list[Run]) -> str:
    if not runs:
        return "-"
    good = sum(r.ok for r in runs)
    fails = sorted({r.status for r in runs if not r.ok})
    return f"{good}/{len(runs)}" + (f" ({', '.join(fails)})" if fails else "")


def length_cell(runs: list[Run], best: float | None) -> str:
    if best is None:
        return "-"
    values = [r.length / best for r in runs if r.ok and r.length is not None]
    return _fmt(_median(values), ".3f")


def memory_cell(report: WorldReport, column: str) -> str:
    m = report.memory.get(column)
    if not m:
        return "-"
    if "error" in m:
        return f"error: {m['error']}"
    return f"{m['hwm_kb'] / 1024:.0f} (+{(m['hwm_kb'] - m['rss_before_kb']) / 1024:.0f})"


def scale_tables(reports: list[WorldReport]) -> list[str]:
    has10 = any(rep.column("rrt10") for rep in reports)
    head = ["world", "obst.", "PGPP ok", "RRT ok", "PGPP/RRT time, median [range]"]
    if has10:
        head += ["RRT10 ok", "PGPP/RRT10 time"]
    head += ["PGPP it. (median)", "max plan s PGPP / RRT" + (" / RRT10" if has10 else "")]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for rep in reports:
        pg, rr, r10 = rep.column("pgpp"), rep.column("rrt"), rep.column("rrt10")
        row = [rep.world, str(rep.obstacles), success_cell(pg), success_cell(rr),
               ratio_cell(rep, "rrt")]  # fmt: skip
        if has10:
            row += [success_cell(r10), ratio_cell(rep, "rrt10") if r10 else "-"]
        iters = [r.iterations for r in pg if r.iterations >= 0]
        maxes = [_fmt(max((r.wall_s for r in runs), default=None)) for runs in (pg, rr, r10)]
        row += [_fmt(_median(iters), ".0f"), " / ".join(maxes[: 3 if has10 else 2])]
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "| world | best known length (source) | PGPP len/best | RRT len/best"
              + (" | RRT10 len/best" if has10 else "")
              + " | peak MB PGPP (+plan) | peak MB RRT (+plan)"
              + (" | peak MB RRT10 (+plan)" if has10 else "") + " |"]  # fmt: skip
    lines.append("|" + "---|" * (6 + 2 * has10))
    for rep in reports:
        opt = rep.optimum
        source = rep.best_source or "no valid path"
        if "error" in opt:
            source += f"; optimal: {opt['error']}"
        row = [rep.world, f"{_fmt(rep.best_length)} ({source})",
               length_cell(rep.column("pgpp"), rep.best_length),
               length_cell(rep.column("rrt"), rep.best_length)]  # fmt: skip
        if has10:
            row.append(length_cell(rep.column("rrt10"), rep.best_length))
        row += [memory_cell(rep, "pgpp"), memory_cell(rep, "rrt")]
        if has10:
            row.append(memory_cell(rep, "rrt10"))
        lines.append("| " + " | ".join(row) + " |")
    return lines


# ----------------------------------------------------------------------------- exponents


def diagonal_world(distance: float) -> tuple[World, float]:
    """An empty square world with start and goal ``distance`` apart on the diagonal.

    The offset is a whole number of units (cell centres on the unit grid); the true
    distance is returned beside the world.
    """
    side = max(1, round(distance / math.sqrt(2)))
    margin = 10
    world = World((0, 0, side + 2 * margin, side + 2 * margin), (margin, margin),
                  (margin + side, margin + side), (), name=f"empty-d{distance:g}")  # fmt: skip
    return world, side * math.sqrt(2)


def fit_slope(xs: list[float], ys: list[float]) -> float | None:
    """Least-squares slope of log y against log x (None with fewer than two points)."""
    if len(xs) < 2:
        return None
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def exponent_series(
    points: list[tuple[float, Callable[[int], World]]],
    seeds: list[int],
    cap: float | None,
    label: str,
) -> dict[str, Any]:
    """CPU time of both planners at each point; ``points`` is (x, seed -> world)."""
    rows = []
    for x, make in points:
        runs: dict[str, list[Run]] = {"pgpp": [], "rrt": []}
        for k, seed in enumerate(seeds):
            world = make(seed)
            plan_once(world, "pgpp", seed, cap, max_iterations=WARMUP_ITERATIONS)
            plan_once(world, "rrt", seed, None)
            order = ("pgpp", "rrt") if k % 2 == 0 else ("rrt", "pgpp")
            for column in order:
                extra = {"max_iterations": EXPONENT_MAX_ITERATIONS} if column == "pgpp" else {}
                run = plan_once(world, column, seed, cap, **extra)
                runs[column].append(run)
                log(f"  {label} {x:g} {column} seed {seed}: {run.status} cpu {run.cpu_s:.2f} s "
                    f"it={run.iterations} cells={run.plant_cells}")  # fmt: skip
        rows.append({"x": x, "runs": {c: [asdict(r) for r in v] for c, v in runs.items()}})
    out: dict[str, Any] = {"label": label, "rows": rows, "slopes": {}}
    for column in ("pgpp", "rrt"):
        for metric in ("cpu_s", "iterations", "plant_cells"):
            xs, ys = [], []
            for row in rows:
                got = row["runs"][column]
                if got and all(r["status"] == "solved" and r["valid"] for r in got):
                    values = [r[metric] for r in got if r[metric] is not None]
                    if values and min(values) > 0:
                        xs.append(row["x"])
                        ys.append(float(np.median(values)))
            if column == "rrt" and metric == "plant_cells":
                continue
            out["slopes"][f"{column} {metric}"] = (fit_slope(xs, ys), xs)
    return out


def exponent_tables(series: dict[str, Any]) -> list[str]:
    label = series["label"]
    lines = [f"| {label} | PGPP ok | PGPP CPU s (median) | PGPP iterations | plant cells "
             "| RRT ok | RRT CPU s (median) |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for row in series["rows"]:
        pg = [Run(**r) for r in row["runs"]["pgpp"]]
        rr = [Run(**r) for r in row["runs"]["rrt"]]
        cells = [r.plant_cells for r in pg if r.plant_cells is not None]
        lines.append(
            f"| {row['x']:.4g} | {success_cell(pg)} | {_fmt(_median([r.cpu_s for r in pg]), '.3g')}"
            f" | {_fmt(_median([r.iterations for r in pg if r.iterations >= 0]), '.0f')}"
            f" | {_fmt(_median(cells), '.0f')} | {success_cell(rr)}"
            f" | {_fmt(_median([r.cpu_s for r in rr]), '.3g')} |"
        )
    lines.append("")
    for key, (slope, xs) in series["slopes"].items():
        span = f"{min(xs):.4g}-{max(xs):.4g}, {len(xs)} points" if xs else "no points"
        lines.append(f"- {key} ~ {label}^{_fmt(slope, '.2f')} (fit over {span})")
    return lines


def run_exponents(args: argparse.Namespace, seeds: list[int]) -> tuple[list[str], Any]:
    distances = DISTANCES[:3] if args.quick else DISTANCES
    counts = OBSTACLE_COUNTS[:3] if args.quick else OBSTACLE_COUNTS
    by_distance = [(diagonal_world(d)[1], lambda s, d=d: diagonal_world(d)[0]) for d in distances]
    by_count = [(float(n), lambda s, n=n: random_world((1000, 1000), n, s)) for n in counts]
    lines = ["### Growth exponents", "",
             f"CPU time (`time.process_time` around each call, exact validation included), "
             f"median over seeds {seeds}; PGPP with `max_iterations={EXPONENT_MAX_ITERATIONS}`, "
             "RRTConnect with its defaults. A slope is fitted over the points where every "
             "seed solved.", "",
             "Distance: empty square worlds, start and goal on the diagonal.", ""]  # fmt: skip
    first = exponent_series(by_distance, seeds, args.cap, "distance")
    lines += exponent_tables(first)
    lines += ["", "Obstacle count: 1000 x 1000 random worlds (`random_world`, coverage 0.15, "
              "world seed = planner seed), start (50, 50), goal (950, 950).", ""]  # fmt: skip
    second = exponent_series(by_count, seeds, args.cap, "obstacles")
    lines += exponent_tables(second)
    return lines, {"distance": first, "obstacles": second}


# ----------------------------------------------------------------------------- main


def code_version() -> str:
    """Where ``pgpp_geo`` was imported from, its commit, and its files that differ from it."""
    package = Path(pgpp_geo.__file__).resolve().parent

    def git(*argv: str) -> str:
        done = subprocess.run(["git", "-C", str(package), *argv], capture_output=True, text=True)
        return done.stdout.rstrip("\n") if done.returncode == 0 else ""

    commit = git("rev-parse", "--short", "HEAD").strip()
    if not commit:
        return f"{package} (not a git checkout)"
    changed = [line[3:] for line in git("status", "--porcelain", ".").splitlines()]
    note = f" (differs in: {', '.join(changed)})" if changed else ""
    return f"{package} at commit {commit}{note}"


def header(args: argparse.Namespace, started: float) -> list[str]:
    versions = [f"Python {platform.python_version()}", f"numpy {np.__version__}"]
    for dist in ("shapely", "python-fcl", "scipy", "ompl", "numba"):
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            versions.append(f"{dist} {importlib.metadata.version(dist)}")
    return [
        f"- Command: `{shlex.join(['python', *sys.argv])}`",
        f"- Package: `{code_version()}`; PGPP options: {PGPP_OPTIONS or 'defaults'}",
        f"- Date: {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC, "
        f"{time.perf_counter() - started:.0f} s; {os.cpu_count()} cores, load average "
        f"{os.getloadavg()[0]:.2f} at the end; {', '.join(versions)}",
        "- Warm-up: one full plan of each planner on circles-1 before anything is timed "
        "(first-call costs, e.g. numba compilation, never timed), then a short PGPP plan and "
        "an RRTConnect plan on each world. Ratios are per seed, same process, planners "
        "interleaved; times are `PlanResult.time_s` (validation excluded). 'max plan s' is "
        "the longest wall time of one call (validation included). Peak MB: VmHWM of a fresh "
        "child planning seed 0 (imports and world load included); (+plan) is its growth "
        "over the child's RSS just before the plan.",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", action="append", help=f"one of {', '.join(all_suites())}")
    ap.add_argument("--seeds", type=int, help="seeds 0..N-1 (default 10; exponents 3)")
    ap.add_argument("--worlds", type=int, help="worlds per random suite (default 1; "
                    "random-130x90: 5)")  # fmt: skip
    ap.add_argument("--out", type=Path, help="write the Markdown here (and FILE.json)")
    ap.add_argument("--quick", action="store_true", help="2 seeds, small exponent range")
    ap.add_argument("--cap", type=float, default=300.0, help="wall-s cap of a PGPP plan")
    ap.add_argument("--optimum-timeout", type=float, default=60.0,
                    help="s for the exact optimum's child (0: skip it)")  # fmt: skip
    ap.add_argument("--pgpp", action="append", default=[], metavar="NAME=VALUE",
                    help="a PGPP option for every PGPP plan, e.g. cell_size=1.0")  # fmt: skip
    ap.add_argument("--no-memory", action="store_true", help="skip the memory children")
    ap.add_argument("--child-memory", help=argparse.SUPPRESS)
    ap.add_argument("--child-optimum", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child_memory or args.child_optimum:
        fn, spec = (child_memory, args.child_memory) if args.child_memory else (
            child_optimum, args.child_optimum)  # fmt: skip
        print("RESULT " + json.dumps(fn(json.loads(spec))), flush=True)
        return
    started = time.perf_counter()
    for item in args.pgpp:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--pgpp: expected NAME=VALUE, got {item!r}")
        PGPP_OPTIONS[key] = json.loads(value) if value[:1] in "-0123456789[{tn" else value
    suites: list[str] = []
    for s in args.suite or ["scale"]:
        if s not in all_suites():
            ap.error(f"--suite: unknown suite {s!r}; known: {', '.join(all_suites())}")
        suites += [g for g in GROUPS.get(s, [s]) if g not in suites]
    log(f"pgpp_geo from {pgpp_geo.__file__}; suites {suites}")
    # Start-up warm-up: every first-call cost (imports, numba compilation) paid here.
    circles = load_world(PAPER_DIR / "circles-1.toml")
    for column in ("pgpp", "rrt"):
        try:
            plan_once(circles, column, 0, None)
        except pgpp_geo.ParameterError as exc:  # e.g. an unknown --pgpp option
            ap.error(str(exc))
    body: list[str] = []
    record: dict[str, Any] = {"argv": sys.argv, "package": code_version(), "suites": {}}
    reports: list[WorldReport] = []
    scale_seeds = list(range(args.seeds or (2 if args.quick else 10)))
    with tempfile.TemporaryDirectory() as tmp:
        for suite in suites:
            if suite == "exponents":
                seeds = list(range(args.seeds or (2 if args.quick else 3)))
                lines, data = run_exponents(args, seeds)
                body += ["", *lines]
                record["suites"]["exponents"] = data
                continue
            n_worlds = args.worlds or (1 if args.quick or suite != "random-130x90" else 5)
            for world in suite_worlds(suite, n_worlds):
                log(f"{suite}: {world.name} ({len(world.obstacles)} obstacles)")
                reports.append(measure_world(suite, world, scale_seeds, args, Path(tmp)))
    if reports:
        body = ["", "### Scale table", "", f"Seeds 0-{scale_seeds[-1]} per world.", "",
                *scale_tables(reports), *body]  # fmt: skip
        record["worlds"] = [asdict(r) for r in reports]
    text = "\n".join([*header(args, started), *body]) + "\n"
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text, encoding="utf-8")
        args.out.with_suffix(".json").write_text(json.dumps(record, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
