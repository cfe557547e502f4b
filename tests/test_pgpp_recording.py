"""A real PGPP run recorded to .rrd: what each iteration adds, the layout, the final frame."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from rrd_helpers import blueprint_rows, latest_at, static_rows, temporal_rows, unpack_rgba

from pgpp_geo.experiments.worldgen import random_world
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import plan_pgpp
from pgpp_geo.pgpp.params import PGPPParams
from pgpp_geo.pgpp.record import LAYOUT
from pgpp_geo.planning.recorder import DEFAULT_OVERLAY_LIMIT, MemoryRecorder
from pgpp_geo.planning.registry import get_planner
from pgpp_geo.recording.rerun_recorder import PATH_HIT_COLOR, PATH_OK_COLOR, RerunRecorder

PAPER = Path(__file__).resolve().parents[1] / "worlds" / "paper"

# What PGPP logs every iteration (docs/rerun.md).
PER_ITERATION = (
    "/world/plant/buds",
    "/world/plant/dead",
    "/world/plant/branches",
    "/world/plant/vectors/light",
    "/world/plant/vectors/gravity",
    "/world/plant/vectors/last",
    "/world/plant/vectors/new",
    "/world/light/sectors",
    "/world/light/best",
    "/world/light/labels",
    "/world/light/shadows",
    "/scalars/buds",
    "/scalars/cells",
    "/scalars/auxin",
    "/scalars/growth_rate",
    "/scalars/distance_to_light",
)
TRANSIENT = tuple(f"/world/{name}" for name in LAYOUT.transient)
STATIC = (
    "/world/bounds",
    "/world/obstacles/circles",
    "/world/obstacles/ids",
    "/world/start",
    "/world/goal",
)
PLANT_ENTITIES = ("/world/plant/branches", "/world/plant/buds", "/world/plant/dead")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory):
    path = tmp_path_factory.mktemp("rrd") / "plan.rrd"
    world = load_world(PAPER / "circles-1.toml")
    recorder = RerunRecorder(path)
    result = plan_pgpp(world, seed=3, recorder=recorder)
    return result, temporal_rows(path), static_rows(path), path, recorder.final_iteration


def test_one_row_per_iteration(recorded) -> None:
    result, rows, _, _, final = recorded
    assert result.solved
    assert final == result.iterations + 1
    expected = list(range(1, result.iterations + 1))
    for entity in PER_ITERATION:
        # Transient entities get one more row: the clear at the final time.
        its = sorted(it for it, _ in rows[entity] if it != final)
        assert its == expected, entity


def test_static_world_present_with_obstacle_ids_shown(recorded) -> None:
    _, _, static, path, _ = recorded
    for entity in STATIC:
        assert entity in static, entity
    ids = static["/world/obstacles/ids"]
    circles = static["/world/obstacles/circles"]
    assert ids["Points2D:labels"] == ["1", "2", "3"]
    assert ids["Points2D:show_labels"] == [True]
    assert circles["Ellipses2D:show_labels"] == [False], "drawn once, by the ids entity"
    np.testing.assert_allclose(ids["Points2D:positions"], circles["Ellipses2D:centers"])
    # Three obstacles: the ids are not hidden.
    assert not [e for e in blueprint_rows(path) if e.endswith("/world/obstacles/ids")]


def test_path_logged_once_after_the_last_iteration_on_top(recorded) -> None:
    _, rows, static, _, final = recorded
    ((it, row),) = rows["/world/path"]
    assert it == final
    markers = ("/world/path", "/world/path/contacts", "/world/start", "/world/goal")
    others = [
        value[0]
        for entity, entity_rows in [*rows.items(), *((e, [(0, r)]) for e, r in static.items())]
        if entity.startswith("/world/") and entity not in markers
        for _, r in entity_rows
        for key, value in r.items()
        if key.endswith(":draw_order") and value
    ]
    assert len(others) > 100
    assert row["LineStrips2D:draw_order"] == [40.0]
    assert max(others) < 40.0


def colour_distance(a: tuple[int, int, int], b: tuple[int, int, int]) -> float:
    return math.dist(a, b)


def test_path_colour_differs_from_every_plant_colour(recorded) -> None:
    _, rows, _, _, _ = recorded
    ((_, path),) = rows["/world/path"]
    path_colours = {unpack_rgba(c) for c in path["LineStrips2D:colors"]}
    assert path_colours == {PATH_OK_COLOR}
    plant_colours = set()
    for entity in PLANT_ENTITIES:
        for _, row in rows[entity]:
            for key in ("LineStrips2D:colors", "Points2D:colors"):
                plant_colours |= {unpack_rgba(c) for c in row.get(key) or []}
    assert len(plant_colours) == 3
    for plant in plant_colours:
        for verdict in (PATH_OK_COLOR, PATH_HIT_COLOR):
            assert colour_distance(plant, verdict) > 100, (plant, verdict)
    # Three times as wide as the branches.
    assert (
        path["LineStrips2D:radii"][0]
        == 3 * rows["/world/plant/branches"][0][1]["LineStrips2D:radii"][0]
    )


def test_blueprint_has_a_time_series_per_kind_of_quantity(recorded) -> None:
    _, _, _, path, _ = recorded
    blueprint = blueprint_rows(path)
    views = {
        row["ViewBlueprint:display_name"][0]: (entity, row["ViewBlueprint:class_identifier"][0])
        for entity, row in blueprint.items()
        if "ViewBlueprint:class_identifier" in row
    }
    series = {name for name, (_, kind) in views.items() if kind == "TimeSeries"}
    assert series == {"buds", "plant cells", "auxin and growth rate", "distance to light"}
    assert views["world"][1] == "2D" and views["events"][1] == "TextLog"
    contents = {
        name: blueprint[f"{entity}/ViewContents"]["ViewContents:query"]
        for name, (entity, _) in views.items()
    }
    assert contents["auxin and growth rate"] == ["/scalars/auxin", "/scalars/growth_rate"]
    assert contents["plant cells"] == ["/scalars/cells"]
    # The accumulating entities are shown from the first iteration up to the cursor.
    world_view = views["world"][0]
    for name in LAYOUT.accumulating:
        override = blueprint[f"{world_view}/ViewContents/overrides/world/{name}/visualizers"]
        ((ranges),) = override["VisibleTimeRanges:ranges"]
        assert ranges["timeline"] == "iteration"
        assert ranges["range"] == {"start": None, "end": 0}


def test_series_have_fixed_distinct_named_colours(recorded) -> None:
    _, _, static, _, _ = recorded
    colours = {}
    for series in LAYOUT.series:
        row = static[f"/scalars/{series.key}"]
        assert row["SeriesLines:names"] == [series.label]
        colours[series.key] = unpack_rgba(row["SeriesLines:colors"][0])
        assert colours[series.key] == series.color
    values = list(colours.values())
    assert min(colour_distance(a, b) for i, a in enumerate(values) for b in values[i + 1 :]) > 80


def test_nothing_transient_has_data_in_the_final_frame(recorded) -> None:
    _, rows, _, _, final = recorded
    for entity in TRANSIENT:
        last = latest_at(rows[entity], final)
        assert last is not None and last.get("Clear:is_recursive") == [False], entity
        before = latest_at(rows[entity], final - 1)
        assert "Clear:is_recursive" not in before, entity
    # Sector and label entities carry data during the plan, none at the end.
    assert latest_at(rows["/world/light/labels"], final - 1)["Points2D:labels"]
    assert all(not row.get("Points2D:labels") for _, row in rows["/world/plant/buds"]), (
        "bud ids are in the light labels, not on the buds"
    )
    # The plant stays.
    assert latest_at(rows["/world/plant/buds"], final)["Points2D:positions"]


def test_sector_labels_are_readable(recorded) -> None:
    _, rows, _, _, _ = recorded
    labels = [
        label for _, row in rows["/world/light/labels"] for label in row.get("Points2D:labels", [])
    ]
    assert labels and not any("inf" in label for label in labels)
    assert any("light in range" in label for label in labels)
    assert all(label.startswith(("bud ", "buds ")) for label in labels)


def test_branches_add_up_to_the_whole_plant(recorded) -> None:
    result, rows, _, _, _ = recorded
    logged = set()
    points = 0
    for _, row in rows["/world/plant/branches"]:
        for strip in row["LineStrips2D:strips"]:
            points += len(strip)
            logged |= {(tuple(a), tuple(b)) for a, b in itertools.pairwise(strip)}
    plant = set()
    for line in result.explored:
        line = np.asarray(line, dtype=np.float32).tolist()
        plant |= {(tuple(a), tuple(b)) for a, b in itertools.pairwise(line)}
    assert logged == plant
    cells = result.extra["plant_cells"]
    assert len(logged) == cells - 1  # each parent -> child edge once
    strips = sum(len(row["LineStrips2D:strips"]) for _, row in rows["/world/plant/branches"])
    assert points == cells - 1 + strips  # each cell once, plus each piece's start


def test_dead_buds_are_logged_once(recorded) -> None:
    _, rows, _, _, _ = recorded
    dead = [tuple(p) for _, row in rows["/world/plant/dead"] for p in row["Points2D:positions"]]
    deaths = sum("died" in row["TextLog:text"][0] for _, row in rows["/events"])
    assert len(dead) == deaths


def test_bud_count_scalar_matches_the_plant(recorded) -> None:
    """The live-bud series is the number of live buds drawn in each iteration, and every
    bud is the seed or a branching, alive or logged dead: live + dead = 1 + branchings."""
    result, rows, _, _, _ = recorded
    counts = {it: row["Scalars:scalars"][0] for it, row in rows["/scalars/buds"]}
    drawn = {it: len(row["Points2D:positions"] or []) for it, row in rows["/world/plant/buds"]}
    assert sorted(counts) == list(range(1, result.iterations + 1))
    assert counts == {it: float(drawn[it]) for it in counts}
    dead = dict.fromkeys(counts, 0)
    for it, row in rows["/world/plant/dead"]:
        if it in dead:
            dead[it] += len(row["Points2D:positions"] or [])
    branched = dict.fromkeys(counts, 0)
    for it, row in rows["/events"]:
        branched[it] = branched.get(it, 0) + sum("branched" in t for t in row["TextLog:text"])
    died = born = 0
    for it in sorted(counts):
        died, born = died + dead[it], born + branched[it]
        assert counts[it] + died == 1 + born, it
    assert 1 + born == result.buds


@pytest.mark.slow  # plans recorded in full
def test_per_iteration_payload_follows_the_growth_not_the_plant() -> None:
    """What an iteration logs is bounded by what grew in it: the recording is linear in the
    plant's growth. 120 iterations on a 400 x 400 world, unit cells."""
    world = random_world((0, 0, 400, 400), 20, seed=2)
    recorder = MemoryRecorder()
    result = plan_pgpp(
        world,
        seed=1,
        params=PGPPParams(cell_size="unit", max_iterations=120),
        recorder=recorder,
    )
    assert result.iterations > 60
    branch_points = [sum(map(len, c.data)) for c in recorder.of("lines", "plant/branches")]
    cells = [c.data["cells"] for c in recorder.of("scalars")]
    grown = np.diff([1.0, *cells])
    strips = [len(c.data) for c in recorder.of("lines", "plant/branches")]
    np.testing.assert_array_equal(branch_points, grown + strips)
    live = [c.data["buds"] for c in recorder.of("scalars")]
    sectors = [len(c.data) for c in recorder.of("lines", "light/sectors")]
    assert max(sectors) <= max(live) + max(strips)  # one outline per growing bud


@pytest.mark.parametrize("planner", ["astar", "astar8", "optimal"])
def test_other_planners_record_on_the_same_timeline(planner: str, tmp_path: Path) -> None:
    path = tmp_path / f"{planner}.rrd"
    world = load_world(PAPER / "rectangles-1.toml")
    result = get_planner(planner)(world, seed=0, recorder=RerunRecorder(path))
    rows = temporal_rows(path)
    assert len(rows["/world/path"]) == 1
    assert any(entity.startswith("/world/") for entity in rows if entity != "/world/path")
    assert result.solved
    assert blueprint_rows(path), "the layout is sent without a declaration too"


def test_memory_recorder_sees_every_iteration_and_event() -> None:
    recorder = MemoryRecorder()
    result = plan_pgpp(load_world(PAPER / "rectangles-2.toml"), seed=5, recorder=recorder)
    assert recorder.layout is LAYOUT
    assert [c.data for c in recorder.of("iteration")] == list(range(1, result.iterations + 1))
    messages = [c.data for c in recorder.of("text")]
    assert sum("branched" in m for m in messages) == result.branches
    assert any("reached the light" in m for m in messages)
    assert recorder.of("end")[0].data is result


def _recorded_plan(limit: int) -> tuple[object, MemoryRecorder]:
    """120 iterations on a 400 x 400 world (up to 59 growing buds) with ``overlay_limit``."""
    recorder = MemoryRecorder(overlay_limit=limit)
    result = plan_pgpp(
        random_world((0, 0, 400, 400), 20, seed=2),
        seed=1,
        params=PGPPParams(cell_size="unit", max_iterations=120),
        recorder=recorder,
    )
    return result, recorder


@pytest.mark.slow  # plans recorded in full
def test_overlays_are_drawn_for_the_clusters_nearest_the_light() -> None:
    """One overlay per cluster of nearby buds; the bound keeps the clusters nearest the light."""
    full_result, full = _recorded_plan(0)
    result, bounded = _recorded_plan(3)
    np.testing.assert_array_equal(result.path, full_result.path)  # recording never steers
    goal = np.asarray(random_world((0, 0, 400, 400), 20, seed=2).goal)
    growing = [len(c.data) for c in full.of("lines", "light/sectors")]
    drawn = {
        name: [len(c.data) for c in bounded.of("lines", name)]
        for name in ("light/sectors", "light/best")
    }
    assert max(growing) > 3
    assert drawn["light/sectors"] == drawn["light/best"] == [min(g, 3) for g in growing]
    for name in ("plant/vectors/new", "plant/vectors/light", "plant/vectors/last"):
        for every, shown in zip(full.of("arrows", name), bounded.of("arrows", name), strict=True):
            origins, vectors = every.data
            # The shown clusters are the 3 nearest the light, in the order they grew.
            nearest = np.sort(np.argsort(np.hypot(*(origins - goal).T), kind="stable")[:3])
            np.testing.assert_array_equal(shown.data[0], origins[nearest])
            np.testing.assert_array_equal(shown.data[1], vectors[nearest])
    for every, shown in zip(
        full.of("lines", "light/sectors"), bounded.of("lines", "light/sectors"), strict=True
    ):
        assert {s.tobytes() for s in shown.data} <= {s.tobytes() for s in every.data}
    assert all(len(c.options["labels"]) <= 3 for c in bounded.of("points", "light/labels"))
    # Every growing bud of a drawn cluster has its light value in a label, within three
    # lines a cluster (the rest counted as "+k more"); the buds outnumber the fans.
    live = [c.data["buds"] for c in full.of("scalars")]
    assert max(live) > max(growing)
    for call in full.of("points", "light/labels"):
        for label in call.options["labels"]:
            lines = label.split("\n")
            assert all(line.startswith(("bud ", "+")) for line in lines), label
            assert all(
                ("Li " in line) or ("light in range" in line)
                for line in lines
                if line.startswith("bud ")
            ), label
    # The plant and the scalars are recorded in full whatever the bound.
    for kind, name in (("points", "plant/buds"), ("lines", "plant/branches")):
        for a, b in zip(full.of(kind, name), bounded.of(kind, name), strict=True):
            assert np.array_equal(np.vstack(a.data), np.vstack(b.data)), name
    assert [c.data["buds"] for c in full.of("scalars")] == [
        c.data["buds"] for c in bounded.of("scalars")
    ]


@pytest.mark.slow  # plans recorded in full
def test_latest_at_shows_every_live_bud_while_overlays_are_bounded(tmp_path: Path) -> None:
    """In the file: at every iteration the buds' latest row holds every live bud, each at a
    cell of the plant drawn up to then, and at most DEFAULT_OVERLAY_LIMIT sector outlines."""
    path = tmp_path / "bounded.rrd"
    recorder = RerunRecorder(path)
    assert recorder.overlay_limit == DEFAULT_OVERLAY_LIMIT
    plan_pgpp(
        random_world((0, 0, 400, 400), 20, seed=2),
        seed=1,
        params=PGPPParams(cell_size="unit", max_iterations=120),
        recorder=recorder,
    )
    rows = temporal_rows(path)
    final = recorder.final_iteration
    live = {it: row["Scalars:scalars"][0] for it, row in rows["/scalars/buds"]}
    assert max(live.values()) > DEFAULT_OVERLAY_LIMIT
    drawn = [len(row.get("LineStrips2D:strips") or []) for _, row in rows["/world/light/sectors"]]
    assert 1 <= max(drawn) <= DEFAULT_OVERLAY_LIMIT
    branches = sorted(rows["/world/plant/branches"], key=lambda r: r[0])
    for time in (30, 60, 90, 119, final):
        buds = latest_at(rows["/world/plant/buds"], time)["Points2D:positions"]
        assert len(buds) == live[min(time, final - 1)], time
        plant = {
            tuple(point)
            for it, row in branches
            if it <= time
            for strip in row["LineStrips2D:strips"]
            for point in strip
        }
        assert {tuple(b) for b in buds} <= plant, time
    for entity in ("/world/light/sectors", "/world/light/labels"):
        assert "Clear:is_recursive" in latest_at(rows[entity], final), entity


@pytest.mark.parametrize(
    ("world_name", "preset"), [("combination", "default"), ("combination", "paper")]
)
def test_labels_do_not_overlap_where_buds_crowd(world_name: str, preset: str) -> None:
    """Combination, seed 2, each iteration: the label boxes (as the viewer draws them,
    centred below their point, in a 1920 x 1080 window) cover no other label nor the start
    and goal labels, and every label has a light value per bud line."""
    from pgpp_geo.pgpp import record

    world = load_world(PAPER / f"{world_name}.toml")
    recorder = MemoryRecorder(overlay_limit=DEFAULT_OVERLAY_LIMIT)
    plan_pgpp(world, seed=2, params=PGPPParams.preset(preset), recorder=recorder)
    xmin, ymin, xmax, ymax = world.bounds
    pixel = max((xmax - xmin) / record._VIEW_PX[0], (ymax - ymin) / record._VIEW_PX[1])

    def box(xy, text: str) -> tuple[float, float, float, float]:
        lines = text.split("\n")
        w = (max(map(len, lines)) * record._CHAR_PX + 8) * pixel
        h = (len(lines) * record._LINE_PX + 6) * pixel
        return xy[0] - w / 2, xy[1] - h, xy[0] + w / 2, xy[1]

    fixed = [box(world.start, "start"), box(world.goal, "light")]
    crowded = 0
    for call in recorder.of("points", "light/labels"):
        labels = call.options["labels"]
        boxes = [box(xy, text) for xy, text in zip(call.data, labels, strict=True)]
        crowded += sum(text.count("\n") > 0 for text in labels)
        for i, a in enumerate(boxes):
            for b in boxes[i + 1 :] + fixed:
                assert record._overlap(a, b) == 0, (call.iteration, labels)
    assert crowded > 0, "some clusters hold more than one bud"
