"""Depth tracking on the nonlinear plant: the four tracking scenarios, nominal and perturbed.

For each scenario (step-down 50->40 m, step-up 50->70 m, ramp 50->70 m at 1 m/min, current
change 1.6->1.9 m/s at 50 m) the Kalman estimator and the tracking MPC are closed on the
nonlinear plant with the lumped-mass cable. With ``--robust`` the same controller also runs on
plants whose drag, thrust scale and (virtual) mass are scaled by 0.8 and 1.2. Every run writes
``<out>/<scenario>[_x<factor>]/results.nc``, ``summary.json`` and four figures, and the table of
all runs is printed (and written as ``<out>/summary.json``).

    python examples/tracking_steps.py [--out results/tracking] [--robust] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mcttool.viz.tracking_figures import tracking_figures
from mcttool.sim.scenarios import SCENARIO_NAMES, perturbed_params, run_scenario

#: The four tracking scenarios (``sea-state`` holds a depth in waves: run_sea_state, not these).
STEP_SCENARIOS = tuple(name for name in SCENARIO_NAMES if name != "sea-state")
FIELDS = ("violations", "max_abs_euler_deg", "max_abs_roll_pitch_deg", "max_abs_yaw_dev_deg",
          "qp_cold_retries",
          "steady_error_m", "settling_s", "qp_failures", "max_depth_error_m")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/tracking", help="output folder")
    ap.add_argument("--robust", action="store_true", help="also run the +-20 %% plants")
    ap.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = ap.parse_args(argv)
    out = Path(args.out)
    factors = (None, 0.8, 1.2) if args.robust else (None,)
    rows = {}
    for factor in factors:
        params = perturbed_params(factor=factor) if factor is not None else None
        for name in STEP_SCENARIOS:
            key = name if factor is None else f"{name}_x{factor}"
            print(f"running {key} ...", file=sys.stderr, flush=True)
            ds, m = run_scenario(name, plant_params=params, seed=args.seed)
            m["perturbation_factor"] = factor
            folder = out / key
            folder.mkdir(parents=True, exist_ok=True)
            ds.to_netcdf(folder / "results.nc")
            (folder / "summary.json").write_text(json.dumps(m, indent=2))
            tracking_figures(folder / "results.nc", folder)
            rows[key] = m
    (out / "summary.json").write_text(json.dumps(rows, indent=2))
    if args.json:
        json.dump(rows, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(f"{'run':26s} " + " ".join(f"{f[:14]:>14s}" for f in FIELDS))
        for key, m in rows.items():
            print(f"{key:26s} " + " ".join(f"{float(m[f]):14.3f}" for f in FIELDS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
