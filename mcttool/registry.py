"""Registries of the replaceable parts: planners, forecasters, controllers, current fields.

Wherever a scenario file, a sweep or the command line names a part, the name is looked up here:
either a registered name (``"dqn"``, ``"gp"``, ``"tracking"``, ``"low"``) or an import path
``"package.module:attr"`` to a user's own factory, so a user's part runs in ``mcttool study``
and ``mcttool sweep`` without editing mcttool, and a controller in ``mcttool track
--controller NAME`` (the step and ramp scenarios and the current change) or
:func:`mcttool.sim.scenarios.run_scenario` ``(name, controller=...)``).

The factories' signatures (``**options`` come from the scenario file's ``[options.NAME]``
table):

* planners: ``factory(settings, **options)`` with ``settings`` a
  :class:`~mcttool.planning.problem.PlanningSettings`; returns an object with
  ``plan(t_s, depth_m, forecast)`` and optionally ``reset(episode)``;
* forecasters: ``factory(field, *, seed, day, **options)`` with ``field`` the raw field the
  forecaster may see; returns an object with ``forecast(t0_s, horizon_s, depths, dt_s)``;
* controllers: ``factory(params, *, mpc, **options)`` with ``params`` a
  :class:`~mcttool.params.Params` and ``mpc`` the MPC setting overrides; returns a
  :class:`~mcttool.sim.controller.Controller` with ``trim`` and ``sensors``;
* fields: ``factory(**options)``; returns a field with ``times_s``, ``depths``, ``speed_at``
  and ``direction_at`` (``summer``, ``winter``: the Florida Current sections; ``low``,
  ``high``: the separable fields); a run samples one that is not a
  :class:`~mcttool.planning.problem.SpeedField` on its own grid into one.

:meth:`Registry.build` checks the part a factory made against its protocol;
:meth:`Registry.register` refuses a name already taken. :meth:`Registry.check_options` checks
an ``[options.NAME]`` table before any run: its keys against the factory's signature, its
values' types against the annotations, and its values' ranges through the part's own
``check_values(**options)`` where the factory (or the class its ``options_of`` names) has one,
the function its constructor calls, so that a value it would refuse fails before any work. A
registered name exists only in the process that registered it (a study at ``jobs = 1``); the command line and Dask workers reach
a user's part by its import path.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import inspect
import sys
from pathlib import Path
from typing import Callable

__all__ = ["Registry", "PLANNERS", "FORECASTERS", "CONTROLLERS", "FIELDS", "resolve",
           "is_import_path", "check_part", "part_sources", "check_reachable"]


def is_import_path(name: str) -> bool:
    """True for ``"package.module:attr"`` names."""
    module, sep, attr = str(name).partition(":")
    return bool(sep and module and attr)


class Registry:
    """Names of one kind of part, mapped to factories.

    Parameters
    ----------
    kind : str
        What the registry holds (used in error messages).
    needs : tuple of str
        Attributes every part of this kind has (its protocol); :meth:`build` refuses a part
        without one of them.
    protocol : str
        The protocol in words, for the message of a part that lacks an attribute.
    call : str
        How a factory is called, for the message of a factory that cannot take the call.
    given : tuple of str
        The factory arguments the caller sets (``settings``, ``seed``, ...), which an
        ``[options.NAME]`` table cannot.
    positional : int
        How many leading positional arguments the caller passes (whatever their names).
    """

    def __init__(self, kind: str, needs: tuple[str, ...] = (), protocol: str = "",
                 call: str = "", given: tuple[str, ...] = (), positional: int = 0):
        self.kind = kind
        self.needs = tuple(needs)
        self.protocol = protocol
        self.call = call
        self.given = tuple(given)
        self.positional = positional
        self._factories: dict[str, Callable] = {}
        self._shipped: frozenset = frozenset()     # set once mcttool's own parts are in

    def register(self, name: str, factory: Callable | None = None, *, replace: bool = False):
        """Register ``factory`` under ``name`` (usable as a decorator).

        A name already registered (a shipped part's included) is refused unless ``replace``:
        a study that names ``"dqn"`` should not silently run something else.
        """
        if is_import_path(name):
            raise ValueError(f"{self.kind} name {name!r} must not contain ':' "
                             "(that form is an import path)")
        if name in self._factories and not replace:
            raise ValueError(f"{self.kind} name {name!r} is already registered; choose another "
                             "name (or pass replace=True to replace it)")

        def add(f):
            self._factories[name] = f
            return f
        return add(factory) if factory is not None else add

    def build(self, name: str, *args, **kwargs):
        """The part ``name``'s factory called with ``args`` and ``kwargs``, checked against the
        protocol (a missing attribute is a ValueError naming the part and the attribute)."""
        factory = self.get(name)
        try:
            part = factory(*args, **kwargs)
        except TypeError as exc:
            # most often a signature that cannot take the call (an option it does not know)
            raise ValueError(f"{self.kind} {name!r}: its factory raised TypeError: {exc} (a "
                             f"{self.kind} factory is called as {self.call})") from exc
        check_part(part, self, name)
        return part

    def names(self) -> tuple[str, ...]:
        """The registered names."""
        return tuple(self._factories)

    def process_local(self, name: str) -> bool:
        """True for a name registered in this process beyond mcttool's own parts (worker
        processes, which import mcttool afresh, do not know it)."""
        return name in self._factories and name not in self._shipped

    def __contains__(self, name: str) -> bool:
        return name in self._factories or is_import_path(name)

    def get(self, name: str) -> Callable:
        """The factory for ``name`` (registered, or imported from ``"package.module:attr"``)."""
        if name in self._factories:
            return self._factories[name]
        if is_import_path(name):
            return resolve(name, self.kind)
        raise ValueError(f"{self.kind} {name!r} is not one of {sorted(self._factories)} and not "
                         "an import path 'package.module:attr'")

    def check(self, name: str) -> None:
        """Raise ValueError now if ``name`` cannot be resolved (before any work starts)."""
        self.get(name)

    def option_names(self, name: str) -> tuple[str, ...] | None:
        """The option keys the factory of ``name`` takes (an ``[options.NAME]`` table's), or
        None when it takes any (``**options``) or its signature cannot be read.

        A factory that forwards its options to a class names it in an ``options_of``
        attribute (a callable returning the class or function), whose signature is read.
        """
        params = self._parameters(name)
        if params is None or any(p.kind is p.VAR_KEYWORD for p in params.values()):
            return None
        named = [p for p in params.values()
                 if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
        passed = {p.name for p in named[:self.positional] if p.kind is p.POSITIONAL_OR_KEYWORD}
        return tuple(p.name for p in named if p.name not in self.given and p.name not in passed)

    def _parameters(self, name: str):
        """The parameters of the factory of ``name`` (or of its ``options_of`` target), None
        for a signature that cannot be read (a builtin or C extension)."""
        factory = self.get(name)
        target = getattr(factory, "options_of", None)
        try:
            return inspect.signature(target() if target else factory).parameters
        except (TypeError, ValueError):
            return None

    def _check_option_types(self, name: str, options: dict) -> None:
        from mcttool.config_io import check_value

        params = self._parameters(name) or {}
        for key, value in options.items():
            annotation = getattr(params.get(key), "annotation", None)
            if isinstance(annotation, str) and annotation.replace(" ", "").removesuffix(
                    "|None") in ("float", "int", "str", "bool"):
                check_value(value, annotation, f"[options.{name}]: {key} = {value!r}")

    def check_options(self, name: str, options: dict) -> None:
        """Raise ValueError if ``options`` holds a key the factory of ``name`` does not take
        (one the caller sets included), naming the keys it does take, a value whose type is
        not the one the factory's annotation names (``float``, ``int``, ``str``, ``bool``, each
        optionally ``| None``; other annotations are left to the factory), or a value the
        part's ``check_values`` refuses (see the module docstring)."""
        allowed = self.option_names(name)
        self._check_option_types(name, options)
        bad = sorted(set(options) & set(self.given))
        if allowed is not None:
            bad = sorted(set(bad) | (set(options) - set(allowed)))
        if bad:
            takes = ("takes no options" if allowed == () else "takes any option but those"
                     if allowed is None else f"takes {sorted(allowed)}")
            given = (f"; {sorted(self.given)} are set by the run"
                     if set(bad) & set(self.given) else "")
            raise ValueError(f"[options.{name}] key(s) {bad}: the {self.kind} {name!r} "
                             f"{takes}{given}")
        checker = self._value_checker(name)
        if checker is not None:
            try:
                checker(**options)
            except ValueError as exc:
                raise ValueError(f"[options.{name}]: {exc}") from None
            except TypeError as exc:    # e.g. an instance method, or other parameter names
                raise ValueError(f"the {self.kind} {name!r}: its check_values must be callable "
                                 f"as check_values(**options) with the table's keys ({exc})") \
                    from None

    def _value_checker(self, name: str) -> Callable | None:
        """The ``check_values`` of the factory of ``name``, else of its ``options_of`` target."""
        factory = self.get(name)
        checker = getattr(factory, "check_values", None)
        target = getattr(factory, "options_of", None)
        if checker is None and target is not None:
            checker = getattr(target(), "check_values", None)
        return checker if callable(checker) else None


def resolve(path: str, kind: str = "part") -> Callable:
    """Import ``"package.module:attr"`` (attr may be dotted) and return the object."""
    module_name, _, attr = str(path).partition(":")
    try:
        obj = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"{kind} {path!r}: cannot import module {module_name!r} ({exc})") from None
    except Exception as exc:    # the user's module is broken: say whose, not "a bug in mcttool"
        raise ValueError(f"{kind} {path!r}: importing module {module_name!r} raised "
                         f"{type(exc).__name__}: {exc}") from exc
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ValueError(f"{kind} {path!r}: module {module_name!r} has no "
                             f"attribute {attr!r}") from None
    if not callable(obj):
        raise ValueError(f"{kind} {path!r} is not callable (a factory or class is needed)")
    return obj


def check_part(part, registry: Registry, name: str) -> None:
    """Raise ValueError if ``part`` (made by ``name``) lacks an attribute of its protocol."""
    missing = [a for a in registry.needs if not hasattr(part, a)]
    if missing:
        raise ValueError(f"{registry.kind} {name!r} made a {type(part).__name__} without "
                         f"{', '.join(missing)}; a {registry.kind} needs {registry.protocol}")


def check_reachable(parts, where: str) -> None:
    """Raise ValueError if a ``(registry, name)`` of ``parts`` exists only in this process.

    ``where`` names the other processes (``"Dask workers (jobs = 2)"``): they import mcttool
    afresh and know mcttool's own names and import paths, not names registered here.
    """
    for reg, name in parts:
        if reg.process_local(name):
            raise ValueError(f"{reg.kind} {name!r} was registered in this Python process; "
                             f"{where} do not know it: run serially (jobs = 1) or name it by "
                             "its import path 'package.module:attr'")


def part_sources(names) -> dict[str, str]:
    """SHA-256 of the module file of each ``"package.module:attr"`` among ``names`` (hex).

    A study or sweep puts these into the hash of a run, so a run of a user's part is computed
    again when the file defining it changes, instead of being resumed. Only that file counts,
    not the modules it imports. Registered names are left out (their code is mcttool's,
    covered by its version).
    """
    out = {}
    for name in names:
        if not is_import_path(name):
            continue
        resolve(name)                       # a ValueError naming the part if it cannot import
        path = getattr(sys.modules[str(name).partition(":")[0]], "__file__", None)
        if path:
            out[str(name)] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return out


PLANNERS = Registry("planner", ("plan",), "plan(t_s, depth_m, forecast) -> depth",
                    "factory(settings, **options)", given=("settings",), positional=1)
FORECASTERS = Registry("forecaster", ("forecast",),
                       "forecast(t0_s, horizon_s, depths, dt_s) -> Forecast",
                       "factory(field, *, seed, day, **options)",
                       given=("field", "seed", "day"), positional=1)
CONTROLLERS = Registry("controller", ("Ts", "reset", "step", "diagnostics", "trim", "sensors"),
                       "Ts, reset(trim), step(measurement, t, reference), diagnostics(), trim "
                       "and sensors", "factory(params, *, mpc, **options)",
                       given=("params", "mpc"), positional=1)
FIELDS = Registry("field", ("times_s", "depths", "speed_at", "direction_at"),
                  "times_s, depths, speed_at(t, z) and direction_at(t, z)",
                  "factory(**options)")


# -- the shipped parts ---------------------------------------------------------------------------
def _dqn(settings, model: str | None = None):
    from mcttool.planning.dqn import DEFAULT_MODEL, DQNPlanner

    planner = DQNPlanner.load(model or DEFAULT_MODEL)
    planner.check_settings(settings)
    return planner


def _dqn_values(model: str | None = None) -> None:
    from mcttool.planning.dqn import check_model_files

    if model is not None:
        try:
            check_model_files(model)
        except FileNotFoundError as exc:
            raise ValueError(f"model = {model!r}: {exc}") from None


_dqn.check_values = _dqn_values


def _fixed(depth_m: float):
    def make(settings):
        from mcttool.planning.planners import FixedDepthPlanner

        return FixedDepthPlanner(depth_m, settings)
    return make


def _planner_class(module: str, cls: str):
    def target():
        return getattr(importlib.import_module(module), cls)

    def make(settings, **options):
        return target()(settings, **options)
    make.options_of = target
    return make


PLANNERS.register("dqn", _dqn)
PLANNERS.register("fixed_50m", _fixed(50.0))
PLANNERS.register("fixed_40m", _fixed(40.0))
PLANNERS.register("oracle", _planner_class("mcttool.planning.planners", "OraclePlanner"))
PLANNERS.register("rh_dp", _planner_class("mcttool.planning.planners",
                                          "RecedingHorizonDPPlanner"))
PLANNERS.register("greedy", _planner_class("mcttool.planning.planners", "GreedyPlanner"))
PLANNERS.register("sample_dp", _planner_class("mcttool.planning.planners", "SampledDPPlanner"))


def _train_days(field, day: int | None) -> tuple[float, float]:
    """The field's training days, and never the day the run forecasts."""
    from mcttool.planning.data import split_days

    first, last = split_days(field)[0]
    return first, last if day is None else min(last, day)


@FORECASTERS.register("gp")
def _gp(field, *, seed: int = 0, day: int | None = None, fit_cache: bool = True):
    from mcttool.planning.gp_adapter import gp_forecaster_factory

    return gp_forecaster_factory(seed, train_days=_train_days(field, day),
                                 fit_cache=fit_cache)(field)


@FORECASTERS.register("gp_uv")
def _gp_uv(field, *, seed: int = 0, day: int | None = None, fit_cache: bool = True):
    from mcttool.planning.gp_adapter import component_gp_forecaster_factory

    return component_gp_forecaster_factory(seed, train_days=_train_days(field, day),
                                           fit_cache=fit_cache)(field)


@FORECASTERS.register("noisy_truth")
def _noisy_truth(field, *, seed: int = 0, day: int | None = None,
                 noise_fraction: float = 0.05):
    from mcttool.planning.env import noisy_truth_factory

    return noisy_truth_factory(noise_fraction, seed)(field)


_noisy_truth.check_values = lambda **options: importlib.import_module(
    "mcttool.planning.forecast").NoisyTruthForecaster.check_values(**options)


@FORECASTERS.register("persistence")
def _persistence(field, *, seed: int = 0, day: int | None = None, **options):
    from mcttool.planning.forecast import PersistenceForecaster

    return PersistenceForecaster(field, **options)


_persistence.options_of = lambda: importlib.import_module(
    "mcttool.planning.forecast").PersistenceForecaster


@CONTROLLERS.register("tracking")
def _tracking(params, *, mpc: dict | None = None, **options):
    from mcttool.sim.controller import TrackingController

    return TrackingController.from_params(params, mpc=mpc, **options)


_tracking.options_of = lambda: importlib.import_module(
    "mcttool.sim.controller").TrackingController.from_params
_tracking.check_values = lambda **options: importlib.import_module(
    "mcttool.sim.controller").TrackingController.check_values(**options)


def _default_field(name: str):
    def make():
        return _shipped_field(name)
    return make


@functools.lru_cache(maxsize=None)
def _shipped_field(name: str):
    """A shipped field, read once per process (a sweep's runs each ask for it; reading and
    checking the NetCDF file cost more than a planner-only run). Its arrays are made
    read-only, so that no run can change the copy the next run gets."""
    from mcttool.planning.data import load_default_speed_fields

    f = load_default_speed_fields((name,))[name]
    arrays = [f.times_s, f.depths, f.speed, f.direction, *getattr(f, "_components", ())]
    for a in arrays:
        if a is not None:
            a.flags.writeable = False
    return f


for _name in ("summer", "winter", "low", "high"):   # mcttool.ocean.default_data.DEFAULT_NAMES
    FIELDS.register(_name, _default_field(_name))

for _registry in (PLANNERS, FORECASTERS, CONTROLLERS, FIELDS):
    _registry._shipped = frozenset(_registry._factories)
