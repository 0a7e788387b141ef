"""One integrated run: a planner, a forecaster and a controller on the plant in a true field.

:func:`run_one` is the only place a study or a sweep run is assembled (paper Fig. 2): the raw
field of a profile (what the forecaster may see), the true field that drives the plant (the raw
field, or its running mean), the forecaster fitted on the days before the run, the planner and
the controller named by the configuration (registered names or ``"package.module:attr"``, see
:mod:`mcttool.registry`), and the plant with the lumped cable, started trimmed at the start
depth in the current there. :class:`RunParts` keeps what several runs share (fields, fitted
forecasters, the controller and the plant) so a profile's planners reuse one GP fit.
"""

from __future__ import annotations

import json
import time

import numpy as np
import xarray as xr

from mcttool import registry
from mcttool.config_io import check_real
from mcttool.sim.loop import LoopRun, PlannerReference, run_loop

__all__ = ["RunParts", "RUN_ONLY_FIELDS", "run_one", "planning_model_kwh", "check_record",
           "ocean_environment", "as_speed_field", "check_field_covers", "check_fields"]

#: Depth margin beyond the planning range that a record driving the plant must cover, m (the
#: supervisor's 35-205 m band about the planners' 40-200 m).
BAND_MARGIN_M = 5.0


#: :class:`~mcttool.sim.study.StudyConfig` fields the parts of :class:`RunParts` do not depend
#: on, so runs that differ only in them may share one ``RunParts`` (and one GP fit): the run's
#: length, start and sea, read by :func:`run_one` from the run's own configuration. ``hours``
#: and ``start_hour`` are also read by :meth:`RunParts.field`, for its coverage check only,
#: which :func:`check_fields` makes for every run's configuration before a study or a sweep
#: starts. Every other field is in :meth:`RunParts.key`, so a field added to StudyConfig is
#: in the key unless it is named here.
RUN_ONLY_FIELDS = frozenset({"hours", "start_hour", "start_depth_m", "planners", "jobs",
                             "sea_state", "turbulence", "depth_floor", "anticipate"})


class RunParts:
    """The parts of a configuration's runs, built once per process and reused.

    Parameters
    ----------
    config : mcttool.sim.study.StudyConfig
    params : mcttool.params.Params, optional
        The turbine of the plant and of the controller's model (default ``Params()``).
    """

    @staticmethod
    def key(config, params=None) -> str:
        """Key under which runs of ``config`` and ``params`` may share their parts: every
        StudyConfig field but :data:`RUN_ONLY_FIELDS`, and the turbine (JSON text)."""
        import dataclasses

        fields = {f.name: getattr(config, f.name) for f in dataclasses.fields(config)
                  if f.name not in RUN_ONLY_FIELDS}
        return json.dumps([fields, None if params is None else params.to_dict()],
                          sort_keys=True, default=str)

    def __init__(self, config, params=None):
        from mcttool.params import Params

        self.config = config
        self.params = params if params is not None else Params()
        self._fields: dict = {}
        self._forecasters: dict = {}
        self._controller = None
        self._plant = None
        self.forecaster_wall_s: dict[str, float] = {}

    def field(self, profile: str):
        """The raw field of a profile: its data file, a registered field or an import path.

        A data file is checked first (:mod:`mcttool.ocean.coverage`): every cell of the
        depths the turbine may reach (the planning range widened by 5 m, the supervisor's
        band) finite, the training days before the run's day for a GP, the run's length and
        smoothing window, and the site's latitude for a GP; what is missing is named. A
        registered field or a user's factory must have the field protocol; one that is not a
        :class:`~mcttool.planning.problem.SpeedField` is sampled on its own ``times_s`` x
        ``depths`` into one, and it must cover the depths the turbine may reach and the run.
        """
        if profile not in self._fields:
            self._fields[profile] = _load_field(self.config, profile, self._reach())
        return self._fields[profile]

    def _reach(self) -> tuple[float, float]:
        return _reach_of(self.params)

    def truth(self, profile: str):
        """The field that drives the plant (and that the oracle knows)."""
        f = self.field(profile)
        if not self.config.current_direction:
            f = f.without_direction()
        lowpass = self.config.truth_lowpass_s
        return f if lowpass is None else f.lowpassed(lowpass)

    def forecaster(self, profile: str):
        """The forecaster of a profile, fitted on the days before the run (once)."""
        if profile not in self._forecasters:
            c = self.config
            t = time.perf_counter()
            self._forecasters[profile] = registry.FORECASTERS.build(
                c.forecaster, self.field(profile), seed=c.seed, day=c.day,
                **c.forecaster_options())
            self.forecaster_wall_s[profile] = time.perf_counter() - t
        return self._forecasters[profile]

    def controller(self):
        """The controller (reset by the loop at the start of every run)."""
        if self._controller is None:
            c = self.config
            self._controller = registry.CONTROLLERS.build(
                c.controller, self.params, mpc={**(c.mpc or {}), "solver": c.solver},
                **c.options_for(c.controller))
            if c.supervisor:
                from mcttool.sim.supervisor import Supervisor, SupervisorSettings

                self._controller = Supervisor(self._controller, SupervisorSettings(
                    **c.options_for("supervisor")))
        return self._controller

    def anticipation_forecast(self, profile: str):
        """The forecaster of a profile as the supervisor reads it: the mean speed at the
        turbine's depth (within the depths the record covers)."""
        from mcttool.sim.supervisor import forecast_at_depth

        return forecast_at_depth(self.forecaster(profile), depth_range=self._reach(),
                                 name=self.config.forecaster)

    def plant(self):
        """The lumped-cable plant of the controller's turbine (its control structure)."""
        if self._plant is None:
            from mcttool.plant import Plant
            from mcttool.plant.simulator import IntegratorSettings

            self._plant = Plant(self.controller().trim.params, cable="lumped",
                                integrator=IntegratorSettings("ros2",
                                                              self.config.plant_substep_s))
        return self._plant

    def planner(self, name: str, settings):
        """A new planner ``name`` for the planning ``settings``."""
        return registry.PLANNERS.build(name, settings, **self.config.planner_options(name))


def check_fields(config, params=None, built: dict | None = None,
                 planning: dict | None = None) -> None:
    """Build every profile's field of ``config`` here and check it covers the runs.

    The checks are the runs' own (:meth:`RunParts.field`: :func:`check_record` for a data
    file, :func:`check_field_covers` for a registered or a user's field), made in the calling
    process before any run starts, so a field without the depths or the hours of its runs is
    refused at once instead of failing its runs after the other profiles' runs.

    Parameters
    ----------
    config : mcttool.sim.study.StudyConfig
    params : mcttool.params.Params, optional
        The turbine (its depth range sets the depths a field must cover; default ``Params()``).
    built : dict, optional
        Fields already built by an earlier call, filled in by this one: the configurations of
        a sweep share it, so a field is built once and checked for each run's hours.
    planning : dict, optional
        Overrides of the run's :class:`~mcttool.planning.problem.PlanningSettings` (a planner
        sweep's ``planning.NAME``): its planning step and depth range set what is checked.

    Raises
    ------
    ValueError
        The run's hours are not whole planning steps, or the first profile whose field is
        short of its runs, named with what it covers and what the runs need.
    """
    # the planners plan over the run's hours (run_one: PlanningSettings.for_hours), so the
    # oracle's DP reads the field from the start to the end of the run and no further: the
    # hours the checks below ask for
    settings = _planning_settings(params, planning).for_hours(config.hours)
    if "Ts" in (config.mpc or {}):
        samples_per_plan(config.mpc["Ts"], settings.t_p_s, "mpc.Ts")
    reach = _reach_of(params, planning)
    built = {} if built is None else built
    for profile in config.profiles:
        key = json.dumps([profile, (config.data or {}).get(profile), config.options_for(profile)],
                         sort_keys=True, default=str)
        if key not in built:
            built[key] = _field_source(config, profile)
        _check_source(built[key], profile, config, reach)


def _planning_settings(params, planning: dict | None = None):
    """The planning settings of the turbine ``params`` (None: ``Params()``) with the
    ``planning`` overrides."""
    from mcttool.params import Params
    from mcttool.planning.problem import PlanningSettings

    return PlanningSettings.from_params(params if params is not None else Params(),
                                        **(planning or {}))


def _reach_of(params, planning: dict | None = None) -> tuple[float, float]:
    """Depths a field must cover for the turbine ``params`` (None: ``Params()``) and the
    ``planning`` overrides, m."""
    s = _planning_settings(params, planning)
    return s.z_min_m - BAND_MARGIN_M, s.z_max_m + BAND_MARGIN_M


def _field_source(config, profile: str):
    """``("record", CurrentField)`` of a profile's data file, or ``("field", SpeedField)`` of a
    registered or a user's field (unchecked)."""
    if config.data and profile in config.data:
        from mcttool.ocean import CurrentField

        return "record", CurrentField.from_netcdf(config.data[profile])
    return "field", as_speed_field(registry.FIELDS.build(profile, **config.options_for(profile)),
                                   profile)


def _check_source(source, profile: str, config, reach: tuple[float, float]) -> None:
    kind, obj = source
    if kind == "field":
        check_field_covers(obj, profile, config, reach)
        return
    try:
        check_record(obj, config, reach)
    except ValueError as exc:   # the record's own words; say whose record it is
        raise ValueError(f"data file {config.data[profile]} of profile {profile!r}: "
                         f"{exc}") from None


def _load_field(config, profile: str, reach: tuple[float, float]):
    from mcttool.planning.data import speed_field_from_current_field

    source = _field_source(config, profile)
    _check_source(source, profile, config, reach)
    kind, obj = source
    return speed_field_from_current_field(obj, name=profile) if kind == "record" else obj


def as_speed_field(field, name: str):
    """``field`` as a :class:`~mcttool.planning.problem.SpeedField`: itself if it is one, else
    its ``speed_at`` and ``direction_at`` sampled on its own ``times_s`` x ``depths`` (what the
    planners' step tables, the oracle and the plant's profile read)."""
    from mcttool.planning.problem import SpeedField

    if isinstance(field, SpeedField):
        return field
    t = np.asarray(field.times_s, dtype=float)
    z = np.asarray(field.depths, dtype=float)
    try:
        return SpeedField(t, z, np.asarray(field.speed_at(t, z), dtype=float), name=name,
                          direction=np.asarray(field.direction_at(t, z), dtype=float))
    except ValueError as exc:
        raise ValueError(f"field {name!r}: {exc}") from None


def check_field_covers(field, name: str, config, reach: tuple[float, float]) -> None:
    """Raise ValueError unless ``field`` covers the depths ``reach`` (m) and the run's times."""
    z0, z1 = float(field.depths[0]), float(field.depths[-1])
    if z0 > reach[0] + 1e-6 or z1 < reach[1] - 1e-6:
        raise ValueError(f"field {name!r} covers depths {z0:g}..{z1:g} m; a run needs "
                         f"{reach[0]:g}..{reach[1]:g} m (the planning range and the "
                         f"supervisor's {BAND_MARGIN_M:g} m margin)")
    t0_s = config.day * 86400.0 + config.start_hour * 3600.0
    end_s = t0_s + config.hours * 3600.0
    if t0_s < field.times_s[0] - 1e-6 or end_s > field.times_s[-1] + 1e-6:
        raise ValueError(f"field {name!r} covers {field.times_s[0] / 3600:.4g}.."
                         f"{field.times_s[-1] / 3600:.4g} h; a {config.hours:g} h run from day "
                         f"{config.day} hour {config.start_hour:g} needs {t0_s / 3600:.4g}.."
                         f"{end_s / 3600:.4g} h")
    _check_direction(getattr(field, "direction", None) is not None, config)


def _check_direction(has_direction: bool, config) -> None:
    """The two-component GP fits the east and north velocities: refuse a field without them
    before any run (its fit would fail in every run of the profile)."""
    if config.forecaster == "gp_uv" and not has_direction:
        raise ValueError("the field has no direction (finite east and north velocities at "
                         "every cell); the two-component GP forecaster 'gp_uv' needs it (use "
                         "'gp')")


def check_record(cf, config, reach: tuple[float, float]) -> None:
    """Raise ValueError naming what a user's record lacks for the runs of ``config``."""
    from mcttool.ocean import coverage

    coverage.check_complete(cf, *reach)
    # the runs take every cell of the record (their SpeedField refuses a missing one), not only
    # the planning depths: a cell missing above or below them fails here, named
    coverage.check_complete(cf, float(cf.depths[0]), float(cf.depths[-1]))
    t0_s = config.day * 86400.0 + config.start_hour * 3600.0
    coverage.check_run_length(cf, t0_s, config.hours, config.truth_lowpass_s)
    if config.forecaster in ("gp", "gp_uv"):    # both fit on the days before, at the site
        coverage.check_training_days(cf, 0.0, float(config.day))
        coverage.check_site_latitude(cf)
        coverage.warn_gp_time_scales(cf, float(config.day), horizon_s=config.hours * 3600.0)
    ds = cf.ds      # the direction SpeedField.from_current_field gives the runs
    has_components = "east" in ds and "north" in ds
    missing = (int(np.count_nonzero(~(np.isfinite(ds["east"].values)
                                      & np.isfinite(ds["north"].values))))
               if has_components else 0)
    if missing and config.current_direction:
        # SpeedField.from_current_field keeps a direction only where every cell has one: the
        # runs would drive the plant along the mooring axis without saying so
        raise ValueError(f"the record's east and north velocities are missing at {missing} of "
                         f"{ds['east'].size} cells (its speed is complete), so the runs would "
                         "have no current direction; fill them, or set current_direction = "
                         "false for a current along the mooring axis")
    _check_direction(has_components and not missing, config)


def run_one(config, profile: str, planner: str, *, params=None, parts: RunParts | None = None,
            on_step=None, progress=None) -> xr.Dataset:
    """One closed-loop run of ``planner`` on ``profile`` as ``config`` says.

    Parameters
    ----------
    config : mcttool.sim.study.StudyConfig
        Hours, day and start hour, seeds, forecaster, controller, MPC settings, truth.
    profile : str
        A profile of the configuration (its data file, or a registered field).
    planner : str
        A registered planner or ``"package.module:attr"``.
    params : mcttool.params.Params, optional
        The turbine (ignored when ``parts`` is given: its own).
    parts : RunParts, optional
        Shared parts (fields, forecasters, controller, plant) of several runs.
    on_step, progress : callable, optional
        See :func:`mcttool.sim.loop.run_loop`.

    Returns
    -------
    xarray.Dataset
        The loop's dataset plus the true field over the run (``field_speed`` on
        ``field_time`` x ``field_depth``) and the planned path priced by the planning model
        (attribute ``planning_model_kwh``).
    """
    from mcttool.planning.problem import PlanningSettings
    from mcttool.plant.trim import trim_point

    parts = parts or RunParts(config, params)
    truth = parts.truth(profile)
    controller = parts.controller()
    if hasattr(controller, "use_forecast"):     # a supervisor: its anticipation's forecast
        controller.use_forecast(parts.anticipation_forecast(profile) if config.anticipate
                                else None)
    plant = parts.plant()
    turbine = controller.trim.params
    # the run's own length: the oracle solves its DP over episode_steps and plans no further
    settings = PlanningSettings.from_params(turbine).for_hours(config.hours)
    chosen = parts.planner(planner, settings)
    plan_settings = getattr(chosen, "settings", settings)
    if plan_settings.z_max_m > turbine.max_depth:
        raise ValueError(f"planner {planner!r} plans down to {plan_settings.z_max_m} m; the "
                         f"turbine may go to {turbine.max_depth} m (seabed {turbine.z_anchor} m)")
    t0_s = config.day * 86400.0 + config.start_hour * 3600.0
    duration_s = _whole_plans(config.hours, plan_settings)
    env = ocean_environment(config, truth, turbine.z_anchor, t0_s, duration_s, controller.Ts,
                            plant)
    e0 = env.at_depth(t0_s, config.start_depth_m)
    start = trim_point(e0[0], depth=config.start_depth_m, shear=e0[1], direction=e0[2],
                       params=turbine)
    x0 = plant.expand_state(start.x_eq, start.e_eq, nodes_guess=start.nodes[1:-1].ravel())
    steps_per_plan = samples_per_plan(controller.Ts, plan_settings.t_p_s,
                                      f"controller {config.controller!r} sample time Ts")
    floor = None
    if config.depth_floor and getattr(env, "sea", None) is not None:
        from mcttool.sim.response import DepthFloor

        ti = turbulence_options(config)["intensity"] if config.turbulence else None
        floor = DepthFloor.for_ocean(env.sea, ti, config.options_for("depth_floor").get("table"),
                                     field=getattr(env, "field", None))
    reference = PlannerReference(chosen, parts.forecaster(profile), plan_settings,
                                 steps_per_plan, config.start_depth_m, depth_floor=floor,
                                 names=(planner, config.forecaster))
    reference.reset(truth, t0_s)
    run = LoopRun(duration_s, t0_s, config.seed, f"{profile}/{planner}")
    ds = run_loop(plant, controller, x0, start, run, env, reference, on_step=on_step,
                  progress=progress)
    ds = _with_field_window(ds, truth, t0_s, config.hours)
    ds.attrs["planning_model_kwh"] = planning_model_kwh(ds, truth, plan_settings)
    ds.attrs.update({"profile": profile, "planner": planner})
    return ds


def turbulence_options(config) -> dict:
    """Keyword options of the run's :class:`~mcttool.sim.environment.Turbulence`: the
    ``[options.turbulence]`` table, its ``intensity`` by default the level of the Florida
    Current sections' ensembles (:data:`mcttool.sim.response.TURBULENCE_TABLE_TI`), so that one
    spectrum runs on from the ensembles into the plant's turbulence."""
    from mcttool.sim.response import TURBULENCE_TABLE_TI

    return {"intensity": TURBULENCE_TABLE_TI, **config.options_for("turbulence")}


def ocean_environment(config, truth, z_anchor: float, t0_s: float, duration_s: float, Ts: float,
                      plant):
    """The plant's ocean of a run: the true field's profile, the configured turbulence
    (resolved to the loop's Nyquist frequency ``1 / (2 Ts)``) and sea state; or, with
    ``plant_environment = "linear"``, the 3-vector at the turbine."""
    from mcttool.sim.environment import (TURBULENCE_BAND_HZ, FieldEnvironment, OceanEnvironment,
                                         Turbulence)
    from mcttool.sim.sea_states import check_resolvable, sea_schedule

    if config.plant_environment == "linear":    # StudyConfig: calm and without turbulence
        return FieldEnvironment(truth, z_anchor)
    sea = sea_schedule(config.sea_state, seed=config.seed, t0_s=t0_s, duration_s=duration_s)
    for state in sea.states:
        check_resolvable(state, plant.integrator.max_substep)
    # at the points of the plant's own rotor disc and chamber (a --params file may move them),
    # the part of the spectrum the truth's ensembles (or its running mean) do not hold as the
    # plant meets them, interpolated between their samples; up to the loop's Nyquist frequency
    # or the spectrum's top, the lower
    turb = (Turbulence(config.seed, min(0.5 / Ts, TURBULENCE_BAND_HZ[1]),
                       rotor_radius_m=plant.params.R_rotor, chamber_offset_m=-plant.params.zc_vbc,
                       ensemble_s=held_window_s(truth.times_s, config.truth_lowpass_s),
                       interval_s=sample_interval_s(truth.times_s),
                       **turbulence_options(config))
            if config.turbulence else None)
    return OceanEnvironment(truth, z_anchor, sea=None if config.sea_state == "calm" else sea,
                            turbulence=turb)


def sample_interval_s(times_s) -> float:
    """The (median) interval of a truth's samples, s, within [2, 3600] s.

    :class:`~mcttool.sim.environment.Turbulence` takes it as ``interval_s``: the plant meets
    the samples interpolated linearly. ``times_s`` must be two or more finite, increasing times
    (ValueError).
    """
    return float(min(max(_median_interval(times_s), 2.0), 3600.0))


def _median_interval(times_s) -> float:
    """Median interval of the time stamps ``times_s`` (s), s.

    Raises
    ------
    ValueError
        ``times_s`` is not a list of two or more finite, increasing times.
    """
    t = np.asarray(times_s, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.isfinite(t).all() or not (np.diff(t) > 0).all():
        shown = t.tolist() if t.size <= 6 else f"({t.size} from {t.flat[0]:g} to {t.flat[-1]:g} s)"
        raise ValueError(f"sample times {shown} are not two or more finite, increasing times, "
                         "s")
    return float(np.median(np.diff(t)))


def held_window_s(times_s, lowpass_s: float | None) -> float:
    """The averaging window a truth's samples hold, s, within [2, 3600] s.

    :class:`~mcttool.sim.environment.Turbulence` takes it as ``ensemble_s``: the ensembles'
    (median) interval ``dt`` from ``times_s``, or with ``lowpass_s`` the running mean's, which
    averages ``round(lowpass_s / dt)`` whole samples
    (:meth:`mcttool.planning.problem.SpeedField.lowpassed`); at most 3600 s (an hour's average
    keeps at most 5 % of any frequency from 1/3600 Hz). ``times_s`` as for
    :func:`sample_interval_s`; ``lowpass_s`` in [0, inf) s, 0 or None for the samples themselves
    (ValueError).
    """
    if lowpass_s is not None and not (np.isfinite(check_real(lowpass_s, "running mean lowpass_s"))
                                      and lowpass_s >= 0.0):
        raise ValueError(f"running mean lowpass_s = {lowpass_s} s is outside [0, inf) s "
                         "(0 or None: the samples themselves)")
    dt = _median_interval(times_s)
    # the samples the running mean takes, as mcttool.ocean.synthetic.running_mean counts them
    n = max(1, int(round(float(lowpass_s or 0.0) / dt)))
    return float(min(max(n * dt, 2.0), 3600.0))


def samples_per_plan(Ts: float, t_p_s: float, what: str = "Ts") -> int:
    """Controller samples of ``Ts`` s in one planning step of ``t_p_s`` s.

    Raises
    ------
    ValueError
        ``Ts`` does not divide ``t_p_s``: the planner would be asked at instants drifting away
        from its planning grid (``round(t_p_s / Ts) * Ts`` instead of ``t_p_s``).
    """
    n = int(round(t_p_s / Ts)) if np.isfinite(Ts) and Ts > 0 else 0
    if n < 1 or abs(n * Ts - t_p_s) > 1e-6 * t_p_s:
        raise ValueError(f"{what} = {Ts:g} s must divide the planning step of {t_p_s:g} s "
                         f"into whole samples (allowed: {t_p_s:g} s / n, e.g. 2 s)")
    return n


def _whole_plans(hours: float, settings) -> float:
    """Length of a run of ``hours`` of whole planning steps of ``settings``, s."""
    from mcttool.planning.problem import run_steps

    return run_steps(hours, settings.t_p_s) * settings.t_p_s


def _with_field_window(ds: xr.Dataset, truth, t0_s: float, hours: float) -> xr.Dataset:
    """Attach the true speed field over the run (for the current map)."""
    t = truth.times_s
    sel = (t >= t0_s - 1e-6) & (t <= t0_s + hours * 3600.0 + 1e-6)
    return ds.assign(field_speed=(("field_time", "field_depth"), truth.speed[sel],
                                  {"units": "m/s", "long_name": "true current speed"})
                     ).assign_coords(field_time=("field_time", t[sel], {"units": "s"}),
                                     field_depth=("field_depth", truth.depths, {"units": "m"}))


def planning_model_kwh(ds: xr.Dataset, truth, settings) -> float:
    """Net energy of the run's planned path priced by the planning model (eqs. (12)-(15))."""
    from mcttool.planning.problem import depth_index, step_tables
    from mcttool.power import path_energy_kwh

    targets = ds["plan_target_m"].values
    idx = np.array([depth_index(float(ds["plan_from_m"].values[0]), settings)]
                   + [depth_index(float(z), settings) for z in targets])
    tab = step_tables(truth, float(ds["plan_time"].values[0]), len(targets), settings)
    e = path_energy_kwh(settings.power(), tab.gen_kw, tab.v_start, tab.v_end, tab.depths, idx)
    return float(np.sum(e.net_kwh))
