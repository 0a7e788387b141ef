"""CPU time of one study hour: the closed loop's own cost, far less load-dependent than wall time.

    python benchmarks/bench_loop_cpu.py [--hours 1] [--profile winter] [--substep 0.1 0.05]
                                        [--json]

One :func:`mcttool.sim.run.run_one` run per plant sub-step (``fixed_50m`` planner, persistence
forecaster, the study's ocean: raw current, ``series`` sea, supervisor, profile environment),
after a warm-up run (compilation, trims). Prints the loop's CPU time (``cpu_s``) and wall time
per simulated hour and the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")


def run_case(substep: float, hours: float, profile: str) -> dict:
    from mcttool.sim.run import run_one
    from mcttool.sim.study import StudyConfig

    config = StudyConfig(hours=hours, profiles=(profile,), planners=("fixed_50m",),
                         forecaster="persistence", plant_substep_s=substep)
    run_one(config, profile, "fixed_50m")
    ds = run_one(config, profile, "fixed_50m")
    return {"substep_s": substep, "cpu_s_per_hour": float(ds.attrs["cpu_s"]) / hours,
            "wall_s_per_hour": float(ds.attrs["wall_s"]) / hours,
            "load_avg_1min": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--profile", default="winter")
    ap.add_argument("--substep", type=float, nargs="+", default=[0.1, 0.05])
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = ap.parse_args(argv)
    rows = [run_case(h, args.hours, args.profile) for h in args.substep]
    if args.json:
        print(json.dumps({"hours": args.hours, "profile": args.profile, "cases": rows}, indent=1))
        return 0
    print(f"{'sub-step s':>10s} {'CPU s/h':>8s} {'wall s/h':>9s} {'load':>5s}")
    for r in rows:
        print(f"{r['substep_s']:10.3f} {r['cpu_s_per_hour']:8.2f} {r['wall_s_per_hour']:9.2f} "
              f"{r['load_avg_1min']:5.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
