"""CPU time of one study hour: the closed loop's own cost, far less load-dependent than wall time.

    python benchmarks/bench_loop_cpu.py [--hours 1] [--profile winter] [--substep 0.1 0.05]
                                        [--json] [--cprofile N] [--scenario FILE.toml]
                                        [--plant-environment profile|linear]

One :func:`mcttool.sim.run.run_one` run per plant sub-step (``fixed_50m`` planner, persistence
forecaster, the study's ocean: raw current, ``series`` sea, supervisor, profile environment),
after a warm-up run (compilation, trims). Prints per simulated hour the CPU time of ``run_one``
(its set-up included), the loop's own (``cpu_s``, where the checkout records it), the wall time
and the machine's load. ``--substep none`` runs a checkout's own sub-step, so the script also
measures an older commit: ``git worktree add /tmp/old COMMIT`` and
``PYTHONPATH=/tmp/old python benchmarks/bench_loop_cpu.py --substep none``. ``--cprofile N``
runs the first sub-step's hour once more under cProfile and prints its N largest entries by
cumulative time (where the hour's time goes; the profiler's own cost inflates the total).
``--scenario FILE.toml`` takes the ocean and settings of a scenario file (its profile, planner
and forecaster replaced by the benchmark's), ``--plant-environment`` what the plant is given.
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402  (after the thread setting, before numpy's BLAS starts)


def study_config(substep: float | None, hours: float, profile: str, scenario=None,
                 plant_environment: str | None = None):
    """The hour's configuration: the study's, or a scenario file's, with this benchmark's
    profile, planner and forecaster (and the sub-step and plant environment when given)."""
    import dataclasses

    from mcttool.sim.study import StudyConfig, load_config

    kw = {}
    names = {f.name for f in dataclasses.fields(StudyConfig)}
    for key, value in (("plant_substep_s", substep), ("plant_environment", plant_environment)):
        if value is not None:     # a checkout without the setting runs its own
            if key not in names:
                raise SystemExit(f"this mcttool has no {key}: leave its option out")
            kw[key] = value
    if scenario is not None:
        return load_config(scenario, hours=hours, profiles=[profile], planners=["fixed_50m"],
                           forecaster="persistence", **kw)
    return StudyConfig(hours=hours, profiles=(profile,), planners=("fixed_50m",),
                       forecaster="persistence", **kw)


def run_case(config) -> dict:
    import time

    from mcttool.sim.run import run_one

    profile, hours = config.profiles[0], config.hours
    substep = getattr(config, "plant_substep_s", None)
    run_one(config, profile, "fixed_50m")
    cpu0 = time.process_time()
    ds = run_one(config, profile, "fixed_50m")
    run_cpu = time.process_time() - cpu0
    loop_cpu = ds.attrs.get("cpu_s")
    out = {"substep_s": substep, "plant_environment": getattr(config, "plant_environment", None),
           "run_one_cpu_s_per_hour": run_cpu / hours,
           "cpu_s_per_hour": None if loop_cpu is None else float(loop_cpu) / hours,
           "wall_s_per_hour": float(ds.attrs["wall_s"]) / hours,
           "load_avg_1min": os.getloadavg()[0]}
    # the MPC's whole step and its solver in the closed loop, as the run recorded them
    for name, key in (("step_time", "make_step"), ("qp_solve_time", "qp_solve")):
        if name in ds:
            us = ds[name].values * 1e6
            out[f"{key}_median_us"] = float(np.nanmedian(us))
            out[f"{key}_p99_us"] = float(np.nanpercentile(us, 99))
    return out


def print_profile(config, top: int) -> None:
    """One more ``run_one`` under cProfile: its ``top`` entries by cumulative time."""
    import cProfile
    import pstats

    from mcttool.sim.run import run_one

    prof = cProfile.Profile()
    prof.runcall(run_one, config, config.profiles[0], "fixed_50m")
    pstats.Stats(prof).sort_stats("cumulative").print_stats(top)


def _substep(text: str) -> float | None:
    return None if text == "none" else float(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--profile", default="winter")
    ap.add_argument("--substep", type=_substep, nargs="+", default=[0.1, 0.05],
                    help="plant sub-steps, s ('none': the checkout's own, for older versions)")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ap.add_argument("--cprofile", type=int, default=None, metavar="N",
                    help="also print the N largest cProfile entries of one more hour")
    ap.add_argument("--scenario", default=None, metavar="FILE.toml",
                    help="the ocean and settings of a scenario file instead of the study's")
    ap.add_argument("--plant-environment", choices=("profile", "linear"), default=None,
                    help="what the plant is given of the current (default: the scenario's)")
    args = ap.parse_args(argv)
    configs = [study_config(h, args.hours, args.profile, args.scenario, args.plant_environment)
               for h in args.substep]
    rows = [run_case(c) for c in configs]
    if args.cprofile:
        print_profile(configs[0], args.cprofile)
    if args.json:
        from mcttool.cli_util import json_text
        sys.stdout.write(json_text({"hours": args.hours, "profile": args.profile, "cases": rows},
                                   indent=1))
        return 0
    print(f"{'sub-step s':>10s} {'run CPU s/h':>11s} {'loop CPU s/h':>12s} {'wall s/h':>9s} "
          f"{'load':>5s} {'make_step us med/p99':>21s} {'QP us med/p99':>14s}")
    for r in rows:
        sub = "default" if r["substep_s"] is None else f"{r['substep_s']:.3f}"
        loop = "-" if r["cpu_s_per_hour"] is None else f"{r['cpu_s_per_hour']:.2f}"
        step = (f"{r['make_step_median_us']:.0f}/{r['make_step_p99_us']:.0f}"
                if "make_step_median_us" in r else "-")
        qp = (f"{r['qp_solve_median_us']:.0f}/{r['qp_solve_p99_us']:.0f}"
              if "qp_solve_median_us" in r else "-")
        print(f"{sub:>10s} {r['run_one_cpu_s_per_hour']:11.2f} {loop:>12s} "
              f"{r['wall_s_per_hour']:9.2f} {r['load_avg_1min']:5.1f} {step:>21s} {qp:>14s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
