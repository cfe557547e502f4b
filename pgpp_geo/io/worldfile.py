"""World files: load and save TOML (or JSON) planning problems, with precise errors.

The schema is small and fixed (see ``docs/worldfile.md``)::

    name = "circles-1"              # optional, defaults to the file stem
    bounds = [0, 0, 130, 90]        # xmin, ymin, xmax, ymax
    start = [7, 7]
    goal = [110, 71]                # the light source

    [[obstacles]]
    type = "circle"
    id = "1"                        # optional; the index names it otherwise
    center = [40, 40]
    radius = 15

    [[obstacles]]
    type = "rectangle"
    center = [36, 48]
    size = [12, 25]                 # extent along x, along y (before rotation)
    angle = 0                       # degrees counter-clockwise about the centre; optional

Every problem is reported as a :class:`~pgpp_geo.errors.WorldFileError` that names the file,
the key path and what was wrong with the value that came, e.g.
``circles.toml: obstacles[2].radius: must be > 0, got -3``.
"""

from __future__ import annotations

import difflib
import json
import math
import re
import tomllib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from pgpp_geo.errors import GeometryError, WorldFileError
from pgpp_geo.geometry.shapes import Circle, Obstacle, Polygon, Rectangle
from pgpp_geo.geometry.world import World, obstacle_range_problem
from pgpp_geo.io.files import NotARegularFile, atomic_write_text, read_regular_file
from pgpp_geo.limits import bounds_problem, world_size
from pgpp_geo.text import SHOWN_LIMIT, printable

__all__ = [
    "dumps_world",
    "load_world",
    "loads_world",
    "no_duplicate_keys",
    "read_text_file",
    "save_world",
]

TOP_KEYS = ("name", "bounds", "start", "goal", "obstacles")
REQUIRED_TOP_KEYS = ("bounds", "start", "goal")
OBSTACLE_KEYS = {
    "circle": ("type", "id", "center", "radius"),
    "rectangle": ("type", "id", "center", "size", "angle"),
    "polygon": ("type", "id", "vertices"),
}
REQUIRED_OBSTACLE_KEYS = {
    "circle": ("center", "radius"),
    "rectangle": ("center", "size"),
    "polygon": ("vertices",),
}
_TYPES = '"circle", "rectangle" or "polygon"'

# tomllib (Python 3.11) puts the position only in the message text.
_TOML_POSITION = re.compile(r"\s*\(at (?:line (\d+), column (\d+)|end of document)\)\s*$")


def _describe(value: Any) -> str:
    """A value as the user wrote it, with its TOML/JSON type for anything not a number."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return f"{_quoted(value)} (a string)"
    if isinstance(value, list):
        return f"an array of {len(value)} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, dict):
        return "a table"
    if value is None:
        return "null"
    return f"{value!r} (a {type(value).__name__})"


def _quoted(text: str) -> str:
    """A string from the file in double quotes, escaped and cut for a message."""
    if len(text) <= SHOWN_LIMIT:
        return printable(json.dumps(text, ensure_ascii=False))
    head = printable(json.dumps(text[:SHOWN_LIMIT], ensure_ascii=False)[:-1])
    return f'{head}..." ({len(text):,} characters)'


def _key_name(key: str) -> str:
    """A key from the file for a key path: as written when plain, else quoted and cut."""
    if re.fullmatch(r"[A-Za-z0-9_-]{1,80}", key):
        return key
    return _quoted(key)


def _did_you_mean(word: str, known: tuple[str, ...]) -> str:
    """``; did you mean 'x'?`` for the closest of ``known`` to ``word``, else ``""``."""
    # A huge word is not compared: difflib's time grows with its length.
    if len(word) > SHOWN_LIMIT:
        return ""
    close = difflib.get_close_matches(word, known, n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _fmt(x: float) -> str:
    """A number for messages: integral values without a trailing ``.0``."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else repr(float(x))


class _Reader:
    """Validates one parsed document; every check raises with the file and key path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, message: str) -> WorldFileError:
        return WorldFileError(self.source, key, message)

    def check_keys(
        self, table: Mapping[str, Any], allowed: tuple[str, ...], where: str, what: str = ""
    ) -> None:
        for key in table:
            if key not in allowed:
                hint = _did_you_mean(key, allowed)
                path = f"{where}.{_key_name(key)}" if where else _key_name(key)
                raise self.fail(path, f"unknown key{what}{hint} (allowed: {', '.join(allowed)})")

    def number(self, value: Any, key: str) -> float:
        # bool is an int subclass in Python; a world file that says `radius = true` is a typo.
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"must be a number, got {_describe(value)}")
        try:
            x = float(value)
        except OverflowError:  # an integer with hundreds of digits
            raise self.fail(
                key, f"must be a finite number, got an integer of {len(str(abs(value)))} digits"
            ) from None
        if not math.isfinite(x):
            raise self.fail(key, f"must be a finite number, got {value!r}")
        return x

    def positive(self, value: Any, key: str) -> float:
        x = self.number(value, key)
        if x <= 0:
            raise self.fail(key, f"must be > 0, got {_fmt(x)}")
        return x

    def numbers(self, value: Any, key: str, names: tuple[str, ...]) -> tuple[float, ...]:
        shape = f"[{', '.join(names)}]"
        if not isinstance(value, list):
            raise self.fail(
                key, f"must be an array of {len(names)} numbers {shape}, got {_describe(value)}"
            )
        if len(value) != len(names):
            raise self.fail(
                key,
                f"must be an array of {len(names)} numbers {shape}, "
                f"got {len(value)} item{'s' if len(value) != 1 else ''}",
            )
        return tuple(self.number(v, f"{key}[{k}]") for k, v in enumerate(value))

    def text(self, value: Any, key: str) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, got {_describe(value)}")
        return value

    def bounds(self, value: Any) -> tuple[float, float, float, float]:
        b = self.numbers(value, "bounds", ("xmin", "ymin", "xmax", "ymax"))
        for axis, lo, hi in (("x", b[0], b[2]), ("y", b[1], b[3])):
            if lo == hi:
                raise self.fail("bounds", f"empty along {axis}: {axis}min = {axis}max = {_fmt(lo)}")
            if lo > hi:
                raise self.fail(
                    "bounds",
                    f"inverted along {axis}: {axis}min {_fmt(lo)} > {axis}max {_fmt(hi)}",
                )
        return b  # type: ignore[return-value]

    def point(self, value: Any, key: str, bounds: tuple[float, ...]) -> tuple[float, float]:
        p = self.numbers(value, key, ("x", "y"))
        xmin, ymin, xmax, ymax = bounds
        if not (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax):
            raise self.fail(
                key,
                f"must lie inside bounds [{', '.join(_fmt(v) for v in bounds)}], "
                f"got [{_fmt(p[0])}, {_fmt(p[1])}]",
            )
        return p  # type: ignore[return-value]

    def obstacle(self, value: Any, key: str) -> Obstacle:
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, got {_describe(value)}")
        if "type" not in value:
            raise self.fail(f"{key}.type", f"missing (expected {_TYPES})")
        kind = self.text(value["type"], f"{key}.type")
        if kind not in OBSTACLE_KEYS:
            hint = _did_you_mean(kind, tuple(OBSTACLE_KEYS))
            raise self.fail(
                f"{key}.type",
                f"unknown obstacle type {_quoted(kind)}{hint} (expected {_TYPES})",
            )
        self.check_keys(value, OBSTACLE_KEYS[kind], key, f" for a {kind}")
        for required in REQUIRED_OBSTACLE_KEYS[kind]:
            if required not in value:
                raise self.fail(f"{key}.{required}", f"missing (required for a {kind})")
        oid = None
        if "id" in value:
            oid = self.text(value["id"], f"{key}.id")
            if not oid.strip():
                raise self.fail(f"{key}.id", "must be a non-empty string")
        try:
            if kind == "polygon":
                vertices = self.vertices(value["vertices"], f"{key}.vertices")
                return Polygon(vertices, id=oid)
            center = self.numbers(value["center"], f"{key}.center", ("x", "y"))
            if kind == "circle":
                radius = self.positive(value["radius"], f"{key}.radius")
                return Circle(center, radius, id=oid)  # type: ignore[arg-type]
            size = tuple(
                self.positive(v, f"{key}.size[{k}]")
                for k, v in enumerate(self.numbers(value["size"], f"{key}.size", ("x", "y")))
            )
            angle = self.number(value.get("angle", 0.0), f"{key}.angle")
            return Rectangle(center, size, angle, id=oid)  # type: ignore[arg-type]
        except GeometryError as exc:
            # A polygon's ring is checked by the shape (crossings, no area, repeats); its
            # message leads with the field, which joins the key path. For the other shapes the
            # checks above catch everything; the key path is kept for a rule they do not know.
            field, _, message = str(exc).partition(": ")
            if kind == "polygon" and field.startswith("vertices") and message:
                raise self.fail(f"{key}.{field}", message) from exc
            raise self.fail(key, str(exc)) from exc

    def vertices(self, value: Any, key: str) -> list[tuple[float, ...]]:
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of [x, y] vertices, got {_describe(value)}")
        if len(value) < 3:
            raise self.fail(
                key,
                f"must be an array of at least 3 [x, y] vertices, got {len(value)} "
                f"item{'s' if len(value) != 1 else ''}",
            )
        return [self.numbers(v, f"{key}[{k}]", ("x", "y")) for k, v in enumerate(value)]

    def world(self, data: Any, default_name: str, require_free_endpoints: bool) -> World:
        if not isinstance(data, dict):
            raise self.fail("", f"the document must be a table of keys, got {_describe(data)}")
        self.check_keys(data, TOP_KEYS, "")
        for required in REQUIRED_TOP_KEYS:
            if required not in data:
                raise self.fail(required, "missing (required)")
        name = self.text(data["name"], "name") if "name" in data else default_name
        bounds = self.bounds(data["bounds"])
        problem = bounds_problem(bounds)
        if problem:
            raise self.fail("bounds", problem)
        size = world_size(bounds)
        start = self.point(data["start"], "start", bounds)
        goal = self.point(data["goal"], "goal", bounds)
        raw = data.get("obstacles", [])
        if not isinstance(raw, list):
            raise self.fail(
                "obstacles", f"must be an array of tables ([[obstacles]]), got {_describe(raw)}"
            )
        obstacles = tuple(self.obstacle(o, f"obstacles[{k}]") for k, o in enumerate(raw))
        for k, o in enumerate(obstacles):
            found = obstacle_range_problem(o, size)
            if found:
                field = _file_vertex(found[0], o, raw[k])
                raise self.fail(f"obstacles[{k}].{field}", found[1])
        seen: dict[str, int] = {}
        for k, o in enumerate(obstacles):
            oid = o.id if o.id is not None else str(k)
            if oid in seen:
                j = seen[oid]
                if o.id is None:
                    raise self.fail(
                        f"obstacles[{k}]",
                        f"has no id, and its index name {_quoted(oid)} is already the id of "
                        f"obstacles[{j}]; give it an id",
                    )
                how = (
                    "has the same id" if obstacles[j].id is not None else "is named so by its index"
                )
                raise self.fail(
                    f"obstacles[{k}].id", f"duplicate id {_quoted(oid)} (obstacles[{j}] {how})"
                )
            seen[oid] = k
        try:
            world = World(bounds, start, goal, obstacles, name=name)
        except GeometryError as exc:
            raise self.fail("", str(exc)) from exc
        if require_free_endpoints:
            for key, p in (("start", world.start), ("goal", world.goal)):
                inside = world.obstacles_containing(p)
                if inside:
                    k = world.obstacle_ids.index(inside[0])
                    raise self.fail(
                        key,
                        f"[{_fmt(p[0])}, {_fmt(p[1])}] lies inside or on the edge of obstacle "
                        f"{_quoted(inside[0])} (obstacles[{k}], a {world.obstacles[k].kind})",
                    )
        return world


def _file_vertex(field: str, o: Obstacle, table: dict[str, Any]) -> str:
    """``field`` with a polygon's vertex index as the file counts it.

    The shape's index counts its normalised ring (repeats dropped, maybe reversed).
    """
    m = re.fullmatch(r"vertices\[(\d+)\](.*)", field)
    if not isinstance(o, Polygon) or m is None:
        return field
    vertex = o.vertices[int(m.group(1))]
    k = next(k for k, v in enumerate(table["vertices"]) if (float(v[0]), float(v[1])) == vertex)
    return f"vertices[{k}]{m.group(2)}"


def no_duplicate_keys(
    error: Callable[[str], Exception],
) -> Callable[[list[tuple[str, Any]]], dict[str, Any]]:
    """A ``json.loads`` ``object_pairs_hook`` that raises ``error(key)`` at a repeated key.

    JSON silently keeps the last of two equal keys; TOML rejects them, so world files in
    JSON do too, and path files with them.
    """

    def hook(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in pairs:
            if key in out:
                raise error(key)
            out[key] = value
        return out

    return hook


def _parse(text: str, source: str, fmt: str) -> Any:
    try:
        return _parse_text(text, source, fmt)
    except RecursionError:
        # Both parsers recurse once per nesting level; a world file needs four (the document,
        # the obstacles array, an obstacle, its centre).
        raise WorldFileError(
            source, "", f"{fmt.upper()} nested too deeply (a world file needs 4 levels)"
        ) from None


def _parse_text(text: str, source: str, fmt: str) -> Any:
    if fmt == "toml":
        try:
            return tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            message = str(exc)
            m = _TOML_POSITION.search(message)
            line = None
            if m:
                message = message[: m.start()]
                if m.group(1):
                    line = int(m.group(1))
                    message = f"{message} (column {m.group(2)})"
                else:
                    line = text.count("\n") + 1
                    message = f"{message} (at end of document)"
            raise WorldFileError(source, "", f"TOML syntax: {message}", line=line) from exc
        except ValueError as exc:  # e.g. an integer beyond Python's 4300-digit limit
            raise WorldFileError(source, "", f"cannot parse: {exc}") from exc
    if fmt == "json":
        try:
            hook = no_duplicate_keys(
                lambda key: WorldFileError(source, _key_name(key), "duplicate key")
            )
            return json.loads(text, object_pairs_hook=hook)
        except json.JSONDecodeError as exc:
            raise WorldFileError(
                source, "", f"JSON syntax: {exc.msg} (column {exc.colno})", line=exc.lineno
            ) from exc
        except WorldFileError:
            raise
        except ValueError as exc:  # e.g. an integer beyond Python's 4300-digit limit
            raise WorldFileError(source, "", f"cannot parse: {exc}") from exc
    raise ValueError(f"fmt: expected 'toml' or 'json', got {fmt!r}")


def _format_of(path: Path) -> str:
    return "json" if path.suffix.lower() == ".json" else "toml"


def loads_world(
    text: str,
    *,
    source: str = "<string>",
    fmt: str = "toml",
    require_free_endpoints: bool = True,
) -> World:
    r"""Parse a world from TOML or JSON text.

    Parameters
    ----------
    text : str
        The document.
    source : str
        Name used in error messages (and, without a ``name`` key, the world's name is
        the stem of ``source``).
    fmt : {"toml", "json"}
    require_free_endpoints : bool
        Reject a start or goal inside an obstacle (closed shapes: on the boundary counts).

    Returns
    -------
    World

    Raises
    ------
    WorldFileError
        For any syntax or schema problem, naming ``source`` and the key path.

    Examples
    --------
    >>> w = loads_world('bounds = [0, 0, 10, 10]\nstart = [1, 1]\ngoal = [9, 9]')
    >>> w.bounds, len(w.obstacles)
    ((0.0, 0.0, 10.0, 10.0), 0)
    """
    # A byte order mark is not part of the document (Windows editors write one).
    text = text.removeprefix("\ufeff")
    data = _parse(text, source, fmt)
    return _Reader(source).world(data, Path(source).stem, require_free_endpoints)


def load_world(path: str | Path, *, require_free_endpoints: bool = True) -> World:
    """Read a world file: JSON for a ``.json`` extension, TOML otherwise.

    Parameters
    ----------
    path : str or Path
    require_free_endpoints : bool
        Reject a start or goal inside an obstacle.

    Returns
    -------
    World
        Named after the file's ``name`` key, or its stem.

    Raises
    ------
    WorldFileError
        For a missing, unreadable or non-UTF-8 file and every syntax or schema problem.
    """
    p = Path(path)
    text = read_text_file(p, "a world file")
    return loads_world(
        text, source=str(path), fmt=_format_of(p), require_free_endpoints=require_free_endpoints
    )


def read_text_file(path: str | Path, what: str) -> str:
    """The UTF-8 text of the regular file at ``path``.

    ``what`` names the file's kind in the message for a folder (``"a world file"``).

    Raises
    ------
    WorldFileError
        Naming the file: missing, a folder, not a regular file (a FIFO would block),
        unreadable, or not UTF-8 (with the byte, its offset and line).
    """
    source = str(path)
    try:
        raw = read_regular_file(path)
    except FileNotFoundError as exc:
        raise WorldFileError(source, "", "no such file") from exc
    except IsADirectoryError as exc:
        raise WorldFileError(source, "", f"is a directory, not {what}") from exc
    except NotARegularFile as exc:
        raise WorldFileError(source, "", f"is {exc.kind}, not a regular file") from exc
    except OSError as exc:
        raise WorldFileError(source, "", f"cannot read: {exc.strerror or exc}") from exc
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise WorldFileError(
            source,
            "",
            f"not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})",
            line=line,
        ) from exc


def _number_out(x: float) -> int | float:
    # Integral values are written as integers for readable files; float(int) gives back the
    # same float. -0.0 and large values stay floats so the round trip stays exact.
    if x.is_integer() and abs(x) < 2**53 and not (x == 0.0 and math.copysign(1.0, x) < 0):
        return int(x)
    return x


def _to_document(world: World) -> dict[str, Any]:
    def pair(p: Sequence[float]) -> list[int | float]:
        return [_number_out(v) for v in p]

    obstacles: list[dict[str, Any]] = []
    for o in world.obstacles:
        entry: dict[str, Any] = {"type": o.kind}
        if o.id is not None:
            entry["id"] = o.id
        if isinstance(o, Polygon):
            entry["vertices"] = [pair(v) for v in o.vertices]
            obstacles.append(entry)
            continue
        entry["center"] = pair(o.center)
        if isinstance(o, Circle):
            entry["radius"] = _number_out(o.radius)
        else:
            entry["size"] = pair(o.size)
            entry["angle"] = _number_out(o.angle)
        obstacles.append(entry)
    return {
        "name": world.name,
        "bounds": pair(world.bounds),
        "start": pair(world.start),
        "goal": pair(world.goal),
        "obstacles": obstacles,
    }


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        # json.dumps escapes exactly what a TOML basic string needs except DEL (U+007F).
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def dumps_world(world: World, fmt: str = "toml") -> str:
    """A world as TOML or JSON text that :func:`loads_world` reads back equal.

    Parameters
    ----------
    world : World
    fmt : {"toml", "json"}

    Returns
    -------
    str
        The document, ending with a newline.
    """
    doc = _to_document(world)
    if fmt == "json":
        # One line per key and per obstacle: diffable, and short arrays stay on one line.
        def js(value: Any) -> str:
            return json.dumps(value, ensure_ascii=False)

        head = [f"  {js(key)}: {js(doc[key])}," for key in ("name", "bounds", "start", "goal")]
        body = ",\n".join(f"    {js(entry)}" for entry in doc["obstacles"])
        tail = f'  "obstacles": [\n{body}\n  ]' if body else '  "obstacles": []'
        return "{\n" + "\n".join(head) + "\n" + tail + "\n}\n"
    if fmt != "toml":
        raise ValueError(f"fmt: expected 'toml' or 'json', got {fmt!r}")
    lines = [f"{key} = {_toml_value(doc[key])}" for key in ("name", "bounds", "start", "goal")]
    for entry in doc["obstacles"]:
        lines += ["", "[[obstacles]]"]
        lines += [f"{key} = {_toml_value(value)}" for key, value in entry.items()]
    return "\n".join(lines) + "\n"


def save_world(world: World, path: str | Path) -> None:
    """Write ``world`` to ``path``: JSON for a ``.json`` extension, TOML otherwise (UTF-8).

    Atomically (:func:`~pgpp_geo.io.files.atomic_write_text`): an interrupt leaves the old
    file or the new one, never part of it.
    """
    p = Path(path)
    atomic_write_text(p, dumps_world(world, _format_of(p)))
