"""Benchmark of the paper's study: wall time of every stage of the default study on this machine.

Runs ``run_study`` with the default configuration (24 h, both profiles, DQN + fixed 50 m +
oracle, GP forecaster, worker processes = cores) into a scratch folder and reports the wall
time of every stage: each profile's GP fit, each run (43 200 samples of plant + Kalman filter +
MPC + the hourly planner), the outputs (figures, scene, report) and the whole study, plus the
time per closed-loop sample.

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/bench_study.py [--hours 24] [--solver daqp]
[--jobs 2] [--scenario FILE] [--no-fit-cache] [--json]``. With ``--json`` one JSON object is printed on stdout.
The GP's hyperparameter search is reused from the per-machine cache when an earlier study,
training or evaluation made it (``GPSettings.fit_cache``); ``--no-fit-cache`` measures the
first study on a machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import sys
import tempfile
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=None, help="run length, h (default 24)")
    ap.add_argument("--solver", default=None, help="MPC QP solver (default: the study's)")
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    ap.add_argument("--out", default=None, help="keep the study folder here")
    ap.add_argument("--scenario", default=None,
                    help="a scenario file (TOML, as `mcttool study paper --scenario`) instead "
                         "of the default study; the options above override it")
    ap.add_argument("--no-fit-cache", action="store_true",
                    help="search the GP's hyperparameters afresh (the first study on a machine)"
                         " instead of reusing the per-machine cache")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    from mcttool.sim.study import load_config, run_study

    config = load_config(args.scenario, hours=args.hours, solver=args.solver, jobs=args.jobs)
    if args.no_fit_cache:
        options = {**(config.options or {}),
                   config.forecaster: {**config.options_for(config.forecaster), "fit_cache": False}}
        config = dataclasses.replace(config, options=options)
    out = args.out or tempfile.mkdtemp(prefix="mct-bench-study-")
    t0 = time.perf_counter()
    try:
        summary = run_study(config, out)
    finally:
        if not args.out:
            shutil.rmtree(out, ignore_errors=True)    # a scratch folder: only the times matter
    wall = time.perf_counter() - t0
    runs = {f"{p}/{n}": r["wall_s"] for p, rows in summary["profiles"].items()
            for n, r in rows.items() if "wall_s" in r}
    cpu = {f"{p}/{n}": r.get("cpu_s") for p, rows in summary["profiles"].items()
           for n, r in rows.items() if "wall_s" in r}
    samples = int(round(config.hours * 3600.0 / 2.0))
    result = {
        "hours": config.hours, "scenario": args.scenario, "solver": config.solver, "jobs": config.jobs or os.cpu_count(),
        "cpu_count": os.cpu_count(), "load_avg_1min": os.getloadavg()[0],
        "forecaster_fit_s": summary.get("forecaster_wall_s", {}),
        "fit_cache": not args.no_fit_cache,
        "run_wall_s": runs,
        "run_cpu_s": cpu,
        "per_sample_ms": {k: 1e3 * v / samples for k, v in runs.items()},
        "runs_phase_s": summary["runs_wall_s"],
        "outputs_s": summary["wall_s"] - summary["runs_wall_s"],
        "study_wall_s": wall, "target_s": 300.0, "failed_runs": summary["failed_runs"],
        "out": args.out,
    }
    if args.json:
        from mcttool.cli_util import json_text
        sys.stdout.write(json_text(result, indent=1))
        return 0
    print(f"study: {config.hours:g} h x {len(runs)} runs, solver {config.solver}, "
          f"{result['jobs']} worker(s), load {result['load_avg_1min']:.2f}")
    for profile, s in result["forecaster_fit_s"].items():
        print(f"  GP fit {profile:<5} {s:8.1f} s")
    for key, s in runs.items():
        print(f"  run {key:<16} {s:8.1f} s  ({result['per_sample_ms'][key]:.2f} ms/sample, "
              f"CPU {cpu[key]:.1f} s)")
    print(f"  runs phase         {result['runs_phase_s']:8.1f} s")
    print(f"  outputs            {result['outputs_s']:8.1f} s  (figures, scene, report)")
    print(f"  whole study        {wall:8.1f} s  (target <= 300 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
