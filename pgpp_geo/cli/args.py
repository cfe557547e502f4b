"""What several ``pgpp`` sub-commands share in their arguments.

The adders of the options that mean the same in each, and the readers and checks of their
values, so that every command words them (and their errors) alike.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from pgpp_geo.errors import ParameterError
from pgpp_geo.planning.registry import SPECS, typed_value

__all__ = [
    "MAX_REPEATS",
    "MAX_SEEDS",
    "add_max_iterations",
    "add_names",
    "add_out",
    "add_preset",
    "add_repeated",
    "names",
    "parse_options",
    "parse_params",
]


# Most seeds a command plans (each one a plan per world and planner): the seed lists are made
# whole, and a million is already days of planning.
MAX_SEEDS = 10**6
# Most timing repeats of a deterministic planner per world.
MAX_REPEATS = 1000


def add_names(
    parser: argparse.ArgumentParser,
    flag: str,
    defaults: Sequence[str],
    *,
    metavar: str,
    what: str,
) -> None:
    """Add ``flag``, a comma-separated list read by :func:`names`.

    Its help is ``what`` and the default, ``defaults`` joined.
    """
    default = ",".join(defaults)
    parser.add_argument(flag, default=default, metavar=metavar, help=f"{what} (default {default})")


def add_preset(parser: argparse.ArgumentParser, help: str) -> None:
    """Add ``--preset``: a preset of a planner's parameter set, None when not given."""
    presets = sorted({p for spec in SPECS.values() for p in spec.presets})
    parser.add_argument("--preset", default=None, choices=presets, help=help)


def add_repeated(
    parser: argparse.ArgumentParser,
    flag: str,
    *,
    help: str,
    metavar: str | None = None,
    choices: Sequence[str] | None = None,
) -> None:
    """Add ``flag``, repeatable: its values in a list, empty when not given."""
    parser.add_argument(
        flag, action="append", default=[], metavar=metavar, choices=choices, help=help
    )


def add_out(
    parser: argparse.ArgumentParser,
    *,
    default: Path | None,
    help: str,
    type: Callable[[str], Any] = Path,
) -> None:
    """Add ``--out DIR``, the folder the command writes to."""
    parser.add_argument("--out", type=type, default=default, metavar="DIR", help=help)


def add_max_iterations(parser: argparse.ArgumentParser) -> None:
    """Add ``--max-iterations N``: the planner's budget, None for its own default."""
    parser.add_argument("--max-iterations", type=int, default=None, metavar="N")


def names(text: str) -> list[str]:
    """``"a, b,,c"`` -> ``["a", "b", "c"]``: a comma-separated list, blanks dropped."""
    return [n.strip() for n in text.split(",") if n.strip()]


def parse_params(items: list[str]) -> dict[str, str]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}``; a malformed item is a ParameterError."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ParameterError(f"--param {item!r}: expected NAME=VALUE")
        out[name.strip()] = value.strip()
    return out


def parse_options(items: list[str]) -> dict[str, dict[str, Any]]:
    """``["ompl-bitstar.time_limit=1"]`` -> ``{"ompl-bitstar": {"time_limit": 1}}``."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, value = item.partition("=")
        planner, dot, name = key.strip().partition(".")
        if not sep or not dot or not planner or not name:
            raise ParameterError(f"--option {item!r}: expected PLANNER.NAME=VALUE")
        out.setdefault(planner, {})[name] = typed_value(value.strip())
    return out
