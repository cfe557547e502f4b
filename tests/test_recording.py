"""RerunRecorder: what lands in the .rrd file, read back with rerun.chunk.RrdReader."""

from __future__ import annotations

import socket
import urllib.request
from pathlib import Path

import numpy as np
import psutil
import pytest
from net_helpers import free_ports, on_free_ports
from rerun.chunk import RrdReader
from rrd_helpers import blueprint_rows, latest_at, static_rows, temporal_rows

from pgpp_geo.errors import ParameterError, PGPPError, RecordingError
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.recorder import Layout, MemoryRecorder, NullRecorder, Recorder, Series
from pgpp_geo.planning.result import PlanStatus, validated_result
from pgpp_geo.recording.rerun_recorder import PATH_HIT_COLOR, PATH_OK_COLOR, RerunRecorder

ITERATIONS = 7
PER_ITERATION = (
    "/world/plant/buds",
    "/world/plant/branches",
    "/world/plant/vectors/light",
    "/scalars/buds",
    "/scalars/auxin",
)
STATIC = (
    "/world",
    "/world/bounds",
    "/world/obstacles/circles",
    "/world/obstacles/rectangles",
    "/world/start",
    "/world/goal",
)


@pytest.fixture
def world() -> World:
    return World(
        bounds=(0.0, 0.0, 100.0, 60.0),
        start=(5.0, 5.0),
        goal=(95.0, 55.0),
        obstacles=(
            Circle((30.0, 30.0), 8.0, id="c1"),
            Rectangle((65.0, 20.0), (20.0, 8.0), 30.0, id="r1"),
            Circle((80.0, 45.0), 3.0),
        ),
        name="synthetic",
    )


def rgba(color: tuple[int, int, int]) -> int:
    """rerun's packed 0xRRGGBBAA of an opaque RGB colour."""
    r, g, b = color
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


def drive(recorder: RerunRecorder, world: World) -> dict[int, float]:
    """A synthetic plan: growing buds and branches, one empty iteration, a few events."""
    rng = np.random.default_rng(7)
    recorder.begin(world, "pgpp")
    buds_count = {}
    for i in range(ITERATIONS):
        recorder.set_iteration(i)
        n = 0 if i == 3 else 5 * (i + 1)  # iteration 3 has no buds: still one row
        buds = rng.uniform((0, 0), (100, 60), (n, 2))
        recorder.points("plant/buds", buds, colors=(0, 200, 0), radii=0.5)
        strips = [np.array([world.start, b]) for b in buds[:3]]
        recorder.lines("plant/branches", strips, colors=np.full((len(strips), 3), 90, np.uint8))
        recorder.arrows("plant/vectors/light", buds, np.ones_like(buds))
        recorder.scalars({"buds": n, "auxin": 0.5 * i})
        if i % 3 == 0:
            recorder.text(f"iteration {i}: branch", "info")
        buds_count[i] = n
    return buds_count


def test_recording_reads_back(world: World, tmp_path: Path) -> None:
    file = tmp_path / "plan.rrd"
    recorder = RerunRecorder(file, recording_id="test-run")
    assert isinstance(recorder, Recorder)
    assert recorder.enabled
    buds_count = drive(recorder, world)
    path = np.array([world.start, (30.0, 30.0), (50.0, 55.0), world.goal])
    result = validated_result(
        world, "pgpp", path, failure=PlanStatus.NO_LIVE_BUDS, iterations=7, time_s=0.01
    )
    assert result.status is PlanStatus.INVALID_PATH
    recorder.end(result)
    assert not recorder.enabled

    assert [s.recording_id for s in RrdReader(file).recordings()] == ["test-run"]
    assert RrdReader(file).blueprints(), "the layout is saved in the file"
    rows = temporal_rows(file)
    for entity in PER_ITERATION:
        assert [it for it, _ in rows[entity]] == list(range(ITERATIONS)), entity
    buds = dict(rows["/world/plant/buds"])
    assert {i: len(buds[i]["Points2D:positions"]) for i in buds} == buds_count
    assert {it: r["Scalars:scalars"] for it, r in rows["/scalars/buds"]} == {
        i: [float(n)] for i, n in buds_count.items()
    }
    assert [r["Scalars:scalars"] for _, r in rows["/scalars/auxin"]] == [
        [0.5 * i] for i in range(ITERATIONS)
    ]
    events = rows["/events"]
    assert [it for it, _ in events] == [0, 0, 3, 6]  # begin's line, then the three texts
    assert events[1][1]["TextLog:level"] == ["INFO"]

    # The path: once, after the last iteration, red exactly on the invalid segments.
    assert [it for it, _ in rows["/world/path"]] == [ITERATIONS]
    ((_, logged),) = rows["/world/path"]
    np.testing.assert_allclose(
        np.array(logged["LineStrips2D:strips"]), np.stack([path[:-1], path[1:]], 1), atol=1e-5
    )
    bad = set(result.validation.invalid_segments)
    assert bad == {0, 1}
    assert logged["LineStrips2D:colors"] == [
        rgba(PATH_HIT_COLOR if k in bad else PATH_OK_COLOR) for k in range(len(path) - 1)
    ]
    ((_, contacts),) = rows["/world/path/contacts"]
    hits = result.validation.hits
    np.testing.assert_allclose(contacts["Points2D:positions"], [h.contact for h in hits], atol=1e-4)
    assert contacts["Points2D:labels"] == [f"collision: {', '.join(h.obstacle_ids)}" for h in hits]
    ((_, status),) = rows["/status"]
    assert status["TextLog:level"] == ["WARN"]
    assert status["TextLog:text"][0].startswith("pgpp: invalid_path; INVALID path (2 hits)")

    static = static_rows(file)
    assert set(STATIC) <= set(static)
    assert not set(STATIC) & set(rows), "static entities have no temporal rows"
    circles = static["/world/obstacles/circles"]
    assert circles["Ellipses2D:labels"] == ["c1", "2"]
    np.testing.assert_allclose(circles["Ellipses2D:half_sizes"], [[8, 8], [3, 3]])
    rect = static["/world/obstacles/rectangles"]
    assert rect["LineStrips2D:labels"] == ["r1"]
    corners = world.obstacles[1].corners
    np.testing.assert_allclose(
        rect["LineStrips2D:strips"][0], np.vstack([corners, corners[:1]]), atol=1e-5
    )
    np.testing.assert_allclose(
        static["/world/bounds"]["LineStrips2D:strips"][0],
        [[0, 0], [100, 0], [100, 60], [0, 60], [0, 0]],
    )
    assert static["/world/goal"]["Points2D:positions"] == [[95.0, 55.0]]
    assert static["/world/goal"]["Points2D:labels"] == ["light"]
    assert static["/world/start"]["Points2D:positions"] == [[5.0, 5.0]]
    assert "/world/obstacles/polygons" not in static, "only a world with polygons has it"


def test_solved_path_is_green_without_contacts(world: World, tmp_path: Path) -> None:
    file = tmp_path / "ok.rrd"
    path = np.array([world.start, (50.0, 5.0), (95.0, 30.0), world.goal])
    result = validated_result(
        world, "astar", path, failure=PlanStatus.NO_PATH, iterations=1, time_s=0
    )
    assert result.solved
    with RerunRecorder(file) as recorder:
        recorder.begin(world, "astar")
        recorder.end(result)
        recorder.end(result)  # a second end is a no-op
    rows = temporal_rows(file)
    ((it, logged),) = rows["/world/path"]
    assert it == 0  # no iteration was set
    assert logged["LineStrips2D:colors"] == [rgba(PATH_OK_COLOR)] * 3
    ((_, contacts),) = rows["/world/path/contacts"]
    assert contacts["Points2D:positions"] == []
    assert rows["/status"][0][1]["TextLog:level"] == ["INFO"]


def test_no_path_logs_an_empty_path(world: World, tmp_path: Path) -> None:
    file = tmp_path / "none.rrd"
    result = validated_result(
        world, "pgpp", None, failure=PlanStatus.ITERATION_LIMIT, iterations=3, time_s=0
    )
    recorder = RerunRecorder(file)
    recorder.begin(world, "pgpp")
    recorder.set_iteration(2)
    recorder.end(result)
    recorder.close()
    rows = temporal_rows(file)
    assert [(it, r["LineStrips2D:strips"]) for it, r in rows["/world/path"]] == [(3, [])]
    assert "no path" in rows["/status"][0][1]["TextLog:text"][0]


def test_missing_directory_is_a_recording_error(tmp_path: Path) -> None:
    target = tmp_path / "missing" / "plan.rrd"
    with pytest.raises(RecordingError, match="does not exist") as info:
        RerunRecorder(target)
    assert str(target) in str(info.value)
    assert info.value.path == str(target)
    assert isinstance(info.value, PGPPError) and isinstance(info.value, OSError)
    assert not target.parent.exists()


@pytest.mark.parametrize("name", ["plan.txt", "adir.rrd"])
def test_bad_target_names_the_file(tmp_path: Path, name: str) -> None:
    (tmp_path / "adir.rrd").mkdir()
    with pytest.raises(RecordingError, match=str(tmp_path / name)):
        RerunRecorder(tmp_path / name)


def test_truncated_file_is_reported_on_close(world: World, tmp_path: Path) -> None:
    # Stands in for a disk that fills up mid-run: rerun only logs write errors, so the
    # recorder reads its own footer back after closing.
    file = tmp_path / "cut.rrd"
    recorder = RerunRecorder(file)
    recorder.begin(world, "pgpp")
    for i in range(20):
        recorder.set_iteration(i)
        recorder.points("plant/buds", np.zeros((200, 2)))
    recorder._rec.flush()
    recorder._rec.disconnect()
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="not written completely") as info:
        recorder.close()
    assert str(file) in str(info.value)


def test_needs_exactly_one_viewer_and_some_target(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="need a path"):
        RerunRecorder()
    with pytest.raises(ParameterError, match="exclusive"):
        RerunRecorder(tmp_path / "a.rrd", spawn=True, serve=True)


def test_overlay_limit_must_not_be_negative(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="overlay_limit"):
        RerunRecorder(tmp_path / "x.rrd", overlay_limit=-1)
    with RerunRecorder(tmp_path / "y.rrd", overlay_limit=0) as recorder:
        assert recorder.overlay_limit == 0
    assert NullRecorder().overlay_limit == MemoryRecorder().overlay_limit == 0


def test_spawn_without_display_fails_fast(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sys.platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RecordingError, match="no DISPLAY"):
        RerunRecorder(spawn=True)


def listening_addresses(pid: int) -> set[tuple[str, int]]:
    """The (address, port) pairs a process listens on (TCP)."""
    return {
        (c.laddr.ip, c.laddr.port)
        for c in psutil.Process(pid).net_connections(kind="tcp")
        if c.status == psutil.CONN_LISTEN
    }


def test_serve_hosts_web_viewer_and_grpc_until_close(world: World, tmp_path: Path) -> None:
    file = tmp_path / "served.rrd"

    ports: list[int] = []

    def serve(*tried: int) -> RerunRecorder:
        ports[:] = tried
        return RerunRecorder(file, serve=True, grpc_port=tried[0], web_port=tried[1])

    recorder = on_free_ports(serve, in_use=RecordingError)  # again if a port was taken
    grpc_port, web_port = ports
    assert recorder.viewer_url.startswith(
        f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"
    )
    with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=10) as page:
        assert page.status == 200
    assert listening_addresses(recorder._viewer.process.pid) == {
        ("127.0.0.1", grpc_port),
        ("127.0.0.1", web_port),
    }, "both servers on loopback only"
    recorder.begin(world, "pgpp")
    recorder.end(
        validated_result(world, "pgpp", None, failure=PlanStatus.NO_PATH, iterations=0, time_s=0)
    )
    with socket.create_connection(("127.0.0.1", grpc_port), timeout=5):
        pass  # still served after end(), for a browser that connects late
    assert "/world/path" in temporal_rows(file), "the file is complete at end(), before close()"
    server = recorder._viewer.process
    recorder.close()
    assert server.poll() is not None, "close() ends the server process"
    assert "/world/path" in temporal_rows(file)
    # Its process has ended, so its sockets are closed: nothing accepts on the port.
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", grpc_port)) != 0, f"gRPC port {grpc_port} still open"


def test_null_recorder_is_a_recorder() -> None:
    assert isinstance(NullRecorder(), Recorder)
    assert isinstance(MemoryRecorder(), Recorder)
    assert not NullRecorder().enabled


LAYOUT = Layout(
    series=(
        Series("buds", "live buds", "counts", (220, 60, 160)),
        Series("auxin", "mean auxin", "rates", (150, 70, 220)),
        Series("rate", "mean rate", "rates", (0, 160, 160)),
    ),
    accumulating=("plant/branches",),
    transient=("plant/vectors/light", "light/labels"),
)


def test_declared_layout_becomes_the_blueprint_and_clears_transients(
    world: World, tmp_path: Path
) -> None:
    file = tmp_path / "declared.rrd"
    recorder = RerunRecorder(file)
    recorder.begin(world, "pgpp")
    recorder.declare(LAYOUT)
    for i in range(1, 4):
        recorder.set_iteration(i)
        recorder.lines("plant/branches", [np.array([[i, i], [i + 1, i]], float)])
        recorder.arrows("plant/vectors/light", np.zeros((2, 2)), np.ones((2, 2)))
        recorder.points("light/labels", np.zeros((1, 2)), labels=[f"it {i}"])
        recorder.scalars({"buds": i, "auxin": 0.1 * i, "rate": 1.0})
    recorder.end(
        validated_result(world, "pgpp", None, failure=PlanStatus.NO_PATH, iterations=3, time_s=0)
    )
    assert recorder.final_iteration == 4
    assert len(RrdReader(file).blueprints()) == 1, "one layout, sent once"
    blueprint = blueprint_rows(file)
    views = {
        row["ViewBlueprint:display_name"][0]: (entity, row["ViewBlueprint:class_identifier"][0])
        for entity, row in blueprint.items()
        if "ViewBlueprint:class_identifier" in row
    }
    assert {n for n, (_, kind) in views.items() if kind == "TimeSeries"} == {"counts", "rates"}
    rates = views["rates"][0]
    assert blueprint[f"{rates}/ViewContents"]["ViewContents:query"] == [
        "/scalars/auxin",
        "/scalars/rate",
    ]
    assert blueprint[f"{rates}/PlotLegend"]["PlotLegend:visible"] == [True]
    assert blueprint[f"{views['counts'][0]}/PlotLegend"]["PlotLegend:visible"] == [False]
    override = f"{views['world'][0]}/ViewContents/overrides/world/plant/branches/visualizers"
    assert blueprint[override]["VisibleTimeRanges:ranges"][0]["range"] == {"start": None, "end": 0}
    static = static_rows(file)
    assert static["/scalars/rate"]["SeriesLines:names"] == ["mean rate"]
    assert static["/scalars/rate"]["SeriesLines:colors"] == [rgba((0, 160, 160))]

    rows = temporal_rows(file)
    for entity in ("/world/plant/vectors/light", "/world/light/labels"):
        assert latest_at(rows[entity], 3).get("Clear:is_recursive") is None
        assert latest_at(rows[entity], 4)["Clear:is_recursive"] == [False]
    # Accumulating rows are kept as logged: one new piece per iteration, not cleared.
    assert [len(r["LineStrips2D:strips"]) for _, r in rows["/world/plant/branches"]] == [1, 1, 1]


def test_memory_recorder_keeps_options_and_layout() -> None:
    recorder = MemoryRecorder()
    recorder.declare(LAYOUT)
    recorder.set_iteration(1)
    recorder.points("light/labels", np.zeros((1, 2)), labels=["a"], colors=(1, 2, 3))
    recorder.text("hello", "WARN")
    assert recorder.layout is LAYOUT
    (call,) = recorder.of("points", "light/labels")
    assert call.options == {"labels": ["a"], "colors": (1, 2, 3)}
    assert recorder.of("text")[0].options == {"level": "WARN"}


def test_each_iteration_call_is_one_row_at_its_iteration(world: World, tmp_path: Path) -> None:
    """2,000 set_iteration + points(50) calls: one row each, at its iteration, every point
    and colour kept (the per-call cost is benchmarked apart, not timed here)."""
    file = tmp_path / "cost.rrd"
    recorder = RerunRecorder(file)
    recorder.begin(world, "pgpp")
    rng = np.random.default_rng(0)
    frames = [rng.uniform(0, 50, (50, 2)) for _ in range(2000)]
    colors = np.full((50, 3), 200, np.uint8)
    for i, xy in enumerate(frames):
        recorder.set_iteration(i)
        recorder.points("plant/buds", xy, colors=colors)
    recorder.close()
    rows = sorted(temporal_rows(file)["/world/plant/buds"], key=lambda r: r[0])
    assert [it for it, _ in rows] == list(range(2000))
    for k in (0, 999, 1999):
        np.testing.assert_allclose(rows[k][1]["Points2D:positions"], frames[k], rtol=1e-6)
    assert {len(row["Points2D:colors"]) for _, row in rows} == {50}


def test_serve_on_a_busy_port_is_a_recording_error(tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        (web_port,) = free_ports(1)
        with pytest.raises(RecordingError, match=f"port {port} is in use"):
            RerunRecorder(tmp_path / "a.rrd", serve=True, grpc_port=port, web_port=web_port)


def test_polygons_are_closed_strips_through_their_vertices(tmp_path: Path) -> None:
    """Outlines, as rectangles are; each id at a point inside its polygon (a U's centre is not)."""
    u = Polygon([(20, 10), (50, 10), (50, 40), (20, 40), (20, 35), (45, 35), (45, 15), (20, 15)])
    tri = Polygon([(70, 10), (60, 30), (80, 30)], id="tri")  # given clockwise
    world = World((0, 0, 100, 60), (5, 5), (95, 55), (Circle((80, 50), 3, id="c"), u, tri))
    file = tmp_path / "p.rrd"
    recorder = RerunRecorder(file, recording_id="polygons")
    recorder.begin(world, "pgpp")
    recorder.end(
        validated_result(
            world, "pgpp", np.zeros((0, 2)), failure=PlanStatus.NO_PATH, iterations=0, time_s=0
        )
    )
    static = static_rows(file)
    polygons = static["/world/obstacles/polygons"]
    assert polygons["LineStrips2D:labels"] == ["1", "tri"]
    for strip, o in zip(polygons["LineStrips2D:strips"], (u, tri), strict=True):
        np.testing.assert_allclose(strip, np.vstack([o.points, o.points[:1]]))
    assert tri.vertices == ((70, 10), (80, 30), (60, 30))  # made counter-clockwise
    assert static["/world/obstacles/rectangles"]["LineStrips2D:strips"] == []
    ids = static["/world/obstacles/ids"]
    assert ids["Points2D:labels"] == ["c", "1", "tri"]
    centre, *inside = ids["Points2D:positions"]
    assert centre == [80, 50]
    for p, o in zip(inside, (u, tri), strict=True):
        assert o.contains_points(np.array([p]))[0], (p, o.id)
