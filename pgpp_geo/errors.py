"""Exceptions raised for bad input; a plan that fails is a returned status, never one of these."""

from __future__ import annotations

import os

__all__ = [
    "GeometryError",
    "PGPPError",
    "ParameterError",
    "PathFileError",
    "PlotError",
    "RecordingError",
    "WorldFileError",
]


class PGPPError(Exception):
    """Root of every error this package raises on purpose."""


class GeometryError(PGPPError, ValueError):
    """A shape or world built in Python with impossible values (negative radius, ...)."""


class ParameterError(PGPPError, ValueError):
    """A planner parameter outside its documented range."""


class WorldFileError(PGPPError, ValueError):
    """A world file that cannot be read: names the file, the key path and the problem.

    Parameters
    ----------
    file : str
        The file as the user named it.
    key : str
        Key path inside the file, e.g. ``obstacles[2].radius``; empty for the whole file.
    message : str
        What was wrong, with the value that came.
    line : int, optional
        Line number for syntax errors.
    """

    def __init__(self, file: str, key: str, message: str, line: int | None = None) -> None:
        self.file = str(file)
        self.key = key
        self.message = message
        self.line = line
        where = self.file if line is None else f"{self.file}:{line}"
        super().__init__(f"{where}: {key}: {message}" if key else f"{where}: {message}")


class PathFileError(PGPPError, ValueError):
    """A path file (CSV or JSON polyline) that cannot be read."""


class PlotError(PGPPError, RuntimeError):
    """A picture that cannot be drawn or written; the plan it shows is not affected."""


class RecordingError(PGPPError, OSError):
    """A recording that cannot be written (bad directory, no permission, full disk, no display).

    Attributes
    ----------
    path : str or None
        The target file, when the recording goes to one.
    """

    def __init__(self, message: str, path: str | os.PathLike | None = None) -> None:
        self.path = None if path is None else str(path)
        super().__init__(message)
