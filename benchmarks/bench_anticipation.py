"""The supervisor's anticipation in a study run: the same run with and without it.

    python benchmarks/bench_anticipation.py [--hours 6] [--profile winter] [--planner dqn]
                                            [--json FILE]
    python benchmarks/bench_anticipation.py --scripted [--json FILE]
    python benchmarks/bench_anticipation.py --forecast-change [--profile winter] [--depth 40]

Two :func:`mcttool.sim.run.run_one` runs with the study's defaults (raw current, the ``series``
sea state, the GP forecaster, supervisor and depth floor on) that differ only in
``anticipate``: the supervisor reads the run's forecast at the turbine's depth and moves the
tanks ahead of a forecast change (on), or acts on the depth and pitch only (off). Prints the
depth band figures, the interventions by kind, the violations and QP failures, the energy and
the wall time of each.

``--scripted``: the tracking runs of ``tests/sim/test_supervisor_anticipation.py`` instead --
holding 40 m, the current falls from 1.6 to 1.3 m/s at 1500 s as a step, or as a ramp over
120 s or 600 s, with the truth as the forecast (every 60 s) -- with and without the forecast.

``--forecast-change``: no closed loop; over the run's 24 h, every 600 s, the largest drop and
rise of the run's forecast at one depth within the supervisor's horizon, beside those of the
true 10-minute ensembles, and the quasi-static depth change they mean at the design point.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

KINDS = ("descend", "ascend", "pitch", "anticipate")


def run_case(anticipate: bool, hours: float, profile: str, planner: str, parts=None) -> dict:
    from mcttool.sim.metrics import energy_metrics
    from mcttool.sim.run import RunParts, run_one
    from mcttool.sim.study import StudyConfig

    config = StudyConfig(hours=hours, profiles=(profile,), planners=(planner,),
                         anticipate=anticipate)
    parts = parts or RunParts(config)
    t = time.perf_counter()
    ds = run_one(config, profile, planner, parts=parts)
    wall = time.perf_counter() - t
    m = energy_metrics(ds)
    return {"anticipate": anticipate, "wall_s": wall,
            **{k: m[k] for k in ("min_depth_m", "max_depth_m", "time_outside_band_s",
                                 "max_abs_euler_deg", "constraint_violations", "qp_failures",
                                 "supervisor_interventions", "energy_kwh")
               },
            **{f"supervisor_{k}": int(ds.attrs.get(f"supervisor_{k}", 0)) for k in KINDS},
            "supervisor_log": ds.attrs.get("supervisor_log", "")}, parts


def scripted_case(ramp_s: float, anticipate: bool) -> dict:
    import numpy as np

    from mcttool.sim.controller import TrackingController
    from mcttool.sim.scenarios import Scenario, run_tracking
    from mcttool.sim.supervisor import Supervisor

    drop_at, depth = 1500.0, 40.0

    def speed(t):
        return 1.6 - 0.3 * np.clip((np.asarray(t, dtype=float) - drop_at) / max(ramp_s, 1e-9),
                                   0.0, 1.0)

    def forecast(t_s, depth_m, horizon_s):
        times = t_s + np.arange(0.0, horizon_s + 1.0, 60.0)
        return times, speed(times)

    scenario = Scenario("forecast-drop", 2400.0, lambda t: np.full(np.shape(t), depth),
                        lambda t: np.array([float(speed(t)), 0.0, 0.0]), drop_at)
    sup = Supervisor(TrackingController.from_params(design_depth=depth),
                     forecast=forecast if anticipate else None)
    t = time.perf_counter()
    ds, m = run_tracking(scenario, sup)
    return {"ramp_s": ramp_s, "anticipate": anticipate, "wall_s": time.perf_counter() - t,
            "time_outside_band_s": m["time_outside_band_s"],
            **{k: m[k] for k in ("min_depth_m", "max_depth_m", "max_abs_euler_deg",
                                 "max_abs_roll_pitch_deg", "violations", "qp_failures",
                                 "supervisor_interventions")},
            "supervisor_log": ds.attrs.get("supervisor_log", "")}


def main_scripted(json_path) -> int:
    rows = [scripted_case(r, a) for r in (0.0, 120.0, 600.0) for a in (False, True)]
    print(f"{'ramp s':>6s} {'anticipate':10s} {'min z':>6s} {'max z':>6s} {'out s':>6s} "
          f"{'r/p':>5s} {'|Eul|':>5s} {'viol':>4s} {'qpf':>4s} {'sup':>4s}  log")
    for r in rows:
        print(f"{r['ramp_s']:6.0f} {str(r['anticipate']):10s} {r['min_depth_m']:6.1f} "
              f"{r['max_depth_m']:6.1f} {r['time_outside_band_s']:6.0f} "
              f"{r['max_abs_roll_pitch_deg']:5.2f} {r['max_abs_euler_deg']:5.2f} {r['violations']:4d} "
              f"{r['qp_failures']:4d} {r['supervisor_interventions']:4d}  "
              f"{r['supervisor_log'] or '-'}")
    if json_path:
        from mcttool.cli_util import json_text
        with open(json_path, "w") as f:
            f.write(json_text({"scripted": rows}))
    return 0


def forecast_change(profile: str, depth_m: float) -> dict:
    import numpy as np

    from mcttool.sim.run import RunParts
    from mcttool.sim.study import StudyConfig
    from mcttool.sim.supervisor import DepthGains, SupervisorSettings

    config = StudyConfig(hours=24.0, profiles=(profile,), planners=("dqn",))
    parts = RunParts(config)
    source = parts.anticipation_forecast(profile)
    horizon = SupervisorSettings().anticipation_horizon_s
    t0 = config.day * 86400.0 + config.start_hour * 3600.0
    origins = t0 + 600.0 * np.arange(144)
    # change from the forecast's first value (the present) to each later one
    changes = [source(t, depth_m, horizon)[1] for t in origins]
    fc_drop = np.array([np.min(c[1:] - c[0]) for c in changes])
    fc_rise = np.array([np.max(c[1:] - c[0]) for c in changes])
    truth = parts.truth(profile)
    grid = t0 + 600.0 * np.arange(144 + int(horizon / 600.0))
    z = np.array([depth_m])
    u = np.array([truth.mean_speed([t], z, 600.0, centred=True)[0, 0] for t in grid])
    n = int(horizon / 600.0)
    true_drop = np.array([np.min(u[i + 1:i + n + 1] - u[i]) for i in range(144)])
    true_rise = np.array([np.max(u[i + 1:i + n + 1] - u[i]) for i in range(144)])
    g = DepthGains.from_trim(parts.controller().trim).dz_dU
    return {"profile": profile, "depth_m": depth_m, "horizon_s": horizon, "dz_dU": g,
            "forecast_max_drop": float(-fc_drop.min()), "forecast_max_rise": float(fc_rise.max()),
            "truth_max_drop": float(-true_drop.min()), "truth_max_rise": float(true_rise.max())}


def main_forecast_change(profile: str, depth_m: float, json_path) -> int:
    r = forecast_change(profile, depth_m)
    print(f"{r['profile']} at {r['depth_m']:.0f} m, within {r['horizon_s']:.0f} s "
          f"(dz/dU = {r['dz_dU']:.0f} m per m/s at the design point):")
    for who in ("forecast", "truth"):
        d, u = r[f"{who}_max_drop"], r[f"{who}_max_rise"]
        print(f"  {who:8s} largest drop {d:.3f} m/s ({d * r['dz_dU']:.1f} m), "
              f"largest rise {u:.3f} m/s ({u * r['dz_dU']:.1f} m)")
    if json_path:
        from mcttool.cli_util import json_text
        with open(json_path, "w") as f:
            f.write(json_text(r))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=6.0)
    ap.add_argument("--profile", default="winter")
    ap.add_argument("--planner", default="dqn")
    ap.add_argument("--json", default=None, metavar="FILE")
    ap.add_argument("--scripted", action="store_true",
                    help="the scripted drops of the tests instead of a study run")
    ap.add_argument("--forecast-change", action="store_true",
                    help="the forecast's and the truth's changes within the horizon only")
    ap.add_argument("--depth", type=float, default=40.0, help="depth of --forecast-change, m")
    args = ap.parse_args(argv)
    if args.forecast_change:
        return main_forecast_change(args.profile, args.depth, args.json)
    if args.scripted:
        return main_scripted(args.json)
    rows, parts = [], None
    for anticipate in (False, True):
        row, parts = run_case(anticipate, args.hours, args.profile, args.planner, parts)
        rows.append(row)
    print(f"{'anticipate':10s} {'min z':>6s} {'max z':>6s} {'out s':>6s} {'|Eul|':>6s} "
          f"{'viol':>4s} {'qpf':>4s} {'sup':>4s} {'desc':>4s} {'asc':>4s} {'ptch':>4s} "
          f"{'ant':>4s} {'kWh':>8s} {'wall s':>7s}")
    for r in rows:
        print(f"{str(r['anticipate']):10s} {r['min_depth_m']:6.1f} {r['max_depth_m']:6.1f} "
              f"{r['time_outside_band_s']:6.0f} {r['max_abs_euler_deg']:6.2f} "
              f"{r['constraint_violations']:4d} {r['qp_failures']:4d} "
              f"{r['supervisor_interventions']:4d} {r['supervisor_descend']:4d} "
              f"{r['supervisor_ascend']:4d} {r['supervisor_pitch']:4d} "
              f"{r['supervisor_anticipate']:4d} {r['energy_kwh']:8.1f} "
              f"{r['wall_s']:7.1f}")
    for r in rows:
        print(f"anticipate={r['anticipate']}: log {r['supervisor_log'] or '-'}")
    if args.json:
        from mcttool.cli_util import json_text
        with open(args.json, "w") as f:
            f.write(json_text({"hours": args.hours, "profile": args.profile,
                               "planner": args.planner, "cases": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
