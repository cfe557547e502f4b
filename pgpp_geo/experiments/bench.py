"""The paper's comparison (Section 4, Tables 2-8) re-run: every planner on every world and seed.

:func:`run_benchmark` plans each (world, planner, seed), keeps one :class:`RunRecord` per run
and summarises them per world and planner (:class:`PlannerSummary`: medians with min-max over
the seeds, the valid rate, the gap to the exact optimum) beside the paper's printed row.
Deterministic planners (their spec says so) plan once per world, since a seed changes
nothing for them; their time is the median of ``timing_repeats`` identical plans, as a single
sample of a few milliseconds is at the mercy of the machine's load. With ``out_dir`` it
writes, per world, a Markdown table and a CSV in the layout of Tables 2-6 and a figure of
every planner's first-seed path (Figs. 6-10); the summaries of Table 7 (validity) and
Table 8 (time, also as ratios to one reference planner measured in the same run);
``runs.csv`` with every run, from which all tables can be recomputed; and
``report.md`` with all tables.

A world too large for the exact optimum (:class:`~pgpp_geo.baselines.optimum.GraphTooLarge`) still
benchmarks: its optimum is nan and reported as refused, with the reason, and an ``optimal``
planner there gets one run of status ``"refused"`` (no path, nan time) instead of stopping
the benchmark.

Examples
--------
>>> from pgpp_geo.io.resources import world_file
>>> from pgpp_geo.io.worldfile import load_world
>>> world = load_world(world_file("paper/circles-2"))
>>> bench = run_benchmark([world], ["astar8", "optimal"], [0])
>>> [(s.planner, s.runs, s.valid_runs) for s in bench.summaries]
[('astar8', 1, 1), ('optimal', 1, 1)]
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.paper_tables import PAPER, PAPER_PLANNERS, PaperRow
from pgpp_geo.experiments.provenance import WorldSource, planner_settings
from pgpp_geo.experiments.records import REFUSED, RUN_COLUMNS, RunRecord
from pgpp_geo.experiments.runner import (
    RunSpec,
    check_planners,
    execute,
    progress_bar,
    world_optimum,
)
from pgpp_geo.experiments.runner import repeat_timing as _repeat_timing
from pgpp_geo.experiments.tables import (
    SUMMARY_COLUMNS,
    BenchmarkResult,
    PlannerSummary,
    file_stems,
    prepare_out_dir,
    summarise,
)
from pgpp_geo.geometry.world import World
from pgpp_geo.io.resources import PAPER_WORLDS
from pgpp_geo.planning.registry import (
    DEFAULT_PLANNER,
    SPECS,
    check_options,
    is_deterministic,
)
from pgpp_geo.planning.result import PlanResult

__all__ = [
    "DEFAULT_PLANNERS",
    "DEFAULT_WORLDS",
    "PAPER",
    "PAPER_PLANNERS",
    "PEER_PLANNERS",
    "REFUSED",
    "RUN_COLUMNS",
    "SUMMARY_COLUMNS",
    "BenchmarkResult",
    "PaperRow",
    "PlannerSummary",
    "RunRecord",
    "paper_world_files",
    "run_benchmark",
]

# The paper's five maps, in the order of its Tables 2-6.
DEFAULT_WORLDS = PAPER_WORLDS
# The paper's four planners (its column order in Tables 7-8), then two references of ours;
# and the OMPL peers of --peers: as their specs say.
DEFAULT_PLANNERS = tuple(name for name, spec in SPECS.items() if spec.bench)
PEER_PLANNERS = tuple(name for name, spec in SPECS.items() if spec.peer)

# Kept importable from here (the tests' and scripts' names before the split).
_KEPT = (_repeat_timing,)


def paper_world_files() -> list[Path]:
    """The five paper world files, shipped inside the package (``pgpp_geo/worlds/paper``)."""
    from pgpp_geo.io.resources import world_files

    return world_files("paper")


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
        Registry names (:data:`pgpp_geo.planning.registry.PLANNERS`), in table order.
    seeds : sequence of int
        Seeds of the stochastic planners; the deterministic ones plan once (seed
        None), timed ``timing_repeats`` times.
    out_dir : str or Path, optional
        Write the tables, ``runs.csv`` and one figure per world (``<world>.png``: every
        planner's path for the first seed) there. It is made and proved writable before
        any planning; a world's file stem is its name made safe
        (:func:`pgpp_geo.experiments.tables.file_stems`: never outside ``out_dir``, never over
        ``runs.csv`` or the tables). A figure that fails is reported on stderr and in
        ``figure_errors``; the tables stand.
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
        Unknown planner names, no seeds, an unknown reference, ``timing_repeats`` < 1,
        OMPL planners without the ``ompl`` package, or an ``out_dir`` that cannot be
        written (all checked before anything runs).
    PGPPError
        A deterministic planner returned different paths on its repeats.
    """
    names = check_planners(planners)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ParameterError("seeds: expected at least one seed, got none")
    if isinstance(timing_repeats, bool) or not isinstance(timing_repeats, int):
        raise ParameterError(f"timing_repeats: expected an int >= 1, got {timing_repeats!r}")
    if timing_repeats < 1:
        raise ParameterError(f"timing_repeats: must be >= 1, got {timing_repeats}")
    if reference is None:
        reference = DEFAULT_PLANNER if DEFAULT_PLANNER in names else names[0]
    elif reference not in names:
        raise ParameterError(f"reference: {reference!r} is not among the planners {names}")
    options = dict(options or {})
    stray = sorted(set(options) - set(names))
    if stray:
        raise ParameterError(f"options: for planner(s) {stray} that do not run; running: {names}")
    for name, planner_options in options.items():
        check_options(name, dict(planner_options))
    settings = {name: planner_settings(name, options.get(name, {})) for name in names}
    sources = [
        WorldSource.of_world(w) if isinstance(w, World) else WorldSource.read(w) for w in worlds
    ]
    loaded = [
        w if isinstance(w, World) else s.load(require_free_endpoints=True)
        for w, s in zip(worlds, sources, strict=True)
    ]
    if not loaded:
        raise ParameterError("worlds: expected at least one world, got none")
    world_names = [w.name or f"world-{i}" for i, w in enumerate(loaded)]
    if len(set(world_names)) != len(world_names):
        raise ParameterError(f"worlds: names must be distinct, got {world_names}")
    if out_dir is not None:
        prepare_out_dir(out_dir)  # a bad --out is found before any planning

    def seeds_of(name: str) -> list[int | None]:
        return [None] if is_deterministic(name) else list(seeds)

    total = len(loaded) * sum(len(seeds_of(n)) for n in names)
    bar = progress_bar(total, progress)
    runs: list[RunRecord] = []
    summaries: list[PlannerSummary] = []
    optimum: dict[str, float] = {}
    refused: dict[str, str] = {}
    firsts: dict[str, list[PlanResult]] = {}
    try:
        for world, source, wname in zip(loaded, sources, world_names, strict=True):
            optimum[wname], why = world_optimum(world)
            if why:
                refused[wname] = why
            firsts[wname] = []
            for name in names:
                specs = [
                    RunSpec(source, wname, name, settings[name], seed) for seed in seeds_of(name)
                ]
                mine, first = _plan_all(world, specs, optimum[wname], warmup, timing_repeats, bar)
                if first is not None:
                    firsts[wname].append(first)
                runs += mine
                summaries.append(summarise(wname, name, mine, optimum[wname]))
    finally:
        bar.close()
    bench = BenchmarkResult(
        world_names, names, seeds, runs, summaries, optimum, reference, warmup, timing_repeats,
        optimum_refused=refused,
    )  # fmt: skip
    if out_dir is not None:
        bench.write(out_dir)
        _write_figures(bench, Path(out_dir), loaded, firsts, seeds[0])
    return bench


def _write_figures(
    bench: BenchmarkResult,
    out: Path,
    loaded: Sequence[World],
    firsts: Mapping[str, list[PlanResult]],
    seed: int,
) -> None:
    """One figure per world; a figure that fails is said, and the tables stand."""
    import sys

    from pgpp_geo.recording.plot import plot_results

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        why = "matplotlib is not installed (pip install 'pgpp_geo[plot]')"
        bench.figure_errors.update(dict.fromkeys(bench.worlds, why))
        print(f"pgpp bench: figures not written: {why}", file=sys.stderr)
        return
    stems = file_stems(bench.worlds)
    for world, wname in zip(loaded, bench.worlds, strict=True):
        png = out / f"{stems[wname]}.png"
        try:
            bench.files[png.name] = plot_results(
                world, firsts[wname], png, title=f"{wname}: every planner, seed {seed}",
                show_explored=False,
            )  # fmt: skip
        except Exception as exc:
            bench.figure_errors[wname] = f"{type(exc).__name__}: {exc}"
            print(f"pgpp bench: figure of {wname!r} not written: {exc}", file=sys.stderr)


def _plan_all(
    world: World,
    specs: list[RunSpec],
    optimum: float,
    warmup: bool,
    timing_repeats: int,
    bar: Any,
) -> tuple[list[RunRecord], PlanResult | None]:
    """Every run of one planner on one world (after its warm-up); also the first result.

    A world beyond the planner's limit (the exact optimum's graph) gives one refused run
    instead of stopping the whole benchmark.
    """
    from pgpp_geo.baselines.optimum import GraphTooLarge

    first = specs[0]
    if warmup:
        bar.set_description(f"{first.world} {first.planner} (warm-up)")
        try:
            first.plan(world)
        except GraphTooLarge:
            pass
    mine: list[RunRecord] = []
    results: list[PlanResult] = []
    for spec in specs:
        bar.set_description(f"{spec.world} {spec.planner}")
        record, result = execute(spec, world, optimum=optimum, timing_repeats=timing_repeats)
        mine.append(record)
        bar.update()
        if result is None:  # refused: once for all seeds
            bar.update(len(specs) - len(mine))
            return [replace(record, seed=None)], None
        results.append(result)
    return mine, results[0]
