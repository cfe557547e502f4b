"""Loading numba kernels without importing numba: the machinery each module of kernels uses.

A module of kernels (:mod:`pgpp_geo.pgpp.kernel`, :mod:`pgpp_geo.geometry.bucket_kernel`) makes one
:class:`Kernels` registry for itself and marks its kernels with :meth:`Kernels.kernel`.
Importing it loads no numba: starting numba and reading its cache takes 0.5-1 s, several
times a short plan's whole start. Its kernels are compiled (or read from numba's cache,
``cache=True``, beside the module) when one first runs under numba, all of that module's
at once (:meth:`Kernels.jit`).

A kernel marked ``prebuilt`` also runs from an extension module built ahead of time
(``numba.pycc``) for the types of its arguments, in numba's cache folder of its source
module: a process that finds it loads it in about a millisecond and never imports numba.
:func:`building_ahead` builds a missing one (``pgpp_geo.pgpp.planner.load_kernels``, which
the ``pgpp`` command calls first); anything it does not cover (other argument types, no C
compiler, ``NUMBA_DISABLE_JIT``) runs under numba as before. A caller that must never start
numba for its kernels (:mod:`pgpp_geo.geometry.bucket_kernel`'s checks, which have a plain-Python
twin) asks :meth:`Kernels.load` for the module of several kernels at once and runs its own
fallback when there is none. The module is machine code of the same source by the same
numba, for the processor's x86-64 level; its name holds a digest of what it depends on
(its source module's file, the argument types, the Python, numpy and numba installed, the
processor level), so an edit of the source builds a new one.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import sys
from pathlib import Path
from types import FunctionType, ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

__all__ = ["Kernels", "building_ahead", "failed", "jit_disabled", "type_key"]


class Kernels:
    """The kernels of one source module (its registry).

    Parameters
    ----------
    module : str
        The source module's name (``__name__``); its kernels call each other by their
        global names there, which :meth:`jit` binds to numba's dispatchers.
    prefix : str
        The first word of its prebuilt modules' file names (``<prefix>_<label>_<digest>``).
    depends : tuple of str
        Modules whose functions its kernels compile in (:mod:`pgpp_geo.geometry.exact`'s
        segment tests): their files enter the prebuilt modules' digest too. numba's own
        cache does not see them (it keys a kernel on its own file), so an edit of one of
        them alone reaches the numba fallback only once the cache is cleared.
    """

    def __init__(self, module: str, prefix: str, depends: tuple[str, ...] = ()) -> None:
        self.module = module
        self.depends = depends
        self.prefix = prefix
        # Kernel name -> its Python function and numba.njit options, for jit().
        self.sources: dict[str, tuple[Callable[..., Any], dict[str, Any]]] = {}
        # Functions of no argument returning globals to bind in the module when numba starts
        # (numba's intrinsics, which cannot be made before numba is imported).
        self.on_jit: list[Callable[[], dict[str, Any]]] = []
        self._jitted: dict[str, Any] | None = None
        # Modules found by prebuilt(), by label; None: not found (looked for again inside
        # building_ahead).
        self._prebuilt: dict[str, ModuleType | None] = {}

    def kernel(
        self, *, prebuilt: bool = False, **options: Any
    ) -> Callable[[Callable[..., Any]], Any]:
        """``numba.njit(cache=True, **options)``, applied when a kernel first runs (:meth:`jit`).

        ``prebuilt``: the kernel also runs from a module built ahead of time
        (:class:`Prebuilt`).
        """

        def register(func: Callable[..., Any]) -> Any:
            self.sources[func.__name__] = (func, options)
            return Prebuilt(self, func) if prebuilt else Pending(self, func)

        return register

    def jit(self) -> dict[str, Any]:
        """Every kernel as numba's dispatcher, by name.

        Each is bound in the source module too (but for the prebuilt ones, whose name keeps
        their :class:`Prebuilt`), where a kernel's calls find the others.
        """
        if self._jitted is None:
            from numba import njit

            namespace = vars(sys.modules[self.module])
            for make in self.on_jit:
                namespace.update(make())
            jitted = {}
            for name, (func, options) in self.sources.items():
                if func.__module__ != self.module:
                    # Another module's function (geometry.exact's kernels): numba reads the
                    # globals of a function's own module, where the kernels it calls are
                    # plain Python; with this module's, they are the dispatchers bound here.
                    func = FunctionType(
                        func.__code__, namespace, func.__name__, func.__defaults__,
                        func.__closure__,
                    )  # fmt: skip
                jitted[name] = njit(cache=True, **options)(func)
                if isinstance(namespace.get(name), Pending):
                    namespace[name] = jitted[name]
            self._jitted = jitted
        return self._jitted

    def folder(self) -> Path:
        """Where numba caches the source module's kernels (and the prebuilt modules go)."""
        here = Path(sys.modules[self.module].__file__ or ".").parent
        cache = os.environ.get("NUMBA_CACHE_DIR")
        return Path(cache, *here.parts[1:]) if cache else here / "__pycache__"

    def load(self, label: str, exports: dict[str, tuple], key: Any) -> ModuleType | None:
        """The module built ahead of time of the kernels ``exports``, or None.

        ``exports``: name -> arguments of the types to build for; ``key``: their
        :func:`type_key`. None when there is no such module (it is built first inside
        :func:`building_ahead`, unless a build of it failed before) or the key does not cover
        the arguments.
        """
        if key is None or jit_disabled():
            return None
        stem = f"{self.prefix}_{label}_{self.digest(key)}"
        path = self.folder() / (stem + SUFFIX)
        if not path.exists() and _building and not failed(path).exists():
            self.build(label, exports, path)
        if not path.exists():
            return None
        spec = importlib.util.spec_from_file_location(stem, path)
        if spec is None or spec.loader is None:
            return None
        try:
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
        except ImportError:
            return None  # not a module of this Python (a torn copy): the fallback then
        return module

    def prebuilt(self, label: str, exports: dict[str, tuple]) -> ModuleType | None:
        """The prebuilt module of the kernels ``exports``, loaded once; None without one.

        ``exports``: name -> arguments of the types to build for. For a caller with its
        own fallback that never starts numba (the bucket checks, the raster): the module is
        built first inside :func:`building_ahead` if it can be, and looked for again there
        when it was not found before.
        """
        if label in self._prebuilt and (self._prebuilt[label] is not None or not _building):
            return self._prebuilt[label]
        key = tuple((name, type_key(args)) for name, args in exports.items())
        module = self.load(label, exports, key if None not in dict(key).values() else None)
        self._prebuilt[label] = module
        return module

    def digest(self, key: Any) -> str:
        """A digest (20 hex digits) of what a prebuilt module depends on.

        The source module's file, the argument types (``key``), the Python and numpy
        versions, the numba installed (its file's size and time: importlib.metadata's version
        takes 20 ms to import) and the processor level it targets.
        """
        spec = importlib.util.find_spec("numba")
        numba = os.stat(spec.origin) if spec is not None and spec.origin else None
        installed = f"{numba.st_size} {numba.st_mtime_ns}" if numba else ""
        h = hashlib.sha256()
        for name in (self.module, *self.depends):
            h.update(Path(sys.modules[name].__file__ or "").read_bytes())
        for part in (str(key), sys.version, np.__version__, installed, target_cpu()):
            h.update(part.encode() + b"\0")
        return h.hexdigest()[:20]

    def build(self, label: str, exports: dict[str, tuple], path: Path) -> None:
        """Build the module of ``path``: the kernels ``exports`` (name -> arguments).

        They are compiled by numba for the types of their arguments, in place of this label's
        older modules for this Python. A failure is written to :func:`failed`, which stops
        later attempts.
        """
        import signal
        import tempfile
        import warnings

        jitted = self.jit()
        # Blocked here, and so in the compiler's processes: a Ctrl-C at the terminal reaches
        # them too and would fail the build for good. It comes when the build is over.
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=path.parent, prefix=f".{path.name}-") as tmp:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # numba.pycc's deprecation, distutils'
                    import numba
                    from numba.pycc import CC

                    cc = CC(path.name.removesuffix(SUFFIX), source_module=self.module)
                    cc.output_dir, cc.output_file, cc.target_cpu = tmp, path.name, target_cpu()
                    for name, args in exports.items():
                        kernel = jitted[name]
                        types = tuple(numba.typeof(a) for a in args)
                        kernel.compile(types)
                        returns = kernel.overloads[types].signature.return_type
                        # The export only calls the kernel: pycc compiles an export with its
                        # own defaults (error_model="python"), the kernel keeps its options.
                        cc.export(name, returns(*types))(calling(kernel, kernel.py_func))
                    cc.compile()
                os.replace(Path(tmp) / path.name, path)
        except Exception as exc:  # no compiler, no Python headers, a full disk: fallback then
            with contextlib.suppress(OSError):
                failed(path).write_text(f"{type(exc).__name__}: {exc}\n")
            return
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for old in path.parent.glob(f"{self.prefix}_{label}_*{SUFFIX}*"):  # modules, failures
            if old != path:
                old.unlink(missing_ok=True)  # an earlier version's: never loaded again


class Pending:
    """A kernel before numba has started: its first call starts it (:meth:`Kernels.jit`)."""

    def __init__(self, kernels: Kernels, func: Callable[..., Any]) -> None:
        functools.update_wrapper(self, func)
        self.kernels = kernels
        self.name = func.__name__

    def __call__(self, *args: Any) -> Any:
        return self.kernels.jit()[self.name](*args)


class Prebuilt:
    """A kernel that runs from a module built ahead of time, else under numba.

    The module is the one for the types of its arguments, when there is one (found, or built
    inside :func:`building_ahead`).
    """

    def __init__(self, kernels: Kernels, func: Callable[..., Any]) -> None:
        functools.update_wrapper(self, func)
        self.kernels = kernels
        self.name = func.__name__
        self._modules: dict[Any, Callable[..., Any] | None] = {}

    def __call__(self, *args: Any) -> Any:
        key = type_key(args)
        if self._modules.get(key) is None and (key not in self._modules or _building):
            module = self.kernels.load(self.name, {self.name: args}, key)
            self._modules[key] = getattr(module, self.name, None)
        func = self._modules[key]
        return (func or self.kernels.jit()[self.name])(*args)


_building = False


@contextlib.contextmanager
def building_ahead() -> Iterator[None]:
    """A block inside which the prebuilt modules that are missing are built.

    Inside, a prebuilt kernel (or :meth:`Kernels.load`) whose argument types have no
    prebuilt module builds it (5-20 s, once a machine and version of its source file),
    unless a build of it failed before (``<name>.failed`` beside it says why); outside,
    such a call runs under numba (or the caller's fallback).
    """
    global _building
    before, _building = _building, True
    try:
        yield
    finally:
        _building = before


def jit_disabled() -> bool:
    """``NUMBA_DISABLE_JIT`` is set: the kernels run as Python, no module is loaded."""
    return os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")


def type_key(value: Any) -> Any:
    """A key equal for two values only when numba types them alike; None if it does not cover it.

    The key is a string, or a tuple of keys for a tuple. It also tells an unaligned array
    apart, which numba does not.
    """
    kind = type(value)
    if kind is tuple:
        keys = tuple(map(type_key, value))
        return None if None in keys else keys
    if kind is np.ndarray:
        # Looked up, not formatted: a plan's call has ~50 arrays, and formatting each key
        # cost 0.2 ms a call.
        spec = (value.dtype, value.ndim, value.flags.num & _KEY_FLAGS)
        key = _ARRAY_KEYS.get(spec)
        if key is None:
            key = _ARRAY_KEYS[spec] = _array_key(value)
        return key or None
    if kind is bool or kind is np.bool_:
        return "b"
    if kind is int:
        return "i8" if -(2**63) <= value < 2**63 else None
    if kind is float:
        return "f8"
    if kind is np.random.Generator:
        return "G"
    return None


# numpy's flag bits (ndarray.flags.num) that numba's type of an array, or the key, depends on.
_C_CONTIGUOUS, _F_CONTIGUOUS, _ALIGNED, _WRITEABLE = 0x1, 0x2, 0x100, 0x400
_KEY_FLAGS = _C_CONTIGUOUS | _F_CONTIGUOUS | _ALIGNED | _WRITEABLE
# (dtype, ndim, flags) -> the key of such an array ("" where the key does not cover it).
_ARRAY_KEYS: dict[tuple[np.dtype, int, int], str] = {}


def _array_key(value: np.ndarray) -> str:
    if value.dtype.kind not in "biuf" or not value.dtype.isnative:
        return ""
    f = value.flags
    layout = "C" if f.c_contiguous else "F" if f.f_contiguous else "A"
    return f"{value.dtype.str}{value.ndim}{layout}{'w' * f.writeable}{'a' * f.aligned}"


# The file name ending of this Python's extension modules.
SUFFIX = importlib.machinery.EXTENSION_SUFFIXES[0]


def failed(path: Path) -> Path:
    """Where a failed build of the module ``path`` says why."""
    return path.with_name(path.name + ".failed")


# x86-64 levels (the psABI's) and the /proc/cpuinfo flags each adds to the one below.
_X86_LEVELS = (
    ("x86-64-v2", {"cx16", "lahf_lm", "popcnt", "pni", "sse4_1", "sse4_2", "ssse3"}),
    ("x86-64-v3", {"abm", "avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "movbe", "xsave"}),
)


@functools.cache
def target_cpu() -> str:
    """The processor model the prebuilt code is for.

    The highest x86-64 level this one has (its code runs on any processor of that level,
    about as fast as numba's own code for this exact model; the generic model was 10 %
    slower), '' (LLVM's generic) elsewhere.
    """
    if os.uname().machine != "x86_64":
        return ""
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line for line in f if line.startswith("flags")), "").split()
    except OSError:
        return ""
    level, need = "", set()
    for name, more in _X86_LEVELS:
        need |= more
        if not need <= set(flags):
            break
        level = name
    return level


def calling(kernel: Any, func: Callable[..., Any]) -> Callable[..., Any]:
    """A function of ``func``'s parameters that returns ``kernel`` called with them.

    pycc exports a function of as many parameters as its signature has types.
    """
    import inspect

    names = ", ".join(inspect.signature(func).parameters)
    namespace = {"kernel": kernel}
    exec(f"def call({names}):\n    return kernel({names})", namespace)
    return namespace["call"]
