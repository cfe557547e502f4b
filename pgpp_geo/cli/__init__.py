"""The ``pgpp`` command: one sub-module per sub-command, each with ``add_arguments(parser)``.

Only a few standard modules load before :func:`main` takes over SIGINT and SIGTERM; the rest
(argparse, numpy...) loads inside it with the signals held, so a Ctrl-C at any point of
pgpp's own start ends with one line, not a traceback. A sub-command's module, and what it
imports, loads only when the command line names it: ``pgpp --version`` and ``pgpp --help``
load no numpy, and ``pgpp plan`` none of the other commands' libraries (dask, tqdm...).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import TYPE_CHECKING, Any

from pgpp_geo.signals import signals_held

if TYPE_CHECKING:
    import argparse
    from collections.abc import Sequence

__all__ = ["EXIT_INTERRUPTED", "Interrupted", "build_parser", "main", "run"]

# Sub-command -> its line in `pgpp --help`, in the order listed there; its module is
# pgpp_geo.cli.<name>.
COMMANDS = {
    "world": "check world files, show one, make random ones",
    "validate": "check a path against a world exactly (exit 0 valid, 1 invalid, 2 bad input)",
    "plan": "plan a path on a world file",
    "bench": "re-run the paper's comparison (Tables 2-8) and write tables and figures",
    "sweep": "plan a grid of worlds, planners, presets, parameters and seeds on Dask",
    "report": "tables and figures of a sweep's results, grouped by any column",
}

# Exit code of a run stopped by Ctrl-C or SIGTERM (the shell's 128 + SIGINT).
EXIT_INTERRUPTED = 130


def build_parser(*, lazy: bool = False) -> argparse.ArgumentParser:
    """The argument parser of ``pgpp``.

    Parameters
    ----------
    lazy : bool
        Give a sub-command its arguments, importing its module, only when a command line
        being parsed names it (how :func:`main` parses); by default every sub-command gets
        them at once, for a parser to be read.
    """
    import argparse
    import importlib

    from pgpp_geo._version import __version__

    class Commands(argparse._SubParsersAction):
        """The sub-commands, each given its arguments the first time it is needed."""

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            super().__init__(*args, **kwargs)
            self.complete: set[str] = set()

        def add_arguments(self, name: str) -> None:
            if name in COMMANDS and name not in self.complete:
                importlib.import_module(f"pgpp_geo.cli.{name}").add_arguments(self.choices[name])
                self.complete.add(name)

        def __call__(
            self,
            parser: argparse.ArgumentParser,
            namespace: argparse.Namespace,
            values: str | Sequence[Any] | None,
            option_string: str | None = None,
        ) -> None:
            if values:
                self.add_arguments(values[0])  # an unknown name: argparse's own error next
            super().__call__(parser, namespace, values, option_string)

    parser = argparse.ArgumentParser(
        prog="pgpp", description="Plant-growth path planning over exact 2-D geometry."
    )
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {__version__}", help="print the version"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", action=Commands)
    for name, help in COMMANDS.items():
        sub.add_parser(name, help=help)
    assert isinstance(sub, Commands)
    if not lazy:
        for name in COMMANDS:
            sub.add_arguments(name)
    return parser


class Interrupted(KeyboardInterrupt):
    """SIGTERM, raised where the program is (as Ctrl-C raises KeyboardInterrupt)."""


def _terminate(signum: int, frame: object) -> None:
    raise Interrupted


def _preload(args: argparse.Namespace) -> None:
    """Load now, with the signals held, what the command would otherwise load mid-run.

    Mid-run, a Ctrl-C is lost there: in the compiled kernels of PGPP and of the bucket checks
    (their prebuilt modules, built first on a new machine; numba's compiled code where there
    is none, whose llvmlite callbacks print and swallow it) and in matplotlib (its import
    turns it into a warning); the run then went on, exit 0.
    """
    if args.command not in ("plan", "bench", "sweep"):
        return
    if args.command != "plan" or getattr(args, "out", None) is not None:
        from pgpp_geo.recording.plot import load_matplotlib

        try:
            load_matplotlib()
        except ImportError:
            pass  # the plot says it is missing, later and apart from the plan's status
    from pgpp_geo.planning.registry import SPECS, planner_spec

    # A plan loads its planner's compiled code only (PGPP's costs ~35 ms, the bucket checks'
    # ~1 ms); bench and sweep every built-in planner's.
    specs = [planner_spec(args.planner)] if args.command == "plan" else SPECS.values()
    for spec in specs:
        spec.load_compiled()


def _say_interrupted(exc: KeyboardInterrupt) -> int:
    what = "terminated (SIGTERM)" if isinstance(exc, Interrupted) else "interrupted"
    note = getattr(exc, "note", "")
    print(f"pgpp: {what}{'; ' + note if note else ''}", file=sys.stderr)
    return EXIT_INTERRUPTED


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code.

    0 ok, 1 a negative verdict, 2 bad input, 130 stopped by Ctrl-C or SIGTERM, with one line
    on stderr and no traceback.
    """
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _terminate) if in_main_thread else None
    # rerun's Rust side warns when an interrupted run drops its recording's unsent buffer
    # ("Dropping data in MemorySink"): a second line after the one-line message. Its errors
    # still show, and a RUST_LOG the user set is kept.
    os.environ.setdefault("RUST_LOG", "error")
    try:
        # Parsing imports the named sub-command's module (numpy, shapely...) and _preload
        # what its run would load mid-way. argparse's exits (--help, a bad flag) pass
        # through as SystemExit. Held: an import cut short is worse than a moment's wait
        # (numpy turns a Ctrl-C during its own import into an ImportError, after printing
        # a traceback).
        with signals_held():
            from pgpp_geo.errors import PGPPError
            from pgpp_geo.text import printable

            args = build_parser(lazy=True).parse_args(argv)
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
