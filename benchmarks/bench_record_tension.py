"""Per-sample CPU time of recording the cable tension in the closed loop, apart from integrating.

    python benchmarks/bench_record_tension.py [--samples 1000] [--reps 15] [--json]

Runs the study hour of ``bench_loop_cpu.py`` (winter, ``fixed_50m``, persistence forecaster,
0.1 s sub-steps) once, keeping the arguments of ``samples`` of its plant steps, then replays
per sample what the loop asks of the plant besides the integration: the recorded tension
(``Plant.cable_tension(x, e, t)``, or ``Plant.outputs(x, u, e, t)["cable_tension"]`` in a
checkout without it) and the checks and packing the step does before it integrates
(``validate_state``, ``validate_input``, ``_packed``). Prints the minimum and median over
``reps`` replays, in microseconds per sample and seconds per study hour (1800 samples). To
compare with older code: ``git worktree add /tmp/old COMMIT`` and ``PYTHONPATH=/tmp/old python
benchmarks/bench_record_tension.py``, interleaved with the same under ``PYTHONPATH=.``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402  (after the thread setting, before numpy's BLAS starts)

SAMPLES_PER_HOUR = 1800


def recorded_steps(n: int) -> list:
    """``(plant, x, u, e, t)`` of ``n`` plant steps of one study hour (after its first 100)."""
    from mcttool.plant.simulator import Plant
    from mcttool.sim.run import run_one
    from mcttool.sim.study import StudyConfig

    kept = []
    step = Plant.step

    def spy(self, x, u, e, dt, settings=None, t=0.0):
        kept.append((self, np.array(x), np.array(u), e, t))
        return step(self, x, u, e, dt, settings, t)

    config = StudyConfig(hours=1.0, profiles=("winter",), planners=("fixed_50m",),
                         forecaster="persistence", plant_substep_s=0.1)
    Plant.step = spy
    try:
        run_one(config, "winter", "fixed_50m")
    finally:
        Plant.step = step
    if len(kept) < 100 + n:
        raise SystemExit(f"--samples {n} must be at most {len(kept) - 100} (the hour's steps after "
                         "its first 100)")
    return kept[100:100 + n]


def per_sample_us(steps: list, reps: int) -> list[float]:
    """The replay's CPU time per sample, once per rep, microseconds."""
    plant = steps[0][0]
    if hasattr(plant, "cable_tension"):
        def tension(p, x, u, e, t):
            return p.cable_tension(x, e, t)
    else:
        def tension(p, x, u, e, t):
            return p.outputs(x, u, e, t)["cable_tension"]
    out = []
    for _ in range(reps):
        t0 = time.process_time()
        for p, x, u, e, t in steps:
            tension(p, x, u, e, t)
            p.validate_state(x)
            p.validate_input(u)
            p._packed(e)
        out.append((time.process_time() - t0) / len(steps) * 1e6)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--reps", type=int, default=15)
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = ap.parse_args(argv)
    for name in ("samples", "reps"):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name} {getattr(args, name)} must be at least 1")
    us = per_sample_us(recorded_steps(args.samples), args.reps)
    row = {"min_us": min(us), "median_us": float(np.median(us)),
           "min_s_per_hour": min(us) * SAMPLES_PER_HOUR * 1e-6,
           "median_s_per_hour": float(np.median(us)) * SAMPLES_PER_HOUR * 1e-6,
           "load_avg_1min": os.getloadavg()[0]}
    if args.json:
        from mcttool.cli_util import json_text
        sys.stdout.write(json_text(row, indent=None))
        return 0
    print(f"recorded tension + the step's checks and packing: min {row['min_us']:.1f} us, "
          f"median {row['median_us']:.1f} us per sample ({row['min_s_per_hour']:.3f} / "
          f"{row['median_s_per_hour']:.3f} s per study hour), load {row['load_avg_1min']:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
