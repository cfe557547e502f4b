"""Issue 17, item 4: the package's ``ompl-rrtconnect`` against the reference wiring.

The reference is benchmarks/peer_wiring.py (RRTConnect + simplify wired the way a careful
Python user wires it: a pure-Python bucket-grid point checker, OMPL's discrete motion
checks, the final path checked exactly). Both run in this one process on fresh worlds of
issue 17's families (``families.py``), seeds 1-3 by default:

- **warm**: after a warm-up plan (seed 0) on each world; the package's ``PlanResult.time_s``
  against the reference's ``solve_seconds``, the best of ``--repeats`` runs of each (the same
  seed gives the same plan, so the best is the least disturbed one); the two alternate.
- **cold**: the first plan on a freshly loaded copy of the world (pickled and unpickled, so
  no cache survives), its set-up included: ``time_s`` against ``setup_seconds +
  solve_seconds``.

Each ratio is the median over the runs (worlds x seeds) of package / reference. A run is
*solved* when the path passed the exact check (:func:`pgpp_geo.validate_path`), for the
package also with status SOLVED. Neither time includes that final check.

Usage, from the repository root::

    .venv/bin/python benchmarks/bench_peer.py                  # every family: the table
    .venv/bin/python benchmarks/bench_peer.py --check          # exit 1 if a bound fails
    .venv/bin/python benchmarks/bench_peer.py --families small,cluttered --repeats 5
    .venv/bin/python benchmarks/bench_peer.py --quick          # smoke run, about 10 s

``--check`` fails (exit 1) when the package's warm median ratio exceeds :data:`MAX_RATIO` on
any family measured, or when the cluttered family is measured and the package solves less
than :data:`MIN_CLUTTERED_SOLVED` of its runs.
"""

from __future__ import annotations

import argparse
import pickle
import statistics
import sys
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from families import FAMILIES, family_worlds
from peer_wiring import plan_reference

from pgpp_geo import World, get_planner
from pgpp_geo.planning.result import PlanStatus

# --check's bounds: the package's warm median time at most this many times the reference's,
MAX_RATIO = 1.5
# ... and at least this share of the cluttered family's runs solved.
MIN_CLUTTERED_SOLVED = 0.9


@dataclass
class FamilyRow:
    """One family's measurements: per-run times (s) and solved flags, in run order."""

    family: str
    warm_project: list[float] = field(default_factory=list)
    warm_reference: list[float] = field(default_factory=list)
    cold_project: list[float] = field(default_factory=list)
    cold_reference: list[float] = field(default_factory=list)
    solved_project: list[bool] = field(default_factory=list)
    solved_reference: list[bool] = field(default_factory=list)

    @staticmethod
    def _median_ratio(a: list[float], b: list[float]) -> float:
        return statistics.median(x / y for x, y in zip(a, b, strict=True))

    @property
    def warm_ratio(self) -> float:
        return self._median_ratio(self.warm_project, self.warm_reference)

    @property
    def cold_ratio(self) -> float:
        return self._median_ratio(self.cold_project, self.cold_reference)


def fresh(world: World) -> World:
    """A copy of ``world`` with none of its caches (a World pickles its fields only)."""
    copy: World = pickle.loads(pickle.dumps(world))
    return copy


def measure(family: str, worlds: int, seeds: list[int], repeats: int) -> FamilyRow:
    """Warm and cold runs of both wirings on ``worlds`` fresh worlds of ``family``."""
    plan = get_planner("ompl-rrtconnect")
    row = FamilyRow(family)
    for w_index, world in enumerate(family_worlds(family, worlds)):
        # Cold first, on copies: the first plan of each on a world nobody has planned on.
        for s in seeds:
            project_first = (w_index + s) % 2 == 0
            for turn in (0, 1):
                if (turn == 0) == project_first:
                    row.cold_project.append(plan(fresh(world), seed=s).time_s)
                else:
                    _, solve_s, setup_s, _ = plan_reference(fresh(world), s)
                    row.cold_reference.append(setup_s + solve_s)
        plan(world, seed=0)  # the warm-up: the package's caches on this world
        plan_reference(world, 0)
        for s in seeds:
            best_project = best_reference = float("inf")
            for rep in range(repeats):
                for turn in (0, 1):
                    if (turn + rep + s) % 2 == 0:
                        result = plan(world, seed=s)
                        best_project = min(best_project, result.time_s)
                    else:
                        _, solve_s, _, valid = plan_reference(world, s)
                        best_reference = min(best_reference, solve_s)
            row.warm_project.append(best_project)
            row.warm_reference.append(best_reference)
            row.solved_project.append(result.status is PlanStatus.SOLVED and result.valid)
            row.solved_reference.append(valid)
    return row


def table(rows: list[FamilyRow]) -> str:
    """The Markdown table of ``rows``."""
    lines = [
        "| family | runs | package warm ms | reference warm ms | warm ratio | cold ratio "
        "| package solved | reference solved |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        n = len(r.warm_project)
        lines.append(
            f"| {r.family} | {n} | {statistics.median(r.warm_project) * 1e3:.1f} "
            f"| {statistics.median(r.warm_reference) * 1e3:.1f} | {r.warm_ratio:.2f} "
            f"| {r.cold_ratio:.2f} | {sum(r.solved_project)}/{n} "
            f"| {sum(r.solved_reference)}/{n} |"
        )
    return "\n".join(lines)


def failures(rows: list[FamilyRow]) -> list[str]:
    """What ``--check`` refuses in ``rows`` (empty when every bound holds)."""
    found = []
    for r in rows:
        if r.warm_ratio > MAX_RATIO:
            found.append(f"{r.family}: warm median ratio {r.warm_ratio:.2f} > {MAX_RATIO}")
        share = sum(r.solved_project) / len(r.solved_project)
        if r.family == "cluttered" and share < MIN_CLUTTERED_SOLVED:
            found.append(f"cluttered: the package solved {share:.0%} < {MIN_CLUTTERED_SOLVED:.0%}")
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--families", default=",".join(FAMILIES), help="comma-separated")
    parser.add_argument("--worlds", type=int, default=5, help="fresh worlds a family")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 1..N a world")
    parser.add_argument("--repeats", type=int, default=3, help="warm runs a seed (best kept)")
    parser.add_argument("--quick", action="store_true", help="smoke run: 2 worlds, 2 seeds")
    parser.add_argument("--check", action="store_true", help="exit 1 if a bound fails")
    args = parser.parse_args(argv)
    families = args.families.split(",")
    unknown = [f for f in families if f not in FAMILIES]
    if unknown:
        parser.error(f"unknown families {unknown}; known: {', '.join(FAMILIES)}")
    if args.quick:  # every family still (the paper family is always its five maps)
        args.worlds, args.seeds, args.repeats = 2, 2, 1
    plan_reference(World((0, 0, 10, 10), (1, 1), (9, 9)), 0)  # OMPL's first-call costs
    rows = []
    for family in families:
        rows.append(measure(family, args.worlds, list(range(1, args.seeds + 1)), args.repeats))
        print(table(rows[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    print(table(rows))
    if not args.check:
        return 0
    found = failures(rows)
    for line in found:
        print(f"check failed: {line}", file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
