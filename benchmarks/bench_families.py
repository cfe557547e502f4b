"""Issue 17's scale suite: PGPP against the best OMPL wiring on fresh worlds of six families.

For each family of ``families.py`` (the paper's five maps, and ``--worlds`` fresh random
worlds of each other family, world seeds no other suite uses) and each plan seed (default
1-3), in one process after a compile warm-up on circles-1:

- **warm**: a repeated plan on a loaded World (after one untimed plan of each planner on
  it), the planners interleaved, alternating which goes first;
- **cold**: the first plan on a World freshly loaded from its file (raster, collision
  model, kernel arrays and the peer's bucket grid all built inside the timed call; only the
  file's parsing is outside).

Times are wall seconds around the whole call, exact validation included for every planner
(the reference peer's own final exact check too); a warm peer plan leaves out its bucket
grid's construction, which it repeats on every call where a user would keep it. Columns:

- ``pgpp``: the ``default`` preset (the package's default, beyond the paper: dormant buds);
- ``stop``: the default as it was before issue 17 (the paper's ``exhausted_rule="stop"``,
  no shortcut, the auto grid at a third of the median gap), for the length comparison only
  (not timed);
- ``peer``: the reference wiring of ``peer_wiring.py`` (OMPL RRTConnect + simplify, a
  pure-Python bucket-grid point checker, OMPL's discrete motion checks): the wiring a
  careful Python user builds, the yardstick of the package's own;
- ``rrt``: the package's ``ompl-rrtconnect`` (exact motion checks on a bucket grid,
  compiled ahead of time: :mod:`pgpp_geo.geometry.bucket_kernel`): the fastest valid wiring
  measured (2-3x faster warm than the same checks in plain Python, 3-5x faster than
  ``peer``, and never invalid), so PGPP's ratios are against it.

Ratios are per (world, seed) and their median is reported; success is status ``solved``
and a path valid on the exact shapes; length / best known uses the exact optimum
(``pgpp_geo.baselines.optimum.shortest_path`` in a child with ``--optimum-timeout`` s) or, failing
that, the shortest valid path of the runs. Peak memory: ``VmHWM`` of a fresh child that
loads the family's first world and plans seed 1 (imports included), and its growth over
the child's RSS just before the plan.

Usage::

    python benchmarks/bench_families.py --out out/families.md      # every family, 5 worlds
    python benchmarks/bench_families.py --family cluttered --worlds 2 --seeds 1
    python benchmarks/bench_families.py --quick                    # a smoke run

``--out FILE.md`` also writes ``FILE.json`` with every run.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pickle
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_scale import OPTIMUM_ADDRESS_LIMIT, run_child, vm_status
from families import FAMILIES, family_worlds
from peer_wiring import plan_reference

import pgpp_geo
from pgpp_geo import PGPPParams, World, get_planner, load_world, save_world
from pgpp_geo.geometry import raster

ROOT = Path(__file__).resolve().parent.parent
COLUMNS = ("pgpp", "peer", "rrt")


@dataclass
class Run:
    """One plan."""

    family: str
    world: str
    column: str
    seed: int
    mode: str  # "warm" or "cold"
    status: str
    valid: bool
    wall_s: float
    length: float | None

    @property
    def ok(self) -> bool:
        return self.status == "solved" and self.valid


Outcome = tuple[str, bool, float | None, float]


def _planner(column: str) -> Callable[[World, int], Outcome]:
    """``(world, seed) -> (status, valid, length, setup seconds)`` of a column; the setup is
    what a warm plan would not repeat (the peer rebuilds its bucket grid on every call,
    where a user would keep it; the package's planners keep theirs on the World)."""
    if column == "peer":

        def peer(world: World, seed: int) -> Outcome:
            path, _solve, setup, valid = plan_reference(world, seed)
            if path is None:
                return "no_path", False, None, setup
            length = float(np.hypot(*np.diff(path, axis=0).T).sum())
            return ("solved" if valid else "invalid_path"), valid, length, setup

        return peer
    name, options = {
        "pgpp": ("pgpp", {"params": PGPPParams.preset("default")}),
        "stop": ("pgpp", {"exhausted_rule": "stop", "shortcut": False}),
        "rrt": ("ompl-rrtconnect", {}),
    }[column]
    plan = get_planner(name)

    def project(world: World, seed: int) -> Outcome:
        extra = {"cell_size": _pre_issue_cell(world)} if column == "stop" else {}
        result = plan(world, seed=seed, **options, **extra)
        length = result.length if result.solved else None
        return result.status.value, bool(result.valid), length, 0.0

    return project


def _pre_issue_cell(world: World) -> float:
    """The auto grid before issue 17 (a third of the median gap), on a copy of ``world``
    (auto_cell_size caches its answer on the World)."""
    before = raster.AUTO_GAP_CELLS
    raster.AUTO_GAP_CELLS = 3.0
    try:
        return raster.auto_cell_size(pickle.loads(pickle.dumps(world)))
    finally:
        raster.AUTO_GAP_CELLS = before


def timed(family: str, world: World, column: str, seed: int, mode: str) -> Run:
    plan = _planner(column)
    t0 = time.perf_counter()
    status, valid, length, setup = plan(world, seed)
    wall = time.perf_counter() - t0 - (setup if mode == "warm" else 0.0)
    return Run(family, world.name, column, seed, mode, status, valid, wall, length)


def child_memory(spec: dict[str, Any]) -> dict[str, Any]:
    """In a fresh child: load the world, plan once with the column, report the peak."""
    world = load_world(spec["world"], require_free_endpoints=False)
    plan = _planner(spec["column"])
    before = vm_status()
    status, valid, _, _ = plan(world, spec["seed"])
    after = vm_status()
    return {"status": status, "valid": valid, "hwm_kb": after["VmHWM"],
            "rss_before_kb": before["VmRSS"]}  # fmt: skip


def memory_of(path: Path, column: str, seed: int) -> dict[str, Any]:
    spec = json.dumps({"world": str(path), "column": column, "seed": seed})
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child-memory", spec]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired:
        return {"error": "timeout"}
    for line in reversed(done.stdout.splitlines()):
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT ") :])
    return {"error": f"exit {done.returncode}: {(done.stderr.strip().splitlines() or [''])[-1]}"}


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def measure_family(
    family: str, n_worlds: int, seeds: list[int], args: argparse.Namespace, tmp: Path
) -> dict[str, Any]:
    """Every run of one family, the best known lengths and the peak memory."""
    runs: list[Run] = []
    best: dict[str, float] = {}
    memory: dict[str, dict[str, Any]] = {}
    for w, world in enumerate(family_worlds(family, n_worlds)):
        path = tmp / f"{world.name}.toml"
        save_world(world, path)
        log(f"{family}: {world.name} ({len(world.obstacles)} obstacles)")
        for k, seed in enumerate(seeds):
            order = COLUMNS if k % 2 == 0 else COLUMNS[::-1]
            for column in order:  # cold: a freshly loaded World each time
                fresh = load_world(path)
                runs.append(timed(family, fresh, column, seed, "cold"))
        for column in COLUMNS:  # warm-up on the loaded world, untimed
            timed(family, world, column, seeds[0], "warm")
        for k, seed in enumerate(seeds):
            order = COLUMNS if k % 2 == 0 else COLUMNS[::-1]
            for column in order:
                runs.append(timed(family, world, column, seed, "warm"))
            runs.append(timed(family, world, "stop", seed, "warm"))
        for r in runs[-len(seeds) * (len(COLUMNS) + 1) :]:
            log(f"  {r.column} s{r.seed}: {r.status} valid={r.valid} {r.wall_s:.3f} s")
        lengths = [r.length for r in runs if r.world == world.name and r.ok and r.length]
        optimum: dict[str, Any] = {}
        if args.optimum_timeout > 0:
            optimum = run_child(
                "optimum", {"world": str(path)}, args.optimum_timeout, OPTIMUM_ADDRESS_LIMIT
            )
        if optimum.get("length"):
            best[world.name] = optimum["length"]
        elif lengths:
            best[world.name] = min(lengths)
        if w == 0 and not args.no_memory:
            for column in COLUMNS:
                memory[column] = memory_of(path, column, seeds[0])
                log(f"  memory {column}: {memory[column]}")
    return {"runs": runs, "best": best, "memory": memory}


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "-" if x is None else format(x, spec)


def ratios(runs: list[Run], a: str, b: str, mode: str) -> list[float]:
    """Per (world, seed): time of column ``a`` over column ``b`` in ``mode``."""
    times = {(r.world, r.seed, r.column): r.wall_s for r in runs if r.mode == mode}
    return [
        times[w, s, a] / times[w, s, b]
        for (w, s, c) in times
        if c == b and (w, s, a) in times and times[w, s, b] > 0
    ]


def family_rows(family: str, data: dict[str, Any]) -> list[str]:
    runs: list[Run] = data["runs"]
    warm = [r for r in runs if r.mode == "warm"]
    n = len([r for r in warm if r.column == "peer"])

    def solved(column: str) -> str:
        return f"{sum(r.ok for r in warm if r.column == column)}/{n}"

    def length(column: str) -> str:
        values = [
            r.length / data["best"][r.world]
            for r in warm
            if r.column == column and r.ok and r.length and r.world in data["best"]
        ]
        return _fmt(_median(values), ".3f")

    def memory(column: str) -> str:
        m = data["memory"].get(column)
        if not m or "error" in m:
            return "-" if not m else f"error: {m['error']}"
        return f"{m['hwm_kb'] / 1024:.0f} (+{(m['hwm_kb'] - m['rss_before_kb']) / 1024:.0f})"

    # The default against the pre-issue-17 default, where both solve (same world and seed).
    stop = {(r.world, r.seed): r.length for r in warm if r.column == "stop" and r.ok}
    both = [
        (r.length, stop[r.world, r.seed])
        for r in warm
        if r.column == "pgpp" and r.ok and (r.world, r.seed) in stop
    ]
    vs_stop = _fmt(_median([a / b for a, b in both]), ".4f") if both else "-"
    peer_solved = {(r.world, r.seed) for r in warm if r.column in ("peer", "rrt") and r.ok}
    pgpp_solved = {(r.world, r.seed) for r in warm if r.column == "pgpp" and r.ok}
    missed = len(peer_solved - pgpp_solved)
    cells = [
        family, str(n), solved("pgpp"), solved("peer"), solved("rrt"),
        _fmt(_median(ratios(runs, "pgpp", "rrt", "warm")), ".2f"),
        _fmt(_median(ratios(runs, "pgpp", "rrt", "cold")), ".2f"),
        _fmt(_median(ratios(runs, "rrt", "peer", "warm")), ".2f"),
        _fmt(_median(ratios(runs, "rrt", "peer", "cold")), ".2f"),
        length("pgpp"), length("peer"), length("rrt"), vs_stop, str(missed),
        memory("pgpp"), memory("peer"), memory("rrt"),
    ]  # fmt: skip
    return ["| " + " | ".join(cells) + " |"]


HEAD = (
    "| family | runs | PGPP ok | peer ok | rrt ok | PGPP/rrt warm | PGPP/rrt cold "
    "| rrt/peer warm | rrt/peer cold | PGPP len/best | peer len/best | rrt len/best "
    "| PGPP len / pre-issue default len | RRT-solved PGPP missed | peak MB PGPP | peak MB peer "
    "| peak MB rrt |"
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--family", action="append", help=f"one of {', '.join(FAMILIES)}")
    ap.add_argument("--worlds", type=int, default=5, help="fresh worlds per family")
    ap.add_argument("--seeds", type=int, default=3, help="plan seeds 1..N")
    ap.add_argument("--out", type=Path, help="write the Markdown here (and FILE.json)")
    ap.add_argument("--quick", action="store_true", help="1 world, 1 seed, no children")
    ap.add_argument("--optimum-timeout", type=float, default=60.0,
                    help="s for the exact optimum's child (0: skip it)")  # fmt: skip
    ap.add_argument("--no-memory", action="store_true", help="skip the memory children")
    ap.add_argument("--child-memory", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child_memory:
        print("RESULT " + json.dumps(child_memory(json.loads(args.child_memory))), flush=True)
        return
    if args.quick:
        args.worlds, args.seeds, args.no_memory, args.optimum_timeout = 1, 1, True, 0.0
    families = args.family or list(FAMILIES)
    for f in families:
        if f not in FAMILIES:
            ap.error(f"--family: unknown {f!r}; known: {', '.join(FAMILIES)}")
    started = time.perf_counter()
    circles = load_world(ROOT / "worlds" / "paper" / "circles-1.toml")
    for column in (*COLUMNS, "stop"):  # compile and import outside every timed call
        timed("warm-up", circles, column, 1, "warm")
    seeds = list(range(1, args.seeds + 1))
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for family in families:
            results[family] = measure_family(family, args.worlds, seeds, args, Path(tmp))
    versions = [f"Python {platform.python_version()}", f"numpy {np.__version__}"]
    lines = [
        f"- Command: `{shlex.join(['python', *sys.argv])}`",
        f"- pgpp_geo {pgpp_geo.__version__}; {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M}"
        f" UTC; {time.perf_counter() - started:.0f} s; {os.cpu_count()} cores; "
        f"load average {os.getloadavg()[0]:.2f} at the end; {', '.join(versions)}",
        f"- {args.worlds} fresh worlds per family (paper: its 5 maps), plan seeds "
        f"{seeds[0]}-{seeds[-1]}; medians of per-(world, seed) ratios",
        "",
        HEAD,
        "|" + "---|" * (HEAD.count("|") - 1),
    ]
    for family in families:
        lines += family_rows(family, results[family])
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        record = {f: {"runs": [asdict(r) for r in d["runs"]], "best": d["best"],
                      "memory": d["memory"]} for f, d in results.items()}  # fmt: skip
        for target, body in ((args.out, text), (args.out.with_suffix(".json"), json.dumps(record))):
            tmp_path = target.with_name(f".{target.name}.tmp")
            tmp_path.write_text(body, encoding="utf-8")
            os.replace(tmp_path, target)


if __name__ == "__main__":
    main()
