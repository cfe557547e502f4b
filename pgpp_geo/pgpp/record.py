"""Recording one PGPP plan: every iteration's light, vectors, buds, new branches and events.

Only a plan with an enabled recorder builds any of this (the planner checks first). The
plant is logged incrementally: each iteration sends the branch segments it grew and the
buds that died in it (the recorder accumulates them), plus the live buds, so a recording
grows with what the plant grows, not with the whole plant again every iteration. The
light overlays (sectors, wedge, shadows, growth vectors) are drawn once per cluster of
nearby growing buds, for its bud nearest the light, and for the recorder's
``overlay_limit`` clusters nearest the light, a bounded amount an iteration; each cluster's
label has a line per bud (its sector and light sum), placed where it covers no other.
"""

from __future__ import annotations

import itertools
import math
from collections import defaultdict

import numpy as np
import shapely

from pgpp_geo.geometry.raster import Raster
from pgpp_geo.pgpp import kernel
from pgpp_geo.pgpp.light import (
    LightModel,
    is_convex,
    reference_half_disk,
    sector_mid_angles,
    shadow_polygon,
)
from pgpp_geo.pgpp.params import SECTOR_WIDTH, PGPPParams
from pgpp_geo.pgpp.plant import Plant
from pgpp_geo.planning.recorder import IDS_SHOWN_UP_TO, Layout, Recorder, Series

__all__ = ["LAYOUT", "IterationRecorder"]

# Colours (RGB or RGBA uint8): mid-tones that read on a dark and a light background. The
# plant is tan so that the final path (green, or red where invalid) stands out from it.
BRANCH_COLOR = (170, 130, 80)
BUD_COLOR = (220, 60, 160)
DEAD_COLOR = (165, 165, 165)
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
KEY = """\
- *tan* branches · *magenta* live buds · *light grey* dead buds
- *amber* outline: a bud's 12 light sectors, long as their light sums (Eq. 9-10) ·
  *orange* wedge: the sector it follows · *orange* label: bud, sector, its sum Li
- one fan per cluster (buds within a fan's radius), drawn for the bud nearest the
  light; its label has a line per bud · *grey-blue*: shadows in the buds' ranges
- arrows: *amber* light · *brown* gravity · *grey* previous · *blue* new growth
"""
LAYOUT = Layout(
    series=SERIES,
    key=KEY,
    step="iteration (each growing bud grows a cell)",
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
# Where a bud's label goes, along its chosen sector, in units of the fan's radius.
_LABEL_OFFSET = 1.3
# Most buds named in one cluster's label, a line each.
_LABEL_MAX_BUDS = 3
# The world view's size (pixels) that overlays and labels are laid out for: about what a
# 1920 x 1080 viewer window gives it (3/5 of the width, 5/7 of the height). Labels are
# drawn in screen pixels, centred below their point; the viewer does not move
# overlapping labels apart, so they are placed here.
_VIEW_PX = (1100.0, 680.0)
_CHAR_PX = 7.0  # a label's character width
_LINE_PX = 16.0  # and line height, padding included
# A bud's fan (and its growth vectors, at the same scale) is drawn at least this large
# (radius, pixels): R of a 2000 x 2000 world is a few pixels.
_MIN_FAN_PX = 45.0
# Buds closer than this fraction of the drawn fan radius form one cluster: one overlay.
_CLUSTER = 1.5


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
        # World units per pixel of the world view, as the viewer fits the bounds in it.
        self.pixel = max((xmax - xmin) / _VIEW_PX[0], (ymax - ymin) / _VIEW_PX[1])
        self.radius = self.params.reference_radius * self.cell_size  # R, world units
        self.fan_radius = max(self.radius, _MIN_FAN_PX * self.pixel)
        # Boxes other labels must not cover: the start's, the goal's and the obstacle ids'
        # (when the blueprint shows them), as (m, 4) xmin, ymin, xmax, ymax.
        world = raster.world
        fixed = [(world.start, "start"), (world.goal, "light")]
        if len(world.obstacles) <= IDS_SHOWN_UP_TO:
            fixed += [
                (o.center, i) for o, i in zip(world.obstacles, world.obstacle_ids, strict=True)
            ]
        self._fixed_boxes = np.array(
            [self._label_box(np.asarray(xy, dtype=float), [text]) for xy, text in fixed]
        ).reshape(-1, 4)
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

        One overlay per cluster of nearby buds (:meth:`_clusters`), for the recorder's
        ``overlay_limit`` clusters nearest the light (all if 0): the buds that decide the
        plan, and a bounded amount of data an iteration.
        """
        rec = self.recorder
        rec.set_iteration(iteration)
        origins = self._centres(cells)
        all_sums = all_sums[rows]  # (g, 12); inf where the light is
        leaders, members = self._clusters(origins)
        limit = rec.overlay_limit
        if limit and len(leaders) > limit:
            leaders = leaders[:limit]  # the nearest to the light
        leaders = np.sort(leaders)  # in the order the buds grew
        light_text = [_light_text(buds[k], sectors[k], all_sums[k, sectors[k]]) for k in leaders]
        texts = [
            [light_text[j]]
            + [
                _light_text(buds[m], sectors[m], all_sums[m, sectors[m]])
                for m in members[k][1:_LABEL_MAX_BUDS]
            ]
            + (
                [f"+{len(members[k]) - _LABEL_MAX_BUDS} more"]
                if len(members[k]) > _LABEL_MAX_BUDS
                else []
            )
            for j, k in enumerate(leaders)
        ]
        buds, origins, rows, sectors = (
            buds[leaders],
            origins[leaders],
            rows[leaders],
            sectors[leaders],
        )
        rate, last, vectors = rate[leaders], last[leaders], vectors[leaders]
        sums = all_sums[leaders]
        radius = self.fan_radius  # drawn; the shadows are clipped to the true R
        axes = alpha[rows]
        roses = [_sector_rose(o, a, s, radius) for o, a, s in zip(origins, axes, sums, strict=True)]
        rec.lines("light/sectors", roses, colors=SECTOR_COLOR)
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
        fans = np.array([[*r.min(axis=0), *r.max(axis=0)] for r in roses]).reshape(-1, 4)
        anchors, labels = self._place_labels(tips, texts, fans)
        rec.points("light/labels", anchors, colors=LABEL_COLOR, labels=labels)
        rec.lines("light/shadows", self._shadows(origins, axes, self.radius), colors=SHADOW_COLOR)
        n = len(buds)
        # Vectors count cells; the world is drawn in world units, at the fan's scale.
        s = self.cell_size * self.fan_radius / self.radius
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

    def _clusters(self, origins: np.ndarray) -> tuple[np.ndarray, dict[int, list[int]]]:
        """Group the growing buds whose fans would overlap, nearest the light first.

        A bud within ``_CLUSTER`` drawn fan radii of a leader joins the nearest such
        leader; otherwise it leads a cluster of its own.

        Parameters
        ----------
        origins : (g, 2) float
            Where each growing bud grows from.

        Returns
        -------
        leaders : (c,) int
            Rows of the cluster leaders, nearest the light first.
        members : dict of int to list of int
            Each leader's cluster, itself first, then the others nearest the light first.
        """
        order = np.argsort(np.hypot(*(origins - self.goal).T), kind="stable")
        reach = _CLUSTER * self.fan_radius
        leaders: list[int] = []
        members: dict[int, list[int]] = defaultdict(list)
        for k in order.tolist():
            if leaders:
                gaps = np.hypot(*(origins[leaders] - origins[k]).T)
                nearest = int(np.argmin(gaps))
                if gaps[nearest] < reach:
                    members[leaders[nearest]].append(k)
                    continue
            leaders.append(k)
            members[k].append(k)
        return np.array(leaders, dtype=np.int64), members

    def _label_box(self, anchor: np.ndarray, lines: list[str]) -> tuple[float, float, float, float]:
        """The world box (xmin, ymin, xmax, ymax) a label of ``lines`` covers at ``anchor``.

        The label is centred below the anchor on screen (the view shows +y up).
        """
        width = (max(len(line) for line in lines) * _CHAR_PX + 8) * self.pixel
        height = (len(lines) * _LINE_PX + 6) * self.pixel
        x, y = float(anchor[0]), float(anchor[1])
        return x - width / 2, y - height, x + width / 2, y

    def _place_labels(
        self, tips: np.ndarray, texts: list[list[str]], fans: np.ndarray | None = None
    ) -> tuple[np.ndarray, list[str]]:
        """Put each cluster's label near its fan's tip where it covers no other label.

        Tried in order: the tip, then spots around it nearest first (up to two label
        widths and three heights away), first for a spot that covers no fan either, then
        for one that only covers no label; a label with no free spot there joins the
        label it overlaps most, as more lines (so every bud's light value stays on
        screen). The start's, the goal's and the shown obstacle ids' labels count as
        placed.

        Parameters
        ----------
        tips : (c, 2) float
        texts : list of c lists of str
            Each label's lines.
        fans : (f, 4) float, optional
            Boxes (xmin, ymin, xmax, ymax) of the drawn fans, kept clear where possible.

        Returns
        -------
        anchors : (k, 2) float
        labels : list of k str
        """
        boxes = [tuple(b) for b in self._fixed_boxes]
        fixed = len(boxes)
        soft = [] if fans is None else [tuple(b) for b in fans]
        anchors: list[np.ndarray] = []
        lines: list[list[str]] = []
        offsets = sorted(
            ((dx, dy) for dx in (-1.0, -0.5, 0.0, 0.5, 1.0) for dy in (-2, -1, 0, 1, 2, 3)),
            key=lambda o: math.hypot(o[0] * 3, o[1]),
        )
        for tip, text in zip(tips, texts, strict=True):
            x0, y0, x1, y1 = self._label_box(tip, text)
            w, h = x1 - x0, y1 - y0
            best, fallback, overlaps = None, None, []
            for dx, dy in offsets:
                anchor = tip + np.array([dx * w, dy * h])
                box = self._label_box(anchor, text)
                cover = [_overlap(box, other) for other in boxes]
                overlaps.append(cover)
                if any(c > 0 for c in cover):
                    continue
                if not any(_overlap(box, fan) > 0 for fan in soft):
                    best = anchor
                    break
                if fallback is None:
                    fallback = anchor
            best = fallback if best is None else best
            if best is not None:
                boxes.append(self._label_box(best, text))
                anchors.append(best)
                lines.append(list(text))
                continue
            # No free spot: join the placed label the tip's box overlaps most.
            cover = overlaps[0][fixed:]
            if not cover:
                anchors.append(tip)
                lines.append(list(text))
                boxes.append(self._label_box(tip, text))
                continue
            j = int(np.argmax(cover))
            lines[j] += text
            boxes[fixed + j] = self._label_box(anchors[j], lines[j])
        labels = ["\n".join(text) for text in lines]
        return np.array(anchors, dtype=float).reshape(-1, 2), labels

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
                shadow = shadow_polygon(
                    world.shapes[index], half_disk, target, reach,
                    is_convex(world.obstacles[index]),
                )  # fmt: skip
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


def _light_text(bud: int, sector: int, li: float) -> str:
    """``bud 7: s7, Li 0.773`` (sector numbers from 1), or ``light in range``."""
    light = "light in range" if math.isinf(li) else f"Li {li:.3g}"
    return f"bud {bud}: s{sector + 1}, {light}"


def _overlap(a: tuple, b: tuple) -> float:
    """The area two boxes (xmin, ymin, xmax, ymax) share."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w * h if w > 0 and h > 0 else 0.0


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
