r"""MovingAI grid maps and scenarios (movingai.com/benchmarks/formats.html) as worlds.

A ``.map`` file is a header (``type octile``, ``height H``, ``width W``, ``map``) and ``H``
rows of ``W`` characters; ``@``, ``O``, ``T`` and ``W`` are blocked, ``.``, ``G`` and ``S``
passable. Its world has one cell per world unit, bounds ``[0, 0, W, H]`` and y up, so row 0
of the file is the top of the world: the cell in column ``c``, row ``r`` is the square
``[c, c + 1] x [H - r - 1, H - r]``. The blocked cells become axis-aligned rectangles, runs
of a row merged with the same run of the rows below (:func:`blocked_rectangles`): closed
squares, so two blocked cells that touch at a corner close the pinch between them, as the
grid's own 8-connected moves (which never cut a blocked corner) do not.

A ``.scen`` file (``version 1``, then one line per problem: bucket, map, width, height,
start column, start row, goal column, goal row, optimal length) gives the start and goal of
each problem, in the map's column and row; they are placed at their cells' centres.

Examples
--------
>>> grid = parse_map("type octile\nheight 2\nwidth 3\nmap\n.@@\n..@\n", "m.map")
>>> grid.blocked.tolist()
[[False, True, True], [False, False, True]]
>>> blocked_rectangles(grid.blocked)
[(1, 1, 3, 2), (2, 0, 3, 1)]
>>> world = map_world(grid, (0, 1), (0, 0))
>>> world.bounds, world.start, world.goal, len(world.obstacles)
((0.0, 0.0, 3.0, 2.0), (0.5, 0.5), (0.5, 1.5), 2)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pgpp_geo.errors import WorldFileError
from pgpp_geo.geometry.shapes import Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.worldfile import read_text_file
from pgpp_geo.text import shown

__all__ = [
    "BLOCKED",
    "PASSABLE",
    "MapGrid",
    "Scenario",
    "blocked_rectangles",
    "map_world",
    "parse_map",
    "parse_scenarios",
    "read_map",
    "read_scenarios",
]

# The terrain characters: out of bounds, trees and water are obstacles; ground, swamp passable.
BLOCKED = frozenset("@OTW")
PASSABLE = frozenset(".GS")
_BLOCKED_CODES = np.array([ord(c) for c in sorted(BLOCKED)], dtype=np.uint8)
# Largest side a map may have (the largest MovingAI maps are 8192 wide in the street set's
# upscaled versions; 2**15 keeps a grid of 1e9 cells out).
MAX_SIDE = 2**15


@dataclass(frozen=True)
class MapGrid:
    """A MovingAI map read from its file.

    Attributes
    ----------
    name : str
        The file's stem.
    blocked : (height, width) bool
        Row 0 is the file's first row of the map: the top of the world.
    """

    name: str
    blocked: np.ndarray

    @property
    def height(self) -> int:
        """Rows of the map."""
        return int(self.blocked.shape[0])

    @property
    def width(self) -> int:
        """Columns of the map."""
        return int(self.blocked.shape[1])

    @functools.cached_property
    def obstacles(self) -> tuple[Rectangle, ...]:
        """The blocked cells as rectangles (:func:`blocked_rectangles`), ``b0``, ``b1``, ...

        Made once a map: every world of its problems holds the same ones.
        """
        return tuple(
            Rectangle(((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0, y1 - y0), 0.0, id=f"b{k}")
            for k, (x0, y0, x1, y1) in enumerate(blocked_rectangles(self.blocked))
        )

    def cell_centre(self, column: int, row: int) -> tuple[float, float]:
        """The world point at the centre of the cell in ``column``, ``row`` (from the top)."""
        return column + 0.5, self.height - row - 0.5


@dataclass(frozen=True)
class Scenario:
    """One problem of a ``.scen`` file: a start and goal cell on a map, and its optimum.

    Attributes
    ----------
    bucket : int
    map : str
        The map's file name as the scenario names it.
    width, height : int
        The map's size as the scenario gives it.
    start, goal : (2,) int
        Column and row (from the top).
    optimal : float
        The optimal octile length (diagonal moves cost sqrt 2, none cuts a blocked corner).
    """

    bucket: int
    map: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal: float


def _int_field(source: str, key: str, word: str, line: int, low: int, high: int) -> int:
    try:
        value = int(word)
    except ValueError:
        value = None
    if value is None or not low <= value <= high:
        raise WorldFileError(
            source, key, f"must be an int in [{low}, {high}], got {shown(repr(word))}", line
        )
    return value


def parse_map(text: str, source: str = "<map>") -> MapGrid:
    """The map of a ``.map`` file's ``text``; ``source`` names it in errors.

    Raises
    ------
    WorldFileError
        Naming the file, the header key or the map row and column, and what was wrong: a
        missing or repeated header line, a type other than ``octile``, a size out of range,
        a row of the wrong length, a character that is no terrain, too few or too many rows.
    """
    lines = text.splitlines()
    header: dict[str, int | str] = {}
    n = 0
    while n < len(lines):
        words = lines[n].split()
        n += 1
        if not words:
            continue
        key = words[0].lower()
        if key == "map":
            break
        if key not in ("type", "height", "width") or len(words) != 2:
            raise WorldFileError(
                source, "header",
                f"expected 'type octile', 'height H', 'width W' or 'map', got "
                f"{shown(repr(lines[n - 1]))}", n,
            )  # fmt: skip
        if key in header:
            raise WorldFileError(source, key, "given twice", n)
        if key == "type":
            if words[1].lower() != "octile":
                raise WorldFileError(source, "type", f"must be octile, got {shown(words[1])}", n)
            header[key] = "octile"
        else:
            header[key] = _int_field(source, key, words[1], n, 1, MAX_SIDE)
    else:
        raise WorldFileError(source, "map", "missing: the line 'map' before the rows")
    for key in ("height", "width"):
        if key not in header:
            raise WorldFileError(source, key, "missing from the header")
    height, width = int(header["height"]), int(header["width"])
    rows = lines[n : n + height]
    if len(rows) < height or any(not r for r in rows):
        raise WorldFileError(
            source, "map", f"{height} rows expected, got {sum(1 for r in rows if r)}"
        )
    if any(line.strip() for line in lines[n + height :]):
        raise WorldFileError(source, "map", f"more than the {height} rows of the header")
    blocked = np.zeros((height, width), dtype=bool)
    for r, row in enumerate(rows):
        row = row.rstrip("\r")
        if len(row) != width:
            raise WorldFileError(
                source, f"map row {r}", f"{width} characters expected, got {len(row)}", n + r + 1
            )
        unknown = set(row) - BLOCKED - PASSABLE
        if unknown:
            c = min(row.index(ch) for ch in unknown)
            raise WorldFileError(
                source, f"map row {r}",
                f"column {c}: {shown(repr(row[c]))} is no terrain (blocked: @ O T W; "
                "passable: . G S)", n + r + 1,
            )  # fmt: skip
        codes = np.frombuffer(row.encode("latin-1"), dtype=np.uint8)
        blocked[r] = np.isin(codes, _BLOCKED_CODES)
    return MapGrid(Path(source).stem, blocked)


def read_map(path: str | Path) -> MapGrid:
    """:func:`parse_map` of the file at ``path``."""
    return parse_map(read_text_file(path, "a map file"), str(path))


def blocked_rectangles(blocked: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Axis-aligned rectangles ``(x0, y0, x1, y1)``, in world units, covering the blocked cells.

    Their union is the blocked cells exactly: each row's runs of blocked cells, merged
    downwards with the same run (same columns) of the rows below; their interiors are
    disjoint. Ordered by their top row, then column.

    Parameters
    ----------
    blocked : (height, width) bool
        Row 0 at the top.
    """
    height = blocked.shape[0]
    done: list[tuple[int, int, int, int, int]] = []  # (top row, x0, y0, x1, y1)
    # Open rectangles by their column span: (first row, span).
    open_runs: dict[tuple[int, int], int] = {}
    for r in range(height + 1):
        runs: set[tuple[int, int]] = set()
        if r < height:
            row = np.concatenate([[False], blocked[r], [False]])
            edges = np.flatnonzero(row[1:] != row[:-1])
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for span in sorted(set(open_runs) - runs):
            top = open_runs.pop(span)
            # Rows top .. r - 1 are y from height - r to height - top.
            done.append((top, span[0], height - r, span[1], height - top))
        for span in sorted(runs - set(open_runs)):
            open_runs[span] = r
    done.sort()
    return [(c0, y0, c1, y1) for _, c0, y0, c1, y1 in done]


def map_world(
    grid: MapGrid,
    start: tuple[int, int],
    goal: tuple[int, int],
    name: str | None = None,
) -> World:
    """The world of ``grid``, its start and goal at the centres of cells ``start``, ``goal``.

    A cell is (column, row from the top), as ``.scen`` files give them.

    Raises
    ------
    WorldFileError
        For a start or goal off the map or on a blocked cell (the key is ``start`` or
        ``goal``).
    """
    ends = []
    for key, (column, row) in (("start", start), ("goal", goal)):
        if not (0 <= column < grid.width and 0 <= row < grid.height):
            raise WorldFileError(
                grid.name, key,
                f"cell (column {column}, row {row}) is off the {grid.width} x {grid.height} map",
            )  # fmt: skip
        if grid.blocked[row, column]:
            raise WorldFileError(grid.name, key, f"cell (column {column}, row {row}) is blocked")
        ends.append(grid.cell_centre(column, row))
    return World(
        (0.0, 0.0, float(grid.width), float(grid.height)),
        ends[0],
        ends[1],
        grid.obstacles,
        name=name or grid.name,
    )


def parse_scenarios(text: str, source: str = "<scen>") -> list[Scenario]:
    """The problems of a ``.scen`` file's ``text`` (``version 1``: nine fields a line).

    Raises
    ------
    WorldFileError
        Naming the file, the line and the field that is wrong.
    """
    lines = text.splitlines()
    first = next((k for k, line in enumerate(lines) if line.strip()), None)
    if first is None or not lines[first].split()[0].lower() == "version":
        raise WorldFileError(source, "version", "missing: the first line is 'version 1'", 1)
    problems = []
    names = ("bucket", "map", "width", "height", "start column", "start row", "goal column",
             "goal row", "optimal length")  # fmt: skip
    for k, line in enumerate(lines[first + 1 :], start=first + 2):
        if not line.strip():
            continue
        # Tab-separated; a space-separated file (some tools write one) splits the same.
        fields = line.split("\t") if "\t" in line else line.split()
        fields = [f.strip() for f in fields if f.strip()]
        if len(fields) != 9:
            raise WorldFileError(
                source, "problem", f"{len(fields)} fields, expected 9 ({', '.join(names)})", k
            )
        ints = [
            _int_field(source, names[j], fields[j], k, 0, MAX_SIDE) for j in (0, 2, 3, 4, 5, 6, 7)
        ]
        try:
            optimal = float(fields[8])
        except ValueError:
            optimal = math.nan
        if not (math.isfinite(optimal) and optimal >= 0):
            raise WorldFileError(
                source, "optimal length", f"must be a finite number >= 0, got {shown(fields[8])}", k
            )
        bucket, width, height, sc, sr, gc, gr = ints
        problems.append(Scenario(bucket, fields[1], width, height, (sc, sr), (gc, gr), optimal))
    return problems


def read_scenarios(path: str | Path) -> list[Scenario]:
    """:func:`parse_scenarios` of the file at ``path``."""
    return parse_scenarios(read_text_file(path, "a scenario file"), str(path))
