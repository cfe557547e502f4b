"""The paper's comparison (Section 4, Tables 2-8) re-run: every planner on every world and seed.

:func:`run_benchmark` plans each (world, planner, seed), keeps one :class:`RunRecord` per run
and summarises them per world and planner (:class:`PlannerSummary`: medians with min-max over
the seeds, the valid rate, the gap to the exact optimum) beside the paper's printed row.
Deterministic planners (:data:`DETERMINISTIC`) plan once per world, since a seed changes
nothing for them; their time is the median of ``timing_repeats`` identical plans, as a single
sample of a few milliseconds is at the mercy of the machine's load. With ``out_dir`` it
writes, per world, a Markdown table and a CSV in the layout of Tables 2-6 and a figure of
every planner's first-seed path (Figs. 6-10); the summaries of Table 7 (validity) and
Table 8 (time, also as ratios to one reference planner measured in the same run);
``runs.csv`` with every run, from which all tables can be recomputed; and
``report.md`` with all tables.

A world too large for the exact optimum (:class:`~pgpp_geo.optimum.GraphTooLarge`) still
benchmarks: its optimum is nan and reported as refused, with the reason, and an ``optimal``
planner there gets one run of status ``"refused"`` (no path, nan time) instead of stopping
the benchmark.

Examples
--------
>>> from pgpp_geo.resources import world_file
>>> from pgpp_geo.worldfile import load_world
>>> world = load_world(world_file("paper/circles-2"))
>>> bench = run_benchmark([world], ["astar8", "optimal"], [0])
>>> [(s.planner, s.runs, s.valid_runs) for s in bench.summaries]
[('astar8', 1, 1), ('optimal', 1, 1)]
"""

from __future__ import annotations

import csv
import math
import statistics
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from pgpp_geo.errors import ParameterError, PGPPError
from pgpp_geo.optimum import GraphTooLarge, shortest_path
from pgpp_geo.planners import check_options, get_planner, planner_names
from pgpp_geo.result import PlanResult
from pgpp_geo.world import World

__all__ = [
    "DEFAULT_PLANNERS",
    "DEFAULT_WORLDS",
    "DETERMINISTIC",
    "PAPER",
    "PAPER_PLANNERS",
    "PEER_PLANNERS",
    "BenchmarkResult",
    "PaperRow",
    "PlannerSummary",
    "RunRecord",
    "paper_world_files",
    "run_benchmark",
]

# The paper's five maps, in the order of its Tables 2-6.
DEFAULT_WORLDS = ("circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination")
# The paper's four planners (its column order in Tables 7-8), then two references of ours.
PAPER_PLANNERS = ("abc", "de", "astar", "pgpp")
DEFAULT_PLANNERS = ("pgpp", "abc", "de", "astar", "astar8", "optimal")
PEER_PLANNERS = ("ompl-rrtconnect", "ompl-bitstar")
# Planners whose result does not depend on the seed: run once per world.
DETERMINISTIC = frozenset({"astar", "astar8", "optimal"})
# RunRecord.status of a plan the planner refused to attempt (the world exceeds its limit).
REFUSED = "refused"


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


@dataclass(frozen=True)
class RunRecord:
    """One plan: a row of ``runs.csv``.

    Attributes
    ----------
    world, planner : str
    seed : int or None
        None for a deterministic planner's single plan.
    status : str
        ``PlanStatus`` value, or :data:`REFUSED` when the planner refused the world (the
        exact optimum's graph limit); the run then has no path and a nan time.
    valid : bool
        The exact fcl verdict on the path (False without one).
    length : float
        Path length; nan without a path.
    iterations : int
    time_s : float
        Planning wall time (validation excluded); for a deterministic planner, the median over
        the benchmark's ``timing_repeats`` identical plans.
    preset : str
        PGPP's preset (``PGPPParams.preset_name``); empty for the other planners.
    """

    world: str
    planner: str
    seed: int | None
    status: str
    valid: bool
    length: float
    iterations: int
    time_s: float
    preset: str = ""

    @classmethod
    def from_result(cls, world: str, result: PlanResult) -> RunRecord:
        return cls(
            world,
            result.planner,
            result.seed,
            result.status.value,
            result.valid,
            result.length,
            int(result.iterations),
            float(result.time_s),
            str(result.extra.get("preset", "")),
        )


# A (median, min, max) triple; nan when there are no values.
Stats = tuple[float, float, float]


def _stats(values: Sequence[float]) -> Stats:
    if not values:
        return (math.nan, math.nan, math.nan)
    return (float(statistics.median(values)), float(min(values)), float(max(values)))


@dataclass(frozen=True)
class PlannerSummary:
    """One planner on one world, over its runs (a row of Tables 2-6).

    Attributes
    ----------
    world, planner : str
    runs, valid_runs : int
    iterations, time_s : Stats
        (median, min, max) over all runs.
    length : Stats
        (median, min, max) over the runs that returned a path, valid or not (the paper
        prints DE's and ABC's lengths for invalid paths too).
    optimum : float
        Exact shortest length on the world.
    deterministic : bool
        Run once: the seed does not change the plan.
    paper : PaperRow or None
        The paper's printed row, when the world and planner are in its tables.
    refused : bool
        The planner refused the world (one run of status :data:`REFUSED`).
    preset : str
        PGPP's preset in these runs; empty for the other planners.
    """

    world: str
    planner: str
    runs: int
    valid_runs: int
    iterations: Stats
    time_s: Stats
    length: Stats
    optimum: float
    deterministic: bool
    paper: PaperRow | None
    refused: bool = False
    preset: str = ""

    @property
    def label(self) -> str:
        """The planner's name, with PGPP's preset: ``pgpp [extended]``."""
        return f"{self.planner} [{self.preset}]" if self.preset else self.planner

    @property
    def valid_rate(self) -> float:
        return self.valid_runs / self.runs if self.runs else math.nan

    @property
    def gap(self) -> float:
        """Median length / optimum - 1 (nan without a path)."""
        return self.length[0] / self.optimum - 1.0


@dataclass
class BenchmarkResult:
    """Every run and the tables made from them.

    Attributes
    ----------
    worlds, planners : list of str
        In run order.
    seeds : list of int
        The seeds of the stochastic planners.
    runs : list of RunRecord
    summaries : list of PlannerSummary
        One per (world, planner), worlds outermost.
    optimum : dict
        World name -> exact shortest length; nan where it was refused.
    reference : str
        The planner whose median time the ratios of Table 8 divide by.
    warmup : bool
        Each planner had one discarded warm-up run per world before its timed runs.
    timing_repeats : int
        How many times each deterministic planner planned each world; its time is the median.
    files : dict
        Name -> file written (empty without ``out_dir``).
    optimum_refused : dict
        World name -> why its exact optimum was not computed (only those worlds).
    """

    worlds: list[str]
    planners: list[str]
    seeds: list[int]
    runs: list[RunRecord]
    summaries: list[PlannerSummary]
    optimum: dict[str, float]
    reference: str
    warmup: bool = True
    timing_repeats: int = 1
    files: dict[str, Path] = field(default_factory=dict)
    optimum_refused: dict[str, str] = field(default_factory=dict)

    def summary(self, world: str, planner: str) -> PlannerSummary:
        """The summary of ``planner`` on ``world``."""
        for s in self.summaries:
            if s.world == world and s.planner == planner:
                return s
        raise KeyError(f"no summary for planner {planner!r} on world {world!r}")

    def time_ratio(self, world: str, planner: str) -> float:
        """Median time of ``planner`` / median time of the reference, on ``world``."""
        return (
            self.summary(world, planner).time_s[0] / self.summary(world, self.reference).time_s[0]
        )

    def success_rate(self, planner: str) -> float:
        """Valid runs / runs of ``planner`` over all worlds."""
        mine = [s for s in self.summaries if s.planner == planner]
        return sum(s.valid_runs for s in mine) / sum(s.runs for s in mine)

    # --- Markdown ------------------------------------------------------------------------

    def world_table(self, world: str) -> str:
        """Markdown table of ``world`` in the layout of Tables 2-6, the paper's row beside."""
        ref = self.reference
        optimum = (
            f"refused ({self.optimum_refused[world]})"
            if world in self.optimum_refused
            else f"{self.optimum[world]:.2f}"
        )
        lines = [
            f"Exact optimum: {optimum}. Medians [min-max] over the runs; "
            f"time ratio to {ref} measured in the same run.",
            "",
            "| Planner | Preset | Runs | Valid | Iterations | Time (s) | Time / "
            f"{ref} | Length | Gap | Paper: iterations | time (s) | length | valid |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
        ]
        for s in (s for s in self.summaries if s.world == world):
            p = s.paper
            paper = (
                f"{p.iterations} | {p.time_s:g} | {p.length:g} | "
                f"{'valid' if p.valid else 'invalid'}"
                if p
                else "| | |"
            )
            runs = f"{s.runs}{'*' if s.deterministic else ''}"
            valid = "refused" if s.refused else f"{s.valid_runs}/{s.runs}"
            lines.append(
                f"| {s.planner} | {s.preset} | {runs} | {valid} | "
                f"{_range(s.iterations, '.0f')} | {_range(s.time_s, '.3f')} | "
                f"{_num(self.time_ratio(world, s.planner), '.2f')} | {_range(s.length, '.1f')} | "
                f"{_pct(s.gap)} | {paper} |"
            )
        if any(s.deterministic for s in self.summaries if s.world == world):
            lines += ["", f"\\* deterministic: {self._deterministic_note()}."]
        return "\n".join(lines)

    def _deterministic_note(self) -> str:
        n = self.timing_repeats
        repeats = "one timed run" if n == 1 else f"time the median of {n} repeats"
        return f"one plan (the seed does not change it), {repeats}"

    def _labels(self) -> list[str]:
        """Column heads of Tables 7-8: each planner, PGPP with its preset."""
        return [self.summary(self.worlds[0], name).label for name in self.planners]

    def table7(self) -> str:
        """Markdown: valid runs per world and planner, and each planner's success rate."""
        head = "| World | " + " | ".join(self._labels()) + " |"
        lines = [head, "|---|" + "---:|" * len(self.planners)]
        for w in self.worlds:
            cells = []
            for name in self.planners:
                s = self.summary(w, name)
                paper = "" if s.paper is None else f" ({'valid' if s.paper.valid else 'invalid'})"
                valid = "refused" if s.refused else f"{s.valid_runs}/{s.runs}"
                cells.append(f"{valid}{paper}")
            lines.append(f"| {w} | " + " | ".join(cells) + " |")
        rates = []
        for name in self.planners:
            paper = _paper_success(name, self.worlds)
            extra = "" if paper is None else f" ({paper:.0%})"
            rates.append(f"{self.success_rate(name):.0%}{extra}")
        lines.append("| Success (valid) rate | " + " | ".join(rates) + " |")
        lines += ["", "In brackets: the paper's Table 7 verdict (one run per map)."]
        return "\n".join(lines)

    def table8(self) -> str:
        """Markdown: median time per world and planner, then the ratios to the reference."""
        ref = self.reference
        head = "| World | " + " | ".join(self._labels()) + " |"
        rule = "|---|" + "---:|" * len(self.planners)
        times, ratios = [head, rule], [head, rule]
        for w in self.worlds:
            t, r = [], []
            for name in self.planners:
                s = self.summary(w, name)
                paper_t = "" if s.paper is None else f" ({s.paper.time_s:g})"
                t.append(f"{_num(s.time_s[0], '.4f')}{paper_t}")
                ref_paper = PAPER.get(w, {}).get(ref)
                paper_r = (
                    f" ({s.paper.time_s / ref_paper.time_s:.1f})"
                    if s.paper is not None and ref_paper is not None
                    else ""
                )
                r.append(f"{_num(self.time_ratio(w, name), '.2f')}{paper_r}")
            times.append(f"| {w} | " + " | ".join(t) + " |")
            ratios.append(f"| {w} | " + " | ".join(r) + " |")
        return "\n".join(
            [
                "Median planning time (s); in brackets the paper's Table 8 (2016 hardware).",
                "",
                *times,
                "",
                f"Median time / median time of {ref} on the same world, same run; in "
                f"brackets the same ratio from the paper's Table 8.",
                "",
                *ratios,
            ]
        )

    def to_markdown(self) -> str:
        """All tables: one per world (Tables 2-6), then Table 7 and Table 8."""
        parts = [
            "# Benchmark",
            "",
            f"Planners: {', '.join(self.planners)}. Seeds: {_seed_text(self.seeds)} for the "
            f"stochastic planners; {', '.join(sorted(DETERMINISTIC & set(self.planners)))}: "
            f"{self._deterministic_note()}, per world. Times: planning only, validation excluded"
            + (", after one discarded warm-up run per planner and world." if self.warmup else "."),
        ]
        for w in self.worlds:
            parts += ["", f"## {w}", "", self.world_table(w)]
        parts += ["", "## Table 7: validity", "", self.table7()]
        parts += ["", "## Table 8: time", "", self.table8(), ""]
        return "\n".join(parts)

    # --- files ---------------------------------------------------------------------------

    def write(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``runs.csv``, ``<world>.md`` / ``.csv``, ``table7.*``, ``table8.*`` and
        ``report.md`` to ``out_dir``; returns them by name (also kept in ``files``)."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        files: dict[str, Path] = {}
        files["runs.csv"] = _write_csv(
            out / "runs.csv",
            list(RUN_COLUMNS),
            [[_cell(getattr(r, c)) for c in RUN_COLUMNS] for r in self.runs],
        )
        for w in self.worlds:
            files[f"{w}.md"] = _write_text(out / f"{w}.md", f"# {w}\n\n{self.world_table(w)}\n")
            rows = [self._summary_row(s) for s in self.summaries if s.world == w]
            files[f"{w}.csv"] = _write_csv(out / f"{w}.csv", list(SUMMARY_COLUMNS), rows)
        files["table7.md"] = _write_text(out / "table7.md", self.table7() + "\n")
        files["table7.csv"] = _write_csv(
            out / "table7.csv",
            ["world", "planner", "valid_runs", "runs", "valid_rate", "paper_valid"],
            [
                [
                    _cell(v)
                    for v in (
                        s.world,
                        s.planner,
                        s.valid_runs,
                        s.runs,
                        s.valid_rate,
                        _paper(s, "valid"),
                    )
                ]
                for s in self.summaries
            ],
        )
        files["table8.md"] = _write_text(out / "table8.md", self.table8() + "\n")
        files["table8.csv"] = _write_csv(
            out / "table8.csv",
            ["world", "planner", "time_median", f"ratio_to_{self.reference}", "paper_time_s"],
            [
                [
                    _cell(v)
                    for v in (
                        s.world,
                        s.planner,
                        s.time_s[0],
                        self.time_ratio(s.world, s.planner),
                        _paper(s, "time_s"),
                    )
                ]
                for s in self.summaries
            ],
        )
        files["report.md"] = _write_text(out / "report.md", self.to_markdown())
        self.files.update(files)
        return files

    def _summary_row(self, s: PlannerSummary) -> list[str]:
        p = s.paper
        values: list[Any] = [s.planner, s.preset, s.runs, s.valid_runs, s.valid_rate]
        values += [*s.iterations, *s.time_s, self.time_ratio(s.world, s.planner), *s.length]
        values += [s.optimum, s.gap, s.deterministic]
        values += (
            [None, None, None, None] if p is None else [p.iterations, p.time_s, p.length, p.valid]
        )
        return [_cell(v) for v in values]


RUN_COLUMNS = (
    "world", "planner", "preset", "seed", "status", "valid", "length", "iterations", "time_s",
)  # fmt: skip
SUMMARY_COLUMNS = (
    "planner", "preset", "runs", "valid_runs", "valid_rate",
    "iterations_median", "iterations_min", "iterations_max",
    "time_median", "time_min", "time_max", "time_ratio",
    "length_median", "length_min", "length_max",
    "optimum", "gap", "deterministic",
    "paper_iterations", "paper_time_s", "paper_length", "paper_valid",
)  # fmt: skip


def _paper(s: PlannerSummary, attr: str) -> Any:
    """The paper's ``attr`` for this summary, None when the paper has no such row."""
    return None if s.paper is None else getattr(s.paper, attr)


def _cell(value: Any) -> str:
    """A CSV cell: repr precision for floats (so they parse back equal), empty for None/nan."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> Path:
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def _write_text(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def _num(value: float, fmt: str) -> str:
    return "–" if math.isnan(value) else format(value, fmt)


def _pct(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:+.1%}"


def _range(stats: Stats, fmt: str) -> str:
    median, low, high = stats
    if math.isnan(median):
        return "–"
    if low == high:
        return format(median, fmt)
    return f"{median:{fmt}} [{low:{fmt}}-{high:{fmt}}]"


def _seed_text(seeds: Sequence[int]) -> str:
    if list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))) and len(seeds) > 2:
        return f"{seeds[0]}..{seeds[-1]} ({len(seeds)})"
    return ", ".join(map(str, seeds))


def _paper_success(planner: str, worlds: Sequence[str]) -> float | None:
    """The paper's Table 7 success rate of ``planner`` over those of ``worlds`` it covers."""
    verdicts = [PAPER[w][planner].valid for w in worlds if planner in PAPER.get(w, {})]
    return sum(verdicts) / len(verdicts) if verdicts else None


def paper_world_files() -> list[Path]:
    """The five paper world files, shipped inside the package (``pgpp_geo/worlds/paper``)."""
    from pgpp_geo.resources import world_files

    return world_files("paper")


def _check_planners(planners: Sequence[str]) -> list[str]:
    names = list(dict.fromkeys(planners))
    if not names:
        raise ParameterError("planners: expected at least one planner name, got none")
    unknown = [n for n in names if n not in planner_names()]
    if unknown:
        raise ParameterError(
            f"planners: unknown name(s) {unknown}; known: {', '.join(planner_names())}"
        )
    if any(n.startswith("ompl-") for n in names):
        from pgpp_geo.peers import PEERS_HINT, ompl_available

        if not ompl_available():
            raise ParameterError(
                f"planners: {[n for n in names if n.startswith('ompl-')]} need the ompl "
                f"package; {PEERS_HINT}"
            )
    return names


def run_benchmark(
    worlds: Sequence[World | str | Path],
    planners: Sequence[str] = DEFAULT_PLANNERS,
    seeds: Sequence[int] = tuple(range(20)),
    *,
    out_dir: str | Path | None = None,
    progress: bool = False,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    reference: str | None = None,
    warmup: bool = True,
    timing_repeats: int = 5,
) -> BenchmarkResult:
    """Plan every world with every planner and seed; summarise, and write the tables.

    Parameters
    ----------
    worlds : sequence of World or path
        World objects or world files (their ``name`` keys the paper's rows).
    planners : sequence of str
        Registry names (:data:`pgpp_geo.planners.PLANNERS`), in table order.
    seeds : sequence of int
        Seeds of the stochastic planners; those in :data:`DETERMINISTIC` plan once (seed
        None), timed ``timing_repeats`` times.
    out_dir : str or Path, optional
        Write the tables, ``runs.csv`` and one figure per world (``<world>.png``: every
        planner's path for the first seed) there.
    progress : bool
        A tqdm progress bar on stderr.
    options : mapping, optional
        Planner name -> keyword options for it, e.g. ``{"ompl-bitstar": {"time_limit": 1}}``.
    reference : str, optional
        Planner the time ratios divide by: ``pgpp`` when it runs, else the first planner.
    warmup : bool
        Before the timed runs of each planner on each world, one untimed run (first seed)
        whose result is discarded: it pays the one-time costs (module imports such as
        scipy's, the world's cached collision model and raster) that would otherwise be
        charged to whichever run comes first.
    timing_repeats : int
        A deterministic planner plans each world this many times (after the warm-up); its
        record keeps the first plan, with the median time of all of them. Must be >= 1.

    Returns
    -------
    BenchmarkResult

    Raises
    ------
    ParameterError
        Unknown planner names, no seeds, an unknown reference, ``timing_repeats`` < 1, or
        OMPL planners without the ``ompl`` package (all checked before anything runs).
    PGPPError
        A planner in :data:`DETERMINISTIC` returned different paths on its repeats.
    """
    from pgpp_geo.worldfile import load_world

    names = _check_planners(planners)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ParameterError("seeds: expected at least one seed, got none")
    if isinstance(timing_repeats, bool) or not isinstance(timing_repeats, int):
        raise ParameterError(f"timing_repeats: expected an int >= 1, got {timing_repeats!r}")
    if timing_repeats < 1:
        raise ParameterError(f"timing_repeats: must be >= 1, got {timing_repeats}")
    if reference is None:
        reference = "pgpp" if "pgpp" in names else names[0]
    elif reference not in names:
        raise ParameterError(f"reference: {reference!r} is not among the planners {names}")
    options = dict(options or {})
    stray = sorted(set(options) - set(names))
    if stray:
        raise ParameterError(f"options: for planner(s) {stray} that do not run; running: {names}")
    for name, planner_options in options.items():
        check_options(name, planner_options)
    loaded = [w if isinstance(w, World) else load_world(w) for w in worlds]
    if not loaded:
        raise ParameterError("worlds: expected at least one world, got none")
    world_names = [w.name or f"world-{i}" for i, w in enumerate(loaded)]
    if len(set(world_names)) != len(world_names):
        raise ParameterError(f"worlds: names must be distinct, got {world_names}")

    def seeds_of(name: str) -> list[int | None]:
        return [None] if name in DETERMINISTIC else list(seeds)

    total = len(loaded) * sum(len(seeds_of(n)) for n in names)
    bar = _progress_bar(total, progress)
    runs: list[RunRecord] = []
    summaries: list[PlannerSummary] = []
    optimum: dict[str, float] = {}
    refused: dict[str, str] = {}
    firsts: dict[str, list[PlanResult]] = {}
    try:
        for world, wname in zip(loaded, world_names, strict=True):
            try:
                optimum[wname] = shortest_path(world)[1]
            except GraphTooLarge as exc:
                optimum[wname], refused[wname] = math.nan, str(exc)
            firsts[wname] = []
            for name in names:
                planner = get_planner(name)
                try:
                    mine, first = _plan_all(
                        world, wname, name, planner, seeds_of(name), options.get(name, {}),
                        warmup, timing_repeats, bar,
                    )  # fmt: skip
                except GraphTooLarge:
                    # The world is beyond the planner's limit (the exact optimum's graph):
                    # one refused run instead of stopping the whole benchmark.
                    mine = [RunRecord(wname, name, None, REFUSED, False, math.nan, 0, math.nan)]
                    first = None
                    bar.update(len(seeds_of(name)))
                if first is not None:
                    firsts[wname].append(first)
                runs += mine
                summaries.append(_summarise(wname, name, mine, optimum[wname]))
    finally:
        bar.close()
    bench = BenchmarkResult(
        world_names, names, seeds, runs, summaries, optimum, reference, warmup, timing_repeats,
        optimum_refused=refused,
    )  # fmt: skip
    if out_dir is not None:
        bench.write(out_dir)
        from pgpp_geo.plot import plot_results

        for world, wname in zip(loaded, world_names, strict=True):
            png = Path(out_dir) / f"{wname}.png"
            seed_text = f"seed {seeds[0]}"
            bench.files[f"{wname}.png"] = plot_results(
                world, firsts[wname], png, title=f"{wname}: every planner, {seed_text}",
                show_explored=False,
            )  # fmt: skip
    return bench


def _plan_all(
    world: World,
    wname: str,
    name: str,
    planner: Callable[..., PlanResult],
    seeds: list[int | None],
    options: Mapping[str, Any],
    warmup: bool,
    timing_repeats: int,
    bar: Any,
) -> tuple[list[RunRecord], PlanResult]:
    """Every run of one planner on one world (after its warm-up); also the first result."""
    if warmup:
        bar.set_description(f"{wname} {name} (warm-up)")
        planner(world, seed=seeds[0], **options)
    mine: list[RunRecord] = []
    results: list[PlanResult] = []
    for seed in seeds:
        bar.set_description(f"{wname} {name}")
        result = planner(world, seed=seed, **options)
        record = RunRecord.from_result(wname, result)
        if name in DETERMINISTIC:
            again = partial(planner, world, seed=seed, **options)
            record = _repeat_timing(record, result, timing_repeats, again)
        mine.append(record)
        results.append(result)
        bar.update()
    return mine, results[0]


def _repeat_timing(
    record: RunRecord, first: PlanResult, repeats: int, plan: Callable[[], PlanResult]
) -> RunRecord:
    """``record`` (of the plan ``first``) with the median time of it and ``repeats - 1`` more
    calls of ``plan``, each of which must return ``first``'s path."""
    times = [record.time_s]
    for _ in range(repeats - 1):
        again = plan()
        if not np.array_equal(again.path, first.path):
            raise PGPPError(
                f"bench: planner {record.planner!r} on world {record.world!r} is not "
                f"deterministic: a timing repeat returned a different path "
                f"({len(again.path)} points, length {again.length:.6g}; first: "
                f"{len(first.path)} points, length {first.length:.6g})"
            )
        times.append(float(again.time_s))
    return replace(record, time_s=float(statistics.median(times)))


class _NoBar:
    """What the loop needs of a tqdm bar, doing nothing (no progress wanted)."""

    def set_description(self, text: str) -> None:
        return None

    def update(self, n: int = 1) -> None:
        return None

    def close(self) -> None:
        return None


def _progress_bar(total: int, progress: bool) -> Any:
    """A tqdm bar on stderr when ``progress``; tqdm is needed only then."""
    if not progress:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:
        raise PGPPError("bench: the progress bar needs tqdm; pip install -e '.[bench]'") from None
    return tqdm(total=total, file=sys.stderr, unit="run", leave=False)


def _summarise(world: str, planner: str, runs: list[RunRecord], optimum: float) -> PlannerSummary:
    lengths = [r.length for r in runs if not math.isnan(r.length)]
    return PlannerSummary(
        world=world,
        planner=planner,
        runs=len(runs),
        valid_runs=sum(r.valid for r in runs),
        iterations=_stats([float(r.iterations) for r in runs]),
        time_s=_stats([r.time_s for r in runs]),
        length=_stats(lengths),
        optimum=optimum,
        deterministic=planner in DETERMINISTIC,
        paper=PAPER.get(world, {}).get(planner),
        refused=all(r.status == REFUSED for r in runs),
        preset=runs[0].preset if runs else "",
    )
