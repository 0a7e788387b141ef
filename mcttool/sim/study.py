"""The paper's study: 24 h on the low- and high-shear profiles, DQN vs fixed 50 m vs the oracle.

Offline phase (paper Fig. 2): per profile, fit the GP on the historical (training) days of the
embedded field and load the shipped DQN. Online phase: :func:`mcttool.sim.run.run_one` for
every planner on the same held-out day, closed on the nonlinear plant with the lumped cable.

The plant is driven by the *true* field -- by default the embedded record with the paper's 1 h
running mean (``truth_lowpass_s``) -- while the forecaster conditions on the raw ensembles as
measured. The profiles run in parallel on Dask workers (``jobs``), each fitting its own GP.

Outputs (a folder):

* ``results.nc`` -- every run on dimensions ``profile`` x ``planner`` x ``time`` (plus the
  planning steps ``plan_time`` x ``plan_depth`` with the forecasts, and the true field
  ``field_time`` x ``field_depth``), units in the attributes, zlib-compressed (the workers'
  per-run files ``runs/{profile}_{planner}.nc`` are removed once combined);
* ``summary.json`` -- per profile and planner: ``energy_kwh``, ``energy_gain_percent`` vs fixed
  50 m, ``oracle_fraction``, ``rms_tracking_error_m``, ``max_abs_euler_deg``,
  ``constraint_violations``, ``qp_failures``, ``wall_s``, and the planner-only figures: the same
  planned path priced by the planning model (``planning_model_kwh``,
  ``planning_model_gain_percent``);
* the figures (:mod:`mcttool.viz.study_figures`), ``scene.html`` (meshcat, static) and
  ``report.html`` (:mod:`mcttool.sim.report`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from mcttool import registry
from mcttool.sim.metrics import energy_metrics

DEFAULT_PLANNERS = ("dqn", "fixed_50m", "oracle")
PROFILES = ("low", "high")


@dataclass(frozen=True)
class StudyConfig:
    """What a study runs (every field can be set from a scenario TOML file).

    Attributes
    ----------
    hours : float
        Length of each run, h (multiple of the planning step, 1 h).
    day : int
        Held-out day of the embedded fields the runs start on (00:00).
    profiles : tuple of str
        ``"low"`` and/or ``"high"`` shear.
    planners : tuple of str
        Registered planners (:data:`mcttool.registry.PLANNERS`: ``dqn``, ``fixed_50m``,
        ``fixed_40m``, ``oracle``, ``rh_dp``, ``greedy``) or ``"package.module:attr"``;
        ``fixed_50m`` is the baseline the gains are relative to, ``oracle`` the upper bound.
    forecaster : str
        A registered forecaster (``"gp"``, fitted on the training days, ``"noisy_truth"``,
        ``"persistence"``) or ``"package.module:attr"``.
    noise_fraction : float
        Error of the noisy-truth forecaster.
    seed : int
        Seed of the sensor noise (and of the noisy-truth forecaster).
    start_depth_m : float
        Start depth, m.
    model : str or None
        DQN zip (default: the shipped one).
    truth_lowpass_s : float or None
        The current that drives the plant (and that the oracle knows): the embedded field with
        a centred running mean of this width, s (3600 = the paper's processing of its ADCP
        record, P1 §9.4); None or 0 (default) = the raw 10-minute ensembles, what a real
        turbine meets. The forecaster and the DQN always see the raw ensembles, as measured.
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
        or field factory (:mod:`mcttool.registry`).
    current_direction : bool
        The field's direction reaches the plant (True), or the current flows along the
        mooring axis at every time and depth (False).
    sea_state : str
        The waves (:mod:`mcttool.sim.sea_states`): ``"series"`` (default, a seeded H_s series
        in the record's 0.8-5.0 m), ``"calm"``, ``"normal"``, ``"low_current"``, ``"irma"``.
    turbulence : bool
        Add the sub-10-minute turbulence of the reference's spectrum at the turbine
        (:class:`mcttool.sim.environment.Turbulence`) to the field's profile;
        ``[options.turbulence] intensity = 0.2`` sets another total intensity than the
        reference's 0.37 (over 1/3600-10 Hz).
    supervisor : bool
        Wrap the controller in :class:`mcttool.sim.supervisor.Supervisor` (depth 35-205 m,
        pitch +-6 deg).
    depth_floor : bool
        Planned targets are lowered to the depth floor the shipped response table gives for the
        sea state at each planning step (:mod:`mcttool.sim.response`).
    """

    hours: float = 24.0
    day: int = 21
    profiles: tuple = PROFILES
    planners: tuple = DEFAULT_PLANNERS
    forecaster: str = "gp"
    noise_fraction: float = 0.05
    seed: int = 0
    start_depth_m: float = 50.0
    model: str | None = None
    truth_lowpass_s: float | None = 0.0
    solver: str = "proxsuite"
    jobs: int | None = None
    data: dict | None = None
    start_hour: float = 0.0
    mpc: dict | None = None
    controller: str = "tracking"
    options: dict | None = None
    current_direction: bool = True
    sea_state: str = "series"
    turbulence: bool = True
    supervisor: bool = True
    depth_floor: bool = True

    def options_for(self, name: str) -> dict:
        """Keyword options of the part ``name`` (the ``[options.NAME]`` table)."""
        return dict((self.options or {}).get(name, {}))

    def planner_options(self, name: str) -> dict:
        """Options of planner ``name`` (the DQN also gets the configured ``model``)."""
        opts = self.options_for(name)
        if name == "dqn" and self.model:
            opts.setdefault("model", self.model)
        return opts

    def __post_init__(self) -> None:
        from mcttool.planning.data import EVAL_DAYS

        data = dict(self.data or {})
        for profile, path in data.items():
            if not Path(path).is_file():
                raise ValueError(f"data file {path!r} of profile {profile!r} does not exist")
        if not self.profiles:
            raise ValueError("profiles is empty: name at least one profile")
        for p in self.profiles:
            if p not in registry.FIELDS and p not in data:
                raise ValueError(f"profile {p!r} is not one of {registry.FIELDS.names()}, has no "
                                 "data file and is not an import path 'package.module:attr'")
        if any(p in PROFILES for p in self.profiles) and self.day not in EVAL_DAYS:
            raise ValueError(f"day {self.day} is not a held-out day {list(EVAL_DAYS)} of the "
                             "embedded fields")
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
        from mcttool.sim.sea_states import SEA_STATE_NAMES

        if self.sea_state not in SEA_STATE_NAMES:
            raise ValueError(f"sea_state {self.sea_state!r} is not one of "
                             f"{', '.join(SEA_STATE_NAMES)}")


def _check_mpc_overrides(mpc: dict) -> None:
    """Validate MPC overrides now (a wrong key or value names itself before any run)."""
    from mcttool.control.mpc import MPCSettings

    fixed = {"u_eq", "x_eq", "tau_reference", "solver"}
    allowed = {f.name for f in dataclasses.fields(MPCSettings)} - fixed
    for key in mpc:
        if key not in allowed:
            raise ValueError(f"mpc setting {key!r} is not one of {sorted(allowed)}")
    try:
        MPCSettings(u_eq=(0.5, 0.5, -2.0e5), **mpc)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"mpc settings {mpc}: {exc}") from exc


def load_config(path: str | Path | None = None, **overrides) -> StudyConfig:
    """A study configuration from a TOML scenario file (keys = StudyConfig fields)."""
    data: dict = {}
    if path is not None:
        from mcttool.config_io import load_toml_table

        data = load_toml_table(path, "study", {f.name for f in dataclasses.fields(StudyConfig)},
                               "scenario file")
    data.update({k: v for k, v in overrides.items() if v is not None})
    for k in ("profiles", "planners"):
        if k in data:
            data[k] = tuple(data[k])
    for k in ("mpc", "data", "options"):
        if k in data and not isinstance(data[k], dict):
            raise ValueError(f"scenario key {k!r} must be a table, got {data[k]!r}")
    return StudyConfig(**data)


def run_profile(config: StudyConfig, profile: str, params=None, report=None) -> dict:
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
    parts.forecaster(profile)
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
        say("msg", f"{key}: {energy_metrics(ds)['energy_kwh']:.1f} kWh net "
                   f"({ds.attrs['wall_s']:.0f} s)")
    return out


def run_study(config: StudyConfig, out_dir: str | Path, progress=None, params=None,
              bars: bool = False) -> dict:
    """Run every (profile, planner) of ``config`` and write the study folder.

    Writes ``results.nc``, ``summary.json``, the figures, ``scene.html`` and ``report.html``
    (see the module docstring). The profiles run in parallel on Dask workers
    (``config.jobs``, :func:`mcttool.sim.executor.map_tasks`). ``params`` (a
    :class:`mcttool.params.Params`) sets both the plant and the controller's model (default
    ``Params()``); the controller decides the control structure (the paper's runs the generator
    law in the plant).

    Parameters
    ----------
    progress : callable, optional
        Receives progress lines (None: silent).
    bars : bool
        Show tqdm progress bars (one per run) on stderr when the profiles run in this process.

    Returns
    -------
    dict
        The summary (also ``summary.json``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()
    results = _execute(config, params, _Progress(progress, bars))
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
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    if any(runs.values()):
        from mcttool.sim.report import write_report
        write_report(out, summary)
    return summary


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


def _execute(config: StudyConfig, params, report: _Progress) -> dict:
    """Run the profiles: here (one job) or one Dask task per profile."""
    from mcttool.sim.executor import map_tasks

    jobs = min(config.jobs or os.cpu_count() or 1, len(config.profiles))
    profiles = list(config.profiles)

    def done(i, result):
        if jobs > 1:
            report("msg", f"{profiles[i]}: done" if isinstance(result, dict)
                   else f"{profiles[i]}: FAILED: {result}")

    try:
        args = [(config, p, params, report if jobs <= 1 else None) for p in profiles]
        results = map_tasks(run_profile, args, jobs=jobs, on_result=done)
    finally:
        report.close()
    return {p: _profile_result(config, r) for p, r in zip(profiles, results)}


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
    per_run = ("wall_s", "qp_failures", "constraint_violations", "inputs_clipped",
               "planning_model_kwh", "psi_eq", "qp_cold_retries", "est_predict_only",
               "est_missing", "est_out_of_range", "est_gated", "supervisor_interventions",
               "supervisor_descend", "supervisor_ascend", "supervisor_pitch")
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
