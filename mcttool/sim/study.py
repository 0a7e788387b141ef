"""The paper's study: 24 h on the low- and high-shear profiles, DQN vs fixed 50 m vs the oracle.

Offline phase (paper Fig. 2): per profile, fit the GP on the historical (training) days of the
embedded field and load the shipped DQN. Online phase: :func:`mcttool.sim.online.run_online` for
every planner on the same held-out day, closed on the nonlinear plant with the lumped cable.

Outputs (a folder): ``results.nc`` (every run on dimensions ``profile`` x ``planner`` x ``time``)
and ``summary.json`` (per profile and planner: ``energy_kwh``, ``energy_gain_percent`` vs fixed
50 m, ``oracle_fraction``, ``rms_tracking_error_m``, ``max_abs_euler_deg``,
``constraint_violations``, ``qp_failures``, ``wall_s``, plus the planner-only figures of the
planning model for comparison).
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from mcttool.sim.online import OnlineSettings, run_online, summarize

PLANNERS = ("dqn", "fixed_50m", "oracle")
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
        From :data:`PLANNERS`; ``fixed_50m`` is the baseline the gains are relative to.
    forecaster : str
        ``"gp"`` (fitted on the training days) or ``"noisy_truth"``.
    noise_fraction : float
        Error of the noisy-truth forecaster.
    seed : int
        Seed of the sensor noise (and of the noisy-truth forecaster).
    start_depth_m : float
        Start depth, m.
    model : str or None
        DQN zip (default: the shipped one).
    """

    hours: float = 24.0
    day: int = 21
    profiles: tuple = PROFILES
    planners: tuple = PLANNERS
    forecaster: str = "gp"
    noise_fraction: float = 0.05
    seed: int = 0
    start_depth_m: float = 50.0
    model: str | None = None

    def __post_init__(self) -> None:
        from mcttool.planning.data import EVAL_DAYS

        if self.day not in EVAL_DAYS:
            raise ValueError(f"day {self.day} is not a held-out day {list(EVAL_DAYS)}")
        for p in self.profiles:
            if p not in PROFILES:
                raise ValueError(f"profile {p!r} is not one of {PROFILES}")
        for p in self.planners:
            if p not in PLANNERS:
                raise ValueError(f"planner {p!r} is not one of {PLANNERS}")
        if self.forecaster not in ("gp", "noisy_truth"):
            raise ValueError(f"forecaster {self.forecaster!r} must be 'gp' or 'noisy_truth'")
        if not 0 < self.hours <= 48:
            raise ValueError(f"hours = {self.hours} must be in (0, 48]")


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
    return StudyConfig(**data)


def _planner(name: str, settings, model_path):
    from mcttool.planning.dqn import DEFAULT_MODEL, DQNPlanner
    from mcttool.planning.planners import FixedDepthPlanner, OraclePlanner

    if name == "dqn":
        return DQNPlanner.load(model_path or DEFAULT_MODEL)
    if name == "fixed_50m":
        return FixedDepthPlanner(50.0, settings)
    return OraclePlanner(settings)


def _forecaster(config: StudyConfig, speed_field):
    from mcttool.planning.env import noisy_truth_factory
    from mcttool.planning.gp_adapter import gp_forecaster_factory

    if config.forecaster == "gp":
        return gp_forecaster_factory(config.seed)(speed_field)
    return noisy_truth_factory(config.noise_fraction, config.seed)(speed_field)


def run_study(config: StudyConfig, out_dir: str | Path, progress=None, params=None) -> dict:
    """Run every (profile, planner) of ``config``; write ``results.nc`` and ``summary.json``.

    ``params`` (a :class:`mcttool.params.Params`) sets both the plant and the controller's model
    (default: the as-coded preset). Returns the summary dictionary.
    """
    from mcttool.control.scenarios import build_controller
    from mcttool.planning.data import load_default_speed_fields
    from mcttool.planning.problem import PlanningSettings
    from mcttool.plant import Plant

    say = progress or (lambda _m: None)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fields = load_default_speed_fields(config.profiles)
    settings = PlanningSettings()
    runs: dict = {}
    failures: dict = {}
    summary: dict = {"config": dataclasses.asdict(config), "profiles": {}}
    wall0 = time.perf_counter()
    for profile in config.profiles:
        sf = fields[profile]
        t = time.perf_counter()
        forecaster = _forecaster(config, sf)
        say(f"{profile} shear: forecaster {config.forecaster} ready "
            f"({time.perf_counter() - t:.0f} s)")
        runs[profile] = {}
        for name in config.planners:
            planner = _planner(name, settings, config.model)
            plan_settings = getattr(planner, "settings", settings)
            controller = build_controller(params)
            plant = Plant(controller[0].params, cable="lumped")
            online = OnlineSettings(hours=config.hours, t0_s=config.day * 86400.0,
                                    start_depth_m=config.start_depth_m, seed=config.seed)
            try:
                ds = run_online(plant, controller, planner, forecaster, sf, plan_settings,
                                online,
                                progress=lambda m, p=profile, n=name: say(f"{p}/{n}: {m}"))
            except (RuntimeError, ValueError) as exc:
                # a failed run is reported in the summary (and by the exit code), not dropped
                failures.setdefault(profile, {})[name] = str(exc)
                say(f"{profile}/{name}: FAILED: {exc}")
                continue
            runs[profile][name] = ds
            say(f"{profile}/{name}: {summarize(ds)['energy_kwh']:.1f} kWh net "
                f"({ds.attrs['wall_s']:.0f} s)")
        summary["profiles"][profile] = _profile_summary(runs[profile])
        for name, msg in failures.get(profile, {}).items():
            summary["profiles"][profile][name] = {"error": msg}
    summary["wall_s"] = time.perf_counter() - wall0
    summary["failed_runs"] = sum(len(v) for v in failures.values())
    if any(runs.values()):
        _combine({p: r for p, r in runs.items() if r}).to_netcdf(out / "results.nc")
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    return summary


def _profile_summary(runs: dict) -> dict:
    rows = {name: summarize(ds) for name, ds in runs.items()}
    base = rows.get("fixed_50m", {}).get("energy_kwh")
    best = rows.get("oracle", {}).get("energy_kwh")
    for name, row in rows.items():
        if base:
            row["energy_gain_percent"] = 100.0 * (row["energy_kwh"] - base) / base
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
    keep = {k: v for k, v in first.attrs.items() if k not in ("wall_s", "qp_failures",
                                                              "constraint_violations")}
    ds.attrs.update(keep)
    ds.attrs["conventions"] = "CF-1.8"
    planners = list(ds["planner"].values)
    for key in ("qp_failures", "constraint_violations", "wall_s"):
        arr = np.array([[runs[p][n].attrs[key] if n in runs[p] else np.nan for n in planners]
                        for p in runs], dtype=float)
        ds[key] = (("profile", "planner"), arr)
    return ds
