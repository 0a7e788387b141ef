"""Evaluation of the shipped planner on the default data: the numbers, NetCDF files, figures.

:func:`evaluate_default` is what ``mcttool plan evaluate`` and ``examples/planner_comparison.py``
run: the DQN, fixed 50 m, greedy, the DP oracle, receding-horizon DP on the forecast mean, DP
on draws of the forecast (its mean and uncertainty) and fixed 40 m, on the held-out days of every
shipped field, at two horizons (:data:`HORIZONS_H`):

* 24 h: one run from 00:00 of each held-out day (the paper's comparison);
* 200 h (the planning paper's run length): back-to-back runs from 00:00 of the first held-out
  day, as many as fit in the field.

With an output folder it writes ``evaluation.json``, ``paths.nc`` (current map and every
planner's depth path of every 24 h run), ``paths_200h.nc`` and figures drawn from those files by
:func:`plot_paths`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from mcttool.cli_util import json_text
from mcttool.planning.data import (SECONDS_PER_DAY, describe_forecasters, forecaster_mismatch, held_out_days,
                                   load_default_speed_fields, make_forecaster_factory, split_days)
from mcttool.planning.dqn import DEFAULT_MODEL, DQNPlanner
from mcttool.planning.env import HistoricalEpisodes
from mcttool.planning.evaluate import evaluate, summarise

# The planners of the comparison, then a diagnostic: staying at the top of the depth range.
PLANNER_ORDER = ("dqn", "fixed_50m", "greedy", "oracle", "rh_dp_gp", "sample_dp", "fixed_40m")
RH_HORIZON_STEPS = 6
HORIZONS_H = (24, 200)
SUMMARY_HOURS = 24  # the horizon of the top-level "planners" object
PAYS_PERCENT = 1.0  # runs where the oracle beats fixed 40 m by this much (%) test planning, not climbing


def build_planners(dqn: DQNPlanner, settings=None, seed: int = 0) -> dict:
    """The planners of the comparison, keyed as in the JSON contract, built from the registry
    (:data:`mcttool.registry.PLANNERS`).

    ``settings`` (default the DQN's) sets the run length the oracle optimises over; ``seed``
    seeds the draws of ``sample_dp``.
    """
    from mcttool.registry import PLANNERS

    s = dqn.settings if settings is None else settings
    rh = {"horizon_steps": RH_HORIZON_STEPS}
    named = {"fixed_50m": ("fixed_50m", {}), "greedy": ("greedy", {}), "oracle": ("oracle", {}),
             "rh_dp_gp": ("rh_dp", {**rh, "name": "rh_dp_gp"}),
             "sample_dp": ("sample_dp", {**rh, "seed": seed}), "fixed_40m": ("fixed_40m", {})}
    return {"dqn": dqn, **{key: PLANNERS.get(name)(s, **opts) for key, (name, opts) in named.items()}}


@dataclass
class EvaluationSetup:
    """What every horizon of an evaluation shares: the model, the forecasts and the fields."""

    dqn: DQNPlanner
    forecaster: str
    noise_fraction: float
    seed: int
    fields: dict
    source: HistoricalEpisodes
    mismatch: list


def load_planner(model_path, power_model: str | None = None) -> DQNPlanner:
    """Load the DQN; ``power_model`` (if given) replaces the pricing its settings name."""
    dqn = DQNPlanner.load(model_path)
    if power_model is not None and power_model != dqn.settings.power_model:
        dqn.settings = dataclasses.replace(dqn.settings, power_model=power_model)
    return dqn


def prepare(dqn: DQNPlanner, forecaster: str | None, noise_fraction: float | None, fields,
            say: Callable[[str], None]) -> EvaluationSetup:
    """Forecasters on every field (the model's training forecaster unless one is named)."""
    meta = dqn.metadata.get("dqn_settings", {})
    kind = forecaster or meta.get("forecaster", "noisy_truth")
    if noise_fraction is not None and kind != "noisy_truth":
        # only the noisy-truth forecaster has a noise fraction: it would be ignored
        raise ValueError(f"--noise {noise_fraction:g} applies to the noisy_truth forecaster; "
                         f"this evaluation's forecaster is {kind!r}"
                         + ("" if forecaster else " (the model's; --forecaster noisy_truth "
                            "to use it)"))
    noise = meta.get("noise_fraction", 0.05) if noise_fraction is None else noise_fraction
    seed = int(dqn.metadata.get("seed", 0))
    fields = fields or load_default_speed_fields()
    source = HistoricalEpisodes(list(fields.values()), dqn.settings,
                                forecaster_factory=make_forecaster_factory(kind, noise, seed))
    mismatch = []
    if kind == meta.get("forecaster") and "forecasters" in dqn.metadata:
        mismatch = forecaster_mismatch(dqn.metadata["forecasters"], describe_forecasters(source))
        for line in mismatch:
            say(f"warning: the model was trained on other forecasts: {line}")
    return EvaluationSetup(dqn, kind, noise, seed, fields, source, mismatch)


def run_starts(field, hours: float, days=None) -> list[float]:
    """Start times (s) of the held-out runs of ``hours`` on a field.

    Runs of 24 h or less start at 00:00 of each of ``days`` (default every held-out day of the
    field); longer runs back to back from 00:00 of the first held-out day while they fit.

    Raises
    ------
    ValueError
        A day of ``days`` is not a held-out day of the field, or no run fits.
    """
    allowed = held_out_days(field, min(hours, 24.0))
    if hours <= 24:
        for d in days or []:
            if d not in allowed:
                raise ValueError(f"day {d} is not a held-out day of field {field.name!r}; allowed "
                                 f"{allowed[0]}..{allowed[-1]}" if allowed else
                                 f"day {d} is not a held-out day of field {field.name!r} (it has none)")
        return [d * SECONDS_PER_DAY for d in (allowed if days is None else days)]
    _, (first, last) = split_days(field)
    t0, span = first * SECONDS_PER_DAY, hours * 3600.0
    n = int(np.floor((min(field.times_s[-1], last * SECONDS_PER_DAY) - t0) / span + 1e-9))
    if n < 1:
        raise ValueError(
            f"field {field.name!r} holds {(field.times_s[-1] - t0) / 3600:.0f} h from its first held-out "
            f"day {first:g}; a {hours:g} h run needs {hours:g} h"
        )
    return [t0 + k * span for k in range(n)]


def held_out_episodes(setup: EvaluationSetup, hours: float, days):
    """Episodes and labels of every field's held-out runs of ``hours``."""
    episodes, labels = [], []
    for fi, (profile, field) in enumerate(setup.fields.items()):
        start = field.attrs.get("start_time")
        for t0 in run_starts(field, hours, days):
            episodes.append(setup.source.episode(fi, t0))
            date = str(np.datetime64(start, "s") + np.timedelta64(int(t0), "s"))[:10] if start else None
            labels.append({"profile": profile, "day": int(t0 // SECONDS_PER_DAY), "date": date})
    return episodes, labels


def evaluate_horizon(setup: EvaluationSetup, hours: int, days) -> tuple[dict, dict]:
    """Every planner on the held-out runs of one horizon: (JSON-ready result, material for files)."""
    settings = dataclasses.replace(setup.dqn.settings, episode_steps=int(round(hours * 3600.0
                                                                                  / setup.dqn.settings.t_p_s)))
    episodes, labels = held_out_episodes(setup, hours, days)
    planners = build_planners(setup.dqn, settings, setup.seed)
    result = evaluate(planners, episodes, settings, labels)
    by_profile = {profile: _summary_of(result["days"], [i for i, lab in enumerate(labels)
                                                        if lab["profile"] == profile])
                  for profile in setup.fields}
    out = {"horizon_h": hours,
           "planners": {name: result["planners"][name] for name in PLANNER_ORDER},
           "by_profile": by_profile,
           "where_oracle_gains_over_fixed_40m": where_planning_pays(result["days"]),
           "runs": result["days"]}
    return out, {"episodes": episodes, "labels": labels, "runs": result["runs"], "settings": settings}


def where_planning_pays(runs: list[dict], threshold_percent: float = PAYS_PERCENT) -> dict:
    """Each planner's share of the oracle's gain over fixed 40 m, on the runs where that gain is large.

    Parameters
    ----------
    runs : list of dict
        The per-run rows of :func:`mcttool.planning.evaluate.evaluate` (``days``).
    threshold_percent : float
        The runs counted are those where the oracle earns at least this much more than fixed
        40 m, % (1: below it, climbing to the top is as good as planning).

    Returns
    -------
    dict
        ``{"threshold_percent", "n_runs", "fraction": {planner: sum of its gains over fixed 40 m
        / the oracle's on those runs}}`` (fractions are NaN when no run qualifies).
    """
    def energy(run, name):
        return run["planners"][name]["energy_kwh"]

    pays = [r for r in runs if 100.0 * (energy(r, "oracle") / energy(r, "fixed_40m") - 1.0) >= threshold_percent]
    oracle_gain = sum(energy(r, "oracle") - energy(r, "fixed_40m") for r in pays)
    names = list(runs[0]["planners"]) if runs else []
    fraction = {n: (sum(energy(r, n) - energy(r, "fixed_40m") for r in pays) / oracle_gain
                    if oracle_gain > 0 else float("nan")) for n in names}
    return {"threshold_percent": threshold_percent, "n_runs": len(pays), "fraction": fraction}


def evaluate_default(model_path=DEFAULT_MODEL, days=None, forecaster: str | None = None,
                     noise_fraction: float | None = None, out_dir=None,
                     progress: Callable[[str], None] | None = None, fields=None,
                     power_model: str | None = None, horizons=HORIZONS_H) -> dict:
    """Evaluate the planners on held-out runs of the shipped fields at every horizon.

    Parameters
    ----------
    model_path : path
        DQN zip (with its metadata JSON).
    days : list of int or None
        Held-out days of the 24 h runs (default every held-out day of each field,
        :func:`mcttool.planning.data.held_out_days`).
    forecaster : str or None
        Forecaster of every forecast-based planner; None uses the model's training forecaster.
    noise_fraction : float or None
        Noisy-truth error; None uses the model's.
    out_dir : path or None
        Folder for ``evaluation.json``, the NetCDF files and figures.
    progress : callable or None
        Receives progress messages.
    fields : dict or None
        ``{profile: SpeedField}``; default the shipped fields.
    power_model : str or None
        ``"paper"`` or ``"pump"``: how every planner (and the oracle's optimum) is priced; None
        uses the model's. The DQN's observation does not depend on it.
    horizons : sequence of int
        Run lengths, h; must contain 24 (the top-level ``planners`` object).

    Returns
    -------
    dict
        ``{"planners": {...} (24 h), "days": [...], "by_profile": {...}, "horizons": [{"horizon_h",
        "planners", "by_profile", "runs"}, ...], "forecaster": ..., ...}``.
    """
    import torch

    if SUMMARY_HOURS not in horizons:
        raise ValueError(f"horizons {list(horizons)} must include {SUMMARY_HOURS} h (the top-level summary)")
    torch.set_num_threads(1)  # as in training: the GP fit is then the same computation
    say = progress or (lambda _msg: None)
    days = None if days is None else list(days)
    fields = fields or load_default_speed_fields()
    for field in fields.values():   # days and horizons are checked before any forecaster is fitted
        for hours in horizons:
            run_starts(field, hours, days)
    setup = prepare(load_planner(model_path, power_model), forecaster, noise_fraction, fields, say)
    say(f"evaluating on days {days or 'held out'} of {list(setup.fields)}, forecaster {setup.forecaster}, "
        f"horizons {list(horizons)} h")
    results, material = {}, {}
    for hours in horizons:
        results[hours], material[hours] = evaluate_horizon(setup, int(hours), days)
    out = _assemble(setup, results, model_path)
    if out_dir is not None:
        _write_outputs(Path(out_dir), out, material, say)
    return out


def _assemble(setup: EvaluationSetup, results: dict, model_path) -> dict:
    """The JSON object of an evaluation (the 24 h result at the top level, every horizon below)."""
    s = setup.dqn.settings
    day = results[SUMMARY_HOURS]
    return {
        "planners": day["planners"],
        "days": day["runs"],
        "by_profile": day["by_profile"],
        "horizons": [results[h] for h in results],
        "forecaster": setup.forecaster,
        "noise_fraction": setup.noise_fraction if setup.forecaster == "noisy_truth" else None,
        "rh_dp_horizon_steps": RH_HORIZON_STEPS,
        "model": str(model_path),
        "model_seed": setup.seed,
        "dqn_observation": setup.dqn.observation,
        "forecaster_matches_training": not setup.mismatch,
        "settings": {"t_p_s": s.t_p_s, "dz_m": s.dz_m, "z_min_m": s.z_min_m, "z_max_m": s.z_max_m,
                     "start_depth_m": s.start_depth_m, "power_model": s.power_model},
    }


def _write_outputs(out_dir: Path, out: dict, material: dict, say) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "evaluation.json").write_text(json_text(out, indent=2))
    written = []
    for hours, m in material.items():
        suffix = "" if hours == SUMMARY_HOURS else f"_{hours}h"
        nc = write_paths_netcdf(out_dir / f"paths{suffix}.nc", m["episodes"], m["labels"], m["runs"],
                                m["settings"])
        written += [nc] + plot_paths(nc, out_dir, suffix)
    say(f"wrote {out_dir / 'evaluation.json'} and {len(written)} files")


def _summary_of(days: list[dict], idx: list[int]) -> dict:
    """:func:`summarise` over the runs ``idx`` of ``days``."""
    names = list(days[idx[0]]["planners"])
    energy = {n: np.array([days[i]["planners"][n]["energy_kwh"] for i in idx]) for n in names}
    pump = {n: np.array([days[i]["planners"][n]["pump_kwh"] for i in idx]) for n in names}
    return summarise(energy, pump)


def write_paths_netcdf(path, episodes, labels, runs, settings):
    """Write the current map and every planner's depth path of every run to NetCDF."""
    import xarray as xr

    names = list(runs)
    n_steps = settings.episode_steps
    fine_t = np.arange(0.0, n_steps * settings.t_p_s + 1.0, 600.0)
    depths = settings.depths
    current = np.stack([ep.field.speed_at(ep.t0_s + fine_t, depths) for ep in episodes])
    paths = np.stack([[runs[n][i].depths_m for n in names] for i in range(len(episodes))])
    energy = np.stack([[runs[n][i].net_kwh for n in names] for i in range(len(episodes))])
    pump = np.stack([[runs[n][i].pump_kwh for n in names] for i in range(len(episodes))])
    ds = xr.Dataset(
        {
            "speed": (("run", "time_fine", "depth"), current, {"units": "m/s", "long_name": "true current speed"}),
            "depth_path": (("run", "planner", "step_edge"), paths, {"units": "m", "long_name": "depth at planning instants"}),
            "net_energy": (("run", "planner", "step"), energy, {"units": "kWh", "long_name": "net energy per step"}),
            "pump_energy": (("run", "planner", "step"), pump, {"units": "kWh", "long_name": "pumping energy per step"}),
        },
        coords={
            "run": np.arange(len(episodes)),
            "planner": names,
            "time_fine": ("time_fine", fine_t / 3600.0, {"units": "h", "long_name": "time since run start"}),
            "step_edge": ("step_edge", np.arange(n_steps + 1) * settings.t_p_s / 3600.0, {"units": "h"}),
            "step": np.arange(n_steps),
            "depth": ("depth", depths, {"units": "m", "positive": "down"}),
            "profile": ("run", [lab["profile"] for lab in labels]),
            "day": ("run", [int(lab["day"]) for lab in labels]),
            "t0_s": ("run", [float(ep.t0_s) for ep in episodes], {"units": "s"}),
        },
        attrs={"title": "mcttool plan evaluate: depth paths over the current map"},
    )
    path = Path(path)
    ds.to_netcdf(path)
    return path


def plot_paths(nc_path, out_dir, suffix: str = "") -> list[Path]:
    """One figure per profile: each held-out run's current map with every planner's depth path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import xarray as xr

    out_dir = Path(out_dir)
    figures = []
    with xr.open_dataset(nc_path) as ds:
        ds = ds.load()
    styles = {"dqn": ("C3", "-"), "fixed_50m": ("k", ":"), "greedy": ("C1", "--"),
              "oracle": ("w", "-"), "rh_dp_gp": ("C2", "-."), "sample_dp": ("C6", "--"),
              "fixed_40m": ("0.6", ":")}
    for profile in dict.fromkeys(str(v) for v in ds.profile.values):
        runs = [int(r) for r in ds.run.values if str(ds.profile.values[r]) == profile]
        if not runs:
            continue
        n = len(runs)
        cols = min(4, n)
        rows = int(np.ceil(n / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.4 * rows), squeeze=False, sharey=True,
                                 constrained_layout=True)
        vmin = float(ds.speed.sel(run=runs).min())
        vmax = float(ds.speed.sel(run=runs).max())
        for ax, r in zip(axes.ravel(), runs):
            mesh = ax.pcolormesh(ds.time_fine, ds.depth, ds.speed.sel(run=r).T, shading="auto",
                                 vmin=vmin, vmax=vmax, cmap="viridis")
            # The DQN is drawn last and widest so that a baseline on the same path does not hide it.
            names = sorted(ds.planner.values, key=lambda n: str(n) == "dqn")
            for name in names:
                color, ls = styles.get(str(name), ("C4", "-"))
                ax.step(ds.step_edge, ds.depth_path.sel(run=r, planner=name), where="post",
                        color=color, ls=ls, lw=2.4 if str(name) == "dqn" else 1.4, label=str(name))
            ax.set_title(f"{profile}, day {int(ds.day.values[r])}")
            ax.set_ylim(float(ds.depth.max()), float(ds.depth.min()) - 8.0)
            ax.set_xlabel("time (h)")
        for ax in axes.ravel()[n:]:
            ax.axis("off")
        axes[0, 0].set_ylabel("depth (m)")
        axes[0, 0].legend(loc="lower right", fontsize=7, framealpha=0.6)
        fig.colorbar(mesh, ax=axes.ravel().tolist(), label="current speed (m/s)")
        path = out_dir / f"paths{suffix}_{profile}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        figures.append(path)
    return figures
