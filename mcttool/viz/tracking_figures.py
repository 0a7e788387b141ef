"""Figures of a closed-loop tracking result, drawn from its NetCDF file (plotting at the edge).

:func:`tracking_figures` writes four PNGs: depth vs reference, Euler angles with the +-6 deg band,
each input with its bounds, and the QP solve time per step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from mcttool.states import INPUT_NAMES


def tracking_figures(result: str | Path | xr.Dataset, out_dir: str | Path,
                     euler_limit_deg: float = 6.0) -> list[Path]:
    """Draw the tracking figures of a result file (or dataset) into ``out_dir``; return paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ds = xr.open_dataset(result) if not isinstance(result, xr.Dataset) else result
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = ds["time"].values
    name = ds.attrs.get("scenario", "run")
    paths = []

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, ds["z"], label="depth z")
    ax.plot(t, ds["z_ref"], "--", label="reference")
    if "z_ref_shaped" in ds:
        # the rate-limited reference of sample k is the target at k+1
        ax.plot(t + ds.attrs.get("Ts", 2.0), ds["z_ref_shaped"], "-.", lw=0.9,
                label="rate-limited reference")
    ax.plot(t, ds["z_hat"], ":", label="estimate")
    ax.invert_yaxis()
    ax.set(xlabel="time [s]", ylabel="depth [m]", title=f"{name}: depth")
    ax.legend()
    paths.append(_save(fig, out / "depth.png"))

    fig, ax = plt.subplots(figsize=(7, 3.5))
    psi_eq = ds.attrs["x_eq"][12]
    ax.plot(t, np.rad2deg(ds["phi"]), label="roll phi")
    ax.plot(t, np.rad2deg(ds["theta"]), label="pitch theta")
    ax.plot(t, np.rad2deg(ds["psi"] - psi_eq), label="yaw psi - psi_eq")
    for s in (-1, 1):
        ax.axhline(s * euler_limit_deg, color="k", lw=0.8, ls="--")
    ax.set(xlabel="time [s]", ylabel="angle [deg]", title=f"{name}: Euler angles")
    ax.legend()
    paths.append(_save(fig, out / "euler.png"))

    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for j, (ax, n) in enumerate(zip(axes, INPUT_NAMES)):
        ax.plot(t, ds[n], label=n)
        ax.axhline(ds.attrs["u_min"][j], color="r", lw=0.8, ls="--")
        ax.axhline(ds.attrs["u_max"][j], color="r", lw=0.8, ls="--")
        ax.set_ylabel(f"{n} [{ds[n].attrs.get('units', '')}]")
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(f"{name}: inputs and bounds")
    paths.append(_save(fig, out / "inputs.png"))

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.semilogy(t, ds["qp_solve_time"] * 1e6, ".", ms=2)
    ax.set(xlabel="time [s]", ylabel="QP update + solve [us]", title=f"{name}: QP solve time")
    paths.append(_save(fig, out / "qp_time.png"))
    return paths


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path
