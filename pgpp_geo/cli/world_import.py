"""``pgpp world import``: a MovingAI grid map (and a problem of its ``.scen``) as a world file.

The mapping is :mod:`pgpp_geo.io.movingai`'s: one cell one world unit, y up, blocked cells
merged into axis-aligned rectangles, start and goal at their cells' centres.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

from pgpp_geo.errors import ParameterError, WorldFileError
from pgpp_geo.io.movingai import MapGrid, Scenario, map_world, read_map, read_scenarios
from pgpp_geo.io.worldfile import save_world
from pgpp_geo.text import printable

__all__ = ["parse_cell", "parse_range", "register_import"]


def register_import(sub: argparse._SubParsersAction) -> None:
    """Add ``world import`` to the ``world`` sub-commands."""
    p = sub.add_parser(
        "import",
        help="write a world file from a MovingAI grid map (.map) and a start and goal",
        description=(
            "Read a MovingAI .map file (@ O T W blocked; . G S passable) and write a world "
            "of one world unit per cell, bounds [0, 0, width, height], y up (the file's "
            "first row is the top), the blocked cells as axis-aligned rectangles. The start "
            "and goal are cells (column, row from the top, as .scen files give them), placed "
            "at their centres: --start and --goal, or problem N of a .scen file."
        ),
    )
    p.add_argument("file", type=Path, metavar="MAP", help="a MovingAI .map file")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="PATH",
        help="the world file (.toml or .json); with --scen, a folder for a world per problem",
    )
    p.add_argument("--start", type=parse_cell, metavar="COL,ROW", help="the start cell")
    p.add_argument("--goal", type=parse_cell, metavar="COL,ROW", help="the goal cell")
    p.add_argument("--scen", type=Path, metavar="FILE", help="a .scen file of the map")
    p.add_argument(
        "--problem", type=int, default=0, metavar="N", help="the .scen problem (default 0)"
    )
    p.add_argument(
        "--problems",
        type=parse_range,
        default=None,
        metavar="A-B",
        help="into a folder --out: problems A..B of --scen (default all)",
    )
    p.add_argument(
        "--bucket", type=int, default=None, metavar="B", help="into a folder: only bucket B"
    )
    p.add_argument("--name", metavar="NAME", help="the world's name (default: the map's)")
    p.set_defaults(func=_import)


def parse_cell(text: str) -> tuple[int, int]:
    """``"12,7"`` -> ``(12, 7)``: a column and a row, ints >= 0."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        column, row = int(parts[0]), int(parts[1])
        if column < 0 or row < 0:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected COL,ROW (two ints >= 0), got {text!r}"
        ) from None
    return column, row


def parse_range(text: str) -> tuple[int, int]:
    """``"3-9"`` -> ``(3, 9)``, ``"4"`` -> ``(4, 4)``: ints >= 0, the first <= the last."""
    first, _, last = text.partition("-")
    try:
        a, b = int(first), int(last or first)
        if a < 0 or b < a:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected A-B (ints, 0 <= A <= B) or one int, got {text!r}"
        ) from None
    return a, b


def _problems(
    args: argparse.Namespace, grid: MapGrid, chosen: Callable[[int, Scenario], bool]
) -> list[tuple[int, Scenario]]:
    """The problems of ``--scen`` that ``chosen`` keeps, with their indices.

    Each must be for a map of ``grid``'s size; none kept is an error saying which there are.
    """
    if args.start is not None or args.goal is not None:
        raise ParameterError("--scen gives the start and goal: drop --start and --goal")
    every = read_scenarios(args.scen)
    problems = [(k, p) for k, p in enumerate(every) if chosen(k, p)]
    if not problems:
        raise ParameterError(
            f"{printable(str(args.scen))}: no problem is selected (it holds problems "
            f"0..{len(every) - 1})"
        )
    for k, p in problems:
        if (p.width, p.height) != (grid.width, grid.height):
            raise WorldFileError(
                str(args.scen), "problem",
                f"{k} is for a {p.width} x {p.height} map ({printable(p.map)}), "
                f"{args.file} is {grid.width} x {grid.height}",
            )  # fmt: skip
    return problems


def _import(args: argparse.Namespace) -> int:
    out: Path = args.out
    grid = read_map(args.file)
    if out.suffix.lower() not in (".toml", ".json"):
        return _import_all(args, grid, out)
    if args.problems is not None or args.bucket is not None:
        raise ParameterError("--problems/--bucket: for a folder --out (a world per problem)")
    if args.scen is not None:
        ((_, problem),) = _problems(args, grid, lambda k, _: k == args.problem)
        start, goal = problem.start, problem.goal
    elif args.start is None or args.goal is None:
        raise ParameterError("world import: give --start and --goal (COL,ROW), or --scen FILE")
    else:
        start, goal = args.start, args.goal
    world = map_world(grid, start, goal, name=args.name)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_world(world, out)
    blocked = int(grid.blocked.sum())
    print(
        f"wrote {printable(str(out))}: {grid.width} x {grid.height} map, {blocked} blocked "
        f"cells as {len(world.obstacles)} rectangles, start {world.start}, goal {world.goal}"
    )
    return 0


def _import_all(args: argparse.Namespace, grid: MapGrid, folder: Path) -> int:
    """Every selected problem of ``--scen`` as ``folder/<map>-<index>.toml``."""
    if args.scen is None:
        raise ParameterError(
            f"--out {printable(str(folder))}: a folder takes a world per --scen problem; "
            "give --scen, or a .toml or .json file"
        )
    first, last = args.problems if args.problems is not None else (0, math.inf)
    problems = _problems(
        args, grid,
        lambda k, p: first <= k <= last and args.bucket in (None, p.bucket),
    )  # fmt: skip
    folder.mkdir(parents=True, exist_ok=True)
    name = args.name or grid.name
    for k, p in problems:
        save_world(
            map_world(grid, p.start, p.goal, name=f"{name}-{k}"), folder / f"{name}-{k}.toml"
        )
    print(
        f"wrote {len(problems)} worlds to {printable(str(folder))}/ ({name}-<problem>.toml): "
        f"{grid.width} x {grid.height} map, {int(grid.blocked.sum())} blocked cells"
    )
    return 0
