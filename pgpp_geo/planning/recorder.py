"""Recorder protocol the planners talk to, and the no-op default.

Planners never import a viewer. They hold a recorder and check ``recorder.enabled``
before building anything to record, so a disabled recorder costs one attribute read
per iteration. Entity names are slash paths relative to the recording's root, such as
``plant/buds``; a recorder maps them to its own store (``RerunRecorder`` to rerun
entity paths).

Each points/lines/arrows call replaces what the entity showed before, unless the planner
declared the entity *accumulating* (:meth:`Recorder.declare`): then each call adds to the
earlier ones, so a planner logs only what is new (the plant's new branch segments) and the
file grows with the new data, not with the whole plant again every iteration. Entities
declared *transient* belong to their iteration only and are cleared when the plan ends.

A recorder's ``overlay_limit`` bounds the per-iteration overlays a planner draws (PGPP: the
light sectors, labels, shadows and growth vectors of each cluster of buds) to that many
objects an iteration, so that what an iteration logs stays bounded while the plant grows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, TypedDict, Unpack, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from pgpp_geo.geometry.world import World
    from pgpp_geo.planning.result import PlanResult

__all__ = [
    "DEFAULT_OVERLAY_LIMIT",
    "IDS_SHOWN_UP_TO",
    "ArrowStyle",
    "Layout",
    "LineStyle",
    "MemoryRecorder",
    "NullRecorder",
    "PointStyle",
    "RecordedCall",
    "Recorder",
    "Series",
]

# Growing buds whose light overlays a recording draws each iteration, nearest the light
# first: about what can be told apart around the front of the plant. A 500-iteration
# plan on a 2000 x 2000 world then records at most 2.1 times the 250-iteration file; with
# 64, up to 2.9 times (docs/rerun.md, Size).
DEFAULT_OVERLAY_LIMIT = 16
# Up to this many obstacles a recording shows their ids; above, they start hidden (300
# labels cover a map), and a planner's labels need not keep clear of them.
IDS_SHOWN_UP_TO = 40


class ArrowStyle(TypedDict, total=False):
    """Keyword options of :meth:`Recorder.arrows`.

    Attributes
    ----------
    colors : (n, 3) or (n, 4) uint8 array, or one RGB(A) tuple
    """

    colors: np.ndarray | tuple | None


class LineStyle(ArrowStyle, total=False):
    """Keyword options of :meth:`Recorder.lines`: ``colors``, and ``labels``, one per strip."""

    labels: list[str] | None


class PointStyle(LineStyle, total=False):
    """Keyword options of :meth:`Recorder.points`.

    ``colors``, ``labels`` (one per point), and ``radii`` (one, or (n,) float, in world
    units).
    """

    radii: float | np.ndarray | None


@dataclass(frozen=True)
class Series:
    """One scalar time series a planner logs through :meth:`Recorder.scalars`.

    Attributes
    ----------
    key : str
        The key in the ``scalars()`` dict.
    label : str
        Its name in a legend.
    panel : str
        The plot it goes in: series of one kind of quantity share a panel, so a count of
        43,000 cells does not flatten a mean auxin near 1 onto zero.
    color : (3,) int
        RGB, fixed, so that series are told apart the same way in every recording.
    """

    key: str
    label: str
    panel: str
    color: tuple[int, int, int]


@dataclass(frozen=True)
class Layout:
    """What a planner declares about its recording before its first iteration.

    Attributes
    ----------
    series : tuple of Series
        Its scalar series, in the order their panels are shown.
    accumulating : tuple of str
        Entity names whose calls add to the earlier ones instead of replacing them (the
        viewer shows every row up to the current iteration).
    transient : tuple of str
        Entity names that describe the current iteration only (light sectors, labels,
        vectors): cleared when the plan ends, so the final frame shows the plant and path.
    key : str
        Markdown shown in the recording's key panel: what each of the planner's colours
        means (the recorder adds the world's: obstacles, start, goal, path).
    step : str
        What one step of the ``iteration`` timeline is (``"expansion"``, ``"generation"``,
        ``"motion check"``), in the key and the plots' titles.
    """

    series: tuple[Series, ...] = ()
    accumulating: tuple[str, ...] = ()
    transient: tuple[str, ...] = ()
    key: str = ""
    step: str = "iteration"


@runtime_checkable
class Recorder(Protocol):
    """What a planner may record. Every method is called only when ``enabled``.

    Colours are (n, 3) or (n, 4) uint8 arrays or a single RGB(A) tuple.

    Attributes
    ----------
    enabled : bool
    overlay_limit : int
        The most objects a planner draws its per-iteration overlays for, each iteration
        (0: all of them); the planner picks which (PGPP: the clusters of nearby buds nearest
        the light).
    """

    enabled: bool
    overlay_limit: int

    def begin(self, world: World, planner: str) -> None:
        """Log the static world (bounds, exact obstacles, start, goal)."""

    def declare(self, layout: Layout) -> None:
        """Say, once and before the first iteration, how the recording is laid out."""

    def set_iteration(self, iteration: int) -> None:
        """Move the ``iteration`` timeline; later calls log at this iteration."""

    def points(self, name: str, xy: np.ndarray, **style: Unpack[PointStyle]) -> None:
        """Points ``xy`` (n, 2) float."""

    def lines(self, name: str, strips: list[np.ndarray], **style: Unpack[LineStyle]) -> None:
        """Polylines, each (k, 2) float."""

    def arrows(
        self, name: str, origins: np.ndarray, vectors: np.ndarray, **style: Unpack[ArrowStyle]
    ) -> None:
        """Arrows from ``origins`` (n, 2) along ``vectors`` (n, 2)."""

    def scalars(self, values: dict[str, float]) -> None:
        """Per-iteration figures, one time series each (``buds``, ``auxin`` ...)."""

    def text(self, message: str, level: str = "INFO") -> None:
        """An event (a branch, a death) on the text log."""

    def end(self, result: PlanResult) -> None:
        """Log the final path, its validation and the status, then flush."""


class NullRecorder:
    """Records nothing; the default. Planners skip every call since ``enabled`` is False."""

    enabled = False
    overlay_limit = 0

    def begin(self, world: World, planner: str) -> None:
        """Nothing: the world is not logged (:meth:`Recorder.begin`)."""
        return None

    def declare(self, layout: Layout) -> None:
        """Nothing: the layout is dropped (:meth:`Recorder.declare`)."""
        return None

    def set_iteration(self, iteration: int) -> None:
        """Nothing: there is no timeline (:meth:`Recorder.set_iteration`)."""
        return None

    def points(self, name: str, xy: np.ndarray, **kwargs: object) -> None:
        """Nothing: the points are dropped (:meth:`Recorder.points`)."""
        return None

    def lines(self, name: str, strips: list[np.ndarray], **kwargs: object) -> None:
        """Nothing: the polylines are dropped (:meth:`Recorder.lines`)."""
        return None

    def arrows(self, name: str, origins: np.ndarray, vectors: np.ndarray, **kw: object) -> None:
        """Nothing: the arrows are dropped (:meth:`Recorder.arrows`)."""
        return None

    def scalars(self, values: dict[str, float]) -> None:
        """Nothing: the figures are dropped (:meth:`Recorder.scalars`)."""
        return None

    def text(self, message: str, level: str = "INFO") -> None:
        """Nothing: the event is dropped (:meth:`Recorder.text`)."""
        return None

    def end(self, result: PlanResult) -> None:
        """Nothing: the result is not logged (:meth:`Recorder.end`)."""
        return None


@dataclass(frozen=True)
class RecordedCall:
    """One call a planner made on a :class:`MemoryRecorder`.

    Attributes
    ----------
    kind : str
        ``begin``, ``declare``, ``iteration``, ``points``, ``lines``, ``arrows``,
        ``scalars``, ``text`` or ``end``.
    iteration : int or None
        The iteration set when the call came (None before the first).
    name : str or None
        The entity name for points, lines and arrows.
    data : object
        What was passed: the planner name (begin), the :class:`Layout` (declare), the
        iteration, the (n, 2) points, the list of strips, the (origins, vectors) pair, the
        scalars dict, the message, or the result (end).
    options : dict
        The keyword arguments (``colors``, ``labels``, ``radii``, ``level``).
    """

    kind: str
    iteration: int | None
    name: str | None
    data: Any
    options: dict = field(default_factory=dict)


class MemoryRecorder:
    """Keeps every call in memory, as a list of :class:`RecordedCall`.

    To inspect a run from Python without a viewer, and for tests of what a planner records.

    Parameters
    ----------
    overlay_limit : int
        As :attr:`Recorder.overlay_limit`; 0 (the default here) keeps every overlay.
    """

    enabled = True

    def __init__(self, overlay_limit: int = 0) -> None:
        self.overlay_limit = overlay_limit
        self.calls: list[RecordedCall] = []
        self.iteration: int | None = None
        self.layout = Layout()

    def of(self, kind: str, name: str | None = None) -> list[RecordedCall]:
        """The calls of one ``kind`` (and entity ``name`` if given), in order."""
        return [c for c in self.calls if c.kind == kind and (name is None or c.name == name)]

    def _add(self, kind: str, data: Any, name: str | None = None, **options: object) -> None:
        self.calls.append(RecordedCall(kind, self.iteration, name, data, options))

    def begin(self, world: World, planner: str) -> None:
        """Keep a ``begin`` call whose data is the planner's name (the world is not kept)."""
        self._add("begin", planner)

    def declare(self, layout: Layout) -> None:
        """Keep ``layout`` as :attr:`layout`, and a ``declare`` call of it."""
        self.layout = layout
        self._add("declare", layout)

    def set_iteration(self, iteration: int) -> None:
        """Keep an ``iteration`` call; the later calls are kept at ``iteration``."""
        self.iteration = iteration
        self._add("iteration", iteration)

    def points(self, name: str, xy: np.ndarray, **kwargs: object) -> None:
        """Keep a ``points`` call: ``xy`` as an array, the style keywords as its options."""
        self._add("points", np.asarray(xy), name, **kwargs)

    def lines(self, name: str, strips: Sequence[np.ndarray], **kwargs: object) -> None:
        """Keep a ``lines`` call: the strips as a list, the style keywords as its options."""
        self._add("lines", list(strips), name, **kwargs)

    def arrows(self, name: str, origins: np.ndarray, vectors: np.ndarray, **kw: object) -> None:
        """Keep an ``arrows`` call: the arrays ``(origins, vectors)``, the style as options."""
        self._add("arrows", (np.asarray(origins), np.asarray(vectors)), name, **kw)

    def scalars(self, values: dict[str, float]) -> None:
        """Keep a ``scalars`` call with a copy of ``values``."""
        self._add("scalars", dict(values))

    def text(self, message: str, level: str = "INFO") -> None:
        """Keep a ``text`` call of ``message``, with ``level`` in its options."""
        self._add("text", message, level=level)

    def end(self, result: PlanResult) -> None:
        """Keep an ``end`` call whose data is ``result``."""
        self._add("end", result)
