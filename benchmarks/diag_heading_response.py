"""How a turbulent run's heading follows the flow's direction: why it leaves the +-6 deg band.

    python benchmarks/diag_heading_response.py RUN.nc [RUN.nc ...] [--json]

For each run (a study's ``runs/*.nc`` with ``turbulence = true``, or a ``mcttool track`` run
saved with its dataset) it prints the heading's largest deviation from three directions: the
field's record (the study's ``max_abs_yaw_dev_deg``), the inflow with its turbulence at the
rotor centre (``max_abs_yaw_to_inflow_deg``), that inflow's centred 10-minute mean (the
mean direction of a 10-minute ensemble) and the turbine's azimuth about the anchor (the
horizontal direction from the anchor to the hull, the states' ``x``, ``y``), each turn
counted from the run's start; then, per period band, the gain, phase and coherence from the
inflow direction to the heading (:func:`mcttool.sim.metrics.heading_response`) and to the
azimuth. With ``--json``, one JSON object on stdout.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from mcttool.cli_util import json_text
from mcttool.sim.metrics import (euler_deviation_deg, heading_response, inflow_turn,
                                 transfer_bands, unwrapped_about, yaw_to_inflow_deg)

MEAN_WINDOW_S = 600.0     # a 10-minute ensemble, the records' averaging window


def yaw_to_mean_inflow_deg(ds, window_s: float = MEAN_WINDOW_S) -> np.ndarray:
    """The heading's deviation from the inflow direction's centred running mean over
    ``window_s`` (an odd number of samples), deg, where the window lies inside the run."""
    inflow, chi0 = inflow_turn(ds)
    n = int(round(window_s / float(ds.attrs["Ts"]))) | 1
    if n > inflow.size:
        raise ValueError(f"the run ({inflow.size} samples) is shorter than the {window_s:g} s "
                         "mean window")
    mean = np.convolve(inflow, np.ones(n) / n, mode="valid")
    psi_ref = ds.attrs["psi_eq"] + mean - chi0
    psi = unwrapped_about(ds["psi"].values, ds.attrs["psi_eq"] + inflow[0] - chi0)
    return np.degrees(np.abs(psi[n // 2:n // 2 + mean.size] - psi_ref))


def azimuth_turn(ds) -> np.ndarray:
    """The turbine's azimuth about the anchor, turned since the start, rad (unwrapped)."""
    azimuth = np.unwrap(np.arctan2(ds["y"].values, ds["x"].values))
    return azimuth - azimuth[0]


def heading_turn(ds) -> np.ndarray:
    """The heading turned since the start, rad (unwrapped about the trim's heading)."""
    psi = unwrapped_about(ds["psi"].values, ds.attrs["psi_eq"])
    return psi - psi[0]


def describe(path: str) -> dict:
    """The deviations and the band table of one run file."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        ds = ds.load()
    if "chi_inflow" not in ds:
        raise ValueError(f"{path} has no chi_inflow: a run with turbulence is needed")
    inflow, _ = inflow_turn(ds)
    azimuth = azimuth_turn(ds)
    return {"run": path,
            "max_abs_yaw_dev_deg": float(np.max(euler_deviation_deg(ds)[2])),
            "max_abs_yaw_to_inflow_deg": float(np.max(yaw_to_inflow_deg(ds))),
            "max_abs_yaw_to_10min_inflow_deg": float(np.max(yaw_to_mean_inflow_deg(ds))),
            "max_abs_yaw_to_azimuth_deg": float(np.degrees(np.max(np.abs(
                heading_turn(ds) - azimuth)))),
            "bands": heading_response(ds),
            "azimuth_bands": transfer_bands(inflow, azimuth, float(ds.attrs["Ts"]))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="run NetCDF files")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    try:
        rows = [describe(p) for p in args.runs]
    except (OSError, ValueError) as exc:
        sys.exit(f"error: {exc}")
    if args.json:
        print(json_text({"runs": rows}))
        return
    for r in rows:
        print(f"{r['run']}: heading from the record {r['max_abs_yaw_dev_deg']:.2f} deg, from "
              f"the inflow {r['max_abs_yaw_to_inflow_deg']:.2f} deg, from its 10-min mean "
              f"{r['max_abs_yaw_to_10min_inflow_deg']:.2f} deg, from the azimuth about the "
              f"anchor {r['max_abs_yaw_to_azimuth_deg']:.2f} deg")
        print("  from the inflow direction:   to the heading          to the azimuth")
        print("  period s          gain  phase deg  coherence    gain  phase deg  coherence")
        for b, a in zip(r["bands"], r["azimuth_bands"]):
            lo, hi = b["period_s"]
            print(f"  {lo:5.0f}-{hi:<5.0f} {b['gain']:11.3f} {b['phase_deg']:10.1f} "
                  f"{b['coherence']:10.2f} {a['gain']:7.3f} {a['phase_deg']:10.1f} "
                  f"{a['coherence']:10.2f}")


if __name__ == "__main__":
    main()
