"""``mcttool track``: one tracking scenario in closed loop on the nonlinear plant."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from mcttool.cli_util import (InputError, add_json_flag, add_params_flag, check_free_dir,
                              check_new_file, check_range, check_seed, emit_json, json_text)

#: What ``track --out DIR`` writes (results, summary, :func:`tracking_figures`' figures).
OUT_FILES = ("results.nc", "summary.json", "depth.png", "euler.png", "inputs.png", "qp_time.png")
#: (option, attribute) of the sea-state scenario alone: refused when set on another scenario,
#: which would ignore them.
_SEA_STATE_OPTIONS = (("--sea", "sea"), ("--hs", "hs"), ("--wave-dir", "wave_dir"),
                      ("--no-supervisor", "no_supervisor"), ("--turbulence", "turbulence"),
                      ("--depth", "depth"), ("--current", "current"))
#: The depth the sea-state scenario holds without --depth, m (the design depth).
SEA_STATE_DEPTH_M = 50.0
#: The controller of ``track`` without --controller (the paper's Kalman + MPC).
DEFAULT_CONTROLLER = "tracking"


def register(subparsers) -> None:
    """Add the ``track`` sub-command."""
    p = subparsers.add_parser(
        "track", help="run a depth-tracking scenario (Kalman estimator + MPC, nonlinear plant)",
        description="Close the tracking MPC and the Kalman estimator on the nonlinear plant with "
                    "the lumped-mass cable and report limit violations, Euler angles, steady "
                    "depth error, settling time and QP failures.")
    p.add_argument("--scenario", default=None,
                   help="step-down (50->40 m) | step-up (50->70 m) | ramp (50->70 m at 1 m/min)"
                        " | current-change (1.6->1.9 m/s at 50 m) | sea-state (hold --depth "
                        "under --sea or --hs, supervisor on)")
    p.add_argument("--sea", default=None,
                   help="sea-state: a named sea state (calm | normal | low_current | irma)")
    p.add_argument("--hs", type=float, default=None,
                   help="sea-state: significant wave height, m (instead of --sea)")
    p.add_argument("--wave-dir", type=float, default=None,
                   help="sea-state: direction the waves come from, deg from the mooring axis "
                        "(default: the record's for that H_s)")
    p.add_argument("--depth", type=float, default=None,
                   help=f"sea-state: depth held, m (default {SEA_STATE_DEPTH_M:g})")
    p.add_argument("--current", type=float, default=None,
                   help="sea-state: uniform current speed, m/s, in (0, 4] (default the design "
                        "1.6 m/s; the controller is trimmed there)")
    p.add_argument("--response-table", action="store_true",
                   help="run the sea-state scenario over the H_s x depth x current grid of "
                        "mcttool.sim.response and write the response table (JSON) to --out "
                        "(the shipped one is mcttool/data/response_table.json)")
    p.add_argument("--jobs", type=int, default=1,
                   help="--response-table: runs at once (> 1: a local Dask cluster), >= 1")
    p.add_argument("--turbulence", type=float, default=None, metavar="TI",
                   help="sea-state and --response-table: add turbulence of total intensity "
                        "TI in [0, 1] at the turbine, what 10-minute ensembles average out and "
                        "the band they hold (the study's default level is 0.135)")
    p.add_argument("--no-supervisor", action="store_true",
                   help="sea-state: the controller alone, without the supervisory layer")
    p.add_argument("--controller", default=DEFAULT_CONTROLLER, metavar="NAME",
                   help="step-down, step-up, ramp and current-change: a registered controller "
                        f"(mcttool.registry.CONTROLLERS; default {DEFAULT_CONTROLLER!r}, the "
                        "Kalman estimator + MPC) or a user's factory 'package.module:attr' "
                        "called as factory(params, mpc=None) (its module on PYTHONPATH)")
    p.add_argument("--duration", type=float, default=None, help="length of the run, s")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the sensor noise and, in sea-state, of the wave phases and the "
                        "turbulence (each its own stream of it), >= 0")
    p.add_argument("--perturb", type=float, default=None, metavar="FACTOR",
                   help="scale the plant's drag, thrust and (virtual) mass by FACTOR "
                        "(e.g. 1.2 or 0.8); the controller keeps the nominal model")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write results.nc, summary.json and the figures into DIR (with "
                        "--response-table: the JSON file)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --out file (--response-table) or the files of an "
                        "earlier run in --out")
    add_json_flag(p)
    add_params_flag(p)
    p.set_defaults(func=_run)


def _run(args) -> int:
    from mcttool.sim.scenarios import (DESIGN_CURRENT, SCENARIO_NAMES, perturbed_params,
                                       run_scenario)

    check_seed("--seed", args.seed)
    if args.jobs != 1 and not args.response_table:
        raise InputError(f"--jobs {args.jobs} applies to --response-table (a scenario is one run)")
    _check_controller(args)
    if args.response_table:
        return _response_table(args)
    if args.scenario is None:
        raise ValueError("--scenario is required (or --response-table)")
    if args.scenario not in SCENARIO_NAMES:
        raise ValueError(f"scenario {args.scenario!r} is not one of {', '.join(SCENARIO_NAMES)}")
    if args.duration is not None:
        check_range("--duration", args.duration, 200.0, 86400.0, "s")
    if args.out:
        check_free_dir(args.out, OUT_FILES, force=args.force)
    _check_turbulence(args.turbulence)
    _check_sea_state_options(args)
    from mcttool.params import load_params

    params = load_params(args.params, physics=args.physics)
    plant_params = (perturbed_params(params, factor=args.perturb)
                    if args.perturb is not None else None)

    def progress(msg):
        print(msg, file=sys.stderr, flush=True)

    if args.scenario == "sea-state":
        from mcttool.sim.scenarios import run_sea_state

        if args.sea is None and args.hs is None:
            args.sea = "normal"
        ds, metrics = run_sea_state(args.sea, hs=args.hs, direction_deg=args.wave_dir,
                                    depth_m=SEA_STATE_DEPTH_M if args.depth is None
                                    else args.depth, duration_s=args.duration,
                                    seed=args.seed, params=params,
                                    supervisor=not args.no_supervisor,
                                    turbulence_ti=args.turbulence, progress=progress,
                                    speed_m_s=DESIGN_CURRENT if args.current is None
                                    else args.current)
    else:
        from mcttool import registry

        controller = registry.CONTROLLERS.build(args.controller, params, mpc=None)
        ds, metrics = run_scenario(args.scenario, plant_params=plant_params, seed=args.seed,
                                   duration_s=args.duration, controller=controller,
                                   progress=progress)
    metrics["controller"] = args.controller
    metrics["perturbation_factor"] = args.perturb
    if args.out:
        from mcttool.viz.tracking_figures import tracking_figures

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        ds.to_netcdf(out / "results.nc")
        (out / "summary.json").write_text(json_text(metrics, indent=2, default=float))
        tracking_figures(out / "results.nc", out)
        print(f"wrote {out}/results.nc, summary.json and figures", file=sys.stderr)
    if args.json:
        emit_json(metrics)
    else:
        for key in ("scenario", "controller", "violations", "max_abs_euler_deg",
                    "max_abs_roll_pitch_deg", "max_abs_yaw_dev_deg", "steady_error_m",
                    "settling_s", "qp_failures",
                    "max_depth_error_m", "min_depth_m", "supervisor_interventions",
                    "max_cable_tension_kN", "qp_solve_median_us", "qp_solve_p99_us"):
            print(f"{key:24s} {metrics[key]}")
    return 0


def _response_table(args) -> int:
    from mcttool.sim.response import make_response_table

    given = [o for o, v in (("--scenario", args.scenario), ("--sea", args.sea), ("--hs", args.hs),
                            ("--wave-dir", args.wave_dir), ("--depth", args.depth),
                            ("--current", args.current),
                            ("--perturb", args.perturb), ("--params", args.params),
                            ("--physics", None if args.physics == "as_coded" else args.physics),
                            ("--no-supervisor", args.no_supervisor or None)) if v is not None]
    if given:   # they would be ignored: the table runs its own grid on the shipped turbine
        raise InputError(f"{', '.join(given)}: --response-table runs its own H_s x depth x "
                         "current grid on the shipped turbine (mcttool.sim.response); it takes "
                         "--turbulence, --duration, --seed, --out and --force")
    if not args.out:
        raise ValueError("--response-table needs --out FILE (a .json path)")
    check_new_file(args.out, force=args.force)
    if args.duration is not None:
        check_range("--duration", args.duration, 200.0, 86400.0, "s")
    if not args.jobs >= 1:
        raise InputError(f"--jobs {args.jobs} is outside [1, inf)")
    _check_turbulence(args.turbulence)
    table = make_response_table(duration_s=args.duration, seed=args.seed,
                                turbulence_ti=args.turbulence, jobs=args.jobs,
                                progress=lambda m: print(m, file=sys.stderr, flush=True))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(table, indent=1) + "\n")
    print(f"wrote {out}", file=sys.stderr)
    if args.json:
        emit_json(table)
    return 0


def _check_controller(args) -> None:
    """``--controller``: a registered name or an import path, and only where it is used (the
    sea-state scenario and the response table linearise the tracking controller at each
    depth they hold, which a controller factory's ``(params, mpc)`` call cannot ask for)."""
    from mcttool import registry

    if args.controller == DEFAULT_CONTROLLER:
        return
    if args.response_table or args.scenario == "sea-state":
        what = "--response-table" if args.response_table else "the sea-state scenario"
        raise InputError(f"--controller {args.controller!r} applies to step-down, step-up, "
                         f"ramp and current-change; {what} runs {DEFAULT_CONTROLLER!r}, "
                         "linearised at each depth it holds")
    try:
        registry.CONTROLLERS.check(args.controller)
    except ValueError as exc:
        raise InputError(f"--controller: {exc}") from None


def _check_sea_state_options(args) -> None:
    """The sea-state options: refused on another scenario (they would be ignored), in range."""
    if args.scenario == "sea-state" and args.perturb is not None:
        # run_sea_state builds its plant from the nominal trim: the factor would be ignored
        raise InputError(f"--perturb {args.perturb:g} applies to step-down, step-up, ramp and "
                         "current-change; the sea-state scenario runs the nominal plant")
    if args.scenario != "sea-state":
        for option, name in _SEA_STATE_OPTIONS:
            if getattr(args, name) not in (None, False):
                raise InputError(f"{option} applies to the sea-state scenario, not "
                                 f"{args.scenario!r}")
        return
    if args.hs is not None:
        from mcttool.plant.environment import HS_MAX

        check_range("--hs", args.hs, 0.0, HS_MAX, "m")
    if args.wave_dir is not None:
        if args.hs is None:   # a named sea state carries its own direction
            raise InputError(f"--wave-dir {args.wave_dir:g} deg applies with --hs; a named "
                             "--sea has its own direction")
        check_range("--wave-dir", args.wave_dir, 0.0, 360.0, "deg", high_open=True)
    if args.current is not None:
        check_range("--current", args.current, 0.0, 4.0, "m/s", low_open=True)


def _check_turbulence(ti) -> None:
    if ti is not None and not (ti == ti and 0.0 <= ti <= 1.0):
        raise ValueError(f"--turbulence {ti} is outside [0, 1]")
