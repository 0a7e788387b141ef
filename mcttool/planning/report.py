"""Evaluation of the shipped planner on the default data: the numbers, a NetCDF file, figures.

:func:`evaluate_default` is what ``mcttool plan evaluate`` and ``examples/planner_comparison.py``
run: the DQN, fixed 50 m, greedy, the DP oracle and receding-horizon DP on the forecast mean, on
the held-out days of both shipped fields. With an output folder it writes ``evaluation.json``,
``paths.nc`` (current map and every planner's depth path per day) and one figure per shear drawn
from ``paths.nc`` by :func:`plot_paths`.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Callable

import numpy as np

from mcttool.planning.data import SECONDS_PER_DAY, SHEARS, load_default_speed_fields, make_forecaster_factory
from mcttool.planning.dqn import DEFAULT_MODEL, DQNPlanner
from mcttool.planning.env import HistoricalEpisodes
from mcttool.planning.evaluate import evaluate
from mcttool.planning.planners import FixedDepthPlanner, GreedyPlanner, OraclePlanner, RecedingHorizonDPPlanner

# The five planners of the issue, then a diagnostic: staying at the top of the depth range.
PLANNER_ORDER = ("dqn", "fixed_50m", "greedy", "oracle", "rh_dp_gp", "fixed_40m")
RH_HORIZON_STEPS = 6


def build_planners(dqn: DQNPlanner) -> dict:
    """The planners of the comparison, keyed as in the JSON contract (plus ``fixed_40m``)."""
    s = dqn.settings
    return {
        "dqn": dqn,
        "fixed_50m": FixedDepthPlanner(50.0, s),
        "greedy": GreedyPlanner(s),
        "oracle": OraclePlanner(s),
        "rh_dp_gp": RecedingHorizonDPPlanner(s, horizon_steps=RH_HORIZON_STEPS, name="rh_dp_gp"),
        "fixed_40m": FixedDepthPlanner(s.z_min_m, s),
    }


def evaluate_default(model_path=DEFAULT_MODEL, days=None, forecaster: str | None = None,
                     noise_fraction: float | None = None, out_dir=None,
                     progress: Callable[[str], None] | None = None, fields=None,
                     power_model: str | None = None) -> dict:
    """Evaluate the planners on held-out days of the shipped fields (both shears).

    Parameters
    ----------
    model_path : path
        DQN zip (with its metadata JSON).
    days : list of int or None
        Held-out day indices (default :data:`mcttool.planning.data.EVAL_DAYS`).
    forecaster : str or None
        Forecaster of every forecast-based planner; None uses the model's training forecaster.
    noise_fraction : float or None
        Noisy-truth error; None uses the model's.
    out_dir : path or None
        Folder for ``evaluation.json``, ``paths.nc`` and figures.
    progress : callable or None
        Receives progress messages.
    fields : dict or None
        ``{shear: SpeedField}``; default the shipped fields.
    power_model : str or None
        ``"paper"`` or ``"pump"``: how every planner (and the oracle's optimum) is priced; None
        uses the model's. The DQN's observation does not depend on it.

    Returns
    -------
    dict
        ``{"planners": {...}, "days": [...], "by_shear": {...}, "forecaster": ..., ...}``.
    """
    from mcttool.planning.data import EVAL_DAYS

    import torch

    from mcttool.planning.data import describe_forecasters, forecaster_mismatch

    torch.set_num_threads(1)  # as in training: the GP fit is then the same computation
    say = progress or (lambda _msg: None)
    dqn = DQNPlanner.load(model_path)
    if power_model is not None and power_model != dqn.settings.power_model:
        dqn.settings = dataclasses.replace(dqn.settings, power_model=power_model)
    s = dqn.settings
    dqn_meta = dqn.metadata.get("dqn_settings", {})
    kind = forecaster or dqn_meta.get("forecaster", "noisy_truth")
    noise = dqn_meta.get("noise_fraction", 0.05) if noise_fraction is None else noise_fraction
    seed = int(dqn.metadata.get("seed", 0))
    days = list(EVAL_DAYS if days is None else days)
    fields = fields or load_default_speed_fields()
    say(f"evaluating on days {days} of {list(fields)} shear, forecaster {kind}")
    source = HistoricalEpisodes(list(fields.values()), s,
                                forecaster_factory=make_forecaster_factory(kind, noise, seed))
    mismatch = []
    if kind == dqn_meta.get("forecaster") and "forecasters" in dqn.metadata:
        mismatch = forecaster_mismatch(dqn.metadata["forecasters"], describe_forecasters(source))
        for line in mismatch:
            say(f"warning: the model was trained on other forecasts: {line}")
    episodes, labels = [], []
    for fi, shear in enumerate(fields):
        for d in days:
            episodes.append(source.episode(fi, d * SECONDS_PER_DAY))
            start = fields[shear].attrs.get("start_time")
            date = str(np.datetime64(start, "s") + np.timedelta64(int(d * SECONDS_PER_DAY), "s"))[:10] if start else None
            labels.append({"shear": shear, "day": d, "date": date})
    planners = build_planners(dqn)
    result = evaluate(planners, episodes, s, labels)
    runs = result.pop("runs")
    by_shear = {}
    for shear in fields:
        idx = [i for i, lab in enumerate(labels) if lab["shear"] == shear]
        by_shear[shear] = _summary_of(result["days"], idx, planners)
    out = {
        "planners": {name: result["planners"][name] for name in PLANNER_ORDER},
        "days": result["days"],
        "by_shear": by_shear,
        "forecaster": kind,
        "noise_fraction": noise if kind == "noisy_truth" else None,
        "rh_dp_horizon_steps": RH_HORIZON_STEPS,
        "model": str(model_path),
        "model_seed": seed,
        "forecaster_matches_training": not mismatch,
        "settings": {"t_p_s": s.t_p_s, "dz_m": s.dz_m, "z_min_m": s.z_min_m, "z_max_m": s.z_max_m,
                     "start_depth_m": s.start_depth_m, "power_model": s.power_model,
                     "episode_steps": s.episode_steps},
    }
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "evaluation.json").write_text(json.dumps(out, indent=2) + "\n")
        nc = write_paths_netcdf(out_dir / "paths.nc", episodes, labels, runs, s)
        figs = plot_paths(nc, out_dir)
        say(f"wrote {out_dir / 'evaluation.json'}, {nc}, {len(figs)} figures")
    return out


def _summary_of(days: list[dict], idx: list[int], planners) -> dict:
    base = np.array([days[i]["planners"]["fixed_50m"]["energy_kwh"] for i in idx])
    oracle = np.array([days[i]["planners"]["oracle"]["energy_kwh"] for i in idx])
    out = {}
    for name in planners:
        e = np.array([days[i]["planners"][name]["energy_kwh"] for i in idx])
        p = np.array([days[i]["planners"][name]["pump_kwh"] for i in idx])
        og = float(np.sum(oracle - base))
        out[name] = {"energy_kwh": float(e.mean()), "gain_percent": float(np.mean(100 * (e - base) / base)),
                     "oracle_fraction": float(np.sum(e - base) / og) if og > 0 else float("nan"),
                     "pump_kwh": float(p.mean())}
    return out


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
            "shear": ("run", [lab["shear"] for lab in labels]),
            "day": ("run", [int(lab["day"]) for lab in labels]),
            "t0_s": ("run", [float(ep.t0_s) for ep in episodes], {"units": "s"}),
        },
        attrs={"title": "mcttool plan evaluate: depth paths over the current map"},
    )
    path = Path(path)
    ds.to_netcdf(path)
    return path


def plot_paths(nc_path, out_dir) -> list[Path]:
    """One figure per shear: each held-out day's current map with every planner's depth path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import xarray as xr

    out_dir = Path(out_dir)
    figures = []
    with xr.open_dataset(nc_path) as ds:
        ds = ds.load()
    styles = {"dqn": ("C3", "-"), "fixed_50m": ("k", ":"), "greedy": ("C1", "--"),
              "oracle": ("w", "-"), "rh_dp_gp": ("C2", "-."), "fixed_40m": ("0.6", ":")}
    for shear in SHEARS:
        runs = [int(r) for r in ds.run.values if str(ds.shear.values[r]) == shear]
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
            ax.set_title(f"{shear} shear, day {int(ds.day.values[r])}")
            ax.set_ylim(float(ds.depth.max()), float(ds.depth.min()) - 8.0)
            ax.set_xlabel("time (h)")
        for ax in axes.ravel()[n:]:
            ax.axis("off")
        axes[0, 0].set_ylabel("depth (m)")
        axes[0, 0].legend(loc="lower right", fontsize=7, framealpha=0.6)
        fig.colorbar(mesh, ax=axes.ravel().tolist(), label="current speed (m/s)")
        path = out_dir / f"paths_{shear}_shear.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        figures.append(path)
    return figures
