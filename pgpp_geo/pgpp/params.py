"""PGPPParams: every tunable number of the plant-growth planner, with Table 1's defaults."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any, Literal

from pgpp_geo.errors import ParameterError
from pgpp_geo.limits import MAX_COUNT, to_float
from pgpp_geo.text import shown

__all__ = [
    "BOUNDARY_EPS",
    "CELL_SIZE_NAMES",
    "PRESETS",
    "SECTORS",
    "SECTOR_WIDTH",
    "TIE_EPS",
    "PGPPParams",
]

# The least default iteration budget (PGPPParams.iteration_budget): the paper's maps on a
# unit grid take 24-66 iterations.
DEFAULT_MIN_ITERATIONS = 500

# Named resolutions: chosen from the world, or the paper's grid of one world unit.
CELL_SIZE_NAMES = ("auto", "unit")

# Constants of the equations, not tunable (light.py and the compiled kernel read them here):
SECTORS = 12  # Eq. 9: twelve 15-degree sectors
SECTOR_WIDTH = math.pi / SECTORS
# Cells this close (radians) to a sector boundary count half in each neighbouring sector.
BOUNDARY_EPS = 1e-9
# Sector sums (and angles to the polar axis) this close count as a tie (light.best_sector).
TIE_EPS = 1e-12

# Named presets: the values each sets on top of the field defaults (docs/algorithm.md,
# "Presets", gives every value's reason).
PRESETS: dict[str, dict[str, Any]] = {
    # The most literal reading that reproduces the paper's tables: the cell chain of Step 6,
    # Eq. 10's raw sums, the paper's maps on a grid of half a map unit, and a plant that
    # stops when its last bud dies.
    "paper": {
        "path_output": "cells",
        "sector_weighting": "count",
        "cell_size": 0.5,
        "exhausted_rule": "stop",
        "shortcut": False,
    },
    # This package's defaults: chords between growth points, shortcut; area-weighted
    # sectors; dormant buds that wake when the last bud dies (complete on the grid).
    "default": {},
    # Beyond the paper: never gives up while the plant borders unexplored space, and pulls
    # its path taut against the exact shapes.
    "extended": {
        "exhausted_rule": "resprout",
        "stuck_rule": "slide",
        "gravity_length": "radius",
        "path_output": "taut",
    },
}


@dataclass(frozen=True)
class PGPPParams:
    """Parameters of PGPP. Defaults are the paper's Table 1 unless marked as a choice.

    Table 1's lengths (R, and the growth vectors of Eqs. 12-16) count grid cells, as in
    the paper, so they follow the resolution: ``cell_size`` (world units per cell) is
    ``"auto"`` (chosen from the world, :func:`pgpp_geo.geometry.raster.auto_cell_size`), ``"unit"``
    (one world unit, the paper's grid) or a number. ``goal_tolerance`` is in world units.
    See ``docs/algorithm.md`` for the reason behind each choice.
    """

    # --- Table 1 ---
    reference_radius: float = 10.0  # R: radius of the bud's reference half disk, cells (Eq. 5)
    light_coefficient: float = 0.05  # K_L1: light intensity coefficient (Eq. 6)
    shadow_coefficient: float = 0.3  # K_L2: fraction of light a shadow removes (Eq. 8)
    branch_age_threshold: int = 8  # Age_Bran-off: branch age at which a bud may branch (Eq. 11)
    branch_probability: float = 0.2  # P_Bran-off: probability of branching once old enough
    auxin_light_coefficient: float = 1.0  # K_a1: light term of the auxin concentration (Eq. 13)
    auxin_transport_coefficient: float = 0.1  # K_a2: polarity transport term (Eq. 13)
    best_auxin: float = 2.0  # AC_BestForBud: the best auxin point, BAP (Eqs. 13-14)
    rate_rise_slope: float = 1.0  # K_G1: growth rate slope below the BAP (Eq. 14)
    rate_rise_intercept: float = 1.0  # K_G2: growth rate intercept below the BAP (Eq. 14)
    rate_fall_slope: float = -1.5  # K_G3: growth rate slope above the BAP (Eq. 14)
    light_weight: float = 2.0  # K_n1: weight of the light growth vector G_L (Eq. 12)
    gravity_weight: float = 0.1  # K_n2: weight of the gravity growth vector G_R (Eq. 12)
    last_weight: float = 0.1  # K_n3: weight of the last period's growth vector (Eq. 12)
    # --- left open by the paper: our choices (docs/algorithm.md) ---
    max_growth_rate: float | None = None  # G_rmax (Eq. 14); None: K_G1*BAP + K_G2, continuous
    branch_top_sectors: int = 5  # a new bud takes one of its parent's this many brightest sectors
    # G_R (Eq. 15) in cells: "unit" its direction; "radius" that times R; "raw" the printed
    # start->goal vector (it swamps the light: docs/algorithm.md)
    gravity_length: Literal["unit", "radius", "raw"] = "unit"
    # exact: analytic shadows of the true shapes (compiled); polygon: the same from shapely
    # polygons (circles as 256-gons, the reference); grid: Eq. 7's shadow lines over cells
    shadow_model: Literal["exact", "polygon", "grid"] = "exact"
    # grid cell edge in world units: "auto" from the world's extent and gaps, "unit" = 1
    # (the paper's grid), or a number > 0
    cell_size: float | Literal["auto", "unit"] = "auto"
    raster_mode: Literal["conservative", "center"] = "conservative"  # which cells are obstacles
    goal_tolerance: float | None = None  # a cell this close with a free segment reaches the light
    # None: one diagonal step, cell_size * sqrt(2)
    sector_weighting: Literal["area", "count"] = "area"  # Eq. 10 sums per sector area, or raw
    # step 6 polyline: the cell chain, chords between growth points, or those pulled taut
    path_output: Literal["growth_points", "cells", "taut"] = "growth_points"
    # iteration budget, then ITERATION_LIMIT; None: grows with the grid (iteration_budget)
    max_iterations: int | None = None
    # every bud dead, light not reached: stop (the paper's plant, preset "paper"), or wake
    # dormant buds on the plant cells nearest the light that still border free cells, so the
    # search is complete on the grid (beyond the paper; docs/algorithm.md, "Dormant buds")
    exhausted_rule: Literal["stop", "resprout"] = "resprout"
    # shorten the output path with exactly checked straight shortcuts (beyond the paper;
    # off in the paper preset)
    shortcut: bool = True
    # --- beyond the paper (off by default) ---
    stuck_rule: Literal["die", "slide"] = "die"  # Fig. 5c: a blocked bud dies, or slides on
    preset_name: str = "default"  # the preset these values started from (PGPPParams.preset)

    def __post_init__(self) -> None:
        self._check_types()
        positive = ("reference_radius", "light_coefficient", "best_auxin")
        for name in positive:
            self._check(name, getattr(self, name) > 0, "must be > 0")
        # The half disk is a (2R + 1)^2 stencil of cells: R = 1000 takes 2.7 s and 360 MB for
        # 50 iterations on circles-1; 1e20 or 1e308 ended in "Maximum allowed size exceeded".
        # Below one cell it holds no cell, and the kernel's buckets of width R overflowed
        # (1e-6: 3.9 PiB asked; 1e-9: "negative dimensions").
        self._check(
            "reference_radius", 1 <= self.reference_radius <= 1000, "must be in [1, 1000] (cells)"
        )
        nonneg = (
            "auxin_light_coefficient",
            "auxin_transport_coefficient",
            "rate_rise_intercept",
            "light_weight",
            "gravity_weight",
            "last_weight",
        )
        for name in nonneg:
            self._check(name, getattr(self, name) >= 0, "must be >= 0")
        self._check("rate_rise_slope", self.rate_rise_slope >= 0, "must be >= 0")
        self._check("rate_fall_slope", self.rate_fall_slope <= 0, "must be <= 0")
        self._check("shadow_coefficient", 0 <= self.shadow_coefficient <= 1, "must be in [0, 1]")
        self._check("branch_probability", 0 <= self.branch_probability <= 1, "must be in [0, 1]")
        self._check(
            "branch_age_threshold",
            1 <= self.branch_age_threshold <= MAX_COUNT,
            f"must be in [1, {MAX_COUNT}]",
        )
        self._check("branch_top_sectors", 1 <= self.branch_top_sectors <= 12, "must be in [1, 12]")
        # At most MAX_COUNT: the kernel counts in int64 (2**63 failed numba's typing).
        if self.max_iterations is not None:
            self._check(
                "max_iterations",
                1 <= self.max_iterations <= MAX_COUNT,
                f"must be in [1, {MAX_COUNT}]",
            )
        if self.max_growth_rate is not None:
            self._check("max_growth_rate", self.max_growth_rate > 0, "must be > 0")
        if self.goal_tolerance is not None:
            self._check("goal_tolerance", self.goal_tolerance > 0, "must be > 0")
        self._check(
            "shadow_model",
            self.shadow_model in ("exact", "polygon", "grid"),
            "must be exact, polygon or grid",
        )
        if isinstance(self.cell_size, str):
            self._check("cell_size", self.cell_size in CELL_SIZE_NAMES, "must be auto, unit or > 0")
        else:
            self._check(
                "cell_size",
                not isinstance(self.cell_size, bool) and self.cell_size > 0,
                "must be auto, unit or > 0",
            )
        self._check(
            "sector_weighting",
            self.sector_weighting in ("area", "count"),
            "must be area or count",
        )
        self._check(
            "path_output",
            self.path_output in ("growth_points", "cells", "taut"),
            "must be growth_points, cells or taut",
        )
        self._check(
            "gravity_length",
            self.gravity_length in ("unit", "radius", "raw"),
            "must be unit, radius or raw",
        )
        self._check(
            "exhausted_rule",
            self.exhausted_rule in ("stop", "resprout"),
            "must be stop or resprout",
        )
        self._check(
            "preset_name", self.preset_name in PRESETS, f"must be one of {', '.join(PRESETS)}"
        )
        self._check("stuck_rule", self.stuck_rule in ("die", "slide"), "must be die or slide")
        self._check(
            "raster_mode",
            self.raster_mode in ("conservative", "center"),
            "must be conservative or center",
        )
        # One growth (Eq. 12) lays its cells one by one: a step of 1e9 cells asked for 169 GiB.
        # |G_New| <= K_n1 G_rmax + K_n2 |G_R| + K_n3 |G_Last|, so with K_n3 < 1 every step is
        # at most (K_n1 G_rmax + K_n2 |G_R|) / (1 - K_n3) cells (|G_R|: 1 for unit, R for
        # radius, and taken as 1e4 for raw, the start-goal distance in cells of a large grid).
        max_step = 1e5  # cells
        self._check("last_weight", self.last_weight < 1, "must be < 1 (above, steps compound)")
        rate = max(self.rate_rise_slope * self.best_auxin + self.rate_rise_intercept,
                   self.growth_rate_max)  # fmt: skip
        gravity = {"unit": 1.0, "radius": self.reference_radius, "raw": 1e4}[self.gravity_length]
        step = (self.light_weight * rate + self.gravity_weight * gravity) / (1 - self.last_weight)
        if not (math.isfinite(step) and step <= max_step):
            raise ParameterError(
                f"growth step: up to {step:.3g} cells an iteration ((light_weight * G_rmax + "
                f"gravity_weight * |G_R|) / (1 - last_weight), G_rmax = {rate:.3g}); at most "
                f"{max_step:.0e}: lower light_weight, gravity_weight, the growth rate "
                "(rate_rise_slope, rate_rise_intercept, best_auxin, max_growth_rate) or last_weight"
            )

    def _check_types(self) -> None:
        """Each number field a number of its kind (ints for the int fields; a bool is neither).

        Checked before the range checks compare it: from Python, None, a string or a list for
        a number was a TypeError from those comparisons, and a float budget (1e308) ran on.
        """
        for f in dataclasses.fields(self):
            value, kind = getattr(self, f.name), str(f.type)
            if value is None and kind.endswith("| None"):
                continue
            if kind in ("int", "int | None"):
                ok, what = isinstance(value, Integral) and not isinstance(value, bool), "an int"
            elif kind.startswith("float"):
                ok = isinstance(value, Real) and not isinstance(value, bool)
                ok = ok or (isinstance(value, str) and "Literal" in kind)  # cell_size's names
                what = "a number"
            elif kind == "bool":
                ok, what = isinstance(value, bool), "True or False"
            else:
                continue  # the named choices are checked against their names
            if not ok:
                raise ParameterError(f"{f.name}: must be {what}, got {shown(repr(value))}")

    def _check(self, name: str, ok: bool, message: str) -> None:
        value = getattr(self, name)
        # Not finite: inf and nan, and an int beyond the float range (10**400 reached the
        # growth step's float arithmetic as an OverflowError).
        if isinstance(value, float | int) and not math.isfinite(to_float(value)):
            ok = False
        if not ok:
            raise ParameterError(f"{name}: {message}, got {shown(repr(value))}")

    @property
    def growth_rate_max(self) -> float:
        """G_rmax in use: given, or the value that makes Eq. 14 continuous at the BAP."""
        if self.max_growth_rate is not None:
            return self.max_growth_rate
        return self.rate_rise_slope * self.best_auxin + self.rate_rise_intercept

    def iteration_budget(self, grid_shape: tuple[int, int]) -> int:
        """Iterations a plan may take on a grid of ``grid_shape`` (columns, rows) cells.

        ``max_iterations`` when given; otherwise ``max(500, 2 * (columns + rows))``. A bud
        grows at least one cell an iteration, so a route across the grid takes about its
        length in cells at the slowest; a budget fixed at 500 cut large worlds short (1000
        x 1000 cells: 384-469 iterations on fresh 10000 x 10000 worlds), and one as big as
        the free cells would let a hopeless plan run for hours. Twice the half-perimeter
        leaves room for a route that winds round obstacles and for dormant buds' detours.
        """
        if self.max_iterations is not None:
            return int(self.max_iterations)
        return max(DEFAULT_MIN_ITERATIONS, 2 * (int(grid_shape[0]) + int(grid_shape[1])))

    def reach_tolerance(self, cell_size: float) -> float:
        """Distance (world units) from a cell centre to the goal that reaches the light."""
        if self.goal_tolerance is not None:
            return self.goal_tolerance
        # Relative, so the rule holds at any world scale (an absolute 1e-9 spanned 1000
        # cells at D = 1e-10); the margin only keeps a goal exactly a diagonal away.
        return cell_size * math.sqrt(2.0) * (1.0 + 1e-9)

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> PGPPParams:
        """The parameters of a named preset (:data:`PRESETS`), with ``overrides`` on top.

        Raises
        ------
        ParameterError
            For an unknown preset or parameter name.
        """
        if name not in PRESETS:
            raise ParameterError(f"preset: unknown name {name!r}; known: {', '.join(PRESETS)}")
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(overrides) - fields)
        if unknown:
            raise ParameterError(f"pgpp: unknown parameter(s) {unknown}; known: {sorted(fields)}")
        return cls(**{**PRESETS[name], **overrides, "preset_name": name})

    @classmethod
    def from_strings(cls, pairs: dict[str, str], base: PGPPParams | None = None) -> PGPPParams:
        """Parameters from ``name=value`` strings (the CLI's ``--param``).

        Raises
        ------
        ParameterError
            For an unknown name or a value of the wrong type.
        """
        base = base or cls()
        fields = {f.name: f for f in dataclasses.fields(cls)}
        changes: dict[str, Any] = {}
        for name, text in pairs.items():
            if name not in fields:
                known = ", ".join(sorted(fields))
                raise ParameterError(f"param {name!r}: unknown; known: {known}")
            current = getattr(base, name)
            changes[name] = _parse_value(name, text, current, fields[name])
        return dataclasses.replace(base, **changes)


def _parse_value(name: str, text: str, current: Any, field: dataclasses.Field) -> Any:
    text = text.strip()
    annotation = str(field.type)
    if "None" in annotation and text.lower() in ("none", ""):
        return None
    try:
        if annotation.startswith("bool") or isinstance(current, bool):
            lowered = text.lower()
            if lowered not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError
            return lowered in ("true", "1", "yes")
        if annotation.startswith("int"):
            return int(text)
        if annotation.startswith("Literal"):
            return text
        if "Literal" in annotation and text in CELL_SIZE_NAMES:
            return text  # a named resolution; __post_init__ checks the name
        return float(text)
    except ValueError:
        raise ParameterError(
            f"param {name}: cannot read {text!r} as {annotation.split(' ')[0]}"
        ) from None
