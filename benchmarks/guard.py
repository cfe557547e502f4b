"""CI's benchmark guard: fails a change that makes any planner several times slower.

Each check is one plan (planner, preset or options, world, seed) run in this process, or
one whole raster (``raster-dense-*``). It gives two kinds of numbers, each compared with
``benchmarks/guard_baseline.json``:

- **Work counters**, deterministic for the same code and libraries: the plan's iterations,
  cell divisions and plant cells, the collision checker's work during the call
  (:class:`pgpp_geo.geometry.collision.CheckCounts`: point checks, segment queries, fcl broad-phase
  pairs, exact confirmations) and the plain-Python bucket checks' queries (counted by
  wrapping the world's instance for that one run), and how many of those the plain-Python
  closures answered instead of the compiled module (``bucket_plain``); a raster check's
  tiles. A counter more
  than :data:`COUNT_FACTOR` times its baseline (plus :data:`COUNT_SLACK`) fails, whatever
  the machine's load.
- **Time ratio**: the call's time (planning and exact validation, the best of
  :data:`REPEATS` warm runs) over a calibration workload's (pure Python, numpy and fcl,
  nothing of this package; the best of its runs, interleaved with the check's). Above
  :data:`TIME_FACTOR` times its baseline fails: generous, since these machines are shared.
  A ``cold`` check times the first plan on a fresh copy of the world instead (its raster,
  grid choice, collision model and kernel arrays built inside the call).

The worlds are the paper's circles-1 and combination and fresh random worlds of issue 17's
families (``families.py``, the first world of each), drawn in about 3 s.

Usage::

    python benchmarks/guard.py                  # every check; exit 1 if any fails
    python benchmarks/guard.py --list           # the check names
    python benchmarks/guard.py --only NAME      # one check: prints its time ratio alone
    python benchmarks/guard.py --update         # rewrite the baselines (commit the file)

Bisecting: ``git bisect run python benchmarks/guard.py --only NAME`` (exit 1 on a fail).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pickle
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import fcl
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from families import family_worlds

from pgpp_geo import World, get_planner, load_world
from pgpp_geo.geometry.bucket_grid import bucket_checks_for
from pgpp_geo.geometry.collision import checker_for
from pgpp_geo.geometry.raster import Raster
from pgpp_geo.pgpp.params import PGPPParams

BASELINE = Path(__file__).resolve().parent / "guard_baseline.json"
ROOT = Path(__file__).resolve().parent.parent

# A counter fails above COUNT_FACTOR x baseline + COUNT_SLACK; the slack keeps tiny counts
# (a handful of segment checks) from failing on a change of one or two.
COUNT_FACTOR = 2.0
COUNT_SLACK = 20
# A time ratio fails above TIME_FACTOR x baseline: "several times slower", with room for a
# shared machine's noise (the best of the repeats is taken on both sides).
TIME_FACTOR = 3.0
# Timed warm runs of each check (after one untimed warm-up run).
REPEATS = 3


@dataclass(frozen=True)
class Check:
    """One guarded plan."""

    name: str
    planner: str
    world: str
    seed: int = 1
    options: dict[str, Any] = field(default_factory=dict)
    cold: bool = False


# The planner name of a raster check.
RASTER = "raster"


def _pgpp(preset: str) -> dict[str, Any]:
    return {"params": PGPPParams.preset(preset)}


CHECKS: list[Check] = [
    Check("pgpp-default-circles1", "pgpp", "circles-1", options=_pgpp("default")),
    Check("pgpp-default-combination", "pgpp", "combination", options=_pgpp("default")),
    Check("pgpp-paper-circles1", "pgpp", "circles-1", options=_pgpp("paper")),
    Check("pgpp-extended-combination", "pgpp", "combination", options=_pgpp("extended")),
    Check("pgpp-default-small", "pgpp", "small", options=_pgpp("default")),
    Check("pgpp-default-1000n100", "pgpp", "1000-n100", options=_pgpp("default")),
    Check("pgpp-default-2000n300", "pgpp", "2000-n300", options=_pgpp("default")),
    Check("pgpp-default-10000n2000", "pgpp", "10000-n2000", options=_pgpp("default")),
    Check("pgpp-default-cluttered", "pgpp", "cluttered", options=_pgpp("default")),
    Check("pgpp-extended-1000n100", "pgpp", "1000-n100", options=_pgpp("extended")),
    Check("pgpp-cold-10000n2000", "pgpp", "10000-n2000", options=_pgpp("default"), cold=True),
    Check("pgpp-cold-cluttered", "pgpp", "cluttered", options=_pgpp("default"), cold=True),
    Check("rrtconnect-cold-10000n2000", "ompl-rrtconnect", "10000-n2000", cold=True),
    # Not a plan: the whole conservative raster of a fresh 1000 x 1000-cell grid (auto_cell_size's
    # connectivity test; obstacle by obstacle, a seventh of the tiles' way's time).
    Check("raster-dense-10000n2000", RASTER, "10000-n2000", options={"cell_size": 10.0}),
    Check("astar-circles1", "astar", "circles-1"),
    Check("astar8-1000n100", "astar8", "1000-n100"),
    Check("de-circles1", "de", "circles-1", options={"max_iterations": 30}),
    Check("abc-circles1", "abc", "circles-1", options={"max_iterations": 30}),
    Check("optimal-combination", "optimal", "combination"),
    Check("optimal-1000n100", "optimal", "1000-n100"),
    Check("rrtconnect-1000n100", "ompl-rrtconnect", "1000-n100"),
    Check("rrtconnect-10000n2000", "ompl-rrtconnect", "10000-n2000"),
    Check("rrtconnect-cluttered", "ompl-rrtconnect", "cluttered"),
]


def _worlds(names: set[str]) -> dict[str, World]:
    worlds: dict[str, World] = {}
    for name in sorted(names):
        if name in ("circles-1", "combination"):
            worlds[name] = load_world(ROOT / "worlds" / "paper" / f"{name}.toml")
        else:
            worlds[name] = family_worlds(name, 1)[0]
    return worlds


# Calibration: a fixed mix of what the planners spend their time on (interpreted Python,
# small numpy operations, fcl queries), none of it this package's code.
_CAL_RNG = np.random.default_rng(17)
_CAL_POINTS = _CAL_RNG.uniform(0, 100, size=(400, 2))
_CAL_SPHERE = fcl.CollisionObject(fcl.Sphere(5.0), fcl.Transform(np.array([50.0, 50.0, 0.0])))


def calibration() -> float:
    """Seconds of the calibration workload (about 20-40 ms here)."""
    t0 = time.perf_counter()
    acc = 0.0
    buckets: dict[int, list[float]] = {}
    for i in range(20_000):
        x = (i * 37) % 101 * 0.5
        if x * x + 1.0 < 2000.0:
            acc += math.sqrt(x)
        buckets.setdefault(i % 64, []).append(x)
    for _ in range(300):
        d = np.hypot(*(_CAL_POINTS - _CAL_POINTS[7]).T)
        acc += float(np.sort(d)[3])
    request = fcl.CollisionRequest()
    for p in _CAL_POINTS:
        box = fcl.CollisionObject(
            fcl.Box(3.0, 0.1, 1.0), fcl.Transform(np.array([p[0], p[1], 0.0]))
        )
        fcl.collide(box, _CAL_SPHERE, request, fcl.CollisionResult())
    assert acc > 0 and len(buckets) == 64
    return time.perf_counter() - t0


def run_check(check: Check, world: World, repeats: int = REPEATS) -> dict[str, Any]:
    """The check's counters (one run) and time ratio (best of ``repeats`` warm runs)."""
    plan: Callable[..., Any] = get_planner(check.planner)
    checker = checker_for(world)
    plan(world, seed=check.seed, **check.options)  # warm-up: caches, raster, compiled code
    before = dict(vars(checker.counts))
    # The plain-Python checks count nothing themselves (OMPL calls them 1e5 times a plan):
    # counted here, by wrapping the world's instance for the one counted run.
    checks = bucket_checks_for(world)
    bucket = {"bucket_points": 0, "bucket_segments": 0}
    plain = checks.point_free, checks.segment_free

    def point_free(p: Any) -> bool:
        bucket["bucket_points"] += 1
        return plain[0](p)

    def segment_free(a: Any, b: Any) -> bool:
        bucket["bucket_segments"] += 1
        return plain[1](a, b)

    checks.point_free, checks.segment_free = point_free, segment_free
    try:
        result = plan(world, seed=check.seed, **check.options)
    finally:
        checks.point_free, checks.segment_free = plain
    after = vars(checker.counts)
    counts = {f"checker_{k}": after[k] - before[k] for k in before} | bucket
    # Queries answered by the plain-Python closures rather than the compiled module
    # (bucket_kernel): all of them when the module is not loaded, which costs OMPL 2-3x.
    counts["bucket_plain"] = (
        0 if checks.compiled else bucket["bucket_points"] + bucket["bucket_segments"]
    )
    counts["iterations"] = int(result.iterations)
    counts["cell_divisions"] = int(result.cell_divisions)
    counts["plant_cells"] = int(result.extra.get("plant_cells", 0))
    plan_times, cal_times = [], []
    for _ in range(repeats):
        cal_times.append(calibration())
        # A fresh copy has none of the caches (World.__getstate__ keeps the fields only).
        target = pickle.loads(pickle.dumps(world)) if check.cold else world
        t0 = time.perf_counter()
        plan(target, seed=check.seed, **check.options)
        plan_times.append(time.perf_counter() - t0)
    cal_times.append(calibration())
    return {
        "status": result.status.value,
        "valid": bool(result.valid),
        "counts": counts,
        "time_ratio": min(plan_times) / min(cal_times),
    }


def run_raster_check(check: Check, world: World, repeats: int = REPEATS) -> dict[str, Any]:
    """A raster check: tiles computed, and the time of a fresh raster's dense() over the
    calibration's (best of ``repeats``)."""
    cell = check.options["cell_size"]
    Raster(world, cell).dense()  # warm-up
    times, cal_times = [], []
    for _ in range(repeats):
        cal_times.append(calibration())
        raster = Raster(world, cell)
        t0 = time.perf_counter()
        raster.dense()
        times.append(time.perf_counter() - t0)
    cal_times.append(calibration())
    return {
        "status": "dense",
        "valid": True,
        # Cells rasterised by numpy rather than the compiled tiles (raster_kernel): all of
        # them when its module is not loaded, which costs 5-7x.
        "counts": {"tiles": raster.tiles_computed, "raster_numpy_cells": raster.numpy_cells},
        "time_ratio": min(times) / min(cal_times),
    }


def verdicts(name: str, got: dict[str, Any], base: dict[str, Any] | None) -> list[str]:
    """The failures of one check against its baseline (empty: it passes)."""
    if base is None:
        return [f"{name}: no baseline (run --update and commit {BASELINE.name})"]
    fails = []
    if got["status"] != base["status"] or got["valid"] != base["valid"]:
        fails.append(
            f"{name}: status {got['status']} valid {got['valid']}, "
            f"baseline {base['status']} valid {base['valid']}"
        )
    for key, value in got["counts"].items():
        limit = COUNT_FACTOR * base["counts"].get(key, 0) + COUNT_SLACK
        if value > limit:
            fails.append(f"{name}: {key} {value} > {limit:g} (baseline {base['counts'][key]})")
    limit = TIME_FACTOR * base["time_ratio"]
    if got["time_ratio"] > limit:
        fails.append(
            f"{name}: time ratio {got['time_ratio']:.3g} > {limit:.3g} "
            f"(baseline {base['time_ratio']:.3g})"
        )
    return fails


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--list", action="store_true", help="print the check names")
    parser.add_argument("--only", metavar="NAME", help="run one check, print its time ratio")
    parser.add_argument("--update", action="store_true", help="rewrite the baselines")
    args = parser.parse_args(argv)
    if args.list:
        print("\n".join(c.name for c in CHECKS))
        return 0
    checks = [c for c in CHECKS if args.only in (None, c.name)]
    if not checks:
        parser.error(f"--only: unknown check {args.only!r}; --list gives the names")
    baselines = json.loads(BASELINE.read_text()) if BASELINE.exists() else {}
    t0 = time.perf_counter()
    worlds = _worlds({c.world for c in checks})
    results: dict[str, Any] = {}
    failures: list[str] = []
    for check in checks:
        run = run_raster_check if check.planner == RASTER else run_check
        got = run(check, worlds[check.world])
        results[check.name] = got
        fails = [] if args.update else verdicts(check.name, got, baselines.get(check.name))
        failures += fails
        if args.only:
            print(f"{got['time_ratio']:.4g}")
        else:
            worst = max(
                (v / max(baselines.get(check.name, {}).get("counts", {}).get(k, 0), 1))
                for k, v in got["counts"].items()
            )
            print(
                f"{'FAIL' if fails else 'ok  '} {check.name:28s} time ratio "
                f"{got['time_ratio']:8.3g}  counts/baseline max {worst:6.3g}",
                flush=True,
            )
    if args.update:
        _write_atomic(BASELINE, json.dumps({**baselines, **results}, indent=1, sort_keys=True))
        print(f"wrote {BASELINE}")
    for f in failures:
        print(f"guard: {f}", file=sys.stderr)
    if not args.only:
        seconds = time.perf_counter() - t0
        print(f"guard: {len(checks)} checks, {len(failures)} failures, {seconds:.0f} s")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
