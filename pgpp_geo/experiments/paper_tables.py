"""The paper's printed numbers (Zhou et al. 2016, Tables 2-8): its data, not results of ours."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["PAPER", "PAPER_PLANNERS", "PaperRow", "paper_success"]

# The paper's four planners (its column order in Tables 7-8).
PAPER_PLANNERS = ("abc", "de", "astar", "pgpp")


@dataclass(frozen=True)
class PaperRow:
    """One planner's row as printed in the paper (its data, not a result of ours)."""

    iterations: int
    time_s: float
    length: float
    valid: bool


def _rows(abc: tuple, de: tuple, astar: tuple, pgpp: tuple) -> dict[str, PaperRow]:
    return {
        name: PaperRow(*row)
        for name, row in zip(PAPER_PLANNERS, (abc, de, astar, pgpp), strict=True)
    }


# Zhou et al. 2016: (iteration times, time-consuming (s), route length) from Tables 2-6, the
# valid / invalid verdict from Table 7 (the times repeat as Table 8). Same numbers as
# worlds/paper/README.md.
PAPER: dict[str, dict[str, PaperRow]] = {
    # Table 2 (Sect. 4.1, first test, Fig. 6); DE invalid (enters obstacle 2).
    "circles-1": _rows(
        (721, 0.79, 129, True), (86, 0.27, 127, False), (1244, 0.95, 127, True),
        (65, 0.05, 131, True),
    ),
    # Table 3 (Sect. 4.1, second test, Fig. 7).
    "circles-2": _rows(
        (283, 0.22, 110, True), (468, 0.6, 118, True), (1043, 0.8, 111, True),
        (65, 0.03, 111, True),
    ),
    # Table 4 (Sect. 4.2, first test, Fig. 8); DE invalid (enters obstacle 4).
    "rectangles-1": _rows(
        (2046, 1.26, 110, True), (74, 0.12, 112, False), (446, 0.34, 111, True),
        (55, 0.03, 115, True),
    ),
    # Table 5 (Sect. 4.2, second test, Fig. 9).
    "rectangles-2": _rows(
        (933, 0.62, 126, True), (39, 0.07, 121, True), (1422, 1.09, 127, True),
        (66, 0.05, 133, True),
    ),
    # Table 6 (Sect. 4.3, Fig. 10); ABC invalid (enters obstacles 15 and 16).
    "combination": _rows(
        (963, 1.15, 120, False), (98, 0.22, 124, True), (815, 0.62, 123, True),
        (65, 0.03, 129, True),
    ),
}  # fmt: skip


def paper_success(planner: str, worlds: Sequence[str]) -> float | None:
    """The paper's Table 7 success rate of ``planner`` over those of ``worlds`` it covers."""
    verdicts = [PAPER[w][planner].valid for w in worlds if planner in PAPER.get(w, {})]
    return sum(verdicts) / len(verdicts) if verdicts else None
