"""``pgpp world check|show``: validate world files and print a summary of one.

And the parsers of ``world random`` and ``world import``, whose modules hold them.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import shapely

from pgpp_geo.cli.world_import import register_import
from pgpp_geo.cli.world_random import register_random
from pgpp_geo.errors import WorldFileError
from pgpp_geo.geometry.shapes import Circle, Polygon
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.text import printable, shown

__all__ = ["add_arguments"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``check``, ``show`` and ``random`` sub-commands of ``world``."""
    sub = parser.add_subparsers(dest="world_command", required=True, metavar="ACTION")

    check = sub.add_parser("check", help="validate world files (exit 1 if any is broken)")
    check.add_argument("files", nargs="+", metavar="FILE", help="TOML or JSON world files")
    check.set_defaults(func=_check)

    show = sub.add_parser("show", help="print a human summary of a world file")
    show.add_argument("file", metavar="FILE", help="TOML or JSON world file")
    show.set_defaults(func=_show)

    for p in (check, show):
        p.add_argument(
            "--allow-blocked-endpoints",
            action="store_true",
            help="accept a start or goal inside an obstacle",
        )
    register_random(sub)  # `world random`: pgpp_geo/cli/world_random.py
    register_import(sub)  # `world import`: pgpp_geo/cli/world_import.py


# What `world check` reads; anything else a shell glob brings along (a README) is skipped.
WORLD_SUFFIXES = (".toml", ".json")


def _check(args: argparse.Namespace) -> int:
    broken = 0
    checked = 0
    for path in args.files:
        if Path(path).suffix.lower() not in WORLD_SUFFIXES:
            print(f"SKIP  {printable(path)} (not a .toml or .json world file)")
            continue
        checked += 1
        try:
            world = load_world(path, require_free_endpoints=not args.allow_blocked_endpoints)
        except WorldFileError as exc:
            broken += 1
            print(f"FAIL  {printable(str(exc))}")
            continue
        except Exception as exc:  # one file's bug must not end the batch
            broken += 1
            print(
                f"FAIL  {printable(path)}: internal error, please report it: "
                f"{type(exc).__name__}: {shown(str(exc))}"
            )
            continue
        n = len(world.obstacles)
        print(f"OK  {printable(path)} ({shown(world.name)}: {n} obstacle{'s' if n != 1 else ''})")
    if checked > 1:
        print(f"{checked - broken} of {checked} files OK")
    if checked == 0:
        print("no .toml or .json world file given")
        return 2
    return 1 if broken else 0


def _num(x: float) -> str:
    return f"{x:g}"


def _pair(p: tuple[float, ...]) -> str:
    return "(" + ", ".join(_num(v) for v in p) + ")"


def _free_area_fraction(world: World) -> float:
    """Share of the bounds area outside every obstacle (circles as 64-segment polygons)."""
    area = shapely.box(*world.bounds)
    if not world.obstacles:
        return 1.0
    covered = shapely.intersection(world.obstacle_union, area).area
    return 1.0 - covered / area.area


def _show(args: argparse.Namespace) -> int:
    world = load_world(args.file, require_free_endpoints=not args.allow_blocked_endpoints)
    xmin, ymin, xmax, ymax = world.bounds
    (sx, sy), (gx, gy) = world.start, world.goal
    print(f"world     {shown(world.name)}  ({printable(args.file)})")
    print(f"bounds    x {_num(xmin)} .. {_num(xmax)}, y {_num(ymin)} .. {_num(ymax)}")
    print(f"start     {_pair(world.start)}")
    print(f"goal      {_pair(world.goal)}")
    print(f"straight  {math.hypot(gx - sx, gy - sy):.3f} (start to goal)")
    print(f"free      {100 * _free_area_fraction(world):.1f} % of the bounds")
    print(f"obstacles {len(world.obstacles)}")
    if world.obstacles:
        rows = [("id", "type", "centre", "radius / size", "angle")]
        for oid, o in zip(world.obstacle_ids, world.obstacles, strict=True):
            oid = shown(oid)
            if isinstance(o, Circle):
                rows.append((oid, o.kind, _pair(o.center), f"r {_num(o.radius)}", ""))
            elif isinstance(o, Polygon):  # its centre is its bounding box's
                rows.append((oid, o.kind, _pair(o.center), f"{len(o.vertices)} vertices", ""))
            else:
                size = f"{_num(o.size[0])} x {_num(o.size[1])}"
                rows.append((oid, o.kind, _pair(o.center), size, f"{_num(o.angle)} deg"))
        widths = [max(len(r[k]) for r in rows) for k in range(len(rows[0]))]
        for r in rows:
            print("  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    return 0
