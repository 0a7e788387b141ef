"""``mcttool ocean synth | qc | fit | forecast``.

* ``synth``: write a synthetic Gulf Stream field (``--write-default`` regenerates the shipped
  defaults in ``mcttool/data/ocean/``);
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

from mcttool.cli_util import (InputError, add_json_flag, check_out_dir, check_out_file,
                              check_range, emit_json, reading)

#: Above this a numeric CSV time cannot be seconds since 1970 (year 5138): milliseconds.
_EPOCH_S_MAX = 1e11
#: Plausible ocean current speeds, m/s (the readers' own bound); cm/s data reach 100x that.
_MAX_SPEED_M_S = 5.0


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
    if getattr(args, "default", None):
        return load_default_field(args.default)
    if not args.input:
        raise ValueError("give an input file or --default low|high")
    return _read_field(args.input, getattr(args, "units", "m/s"))


def _read_field(path, units: str = "m/s"):
    """A field file read by :func:`mcttool.ocean.readers.read_any`, its errors naming the file."""
    from mcttool.ocean.readers import read_any

    path = Path(path)
    if not path.is_file():
        raise InputError(f"input file {path} does not exist")
    kwargs = {}
    if path.suffix.lower() == ".csv":
        _check_csv(path, units)
        kwargs["units"] = units
    elif units != "m/s":
        raise InputError(f"--units {units} applies to CSV input only; {path} carries its units")
    with reading(path, "input file"):
        return read_any(path, **kwargs)


def _check_csv(path: Path, units: str) -> None:
    """Name epoch-millisecond times and speeds in cm/s before the reader sees them."""
    import pandas as pd

    with reading(path, "CSV file"):
        table = pd.read_csv(path, nrows=10000)
    time_col = next((c for c in ("time", "t", "datetime") if c in table.columns), None)
    if time_col is not None and pd.api.types.is_numeric_dtype(table[time_col]):
        big = table[time_col].abs().max()
        if big > _EPOCH_S_MAX:
            raise InputError(f"{path}: {time_col} {big:.6g} is not seconds since 1970 (at most "
                             f"{_EPOCH_S_MAX:g}); it looks like epoch milliseconds: divide by "
                             "1000, or write ISO 8601 times")
    speed_cols = [c for c in ("speed", "east", "north") if c in table.columns]
    if not speed_cols and time_col is not None:
        speed_cols = [c for c in table.columns if c != time_col]
    values = table[speed_cols].apply(pd.to_numeric, errors="coerce").abs().max().max()
    factor = {"m/s": 1.0, "cm/s": 0.01, "mm/s": 0.001}[units]
    if np.isfinite(values) and values * factor > _MAX_SPEED_M_S:
        guess = "cm/s" if values * factor <= 100 * _MAX_SPEED_M_S else "mm/s"
        raise InputError(f"{path}: speed reaches {values:g} {units}, above the plausible "
                         f"{_MAX_SPEED_M_S:g} m/s; if the file is in {guess}, pass --units {guess}")


def _cmd_synth(args) -> int:
    from mcttool.ocean.default_data import write_default_fields
    from mcttool.ocean.synthetic import synthetic_gulf_stream
    result = {}
    if args.write_default:
        _log("regenerating the shipped default fields ...")
        paths = write_default_fields()
        result["paths"] = [str(p) for p in paths]
        from mcttool.ocean import load_default_field
        result["stats"] = {s: _field_stats(load_default_field(s)) for s in ("low", "high")}
    else:
        check_range("--days", args.days, 0.0, 366.0, "days", low_open=True)
        check_range("--dt", args.dt, 1.0, 86400.0, "s")
        check_range("--dz", args.dz, 0.1, args.zmax, "m")
        check_range("--zmax", args.zmax, args.dz, 11000.0, "m")
        check_out_file(args.out)
        if args.plot_dir:
            check_out_dir(args.plot_dir, "--plot-dir")
        _log(f"synthesising {args.days} days, dt {args.dt} s, dz {args.dz} m, "
             f"{args.shear} shear, seed {args.seed} ...")
        field = synthetic_gulf_stream(args.days, args.dt, args.dz, args.shear, args.seed,
                                      zmax=args.zmax)
        path = field.to_netcdf(args.out, complevel=9, speed_resolution=0.001)
        result["paths"] = [str(path)]
        result["stats"] = {args.shear: _field_stats(field)}
        if args.plot_dir:
            from mcttool.viz.ocean_figures import plot_profile, plot_time_depth
            d = Path(args.plot_dir)
            d.mkdir(parents=True, exist_ok=True)
            result["plots"] = [str(plot_profile(field, d / "profile.png")),
                               str(plot_time_depth(field, d / "time_depth.png"))]
    result.update(shear=args.shear, seed=args.seed)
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
    check_range("--min-instrument-depth", args.min_instrument_depth, 0.0, 11000.0, "m")
    check_range("--min-bin-depth", args.min_bin_depth, 0.0, 11000.0, "m")
    check_range("--max-error-velocity", args.max_error_velocity, 0.0, 10.0, "m/s",
                low_open=True)
    check_out_file(args.out)
    if args.plot_dir:
        check_out_dir(args.plot_dir, "--plot-dir")
    raw = _read_field(args.input, args.units)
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
    check_range("--window-days", args.window_days, 0.0, 366.0, "days", low_open=True)
    if args.max_iter < 1:
        raise InputError(f"--max-iter {args.max_iter} must be >= 1")
    check_out_file(args.save, "--save")
    field = _load_input(args)
    if args.train_days is not None:
        if not 0 < args.train_days:
            raise ValueError(f"--train-days {args.train_days} must be > 0")
        field = field.sel_time(0.0, args.train_days * 86400.0 - 1e-3)
    _log(f"fitting the GP on {field} ...")
    gp = SpatioTemporalGP(window_days=args.window_days, max_iter=args.max_iter).fit(field)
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
    check_range("--horizon-hours", args.horizon_hours, 0.0, 24.0 * 30, "h", low_open=True)
    if args.dt is not None:
        check_range("--dt", args.dt, 1.0, args.horizon_hours * 3600.0, "s")
    check_out_file(args.out)
    if args.plot_dir:
        check_out_dir(args.plot_dir, "--plot-dir")
    field = _load_input(args)
    with reading(path, "GP model file"):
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
    _add_units(p)


def _add_units(p) -> None:
    p.add_argument("--units", choices=("m/s", "cm/s", "mm/s"), default="m/s",
                   help="units of the velocities of a CSV input (other formats carry theirs)")


def register(subparsers) -> None:
    """Add ``ocean synth|qc|fit|forecast`` to the top-level parser."""
    ocean = subparsers.add_parser("ocean", help="current fields: synthesise, QC, fit GP, forecast")
    sub = ocean.add_subparsers(dest="ocean_command", metavar="OCEAN_COMMAND")
    ocean.set_defaults(func=lambda a: (ocean.print_help(), 2)[1])

    p = sub.add_parser("synth", help="write a synthetic Gulf Stream field")
    p.add_argument("--days", type=float, default=30.0, help="record length, days")
    p.add_argument("--dt", type=float, default=600.0, help="time step, s")
    p.add_argument("--dz", type=float, default=5.0, help="bin size, m")
    p.add_argument("--zmax", type=float, default=400.0, help="deepest bin, m")
    p.add_argument("--shear", choices=("low", "high"), default="low")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="ocean_synth.nc", help="output NetCDF")
    p.add_argument("--write-default", action="store_true",
                   help="regenerate the shipped defaults in mcttool/data/ocean/")
    p.add_argument("--plot-dir", default=None, help="write profile and time-depth PNGs here")
    add_json_flag(p)
    p.set_defaults(func=_cmd_synth)

    p = sub.add_parser("qc", help="quality-control an ADCP file")
    p.add_argument("input", help="ADCP file: WinADCP .mat, dolfyn .nc, RDI .000, CSV, CF .nc")
    p.add_argument("--out", default="ocean_qc.nc", help="cleaned field (NetCDF)")
    p.add_argument("--fill", choices=("none", "reference"), default="none",
                   help="reference: fill gaps from the good value below, rest 0 (reference model)")
    p.add_argument("--min-instrument-depth", type=float, default=300.0, help="m")
    p.add_argument("--min-bin-depth", type=float, default=20.0, help="m")
    p.add_argument("--max-error-velocity", type=float, default=0.15, help="m/s")
    _add_units(p)
    p.add_argument("--plot-dir", default=None)
    add_json_flag(p)
    p.set_defaults(func=_cmd_qc)

    p = sub.add_parser("fit", help="fit the spatio-temporal GP")
    _add_input(p)
    p.add_argument("--train-days", type=float, default=None, help="use only the first N days")
    p.add_argument("--window-days", type=float, default=4.0)
    p.add_argument("--max-iter", type=int, default=150)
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
