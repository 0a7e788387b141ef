"""The README's overview figure, drawn from a 24 h study folder.

Left: the true current over time and depth for one profile of the study, with the depth path of the
shipped DQN planner and of the fixed 50 m baseline (each closed on the nonlinear plant by the
Kalman filter and the MPC). Right: the cumulative net energy of the two runs, with the gain from
the study's ``summary.json``.

``--from DIR`` reads an existing study folder (``results.nc`` and ``summary.json`` of
``mcttool study paper --out DIR``); without it the script first runs the full 24 h study
(``mcttool study paper`` defaults, about 3-5 min on 2 cores) into ``--study-out``.

Usage::

    python examples/make_readme_figure.py --from study-out [--profile summer]
    python examples/make_readme_figure.py            # runs the 24 h study first
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import xarray as xr

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "_static" / "study_overview.png"
COLORS = {"dqn": "white", "fixed_50m": "C1"}
ENERGY_COLORS = {"dqn": "C0", "fixed_50m": "C1"}
LABELS = {"dqn": "DQN planner", "fixed_50m": "fixed 50 m"}


def draw(study: Path, out: Path, profile: str | None = None) -> Path:
    """Draw the overview of ``profile`` (default: the study's first) from ``study`` into ``out``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = json.loads((study / "summary.json").read_text())
    ds = xr.open_dataset(study / "results.nc")
    profiles = [str(p) for p in ds["profile"].values]
    profile = profiles[0] if profile is None else profile
    if profile not in profiles:
        raise SystemExit(f"{study}: profile {profile!r} is not in the study; it has "
                         f"{', '.join(profiles)}")
    ds = ds.sel(profile=profile)
    t0 = float(ds.attrs.get("t0_s", ds["time"].values[0]))
    hours = (ds["time"].values - t0) / 3600.0
    Ts = float(ds.attrs["Ts"])
    rows = summary["profiles"][profile]
    for name in LABELS:
        if name not in rows or "error" in rows[name]:
            raise SystemExit(f"{study}: no successful {name} run for profile {profile!r}")

    fig, (ax_map, ax_e) = plt.subplots(1, 2, figsize=(10.0, 5.0), dpi=100,
                                       gridspec_kw={"width_ratios": [1.35, 1.0]})
    zf = ds["field_depth"].values
    keep = zf <= 150.0
    field = ds["field_speed"].isel(planner=0).values[:, keep].T
    mesh = ax_map.pcolormesh((ds["field_time"].values - t0) / 3600.0, zf[keep], field,
                             shading="nearest", cmap="viridis", rasterized=True)
    fig.colorbar(mesh, ax=ax_map, label="true current speed [m/s]", pad=0.02)
    for name, label in LABELS.items():
        ax_map.plot(hours, ds["z"].sel(planner=name).values, color=COLORS[name], lw=1.6,
                    label=label)
    ax_map.invert_yaxis()
    ax_map.set(xlim=(0, hours[-1]), xlabel="time [h]", ylabel="depth [m]",
               title=f"{profile}{' shear' if profile in ('low', 'high') else ''}: current and "
                     "turbine depth")
    ax_map.legend(loc="lower right", fontsize=8, facecolor="0.85")

    for name, label in LABELS.items():
        p_net = ds["P_net"].sel(planner=name).values
        ax_e.plot(hours, np.nancumsum(p_net) * Ts / 3.6e9, color=ENERGY_COLORS[name], lw=1.8,
                  label=f"{label}: {rows[name]['energy_kwh'] / 1e3:.2f} MWh")
    gain = rows["dqn"]["energy_gain_percent"]
    ax_e.set(xlim=(0, hours[-1]), xlabel="time [h]", ylabel="cumulative net energy [MWh]",
             title=f"DQN vs fixed 50 m: {gain:+.1f} % net energy")
    ax_e.grid(alpha=0.3)
    ax_e.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--from", dest="study", type=Path, default=None,
                        help="an existing study folder (else the 24 h study runs first)")
    parser.add_argument("--study-out", type=Path, default=Path("study-out"),
                        help="where the study is written when --from is not given")
    parser.add_argument("--profile", default=None,
                        help="profile shown (default: the study's first, summer in the default "
                             "study)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the PNG written")
    args = parser.parse_args(argv)

    study = args.study
    if study is None:
        from mcttool.sim.study import load_config, run_study

        study = args.study_out
        print(f"running the 24 h study (mcttool study paper defaults) into {study}")
        summary = run_study(load_config(), study, progress=print)
        if summary["failed_runs"]:
            print(f"{summary['failed_runs']} runs failed; see {study / 'summary.json'}")
            return 1
    path = draw(study, args.out, args.profile)
    print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB) from {study}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
