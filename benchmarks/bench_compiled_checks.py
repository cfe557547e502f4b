"""The package's ``ompl-rrtconnect`` with the compiled bucket checks against the plain-Python ones.

:class:`pgpp_geo.geometry.bucket_grid.BucketChecks` runs the kernels of
:mod:`pgpp_geo.geometry.bucket_kernel`
(prebuilt module, no numba at run time) when their module is loaded, else its plain-Python
closures (what every version before it ran). Both in one process, interleaved (alternating
which goes first), so the ratios hold on a shared, noisy machine; "plain" is the compiled
checks switched off (``bucket_kernel.compiled_checks`` patched to return None), which builds
the closures of the package before them, unchanged.

For every family of ``families.py`` (``--worlds`` worlds each; the paper's five maps) and
seeds:

- **warm**: a repeated plan on a loaded World (one per mode, after one untimed plan on it:
  the checks are cached on the World);
- **cold**: the first plan on a World freshly loaded from its saved file (the bucket grid,
  and the compiled checks' packed buffer, built inside the timed call).

Times are wall ms around the whole call (``get_planner("ompl-rrtconnect")(world, seed=s)``:
exact validation included), median per family; ratios are compiled / plain per (world,
seed), median per family; "same" counts runs with the same path and motion-check count.
``--calls``: ns per query (point, and short segments like RRTConnect's motions) through
``point_free`` / ``segment_free``, best of 5, on each family's first world. ``--startup``:
a fresh child's time to load the prebuilt module, and whether it imported numba.

Run with an older checkout on ``PYTHONPATH`` (no :mod:`pgpp_geo.geometry.bucket_kernel`), it times
the plain column alone.

Usage::

    python benchmarks/bench_compiled_checks.py --worlds 3 --seeds 1 2 3
    python benchmarks/bench_compiled_checks.py --family cluttered --calls --startup
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from families import FAMILIES, family_worlds

from pgpp_geo import World, get_planner, load_world, save_world
from pgpp_geo.geometry.bucket_grid import BucketChecks
from pgpp_geo.pgpp.planner import load_kernels

try:
    from pgpp_geo.geometry import bucket_kernel
except ImportError:  # a checkout before the compiled checks
    bucket_kernel = None  # type: ignore[assignment]

ORIGINAL = bucket_kernel.compiled_checks if bucket_kernel else None
MODES = ("plain", "compiled") if bucket_kernel else ("plain",)


def use(mode: str) -> None:
    """Checks made from now on are plain Python or compiled."""
    if bucket_kernel is not None:
        bucket_kernel.compiled_checks = ORIGINAL if mode == "compiled" else lambda: None  # type: ignore[assignment]


def one(world: World, mode: str, seed: int) -> dict[str, Any]:
    use(mode)
    t0 = time.perf_counter()
    r = get_planner("ompl-rrtconnect")(world, seed=seed)
    wall = time.perf_counter() - t0
    return {"wall": wall, "ok": r.status.value == "solved", "path": r.path,
            "checks": r.extra.get("motion_checks")}  # fmt: skip


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def table(families: list[str], n_worlds: int, seeds: list[int]) -> list[str]:
    lines = [
        "| family | runs | ok | plain warm ms | compiled warm ms | compiled/plain warm "
        "| plain cold ms | compiled cold ms | compiled/plain cold | same path |",
        "|" + "---|" * 10,
    ]
    with tempfile.TemporaryDirectory(prefix="bench-compiled-") as tmp:
        for family in families:
            runs: dict[tuple[str, str], dict[tuple[str, int], dict[str, Any]]] = {}
            for world in family_worlds(family, n_worlds):
                path = Path(tmp) / f"{family}-{world.name}.toml"
                save_world(world, path)
                for k, seed in enumerate(seeds):
                    for mode in MODES if k % 2 == 0 else MODES[::-1]:
                        r = one(load_world(path), mode, seed)
                        runs.setdefault(("cold", mode), {})[world.name, seed] = r
                loaded = {mode: load_world(path) for mode in MODES}
                for mode in MODES:
                    one(loaded[mode], mode, seeds[0])  # warm-up, untimed
                for k, seed in enumerate(seeds):
                    for mode in MODES if k % 2 == 0 else MODES[::-1]:
                        r = one(loaded[mode], mode, seed)
                        runs.setdefault(("warm", mode), {})[world.name, seed] = r
            lines.append(_row(family, runs))
            log(lines[-1])
    use("compiled")
    return lines


def _row(family: str, runs: dict) -> str:
    def ms(mode: str, column: str) -> str:
        if (mode, column) not in runs:
            return "-"
        return f"{np.median([r['wall'] for r in runs[mode, column].values()]) * 1e3:.1f}"

    def ratio(mode: str) -> str:
        if (mode, "compiled") not in runs:
            return "-"
        base, mine = runs[mode, "plain"], runs[mode, "compiled"]
        return f"{np.median([mine[k]['wall'] / base[k]['wall'] for k in base]):.2f}"

    base = runs["warm", "plain"]
    ok = f"{sum(r['ok'] for r in base.values())}/{len(base)}"
    same = "-"
    if ("warm", "compiled") in runs:
        pairs = [(runs[m, "plain"][k], runs[m, "compiled"][k]) for m in ("warm", "cold")
                 for k in base]  # fmt: skip
        n = sum(
            a["checks"] == b["checks"]
            and (a["path"] is None) == (b["path"] is None)
            and (a["path"] is None or np.array_equal(a["path"], b["path"]))
            for a, b in pairs
        )
        same = f"{n}/{len(pairs)}"
    cells = [
        family,
        str(len(base)),
        ok,
        ms("warm", "plain"),
        ms("warm", "compiled"),
        ratio("warm"),
        ms("cold", "plain"),
        ms("cold", "compiled"),
        ratio("cold"),
        same,
    ]
    return "| " + " | ".join(cells) + " |"


def calls(families: list[str], n: int = 20000) -> list[str]:
    """ns per query, plain and compiled, on each family's first world."""
    lines = ["| family | obstacles | query | plain ns | compiled ns | compiled/plain |",
             "|" + "---|" * 6]  # fmt: skip
    for family in families:
        world = family_worlds(family, 1)[0]
        checks = {}
        for mode in MODES:
            use(mode)
            checks[mode] = BucketChecks(world)
        use("compiled")
        rng = np.random.default_rng(5)
        x0, y0, x1, y1 = world.bounds
        lo, hi = np.array([x0, y0]), np.array([x1, y1])
        a = rng.uniform(lo, hi, (n, 2))
        b = np.clip(a + rng.normal(size=(n, 2)) * 0.02 * (hi - lo).max(), lo, hi)
        points = a.tolist()
        segments = list(zip(a.tolist(), b.tolist(), strict=True))
        best: dict[tuple[str, str], float] = {}
        for _ in range(5):
            for mode in MODES:
                pf, sf = checks[mode].point_free, checks[mode].segment_free
                t0 = time.perf_counter()
                for p in points:
                    pf(p)
                t1 = time.perf_counter()
                for p, q in segments:
                    sf(p, q)
                t2 = time.perf_counter()
                for query, t in (("point", t1 - t0), ("segment", t2 - t1)):
                    best[mode, query] = min(best.get((mode, query), 1e9), t / n * 1e9)
        for query in ("point", "segment"):
            plain = best["plain", query]
            comp = best.get(("compiled", query))
            cells = [
                family,
                str(len(world.obstacles)),
                query,
                f"{plain:.0f}",
                f"{comp:.0f}" if comp else "-",
                f"{comp / plain:.2f}" if comp else "-",
            ]
            lines.append("| " + " | ".join(cells) + " |")
            log(lines[-1])
    return lines


STARTUP = """
import sys, time
t0 = time.perf_counter()
from pgpp_geo.geometry import bucket_kernel
t1 = time.perf_counter()
found = bucket_kernel.compiled_checks()
t2 = time.perf_counter()
print(f"import {(t1 - t0) * 1e3:.1f} ms, load {(t2 - t1) * 1e3:.1f} ms, "
      f"found {found is not None}, numba imported {'numba' in sys.modules}")
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worlds", type=int, default=3)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--family", action="append", help=f"one of {', '.join(FAMILIES)}")
    ap.add_argument("--calls", action="store_true", help="ns per query instead of plans")
    ap.add_argument("--startup", action="store_true", help="a fresh child's module load")
    args = ap.parse_args()
    if bucket_kernel is not None:
        load_kernels()  # the prebuilt module (built first on a new machine)
        if ORIGINAL() is None:
            sys.exit("the compiled checks' module could not be built or loaded")
    families = args.family or list(FAMILIES)
    if args.startup:
        for _ in range(3):
            done = subprocess.run([sys.executable, "-c", STARTUP], capture_output=True,
                                  text=True, check=True)  # fmt: skip
            print(done.stdout.strip())
    if args.calls:
        print("\n".join(calls(families)))
    elif not args.startup:
        print("\n".join(table(families, args.worlds, args.seeds)))


if __name__ == "__main__":
    main()
