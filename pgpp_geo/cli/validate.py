"""``pgpp validate``: the exact verdict on a path file over a world file."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from pgpp_geo.geometry.collision import PathValidation, SegmentHit, validate_path
from pgpp_geo.io.pathfile import load_path
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.text import printable, shown

__all__ = ["add_arguments", "report"]

# Obstacle ids listed per hit in the text report (``--json`` lists them all).
MAX_IDS_SHOWN = 10


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``validate``."""
    p.add_argument("world", metavar="WORLD", help="TOML or JSON world file")
    p.add_argument("path", metavar="PATHFILE", help="CSV (x,y lines) or JSON path file")
    p.add_argument(
        "--clearance",
        type=float,
        default=0.0,
        metavar="C",
        help="required distance to every obstacle (default 0: only touching is invalid)",
    )
    p.add_argument("--json", action="store_true", help="print the verdict as one JSON object")
    p.set_defaults(func=run)


def _num(x: float) -> str:
    return f"{x:.6g}"


def _pt(p: tuple[float, float] | np.ndarray) -> str:
    return f"({_num(p[0])}, {_num(p[1])})"


def _describe(hit: SegmentHit) -> str:
    ids = ", ".join(shown(i) for i in hit.obstacle_ids[:MAX_IDS_SHOWN])
    if len(hit.obstacle_ids) > MAX_IDS_SHOWN:
        ids += f" and {len(hit.obstacle_ids) - MAX_IDS_SHOWN:,} more"
    if hit.kind == "bounds":
        return f"leaves the bounds at {_pt(hit.contact)}"
    if hit.kind == "clearance":
        return f"clearance {_num(hit.distance)} to {ids}, closest at {_pt(hit.contact)}"
    return f"collides with {ids}, first contact at {_pt(hit.contact)}"


def report(v: PathValidation, path: np.ndarray, title: str) -> str:
    """Readable multi-line report of ``v`` for ``path`` (n, 2) float."""
    clear = "inf (no obstacles)" if math.isinf(v.min_clearance) else _num(v.min_clearance)
    lines = [
        f"{'VALID' if v.valid else 'INVALID'}  {title}",
        f"  segments: {v.segments}   min clearance: {clear}"
        + (f" (required {_num(v.clearance_required)})" if v.clearance_required > 0 else ""),
    ]
    # One pass over the hits (ordered by segment): the report is linear in the path.
    current = None
    for h in v.hits:
        if h.segment != current:
            current = h.segment
            if v.segments == 0:
                lines.append(f"  point {_pt(path[0])}")
            else:
                lines.append(f"  segment {current}: {_pt(path[current])} -> "
                             f"{_pt(path[current + 1])}")  # fmt: skip
        lines.append(f"    {_describe(h)}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Load, validate, print; 0 valid, 1 invalid (bad input raises, the caller maps it to 2)."""
    # Any world will do, even one whose start or goal is blocked: the verdict is the point.
    world = load_world(args.world, require_free_endpoints=False)
    path = load_path(args.path)
    v = validate_path(world, path, clearance=args.clearance)
    if args.json:
        doc = {"world": args.world, "world_name": world.name, "path": args.path, **v.to_dict()}
        print(json.dumps(doc))
    else:
        title = f"{args.path} on {shown(world.name) or args.world} ({args.world})"
        print(report(v, path, printable(title)))
    return 0 if v.valid else 1
