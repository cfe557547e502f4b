"""The ``pgpp`` command's start (issue 17): what each command line loads, read from
``sys.modules`` in a fresh process (how long a start takes is benchmarks/bench_startup.py's,
as ratios), and the prebuilt PGPP kernel, held to numba's."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pgpp_geo.io.worldfile import load_world
from pgpp_geo.pgpp import PGPPParams, kernel, plan_pgpp
from pgpp_geo.pgpp.planner import load_kernels

ROOT = Path(__file__).resolve().parents[1]
WORLD = str(ROOT / "worlds" / "paper" / "circles-1.toml")
PAPER = ("circles-1", "circles-2", "rectangles-1", "rectangles-2", "combination")

# Libraries only some runs need, with their own parts (numba's llvmlite, dask's distributed).
HEAVY = {"numba", "llvmlite", "ompl", "matplotlib", "scipy", "dask", "distributed", "rerun"}
HEAVY |= {"tqdm"}
# What any command that reads a world loads (the benchmark's baseline).
LIBRARIES = {"numpy", "shapely", "fcl"}

# Runs pgpp's main on each command line of argv[1] (JSON), in order, and prints (JSON) the
# modules each loaded that were not loaded before it.
_LOADS = """
import contextlib, io, json, sys
from pgpp_geo.cli import main
loaded = []
for argv in json.loads(sys.argv[1]):
    before = set(sys.modules)
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        try:
            main(argv)
        except SystemExit:  # argparse's, after --help and --version
            pass
    loaded.append(sorted(set(sys.modules) - before))
print(json.dumps(loaded))
"""


def _loads(*argvs: list[str]) -> list[set[str]]:
    """The modules each command line loaded, run one after another in one fresh process."""
    out = subprocess.run(
        [sys.executable, "-c", _LOADS, json.dumps(argvs)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return [set(modules) for modules in json.loads(out)]


def _packages(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


def test_version_and_help_load_no_library_and_no_command() -> None:
    argvs = (["--version"], ["--help"], ["plam"])
    for argv, modules in zip(argvs, _loads(*argvs), strict=True):
        assert not _packages(modules) & (LIBRARIES | HEAVY), (argv, sorted(modules))
        assert not [m for m in modules if m.startswith("pgpp_geo.cli.")], (argv, sorted(modules))


@pytest.mark.slow  # a process per command
@pytest.mark.parametrize(
    "argvs",
    [
        (["plan", "--help"], ["validate", "--help"], ["report", "--help"]),
        (["world", "--help"], ["world", "check", "--help"], ["world", "random", "--help"]),
        (["bench", "--help"], ["sweep", "--help"]),
    ],
    ids=["plan-validate-report", "world", "bench-sweep"],
)
def test_a_commands_help_loads_none_of_the_heavy_libraries(argvs: tuple[list[str]]) -> None:
    for argv, modules in zip(argvs, _loads(*argvs), strict=True):
        assert not _packages(modules) & HEAVY, (argv, sorted(_packages(modules)))


def test_a_plan_runs_the_prebuilt_kernel_without_numba() -> None:
    """Two runs at most: the first builds the kernel's module if this machine has none."""
    for _ in range(2):
        (modules,) = _loads(["plan", WORLD])
        if "numba" not in modules:
            break
    else:
        failed = _failed_builds()
        if failed:
            pytest.skip(f"the prebuilt kernel could not be built here: {failed}")
    # scipy: raster.connects (cell_size="auto") labels the free cells with scipy.ndimage.
    assert not _packages(modules) & (HEAVY - {"scipy"}), sorted(_packages(modules))


def test_an_ompl_plan_runs_the_prebuilt_checks_without_numba() -> None:
    """The compiled bucket checks (pgpp_geo.geometry.bucket_kernel) from their prebuilt module."""
    pytest.importorskip("ompl")
    for _ in range(2):
        (modules,) = _loads(["plan", WORLD, "--planner", "ompl-rrtconnect"])
        if "numba" not in modules:
            break
    else:
        pytest.fail(f"numba was loaded: {_failed_builds('bucket_checks_*.failed')}")
    assert "pgpp_geo.geometry.bucket_kernel" in modules
    assert not _packages(modules) & (HEAVY - {"ompl"}), sorted(_packages(modules))


def _failed_builds(pattern: str = "pgpp_grow_*.failed") -> str:
    """What failed builds of a prebuilt module wrote (kernel._failed), if any."""
    folders = [Path(kernel.__file__).parents[1] / "__pycache__"]
    folders.append(Path(kernel.__file__).with_name("__pycache__"))
    if os.environ.get("NUMBA_CACHE_DIR"):
        folders.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    found = [p for folder in folders if folder.exists() for p in folder.rglob(pattern)]
    return "; ".join(p.read_text().strip() for p in found)


def test_the_prebuilt_kernel_plans_as_numba_does(monkeypatch: pytest.MonkeyPatch) -> None:
    load_kernels()  # builds the module if there is none (once a machine)
    prebuilt = kernel.grow
    if not any(prebuilt._modules.values()):
        pytest.skip(f"the prebuilt kernel could not be built here: {_failed_builds()}")
    jitted = kernel._jit()["grow"]
    for name, preset in itertools.product(PAPER, ("default", "extended")):
        world = load_world(ROOT / "worlds" / "paper" / f"{name}.toml")
        plans = []
        for grow in (prebuilt, jitted):
            monkeypatch.setattr(kernel, "grow", grow)
            plans.append(plan_pgpp(world, seed=3, params=PGPPParams.preset(preset)))
        a, b = plans
        assert np.array_equal(a.path, b.path), (name, preset)
        counts = ("status", "iterations", "cell_divisions", "buds", "branches")
        assert [getattr(a, c) for c in counts] == [getattr(b, c) for c in counts], (name, preset)


def test_the_prebuilt_kernels_key_tells_apart_what_numba_types_apart() -> None:
    """Equal keys for equal numba types only (a module runs only arguments of its types);
    the key also tells unaligned arrays apart, which numba types as aligned."""
    numba = pytest.importorskip("numba")
    a = np.zeros((3, 4))
    frozen = a.copy()
    frozen.flags.writeable = False
    unaligned = np.frombuffer(bytearray(8 * 4 + 1), dtype=np.float64, offset=1, count=4)
    values = [
        a, a.T, a[:, ::2], frozen, unaligned, a[0], a.astype(np.int64), a.astype(np.int8),
        a.astype(bool), np.zeros(3, dtype=np.int32), 1, 2**40, True, np.True_, 1.5,
        np.random.default_rng(0), (a, 1), (a, 1.5), (a.T, 1), ((a, True), 1),
    ]  # fmt: skip
    keys = [kernel._type_key(v) for v in values]
    assert None not in keys
    for (x, kx), (y, ky) in itertools.combinations(zip(values, keys, strict=True), 2):
        aligned = x is not unaligned and y is not unaligned
        assert (kx == ky) == (numba.typeof(x) == numba.typeof(y) and aligned), (kx, ky)
    assert kernel._type_key((a.copy(), 7)) == kernel._type_key((a, 1))
    # What the key does not cover runs under numba.
    assert kernel._type_key(np.int64(3)) is None
    assert kernel._type_key(np.zeros(2, dtype=">f8")) is None
    assert kernel._type_key((a, "text")) is None
