"""The world families of issue 17's measurements, drawn fresh (never the scale suite's own).

Each family is a recipe; :func:`family_worlds` draws ``count`` worlds of it from world seeds
``FRESH_SEED_BASE + 1000 * family_index + w`` (w = 0, 1, ...), which no other suite or test
uses (the scale suite draws seeds 0, 1, ... and the tests small ones). ``paper`` is the five
maps of worlds/paper and takes no seed.

Usage::

    from families import FAMILIES, family_worlds
    worlds = family_worlds("cluttered", 5)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pgpp_geo import World, load_world
from pgpp_geo.experiments.worldgen import random_world

__all__ = ["FAMILIES", "FRESH_SEED_BASE", "family_worlds"]

ROOT = Path(__file__).resolve().parent.parent
PAPER_DIR = ROOT / "worlds" / "paper"

# World seeds of the fresh worlds start here (far from the scale suite's 0, 1, ...).
FRESH_SEED_BASE = 17_000_000

# name -> (bounds, obstacle counts drawn uniformly from [low, high]), in issue 17's order.
FAMILIES: dict[str, tuple[tuple[float, float, float, float], tuple[int, int]] | None] = {
    "paper": None,
    "small": ((0, 0, 130, 90), (4, 12)),
    "1000-n100": ((0, 0, 1000, 1000), (100, 100)),
    "2000-n300": ((0, 0, 2000, 2000), (300, 300)),
    "10000-n2000": ((0, 0, 10000, 10000), (2000, 2000)),
    "cluttered": ((0, 0, 130, 90), (1000, 1000)),
}


def family_worlds(family: str, count: int = 5) -> list[World]:
    """``count`` fresh worlds of ``family`` (the five paper maps for ``"paper"``).

    Parameters
    ----------
    family : str
        A key of :data:`FAMILIES`.
    count : int
        Worlds to draw (ignored for ``"paper"``).

    Returns
    -------
    list of World
        Each with a proved free path (:func:`pgpp_geo.experiments.worldgen.random_world`).
    """
    if family not in FAMILIES:
        raise ValueError(f"family: unknown name {family!r}; known: {', '.join(FAMILIES)}")
    recipe = FAMILIES[family]
    if recipe is None:
        return [load_world(p) for p in sorted(PAPER_DIR.glob("*.toml"))]
    bounds, (low, high) = recipe
    base = FRESH_SEED_BASE + 1000 * list(FAMILIES).index(family)
    counts = np.random.default_rng(base).integers(low, high + 1, size=count)
    return [random_world(bounds, int(n), base + w) for w, n in enumerate(counts)]
