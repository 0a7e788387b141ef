"""Compare the depth planners on the held-out days of the shipped low- and high-shear fields.

Runs the shipped DQN (``mcttool/data/planner/dqn_default.zip``), fixed 50 m, greedy, the DP
oracle (true future current: the upper bound) and receding-horizon DP on the GP forecast mean, on
24 h runs from 00:00 of each held-out day, and writes into ``--out`` (default
``results/planner_comparison``):

* ``evaluation.json`` - the table (mean 24 h net energy, gain over fixed 50 m, fraction of the
  oracle's gain, pumping energy) overall, per shear and per day;
* ``paths.nc`` - the true current map and every planner's depth path per run;
* ``paths_low_shear.png``, ``paths_high_shear.png`` - depth paths over the time-depth current map
  (drawn from ``paths.nc``; redraw with :func:`mcttool.planning.report.plot_paths`).

Usage::

    python examples/planner_comparison.py [--out DIR] [--days 21,22] [--forecaster gp]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mcttool.planning.report import evaluate_default


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="compare depth planners on held-out days")
    parser.add_argument("--out", type=Path, default=Path("results/planner_comparison"))
    parser.add_argument("--days", type=str, default=None, help="comma-separated held-out days (21..28)")
    parser.add_argument("--forecaster", choices=("gp", "noisy_truth", "persistence"), default=None)
    args = parser.parse_args(argv)
    days = [int(d) for d in args.days.split(",")] if args.days else None
    res = evaluate_default(days=days, forecaster=args.forecaster, out_dir=args.out,
                           progress=lambda m: print(m, file=sys.stderr))
    print(f"forecaster: {res['forecaster']}; {len(res['days'])} runs of 24 h")
    print(f"{'planner':<10} {'scope':<6} {'energy_kWh':>11} {'gain_%':>8} {'oracle_frac':>12} {'pump_kWh':>9}")
    for scope, table in [("all", res["planners"])] + list(res["by_shear"].items()):
        for name, row in table.items():
            print(f"{name:<10} {scope:<6} {row['energy_kwh']:>11.1f} {row['gain_percent']:>8.2f} "
                  f"{row['oracle_fraction']:>12.3f} {row['pump_kwh']:>9.2f}")
    print(f"figures and data in {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
