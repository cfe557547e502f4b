"""The ``pgpp`` command: one sub-module per sub-command, each with ``register(subparsers)``.

Only a few standard modules load before :func:`main` takes over SIGINT and SIGTERM; the rest
(argparse, numpy, numba...) loads inside it with the signals held, so a Ctrl-C at any point
of pgpp's own start ends with one line, not a traceback.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import TYPE_CHECKING

from pgpp_geo.signals import signals_held

if TYPE_CHECKING:
    import argparse

__all__ = ["EXIT_INTERRUPTED", "Interrupted", "main", "run"]

# Sub-command modules, in the order `pgpp --help` lists them.
COMMANDS = ("world", "validate", "plan", "bench", "sweep", "report")

# Exit code of a run stopped by Ctrl-C or SIGTERM (the shell's 128 + SIGINT).
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (every sub-command registered)."""
    import argparse
    import importlib

    from pgpp_geo._version import __version__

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


class Interrupted(KeyboardInterrupt):
    """SIGTERM, raised where the program is (as Ctrl-C raises KeyboardInterrupt)."""


def _terminate(signum: int, frame: object) -> None:
    raise Interrupted


def _preload(args: argparse.Namespace) -> None:
    """Load now, with the signals held, what the command would otherwise load mid-run and
    where a Ctrl-C is lost: numba's compiled kernels (llvmlite's callbacks print and swallow
    it) and matplotlib (its import turns it into a warning); the run then went on, exit 0."""
    if args.command not in ("plan", "bench", "sweep"):
        return
    if args.command != "plan" or getattr(args, "out", None) is not None:
        try:
            import matplotlib.backends.backend_agg  # noqa: F401 (loaded, not used here)
        except ImportError:
            pass  # the plot says it is missing, later and apart from the plan's status
    if args.command != "plan" or getattr(args, "planner", "pgpp") == "pgpp":
        from pgpp_geo.pgpp.planner import load_kernels

        load_kernels()


def _say_interrupted(exc: KeyboardInterrupt) -> int:
    what = "terminated (SIGTERM)" if isinstance(exc, Interrupted) else "interrupted"
    note = getattr(exc, "note", "")
    print(f"pgpp: {what}{'; ' + note if note else ''}", file=sys.stderr)
    return EXIT_INTERRUPTED


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 1 a negative verdict, 2 bad input, 130
    stopped by Ctrl-C or SIGTERM, with one line on stderr and no traceback)."""
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if in_main_thread else None
    # rerun's Rust side warns when an interrupted run drops its recording's unsent buffer
    # ("Dropping data in MemorySink"): a second line after the one-line message. Its errors
    # still show, and a RUST_LOG the user set is kept.
    os.environ.setdefault("RUST_LOG", "error")
    try:
        # Building the parser imports every sub-command (numpy, numba...): about a second.
        # argparse's exits (--help, a bad flag) pass through as SystemExit.
        # Held: an import cut short is worse than a second's wait (numpy turns a Ctrl-C
        # during its own import into an ImportError, after printing a traceback).
        with signals_held():
            from pgpp_geo.errors import PGPPError
            from pgpp_geo.text import printable

            args = build_parser().parse_args(argv)
            _preload(args)
        try:
            return int(args.func(args))
        except PGPPError as exc:
            print(f"pgpp: error: {printable(str(exc))}", file=sys.stderr)
            return 2
        except OSError as exc:
            where = printable(str(exc.filename)) if exc.filename else ""
            print(f"pgpp: error: {where}: {exc.strerror or exc}", file=sys.stderr)
            return 2
    except KeyboardInterrupt as exc:
        return _say_interrupted(exc)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def run() -> None:
    """The ``pgpp`` console script and ``python -m pgpp_geo``: :func:`main`, then exit.

    Once :func:`main` has returned, the run is over and its files are whole, so SIGINT and
    SIGTERM are ignored from then on: interpreter shutdown (numba's and dask's threads) can
    take a while, and Python resets its own handlers to the default there, so a signal then
    killed the process without the one-line message. An interrupted run leaves at once
    (``os._exit`` after the flush): an interrupt in a C callback can leave Python set to kill
    itself with SIGINT at shutdown (exit -2 after the one line, measured).
    """
    in_main_thread = threading.current_thread() is threading.main_thread()
    if in_main_thread:
        # Kept across main(): its finally restores this one rather than the default.
        signal.signal(signal.SIGTERM, _terminate)
    try:
        code = main()
    except KeyboardInterrupt:
        print("pgpp: interrupted after the run had ended; its results are whole", file=sys.stderr)
        code = EXIT_INTERRUPTED
    finally:
        if in_main_thread:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if code == EXIT_INTERRUPTED:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
