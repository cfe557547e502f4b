"""``pgpp bench``: the paper's comparison (Tables 2-8) on its five maps, in one command."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pgpp_geo.cli.args import (
    MAX_REPEATS,
    MAX_SEEDS,
    add_names,
    add_out,
    add_preset,
    add_repeated,
    names,
    parse_options,
)
from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.bench import (
    DEFAULT_PLANNERS,
    PEER_PLANNERS,
    paper_world_files,
    run_benchmark,
)
from pgpp_geo.limits import at_least
from pgpp_geo.planning.registry import SPECS, planner_spec

__all__ = ["add_arguments"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``bench``."""
    p.description = (
        "Plan every world with every planner and seed; write per-world tables (Tables "
        "2-6 layout) and figures, Table 7 (validity), Table 8 (time and time ratios), "
        "runs.csv and report.md. Deterministic planners (astar, astar8, optimal) plan "
        "once per world, timed as the median of --timing-repeats identical plans."
    )
    p.add_argument(
        "worlds",
        nargs="*",
        metavar="WORLD",
        help="world files (default: the five paper maps shipped in the package)",
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=20,
        metavar="N",
        help="seeds 0..N-1 for the stochastic planners (default 20)",
    )
    add_names(
        p, "--planners", DEFAULT_PLANNERS, metavar="NAME,...", what="comma-separated registry names"
    )
    p.add_argument(
        "--peers",
        action="store_true",
        help=f"add the OMPL planners ({', '.join(PEER_PLANNERS)}) when ompl is installed",
    )
    add_repeated(
        p,
        "--option",
        metavar="PLANNER.NAME=VALUE",
        help="planner option, repeatable (e.g. ompl-bitstar.time_limit=1.0)",
    )
    add_preset(p, "PGPP preset (default: default); --option pgpp.NAME=VALUE applies on top")
    p.add_argument(
        "--reference",
        default=None,
        metavar="NAME",
        help="planner the time ratios divide by (default: pgpp when it runs)",
    )
    add_out(p, default=Path("out/bench"), help="output directory (default out/bench)")
    p.add_argument(
        "--timing-repeats",
        type=int,
        default=5,
        metavar="N",
        help="plans per world of each deterministic planner; its time is their median (default 5)",
    )
    p.add_argument("--no-warmup", action="store_true", help="skip the discarded warm-up runs")
    p.add_argument(
        "--quiet", action="store_true", help="no progress bar; print only the output directory"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the benchmark, write its files, print the report; exit 0."""
    at_least("--seeds", args.seeds, 1, MAX_SEEDS)
    at_least("--timing-repeats", args.timing_repeats, 1, MAX_REPEATS)
    planners = names(args.planners)
    if args.peers:
        for name in PEER_PLANNERS:
            why = planner_spec(name).unavailable()
            if why:
                print(f"pgpp bench: --peers: {name}: {why}", file=sys.stderr)
            elif name not in planners:
                planners.append(name)
    worlds = args.worlds or paper_world_files()
    options = parse_options(args.option)
    if args.preset is not None:
        with_presets = [n for n in planners if planner_spec(n).presets]
        if not with_presets:
            having = [s.name for s in SPECS.values() if s.presets]
            raise ParameterError(
                f"--preset: only for planners with presets ({', '.join(having)}), none of "
                "which runs here"
            )
        for name in with_presets:
            params = planner_spec(name).params_type().preset(args.preset)
            options.setdefault(name, {})["params"] = params
    bench = run_benchmark(
        worlds,
        planners,
        range(args.seeds),
        out_dir=args.out,
        progress=not args.quiet and sys.stderr.isatty(),
        options=options,
        reference=args.reference,
        warmup=not args.no_warmup,
        timing_repeats=args.timing_repeats,
    )
    if not args.quiet:
        print(bench.to_markdown())
    print(f"wrote {len(bench.files)} files to {args.out}")
    return 0
