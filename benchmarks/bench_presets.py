"""PGPP presets on seeded random 130 x 90 worlds: success, length / exact optimum, time ratio.

Each world (``pgpp_geo.experiments.worldgen.random_world``: 4-12 circles and rotated rectangles, a
free
path proved) is planned by the preset and by OMPL's RRTConnect + simplify in the same
process, interleaved; the exact optimum (``pgpp_geo.baselines.optimum.shortest_path``) is the
length reference. Times are reported as the median ratio PGPP / RRTConnect (the machine is
shared and noisy).

Usage: python benchmarks/bench_presets.py [--preset extended] [--worlds 200]
"""

from __future__ import annotations

import argparse

import numpy as np

from pgpp_geo.baselines.optimum import shortest_path
from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.pgpp import PGPPParams, plan_pgpp
from pgpp_geo.pgpp.params import PRESETS
from pgpp_geo.planning.registry import get_planner


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--preset", default="extended", choices=sorted(PRESETS))
    ap.add_argument("--worlds", type=int, default=200)
    args = ap.parse_args()
    params = PGPPParams.preset(args.preset)
    rrtconnect = get_planner("ompl-rrtconnect")
    ratios, failures, time_ratios = [], [], []
    for k in range(args.worlds):
        world = random_world((0, 0, 130, 90), 4 + k % 9, seed=1000 + k)
        optimum = shortest_path(world)[1]
        if k == 0:  # warm-up: the kernel's compiled code and the first imports
            plan_pgpp(world, seed=0, params=params)
            rrtconnect(world, seed=0)
        result = plan_pgpp(world, seed=k, params=params)
        peer = rrtconnect(world, seed=k)
        time_ratios.append(result.time_s / peer.time_s)
        if result.solved and result.valid and np.isfinite(optimum):
            ratios.append(result.length / optimum)
        else:
            failures.append((k, result.status.value))
    r = np.array(ratios)
    last = 999 + args.worlds
    print(f"preset {args.preset}, {args.worlds} worlds (random_world seeds 1000-{last})")
    print(f"solved and valid: {len(r)}/{args.worlds}; failures: {failures}")
    print(
        f"length / exact optimum: median {np.median(r):.4f}, 90th percentile "
        f"{np.quantile(r, 0.9):.4f}, max {r.max():.4f}"
    )
    print(f"time / RRTConnect+simplify: median {np.median(time_ratios):.2f}")


if __name__ == "__main__":
    main()
