"""What the comparators record: their layouts (series, keys) and the calls they share.

PGPP records through :mod:`pgpp_geo.pgpp.record`; the others through the helpers here,
each called by its planner only when a recorder is given, so that nothing costs when
not recording. Every planner's ``iteration`` timeline counts what its ``iterations``
counts, one step each (A*: a batch of expansions, at the time of the expansions so far):

========================  =====================================  ========================
planner                   a timeline step                        what grows
========================  =====================================  ========================
astar, astar8             a batch of ``record_every`` expansions  ``<name>/expanded``
ompl-rrtconnect           a motion check (one tree extension)     ``<name>/tree``, ``rejected``
ompl-bitstar              a BIT* iteration (with its checks)      ``<name>/tree``, ``rejected``
de, abc                   a generation                            ``<name>/population``
========================  =====================================  ========================

The search is drawn in orange (grey where rejected), the current best or the node
being expanded in violet, so the final path (green, :mod:`pgpp_geo.recording.rerun_recorder`) is
the only green line.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pgpp_geo.planning.recorder import Layout, Recorder, Series

__all__ = [
    "BEST_COLOR",
    "POPULATION_COLOR",
    "REJECTED_COLOR",
    "SEARCH_COLOR",
    "MotionRecorder",
    "astar_layout",
    "ompl_layout",
    "population_layout",
    "record_generation",
]

SEARCH_COLOR = (240, 150, 40)  # expanded nodes, tree edges
POPULATION_COLOR = (240, 150, 40, 110)  # a population's paths, translucent
REJECTED_COLOR = (125, 125, 125)  # motions that hit an obstacle
BEST_COLOR = (190, 90, 255)  # the current best path, the path to the node expanded

# Series colours, fixed per quantity (as PGPP's are).
_COUNT = (230, 120, 40)
_OTHER_COUNT = (120, 170, 240)
_COST = (40, 110, 230)
_LENGTH = (0, 160, 160)
_THREAT = (220, 60, 160)
_MEAN = (150, 150, 150)


def astar_layout(name: str, record_every: int) -> Layout:
    """The layout of a grid A* recording (``astar``, ``astar8``).

    Parameters
    ----------
    name : str
        The planner's name, the prefix of its entities.
    record_every : int
        Expansions per recorded step.

    Returns
    -------
    Layout
    """
    return Layout(
        series=(
            Series("expanded", "expanded nodes", "nodes", _COUNT),
            Series("open", "open list (heap entries)", "nodes", _OTHER_COUNT),
            Series("f", "f = g + h of the node expanded", "f = g + h (world units)", _COST),
        ),
        accumulating=(f"{name}/expanded",),
        transient=(f"{name}/current",),
        key=(
            f"- *orange* dots: every node expanded so far (one recorded step per "
            f"{record_every} expansions; the time is the expansions so far)\n"
            f"- *violet* line: the path to the last node expanded (the current best guess)"
        ),
        step=f"batch of {record_every} expansions",
    )


def population_layout(name: str, members: str) -> Layout:
    """The layout of a population recording (``de``: individuals, ``abc``: food sources).

    Parameters
    ----------
    name : str
        The planner's name, the prefix of its entities.
    members : str
        What the population's members are called in the key.

    Returns
    -------
    Layout
    """
    return Layout(
        series=(
            Series("best_cost", "best cost", "cost (length + threat)", _COST),
            Series("population_mean_cost", "population mean", "cost (length + threat)", _MEAN),
            Series("best_length", "best path length", "length (world units)", _LENGTH),
            Series("best_threat", "best path threat", "threat", _THREAT),
        ),
        transient=(f"{name}/population", f"{name}/best"),
        key=(
            f"- *thin orange*: the {members} of this generation, each a waypoint path\n"
            f"- *violet*, 2 pt: the best path so far"
        ),
        step="generation",
    )


def ompl_layout(name: str, step: str) -> Layout:
    """The layout of an OMPL recording: the motions it checked, as its trees grew.

    Parameters
    ----------
    name : str
        The planner's name, the prefix of its entities.
    step : str
        What one timeline step is (RRTConnect: a motion check).

    Returns
    -------
    Layout
    """
    return Layout(
        series=(
            Series("tree", "free motions (tree edges)", "motions checked", _COUNT),
            Series("rejected", "motions into an obstacle", "motions checked", _MEAN),
        ),
        accumulating=(f"{name}/tree", f"{name}/rejected"),
        key=(
            "- *orange*: every motion checked free so far (the edges the trees grew by)\n"
            "- *grey*: motions that hit an obstacle (the extension was dropped)"
        ),
        step=step,
    )


def record_generation(
    recorder: Recorder,
    name: str,
    generation: int,
    population: np.ndarray,
    best: np.ndarray,
    scalars: dict[str, float],
) -> None:
    """Log one generation of a population planner.

    Parameters
    ----------
    recorder : Recorder
        Enabled.
    name : str
        The planner's name.
    generation : int
        1 for the first generation.
    population : (P, k, 2) float
        Every member's path.
    best : (k, 2) float
        The best path so far.
    scalars : dict of str to float
        The layout's series.
    """
    recorder.set_iteration(generation)
    recorder.lines(f"{name}/population", list(population), colors=POPULATION_COLOR)
    recorder.lines(f"{name}/best", [best], colors=BEST_COLOR)
    recorder.scalars(scalars)


class MotionRecorder:
    """Records an OMPL planner's motion checks while it solves.

    Each check goes at the step its iteration count has reached, as a free (tree) or rejected
    segment, and the counts once a step (BIT* checks several motions in some iterations, none
    in others).

    Parameters
    ----------
    recorder : Recorder
        Enabled.
    name : str
        The planner's name.
    step : str
        What a timeline step is.
    """

    def __init__(self, recorder: Recorder, name: str, step: str) -> None:
        self.recorder = recorder
        self.name = name
        self.solving = False
        self.free = 0
        self.rejected = 0
        self._step: int | None = None
        recorder.declare(ompl_layout(name, step))

    def start(self) -> None:
        """The search begins: record the checks from now on."""
        self.solving = True

    def stop(self) -> None:
        """The search is over: log the last step's counts.

        The simplifier's checks are not recorded.
        """
        self.solving = False
        self._counts()

    def _counts(self) -> None:
        if self._step is not None:
            self.recorder.scalars({"tree": float(self.free), "rejected": float(self.rejected)})

    def check(self, a: Sequence[float], b: Sequence[float], free: bool, iteration: int) -> None:
        """Log the motion ``a`` -> ``b`` (two (2,) states) checked at ``iteration``."""
        if not self.solving:
            return
        rec = self.recorder
        if iteration != self._step:
            self._counts()  # the step before, at its own time
            self._step = iteration
            rec.set_iteration(iteration)
        segment = np.array([[a[0], a[1]], [b[0], b[1]]], dtype=float)
        if free:
            self.free += 1
            rec.lines(f"{self.name}/tree", [segment], colors=SEARCH_COLOR)
        else:
            self.rejected += 1
            rec.lines(f"{self.name}/rejected", [segment], colors=REJECTED_COLOR)
