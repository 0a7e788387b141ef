"""Figures of the ocean environment (matplotlib, Agg): profile, time-depth map, forecast bands.

Each function takes data objects (never recomputes them) and writes one PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_profile(field, path) -> Path:
    """Mean speed profile with the 5–95 % band, m/s vs depth (m, down)."""
    plt = _plt()
    sp = field.speed
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(sp, axis=0)
        lo, hi = np.nanpercentile(sp, [5, 95], axis=0)
    fig, ax = plt.subplots(figsize=(4.5, 6))
    ax.fill_betweenx(field.depths, lo, hi, alpha=0.3, label="5–95 %")
    ax.plot(mean, field.depths, label="time mean")
    ax.invert_yaxis()
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("depth [m]")
    ax.legend()
    ax.set_title(str(field.ds.attrs.get("title", "current profile")), fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_time_depth(field, path) -> Path:
    """Speed over time (days) and depth (m) as a colour map."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    days = field.times_s / 86400.0
    m = ax.pcolormesh(days, field.depths, field.speed.T, shading="auto", cmap="viridis")
    ax.invert_yaxis()
    ax.set_xlabel(f"time since {np.datetime_as_string(field.t0, unit='m')} [days]")
    ax.set_ylabel("depth [m]")
    fig.colorbar(m, ax=ax, label="speed [m/s]")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_forecast(forecast, path, depths=(50.0, 100.0, 200.0), truth=None, history=None) -> Path:
    """Forecast mean with 95 % bands at a few depths; optional truth and recent history.

    Parameters
    ----------
    forecast : Forecast
    path : str or Path
    depths : sequence of float, m
        Nearest forecast depths are drawn.
    truth : callable (t_s, z) -> m/s, optional
    history : (t_s array, speed array (n, n_z) on forecast.depths), optional
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4))
    hours = (forecast.times_s - forecast.t0_s) / 3600.0
    for z in depths:
        j = int(np.argmin(np.abs(forecast.depths - z)))
        line, = ax.plot(hours, forecast.mean[:, j], label=f"{forecast.depths[j]:g} m")
        ax.fill_between(hours, forecast.mean[:, j] - 1.96 * forecast.std[:, j],
                        forecast.mean[:, j] + 1.96 * forecast.std[:, j], alpha=0.2,
                        color=line.get_color())
        if truth is not None:
            ax.plot(hours, truth(forecast.times_s, forecast.depths[j]), ":", color=line.get_color())
        if history is not None:
            th, sh = history
            ax.plot((th - forecast.t0_s) / 3600.0, sh[:, j], color=line.get_color(), lw=0.8)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("hours from t0")
    ax.set_ylabel("speed [m/s]")
    ax.legend(title="mean ± 1.96 std" + (", truth dotted" if truth is not None else ""))
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
