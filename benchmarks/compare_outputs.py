"""Whether a change altered any plan: every planner's outputs on the shipped worlds, compared.

Run from the repository root, once on the tree before the change and once after (a git
worktree of the old commit, with ``PYTHONPATH`` set to it, serves for "before")::

    .venv/bin/python benchmarks/compare_outputs.py capture /tmp/before
    .venv/bin/python benchmarks/compare_outputs.py capture /tmp/after
    .venv/bin/python benchmarks/compare_outputs.py compare /tmp/before /tmp/after

``capture`` runs ``pgpp plan`` (in this process) for every built-in planner on the paper
maps and worlds/more, seeds 0-4, writing ``OUT/<world>/<planner>/<seed>/`` (path.json,
result.json, ...). OMPL's planners stop at a wall-clock budget; BIT* is given an iteration
budget instead (300), so that its result is a function of its seed. RRTConnect on a world
with no path still ends at its time limit: its iteration count is the machine's speed.

``compare`` prints each run whose path.json differs byte for byte, or whose result.json
differs once every time (``*_s``) and the package version are left out, then a count.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
WORLDS = sorted((ROOT / "worlds" / "paper").glob("*.toml")) + sorted(
    (ROOT / "worlds" / "more").glob("*.toml")
)
SEEDS = range(5)
# BIT* runs until its time budget: an iteration budget makes its result the seed's.
EXTRA = {"ompl-bitstar": ["--max-iterations", "300", "--param", "time_limit=60"]}


def capture(out: Path) -> None:
    """Plan every built-in planner on every world and seed into ``out``."""
    from pgpp_geo.cli import main
    from pgpp_geo.planning.registry import PLANNERS

    for world in WORLDS:
        for planner in PLANNERS:
            for seed in SEEDS:
                folder = out / world.stem / planner / str(seed)
                argv = ["plan", str(world), "--planner", planner, "--seed", str(seed)]
                argv += ["--out", str(folder), *EXTRA.get(planner, [])]
                with contextlib.redirect_stdout(io.StringIO()):
                    with contextlib.redirect_stderr(io.StringIO()):
                        code = main(argv)
                print(world.stem, planner, seed, "exit", code, flush=True)


def _without_times(value: Any) -> Any:
    if isinstance(value, dict):
        return {
            k: _without_times(v)
            for k, v in value.items()
            if not (k.endswith("_s") or k == "version")
        }
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


def compare(before: Path, after: Path) -> int:
    """Print the runs that differ between two captures; the number of them."""
    runs = sorted(p.parent for p in before.rglob("result.json"))
    differ = 0
    for run in runs:
        rel = run.relative_to(before)
        other = after / rel
        if not (other / "result.json").exists():
            print("missing", rel)
            differ += 1
            continue
        paths = [(d / "path.json").read_bytes() if (d / "path.json").exists() else b""
                 for d in (run, other)]  # fmt: skip
        results = [_without_times(json.loads((d / "result.json").read_text()))
                   for d in (run, other)]  # fmt: skip
        if paths[0] != paths[1] or results[0] != results[1]:
            keys = sorted(k for k in results[0].keys() | results[1].keys()
                          if results[0].get(k) != results[1].get(k))  # fmt: skip
            print("differs", rel, "path" if paths[0] != paths[1] else "", keys)
            differ += 1
    print(f"{len(runs)} runs: {len(runs) - differ} identical, {differ} differ")
    return differ


def main() -> int:
    """The command line (see the module's docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("capture").add_argument("out", type=Path)
    both = sub.add_parser("compare")
    both.add_argument("before", type=Path)
    both.add_argument("after", type=Path)
    args = parser.parse_args()
    if args.command == "capture":
        capture(args.out)
        return 0
    return 1 if compare(args.before, args.after) else 0


if __name__ == "__main__":
    sys.exit(main())
