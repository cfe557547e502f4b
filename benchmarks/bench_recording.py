"""Cost of recording in PGPP, as ratios measured in one process.

Three builds plan the same worlds and seeds, interleaved round by round:

- ``stripped``: the planner module recompiled with every ``if self.recorder:`` /
  ``if recorder:`` block removed (a build without any recorder calls; the baseline);
- ``off``: the real planner with no recorder (the default);
- ``file``: the real planner recording every iteration to a .rrd file.

Wall-clock ratios on a shared machine are noisy (a few per cent between rounds), so
``--instructions`` also counts instructions under valgrind's callgrind, which repeat
exactly: each build runs in processes of its own that plan the same worlds once and three
times; half the difference is the cost of one warm pass, free of start-up and of the
interpreter's first-call specialisation. Those processes fix the hash seed and switch the
cyclic garbage collector off, whose timing would otherwise move the counts by about 1 %.

Usage: python benchmarks/bench_recording.py [--rounds 7] [--seeds 5] [--instructions]
"""

from __future__ import annotations

import argparse
import ast
import gc
import inspect
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import planner as planner_module
from pgpp_geo.recording.rerun_recorder import RerunRecorder

WORLDS = ("circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination")


class _DropRecorderBlocks(ast.NodeTransformer):
    """Remove ``if <...recorder...>:`` statements that have no else branch."""

    def visit_If(self, node: ast.If) -> ast.AST | None:
        self.generic_visit(node)
        test = ast.unparse(node.test)
        if "recorder" in test and not node.orelse:
            return None
        return node

    def visit_FunctionDef(self, node: ast.FunctionDef) -> ast.AST:
        self.generic_visit(node)
        if not node.body:
            node.body = [ast.Pass()]
        return node


def stripped_planner() -> types.ModuleType:
    """The planner module compiled without its recorder blocks."""
    tree = _DropRecorderBlocks().visit(ast.parse(inspect.getsource(planner_module)))
    ast.fix_missing_locations(tree)
    module = types.ModuleType("pgpp_geo.pgpp._planner_stripped")
    exec(compile(tree, "<planner without recorder calls>", "exec"), module.__dict__)
    return module


def runner(seeds: int):
    """A function ``run(build) -> seconds`` that plans every world over ``seeds`` seeds."""
    worlds = [load_world(f"worlds/paper/{name}.toml") for name in WORLDS]
    stripped = stripped_planner()
    tmp = Path(tempfile.mkdtemp())

    def run(build: str) -> float:
        t0 = time.perf_counter()
        for w_index, world in enumerate(worlds):
            for seed in range(seeds):
                if build == "stripped":
                    stripped.plan_pgpp(world, seed=seed)
                elif build == "off":
                    planner_module.plan_pgpp(world, seed=seed)
                elif build == "file":
                    rec = RerunRecorder(tmp / f"{w_index}-{seed}.rrd")
                    planner_module.plan_pgpp(world, seed=seed, recorder=rec)
        return time.perf_counter() - t0

    return run


def instructions(build: str, seeds: int) -> float:
    """Instructions of one warm pass of ``build``: (count of 3 passes - count of 1) / 2."""

    def count(passes: int) -> int:
        cmd = [
            "valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
            __file__, "--once", build, "--passes", str(passes), "--seeds", str(seeds),
        ]  # fmt: skip
        env = {**os.environ, "PYTHONHASHSEED": "0"}
        err = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env).stderr
        return int(re.search(r"Collected : (\d+)", err).group(1))

    return (count(3) - count(1)) / 2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--instructions", action="store_true", help="also count under callgrind")
    ap.add_argument("--once", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--passes", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.once is not None:
        run = runner(args.seeds)
        gc.disable()
        for _ in range(args.passes):
            run(args.once)
        return
    if args.instructions:
        counts = {b: instructions(b, args.seeds) for b in ("stripped", "off", "file")}
        print(f"callgrind instructions of one warm pass ({args.seeds} seeds x 5 worlds):")
        for build, own in counts.items():
            print(f"  {build:9s} {own:17,.0f}   ratio to stripped {own / counts['stripped']:8.5f}")
    run = runner(args.seeds)
    run("off")  # warm caches and imports
    times: dict[str, list[float]] = {"stripped": [], "off": [], "file": []}
    for _ in range(args.rounds):
        for build in times:
            times[build].append(run(build))
    base = statistics.median(times["stripped"])
    plans = len(WORLDS) * args.seeds
    print(f"{plans} plans per round, {args.rounds} rounds, median seconds per round:")
    for build, values in times.items():
        med = statistics.median(values)
        print(f"  {build:9s} {med:8.3f} s   ratio to stripped {med / base:6.3f}")
    off_ratios = [o / s for o, s in zip(times["off"], times["stripped"], strict=True)]
    print(f"  off/stripped per round: {', '.join(f'{r:.3f}' for r in off_ratios)}")


if __name__ == "__main__":
    main()
