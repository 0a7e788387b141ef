"""Figure of the Florida Current section generator: a section snapshot and the mooring record.

Takes data objects (the drawn processes, a field) and writes one PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mcttool.viz.ocean_figures import _plt


def plot_section_and_mooring(section_x_km, section_z, section_along, field, path,
                             days: float = 10.0) -> Path:
    """Three panels: along-stream speed across the section at one time (mooring at x = 0),
    speed and heading over time and depth at the mooring for the first ``days``.

    Parameters
    ----------
    section_x_km : (n_x,), km, positive offshore
    section_z : (n_z,), m
    section_along : (n_x, n_z), m/s
    field : CurrentField
        The mooring record (``speed``, ``east``, ``north``).
    path : str or Path
    days : float, days
    """
    plt = _plt()
    keep = field.times_s <= days * 86400.0
    t = field.times_s[keep] / 86400.0
    z = field.depths
    heading = np.degrees(np.arctan2(field.ds["east"].values[keep], field.ds["north"].values[keep]))
    fig, ax = plt.subplots(1, 3, figsize=(13, 4.2), gridspec_kw={"width_ratios": [1, 1.6, 1.6]})
    m = ax[0].pcolormesh(section_x_km, section_z, section_along.T, shading="auto",
                         cmap="viridis", vmin=-0.3, vmax=2.2)
    ax[0].axvline(0.0, color="w", ls="--", lw=1)
    ax[0].set_xlabel("cross-stream x [km] (mooring at 0)")
    ax[0].set_title("along-stream velocity [m/s], one time", fontsize=9)
    fig.colorbar(m, ax=ax[0])
    m = ax[1].pcolormesh(t, z, field.speed[keep].T, shading="auto", cmap="viridis",
                         vmin=0.0, vmax=2.4)
    ax[1].set_title("speed at the mooring [m/s]", fontsize=9)
    fig.colorbar(m, ax=ax[1])
    m = ax[2].pcolormesh(t, z, heading.T, shading="auto", cmap="twilight", vmin=-180, vmax=180)
    ax[2].set_title("heading at the mooring [deg from north]", fontsize=9)
    fig.colorbar(m, ax=ax[2])
    for a in ax:
        a.invert_yaxis()
        a.set_ylabel("depth [m]")
    for a in ax[1:]:
        a.set_xlabel("time [days]")
        a.axhspan(40, 200, color="w", alpha=0.0, lw=0)
        a.axhline(40, color="w", lw=0.6, ls=":")
        a.axhline(200, color="w", lw=0.6, ls=":")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
