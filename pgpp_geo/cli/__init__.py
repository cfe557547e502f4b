"""The ``pgpp`` command: one sub-module per sub-command, each with ``register(subparsers)``."""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading

from pgpp_geo._version import __version__
from pgpp_geo.errors import PGPPError
from pgpp_geo.text import printable

__all__ = ["EXIT_INTERRUPTED", "Interrupted", "main"]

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


# Exit code of a run stopped by Ctrl-C or SIGTERM (the shell's 128 + SIGINT).
EXIT_INTERRUPTED = 130


class Interrupted(KeyboardInterrupt):
    """SIGTERM, raised where the program is (as Ctrl-C raises KeyboardInterrupt)."""


def _terminate(signum: int, frame: object) -> None:
    raise Interrupted


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 1 a negative verdict, 2 bad input, 130
    stopped by Ctrl-C or SIGTERM, with one line on stderr and no traceback)."""
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if in_main_thread else None
    try:
        # Inside the try: building the parser imports every sub-command (numpy, numba...),
        # long enough for a Ctrl-C to land there.
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except PGPPError as exc:
        print(f"pgpp: error: {printable(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = printable(str(exc.filename)) if exc.filename else ""
        print(f"pgpp: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        what = "terminated (SIGTERM)" if isinstance(exc, Interrupted) else "interrupted"
        note = getattr(exc, "note", "")
        print(f"pgpp: {what}{'; ' + note if note else ''}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
