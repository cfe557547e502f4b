"""Path files: CSV and JSON round trips and precise errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pgpp_geo.errors import PathFileError
from pgpp_geo.io.pathfile import load_path, save_path_csv, save_path_json

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
paths = st.integers(1, 30).flatmap(lambda n: arrays(float, (n, 2), elements=finite))


@settings(max_examples=60, deadline=None)
@given(points=paths)
def test_csv_round_trip_is_exact(tmp_path_factory, points):
    f = tmp_path_factory.mktemp("csv") / "p.csv"
    save_path_csv(f, points)
    back = load_path(f)
    assert back.shape == points.shape
    assert np.array_equal(back, points)


@settings(max_examples=60, deadline=None)
@given(points=paths)
def test_json_round_trip_is_exact_and_keeps_extra_keys(tmp_path_factory, points):
    f = tmp_path_factory.mktemp("json") / "p.json"
    save_path_json(f, points, planner="pgpp", seed=3)
    assert np.array_equal(load_path(f), points)
    doc = json.loads(f.read_text())
    assert doc["planner"] == "pgpp" and doc["seed"] == 3


def test_csv_header_comments_blank_lines(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("# a path\nx, y\n\n0, 0  # start\n 1.5 ,2e0\n\n# end\n-3,4\n")
    assert load_path(f).tolist() == [[0.0, 0.0], [1.5, 2.0], [-3.0, 4.0]]


def test_csv_without_header(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("1,2\n3,4\n")
    assert load_path(f).tolist() == [[1.0, 2.0], [3.0, 4.0]]


def test_bare_json_list_and_sniffed_suffix(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("[[1, 2], [3.5, -4]]")
    assert load_path(f).tolist() == [[1.0, 2.0], [3.5, -4.0]]
    g = tmp_path / "q.path"
    g.write_text("1,2\n")
    assert load_path(g).tolist() == [[1.0, 2.0]]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("x,y\n0,0\n1,abc\n", r"p\.csv: line 3: y: expected a number, got 'abc'"),
        ("0,0\n1,2,3\n", r"p\.csv: line 2: expected 2 columns 'x,y', got 3"),
        ("0\n", r"p\.csv: line 1: expected 2 columns 'x,y', got 1"),
        ("0,0\nnan,1\n", r"p\.csv: line 2: x: must be finite, got 'nan'"),
        ("0,inf\n", r"p\.csv: line 1: y: must be finite, got 'inf'"),
        ("x,y\n# nothing\n\n", r"p\.csv: no points"),
        ("", r"p\.csv: no points"),
        ("0,0\nx,y\n", r"p\.csv: line 2: x: expected a number, got 'x'"),
    ],
)
def test_csv_errors_name_file_line_and_problem(tmp_path, text, expected):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.raises(PathFileError, match=expected):
        load_path(f)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('{"path": [[0, 0], [1, "a"]]}', r"p\.json: path\[1\]\[1\]: expected a number, got 'a'"),
        ('{"path": [[0, 0], [1]]}', r"p\.json: path\[1\]: expected a pair \[x, y\], got \[1\]"),
        ('{"path": [[0, NaN]]}', r"p\.json: path\[0\]\[1\]: must be finite, got nan"),
        ('{"path": [[true, 0]]}', r"p\.json: path\[0\]\[0\]: expected a number, got True"),
        ('{"path": []}', r"p\.json: path: no points"),
        ('{"path": 3}', r"p\.json: path: expected a list of \[x, y\] pairs, got int"),
        ('{"points": []}', r"p\.json: expected a 'path' key, got keys \['points'\]"),
        ("[[0, 0], [1, 2, 3]]", r"p\.json: \[1\]: expected a pair"),
        ('{"path": [[0, 0],\n ]', r"p\.json: line 2: invalid JSON"),
    ],
)
def test_json_errors_name_file_key_and_problem(tmp_path, text, expected):
    f = tmp_path / "p.json"
    f.write_text(text)
    with pytest.raises(PathFileError, match=expected):
        load_path(f)


def test_writers_reject_bad_points(tmp_path):
    with pytest.raises(PathFileError, match=r"expected an \(n, 2\) array with n >= 1"):
        save_path_csv(tmp_path / "a.csv", np.empty((0, 2)))
    with pytest.raises(PathFileError, match=r"points\[1\]: must be finite"):
        save_path_json(tmp_path / "a.json", [[0, 0], [np.inf, 1]])
    with pytest.raises(PathFileError, match="reserved"):
        save_path_json(tmp_path / "a.json", [[0, 0]], path="x")
    assert not (tmp_path / "a.csv").exists() and not (tmp_path / "a.json").exists()


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_path(tmp_path / "absent.csv")


def test_non_utf8_file_is_a_path_file_error(tmp_path):
    path = tmp_path / "bin.csv"
    path.write_bytes(b"x,y\n1,\xff\n")
    with pytest.raises(PathFileError, match=r"bin\.csv: not UTF-8 text \(byte 6\)"):
        load_path(path)
