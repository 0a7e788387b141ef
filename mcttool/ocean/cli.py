"""``mcttool ocean synth | describe | qc | fit | forecast``.

* ``synth``: write a synthetic field, ``--kind separable`` (one profile times one series) or
  ``section`` (the Florida Current section at the mooring); ``--write-default`` regenerates the
  shipped defaults of that kind in ``mcttool/data/ocean/``;
* ``describe``: what a field offers a depth planner (:mod:`mcttool.ocean.describe`);
* ``qc``: read an ADCP file (.mat WinADCP export, dolfyn .nc, RDI .000, CSV, CF NetCDF), apply
  the QC rules, write the cleaned field;
* ``fit``: fit the spatio-temporal GP, save it as JSON;
* ``forecast``: forecast from a saved GP, write mean/std as NetCDF.

With ``--json`` each prints one JSON object on stdout; progress goes to stderr.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from mcttool.cli_util import add_json_flag, emit_json


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _field_stats(field) -> dict:
    z = field.depths
    sp = field.speed
    out = {"n_times": int(sp.shape[0]), "n_depths": int(sp.shape[1]),
           "dt_s": field.dt_s, "depth_min_m": float(z[0]), "depth_max_m": float(z[-1]),
           "good_fraction": field.good_fraction()}
    if z[0] <= 50.0 <= z[-1]:
        s50 = field.speed_at(field.times_s, np.full(field.times_s.shape, 50.0))
        out.update(mean_speed_50m=float(np.nanmean(s50)), std_speed_50m=float(np.nanstd(s50)),
                   power_density_50m_kw_m2=float(0.5 * 1030.0 * np.nanmean(s50 ** 3) / 1e3))
    return out


def _load_input(args):
    from mcttool.ocean import load_default_field
    from mcttool.ocean.readers import read_any
    if getattr(args, "default", None):
        return load_default_field(args.default)
    if not args.input:
        raise ValueError("give an input file or --default low|high")
    return read_any(args.input)


def _synth_field(args):
    """The field ``ocean synth`` asked for and its label (``--kind section|separable``)."""
    if args.kind == "section":
        from mcttool.ocean.florida_current import florida_current_section
        zmax = 325.0 if args.zmax is None else args.zmax
        _log(f"synthesising a Florida Current section: {args.days} days, dt {args.dt} s, "
             f"dz {args.dz} m, seed {args.seed}, start {args.start} ...")
        field = florida_current_section(args.days, args.dt, args.dz, args.seed, zmax=zmax,
                                        start=args.start)
        return field, "section"
    from mcttool.ocean.synthetic import synthetic_gulf_stream
    zmax = 400.0 if args.zmax is None else args.zmax
    _log(f"synthesising {args.days} days, dt {args.dt} s, dz {args.dz} m, "
         f"{args.shear} shear, seed {args.seed} ...")
    return (synthetic_gulf_stream(args.days, args.dt, args.dz, args.shear, args.seed, zmax=zmax),
            args.shear)


def _cmd_synth(args) -> int:
    from mcttool.ocean.default_data import write_default_fields
    result = {}
    if args.write_default:
        from mcttool.ocean import load_default_field
        from mcttool.ocean.default_data import SECTION_DEFAULTS, write_section_defaults
        _log(f"regenerating the shipped {args.kind} default fields ...")
        section = args.kind == "section"
        paths = write_section_defaults() if section else write_default_fields()
        result["paths"] = [str(p) for p in paths]
        names = tuple(SECTION_DEFAULTS) if section else ("low", "high")
        result["stats"] = {s: _field_stats(load_default_field(s)) for s in names}
    else:
        from mcttool.ocean.default_data import write_velocity_only
        field, label = _synth_field(args)
        path = (write_velocity_only(field, args.out) if args.kind == "section"
                else field.to_netcdf(args.out, complevel=9, speed_resolution=0.001))
        result["paths"] = [str(path)]
        result["stats"] = {label: _field_stats(field)}
        if args.plot_dir:
            from mcttool.viz.ocean_figures import plot_profile, plot_time_depth
            d = Path(args.plot_dir)
            d.mkdir(parents=True, exist_ok=True)
            result["plots"] = [str(plot_profile(field, d / "profile.png")),
                               str(plot_time_depth(field, d / "time_depth.png"))]
    result.update(kind=args.kind, seed=args.seed)
    if args.kind == "separable":
        result["shear"] = args.shear
    if args.json:
        emit_json(result)
    else:
        for p in result["paths"]:
            print(p)
        for shear, st in result["stats"].items():
            print(f"{shear}: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                           for k, v in st.items()))
    return 0


def _cmd_qc(args) -> int:
    from mcttool.ocean.qc import QCSettings, quality_control
    from mcttool.ocean.readers import read_any
    raw = read_any(args.input)
    settings = QCSettings(fill=args.fill, min_instrument_depth_m=args.min_instrument_depth,
                          min_bin_depth_m=args.min_bin_depth,
                          max_error_velocity=args.max_error_velocity)
    clean, report = quality_control(raw, settings)
    keep = [v for v in ("speed", "east", "north", "qc_mask") if v in clean.ds]
    from mcttool.ocean.field import CurrentField
    out_field = CurrentField(clean.ds[keep])
    path = out_field.to_netcdf(args.out)
    result = {"input": str(args.input), "output": str(path), **report.to_dict()}
    if args.plot_dir:
        from mcttool.viz.ocean_figures import plot_profile, plot_time_depth
        d = Path(args.plot_dir)
        d.mkdir(parents=True, exist_ok=True)
        result["plots"] = [str(plot_profile(out_field, d / "qc_profile.png")),
                           str(plot_time_depth(out_field, d / "qc_time_depth.png"))]
    if args.json:
        emit_json(result)
    else:
        print(f"{path}: kept {report.good_fraction:.1%} of {report.n_cells} cells")
        for rule, n in report.removed.items():
            print(f"  {rule:18s} removed {n}")
        if report.skipped:
            print(f"  skipped (no input variable): {', '.join(report.skipped)}")
    return 0


def _cmd_fit(args) -> int:
    from mcttool.ocean.gp import SpatioTemporalGP, gp_to_dict
    field = _load_input(args)
    if args.train_days is not None:
        if not 0 < args.train_days:
            raise ValueError(f"--train-days {args.train_days} must be > 0")
        field = field.sel_time(0.0, args.train_days * 86400.0 - 1e-3)
    _log(f"fitting the GP on {field} ...")
    gp = SpatioTemporalGP(window_days=args.window_days, max_iter=args.max_iter,
                          kernel=args.kernel).fit(field)
    state = gp_to_dict(gp)
    Path(args.save).parent.mkdir(parents=True, exist_ok=True)
    Path(args.save).write_text(json.dumps(state))
    info = {k: v for k, v in gp.fit_info.items()}
    info["model"] = str(args.save)
    if args.json:
        emit_json(info)
    else:
        print(f"saved {args.save}: fit {info['fit_s']:.1f} s, {info['iterations']} iterations, "
              f"nll/obs {info['nll_per_obs']:.4f}")
        for k, v in info["hyperparameters"].items():
            print(f"  {k:14s} {v:.4g}")
    return 0


def _cmd_forecast(args) -> int:
    import xarray as xr

    from mcttool.ocean.gp import gp_from_dict
    path = Path(args.model)
    if not path.is_file():
        raise FileNotFoundError(f"no such GP model file: {path} (write one with mcttool ocean fit)")
    field = _load_input(args)
    gp = gp_from_dict(json.loads(path.read_text()), field)
    t0 = args.t0_hours * 3600.0 if args.t0_hours is not None else float(field.times_s[-1])
    depths = gp._z
    start = time.perf_counter()
    fc = gp.forecast(t0, args.horizon_hours * 3600.0, depths,
                     dt_s=None if args.dt is None else args.dt)
    ms = (time.perf_counter() - start) * 1e3
    times = field.t0 + (fc.times_s * 1e9).astype("int64").astype("timedelta64[ns]")
    ds = xr.Dataset({"mean": (("time", "depth"), fc.mean, {"units": "m s-1",
                                                          "long_name": "forecast mean speed"}),
                     "std": (("time", "depth"), fc.std, {"units": "m s-1",
                                                        "long_name": "forecast std of speed"})},
                    coords={"time": times, "depth": ("depth", fc.depths, {"units": "m",
                                                                         "positive": "down"})},
                    attrs={"t0": str(times[0]), "model": str(path),
                           "std_exact": int(fc.std_exact)})
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(args.out)
    result = {"output": str(args.out), "t0_s": fc.t0_s, "horizon_s": args.horizon_hours * 3600.0,
              "n_times": int(fc.times_s.size), "n_depths": int(fc.depths.size),
              "forecast_ms": ms, "std_exact": fc.std_exact,
              "n_conditioning": fc.n_conditioning,
              "mean_speed_range_m_s": [float(fc.mean.min()), float(fc.mean.max())],
              "std_range_m_s": [float(fc.std.min()), float(fc.std.max())]}
    if args.plot_dir:
        from mcttool.viz.ocean_figures import plot_forecast
        d = Path(args.plot_dir)
        d.mkdir(parents=True, exist_ok=True)
        truth = None
        if fc.times_s[-1] <= field.times_s[-1]:
            def truth(ts, z):
                return field.speed_at(ts, np.full(ts.shape, z))
        result["plots"] = [str(plot_forecast(fc, d / "forecast.png", truth=truth))]
    if args.json:
        emit_json(result)
    else:
        print(f"{args.out}: {fc.times_s.size} times x {fc.depths.size} depths in {ms:.1f} ms, "
              f"mean {fc.mean.min():.3f}..{fc.mean.max():.3f} m/s, std "
              f"{fc.std.min():.3f}..{fc.std.max():.3f} m/s")
    return 0


def _add_input(p) -> None:
    p.add_argument("input", nargs="?", help="field file (.nc, .csv, .mat, ADCP instrument file)")
    p.add_argument("--default", choices=("low", "high"), default=None,
                   help="use the shipped synthetic default of this shear instead of a file")


def register(subparsers) -> None:
    """Add ``ocean synth|qc|fit|forecast`` to the top-level parser."""
    ocean = subparsers.add_parser("ocean", help="current fields: synthesise, QC, fit GP, forecast")
    sub = ocean.add_subparsers(dest="ocean_command", metavar="OCEAN_COMMAND")
    ocean.set_defaults(func=lambda a: (ocean.print_help(), 2)[1])

    p = sub.add_parser("synth", help="write a synthetic Gulf Stream field")
    p.add_argument("--days", type=float, default=30.0, help="record length, days")
    p.add_argument("--dt", type=float, default=600.0, help="time step, s")
    p.add_argument("--dz", type=float, default=5.0, help="bin size, m")
    p.add_argument("--zmax", type=float, default=None,
                   help="deepest bin, m (default 400 separable, 325 section: the seabed)")
    p.add_argument("--kind", choices=("separable", "section"), default="separable",
                   help="separable: one profile times one series; section: the Florida Current "
                   "section at the mooring (mcttool.ocean.florida_current)")
    p.add_argument("--shear", choices=("low", "high"), default="low", help="separable only")
    p.add_argument("--start", default="2017-09-07T00:00:00",
                   help="section only: first time (UTC); sets the annual phase and wind season")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="ocean_synth.nc", help="output NetCDF")
    p.add_argument("--write-default", action="store_true",
                   help="regenerate the shipped defaults of --kind in mcttool/data/ocean/")
    p.add_argument("--plot-dir", default=None, help="write profile and time-depth PNGs here")
    add_json_flag(p)
    p.set_defaults(func=_cmd_synth)

    from mcttool.ocean.describe import register_describe
    register_describe(sub)

    p = sub.add_parser("qc", help="quality-control an ADCP file")
    p.add_argument("input", help="ADCP file: WinADCP .mat, dolfyn .nc, RDI .000, CSV, CF .nc")
    p.add_argument("--out", default="ocean_qc.nc", help="cleaned field (NetCDF)")
    p.add_argument("--fill", choices=("none", "reference"), default="none",
                   help="reference: fill gaps from the good value below, rest 0 (reference model)")
    p.add_argument("--min-instrument-depth", type=float, default=300.0, help="m")
    p.add_argument("--min-bin-depth", type=float, default=20.0, help="m")
    p.add_argument("--max-error-velocity", type=float, default=0.15, help="m/s")
    p.add_argument("--plot-dir", default=None)
    add_json_flag(p)
    p.set_defaults(func=_cmd_qc)

    p = sub.add_parser("fit", help="fit the spatio-temporal GP")
    _add_input(p)
    p.add_argument("--train-days", type=float, default=None, help="use only the first N days")
    p.add_argument("--window-days", type=float, default=4.0)
    p.add_argument("--max-iter", type=int, default=150)
    p.add_argument("--kernel", choices=("separable", "two_scale"), default="separable",
                   help="GP kernel (mcttool.ocean.gp.GPSettings.kernel)")
    p.add_argument("--save", default="ocean_gp.json", help="fitted model (JSON)")
    add_json_flag(p)
    p.set_defaults(func=_cmd_fit)

    p = sub.add_parser("forecast", help="forecast mean and std from a fitted GP")
    _add_input(p)
    p.add_argument("--model", default="ocean_gp.json", help="GP saved by `mcttool ocean fit`")
    p.add_argument("--t0-hours", type=float, default=None,
                   help="forecast origin, hours since the field start (default: its end)")
    p.add_argument("--horizon-hours", type=float, default=24.0)
    p.add_argument("--dt", type=float, default=None, help="output step, s")
    p.add_argument("--out", default="ocean_forecast.nc")
    p.add_argument("--plot-dir", default=None)
    add_json_flag(p)
    p.set_defaults(func=_cmd_forecast)
