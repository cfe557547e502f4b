"""Pictures of a world, what a planner grew, and paths (the paper's Figs. 6-10)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from pgpp_geo.errors import PGPPError
from pgpp_geo.geometry import Circle
from pgpp_geo.result import PlanResult
from pgpp_geo.world import World

__all__ = ["plot_results"]

# Line colour and style per planner, as in the paper's figures where it has one.
STYLES = {
    "pgpp": ("tab:red", "-"),
    "abc": ("black", "--"),
    "de": ("tab:blue", ":"),
    "astar": ("tab:green", "-."),
    "astar8": ("tab:olive", "-."),
    "optimal": ("tab:purple", "-"),
    "ompl-rrtconnect": ("tab:orange", "--"),
    "ompl-bitstar": ("tab:brown", "-"),
}


def plot_results(
    world: World,
    results: PlanResult | Sequence[PlanResult],
    path: str | Path,
    *,
    title: str | None = None,
    show_explored: bool = True,
) -> Path:
    """Draw ``world`` with each result's path (and the first one's explored tree) to a PNG.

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
    """
    try:
        import matplotlib
    except ImportError:
        raise PGPPError("plot: matplotlib is not installed; pip install -e '.[plot]'") from None

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import Patch
    from matplotlib.patches import Polygon as PolygonPatch

    if isinstance(results, PlanResult):
        results = [results]
    xmin, ymin, xmax, ymax = world.bounds
    fig, ax = plt.subplots(figsize=(8, 8 * (ymax - ymin) / (xmax - xmin) + 0.6))
    for oid, o in zip(world.obstacle_ids, world.obstacles, strict=True):
        patch: Patch
        if isinstance(o, Circle):
            patch = CirclePatch(o.center, o.radius)
        else:
            patch = PolygonPatch(o.corners, closed=True)
        patch.set(facecolor="0.35", edgecolor="black", alpha=0.85)
        ax.add_patch(patch)
        ax.annotate(oid, o.center, color="white", ha="center", va="center", fontsize=8)
    if show_explored and results and results[0].explored:
        for k, strip in enumerate(results[0].explored):
            ax.plot(
                *np.asarray(strip).T,
                color="tab:green",
                lw=0.7,
                alpha=0.6,
                label="plant" if k == 0 else None,
            )
    for r in results:
        if not len(r.path):
            continue
        colour, style = STYLES.get(r.planner, ("tab:orange", "-"))
        label = f"{r.planner}: {r.length:.1f} ({'valid' if r.valid else 'INVALID'})"
        ax.plot(*r.path.T, style, color=colour, lw=2, label=label)
        if r.validation is not None:
            for hit in r.validation.hits:
                seg = r.path[hit.segment : hit.segment + 2]
                ax.plot(*seg.T, color="magenta", lw=3.5, alpha=0.7)
                ax.plot(*hit.contact, "x", color="magenta", ms=9, mew=2)
    ax.plot(*world.start, "o", color="tab:blue", ms=8, label="start")
    ax.plot(*world.goal, "*", color="gold", mec="black", ms=16, label="light (goal)")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.grid(alpha=0.2)
    ax.set_title(title or world.name)
    ax.legend(loc="best", fontsize=8, framealpha=0.8)
    out = Path(path)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out
