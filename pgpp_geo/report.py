"""Reports of run records (a sweep's or a bench's ``runs.csv``), grouped by any column.

:func:`group_summary` summarises each group (success rate, length / exact optimum, time,
the worker count the times were measured with); a column is any of
:data:`~pgpp_geo.runs.RUN_COLUMNS` or any setting in the ``params`` JSON
(``branch_probability``...). :func:`bench_tables` gives, when ``world`` is among the
groups, the same tables as ``pgpp bench`` (Tables 2-6 per world, Table 7, Table 8), each
group of the other columns standing as one planner. :func:`write_report` writes both, as
Markdown and CSV, and three figures (success rate, length / optimum, time per group).

Examples
--------
>>> from pgpp_geo.runs import RunRecord
>>> rows = [RunRecord("w", "pgpp", s, "solved", True, 110.0 + s, 25, 0.01, "default",
...                   optimum=100.0) for s in range(3)]
>>> [(g.key, g.runs, g.success_rate, g.ratio[0]) for g in group_summary(rows, ["planner"])]
[(('pgpp',), 3, 1.0, 1.11)]
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pgpp_geo.errors import ParameterError
from pgpp_geo.paper_tables import PAPER
from pgpp_geo.runner import DETERMINISTIC
from pgpp_geo.runs import ERROR, RUN_COLUMNS, RunRecord, cell, read_runs
from pgpp_geo.tables import (
    BenchmarkResult,
    Stats,
    file_stems,
    prepare_out_dir,
    stats_of,
    stats_text,
    summarise,
    write_csv,
    write_text,
)

__all__ = [
    "DEFAULT_GROUPS",
    "GroupSummary",
    "bench_tables",
    "column_value",
    "group_summary",
    "load_runs",
    "write_report",
]

# The grouping of `pgpp bench`'s tables: one row per world and planner (with its preset).
DEFAULT_GROUPS = ("world", "planner", "preset")


def load_runs(paths: Sequence[str | Path]) -> list[RunRecord]:
    """Every row of the given ``runs.csv`` files (a folder means its ``runs.csv``).

    Raises
    ------
    ParameterError
        For a missing file or one of other columns.
    """
    rows: list[RunRecord] = []
    for given in paths:
        p = Path(given)
        if p.is_dir():
            p = p / "runs.csv"
        if not p.is_file():
            raise ParameterError(f"{p}: no such results file (a sweep's folder or runs.csv)")
        rows += read_runs(p)
    return rows


def column_value(record: RunRecord, column: str) -> Any:
    """``record``'s value in ``column``: a field, or a setting of its ``params`` JSON (None
    when the planner has no such setting)."""
    if column in RUN_COLUMNS:
        return getattr(record, column)
    return _params(record).get(column)


_PARAMS_CACHE: dict[str, dict[str, Any]] = {}


def _params(record: RunRecord) -> dict[str, Any]:
    if record.params not in _PARAMS_CACHE:
        _PARAMS_CACHE[record.params] = json.loads(record.params) if record.params else {}
    return _PARAMS_CACHE[record.params]


@dataclass(frozen=True)
class GroupSummary:
    """One group of runs.

    Attributes
    ----------
    key : tuple
        The group's values of the grouping columns.
    runs, solved, valid, errors : int
    length : Stats
        (median, min, max) over the runs with a path.
    ratio : Stats
        Length / exact optimum over the valid runs of worlds whose optimum is known.
    time_s : Stats
        Over the runs with a time.
    workers : tuple of int
        The worker counts the times were measured with (1: sequential).
    """

    key: tuple[Any, ...]
    runs: int
    solved: int
    valid: int
    errors: int
    length: Stats
    ratio: Stats
    time_s: Stats
    workers: tuple[int, ...]

    @property
    def success_rate(self) -> float:
        """Valid runs / runs."""
        return self.valid / self.runs if self.runs else math.nan


def _check_columns(records: Sequence[RunRecord], by: Sequence[str]) -> None:
    known = set(RUN_COLUMNS)
    for r in records:
        known |= set(_params(r))
    unknown = [c for c in by if c not in known]
    if unknown:
        raise ParameterError(
            f"--by: unknown column(s) {unknown}; known: {', '.join(sorted(known))}"
        )


def _groups(records: Sequence[RunRecord], by: Sequence[str]) -> dict[tuple, list[RunRecord]]:
    groups: dict[tuple, list[RunRecord]] = {}
    for r in records:
        groups.setdefault(tuple(column_value(r, c) for c in by), []).append(r)
    return groups


def group_summary(records: Sequence[RunRecord], by: Sequence[str]) -> list[GroupSummary]:
    """One :class:`GroupSummary` per distinct value of the ``by`` columns, in first-seen
    order.

    Raises
    ------
    ParameterError
        For a column that is neither a run column nor a setting of any run.
    """
    _check_columns(records, by)
    out = []
    for key, rows in _groups(records, by).items():
        ratios = [
            r.length / r.optimum
            for r in rows
            if r.valid and r.optimum > 0 and not math.isnan(r.length)
        ]
        out.append(
            GroupSummary(
                key=key,
                runs=len(rows),
                solved=sum(r.status == "solved" for r in rows),
                valid=sum(r.valid for r in rows),
                errors=sum(r.status == ERROR for r in rows),
                length=stats_of([r.length for r in rows if not math.isnan(r.length)]),
                ratio=stats_of(ratios),
                time_s=stats_of([r.time_s for r in rows if not math.isnan(r.time_s)]),
                workers=tuple(sorted({r.workers for r in rows})),
            )
        )
    return out


def _text(value: Any) -> str:
    return "" if value is None else str(value).replace("|", "\\|")


def summary_markdown(summaries: Sequence[GroupSummary], by: Sequence[str]) -> str:
    """The grouped table in Markdown."""
    head = " | ".join(by)
    lines = [
        f"| {head} | Runs | Solved | Valid | Success | Length | Length / optimum | "
        "Time (s) | Workers | Errors |",
        "|" + "---|" * len(by) + "---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for g in summaries:
        keys = " | ".join(_text(v) for v in g.key)
        lines.append(
            f"| {keys} | {g.runs} | {g.solved} | {g.valid} | {g.success_rate:.0%} | "
            f"{stats_text(g.length, '.1f')} | {stats_text(g.ratio, '.3f')} | "
            f"{stats_text(g.time_s, '.4f')} | "
            f"{','.join(map(str, g.workers))} | {g.errors} |"
        )
    return "\n".join(lines)


SUMMARY_CSV_COLUMNS = (
    "runs", "solved", "valid", "success_rate",
    "length_median", "length_min", "length_max",
    "ratio_median", "ratio_min", "ratio_max",
    "time_median", "time_min", "time_max", "workers", "errors",
)  # fmt: skip


def _summary_rows(summaries: Sequence[GroupSummary]) -> list[list[str]]:
    return [
        [cell(v) for v in g.key]
        + [cell(v) for v in (g.runs, g.solved, g.valid, g.success_rate)]
        + [cell(v) for v in (*g.length, *g.ratio, *g.time_s)]
        + [" ".join(map(str, g.workers)), str(g.errors)]
        for g in summaries
    ]


def bench_tables(
    records: Sequence[RunRecord], by: Sequence[str], reference: str | None = None
) -> BenchmarkResult | None:
    """``pgpp bench``'s tables of ``records``: each group of the ``by`` columns but
    ``world`` stands as one planner (labelled ``pgpp [extended]``...); None without
    ``world`` in ``by`` or when some group lacks runs on some world."""
    if "world" not in by or not records:
        return None
    others = [c for c in by if c != "world"]
    labelled: dict[tuple[str, str], list[RunRecord]] = {}
    planners_of: dict[str, set[str]] = {}
    for r in records:
        values = {c: column_value(r, c) for c in others}
        label = _label(values)
        labelled.setdefault((r.world, label), []).append(r)
        planners_of.setdefault(label, set()).add(r.planner)
    worlds = list(dict.fromkeys(r.world for r in records))
    labels = list(dict.fromkeys(label for _, label in labelled))
    if any((w, label) not in labelled for w in worlds for label in labels):
        return None
    optimum = {}
    for w in worlds:
        known = [r.optimum for r in records if r.world == w and not math.isnan(r.optimum)]
        optimum[w] = known[0] if known else math.nan
    summaries = []
    for w in worlds:
        for label in labels:
            runs = labelled[(w, label)]
            (planner,) = planners_of[label] if len(planners_of[label]) == 1 else ("",)
            s = summarise(w, label, runs, optimum[w])
            summaries.append(
                replace(
                    s,
                    preset="",
                    deterministic=planner in DETERMINISTIC,
                    paper=PAPER.get(w, {}).get(planner),
                )
            )
    if reference is None:
        reference = next((x for x in labels if x.split(" ")[0] == "pgpp"), labels[0])
    elif reference not in labels:
        raise ParameterError(f"--reference: {reference!r} is not among {labels}")
    seeds = sorted({r.seed for r in records if r.seed is not None})
    return BenchmarkResult(worlds, labels, seeds, list(records), summaries, optimum, reference)


def _label(values: dict[str, Any]) -> str:
    """``pgpp [extended]``; with more columns ``pgpp [extended, branch_probability=0.3]``."""
    planner = values.get("planner")
    rest = []
    for column, value in values.items():
        if column == "planner" or value in (None, ""):
            continue
        rest.append(str(value) if column == "preset" else f"{column}={value}")
    head = str(planner) if planner is not None else ""
    tail = ", ".join(rest)
    if head and tail:
        return f"{head} [{tail}]"
    return head or tail or "all"


def write_report(
    records: Sequence[RunRecord],
    out_dir: str | Path,
    by: Sequence[str] = DEFAULT_GROUPS,
    *,
    reference: str | None = None,
    figures: bool = True,
) -> dict[str, Path]:
    """Write ``summary.md`` / ``.csv``, with ``world`` in ``by`` also ``pgpp bench``'s
    tables (``<world>.md`` / ``.csv``, ``table7.*``, ``table8.*``), ``report.md`` and the
    figures ``success.png``, ``length_ratio.png``, ``time.png``; returns them by name.

    Raises
    ------
    ParameterError
        No runs, an unknown column, or an unwritable ``out_dir``.
    """
    if not records:
        raise ParameterError("report: no runs to report")
    by = list(by)
    summaries = group_summary(records, by)
    out = prepare_out_dir(out_dir)
    files: dict[str, Path] = {}
    table = summary_markdown(summaries, by)
    files["summary.md"] = write_text(out / "summary.md", table + "\n")
    files["summary.csv"] = write_csv(
        out / "summary.csv", [*by, *SUMMARY_CSV_COLUMNS], _summary_rows(summaries)
    )
    workers = sorted({r.workers for r in records})
    timing = (
        "every time measured sequentially (one plan at a time)"
        if workers == [1]
        else f"times measured with {', '.join(map(str, workers))} plans running at once "
        "(the workers column): parallel runs share the cores, so compare times only "
        "between rows of the same worker count"
    )
    parts = [
        "# Report",
        "",
        f"{len(records)} runs; grouped by {', '.join(by)}; {timing}. Length / optimum over "
        "the valid runs, against the exact optimum of each world.",
        "",
        table,
    ]
    bench = bench_tables(records, by, reference)
    if bench is not None:
        stems = file_stems(bench.worlds)
        for w in bench.worlds:
            stem = stems[w]
            files[f"{stem}.md"] = write_text(
                out / f"{stem}.md", f"# {w}\n\n{bench.world_table(w)}\n"
            )
            parts += ["", f"## {w}", "", bench.world_table(w)]
        files["table7.md"] = write_text(out / "table7.md", bench.table7() + "\n")
        files["table8.md"] = write_text(out / "table8.md", bench.table8() + "\n")
        parts += ["", "## Table 7: validity", "", bench.table7()]
        parts += ["", "## Table 8: time", "", bench.table8()]
    files["report.md"] = write_text(out / "report.md", "\n".join(parts) + "\n")
    if figures:
        files.update(_figures(records, by, summaries, out))
    return files


def _figures(
    records: Sequence[RunRecord], by: Sequence[str], summaries: Sequence[GroupSummary], out: Path
) -> dict[str, Path]:
    """Success rate, length / optimum and time per group (matplotlib's object API: the
    caller's backend is left alone)."""
    from matplotlib.figure import Figure

    groups = _groups(records, by)
    labels = [", ".join(_text(v) for v in g.key) for g in summaries]
    height = max(3.0, 0.35 * len(labels) + 1.5)
    files: dict[str, Path] = {}

    def save(name: str, fig: Figure) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        files[name] = out / name

    fig = Figure(figsize=(8, height))
    ax = fig.add_subplot()
    ax.barh(labels, [g.success_rate for g in summaries], color="tab:green")
    ax.set_xlim(0, 1)
    ax.set_xlabel("success rate (valid runs / runs)")
    ax.invert_yaxis()
    save("success.png", fig)
    for name, xlabel, values in (
        (
            "length_ratio.png",
            "length / exact optimum (valid runs)",
            lambda r: r.length / r.optimum if r.valid and r.optimum > 0 else math.nan,
        ),
        ("time.png", "planning time (s)", lambda r: r.time_s),
    ):
        data = []
        for g in summaries:
            vals = [values(r) for r in groups[g.key]]
            data.append([v for v in vals if not math.isnan(v)] or [math.nan])
        fig = Figure(figsize=(8, height))
        ax = fig.add_subplot()
        ax.boxplot(data, orientation="horizontal", tick_labels=labels)
        ax.set_xlabel(xlabel)
        ax.invert_yaxis()
        if name == "time.png" and any(r.workers > 1 for r in records):
            ax.set_title("times measured in parallel (see the workers column)", fontsize=9)
        save(name, fig)
    return files
