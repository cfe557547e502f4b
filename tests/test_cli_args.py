"""pgpp_geo.cli.args: the arguments several sub-commands share read, checked and described
alike in each."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from pgpp_geo.cli import build_parser
from pgpp_geo.cli.args import (
    add_names,
    add_out,
    add_repeated,
    names,
    parse_options,
    parse_params,
)
from pgpp_geo.errors import ParameterError
from pgpp_geo.experiments.bench import DEFAULT_PLANNERS
from pgpp_geo.experiments.report import DEFAULT_GROUPS
from pgpp_geo.limits import at_least
from pgpp_geo.planning.registry import typed_value


def _subparser(name: str) -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def test_names_strips_and_drops_blanks():
    assert names(" astar , ,optimal,") == ["astar", "optimal"]
    assert names("") == []


def test_at_least_passes_none_and_the_minimum_and_names_the_option():
    at_least("--max-iterations", None, 1)
    at_least("--seed", 0, 0)
    with pytest.raises(ParameterError, match=r"^--count: must be >= 1, got 0$"):
        at_least("--count", 0, 1)


def test_values_and_their_errors():
    assert parse_params(["a = 1", "b=x"]) == {"a": "1", "b": "x"}
    with pytest.raises(ParameterError, match=r"--param 'bad': expected NAME=VALUE"):
        parse_params(["bad"])
    assert parse_options(["de.population=10", "x.flag=true", "x.s=a"]) == {
        "de": {"population": 10},
        "x": {"flag": True, "s": "a"},
    }
    with pytest.raises(ParameterError, match=r"--option 'a.b': expected PLANNER.NAME=VALUE"):
        parse_options(["a.b"])
    assert [typed_value(v) for v in ("3", "0.5", "False", "x")] == [3, 0.5, False, "x"]


def test_adders_give_the_default_its_help_and_a_fresh_list():
    p = argparse.ArgumentParser()
    add_names(p, "--by", ("world", "planner"), metavar="COLUMN,...", what="grouping columns")
    add_repeated(p, "--option", metavar="PLANNER.NAME=VALUE", help="repeatable")
    add_out(p, default=Path("out/x"), help="default out/x")
    by = next(a for a in p._actions if a.dest == "by")
    assert (by.default, by.help) == ("world,planner", "grouping columns (default world,planner)")
    first, second = p.parse_args([]), p.parse_args(["--option", "a.b=1", "--out", "d"])
    assert first.option == [] and second.option == ["a.b=1"]
    assert (first.out, second.out) == (Path("out/x"), Path("d"))


@pytest.mark.parametrize(
    ("command", "flag", "default"),
    [
        ("bench", "--planners", ",".join(DEFAULT_PLANNERS)),
        ("sweep", "--planners", "pgpp"),
        ("report", "--by", ",".join(DEFAULT_GROUPS)),
    ],
)
def test_each_command_keeps_its_list_default(command, flag, default):
    action = next(a for a in _subparser(command)._actions if flag in a.option_strings)
    assert action.default == default
    assert action.help.endswith(f"(default {default})")


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["bench", "--seeds", "1" + "0" * 400], "--seeds: must be <= 1000000, got 1000"),
        (["bench", "--seeds", str(2**63)], "--seeds: must be <= 1000000"),
        (["bench", "--timing-repeats", str(2**63)], "--timing-repeats: must be <= 1000"),
        (["sweep", "--seeds", "1" + "0" * 400], "at most 1,000,000 seeds, got 1000"),
        (["sweep", "--seeds", "0-99999999999"], "at most 1,000,000 seeds"),
        (["sweep", "--jobs", "1_000"], "--jobs: at most"),
        (["world", "random", "x.toml", "--count", str(2**63)], "--count: must be <= 2147483647"),
    ],
)
def test_counts_beyond_reason_are_refused_before_any_work(
    argv: list[str], says: str, tmp_path, capsys, monkeypatch
) -> None:
    """A hostile pass: 10**400 seeds ran forever in bench and was an OverflowError traceback
    in sweep; --jobs 1_000 tried to start 1,000 workers on 2 cores."""
    from pgpp_geo.cli import main

    monkeypatch.chdir(tmp_path)
    world = str(Path(__file__).resolve().parents[1] / "worlds" / "paper" / "circles-1.toml")
    command = argv[:1] if argv[0] != "world" else argv[:3]
    rest = argv[len(command) :]
    full = [*command, *([world] if argv[0] in ("bench", "sweep") else []), *rest]
    if argv[0] in ("bench", "sweep"):
        full += ["--planners", "astar", "--out", str(tmp_path / "out")]
    try:
        code = main(full)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    assert code == 2
    assert says in capsys.readouterr().err
    assert not (tmp_path / "out" / "runs.csv").exists()
