"""Hostile world and path files: the numeric range, odd files, nesting, huge and raw text.

Each test is one class of failure from issue 10, checked at its root (the loader), with the
message the user sees.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pgpp_geo.cli import main
from pgpp_geo.errors import GeometryError, PathFileError, WorldFileError
from pgpp_geo.geometry.shapes import Circle
from pgpp_geo.geometry.world import World
from pgpp_geo.io.pathfile import load_path
from pgpp_geo.io.worldfile import load_world, loads_world

HEAD = "bounds = [0, 0, 10, 10]\nstart = [1, 1]\ngoal = [9, 9]\n"


def circle(center: str, radius: str) -> str:
    return f'{HEAD}[[obstacles]]\ntype = "circle"\ncenter = {center}\nradius = {radius}\n'


@pytest.mark.parametrize(
    ("text", "key", "says"),
    [
        (circle("[1e160, 5]", "1"), "obstacles[0].center[0]", "1e+160 is outside the supported"),
        (circle("[5, 5]", "1e200"), "obstacles[0].radius", "1e+200 is outside the supported"),
        (circle("[5, 5]", "1e-12"), "obstacles[0].radius", "1e-12 is below the supported range"),
        (
            "bounds = [0, 0, 1e-200, 1e-200]\nstart = [0, 0]\ngoal = [0, 0]\n",
            "bounds",
            "world size (longer side) 1e-200 is below the supported range",
        ),
        (
            "bounds = [0, 0, 5e-324, 5e-324]\nstart = [0, 0]\ngoal = [0, 0]\n",
            "bounds",
            "is below the supported range",
        ),
        (
            "bounds = [-1e308, 0, 1e308, 1]\nstart = [0, 0]\ngoal = [0, 0]\n",
            "bounds",
            "overflows",
        ),
        (
            "bounds = [0, 0, 1e20, 10]\nstart = [1, 1]\ngoal = [9, 9]\n",
            "bounds",
            "the shorter side 10 is under 1e-06 times the longer side 1e+20",
        ),
        (
            "bounds = [1e12, 1e12, 1e12 , 1.000001e12]\nstart = [1e12, 1e12]\ngoal = [1e12, 1e12]",
            "bounds",
            "empty along x",
        ),
        (
            "bounds = [1e12, 1e12, 1.000000001e12, 1.000000001e12]\n"
            "start = [1e12, 1e12]\ngoal = [1e12, 1e12]",
            "bounds",
            "is outside the supported range: |value| <= 1e+08 (1e5 times the world size 1000)",
        ),
    ],
)
def test_numbers_outside_the_supported_range_are_refused_with_the_key(text, key, says) -> None:
    with pytest.raises(WorldFileError) as info:
        loads_world(text, source="w.toml")
    assert info.value.key == key
    assert says in info.value.message


def test_the_range_holds_for_worlds_built_in_python() -> None:
    with pytest.raises(GeometryError, match=r"obstacles\[0\]\.center\[0\]: 1e\+160"):
        World((0, 0, 10, 10), (1, 1), (9, 9), (Circle((1e160, 5), 1),))
    with pytest.raises(GeometryError, match=r"goal\[1\]: 1e\+300 is outside"):
        World((0, 0, 10, 10), (1, 1), (9, 1e300))


def test_far_coordinates_fail_world_check_instead_of_crashing_fcl(tmp_path: Path) -> None:
    """The segfault (rc 139) was in fcl's tree setup; the loader now stops it first."""
    far = tmp_path / "far.toml"
    far.write_text(circle("[1e160, 5]", "1"))
    for argv in (["world", "check", str(far)], ["plan", str(far), "--planner", "astar8"]):
        done = subprocess.run(
            [sys.executable, "-m", "pgpp_geo", *argv], capture_output=True, text=True
        )
        assert done.returncode in (1, 2), (argv, done.returncode, done.stderr)
        assert "Traceback" not in done.stderr
        assert "outside the supported range" in done.stdout + done.stderr


# Paths no code may open blocking: such an open raises (audit event "open", raised before
# the open itself, so a blocking open of a FIFO without a writer fails here instead of
# waiting for ever). O_NONBLOCK opens return at once, and are allowed.
UNOPENABLE: set[str] = set()


def _refuse_opening(event: str, args: tuple) -> None:
    if event != "open" or not UNOPENABLE or not isinstance(args[0], (str, bytes, os.PathLike)):
        return
    if os.fsdecode(args[0]) in UNOPENABLE and not args[2] & os.O_NONBLOCK:
        raise AssertionError(f"opened {os.fsdecode(args[0])} blocking")


sys.addaudithook(_refuse_opening)  # an audit hook stays for the process: idle while empty


def test_a_fifo_is_refused_without_blocking(tmp_path: Path, capsys) -> None:
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    UNOPENABLE.add(str(fifo))
    try:
        with pytest.raises(WorldFileError, match="is a FIFO"):
            load_world(fifo)
        with pytest.raises(PathFileError, match="is a FIFO"):
            load_path(fifo)
        assert main(["world", "check", str(fifo)]) == 1
    finally:
        UNOPENABLE.clear()
    assert "FAIL" in capsys.readouterr().out
    with pytest.raises(WorldFileError, match="is a character device"):
        load_world("/dev/null")


def test_a_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    f = tmp_path / "bom.toml"
    f.write_bytes(b"\xef\xbb\xbf" + HEAD.encode())
    assert load_world(f).bounds == (0, 0, 10, 10)
    j = tmp_path / "bom.json"
    j.write_bytes(b'\xef\xbb\xbf{"path": [[0, 0], [1, 1]]}')
    assert load_path(j).tolist() == [[0, 0], [1, 1]]


@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_deep_nesting_is_an_error_not_a_recursion_error(fmt: str) -> None:
    deep = "[" * 5000 + "]" * 5000
    if fmt == "toml":
        text = f"{HEAD}x = {deep}\n"
    else:
        text = f'{{"bounds": [0, 0, 10, 10], "start": [1, 1], "goal": [9, 9], "x": {deep}}}'
    with pytest.raises(WorldFileError, match="nested too deeply"):
        loads_world(text, fmt=fmt)


def test_path_json_deep_nesting_huge_integers_and_duplicate_keys(tmp_path: Path) -> None:
    f = tmp_path / "p.json"
    f.write_text('{"path": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(PathFileError, match="nested too deeply"):
        load_path(f)
    f.write_text('{"path": [[0, 0], [1' + "0" * 400 + ", 1]]}")
    with pytest.raises(
        PathFileError, match=r"path\[1\]\[0\]: must be finite, got an integer of 401"
    ):
        load_path(f)
    f.write_text('{"path": [[0, 0]], "path": [[1, 1]]}')
    with pytest.raises(PathFileError, match="path: duplicate key"):
        load_path(f)


def test_a_huge_unknown_key_is_cut_in_the_message() -> None:
    key = "k" * 10_000_000
    with pytest.raises(WorldFileError) as info:
        loads_world(f'{HEAD}"{key}" = 1\n')
    assert len(str(info.value)) < 300
    assert "(10,000,000 characters)" in str(info.value)


def test_control_characters_in_names_ids_and_keys_are_escaped(tmp_path: Path, capsys) -> None:
    f = tmp_path / "w.toml"
    f.write_text(
        'name = "a\\u001b[31mred\\nOK  forged"\n'
        + HEAD
        + '[[obstacles]]\ntype = "circle"\nid = "\\u202eevil"\ncenter = [5, 5]\nradius = 1\n'
    )
    assert main(["world", "check", str(f)]) == 0
    assert main(["world", "show", str(f)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\u202e" not in out
    assert "\\x1b[31mred\\nOK  forged" in out and "\\u202eevil" in out
    assert out.count("\nOK") == 0  # the forged line stays inside its own
    bad = tmp_path / "k.toml"
    bad.write_text(f'{HEAD}"\\u001bx" = 1\n')
    assert main(["world", "check", str(bad)]) == 1
    assert "\x1b" not in capsys.readouterr().out


def test_a_batch_check_goes_on_past_every_failing_file(tmp_path: Path, capsys) -> None:
    files = []
    for k, text in enumerate(
        [circle("[5, 5]", "1e200"), HEAD, "x = [", circle("[1e160, 5]", "1"), HEAD]
    ):
        f = tmp_path / f"w{k}.toml"
        f.write_text(text)
        files.append(str(f))
    files.insert(2, str(tmp_path / "missing.toml"))
    assert main(["world", "check", *files]) == 1
    out = capsys.readouterr().out
    assert out.count("FAIL") == 4 and out.count("OK  ") == 2
    assert "2 of 6 files OK" in out


def test_validate_refuses_path_points_beyond_the_range(tmp_path: Path, capsys) -> None:
    w = tmp_path / "w.toml"
    w.write_text(HEAD)
    p = tmp_path / "p.csv"
    p.write_text("0,0\n1e200,5\n")
    assert main(["validate", str(w), str(p)]) == 2
    err = capsys.readouterr().err
    assert "path: point 1[0]: 1e+200 is outside the supported range" in err
    # Far but inside the range: simply invalid (it leaves the bounds).
    p.write_text("1,1\n1e5,5\n")
    assert main(["validate", str(w), str(p)]) == 1
    assert np.isfinite(load_path(p)).all()
