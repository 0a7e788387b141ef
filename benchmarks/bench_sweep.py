"""Sweep throughput: runs per minute serially and on a Dask LocalCluster of 1 and 2 workers.

The same run sets every time, each into a fresh folder (nothing resumed):

* ``closed_loop`` -- ``--closed-loop-runs`` closed-loop runs of 1 h (plant + Kalman + MPC,
  daqp, noisy-truth forecaster, receding-horizon DP, high shear; one seed each), a few
  seconds per run;
* ``planner`` -- the noise-robustness design of ``examples/sweep_noise.toml`` with
  ``--planner-samples`` samples (3 planners x 4 noise levels x 2 shears x samples runs of
  24 h, planner only), tens of milliseconds per run, batched into Dask tasks.

Reported per run set and configuration: the wall time with the cluster's start and stop
(what a user waits for), the time from the first submitted run to the last result, runs per
minute on both, and the speed-up over one worker. The numbers of every configuration are
checked to be identical (energy of every run), so the speed is of the same work.

Usage::

    python benchmarks/bench_sweep.py [--closed-loop-runs 8] [--planner-samples 10] [--json]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mcttool.cli_util import json_text  # noqa: E402
from mcttool.sweep import run_sweep, spec_from_dict  # noqa: E402


def closed_loop_spec(n: int):
    """``n`` one-hour closed-loop runs differing in their seed."""
    return spec_from_dict({
        "kind": "closed_loop", "name": "bench_closed_loop",
        "base": {"forecaster": "noisy_truth", "noise_fraction": 0.1, "solver": "daqp",
                 "hours": 1, "profiles": ["high"], "planners": ["rh_dp"]},
        "grid": {"seed": list(range(n))}})


def planner_spec(samples: int):
    """The noise-robustness design of ``examples/sweep_noise.toml`` with ``samples`` samples."""
    with (REPO / "examples" / "sweep_noise.toml").open("rb") as fh:
        data = tomllib.load(fh)
    data["random"]["n"] = samples
    data["name"] = "bench_planner"
    return spec_from_dict(data)


def warm_up(kind: str) -> float:
    """One run of ``kind`` outside the measured set (imports, field, DQN, code generation), s."""
    from mcttool.sweep.runner import execute_run

    spec = closed_loop_spec(1) if kind == "closed_loop" else planner_spec(1)
    params = dict(spec.runs[0].parameters, seed=10_000)   # not one of the measured runs
    t0 = time.perf_counter()
    res = execute_run(kind, params)
    if res["status"] != "done":
        raise RuntimeError(f"warm-up run failed: {res['error']}")
    return time.perf_counter() - t0


def measure(spec, workers: int | None, root: Path) -> dict:
    """One sweep into a fresh folder; ``workers`` None = serial (this process).

    Timed separately: starting the cluster, warming every worker up (one run outside the set,
    on every worker at once), the runs, and closing the cluster.
    """
    from mcttool.sweep.runner import open_client

    out = root / f"{spec.name}_{workers or 'serial'}"
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    client = cluster = None
    if workers is not None:
        client, cluster = open_client(workers=workers, threads_per_worker=1)
        client.wait_for_workers(workers)
    t_start = time.perf_counter() - t0
    t1 = time.perf_counter()
    if client is None:
        warm_up(spec.kind)
    else:
        client.run(warm_up, spec.kind)
    t_warm = time.perf_counter() - t1
    cpu0 = time.process_time()
    wcpu0 = sum(client.run(time.process_time).values()) if client is not None else 0.0
    try:
        summary = run_sweep(spec, out, serial=workers is None, client=client)
        cpu_main = time.process_time() - cpu0
        cpu_workers = (sum(client.run(time.process_time).values()) - wcpu0
                       if client is not None else 0.0)
    finally:
        t2 = time.perf_counter()
        if client is not None:
            client.close()
            cluster.close()
        t_stop = time.perf_counter() - t2
    wall = time.perf_counter() - t0
    if summary["n_failed"]:
        raise RuntimeError(f"{spec.name}: {summary['n_failed']} runs failed: {summary['failed']}")
    energy = xr.load_dataset(out / "sweep.nc")["energy_kwh"].values
    n = summary["n_executed"]
    return {"config": "serial (no Dask)" if workers is None else f"{workers} worker(s)",
            "workers": workers or 0, "runs": n, "wall_s": wall, "start_s": t_start,
            "warm_up_s": t_warm, "runs_wall_s": summary["runs_wall_s"], "stop_s": t_stop,
            "runs_per_min": 60.0 * n / summary["runs_wall_s"], "runs_per_min_overall": 60.0 * n / wall,
            "cpu_main_s": cpu_main, "cpu_workers_s": cpu_workers,
            "energy": energy}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="sweep throughput, serial vs 1 and 2 Dask workers")
    parser.add_argument("--closed-loop-runs", type=int, default=8)
    parser.add_argument("--planner-samples", type=int, default=10)
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = parser.parse_args(argv)
    if args.closed_loop_runs < 1 or args.planner_samples < 1:
        parser.error("--closed-loop-runs and --planner-samples must be >= 1")
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        root = Path(tmp)
        for spec in (closed_loop_spec(args.closed_loop_runs), planner_spec(args.planner_samples)):
            results = [measure(spec, w, root) for w in (None, 1, 2)]
            ref = results[0]["energy"]
            one = next(r for r in results if r["workers"] == 1)
            for r in results:
                r["identical_numbers"] = bool(np.array_equal(r.pop("energy"), ref, equal_nan=True))
                r["speedup_vs_1_worker"] = one["wall_s"] / r["wall_s"]
                r["speedup_running_vs_1_worker"] = one["runs_wall_s"] / r["runs_wall_s"]
                rows.append({"run_set": spec.kind, **r})
                print(f"  {spec.kind:<11} {r['config']:<17} {r['wall_s']:7.1f} s", file=sys.stderr)
    result = {"cpu_count": os.cpu_count(), "loadavg_before": load_before,
              "loadavg_after": os.getloadavg(), "rows": rows,
              "command": "python benchmarks/bench_sweep.py "
                         f"--closed-loop-runs {args.closed_loop_runs} "
                         f"--planner-samples {args.planner_samples}"}
    if args.json:
        sys.stdout.write(json_text(result, indent=None))
        return 0
    print(f"{result['command']}  ({result['cpu_count']} cores, load average before "
          f"{load_before[0]:.2f}, after {result['loadavg_after'][0]:.2f})")
    print(f"{'run set':<11} {'configuration':<17} {'runs':>5} {'start s':>7} {'warm-up s':>9} "
          f"{'runs s':>7} {'stop s':>6} {'runs/min':>9} {'speed-up':>8} {'runs/min overall':>16} "
          f"{'CPU client s':>12} {'CPU workers s':>13} {'same numbers':>12}")
    for r in rows:
        print(f"{r['run_set']:<11} {r['config']:<17} {r['runs']:>5} {r['start_s']:>7.1f} "
              f"{r['warm_up_s']:>9.1f} {r['runs_wall_s']:>7.1f} {r['stop_s']:>6.1f} "
              f"{r['runs_per_min']:>9.1f} {r['speedup_running_vs_1_worker']:>8.2f} "
              f"{r['runs_per_min_overall']:>16.1f} {r['cpu_main_s']:>12.1f} "
              f"{r['cpu_workers_s']:>13.1f} {'yes' if r['identical_numbers'] else 'NO':>12}")
    print("runs/min and speed-up (vs 1 worker): the runs alone, after every worker has warmed up; "
          "runs/min overall: including cluster start, warm-up and stop; CPU: process time during "
          "the runs of this process (client, scheduler, file writing; serial: everything) and of "
          "the workers")
    return 0


if __name__ == "__main__":
    sys.exit(main())
