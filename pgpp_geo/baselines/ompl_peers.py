"""OMPL planners (RRTConnect + path simplifier, BIT*) behind the common planner interface.

The state space is a ``RealVectorStateSpace(2)`` over the world's bounds. OMPL asks two
questions, one state or one motion per call from C++, and both are answered exactly by the
plain-Python tests of :mod:`pgpp_geo.geometry.bucket_grid` over a bucket grid of the obstacles:
"is this point free?" (``point_free``, handed to OMPL as the validity checker itself, which
reads the state's coordinates) and "is this segment free?" (a Python subclass of
``ompl.base.MotionValidator`` calling ``segment_free``), so OMPL never interpolates states
along a motion and no resolution setting is involved. Their verdicts are those of
:meth:`World.point_free` and of validation's exact kernels (the segment test was the fcl
checker's ``segment_free`` until issue 17: the same verdicts, so the same paths for the same
seed, checked on 97 plans of every family; six to eight times faster a query, since fcl's
Python bindings cost a segment object and a Python callback per broad-phase pair). Both
cost about the same at 10 obstacles as at 2000. When the compiled bucket checks are loaded
(:mod:`pgpp_geo.geometry.bucket_kernel`: a prebuilt module, found or built by
:func:`pgpp_geo.pgpp.planner.load_kernels`, which the ``pgpp`` command calls first), both
questions run their float filters compiled, with the same verdicts (a query within the
margin of a boundary goes to the plain-Python test), so the same paths, in less time
(benchmarks/bench_compiled_checks.py). The final path is still checked by
:func:`~pgpp_geo.planning.result.validated_result` like every planner's.

The wiring against the yardstick of issue 17 (benchmarks/peer_wiring.py: a bucket-grid
point checker and OMPL's discrete motion checks at a quarter of the smallest obstacle, the
way a careful Python user wires it): the exact segment test is cheaper than the discrete
checks of one motion (a valid motion of RRTConnect's default range is hundreds of states,
against a few cells and the obstacles in them), and never clips an obstacle between two
checked states, which the discrete wiring did on 20-53 % of the runs (the simplified path
runs tangent to obstacles). docs/benchmarks.md, "The peer's wiring", has the table
(benchmarks/bench_peer.py).

OMPL draws its random numbers from one global generator: each plan calls
``ompl.util.RNG.setSeed`` first. OMPL rejects the seed 0, so the seed given to OMPL is
``seed % (2**32 - 1) + 1`` (``extra["ompl_seed"]``); with that, the same seed gives the
same path in one process (checked for RRTConnect and for BIT* under an iteration budget;
BIT* under a time budget stops after however many iterations the time allowed).

``iterations`` counts the motion checks the planner asked for (the simplifier's excluded);
``max_iterations`` caps the same count (BIT*: its own iteration counter). PlanStatus has no
TIMEOUT: a plan whose time or iteration budget ran out without an exact solution is
``ITERATION_LIMIT``.

The ``ompl`` package is optional (``pip install -e '.[peers]'``); without it the planners
raise :class:`~pgpp_geo.errors.ParameterError` naming the extra to install.
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pgpp_geo.baselines.search_record import MotionRecorder
from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.bucket_grid import bucket_checks_for
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import check_int, check_positive
from pgpp_geo.planning.lifecycle import Outcome, run_plan
from pgpp_geo.planning.recorder import Recorder
from pgpp_geo.planning.result import PlanResult, PlanStatus

__all__ = ["PEERS_HINT", "missing", "ompl_available", "plan_ompl_bitstar", "plan_ompl_rrtconnect"]

PEERS_HINT = "install the peers extra: pip install -e '.[peers]'"

# Default wall-time budgets (s). RRTConnect stops at its first solution, so its budget only
# bounds a failing search; BIT* keeps improving until the budget ends.
DEFAULT_RRTCONNECT_TIME = 1.0
DEFAULT_BITSTAR_TIME = 0.5


def missing() -> str:
    """Why the OMPL planners cannot run here: "" when the ``ompl`` bindings import."""
    return "" if ompl_available() else f"the ompl package is not installed; {PEERS_HINT}"


def ompl_available() -> bool:
    """True when the ``ompl`` Python bindings import."""
    try:
        import ompl.base  # noqa: F401
    except ImportError:
        return False
    return True


def _ompl(planner: str) -> tuple[Any, Any, Any]:
    """``(ompl.base, ompl.geometric, ompl.util)``, or a ParameterError naming the extra."""
    try:
        from ompl import base, geometric, util
    except ImportError as exc:
        raise ParameterError(
            f"planner {planner!r}: the ompl package is not installed ({exc}); {PEERS_HINT}"
        ) from None
    return base, geometric, util


def _plan(
    world: World,
    name: str,
    make_planner: Callable[[Any, Any, Any], Any],
    *,
    seed: int | None,
    max_iterations: int | None,
    recorder: Recorder | None,
    time_limit: float,
    simplify: bool,
    optimise_length: bool,
    iteration_count: Callable[[Any, int], int],
    step: str = "iteration",
) -> PlanResult:
    """Plan with the OMPL planner ``make_planner(ob, og, si)`` and validate the result.

    ``iteration_count(planner, motion_checks)`` gives the planner's iteration count, used
    both for the budget and for ``iterations``; a recording logs each motion the search
    checks at that count, on a timeline whose step is one ``step``.
    """
    ob, og, ou = _ompl(name)
    time_limit = check_positive("time_limit", time_limit)
    if max_iterations is not None:  # a plain int: OMPL's binding refuses numpy's (bad_cast)
        max_iterations = check_int("max_iterations", max_iterations, 1)
    seed = secrets.randbits(32) if seed is None else seed
    ompl_seed = int(seed) % (2**32 - 1) + 1

    def search(active: Recorder | None) -> Outcome:
        t0 = time.perf_counter()
        checks = bucket_checks_for(world)
        segment_free = checks.segment_free
        motions = [0]
        # Recording: each motion the search checks, at its iteration (search_record.py).
        log = None if active is None else MotionRecorder(active, name, step)
        # The planner while it plans, for a recording's iteration count: read through this
        # list, emptied at the end, so that the validator (owned by ``si``) does not hold the
        # planner (which holds ``si``) in its closure, a cycle through C++ that Python's
        # collector cannot break (nanobind reported the leak at exit).
        current: list[Any] = []

        # ompl's classes come from a runtime import: a base the checker cannot see.
        class ExactMotionValidator(ob.MotionValidator):  # type: ignore[name-defined]
            """A motion is valid when its straight segment is free (the exact test)."""

            def checkMotion(self, a: Any, b: Any, *last_valid: Any) -> bool:
                motions[0] += 1
                if log is None:
                    return segment_free(a, b)
                free = segment_free(a, b)
                log.check(a, b, free, iteration_count(current[0], motions[0]))
                return free

        previous_level = ou.getLogLevel()
        ou.setLogLevel(ou.LOG_NONE)  # OMPL logs to stdout; it also warns on every re-seed
        try:
            ou.RNG.setSeed(ompl_seed)
            space = ob.RealVectorStateSpace(2)
            bounds = ob.RealVectorBounds(2)
            xmin, ymin, xmax, ymax = world.bounds
            bounds.setLow(0, xmin)
            bounds.setLow(1, ymin)
            bounds.setHigh(0, xmax)
            bounds.setHigh(1, ymax)
            space.setBounds(bounds)
            ss = og.SimpleSetup(space)
            si = ss.getSpaceInformation()
            ss.setStateValidityChecker(checks.point_free)  # takes the state itself
            # Built on a spare SpaceInformation: the validator keeps its constructor argument
            # alive, and ``si`` keeps its validator, so passing ``si`` makes a cycle through
            # C++ that Python's collector cannot break (every plan would leak). It never
            # reads it.
            validator = ExactMotionValidator(ob.SpaceInformation(space))
            si.setMotionValidator(validator)
            start, goal = space.allocState(), space.allocState()
            start[0], start[1] = world.start
            goal[0], goal[1] = world.goal
            ss.setStartAndGoalStates(start, goal)
            if optimise_length:
                ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
            planner = make_planner(ob, og, si)
            current.append(planner)
            ss.setPlanner(planner)
            ss.setup()
            stop = ob.timedPlannerTerminationCondition(float(time_limit))
            if max_iterations is not None:
                budget = ob.PlannerTerminationCondition(
                    lambda: iteration_count(planner, motions[0]) >= max_iterations
                )
                stop = ob.plannerOrTerminationCondition(stop, budget)
            if log is not None:
                log.start()
            ompl_status = ss.solve(stop)
            if log is not None:
                log.stop()
            solve_time = time.perf_counter() - t0
            planner_checks = motions[0]
            iterations = iteration_count(planner, planner_checks)
            path = None
            simplify_time = 0.0
            if ss.haveExactSolutionPath():
                if simplify:
                    t1 = time.perf_counter()
                    ss.simplifySolution()  # duration 0: simplify until no shortcut is left
                    simplify_time = time.perf_counter() - t1
                solution = ss.getSolutionPath()
                path = np.array(
                    [
                        (s[0], s[1])
                        for s in (solution.getState(i) for i in range(solution.getStateCount()))
                    ]
                )
        finally:
            ou.setLogLevel(previous_level)
            current.clear()
        extra = {
            "ompl_status": str(ompl_status),
            "ompl_seed": ompl_seed,
            "time_limit": float(time_limit),
            "solve_time_s": solve_time,
            "simplify_time_s": simplify_time,
            "simplified": bool(simplify and path is not None),
            "motion_checks": planner_checks,
        }
        return Outcome(path, PlanStatus.ITERATION_LIMIT, int(iterations), {"extra": extra})

    return run_plan(world, name, search, seed=seed, recorder=recorder)


def plan_ompl_rrtconnect(
    world: World,
    *,
    seed: int | None = None,
    max_iterations: int | None = None,
    recorder: Recorder | None = None,
    time_limit: float = DEFAULT_RRTCONNECT_TIME,
    simplify: bool = True,
    extension_range: float | None = None,
) -> PlanResult:
    """OMPL's RRTConnect, then OMPL's path simplifier (``SimpleSetup.simplifySolution``).

    Parameters
    ----------
    world : World
    seed : int, optional
        Seeds OMPL's global generator (see the module notes); drawn when None.
    max_iterations : int, optional
        Cap on the motion checks RRTConnect makes (each extension of a tree makes one).
    recorder : Recorder, optional
        Records every motion checked (``ompl-rrtconnect/tree``, ``.../rejected``), one
        step each, and the path.
    time_limit : float
        Wall-time budget (s) of the search; the simplifier runs to completion after it.
    simplify : bool
        Shortcut and smooth the first solution (OMPL's ``PathSimplifier``).
    extension_range : float, optional
        RRTConnect's maximum extension length (OMPL's ``range``); None leaves OMPL's
        default (a fraction of the space's extent).

    Returns
    -------
    PlanResult
        ``iterations`` = motion checks of the search; ``extra``: ``ompl_status``,
        ``ompl_seed``, ``motion_checks``, ``solve_time_s``, ``simplify_time_s``.
    """
    if extension_range is not None:
        extension_range = check_positive("extension_range", extension_range)

    def make(ob: Any, og: Any, si: Any) -> Any:
        planner = og.RRTConnect(si)
        if extension_range is not None:
            planner.setRange(extension_range)
        return planner

    return _plan(
        world, "ompl-rrtconnect", make, seed=seed, max_iterations=max_iterations,
        recorder=recorder, time_limit=time_limit, simplify=simplify, optimise_length=False,
        iteration_count=lambda planner, checks: checks, step="motion check (a tree extension)",
    )  # fmt: skip


def plan_ompl_bitstar(
    world: World,
    *,
    seed: int | None = None,
    max_iterations: int | None = None,
    recorder: Recorder | None = None,
    time_limit: float = DEFAULT_BITSTAR_TIME,
    simplify: bool = False,
    samples_per_batch: int | None = None,
) -> PlanResult:
    """OMPL's BIT* (asymptotically optimal) minimising path length within a budget.

    Parameters
    ----------
    world : World
    seed : int, optional
        As for :func:`plan_ompl_rrtconnect`.
    max_iterations : int, optional
        Cap on BIT*'s own iterations (``numIterations``); with it, a plan is reproducible.
    recorder : Recorder, optional
        Records every motion checked (``ompl-bitstar/tree``, ``.../rejected``) at its
        BIT* iteration, and the path.
    time_limit : float
        Wall-time budget (s): BIT* improves its solution until it ends.
    simplify : bool
        Also run OMPL's path simplifier on the result (off: BIT* optimises length itself).
    samples_per_batch : int, optional
        BIT*'s batch size; None leaves OMPL's default (100).

    Returns
    -------
    PlanResult
        ``iterations`` = BIT* iterations; ``extra`` as for :func:`plan_ompl_rrtconnect`.
    """
    if samples_per_batch is not None:
        samples_per_batch = check_int("samples_per_batch", samples_per_batch, 1)

    def make(ob: Any, og: Any, si: Any) -> Any:
        planner = og.BITstar(si)
        if samples_per_batch is not None:
            planner.setSamplesPerBatch(samples_per_batch)
        return planner

    return _plan(
        world, "ompl-bitstar", make, seed=seed, max_iterations=max_iterations,
        recorder=recorder, time_limit=time_limit, simplify=simplify, optimise_length=True,
        iteration_count=lambda planner, checks: int(planner.numIterations()),
        step="BIT* iteration (with the motions it checked)",
    )  # fmt: skip
