"""Cost of waves and a current profile in the plant and in the closed loop.

    python benchmarks/bench_waves.py [--hours H] [--steps N] [--json]

``plant_ms_per_step``: one 2 s control step of the lumped-cable plant (ROS2, 0.05 s sub-steps)
from the design trim (1.6 m/s, 50 m), with the 3-vector environment, the same current as a
profile table (calm), and a profile with each sea state of the reference record (H_s 0.8 / 2.0 /
5.0 m). ``closed_loop_s_per_hour``: the tracking closed loop (``step-down`` scenario: Kalman
filter + MPC + plant) over ``--hours`` simulated hours, the plant stepping in that sea, reported
per simulated hour, with its ratio to the calm 3-vector loop (target: <= 2 with waves).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from mcttool.cli_util import json_text
from mcttool.plant import Plant
from mcttool.plant.environment import SEA_STATES, ProfileEnvironment
from mcttool.plant.trim import trim_point

CASES = ("three_vector", "profile_calm", "normal", "low_current", "irma")


def _environment(case: str, e, z):
    if case == "three_vector":
        return None
    sea = None if case == "profile_calm" else SEA_STATES[case]
    return ProfileEnvironment.linear(e, z, sea=sea)


def bench_plant(trim, steps: int) -> dict:
    plant = Plant(trim.params, cable="lumped")
    x0 = plant.expand_state(trim.x_eq, trim.e_eq)
    u = trim.u_eq.copy()
    out = {}
    for case in CASES:
        env = _environment(case, trim.e_eq, trim.x_eq[9])
        x = x0.copy()
        x = plant.step(x, u, env if env is not None else trim.e_eq, 2.0, t=0.0)  # warm-up
        t0 = time.perf_counter()
        for k in range(steps):
            x = plant.step(x, u, env if env is not None else trim.e_eq, 2.0, t=2.0 * (k + 1))
        out[case] = (time.perf_counter() - t0) / steps * 1e3
    return out


class _SeaPlant:
    """The closed loop's plant with the sea added: the loop passes its 3-vector ``e``, the plant
    steps in the linear profile of ``e`` at the turbine with the sea state, at the loop's time."""

    def __init__(self, plant, sea):
        self.plant, self.sea, self.t = plant, sea, 0.0

    def step(self, x, u, e, dt):
        env = ProfileEnvironment.linear(e, float(x[9]), sea=self.sea)
        x = self.plant.step(x, u, env, dt, t=self.t)
        self.t += dt
        return x


def bench_closed_loop(hours: float) -> dict:
    from mcttool.control.closed_loop import run_closed_loop
    from mcttool.control.scenarios import _initial_state, build_controller, make_scenario

    scenario = make_scenario("step-down", hours * 3600.0)
    trim, _, mpc, est = build_controller()
    out = {}
    for case in CASES:
        plant = Plant(trim.params, cable="lumped")
        x0 = _initial_state(plant, trim)
        if case != "three_vector":
            sea = None if case == "profile_calm" else SEA_STATES[case]
            plant = _SeaPlant(plant, sea)
        t0 = time.perf_counter()
        ds = run_closed_loop(plant, x0, mpc, est, est.sensors.measure, scenario, trim.u_eq)
        out[case] = {"s_per_hour": (time.perf_counter() - t0) / hours,
                     "max_abs_pitch_deg": float(np.rad2deg(np.abs(ds["theta"]).max())),
                     "qp_failures": int(ds.attrs["qp_failures"])}
    base = out["three_vector"]["s_per_hour"]
    for case in CASES:
        out[case]["ratio_to_calm"] = out[case]["s_per_hour"] / base
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0, help="closed-loop hours per case")
    ap.add_argument("--steps", type=int, default=100, help="plant steps per case")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    trim = trim_point(1.6, depth=50.0)
    plant = bench_plant(trim, args.steps)
    res = {"load_avg_1min": os.getloadavg()[0], "cpu_count": os.cpu_count(),
           "plant_ms_per_step": plant,
           "plant_ratio_to_calm": {k: v / plant["three_vector"] for k, v in plant.items()},
           "closed_loop": bench_closed_loop(args.hours) if args.hours > 0 else {}}
    if args.json:
        sys.stdout.write(json_text(res, indent=1))
        return 0
    print(f"load average {res['load_avg_1min']:.1f} on {res['cpu_count']} cores")
    print(f"{'case':<16}{'plant ms/step':>15}{'ratio':>8}{'loop s/h':>10}{'ratio':>8}")
    for case in CASES:
        loop = res["closed_loop"].get(case, {})
        print(f"{case:<16}{plant[case]:>15.2f}{res['plant_ratio_to_calm'][case]:>8.2f}"
              f"{loop.get('s_per_hour', float('nan')):>10.1f}{loop.get('ratio_to_calm', float('nan')):>8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
