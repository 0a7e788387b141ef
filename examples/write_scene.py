"""Ten minutes of the turbine rising after a ballast step, written as a meshcat scene.

    python examples/write_scene.py [--out scene.html] [--minutes 10] [--json]

Trims the turbine at 50 m depth in a 1.6 m/s current with shear, blows 5 % more air into both
tanks, simulates the nonlinear lumped-cable plant and writes a self-contained ``scene.html``
(open it in any browser, no network or server needed; the animation plays in the page).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from mcttool.plant import Plant
from mcttool.plant.trim import trim_point
from mcttool.viz.scene import write_scene

SHEAR = -0.002   # 1/s: the current weakens with depth, as in the Gulf Stream core


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="scene.html", help="output HTML file (default scene.html)")
    ap.add_argument("--minutes", type=float, default=10.0, help="simulated time, min")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = ap.parse_args(argv)
    if not 0 < args.minutes <= 24 * 60:
        raise ValueError(f"--minutes {args.minutes} must be in (0, 1440]")

    t0 = time.perf_counter()
    tr = trim_point(1.6, depth=50.0, shear=SHEAR)
    dt = 2.0
    t_final = dt * round(args.minutes * 60.0 / dt)
    ds = Plant(tr.params, cable="lumped").simulate(
        tr.x_eq, t_final, dt, u=tr.u_eq + np.array([0.05, 0.05, 0.0]), e=tr.e_eq)
    t_sim = time.perf_counter() - t0
    info = write_scene(args.out, ds, params=tr.params)
    result = {"out": args.out, "simulated_s": t_final, "depth_start_m": float(ds.z[0]),
              "depth_end_m": float(ds.z[-1]), "simulate_s": t_sim,
              "total_s": time.perf_counter() - t0, **info.to_dict()}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"wrote {args.out}: {info.n_bytes / 1e6:.2f} MB, {info.n_keyframes} keyframes, "
              f"{info.duration:.0f} s playback ({info.time_compression:.0f}x), rotor "
              f"{info.rotor_motion}; depth {result['depth_start_m']:.1f} -> "
              f"{result['depth_end_m']:.1f} m", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
