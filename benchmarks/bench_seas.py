"""Cost of the sea in a study hour: the same closed-loop run with and without waves.

    python benchmarks/bench_seas.py [--hours H] [--profile winter] [--json FILE]

One :func:`mcttool.sim.run.run_one` run (``fixed_50m`` planner, persistence forecaster, the
study's ocean: raw current, supervisor, profile environment) per sea state: ``calm``, the default
``series`` and ``irma`` (H_s 5 m). Prints the wall time per simulated hour and the ratio to calm
(target: <= 2 with waves), and the run's safety figures.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

CASES = ("calm", "series", "irma")


def run_case(sea: str, hours: float, profile: str) -> dict:
    from mcttool.sim.metrics import energy_metrics
    from mcttool.sim.run import run_one
    from mcttool.sim.study import StudyConfig

    config = StudyConfig(hours=hours, profiles=(profile,), planners=("fixed_50m",),
                         forecaster="persistence", sea_state=sea, depth_floor=False)
    t = time.perf_counter()
    ds = run_one(config, profile, "fixed_50m")
    wall = time.perf_counter() - t
    m = energy_metrics(ds)
    return {"sea_state": sea, "wall_s": wall, "loop_wall_s": float(ds.attrs["wall_s"]),
            "s_per_hour": float(ds.attrs["wall_s"]) / hours,
            **{k: m[k] for k in ("min_depth_m", "max_depth_m", "max_abs_euler_deg",
                                 "constraint_violations", "qp_failures",
                                 "supervisor_interventions", "max_cable_tension_kN",
                                 "time_outside_band_s")}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--profile", default="winter")
    ap.add_argument("--json", default=None, metavar="FILE")
    args = ap.parse_args(argv)
    rows = [run_case(c, args.hours, args.profile) for c in CASES]
    base = rows[0]["s_per_hour"]
    print(f"{'sea':8s} {'s/h':>7s} {'ratio':>6s} {'min z':>6s} {'max z':>6s} {'|Eul|':>6s} "
          f"{'viol':>4s} {'qpf':>4s} {'sup':>4s} {'T kN':>6s}")
    for r in rows:
        r["ratio_to_calm"] = r["s_per_hour"] / base
        print(f"{r['sea_state']:8s} {r['s_per_hour']:7.1f} {r['ratio_to_calm']:6.2f} "
              f"{r['min_depth_m']:6.1f} {r['max_depth_m']:6.1f} {r['max_abs_euler_deg']:6.2f} "
              f"{r['constraint_violations']:4d} {r['qp_failures']:4d} "
              f"{r['supervisor_interventions']:4d} {r['max_cable_tension_kN']:6.0f}")
    if args.json:
        from mcttool.cli_util import json_text
        with open(args.json, "w") as f:
            f.write(json_text({"hours": args.hours, "profile": args.profile, "cases": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
