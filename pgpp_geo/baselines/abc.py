"""The paper's ABC comparator: Karaboga's artificial bee colony over waypoint offsets.

Colony of 20 (Section 4): 10 employed bees, one per food source, and 10 onlookers. One
generation (cycle):

1. Employed phase: each source ``x_i`` tries ``v = x_i`` with one random dimension ``j``
   moved to ``x_ij + phi (x_ij - x_kj)``, ``phi ~ U(-1, 1)``, ``k != i`` a random other
   source, clipped into the bounds; greedy selection; a failed try adds one to the source's
   trial counter.
2. Onlooker phase: each onlooker picks a source by roulette on the fitness
   ``1 / (1 + f)`` (``f >= 0`` here, as length and threat are) and tries it the same way.
3. Scout phase: the source with the most trials, if above ``limit``, is replaced by a random
   one (Karaboga's one scout per cycle). The default limit is ``sources * N`` = 240, the
   usual choice in Karaboga and Basturk (2007).

The employed phase is vectorised over the sources (every try built from the cycle's
starting positions, a synchronous variant of the sequential original); the onlookers' tries
are evaluated together and then applied in turn, so two onlookers on one source both count.
The best source ever seen is kept apart from the colony.

``iterations`` counts generations. When a recorder is enabled, each generation (timeline
steps 1 .. ``iterations``) records the best path (``abc/best``), the food sources' paths
(``abc/population``) and ``best_cost``,
``best_length``, ``best_threat`` and ``population_mean_cost`` (of the sources).
"""

from __future__ import annotations

import numpy as np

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
from pgpp_geo.limits import check_int
from pgpp_geo.planning.lifecycle import Outcome
from pgpp_geo.planning.recorder import Recorder
from pgpp_geo.planning.result import PlanResult

__all__ = ["DEFAULT_ABC_GENERATIONS", "plan_abc"]

# Generation budget when the caller gives none; the paper's ABC stopped after 283-2046.
DEFAULT_ABC_GENERATIONS = 1000


def _fitness(cost: np.ndarray) -> np.ndarray:
    """Karaboga's fitness: 1 / (1 + f) for f >= 0, 1 + |f| otherwise."""
    return np.where(cost >= 0, 1.0 / (1.0 + np.abs(cost)), 1.0 + np.abs(cost))


def _neighbours(
    rng: np.random.Generator, x: np.ndarray, chosen: np.ndarray, problem: WaypointProblem
) -> np.ndarray:
    """One-dimension moves of the sources ``chosen`` (m,) towards random partners: (m, N)."""
    n_sources, dim = x.shape
    m = len(chosen)
    # A partner k != i: draw from the other n - 1 sources and skip over i.
    partner = rng.integers(0, n_sources - 1, size=m)
    partner += partner >= chosen
    j = rng.integers(0, dim, size=m)
    phi = rng.uniform(-1.0, 1.0, size=m)
    v = x[chosen].copy()
    rows = np.arange(m)
    v[rows, j] += phi * (v[rows, j] - x[partner, j])
    return problem.clip(v)


def plan_abc(
    world: World,
    *,
    seed: int | None = None,
    max_iterations: int | None = None,
    recorder: Recorder | None = None,
    colony: int = 20,
    limit: int | None = None,
    n_waypoints: int = DEFAULT_WAYPOINTS,
    threat_weight: float = DEFAULT_THREAT_WEIGHT,
    samples_per_segment: int = DEFAULT_SAMPLES_PER_SEGMENT,
    max_offset: float | None = None,
) -> PlanResult:
    """Artificial bee colony over waypoint Y offsets (the paper's ABC).

    Parameters
    ----------
    world : World
    seed : int, optional
        Seeds ``np.random.default_rng``, the only source of randomness.
    max_iterations : int, optional
        Generations (default :data:`DEFAULT_ABC_GENERATIONS`).
    recorder : Recorder, optional
    colony : int
        Bees, even and >= 4: half employed (one per food source), half onlookers.
    limit : int, optional
        Failed tries after which a source is abandoned; default ``colony / 2 * N``.
    n_waypoints, threat_weight, samples_per_segment, max_offset
        See :class:`~pgpp_geo.baselines.waypoints.WaypointProblem`.

    Returns
    -------
    PlanResult
        SOLVED or INVALID_PATH after the exact check of the best path. ``extra``: ``cost``,
        ``threat``, ``threat_weight``, ``limit``, ``evaluations``, ``scouts``.
    """
    colony = check_int("colony", colony, 4)
    if colony % 2:
        raise ParameterError(f"colony: must be even (half employed, half onlookers), got {colony}")
    generations = check_int(
        "max_iterations", DEFAULT_ABC_GENERATIONS if max_iterations is None else max_iterations, 1
    )
    n_sources = colony // 2
    check_batch("colony", n_sources, n_waypoints, samples_per_segment)

    def search(
        problem: WaypointProblem, rng: np.random.Generator, recorder: Recorder | None
    ) -> Outcome:
        sources_limit = n_sources * problem.n_waypoints if limit is None else limit
        exhausted = check_int("limit", sources_limit, 1)
        x = problem.sample(rng, n_sources)
        cost = problem.cost(x)
        trials = np.zeros(n_sources, dtype=int)
        best = int(np.argmin(cost))
        best_x, best_cost = x[best].copy(), float(cost[best])
        evaluations = n_sources
        scouts = 0
        all_sources = np.arange(n_sources)
        if recorder is not None:
            recorder.declare(population_layout("abc", "food sources"))

        for generation in range(generations):
            # Employed bees: one try per source, greedy.
            v = _neighbours(rng, x, all_sources, problem)
            cv = problem.cost(v)
            better = cv < cost
            x[better], cost[better] = v[better], cv[better]
            trials = np.where(better, 0, trials + 1)
            # Onlookers: sources by roulette on fitness, tries evaluated together, applied in turn.
            fit = _fitness(cost)
            total = fit.sum()
            # Every source infinitely costly (a threat weight near the float maximum): no
            # preference, where the roulette's 0 / 0 was a ValueError.
            chosen = rng.choice(n_sources, size=n_sources, p=fit / total if total > 0 else None)
            v = _neighbours(rng, x, chosen, problem)
            cv = problem.cost(v)
            for i, vi, ci in zip(chosen.tolist(), v, cv.tolist(), strict=True):
                if ci < cost[i]:
                    x[i], cost[i], trials[i] = vi, ci, 0
                else:
                    trials[i] += 1
            evaluations += 2 * n_sources
            k = int(np.argmin(cost))
            if cost[k] < best_cost:
                best_x, best_cost = x[k].copy(), float(cost[k])
            # Scout: the most-tried source, if exhausted, is replaced by a random one.
            worst = int(np.argmax(trials))
            if trials[worst] > exhausted:
                x[worst] = problem.sample(rng, 1)[0]
                cost[worst] = problem.cost(x[worst])
                trials[worst] = 0
                evaluations += 1
                scouts += 1
            if recorder is not None:
                _, length, threat = problem.evaluate(best_x)
                record_generation(
                    recorder,
                    "abc",
                    generation + 1,
                    problem.decode(x),
                    problem.decode(best_x),
                    {
                        "best_cost": best_cost,
                        "best_length": float(length),
                        "best_threat": float(threat),
                        "population_mean_cost": float(cost.mean()),
                    },
                )

        return problem.outcome(
            best_x, generations, best_cost, limit=exhausted, evaluations=evaluations,
            scouts=scouts,
        )  # fmt: skip

    return plan_waypoints(
        world, "abc", search, seed=seed, recorder=recorder, n_waypoints=n_waypoints,
        threat_weight=threat_weight, samples_per_segment=samples_per_segment,
        max_offset=max_offset,
    )  # fmt: skip
