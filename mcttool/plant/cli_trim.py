"""Sub-commands ``trim``, ``linearize``, ``simulate`` and the plant part of ``study``."""

from __future__ import annotations

import math
import sys
from pathlib import Path


from mcttool.cli_util import (InputError, add_force_flag, add_json_flag, add_params_flag,
                              check_new_file, check_out_dir, check_range, emit_json)
from mcttool.states import STATE_NAMES

#: Longest ``simulate --duration``: one day, s (a choice: longer runs belong in ``study``).
MAX_DURATION_S = 86400.0
#: Where ``mcttool study paper`` writes without --out.
DEFAULT_STUDY_OUT = Path("study-out")


def _params(args):
    from mcttool.params import load_params

    params = load_params(args.params, physics=args.physics)
    n_cable = getattr(args, "n_cable", None)   # set by the cable variant a command runs
    return params if n_cable in (None, params.n_cable) else params.replace(n_cable=n_cable)


def _add_trim_args(p) -> None:
    p.add_argument("--current", type=float, default=1.6, help="current speed, m/s (default 1.6)")
    p.add_argument("--shear", type=float, default=0.0, help="vertical shear dU/dz, 1/s")
    p.add_argument("--direction", type=float, default=0.0,
                   help="direction the current flows toward, degrees clockwise from north, "
                        "[0, 360)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--depth", type=float, default=None, help="target depth, m (solve fills)")
    g.add_argument("--fill", type=float, default=None,
                   help="air fill of both tanks (solve depth)")
    g.add_argument("--paper", action="store_true",
                   help="the current profile that comes closest to the paper's x_eq/u_eq")
    add_params_flag(p)


def _trim_from_args(args):
    from mcttool.plant.trim import paper_point, trim_point

    params = _params(args)
    if getattr(args, "paper", False):
        args.paper_result = paper_point(params)
        return args.paper_result["trim"]
    depth, fill = args.depth, args.fill
    if depth is None and fill is None:
        depth = 50.0
    _check_trim_args(args, params, depth)
    return trim_point(args.current, depth=depth, fill=fill, shear=args.shear,
                      direction=math.radians(args.direction), params=params)


def _check_trim_args(args, params, depth: float | None) -> None:
    """Ranges of the operating point, from the parameter set where it sets them."""
    check_range("--current", args.current, 0.0, 4.0, "m/s")
    check_range("--shear", args.shear, -0.1, 0.1, "1/s")
    check_range("--direction", args.direction, 0.0, 360.0, "deg", high_open=True)
    if depth is not None:
        # the rotor disc stays in the water: hub at least one rotor radius deep, above the seabed
        check_range("--depth", depth, params.R_rotor, params.z_anchor - params.R_rotor, "m")
    if args.fill is not None:
        check_range("--fill", args.fill, 0.0, 1.0)


def _print_trim(tr) -> None:
    print("equilibrium (paper state order):")
    for name, value in zip(STATE_NAMES, tr.x_eq):
        print(f"  {name:>6} = {value: .6g}")
    print(f"  inputs B_f = {tr.u_eq[0]:.5f}, B_a = {tr.u_eq[1]:.5f}, "
          f"tau_em = {tr.u_eq[2] / 1e3:.2f} kN m")
    print(f"  cable tension {tr.cable_tension / 1e3:.2f} kN, rotor power "
          f"{tr.outputs['rotor_power'] / 1e3:.1f} kW, C_P {tr.outputs['C_P']:.4f}, "
          f"TSR {tr.outputs['tip_speed_ratio']:.3f}")
    print(f"  residual {tr.residual:.2e} after {tr.iterations} Newton iterations")


def _cmd_trim(args) -> int:
    tr = _trim_from_args(args)
    if args.paper:
        res = args.paper_result
        out = {**tr.to_dict(), "current_m_s": res["current_m_s"], "shear_1_s": res["shear_1_s"],
               "paper": res["paper"], "ours": res["ours"], "differences": res["differences"]}
        if args.json:
            emit_json(out)
            return 0
        print(f"closest current profile: U = {res['current_m_s']:.4f} m/s at the turbine, "
              f"dU/dz = {res['shear_1_s']:+.5f} 1/s")
        print(f"{'':>8}{'paper':>14}{'ours':>14}{'ours-paper':>14}")
        names = list(STATE_NAMES) + ["B_f", "B_a", "tau_em"]
        paper = res["paper"]["x_eq"] + res["paper"]["u_eq"]
        ours = res["ours"]["x_eq"] + res["ours"]["u_eq"]
        for n, a, b in zip(names, paper, ours):
            print(f"{n:>8}{a:>14.5g}{b:>14.5g}{b - a:>14.4g}")
        return 0
    if args.json:
        emit_json(tr.to_dict())
    else:
        _print_trim(tr)
    return 0


def _linear_report(tr) -> dict:
    """The eigenvalue report of the linear model about ``tr``, with the operating point."""
    from mcttool.plant.linearize import eigen_report, linearize

    report = eigen_report(linearize(tr))
    report["x_eq"] = tr.x_eq.tolist()
    report["u_eq"] = tr.u_eq.tolist()
    return report


def _cmd_linearize(args) -> int:
    from mcttool.plant.linearize import eigen_table

    tr = _trim_from_args(args)
    report = _linear_report(tr)
    if args.json:
        emit_json(report)
        return 0
    print(f"linear model about z = {tr.x_eq[9]:.2f} m, current {tr.e_eq[0]:.4f} m/s, "
          f"shear {tr.e_eq[1]:+.5f} 1/s")
    print(eigen_table(report))
    return 0


def _cmd_simulate(args) -> int:
    from mcttool.plant import Plant
    from mcttool.plant.backends import variant_info, variants

    check_range("--duration", args.duration, 0.0, MAX_DURATION_S, "s", low_open=True)
    check_range("--dt", args.dt, 0.0, args.duration, "s", low_open=True)
    steps = args.duration / args.dt
    if abs(steps - round(steps)) > 1e-9 * steps:
        raise InputError(f"--duration {args.duration:g} s must be a whole number of --dt "
                         f"{args.dt:g} s steps")
    if args.out:
        check_new_file(args.out, force=args.force)
    if args.cable not in variants():
        raise InputError(f"--cable {args.cable!r} must be one of {', '.join(variants())}")
    args.n_cable = variant_info(args.cable)["n_cable"]   # the variant sets the discretisation
    tr = _trim_from_args(args)
    plant = Plant(tr.params, cable=args.cable)
    u = tr.u_eq.copy()
    # the step is applied as given, never clipped: a step that would leave [0, 1] is refused
    low, high = -float(u[:2].min()), 1.0 - float(u[:2].max())
    if not low <= args.fill_step <= high:
        raise InputError(f"--fill-step {args.fill_step:+g} takes the fills (B_f {u[0]:.4f}, "
                         f"B_a {u[1]:.4f}) out of [0, 1]; allowed [{low:+.4f}, {high:+.4f}] at "
                         "this trim")
    u[:2] = u[:2] + args.fill_step
    ds = plant.simulate(tr.x_eq, args.duration, args.dt, u=u, e=tr.e_eq)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        ds.to_netcdf(args.out)
    final = {name: float(ds[name][-1]) for name in STATE_NAMES}
    result = {"final_state": final, "duration_s": args.duration, "cable": args.cable,
              "out": str(args.out) if args.out else None}
    if args.json:
        emit_json(result)
    else:
        print(f"simulated {args.duration:g} s ({args.cable} cable) after a fill step of "
              f"{args.fill_step:+g}: depth {tr.x_eq[9]:.2f} -> {final['z']:.2f} m")
    return 0


def _cmd_study(args) -> int:
    """``study design-point``: trim and linearize at 1.6 m/s, 50 m; ``study paper``: the study."""
    if args.which == "design-point":
        # the study's options would be ignored here: say so rather than run something else
        given = [o for o, v in (("--hours", args.hours), ("--scenario", args.scenario),
                                ("--out", args.out), ("--jobs", args.jobs),
                                ("--force", args.force or None)) if v is not None]
        if given:
            verb = "apply" if len(given) > 1 else "applies"
            raise InputError(f"{', '.join(given)} {verb} to study paper, not design-point "
                             "(which takes --params, --physics and --json)")
        args.current, args.shear, args.direction = 1.6, 0.0, 0.0
        args.depth, args.fill, args.paper = 50.0, None, False
        tr = _trim_from_args(args)
        if args.json:           # one object, as every --json
            emit_json({"trim": tr.to_dict(), "linearize": _linear_report(tr)})
            return 0
        _print_trim(tr)
        print()
        return _cmd_linearize(args)
    from mcttool.sim.study import load_config, run_study

    args.out = check_out_dir(args.out or DEFAULT_STUDY_OUT)
    here = Path.cwd()
    if args.out.resolve() == here or args.out.resolve() in here.parents:
        # the study is staged beside --out and moved into its place when it finishes
        raise InputError(f"--out {args.out} is the current folder or one above it; give a "
                         f"folder of its own, e.g. --out {DEFAULT_STUDY_OUT}")
    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"--jobs {args.jobs} must be >= 1")
    if args.hours is not None:
        check_range("--hours", args.hours, 0.0, 48.0, "h", low_open=True)
    config = load_config(args.scenario, hours=args.hours, jobs=args.jobs)
    say = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    summary = run_study(config, args.out, progress=say, params=_params(args),
                        bars=not args.quiet and sys.stderr.isatty(), force=args.force)
    if summary["failed_runs"]:
        print(f"mcttool study: {summary['failed_runs']} run(s) failed; {args.out} is unchanged, "
              f"the finished runs and the summary are in {summary['output']} (the same "
              "command retries the failed runs and reuses the others)", file=sys.stderr)
    if args.json:
        emit_json(summary)
        return 1 if summary["failed_runs"] else 0
    if summary["resumed_runs"]:
        print(f"reused {len(summary['resumed_runs'])} finished run(s): "
              + ", ".join(summary["resumed_runs"]), file=sys.stderr)
    print(f"study written to {summary['output']} ({summary['wall_s']:.0f} s)")
    from mcttool.sim.report import summary_table_text
    print(summary_table_text(summary))
    return 1 if summary["failed_runs"] else 0


def register(sub) -> None:
    """Add the trim/linearize/simulate/study sub-commands."""
    p = sub.add_parser("trim", help="equilibrium for a current and a depth (or fill)")
    _add_trim_args(p)
    add_json_flag(p)
    p.set_defaults(func=_cmd_trim)

    p = sub.add_parser("linearize", help="13-state linear model and its eigenvalues vs the paper")
    _add_trim_args(p)
    add_json_flag(p)
    p.set_defaults(func=_cmd_linearize)

    p = sub.add_parser("simulate", help="simulate the nonlinear plant after a fill step")
    _add_trim_args(p)
    p.add_argument("--cable", default="lumped",
                   help="generated cable variant: lumped (default), quasi_static or a finer "
                        "one (quasi_static_n20: 20 elements); it sets the parameters' n_cable")
    p.add_argument("--duration", type=float, default=600.0, help="simulated time, s")
    p.add_argument("--dt", type=float, default=2.0, help="sample time, s")
    p.add_argument("--fill-step", type=float, default=0.05, help="step on both fills")
    p.add_argument("--out", type=Path, default=None, help="write the run as NetCDF")
    add_force_flag(p)
    add_json_flag(p)
    p.set_defaults(func=_cmd_simulate)

    register_calibrate(sub)

    p = sub.add_parser("study", help="the paper's study (or the design-point trim/linearization)")
    p.add_argument("which", nargs="?", default="paper", choices=("paper", "design-point"),
                   metavar="STUDY", help="paper (default: the paper's study) or design-point")
    p.add_argument("--hours", type=float, default=None, help="length of each run, h (24)")
    p.add_argument("--scenario", type=Path, default=None, help="scenario TOML overriding defaults")
    p.add_argument("--out", type=Path, default=None,
                   help=f"output folder (default {DEFAULT_STUDY_OUT})")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes, one profile each (default: the cores)")
    p.add_argument("--quiet", action="store_true", help="no progress bars or messages")
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty --out folder that is not an mcttool study "
                        "(its files are kept)")
    add_params_flag(p)
    add_json_flag(p)
    p.set_defaults(func=_cmd_study)


def _cmd_calibrate(args) -> int:
    from mcttool.plant.calibrate import calibrate
    from mcttool.params import save_params

    names = None
    if args.names is not None:
        names = [n.strip() for n in args.names.split(",") if n.strip()]
        if not names:
            from mcttool.plant.calibrate import UNCERTAIN
            raise InputError(f"--names {args.names!r} names no parameter; give a comma-separated "
                             f"subset of {[u.name for u in UNCERTAIN]} (or omit it for all)")
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:       # one parameter cannot be two unknowns of the fit
            raise InputError(f"--names {args.names!r} lists {twice} more than once")
    if args.max_nfev < 1:
        raise InputError(f"--max-nfev {args.max_nfev} must be >= 1")
    check_new_file(args.out, force=args.force)
    res = calibrate(_params(args), names=names, max_nfev=args.max_nfev)
    meta = {"about": "mcttool calibrate: uncertain parameters fitted to the paper's eigenvalues",
            "current_m_s": res["current_m_s"], "shear_1_s": res["shear_1_s"],
            "cost_before": res["cost"]["before"], "cost_after": res["cost"]["after"]}
    save_params(res["params"], args.out, meta=meta)
    out = {k: res[k] for k in ("current_m_s", "shear_1_s", "depth_m", "table", "trim", "cost",
                               "success", "message", "nfev")}
    out["matching_before"] = res["before"]["matching"]
    out["matching_after"] = res["after"]["matching"]
    out["omega_n_max"] = {"before": res["before"]["omega_n_max"],
                          "after": res["after"]["omega_n_max"]}
    out["out"] = str(args.out)
    if args.json:
        emit_json(out)
        return 0
    print(f"operating point: {res['depth_m']:.1f} m in U = {res['current_m_s']:.4f} m/s, "
          f"dU/dz = {res['shear_1_s']:+.5f} 1/s (closest to the paper's equilibrium)")
    print(f"{'parameter':<22}{'before':>12}{'after':>12}{'bounds':>22}{'moved':>9}")
    for t in res["table"]:
        print(f"{t['name']:<22}{t['before']:>12.5g}{t['after']:>12.5g}"
              f"{'[' + format(t['lower'], '.4g') + ', ' + format(t['upper'], '.4g') + ']':>22}"
              f"{t['moved_fraction_of_range']:>+9.1%}")
    print(f"{'paper eigenvalue':>22}{'before':>10}{'after':>10}  mode")
    for a, b in zip(res["before"]["matching"], res["after"]["matching"]):
        pa = complex(*a["paper"])
        print(f"{pa.real:>10.4f}{pa.imag:+10.4f}i {a['rel_dist']:>9.1%} {b['rel_dist']:>9.1%}  "
              f"{b['mode']}")
    tb, ta = res["trim"]["before"], res["trim"]["after"]
    print("trim moved: " + ", ".join(f"{k} {tb[k]:.4g} -> {ta[k]:.4g}"
                                     for k in ("x", "y", "theta", "psi", "fill", "p_r")))
    print(f"cost {res['cost']['before']:.4f} -> {res['cost']['after']:.4f}; wrote {args.out}")
    return 0


def register_calibrate(sub) -> None:
    """Add ``mcttool calibrate``."""
    p = sub.add_parser("calibrate", help="fit uncertain parameters to the paper's eigenvalues")
    p.add_argument("--out", type=Path, default=Path("calibrated.toml"),
                   help="where to write the calibrated parameter set (TOML)")
    p.add_argument("--names", default=None,
                   help="comma-separated subset of the declared uncertain parameters")
    p.add_argument("--max-nfev", type=int, default=200, help="least-squares budget")
    add_force_flag(p)
    add_params_flag(p)
    add_json_flag(p)
    p.set_defaults(func=_cmd_calibrate)
