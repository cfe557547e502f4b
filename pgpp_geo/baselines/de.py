"""The paper's DE comparator: ``scipy.optimize.differential_evolution`` over waypoint offsets.

Settings from Section 4: population 20, dimension 24, mutation factor F = 0.5 (no dithering),
crossover CR = 0.9. scipy sizes the population as ``popsize * N``; passing an explicit
``init`` array of 20 vectors (drawn from the plan's generator) gives exactly 20. No
polishing (the paper's DE has none). The whole trial population is evaluated in one
vectorised call per generation (``vectorized=True``, hence ``updating='deferred'``).

The paper names no strategy. The default is ``rand1bin``: with 20 individuals in 24
dimensions, ``best1bin`` collapses the population onto its first best zigzag within about
200 generations (all individuals equal; path lengths 1.2-2.5 times the optimum on the paper's
maps), while ``rand1bin`` ends within a few percent of the optimum, sometimes grazing an
obstacle, which is the paper's picture. ``strategy`` accepts any scipy strategy name.

The run stops after ``max_iterations`` generations, or earlier at scipy's convergence test
(spread of the population's costs at most ``tol`` times their mean) when ``tol > 0``; the
default ``tol = 0`` stops only when the population has become identical.

``iterations`` counts generations (``nit``). When a recorder is enabled, each generation
(timeline steps 1 .. ``nit``) records the population's paths (``de/population``), the best
path (``de/best``), and ``best_cost``, ``best_length``, ``best_threat`` and
``population_mean_cost`` (of the trial vectors evaluated in that generation).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import OptimizeResult, differential_evolution

from pgpp_geo.baselines.search_record import population_layout, record_generation
from pgpp_geo.baselines.waypoints import (
    DEFAULT_SAMPLES_PER_SEGMENT,
    DEFAULT_THREAT_WEIGHT,
    DEFAULT_WAYPOINTS,
    WaypointProblem,
    check_batch,
    plan_waypoints,
)
from pgpp_geo.errors import ParameterError
from pgpp_geo.geometry.world import World
from pgpp_geo.limits import check_int, check_number
from pgpp_geo.planning.lifecycle import Outcome
from pgpp_geo.planning.recorder import Recorder
from pgpp_geo.planning.result import PlanResult

__all__ = ["DEFAULT_DE_GENERATIONS", "plan_de"]

# Generation budget when the caller gives none; the paper's DE stopped after 39-468.
DEFAULT_DE_GENERATIONS = 1000
# scipy's strategy names (the string forms its differential_evolution accepts).
STRATEGIES = (
    "best1bin", "best1exp", "rand1bin", "rand1exp", "rand2bin", "rand2exp", "best2bin",
    "best2exp", "currenttobest1bin", "currenttobest1exp", "randtobest1bin", "randtobest1exp",
)  # fmt: skip


def plan_de(
    world: World,
    *,
    seed: int | None = None,
    max_iterations: int | None = None,
    recorder: Recorder | None = None,
    population: int = 20,
    n_waypoints: int = DEFAULT_WAYPOINTS,
    mutation: float = 0.5,
    recombination: float = 0.9,
    strategy: str = "rand1bin",
    threat_weight: float = DEFAULT_THREAT_WEIGHT,
    samples_per_segment: int = DEFAULT_SAMPLES_PER_SEGMENT,
    max_offset: float | None = None,
    tol: float = 0.0,
) -> PlanResult:
    """Differential evolution of waypoint Y offsets (the paper's DE).

    Parameters
    ----------
    world : World
    seed : int, optional
        Seeds ``np.random.default_rng``, which draws the initial population and drives scipy.
    max_iterations : int, optional
        Generation budget (default :data:`DEFAULT_DE_GENERATIONS`).
    recorder : Recorder, optional
    population : int
        Individuals, >= 5 (the paper: 20).
    n_waypoints : int
        Decision dimension (the paper: 24).
    mutation : float
        Differential weight F in [0, 2] (the paper: 0.5).
    recombination : float
        Crossover probability CR in [0, 1] (the paper: 0.9).
    strategy : str
        scipy's DE strategy (``rand1bin``, ``best1bin``, ...).
    threat_weight, samples_per_segment, max_offset
        See :class:`~pgpp_geo.baselines.waypoints.WaypointProblem`.
    tol : float
        scipy's relative convergence tolerance, >= 0.

    Returns
    -------
    PlanResult
        SOLVED or INVALID_PATH after the exact check of the best path. ``extra``: ``cost``,
        ``threat``, ``threat_weight``, ``strategy``, ``evaluations`` (of the whole
        population, one per generation), ``converged``.
    """
    population = check_int("population", population, 5)
    generations = check_int(
        "max_iterations", DEFAULT_DE_GENERATIONS if max_iterations is None else max_iterations, 1
    )
    mutation = check_number("mutation", mutation, 0.0, 2.0)
    if mutation == 2.0:  # scipy's range is [0, 2)
        raise ParameterError(f"mutation: must be a number in [0, 2), got {mutation!r}")
    recombination = check_number("recombination", recombination, 0.0, 1.0)
    # Relative, so 1 already stops at the first generation; 1e308 overflowed scipy's test.
    tol = check_number("tol", tol, 0.0, 1.0)
    check_batch("population", population, n_waypoints, samples_per_segment)
    if strategy not in STRATEGIES:
        raise ParameterError(f"strategy: must be one of {', '.join(STRATEGIES)}, got {strategy!r}")

    def search(
        problem: WaypointProblem, rng: np.random.Generator, recorder: Recorder | None
    ) -> Outcome:
        init = problem.sample(rng, population)
        last_mean = [math.nan]

        def objective(x: np.ndarray) -> np.ndarray:
            # scipy passes the trial vectors as columns, (N, S).
            costs = problem.cost(x.T)
            if recorder is not None:
                last_mean[0] = float(costs.mean())
            return costs

        generation = [0]
        if recorder is not None:
            recorder.declare(population_layout("de", "individuals"))

        def callback(intermediate_result: OptimizeResult) -> None:
            assert recorder is not None  # the callback is passed only when recording
            generation[0] += 1
            cost, length, threat = problem.evaluate(intermediate_result.x)
            record_generation(
                recorder,
                "de",
                generation[0],
                problem.decode(intermediate_result.population),
                problem.decode(intermediate_result.x),
                {
                    "best_cost": float(cost),
                    "best_length": float(length),
                    "best_threat": float(threat),
                    "population_mean_cost": last_mean[0],
                },
            )

        res = differential_evolution(
            objective,
            bounds=problem.bounds,
            strategy=strategy,
            maxiter=generations,
            tol=tol,
            mutation=mutation,
            recombination=recombination,
            rng=rng,
            callback=callback if recorder is not None else None,
            polish=False,
            init=init,
            vectorized=True,
            updating="deferred",
        )
        return problem.outcome(
            res.x, int(res.nit), strategy=strategy, evaluations=int(res.nfev),
            converged=bool(res.success),
        )  # fmt: skip

    return plan_waypoints(
        world, "de", search, seed=seed, recorder=recorder, n_waypoints=n_waypoints,
        threat_weight=threat_weight, samples_per_segment=samples_per_segment,
        max_offset=max_offset,
    )  # fmt: skip
