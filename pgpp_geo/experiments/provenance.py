"""Provenance of a plan, so that two configurations can be told apart and a plan re-run.

It is the world file's hash, the planner, every option value, the seed and the package version.

A world travels as a :class:`WorldSource` (its file's text and hash), never as a
:class:`~pgpp_geo.geometry.world.World` with its caches. :func:`planner_settings` resolves
a planner's options to every value it plans with (the fields of its spec's parameter set,
or the keyword options of its signature, defaults filled in), and :func:`planner_call`
turns those back into the planner's keywords, so that
``planner_call(name, planner_settings(name, options))`` plans exactly as ``options`` does.

Examples
--------
>>> s = planner_settings("astar8", {"cell_size": 0.5})
>>> s["cell_size"], s["corner_cutting"]
(0.5, True)
>>> settings_key("astar8", s, None) == settings_key("astar8", dict(s), None)
True
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pgpp_geo._version import __version__
from pgpp_geo.errors import ParameterError, WorldFileError
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.registry import planner_spec

__all__ = [
    "WorldSource",
    "load_replay",
    "machine",
    "planner_call",
    "planner_settings",
    "provenance",
    "settings_json",
    "settings_key",
    "world_sha256",
]


def world_sha256(text: str) -> str:
    """SHA-256 (hex) of a world file's text, as UTF-8 bytes."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class WorldSource:
    """A world as it travels to a worker: its file's text, not an object with caches.

    Attributes
    ----------
    path : str
        The file it was read from (as given); for a world made in memory, the name it
        would be saved under.
    text : str
        The file's contents.
    fmt : {"toml", "json"}
    sha256 : str
        :func:`world_sha256` of ``text``.
    """

    path: str
    text: str
    fmt: str
    sha256: str

    @classmethod
    def read(cls, path: str | Path) -> WorldSource:
        """The world file at ``path`` (JSON for ``.json``, TOML otherwise).

        Raises
        ------
        WorldFileError
            For a missing, unreadable or non-UTF-8 file.
        """
        p = Path(path)
        try:
            text = p.read_bytes().decode("utf-8")
        except FileNotFoundError as exc:
            raise WorldFileError(str(path), "", "no such file") from exc
        except UnicodeDecodeError as exc:
            raise WorldFileError(str(path), "", "not UTF-8 text") from exc
        except OSError as exc:
            raise WorldFileError(str(path), "", f"cannot read: {exc.strerror or exc}") from exc
        fmt = "json" if p.suffix.lower() == ".json" else "toml"
        return cls(str(path), text, fmt, world_sha256(text))

    @classmethod
    def of_world(cls, world: World, path: str = "") -> WorldSource:
        """A world made in memory, as the TOML text of :func:`~pgpp_geo.io.worldfile.save_world`.

        ``path``: where it is, or would be, saved.
        """
        from pgpp_geo.io.worldfile import dumps_world

        text = dumps_world(world, "toml")
        return cls(path or f"{world.name or 'world'}.toml", text, "toml", world_sha256(text))

    def load(self, *, require_free_endpoints: bool = False) -> World:
        """Parse the text (errors name :attr:`path`); the name defaults to its stem."""
        from pgpp_geo.io.worldfile import loads_world

        return loads_world(
            self.text,
            source=self.path,
            fmt=self.fmt,
            require_free_endpoints=require_free_endpoints,
        )


def planner_settings(
    name: str, options: Mapping[str, Any] | None = None, max_iterations: int | None = None
) -> dict[str, Any]:
    """Every value ``name`` plans with, given ``options`` (its keyword options).

    The :meth:`~pgpp_geo.planning.registry.PlannerSpec.settings` of its spec.

    Parameters
    ----------
    name : str
        Registry name.
    options : mapping, optional
        A planner with a parameter set (PGPP): ``params`` and/or field overrides; the
        others: their keyword options.
    max_iterations : int, optional
        The plan's budget, folded into a parameter set that holds it (PGPP's).

    Returns
    -------
    dict
        Every field of the parameter set (``preset_name`` included), or every keyword option
        of the planner's signature but ``seed``, ``max_iterations`` and ``recorder``,
        defaults filled in. JSON-ready.

    Raises
    ------
    ParameterError
        For an unknown planner or option.
    """
    return planner_spec(name).settings(options, max_iterations)


def planner_call(name: str, settings: Mapping[str, Any]) -> dict[str, Any]:
    """The planner's keyword options that plan with ``settings`` (:func:`planner_settings`)."""
    return planner_spec(name).call_options(settings)


def settings_json(settings: Mapping[str, Any]) -> str:
    """``settings`` as one line of JSON with sorted keys (a ``runs.csv`` cell)."""
    return json.dumps(dict(settings), sort_keys=True, separators=(",", ":"))


def settings_key(name: str, settings: Mapping[str, Any], max_iterations: int | None) -> str:
    """A short hash naming one configuration: the planner, every setting and the budget."""
    text = json.dumps([name, settings_json(settings), max_iterations])
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def provenance(
    source: WorldSource,
    world: World,
    planner: str,
    settings: Mapping[str, Any],
    seed: int | None,
    max_iterations: int | None,
) -> dict[str, Any]:
    """What ``result.json`` records of the run, enough to re-run it (:func:`load_replay`).

    Returns
    -------
    dict
        ``planner``, ``preset`` (PGPP's, else empty), ``settings`` (every value),
        ``config`` (:func:`settings_key`), ``seed``, ``max_iterations``, ``version`` (of
        pgpp_geo) and ``world`` (``name``, ``file`` as given, ``path`` resolved,
        ``sha256``).
    """
    return {
        "planner": planner,
        "preset": planner_spec(planner).preset_of(settings),
        "settings": dict(settings),
        "config": settings_key(planner, settings, max_iterations),
        "seed": seed,
        "max_iterations": max_iterations,
        "version": __version__,
        "world": {
            "name": world.name,
            "file": source.path,
            "path": str(Path(source.path).resolve()),
            "sha256": source.sha256,
        },
    }


@dataclass(frozen=True)
class Replay:
    """A ``result.json`` read back: how to plan it again, and what it gave."""

    world_file: str
    planner: str
    settings: dict[str, Any]
    seed: int | None
    max_iterations: int | None
    path: np.ndarray  # (n, 2) float: the recorded path


def load_replay(result_file: str | Path, world_file: str | Path | None = None) -> Replay:
    """Read ``result_file`` (a ``result.json`` with provenance) to re-run it exactly.

    Parameters
    ----------
    result_file : str or Path
    world_file : str or Path, optional
        The world to plan on; default the recorded one (its resolved path, else the path
        as given). Its SHA-256 must be the recorded one.

    Raises
    ------
    ParameterError
        For a file that is not JSON, has no provenance, or whose world file is missing or
        has changed (the hashes differ).
    """
    source = str(result_file)
    try:
        data = json.loads(Path(result_file).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(f"--replay {source}: cannot read a result.json: {exc}") from None
    prov = data.get("provenance") if isinstance(data, dict) else None
    if not isinstance(prov, dict) or not isinstance(prov.get("world"), dict):
        raise ParameterError(
            f"--replay {source}: no provenance (written by pgpp_geo before 0.2, or not a "
            "result.json of `pgpp plan --out`)"
        )
    recorded = prov["world"]
    if world_file is None:
        candidates = [recorded.get("path"), recorded.get("file")]
        world_file = next((c for c in candidates if c and Path(c).is_file()), None)
        if world_file is None:
            raise ParameterError(
                f"--replay {source}: the recorded world file {recorded.get('path')!r} is not "
                "there; name the world file (pgpp plan WORLD --replay RESULT.json)"
            )
    actual = WorldSource.read(world_file).sha256
    if actual != recorded.get("sha256"):
        raise ParameterError(
            f"--replay {source}: world file {world_file} has SHA-256 {actual[:12]}..., the "
            f"result was planned on {str(recorded.get('sha256'))[:12]}...: not the same world"
        )
    path = np.asarray(data.get("path") or [], dtype=float).reshape(-1, 2)
    return Replay(
        str(world_file),
        str(prov["planner"]),
        dict(prov.get("settings") or {}),
        prov.get("seed"),
        prov.get("max_iterations"),
        path,
    )


# The distributions whose versions a run records (RunRecord column -> distribution).
_VERSIONS = {
    "numpy": "numpy",
    "numba": "numba",
    "shapely": "shapely",
    "fcl": "python-fcl",
    "ompl": "ompl",
}
_MACHINE: dict[str, str] = {}


def _cpu_model() -> str:
    import platform

    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.lower().startswith(("model name", "hardware", "cpu model")):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict[str, str]:
    """What a run's row records of the machine.

    ``host``, ``cpu`` (model), and the versions of ``python``, ``numpy``, ``numba``,
    ``shapely``, ``fcl`` and ``ompl`` (empty when not installed); read once per process,
    without importing the packages.

    Examples
    --------
    >>> m = machine()
    >>> sorted(m) == sorted(["host", "cpu", "python", *_VERSIONS])
    True
    """
    if not _MACHINE:
        import platform
        import socket
        from importlib import metadata

        found = {"host": socket.gethostname(), "cpu": _cpu_model()}
        found["python"] = platform.python_version()
        for column, distribution in _VERSIONS.items():
            try:
                found[column] = metadata.version(distribution)
            except metadata.PackageNotFoundError:
                found[column] = ""
        _MACHINE.update(found)
    return dict(_MACHINE)
