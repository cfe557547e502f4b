"""Read and write path files: CSV (``x,y`` per line) or JSON (``{"path": [[x, y], ...]}``).

CSV: one point per line, two comma-separated numbers; an optional first line ``x,y``;
blank lines and ``#`` comments (whole line or trailing) are ignored. JSON: an object with a
``path`` list of ``[x, y]`` pairs (other keys are kept by the writer and ignored by the
reader), or a bare list of pairs. The format follows the suffix (``.csv``, ``.json``);
another suffix is read as JSON when the text starts with ``{`` or ``[``, as CSV otherwise.

Examples
--------
>>> import tempfile, pathlib
>>> f = pathlib.Path(tempfile.mkdtemp()) / "p.csv"
>>> save_path_csv(f, [[0, 0], [1.5, 2]])
>>> load_path(f).tolist()
[[0.0, 0.0], [1.5, 2.0]]
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from pgpp_geo.errors import PathFileError
from pgpp_geo.io.files import NotARegularFile, read_regular_file
from pgpp_geo.io.worldfile import no_duplicate_keys
from pgpp_geo.text import shown

__all__ = ["load_path", "save_path_csv", "save_path_json"]


def _fail(file: str | os.PathLike[str], where: str, message: str) -> PathFileError:
    return PathFileError(f"{file}: {where}: {message}" if where else f"{file}: {message}")


def _parse_csv(file: str | os.PathLike[str], text: str) -> np.ndarray:
    rows: list[tuple[float, float]] = []
    seen_data = False
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = [f.strip() for f in line.split(",")]
        if not seen_data and [f.lower() for f in fields] == ["x", "y"]:
            seen_data = True
            continue
        seen_data = True
        where = f"line {number}"
        if len(fields) != 2:
            raise _fail(
                file, where, f"expected 2 columns 'x,y', got {len(fields)}: {shown(repr(line))}"
            )
        values = []
        for name, field in zip("xy", fields, strict=True):
            try:
                value = float(field)
            except ValueError:
                raise _fail(
                    file, where, f"{name}: expected a number, got {shown(repr(field))}"
                ) from None
            if not math.isfinite(value):
                raise _fail(file, where, f"{name}: must be finite, got {shown(repr(field))}")
            values.append(value)
        rows.append((values[0], values[1]))
    if not rows:
        raise _fail(file, "", "no points (expected lines 'x,y')")
    return np.array(rows, dtype=float)


def _parse_json(file: str | os.PathLike[str], text: str) -> np.ndarray:
    try:
        hook = no_duplicate_keys(lambda key: _fail(file, shown(key), "duplicate key"))
        doc = json.loads(text, object_pairs_hook=hook)
    except json.JSONDecodeError as exc:
        raise _fail(file, f"line {exc.lineno}", f"invalid JSON: {exc.msg}") from None
    except RecursionError:
        raise _fail(file, "", "JSON nested too deeply (a path file needs 3 levels)") from None
    except ValueError as exc:  # an integer beyond Python's 4300-digit limit
        if isinstance(exc, PathFileError):
            raise
        raise _fail(file, "", f"cannot parse: {exc}") from None
    key = "path"
    if isinstance(doc, dict):
        if "path" not in doc:
            keys = sorted(doc)
            listed = ", ".join(shown(repr(k)) for k in keys[:10])
            more = f" and {len(keys) - 10:,} more" if len(keys) > 10 else ""
            raise _fail(file, "", f"expected a 'path' key, got keys [{listed}]{more}")
        points = doc["path"]
    else:
        key, points = "", doc
    if not isinstance(points, list):
        raise _fail(file, key, f"expected a list of [x, y] pairs, got {type(points).__name__}")
    if not points:
        raise _fail(file, key, "no points (expected a list of [x, y] pairs)")
    rows = []
    for k, pair in enumerate(points):
        where = f"{key}[{k}]"
        if not isinstance(pair, list) or len(pair) != 2:
            raise _fail(file, where, f"expected a pair [x, y], got {_brief(pair)}")
        values = []
        for j, value in enumerate(pair):
            # bool is an int subclass in Python; true/false in a path is a mistake.
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise _fail(file, f"{where}[{j}]", f"expected a number, got {_brief(value)}")
            try:
                x = float(value)
            except OverflowError:  # an integer of hundreds of digits
                digits = len(str(abs(value)))
                raise _fail(
                    file, f"{where}[{j}]", f"must be finite, got an integer of {digits} digits"
                ) from None
            if not math.isfinite(x):
                raise _fail(file, f"{where}[{j}]", f"must be finite, got {value!r}")
            values.append(x)
        rows.append((values[0], values[1]))
    return np.array(rows, dtype=float)


def _brief(value: Any) -> str:
    """A JSON value for a message: short ones as written, long ones cut."""
    if isinstance(value, list):
        if len(value) <= 4 and not any(isinstance(v, list | dict) for v in value):
            return shown(repr(value))
        return f"a list of {len(value):,} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, dict):
        return f"an object of {len(value):,} key{'s' if len(value) != 1 else ''}"
    return shown(repr(value))


def load_path(path: str | os.PathLike[str]) -> np.ndarray:
    """Read a path file.

    Parameters
    ----------
    path : str or PathLike
        ``.csv`` or ``.json`` file (another suffix is sniffed from its first character).

    Returns
    -------
    (n, 2) float
        The points in file order, n >= 1.

    Raises
    ------
    PathFileError
        Naming the file, the line (CSV) or key (JSON) and the problem: non-numeric or
        non-finite value (an integer too large for a float included), wrong column count,
        no points, invalid or too deeply nested JSON, a duplicate key, not UTF-8, not a
        regular file (a FIFO or a device, refused before reading: it could block).
    OSError
        The file cannot be read.
    """
    try:
        text = read_regular_file(path).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _fail(path, "", f"not UTF-8 text (byte {exc.start}): {exc.reason}") from None
    except NotARegularFile as exc:
        raise _fail(path, "", f"is {exc.kind}, not a regular file") from None
    # A byte order mark is not part of the text (Windows editors write one).
    text = text.removeprefix("\ufeff")
    suffix = Path(path).suffix.lower()
    if suffix == ".json" or (suffix != ".csv" and text.lstrip()[:1] in ("{", "[")):
        return _parse_json(path, text)
    return _parse_csv(path, text)


def _checked(file: str | os.PathLike[str], points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0:
        raise _fail(file, "", f"points: expected an (n, 2) array with n >= 1, got {p.shape}")
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise _fail(file, "", f"points[{bad}]: must be finite, got {p[bad].tolist()}")
    return p


def save_path_csv(path: str | os.PathLike[str], points: np.ndarray) -> None:
    """Write ``points`` (n, 2) float as CSV with an ``x,y`` header (exact round trip)."""
    p = _checked(path, points)
    # repr() of a float is the shortest string that reads back to the same float.
    lines = ["x,y", *(f"{x!r},{y!r}" for x, y in p.tolist())]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def save_path_json(path: str | os.PathLike[str], points: np.ndarray, /, **extra: Any) -> None:
    """Write ``{"path": points, **extra}`` as JSON; ``extra`` must be JSON-serialisable.

    Parameters
    ----------
    path : str or PathLike
    points : (n, 2) float
    **extra
        More top-level keys (planner, seed, length, ...); ``path`` is reserved.
    """
    if "path" in extra:
        raise _fail(path, "path", "reserved for the points; pass them as `points`")
    p = _checked(path, points)
    doc = {"path": p.tolist(), **extra}
    Path(path).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
