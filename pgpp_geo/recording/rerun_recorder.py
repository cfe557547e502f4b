"""Recorder that streams a plan to rerun (0.41): an .rrd file, a spawned viewer or a web viewer.

Every protocol name ``plant/buds`` becomes the rerun entity ``world/plant/buds``, so the
planner's data overlays the static world in one 2-D view; scalars go to ``scalars/<key>``,
events to ``events`` and the final status to ``status``. See ``docs/rerun.md`` for the
entity table and the layout (blueprint) the file carries.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from datetime import timedelta
from pathlib import Path
from typing import TYPE_CHECKING, Any, Unpack
from urllib.parse import quote

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from pgpp_geo.errors import ParameterError, RecordingError
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle
from pgpp_geo.planning.recorder import (
    DEFAULT_OVERLAY_LIMIT,
    IDS_SHOWN_UP_TO,
    ArrowStyle,
    Layout,
    LineStyle,
    PointStyle,
)
from pgpp_geo.recording.plot import label_point
from pgpp_geo.recording.viewer import ViewerProcess

if TYPE_CHECKING:
    from pgpp_geo.geometry.world import World
    from pgpp_geo.planning.result import PlanResult

__all__ = ["RerunRecorder", "key_text"]

# Colours of the static world and of the validated path, RGB uint8. They are mid-tones
# that read on the viewer's dark and light themes alike (pure yellow does not on light).
BOUNDS_COLOR = (120, 120, 120)
OBSTACLE_COLOR = (90, 110, 200)
# The start teal (a brown one blended into PGPP's tan plant), the goal a pale yellow
# (PGPP's light source; its light sectors are a darker amber).
START_COLOR = (0, 190, 190)
GOAL_COLOR = (255, 235, 120)
# The path is the answer: a saturated green (red where the exact check finds a hit),
# three times as wide as the plant's tan branches and drawn above everything else.
PATH_OK_COLOR = (0, 200, 90)
PATH_HIT_COLOR = (225, 30, 30)
# Contact markers by SegmentHit.kind: a clearance shortfall is not a collision.
# What a planner logs without a colour (the optimum's graph): a neutral lavender grey.
UNKEYED_COLOR = (150, 150, 180)
HIT_COLORS = {"collision": PATH_HIT_COLOR, "bounds": (200, 0, 200), "clearance": (240, 140, 0)}

# Line widths in UI points, so they stay readable whatever the world's scale.
LINE_WIDTH = rr.Radius.ui_points(1.0)
PATH_WIDTH = rr.Radius.ui_points(3.0)
MARKER_RADIUS = rr.Radius.ui_points(5.0)
END_RADIUS = rr.Radius.ui_points(7.0)  # the start and goal markers, above the plant
ARROW_WIDTH = rr.Radius.ui_points(2.0)
LABEL_RADIUS = rr.Radius.ui_points(1.0)  # a dot under an id label
DOT_RADIUS = rr.Radius.ui_points(2.0)  # points a planner gives no size (A*'s expanded nodes)

# Stacking of the 2-D view, bottom to top (rerun draws a higher draw order on top). The
# per-iteration light overlays go under the plant, the growth vectors over it (they were
# hidden under the sector fans), the labels over those, the final path over everything.
DRAW_ORDER = {
    "bounds": 1.0,
    "obstacles": 5.0,
    "light/shadows": 8.0,
    "light/sectors": 12.0,
    "light/best": 14.0,
    "plant/branches": 20.0,
    "plant/dead": 24.0,
    "plant/buds": 26.0,
    "plant/vectors": 30.0,
    "light/labels": 34.0,
    "path": 40.0,
    "path/contacts": 45.0,
    "start": 50.0,
    "goal": 50.0,
}
DEFAULT_DRAW_ORDER = 18.0  # other planners' entities: above the light, under the plant
# Other planners' entities by the last part of their name: a population under the rest,
# the current best (DE, ABC) or the path to the node expanded (A*) over it, under the path.
SUFFIX_DRAW_ORDER = {"population": 16.0, "best": 36.0, "current": 36.0}
SUFFIX_LINE_WIDTHS = {
    "population": rr.Radius.ui_points(0.5),
    "best": rr.Radius.ui_points(2.0),
    "current": rr.Radius.ui_points(2.0),
}

# Line widths by protocol name (else LINE_WIDTH).
LINE_WIDTHS = {"light/best": rr.Radius.ui_points(1.5), "light/sectors": rr.Radius.ui_points(0.75)}
# Point sizes by protocol name when the planner gives none: in UI points, so that a bud
# shows on a 2000-unit world as on a 130-unit one (rerun's default is one world unit).
POINT_RADII = {
    "plant/buds": rr.Radius.ui_points(3.0),
    "plant/dead": rr.Radius.ui_points(2.5),
    "light/labels": rr.Radius.ui_points(0.5),
}

# TextLog levels rerun colours; anything else is logged as given.
TEXT_LEVELS = frozenset({"TRACE", "DEBUG", "INFO", "WARN", "ERROR", "CRITICAL"})

# How long rows wait to be batched into one chunk. Every chunk carries its own schema
# (about 1 KB): batching a file over 0.5 s instead of rerun's default 8 ms cut a
# 250-iteration plan's file by a third. A viewer sees data at most this late.
FLUSH_TICK = timedelta(seconds=0.5)
# With no viewer attached nobody waits for the data: a file's rows are batched by size
# only. Batched by time, the later iterations (more buds, slower) made more chunks per
# iteration and the size depended on the machine's speed; by size, a 2000 x 2000 plan's
# file came out 18 % smaller and the same on every run.
FILE_FLUSH_TICK = timedelta(days=1)
FLUSH_BYTES = 8 * 1024 * 1024

# The world's part of every recording's key (the planner's part comes first).
WORLD_KEY = f"""\
- *blue* obstacles (ids at their centres, hidden above {IDS_SHOWN_UP_TO}) · *grey* bounds ·
  *teal* start · *pale yellow* goal
- **green, 3 pt: the final path**, valid (touching an outline on the map is not a hit:
  its clearance is in the status line) · *red*: a collision the exact check found
"""


def _check_target(path: Path) -> None:
    """Raise :class:`RecordingError` unless ``path`` can be created or overwritten."""
    if path.suffix != ".rrd":
        raise RecordingError(f"{path}: a rerun recording must end in .rrd", path)
    parent = path.parent
    if not parent.is_dir():
        raise RecordingError(f"{path}: directory {parent} does not exist", path)
    if path.is_dir():
        raise RecordingError(f"{path}: is a directory, expected a .rrd file", path)
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise RecordingError(f"{path}: permission denied", path)


def _check_display() -> None:
    """Fail early where a native viewer cannot open (``rr.spawn`` would stall, not raise)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise RecordingError(
            "cannot spawn the rerun viewer: no DISPLAY or WAYLAND_DISPLAY; "
            "record to a file (--rerun FILE.rrd) or serve the web viewer (--rerun-serve)"
        )


def _draw_order(name: str) -> float:
    """The draw order of protocol name ``name``: its longest listed prefix's."""
    parts = name.split("/")
    for k in range(len(parts), 0, -1):
        order = DRAW_ORDER.get("/".join(parts[:k]))
        if order is not None:
            return order
    return SUFFIX_DRAW_ORDER.get(parts[-1], DEFAULT_DRAW_ORDER)


def _color(colors: Any) -> Any:
    """The colours a planner gave, or :data:`UNKEYED_COLOR`.

    Not rerun's own pick per entity, which can be the path's green.
    """
    return UNKEYED_COLOR if colors is None else colors


def _line_width(name: str) -> Any:
    """The line width of protocol name ``name`` (UI points)."""
    width = LINE_WIDTHS.get(name)
    return SUFFIX_LINE_WIDTHS.get(name.split("/")[-1], LINE_WIDTH) if width is None else width


def _labels(labels: list[str] | None) -> dict:
    """``labels`` and ``show_labels`` keywords for an archetype; none when ``labels`` is None.

    The labels are shown whenever given (rerun hides labels past a few instances otherwise).
    """
    return {} if labels is None else {"labels": labels, "show_labels": True}


class RerunRecorder:
    """Stream a plan to rerun: a .rrd file, a spawned native viewer, a served web viewer.

    Any combination of a file with one viewer works; at least one target is required.

    Parameters
    ----------
    path : str or Path, optional
        Save to this ``.rrd`` file (overwritten). Its directory must exist and be writable.
    spawn : bool
        Start the native viewer (``rerun`` executable) and stream to it. Needs a display.
    serve : bool
        Start ``rerun --serve-web`` bound to 127.0.0.1: a gRPC proxy on ``grpc_port`` that
        the recording streams to, and the web viewer on ``http://127.0.0.1:web_port``. The
        servers live until :meth:`close`, so the caller keeps the process alive after
        :meth:`end` for a browser to see the data.
    application_id : str
        Rerun application id; the viewer keeps one blueprint per application.
    recording_id : str, optional
        Rerun recording id; random when None. Recordings with the same id merge.
    grpc_port, web_port : int
        Ports for ``spawn`` (the viewer listens on ``grpc_port``) and ``serve``.
    open_browser : bool
        With ``serve``, open the default browser on the web viewer.
    overlay_limit : int
        The most objects a planner draws its per-iteration overlays for (PGPP: the clusters
        of nearby growing buds nearest the light get their light sectors, label, shadows
        and growth vectors drawn); 0 draws them for all. The default, 16, keeps what an
        iteration logs bounded while the plant grows (docs/rerun.md, Size).

    Raises
    ------
    RecordingError
        The file cannot be created, ``spawn`` without a display, or the web viewer cannot
        start (a port in use, no ``rerun`` executable).
    ParameterError
        No target, both ``spawn`` and ``serve`` (they would share a port), or a negative
        ``overlay_limit``.

    Attributes
    ----------
    enabled : bool
        True until :meth:`close`.
    overlay_limit : int
    path : Path or None
    viewer_url : str or None
        Where to point a viewer: the web viewer's address with ``serve``, the gRPC
        address with ``spawn``.
    final_iteration : int or None
        The time :meth:`end` logged the path at (one after the last iteration).
    """

    def __init__(
        self,
        path: str | os.PathLike | None = None,
        *,
        spawn: bool = False,
        serve: bool = False,
        application_id: str = "pgpp_geo",
        recording_id: str | None = None,
        grpc_port: int = 9876,
        web_port: int = 9090,
        open_browser: bool = False,
        overlay_limit: int = DEFAULT_OVERLAY_LIMIT,
    ) -> None:
        if path is None and not spawn and not serve:
            raise ParameterError("RerunRecorder: need a path, spawn=True or serve=True, got none")
        if spawn and serve:
            raise ParameterError("RerunRecorder: spawn and serve are exclusive, got both")
        if overlay_limit < 0:
            raise ParameterError(f"RerunRecorder: overlay_limit must be >= 0, got {overlay_limit}")
        self.overlay_limit = int(overlay_limit)
        self.path = None if path is None else Path(path)
        if self.path is not None:
            _check_target(self.path)
        if spawn:
            _check_display()
        self.serving = serve
        self.viewer_url: str | None = None
        self.grpc_url: str | None = None
        self.final_iteration: int | None = None
        self.enabled = True
        self._iteration: int | None = None
        self._ended = False
        self._viewer: ViewerProcess | None = None
        self._bounds: tuple[float, float, float, float] | None = None
        self._layout = Layout()
        self._layout_sent: Layout | None = None
        self._logged: set[str] = set()
        self._n_obstacles = 0
        self._planner = "plan"
        self._rec = rr.RecordingStream(
            application_id,
            recording_id=recording_id,
            batcher_config=rr.ChunkBatcherConfig(
                flush_tick=FLUSH_TICK if spawn or serve else FILE_FLUSH_TICK,
                flush_num_bytes=FLUSH_BYTES,
            ),
        )

        # No wall-clock ``log_time`` timeline: the ``iteration`` one is the plan's time, and
        # without it every row and chunk is smaller and a file repeats byte for byte.
        self._rec.set_log_time_enabled(False)
        sinks: list[rr.FileSink | rr.GrpcSink] = []
        try:
            if self.path is not None:
                sinks.append(rr.FileSink(self.path))
            if spawn or serve:
                self.grpc_url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
                sinks.append(rr.GrpcSink(self.grpc_url))
            if spawn:
                # A window that outlives the plan, like rr.spawn's, but on loopback only.
                self._viewer = ViewerProcess(
                    ["--port", str(grpc_port), "--expect-data-soon"], [grpc_port], detach=True
                )
                self.viewer_url = self.grpc_url
            if serve:
                self._viewer = ViewerProcess(
                    ["--serve-web", "--port", str(grpc_port), "--web-viewer-port", str(web_port)],
                    [grpc_port, web_port],
                )
                self.viewer_url = (
                    f"http://127.0.0.1:{web_port}/?url={quote(self.grpc_url or '', safe='')}"
                )
                if open_browser:
                    import webbrowser

                    webbrowser.open(self.viewer_url)
            self._rec.set_sinks(*sinks)
        except (RuntimeError, OSError) as exc:
            if self.serving and self._viewer is not None:
                self._viewer.stop()
            what = "the web viewer" if serve else "the rerun viewer" if spawn else self.path
            raise RecordingError(f"{what}: cannot start the recording: {exc}", path) from exc

    # -- protocol -------------------------------------------------------------------------

    def begin(self, world: World, planner: str) -> None:
        """Log the static world under ``world/``.

        Bounds as a closed strip, circles as exact ellipses, rotated rectangles as closed
        strips through their corners, polygons as closed strips through their vertices (all
        outlines: nothing is filled), every obstacle's id as a label (circles at their
        centre: rerun 0.41 does not draw ellipse labels), the start and the goal (the
        light source).
        """
        rec = self._rec
        rec.send_recording_name(f"{planner} {world.name}".strip())
        self._planner = planner
        self._bounds = world.bounds
        xmin, ymin, xmax, ymax = world.bounds
        # The 2-D view draws +y downwards; flip the world so it reads like the paper's maps.
        rec.log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        box = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax], [xmin, ymin]])
        circles = [
            (o, i)
            for o, i in zip(world.obstacles, world.obstacle_ids, strict=True)
            if isinstance(o, Circle)
        ]
        rects = [
            (o, i)
            for o, i in zip(world.obstacles, world.obstacle_ids, strict=True)
            if isinstance(o, Rectangle)
        ]
        polygons = [
            (o, i)
            for o, i in zip(world.obstacles, world.obstacle_ids, strict=True)
            if isinstance(o, Polygon)
        ]
        centers = np.array([o.center for o, _ in circles], dtype=float).reshape(-1, 2)
        radii = np.array([o.radius for o, _ in circles], dtype=float)
        # Every obstacle's id, at its centre (inside a polygon), as one entity of its own so the
        # blueprint can hide them (the outlines keep their ids for hovering, not drawn).
        self._n_obstacles = len(world.obstacles)
        id_points = np.array([label_point(o) for o in world.obstacles], dtype=float)
        id_points = id_points.reshape(-1, 2)
        hidden = {"show_labels": False}
        order = DRAW_ORDER["obstacles"]
        entities = {
            "bounds": rr.LineStrips2D(
                [box], colors=BOUNDS_COLOR, radii=LINE_WIDTH, draw_order=DRAW_ORDER["bounds"]
            ),
            "obstacles/circles": rr.Ellipses2D(
                centers=centers,
                half_sizes=np.repeat(radii[:, None], 2, axis=1),
                colors=OBSTACLE_COLOR,
                line_radii=LINE_WIDTH,
                labels=[i for _, i in circles],
                **hidden,
                draw_order=order,
            ),
            "obstacles/rectangles": rr.LineStrips2D(
                [np.vstack([o.corners, o.corners[:1]]) for o, _ in rects],
                colors=OBSTACLE_COLOR,
                radii=LINE_WIDTH,
                labels=[i for _, i in rects],
                **hidden,
                draw_order=order,
            ),
            "obstacles/ids": rr.Points2D(
                id_points,
                colors=OBSTACLE_COLOR,
                radii=LABEL_RADIUS,
                **_labels(list(world.obstacle_ids)),
                draw_order=order,
            ),
            **{
                name: rr.Points2D(
                    [xy],
                    colors=color,
                    radii=END_RADIUS,
                    **_labels([label]),
                    draw_order=DRAW_ORDER[name],
                )
                for name, xy, color, label in (
                    ("start", world.start, START_COLOR, "start"),
                    ("goal", world.goal, GOAL_COLOR, "light"),
                )
            },
        }
        if polygons:  # only then: a world without any records the file it did before
            entities["obstacles/polygons"] = rr.LineStrips2D(
                [np.vstack([o.points, o.points[:1]]) for o, _ in polygons],
                colors=OBSTACLE_COLOR,
                radii=LINE_WIDTH,
                labels=[i for _, i in polygons],
                **hidden,
                draw_order=order,
            )
        for name, archetype in entities.items():
            rec.log(f"world/{name}", archetype, static=True)
        # On the iteration timeline, or the viewer would not list it beside later events.
        rec.set_time("iteration", sequence=0)
        rec.log("events", rr.TextLog(f"{planner} starts on {world.name or 'world'}", level="INFO"))

    def declare(self, layout: Layout) -> None:
        """Take the planner's layout.

        One time-series panel per ``Series.panel``, each series with its fixed name and
        colour, accumulating and transient entities.

        The blueprint goes out with the first iteration (or :meth:`end`), so it is sent once.
        """
        self._layout = layout
        for series in layout.series:
            self._rec.log(
                f"scalars/{series.key}",
                rr.SeriesLines(colors=[series.color], names=[series.label], widths=[1.5]),
                static=True,
            )

    def _send_layout(self) -> None:
        if self._layout_sent is self._layout or self._bounds is None:
            return
        self._layout_sent = self._layout
        self._rec.log(
            "key",
            rr.TextDocument(key_text(self._layout, self._planner), media_type="text/markdown"),
            static=True,
        )
        self._rec.send_blueprint(
            _blueprint(self._bounds, self._layout, self._n_obstacles),
            make_active=True,
            make_default=True,
        )

    def set_iteration(self, iteration: int) -> None:
        """Move the ``iteration`` sequence timeline; later calls log at ``iteration``."""
        self._send_layout()
        self._iteration = int(iteration)
        self._rec.set_time("iteration", sequence=self._iteration)

    def points(self, name: str, xy: np.ndarray, **style: Unpack[PointStyle]) -> None:
        """Log ``Points2D`` at ``world/<name>``; ``xy`` (n, 2) float, n may be 0.

        Labels are shown whenever given (rerun hides them past a few points otherwise).
        """
        radii = style.get("radii")
        self._log_drawn(
            name,
            rr.Points2D(
                np.asarray(xy, dtype=float).reshape(-1, 2),
                colors=_color(style.get("colors")),
                radii=POINT_RADII.get(name, DOT_RADIUS) if radii is None else radii,
                **_labels(style.get("labels")),
                draw_order=_draw_order(name),
            ),
        )

    def lines(self, name: str, strips: list[np.ndarray], **style: Unpack[LineStyle]) -> None:
        """Log ``LineStrips2D`` at ``world/<name>``; each strip (k, 2) float, list may be empty."""
        self._log_drawn(
            name,
            rr.LineStrips2D(
                strips,
                colors=_color(style.get("colors")),
                **_labels(style.get("labels")),
                radii=_line_width(name),
                draw_order=_draw_order(name),
            ),
        )

    def arrows(
        self, name: str, origins: np.ndarray, vectors: np.ndarray, **style: Unpack[ArrowStyle]
    ) -> None:
        """Log ``Arrows2D`` at ``world/<name>`` from ``origins`` (n, 2) along ``vectors`` (n, 2)."""
        self._log_drawn(
            name,
            rr.Arrows2D(
                origins=np.asarray(origins, dtype=float).reshape(-1, 2),
                vectors=np.asarray(vectors, dtype=float).reshape(-1, 2),
                colors=_color(style.get("colors")),
                radii=ARROW_WIDTH,
                draw_order=_draw_order(name),
            ),
        )

    def _log_drawn(self, name: str, archetype: rr.AsComponents) -> None:
        """Log a planner's ``archetype`` at ``world/<name>``, remembered for the final clear."""
        self._logged.add(name)
        self._rec.log(f"world/{name}", archetype)

    def scalars(self, values: dict[str, float]) -> None:
        """Log each ``values[k]`` as ``Scalars`` at ``scalars/k`` (one time series each)."""
        for key, value in values.items():
            self._rec.log(f"scalars/{key}", rr.Scalars(float(value)))

    def text(self, message: str, level: str = "INFO") -> None:
        """Log ``message`` on the ``events`` text log at ``level`` (INFO, WARN, ...)."""
        upper = level.upper()
        self._rec.log("events", rr.TextLog(message, level=upper if upper in TEXT_LEVELS else level))

    def end(self, result: PlanResult) -> None:
        """Log the path coloured by its validation and the status, then finish the recording.

        Logged one iteration after the last one set (0 if none): ``world/path`` as one
        two-point strip per segment, green where free and red where ``result.validation``
        reports a hit, drawn above everything; ``world/path/contacts`` each hit's contact
        point, labelled ``"<kind>: <obstacle ids>"``; ``status`` a one-line summary. Every
        declared transient entity is cleared at that time, so the final frame shows the
        plant and the path without the last iteration's light sectors and labels. Then the
        file's footer is written (the servers of ``serve`` stay up until :meth:`close`). A
        second call does nothing.

        Raises
        ------
        RecordingError
            The file came out unreadable (e.g. the disk filled up while recording).
        """
        if self._ended:
            return
        self._ended = True
        self._send_layout()
        rec = self._rec
        final = 0 if self._iteration is None else self._iteration + 1
        self.final_iteration = final
        rec.set_time("iteration", sequence=final)
        for name in self._layout.transient:
            if name in self._logged:
                rec.log(f"world/{name}", rr.Clear(recursive=False))

        path = np.asarray(result.path, dtype=float).reshape(-1, 2)
        segments: np.ndarray = (
            np.stack([path[:-1], path[1:]], axis=1) if len(path) > 1 else np.empty((0, 2, 2))
        )
        colors = np.tile(np.array(PATH_OK_COLOR, dtype=np.uint8), (len(segments), 1))
        hits = list(result.validation.hits) if result.validation is not None else []
        hit_segments = np.array([h.segment for h in hits], dtype=int)
        if hit_segments.size:
            colors[hit_segments[hit_segments < len(segments)]] = PATH_HIT_COLOR
        rec.log(
            "world/path",
            rr.LineStrips2D(
                segments, colors=colors, radii=PATH_WIDTH, draw_order=DRAW_ORDER["path"]
            ),
        )
        rec.log(
            "world/path/contacts",
            rr.Points2D(
                np.array([h.contact for h in hits], dtype=float).reshape(-1, 2),
                colors=np.array([HIT_COLORS.get(h.kind, PATH_HIT_COLOR) for h in hits], np.uint8),
                radii=MARKER_RADIUS,
                labels=[f"{h.kind}: {', '.join(h.obstacle_ids)}" for h in hits],
                show_labels=True,
                draw_order=DRAW_ORDER["path/contacts"],
            ),
        )
        rec.log(
            "status",
            rr.TextLog(_status_line(result), level="INFO" if result.solved else "WARN"),
        )
        if not self.serving:
            self.close()
        else:
            rec.flush()
            if self.path is not None:
                # The file is complete now, not when the servers stop: end its sink only.
                self._finish_file()

    def _finish_file(self) -> None:
        """Write the file's footer while the web viewer's stream goes on."""
        rec = self._rec
        try:
            rec.flush()
            rec.set_sinks(rr.GrpcSink(self.grpc_url))
        except (RuntimeError, OSError) as exc:
            raise RecordingError(f"{self.path}: cannot finish: {exc}", self.path) from exc
        assert self.path is not None  # only a recording with a file has a footer to write
        _verify_file(self.path)

    def open_at(self, iteration: int) -> None:
        """Move the spawned native viewer's time cursor to ``iteration``, paused.

        Raises
        ------
        RecordingError
            Not spawned, or the viewer does not answer.
        """
        if self.serving or self.grpc_url is None:
            raise RecordingError("open_at: only a spawned viewer can be moved to an iteration")
        from rerun.experimental import ViewerClient

        try:
            client = ViewerClient.connect(self.grpc_url)
            client.set_time("iteration", sequence=int(iteration), play_state="paused")
        except (RuntimeError, OSError) as exc:
            raise RecordingError(f"the rerun viewer did not move to {iteration}: {exc}") from exc

    def close(self) -> None:
        """Flush, disconnect every sink (writes the footer, stops servers); safe to repeat.

        Raises
        ------
        RecordingError
            The file came out unreadable (e.g. the disk filled up while recording).
        """
        if not self.enabled:  # closed already
            return
        self.enabled = False
        try:
            self._rec.flush()
            self._rec.disconnect()
        except (RuntimeError, OSError) as exc:
            raise RecordingError(
                f"{self.path or 'rerun'}: cannot finish: {exc}", self.path
            ) from exc
        finally:
            # The web viewer's server ends with the recording; a spawned window stays.
            if self.serving and self._viewer is not None:
                self._viewer.stop()
        if self.path is not None:
            _verify_file(self.path)

    def __enter__(self) -> RerunRecorder:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def key_text(layout: Layout, planner: str = "plan") -> str:
    """The key panel's markdown: the planner's colours and timeline step, the world's."""
    head = f"**{planner}**: a timeline step is one {layout.step}\n\n"
    key = layout.key.strip() if layout.key else f"- *lavender grey*: what {planner} logged"
    return head + key + "\n\n" + WORLD_KEY


def _blueprint(
    bounds: tuple[float, float, float, float], layout: Layout, n_obstacles: int = 0
) -> rrb.Blueprint:
    """The world in 2-D over the key and the events, beside one time-series plot per panel.

    Accumulating entities are shown over ``(-inf, cursor]`` on the ``iteration`` timeline
    (every row up to the current iteration), all others at the latest row; the obstacle
    ids are hidden above :data:`IDS_SHOWN_UP_TO` obstacles. The plots share one linked
    time axis (the same range and cursor) and split the column's height, each at least a
    quarter of it. The side panels start collapsed so the world view gets the room.
    """
    xmin, ymin, xmax, ymax = bounds
    # With the y flip on ``world`` the view's y range is the negated world range.
    visual = rrb.VisualBounds2D(x_range=[xmin, xmax], y_range=[-ymax, -ymin])
    history = rrb.VisibleTimeRanges(
        timeline="iteration",
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(seq=0),
    )
    overrides: dict = {f"/world/{name}": history for name in layout.accumulating}
    if n_obstacles > IDS_SHOWN_UP_TO:
        overrides["/world/obstacles/ids"] = rrb.EntityBehavior(visible=False)
    world = rrb.Spatial2DView(
        # Rooted at "/" so the y flip logged on "world" applies to everything below it.
        origin="/",
        contents="/world/**",
        name="world",
        visual_bounds=visual,
        overrides=overrides,
    )
    panels: dict[str, list] = {}
    for series in layout.series:
        panels.setdefault(series.panel, []).append(series)
    linked = rrb.TimeAxis(link="LinkToGlobal")
    plots = [
        rrb.TimeSeriesView(
            origin="/scalars",
            contents=[f"/scalars/{s.key}" for s in members],
            name=panel,
            axis_x=linked,
            # One series: the title names it. Two: a small legend in the upper left.
            plot_legend=rrb.PlotLegend(rrb.Corner2D.LeftTop, visible=len(members) > 1),
        )
        for panel, members in panels.items()
    ] or [rrb.TimeSeriesView(origin="/scalars", name="scalars", axis_x=linked)]
    events = rrb.TextLogView(origin="/", contents=["/events", "/status"], name="events")
    key = rrb.TextDocumentView(origin="/key", name="key")
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                world, rrb.Horizontal(key, events, column_shares=[3, 2]), row_shares=[2, 1]
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline="iteration"),
    )


def _status_line(result: PlanResult) -> str:
    """One line: planner, status, length, validity, iterations, time."""
    if len(result.path) == 0:
        verdict = "no path"
    elif result.valid:
        verdict = f"valid path, length {result.length:.4g}"
        clearance = result.validation.min_clearance if result.validation is not None else None
        if clearance is not None and math.isfinite(clearance):
            # A path that passes a corner at 0.002 looks like a hit on the map: say it.
            verdict += f", clearance {clearance:.3g}"
    else:
        hits = len(result.validation.hits) if result.validation is not None else 0
        verdict = f"INVALID path ({hits} hits), length {result.length:.4g}"
    return (
        f"{result.planner}: {result.status.value}; {verdict}; "
        f"{result.iterations} iterations; {result.time_s:.3f} s"
    )


def _verify_file(path: Path) -> None:
    """Raise :class:`RecordingError` unless ``path`` reads back with its footer (~1 ms)."""
    from rerun.chunk import RrdReader
    from rerun.error_utils import RerunWarning

    try:
        with warnings.catch_warnings():
            # A missing footer is only a warning from the reader; here it means truncation.
            warnings.simplefilter("error", RerunWarning)
            RrdReader(path).recordings()
    except (RuntimeError, OSError, RerunWarning) as exc:
        raise RecordingError(
            f"{path}: the recording was not written completely: {exc}", path
        ) from exc
