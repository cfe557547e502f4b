"""``pgpp world random``: seeded solvable random worlds, one file or a family for sweeps.

The worlds are :func:`pgpp_geo.experiments.worldgen.random_world`'s.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path

from pgpp_geo.cli.args import names
from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.worldgen import DEFAULT_COVERAGE, random_world
from pgpp_geo.io.worldfile import save_world
from pgpp_geo.limits import at_least

__all__ = ["parse_family", "parse_size", "register_random", "write_family"]


def register_random(sub: argparse._SubParsersAction) -> None:
    """Add ``world random`` to the ``world`` sub-commands."""
    p = sub.add_parser(
        "random",
        help="write seeded random worlds with a proved free path (a family for sweeps)",
        description=(
            "Draw worlds of circles and rotated rectangles from a seed; each is written only "
            "once a free path from start to goal is proved on a fine conservative grid, so "
            "every file passes `world check` and has a path. Start and goal sit near the "
            "lower-left and upper-right corners."
        ),
    )
    p.add_argument(
        "out",
        type=Path,
        metavar="OUT",
        help="a .toml or .json file (one world), else a folder for --count worlds",
    )
    p.add_argument(
        "--size", type=parse_size, default=(130.0, 90.0), metavar="WxH", help="default 130x90"
    )
    p.add_argument("--obstacles", type=int, default=10, metavar="N", help="default 10")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="first seed (default 0)")
    p.add_argument(
        "--count", type=int, default=1, metavar="K", help="worlds, seeds S..S+K-1 (default 1)"
    )
    p.add_argument(
        "--coverage",
        type=float,
        default=DEFAULT_COVERAGE,
        metavar="F",
        help=f"expected covered fraction of the area, in [0, 1) (default {DEFAULT_COVERAGE})",
    )
    p.add_argument(
        "--kinds",
        default="circle,rectangle",
        metavar="KIND,...",
        help="obstacle kinds drawn: circle, rectangle or both (default both)",
    )
    p.add_argument(
        "--max-aspect",
        type=float,
        default=3.0,
        metavar="R",
        help="largest rectangle side ratio (default 3)",
    )
    p.add_argument(
        "--format", choices=("toml", "json"), default="toml", help="for a folder (default toml)"
    )
    p.set_defaults(func=_random)


def parse_size(text: str) -> tuple[float, float]:
    """``"130x90"`` -> ``(130.0, 90.0)``."""
    w, sep, h = text.lower().partition("x")
    try:
        size = (float(w), float(h))
    except ValueError:
        size = (0.0, 0.0)
    if not sep or not all(v > 0 and v < float("inf") for v in size):
        raise argparse.ArgumentTypeError(f"expected WxH with W, H > 0, got {text!r}")
    return size


def parse_family(text: str) -> tuple[tuple[float, float], int, int, float]:
    """``"130x90:10:20[:0.2]"`` -> ``((130, 90), 10 obstacles, 20 worlds, coverage)``.

    Raises
    ------
    ParameterError
        For another shape of text.
    """
    parts = text.split(":")
    try:
        if len(parts) not in (3, 4):
            raise ValueError
        size = parse_size(parts[0])
        n, count = int(parts[1]), int(parts[2])
        coverage = float(parts[3]) if len(parts) == 4 else DEFAULT_COVERAGE
        if n < 0 or count < 1:
            raise ValueError
    except (ValueError, argparse.ArgumentTypeError):
        raise ParameterError(
            f"--random {text!r}: expected WxH:N:COUNT[:COVERAGE], e.g. 130x90:10:20"
        ) from None
    return size, n, count, coverage


def write_family(
    folder: Path,
    size: tuple[float, float],
    n_obstacles: int,
    seeds: Iterable[int],
    *,
    fmt: str = "toml",
    **options: object,
) -> list[Path]:
    """Write one :func:`random_world` per seed to ``folder/<name>.<fmt>``; the files.

    The same arguments write the same files (a resumed sweep finds them unchanged).
    """
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for seed in seeds:
        world = random_world(size, n_obstacles, seed, **options)  # type: ignore[arg-type]
        path = folder / f"{world.name}.{fmt}"
        save_world(world, path)
        files.append(path)
    return files


def _random(args: argparse.Namespace) -> int:
    at_least("--count", args.count, 1)
    at_least("--seed", args.seed, 0)
    kinds = tuple(names(args.kinds))
    options = {"coverage": args.coverage, "kinds": kinds, "max_aspect": args.max_aspect}
    seeds = range(args.seed, args.seed + args.count)
    out: Path = args.out
    if out.suffix.lower() in (".toml", ".json"):
        if args.count != 1:
            raise ParameterError(f"{out}: one file holds one world; name a folder for --count")
        world = random_world(args.size, args.obstacles, args.seed, **options)
        out.parent.mkdir(parents=True, exist_ok=True)
        save_world(world, out)
        files = [out]
    else:
        files = write_family(out, args.size, args.obstacles, seeds, fmt=args.format, **options)
    for f in files:
        print(f"wrote {f}")
    return 0
