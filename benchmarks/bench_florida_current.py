"""Benchmark: time to synthesise current fields, section and separable, at 10-minute steps.

Each row generates one field in memory (no file written; the first call pays the imports
outside the timing) and reports the best of ``--repeat`` wall times.

    python benchmarks/bench_florida_current.py [--days 60] [--repeat 3] [--json]
"""

from __future__ import annotations

import argparse
import sys
import time


def _best_time(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--days", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print one JSON object instead")
    args = ap.parse_args(argv)
    from mcttool.ocean.florida_current import florida_current_section
    from mcttool.ocean.synthetic import synthetic_gulf_stream
    florida_current_section(days=1.0, dz=50.0)
    synthetic_gulf_stream(days=1.0, dz=50.0)
    rows = [
        ("section", "0-325 m", lambda: florida_current_section(args.days, 600.0, 5.0, seed=1)),
        ("separable", "0-400 m", lambda: synthetic_gulf_stream(args.days, 600.0, 5.0, seed=1)),
    ]
    result = {"days": args.days, "dt_s": 600.0, "dz_m": 5.0, "rows": []}
    for kind, depths, fn in rows:
        result["rows"].append({"kind": kind, "depths": depths,
                               "wall_s": _best_time(fn, args.repeat)})
    if args.json:
        from mcttool.cli_util import json_text
        sys.stdout.write(json_text(result, indent=None))
        return 0
    print(f"{args.days:g} days at 10-minute steps, 5 m bins (best of {args.repeat})")
    print(f"{'kind':12s}{'depths':>10s}{'wall [s]':>10s}")
    for r in result["rows"]:
        print(f"{r['kind']:12s}{r['depths']:>10s}{r['wall_s']:10.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
