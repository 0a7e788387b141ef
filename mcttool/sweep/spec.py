"""Sweep specifications: a base scenario and the axes that vary, read from a TOML file.

A spec expands into independent runs. Each run is described by a flat dictionary of
parameters -- every :class:`mcttool.sim.study.StudyConfig` field (except ``profiles``,
``planners`` and ``jobs``) plus the scalar ``profile`` and ``planner`` of the run, and the
namespaced overrides ``params.NAME`` (plant :class:`mcttool.params.Params` fields),
``mpc.NAME`` (:class:`mcttool.control.mpc.MPCSettings` fields) and ``planning.NAME``
(:class:`mcttool.planning.problem.PlanningSettings` fields). The parameters fix the run
completely (every random number is seeded from them), so a run's result does not depend on
where or in which order it runs.

The file::

    kind = "planner"              # "planner" (planner only, fast) or "closed_loop" (plant + MPC)
    name = "noise robustness"     # optional, copied into the outputs
    scenario = "scenario.toml"    # optional scenario file (relative to this file)

    [base]                        # optional: scenario values on top of the scenario file
    forecaster = "noisy_truth"
    hours = 24

    [grid]                        # the full-factorial part: one dimension per key
    noise_fraction = [0.05, 0.10, 0.15, 0.20]
    planner = ["dqn", "rh_dp", "fixed_50m"]
    seed = {range = [0, 10]}      # also {range = [start, stop, step]}, {linspace = [a, b, n]}

    [grid.params]                 # turbine parameters (same for [base.params])
    V_tank = [30.0, 31.25]

    [random]                      # optional: n sampled points, crossed with the grid
    n = 20
    design_seed = 0               # seed of the design (``seed`` would be the runs' seed)
    start_depth_m = {choice = [40, 50, 60]}
    truth_lowpass_s = {uniform = [1800, 7200]}

Distributions of ``[random]``: ``uniform = [low, high]``, ``loguniform = [low, high]``,
``normal = [mean, std]``, ``integers = [low, high]`` (high excluded) and ``choice = [...]``.
When neither ``[grid]`` nor ``[random]`` names ``profile`` (or ``planner``), a scalar
``[base] profile = "..."`` (``planner``) is a one-value axis, and otherwise the base scenario's
``profiles`` (``planners``) become that axis, so the two are always dimensions.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mcttool.config_io import is_finite_number

KINDS = ("planner", "closed_loop")
#: Namespaces of overrides beside the scenario fields, and the run kinds that accept them.
NAMESPACES = {"params": ("planner", "closed_loop"), "mpc": ("closed_loop",), "planning": ("planner",)}
DISTRIBUTIONS = ("uniform", "loguniform", "normal", "integers", "choice")
#: Most runs one sweep expands into (a choice: 40 times the planning paper's 2 400-run table;
#: every run is built and checked before the first starts, so a larger design would spend
#: minutes and gigabytes on that alone).
MAX_RUNS = 100_000
SPEC_KEYS = ("kind", "name", "scenario", "base", "grid", "random")
#: Scenario fields that are not run parameters (``profiles``/``planners`` become the scalar
#: ``profile``/``planner``; ``jobs`` is how a study runs, not what it computes).
#: ``mpc`` (a table) becomes the flat ``mpc.NAME`` parameters.
_NOT_RUN_FIELDS = ("profiles", "planners", "jobs", "mpc")
SAMPLE_DIM = "sample"
#: Namespaced fields a run sets from its own parameters (``hours``, ``start_depth_m``,
#: ``solver``) or from the trim (the MPC's equilibrium), so they are not parameters of their own.
# generator_law is the controller's structure (TrackingController.from_params sets it)
_SET_ELSEWHERE = {"params": ("generator_law",), "mpc": ("u_eq", "x_eq", "tau_reference", "solver"),
                  "planning": ("episode_steps", "start_depth_m")}


def _study_fields() -> dict[str, dataclasses.Field]:
    from mcttool.sim.study import StudyConfig

    return {f.name: f for f in dataclasses.fields(StudyConfig)}


def _namespace_fields(ns: str) -> dict[str, dataclasses.Field]:
    if ns == "params":
        from mcttool.params import Params as cls
    elif ns == "mpc":
        from mcttool.control.mpc import MPCSettings as cls
    else:
        from mcttool.planning.problem import PlanningSettings as cls
    return {f.name: f for f in dataclasses.fields(cls)}


def _default_of(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:  # pragma: no cover (no such field today)
        return f.default_factory()
    return None


def run_parameter_names(kind: str) -> list[str]:
    """Every parameter a run of ``kind`` may set (the names axes and ``[base]`` may use)."""
    names = [n for n in _study_fields() if n not in _NOT_RUN_FIELDS] + ["profile", "planner"]
    for ns, kinds in NAMESPACES.items():
        if kind in kinds:
            names += [f"{ns}.{n}" for n in _namespace_fields(ns) if n not in _SET_ELSEWHERE[ns]]
    return names


def _field_for(name: str):
    """The dataclass field a run parameter stands for (None for profile/planner)."""
    if "." in name:
        ns, sub = name.split(".", 1)
        return _namespace_fields(ns)[sub]
    if name in ("profile", "planner"):
        return None
    return _study_fields()[name]


def _coerce(name: str, value, where: str):
    """``value`` checked against the type of the parameter ``name`` (ints of float fields become
    floats, lists tuples); a value of the wrong type is an error naming it."""
    from mcttool.config_io import check_value

    f = _field_for(name)
    if f is None:
        if not isinstance(value, str):
            raise ValueError(f"{where}: {name} = {value!r} must be a string")
        return value
    return check_value(value, str(f.type), f"{where}: {name} = {value!r}")


def _check_namespaces(parameters: dict) -> None:
    """Build the plant parameters and planning settings of a run (their range checks)."""
    from mcttool.params import Params
    from mcttool.planning.problem import PlanningSettings

    plant = {k[7:]: v for k, v in parameters.items() if k.startswith("params.")}
    if plant:
        Params.preset(**plant)
    planning = {k[9:]: v for k, v in parameters.items() if k.startswith("planning.")}
    if planning:
        PlanningSettings(**planning)


def _flatten(table: dict, where: str, kind: str) -> dict:
    """Flatten ``[x.params]``-style sub-tables into ``params.NAME`` keys, checking every name."""
    allowed = set(run_parameter_names(kind))
    out: dict = {}
    for key, value in table.items():
        if key in NAMESPACES and isinstance(value, dict):
            if kind not in NAMESPACES[key]:
                raise ValueError(f"{where}: [{key}] overrides apply to kind "
                                 f"{' or '.join(NAMESPACES[key])} runs, not {kind!r}")
            for sub, v in value.items():
                out[f"{key}.{sub}"] = v
        else:
            out[key] = value
    unknown = sorted(set(out) - allowed)
    if unknown:
        hint = sorted(n for n in allowed if "." not in n)
        raise ValueError(f"{where}: unknown parameter(s) {unknown}; allowed: {hint} and, for "
                         f"kind {kind!r}, "
                         + ", ".join(f"{ns}.NAME" for ns, k in NAMESPACES.items() if kind in k))
    return out


def _axis_values(name: str, value, where: str) -> list:
    """The list of values of one grid axis (a list, ``{range = ...}`` or ``{linspace = ...}``)."""
    if isinstance(value, dict):
        if set(value) == {"range"}:
            args = value["range"]
            if not (isinstance(args, list) and 1 <= len(args) <= 3
                    and all(isinstance(a, int) and not isinstance(a, bool) for a in args)):
                raise ValueError(f"{where}: {name} = {{range = {args!r}}} must hold 1-3 integers "
                                 "[stop] / [start, stop] / [start, stop, step]")
            if len(args) == 3 and args[2] == 0:
                raise ValueError(f"{where}: {name} = {{range = {args!r}}}: step 0 must be non-zero")
            _check_axis_length(name, len(range(*args)), where)   # before the list is made
            values = list(range(*args))
        elif set(value) == {"linspace"}:
            args = value["linspace"]
            if not (isinstance(args, list) and len(args) == 3 and isinstance(args[2], int)
                    and args[2] >= 1 and all(is_finite_number(a) for a in args[:2])):
                raise ValueError(f"{where}: {name} = {{linspace = {args!r}}} must be "
                                 "[first, last, count]: two finite numbers and a count >= 1")
            _check_axis_length(name, args[2], where)
            values = [float(v) for v in np.linspace(float(args[0]), float(args[1]), args[2])]
        else:
            raise ValueError(f"{where}: {name} must be a list, {{range = [...]}} or "
                             f"{{linspace = [...]}}; got keys {sorted(value)}")
    elif isinstance(value, list):
        values = list(value)
    else:
        raise ValueError(f"{where}: {name} = {value!r} must be a list of values (an axis)")
    if not values:
        raise ValueError(f"{where}: axis {name} has no values")
    values = [_coerce(name, v, f"{where} {name}") for v in values]
    if len({json.dumps(v) for v in values}) != len(values):
        raise ValueError(f"{where}: axis {name} repeats a value: {values}")
    return values


def _check_axis_length(name: str, n: int, where: str) -> None:
    if n > MAX_RUNS:
        raise ValueError(f"{where}: axis {name} has {n} values; a sweep has at most {MAX_RUNS} "
                         "runs")


@dataclass(frozen=True)
class Distribution:
    """One sampled parameter of a random design.

    Attributes
    ----------
    name : str
        Run parameter.
    law : str
        One of :data:`DISTRIBUTIONS`.
    args : tuple
        ``(low, high)`` for uniform, loguniform and integers (integers: high excluded),
        ``(mean, std)`` for normal, the candidate values for choice.
    """

    name: str
    law: str
    args: tuple

    def __post_init__(self) -> None:
        a = self.args
        where = f"[random] {self.name} = {{{self.law} = {list(a)!r}}}"
        if self.law not in DISTRIBUTIONS:
            raise ValueError(f"[random] {self.name}: distribution {self.law!r} is not one of "
                             f"{DISTRIBUTIONS}")
        if self.law == "choice":
            if not a:
                raise ValueError(f"{where}: choice needs at least one value")
            return
        if len(a) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                  and math.isfinite(v) for v in a):
            raise ValueError(f"{where}: needs two finite numbers")
        if self.law in ("uniform", "integers") and not a[0] < a[1]:
            raise ValueError(f"{where}: low must be < high")
        if self.law == "loguniform" and not 0 < a[0] < a[1]:
            raise ValueError(f"{where}: needs 0 < low < high")
        if self.law == "normal" and not a[1] > 0:
            raise ValueError(f"{where}: std must be > 0")
        if self.law == "integers" and not all(float(v).is_integer() for v in a):
            raise ValueError(f"{where}: bounds must be integers")

    def sample(self, rng: np.random.Generator, n: int) -> list:
        """``n`` draws (Python scalars)."""
        a = self.args
        if self.law == "uniform":
            return [float(v) for v in rng.uniform(a[0], a[1], n)]
        if self.law == "loguniform":
            return [float(v) for v in np.exp(rng.uniform(math.log(a[0]), math.log(a[1]), n))]
        if self.law == "normal":
            return [float(v) for v in rng.normal(a[0], a[1], n)]
        if self.law == "integers":
            return [int(v) for v in rng.integers(int(a[0]), int(a[1]), n)]
        return [a[int(i)] for i in rng.integers(0, len(a), n)]


@dataclass(frozen=True)
class RunPoint:
    """One run of a sweep.

    Attributes
    ----------
    run_id : str
        Stable hash of ``kind``, ``parameters`` and the contents of the files the run reads
        (:func:`run_id`; the file name of its results).
    index : tuple of int
        Position on the sweep's dimensions (:attr:`SweepSpec.dims`).
    coords : dict
        The swept values of this run (axis name -> value; ``sample`` -> sample number).
    parameters : dict
        Every parameter of the run (see the module docstring).
    """

    run_id: str
    index: tuple
    coords: dict
    parameters: dict


def study_config(parameters: dict):
    """The :class:`mcttool.sim.study.StudyConfig` of one run (its one profile and planner).

    Raises
    ------
    ValueError
        A scenario value out of range (StudyConfig's own checks).
    """
    from mcttool.sim.study import StudyConfig

    names = set(_study_fields()) - set(_NOT_RUN_FIELDS)
    mpc = {k.split(".", 1)[1]: v for k, v in parameters.items() if k.startswith("mpc.")}
    return StudyConfig(**{k: v for k, v in parameters.items() if k in names},
                       profiles=(parameters["profile"],), planners=(parameters["planner"],),
                       mpc=mpc or None)


def run_id(kind: str, parameters: dict, files: dict | None = None) -> str:
    """Stable 16-hex-digit ID of a run: SHA-256 of its kind, parameters and the contents of the
    files it reads (sorted JSON; ``files`` from :func:`input_files`, left out when empty, so a
    run that reads no file keeps the ID of its parameters alone)."""
    key = {"kind": kind, "parameters": parameters}
    if files:
        key["files"] = files
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def input_files(parameters: dict) -> dict[str, str]:
    """SHA-256 of the files a run reads besides the package: its profile's data file, for
    the DQN its model, and the module file of each user's part (``"package.module:attr"``,
    :func:`mcttool.registry.part_sources`). A file changed on disk thus gives the run a new ID,
    and the sweep runs it again instead of resuming the result of the old file."""
    from mcttool.registry import part_sources

    files = {f"part {name}": digest for name, digest in part_sources(
        parameters.get(key) for key in ("profile", "planner", "forecaster", "controller")
        if parameters.get(key)).items()}
    data = (parameters.get("data") or {}).get(parameters.get("profile"))
    if data:
        files["data"] = _digest(str(data))
    if parameters.get("planner") == "dqn":
        from mcttool.planning.dqn import DEFAULT_MODEL

        files["model"] = _digest(str(parameters.get("model") or DEFAULT_MODEL))
    return files


def _digest(path: str) -> str:
    """:func:`mcttool.sim.outdir.file_digest`, read once per file version (path, size, mtime)."""
    st = Path(path).stat()
    return _digest_of(str(Path(path).resolve()), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _digest_of(path: str, size: int, mtime_ns: int) -> str:
    from mcttool.sim.outdir import file_digest

    return file_digest(path)


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: run kind, base parameters, grid axes and an optional random design.

    Attributes
    ----------
    kind : str
        ``"planner"`` (the planner alone, priced by the planning power model on the true field:
        milliseconds per 24 h) or ``"closed_loop"`` (the study's online run on the nonlinear
        plant with Kalman filter and MPC: ~2-3 s per simulated hour).
    base : dict
        Every run parameter's base value (scenario defaults, scenario file, ``[base]``).
    grid : dict
        Axis name -> list of values (full factorial, in file order).
    random : tuple of Distribution
        Sampled parameters (crossed with the grid on a ``sample`` dimension).
    n_random : int
        Number of random samples (0: no random design).
    random_seed : int
        Seed of the design.
    name : str
        Label of the sweep.
    source : str or None
        The spec file.
    """

    kind: str
    base: dict
    grid: dict
    random: tuple = ()
    n_random: int = 0
    random_seed: int = 0
    name: str = "sweep"
    source: str | None = None
    _runs: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind {self.kind!r} is not one of {KINDS}")
        if not isinstance(self.n_random, int) or self.n_random < 0:
            raise ValueError(f"[random] n = {self.n_random!r} must be an integer >= 0")
        if self.random and self.n_random < 1:
            raise ValueError("[random] names distributions but n is missing or 0")
        if self.n_random > 1 and not self.random:
            raise ValueError(f"[random] n = {self.n_random} names no distribution: its samples "
                             "would all be the same run; add one, e.g. noise_fraction = "
                             "{uniform = [0.0, 0.1]}")
        n_runs = math.prod(len(v) for v in self.grid.values()) * max(1, self.n_random)
        if n_runs > MAX_RUNS:       # before the runs are built
            sizes = [f"{k} ({len(v)})" for k, v in self.grid.items()]
            sizes += [f"[random] n = {self.n_random}"] if self.n_random else []
            raise ValueError(f"the design has {n_runs} runs ({' x '.join(sizes)}); a sweep has "
                             f"at most {MAX_RUNS}")
        clash = sorted(set(self.grid) & {d.name for d in self.random})
        if clash:
            raise ValueError(f"{clash} are both a [grid] axis and a [random] parameter")
        object.__setattr__(self, "_runs", tuple(self._expand()))

    # -- layout --------------------------------------------------------------------------------
    @property
    def dims(self) -> list[tuple[str, list]]:
        """The sweep's dimensions: ``(name, values)`` per grid axis, then ``sample``."""
        dims = [(k, list(v)) for k, v in self.grid.items()]
        if self.n_random:
            dims.append((SAMPLE_DIM, list(range(self.n_random))))
        return dims

    @property
    def samples(self) -> dict[str, list]:
        """The random design: parameter -> its value in every sample.

        Each parameter draws from its own stream, seeded by the design seed and the parameter's
        name: the first n samples of a larger design are the n samples of the smaller one (so
        growing ``n`` reuses the runs on disk), and adding a parameter does not move the others.
        """
        out = {}
        for d in self.random:
            rng = np.random.default_rng([self.random_seed, zlib.crc32(d.name.encode())])
            out[d.name] = [_coerce(d.name, v, "[random]") for v in d.sample(rng, self.n_random)]
        return out

    @property
    def runs(self) -> list[RunPoint]:
        """Every run, in the order of the dimensions (last varies fastest)."""
        return list(self._runs)

    def _expand(self) -> list[RunPoint]:
        names = list(self.grid)
        samples = self.samples
        runs = []
        sample_range = range(self.n_random) if self.n_random else [None]
        grid_idx = itertools.product(*(range(len(self.grid[n])) for n in names))
        for idx in itertools.product(list(grid_idx), sample_range):
            gidx, s = idx
            params = dict(self.base)
            coords = {}
            for n, i in zip(names, gidx):
                params[n] = coords[n] = self.grid[n][i]
            if s is not None:
                for n, vals in samples.items():
                    params[n] = vals[s]
                coords[SAMPLE_DIM] = s
            where = ", ".join(f"{k} = {v!r}" for k, v in coords.items()) or "the base scenario"
            try:
                study_config(params)
                _check_namespaces(params)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"run {where}: {exc}") from exc
            if self.kind == "planner":
                steps = params["hours"]
                if abs(steps - round(steps)) > 1e-9:
                    raise ValueError(f"run {where}: hours = {steps} must be a whole number of "
                                     "1 h planning steps")
            full = tuple(gidx) + ((s,) if s is not None else ())
            runs.append(RunPoint(run_id(self.kind, params, input_files(params)), full, coords,
                                 params))
        ids = [r.run_id for r in runs]
        if len(set(ids)) != len(ids):
            raise ValueError("two points of the design are the same run (same parameters); "
                             "make the axis values or random draws distinct")
        return runs

    def to_dict(self) -> dict:
        """The spec as plain data (for the summary)."""
        return {"kind": self.kind, "name": self.name, "source": self.source,
                "base": self.base, "grid": self.grid,
                "random": {"n": self.n_random, "seed": self.random_seed,
                           "distributions": {d.name: {d.law: list(d.args)} for d in self.random}}}


def _run_profiles(data: dict) -> tuple[str, ...] | None:
    """The profiles the spec's runs use when it names them (a ``[grid]`` list, a ``[random]``
    choice or a scalar ``[base] profile``), else None (the base scenario's ``profiles``)."""
    values = data.get("grid", {}).get("profile")
    drawn = data.get("random", {}).get("profile")
    if isinstance(drawn, dict):
        values = drawn.get("choice")
    base = data.get("base", {}).get("profile")
    if values is None and isinstance(base, str):
        values = [base]
    if isinstance(values, list) and values and all(isinstance(v, str) for v in values):
        return tuple(dict.fromkeys(values))
    return None   # malformed axes are reported where they are parsed


def _base_parameters(kind: str, scenario: str | Path | None, base: dict,
                     run_profiles: tuple[str, ...] | None = None) -> dict:
    """Every run parameter's base value: StudyConfig defaults < scenario file < ``[base]``.

    The values are checked as a study of each profile the runs use (``run_profiles``, else the
    base scenario's ``profiles``): a held-out ``day`` depends on the field, so a ``[base] day``
    is checked against the runs' fields, not against profiles no run uses.
    """
    from mcttool.sim.study import StudyConfig

    values = {n: _default_of(f) for n, f in _study_fields().items()}
    if scenario is not None:
        values.update(dataclasses.asdict(_load_scenario(scenario)))
    mpc = values.pop("mpc", None) or {}
    if kind in NAMESPACES["mpc"]:   # planner-only runs have no MPC: its settings do not matter
        values.update({f"mpc.{k}": _coerce(f"mpc.{k}", v, "scenario mpc") for k, v in mpc.items()})
    base = dict(base)
    for key in ("profiles", "planners"):
        if key in base:
            if not (isinstance(base[key], list) and base[key]):
                raise ValueError(f"[base] {key} = {base[key]!r} must be a non-empty list")
            values[key] = tuple(base.pop(key))
    base.pop("jobs", None)  # how a study runs, not what a run computes
    flat = _flatten(base, "[base]", kind)
    values.update({k: _coerce(k, v, "[base]") for k, v in flat.items()})
    study = {k: v for k, v in values.items() if k in _study_fields() and k != "profiles"}
    mpc = {k[4:]: v for k, v in values.items() if k.startswith("mpc.")} or None
    # one study per profile: profiles of different fields have different first held-out days
    groups = ([((p,), f"[base] with profile = {p!r}") for p in run_profiles] if run_profiles
              else [(values["profiles"], "[base]")])
    for profiles, where in groups:
        try:
            StudyConfig(**study, profiles=profiles, mpc=mpc)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"{where}: {exc}") from exc
    return values


def _load_scenario(path: str | Path):
    from mcttool.sim.study import load_config

    return load_config(path)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec (see the module docstring for the format).

    Raises
    ------
    FileNotFoundError
        The spec or its scenario file does not exist.
    ValueError
        Invalid TOML, an unknown key or parameter, a bad axis or distribution, or a run whose
        scenario values are out of range (the message names the run's axis values).
    """
    from mcttool.config_io import read_toml

    path = Path(path)
    return spec_from_dict(read_toml(path, "sweep spec"), source=path)


def spec_from_dict(data: dict, source: str | Path | None = None) -> SweepSpec:
    """A :class:`SweepSpec` from the parsed TOML (``source``: the file, for relative paths)."""
    label = f"sweep spec {source}" if source else "sweep spec"
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise ValueError(f"{label}: unknown key(s) {unknown}; allowed: {list(SPEC_KEYS)}")
    if "kind" not in data:
        raise ValueError(f"{label}: missing kind (one of {KINDS})")
    kind = data["kind"]
    if kind not in KINDS:
        raise ValueError(f"{label}: kind {kind!r} is not one of {KINDS}")
    scenario = data.get("scenario")
    if scenario is not None and source is not None and not Path(scenario).is_absolute():
        scenario = Path(source).parent / scenario
    base = _base_parameters(kind, scenario, data.get("base", {}), _run_profiles(data))
    profiles, planners = base.pop("profiles"), base.pop("planners")
    base.pop("jobs", None)

    grid_table = _flatten(dict(data.get("grid", {})), "[grid]", kind)
    grid = {k: _axis_values(k, v, "[grid]") for k, v in grid_table.items()}

    rnd = dict(data.get("random", {}))
    n_random = rnd.pop("n", 0)
    random_seed = rnd.pop("design_seed", 0)
    if not isinstance(random_seed, int) or isinstance(random_seed, bool) or random_seed < 0:
        raise ValueError(f"{label}: [random] design_seed = {random_seed!r} must be an integer "
                         ">= 0")
    dists = []
    for key, value in _flatten(rnd, "[random]", kind).items():
        if not (isinstance(value, dict) and len(value) == 1):
            raise ValueError(f"[random] {key} = {value!r} must be one distribution, e.g. "
                             f"{{uniform = [low, high]}}; distributions: {DISTRIBUTIONS}")
        (law, args), = value.items()
        if not isinstance(args, list):
            raise ValueError(f"[random] {key} = {{{law} = {args!r}}}: the arguments must be a list")
        dists.append(Distribution(key, law, tuple(args)))

    names = set(grid) | {d.name for d in dists}
    # a scalar ``[base] profile``/``planner`` is a one-value axis; otherwise the base
    # scenario's profiles/planners are the axis
    for one, many in (("profile", profiles), ("planner", planners)):
        if one not in names:
            values = [base[one]] if one in base else list(many)
            grid[one] = _axis_values(one, values, f"base {one}s")
    # placeholders so that the base is complete; every run overrides them
    base.setdefault("profile", grid["profile"][0] if "profile" in grid else "")
    base.setdefault("planner", grid["planner"][0] if "planner" in grid else "")
    name = data.get("name", Path(source).stem if source else "sweep")
    if not isinstance(name, str) or not name:
        raise ValueError(f"{label}: name = {name!r} must be a non-empty string")
    return SweepSpec(kind=kind, base=base, grid=grid, random=tuple(dists), n_random=n_random,
                     random_seed=random_seed, name=name,
                     source=str(source) if source is not None else None)
