"""Benchmark of the depth planner: training time of the default DQN and the evaluation table.

Usage::

    python benchmarks/bench_planner.py            # train the default DQN (default settings and
                                                  # seed) in-process, time it, check it equals the
                                                  # shipped model, then evaluate the shipped model
    python benchmarks/bench_planner.py --json     # the same, one JSON object on stdout
    python benchmarks/bench_planner.py --skip-train

Training runs with 1 torch thread (faster for this small network on 2 cores); its time
includes fitting the two GPs and every forecast the episodes need.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time


def bench_training(timesteps: int | None) -> dict:
    import numpy as np

    from mcttool.planning.dqn import DEFAULT_MODEL, DQNPlanner, DQNSettings, train_dqn
    from mcttool.planning.problem import PlanningSettings

    dqn = DQNSettings() if timesteps is None else DQNSettings(total_timesteps=timesteps)
    start = time.perf_counter()
    planner = train_dqn(PlanningSettings(), dqn, progress=False)
    wall = time.perf_counter() - start
    same = None
    if timesteps is None and DEFAULT_MODEL.exists():
        shipped = DQNPlanner.load(DEFAULT_MODEL)
        same = all(np.array_equal(a.detach().numpy(), b.detach().numpy())
                   for a, b in zip(planner.model.q_net.parameters(), shipped.model.q_net.parameters()))
    return {"timesteps": dqn.total_timesteps, "wall_s": wall,
            "learn_s": planner.metadata["training_time_s"],
            "steps_per_s": dqn.total_timesteps / planner.metadata["training_time_s"],
            "episodes": planner.metadata["episodes_trained"], "torch_threads": dqn.torch_threads,
            "forecaster": dqn.forecaster, "equals_shipped_model": same}


def bench_evaluation() -> dict:
    from mcttool.planning.report import evaluate_default

    start = time.perf_counter()
    res = evaluate_default()
    res["wall_s"] = time.perf_counter() - start
    return res


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.add_argument("--skip-train", action="store_true", help="only evaluate the shipped model")
    parser.add_argument("--timesteps", type=int, default=None, help="train a shorter DQN (not the default)")
    args = parser.parse_args(argv)

    out = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                       "load_avg_1min_at_start": os.getloadavg()[0]}}
    if not args.skip_train:
        print("training the default DQN ...", file=sys.stderr)
        out["training"] = bench_training(args.timesteps)
    print("evaluating the shipped DQN on the held-out days ...", file=sys.stderr)
    ev = bench_evaluation()
    out["evaluation"] = {k: ev[k] for k in ("planners", "by_profile", "forecaster", "wall_s")}
    out["evaluation"]["n_days"] = len(ev["days"])
    out["evaluation"]["horizons"] = [{"horizon_h": h["horizon_h"], "n_runs": len(h["runs"]),
                                      "planners": h["planners"], "by_profile": h["by_profile"]}
                                     for h in ev["horizons"]]

    if args.json:
        from mcttool.cli_util import json_text
        sys.stdout.write(json_text(out, indent=None))
        return 0
    if "training" in out:
        t = out["training"]
        print(f"training: {t['timesteps']} steps, {t['episodes']} episodes, wall {t['wall_s']:.1f} s "
              f"(learn {t['learn_s']:.1f} s, {t['steps_per_s']:.0f} steps/s), forecaster {t['forecaster']}, "
              f"equals shipped model: {t['equals_shipped_model']}")
    e = out["evaluation"]
    print(f"evaluation: forecaster {e['forecaster']}, wall {e['wall_s']:.1f} s")
    print(f"{'planner':<10} {'hours':>5} {'scope':<8} {'energy_kWh':>11} {'gain_%':>8} {'gain40_%':>9} "
          f"{'oracle_frac':>12} {'pump_kWh':>9}")
    for h in e["horizons"]:
        for scope, table in [("all", h["planners"])] + list(h["by_profile"].items()):
            for name, row in table.items():
                print(f"{name:<10} {h['horizon_h']:>5} {scope:<8} {row['energy_kwh']:>11.1f} "
                      f"{row['gain_percent']:>8.2f} {row['gain_over_fixed_40m_percent']:>9.2f} "
                      f"{row['oracle_fraction']:>12.3f} {row['pump_kwh']:>9.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
