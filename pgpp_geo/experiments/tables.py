"""Summaries and report writers: the tables of Tables 2-8 from run records, and the files.

:class:`PlannerSummary` is one planner (or configuration) on one world over its runs:
medians with min-max over the seeds, the valid rate and the gap to the exact optimum,
beside the paper's printed row. :class:`BenchmarkResult` holds the runs and the summaries
and renders them: one table per world in the layout of Tables 2-6, Table 7 (validity),
Table 8 (time, also as ratios to one reference planner measured in the same run), and
writes them with ``runs.csv`` and ``report.md``.

A world's ``name`` becomes a file name only through :func:`file_stems`: unsafe characters
replaced, names that would overwrite the run or report files renamed, clashes numbered,
so that nothing is written outside the output folder or over another file.
"""

from __future__ import annotations

import csv
import math
import os
import re
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.paper_tables import PAPER, PaperRow, paper_success
from pgpp_geo.experiments.records import REFUSED, RUN_COLUMNS, RunRecord, cell
from pgpp_geo.planning.registry import is_deterministic

__all__ = [
    "SUMMARY_COLUMNS",
    "BenchmarkResult",
    "PlannerSummary",
    "Stats",
    "file_stems",
    "prepare_out_dir",
    "stats_of",
    "stats_text",
    "summarise",
    "write_csv",
    "write_text",
]

# A (median, min, max) triple; nan when there are no values.
Stats = tuple[float, float, float]


def stats_of(values: Sequence[float]) -> Stats:
    """(median, min, max) of ``values``, (n,) float; three nans for n = 0."""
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
        """Share of the runs whose path passed the exact check; nan without runs."""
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
    figure_errors : dict
        World name -> why its figure was not written (only those worlds).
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
    figure_errors: dict[str, str] = field(default_factory=dict)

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
                f"{stats_text(s.iterations, '.0f')} | {stats_text(s.time_s, '.3f')} | "
                f"{_num(self.time_ratio(world, s.planner), '.2f')} | "
                f"{stats_text(s.length, '.1f')} | "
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
            paper_rate = paper_success(name, self.worlds)
            extra = "" if paper_rate is None else f" ({paper_rate:.0%})"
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
        deterministic = sorted(p for p in self.planners if is_deterministic(p))
        parts = [
            "# Benchmark",
            "",
            f"Planners: {', '.join(self.planners)}. Seeds: {_seed_text(self.seeds)} for the "
            f"stochastic planners; {', '.join(deterministic)}: "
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
        """Write the runs, tables and report to ``out_dir``; returns them by name.

        ``runs.csv``, ``<world>.md`` / ``.csv``, ``table7.*``, ``table8.*`` and ``report.md``;
        the names are also kept in ``files``.

        A world's file stem is its name made safe (:func:`file_stems`).
        """
        out = prepare_out_dir(out_dir)
        files: dict[str, Path] = {}
        files["runs.csv"] = write_csv(
            out / "runs.csv", list(RUN_COLUMNS), [r.row() for r in self.runs]
        )
        stems = file_stems(self.worlds)
        for w in self.worlds:
            stem = stems[w]
            files[f"{stem}.md"] = write_text(
                out / f"{stem}.md", f"# {w}\n\n{self.world_table(w)}\n"
            )
            rows = [self._summary_row(s) for s in self.summaries if s.world == w]
            files[f"{stem}.csv"] = write_csv(out / f"{stem}.csv", list(SUMMARY_COLUMNS), rows)
        files["table7.md"] = write_text(out / "table7.md", self.table7() + "\n")
        files["table7.csv"] = write_csv(
            out / "table7.csv",
            ["world", "planner", "valid_runs", "runs", "valid_rate", "paper_valid"],
            [
                [
                    cell(v)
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
        files["table8.md"] = write_text(out / "table8.md", self.table8() + "\n")
        files["table8.csv"] = write_csv(
            out / "table8.csv",
            ["world", "planner", "time_median", f"ratio_to_{self.reference}", "paper_time_s"],
            [
                [
                    cell(v)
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
        files["report.md"] = write_text(out / "report.md", self.to_markdown())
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
        return [cell(v) for v in values]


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


# Stems of the files a report writes besides the per-world ones (compared case-blind).
RESERVED_STEMS = frozenset({"runs", "report", "table7", "table8", "summary", "sweep", "worlds"})

# Longest file stem made from a world name.
_MAX_STEM = 80


def file_stems(names: Sequence[str]) -> dict[str, str]:
    """A safe, distinct file stem for each world name.

    Characters other than letters, digits, ``.``, ``_`` and ``-`` become ``_`` (so no
    ``/``, ``..`` or absolute path survives), leading and trailing dots and dashes go, a
    stem of :data:`RESERVED_STEMS` gets a ``world-`` prefix, and a stem already taken
    (case-blind) gets ``-2``, ``-3``...

    Examples
    --------
    >>> list(file_stems(["circles-1", "../../x", "/etc/passwd", "runs", "X"]).values())
    ['circles-1', 'x', 'etc_passwd', 'world-runs', 'X-2']
    """
    stems: dict[str, str] = {}
    taken: set[str] = set()
    for name in names:
        if name in stems:
            continue
        stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._-")[:_MAX_STEM] or "world"
        if stem.lower() in RESERVED_STEMS:
            stem = f"world-{stem}"
        base, k = stem, 2
        while stem.lower() in taken:
            stem, k = f"{base}-{k}", k + 1
        taken.add(stem.lower())
        stems[name] = stem
    return stems


def prepare_out_dir(out_dir: str | Path) -> Path:
    """Make ``out_dir`` and prove it writable (a probe file written and removed).

    Called before any planning, so that a bad ``--out`` costs nothing.

    Raises
    ------
    ParameterError
        When the folder cannot be made or written, naming it and why.
    """
    out = Path(out_dir)
    if str(out_dir) == "":
        raise ParameterError("--out: must name a folder, got ''")
    probe = out / f".pgpp-write-probe-{os.getpid()}"
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ParameterError(f"--out {out}: cannot write there ({exc.strerror or exc})") from None
    return out


def write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> Path:
    """Write ``header`` and ``rows`` to ``path`` as CSV, UTF-8; returns ``path``."""
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path``, UTF-8; returns ``path``."""
    path.write_text(text, encoding="utf-8")
    return path


def _num(value: float, fmt: str) -> str:
    return "–" if math.isnan(value) else format(value, fmt)


def _pct(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:+.1%}"


def stats_text(stats: Stats, fmt: str) -> str:
    """``median [min-max]`` in ``fmt``; the median alone when min = max, ``–`` for nan."""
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


def summarise(world: str, planner: str, runs: list[RunRecord], optimum: float) -> PlannerSummary:
    """The :class:`PlannerSummary` of ``planner``'s ``runs`` on ``world``.

    ``optimum`` is the world's exact shortest length. The lengths are those of the runs that
    returned a path; the planner refused the world when every run has status :data:`REFUSED`.
    """
    lengths = [r.length for r in runs if not math.isnan(r.length)]
    return PlannerSummary(
        world=world,
        planner=planner,
        runs=len(runs),
        valid_runs=sum(r.valid for r in runs),
        iterations=stats_of([float(r.iterations) for r in runs]),
        time_s=stats_of([r.time_s for r in runs]),
        length=stats_of(lengths),
        optimum=optimum,
        deterministic=is_deterministic(planner),
        paper=PAPER.get(world, {}).get(planner),
        refused=all(r.status == REFUSED for r in runs),
        preset=runs[0].preset if runs else "",
    )
