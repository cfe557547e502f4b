"""``pgpp plan --replay RESULT.json``: plan a recorded run again, exactly.

It says whether the path is identical. The module also holds the provenance that
``pgpp plan`` writes into ``result.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import Any

import numpy as np

from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.provenance import (
    Replay,
    WorldSource,
    load_replay,
    planner_call,
    planner_settings,
    provenance,
)
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.registry import DEFAULT_PLANNER
from pgpp_geo.planning.result import PlanResult

__all__ = [
    "add_replay_argument",
    "prepare_replay",
    "replay_options",
    "replay_verdict",
    "with_provenance",
]


def add_replay_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--replay RESULT.json`` (then WORLD is optional: the recorded one)."""
    parser.add_argument(
        "--replay",
        default=None,
        metavar="RESULT.json",
        help=(
            "plan again exactly as a result.json of `pgpp plan --out` records (world, "
            "planner, every setting, seed); exit 1 if the path is not identical"
        ),
    )


def prepare_replay(args: argparse.Namespace) -> Replay | None:
    """The replay of ``--replay`` (its arguments set from it), or None without one.

    With ``--replay``: read it, set ``args.world``, ``planner``, ``seed`` and
    ``max_iterations`` from it; without, check that WORLD was given.

    Raises
    ------
    ParameterError
        No WORLD and no ``--replay``; ``--replay`` with ``--planner``, ``--param``,
        ``--preset``, ``--seed`` or ``--max-iterations`` (the result fixes them all); or
        an unreadable result (:func:`pgpp_geo.experiments.provenance.load_replay`).
    """
    if args.replay is None:
        if args.world is None:
            raise ParameterError("plan: a WORLD file is required (or --replay RESULT.json)")
        return None
    given = [
        flag
        for flag, value in (
            ("--param", args.param),
            ("--preset", args.preset),
            ("--seed", args.seed),
            ("--max-iterations", args.max_iterations),
            ("--planner", None if args.planner == DEFAULT_PLANNER else args.planner),
        )
        if value
    ]
    if given:
        raise ParameterError(
            f"--replay: the result fixes the planner, settings and seed; drop {', '.join(given)}"
        )
    replay = load_replay(args.replay, args.world)
    args.world = replay.world_file
    args.planner = replay.planner
    args.seed = replay.seed
    args.max_iterations = replay.max_iterations
    return replay


def replay_options(replay: Replay) -> dict[str, Any]:
    """The planner keywords of the recorded settings."""
    return planner_call(replay.planner, replay.settings)


def with_provenance(
    result: PlanResult,
    world_file: str,
    world: World,
    options: dict[str, Any],
    max_iterations: int | None,
) -> PlanResult:
    """``result`` with its :func:`~pgpp_geo.experiments.provenance.provenance`.

    The world file is read again for its hash.
    """
    settings = planner_settings(result.planner, options, max_iterations)
    prov = provenance(
        WorldSource.read(world_file), world, result.planner, settings, result.seed, max_iterations
    )
    return dataclasses.replace(result, provenance=prov)


def replay_verdict(replay: Replay, result: PlanResult) -> bool:
    """Print whether the re-run gave the recorded path; True when identical."""
    same = replay.path.shape == result.path.shape and np.array_equal(replay.path, result.path)
    if same:
        print(f"replay: identical path ({len(result.path)} points)", file=sys.stderr)
    else:
        print(
            f"pgpp: replay: the path differs from {replay.planner}'s recorded one "
            f"({len(result.path)} points against {len(replay.path)})",
            file=sys.stderr,
        )
    return same
