"""Path shortening: straight shortcuts and taut pulling, each step checked exactly."""

from __future__ import annotations

import numpy as np

from pgpp_geo.geometry.bucket_grid import bucket_checks_for
from pgpp_geo.geometry.collision import checker_for
from pgpp_geo.geometry.world import World

__all__ = ["TAUT_CLEARANCE", "shortcut_path", "taut_path"]


def shortcut_path(world: World, path: np.ndarray) -> np.ndarray:
    """Greedy shortcutting: from each kept vertex, jump to a far vertex in free sight.

    From vertex ``i`` the search gallops (``i + 2``, ``i + 4``, ``i + 8``, ... while
    each is in sight) and then bisects between the last vertex in sight and the first
    not: about ``2 log2(n)`` exact segment checks a kept vertex, where scanning back from
    the last vertex cost up to ``n`` (a 300-vertex path on a 10000 x 10000 world: tens of
    thousands of checks). Sight is not monotone along a path, so the vertex found is far,
    not always the farthest; each jump replaces a free sub-path by a free straight segment,
    so the path never gets longer.

    Parameters
    ----------
    world : World
    path : (n, 2) float
        A path whose segments are free.

    Returns
    -------
    (m, 2) float
        A sub-sequence of ``path`` with the same ends, m <= n, never longer.
    """
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    n = len(p)
    if n <= 2:
        return p
    # The plain-Python exact test (bucket_grid): the fcl checker's verdicts at a fifth of
    # the cost a query.
    segment_free = bucket_checks_for(world).segment_free
    kept = [0]
    while kept[-1] < n - 1:
        i = kept[-1]
        seen, step = i + 1, 1  # the next vertex is in sight: the path's own segment
        while seen + step < n and segment_free(p[i], p[seen + step]):
            seen += step
            step *= 2
        hidden = min(seen + step, n)  # not in sight, or one past the end
        while hidden - seen > 1:
            mid = (seen + hidden) // 2
            if segment_free(p[i], p[mid]):
                seen = mid
            else:
                hidden = mid
        kept.append(seen)
    return p[kept]


# taut_path's moves keep a segment at least this fraction of the world's extent off every
# obstacle, so a path pulled onto a corner does not rest within rounding of touching it.
TAUT_CLEARANCE = 1e-6


def taut_path(
    world: World, path: np.ndarray, *, passes: int = 60, steps: int = 10, tolerance: float = 1e-6
) -> np.ndarray:
    """Pull a free path taut against the exact shapes: shortcuts, then vertex relaxation.

    After :func:`shortcut_path`, every segment is split in two (so a path can bend round a
    circle with more than one vertex), and each interior vertex in turn moves towards the
    nearest point of the chord between its neighbours, as far as both its segments stay
    free (bisection on the step, each candidate checked exactly); vertices that end up in
    free sight of each other are shortcut. Passes repeat until one shortens the path by
    less than ``tolerance`` of its length. The path stays free, keeps its ends, and never
    gets longer; it converges to a locally shortest polygon round the obstacles it
    rests on, as close to them as the bisection gets, but a move never brings a segment
    nearer than :data:`TAUT_CLEARANCE` of the world's extent to an obstacle (a shortcut
    may: it only has to be free).

    Parameters
    ----------
    world : World
    path : (n, 2) float
        A path whose segments are free.
    passes : int
        Most relaxation passes.
    steps : int
        Bisection steps per vertex move (the last move is within 2^-steps of the best).
    tolerance : float
        Relative shortening below which a pass ends the relaxation.

    Returns
    -------
    (m, 2) float
    """
    checker = checker_for(world)
    segment_free = bucket_checks_for(world).segment_free
    xmin, ymin, xmax, ymax = world.bounds
    margin = TAUT_CLEARANCE * max(xmax - xmin, ymax - ymin)

    def clear(a: np.ndarray, q: np.ndarray, c: np.ndarray) -> bool:
        return min(checker.segment_clearance(a, q), checker.segment_clearance(q, c)) >= margin

    p = shortcut_path(world, path)
    for split in range(2):
        if len(p) < 2:
            return p
        if split:  # one more round after a first convergence, with the vertices doubled
            mids = (p[:-1] + p[1:]) / 2
            p = np.insert(p, np.arange(1, len(p)), mids, axis=0)
        length = _length(p)
        for _ in range(passes):
            moved = False
            for i in range(1, len(p) - 1):
                a, b, c = p[i - 1], p[i], p[i + 1]
                ac = c - a
                denom = float(ac @ ac)
                t = 0.0 if denom == 0 else min(max(float((b - a) @ ac) / denom, 0.0), 1.0)
                target = a + t * ac
                lo, hi = 0.0, 1.0
                for _ in range(steps):
                    mid = (lo + hi) / 2
                    q = b + mid * (target - b)
                    if segment_free(a, q) and segment_free(q, c):
                        lo = mid
                    else:
                        hi = mid
                    if lo == 0.0 and mid < 1.0 / 64:
                        break  # blocked right away: leave the vertex
                for _ in range(4):  # back off from an obstacle the move came too close to
                    if lo == 0 or clear(a, b + lo * (target - b), c):
                        break
                    lo /= 2
                else:
                    lo = 0.0
                if lo > 0:
                    p[i] = b + lo * (target - b)
                    moved = True
            p = shortcut_path(world, p)
            new_length = _length(p)
            if not moved or length - new_length <= tolerance * length:
                break
            length = new_length
    return p


def _length(p: np.ndarray) -> float:
    return float(np.hypot(*np.diff(p, axis=0).T).sum())
