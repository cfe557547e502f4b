"""``pgpp report RESULTS``: a sweep's (or a bench's) runs.csv as tables and figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from pgpp_geo.cli.args import add_names, add_out, names
from pgpp_geo.report import DEFAULT_GROUPS, load_runs, write_report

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
    p.add_argument("--quiet", action="store_true", help="print only where the files went")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the report; print the grouped table; exit 0."""
    records = load_runs(args.results)
    by = names(args.by)
    out = args.out
    if out is None:
        first = Path(args.results[0])
        out = first / "report" if len(args.results) == 1 and first.is_dir() else Path("out/report")
    files = write_report(records, out, by, reference=args.reference, figures=not args.no_figures)
    if not args.quiet:
        print(files["summary.md"].read_text(encoding="utf-8"), end="")
    print(f"wrote {len(files)} files to {out}")
    return 0
