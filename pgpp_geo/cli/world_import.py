"""``pgpp world import``: a MovingAI grid map, or GIS polygons, as a world file.

By the file's suffix. A ``.map`` (and a problem of its ``.scen``): the mapping is
:mod:`pgpp_geo.io.movingai`'s, one cell one world unit, y up, blocked cells merged into
axis-aligned rectangles, start and goal at their cells' centres. A ``.geojson``, ``.json``
or ``.wkt``: :mod:`pgpp_geo.io.gis`'s, every polygon an obstacle.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

from pgpp_geo.errors import ParameterError, WorldFileError
from pgpp_geo.io.gis import GIS_FORMATS, gis_world, read_gis
from pgpp_geo.io.movingai import MapGrid, Scenario, map_world, read_map, read_scenarios
from pgpp_geo.io.worldfile import save_world
from pgpp_geo.text import printable

__all__ = ["parse_cell", "parse_numbers", "parse_range", "register_import"]


def register_import(sub: argparse._SubParsersAction) -> None:
    """Add ``world import`` to the ``world`` sub-commands."""
    p = sub.add_parser(
        "import",
        help="write a world file from a MovingAI grid map (.map) or GIS polygons (.geojson, .wkt)",
        description=(
            "By the file's suffix. A MovingAI .map file (@ O T W blocked; . G S passable): a "
            "world of one world unit per cell, bounds [0, 0, width, height], y up (the "
            "file's first row is the top), the blocked cells as axis-aligned rectangles; the "
            "start and goal are cells (column, row from the top, as .scen files give them), "
            "placed at their centres: --start and --goal, or problem N of a .scen file. A "
            "GeoJSON (.geojson, .json) or WKT (.wkt) file: every Polygon (and part of a "
            "MultiPolygon) an obstacle, ids from a feature's id or properties.name; --start "
            "and --goal are points X,Y (default: the bounds' lower left and upper right "
            "corners), the bounds --bounds, or a feature's bounding box (--bounds-feature), "
            "or that of all the polygons grown by 5 % of its longer side."
        ),
    )
    p.add_argument("file", type=Path, metavar="FILE", help="a .map, .geojson, .json or .wkt file")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="PATH",
        help="the world file (.toml or .json); with --scen, a folder for a world per problem",
    )
    p.add_argument("--start", metavar="COL,ROW|X,Y", help="the start: a map's cell, a GIS point")
    p.add_argument("--goal", metavar="COL,ROW|X,Y", help="the goal: a map's cell, a GIS point")
    p.add_argument("--scen", type=Path, metavar="FILE", help="a .scen file of the map")
    p.add_argument(
        "--problem", type=int, default=None, metavar="N", help="the .scen problem (default 0)"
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
    p.add_argument(
        "--bounds",
        type=lambda text: parse_numbers(text, 4, "XMIN,YMIN,XMAX,YMAX"),
        metavar="XMIN,YMIN,XMAX,YMAX",
        help="GIS: the world's bounds (default: the polygons' bounding box, padded)",
    )
    p.add_argument(
        "--bounds-feature",
        metavar="NAME",
        help="GeoJSON: the feature (id or properties.name) whose bounding box is the bounds",
    )
    p.add_argument("--name", metavar="NAME", help="the world's name (default: the file's)")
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


def parse_numbers(text: str, n: int, shape: str) -> tuple[float, ...]:
    """``"1.5,-2"`` -> ``(1.5, -2.0)``: ``n`` finite numbers, comma-separated, as ``shape``."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"expected {shape} ({n} finite numbers), got {text!r}"
        ) from None
    return values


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


# The options of one kind of file only, as argparse names them.
MAP_OPTIONS = {"scen": "--scen", "problem": "--problem", "problems": "--problems",
               "bucket": "--bucket"}  # fmt: skip
GIS_OPTIONS = {"bounds": "--bounds", "bounds_feature": "--bounds-feature"}


def _import(args: argparse.Namespace) -> int:
    gis = args.file.suffix.lower() in GIS_FORMATS  # anything else is read as a MovingAI map
    for dest, flag in (MAP_OPTIONS if gis else GIS_OPTIONS).items():
        if getattr(args, dest) is not None:
            raise ParameterError(f"{flag}: not for a {'GIS' if gis else '.map'} file")
    if gis:
        return _import_gis(args)
    for end in ("start", "goal"):
        if getattr(args, end) is not None:
            try:
                setattr(args, end, parse_cell(getattr(args, end)))
            except argparse.ArgumentTypeError as exc:
                raise ParameterError(f"--{end}: {exc}") from None
    if args.problem is None:
        args.problem = 0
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


def _import_gis(args: argparse.Namespace) -> int:
    """A GeoJSON or WKT file's polygons as one world file."""
    out: Path = args.out
    if out.suffix.lower() not in (".toml", ".json"):
        raise ParameterError(f"--out {printable(str(out))}: a GIS file becomes one .toml or .json")
    ends = {}
    for end in ("start", "goal"):
        text = getattr(args, end)
        try:
            ends[end] = None if text is None else parse_numbers(text, 2, "X,Y")
        except argparse.ArgumentTypeError as exc:
            raise ParameterError(f"--{end}: {exc}") from None
    polygons = read_gis(args.file, args.bounds_feature)
    world = gis_world(
        polygons, bounds=args.bounds, start=ends["start"], goal=ends["goal"],
        name=args.name or args.file.stem,
    )  # fmt: skip
    out.parent.mkdir(parents=True, exist_ok=True)
    save_world(world, out)
    n = len(world.obstacles)
    print(
        f"wrote {printable(str(out))}: {n} polygon{'s' if n != 1 else ''} from "
        f"{printable(str(args.file))}, bounds {list(world.bounds)}, start {world.start}, "
        f"goal {world.goal}"
    )
    return 0
