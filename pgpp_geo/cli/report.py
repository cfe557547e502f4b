"""``pgpp report RESULTS``: a sweep's (or a bench's) runs.csv as tables and figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pgpp_geo.cli.args import add_names, add_out, names
from pgpp_geo.experiments.report import (
    DEFAULT_GROUPS,
    duplicate_runs,
    load_runs,
    write_ompl_logs,
    write_parquet,
    write_report,
)

__all__ = ["add_arguments"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``report``."""
    p.description = (
        "Summarise runs.csv files (a sweep's folder or the file): success rate, length / "
        "exact optimum and time per group of --by columns (any runs.csv column, or any "
        "planner setting such as branch_probability). With world among the columns it "
        "also writes pgpp bench's tables (per world, Table 7, Table 8)."
    )
    p.add_argument("results", nargs="+", metavar="RESULTS", help="sweep folders or runs.csv files")
    add_names(p, "--by", DEFAULT_GROUPS, metavar="COLUMN,...", what="grouping columns")
    p.add_argument(
        "--reference",
        default=None,
        metavar="LABEL",
        help="the group Table 8's time ratios divide by (default: the first pgpp group)",
    )
    add_out(
        p,
        default=None,
        help="output folder (default: RESULTS/report for one sweep folder, else out/report)",
    )
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument(
        "--include-failures",
        action="store_true",
        help="time statistics over every run with a time (default: over the solved runs "
        "only, so that a planner that fails fast does not look fast)",
    )
    p.add_argument(
        "--ompl-log",
        type=Path,
        default=None,
        metavar="DIR",
        help="also write OMPL benchmark logs, one per world, into DIR: "
        "ompl_benchmark_statistics DIR/*.log -d benchmark.db loads them (Planner Arena)",
    )
    p.add_argument(
        "--parquet",
        type=Path,
        default=None,
        metavar="FILE",
        help="also write the runs table as Parquet (needs pyarrow)",
    )
    p.add_argument("--quiet", action="store_true", help="print only where the files went")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the report; print the grouped table; exit 0."""
    records = load_runs(args.results)
    twice = duplicate_runs(records)
    if twice:
        print(
            f"pgpp report: warning: {twice} rows repeat a run already in the rows (the same "
            "world, planner, configuration and seed); each counts as a run",
            file=sys.stderr,
        )
    by = names(args.by)
    out = args.out
    if out is None:
        first = Path(args.results[0])
        out = first / "report" if len(args.results) == 1 and first.is_dir() else Path("out/report")
    files = write_report(
        records,
        out,
        by,
        reference=args.reference,
        figures=not args.no_figures,
        include_failures=args.include_failures,
    )
    if not args.quiet:
        print(files["summary.md"].read_text(encoding="utf-8"), end="")
    print(f"wrote {len(files)} files to {out}")
    if args.ompl_log is not None:
        logs = write_ompl_logs(records, args.ompl_log)
        print(
            f"wrote {len(logs)} OMPL benchmark logs to {args.ompl_log} "
            f"(ompl_benchmark_statistics {args.ompl_log}/*.log -d benchmark.db)"
        )
    if args.parquet is not None:
        print(f"wrote {len(records)} runs to {write_parquet(records, args.parquet)}")
    return 0
