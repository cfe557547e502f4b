"""Pictures of a world, what a planner grew, and paths (the paper's Figs. 6-10)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pgpp_geo.errors import PlotError
from pgpp_geo.geometry.shapes import Circle, Obstacle, Polygon
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.registry import style
from pgpp_geo.planning.result import PlanResult
from pgpp_geo.text import shown

__all__ = ["label_point", "load_matplotlib", "plot_results"]

# Obstacle ids drawn at most (the rest are drawn without a label), and characters of each.
MAX_LABELS = 200
LABEL_CHARS = 12
# Characters of the title kept (world names come from files).
TITLE_CHARS = 120
# Bounds on each side of the figure, inches (the aspect of the bounds within them).
MIN_INCHES = 3.0
MAX_INCHES = 14.0


def _figure_size(world: World) -> tuple[float, float]:
    """Inches (width, height): the bounds' aspect, each side within [MIN_INCHES, MAX_INCHES].

    Bounded: a 1 x 10000 world asked for 80,000 inches and the image failed.
    """
    xmin, ymin, xmax, ymax = world.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    width, height = 8.0, 8.0 * aspect
    if height > MAX_INCHES:
        width, height = max(MIN_INCHES, MAX_INCHES / aspect), MAX_INCHES
    return width, max(MIN_INCHES, height) + 0.6


def label_point(o: Obstacle) -> tuple[float, float]:
    """Where an obstacle's id is drawn: its centre; a polygon's centroid, if inside it.

    Else a point inside the polygon: its centre (its bounding box's) and its centroid can
    both be outside it, in the cup of a U.
    """
    if isinstance(o, Polygon):
        shape = o.to_shapely()
        p = shape.centroid
        if not shape.contains(p):
            p = shape.representative_point()
        return p.x, p.y
    return o.center


def _meets_view(box: tuple[float, float, float, float], world: World) -> bool:
    xmin, ymin, xmax, ymax = world.bounds
    return box[0] <= xmax and box[2] >= xmin and box[1] <= ymax and box[3] >= ymin


def plot_results(
    world: World,
    results: PlanResult | Sequence[PlanResult],
    path: str | Path,
    *,
    title: str | None = None,
    show_explored: bool = True,
) -> Path:
    """Draw ``world`` with each result's path (and the first one's explored tree) to a PNG.

    The cost follows what is visible: obstacles outside the bounds are not drawn, at most
    :data:`MAX_LABELS` obstacles get their id (cut to :data:`LABEL_CHARS` characters), and
    lines are drawn as collections. Text from the world (name, ids) is drawn as plain text,
    never as mathtext.

    Parameters
    ----------
    world : World
    results : PlanResult or sequence of PlanResult
    path : str or Path
        Output file (PNG).
    title : str, optional
    show_explored : bool
        Draw the first result's ``explored`` polylines (PGPP: the whole plant).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    PlotError
        matplotlib is missing, or it could not draw or write the picture (the reason is in
        the message; the plan itself is not affected).
    """
    try:
        import matplotlib  # noqa: F401 (only whether it is installed)
    except ImportError:
        raise PlotError("plot: matplotlib is not installed; pip install -e '.[plot]'") from None
    out = Path(path)
    try:
        _draw(world, [results] if isinstance(results, PlanResult) else list(results), out,
              title, show_explored)  # fmt: skip
    except PlotError:
        raise
    except (ValueError, OverflowError, MemoryError, RuntimeError, OSError) as exc:
        raise PlotError(f"plot: {out}: cannot draw the picture: {shown(str(exc))}") from exc
    return out


def load_matplotlib() -> None:
    """Import the matplotlib modules :func:`plot_results` draws with, now.

    ImportError without matplotlib.

    For a caller that must not be interrupted while they load: the ``pgpp`` command calls it
    with SIGINT held, because a Ctrl-C during matplotlib's import (its classes' set-up) is
    turned into a RuntimeError, and the picture into a warning.
    """
    import matplotlib.backends.backend_agg
    import matplotlib.collections
    import matplotlib.figure
    import matplotlib.patches  # noqa: F401


def _draw(
    world: World,
    results: list[PlanResult],
    out: Path,
    title: str | None,
    show_explored: bool,
) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import Patch
    from matplotlib.patches import Polygon as PolygonPatch

    xmin, ymin, xmax, ymax = world.bounds
    # The object API, not pyplot: no global figure state, and no GUI backend is touched.
    fig = Figure(figsize=_figure_size(world))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    patches: list[Patch] = []
    labels = 0
    for oid, o in zip(world.obstacle_ids, world.obstacles, strict=True):
        if not _meets_view(o.bounds, world):
            continue  # outside the bounds: invisible (100k of them took minutes)
        if isinstance(o, Circle):
            patches.append(CirclePatch(o.center, o.radius))
        else:
            ring = o.points if isinstance(o, Polygon) else o.corners
            patches.append(PolygonPatch(ring, closed=True))
        if labels < MAX_LABELS:
            cx, cy = label_point(o)
            if xmin <= cx <= xmax and ymin <= cy <= ymax:
                labels += 1
                ax.annotate(shown(oid, LABEL_CHARS), (cx, cy), color="white", ha="center",
                            va="center", fontsize=8, parse_math=False)  # fmt: skip
    if patches:
        ax.add_collection(PatchCollection(patches, facecolor="0.35", edgecolor="black", alpha=0.85))
    if show_explored and results and results[0].explored:
        strips = [np.asarray(strip, dtype=float).reshape(-1, 2) for strip in results[0].explored]
        ax.add_collection(
            LineCollection(strips, colors="tab:green", linewidths=0.7, alpha=0.6, label="plant")
        )
    for r in results:
        if not len(r.path):
            continue
        colour, line = style(r.planner)  # the spec's, as in the paper's figures
        label = f"{r.planner}: {r.length:.4g} ({'valid' if r.valid else 'INVALID'})"
        ax.plot(*r.path.T, line, color=colour, lw=2, label=label)
        if r.validation is not None and r.validation.hits:
            hits = r.validation.hits
            bad = sorted({h.segment for h in hits})
            segs = [r.path[i : i + 2] for i in bad if i + 1 < len(r.path)]
            if segs:
                ax.add_collection(LineCollection(segs, colors="magenta", linewidths=3.5, alpha=0.7))
            contacts = np.array([h.contact for h in hits], dtype=float)
            ax.plot(contacts[:, 0], contacts[:, 1], "x", color="magenta", ms=9, mew=2)
    ax.plot(*world.start, "o", color="tab:blue", ms=8, label="start")
    ax.plot(*world.goal, "*", color="gold", mec="black", ms=16, label="light (goal)")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.grid(alpha=0.2)
    ax.set_title(shown(title or world.name, TITLE_CHARS), parse_math=False)
    ax.legend(loc="best", fontsize=8, framealpha=0.8)
    fig.savefig(out, dpi=110, bbox_inches="tight")
