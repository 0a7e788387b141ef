"""Trim the turbine at its design point, linearize, and check the linear model in the time domain.

1. ``trim_point(1.6, depth=50.0)``: the tank fills that hold 50 m in a uniform 1.6 m/s current;
2. ``linearize`` and ``discretize(Ts=2.0)``: the paper's 13-state model, continuous and discrete;
3. ``eigen_report``: the eigenvalues next to the paper's, one-to-one;
4. a 0.01 step of both fills (more air, the turbine rises), 200 s on the nonlinear plant
   (quasi-static cable) and on the discrete linear model, side by side.

Runs in a few seconds. Usage::

    python examples/ex_trim_linearize.py [--plot depth_step.png]
"""

from __future__ import annotations

import argparse
import sys

import control
import numpy as np

from mcttool.plant.linearize import discretize, eigen_report, eigen_table, linearize
from mcttool.plant import Plant
from mcttool.states import STATE_NAMES
from mcttool.plant.trim import trim_point

FILL_STEP = 0.01      # air fill fraction added to both tanks
DURATION_S = 200.0
TS_S = 2.0
IZ = STATE_NAMES.index("z")


def depth_step(trim, sys_d):
    """Depth change after the fill step: nonlinear plant and discrete linear model (m)."""
    du = np.array([FILL_STEP, FILL_STEP, 0.0])
    plant = Plant(trim.params, cable="quasi_static")
    run = plant.simulate(trim.x_eq, DURATION_S, TS_S, u=trim.u_eq + du, e=trim.e_eq)
    t = np.asarray(run["time"])
    z_nl = np.asarray(run["z"]) - trim.x_eq[IZ]
    n = len(t)
    U = np.tile(du[:, None], (1, n))
    resp = control.forced_response(sys_d, T=np.arange(n) * TS_S, U=U)
    z_lin = np.asarray(resp.outputs).reshape(-1)
    return t, z_nl, z_lin


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", default=None, help="write the depth step figure (PNG)")
    args = parser.parse_args(argv)

    trim = trim_point(1.6, depth=50.0)
    print(f"trim: fills B_f = B_a = {trim.u_eq[0]:.4f}, tau_em = {trim.u_eq[2] / 1e3:.1f} kN m, "
          f"x = {trim.x_eq[7]:.1f} m, pitch {np.degrees(trim.x_eq[11]):.2f} deg, "
          f"cable tension {trim.outputs['cable_tension'] / 1e3:.0f} kN "
          f"({trim.iterations} Newton iterations, residual {trim.residual:.1e})")

    sys_c = linearize(trim)
    sys_d = discretize(sys_c, Ts=TS_S)
    rep = eigen_report(sys_c)
    print()
    print(eigen_table(rep))

    t, z_nl, z_lin = depth_step(trim, sys_d)
    print(f"\nfill step +{FILL_STEP}: depth change (m, negative = up)")
    print(f"{'t [s]':>6} {'nonlinear':>10} {'linear':>10}")
    for k in range(0, len(t), 20):
        print(f"{t[k]:6.0f} {z_nl[k]:10.3f} {z_lin[k]:10.3f}")
    err = float(np.max(np.abs(z_nl - z_lin)))
    print(f"max |nonlinear - linear| over {DURATION_S:.0f} s: {err:.3f} m "
          f"(largest excursion {np.max(np.abs(z_nl)):.2f} m)")

    if args.plot:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 3.2))
        ax.plot(t, z_nl, label="nonlinear plant")
        ax.plot(t, z_lin, "--", label="discrete linear model")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("depth change [m]")
        ax.invert_yaxis()
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
