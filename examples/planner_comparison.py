"""Compare the depth planners on the held-out days of the shipped Florida Current fields.

Runs the shipped DQN (``mcttool/data/planner/dqn_default.zip``), fixed 50 m and 40 m, greedy,
the DP oracle (true future current: the upper bound), receding-horizon DP on the GP forecast
mean and DP on draws of the forecast, on 24 h runs from 00:00 of each held-out day and on 200 h
runs, and writes into ``--out`` (default ``results/planner_comparison``):

* ``evaluation.json`` - the tables (mean net energy per run, gains over fixed 50 m and 40 m,
  fraction of the oracle's gain, pumping energy) per horizon, overall, per profile and per run;
* ``paths.nc``, ``paths_200h.nc`` - the true current map and every planner's depth path per run;
* ``paths_summer.png``, ``paths_winter.png``, ``paths_200h_*.png`` - depth paths over the
  time-depth current map (drawn from the NetCDF files; redraw with
  :func:`mcttool.planning.report.plot_paths`).

Usage::

    python examples/planner_comparison.py [--out DIR] [--days 40,41] [--forecaster gp]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mcttool.planning.report import evaluate_default


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="compare depth planners on held-out days")
    parser.add_argument("--out", type=Path, default=Path("results/planner_comparison"))
    parser.add_argument("--days", type=str, default=None, help="comma-separated held-out days of the 24 h runs (40..54)")
    parser.add_argument("--forecaster", choices=("gp", "noisy_truth", "persistence"), default=None)
    args = parser.parse_args(argv)
    days = [int(d) for d in args.days.split(",")] if args.days else None
    res = evaluate_default(days=days, forecaster=args.forecaster, out_dir=args.out,
                           progress=lambda m: print(m, file=sys.stderr))
    print(f"forecaster: {res['forecaster']}")
    print(f"{'planner':<10} {'hours':>5} {'scope':<7} {'energy_kWh':>11} {'gain_%':>8} {'gain40_%':>9} "
          f"{'oracle_frac':>12} {'pump_kWh':>9}")
    for horizon in res["horizons"]:
        for scope, table in [("all", horizon["planners"])] + list(horizon["by_profile"].items()):
            for name, row in table.items():
                print(f"{name:<10} {horizon['horizon_h']:>5} {scope:<7} {row['energy_kwh']:>11.1f} "
                      f"{row['gain_percent']:>8.2f} {row['gain_over_fixed_40m_percent']:>9.2f} "
                      f"{row['oracle_fraction']:>12.3f} {row['pump_kwh']:>9.2f}")
    print(f"figures and data in {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
