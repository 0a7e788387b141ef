"""Fit the spatio-temporal GP to a current field and forecast the next 24 h.

1. a seeded synthetic Gulf Stream (10 days, 10-minute steps, 10 m bins to 200 m; small so that
   this runs in seconds), or the embedded 30-day default field with ``--default``;
2. fit the GP's hyperparameters on the first 8 days (``max_iter`` L-BFGS-B iterations);
3. forecast 24 h from the end of day 8, conditioning on the data measured up to then;
4. compare with what happened: RMSE of the forecast and of persistence (the current now, held)
   at three depths, and the coverage of the 95 % interval.

Usage::

    python examples/ex_gp_forecast.py [--default] [--max-iter 40] [--seed 3]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from mcttool.ocean import load_default_field, synthetic_gulf_stream
from mcttool.ocean.gp import SpatioTemporalGP

DAY_S = 86400.0
FIT_DAYS = 8.0
HORIZON_S = DAY_S
DEPTHS_M = (50.0, 100.0, 150.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--default", action="store_true",
                        help="use the embedded 30-day low-shear field (slower)")
    parser.add_argument("--max-iter", type=int, default=40, help="L-BFGS-B iterations")
    parser.add_argument("--seed", type=int, default=3, help="seed of the synthetic field")
    args = parser.parse_args(argv)

    if args.default:
        field = load_default_field("low").sel_depth(0.0, 200.0)
    else:
        field = synthetic_gulf_stream(days=10.0, dt=600.0, dz=10.0, zmax=200.0, seed=args.seed)
    train = field.sel_time(0.0, FIT_DAYS * DAY_S)
    print(f"field: {len(field.times)} times x {len(field.depths)} bins; "
          f"fit on {len(train.times)} times")

    t0 = time.perf_counter()
    gp = SpatioTemporalGP(max_iter=args.max_iter).fit(train)
    info = gp.fit_info
    print(f"fit: {time.perf_counter() - t0:.1f} s, {info.get('iterations')} iterations, "
          f"optimiser status: {info.get('status')}, "
          f"negative log likelihood per cell {info.get('nll_per_obs', float('nan')):.4f}")
    # An iteration limit is reported as such: the short fit here trades the optimum for speed.

    t_origin = FIT_DAYS * DAY_S
    fc = gp.forecast(t_origin, HORIZON_S, np.array(DEPTHS_M), observed=field)
    truth = np.stack([field.speed_at(fc.times_s, z) for z in DEPTHS_M], axis=1)
    now = np.stack([field.speed_at(np.array([t_origin]), z) for z in DEPTHS_M], axis=1)
    lead = fc.times_s > t_origin
    err_gp = fc.mean[lead] - truth[lead]
    err_persist = now - truth[lead]
    inside = np.abs(err_gp) <= 1.96 * fc.std[lead]

    print(f"\n24 h forecast from day {FIT_DAYS:g} ({lead.sum()} lead times):")
    print(f"{'depth [m]':>9} {'RMSE GP':>9} {'RMSE persistence':>17} {'95% coverage':>13}")
    for j, z in enumerate(DEPTHS_M):
        print(f"{z:9.0f} {np.sqrt(np.mean(err_gp[:, j] ** 2)):9.3f} "
              f"{np.sqrt(np.mean(err_persist[:, j] ** 2)):17.3f} {inside[:, j].mean():13.2f}")
    print("(m/s; one 24 h window, so the numbers scatter; benchmarks/bench_gp.py averages 28)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
