"""A planner is described once, by its spec: a new one is one module plus one registry entry.

The new planner here has what PGPP has and the comparators lack (a parameter set with
presets, summary lines) and what the comparators have (it is deterministic), so that every
consumer that reads specs (the command, replay, provenance, bench, sweep) is exercised on a
planner none of them names.
"""

from __future__ import annotations

import ast
import csv
import json
from pathlib import Path

import pytest

from pgpp_geo.cli import main
from pgpp_geo.experiments.provenance import WorldSource, planner_call, planner_settings
from pgpp_geo.experiments.sweep import sweep_specs
from pgpp_geo.planning import registry
from pgpp_geo.planning.registry import SPECS, PlannerSpec, planner_spec

PACKAGE = Path(__file__).resolve().parents[1] / "pgpp_geo"

# The one new module: a planner through two waypoints at a chosen height, with presets.
MODULE = '''
"""Start, two waypoints at height ``lift`` above the start-goal line, goal."""
import dataclasses

import numpy as np

from pgpp_geo.errors import ParameterError
from pgpp_geo.planning.lifecycle import Outcome, run_plan
from pgpp_geo.planning.result import PlanStatus

PRESETS = {"low": {"lift": 0.0}, "high": {"lift": 30.0}}


@dataclasses.dataclass(frozen=True)
class LiftParams:
    lift: float = 0.0
    preset_name: str = "low"

    @classmethod
    def preset(cls, name):
        if name not in PRESETS:
            raise ParameterError(f"preset: unknown name {name!r}")
        return cls(**PRESETS[name], preset_name=name)

    @classmethod
    def from_strings(cls, pairs, base=None):
        base = base or cls()
        unknown = sorted(set(pairs) - {"lift"})
        if unknown:
            raise ParameterError(f"param {unknown[0]!r}: unknown; known: lift")
        return dataclasses.replace(base, **{k: float(v) for k, v in pairs.items()})


def plan_lift(world, *, seed=None, max_iterations=None, recorder=None, params=None):
    params = params or LiftParams()
    (sx, sy), (gx, gy) = world.start, world.goal

    def search(active):
        path = np.array([[sx, sy], [sx, sy + params.lift], [gx, gy + params.lift], [gx, gy]])
        return Outcome(path, PlanStatus.SOLVED, 1)

    return run_plan(world, "lift", search, seed=seed, recorder=recorder)


def summary(result):
    return [f"lift: {len(result.path)} points"]
'''

# A world whose straight start-goal line is free, and whose lifted line is not.
WORLD = """
name = "lift-world"
bounds = [0, 0, 100, 100]
start = [10, 10]
goal = [90, 10]

[[obstacles]]
type = "circle"
id = "roof"
center = [50, 40]
radius = 5
"""


@pytest.fixture
def lift(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> PlannerSpec:
    """The new module on the path and its one registry entry."""
    (tmp_path / "lift_planner.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = PlannerSpec(
        "lift",
        "lift_planner:plan_lift",
        params="lift_planner:LiftParams",
        presets=("low", "high"),
        default_preset="low",
        deterministic=True,
        summary="lift_planner:summary",
    )
    monkeypatch.setitem(SPECS, "lift", spec)
    return spec


@pytest.fixture
def world_file(tmp_path: Path) -> Path:
    path = tmp_path / "lift-world.toml"
    path.write_text(WORLD)
    return path


def test_plan_replay_and_provenance_read_the_spec(
    lift: PlannerSpec, world_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["plan", str(world_file), "--planner", "lift", "--preset", "high", "--out", str(out)]
    assert main([*argv, "--param", "lift=20"]) == 0
    printed = capsys.readouterr().out
    assert "  lift: 4 points" in printed  # the spec's summary lines
    result = json.loads((out / "result.json").read_text())
    provenance = result["provenance"]
    assert provenance["preset"] == "high"
    assert provenance["settings"] == {"lift": 20.0, "preset_name": "high"}
    assert result["status"] == "solved"
    # Replay re-plans from the recorded settings: the same path.
    assert main(["plan", "--replay", str(out / "result.json"), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["path"] == json.loads((out / "path.json").read_text())["path"]
    # Its parameter set round-trips through provenance.
    settings = planner_settings("lift", {"lift": 5.0})
    assert settings == {"lift": 5.0, "preset_name": "low"}
    assert planner_call("lift", settings)["params"].lift == 5.0


def test_a_preset_for_a_planner_without_presets_names_those_with(
    lift: PlannerSpec, world_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plan", str(world_file), "--planner", "astar8", "--preset", "high"]) == 2
    err = capsys.readouterr().err
    assert "only for planners with presets (pgpp, lift), got --planner astar8" in err


def test_bench_and_sweep_plan_a_deterministic_planner_once(
    lift: PlannerSpec, world_file: Path, tmp_path: Path
) -> None:
    bench = tmp_path / "bench"
    args = ["--seeds", "3", "--out", str(bench), "--quiet", "--no-warmup", "--timing-repeats", "1"]
    assert main(["bench", str(world_file), "--planners", "lift,de", *args]) == 0
    with open(bench / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["seed"] for r in rows if r["planner"] == "lift"] == [""]
    assert sorted(r["seed"] for r in rows if r["planner"] == "de") == ["0", "1", "2"]
    specs = sweep_specs([WorldSource.read(world_file)], {"lift": [{}], "de": [{}]}, [0, 1])
    assert sorted((s.planner, s.seed) for s in specs) == [("de", 0), ("de", 1), ("lift", None)]


def test_an_entry_point_may_name_a_spec(monkeypatch: pytest.MonkeyPatch) -> None:
    class Entry:
        value = "lift_planner:SPEC"

        def load(self) -> PlannerSpec:
            return PlannerSpec("any", "pgpp_geo.baselines.astar:plan_astar8", deterministic=True)

    monkeypatch.setattr(registry, "_installed", lambda: {"mine": Entry()})
    spec = planner_spec("mine")
    assert (spec.name, spec.deterministic) == ("mine", True)


def test_the_built_in_specs_agree_with_their_planners() -> None:
    from pgpp_geo.pgpp.params import PRESETS

    assert planner_spec("pgpp").presets == tuple(PRESETS)
    assert planner_spec("pgpp").default_preset in PRESETS
    for spec in SPECS.values():
        assert callable(spec.load()), spec.name
        if spec.params is None:
            assert not spec.presets, spec.name


def _planner_names_in(path: Path) -> list[tuple[int, str]]:
    """Every string constant of ``path`` that is a planner's name (docstrings aside)."""
    tree = ast.parse(path.read_text())
    docstrings = {
        id(node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
    }
    return [
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant)
        and isinstance(node.value, str)
        and id(node) not in docstrings
        and (node.value in SPECS or node.value.startswith("ompl-"))
    ]


# Where a planner's name may be written: its own package, the registry, and the paper's
# printed tables (data naming the paper's columns). "pgpp" is also the sub-package's name in
# the package's lazy public names and the command's name.
OWN = ("pgpp/", "baselines/", "planning/registry.py", "experiments/paper_tables.py")
OTHER_MEANINGS = {("__init__.py", "pgpp"), ("cli/__init__.py", "pgpp")}


def test_no_planner_name_outside_its_package_and_the_registry() -> None:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel.startswith(OWN):
            continue
        found += [
            (rel, line, name)
            for line, name in _planner_names_in(path)
            if (rel, name) not in OTHER_MEANINGS
        ]
    assert found == []


def test_the_name_scan_finds_a_planner_name(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text('"""astar8 in a docstring is prose."""\nif name == "astar8":\n    pass\n')
    assert _planner_names_in(probe) == [(2, "astar8")]
