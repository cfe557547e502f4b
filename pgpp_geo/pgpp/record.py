"""Recording one PGPP plan: every iteration's light, vectors, buds, new branches and events.

Only a plan with an enabled recorder builds any of this (the planner checks first). The
plant is logged incrementally: each iteration sends the branch segments it grew and the
buds that died in it (the recorder accumulates them), plus the live buds, so a recording
grows with what the plant grows, not with the whole plant again every iteration. The
light overlays (sectors, wedge, label, shadows, growth vectors) are drawn for the
recorder's ``overlay_limit`` growing buds nearest the light, a bounded amount an iteration.
"""

from __future__ import annotations

import itertools
import math
from collections import defaultdict

import numpy as np
import shapely

from pgpp_geo.pgpp import kernel
from pgpp_geo.pgpp.light import (
    SECTOR_WIDTH,
    LightModel,
    reference_half_disk,
    sector_mid_angles,
    shadow_polygon,
)
from pgpp_geo.pgpp.params import PGPPParams
from pgpp_geo.pgpp.plant import Plant
from pgpp_geo.raster import Raster
from pgpp_geo.recording import Layout, Recorder, Series

__all__ = ["LAYOUT", "IterationRecorder", "branch_lines"]

# Colours (RGB or RGBA uint8): mid-tones that read on a dark and a light background. The
# plant is tan so that the final path (green, or red where invalid) stands out from it.
BRANCH_COLOR = (170, 130, 80)
BUD_COLOR = (220, 60, 160)
DEAD_COLOR = (115, 115, 115)
SECTOR_COLOR = (215, 160, 0, 170)
BEST_COLOR = (235, 120, 0, 255)
LABEL_COLOR = (200, 110, 0)
SHADOW_COLOR = (100, 100, 150, 220)
LIGHT_VECTOR_COLOR = (215, 160, 0)
GRAVITY_VECTOR_COLOR = (140, 90, 50)
LAST_VECTOR_COLOR = (150, 150, 150)
NEW_VECTOR_COLOR = (0, 140, 255)

# The scalar series, one panel per kind of quantity, each with a fixed colour.
SERIES = (
    Series("buds", "live buds", "buds", BUD_COLOR),
    Series("cells", "plant cells", "plant cells", BRANCH_COLOR),
    Series("auxin", "mean auxin A_c (Eq. 13)", "auxin and growth rate", (150, 70, 220)),
    Series("growth_rate", "mean |G_L| (Eq. 14)", "auxin and growth rate", (0, 160, 160)),
    Series("distance_to_light", "nearest bud to the light", "distance to light", (40, 110, 230)),
)
LAYOUT = Layout(
    series=SERIES,
    accumulating=("plant/branches", "plant/dead"),
    transient=(
        "light/sectors",
        "light/best",
        "light/labels",
        "light/shadows",
        "plant/vectors/light",
        "plant/vectors/gravity",
        "plant/vectors/last",
        "plant/vectors/new",
    ),
)

# A sector's drawn length is its share of the bud's brightest sector, never below this
# fraction of R, so a dark sector still shows where it is.
_MIN_SECTOR_LENGTH = 0.12
# Labels closer than this fraction of the world's longer side share one label: the viewer
# does not move overlapping labels apart. About 40 px on a 1200 px wide view.
_LABEL_SPACING = 1 / 30
# Where a bud's label goes, along its chosen sector, in units of R.
_LABEL_OFFSET = 1.3
# Most buds named in one shared label.
_LABEL_MAX_BUDS = 3


def branch_lines(plant: Plant, raster: Raster) -> tuple[np.ndarray, ...]:
    """Each bud's cells from its germination cell, as world polylines (k, 2) float."""
    # The centres once: a call per branch cost 2 ms a plan.
    return tuple(plant.branch_pieces(raster.cell_centers(plant.cells)))


def new_segments(plant: Plant, start: int) -> list[np.ndarray]:
    """The branch pieces grown since the plant had ``start`` cells, as plant-cell rows.

    Each piece is a chain of rows, each the child of the one before, starting at the
    parent of its first new cell (a cell of an earlier iteration, or a branch point): the
    union over iterations of these pieces is every parent -> child edge of the plant once.

    Returns
    -------
    list of (k,) int64
        Row indices into ``plant.cells``, k >= 2.
    """
    stop = plant.size
    if stop <= start:
        return []
    rows = np.arange(start, stop, dtype=np.int64)
    parents = plant.parent[start:stop]
    starts = np.flatnonzero(parents != rows - 1)
    if not len(starts) or starts[0] != 0:
        starts = np.concatenate([[0], starts])
    bounds = [*starts.tolist(), len(rows)]
    return [np.concatenate([[parents[a]], rows[a:b]]) for a, b in itertools.pairwise(bounds)]


class IterationRecorder:
    """Sends a plan's iterations to a recorder.

    Parameters
    ----------
    recorder : Recorder
        Enabled; :meth:`Recorder.declare` is called with :data:`LAYOUT` here.
    raster : Raster
        The growth grid (cells to world points).
    light : LightModel
        The world, the light source and R in world units, for the shadow outlines.
    params : PGPPParams
    gravity : (2,) float
        G_R in cells.
    """

    def __init__(
        self,
        recorder: Recorder,
        raster: Raster,
        light: LightModel,
        params: PGPPParams,
        gravity: np.ndarray,
    ) -> None:
        self.recorder = recorder
        self.raster = raster
        self.light = light
        self.params = params
        self.gravity = gravity
        self.cell_size = raster.cell_size
        self.goal = np.asarray(raster.world.goal, dtype=float)
        xmin, ymin, xmax, ymax = raster.world.bounds
        self.bounds_box = shapely.box(xmin, ymin, xmax, ymax)
        self.label_spacing = _LABEL_SPACING * max(xmax - xmin, ymax - ymin)
        # The plant as far as it has been logged: rows of plant.cells, and dead buds.
        self._cells_logged = 1  # the seed; its first branch piece starts from it
        self._dead_logged = np.zeros(0, dtype=bool)
        recorder.declare(LAYOUT)

    def _centres(self, cells: np.ndarray) -> np.ndarray:
        return self.raster.cell_centers(np.asarray(cells, dtype=np.int64).reshape(-1, 2))

    def iteration(self, plant: Plant, scratch: tuple, reached: int) -> None:
        """Record the iteration :func:`kernel.grow` just ran, from its ``scratch`` outputs.

        ``reached`` is the plant cell that reached the light, or -1.
        """
        n_live = int(plant.counts[kernel.C_LIVE])
        g = int(plant.counts[kernel.C_GROWING])
        live, growing, rows, sums, alpha, _, sectors, auxin, rate, vectors = scratch[:10]
        outcome, _, from_cells, last = scratch[10:]
        growing, rows, sectors = growing[:g], rows[:g], sectors[:g]
        iteration = int(plant.counts[kernel.C_ITERATIONS])
        self._before_growth(
            iteration, growing, from_cells[:g], rows, alpha, sums, sectors, rate[:g], last[:g],
            vectors[:g],
        )  # fmt: skip
        sprouted = ~np.isin(growing, live[:n_live])
        events = [
            f"bud {plant.bud_parent[b]} branched: bud {b} at {tuple(from_cells[k].tolist())}"
            for k, b in enumerate(growing)
            if sprouted[k]
        ]
        events += [
            f"bud {b} died at {tuple(plant.bud_cell[b].tolist())}: no free direction"
            for k, b in enumerate(growing)
            if outcome[k] == kernel.DEAD
        ]
        if reached >= 0:
            b = growing[-1]
            events.append(f"bud {b} reached the light at {tuple(plant.bud_cell[b].tolist())}")
        self._after_growth(plant, auxin[:g], rate[:g], events)

    def _before_growth(
        self,
        iteration: int,
        buds: np.ndarray,
        cells: np.ndarray,
        rows: np.ndarray,
        alpha: np.ndarray,
        all_sums: np.ndarray,
        sectors: np.ndarray,
        rate: np.ndarray,
        last: np.ndarray,
        vectors: np.ndarray,
    ) -> None:
        """The light the growing buds saw and the vectors they grew by (transient entities).

        Drawn for the recorder's ``overlay_limit`` buds nearest the light (all if 0): the
        buds that decide the plan, and a bounded amount of data an iteration.
        """
        rec = self.recorder
        rec.set_iteration(iteration)
        origins = self._centres(cells)
        limit = rec.overlay_limit
        if limit and len(buds) > limit:
            # The nearest to the light, kept in the order the buds grew.
            shown = np.sort(np.argsort(np.hypot(*(origins - self.goal).T), kind="stable")[:limit])
            buds, origins, rows, sectors = buds[shown], origins[shown], rows[shown], sectors[shown]
            rate, last, vectors = rate[shown], last[shown], vectors[shown]
        radius = self.params.reference_radius * self.cell_size
        sums = all_sums[rows]  # (n, 12); inf where the light is
        axes = alpha[rows]
        rec.lines(
            "light/sectors",
            [_sector_rose(o, a, s, radius) for o, a, s in zip(origins, axes, sums, strict=True)],
            colors=SECTOR_COLOR,
        )
        mids = sector_mid_angles()
        angles = axes + mids[sectors]
        rec.lines(
            "light/best",
            [_wedge(o, m, radius) for o, m in zip(origins, angles, strict=True)],
            colors=BEST_COLOR,
        )
        directions = np.column_stack([np.cos(angles), np.sin(angles)])
        # Labels just beyond the tip of the sector each bud follows, off the bud and its fan.
        tips = origins + _LABEL_OFFSET * radius * directions
        anchors, labels = self._labels(tips, buds, sectors, sums)
        rec.points("light/labels", anchors, colors=LABEL_COLOR, labels=labels)
        rec.lines("light/shadows", self._shadows(origins, axes, radius), colors=SHADOW_COLOR)
        n = len(buds)
        s = self.cell_size  # vectors count cells; the world is drawn in world units
        rec.arrows(
            "plant/vectors/light",
            origins,
            directions * rate[:, None] * 2 * s,
            colors=LIGHT_VECTOR_COLOR,
        )
        rec.arrows(
            "plant/vectors/gravity",
            origins,
            np.tile(self.gravity * s, (n, 1)),
            colors=GRAVITY_VECTOR_COLOR,
        )
        rec.arrows("plant/vectors/last", origins, last * s, colors=LAST_VECTOR_COLOR)
        rec.arrows("plant/vectors/new", origins, vectors * s, colors=NEW_VECTOR_COLOR)

    def _labels(
        self, anchors: np.ndarray, buds: np.ndarray, sectors: np.ndarray, sums: np.ndarray
    ) -> tuple[np.ndarray, list[str]]:
        """One label per group of nearby buds: which sector each follows and its sum Li.

        Buds whose anchors lie within ``label_spacing`` of a group's first share its
        label (``"buds 3, 7: s5, s6"``), since the viewer draws overlapping labels over
        each other. The nearest bud to the light labels its group first.

        Returns
        -------
        anchors : (g, 2) float
        labels : list of g str
        """
        if not len(buds):
            return np.empty((0, 2)), []
        order = np.argsort(np.hypot(*(anchors - self.goal).T), kind="stable")
        heads: list[int] = []
        members: dict[int, list[int]] = defaultdict(list)
        for k in order:
            if heads:
                gaps = np.hypot(*(anchors[heads] - anchors[k]).T)
                nearest = int(np.argmin(gaps))
                if gaps[nearest] < self.label_spacing:
                    members[heads[nearest]].append(int(k))
                    continue
            heads.append(int(k))
            members[int(k)].append(int(k))
        labels = []
        for head in heads:
            group = members[head]
            if len(group) == 1:
                li = sums[head, sectors[head]]
                light = "light in range" if math.isinf(li) else f"Li {li:.3g}"
                labels.append(f"bud {buds[head]}: s{sectors[head] + 1}, {light}")
                continue
            shown = group[:_LABEL_MAX_BUDS]
            more = f" +{len(group) - len(shown)}" if len(group) > len(shown) else ""
            ids = ", ".join(str(buds[k]) for k in shown)
            chosen = ", ".join(f"s{sectors[k] + 1}" for k in shown)
            labels.append(f"buds {ids}{more}: {chosen}")
        return anchors[heads], labels

    def _shadows(self, origins: np.ndarray, axes: np.ndarray, radius: float) -> list[np.ndarray]:
        """Outlines of the shadows the buds' ranges see, one shape per obstacle.

        Each bud's shadows are clipped to its reference half disk (Eq. 5: only that part
        of a shadow matters), merged per obstacle over the buds (nearby buds see nearly
        the same shadow, which was drawn once per bud) and clipped to the bounds.
        """
        world, target = self.light.world, self.light.target
        parts: dict[int, list] = defaultdict(list)
        for origin, axis in zip(origins, axes, strict=True):
            half_disk = reference_half_disk(origin, float(axis), radius, arc_points=16)
            reach = float(np.hypot(*(origin - target))) + 2 * radius  # past the whole range
            for index in world.tree.query(half_disk):
                shadow = shadow_polygon(world.shapes[index], half_disk, target, reach)
                if shadow is not None and not shadow.is_empty:
                    parts[int(index)].append(shadow.intersection(half_disk))
        rings = []
        for pieces in parts.values():
            merged = shapely.union_all(pieces).intersection(self.bounds_box)
            for polygon in getattr(merged, "geoms", [merged]):
                if isinstance(polygon, shapely.Polygon) and not polygon.is_empty:
                    rings.append(np.asarray(polygon.exterior.coords))
                    rings.extend(np.asarray(r.coords) for r in polygon.interiors)
        return rings

    def _after_growth(
        self, plant: Plant, auxin: np.ndarray, rate: np.ndarray, events: list[str]
    ) -> None:
        """The plant after the growth: what is new since the last iteration, the live buds."""
        rec = self.recorder
        pieces = new_segments(plant, self._cells_logged)
        self._cells_logged = plant.size
        cells = plant.cells
        rec.lines("plant/branches", [self._centres(cells[p]) for p in pieces], colors=BRANCH_COLOR)
        alive = plant.bud_alive
        if len(self._dead_logged) < len(alive):
            grown = np.zeros(2 * len(alive), dtype=bool)
            grown[: len(self._dead_logged)] = self._dead_logged
            self._dead_logged = grown
        died = np.flatnonzero(~alive & ~self._dead_logged[: len(alive)])
        self._dead_logged[died] = True
        bud_cell = plant.bud_cell
        rec.points("plant/dead", self._centres(bud_cell[died]), colors=DEAD_COLOR)
        live = np.flatnonzero(alive)
        centres = self._centres(bud_cell[live])
        rec.points("plant/buds", centres, colors=BUD_COLOR)
        for message in events:
            rec.text(message)
        distances = np.hypot(*(centres - self.goal).T) if len(live) else np.array([math.nan])
        rec.scalars(
            {
                "buds": float(len(live)),
                "auxin": float(np.mean(auxin)),
                "growth_rate": float(np.mean(rate)),
                "distance_to_light": float(np.min(distances)),
                "cells": float(len(plant)),
            }
        )


def _sector_rose(origin: np.ndarray, axis: float, sums: np.ndarray, radius: float) -> np.ndarray:
    """The twelve sectors of one bud's half disk as one closed outline, (26, 2) float.

    Sector k is drawn as a wedge of length ``radius * share_k`` (its sum over the bud's
    brightest, at least ``_MIN_SECTOR_LENGTH``; a sector with the light in it, an infinite
    sum, is full length): a polar bar chart of Eq. 10's sums, in one strip instead of
    twelve, which keeps a recording small when hundreds of buds grow at once.
    """
    finite = np.where(np.isfinite(sums), sums, 0.0)
    peak = float(finite.max())
    share = finite / peak if peak > 0 else np.zeros_like(finite)
    share = np.where(np.isinf(sums), 1.0, np.clip(share, _MIN_SECTOR_LENGTH, 1.0))
    mids = axis + sector_mid_angles()
    # Each sector's two edges, sector 1 (left of the axis) first, as in Eq. 9.
    edges = np.stack([mids + SECTOR_WIDTH / 2, mids - SECTOR_WIDTH / 2], axis=1).ravel()
    lengths = np.repeat(share * radius, 2)
    arc = origin + lengths[:, None] * np.column_stack([np.cos(edges), np.sin(edges)])
    return np.vstack([origin, arc, origin])


def _wedge(origin: np.ndarray, mid: float, radius: float, points: int = 4) -> np.ndarray:
    """Closed outline of one 15-degree sector around ``mid``, (points + 3, 2) float."""
    angles = mid + np.linspace(-SECTOR_WIDTH / 2, SECTOR_WIDTH / 2, points + 1)
    arc = origin + radius * np.column_stack([np.cos(angles), np.sin(angles)])
    return np.vstack([origin, arc, origin])
