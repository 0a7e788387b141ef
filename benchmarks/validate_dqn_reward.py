"""Choose the DQN's reward on validation days inside the training period, never on held-out days.

    python benchmarks/validate_dqn_reward.py [--modes energy,regret] [--timesteps 60000]
                                             [--out DIR] [--force] [--json]

Each reward mode (:data:`mcttool.planning.problem.REWARD_MODES`) trains the default DQN (every
other setting the shipped default, GP forecasts) on days 0-32 of the shipped Florida Current
sections and is scored on 24 h runs from 00:00 of days 32-38 (the last training days; the
fields are cut at day 40 so nothing of the held-out days 40-56 is read, not even by the GP).
The planners compared are the ones of ``mcttool plan evaluate``. Each mode's model is written to
``DIR/dqn_MODE.zip`` (and its JSON); models already there are replaced only with ``--force``.

The rule, fixed before the first run: the mode with the larger total net energy over the
validation runs is the one to ship; a difference under 0.01 % of it keeps ``energy`` (the
paper's reward). The script prints each mode's row and the rule's choice; ``--json`` prints one
object with both and ``choice``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

TRAIN_DAYS = (0.0, 32.0)
VALIDATION_DAYS = (32.0, 40.0)
TIE_PERCENT = 0.01


def validation_fields():
    """The shipped sections cut at the end of their training days, split 0-32 / 32-40."""
    import numpy as np

    from mcttool.planning.data import SECONDS_PER_DAY, load_default_speed_fields
    from mcttool.planning.problem import SpeedField

    out = {}
    for profile, f in load_default_speed_fields().items():
        keep = f.times_s < VALIDATION_DAYS[1] * SECONDS_PER_DAY
        attrs = dict(f.attrs, train_days=np.array(TRAIN_DAYS), held_out_days=np.array(VALIDATION_DAYS))
        out[profile] = SpeedField(f.times_s[keep], f.depths, f.speed[keep], name=f.name, attrs=attrs,
                                  direction=None if f.direction is None else f.direction[keep])
    return out


def run_mode(mode: str, timesteps: int, out_dir: Path) -> dict:
    from mcttool.planning.data import default_training_episodes
    from mcttool.planning.dqn import DQNSettings, train_dqn
    from mcttool.planning.problem import PlanningSettings
    from mcttool.planning.report import evaluate_default

    settings = PlanningSettings()
    dqn = DQNSettings(reward_mode=mode, total_timesteps=timesteps)
    fields = validation_fields()
    episodes = default_training_episodes(settings, dqn.forecaster, dqn.noise_fraction, dqn.seed,
                                         fields=fields)
    t0 = time.perf_counter()
    planner = train_dqn(settings, dqn, episodes=episodes, progress=False,
                        data_description={"source": "validate_dqn_reward.py",
                                          "train_days": list(TRAIN_DAYS)})
    train_s = time.perf_counter() - t0
    path = planner.save(out_dir / f"dqn_{mode}.zip")
    res = evaluate_default(path, fields=fields, horizons=(24,))
    energy = sum(r["planners"]["dqn"]["energy_kwh"] for r in res["days"])
    return {"reward_mode": mode, "train_s": train_s, "n_runs": len(res["days"]),
            "dqn_total_kwh": energy, "planners": res["planners"],
            "where_oracle_gains_over_fixed_40m": res["horizons"][0]["where_oracle_gains_over_fixed_40m"]}


def choose(rows: list[dict]) -> str:
    """The rule of the module docstring."""
    by = {r["reward_mode"]: r["dqn_total_kwh"] for r in rows}
    best = max(by, key=by.get)
    if "energy" in by and 100.0 * (by[best] - by["energy"]) / by["energy"] < TIE_PERCENT:
        return "energy"
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="energy,regret")
    ap.add_argument("--timesteps", type=int, default=60_000)
    ap.add_argument("--out", type=Path, default=Path("validate_dqn_reward_out"))
    ap.add_argument("--force", action="store_true", help="replace models already in --out")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from mcttool.cli_util import InputError, check_free_dir
    from mcttool.planning.problem import REWARD_MODES

    modes = args.modes.split(",")
    try:
        for m in modes:
            if m not in REWARD_MODES:
                raise InputError(f"--modes: {m!r} is not one of {', '.join(REWARD_MODES)}")
        check_free_dir(args.out, [f"dqn_{m}{ext}" for m in modes for ext in (".zip", ".json")],
                       force=args.force)
    except InputError as exc:
        print(f"validate_dqn_reward.py: error: {exc}", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    rows = [run_mode(m, args.timesteps, args.out) for m in modes]
    print("reward  | DQN kWh (sum) | gain over 50 m % | gain over 40 m % | oracle fraction | "
          "pump kWh | runs where planning pays / DQN share | train s")
    for r in rows:
        p = r["planners"]["dqn"]
        pays = r["where_oracle_gains_over_fixed_40m"]
        print(f"{r['reward_mode']:7s} | {r['dqn_total_kwh']:.1f} | {p['gain_percent']:.3f} | "
              f"{p['gain_over_fixed_40m_percent']:.3f} | {p['oracle_fraction']:.3f} | "
              f"{p['pump_kwh']:.2f} | {pays['n_runs']} / {pays['fraction'].get('dqn', float('nan')):.3f} | "
              f"{r['train_s']:.0f}")
    choice = choose(rows)
    print(f"choice by the rule: {choice}")
    if args.json:
        from mcttool.cli_util import json_text
        sys.stdout.write(json_text({"rows": rows, "choice": choice, "train_days": TRAIN_DAYS,
                                    "validation_days": VALIDATION_DAYS,
                                    "tie_percent": TIE_PERCENT}, indent=None, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
