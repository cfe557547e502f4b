"""Every planner's .rrd read back: its timeline counts its own iterations, its search grows
over it, one sample per series per step, one plot per kind of quantity, a key on screen,
and the path in a colour of its own."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest
from rrd_helpers import blueprint_rows, static_rows, temporal_rows, unpack_rgba

from pgpp_geo.io.worldfile import load_world
from pgpp_geo.planning.registry import get_planner
from pgpp_geo.recording.rerun_recorder import PATH_HIT_COLOR, PATH_OK_COLOR, RerunRecorder

WORLD = Path(__file__).resolve().parents[1] / "worlds" / "paper" / "combination.toml"
HAVE_OMPL = importlib.util.find_spec("ompl") is not None
needs_ompl = pytest.mark.skipif(not HAVE_OMPL, reason="the ompl package is not installed")
RECORD_EVERY = 20
# Plots a planner's recording has, one per unit: A* counts nodes and f (a length); DE and
# ABC cost, length and threat; OMPL counts motions.
PLOTS = {"astar8": 2, "astar": 2, "de": 3, "abc": 3, "ompl-rrtconnect": 1, "ompl-bitstar": 1}

# planner, options, the entities its search grows in, how the timeline counts.
CASES = [
    pytest.param("astar8", {"record_every": RECORD_EVERY}, ("expanded",), "batches", id="astar8"),
    pytest.param("astar", {"record_every": RECORD_EVERY}, ("expanded",), "batches", id="astar"),
    pytest.param("de", {"max_iterations": 12}, ("population", "best"), "each", id="de"),
    pytest.param("abc", {"max_iterations": 12}, ("population", "best"), "each", id="abc"),
    pytest.param(
        "ompl-rrtconnect", {}, ("tree", "rejected"), "each", id="rrtconnect", marks=needs_ompl
    ),
    pytest.param(
        "ompl-bitstar",
        {"max_iterations": 60},
        ("tree", "rejected"),
        "some",
        id="bitstar",
        marks=needs_ompl,
    ),
]


def record(tmp_path: Path, planner: str, options: dict, name: str = "plan.rrd"):
    path = tmp_path / name
    with RerunRecorder(path) as recorder:
        result = get_planner(planner)(load_world(WORLD), seed=2, recorder=recorder, **options)
    return result, path


def expected_steps(kind: str, iterations: int) -> list[int]:
    """The timeline's steps for ``iterations`` (``some``: checked separately)."""
    if kind == "batches":  # at the expansions so far: 20, 40, ..., iterations
        batches = math.ceil(iterations / RECORD_EVERY)
        return sorted({min(k * RECORD_EVERY, iterations) for k in range(1, batches + 1)})
    return list(range(1, iterations + 1))


@pytest.mark.parametrize(("planner", "options", "grows", "kind"), CASES)
def test_the_timeline_counts_the_planners_iterations_and_its_search_grows(
    tmp_path: Path, planner: str, options: dict, grows: tuple[str, ...], kind: str
) -> None:
    result, path = record(tmp_path, planner, options)
    assert result.iterations > 1
    rows = temporal_rows(path)
    series = sorted(e for e in rows if e.startswith("/scalars/"))
    assert series, "no scalars"
    steps = sorted({it for it, _ in rows[series[0]]})
    if kind == "some":  # BIT*: the iterations that checked a motion, in order
        assert len(steps) >= 5 and 1 <= steps[0] and steps[-1] <= result.iterations
    else:
        assert steps == expected_steps(kind, result.iterations)
    for entity in series:  # one sample per series per step
        assert sorted(it for it, _ in rows[entity]) == steps, entity

    final = max(steps) + 1
    entities = {name: f"/world/{planner}/{name}" for name in grows}
    for entity in entities.values():
        logged = [it for it, row in rows[entity] if it != final or "Clear:is_recursive" not in row]
        assert logged and set(logged) <= set(steps), entity
    if "expanded" in entities or "tree" in entities:
        # Accumulating: each step adds what is new; the total grows step by step.
        added = {it: 0 for it in steps}
        for name in ("expanded", "tree", "rejected"):
            for it, row in rows.get(f"/world/{planner}/{name}", []):
                added[it] += len(
                    row.get("Points2D:positions") or row.get("LineStrips2D:strips") or []
                )
        assert all(added[it] > 0 for it in steps)
        if "expanded" in entities:
            assert sum(added.values()) == result.iterations, "every expansion once"
        elif kind == "each":
            assert all(added[it] == 1 for it in steps), "one motion a check"
    else:
        # A population: every generation's members, each a path start -> goal.
        world = load_world(WORLD)
        for it, row in rows[entities["population"]]:
            if it == final:
                continue
            strips = row["LineStrips2D:strips"]
            assert len(strips) in (10, 20)  # abc: 20 bees on 10 sources; de: 20 individuals
            for strip in strips:
                assert tuple(strip[0]) == pytest.approx(world.start)
                assert tuple(strip[-1]) == pytest.approx(world.goal)
        assert {it for it, _ in rows[entities["population"]]} == {*steps, final}


@pytest.mark.parametrize(("planner", "options", "grows", "kind"), CASES)
def test_one_plot_per_quantity_a_key_and_a_path_of_its_own_colour(
    tmp_path: Path, planner: str, options: dict, grows: tuple[str, ...], kind: str
) -> None:
    _, path = record(tmp_path, planner, options)
    blueprint = blueprint_rows(path)
    views = {
        row["ViewBlueprint:display_name"][0]: (entity, row["ViewBlueprint:class_identifier"][0])
        for entity, row in blueprint.items()
        if "ViewBlueprint:class_identifier" in row
    }
    plots = {name: entity for name, (entity, kind) in views.items() if kind == "TimeSeries"}
    assert len(plots) == PLOTS[planner], "one plot per unit, not one mixed axis"
    contents = [blueprint[f"{e}/ViewContents"]["ViewContents:query"] for e in plots.values()]
    queried = [q for query in contents for q in query]
    assert len(queried) == len(set(queried)), "each series in one plot"
    for entity in plots.values():  # the time axes are linked
        assert blueprint[f"{entity}/TimeAxis"]["TimeAxis:link"] == [2]
    assert views["key"][1] == "TextDocument"

    static = static_rows(path)
    key = static["/key"]["TextDocument:text"][0]
    assert planner in key and "timeline step" in key
    assert "green" in key and "orange" in key and "blue" in key
    rows = temporal_rows(path)
    colours = set()
    for name in grows:
        for _, row in rows[f"/world/{planner}/{name}"]:
            for column in ("Points2D:colors", "LineStrips2D:colors"):
                colours |= {unpack_rgba(c) for c in row.get(column) or []}
    assert colours, "the search has colours of its own, not rerun's defaults"
    for colour in colours:
        for verdict in (PATH_OK_COLOR, PATH_HIT_COLOR):
            assert math.dist(colour, verdict) > 100, (colour, verdict)


@pytest.mark.parametrize(
    ("planner", "budgets"),
    [
        pytest.param("de", (10, 20), id="de"),
        pytest.param("abc", (10, 20), id="abc"),
        pytest.param("astar8", (40, 80), id="astar8"),
    ],
)
def test_the_file_grows_linearly_with_the_iterations(
    tmp_path: Path, planner: str, budgets: tuple[int, int]
) -> None:
    """Twice the iterations, at most about twice the file (the world and layout once)."""
    sizes = []
    for budget in budgets:
        options = {"max_iterations": budget}
        if planner == "astar8":
            options["record_every"] = 5
        result, path = record(tmp_path, planner, options, f"{budget}.rrd")
        assert result.iterations == budget
        sizes.append(path.stat().st_size)
    assert sizes[0] < sizes[1] < 2.2 * sizes[0], sizes


def test_obstacle_ids_are_their_own_entity_hidden_on_a_crowded_map(tmp_path: Path) -> None:
    from pgpp_geo.experiments.worldgen import random_world
    from pgpp_geo.planning.recorder import IDS_SHOWN_UP_TO

    world = random_world((0, 0, 400, 400), IDS_SHOWN_UP_TO + 10, seed=1)
    path = tmp_path / "many.rrd"
    with RerunRecorder(path) as recorder:
        get_planner("astar8")(world, recorder=recorder, max_iterations=20)
    ids = static_rows(path)["/world/obstacles/ids"]
    assert ids["Points2D:labels"] == list(world.obstacle_ids)
    hidden = [
        row
        for entity, row in blueprint_rows(path).items()
        if entity.endswith("/overrides/world/obstacles/ids/visualizers")
    ]
    assert [row["EntityBehavior:visible"] for row in hidden] == [[False]]
