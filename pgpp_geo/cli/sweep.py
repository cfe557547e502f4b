"""``pgpp sweep``: a grid of worlds x planners x presets x parameters x seeds, on Dask."""

from __future__ import annotations

import argparse
import itertools
import os
import sys
from pathlib import Path
from typing import Any

from pgpp_geo.cli.args import (
    MAX_SEEDS,
    add_max_iterations,
    add_names,
    add_out,
    add_repeated,
    names,
    parse_options,
    parse_params,
)
from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.provenance import WorldSource
from pgpp_geo.experiments.sweep import (
    SweepInterrupted,
    SweepStopped,
    lock_out_dir,
    run_sweep,
    sweep_specs,
)
from pgpp_geo.io.resources import FAMILIES, world_files
from pgpp_geo.limits import at_least
from pgpp_geo.planning.registry import DEFAULT_PLANNER, SPECS, planner_spec
from pgpp_geo.text import shown

__all__ = ["add_arguments", "expand_values", "parse_seeds"]

# What a folder given as a world contributes: its world files (not recursive).
_WORLD_SUFFIXES = (".toml", ".json")


# The presets a sweep runs without --presets, and every name it takes, from the specs of the
# planners with parameter sets (PGPP's).
_DEFAULT_PRESETS = list(dict.fromkeys(s.default_preset for s in SPECS.values() if s.params))
_PRESET_NAMES = ", ".join(dict.fromkeys(p for s in SPECS.values() for p in s.presets))


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``sweep``."""
    p.description = (
        "Plan every combination of the worlds, planners, PGPP presets, --param and "
        "--option values and seeds, on a local Dask cluster (--jobs) or an existing one "
        "(--scheduler). Each run's row is appended to OUT/runs.csv as it finishes; "
        "--resume continues an interrupted sweep without planning a finished run again. "
        "Rows carry the worker count and the machine: times measured in parallel say so. "
        "One sweep at a time writes into OUT (a lock); a lost worker or scheduler never "
        "becomes a row (retried, or left for --resume); --run-timeout stops a run that "
        "hangs. "
        "`pgpp report OUT` makes the tables."
    )
    p.add_argument(
        "worlds",
        nargs="*",
        metavar="WORLD",
        help="world files or folders of them (default: the five paper maps, unless "
        "--family or --random is given)",
    )
    add_repeated(
        p,
        "--family",
        choices=sorted(FAMILIES),
        help="a family of worlds shipped with the package, repeatable",
    )
    add_repeated(
        p,
        "--random",
        metavar="WxH:N:COUNT[:COVERAGE]",
        help="a generated family: COUNT solvable random worlds (seeds 0..COUNT-1) of N "
        "obstacles in W x H, written to OUT/worlds/ (pgpp world random makes them too)",
    )
    add_names(p, "--planners", (DEFAULT_PLANNER,), metavar="NAME,...", what="registry names")
    p.add_argument(
        "--presets",
        default=",".join(_DEFAULT_PRESETS),
        metavar="NAME,...",
        help=f"presets of the planners with parameter sets ({_PRESET_NAMES}; default: "
        f"{','.join(_DEFAULT_PRESETS)})",
    )
    add_repeated(
        p,
        "--param",
        metavar="NAME=VALUES",
        help="PGPP parameter values, repeatable: a list (0.1,0.2) or a range START:STOP:STEP "
        "(STOP included)",
    )
    add_repeated(
        p,
        "--option",
        metavar="PLANNER.NAME=VALUES",
        help="another planner's option values, repeatable (e.g. de.population=10,20)",
    )
    p.add_argument(
        "--seeds",
        type=parse_seeds,
        default=parse_seeds("10"),
        metavar="N|A-B|A,B,...",
        help="seeds of the stochastic planners: 0..N-1, A..B or a list (default 10)",
    )
    add_max_iterations(p)
    p.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="worker processes of the local Dask cluster; 1 plans in this process "
        f"(default: the cores, {os.cpu_count() or 1})",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 (its workers need "
        "pgpp_geo installed); --jobs is then ignored",
    )
    add_out(p, default=Path("out/sweep"), help="default out/sweep")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue OUT/runs.csv: plan only the runs not in it (and those an older sweep "
        "wrote as infrastructure errors); refused when OUT holds another sweep's runs",
    )
    p.add_argument(
        "--retry-errors",
        action="store_true",
        help="with --resume: plan the rows of status error and timeout again too (the old "
        "rows move to OUT/replaced.csv)",
    )
    p.add_argument(
        "--run-timeout",
        type=_seconds,
        default=None,
        metavar="SECONDS",
        help="wall-clock limit of each step of a run (its world's preparation, its warm-up "
        "plan, its timed plan): each run plans in a child process, killed at the limit; "
        "the run's row says timeout",
    )
    p.add_argument(
        "--reconnect",
        type=_seconds,
        default=30.0,
        metavar="SECONDS",
        help="with --scheduler: how long to wait for a lost scheduler to be back with "
        "workers before the sweep stops, resumable (default 30)",
    )
    p.add_argument(
        "--connect-timeout",
        type=_seconds,
        default=20.0,
        metavar="SECONDS",
        help="with --scheduler: how long to wait for it to answer and for its first worker "
        "(default 20)",
    )
    p.add_argument(
        "--log-every",
        type=int,
        default=100,
        metavar="N",
        help="when stderr is not a terminal: a progress line every N runs (0: never; default 100)",
    )
    p.add_argument(
        "--log-seconds",
        type=_seconds_or_zero,
        default=60.0,
        metavar="SECONDS",
        help="... and every SECONDS, whether runs end or not (0: never; default 60)",
    )
    p.add_argument(
        "--no-warmup",
        action="store_true",
        help="no discarded first plan per world and configuration in each worker",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no progress lines")
    p.set_defaults(func=run)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {shown(text)}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {shown(text)}")
    return value


def _seconds_or_zero(text: str) -> float:
    return 0.0 if text.strip() in ("0", "0.0") else _seconds(text)


def parse_seeds(text: str) -> list[int]:
    """``"10"`` -> 0..9; ``"5-9"`` -> 5..9; ``"1,4,7"`` -> those; at most MAX_SEEDS of them."""
    try:
        if "," in text:
            seeds = [int(t) for t in names(text)]
            low, count = (min(seeds), len(seeds)) if seeds else (0, 0)
        elif "-" in text.strip()[1:]:
            a, b = text.split("-", 1)
            low, count = int(a), int(b) - int(a) + 1
        else:
            low, count = 0, int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N, A-B or A,B,..., got {shown(text)}") from None
    if count < 1 or low < 0:
        # "N" counts seeds (0..N-1): "0" names none, which reads like seed 0.
        hint = (
            "; N is a count (seeds 0..N-1): for seed 0 alone write 0-0"
            if text.strip() == "0"
            else ""
        )
        raise argparse.ArgumentTypeError(
            f"expected seeds >= 0 (at least one), got {shown(text)}{hint}"
        )
    # Counted before the list is made (10**400 seeds was an OverflowError from range).
    if count > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"at most {MAX_SEEDS:,} seeds, got {shown(text)}")
    return seeds if "," in text else list(range(low, low + count))


def expand_values(text: str) -> list[str]:
    """``"a,b"`` -> ``["a", "b"]``; ``"0.1:0.3:0.1"`` -> ``["0.1", "0.2", "0.3"]``.

    A range includes STOP when a step lands on it (to 12 significant digits).

    Raises
    ------
    ParameterError
        For a range that is not three numbers with a step > 0, or more than 10,000 values.
    """
    parts = text.split(":")
    if len(parts) == 1:
        return names(text)
    try:
        start, stop, step = (float(v) for v in parts)
    except ValueError:
        raise ParameterError(f"{text!r}: a range is START:STOP:STEP, three numbers") from None
    if not step > 0 or stop < start:
        raise ParameterError(f"{text!r}: a range needs STEP > 0 and STOP >= START")
    count = int((stop - start) / step * (1 + 1e-12) + 1e-9) + 1
    if count > 10_000:
        raise ParameterError(f"{text!r}: {count} values; at most 10,000")
    ints = all(float(v).is_integer() and "." not in v for v in parts)
    values = [start + k * step for k in range(count)]
    return [str(int(v)) if ints else f"{v:.12g}" for v in values]


def _grid(values: dict[str, list[str]]) -> list[dict[str, str]]:
    """Every combination of the named value lists."""
    names = sorted(values)
    axes = [values[n] for n in names]
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*axes)]


def _configs(args: argparse.Namespace, planners: list[str]) -> dict[str, list[dict[str, Any]]]:
    params = {name: expand_values(v) for name, v in parse_params(args.param).items()}
    option_values: dict[str, dict[str, list[str]]] = {}
    for item in args.option:
        key, _, value = item.partition("=")
        planner = key.partition(".")[0].strip()
        parse_options([f"{key}=0"])  # the same PLANNER.NAME check as bench's --option
        option_values.setdefault(planner, {})[key.partition(".")[2].strip()] = expand_values(value)
    presets = names(args.presets)
    specs = {planner: planner_spec(planner) for planner in planners}
    if not any(s.params for s in specs.values()) and (params or presets != _DEFAULT_PRESETS):
        having = [s.name for s in SPECS.values() if s.params]
        raise ParameterError(
            f"--param/--presets: for planners with parameter sets ({', '.join(having)}), none "
            "of which runs here"
        )
    stray = sorted(set(option_values) - set(planners))
    if stray:
        raise ParameterError(f"--option: for planner(s) {stray} that do not run here")
    configs: dict[str, list[dict[str, Any]]] = {}
    for planner, spec in specs.items():
        if spec.params is not None:
            configs[planner] = [
                spec.options_from_strings(combo, preset)
                for preset in presets
                for combo in _grid(params)
            ]
        else:
            mine = option_values.get(planner, {})
            configs[planner] = [spec.options_from_strings(combo) for combo in _grid(mine)]
    return configs


def _world_sources(args: argparse.Namespace) -> list[WorldSource]:
    files: list[Path] = []
    for given in args.worlds:
        p = Path(given)
        if p.is_dir():
            found = sorted(f for f in p.iterdir() if f.suffix.lower() in _WORLD_SUFFIXES)
            if not found:
                raise ParameterError(f"{p}: a folder with no .toml or .json world file")
            files += found
        else:
            files.append(p)
    for family in args.family:
        files += world_files(family)
    for spec in args.random:
        from pgpp_geo.cli.world_random import parse_family, write_family

        bounds, n, count, coverage = parse_family(spec)
        files += write_family(args.out / "worlds", bounds, n, range(count), coverage=coverage)
    if not files:
        files = world_files("paper")
    return [WorldSource.read(f) for f in dict.fromkeys(files)]


def run(args: argparse.Namespace) -> int:
    """Run the sweep; returns the exit code.

    0, or 1 when some run raised, 3 when runs are left for --resume (lost to infrastructure
    failures, or the scheduler gone), 130 when interrupted.
    """
    planners = names(args.planners)
    at_least("--max-iterations", args.max_iterations, 1)
    at_least("--log-every", args.log_every, 0)
    configs = _configs(args, planners)
    # The folder is locked before anything is written into it (--random's worlds).
    with lock_out_dir(args.out):
        sources = _world_sources(args)
        specs = sweep_specs(sources, configs, args.seeds, max_iterations=args.max_iterations)
        describe = {
            "worlds": [s.path for s in sources],
            "planners": planners,
            "presets": args.presets,
            "param": args.param,
            "option": args.option,
            "seeds": args.seeds,
            "max_iterations": args.max_iterations,
            "run_timeout": args.run_timeout,
        }
        terminal = sys.stderr.isatty()
        try:
            result = run_sweep(
                specs,
                args.out,
                jobs=args.jobs,
                scheduler=args.scheduler,
                resume=args.resume,
                retry_errors=args.retry_errors,
                run_timeout=args.run_timeout,
                warmup=not args.no_warmup,
                progress=not args.quiet and terminal,
                log=None if args.quiet or terminal else sys.stderr,
                log_every_runs=args.log_every,
                log_every_s=args.log_seconds,
                describe=describe,
                reconnect_s=args.reconnect,
                connect_timeout_s=args.connect_timeout,
            )
        except SweepInterrupted as exc:
            print(f"pgpp sweep: {exc}", file=sys.stderr)
            return 130
        except SweepStopped as exc:
            print(f"pgpp sweep: stopped: {exc}", file=sys.stderr)
            return 3
    counts = result.worker_counts or (result.workers,)
    if counts == (1,):
        where = "one at a time" if args.scheduler else "this process"
    elif len(counts) == 1:
        where = f"{counts[0]} workers"
    else:
        where = f"{counts[0]}-{counts[-1]} workers (the cluster changed)"
    again = f", {result.replanned} planned again" if result.replanned else ""
    print(
        f"sweep: {result.total} runs, {len(result.new)} planned now on {where} in "
        f"{result.elapsed_s:.1f} s, {result.skipped} already done{again}; {result.unsolved} "
        f"not solved ({result.errors} raised, {result.timeouts} timed out) -> {result.path}"
    )
    if result.lost:
        print(
            f"pgpp sweep: {result.lost} runs lost to failed workers after "
            f"{result.retried} retries have no row; --resume plans them",
            file=sys.stderr,
        )
        return 3
    if not args.quiet:
        print(f"tables: pgpp report {args.out}")
    return 1 if result.errors else 0
