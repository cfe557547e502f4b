"""A plan's options against its world, before any planning.

A planner's own parameter checks know no world (``PGPPParams`` is built before the world is
read), so a value that is only too large for *this* world is caught here: a PGPP grid of
10^22 cells (``--param cell_size=1e-9`` on a 130 x 90 map ended in a MemoryError) or a goal
tolerance spanning millions of cells.
"""

from __future__ import annotations

import math

from pgpp_geo.errors import ParameterError
from pgpp_geo.world import World

__all__ = ["MAX_GOAL_TOLERANCE_CELLS", "MAX_PGPP_GRID_CELLS", "check_pgpp_options"]

# Most cells a PGPP grid may have: the plant's arrays span the start-goal box in cells, about
# 13 bytes a cell (1e8 cells on circles-1: 750 MB, 3.7 s for 3 iterations).
MAX_PGPP_GRID_CELLS = 10**8
# Largest goal tolerance in cells: the cells within it are tested one by one, each with an
# exact segment check (100 cells: about 31,000 checks, well under a second).
MAX_GOAL_TOLERANCE_CELLS = 100


def check_pgpp_options(world: World, options: dict[str, object]) -> None:
    """Raise a ParameterError, naming the option and the world, when PGPP's grid or goal
    tolerance is too fine or too large for ``world``."""
    from pgpp_geo.pgpp.params import PGPPParams
    from pgpp_geo.pgpp.planner import resolve_cell_size

    params = options.get("params")
    if not isinstance(params, PGPPParams):
        return
    xmin, ymin, xmax, ymax = world.bounds
    width, height = xmax - xmin, ymax - ymin
    if isinstance(params.cell_size, int | float):  # names are resolved from the world itself
        cell = float(params.cell_size)
        cells = (width / cell + 1) * (height / cell + 1)
        if cells > MAX_PGPP_GRID_CELLS:
            smallest = math.sqrt(width * height / MAX_PGPP_GRID_CELLS)
            raise ParameterError(
                f"param cell_size: {cell:g} makes a grid of {cells:.3g} cells over this "
                f"{width:g} x {height:g} world, more than {MAX_PGPP_GRID_CELLS:.0e}; use auto "
                f"or at least {smallest:.3g}"
            )
    if params.goal_tolerance is not None:
        cell = resolve_cell_size(world, params)
        if params.goal_tolerance > MAX_GOAL_TOLERANCE_CELLS * cell:
            raise ParameterError(
                f"param goal_tolerance: {params.goal_tolerance:g} spans "
                f"{params.goal_tolerance / cell:.3g} cells of {cell:g}; at most "
                f"{MAX_GOAL_TOLERANCE_CELLS} cells ({MAX_GOAL_TOLERANCE_CELLS * cell:g}) here"
            )
