"""Start-up cost of the ``pgpp`` command, as ratios to importing its three libraries.

Each round runs, one after another, ``python -c "import numpy, shapely, fcl"`` (the
baseline: what any command that touches a world must load) and three ``pgpp`` commands:
``--version``, ``--help`` and ``plan worlds/paper/circles-1.toml`` (default planner, the
summary printed, no files written). Every run is a fresh process timed wall to wall. The
rounds interleave the commands, so a shared machine's load shifts them all alike; the
figure is each command's median over the rounds divided by the baseline's median.

One untimed round goes first: it builds the PGPP kernels on a machine that has none yet
(a first plan compiles them, about 30 s) and warms the file cache. The commands run without
PYTHONDONTWRITEBYTECODE, so that round also byte-compiles pgpp_geo, as pip does an installed
package (and as the baseline's libraries are): compiling pgpp's modules anew in every run
adds about 0.1 s, which no install pays.

``--check`` exits 1 when ``--version`` takes more than 1.5 times the baseline or ``plan``
more than 3 times (``--help`` is printed, not bounded).

Usage: python benchmarks/bench_startup.py [--rounds 10] [--check]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PGPP = str(Path(sys.executable).with_name("pgpp"))  # the console script of this venv
BASELINE = "import numpy, shapely, fcl"

# name -> command line; the baseline first.
COMMANDS = {
    "baseline": [sys.executable, "-c", BASELINE],
    "--version": [PGPP, "--version"],
    "--help": [PGPP, "--help"],
    "plan": [PGPP, "plan", "worlds/paper/circles-1.toml"],
}
# Largest ratio to the baseline --check accepts.
BOUNDS = {"--version": 1.5, "plan": 3.0}
# pgpp_geo byte-compiled, as installed (module notes).
ENVIRONMENT = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall_time(command: list[str]) -> float:
    """Seconds one run of ``command`` takes, from the repository's root; a failed run is an
    error (a ratio of a crash would mean nothing)."""
    start = time.perf_counter()
    subprocess.run(command, cwd=ROOT, env=ENVIRONMENT, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def measure(rounds: int) -> dict[str, list[float]]:
    """Wall times of every command over ``rounds`` interleaved rounds (after one untimed)."""
    for command in COMMANDS.values():
        wall_time(command)
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(rounds):
        for name, command in COMMANDS.items():
            times[name].append(wall_time(command))
    return times


def main(argv: list[str] | None = None) -> int:
    """Print each command's median wall time and its ratio to the baseline's; with
    ``--check``, return 1 when a ratio exceeds its bound."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=10, help="timed rounds (default 10)")
    parser.add_argument("--check", action="store_true", help="exit 1 when a bound is exceeded")
    args = parser.parse_args(argv)
    times = measure(max(args.rounds, 1))
    base = statistics.median(times["baseline"])
    failed = []
    print(f"{'command':<12} {'median s':>9} {'ratio':>6}  bound")
    for name, values in times.items():
        median = statistics.median(values)
        ratio = median / base
        bound = BOUNDS.get(name)
        if bound is not None and ratio > bound:
            failed.append(name)
        shown = "" if bound is None else f"{bound:.1f}" + (" EXCEEDED" if name in failed else "")
        print(f"{name:<12} {median:>9.3f} {ratio:>6.2f}  {shown}")
    print(f"({len(times['baseline'])} interleaved rounds; baseline: python -c {BASELINE!r})")
    return 1 if args.check and failed else 0


if __name__ == "__main__":
    sys.exit(main())
