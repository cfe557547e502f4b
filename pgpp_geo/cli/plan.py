"""``pgpp plan``: plan on a world file with any registered planner, save and record the run."""

from __future__ import annotations

import argparse
import json
import secrets
import signal
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from pgpp_geo.cli.args import (
    add_max_iterations,
    add_out,
    add_preset,
    add_repeated,
    parse_params,
)
from pgpp_geo.cli.replay import (
    add_replay_argument,
    prepare_replay,
    replay_options,
    replay_verdict,
    with_provenance,
)
from pgpp_geo.errors import RecordingError
from pgpp_geo.io.pathfile import save_path_csv, save_path_json
from pgpp_geo.io.run_folder import RunOutputs, out_dir_value
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.planning.recorder import DEFAULT_OVERLAY_LIMIT
from pgpp_geo.planning.registry import DEFAULT_PLANNER, SPECS, planner_names, planner_spec
from pgpp_geo.planning.result import PlanResult
from pgpp_geo.signals import signals_held

if TYPE_CHECKING:
    from collections.abc import Iterator

    from pgpp_geo.geometry.world import World
    from pgpp_geo.recording.rerun_recorder import RerunRecorder

__all__ = ["add_arguments", "iteration_value", "seed_value"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``plan``."""
    p.add_argument(
        "world", nargs="?", metavar="WORLD", help="TOML or JSON world file (--replay: optional)"
    )
    planner = p.add_argument(
        "--planner", default=DEFAULT_PLANNER, help=f"default: {DEFAULT_PLANNER}"
    )
    # Set after add_argument, which would list them at once.
    planner.choices = _PlannerNames()
    p.add_argument("--seed", type=seed_value, default=None, help="seed (an int >= 0)")
    add_max_iterations(p)
    add_repeated(
        p,
        "--param",
        metavar="NAME=VALUE",
        help="planner parameter, repeatable (PGPP: any PGPPParams field)",
    )
    add_preset(p, "PGPP preset the --param values apply on top of (default: default)")
    add_out(
        p,
        type=out_dir_value,
        default=None,
        help="write path.csv, path.json, result.json and plan.png here (all or none: staged, "
        "then committed whole; files of an earlier run that this one does not make removed)",
    )
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument(
        "--rerun",
        type=Path,
        default=None,
        metavar="FILE.rrd",
        help="save a rerun recording of every iteration",
    )
    p.add_argument("--rerun-spawn", action="store_true", help="open the rerun viewer")
    p.add_argument(
        "--rerun-serve",
        action="store_true",
        help="after planning and saving, serve the rerun web viewer on 127.0.0.1 until stopped",
    )
    p.add_argument(
        "--rerun-open-at",
        type=iteration_value,
        default=None,
        metavar="N",
        help="show iteration N: moves a --rerun-spawn viewer there; otherwise prints how",
    )
    p.add_argument(
        "--rerun-overlay-limit",
        type=count_value,
        default=DEFAULT_OVERLAY_LIMIT,
        metavar="N",
        help="draw PGPP's light overlays (sectors, shadows, growth vectors) for the N clusters "
        f"of growing buds nearest the light each iteration, 0 for every cluster (default: "
        f"{DEFAULT_OVERLAY_LIMIT}; the plant and every bud are always recorded)",
    )
    p.add_argument(
        "--rerun-grpc-port", type=int, default=9876, metavar="PORT", help="default: 9876"
    )
    p.add_argument("--rerun-web-port", type=int, default=9090, metavar="PORT", help="default: 9090")
    add_replay_argument(p)
    p.set_defaults(func=run)


class _PlannerNames:
    """``--planner``'s choices, :func:`pgpp_geo.planning.registry.planner_names`.

    Read only when they are listed (the help, an error) or a name is not built in: the
    installed packages' entry points take 25 ms to read, a tenth of the start of a plan.
    """

    def __contains__(self, name: object) -> bool:
        return name in SPECS or name in planner_names()

    def __iter__(self) -> Iterator[str]:
        return iter(planner_names())


def _nonnegative_int(text: str, what: str) -> int:
    """An int >= 0; anything else is an argparse usage error: must be ``what``."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
    return value


def iteration_value(text: str) -> int:
    """``--rerun-open-at``: an int >= 0."""
    return _nonnegative_int(text, "an iteration (an int >= 0)")


def count_value(text: str) -> int:
    """``--rerun-overlay-limit``: an int >= 0."""
    return _nonnegative_int(text, "a count (an int >= 0)")


def seed_value(text: str) -> int:
    """``--seed``: an int >= 0; anything else is an argparse usage error saying so."""
    return _nonnegative_int(text, "an int >= 0")


def _recorder(args: argparse.Namespace, partial: Path | None = None) -> RerunRecorder | None:
    """The recorder of ``args``; it writes ``partial`` (renamed to ``--rerun`` at commit)."""
    if not (args.rerun or args.rerun_spawn or args.rerun_serve):
        return None
    from pgpp_geo.recording.rerun_recorder import RerunRecorder

    return RerunRecorder(
        partial or args.rerun,
        spawn=args.rerun_spawn,
        serve=args.rerun_serve,
        grpc_port=args.rerun_grpc_port,
        web_port=args.rerun_web_port,
        overlay_limit=args.rerun_overlay_limit,
    )


def run(args: argparse.Namespace) -> int:
    """Plan; exit 0 when solved, 1 for any other status, 2 for bad input or a failed save.

    ``--out`` and ``--rerun`` files are staged and committed whole (:mod:`pgpp_geo.io.run_folder`):
    an interrupt or an error before the commit leaves the previous run's files untouched
    (Ctrl-C and SIGTERM end with one line and exit 130, from :func:`pgpp_geo.cli.main`).
    """
    staged: list[RunOutputs] = []
    try:
        return _run(args, staged)
    except BaseException as exc:
        for outputs in staged:
            _abandon(outputs, exc, args)
        raise


def _abandon(outputs: RunOutputs, exc: BaseException, args: argparse.Namespace) -> None:
    """Discard an uncommitted run; tell an interrupt what the folder holds."""
    inside = args.out is not None and args.rerun is not None and args.rerun.parent == args.out
    where = " and ".join(str(p) for p in (args.out, None if inside else args.rerun) if p)
    if not outputs.committed:
        outputs.discard()
        keep = "keep" if " and " in where else "keeps"
        note = f"nothing written: {where} {keep} the previous run"
    else:
        note = f"this run was written to {where}"
    if isinstance(exc, KeyboardInterrupt):
        exc.note = note  # type: ignore[attr-defined]  # printed by pgpp_geo.cli.main


def _run(args: argparse.Namespace, staged: list[RunOutputs]) -> int:
    replay = prepare_replay(args)  # --replay: the recorded world, planner, settings and seed
    world = load_world(args.world, require_free_endpoints=False)
    spec = planner_spec(args.planner)
    planner = spec.load()
    # A drawn seed is still a seed: the result names it and a re-run reproduces it.
    seed = args.seed if args.seed is not None else secrets.randbits(32)
    if replay is not None:
        options = replay_options(replay)
    else:
        options = spec.options_from_strings(parse_params(args.param), args.preset)
    failures: list[str] = []
    if args.out is not None or args.rerun is not None:
        # Created now: an unwritable --out or --rerun folder fails before any planning.
        # Signals held until the run is in `staged`, whose owner discards it: a Ctrl-C
        # between the staging folder's creation and the append left the folder behind.
        with signals_held():
            staged.append(RunOutputs(args.out, args.rerun))
    partial = staged[0].recording_target if staged else None
    try:
        recorder = _recorder(args, partial)
    except RecordingError as exc:
        failures.append(f"recording not written: {_named(exc, partial, args.rerun)}")
        recorder = None
        if staged:
            staged[0].drop_recording()
    try:
        result = planner(
            world, seed=seed, max_iterations=args.max_iterations, recorder=recorder, **options
        )
    except RecordingError as exc:
        # The recording failed mid-run: plan again without it, so the result is not lost.
        failures.append(f"recording not written: {_named(exc, partial, args.rerun)}")
        recorder = None
        if staged:
            staged[0].drop_recording()
        result = planner(world, seed=seed, max_iterations=args.max_iterations, **options)
    result = with_provenance(result, args.world, world, options, args.max_iterations)
    # Everything is written and said before any serving starts: a served viewer runs
    # until the process is stopped, and a stop (Ctrl-C, SIGTERM) must lose nothing.
    written: list[str] = []
    if staged:
        if args.out is not None:
            written = _save(staged[0], world, result)
        staged[0].commit()
        if recorder is not None and partial is not None and staged[0].recording_target:
            recorder.path = args.rerun  # renamed: a later close() verifies the final file
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(_summary(args.world, result, args, written))
    if recorder is not None:
        _open_at(recorder, args)
    for message in failures:
        print(f"pgpp: error: {message}", file=sys.stderr)
    sys.stdout.flush()
    if recorder is not None and args.rerun_serve:
        _serve_until_stopped(recorder)
    if failures:
        return 2
    if replay is not None and not replay_verdict(replay, result):
        return 1
    return 0 if result.solved else 1


def _open_at(recorder: RerunRecorder, args: argparse.Namespace) -> None:
    """``--rerun-open-at N``: move a spawned viewer to N, else say how to look at N."""
    n = args.rerun_open_at
    if n is None:
        return
    if args.rerun_spawn:
        try:
            recorder.open_at(n)
        except RecordingError as exc:
            print(f"pgpp: warning: {exc}", file=sys.stderr)
        return
    if args.rerun is not None:
        print(
            f"  iteration {n}: {sys.executable} -m pgpp_geo.recording.viewer {args.rerun} --at {n}",
            file=sys.stderr,
        )
    if args.rerun_serve:
        # A proxy URL takes no time in rerun 0.41 (the #when= fragment is for catalog
        # datasets only): the web viewer opens at the last iteration.
        print(
            f"  iteration {n}: the web viewer cannot be opened at an iteration; type {n} "
            "into its time field (bottom right)",
            file=sys.stderr,
        )


def _serve_until_stopped(recorder: RerunRecorder) -> None:
    """Keep the web viewer up until Ctrl-C or SIGTERM, then stop its server."""
    print(
        f"rerun web viewer: {recorder.viewer_url} (serving on 127.0.0.1 until Ctrl-C)",
        file=sys.stderr,
        flush=True,
    )

    def stop(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        recorder.close()


def _named(exc: Exception, partial: Path | None, target: Path | None) -> str:
    """The message of ``exc`` with the recording's temporary name replaced by its target."""
    text = str(exc)
    return text.replace(str(partial), str(target)) if partial is not None else text


def _save(outputs: RunOutputs, world: World, result: PlanResult) -> list[str]:
    """Stage the run's files; returns their names.

    A picture that fails is a warning only: the plan's status and exit code do not depend on
    it.
    """
    from pgpp_geo.errors import PlotError
    from pgpp_geo.recording.plot import plot_results

    written = []
    if len(result.path):
        save_path_csv(outputs.path("path.csv"), result.path)
        save_path_json(outputs.path("path.json"), result.path, planner=result.planner)
        written += ["path.csv", "path.json"]
    outputs.path("result.json").write_text(json.dumps(result.to_dict(), indent=2) + "\n")
    written.append("result.json")
    title = f"{world.name}: {result.planner}, {result.status.value}"
    try:
        plot_results(world, result, outputs.path("plan.png"), title=title)
        written.append("plan.png")
    except PlotError as exc:
        print(f"pgpp: warning: plan.png not written: {exc}", file=sys.stderr)
    return written


def _summary(
    world_file: str, result: PlanResult, args: argparse.Namespace, written: list[str]
) -> str:
    lines = [
        f"{world_file}: {result.planner} {result.status.value}",
        f"  iterations {result.iterations}, time {result.time_s:.3f} s",
    ]
    v = result.validation
    if len(result.path) and v is not None:  # a path always has its validation
        verdict = "valid" if result.valid else f"INVALID ({len(v.hits)} bad segment(s))"
        lines.append(
            # Significant digits, not decimals: a world 1e-6 wide is not all zeros.
            f"  path: {len(result.path)} points, length {result.length:.6g}, {verdict}, "
            f"min clearance {v.min_clearance:.4g}"
        )
    lines += [f"  {line}" for line in planner_spec(result.planner).summary_lines(result)]
    if args.out is not None:
        lines.append(f"  wrote {args.out}/ ({', '.join(written)})")
    if args.rerun is not None:
        lines.append(f"  recording: {args.rerun}")
    return "\n".join(lines)
