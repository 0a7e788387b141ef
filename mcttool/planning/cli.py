"""``mcttool plan train|evaluate``: train the DQN depth planner and compare planners on held-out days."""

from __future__ import annotations

import sys
from pathlib import Path

from mcttool.cli_util import (InputError, add_force_flag, add_json_flag, check_free_dir,
                              check_out_file, check_seed, emit_json)


def register(subparsers) -> None:
    """Add ``plan train`` and ``plan evaluate`` to the top-level parser."""
    from mcttool.planning.dqn import DEFAULT_MODEL, DQNSettings
    from mcttool.planning.problem import REWARD_MODES

    d = DQNSettings()
    plan = subparsers.add_parser("plan", help="depth planner: train the DQN, evaluate planners")
    sub = plan.add_subparsers(dest="plan_command", metavar="ACTION")

    train = sub.add_parser("train", help="train the DQN planner on the training days of the default fields")
    train.add_argument("--out", type=Path, required=True,
                       help="model zip to write (metadata JSON beside it)")
    train.add_argument("--force", action="store_true",
                       help="replace an existing --out model and its metadata JSON (the "
                            f"shipped model {DEFAULT_MODEL} included)")
    train.add_argument("--timesteps", type=int, default=d.total_timesteps, help="training steps (1 h each)")
    train.add_argument("--seed", type=int, default=d.seed, help="seed of data sampling, network and exploration")
    train.add_argument("--reward-mode", choices=REWARD_MODES, default=d.reward_mode,
                       help="energy: net kWh of the step; regret: that less the best kWh of "
                            "holding any depth over the step; paper: eq. (11), 1 if the move "
                            "raises P")
    train.add_argument("--forecaster", choices=("noisy_truth", "persistence", "gp"), default=d.forecaster,
                       help="forecast the planner observes in training")
    train.add_argument("--noise", type=float, default=None,
                       help="relative error of the noisy-truth forecaster at 1 h lead (default "
                            f"{d.noise_fraction}; only with --forecaster noisy_truth)")
    train.add_argument("--observation", choices=("paper", "local", "profile"), default=d.observation,
                       help="what the DQN observes: the paper's [depth, current now], the forecast on the "
                            "depths reachable within the horizon, or the forecast profile and its std on "
                            "every planning depth")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json_flag(train)
    train.set_defaults(func=_train)

    ev = sub.add_parser("evaluate", help="compare DQN, fixed depths, greedy, oracle, RH-DP and sampled DP "
                                         "on held-out runs of 24 h and 200 h")
    ev.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="DQN model zip")
    ev.add_argument("--forecaster", choices=("noisy_truth", "persistence", "gp"), default=None,
                    help="forecast the planners see (default: the one the model was trained with)")
    ev.add_argument("--noise", type=float, default=None,
                    help="noisy-truth error at 1 h lead (default: the model's)")
    ev.add_argument("--days", type=str, default=None,
                    help="comma-separated held-out day indices of the 24 h runs (default: every "
                         "held-out day of each field)")
    ev.add_argument("--power-model", choices=("paper", "pump"), default=None,
                    help="price every planner with the paper's eqs. (12)-(15) or the pump physics "
                         "(default: the model's)")
    ev.add_argument("--horizons", type=str, default="24,200",
                    help="comma-separated run lengths, h (must include 24; default 24,200)")
    ev.add_argument("--out", type=Path, default=None,
                    help="folder for evaluation.json, paths.nc and the depth-path figures")
    add_force_flag(ev, "an earlier evaluation's files in --out")
    add_json_flag(ev)
    ev.set_defaults(func=_evaluate)

    plan.set_defaults(func=lambda args: (plan.print_help(file=sys.stderr), 2)[1])


def _train(args) -> int:
    from mcttool.planning.dqn import DQNSettings, train_dqn
    from mcttool.planning.problem import PlanningSettings

    if args.timesteps < 1:
        raise ValueError(f"--timesteps {args.timesteps} must be >= 1")
    if args.noise is not None and args.forecaster != "noisy_truth":
        raise ValueError(f"--noise {args.noise:g} applies to --forecaster noisy_truth; this "
                         f"training's forecaster is {args.forecaster!r}")
    noise = DQNSettings().noise_fraction if args.noise is None else args.noise
    if not 0.0 <= noise < 1.0:
        raise ValueError(f"--noise {noise} must be in [0, 1)")
    check_seed("--seed", args.seed)
    _check_train_out(args.out, args.force)
    dqn = DQNSettings(total_timesteps=args.timesteps, seed=args.seed, reward_mode=args.reward_mode,
                      forecaster=args.forecaster, noise_fraction=noise, observation=args.observation)
    print(f"training DQN planner: {dqn.total_timesteps} steps, seed {dqn.seed}, reward {dqn.reward_mode}, "
          f"forecaster {dqn.forecaster}", file=sys.stderr)
    planner = train_dqn(PlanningSettings(), dqn, progress=not args.no_progress)
    # The command that reproduces this model, with every training option spelled out.
    planner.metadata["command"] = (
        f"mcttool plan train --timesteps {dqn.total_timesteps} --seed {dqn.seed} "
        f"--reward-mode {dqn.reward_mode} --forecaster {dqn.forecaster} "
        + (f"--noise {dqn.noise_fraction} " if dqn.forecaster == "noisy_truth" else "")
        + f"--observation {dqn.observation}"
    )
    path = planner.save(args.out)
    meta = planner.metadata
    print(f"wrote {path} ({meta['training_time_s']:.1f} s, {meta['episodes_trained']} episodes)", file=sys.stderr)
    if args.json:
        emit_json({"model": str(path), "metadata": str(path.with_suffix(".json")),
                   "training_time_s": meta["training_time_s"], "episodes": meta["episodes_trained"],
                   "final_epsilon": meta["final_epsilon"], "seed": dqn.seed})
    return 0


def _check_train_out(out: Path, force: bool) -> None:
    """Refuse a ``--out`` that is the shipped model or an existing model (unless ``force``), or
    not a writable file."""
    from mcttool.planning.dqn import DEFAULT_MODEL

    check_out_file(out)
    if out.suffix != ".zip":
        raise InputError(f"--out {out} must name a .zip file (the model; its metadata JSON goes "
                         "beside it)")
    shipped = Path(DEFAULT_MODEL).resolve()
    if out.resolve() in (shipped, shipped.with_suffix(".json")) and not force:
        raise InputError(f"--out {out} is the shipped model; write elsewhere or pass --force "
                         "to replace it")
    if out.exists() and not force:
        raise InputError(f"--out {out} exists; pass --force to replace it")
    meta = out.with_suffix(".json")
    if meta.exists() and not force:
        raise InputError(f"{meta} exists (where the metadata of --out {out} goes); pass --force "
                         "to replace it")


def _parse_days(text: str | None):
    """Day indices of ``--days`` (checked against each field's held-out days by the evaluation)."""
    if text is None:
        return None
    try:
        days = [int(x) for x in text.split(",") if x.strip()]
    except ValueError as exc:
        raise ValueError(f"--days {text!r} must be comma-separated integers") from exc
    if not days:
        raise ValueError("--days lists no day")
    twice = sorted({d for d in days if days.count(d) > 1})
    if twice:       # a day listed twice would count twice in every mean
        raise ValueError(f"--days {text!r} lists day(s) {twice} more than once")
    return days


def _parse_horizons(text: str) -> list[int]:
    try:
        hours = [int(x) for x in text.split(",") if x.strip()]
    except ValueError as exc:
        raise ValueError(f"--horizons {text!r} must be comma-separated whole hours") from exc
    if 24 not in hours or min(hours) < 1:
        raise ValueError(f"--horizons {text!r} must include 24 and only lengths >= 1 h")
    return list(dict.fromkeys(hours))


def _print_table(horizon: dict) -> None:
    print(f"{horizon['horizon_h']} h runs:", file=sys.stderr)
    print(f"{'planner':<10} {'energy_kWh':>11} {'gain_%':>8} {'gain40_%':>9} {'oracle_frac':>12} "
          f"{'frac_40':>8} {'pump_kWh':>9}", file=sys.stderr)
    for name, row in horizon["planners"].items():
        print(f"{name:<10} {row['energy_kwh']:>11.1f} {row['gain_percent']:>8.2f} "
              f"{row['gain_over_fixed_40m_percent']:>9.2f} {row['oracle_fraction']:>12.3f} "
              f"{row['oracle_fraction_over_fixed_40m']:>8.3f} {row['pump_kwh']:>9.2f}", file=sys.stderr)


def _evaluate(args) -> int:
    from mcttool.planning.report import evaluate_default

    days = _parse_days(args.days)
    horizons = _parse_horizons(args.horizons)
    if args.noise is not None and not 0.0 <= args.noise < 1.0:
        raise ValueError(f"--noise {args.noise} must be in [0, 1)")
    if Path(args.model).is_dir():
        raise InputError(f"--model {args.model} is a folder; give a DQN model zip")
    if not Path(args.model).is_file():
        raise InputError(f"--model {args.model} does not exist (a DQN model zip)")
    if args.out is not None:
        # evaluation.json, and paths*.nc and their figures (named by horizon and profile)
        taken = [p.name for p in args.out.glob("paths*")] if args.out.is_dir() else []
        check_free_dir(args.out, ["evaluation.json", *taken], force=args.force)
    result = evaluate_default(args.model, days=days, forecaster=args.forecaster, noise_fraction=args.noise,
                              out_dir=args.out, power_model=args.power_model, horizons=horizons,
                              progress=lambda msg: print(msg, file=sys.stderr))
    for horizon in result["horizons"]:
        _print_table(horizon)
    if args.json:
        emit_json(result)
    else:
        for horizon in result["horizons"]:
            for name, row in horizon["planners"].items():
                print(f"{horizon['horizon_h']} h {name}: {row['energy_kwh']:.1f} kWh, "
                      f"gain {row['gain_percent']:.2f} % over fixed 50 m, "
                      f"{row['gain_over_fixed_40m_percent']:.2f} % over fixed 40 m, "
                      f"oracle fraction {row['oracle_fraction']:.3f}, pump {row['pump_kwh']:.2f} kWh")
    return 0
