"""Train a small DQN depth planner and compare it with the baselines, in seconds.

A docs-sized version of ``mcttool plan train`` + ``mcttool plan evaluate``:

1. train a DQN (seeded) for a few thousand planning steps on the training days of the two
   embedded Florida Current fields, with the noisy-truth forecaster (no GP fit, so it is fast);
2. evaluate it, the shipped default DQN, fixed 50 m and 40 m, greedy, receding-horizon DP,
   sampled DP and the DP oracle on two held-out days of each field, 24 h each, priced by the
   paper's net-power model.

The shipped model was trained for 60 000 steps with GP forecasts; this short run shows the
workflow, not the trained result (see the planner section of the performance page for that).

Usage::

    python examples/ex_train_planners.py [--steps 4000] [--days 40,41] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from mcttool.planning.dqn import DEFAULT_MODEL, DQNSettings, train_dqn
from mcttool.planning.report import evaluate_default

FORECASTER = "noisy_truth"


def evaluate(model_path: Path, days: list[int]) -> dict:
    """The comparison table of ``mcttool plan evaluate`` with the noisy-truth forecaster."""
    return evaluate_default(model_path=model_path, days=days, forecaster=FORECASTER, horizons=(24,))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000, help="training steps (1 h each)")
    parser.add_argument("--days", default="40,41", help="held-out day indices, comma-separated")
    parser.add_argument("--seed", type=int, default=0, help="training seed")
    args = parser.parse_args(argv)
    days = [int(d) for d in args.days.split(",")]

    t0 = time.perf_counter()
    settings = DQNSettings(total_timesteps=args.steps, forecaster=FORECASTER, seed=args.seed,
                           learning_starts=min(1000, args.steps // 4))
    planner = train_dqn(dqn=settings, progress=False)
    print(f"trained {args.steps} steps in {time.perf_counter() - t0:.1f} s (seed {args.seed})")

    with tempfile.TemporaryDirectory() as tmp:
        path = planner.save(Path(tmp) / "dqn_small.zip")
        ours = evaluate(path, days)
    shipped = evaluate(DEFAULT_MODEL, days)

    print(f"\n24 h runs on held-out days {days} of both fields, forecaster {FORECASTER}:")
    print(f"{'planner':>18} {'net kWh/day':>12} {'gain vs 50 m %':>15} {'oracle fraction':>16}")
    rows = {"dqn (this run)": ours["planners"]["dqn"], "dqn (shipped)": shipped["planners"]["dqn"]}
    rows.update({k: v for k, v in shipped["planners"].items() if k != "dqn"})
    for name, r in rows.items():
        print(f"{name:>18} {r['energy_kwh']:12.1f} {r['gain_percent']:15.2f} "
              f"{r['oracle_fraction']:16.3f}")
    print("(every forecast-based planner, rh_dp_gp included, sees the noisy-truth forecast here;"
          " the shipped DQN was trained on GP forecasts)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
