"""Recording one PGPP plan: every iteration's light, vectors, buds, branches and events.

Only a plan with an enabled recorder builds any of this (the planner checks first).
"""

from __future__ import annotations

import math

import numpy as np

from pgpp_geo.pgpp import kernel
from pgpp_geo.pgpp.light import SECTOR_WIDTH, LightModel, sector_mid_angles
from pgpp_geo.pgpp.params import PGPPParams
from pgpp_geo.pgpp.plant import Plant
from pgpp_geo.raster import Raster
from pgpp_geo.recording import Recorder

__all__ = ["IterationRecorder", "branch_lines"]


def branch_lines(plant: Plant, raster: Raster) -> tuple[np.ndarray, ...]:
    """Each bud's cells from its germination cell, as world polylines (k, 2) float."""
    return tuple(raster.cell_centers(cells) for cells in plant.branches())


class IterationRecorder:
    """Sends a plan's iterations to a recorder.

    Parameters
    ----------
    recorder : Recorder
        Enabled.
    raster : Raster
        The growth grid (cells to world points).
    light : LightModel
        Draws the shadow outlines (shapely polygons).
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
        rec = self.recorder
        rec.set_iteration(iteration)
        origins = self._centres(cells)
        radius = self.params.reference_radius * self.cell_size
        wedges, best = [], []
        sums = all_sums[rows]  # (n, 12); inf where the light is
        finite = sums[np.isfinite(sums)]
        peak = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
        opacity = (40 + 100 * np.clip(np.nan_to_num(sums / peak, posinf=1.0), 0, 1)).ravel()
        mids = sector_mid_angles()
        for origin, row, chosen in zip(origins, rows, sectors, strict=True):
            for k in range(12):
                wedges.append(_wedge(origin, alpha[row] + mids[k], radius))
            best.append(wedges[-12 + chosen])
        colours = np.column_stack([np.tile([255, 200, 0], (len(opacity), 1)), opacity])
        rec.lines("light/sectors", wedges, colors=colours.astype(np.uint8))
        labels = [
            f"bud {b}: sector {k + 1}, Li {s[k]:.3g}"
            for b, k, s in zip(buds, sectors, sums, strict=True)
        ]
        rec.lines("light/best", best, colors=(255, 230, 0, 255), labels=labels)
        shadows = [
            np.asarray(ring.coords)
            for origin, row in zip(origins, rows, strict=True)
            for shadow in self.light.shadows(origin, alpha[row])
            for geom in getattr(shadow, "geoms", [shadow])
            for ring in [geom.exterior]
        ]
        rec.lines("light/shadows", shadows, colors=(60, 60, 90, 255))
        angles = alpha[rows] + mids[sectors]
        directions = np.column_stack([np.cos(angles), np.sin(angles)])
        n = len(buds)
        s = self.cell_size  # vectors count cells; the world is drawn in world units
        rec.arrows(
            "plant/vectors/light",
            origins,
            directions * rate[:, None] * 2 * s,
            colors=(255, 200, 0, 255),
        )
        rec.arrows(
            "plant/vectors/gravity",
            origins,
            np.tile(self.gravity * s, (n, 1)),
            colors=(120, 80, 40, 255),
        )
        rec.arrows("plant/vectors/last", origins, last * s, colors=(150, 150, 150, 255))
        rec.arrows("plant/vectors/new", origins, vectors * s, colors=(0, 160, 255, 255))

    def _after_growth(
        self, plant: Plant, auxin: np.ndarray, rate: np.ndarray, events: list[str]
    ) -> None:
        rec = self.recorder
        alive = plant.bud_alive
        live = np.flatnonzero(alive)
        dead = np.flatnonzero(~alive)
        bud_cell = plant.bud_cell
        rec.points(
            "plant/buds",
            self._centres(bud_cell[live]),
            colors=_palette(live),
            radii=0.6 * self.cell_size,
            labels=[str(b) for b in live],
        )
        rec.points(
            "plant/dead",
            self._centres(bud_cell[dead]),
            colors=(90, 90, 90, 255),
            radii=0.4 * self.cell_size,
        )
        rec.lines(
            "plant/branches", list(branch_lines(plant, self.raster)), colors=(40, 170, 60, 255)
        )
        for message in events:
            rec.text(message)
        centres = self._centres(bud_cell[live])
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


def _wedge(origin: np.ndarray, mid: float, radius: float, points: int = 4) -> np.ndarray:
    """Closed outline of one 15-degree sector around ``mid``, (points + 3, 2) float."""
    angles = mid + np.linspace(-SECTOR_WIDTH / 2, SECTOR_WIDTH / 2, points + 1)
    arc = origin + radius * np.column_stack([np.cos(angles), np.sin(angles)])
    return np.vstack([origin, arc, origin])


def _palette(ids: np.ndarray) -> np.ndarray:
    """A distinct colour per bud id, (n, 4) uint8 (golden-angle hues)."""
    hue = (ids * 0.618034) % 1.0
    rgb = np.stack(
        [np.abs(hue * 6 - 3) - 1, 2 - np.abs(hue * 6 - 2), 2 - np.abs(hue * 6 - 4)], axis=1
    )
    rgb = np.clip(rgb, 0, 1) * 200 + 40
    return np.column_stack([rgb, np.full(len(ids), 255)]).astype(np.uint8)
