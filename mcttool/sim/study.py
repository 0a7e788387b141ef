"""The paper's study: 24 h on the embedded Florida Current fields, DQN vs fixed 50 m vs the oracle.

Offline phase (paper Fig. 2): per profile, fit the GP on the historical (training) days of the
embedded field and load the shipped DQN. Online phase: :func:`mcttool.sim.run.run_one` for
every planner on the same held-out day, closed on the nonlinear plant with the lumped cable.

The plant is driven by the *true* field -- by default the raw 10-minute ensembles of the
embedded record (``truth_lowpass_s`` smooths it) -- while the forecaster conditions on the same
raw ensembles as measured. The profiles run in parallel on Dask workers (``jobs``), each fitting its own GP.

Outputs (a folder):

* ``results.nc`` -- every run on dimensions ``profile`` x ``planner`` x ``time`` (plus the
  planning steps ``plan_time`` x ``plan_depth`` with the forecasts, and the true field
  ``field_time`` x ``field_depth``), units in the attributes, zlib-compressed;
* ``runs/{profile}_{planner}.nc`` -- each run as its worker wrote it, listed with the hash of
  its configuration in ``mcttool-study.json`` (a rerun reuses the runs whose hash matches,
  :mod:`mcttool.sim.outdir`);
* ``summary.json`` -- per profile and planner: ``energy_kwh``, ``energy_gain_percent`` vs fixed
  50 m, ``oracle_fraction``, ``rms_tracking_error_m``, ``max_abs_euler_deg``,
  ``constraint_violations``, ``qp_failures``, ``wall_s`` (and ``cpu_s``, the run's CPU time),
  and the planner-only figures: the same
  planned path priced by the planning model (``planning_model_kwh``,
  ``planning_model_gain_percent``);
* the figures (:mod:`mcttool.viz.study_figures`), ``scene.html`` (meshcat, static) and
  ``report.html`` (:mod:`mcttool.sim.report`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from mcttool import registry
from mcttool.cli_util import json_text
from mcttool.sim.metrics import energy_metrics

DEFAULT_PLANNERS = ("dqn", "fixed_50m", "oracle")
#: The embedded fields (mcttool.ocean.default_data): the Florida Current sections (the default
#: profiles, held out from day 40) and the separable low/high-shear fields (from day 21).
PROFILES = ("summer", "winter")
EMBEDDED = ("summer", "winter", "low", "high")
#: ``[options.NAME]`` tables of the run itself rather than of a named part (mcttool.sim.run).
RUN_OPTIONS = ("supervisor", "turbulence", "depth_floor")
#: Sub-steps the study's plant may take, s (StudyConfig.plant_substep_s): at most 0.25 s, and
#: at least 1 ms (a choice: 2000 sub-steps per 2 s sample, 12.5 times finer than the 0.0125 s
#: reference solution; a slip of the exponent below it, e.g. 1e-4 s, would give the plant a
#: thousand times the sub-steps of the default 0.1 s; below 1e-9 s the compiled driver could
#: not count them, MAX_SUBSTEPS in mcttool.plant.simulator).
PLANT_SUBSTEP_RANGE_S = (0.001, 0.25)
#: What the plant may be given of the current (StudyConfig.plant_environment).
PLANT_ENVIRONMENTS = ("profile", "linear")


@dataclass(frozen=True)
class StudyConfig:
    """What a study runs (every field can be set from a scenario TOML file).

    Attributes
    ----------
    hours : float
        Length of each run, h (multiple of the planning step, 1 h).
    day : int or None
        Held-out day of the fields the runs start on (00:00): for 24 h runs days 40-54 of the
        Florida Current sections and 21-28 of the separable fields (a shorter run may also start
        on day 55 or 29, the last day of its record). None (default): the first held-out day of
        the embedded profiles (day 1 for data files only: their GP trains on day 0).
    profiles : tuple of str
        Embedded fields (``"summer"``, ``"winter"``: the Florida Current sections; ``"low"``,
        ``"high"``: the separable fields), a registered field, or a profile of ``data``.
    planners : tuple of str
        Registered planners (:data:`mcttool.registry.PLANNERS`: ``dqn``, ``fixed_50m``,
        ``fixed_40m``, ``oracle``, ``rh_dp``, ``greedy``, ``sample_dp``) or
        ``"package.module:attr"``;
        ``fixed_50m`` is the baseline the gains are relative to, ``oracle`` the upper bound.
    forecaster : str
        A registered forecaster (``"gp"``, fitted on the training days, ``"gp_uv"``, one GP per
        velocity component, ``"noisy_truth"``, ``"persistence"``) or ``"package.module:attr"``.
    noise_fraction : float
        Error of the noisy-truth forecaster.
    seed : int
        Seed of the sensor noise, the sea-state series and its waves, the turbulence (each
        its own stream of it, :mod:`mcttool.random_streams`) and the noisy-truth forecaster,
        >= 0. ``sample_dp`` takes its own ``[options.sample_dp] seed`` (default 0).
    start_depth_m : float
        Start depth, m.
    model : str or None
        DQN zip (default: the shipped one).
    truth_lowpass_s : float or None
        The current that drives the plant (and that the oracle knows): None or 0 (default) =
        the raw 10-minute ensembles of the record, what a real turbine meets; a width in s = the
        record with a centred running mean of that width (3600: the paper's processing of its
        ADCP record, P1 §9.4). The forecaster and the DQN always see the raw ensembles, as
        measured.
    solver : str
        QP back-end of the MPC (:class:`mcttool.control.mpc.MPCSettings` ``solver``).
    jobs : int or None
        Worker processes (one profile each); None = the machine's cores.
    data : dict or None
        ``{profile: path}``: a current-field NetCDF (:meth:`mcttool.ocean.CurrentField.
        to_netcdf` layout, e.g. from ``mcttool ocean qc`` on your ADCP files) replacing the
        embedded field of that profile; a profile named here may be any label. The GP trains on
        the days before ``day``, so ``day`` must be >= 1.
    start_hour : float
        Hour of ``day`` the runs start at, h in [0, 24).
    mpc : dict or None
        Overrides of the tracking MPC's settings (:class:`mcttool.control.mpc.MPCSettings`
        fields, e.g. ``r_delta``, ``q_term``, ``N``, ``depth_rate_max``, ``Ts``).
    controller : str
        A registered controller (``"tracking"``: Kalman + MPC) or ``"package.module:attr"``.
    options : dict or None
        ``{name: {key: value}}``: keyword options of a named planner, forecaster, controller
        or field factory (:mod:`mcttool.registry`), or of the run's ``supervisor``
        (:class:`~mcttool.sim.supervisor.SupervisorSettings` fields), ``turbulence``
        (``intensity``) or ``depth_floor`` (``table``, a response-table file). A name that
        is none of these is refused, as is a key those three do not take.
    current_direction : bool
        The field's direction reaches the plant (True), or the current flows along the
        mooring axis at every time and depth (False).
    sea_state : str
        The waves (:mod:`mcttool.sim.sea_states`): ``"series"`` (default, a seeded H_s series
        in the record's 0.8-5.0 m), ``"calm"``, ``"normal"``, ``"low_current"``, ``"irma"``.
    turbulence : bool
        Add the turbulence of the reference's spectrum that the field's ensembles average out
        (and their interpolation between samples) at the turbine
        (:class:`mcttool.sim.environment.Turbulence`) to the field's profile, at the level of
        the sections' ensembles (TI 0.135, :func:`mcttool.sim.run.turbulence_options`); the
        depth floor then comes from the turbulent response table. Default off: in it the
        heading swings beyond +-6 deg, which no actuator can stop (docs/performance.md).
        ``[options.turbulence] intensity = 0.37`` sets another total intensity over
        1/3600-10 Hz (0.37: the reference's simulation setting); with
        ``depth_floor`` in a sea that level needs a response table made at it
        (``[options.depth_floor] table``), as only the 0.135 one ships.
    supervisor : bool
        Wrap the controller in :class:`mcttool.sim.supervisor.Supervisor` (depth 35-205 m,
        pitch +-6 deg).
    depth_floor : bool
        Planned targets are lowered to the depth floor the shipped response table gives for the
        sea state at each planning step (:mod:`mcttool.sim.response`).
    plant_substep_s : float
        Sub-step of the lumped-cable plant's ROS2 integrator, s, in [0.001, 0.25]
        (:data:`PLANT_SUBSTEP_RANGE_S`; default 0.1: in the 5 m sea at 40 m its depth differs
        from a 0.0125 s solution by < 1 cm and its pitch by < 0.01 deg over 10 min, below the
        depth sensor's 5 cm noise;
        docs/performance.md; the plant's own default is 0.05 s).
    anticipate : bool
        The supervisor reads the run's forecaster (the planner's) at the turbine's depth and
        moves the tanks ahead of a forecast change of the current (its ``anticipate``
        action); off: it acts on the depth and pitch only.
    plant_environment : str
        What the plant is given of the current: ``"profile"`` (default) the field's speed and
        direction at every load point's depth, with the waves and turbulence; ``"linear"``
        the paper's ``[U_c, dU_dz, chi_c]`` at the turbine, a line through the profile there
        (:class:`mcttool.sim.environment.FieldEnvironment`), which carries neither, so it
        needs ``sea_state = "calm"`` and no turbulence.
    """

    hours: float = 24.0
    day: int | None = None
    profiles: tuple = PROFILES
    planners: tuple = DEFAULT_PLANNERS
    forecaster: str = "gp"
    noise_fraction: float = 0.05
    seed: int = 0
    start_depth_m: float = 50.0
    model: str | None = None
    truth_lowpass_s: float | None = None
    solver: str = "proxsuite"
    jobs: int | None = None
    data: dict | None = None
    start_hour: float = 0.0
    mpc: dict | None = None
    controller: str = "tracking"
    options: dict | None = None
    current_direction: bool = True
    sea_state: str = "series"
    turbulence: bool = False
    supervisor: bool = True
    depth_floor: bool = True
    plant_substep_s: float = 0.1
    anticipate: bool = True
    plant_environment: str = "profile"

    def options_for(self, name: str) -> dict:
        """Keyword options of the part ``name`` (the ``[options.NAME]`` table)."""
        return dict((self.options or {}).get(name, {}))

    def forecaster_options(self) -> dict:
        """Options of the forecaster (the noisy-truth one also gets ``noise_fraction``)."""
        opts = self.options_for(self.forecaster)
        if self.forecaster == "noisy_truth":
            opts.setdefault("noise_fraction", self.noise_fraction)
        return opts

    def planner_options(self, name: str) -> dict:
        """Options of planner ``name`` (the DQN also gets the configured ``model``)."""
        opts = self.options_for(name)
        if name == "dqn" and self.model:
            opts.setdefault("model", self.model)
        return opts

    def __post_init__(self) -> None:
        from mcttool.config_io import check_types

        typed = check_types({f.name: getattr(self, f.name) for f in dataclasses.fields(self)},
                            StudyConfig, "scenario")
        for name, value in typed.items():
            object.__setattr__(self, name, value)
        data = dict(self.data or {})
        for profile, path in data.items():
            if not isinstance(path, (str, Path)):
                raise ValueError(f"scenario: data.{profile} = {path!r} must be a file name")
            if Path(path).is_dir():
                raise ValueError(f"data file {path!r} of profile {profile!r} is a folder; give "
                                 "a current-field NetCDF file")
            if not Path(path).is_file():
                raise ValueError(f"data file {path!r} of profile {profile!r} does not exist")
        if not self.profiles:
            raise ValueError("profiles is empty: name at least one profile")
        for p in self.profiles:
            if p not in registry.FIELDS and p not in data:
                raise ValueError(f"profile {p!r} is not one of {registry.FIELDS.names()}, has no "
                                 "data file and is not an import path 'package.module:attr'")
        embedded = [p for p in self.profiles if p in EMBEDDED and p not in data]
        if self.day is None:
            firsts = {p: _held_out_days(p, self.hours)[:1] for p in embedded}
            days = sorted({d for f in firsts.values() for d in f})
            if len(days) > 1:
                raise ValueError(f"profiles {embedded} have different first held-out days "
                                 f"{firsts}: give day")
            object.__setattr__(self, "day", days[0] if days else 1)
        for p in embedded:
            if self.day not in _held_out_days(p, self.hours):
                raise ValueError(f"day {self.day} is not a held-out day of the embedded field "
                                 f"{p!r}: {list(_held_out_days(p, self.hours))} for {self.hours} h")
        if not isinstance(self.day, int) or self.day < 1:
            raise ValueError(f"day {self.day!r} must be an integer >= 1 (the GP trains on the "
                             "days before it)")
        if not 0.0 <= self.start_hour < 24.0:
            raise ValueError(f"start_hour = {self.start_hour} must be in [0, 24) h")
        if self.mpc:
            _check_mpc_overrides(self.mpc)
        if not self.planners:
            raise ValueError("planners is empty: name at least one planner")
        for p in self.planners:
            registry.PLANNERS.check(p)
        registry.FORECASTERS.check(self.forecaster)
        registry.CONTROLLERS.check(self.controller)
        if self.options is not None and not all(isinstance(v, dict)
                                                for v in self.options.values()):
            raise ValueError(f"options must be a table of tables {{name: {{key: value}}}}, got "
                             f"{self.options!r}")
        self._check_options(data)
        if self.truth_lowpass_s == 0:   # TOML has no null: 0 asks for the raw ensembles
            object.__setattr__(self, "truth_lowpass_s", None)
        if self.truth_lowpass_s is not None and not 0 < self.truth_lowpass_s <= 6 * 3600:
            raise ValueError(f"truth_lowpass_s = {self.truth_lowpass_s} s must be in (0, 21600] "
                             "or 0 (the raw ensembles)")
        if self.jobs is not None and not (isinstance(self.jobs, int) and self.jobs >= 1):
            raise ValueError(f"jobs = {self.jobs!r} must be a positive integer (or absent)")
        if self.solver not in ("proxsuite", "daqp"):
            raise ValueError(f"solver {self.solver!r} must be 'proxsuite' or 'daqp'")
        if not 0 < self.hours <= 48:
            raise ValueError(f"hours = {self.hours} must be in (0, 48]")
        if not PLANT_SUBSTEP_RANGE_S[0] <= self.plant_substep_s <= PLANT_SUBSTEP_RANGE_S[1]:
            raise ValueError(f"plant_substep_s = {self.plant_substep_s} s must be in "
                             f"[{PLANT_SUBSTEP_RANGE_S[0]:g}, {PLANT_SUBSTEP_RANGE_S[1]:g}] s")
        self._check_ranges()
        from mcttool.sim.sea_states import SEA_STATE_NAMES

        if self.sea_state not in SEA_STATE_NAMES:
            raise ValueError(f"sea_state {self.sea_state!r} is not one of "
                             f"{', '.join(SEA_STATE_NAMES)}")
        if self.plant_environment not in PLANT_ENVIRONMENTS:
            raise ValueError(f"plant_environment {self.plant_environment!r} is not one of "
                             f"{', '.join(PLANT_ENVIRONMENTS)}")
        if self.plant_environment == "linear" and (self.sea_state != "calm" or self.turbulence):
            raise ValueError(f"plant_environment 'linear' carries no waves or turbulence: it "
                             f"needs sea_state = 'calm' (got {self.sea_state!r}) and turbulence "
                             f"= false (got {str(self.turbulence).lower()})")
        for profile, path in data.items():
            _check_data_record(path, profile, self)

    def _check_options(self, data: dict) -> None:
        """Every ``[options.NAME]`` table names a part or one of :data:`RUN_OPTIONS`, and those
        hold what the run takes (a misspelt name would be ignored, a wrong key fail every run).

        Names are checked against every registered part, not only this study's: a sweep's base
        scenario configures the parts of all its runs, each run naming one planner.
        """
        from mcttool.config_io import check_types, check_value
        from mcttool.sim.environment import Turbulence
        from mcttool.sim.supervisor import SupervisorSettings

        known = {*RUN_OPTIONS, *data, *registry.PLANNERS.names(), *registry.FORECASTERS.names(),
                 *registry.CONTROLLERS.names(), *registry.FIELDS.names()}
        for name in self.options or {}:
            if name not in known and not registry.is_import_path(name):
                raise ValueError(f"[options.{name}] names no part: not one of {sorted(known)} "
                                 "and not an import path 'package.module:attr'")
            for reg in self._registries_of(name, data):
                reg.check_options(name, self.options_for(name))
        keys = {"supervisor": [f.name for f in dataclasses.fields(SupervisorSettings)],
                "turbulence": ["intensity"], "depth_floor": ["table"]}
        for name, allowed in keys.items():
            unknown = sorted(set(self.options_for(name)) - set(allowed))
            if unknown:
                raise ValueError(f"[options.{name}] key(s) {unknown} not among {allowed}")
        supervisor = self.options_for("supervisor")
        SupervisorSettings(**check_types(supervisor, SupervisorSettings, "[options.supervisor]"))
        turbulence = self.options_for("turbulence")
        if "intensity" in turbulence:
            ti = turbulence["intensity"]
            Turbulence(0, 0.25, check_value(ti, "float", f"[options.turbulence]: intensity = "
                                                        f"{ti!r}"))      # 0.25 Hz: Ts = 2 s
        table = self.options_for("depth_floor").get("table")
        if table is not None and not (isinstance(table, str) and Path(table).is_file()):
            raise ValueError(f"[options.depth_floor]: table = {table!r}: no such response-table "
                             "file")
        if self.depth_floor and self.sea_state != "calm":
            # the table every run's depth floor reads (run_one: DepthFloor.for_ocean): read it
            # now, so that a missing or wrong one fails here rather than in every run
            from mcttool.sim.response import DepthFloor, TURBULENCE_TABLE_TI

            ti = turbulence.get("intensity", TURBULENCE_TABLE_TI) if self.turbulence else None
            try:
                DepthFloor.for_ocean(None, ti, table)
            except (OSError, ValueError) as exc:
                raise ValueError(f"depth_floor: {exc}") from None

    def _registries_of(self, name: str, data: dict) -> list:
        """The registries whose part ``name`` is: a registered name in each that has it, an
        import path in the roles this study gives it (a data profile in none)."""
        if name in data:
            return []
        if not registry.is_import_path(name):
            return [r for r in (registry.PLANNERS, registry.FORECASTERS, registry.CONTROLLERS,
                                registry.FIELDS) if name in r.names()]
        roles = ((registry.PLANNERS, name in self.planners),
                 (registry.FORECASTERS, name == self.forecaster),
                 (registry.CONTROLLERS, name == self.controller),
                 (registry.FIELDS, name in self.profiles))
        return [r for r, used in roles if used]

    def _check_ranges(self) -> None:
        """Ranges of the settings the checks above leave open (before any work starts)."""
        if not 0.0 <= self.noise_fraction < 1.0:
            raise ValueError(f"noise_fraction = {self.noise_fraction} must be in [0, 1)")
        if self.seed < 0:
            raise ValueError(f"seed = {self.seed} must be >= 0")
        column = _reference_turbine()
        if not column.R_rotor <= self.start_depth_m <= column.z_anchor - column.R_rotor:
            raise ValueError(f"start_depth_m = {self.start_depth_m} m must be in "
                             f"[{column.R_rotor:g}, {column.z_anchor - column.R_rotor:g}] m (the "
                             "rotor inside the water column)")
        if self.model is not None and not Path(self.model).is_file():
            raise ValueError(f"model = {self.model!r}: no such DQN model file")
        for key in ("profiles", "planners"):
            values = getattr(self, key)
            if len(set(values)) != len(values):
                raise ValueError(f"{key} = {list(values)} names one twice")


@functools.lru_cache(maxsize=1)
def _reference_turbine():
    """The shipped parameter set (its rotor radius and seabed bound the start depth)."""
    from mcttool.params import Params

    return Params.preset()


def _check_data_record(path, profile: str, config: "StudyConfig") -> None:
    """Refuse, before any work starts, a data file that cannot be read as a current field or
    is too short for the runs (the run-time check :func:`mcttool.ocean.coverage.check_run_length`)."""
    from mcttool.ocean import coverage

    field = _record(str(path), Path(path).stat().st_mtime_ns)
    try:
        coverage.check_run_length(field, config.day * 86400.0 + config.start_hour * 3600.0,
                                  config.hours, config.truth_lowpass_s)
    except ValueError as exc:
        raise ValueError(f"data file {path} of profile {profile!r}: {exc} (day, start_hour, "
                         "hours and truth_lowpass_s of the scenario)") from None


@functools.lru_cache(maxsize=8)
def _record(path: str, mtime_ns: int):
    """A current-field NetCDF, read once per file version."""
    from mcttool.cli_util import reading
    from mcttool.ocean import CurrentField

    with reading(path, "data file"):
        return CurrentField.from_netcdf(path)


@functools.lru_cache(maxsize=None)
def _held_out_days(profile: str, hours: float) -> tuple[int, ...]:
    """Held-out days of an embedded field on which a run of ``hours`` fits."""
    from mcttool.planning.data import held_out_days, load_default_speed_fields

    return tuple(held_out_days(load_default_speed_fields((profile,))[profile], hours))


def _check_mpc_overrides(mpc: dict) -> None:
    """Validate MPC overrides now (a wrong key or value names itself before any run)."""
    from mcttool.config_io import check_types
    from mcttool.control.mpc import MPCSettings

    fixed = {"u_eq", "x_eq", "tau_reference", "solver"}
    allowed = {f.name for f in dataclasses.fields(MPCSettings)} - fixed
    for key in mpc:
        if key not in allowed:
            raise ValueError(f"mpc setting {key!r} is not one of {sorted(allowed)}")
    check_types(mpc, MPCSettings, "mpc")
    try:
        MPCSettings(u_eq=(0.5, 0.5, -2.0e5), **mpc)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"mpc settings {mpc}: {exc}") from exc


def load_config(path: str | Path | None = None, **overrides) -> StudyConfig:
    """A study configuration from a TOML scenario file (keys = StudyConfig fields).

    Every value is checked by type and range before any work starts; an error names the file,
    the key and the value.
    """
    from mcttool.config_io import check_types, load_toml_table

    data: dict = {}
    where = "scenario"
    if path is not None:
        where = f"scenario file {path}"
        data = load_toml_table(path, "study", {f.name for f in dataclasses.fields(StudyConfig)},
                               "scenario file")
    data.update({k: v for k, v in overrides.items() if v is not None})
    for k in ("mpc", "data", "options"):
        if k in data and not isinstance(data[k], dict):
            raise ValueError(f"scenario key {k!r} must be a table, got {data[k]!r}")
    data = check_types(data, StudyConfig, where)
    try:
        return StudyConfig(**data)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}" if path is not None else str(exc)) from exc


def run_profile(config: StudyConfig, profile: str, params=None, report=None,
                on_run=None) -> dict:
    """Offline phase and every planner's online run for one profile (one worker's task).

    ``report(kind, *args)`` receives ``("msg", text)`` and ``("step", key, done, total)``
    (progress, in the process that runs the profile).

    Returns
    -------
    dict
        ``{planner: xarray.Dataset | {"error": str}}`` plus ``"forecaster_wall_s"``.
    """
    from mcttool.sim.run import RunParts, run_one

    say = report or (lambda *_a: None)
    parts = RunParts(config, params)
    say("msg", f"{profile}: fitting the {config.forecaster} forecaster")
    try:
        parts.forecaster(profile)
    except (RuntimeError, ValueError) as exc:
        # the profile's field or forecaster is wrong: every run of it fails with that message
        say("msg", f"{profile}: FAILED: {exc}")
        return {"forecaster_wall_s": float("nan"),
                **{name: {"error": str(exc)} for name in config.planners}}
    out: dict = {"forecaster_wall_s": parts.forecaster_wall_s[profile]}
    say("msg", f"{profile}: forecaster ready ({out['forecaster_wall_s']:.0f} s)")
    for name in config.planners:
        key = f"{profile}/{name}"
        try:
            ds = run_one(config, profile, name, parts=parts,
                         on_step=lambda d, n, k=key: say("step", k, d, n))
        except (RuntimeError, ValueError) as exc:
            # a failed run is reported in the summary (and by the exit code), not dropped
            out[name] = {"error": str(exc)}
            say("msg", f"{key}: FAILED: {exc}")
            continue
        out[name] = ds
        if on_run is not None:      # in this process: keep the run on disk at once
            on_run(profile, name, ds)
        say("msg", f"{key}: {energy_metrics(ds)['energy_kwh']:.1f} kWh net "
                   f"({ds.attrs['wall_s']:.0f} s)")
    return out


def run_study(config: StudyConfig, out_dir: str | Path, progress=None, params=None,
              bars: bool = False, force: bool = False) -> dict:
    """Run every (profile, planner) of ``config`` and write the study folder.

    Writes ``results.nc``, ``summary.json``, the figures, ``scene.html``, ``report.html`` and
    the runs ``runs/{profile}_{planner}.nc`` (see the module docstring), staged beside
    ``out_dir`` and moved into place only when every run succeeded
    (:class:`mcttool.sim.outdir.StudyOutput`): a failed or interrupted study leaves ``out_dir``
    as it was and its finished runs in ``<out_dir>.partial``. A run whose configuration hash
    matches a run there or in the previous study in ``out_dir`` is reused, not run again. The
    profiles run in parallel on Dask workers (``config.jobs``,
    :func:`mcttool.sim.executor.map_tasks`). ``params`` (a :class:`mcttool.params.Params`)
    sets both the plant and the controller's model (default ``Params()``); the controller
    decides the control structure (the paper's runs the generator law in the plant).

    Parameters
    ----------
    progress : callable, optional
        Receives progress lines (None: silent).
    bars : bool
        Show tqdm progress bars (one per run) on stderr when the profiles run in this process.
    force : bool
        Write into a non-empty ``out_dir`` that is not an mcttool study (its files are kept).

    Returns
    -------
    dict
        The summary (also ``summary.json``); ``"output"`` is the folder it is in, ``out_dir``
        or, when runs failed, the staging folder.

    Raises
    ------
    mcttool.sim.outdir.OutputFolderError
        ``out_dir`` is a file, or a non-empty folder that is not a study (without ``force``).
    ValueError
        Before anything is written: a profile's field that does not cover the depths or the
        hours of its runs (:func:`mcttool.sim.run.check_fields`), or a part registered in this
        process only when the profiles run on Dask workers.
    """
    from mcttool.sim.outdir import StudyOutput, run_config_hash
    from mcttool.sim.run import check_fields

    jobs = min(config.jobs or os.cpu_count() or 1, len(config.profiles))
    if jobs > 1:        # before anything is staged
        registry.check_reachable(_named_parts(config), f"Dask workers (jobs = {jobs})")
    # every profile's field here, before anything is staged: a field short of its runs'
    # depths or hours fails in a second, not in a worker after the other profiles' runs
    check_fields(config, params)
    wall0 = time.perf_counter()
    hashes = {f"{p}/{n}": run_config_hash(config, p, n, params)
              for p in config.profiles for n in config.planners}
    study_hash = hashlib.sha256(json.dumps(hashes, sort_keys=True).encode()).hexdigest()[:16]
    with StudyOutput(out_dir, study_hash, force=force) as staged:
        results = _execute_missing(config, staged, hashes, params, progress, bars)
        summary = _write_outputs(config, staged.dir, results, progress, wall0)
        summary["resumed_runs"] = sorted(staged.reused)
        if summary["failed_runs"]:
            summary["output"] = str(staged.dir)
        else:
            summary["output"] = str(out_dir)
            _write_summary(staged.dir, summary)
            staged.commit(keep_runs=set(hashes))
            return summary
        _write_summary(staged.dir, summary)
    return summary


def _execute_missing(config: StudyConfig, staged, hashes: dict, params, progress,
                     bars: bool) -> dict:
    """Run the (profile, planner) pairs not already staged; ``{profile: {planner: result}}``."""
    missing = {p: tuple(n for n in config.planners if not staged.has_run(f"{p}/{n}",
                                                                        hashes[f"{p}/{n}"]))
               for p in config.profiles}
    results: dict = {p: {"forecaster_wall_s": None} for p in config.profiles}
    for p in config.profiles:
        for n in config.planners:
            if n not in missing[p]:
                results[p][n] = xr.load_dataset(staged.run_path(p, n))
    # profiles that miss the same planners run together (one _execute, in parallel)
    groups: dict = {}
    for p, names in missing.items():
        if names:
            groups.setdefault(names, []).append(p)
    for names, profiles in groups.items():
        for p in profiles:
            for n in names:
                staged.begin_run(f"{p}/{n}", hashes[f"{p}/{n}"], staged.run_path(p, n))
        sub = dataclasses.replace(config, profiles=tuple(profiles), planners=names)
        written: set = set()

        def keep(p, n, ds):
            # the client writes every file: a remote cluster needs no shared disk
            path = staged.run_path(p, n)
            path.parent.mkdir(parents=True, exist_ok=True)
            ds.to_netcdf(path)
            staged.finish_run(f"{p}/{n}")
            written.add(f"{p}/{n}")

        done = _execute(sub, params, _Progress(progress, bars), on_run=keep)
        for p in profiles:
            for n in names:
                res = done[p].get(n, {"error": "no result"})
                if isinstance(res, xr.Dataset):
                    if f"{p}/{n}" not in written:
                        keep(p, n, res)
                else:
                    staged.drop_run(f"{p}/{n}")
                results[p][n] = res
            results[p]["forecaster_wall_s"] = done[p]["forecaster_wall_s"]
    return results


def _write_outputs(config: StudyConfig, out: Path, results: dict, progress, wall0: float) -> dict:
    """results.nc, the figures, the scene and the report of the finished runs; the summary."""
    runs: dict = {}
    summary: dict = {"config": dataclasses.asdict(config), "profiles": {}}
    failed = 0
    for profile in config.profiles:
        res = results[profile]
        runs[profile] = {n: r for n, r in res.items() if isinstance(r, xr.Dataset)}
        summary["profiles"][profile] = _profile_summary(runs[profile])
        for name, r in res.items():
            if isinstance(r, dict) and "error" in r:
                summary["profiles"][profile][name] = {"error": r["error"]}
                failed += 1
        summary.setdefault("forecaster_wall_s", {})[profile] = res["forecaster_wall_s"]
    summary["failed_runs"] = failed
    summary["runs_wall_s"] = time.perf_counter() - wall0
    if any(runs.values()):
        combined = _combine({p: r for p, r in runs.items() if r})
        combined.to_netcdf(out / "results.nc", encoding={
            v: {"zlib": True, "complevel": 1, "shuffle": True} for v in combined.data_vars})
        _outputs(out, combined, summary, progress)
    summary["wall_s"] = time.perf_counter() - wall0
    if any(runs.values()):
        from mcttool.sim.report import write_report
        write_report(out, summary)
    return summary


def _write_summary(out: Path, summary: dict) -> None:
    (out / "summary.json").write_text(json_text(summary, default=float))


def _outputs(out: Path, combined: xr.Dataset, summary: dict, progress) -> None:
    """Figures and the scene of the combined results (what ``results.nc`` holds)."""
    from mcttool.viz.study_figures import study_figures

    say = progress or (lambda _m: None)
    paths = study_figures(combined, out)
    summary["figures"] = [p.name for p in paths]
    say(f"figures: {', '.join(summary['figures'])}")
    summary["scene"] = _write_scene(out, combined)
    say(f"scene: {summary['scene']['file']} ({summary['scene']['run']})")


def _write_scene(out: Path, ds: xr.Dataset) -> dict:
    """``scene.html``: the first profile's DQN run (else the first run that ran), 24 h in 60 s."""
    from mcttool.viz.scene import write_scene

    pairs = [(str(p), str(n)) for p in ds["profile"].values for n in ds["planner"].values]
    pairs.sort(key=lambda pn: pn[1] != "dqn")          # the DQN first, profile order kept
    for profile, planner in pairs:
        run = ds.sel(profile=profile, planner=planner)
        if np.isfinite(run["z"].values).all():
            break
    keep = [v for v in run.data_vars if run[v].dims == ("time",)]
    info = write_scene(out / "scene.html", run[keep], time_compression=24 * 3600.0 / 60.0
                       if ds.attrs.get("hours", 24) >= 24 else None)
    return {"file": "scene.html", "run": f"{profile}/{planner}",
            "bytes": (out / "scene.html").stat().st_size, "keyframes": info.n_keyframes,
            "playback_s": info.duration}


class _Progress:
    """Progress lines and per-run tqdm bars in the parent process."""

    def __init__(self, lines, bars: bool):
        self.lines = lines
        self.bars = {} if bars else None

    def __call__(self, kind, *args):
        if kind == "msg":
            if self.bars is not None:
                from tqdm import tqdm
                tqdm.write(args[0], file=sys.stderr)
            elif self.lines:
                self.lines(args[0])
        elif kind == "step" and self.bars is not None:
            key, done, total = args
            bar = self.bars.get(key)
            if bar is None:
                from tqdm import tqdm
                bar = self.bars[key] = tqdm(total=total, desc=f"{key:<16}", unit="step",
                                            file=sys.stderr, leave=True, mininterval=0.5,
                                            position=len(self.bars))
            bar.update(done - bar.n)
            if done == total:
                bar.refresh()

    def close(self):
        for bar in (self.bars or {}).values():
            bar.close()


def _execute(config: StudyConfig, params, report: _Progress, on_run=None) -> dict:
    """Run the profiles: here (one job) or one Dask task per profile."""
    from mcttool.sim.executor import map_tasks

    jobs = min(config.jobs or os.cpu_count() or 1, len(config.profiles))
    profiles = list(config.profiles)

    def done(i, result):
        if jobs > 1:
            report("msg", f"{profiles[i]}: done" if isinstance(result, dict)
                   else f"{profiles[i]}: FAILED: {result}")

    try:
        serial = jobs <= 1
        args = [(config, p, params, report if serial else None, on_run if serial else None)
                for p in profiles]
        results = map_tasks(run_profile, args, jobs=jobs, on_result=done)
    finally:
        report.close()
    return {p: _profile_result(config, r) for p, r in zip(profiles, results)}


def _named_parts(config: StudyConfig) -> list:
    """Every ``(registry, name)`` the configuration names."""
    return ([(registry.PLANNERS, n) for n in config.planners]
            + [(registry.FIELDS, p) for p in config.profiles if p not in (config.data or {})]
            + [(registry.FORECASTERS, config.forecaster), (registry.CONTROLLERS, config.controller)])


def _profile_result(config: StudyConfig, result) -> dict:
    """A profile's result; an unexpected exception fails that profile's runs, not the study."""
    if isinstance(result, dict):
        return result
    msg = f"worker failed: {type(result).__name__}: {result}"
    return {"forecaster_wall_s": float("nan"), **{name: {"error": msg} for name in config.planners}}


def _profile_summary(runs: dict) -> dict:
    rows = {name: energy_metrics(ds) for name, ds in runs.items()}
    for name, ds in runs.items():
        rows[name]["planning_model_kwh"] = float(ds.attrs["planning_model_kwh"])
    base = rows.get("fixed_50m", {}).get("energy_kwh")
    best = rows.get("oracle", {}).get("energy_kwh")
    plan_base = rows.get("fixed_50m", {}).get("planning_model_kwh")
    for name, row in rows.items():
        if base:
            row["energy_gain_percent"] = 100.0 * (row["energy_kwh"] - base) / base
        if plan_base:
            # the same planned path priced by the planning model: the planner-only gain
            row["planning_model_gain_percent"] = (100.0 * (row["planning_model_kwh"] - plan_base)
                                                  / plan_base)
        if base is not None and best is not None and best != base:
            row["oracle_fraction"] = (row["energy_kwh"] - base) / (best - base)
        else:
            row["oracle_fraction"] = None
    return rows


def _combine(runs: dict) -> xr.Dataset:
    """Stack every run on ``profile`` and ``planner`` dimensions (same times, same layout)."""
    per_profile = []
    for profile, by_planner in runs.items():
        names = list(by_planner)
        stacked = xr.concat([by_planner[n].drop_attrs() for n in names],
                            dim=xr.DataArray(names, dims="planner", name="planner"))
        per_profile.append(stacked)
    # a planner that failed on one profile is NaN there (outer join on the planner axis)
    ds = xr.concat(per_profile, dim=xr.DataArray(list(runs), dims="profile", name="profile"),
                   join="outer")
    first = next(iter(next(iter(runs.values())).values()))
    for var in ds.data_vars:
        ds[var].attrs.update(first[var].attrs)
    per_run = ("wall_s", "cpu_s", "qp_failures", "constraint_violations", "inputs_clipped",
               "planning_model_kwh", "psi_eq", "qp_cold_retries", "est_predict_only",
               "est_missing", "est_out_of_range", "est_gated", "supervisor_interventions",
               "supervisor_descend", "supervisor_ascend", "supervisor_pitch",
               "supervisor_anticipate")
    labels = ("label", "profile", "planner", "u_prev0", "supervisor_log")
    keep = {k: v for k, v in first.attrs.items() if k not in per_run + labels}
    ds.attrs.update(keep)
    ds.attrs["conventions"] = "CF-1.8"
    planners = list(ds["planner"].values)
    for key in per_run:
        arr = np.array([[runs[p][n].attrs.get(key, 0) if n in runs[p] else np.nan
                         for n in planners]
                        for p in runs], dtype=float)
        ds[key] = (("profile", "planner"), arr)
    return ds
