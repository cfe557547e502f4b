"""pgpp_geo.cli.args: the arguments several sub-commands share read, checked and described
alike in each."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from pgpp_geo.bench import DEFAULT_PLANNERS
from pgpp_geo.cli import build_parser
from pgpp_geo.cli.args import (
    add_names,
    add_out,
    add_repeated,
    at_least,
    names,
    parse_options,
    parse_params,
    typed_value,
)
from pgpp_geo.errors import ParameterError
from pgpp_geo.report import DEFAULT_GROUPS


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
