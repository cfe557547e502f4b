"""``pgpp world import``: a MovingAI grid map (and a problem of its ``.scen``) as a world file.

The mapping is :mod:`pgpp_geo.io.movingai`'s: one cell one world unit, y up, blocked cells
merged into axis-aligned rectangles, start and goal at their cells' centres.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pgpp_geo.errors import ParameterError, WorldFileError
from pgpp_geo.io.movingai import map_world, read_map, read_scenarios
from pgpp_geo.io.worldfile import save_world
from pgpp_geo.text import printable

__all__ = ["parse_cell", "register_import"]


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
        "--out", type=Path, required=True, metavar="FILE", help="the world file (.toml or .json)"
    )
    p.add_argument("--start", type=parse_cell, metavar="COL,ROW", help="the start cell")
    p.add_argument("--goal", type=parse_cell, metavar="COL,ROW", help="the goal cell")
    p.add_argument("--scen", type=Path, metavar="FILE", help="a .scen file of the map")
    p.add_argument(
        "--problem", type=int, default=0, metavar="N", help="the .scen problem (default 0)"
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


def _import(args: argparse.Namespace) -> int:
    out: Path = args.out
    if out.suffix.lower() not in (".toml", ".json"):
        raise ParameterError(f"--out: a .toml or .json file, got {printable(str(out))}")
    grid = read_map(args.file)
    if args.scen is not None:
        if args.start is not None or args.goal is not None:
            raise ParameterError("--scen gives the start and goal: drop --start and --goal")
        problems = read_scenarios(args.scen)
        if not 0 <= args.problem < len(problems):
            raise ParameterError(
                f"--problem: {args.scen} holds problems 0..{len(problems) - 1}, got {args.problem}"
            )
        problem = problems[args.problem]
        if (problem.width, problem.height) != (grid.width, grid.height):
            raise WorldFileError(
                str(args.scen), "problem",
                f"is for a {problem.width} x {problem.height} map ({printable(problem.map)}), "
                f"{args.file} is {grid.width} x {grid.height}",
            )  # fmt: skip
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
