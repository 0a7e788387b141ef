"""A depth step with the tracking MPC, closed on the nonlinear plant.

``run_scenario("step-down")`` trims the turbine at 50 m in 1.6 m/s, builds the paper's discrete
13-state model, the MPC (N = 40, Nc = 20, Ts = 2 s) and the Kalman estimator on it, and closes
the loop on the nonlinear plant with the lumped-mass cable and seeded sensor noise. The
reference steps from 50 m to 40 m at t = 100 s. The MPC sees the reference over its 80 s
horizon, so it starts to move before the step.

Runs in a few seconds with the default 600 s. Usage::

    python examples/ex_mpc_depth_step.py [--duration 2400] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from mcttool.sim.scenarios import run_scenario


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0, help="length of the run, s")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    args = parser.parse_args(argv)

    ds, metrics = run_scenario("step-down", duration_s=args.duration, seed=args.seed)
    print(f"{'t [s]':>6} {'z_ref [m]':>9} {'z [m]':>7} {'z_hat [m]':>9} {'B_f':>7} {'B_a':>7} "
          f"{'tau_em [kN m]':>13}")
    t = np.asarray(ds["time"])
    for k in range(0, len(t), 25):
        print(f"{t[k]:6.0f} {float(ds['z_ref'][k]):9.2f} {float(ds['z'][k]):7.2f} "
              f"{float(ds['z_hat'][k]):9.2f} {float(ds['B_f'][k]):7.4f} {float(ds['B_a'][k]):7.4f} "
              f"{float(ds['tau_em'][k]) / 1e3:13.1f}")
    keys = ("violations", "qp_failures", "settling_s", "steady_error_m", "max_abs_roll_pitch_deg",
            "max_abs_yaw_dev_deg", "qp_solve_median_us")
    print("\nmetrics: " + ", ".join(f"{k} = {metrics[k]:.4g}" if isinstance(metrics[k], float)
                                    else f"{k} = {metrics[k]}" for k in keys if k in metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
