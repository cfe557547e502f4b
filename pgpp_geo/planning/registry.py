"""The one registry of planners: each described once, by a :class:`PlannerSpec`.

Every planner is a :class:`Planner`: ``plan(world, *, seed=None, max_iterations=None,
recorder=None, **options) -> PlanResult``, imported only when asked for. Its spec says what
the command, the runner, sweeps, replay and provenance need to know of it: its parameter
type and presets, whether a seed changes its result, what it needs installed, what to load
before a run, what to print after one. Nothing outside a planner's own package compares a
planner's name; they read its spec.

The built-in planners are :data:`SPECS`; an installed package adds its own through the
entry-point group :data:`ENTRY_POINT_GROUP` (``pgpp_geo.planners``), e.g. in its
``pyproject.toml``::

    [project.entry-points."pgpp_geo.planners"]
    straight = "my_package.straight:plan_straight"

after which ``get_planner("straight")``, ``pgpp plan --planner straight`` and ``pgpp bench
--planners straight`` run it. The entry point names a plan function (its spec is then the
default one: keyword options, stochastic) or a :class:`PlannerSpec`. A built-in name cannot
be replaced.

Examples
--------
>>> spec = planner_spec("astar8")
>>> spec.deterministic, spec.params
(True, None)
>>> planner_spec("pgpp").presets
('paper', 'default', 'extended')
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from pgpp_geo.errors import ParameterError

if TYPE_CHECKING:
    from pgpp_geo.geometry.world import World
    from pgpp_geo.planning.recorder import Recorder
    from pgpp_geo.planning.result import PlanResult

__all__ = [
    "COMMON_KEYWORDS",
    "DEFAULT_PLANNER",
    "ENTRY_POINT_GROUP",
    "PLANNERS",
    "SPECS",
    "Planner",
    "PlannerSpec",
    "check_options",
    "get_planner",
    "is_deterministic",
    "planner_names",
    "planner_spec",
    "style",
    "typed_value",
]

# Where installed packages register planners (importlib.metadata entry points).
ENTRY_POINT_GROUP = "pgpp_geo.planners"

# The planner a user gets without --planner, and the reference of reports' ratios.
DEFAULT_PLANNER = "pgpp"

# Keywords every planner takes; the rest of its signature are its own options.
COMMON_KEYWORDS = frozenset({"seed", "max_iterations", "recorder"})


class Planner(Protocol):
    """What every planner is: a function of a world, keyword options, returning a result.

    A planner validates its options (a bad one is a ParameterError), returns a failed plan
    as a status, never raises for it, and reports ``SOLVED`` only for a path that passed
    the exact check (:func:`pgpp_geo.planning.lifecycle.run_plan` gives it that frame).
    """

    def __call__(
        self,
        world: World,
        *,
        seed: int | None = None,
        max_iterations: int | None = None,
        recorder: Recorder | None = None,
        **options: Any,
    ) -> PlanResult:
        """The plan of a path through ``world``, with the planner's own keyword ``options``."""
        ...


def _load(target: str) -> Any:
    """The object ``"module:name"`` names, its module imported now."""
    module, _, name = target.partition(":")
    value = importlib.import_module(module)
    for part in name.split("."):
        value = getattr(value, part)
    return value


def typed_value(value: str) -> object:
    """An option value from text: int, float, true/false, or the string itself."""
    for cast in (int, float):
        try:
            return cast(value)
        except ValueError:
            pass
    if value.lower() in ("true", "false"):
        return value.lower() == "true"
    return value


def _json_value(value: Any) -> Any:
    """A settings value as JSON can hold it (numpy scalars to Python, tuples to lists)."""
    np = sys.modules.get("numpy")  # a numpy scalar exists only once numpy is imported
    if np is not None and isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | list):
        return [_json_value(v) for v in value]
    return value


@dataclass(frozen=True)
class PlannerSpec:
    """Everything the package knows of one planner, in one place.

    Targets are ``"module:name"`` strings, imported only when used, so that reading a spec
    (``pgpp --help``, the registry's names) imports nothing heavy.

    Attributes
    ----------
    name : str
        The registry name (``--planner NAME``).
    plan : str
        ``"module:function"``: the :class:`Planner`.
    params : str or None
        ``"module:Class"``: the planner's parameter set, a frozen dataclass holding every
        setting, taken by the plan function as ``params=`` (and field overrides as
        keywords), with classmethods ``preset(name)`` and ``from_strings(pairs, base)`` and
        a ``preset_name`` field (:class:`~pgpp_geo.pgpp.params.PGPPParams` is one). None:
        the planner's settings are the keyword options of its signature.
    presets : tuple of str
        The parameter set's preset names, in the order shown (only with ``params``).
    default_preset : str
        The preset without ``--preset``.
    deterministic : bool
        The result does not depend on the seed: a sweep or bench plans it once per world.
    requires : str or None
        ``"module:function"`` returning "" when the planner can run here, else why not
        (a missing package and how to install it).
    preload : str or None
        ``"module:function"`` that loads the planner's compiled code; the command calls it
        with Ctrl-C held before a run.
    summary : str or None
        ``"module:function"``: a result -> extra lines for ``pgpp plan``'s report.
    bench : bool
        In ``pgpp bench``'s default planners.
    peer : bool
        Added by ``pgpp bench --peers``.
    colour, line : str
        matplotlib colour and line style of its paths in pictures.
    """

    name: str
    plan: str
    params: str | None = None
    presets: tuple[str, ...] = ()
    default_preset: str = ""
    deterministic: bool = False
    requires: str | None = None
    preload: str | None = None
    summary: str | None = None
    bench: bool = False
    peer: bool = False
    colour: str = "tab:orange"
    line: str = "-"

    def load(self) -> Planner:
        """The plan function (its module imported now)."""
        return _load(self.plan)

    def params_type(self) -> Any:
        """The parameter set's class, or None for a planner of keyword options."""
        return None if self.params is None else _load(self.params)

    def unavailable(self) -> str:
        """Why the planner cannot run here ("" when it can)."""
        return "" if self.requires is None else str(_load(self.requires)())

    def load_compiled(self) -> None:
        """Load the planner's compiled code now (:attr:`preload`), if it has any."""
        if self.preload is not None:
            _load(self.preload)()

    def summary_lines(self, result: PlanResult) -> list[str]:
        """Extra lines about ``result`` for ``pgpp plan``'s report (:attr:`summary`)."""
        return [] if self.summary is None else list(_load(self.summary)(result))

    def check_options(self, options: Mapping[str, object]) -> None:
        """Raise a ParameterError naming the options the planner does not take."""
        known = self.option_names()
        if known is None:
            return
        unknown = sorted(set(options) - set(known))
        if unknown:
            raise ParameterError(
                f"{self.name}: unknown option(s) {unknown}; known: {', '.join(known)}"
            )

    def option_names(self) -> list[str] | None:
        """The keyword options of the plan function's signature, sorted (not the common ones).

        None when it takes ``**overrides`` (it checks its own names).
        """
        parameters = inspect.signature(self.load()).parameters
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
            return None
        return sorted(
            n for n, p in parameters.items()
            if p.kind is inspect.Parameter.KEYWORD_ONLY and n not in COMMON_KEYWORDS
        )  # fmt: skip

    def options_from_strings(
        self, raw: Mapping[str, str], preset: str | None = None
    ) -> dict[str, object]:
        """The plan function's keyword options from ``NAME=VALUE`` text.

        The text of ``--param`` or ``--option``, on top of ``preset`` (a parameter set's; the
        default when None).

        Raises
        ------
        ParameterError
            For an unknown option or value, or a preset given to a planner without presets.
        """
        params = self.params_type()
        if params is not None:
            base = params.preset(preset or self.default_preset)
            return {"params": params.from_strings(dict(raw), base)}
        if preset is not None:
            having = ", ".join(n for n, s in SPECS.items() if s.presets)
            raise ParameterError(
                f"--preset: only for planners with presets ({having}), got --planner {self.name}"
            )
        options = {name: typed_value(value) for name, value in raw.items()}
        self.check_options(options)
        return options

    def settings(
        self, options: Mapping[str, Any] | None = None, max_iterations: int | None = None
    ) -> dict[str, Any]:
        """Every value the planner plans with, given ``options`` (its keyword options).

        Parameters
        ----------
        options : mapping, optional
            With a parameter set: ``params`` (an instance) and/or field overrides; else the
            plan function's keyword options.
        max_iterations : int, optional
            The plan's budget; a parameter set that holds it (PGPP's) gets it folded in.

        Returns
        -------
        dict
            With a parameter set: every field (``preset_name`` included); else every keyword
            option of the signature but the common ones, defaults filled in. JSON-ready.

        Raises
        ------
        ParameterError
            For an unknown option, or ``params`` of the wrong type.
        """
        options = dict(options or {})
        params_type = self.params_type()
        if params_type is not None:
            params = options.pop("params", None) or params_type()
            if not isinstance(params, params_type):
                raise ParameterError(
                    f"{self.name}: params must be a {params_type.__name__}, got {params!r}"
                )
            fields = {f.name for f in dataclasses.fields(params_type)}
            unknown = sorted(set(options) - fields)
            if unknown:
                raise ParameterError(
                    f"{self.name}: unknown parameter(s) {unknown}; known: {sorted(fields)}"
                )
            if max_iterations is not None and "max_iterations" in fields:
                options["max_iterations"] = max_iterations
            if options:
                params = dataclasses.replace(params, **options)
            return {k: _json_value(v) for k, v in dataclasses.asdict(params).items()}
        self.check_options(options)
        parameters = inspect.signature(self.load()).parameters
        settings = {
            n: p.default
            for n, p in parameters.items()
            if p.kind is inspect.Parameter.KEYWORD_ONLY and n not in COMMON_KEYWORDS
        }
        settings.update(options)
        return {k: _json_value(v) for k, v in sorted(settings.items())}

    def call_options(self, settings: Mapping[str, Any]) -> dict[str, Any]:
        """The plan function's keyword options that plan with ``settings`` (:meth:`settings`)."""
        params_type = self.params_type()
        if params_type is not None:
            return {"params": params_type(**settings)}
        return dict(settings)

    def preset_of(self, settings: Mapping[str, Any]) -> str:
        """The preset ``settings`` started from; "" for a planner without presets."""
        return str(settings.get("preset_name", "")) if self.params is not None else ""


_OMPL = "pgpp_geo.baselines.ompl_peers"
# The compiled bucket checks the OMPL peers call (PGPP's kernels load them too).
_CHECKS = "pgpp_geo.geometry.bucket_kernel:load_checks"
# The compiled raster tiles A* reads its grid from (PGPP's kernels load them too).
_RASTER = "pgpp_geo.geometry.raster_kernel:load_filler"

# The built-in planners, in the order the command lists them.
SPECS: dict[str, PlannerSpec] = {
    s.name: s
    for s in (
        PlannerSpec(
            "pgpp",
            "pgpp_geo.pgpp.planner:plan_pgpp",
            params="pgpp_geo.pgpp.params:PGPPParams",
            presets=("paper", "default", "extended"),
            default_preset="default",
            preload="pgpp_geo.pgpp.planner:load_kernels",
            summary="pgpp_geo.pgpp.planner:summary_lines",
            bench=True,
            colour="tab:red",
        ),
        PlannerSpec("abc", "pgpp_geo.baselines.abc:plan_abc", bench=True,
                    colour="black", line="--"),
        PlannerSpec("de", "pgpp_geo.baselines.de:plan_de", bench=True,
                    colour="tab:blue", line=":"),
        PlannerSpec("astar", "pgpp_geo.baselines.astar:plan_astar", deterministic=True,
                    preload=_RASTER, bench=True, colour="tab:green", line="-."),
        PlannerSpec("astar8", "pgpp_geo.baselines.astar:plan_astar8", deterministic=True,
                    preload=_RASTER, bench=True, colour="tab:olive", line="-."),
        PlannerSpec("optimal", "pgpp_geo.baselines.optimum:plan_optimal", deterministic=True,
                    bench=True, colour="tab:purple"),
        # OMPL peers: registered always; without the `ompl` package they say so.
        PlannerSpec("ompl-rrtconnect", f"{_OMPL}:plan_ompl_rrtconnect",
                    requires=f"{_OMPL}:missing", preload=_CHECKS, peer=True,
                    colour="tab:orange", line="--"),
        PlannerSpec("ompl-bitstar", f"{_OMPL}:plan_ompl_bitstar",
                    requires=f"{_OMPL}:missing", preload=_CHECKS, peer=True,
                    colour="tab:brown"),
    )
}  # fmt: skip

# name -> "module:function" of the built-in planners (the public view of SPECS).
PLANNERS: dict[str, str] = {name: spec.plan for name, spec in SPECS.items()}


def _installed() -> dict[str, Any]:
    """Entry points of :data:`ENTRY_POINT_GROUP` by name, built-in names left out."""
    from importlib.metadata import entry_points  # 20 ms: a built-in planner needs none

    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in SPECS}


def planner_names() -> list[str]:
    """Every planner name, built-in and installed, sorted."""
    return sorted({*SPECS, *_installed()})


def planner_spec(name: str) -> PlannerSpec:
    """The spec of the planner registered as ``name``, built in or installed.

    Raises
    ------
    ParameterError
        For an unknown name (the message lists the known ones), or an installed entry
        point that does not load.
    """
    if name in SPECS:
        return SPECS[name]
    installed = _installed()
    if name not in installed:
        known = ", ".join(planner_names())
        raise ParameterError(f"planner: unknown name {name!r}; known: {known}")
    entry = installed[name]
    try:
        loaded = entry.load()
    except Exception as exc:  # an installed package's import error, named for the user
        raise ParameterError(
            f"planner {name!r}: entry point {entry.value!r} does not load: {exc}"
        ) from exc
    if isinstance(loaded, PlannerSpec):
        return dataclasses.replace(loaded, name=name)
    return PlannerSpec(name, entry.value)


def get_planner(name: str) -> Planner:
    """The plan function of :func:`planner_spec`'s spec for ``name`` (raising as it does)."""
    return planner_spec(name).load()


def style(name: str) -> tuple[str, str]:
    """The matplotlib colour and line style of ``name``'s paths.

    An unknown or uninstalled planner, as in an old ``runs.csv``, gets the default spec's.
    """
    spec = SPECS.get(name) or PlannerSpec(name, "")
    return spec.colour, spec.line


def is_deterministic(name: str) -> bool:
    """Whether ``name``'s result does not depend on the seed (:attr:`PlannerSpec.deterministic`).

    False for a name no longer registered (a report of an old ``runs.csv``).
    """
    try:
        return planner_spec(name).deterministic
    except ParameterError:
        return False


def check_options(name: str, options: Mapping[str, object]) -> None:
    """Raise a ParameterError naming the options ``name``'s planner does not take.

    A planner that takes ``**overrides`` (PGPP) checks its own names.
    """
    planner_spec(name).check_options(options)
