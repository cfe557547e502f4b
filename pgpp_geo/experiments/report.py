"""Reports of run records (a sweep's or a bench's ``runs.csv``), grouped by any column.

:func:`group_summary` summarises each group (success rate, length / exact optimum, time,
the worker count the times were measured with); a column is any of
:data:`~pgpp_geo.experiments.records.RUN_COLUMNS` or any setting in the ``params`` JSON
(``branch_probability``...). :func:`bench_tables` gives, when ``world`` is among the
groups, the same tables as ``pgpp bench`` (Tables 2-6 per world, Table 7, Table 8), each
group of the other columns standing as one planner. :func:`write_report` writes both, as
Markdown and CSV, and the figures: success (with its 95 % Wilson interval), length /
optimum and time per group, time-to-solve curves, and per-world heat maps of success and
length / optimum that read at 50 worlds and more.

Rows are sorted (worlds and groups in natural order) before anything is summarised, so
the same rows give the same tables whatever order they finished in. Time statistics are
over the solved runs unless ``include_failures`` (a planner that fails fast is not fast).

Examples
--------
>>> from pgpp_geo.experiments.records import RunRecord
>>> rows = [RunRecord("w", "pgpp", s, "solved", True, 110.0 + s, 25, 0.01, "default",
...                   optimum=100.0) for s in range(3)]
>>> [(g.key, g.runs, g.success_rate, g.ratio[0]) for g in group_summary(rows, ["planner"])]
[(('pgpp',), 3, 1.0, 1.11)]
>>> [round(v, 3) for v in wilson_interval(3, 3)]
[0.439, 1.0]
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.paper_tables import PAPER
from pgpp_geo.experiments.records import ERROR, RUN_COLUMNS, RunRecord, cell, read_runs
from pgpp_geo.experiments.tables import (
    BenchmarkResult,
    Stats,
    file_stems,
    prepare_out_dir,
    stats_of,
    stats_text,
    summarise,
)
from pgpp_geo.planning.registry import DEFAULT_PLANNER, is_deterministic

__all__ = [
    "DEFAULT_GROUPS",
    "GroupSummary",
    "bench_tables",
    "column_value",
    "duplicate_runs",
    "group_label",
    "group_summary",
    "load_runs",
    "sort_records",
    "wilson_interval",
    "write_figures",
    "write_ompl_logs",
    "write_parquet",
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


def _natural(value: Any) -> tuple[Any, ...]:
    """A sort key that orders None first, numbers by value, text with its numbers as numbers.

    Natural order: ``circles-2`` before ``circles-10``.
    """
    if value is None or value == "":
        return (0,)
    if isinstance(value, bool):
        return (1, int(value))
    if isinstance(value, (int, float)):
        return (1, -math.inf if math.isnan(value) else value)
    parts = re.split(r"(\d+)", str(value))
    return (2, tuple((0, int(p), "") if p.isdigit() else (1, 0, p) for p in parts))


def sort_records(records: Sequence[RunRecord]) -> list[RunRecord]:
    """``records`` in a fixed order, whatever order they were written in.

    The order: world, planner, preset, config, seed, then the measured columns.
    """
    return sorted(
        records,
        key=lambda r: (
            _natural(r.world), r.world_sha256, _natural(r.planner), _natural(r.preset),
            r.config, -1 if r.seed is None else r.seed, r.started, r.time_s,
        ),
    )  # fmt: skip


def duplicate_runs(records: Sequence[RunRecord]) -> int:
    """Rows whose run key (world, its hash, planner, config, seed) an earlier row has.

    0 for one sweep's file (two sweeps written into one folder before ``pgpp sweep`` locked
    it, or the same file given twice, give more).
    """
    return len(records) - len({r.key for r in records})


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for the default ``z``).

    It stays inside [0, 1] and is honest at 0/n and n/n, where the normal interval
    collapses to a point; (nan, nan) for n = 0.
    """
    if n <= 0:
        return (math.nan, math.nan)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def group_label(columns: Sequence[str], key: Sequence[Any]) -> str:
    """A group's name: ``pgpp [extended]``, ``astar8``, ``pgpp [extended, branch_probability=0.3]``.

    Empty values are left out (no stray ``, ``).
    """
    return _label(dict(zip(columns, key, strict=True)))


def column_value(record: RunRecord, column: str) -> Any:
    """``record``'s value in ``column``: a field, or a setting of its ``params`` JSON.

    None when the planner has no such setting.
    """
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
        Over the solved runs (every run with a time when the report includes failures).
    workers : tuple of int
        The worker counts the times were measured with (1: sequential).
    timeouts : int
        Runs stopped at the sweep's run timeout.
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
    timeouts: int = 0

    @property
    def success_rate(self) -> float:
        """Valid runs / runs."""
        return self.valid / self.runs if self.runs else math.nan

    @property
    def success_interval(self) -> tuple[float, float]:
        """The 95 % Wilson interval of :attr:`success_rate`."""
        return wilson_interval(self.valid, self.runs)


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
    """The rows of each distinct value of the ``by`` columns, in sorted order."""
    groups: dict[tuple, list[RunRecord]] = {}
    for r in sort_records(records):
        groups.setdefault(tuple(column_value(r, c) for c in by), []).append(r)
    return dict(sorted(groups.items(), key=lambda kv: tuple(_natural(v) for v in kv[0])))


def _times(rows: Sequence[RunRecord], include_failures: bool) -> list[float]:
    return [
        r.time_s
        for r in rows
        if not math.isnan(r.time_s) and (include_failures or r.status == "solved")
    ]


def group_summary(
    records: Sequence[RunRecord], by: Sequence[str], *, include_failures: bool = False
) -> list[GroupSummary]:
    """One :class:`GroupSummary` per distinct value of the ``by`` columns, in sorted order.

    The order is natural: ``circles-2`` before ``circles-10``.

    Parameters
    ----------
    records : sequence of RunRecord
    by : sequence of str
    include_failures : bool
        Time statistics over every run with a time, not only the solved ones.

    Raises
    ------
    ParameterError
        For a column that is neither a run column nor a setting of any run.
    """
    from pgpp_geo.experiments.records import TIMEOUT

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
                time_s=stats_of(_times(rows, include_failures)),
                workers=tuple(sorted({r.workers for r in rows})),
                timeouts=sum(r.status == TIMEOUT for r in rows),
            )
        )
    return out


def _text(value: Any) -> str:
    return "" if value is None else str(value).replace("|", "\\|")


def summary_markdown(summaries: Sequence[GroupSummary], by: Sequence[str]) -> str:
    """The grouped table in Markdown."""
    head = " | ".join(by)
    lines = [
        f"| {head} | Runs | Solved | Valid | Success [95% CI] | Length | Length / optimum | "
        "Time (s) | Workers | Errors | Timeouts |",
        "|" + "---|" * len(by) + "---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for g in summaries:
        keys = " | ".join(_text(v) for v in g.key)
        low, high = g.success_interval
        lines.append(
            f"| {keys} | {g.runs} | {g.solved} | {g.valid} | {g.success_rate:.0%} "
            f"[{low:.0%}-{high:.0%}] | "
            f"{stats_text(g.length, '.1f')} | {stats_text(g.ratio, '.3f')} | "
            f"{stats_text(g.time_s, '.4f')} | "
            f"{','.join(map(str, g.workers))} | {g.errors} | {g.timeouts} |"
        )
    return "\n".join(lines)


SUMMARY_CSV_COLUMNS = (
    "runs", "solved", "valid", "success_rate",
    "length_median", "length_min", "length_max",
    "ratio_median", "ratio_min", "ratio_max",
    "time_median", "time_min", "time_max", "workers", "errors",
    "success_low", "success_high", "timeouts",
)  # fmt: skip


def _summary_rows(summaries: Sequence[GroupSummary]) -> list[list[str]]:
    return [
        [cell(v) for v in g.key]
        + [cell(v) for v in (g.runs, g.solved, g.valid, g.success_rate)]
        + [cell(v) for v in (*g.length, *g.ratio, *g.time_s)]
        + [" ".join(map(str, g.workers)), str(g.errors)]
        + [cell(v) for v in g.success_interval]
        + [str(g.timeouts)]
        for g in summaries
    ]


def bench_tables(
    records: Sequence[RunRecord],
    by: Sequence[str],
    reference: str | None = None,
    *,
    include_failures: bool = False,
) -> BenchmarkResult | None:
    """``pgpp bench``'s tables of ``records``, or None.

    Each group of the ``by`` columns but ``world`` stands as one planner (labelled
    ``pgpp [extended]``...); None without ``world`` in ``by`` or when some group lacks runs
    on some world. Worlds and groups in sorted order; times over the solved runs unless
    ``include_failures``.
    """
    if "world" not in by or not records:
        return None
    records = sort_records(records)
    others = [c for c in by if c != "world"]
    labelled: dict[tuple[str, str], list[RunRecord]] = {}
    planners_of: dict[str, set[str]] = {}
    for r in records:
        values = {c: column_value(r, c) for c in others}
        label = _label(values)
        labelled.setdefault((r.world, label), []).append(r)
        planners_of.setdefault(label, set()).add(r.planner)
    worlds = sorted(dict.fromkeys(r.world for r in records), key=_natural)
    keys: dict[str, tuple[Any, ...]] = {}
    for r in records:
        label = _label({c: column_value(r, c) for c in others})
        keys.setdefault(label, tuple(_natural(column_value(r, c)) for c in others))
    labels = sorted(dict.fromkeys(label for _, label in labelled), key=lambda x: keys[x])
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
                    time_s=stats_of(_times(runs, include_failures)),
                    preset="",
                    deterministic=is_deterministic(planner),
                    paper=PAPER.get(w, {}).get(planner),
                )
            )
    if reference is None:
        reference = next((x for x in labels if x.split(" ")[0] == DEFAULT_PLANNER), labels[0])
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
    include_failures: bool = False,
) -> dict[str, Path]:
    """Write the summary, tables, report and figures of ``records``; returns them by name.

    ``summary.md`` / ``.csv``; with ``world`` in ``by`` also ``pgpp bench``'s tables
    (``<world>.md`` / ``.csv``, ``table7.*``, ``table8.*``); ``report.md`` and the figures
    (:func:`write_figures`).

    Parameters
    ----------
    records : sequence of RunRecord
    out_dir : str or Path
    by : sequence of str
        Grouping columns.
    reference : str, optional
        Table 8's reference group.
    figures : bool
    include_failures : bool
        Time statistics over every run with a time, not only the solved ones.

    Raises
    ------
    ParameterError
        No runs, an unknown column, or an unwritable ``out_dir``.
    """
    if not records:
        raise ParameterError("report: no runs to report")
    by = list(by)
    records = sort_records(records)
    summaries = group_summary(records, by, include_failures=include_failures)
    out = prepare_out_dir(out_dir)
    files: dict[str, Path] = {}
    table = summary_markdown(summaries, by)
    files["summary.md"] = _write_text(out / "summary.md", table + "\n")
    files["summary.csv"] = _write_csv(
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
    over = "every run with a time" if include_failures else "the solved runs only"
    twice = duplicate_runs(records)
    warning = (
        [f"**{twice} rows repeat a run already in the rows** (the same world, planner, "
         "configuration and seed): each counts as a run here.", ""]
        if twice else []
    )  # fmt: skip
    parts = [
        "# Report",
        "",
        *warning,
        f"{len(records)} runs; grouped by {', '.join(by)}; {timing}. Times over {over}. "
        "Success is valid runs / runs, with its 95 % Wilson interval. Length / optimum over "
        "the valid runs, against the exact optimum of each world.",
        "",
        table,
    ]
    bench = bench_tables(records, by, reference, include_failures=include_failures)
    if bench is not None:
        stems = file_stems(bench.worlds)
        for w in bench.worlds:
            stem = stems[w]
            files[f"{stem}.md"] = _write_text(
                out / f"{stem}.md", f"# {w}\n\n{bench.world_table(w)}\n"
            )
            parts += ["", f"## {w}", "", bench.world_table(w)]
        files["table7.md"] = _write_text(out / "table7.md", bench.table7() + "\n")
        files["table8.md"] = _write_text(out / "table8.md", bench.table8() + "\n")
        parts += ["", "## Table 7: validity", "", bench.table7()]
        parts += ["", f"## Table 8: time (over {over})", "", bench.table8()]
    if figures:
        made = write_figures(records, by, out, include_failures=include_failures)
        files.update(made)
        parts += ["", "## Figures", ""] + [f"![{name}]({name})" for name in made]
    files["report.md"] = _write_text(out / "report.md", "\n".join(parts) + "\n")
    return files


def _figure_groups(by: Sequence[str]) -> list[str]:
    """The columns a figure's lines or bars stand for.

    ``by`` without ``world`` (the worlds get the heat maps), or planner and preset when
    ``world`` is all.
    """
    rest = [c for c in by if c != "world"]
    return rest or ["planner", "preset"]


def write_figures(
    records: Sequence[RunRecord],
    by: Sequence[str],
    out: Path,
    *,
    include_failures: bool = False,
) -> dict[str, Path]:
    """The report's figures, each group named on the figure itself (no legend to look up).

    - ``success.png``: success per group with its 95 % Wilson interval and the counts;
    - ``length_ratio.png``, ``time.png``: box plots per group (time on a log axis);
    - ``time_to_solve.png``: the share of each group's runs solved within a time, against
      that time (log axis), each line labelled at its end;
    - with more than one world, ``world_success.png`` and ``world_length_ratio.png``: heat
      maps of world x group, one row a world, that stay readable at 50+ worlds.

    The groups are ``by`` without ``world``. matplotlib's object API: the caller's backend
    is left alone.
    """
    from matplotlib.figure import Figure

    columns = _figure_groups(by)
    groups = _groups(records, columns)
    labels = [group_label(columns, k) for k in groups]
    rows = list(groups.values())
    colors = [_color(i) for i in range(len(labels))]
    height = max(2.6, 0.42 * len(labels) + 1.4)
    files: dict[str, Path] = {}

    def save(name: str, fig: Figure) -> None:
        files[name] = _save_png(fig, out / name)

    # Success with its interval, the counts written beside each bar.
    fig = Figure(figsize=(8, height), layout="constrained")
    ax = fig.add_subplot()
    valid = [sum(r.valid for r in g) for g in rows]
    rate = [v / len(g) for v, g in zip(valid, rows, strict=True)]
    ci = [wilson_interval(v, len(g)) for v, g in zip(valid, rows, strict=True)]
    y = list(range(len(labels)))
    ax.barh(y, rate, color=colors, alpha=0.85)
    ax.errorbar(rate, y, xerr=[[max(0.0, p - lo) for p, (lo, _) in zip(rate, ci, strict=True)],
                               [max(0.0, hi - p) for p, (_, hi) in zip(rate, ci, strict=True)]],
                fmt="none", ecolor="black", capsize=3, lw=1)  # fmt: skip
    for yi, (p, v, g) in enumerate(zip(rate, valid, rows, strict=True)):
        ax.text(1.02, yi, f"{p:.0%}  ({v}/{len(g)})", va="center", fontsize=8,
                transform=ax.get_yaxis_transform())  # fmt: skip
    ax.set_yticks(y, labels)
    ax.set_xlim(0, 1)
    ax.set_xlabel("success: valid runs / runs (bars: 95 % Wilson interval)")
    ax.invert_yaxis()
    save("success.png", fig)

    def ratio(r: RunRecord) -> float:
        return r.length / r.optimum if r.valid and r.optimum > 0 else math.nan

    for name, xlabel, value, log in (
        ("length_ratio.png", "length / exact optimum (valid runs)", ratio, False),
        ("time.png", f"planning time (s), log axis ({_over(include_failures)})",
         lambda r: r.time_s if include_failures or r.status == "solved" else math.nan, True),
    ):  # fmt: skip
        data = []
        for g in rows:
            vals = [value(r) for r in g]
            data.append([v for v in vals if not math.isnan(v) and (not log or v > 0)])
        fig = Figure(figsize=(8, height), layout="constrained")
        ax = fig.add_subplot()
        shown_at = [i + 1 for i, d in enumerate(data) if d]
        if shown_at:
            box = ax.boxplot([d for d in data if d], positions=shown_at,
                             orientation="horizontal", patch_artist=True)  # fmt: skip
            for patch, i in zip(box["boxes"], shown_at, strict=True):
                patch.set_facecolor(colors[i - 1])
                patch.set_alpha(0.6)
        ax.set_yticks(range(1, len(labels) + 1), labels)
        ax.set_ylim(len(labels) + 0.5, 0.5)
        for i, d in enumerate(data):
            if not d:
                ax.text(0.01, i + 1, "no runs to show", va="center", fontsize=8,
                        color="grey", transform=ax.get_yaxis_transform())  # fmt: skip
        if log and shown_at:
            ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        if name == "time.png" and any(r.workers > 1 for r in records):
            ax.set_title("times measured in parallel (see the workers column)", fontsize=9)
        save(name, fig)

    files.update(_time_to_solve(rows, labels, colors, out))
    worlds = sorted({r.world for r in records}, key=_natural)
    if len(worlds) > 1:
        files.update(_heat_maps(records, columns, worlds, labels, out))
    return files


def _save_png(fig: Any, path: Path) -> Path:
    return _replace_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def _write_text(path: Path, text: str) -> Path:
    """``text`` as the whole of ``path``: written beside it, then renamed over it."""

    def save(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return _replace_atomically(path, save)


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    """A CSV file of ``header`` and ``rows``, written beside ``path`` then renamed over it."""
    import csv

    def save(tmp: Path) -> None:
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            writer.writerows(rows)

    return _replace_atomically(path, save)


def _over(include_failures: bool) -> str:
    return "every run" if include_failures else "solved runs"


def _color(i: int) -> str:
    palette = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b",
               "#e377c2", "#7f7f7f", "#bcbd22"]  # fmt: skip
    return palette[i % len(palette)]


def _time_to_solve(
    rows: Sequence[Sequence[RunRecord]], labels: Sequence[str], colors: Sequence[str], out: Path
) -> dict[str, Path]:
    """Share of each group's runs solved (and valid) within t, against t on a log axis."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 4.8))
    fig.subplots_adjust(left=0.09, right=0.8, top=0.93, bottom=0.11)  # names on the right
    ax = fig.add_subplot()
    ends: list[tuple[float, str, str]] = []
    all_times = [r.time_s for g in rows for r in g if r.valid and r.time_s > 0]
    if not all_times:
        ax.text(0.5, 0.5, "no solved run", ha="center", transform=ax.transAxes)
    else:
        t_max = max(all_times) * 1.5
        for g, label, color in zip(rows, labels, colors, strict=True):
            times = sorted(r.time_s for r in g if r.valid and r.time_s > 0)
            if not times:
                ends.append((0.0, f"{label} (none solved)", color))
                continue
            shares = [(i + 1) / len(g) for i in range(len(times))]
            xs = [times[0], *times, t_max]
            ys = [0.0, *shares, shares[-1]]
            ax.step(xs, ys, where="post", color=color, lw=1.8)
            ends.append((shares[-1], f"{label} {shares[-1]:.0%}", color))
        ax.set_xscale("log")
        ax.set_xlim(min(all_times) / 1.5, t_max)
        # Each line named at its right end; names pushed apart so that none overlaps.
        ends.sort()
        placed: list[float] = []
        for share, text, color in ends:
            y = max(share, placed[-1] + 0.055) if placed else share
            placed.append(y)
            ax.annotate(text, xy=(1.0, share), xycoords=("axes fraction", "data"),
                        xytext=(1.01, y), textcoords=("axes fraction", "data"),
                        color=color, fontsize=8, va="center",
                        arrowprops={"arrowstyle": "-", "color": color, "lw": 0.5})  # fmt: skip
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("planning time t (s), log axis")
    ax.set_ylabel("share of runs solved within t")
    ax.grid(True, which="both", alpha=0.25)
    ax.set_title("time to solve: the runs a group solved (valid) within t, of all its runs",
                 fontsize=9)  # fmt: skip
    return {"time_to_solve.png": _save_png(fig, out / "time_to_solve.png")}


def _heat_maps(
    records: Sequence[RunRecord],
    columns: Sequence[str],
    worlds: Sequence[str],
    labels: Sequence[str],
    out: Path,
) -> dict[str, Path]:
    """World x group heat maps of success and of the median length / optimum."""
    import numpy as np
    from matplotlib.figure import Figure

    index = {w: i for i, w in enumerate(worlds)}
    col = {label: j for j, label in enumerate(labels)}
    cells: dict[tuple[int, int], list[RunRecord]] = {}
    for r in records:
        key = tuple(column_value(r, c) for c in columns)
        cells.setdefault((index[r.world], col[group_label(columns, key)]), []).append(r)
    success = np.full((len(worlds), len(labels)), np.nan)
    ratio = np.full((len(worlds), len(labels)), np.nan)
    for (i, j), rs in cells.items():
        success[i, j] = sum(r.valid for r in rs) / len(rs)
        ratios = [r.length / r.optimum for r in rs if r.valid and r.optimum > 0]
        if ratios:
            ratio[i, j] = float(np.median(ratios))
    files: dict[str, Path] = {}
    finite = ratio[np.isfinite(ratio)]
    top = float(np.percentile(finite, 95)) if finite.size else 1.1
    for name, data, title, cmap, vmin, vmax, fmt in (
        ("world_success.png", success, "success (valid runs / runs)", "viridis", 0.0, 1.0,
         "{:.0%}"),
        ("world_length_ratio.png", ratio, "median length / exact optimum (valid runs)",
         "magma_r", 1.0, max(top, 1.001), "{:.3f}"),
    ):  # fmt: skip
        # Inches a world's row: large for a few worlds, small for many (a 200-world map
        # is 28 in tall, read by scrolling, rather than 200 squeezed rows).
        row_h = 0.32 if len(worlds) <= 30 else 0.2 if len(worlds) <= 100 else 0.13
        fig = Figure(
            figsize=(2.6 + 1.25 * len(labels), 1.6 + row_h * len(worlds)), layout="constrained"
        )
        ax = fig.add_subplot()
        from matplotlib import colormaps

        masked = np.ma.masked_invalid(data)
        colors = colormaps[cmap].with_extremes(bad="#dddddd")  # grey: no runs there
        image = ax.imshow(masked, aspect="auto", cmap=colors, vmin=vmin, vmax=vmax,
                          interpolation="nearest")  # fmt: skip
        ax.set_xticks(range(len(labels)), labels, fontsize=8)
        ax.xaxis.tick_top()
        small = 8 if len(worlds) <= 30 else 6 if len(worlds) <= 100 else 5
        ax.set_yticks(range(len(worlds)), worlds, fontsize=small)
        if len(worlds) * len(labels) <= 600:
            for (i, j), v in np.ndenumerate(data):
                if np.isfinite(v):
                    dark = (v - vmin) / (vmax - vmin) < 0.5
                    if cmap == "magma_r":
                        dark = not dark
                    ax.text(j, i, fmt.format(v), ha="center", va="center", fontsize=small - 1,
                            color="white" if dark else "black")  # fmt: skip
        fig.colorbar(image, ax=ax, shrink=min(1.0, 8 / max(len(worlds), 1) + 0.3), pad=0.02)
        ax.set_title(f"{title}, per world ({len(worlds)} worlds; grey: none)", fontsize=9)
        files[name] = _save_png(fig, out / name)
    return files


# --- exports: OMPL's benchmark log, Parquet ----------------------------------------------


def _replace_atomically(path: Path, write: Any) -> Path:
    """``write(tmp)`` to a name beside ``path``, then rename it over ``path``."""
    import contextlib
    import os

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return path


def _ompl_text(value: Any) -> str:
    """A cell of an OMPL log run line: no ``;`` (the separator), no line break."""
    text = cell(value)
    return " ".join(text.replace(";", ",").split()) if text else "nan"


def _status_names() -> list[str]:
    from pgpp_geo.experiments.records import REFUSED, TIMEOUT
    from pgpp_geo.planning.result import PlanStatus

    return [s.value for s in PlanStatus] + [REFUSED, ERROR, TIMEOUT]


# Each run's properties in the log: (name and SQL type, value of a record).
_OMPL_RUN_PROPERTIES: tuple[tuple[str, Any], ...] = (
    ("time REAL", lambda r: r.time_s),
    ("solved BOOLEAN", lambda r: int(r.status == "solved")),
    ("correct solution BOOLEAN", lambda r: int(r.valid)),
    ("solution length REAL", lambda r: r.length),
    ("length over optimum REAL",
     lambda r: r.length / r.optimum if r.optimum > 0 and r.valid else math.nan),
    ("status ENUM", lambda r: _status_names().index(r.status)
     if r.status in _status_names() else len(_status_names()) - 2),
    ("iterations INTEGER", lambda r: r.iterations),
    ("seed INTEGER", lambda r: r.seed),
    ("workers INTEGER", lambda r: r.workers),
    ("max iterations INTEGER", lambda r: r.max_iterations),
    ("config VARCHAR(16)", lambda r: r.config),
    ("host VARCHAR(256)", lambda r: r.host),
    ("started VARCHAR(32)", lambda r: r.started),
    ("worker VARCHAR(256)", lambda r: r.worker),
    ("pgpp status VARCHAR(32)", lambda r: r.status),
    ("error TEXT", lambda r: r.error),
)  # fmt: skip


def write_ompl_logs(records: Sequence[RunRecord], out_dir: str | Path) -> list[Path]:
    """OMPL benchmark logs of ``records``: one file per world (an OMPL *experiment*).

    Each planner configuration is one OMPL *planner*, each row one run with its properties.

    ``ompl_benchmark_statistics.py DIR/*.log -d benchmark.db`` (OMPL's own script) loads
    them into its SQLite database, which Planner Arena plots. A run's properties: time,
    solved, correct solution (the exact validity), solution length, length over optimum,
    status (an enum of pgpp's statuses), iterations, seed, workers, max iterations,
    config, host, started, worker, pgpp status and error; the experiment's: the world
    file, its SHA-256, its optimum and the pgpp_geo version. Each planner's settings are
    its common properties.

    Returns
    -------
    list of Path
        The logs, in world order.

    Raises
    ------
    ParameterError
        No runs, or an unwritable ``out_dir``.
    """
    from pgpp_geo._version import __version__

    if not records:
        raise ParameterError("--ompl-log: no runs to export")
    out = prepare_out_dir(out_dir)
    records = sort_records(records)
    worlds: dict[tuple[str, str], list[RunRecord]] = {}
    for r in records:
        worlds.setdefault((r.world, r.world_sha256), []).append(r)
    names = [w if sum(k[0] == w for k in worlds) == 1 else f"{w}-{sha[:8]}" for w, sha in worlds]
    stems = file_stems(names)
    statuses = _status_names()
    written = []
    for name, ((world, sha), rows) in zip(names, worlds.items(), strict=True):
        planners: dict[str, list[RunRecord]] = {}
        for r in rows:
            planners.setdefault(r.config, []).append(r)
        labels = {c: group_label(["planner", "preset"], (g[0].planner, g[0].preset))
                  for c, g in planners.items()}  # fmt: skip
        lines = [
            f"pgpp_geo version {__version__}",
            f"Experiment {name}",
            "4 experiment properties",
            f"world_file VARCHAR(1024) = {_ompl_text(rows[0].world_file)}",
            f"world_sha256 VARCHAR(64) = {sha or 'nan'}",
            f"optimum REAL = {_ompl_text(rows[0].optimum)}",
            f"pgpp_world VARCHAR(512) = {_ompl_text(world)}",
            f"Running on {rows[0].host or 'unknown'}",
            f"Starting at {min((r.started for r in rows if r.started), default='unknown')}",
            "<<<|",
            f"pgpp sweep of world {world} ({rows[0].world_file}, SHA-256 {sha})",
            "|>>>",
            "<<<|",
            rows[0].cpu or "unknown",
            "|>>>",
            "0 is the random seed",
            "0 seconds per run",
            "0 MB per run",
            f"{max(len(g) for g in planners.values())} runs per planner",
            f"{sum(r.time_s for r in rows if not math.isnan(r.time_s))!r} seconds spent to "
            "collect the data",
            "1 enum types",
            "status|" + "|".join(statuses),
            f"{len(planners)} planners",
        ]
        for config, group in planners.items():
            label = labels[config]
            if sum(v == label for v in labels.values()) > 1:
                label = f"{label} {config}"
            settings = json.loads(group[0].params) if group[0].params else {}
            lines.append(label)
            lines.append(f"{len(settings) + 1} common properties")
            lines.append(f"config = {config}")
            lines += [f"{k} = {_ompl_text(json.dumps(v))}" for k, v in sorted(settings.items())]
            lines.append(f"{len(_OMPL_RUN_PROPERTIES)} properties for each run")
            lines += [name_type for name_type, _ in _OMPL_RUN_PROPERTIES]
            lines.append(f"{len(group)} runs")
            for r in group:
                lines.append("".join(f"{_ompl_text(v(r))}; " for _, v in _OMPL_RUN_PROPERTIES))
            lines.append(".")
        text = "\n".join(lines) + "\n"
        target = out / f"{stems[name]}.log"

        def save(tmp: Path, text: str = text) -> None:
            tmp.write_text(text, encoding="utf-8")

        written.append(_replace_atomically(target, save))
    return written


def write_parquet(records: Sequence[RunRecord], path: str | Path) -> Path:
    """The runs table as Parquet (typed columns: floats, ints, booleans, text).

    For pandas and polars; ``runs.csv`` stays the file of record.

    Raises
    ------
    ParameterError
        Without pyarrow (``pip install pyarrow``), or for no runs.
    """
    try:
        import pyarrow as pa  # type: ignore[import-untyped]
        import pyarrow.parquet as pq  # type: ignore[import-untyped]
    except ImportError:
        raise ParameterError(
            "--parquet: needs pyarrow (pip install pyarrow); runs.csv holds the same rows"
        ) from None
    if not records:
        raise ParameterError("--parquet: no runs to export")
    from dataclasses import fields

    records = sort_records(records)
    kinds = {f.name: f.type for f in fields(RunRecord)}
    columns = {}
    for name in RUN_COLUMNS:
        values = [getattr(r, name) for r in records]
        kind = str(kinds[name])
        if kind == "float":
            columns[name] = pa.array([None if math.isnan(v) else v for v in values], pa.float64())
        elif kind in ("int", "int | None"):
            columns[name] = pa.array(values, pa.int64())
        elif kind == "bool":
            columns[name] = pa.array(values, pa.bool_())
        else:
            columns[name] = pa.array([str(v) for v in values], pa.string())
    table = pa.table(columns)
    target = Path(path)
    if target.parent != Path():
        target.parent.mkdir(parents=True, exist_ok=True)
    return _replace_atomically(target, lambda t: pq.write_table(table, t))
