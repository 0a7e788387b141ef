"""Figures of the paper's study, drawn from ``results.nc`` (plotting at the edge).

:func:`study_figures` writes, one column per shear profile:

``depth.png``        depth of every planner's run and the planned depth it tracked;
``euler.png``        roll, pitch and yaw deviation of every run with the +-6 deg band;
``inputs.png``       the two tank fills and the torque input with the MPC's bounds;
``current_map.png``  the true speed over time and depth with every run's path, and the current at
                     the turbine against the forecast's first step (mean +- 2 std) at the planned
                     depth;
``energy.png``       hourly net power and cumulative net energy of every planner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from mcttool.states import INPUT_NAMES

EULER_LIMIT_DEG = 6.0
COLORS = {"dqn": "C0", "fixed_50m": "C1", "oracle": "C2", "rh_dp": "C4", "greedy": "C5"}
#: the oracle dotted over the others: the DQN often takes the oracle's path exactly
STYLES = {"oracle": ":"}


def study_figures(result: str | Path | xr.Dataset, out_dir: str | Path) -> list[Path]:
    """Draw the study figures of ``results.nc`` (or its dataset) into ``out_dir``; return paths."""
    import matplotlib
    matplotlib.use("Agg")

    ds = xr.load_dataset(result) if not isinstance(result, xr.Dataset) else result
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [_depth(ds, out), _euler(ds, out), _inputs(ds, out), _current_map(ds, out),
            _energy(ds, out)]


def _runs(ds, profile):
    """(planner, run) pairs of a profile that ran (a failed run is all-NaN in results.nc)."""
    for planner in ds["planner"].values:
        run = ds.sel(profile=profile, planner=planner)
        if np.isfinite(run["z"].values).any():
            yield str(planner), run


def _hours(ds):
    return (ds["time"].values - ds.attrs.get("t0_s", ds["time"].values[0])) / 3600.0


def _grid(n_rows, ds, height=2.6):
    import matplotlib.pyplot as plt

    n_cols = ds.sizes["profile"]
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(5.2 * n_cols, height * n_rows),
                             sharex=True, squeeze=False)
    return fig, axes


def _depth(ds, out):
    fig, axes = _grid(1, ds, 3.4)
    h = _hours(ds)
    for j, profile in enumerate(ds["profile"].values):
        ax = axes[0, j]
        for planner, run in _runs(ds, profile):
            c = COLORS.get(planner)
            ax.plot(h, run["z"], color=c, lw=1.2, ls=STYLES.get(planner, "-"),
                    label=f"{planner}: depth")
            ax.plot(h, run["z_ref"], color=c, lw=0.8, ls="--", label=f"{planner}: plan")
        ax.invert_yaxis()
        ax.set(title=f"{profile} shear", xlabel="time [h]", ylabel="depth [m]")
    axes[0, 0].legend(fontsize=7, ncol=2)
    return _save(fig, out / "depth.png")


def _euler(ds, out):
    names = (("phi", "roll"), ("theta", "pitch"), ("psi", "yaw - trim"))
    fig, axes = _grid(3, ds)
    h = _hours(ds)
    for j, profile in enumerate(ds["profile"].values):
        for i, (var, label) in enumerate(names):
            ax = axes[i, j]
            for planner, run in _runs(ds, profile):
                a = run[var].values
                if var == "psi":   # the deviation from that run's own trim heading
                    a = np.unwrap(a) - float(run["psi_eq"])
                ax.plot(h, np.degrees(a), color=COLORS.get(planner), lw=0.8, label=planner)
            for s in (-1, 1):
                ax.axhline(s * EULER_LIMIT_DEG, color="k", lw=0.8, ls="--")
            ax.set_ylabel(f"{label} [deg]")
        axes[0, j].set_title(f"{profile} shear: Euler angles (band +-{EULER_LIMIT_DEG:g} deg)")
        axes[-1, j].set_xlabel("time [h]")
    axes[0, 0].legend(fontsize=7)
    return _save(fig, out / "euler.png")


def _inputs(ds, out):
    fig, axes = _grid(3, ds)
    h = _hours(ds)
    for j, profile in enumerate(ds["profile"].values):
        for i, name in enumerate(INPUT_NAMES):
            ax = axes[i, j]
            for planner, run in _runs(ds, profile):
                ax.plot(h, run[name], color=COLORS.get(planner), lw=0.8, label=planner)
            if "u_min" in ds.attrs:
                for bound in (ds.attrs["u_min"][i], ds.attrs["u_max"][i]):
                    ax.axhline(bound, color="r", lw=0.8, ls="--")
            unit = ds[name].attrs.get("units", "")
            label = ("torque offset to -K p_r^2" if name == "tau_em"
                     and ds.attrs.get("generator_law") else name)
            ax.set_ylabel(f"{label} [{unit}]", fontsize=8)
        axes[0, j].set_title(f"{profile} shear: inputs and MPC bounds")
        axes[-1, j].set_xlabel("time [h]")
    axes[0, 0].legend(fontsize=7)
    return _save(fig, out / "inputs.png")


def _current_map(ds, out):
    import matplotlib.pyplot as plt

    n_cols = ds.sizes["profile"]
    fig, axes = plt.subplots(2, n_cols, figsize=(5.2 * n_cols, 6.4), squeeze=False,
                             gridspec_kw={"height_ratios": [3, 2]})
    t0 = ds.attrs.get("t0_s", float(ds["time"].values[0]))
    h = _hours(ds)
    for j, profile in enumerate(ds["profile"].values):
        ax = axes[0, j]
        first = ds.sel(profile=profile).isel(planner=0)
        zf = ds["field_depth"].values
        keep = zf <= 220.0
        mesh = ax.pcolormesh((ds["field_time"].values - t0) / 3600.0, zf[keep],
                             first["field_speed"].values[:, keep].T, shading="nearest",
                             cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="speed [m/s]")
        for planner, run in _runs(ds, profile):
            ax.plot(h, run["z"], color="w" if planner == "dqn" else COLORS.get(planner), lw=1.2,
                    label=planner)
        ax.invert_yaxis()
        ax.set(title=f"{profile} shear: true current and paths", ylabel="depth [m]")
        ax.legend(fontsize=7, loc="lower right")
        ax = axes[1, j]
        for planner, run in _runs(ds, profile):
            if planner != "dqn" and planner != str(ds["planner"].values[0]):
                continue
            ax.plot(h, run["U_c"], color="k", lw=0.8, label=f"{planner}: current at turbine")
            tf = (run["plan_forecast_time"].values - t0) / 3600.0
            grid = ds["plan_depth"].values
            idx = [int(np.argmin(np.abs(grid - z))) for z in run["plan_target_m"].values]
            mean = run["plan_forecast_mean"].values[np.arange(len(idx)), idx]
            std = run["plan_forecast_std"].values[np.arange(len(idx)), idx]
            # each plan's first-step forecast holds until the next plan (and the run's end)
            tf = np.r_[tf, h[-1]]
            mean, std = np.r_[mean, mean[-1:]], np.r_[std, std[-1:]]
            ax.step(tf, mean, where="post", color="C3", lw=1.0, label="forecast at plan, mean")
            ax.fill_between(tf, mean - 2 * std, mean + 2 * std, step="post", color="C3",
                            alpha=0.25, label="+- 2 std")
            break
        ax.set(xlabel="time [h]", ylabel="speed [m/s]")
        ax.legend(fontsize=7)
    return _save(fig, out / "current_map.png")


def _energy(ds, out):
    fig, axes = _grid(2, ds, 3.0)
    Ts = float(ds.attrs["Ts"])
    h = _hours(ds)
    per_hour = int(round(3600.0 / Ts))
    for j, profile in enumerate(ds["profile"].values):
        for planner, run in _runs(ds, profile):
            p_net = run["P_net"].values
            n = len(p_net) // per_hour * per_hour
            hourly = p_net[:n].reshape(-1, per_hour).mean(axis=1) / 1e3
            c = COLORS.get(planner)
            ls = STYLES.get(planner, "-")
            axes[0, j].step(np.arange(len(hourly) + 1), np.r_[hourly, hourly[-1:]], where="post",
                            color=c, ls=ls, label=planner)
            axes[1, j].plot(h, np.cumsum(p_net) * Ts / 3.6e9, color=c, ls=ls, label=planner)
        axes[0, j].set(title=f"{profile} shear: net power", ylabel="hourly mean [kW]")
        axes[1, j].set(xlabel="time [h]", ylabel="cumulative net [MWh]")
    axes[0, 0].legend(fontsize=7)
    return _save(fig, out / "energy.png")


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
