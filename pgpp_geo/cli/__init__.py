"""The ``pgpp`` command: one sub-module per sub-command, each with ``register(subparsers)``."""

from __future__ import annotations

import argparse
import importlib
import sys

from pgpp_geo._version import __version__
from pgpp_geo.errors import PGPPError

__all__ = ["main"]

# Sub-command modules, in the order `pgpp --help` lists them.
COMMANDS = ("world", "validate", "plan", "bench", "sweep", "report")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (every sub-command registered)."""
    parser = argparse.ArgumentParser(
        prog="pgpp", description="Plant-growth path planning over exact 2-D geometry."
    )
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {__version__}", help="print the version"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"pgpp_geo.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 1 a negative verdict, 2 bad input)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except PGPPError as exc:
        print(f"pgpp: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"pgpp: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
