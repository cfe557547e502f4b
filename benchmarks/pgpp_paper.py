"""PGPP on the five paper worlds over seeds: median and range of iterations, length, time.

Usage: python benchmarks/pgpp_paper.py [--seeds 20] [--preset NAME] [--param name=value ...]
"""

from __future__ import annotations

import argparse

import numpy as np

from pgpp_geo.cli.plan import parse_params
from pgpp_geo.experiments.bench import PAPER
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import PGPPParams, plan_pgpp
from pgpp_geo.pgpp.params import PRESETS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--param", action="append", default=[])
    ap.add_argument("--preset", default="default", choices=sorted(PRESETS))
    args = ap.parse_args()
    params = PGPPParams.from_strings(parse_params(args.param), PGPPParams.preset(args.preset))
    print(f"preset {args.preset}, params: {args.param or 'none'}; seeds 0..{args.seeds - 1}")
    print("| map | solved+valid | iterations | length | time (s) | paper it / t / length |")
    print("|---|---|---|---|---|---|")
    for name, rows in PAPER.items():
        p_it, p_t, p_len = rows["pgpp"].iterations, rows["pgpp"].time_s, rows["pgpp"].length
        world = load_world(f"worlds/paper/{name}.toml")
        runs = [plan_pgpp(world, seed=s, params=params) for s in range(args.seeds)]
        ok = sum(r.solved and r.valid for r in runs)
        lengths = np.array([r.length for r in runs if r.solved])
        its = np.array([r.iterations for r in runs])
        times = np.array([r.time_s for r in runs])

        def cell(a: np.ndarray, f: str) -> str:
            if not len(a):
                return "-"
            return f"{np.median(a):{f}} [{a.min():{f}}, {a.max():{f}}]"

        ratio = np.median(lengths) / p_len if len(lengths) else float("nan")
        print(
            f"| {name} | {ok}/{len(runs)} | {cell(its, '.0f')} | {cell(lengths, '.1f')} "
            f"(x{ratio:.3f} paper) | {cell(times, '.3f')} | {p_it} / {p_t} / {p_len} |"
        )


if __name__ == "__main__":
    main()
