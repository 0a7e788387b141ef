"""Whether two checkouts give the same closed-loop run, variable by variable, bit for bit.

    PYTHONPATH=/tmp/old python benchmarks/compare_runs.py --save old.nc [--planner fixed_40m]
    PYTHONPATH=.        python benchmarks/compare_runs.py --against old.nc [--planner fixed_40m]

One :func:`mcttool.sim.run.run_one` run of the study's ocean (``--profile``, ``--planner``,
``--hours``, ``--forecaster``) is written with ``--save`` or compared with ``--against``: the
recorded variables whose values differ (NaN equal to NaN), the wall-clock ones left out. For a
change meant to leave the results as they are (a speed-up); exit 1 if any variable differs.
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")


def main(argv=None) -> int:
    import numpy as np
    import xarray as xr

    from mcttool.sim.run import run_one
    from mcttool.sim.study import StudyConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="winter")
    ap.add_argument("--planner", default="fixed_40m")
    ap.add_argument("--forecaster", default="persistence")
    ap.add_argument("--hours", type=int, default=2)
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", metavar="FILE.nc")
    group.add_argument("--against", metavar="FILE.nc")
    args = ap.parse_args(argv)
    if args.save and os.path.exists(args.save):
        raise SystemExit(f"--save {args.save} exists; give a new file")
    config = StudyConfig(hours=args.hours, profiles=(args.profile,), planners=(args.planner,),
                         forecaster=args.forecaster)
    ds = run_one(config, args.profile, args.planner)
    if args.save:
        ds.to_netcdf(args.save)
        print(f"wrote {args.save}")
        return 0
    ref = xr.open_dataset(args.against)
    differ = [k for k in ds.data_vars if not ds[k].attrs.get("wall_clock")
              and (k not in ref or ds[k].shape != ref[k].shape
                   or not np.array_equal(ds[k].values, ref[k].values, equal_nan=True))]
    n = sum(not ds[k].attrs.get("wall_clock") for k in ds.data_vars)
    print(f"{len(differ)} of {n} recorded variables differ" + (f": {differ}" if differ else ""))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
