"""docs/architecture.md held against the code: every module named, the floors obeyed, no
import circle, at most eight modules beside the sub-packages."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pgpp_geo"
DOC = ROOT / "docs" / "architecture.md"

# The floors of docs/architecture.md: a module imports only from its floor or below.
FLOORS = {
    "errors": 0, "_version": 0, "text": 0, "limits": 0, "signals": 0, "compiled": 0,
    "geometry": 1,
    "io": 2, "planning": 2,
    "pgpp": 3, "baselines": 3, "recording": 3,
    "experiments": 4,
    "cli": 5, "__main__": 5, "": 5,
}  # fmt: skip
# Rooms of one floor that must not import each other.
APART = {"pgpp", "baselines", "recording"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _room(module: str) -> str:
    """The sub-package or top-level module ``module`` belongs to ("" for the package)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def runtime_imports(path: Path) -> set[str]:
    """The package's modules ``path`` imports when it runs: module level and inside functions,
    not under ``if TYPE_CHECKING:`` (type hints only)."""
    found: set[str] = set()

    def visit(nodes: list[ast.stmt]) -> None:
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                visit(node.orelse)
                continue
            if isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module:
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    found.add(full if full in MODULES else node.module)
            visit([c for c in ast.iter_child_nodes(node) if isinstance(c, ast.stmt)])

    visit(ast.parse(path.read_text()).body)
    return {m for m in found if m in MODULES}


GRAPH = {module: runtime_imports(path) for module, path in MODULES.items()}


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), and self-imports."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in graph[v]:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return cycles


def test_no_import_runs_in_a_circle() -> None:
    assert import_cycles(GRAPH) == []


def test_the_cycle_finder_finds_one() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(graph) == [["a", "b", "c"]]


@pytest.mark.parametrize("module", sorted(GRAPH))
def test_imports_go_down_the_floors(module: str) -> None:
    room = _room(module)
    floor = FLOORS[room]
    wrong = sorted(
        target
        for target in GRAPH[module]
        if FLOORS[_room(target)] > floor
        or (_room(target) != room and {room, _room(target)} <= APART)
    )
    assert wrong == [], f"{module} imports from a floor above, or a room apart: {wrong}"


def test_every_room_has_a_floor() -> None:
    assert {_room(m) for m in MODULES} == set(FLOORS)


def test_the_package_holds_at_most_eight_modules_beside_its_sub_packages() -> None:
    assert len(list(PACKAGE.glob("*.py"))) <= 8


def test_the_algorithm_imports_neither_fcl_nor_the_viewer() -> None:
    for module, targets in GRAPH.items():
        if _room(module) == "pgpp":
            assert "pgpp_geo.geometry.collision" not in targets, module
            text = MODULES[module].read_text()
            assert not re.search(r"^\s*(import fcl|import rerun|from rerun)", text, re.M), module


def test_every_module_is_named_in_the_architecture_doc() -> None:
    doc = DOC.read_text()
    named = set(re.findall(r"`([a-z_]+(?:/[a-z_]+)?\.py)`", doc))
    every = {p.relative_to(PACKAGE).as_posix() for p in MODULES.values()}
    # A sub-package's __init__ is its floor's row.
    modules = {m for m in every if not m.endswith("/__init__.py")}
    assert sorted(modules - named) == []
    # And no module the code no longer has (a short name is a module's file name).
    short = {m.rsplit("/", 1)[-1] for m in every}
    assert sorted(n for n in named if n not in every and n not in short) == []
