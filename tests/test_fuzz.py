"""Fuzz every command with hostile files and arguments (issue 10).

Hypothesis mutates valid world files (numbers at the edges of float range and of the
supported range, wrong types, deleted and unknown keys, deep nesting, huge and control-laden
strings, many obstacles, scaled worlds, torn or non-UTF-8 text, odd files: a FIFO, a folder,
a device), path files (the same, plus duplicate keys and 400-digit integers) and the
arguments of ``plan`` and ``validate``, then runs ``world check``, ``world show``,
``validate`` and ``plan`` (every paper planner, small budgets, sometimes ``--out``) on them
in this process. Every case must end with exit code 0, 1 or 2 (argparse's usage errors are
2), with no exception escaping ``main`` (a traceback), no file written outside ``--out``,
no input file changed, and within a work bound (collision checks counted, each plan's
iterations within its budget).

Polygons (issue 19): world files of hostile polygons (crossing, collinear, repeated, tiny and
out-of-range vertices) through ``world check`` and ``world show``, each failure a FAIL line
naming the file; hostile GeoJSON and WKT files (the same rings, holes, wrong geometry types,
mutated documents, torn text) and options through ``world import``, each ending with a world
of polygons that loads or an error naming the file or the option, nothing written on error.

CI (``CI=true``, the derandomised "ci" profile of tests/conftest.py) runs 1,800
generated cases here; ``FUZZ_SCALE=10`` runs ten times as many.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import io
import json
import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import Any
from unittest import mock

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from pgpp_geo.cli import main
from pgpp_geo.geometry.collision import CollisionChecker
from pgpp_geo.io.worldfile import load_world
from pgpp_geo.planning.registry import PlannerSpec

pytestmark = pytest.mark.slow  # 1,200 commands: `make test` runs them, `make test-fast` not

ROOT = Path(__file__).resolve().parents[1]
SCALE = int(os.environ.get("FUZZ_SCALE", "1"))
LOG = os.environ.get("FUZZ_LOG")
# Work bound of one command, counted, not timed: the collision checks of every checker it
# builds (CheckCounts: point checks, segment queries, broad-phase pairs, exact tests). A
# plan here has budgets of a few iterations (checked too); the most seen in 2,500 commands
# was 60 checks, a runaway search makes millions.
COMMAND_CHECKS = 10_000
SETTINGS = {
    "deadline": None,
    "suppress_health_check": [
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.filter_too_much,
    ],
}

BASES: list[dict[str, Any]] = [
    tomllib.loads((ROOT / "worlds" / "paper" / "circles-1.toml").read_text()),
    {
        "name": "small",
        "bounds": [0, 0, 20, 10],
        "start": [1, 1],
        "goal": [19, 9],
        "obstacles": [
            {"type": "circle", "id": "c", "center": [8, 5], "radius": 2},
            {"type": "rectangle", "id": "r", "center": [14, 4], "size": [2, 5], "angle": 30},
        ],
    },
    {"bounds": [-1, -1, 1, 1], "start": [-0.5, -0.5], "goal": [0.5, 0.5], "obstacles": []},
]

EDGE_NUMBERS: list[Any] = [
    0, -0.0, 1, -1, 0.5, 3, 1e-9, 1e-12, 5e-324, 2.2250738585072014e-308, 1e-100, 1e-8,
    1e5, 1e6, 1e20, 1e100, 1e155, 1e160, 1e200, 1e308, -1e308, 1.7976931348623157e308,
    2**53 + 1, 2**63, 10**30, 10**400, math.inf, -math.inf, math.nan,
]  # fmt: skip
HUGE = "k" * 200_000
WEIRD_TEXT = ["", " ", "\x1b[31mred", "a\nOK  forged", "\u202eevil", "$x^{", HUGE, "\x00", "é"]
WEIRD_VALUES: list[Any] = [True, False, "5", [], [1], [1, 2, 3], {}, {"a": 1}, *WEIRD_TEXT]


@dataclass
class Nested:
    """A value wrapped in ``depth`` arrays, serialised without recursion."""

    depth: int
    inner: Any


# -- serialising (our own writers: they must write what a hostile user could) ---------------


def _toml(v: Any) -> str:
    if isinstance(v, Nested):
        return "[" * v.depth + _toml(v.inner) + "]" * v.depth
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, str):
        return json.dumps(v).replace("\x7f", "\\u007f")
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml(x)}" for k, x in v.items()) + "}"
    return '"?"'  # None has no TOML form


def to_toml(doc: Any) -> str:
    if not isinstance(doc, dict):
        return f"x = {_toml(doc)}\n"
    lines, tables = [], []
    for key, value in doc.items():
        if (
            key == "obstacles"
            and isinstance(value, list)
            and all(isinstance(o, dict) for o in value)
        ):
            tables = value
        else:
            lines.append(f"{json.dumps(key)} = {_toml(value)}")
    for table in tables:
        lines += ["", "[[obstacles]]", *(f"{json.dumps(k)} = {_toml(v)}" for k, v in table.items())]
    return "\n".join(lines) + "\n"


def _json(v: Any) -> str:
    if isinstance(v, Nested):
        return "[" * v.depth + _json(v.inner) + "]" * v.depth
    if isinstance(v, list):
        return "[" + ", ".join(_json(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)}: {_json(x)}" for k, x in v.items()) + "}"
    return json.dumps(v)  # NaN and Infinity as Python writes them


# -- strategies -----------------------------------------------------------------------------


def _slots(doc: Any, depth: int = 0) -> list[tuple[Any, Any]]:
    """Every (container, key) in ``doc``: dict keys and list indices."""
    out: list[tuple[Any, Any]] = []
    if depth > 6:
        return out
    items = (
        doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else []
    )
    for key, value in items:
        out.append((doc, key))
        out += _slots(value, depth + 1)
    return out


numbers = st.one_of(
    st.sampled_from(EDGE_NUMBERS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**6), 10**6),
    st.floats(-50, 150),
)
# Copied: a drawn list or table is mutated later, and must not change the shared ones.
values = st.one_of(numbers, st.sampled_from(WEIRD_VALUES).map(copy.deepcopy), st.text(max_size=20))


keys = st.one_of(
    st.sampled_from(["radious", "size", "id", "angle", "x", HUGE, "\x1b]0;t\x07"]),
    st.text(max_size=10),
)


@st.composite
def obstacles(draw: st.DrawFn, k: int) -> dict[str, Any]:
    """A random obstacle in or near the paper's 130 x 90 field (circles at odd k)."""
    centre = [draw(st.floats(-20, 150)), draw(st.floats(-20, 100))]
    if k % 2:
        return {"type": "circle", "center": centre, "radius": draw(st.floats(0.01, 20))}
    size = [draw(st.floats(0.01, 30)), draw(st.floats(0.01, 30))]
    return {
        "type": "rectangle",
        "center": centre,
        "size": size,
        "angle": draw(st.floats(-720, 720)),
    }


def _scaled(v: Any, s: float) -> Any:
    """Every length in ``v`` times ``s`` (angles kept)."""
    if isinstance(v, bool | Nested):
        return v
    if isinstance(v, int | float):
        return v * s if abs(v) < 1e300 else v
    if isinstance(v, list):
        return [_scaled(x, s) for x in v]
    if isinstance(v, dict):
        return {k: (x if k == "angle" else _scaled(x, s)) for k, x in v.items()}
    return v


def _mutate(draw: st.DrawFn, doc: Any, op: str) -> None:
    """One edit of ``doc`` in place: a number, any value, a deletion, a new key, nesting."""
    slots = _slots(doc)
    if op == "number":
        numeric = [(c, k) for c, k in slots if isinstance(c[k], int | float)]
        if numeric:
            c, k = draw(st.sampled_from(numeric))
            c[k] = draw(numbers)
    elif op == "value" and slots:
        c, k = draw(st.sampled_from(slots))
        c[k] = draw(values)
    elif op == "delete" and slots:
        c, k = draw(st.sampled_from(slots))
        del c[k]
    elif op == "add":
        tables = [doc] + [c[k] for c, k in slots if isinstance(c[k], dict)]
        table = draw(st.sampled_from(tables))
        table[draw(keys)] = draw(values)
    elif op == "nest" and slots:
        c, k = draw(st.sampled_from(slots))
        c[k] = Nested(draw(st.sampled_from([1, 2, 50, 3000])), c[k])


MUTATIONS = ["number", "value", "delete", "add", "nest"]


@st.composite
def world_docs(draw: st.DrawFn) -> Any:
    doc = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(0, 3))):
        op = draw(st.sampled_from([*MUTATIONS, "obstacles", "scale", "name"]))
        if op in MUTATIONS:
            _mutate(draw, doc, op)
        elif op == "obstacles" and isinstance(doc, dict):
            doc["obstacles"] = [draw(obstacles(k)) for k in range(draw(st.integers(0, 40)))]
        elif op == "scale" and isinstance(doc, dict):
            doc = _scaled(doc, 10.0 ** draw(st.sampled_from([-12, -9, -6, 3, 9, 20, 60, 120])))
        elif op == "name" and isinstance(doc, dict):
            doc["name"] = draw(st.sampled_from(WEIRD_TEXT))
    return doc


def _torn(draw: st.DrawFn, raw: bytes) -> bytes:
    """``raw`` as it is, or cut short, with bytes inserted, a BOM, CRLF lines or Latin-1."""
    tear = draw(st.sampled_from(["", "", "", "", "truncate", "garbage", "bom", "crlf", "latin1"]))
    if tear == "truncate" and raw:
        raw = raw[: draw(st.integers(0, len(raw) - 1))]
    elif tear == "garbage":
        at = draw(st.integers(0, len(raw)))
        raw = raw[:at] + draw(st.binary(min_size=1, max_size=8)) + raw[at:]
    elif tear == "bom":
        raw = b"\xef\xbb\xbf" + raw
    elif tear == "crlf":
        raw = raw.replace(b"\n", b"\r\n")
    elif tear == "latin1":
        raw = raw + b"\n# caf\xe9\n"
    return raw


@st.composite
def world_files(draw: st.DrawFn) -> tuple[str, bytes | str]:
    """``(file name, content)``; content "FIFO", "DIR", "MISSING" or "DEVNULL" for odd files."""
    odd = draw(st.sampled_from(["", "", "", "", "", "", "", "", "FIFO", "DIR", "MISSING",
                                "DEVNULL", "EMPTY"]))  # fmt: skip
    if odd and odd != "EMPTY":
        return "w.toml", odd
    doc = draw(world_docs())
    fmt = draw(st.sampled_from(["toml", "json"]))
    text = "" if odd == "EMPTY" else to_toml(doc) if fmt == "toml" else _json(doc)
    raw = _torn(draw, text.encode("utf-8"))
    suffix = draw(st.sampled_from([f".{fmt}", f".{fmt}", f".{fmt}", ".txt", ".TOML"]))
    return f"w{suffix}", raw


path_numbers = st.one_of(
    st.sampled_from(EDGE_NUMBERS), st.floats(-20, 150), st.floats(allow_nan=True)
)


@st.composite
def path_files(draw: st.DrawFn) -> tuple[str, bytes | str]:
    odd = draw(st.sampled_from(["", "", "", "", "", "", "FIFO", "DIR", "MISSING", "EMPTY"]))
    if odd and odd != "EMPTY":
        return "p.csv", odd
    n = draw(st.integers(0, 12))
    points = [[draw(st.floats(0, 130)), draw(st.floats(0, 90))] for _ in range(n)]
    for _ in range(draw(st.integers(0, 2))):
        if points:
            points[draw(st.integers(0, len(points) - 1))][draw(st.integers(0, 1))] = draw(
                path_numbers
            )
    if odd == "EMPTY":
        return "p.csv", b""
    fmt = draw(st.sampled_from(["csv", "json", "json-bare", "json-dup", "json-deep", "json-odd"]))
    if fmt == "csv":
        rows = ["x,y", *(f"{x!r},{y!r}" for x, y in points)]
        extra = draw(st.sampled_from(["", "", "1,2,3", "a,b", "# note", HUGE, "1e400,1", ",,"]))
        if extra:
            rows.insert(draw(st.integers(0, len(rows))), extra)
        return "p.csv", "\n".join(rows).encode()
    if fmt == "json":
        return "p.json", _json({"path": points}).encode()
    if fmt == "json-bare":
        return "p.json", _json(points).encode()
    if fmt == "json-dup":
        return "p.json", f'{{"path": {_json(points)}, "path": [[0, 0]]}}'.encode()
    if fmt == "json-deep":
        return "p.json", ('{"path": ' + "[" * 50_000 + "]" * 50_000 + "}").encode()
    odd_value = draw(st.sampled_from([10**400, True, "1", None, {"x": 1}, [1, 2, 3], HUGE]))
    return "p.json", _json({"path": [*points, [odd_value, 1]]}).encode()


# -- running --------------------------------------------------------------------------------


def _place(folder: Path, name: str, content: bytes | str) -> str:
    """Put an input file (or an odd file) into ``folder``; returns its path."""
    target = folder / name
    if content == "FIFO":
        os.mkfifo(target)
    elif content == "DIR":
        target.mkdir()
    elif content == "DEVNULL":
        return "/dev/null"
    elif content == "MISSING":
        pass
    else:
        assert isinstance(content, bytes)
        target.write_bytes(content)
    return str(target)


def _snapshot(folder: Path) -> dict[str, int]:
    return {
        str(p.relative_to(folder)): (p.stat().st_size if p.is_file() else -1)
        for p in folder.rglob("*")
    }


def run(argv: list[str], allowed: tuple[int, ...] = (0, 1, 2)) -> tuple[int, str, str]:
    """``main(argv)`` in this process: exit code, stdout, stderr; fails on a traceback."""
    if LOG:  # FUZZ_LOG=file: every command and its inputs, flushed, to find a crash
        with open(LOG, "a") as log:
            log.write(json.dumps(argv) + "\n")
            for a in argv:
                if a.startswith(str(Path.cwd())) and Path(a).is_file():
                    log.write(Path(a).read_bytes()[:20000].decode("utf-8", "replace") + "\n")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), counted() as work:
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: --help 0, a usage error 2
            code = exc.code if isinstance(exc.code, int) else 2
    assert code in allowed, (argv[:8], code, err.getvalue()[-2000:])
    assert "Traceback" not in err.getvalue(), (argv[:8], err.getvalue()[-2000:])
    assert work.checks() <= COMMAND_CHECKS, (argv[:8], work.checks())
    budget = _budget(argv)
    for planner, result in work.plans:  # the optimum settles nodes; its graph is bounded
        if budget is not None and planner != "optimal":
            assert result.iterations <= budget, (argv[:8], result.iterations)
    return code, out.getvalue(), err.getvalue()


@dataclass
class Work:
    """What one command did: the checkers it built and the plans it made."""

    checkers: list[Any]
    plans: list[tuple[str, Any]]

    def checks(self) -> int:
        return sum(c.counts.points + c.counts.segments + c.counts.pairs + c.counts.exact
                   for c in self.checkers)  # fmt: skip


@contextlib.contextmanager
def counted():
    """Count the command's work: every CollisionChecker it builds, every planner result."""
    work = Work([], [])
    build = CollisionChecker.__init__
    lookup = PlannerSpec.load

    def init(self, *args, **kwargs) -> None:
        build(self, *args, **kwargs)
        work.checkers.append(self)

    def load(spec: PlannerSpec):
        planner = lookup(spec)

        @functools.wraps(planner)  # its signature: the spec checks options against it
        def planned(*args, **kwargs):
            result = planner(*args, **kwargs)
            work.plans.append((spec.name, result))
            return result

        return planned

    with (
        mock.patch.object(CollisionChecker, "__init__", init),
        mock.patch.object(PlannerSpec, "load", load),
    ):
        yield work


def _budget(argv: list[str]) -> int | None:
    """The plan's --max-iterations when it is a valid budget (an int >= 1)."""
    if "--max-iterations" not in argv:
        return None
    value = argv[argv.index("--max-iterations") + 1]
    return int(value) if value.isdigit() and int(value) >= 1 else None


class Sandbox:
    """A temporary folder as the working directory: inputs in ``in/``, outputs in ``out/``;
    on exit nothing else may exist and no input may have changed."""

    def __enter__(self) -> Sandbox:
        self._tmp = TemporaryDirectory(prefix="pgpp-fuzz-")
        self.root = Path(self._tmp.name)
        self.inputs = self.root / "in"
        self.inputs.mkdir()
        self._cwd = os.getcwd()
        os.chdir(self.root)
        return self

    def seal(self) -> None:
        self._inputs = _snapshot(self.inputs)

    def __exit__(self, *exc: object) -> None:
        try:
            if exc[0] is None:
                outside = [p.name for p in self.root.iterdir() if p.name not in ("in", "out")]
                assert not outside, f"written outside --out: {outside}"
                assert _snapshot(self.inputs) == self._inputs, "an input file changed"
        finally:
            os.chdir(self._cwd)
            self._tmp.cleanup()


PLANNERS = ["pgpp", "astar", "astar8", "de", "abc", "optimal"]


@settings(max_examples=600 * SCALE, **SETTINGS)
@given(world=world_files(), path=path_files(), data=st.data())
def test_fuzz_world_and_path_files(world, path, data) -> None:
    """world check, world show and validate on a hostile world and path; plan when it loads."""
    with Sandbox() as box:
        w = _place(box.inputs, *world)
        p = _place(box.inputs, *path)
        box.seal()
        flags = ["--allow-blocked-endpoints"] if data.draw(st.booleans()) else []
        code, out, _ = run(["world", "check", w, *flags])
        event(f"world check exit {code}")
        assert "\x1b" not in out and "\u202e" not in out
        run(["world", "show", w, *flags], allowed=(0, 2))
        clearance = data.draw(st.sampled_from([[], [], ["--clearance", "0.5"], ["--json"]]))
        run(["validate", w, p, *clearance])
        if code == 0 and w.endswith((".toml", ".json")):
            planner = data.draw(st.sampled_from(PLANNERS))
            argv = ["plan", w, "--planner", planner, "--seed", "1", "--max-iterations", "3"]
            if data.draw(st.integers(0, 9)) == 0:
                argv += ["--out", "out"]
            event(f"plan {planner} exit {run(argv)[0]}")


param_names = st.sampled_from([
    "cell_size", "reference_radius", "goal_tolerance", "light_weight", "last_weight",
    "branch_probability", "shadow_model", "path_output", "max_growth_rate", "best_auxin",
    "step", "margin", "arc_tolerance", "population", "mutation", "tol", "threat_weight",
    "max_offset", "colony", "limit", "corner_cutting", "record_every", "nonsense", "",
])  # fmt: skip
param_values = st.sampled_from([
    "0", "-1", "1", "2.5", "1e-9", "1e9", "1e308", "-1e308", "nan", "inf", "-inf", "5e-324",
    "x", "", "true", "1e400", "auto", "unit", "grid", "taut", HUGE[:1000],
])  # fmt: skip


@settings(max_examples=300 * SCALE, **SETTINGS)
@given(data=st.data())
def test_fuzz_plan_arguments(data) -> None:
    """plan with hostile flags on the paper's and small worlds, sometimes with --out."""
    with Sandbox() as box:
        name, content = "w.toml", to_toml(data.draw(st.sampled_from(BASES))).encode()
        w = _place(box.inputs, name, content)
        box.seal()
        argv = ["plan", w]
        planner = data.draw(st.sampled_from([*PLANNERS, "nope"]))
        argv += ["--planner", planner]
        seeds = ["0", "1", "7", str(2**70), "-1", "x", ""]
        argv += ["--seed", data.draw(st.sampled_from(seeds))]
        budgets = ["1", "2", "3", "5", "3", "0", "-1", "x"]
        argv += ["--max-iterations", data.draw(st.sampled_from(budgets))]
        for _ in range(data.draw(st.integers(0, 2))):
            argv += ["--param", f"{data.draw(param_names)}={data.draw(param_values)}"]
        if data.draw(st.integers(0, 7)) == 0:
            argv += ["--preset", data.draw(st.sampled_from(["paper", "extended", "default"]))]
        if data.draw(st.integers(0, 5)) == 0:
            argv += ["--out", data.draw(st.sampled_from(["out", "out/a/b", "", "in/w.toml/x"]))]
        if data.draw(st.booleans()):
            argv.append("--json")
        code, out, _ = run(argv)
        event(f"plan exit {code}")
        if code == 0 and "--json" in argv:
            assert json.loads(out)["status"] == "solved"


@settings(max_examples=300 * SCALE, **SETTINGS)
@given(path=path_files(), data=st.data())
def test_fuzz_validate_arguments(path, data) -> None:
    """validate with hostile path files and --clearance values on a valid world."""
    with Sandbox() as box:
        w = _place(box.inputs, "w.toml", to_toml(data.draw(st.sampled_from(BASES))).encode())
        p = _place(box.inputs, *path)
        box.seal()
        clearance = data.draw(
            st.sampled_from(["0", "0.5", "-1", "nan", "inf", "1e308", "5e-324", "x", ""])
        )
        code, out, _ = run(["validate", w, p, "--clearance", clearance, "--json"])
        event(f"validate exit {code}")
        if code in (0, 1):
            assert json.loads(out)["valid"] == (code == 0)


# -- polygons (issue 19): bad rings in world files, bad GeoJSON and WKT imported -------------

POLYGON_WORLD = tomllib.loads((ROOT / "worlds" / "more" / "polygons.toml").read_text())
U_RING = POLYGON_WORLD["obstacles"][0]["vertices"]
L_RING = POLYGON_WORLD["obstacles"][1]["vertices"]


@st.composite
def rings(draw: st.DrawFn) -> list[Any]:
    """A ring, often not a simple polygon's: random (crossing), few, collinear, repeated,
    tiny or out-of-range vertices, a shipped ring with two vertices swapped; either way round."""
    kind = draw(st.sampled_from(["random", "swap", "collinear", "repeat", "tiny", "number"]))
    if kind == "random":
        n = draw(st.integers(0, 12))
        return [[draw(st.floats(0, 100)), draw(st.floats(0, 60))] for _ in range(n)]
    if kind == "collinear":
        return [[k, 2 * k] for k in range(draw(st.integers(1, 6)))]
    ring = copy.deepcopy(draw(st.sampled_from([U_RING, L_RING])))
    i, j = (draw(st.integers(0, len(ring) - 1)) for _ in range(2))
    if kind == "swap":
        ring[i], ring[j] = ring[j], ring[i]
    elif kind == "repeat":  # repeats and a closing vertex: valid once normalised
        ring = [v for v in ring for _ in range(draw(st.integers(1, 2)))] + [ring[0]]
    elif kind == "tiny":
        ring = [[30 + x * 1e-13, 18 + y * 1e-13] for x, y in ring]
    else:
        ring[i][draw(st.integers(0, 1))] = draw(numbers)
    return ring[::-1] if draw(st.booleans()) else ring


@st.composite
def polygon_world_docs(draw: st.DrawFn) -> Any:
    doc = copy.deepcopy(POLYGON_WORLD)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from([*MUTATIONS, "ring", "ring", "ring", "key"]))
        tables = doc.get("obstacles")  # an edit may have made it anything
        table = draw(st.sampled_from(tables)) if isinstance(tables, list) and tables else None
        if op in MUTATIONS:
            _mutate(draw, doc, op)
        elif op == "ring" and isinstance(table, dict):
            table["vertices"] = draw(rings())
        elif op == "key" and isinstance(table, dict):
            key = draw(st.sampled_from(["center", "radius", "vertex", "size"]))
            table[key] = draw(values)
    return doc


@settings(max_examples=300 * SCALE, **SETTINGS)
@given(doc=polygon_world_docs(), data=st.data())
def test_fuzz_polygon_world_files(doc, data) -> None:
    """world check and world show on world files of hostile polygons: OK or a precise FAIL."""
    fmt = data.draw(st.sampled_from(["toml", "json"]))
    raw = _torn(data.draw, (to_toml(doc) if fmt == "toml" else _json(doc)).encode())
    with Sandbox() as box:
        w = _place(box.inputs, f"w.{fmt}", raw)
        box.seal()
        code, out, _ = run(["world", "check", w])
        event(f"polygon world check exit {code}")
        assert code in (0, 1)
        # Every failure is one the loader names: never the batch's internal-error line.
        assert out.startswith(("OK  " if code == 0 else "FAIL  ") + w), out[:2000]
        assert "internal error" not in out
        run(["world", "show", w], allowed=(0, 2))


def _closed(ring: list) -> list:
    return [*ring, ring[0]] if ring else ring


GIS_BASES: list[dict[str, Any]] = [
    {
        "type": "FeatureCollection",
        "features": [
            {"type": "Feature", "id": "u-trap", "properties": {},
             "geometry": {"type": "Polygon", "coordinates": [_closed(U_RING)]}},
            {"type": "Feature", "properties": {"name": "walls"},
             "geometry": {"type": "MultiPolygon", "coordinates": [[_closed(L_RING)]]}},
            {"type": "Feature", "properties": {"name": "area"},
             "geometry": {"type": "Polygon",
                          "coordinates": [[[0, 0], [100, 0], [100, 60], [0, 60], [0, 0]]]}},
            {"type": "Feature", "geometry": {"type": "GeometryCollection", "geometries": [
                {"type": "Polygon", "coordinates": [[[90, 2], [95, 2], [92, 6], [90, 2]]]}]}},
        ],
    },
    {"type": "Feature", "id": 7, "geometry": {"type": "Polygon", "coordinates": [_closed(U_RING)]}},
    {"type": "Polygon", "coordinates": [_closed(L_RING)]},
]  # fmt: skip
GEOJSON_TYPES = ["Point", "LineString", "MultiLineString", "Polygon", "MultiPolygon",
                 "GeometryCollection", "Feature", "FeatureCollection", "polygon", ""]  # fmt: skip


def _wkt_number(draw: st.DrawFn) -> str:
    v = draw(st.one_of(st.floats(-10, 110), numbers))
    return repr(float(v)) if isinstance(v, float) else str(v)


@st.composite
def wkt_texts(draw: st.DrawFn) -> str:
    """POLYGON, MULTIPOLYGON, GEOMETRYCOLLECTION (with points and lines) of hostile rings."""

    def ring() -> str:
        r = draw(rings())
        if draw(st.integers(0, 9)) == 0 and r:
            r[0] = [_wkt_number(draw), _wkt_number(draw)]
        points = _closed(r) if draw(st.integers(0, 5)) else r
        return "(" + ", ".join(" ".join(str(c) for c in p) for p in points) + ")"

    def polygon() -> str:
        return "(" + ", ".join(ring() for _ in range(draw(st.integers(1, 2)))) + ")"

    def geometry(depth: int) -> str:
        kind = draw(st.sampled_from(["POLYGON", "POLYGON", "MULTIPOLYGON", "GEOMETRYCOLLECTION",
                                     "POINT", "LINESTRING", "EMPTY"]))  # fmt: skip
        if kind == "POLYGON":
            return "POLYGON " + polygon()
        if kind == "MULTIPOLYGON":
            return (
                "MULTIPOLYGON ("
                + ", ".join(polygon() for _ in range(draw(st.integers(1, 3))))
                + ")"
            )
        if kind == "GEOMETRYCOLLECTION" and depth < 3:
            members = [geometry(depth + 1) for _ in range(draw(st.integers(0, 3)))]
            return "GEOMETRYCOLLECTION (" + ", ".join(members) + ")" if members else kind + " EMPTY"
        if kind == "POINT":
            return "POINT (1 2)"
        if kind == "LINESTRING":
            return "LINESTRING (0 0, 5 5)"
        return "POLYGON EMPTY"

    return geometry(0)


@st.composite
def gis_files(draw: st.DrawFn) -> tuple[str, bytes | str]:
    """``(file name, content)`` of a GeoJSON or WKT file, hostile; or an odd file."""
    odd = draw(st.sampled_from(["", "", "", "", "", "", "", "", "FIFO", "DIR", "MISSING"]))
    fmt = draw(st.sampled_from(["geojson", "json", "wkt"]))
    if odd:
        return f"g.{fmt}", odd
    if fmt == "wkt":
        text = draw(wkt_texts())
    else:
        doc = copy.deepcopy(draw(st.sampled_from(GIS_BASES)))
        for _ in range(draw(st.integers(0, 3))):
            op = draw(st.sampled_from([*MUTATIONS, "ring", "ring", "type", "hole"]))
            slots = _slots(doc)
            polygons = [c[k] for c, k in slots if isinstance(c[k], dict)
                        and c[k].get("type") == "Polygon"]  # fmt: skip
            if op in MUTATIONS:
                _mutate(draw, doc, op)
            elif op == "ring" and polygons:
                ring = draw(rings())
                draw(st.sampled_from(polygons))["coordinates"] = [
                    _closed(ring) if draw(st.integers(0, 5)) else ring
                ]
            elif op == "hole" and polygons:
                target = draw(st.sampled_from(polygons))
                if isinstance(target.get("coordinates"), list):
                    target["coordinates"].append([[40, 25], [44, 25], [44, 30], [40, 25]])
            elif op == "type":
                typed = [c[k] for c, k in slots if isinstance(c[k], dict) and "type" in c[k]]
                if typed:
                    draw(st.sampled_from(typed))["type"] = draw(st.sampled_from(GEOJSON_TYPES))
        text = _json(doc)
    suffix = draw(st.sampled_from([fmt, fmt, fmt, fmt.upper(), "wkt" if fmt != "wkt" else "json"]))
    return f"g.{suffix}", _torn(draw, text.encode())


GIS_OPTIONS = {
    "--start": ["8,30", "48,30", "40,30", "0,0", "1e400,0", "nan,1", "x", "", "1,2,3", "-5,-5"],
    "--goal": ["92,30", "66,20", "200,200", "0,60"],
    "--bounds": ["0,0,100,60", "0,0,10,10", "5,0,1,1", "0,0,1e9,1e-9", "nan,0,1,1",
                 "0,0,1e200,1e200", "1,2,3", "-1e6,-1e6,1e6,1e6"],
    "--bounds-feature": ["area", "u-trap", "walls", "7", "nope", ""],
    "--name": WEIRD_TEXT,
    "--scen": ["x.scen"],
    "--problem": ["1"],
}  # fmt: skip


@settings(max_examples=300 * SCALE, **SETTINGS)
@given(gis=gis_files(), data=st.data())
def test_fuzz_gis_import(gis, data) -> None:
    """world import of hostile GeoJSON and WKT: a world of polygons, or a precise error."""
    with Sandbox() as box:
        source = _place(box.inputs, *gis)
        box.seal()
        out = data.draw(st.sampled_from(["out/w.toml", "out/w.json", "out/a/w.toml", "out/w"]))
        argv = ["world", "import", source, "--out", out]
        for flag in data.draw(st.lists(st.sampled_from(sorted(GIS_OPTIONS)), max_size=4)):
            argv += [flag, data.draw(st.sampled_from(GIS_OPTIONS[flag]))]
        code, said, err = run(argv, allowed=(0, 2))
        event(f"world import exit {code}")
        if code == 0:
            world = load_world(out)
            assert {o.kind for o in world.obstacles} <= {"polygon"}
            assert f": {len(world.obstacles)} polygon" in said
        else:
            assert err.startswith(("pgpp: error: ", "usage: ")), err[:2000]
            # A problem of the file names it; one of an option names the option.
            assert source in err or "--" in err, err[:2000]
            assert not Path(out).exists()
