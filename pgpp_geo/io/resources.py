"""The world files shipped inside the package, found with :mod:`importlib.resources`.

``worlds/`` at the top of the source tree is a link to ``pgpp_geo/worlds/``: one copy of
each file, readable in the tree and installed with the wheel.

Examples
--------
>>> [p.name for p in world_files("paper")][:2]
['circles-1.toml', 'circles-2.toml']
>>> world_file("paper/combination").name
'combination.toml'
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from pgpp_geo.errors import ParameterError

__all__ = ["FAMILIES", "PAPER_WORLDS", "world_file", "world_files", "worlds_folder"]

# The packaged families: folder name -> what it holds.
FAMILIES = {
    "paper": "the five maps of the paper's Section 4",
    "more": "a walled-in goal, a narrow gap, rotated obstacles, polygons",
}

# The paper's five maps, in the order of its Tables 2-6.
PAPER_WORLDS = ("circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination")

# What a world file ends with (the rest of a folder, a README, is not a world).
_SUFFIXES = (".toml", ".json")


def worlds_folder(family: str) -> Path:
    """The installed folder of a packaged family (``paper``, ``more``).

    Raises
    ------
    ParameterError
        For an unknown family, or a package installed without its worlds.
    """
    if family not in FAMILIES:
        raise ParameterError(f"worlds: unknown family {family!r}; known: {', '.join(FAMILIES)}")
    # A wheel or an editable install is a folder on disk; no zip import is supported.
    folder = Path(str(resources.files("pgpp_geo") / "worlds" / family))
    if not folder.is_dir():
        raise ParameterError(
            f"worlds: the package has no {family}/ worlds at {folder} (an install without "
            "its package data); reinstall pgpp_geo"
        )
    return folder


def world_files(family: str) -> list[Path]:
    """The world files of a packaged family, paper maps in the paper's order, others sorted."""
    folder = worlds_folder(family)
    if family == "paper":
        files = [folder / f"{name}.toml" for name in PAPER_WORLDS]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise ParameterError(f"worlds: the packaged paper maps lack {missing}")
        return files
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in _SUFFIXES)


def world_file(name: str) -> Path:
    """One packaged world by ``family/name`` (``paper/circles-1``; the suffix is optional).

    Raises
    ------
    ParameterError
        When there is no such packaged world; the message lists those of the family.
    """
    family, sep, stem = name.partition("/")
    if not sep or not stem:
        raise ParameterError(f"world: expected FAMILY/NAME such as paper/circles-1, got {name!r}")
    files = world_files(family)
    for f in files:
        if stem in (f.stem, f.name):
            return f
    known = ", ".join(f"{family}/{f.stem}" for f in files)
    raise ParameterError(f"world: no packaged world {name!r}; known: {known}")
