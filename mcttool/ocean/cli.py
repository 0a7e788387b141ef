"""``mcttool ocean synth | describe | qc | fit | forecast``.

* ``synth``: write a synthetic field, ``--kind separable`` (one profile times one series) or
  ``section`` (the Florida Current section at the mooring); ``--write-default`` regenerates the
  shipped defaults of that kind in ``mcttool/data/ocean/``;
* ``describe``: what a field offers a depth planner (:mod:`mcttool.ocean.describe`);
* ``qc``: read an ADCP file (.mat WinADCP export, dolfyn .nc, RDI .000/.pd0, Nortek
  .ad2cp/.wpr, NOAA current-station .json, CSV, CF NetCDF), apply a QC preset, write the
  cleaned field; a QC keeping too little exits 1 naming the rule that removed most;
* ``fit``: check the record's coverage, fit the spatio-temporal GP (speed, or one per velocity
  component with ``--model uv``), save it as JSON;
* ``forecast``: forecast from a saved GP (on a record at another step than the fit's, resampled
  to it first, as ``fit --dt`` did), write mean/std (and direction for ``uv``) as NetCDF.

With ``--json`` each prints one JSON object on stdout; progress goes to stderr.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from mcttool.cli_util import (InputError, add_force_flag, add_json_flag, check_free_dir,
                              check_in_file, check_new_file, check_range, check_seed, emit_json,
                              reading)

#: Above this a numeric CSV time cannot be seconds since 1970 (year 5138): milliseconds.
_EPOCH_S_MAX = 1e11
#: Plausible ocean current speeds, m/s (the readers' own bound); cm/s data reach 100x that.
_MAX_SPEED_M_S = 5.0
#: First time of a synthesised section without --start (florida_current_section's default).
SECTION_START = "2017-09-07T00:00:00"
#: Most time x depth cells ``ocean synth`` makes (a choice: the generators hold about ten
#: arrays of that size at once, 1.6 GB at this bound; the shipped fields have 0.35 to 0.53
#: million).
MAX_SYNTH_CELLS = 20_000_000
#: Most time samples ``ocean fit --dt`` resamples a record to (a choice: 12 to 23 times the
#: shipped fields' 4 320 to 8 064 at 600 s; a finer grid only interpolates and outgrows memory).
MAX_RESAMPLED_TIMES = 100_000


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


#: Velocity units a CSV input may be in (``--units``), and the shipped fields ``--default`` names.
VELOCITY_UNITS = ("m/s", "cm/s", "mm/s", "kn", "ft/s")
DEFAULT_FIELDS = ("summer", "winter", "low", "high")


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
        if args.input:
            raise InputError(f"give an input file ({args.input}) or --default {args.default}, "
                             "not both")
        if getattr(args, "units", None) is not None:   # the shipped fields carry their units
            raise InputError(f"--units {args.units} applies to a CSV input file, not --default "
                             f"{args.default}")
        return load_default_field(args.default)
    if not args.input:
        raise ValueError(f"give an input file or --default {'|'.join(DEFAULT_FIELDS)}")
    return _read_field(args.input, getattr(args, "units", None))


def _read_field(path, units: str | None = None, warned: list | None = None, **options):
    """A field file read by :func:`mcttool.ocean.readers.read_any`, its errors naming the file
    and its ingest warnings on stderr as one ``warning: ...`` line each (appended to
    ``warned`` if given).

    ``units`` (velocity units of a CSV file, default its header's or m/s) and ``options`` go
    to the reader.
    """
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        field = _read_field_quietly(path, units, **options)
    for w in caught:
        if issubclass(w.category, UserWarning):
            _log(f"warning: {w.message}")
            if warned is not None:
                warned.append(str(w.message))
        else:   # not an ingest warning: as Python would show it
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return field


def _read_field_quietly(path, units: str | None = None, **options):
    from mcttool.ocean.readers import read_any

    path = check_in_file(path, "input file")
    csv = path.suffix.lower() == ".csv"
    if csv:
        _check_csv(path, units)
    elif units not in (None, "m/s"):
        raise InputError(f"--units {units} applies to CSV input only; {path} carries its units")
    kwargs = {k: v for k, v in {"units": units if csv else None, **options}.items()
              if v is not None}
    with reading(path, "input file"):
        return read_any(path, **kwargs)


def _check_csv(path: Path, units: str | None) -> None:
    """Name epoch-millisecond times and speeds in cm/s before the reader sees them (the speed
    only where neither ``--units`` nor the header declares the units)."""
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
    from mcttool.ocean.readers import _header_unit

    # a long table's velocity columns by name, with or without a unit ("speed (cm/s)")
    parsed = {c: _header_unit(str(c)) for c in table.columns}
    speed_cols = [c for c, (name, _) in parsed.items() if name in ("speed", "east", "north")]
    if any(parsed[c][1] for c in speed_cols):
        return   # the header declares the velocity units: the reader converts them (and
                 # refuses a --units that contradicts them)
    if not speed_cols and time_col is not None:
        if units is None and any(unit for _, unit in parsed.values()):
            return   # a wide table whose header declares its units: the reader converts them
        speed_cols = [c for c in table.columns if c != time_col]
    units = units or "m/s"
    values = table[speed_cols].apply(pd.to_numeric, errors="coerce").abs().max().max()
    factor = {"m/s": 1.0, "cm/s": 0.01, "mm/s": 0.001, "kn": 0.514444, "ft/s": 0.3048}[units]
    if np.isfinite(values) and values * factor > _MAX_SPEED_M_S:
        guess = "cm/s" if values * factor <= 100 * _MAX_SPEED_M_S else "mm/s"
        raise InputError(f"{path}: speed reaches {values:g} {units}, above the plausible "
                         f"{_MAX_SPEED_M_S:g} m/s; if the file is in {guess}, pass --units {guess}")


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


def _check_synth_args(args) -> None:
    """The generators' own bounds (:mod:`mcttool.ocean.synthetic`,
    :mod:`mcttool.ocean.florida_current`) named as options, before anything is synthesised;
    ``--days`` is capped at a year here (the generators take ten)."""
    section = args.kind == "section"
    check_range("--days", args.days, 0.1, 366.0, "days")
    check_range("--dt", args.dt, 1.0, 3600.0 if section else 21600.0, "s")
    zmax = (325.0 if section else 400.0) if args.zmax is None else args.zmax
    if section:
        check_range("--zmax", zmax, 10.0, 1000.0, "m")
    else:
        check_range("--zmax", zmax, 1.0, 11000.0, "m")
    check_range("--dz", args.dz, 0.5, zmax, "m")
    n_times = int(round(args.days * 86400.0 / args.dt))
    n_depths = int(zmax / args.dz + 0.5) + 1
    if n_times * n_depths > MAX_SYNTH_CELLS:    # each in range, together too large to hold
        raise InputError(f"--days {args.days:g}, --dt {args.dt:g} s, --dz {args.dz:g} m and "
                         f"--zmax {zmax:g} m make {n_times} times x {n_depths} depths "
                         f"({n_times * n_depths:.3g} cells); at most {MAX_SYNTH_CELLS:.0e}: "
                         "a longer --dt or --dz, or fewer --days")
    check_seed("--seed", args.seed)
    if section:
        try:
            np.datetime64(args.start)
        except ValueError:
            raise InputError(f"--start {args.start!r} is not a time; give ISO 8601 "
                             "(e.g. 2017-09-07T00:00:00)") from None


#: Defaults of the ``ocean synth`` options that shape the field it writes (None: unset).
SYNTH_DEFAULTS = {"days": 30.0, "dt": 600.0, "dz": 5.0, "zmax": None, "shear": None,
                  "start": None, "seed": 0, "out": "ocean_synth.nc", "plot_dir": None}


def _cmd_synth(args) -> int:
    from mcttool.ocean.default_data import write_default_fields
    if args.write_default:
        # the shipped defaults have fixed settings: an option given with it would be ignored
        given = [f"--{k.replace('_', '-')}" for k, v in SYNTH_DEFAULTS.items()
                 if getattr(args, k) != v]
        if given:
            raise InputError(f"{', '.join(given)}: --write-default regenerates the shipped "
                             f"{args.kind} fields with their fixed settings; it takes --kind "
                             "(and --json) only")
    # an option of the other kind would be ignored: the user meant a field it does not make
    if args.kind == "section" and args.shear is not None:
        raise InputError(f"--shear {args.shear} applies to --kind separable only")
    if args.kind == "separable" and args.start is not None:
        raise InputError(f"--start {args.start!r} applies to --kind section only")
    args.shear = args.shear or "low"
    args.start = args.start or SECTION_START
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
        _check_synth_args(args)
        check_new_file(args.out, force=args.force)
        if args.plot_dir:
            check_free_dir(args.plot_dir, ("profile.png", "time_depth.png"), "--plot-dir",
                           args.force)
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


def _read_kwargs(args) -> dict:
    """Reader options given on the command line (None: the reader's default)."""
    return {"instrument_depth": getattr(args, "instrument_depth", None),
            "units": getattr(args, "units", None),
            "depth_units": getattr(args, "depth_units", None),
            "site_latitude": getattr(args, "site_latitude", None),
            "bin_depth": getattr(args, "bin_depth", None),
            "profile": getattr(args, "profile", None)}


def _read_raw(args):
    """Read the qc input, collecting the ingest warnings for the report."""
    kwargs = _read_kwargs(args)
    msgs: list[str] = []
    raw = _read_field(args.input, kwargs.pop("units"), warned=msgs, **kwargs)
    return raw, msgs


def _qc_settings(args, raw):
    from mcttool.ocean.qc import auto_preset, preset_settings
    preset = args.preset or auto_preset(raw)
    return preset_settings(preset, fill=args.fill,
                           min_instrument_depth_m=args.min_instrument_depth,
                           min_bin_depth_m=args.min_bin_depth,
                           max_error_velocity=args.max_error_velocity,
                           min_kept_fraction=args.min_kept_fraction)


_INSTRUMENT_KEYS = ("instrument", "orientation", "orientation_source", "instrument_depth_m",
                    "instrument_depth_source", "beam_angle_deg", "cell_size_m", "corr_units",
                    "echo_units", "coord_sys_recorded", "profile", "ingest_notes",
                    "site_latitude")


def _print_qc(path, report, result) -> None:
    print(f"{path}: kept {report.good_fraction:.1%} of {report.n_cells} cells "
          f"(preset {report.preset}), depth {result['depth_min_m']:.2f}.."
          f"{result['depth_max_m']:.2f} m")
    for rule, n in report.removed.items():
        print(f"  {rule:18s} removed {n}")
    for rule, why in report.skip_reasons.items():
        print(f"  {rule:18s} skipped: {why}")


def _cmd_qc(args) -> int:
    if args.site_latitude is not None:
        check_range("--site-latitude", args.site_latitude, -90.0, 90.0, "deg")
    if args.instrument_depth is not None:
        check_range("--instrument-depth", args.instrument_depth, 0.0, 11000.0, "m")
    if args.bin_depth is not None:
        check_range("--bin-depth", args.bin_depth, 0.0, 11000.0, "m")
    for option, value, high in (("--min-instrument-depth", args.min_instrument_depth, 11000.0),
                                ("--min-bin-depth", args.min_bin_depth, 11000.0)):
        if value is not None:
            check_range(option, value, 0.0, high, "m")
    if args.max_error_velocity is not None:
        check_range("--max-error-velocity", args.max_error_velocity, 0.0, 10.0, "m/s",
                    low_open=True)
    if args.min_kept_fraction is not None:
        check_range("--min-kept-fraction", args.min_kept_fraction, 0.0, 1.0)
    check_new_file(args.out, force=args.force)
    if args.plot_dir:
        check_free_dir(args.plot_dir, ("qc_profile.png", "qc_time_depth.png"), "--plot-dir",
                       args.force)
    from mcttool.ocean.field import CurrentField
    from mcttool.ocean.qc import quality_control
    raw, ingest_warnings = _read_raw(args)
    clean, report = quality_control(raw, _qc_settings(args, raw))
    keep = [v for v in ("speed", "east", "north", "qc_mask") if v in clean.ds]
    out_field = CurrentField(clean.ds[keep])
    path = out_field.to_netcdf(args.out)
    result = {"input": str(args.input), "output": str(path), **report.to_dict(),
              "depth_min_m": float(out_field.depths[0]),
              "depth_max_m": float(out_field.depths[-1]),
              "instrument": {k: raw.ds.attrs[k] for k in _INSTRUMENT_KEYS if k in raw.ds.attrs},
              "warnings": ingest_warnings}
    if args.plot_dir:
        from mcttool.viz.ocean_figures import plot_profile, plot_time_depth
        d = Path(args.plot_dir)
        d.mkdir(parents=True, exist_ok=True)
        result["plots"] = [str(plot_profile(out_field, d / "qc_profile.png")),
                           str(plot_time_depth(out_field, d / "qc_time_depth.png"))]
    if args.json:
        emit_json(result)
    else:
        _print_qc(path, report, result)
    return 0


def _fit_field(args):
    """The training field: read, latitude set, resampled if asked, coverage checked."""
    from mcttool.ocean import coverage
    field = _load_input(args)
    cleaned = "qc_mask" in field.ds or "qc" in field.ds.attrs   # QC records what it applied
    if not cleaned and field.ds.attrs.get("reader") in ("dolfyn", "winadcp"):
        raise ValueError(f"{args.input} is a raw instrument record; clean it first with "
                         "`mcttool ocean qc` and fit the file it writes")
    if getattr(args, "site_latitude", None) is not None:
        check_range("--site-latitude", args.site_latitude, -90.0, 90.0, "deg")
        field.ds.attrs["site_latitude"] = float(args.site_latitude)
    if args.dt is not None:
        # the resampled grid: at least the GP's 8 samples, at most MAX_RESAMPLED_TIMES
        span = float(field.times_s[-1] - field.times_s[0])
        check_range("--dt", args.dt, span / (MAX_RESAMPLED_TIMES - 1), max(span / 7.0, 0.0),
                    "s")
        field = field.resample(args.dt, max_gap_s=args.max_gap)
    if args.train_days is not None:
        check_range("--train-days", args.train_days, 0.0, None, "days", low_open=True)
        coverage.check_training_days(field, 0.0, args.train_days)
        field = field.sel_time(0.0, args.train_days * 86400.0 - 1e-3)
    coverage.check_not_degenerate(field)
    coverage.check_site_latitude(field)
    coverage.check_valid_bins(field)
    if args.depth_range:
        coverage.check_depth_coverage(field, *args.depth_range)
    for msg in coverage.gp_time_scale_warnings(field, args.window_days):
        _log(f"warning: {msg}")
    return field


def _cmd_fit(args) -> int:
    from mcttool.ocean.gp import SpatioTemporalGP, gp_to_dict
    from mcttool.ocean.gp_components import ComponentGP, component_gp_to_dict
    check_range("--window-days", args.window_days, 0.0, 366.0, "days", low_open=True)
    if args.max_iter < 1:
        raise InputError(f"--max-iter {args.max_iter} must be >= 1")
    if args.dt is not None:
        check_range("--dt", args.dt, 0.0, None, "s", low_open=True)
    if args.max_gap is not None:
        if args.dt is None:
            raise InputError(f"--max-gap {args.max_gap:g} s applies to resampling; give --dt "
                             "too")
        check_range("--max-gap", args.max_gap, 0.0, None, "s", low_open=True)
    check_new_file(args.save, "--save", args.force)
    field = _fit_field(args)
    _log(f"fitting the {args.model} GP on {field} ...")
    if args.model == "uv":
        gp = ComponentGP(window_days=args.window_days, max_iter=args.max_iter).fit(field)
        state, info = component_gp_to_dict(gp), dict(gp.fit_info["east"])
        info["components"] = gp.fit_info
        info["hyperparameters"] = gp.hyperparameters()
    else:
        gp = SpatioTemporalGP(window_days=args.window_days, max_iter=args.max_iter,
                              kernel=args.kernel).fit(field)
        state, info = gp_to_dict(gp), dict(gp.fit_info)
    Path(args.save).parent.mkdir(parents=True, exist_ok=True)
    Path(args.save).write_text(json.dumps(state))
    info["model"] = str(args.save)
    info["model_kind"] = args.model
    if args.json:
        emit_json(info)
    else:
        print(f"saved {args.save}: {args.model} GP, fit {info['fit_s']:.1f} s, "
              f"{info['iterations']} iterations, nll/obs {info['nll_per_obs']:.4f}")
        hyper = info["hyperparameters"]
        for k, v in (hyper.items() if args.model == "speed" else hyper["east"].items()):
            print(f"  {k:14s} {v:.4g}")
    return 0


def _load_model(path: Path, field):
    from mcttool.ocean.gp import gp_from_dict
    from mcttool.ocean.gp_components import FORMAT, component_gp_from_dict
    if not path.is_file():
        raise FileNotFoundError(f"no such GP model file: {path} (write one with mcttool ocean fit)")
    with reading(path, "GP model file"):
        state = json.loads(path.read_text())
    if not isinstance(state, dict):     # valid JSON, but not the object `ocean fit` saves
        raise InputError(f"GP model file {path} holds a JSON {type(state).__name__}, not a "
                         "saved GP (an object); write one with mcttool ocean fit")
    try:
        if state.get("format") == FORMAT:
            return component_gp_from_dict(state, field)
        return gp_from_dict(state, field)
    except ValueError as exc:   # not a saved GP, or one fitted to another record
        raise InputError(f"GP model file {path}: {exc}") from exc


def _forecast_dataset(fc, times, path):
    import xarray as xr
    dims = ("time", "depth")
    data = {"mean": (dims, fc.mean, {"units": "m s-1", "long_name": "forecast mean speed"}),
            "std": (dims, fc.std, {"units": "m s-1", "long_name": "forecast std of speed"})}
    if hasattr(fc, "direction_deg"):
        for name in ("east_mean", "east_std", "north_mean", "north_std"):
            data[name] = (dims, getattr(fc, name), {"units": "m s-1"})
        data["direction"] = (dims, fc.direction_deg, {
            "units": "degree", "long_name": "direction toward, clockwise from north"})
        data["direction_std"] = (dims, fc.direction_std_deg, {"units": "degree"})
        lo, hi = fc.speed_interval((0.025, 0.975))
        data["speed_q025"] = (dims, lo, {"units": "m s-1", "long_name": "2.5 % quantile of speed"})
        data["speed_q975"] = (dims, hi, {"units": "m s-1",
                                         "long_name": "97.5 % quantile of speed"})
    return xr.Dataset(data, coords={"time": times, "depth": ("depth", fc.depths, {
        "units": "m", "positive": "down"})}, attrs={"t0": str(times[0]), "model": str(path),
                                                   "std_exact": int(fc.std_exact)})


def _cmd_forecast(args) -> int:
    from mcttool.ocean import coverage
    path = Path(args.model)
    check_range("--horizon-hours", args.horizon_hours, 0.0, 24.0 * 30, "h", low_open=True)
    if args.dt is not None:
        check_range("--dt", args.dt, 1.0, args.horizon_hours * 3600.0, "s")
    check_new_file(args.out, force=args.force)
    if args.plot_dir:
        check_free_dir(args.plot_dir, ("forecast.png",), "--plot-dir", args.force)
    field = _load_input(args)
    if args.t0_hours is not None:   # the GP conditions on the data up to t0
        check_range("--t0-hours", args.t0_hours, 0.0, float(field.times_s[-1]) / 3600.0, "h")
    gp = _load_model(path, field)
    step = gp.step_s
    if field.times_s.size > 1 and abs(field.dt_s - step) > 0.01 * step:
        # `ocean fit --dt` fitted the GP on the record resampled to its step; the observations
        # it conditions on are put on the same grid the same way.
        _log(f"resampling the record from its {field.dt_s:g} s step to the model's fitted "
             f"step {step:g} s")
        field = field.resample(step)
        gp = _load_model(path, field)
    t0 = args.t0_hours * 3600.0 if args.t0_hours is not None else float(field.times_s[-1])
    for msg in coverage.gp_time_scale_warnings(field, None, args.horizon_hours * 3600.0):
        _log(f"warning: {msg}")
    depths = gp.gps["east"]._z if hasattr(gp, "gps") else gp._z
    start = time.perf_counter()
    fc = gp.forecast(t0, args.horizon_hours * 3600.0, depths,
                     dt_s=None if args.dt is None else args.dt,
                     allow_other_field=args.other_record)
    ms = (time.perf_counter() - start) * 1e3
    times = field.t0 + (fc.times_s * 1e9).astype("int64").astype("timedelta64[ns]")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    _forecast_dataset(fc, times, path).to_netcdf(args.out)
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


def _add_reader_options(p) -> None:
    p.add_argument("--instrument-depth", type=float, default=None,
                   help="transducer depth, m positive down (default: the record's, from pressure)")
    p.add_argument("--units", choices=VELOCITY_UNITS, default=None,
                   help="velocity units of a CSV: m/s, cm/s, mm/s, kn, ft/s (default: header, m/s)")
    p.add_argument("--depth-units", choices=("m", "ft"), default=None,
                   help="depth units of a CSV (default: header, m)")
    p.add_argument("--site-latitude", type=float, default=None,
                   help="site latitude, degrees north (default: the record's position)")
    p.add_argument("--bin-depth", type=float, default=None,
                   help="depth of a NOAA current-station record's bin, m")
    p.add_argument("--profile", choices=("auto", "burst", "avg"), default=None,
                   help="Nortek dual-profile records: burst or averaged profile")


def _add_input(p) -> None:
    p.add_argument("input", nargs="?", help="field file (.nc, .csv, .mat, ADCP instrument file)")
    p.add_argument("--default", choices=DEFAULT_FIELDS, default=None,
                   help="use a shipped field instead of a file: the Florida Current sections "
                        "summer, winter or the separable low, high")
    p.add_argument("--units", choices=VELOCITY_UNITS, default=None,
                   help="velocity units of a CSV input: m/s, cm/s, mm/s, kn, ft/s (default: "
                        "header, m/s; other formats carry theirs)")


def register(subparsers) -> None:
    """Add ``ocean synth|qc|fit|forecast`` to the top-level parser."""
    ocean = subparsers.add_parser("ocean", help="current fields: synthesise, QC, fit GP, forecast")
    sub = ocean.add_subparsers(dest="ocean_command", metavar="OCEAN_COMMAND")
    ocean.set_defaults(func=lambda a: (ocean.print_help(), 2)[1])
    _register_synth(sub)
    from mcttool.ocean.describe import register_describe
    register_describe(sub)
    _register_qc(sub)
    _register_fit(sub)
    _register_forecast(sub)


def _register_synth(sub) -> None:
    p = sub.add_parser("synth", help="write a synthetic Gulf Stream field")
    p.add_argument("--days", type=float, default=SYNTH_DEFAULTS["days"],
                   help="record length, days")
    p.add_argument("--dt", type=float, default=SYNTH_DEFAULTS["dt"], help="time step, s")
    p.add_argument("--dz", type=float, default=SYNTH_DEFAULTS["dz"], help="bin size, m")
    p.add_argument("--zmax", type=float, default=None,
                   help="deepest bin, m (default 400 separable, 325 section: the seabed)")
    p.add_argument("--kind", choices=("separable", "section"), default="separable",
                   help="separable: one profile times one series; section: the Florida Current "
                   "section at the mooring (mcttool.ocean.florida_current)")
    p.add_argument("--shear", choices=("low", "high"), default=None,
                   help="separable only (default low)")
    p.add_argument("--start", default=None,
                   help=f"section only: first time (UTC, default {SECTION_START}); sets the "
                   "annual phase and wind season")
    p.add_argument("--seed", type=int, default=SYNTH_DEFAULTS["seed"])
    p.add_argument("--out", default=SYNTH_DEFAULTS["out"], help="output NetCDF")
    p.add_argument("--write-default", action="store_true",
                   help="regenerate the shipped defaults of --kind in mcttool/data/ocean/")
    p.add_argument("--plot-dir", default=None, help="write profile and time-depth PNGs here")
    add_force_flag(p, "an existing --out file or figures in --plot-dir")
    add_json_flag(p)
    p.set_defaults(func=_cmd_synth)


def _register_qc(sub) -> None:
    p = sub.add_parser("qc", help="quality-control an ADCP file")
    p.add_argument("input", help="ADCP file: WinADCP .mat, dolfyn .nc, RDI .000/.pd0, Nortek "
                   ".ad2cp/.wpr, NOAA .json, CSV, CF .nc")
    p.add_argument("--out", default="ocean_qc.nc", help="cleaned field (NetCDF)")
    p.add_argument("--fill", choices=("none", "reference"), default="none",
                   help="reference: fill gaps from the good value below, rest 0 (reference model)")
    p.add_argument("--preset", choices=("gulfstream", "generic"), default=None,
                   help="QC rule set (default: gulfstream for a WinADCP export, else generic)")
    p.add_argument("--min-instrument-depth", type=float, default=None,
                   help="m (default: the preset's, 300 gulfstream / 0 generic)")
    p.add_argument("--min-bin-depth", type=float, default=None,
                   help="m (default: the preset's, 20 gulfstream / 0 generic)")
    p.add_argument("--max-error-velocity", type=float, default=None,
                   help="m/s (default: the preset's, 0.15 gulfstream / none generic)")
    p.add_argument("--min-kept-fraction", type=float, default=None,
                   help="refuse (exit 1) a QC keeping less than this share of cells (default 0.1)")
    _add_reader_options(p)
    p.add_argument("--plot-dir", default=None)
    add_force_flag(p, "an existing --out file or figures in --plot-dir")
    add_json_flag(p)
    p.set_defaults(func=_cmd_qc)


def _register_fit(sub) -> None:
    p = sub.add_parser("fit", help="fit the spatio-temporal GP")
    _add_input(p)
    p.add_argument("--train-days", type=float, default=None, help="use only the first N days")
    p.add_argument("--window-days", type=float, default=4.0)
    p.add_argument("--max-iter", type=int, default=150)
    p.add_argument("--model", choices=("speed", "uv"), default="speed",
                   help="uv: one GP per velocity component (reversing flows)")
    p.add_argument("--dt", type=float, default=None,
                   help="resample to this step first, s (gaps longer than --max-gap stay NaN)")
    p.add_argument("--max-gap", type=float, default=None,
                   help="longest gap bridged when resampling, s (default 2 steps)")
    p.add_argument("--depth-range", type=float, nargs=2, default=None, metavar=("ZMIN", "ZMAX"),
                   help="refuse a record whose valid bins do not span this range, m")
    p.add_argument("--site-latitude", type=float, default=None,
                   help="site latitude, degrees north (when the record does not give it)")
    p.add_argument("--kernel", choices=("separable", "two_scale"), default="separable",
                   help="GP kernel (mcttool.ocean.gp.GPSettings.kernel)")
    p.add_argument("--save", default="ocean_gp.json", help="fitted model (JSON)")
    add_force_flag(p, "an existing --save file")
    add_json_flag(p)
    p.set_defaults(func=_cmd_fit)


def _register_forecast(sub) -> None:
    p = sub.add_parser("forecast", help="forecast mean and std from a fitted GP")
    _add_input(p)
    p.add_argument("--model", default="ocean_gp.json", help="GP saved by `mcttool ocean fit`")
    p.add_argument("--t0-hours", type=float, default=None,
                   help="forecast origin, hours since the field start (default: its end)")
    p.add_argument("--horizon-hours", type=float, default=24.0)
    p.add_argument("--dt", type=float, default=None, help="output step, s")
    p.add_argument("--out", default="ocean_forecast.nc")
    p.add_argument("--plot-dir", default=None)
    p.add_argument("--other-record", action="store_true",
                   help="condition on a record other than the one the GP was fitted on (its "
                        "hyperparameters applied to a new record on the same grid)")
    add_force_flag(p, "an existing --out file or figures in --plot-dir")
    add_json_flag(p)
    p.set_defaults(func=_cmd_forecast)
