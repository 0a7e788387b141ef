"""Readers: CF NetCDF, CSV (long or wide), MHKiT/dolfyn ADCP datasets, RDI WinADCP .mat export.

Every reader returns a :class:`~mcttool.ocean.field.CurrentField` in SI units (m/s, m positive
down, UTC). A file whose content does not match its extension, a missing variable, depths given
as height, mm/s passed as m/s or disordered time stamps raise ``ValueError`` with the offending
value; the only repairs are explicit (``repair=True``) and warn with a count of what changed.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from mcttool.ocean.field import CurrentField, repair_time_order

_SPEED_NAMES = ("speed", "sea_water_speed", "current_speed", "U_mag", "spd", "S")
_EAST_NAMES = ("east", "eastward_sea_water_velocity", "u", "vel_east", "E")
_NORTH_NAMES = ("north", "northward_sea_water_velocity", "v", "vel_north", "N")
_DEPTH_NAMES = ("depth", "z", "bin_depth", "range")
_TIME_NAMES = ("time", "t", "datetime")

_NETCDF_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05", b"\x89HDF\r\n\x1a\n")
_MAT5_MAGIC = b"MATLAB 5.0 MAT-file"


def _require_file(path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {path}")
    return path


def _check_magic(path: Path, magics: tuple[bytes, ...], kind: str) -> None:
    head = path.open("rb").read(128)
    if not any(head.startswith(m) or m in head[:128] for m in magics):
        raise ValueError(f"{path} is not a {kind} file (first bytes {head[:8]!r}); "
                         "the extension does not match the content")


def _find(names, candidates, what):
    for c in candidates:
        if c in names:
            return c
    return None


def _standard_name_lookup(ds: xr.Dataset, standard_name: str):
    for name, var in ds.variables.items():
        if var.attrs.get("standard_name") == standard_name:
            return name
    return None


def _to_m_s(values: np.ndarray, units: str | None, name: str) -> np.ndarray:
    u = (units or "m s-1").replace(" ", "").lower()
    if u in ("mm/s", "mms-1", "mmpersec", "millimeter/s"):
        return values / 1000.0
    if u in ("cm/s", "cms-1"):
        return values / 100.0
    if u in ("m/s", "ms-1", "meter/s", "meters/second", "m.s-1"):
        return values
    raise ValueError(f"{name} has units {units!r}; expected m/s, cm/s or mm/s")


def read_netcdf(path, repair: bool = False) -> CurrentField:
    """Read a CF-style NetCDF with dims (time, depth).

    Variables are found by name or CF ``standard_name`` (``sea_water_speed``, eastward/northward
    velocity). Speed is computed from east/north when absent. A ``depth`` coordinate with
    ``positive = "up"`` (height) is converted to depth positive down.

    Parameters
    ----------
    path : str or Path
    repair : bool
        Sort and de-duplicate time stamps (with a warning) instead of raising.
    """
    path = _require_file(path)
    _check_magic(path, _NETCDF_MAGIC, "NetCDF")
    with xr.open_dataset(path, engine="netcdf4") as raw:
        ds = raw.load()
    names = set(ds.variables)
    tname = _find(names, _TIME_NAMES, "time") or _standard_name_lookup(ds, "time")
    zname = _find(names, _DEPTH_NAMES, "depth") or _standard_name_lookup(ds, "depth")
    if tname is None or zname is None:
        raise ValueError(f"{path}: need a time and a depth coordinate; found variables "
                         f"{sorted(names)}")
    sname = (_standard_name_lookup(ds, "sea_water_speed") or _find(names, _SPEED_NAMES, "speed"))
    ename = (_standard_name_lookup(ds, "eastward_sea_water_velocity")
             or _find(names, _EAST_NAMES, "east"))
    nname = (_standard_name_lookup(ds, "northward_sea_water_velocity")
             or _find(names, _NORTH_NAMES, "north"))
    if sname is None and (ename is None or nname is None):
        raise ValueError(f"{path}: no speed variable and no east/north pair; found variables "
                         f"{sorted(names)}")

    def grab(name):
        if name is None:
            return None
        da = ds[name]
        if set(da.dims) != {tname, zname}:
            raise ValueError(f"{path}: variable {name!r} has dims {da.dims}; expected "
                             f"({tname}, {zname})")
        return _to_m_s(np.asarray(da.transpose(tname, zname).values, float),
                       da.attrs.get("units"), name)

    east, north = grab(ename), grab(nname)
    speed = grab(sname) if sname is not None else np.hypot(east, north)
    qc = (np.asarray(ds["qc_mask"].transpose(tname, zname).values) if "qc_mask" in ds else None)
    times = np.asarray(ds[tname].values)
    depths = np.asarray(ds[zname].values, float)
    if ds[zname].attrs.get("positive", "down") == "up":
        warnings.warn(f"{path}: {zname!r} is height (positive up); converted {depths.size} "
                      "values to depth positive down", stacklevel=2)
        depths = -depths
    times, speed, east, north, qc = _orient(times, depths, speed, east, north, qc, repair)
    depths = np.sort(depths)
    attrs = {k: v for k, v in ds.attrs.items()}
    return CurrentField.from_arrays(times, depths, speed, east, north, attrs=attrs, qc_mask=qc)


def _orient(times, depths, speed, east, north, qc, repair):
    """Flip decreasing depth order; optionally repair time order."""
    if depths.size > 1 and np.all(np.diff(depths) < 0):
        flip = slice(None, None, -1)
        speed = speed[:, flip]
        east = None if east is None else east[:, flip]
        north = None if north is None else north[:, flip]
        qc = None if qc is None else qc[:, flip]
    if repair:
        arrays = [a for a in (speed, east, north, qc) if a is not None]
        out = repair_time_order(times, *arrays)
        times = out[0]
        it = iter(out[1:])
        speed = next(it)
        east = None if east is None else next(it)
        north = None if north is None else next(it)
        qc = None if qc is None else next(it)
    return times, speed, east, north, qc


# ------------------------------------------------------------------------------------------ CSV
def read_csv(path, units: str = "m/s", repair: bool = False, attrs: dict | None = None,
             depth_positive: str = "down") -> CurrentField:
    """Read a CSV of current speed, long or wide.

    * long: columns ``time, depth, speed`` (and optionally ``east, north``), one row per cell;
    * wide: a ``time`` column and one column per depth, headers the depth in m (``"50"`` or
      ``"50.0"``); values are speed.

    Times are ISO strings (UTC) or float seconds since 1970. Missing cells are NaN.

    Parameters
    ----------
    path : str or Path
    units : {"m/s", "cm/s", "mm/s"}
        Units of the velocity values.
    repair : bool
        Sort and de-duplicate time stamps with a warning (long format: duplicate
        ``(time, depth)`` rows always raise).
    attrs : dict, optional
        Global attributes for the field.
    depth_positive : {"down", "up"}
        "up" means the depth column is height (negative below the surface) and is negated.
    """
    import pandas as pd

    path = _require_file(path)
    head = path.open("rb").read(2048)
    if b"\x00" in head or any(head.startswith(m) for m in _NETCDF_MAGIC + (_MAT5_MAGIC,)):
        raise ValueError(f"{path} is not a text CSV file (binary content); the extension does "
                         "not match the content")
    if depth_positive not in ("down", "up"):
        raise ValueError(f"depth_positive {depth_positive!r} must be 'down' or 'up'")
    df = pd.read_csv(path)
    cols = {c.strip().lower(): c for c in df.columns}
    tcol = next((cols[c] for c in _TIME_NAMES if c in cols), None)
    if tcol is None:
        raise ValueError(f"{path}: no time column (one of {_TIME_NAMES}); columns "
                         f"{list(df.columns)}")

    def parse_times(series):
        if pd.api.types.is_numeric_dtype(series.dtype):
            return series.to_numpy(float)
        t = pd.to_datetime(series, utc=True, errors="coerce")
        if t.isna().any():
            bad = series[t.isna()].iloc[0]
            raise ValueError(f"{path}: time {bad!r} is not a date/time "
                             f"({int(t.isna().sum())} unparsable)")
        return t.dt.tz_localize(None).to_numpy("datetime64[ns]")

    sign = -1.0 if depth_positive == "up" else 1.0
    if "depth" in cols:
        scol = next((cols[c] for c in ("speed", "sea_water_speed", "current_speed") if c in cols),
                    None)
        ecol, ncol = cols.get("east"), cols.get("north")
        if scol is None and (ecol is None or ncol is None):
            raise ValueError(f"{path}: long CSV needs a speed column or east and north; columns "
                             f"{list(df.columns)}")
        df["_t"] = list(parse_times(df[tcol]))
        df["_z"] = sign * df[cols["depth"]].astype(float)
        dup = df.duplicated(["_t", "_z"])
        if dup.any():
            r = df[dup].iloc[0]
            raise ValueError(f"{path}: {int(dup.sum())} duplicate (time, depth) rows, first "
                             f"({r[tcol]}, {r[cols['depth']]})")
        out = {}
        for key, col in (("speed", scol), ("east", ecol), ("north", ncol)):
            if col is not None:
                wide = df.pivot(index="_t", columns="_z", values=col).sort_index(axis=1)
                out[key] = wide
        ref = next(iter(out.values()))
        times = np.asarray(ref.index.values)
        depths = np.asarray(ref.columns.values, float)
        arrays = {k: _to_m_s(v.to_numpy(float), units, k) for k, v in out.items()}
        order_ok = True
    else:
        zcols = [c for c in df.columns if c != tcol]
        try:
            depths = sign * np.array([float(str(c).strip().rstrip("m")) for c in zcols])
        except ValueError:
            raise ValueError(f"{path}: wide CSV columns after time must be depths in m; got "
                             f"{zcols[:5]}") from None
        times = parse_times(df[tcol])
        arrays = {"speed": _to_m_s(df[zcols].to_numpy(float), units, "speed")}
        order_ok = False
    speed = arrays.get("speed")
    east, north = arrays.get("east"), arrays.get("north")
    if speed is None:
        speed = np.hypot(east, north)
    if not order_ok or repair:
        times, speed, east, north, _ = _orient(times, depths, speed, east, north, None, repair)
    idx = np.argsort(depths)
    speed = speed[:, idx]
    east = None if east is None else east[:, idx]
    north = None if north is None else north[:, idx]
    return CurrentField.from_arrays(times, depths[idx], speed, east, north,
                                    attrs={"source": str(path), **(attrs or {})})


# ------------------------------------------------------------------------------ WinADCP export
WINADCP_UTC_OFFSET_H = 5.0   # fact sheet §9.4: the reference code adds 5 h to local time


def read_winadcp_mat(path, utc_offset_h: float = WINADCP_UTC_OFFSET_H,
                     repair: bool = False) -> CurrentField:
    """Read an RDI WinADCP MATLAB export (fact sheet §9.4), in mm/s, into SI units.

    Bin depth (positive down, bin 1 deepest for the up-looking bottom-mounted ADCP) is
    ``median(AnDepthmm) / 1000 - RDIBin1Mid - (k - 1) RDIBinSize``. Times ``SerYear`` (2-digit)
    ``SerMon SerDay SerHour SerMin [SerSec]`` are local; ``utc_offset_h`` is added.

    The raw QC inputs travel with the field for :func:`mcttool.ocean.qc.quality_control`:
    ``up`` (m/s, positive up), ``error_velocity`` (``SerErmmpersec``), ``corr`` (beam, time,
    depth; ``SerC1cnt..SerC4cnt``), ``percent_good`` (``SerPG4``), ``echo`` (``SerEAAcnt``),
    ``instrument_depth`` (time, m), ``bin`` (bin number per depth).

    Parameters
    ----------
    path : str or Path
    utc_offset_h : float, h
    repair : bool
        Sort and de-duplicate ensembles by time with a warning.
    """
    from scipy.io import loadmat

    path = _require_file(path)
    head = path.open("rb").read(128)
    if head.startswith(b"\x89HDF"):
        raise ValueError(f"{path} is a MATLAB v7.3 (HDF5) file; save the export with "
                         "-v7 or older")
    if not head.startswith(_MAT5_MAGIC[:6]):
        raise ValueError(f"{path} is not a MATLAB .mat file (first bytes {head[:8]!r})")
    m = loadmat(path, squeeze_me=False)
    need = ["SerEmmpersec", "SerNmmpersec", "RDIBin1Mid", "RDIBinSize", "SerYear", "SerMon",
            "SerDay", "SerHour", "SerMin"]
    missing = [k for k in need if k not in m]
    if missing:
        raise ValueError(f"{path}: WinADCP export lacks {missing} (has "
                         f"{sorted(k for k in m if not k.startswith('__'))})")
    east = np.asarray(m["SerEmmpersec"], float) / 1000.0
    north = np.asarray(m["SerNmmpersec"], float) / 1000.0
    n_ens, n_bins = east.shape
    if "SerMagmmpersec" in m:
        speed = np.asarray(m["SerMagmmpersec"], float) / 1000.0
    else:
        speed = np.hypot(east, north)
    # WinADCP writes -32768 for bad values.
    for arr in (east, north, speed):
        arr[np.isclose(arr, -32.768)] = np.nan

    def col(name):
        return np.asarray(m[name], float).reshape(-1)

    year = col("SerYear")
    year = np.where(year < 100, year + 2000, year)
    sec = col("SerSec") if "SerSec" in m else np.zeros(n_ens)
    if "SerHund" in m:
        sec = sec + col("SerHund") / 100.0
    base = np.array([np.datetime64(f"{int(y):04d}-{int(mo):02d}-{int(d):02d}")
                     for y, mo, d in zip(year, col("SerMon"), col("SerDay"))], "datetime64[ns]")
    offs = (col("SerHour") * 3600 + col("SerMin") * 60 + sec + utc_offset_h * 3600) * 1e9
    times = base + offs.astype("int64").astype("timedelta64[ns]")
    if "AnDepthmm" in m:
        inst_depth = col("AnDepthmm") / 1000.0
        z_inst = float(np.nanmedian(inst_depth))
    else:
        raise ValueError(f"{path}: WinADCP export lacks AnDepthmm, needed for bin depths "
                         "(depth = instrument depth - range)")
    k = np.arange(1, n_bins + 1)
    bin_depth = z_inst - float(col("RDIBin1Mid")[0]) - (k - 1) * float(col("RDIBinSize")[0])
    extra = {}
    if "SerVmmpersec" in m:
        extra["up"] = np.asarray(m["SerVmmpersec"], float) / 1000.0
    if "SerErmmpersec" in m:
        extra["error_velocity"] = np.asarray(m["SerErmmpersec"], float) / 1000.0
    corr = [np.asarray(m[f"SerC{b}cnt"], float) for b in range(1, 5) if f"SerC{b}cnt" in m]
    if "SerPG4" in m:
        extra["percent_good"] = np.asarray(m["SerPG4"], float)
    if "SerEAAcnt" in m:
        extra["echo"] = np.asarray(m["SerEAAcnt"], float)
    return _adcp_field(times, bin_depth, speed, east, north, extra, corr, inst_depth, k,
                       {"source": str(path), "instrument": "RDI ADCP (WinADCP export)",
                        "orientation": "up", "utc_offset_added_h": float(utc_offset_h)},
                       repair)


def _adcp_field(times, bin_depth, speed, east, north, extra, corr, inst_depth, bins, attrs,
                repair):
    """Assemble an ADCP field (depth ascending) with its raw QC variables; warn on dropped bins."""
    above = bin_depth < 0
    if np.any(above):
        warnings.warn(f"{int(above.sum())} bin(s) lie above the sea surface (depth "
                      f"{bin_depth[above].min():.1f}..{bin_depth[above].max():.1f} m) and are "
                      "left out", stacklevel=3)
    keep = np.flatnonzero(~above)
    order = keep[np.argsort(bin_depth[keep])]
    if repair:
        idx = np.argsort(times, kind="stable")
        t_sorted = times[idx]
        uniq = np.ones(idx.size, bool)
        uniq[1:] = t_sorted[1:] != t_sorted[:-1]
        tidx = idx[uniq]
        if np.any(idx != np.arange(idx.size)) or not uniq.all():
            warnings.warn(f"repair: reordered {int(np.sum(idx != np.arange(idx.size)))} "
                          f"ensemble(s), dropped {int(np.sum(~uniq))} duplicate time stamp(s)",
                          stacklevel=3)
    else:
        tidx = np.arange(times.size)
    sel = np.ix_(tidx, order)
    # The QC needs the raw values, so speeds are range-checked there and not here; the mm/s
    # conversion already happened.
    field = CurrentField.from_arrays(times[tidx], bin_depth[order],
                                     np.where(speed[sel] < 0, np.nan, speed[sel]),
                                     east[sel], north[sel], attrs=attrs)
    ds = field.ds
    for name, arr in extra.items():
        ds[name] = (("time", "depth"), arr[sel])
    if corr:
        ds["corr"] = (("beam", "time", "depth"), np.stack([c[sel] for c in corr]))
    if inst_depth is not None:
        ds["instrument_depth"] = (("time",), np.asarray(inst_depth, float)[tidx])
        ds["instrument_depth"].attrs.update({"units": "m", "positive": "down"})
    ds = ds.assign_coords(bin=("depth", np.asarray(bins)[order]))
    n_neg = int(np.sum(speed[sel] < 0))
    if n_neg:
        warnings.warn(f"{n_neg} negative speed value(s) set to NaN (speed is a magnitude)",
                      stacklevel=3)
    return CurrentField(ds)


# ---------------------------------------------------------------------------- MHKiT / dolfyn
def _import_dolfyn():
    try:
        import mhkit.dolfyn as dolfyn
    except ImportError:
        try:
            import dolfyn  # type: ignore[no-redef]
        except ImportError:
            raise ImportError("reading ADCP instrument files needs MHKiT's dolfyn: "
                              "pip install 'mcttool[adcp]'") from None
    return dolfyn


def read_dolfyn(source, instrument_depth: float | None = None, repair: bool = False) -> CurrentField:
    """Read an ADCP dataset in MHKiT/dolfyn layout (``vel(dir, range, time)``).

    Parameters
    ----------
    source : xarray.Dataset or path
        A dataset from ``mhkit.dolfyn.read``/``load``, a dolfyn NetCDF, or a raw instrument file
        (RDI ``.000``/``.pd0``, Nortek ``.ad2cp``...) read with ``mhkit.dolfyn.read``.
    instrument_depth : float, m, optional
        Depth of the transducer (positive down); default the dataset's ``depth`` (pressure)
        median. An up-looking bottom-mounted ADCP at 400 m is the paper's case.
    repair : bool
        Sort and de-duplicate time stamps with a warning.

    Returns
    -------
    CurrentField
        ENU velocities (rotated to ``earth`` first if needed), bin depth = instrument depth
        -/+ range for an up/down-looking instrument, with ``error_velocity``, ``corr``,
        ``percent_good``, ``echo`` for QC when present.
    """
    if isinstance(source, xr.Dataset):
        ds = source.copy()
    else:
        path = _require_file(source)
        dolfyn = _import_dolfyn()
        # dolfyn prints progress on stdout; keep stdout for results (one JSON object).
        with contextlib.redirect_stdout(sys.stderr):
            if path.suffix.lower() == ".nc":
                _check_magic(path, _NETCDF_MAGIC, "NetCDF")
                ds = dolfyn.load(str(path))
            else:
                ds = dolfyn.read(str(path))
    if "vel" not in ds or "range" not in ds.dims:
        raise ValueError(f"dataset is not in dolfyn ADCP layout: needs vel(dir, range, time); "
                         f"has {sorted(ds.data_vars)}")
    if ds.attrs.get("coord_sys", "earth") != "earth":
        dolfyn = _import_dolfyn()
        ds = ds.copy(deep=True)
        dolfyn.rotate2(ds, "earth", inplace=True)
    dirs = [str(d) for d in ds["dir"].values]
    if "E" not in dirs or "N" not in dirs:
        raise ValueError(f"velocity directions {dirs} lack E and N after rotation to earth")
    vel = ds["vel"].transpose("dir", "time", "range").values.astype(float)
    east, north = vel[dirs.index("E")], vel[dirs.index("N")]
    if instrument_depth is None:
        if "depth" not in ds:
            raise ValueError("dataset has no instrument 'depth'; pass instrument_depth (m)")
        inst = np.asarray(ds["depth"].values, float)
        z_inst = float(np.nanmedian(inst))
    else:
        if not (np.isfinite(instrument_depth) and 0 <= instrument_depth <= 11000):
            raise ValueError(f"instrument_depth {instrument_depth} m must be within 0..11000 m")
        z_inst = float(instrument_depth)
        inst = np.full(ds.sizes["time"], z_inst)
    rng = np.asarray(ds["range"].values, float)
    orient = str(ds.attrs.get("orientation", "up")).lower()
    bin_depth = z_inst - rng if orient == "up" else z_inst + rng
    extra = {}
    up_name = next((d for d in dirs if d.startswith("U")), None)
    if up_name:
        extra["up"] = vel[dirs.index(up_name)]
    if "err" in dirs:
        extra["error_velocity"] = vel[dirs.index("err")]
    corr = []
    if "corr" in ds:
        corr = list(ds["corr"].transpose("beam", "time", "range").values.astype(float))
    if "prcnt_gd" in ds:
        # dolfyn keeps RDI percent-good per beam slot; slot 4 is "4-beam solutions" in earth
        # coordinates, the PG4 of the WinADCP export.
        pg = ds["prcnt_gd"].transpose("beam", "time", "range").values.astype(float)
        extra["percent_good"] = pg[-1]
    if "amp" in ds:
        extra["echo"] = ds["amp"].transpose("beam", "time", "range").values.astype(float).mean(0)
    times = np.asarray(ds["time"].values)
    if not np.issubdtype(times.dtype, np.datetime64):
        raise ValueError(f"dolfyn time has dtype {times.dtype}; expected datetime64")
    speed = np.hypot(east, north)
    bins = np.arange(1, rng.size + 1)
    attrs = {"source": "mhkit.dolfyn", "instrument": str(ds.attrs.get("inst_make", "")) + " "
             + str(ds.attrs.get("inst_model", "")), "orientation": orient,
             "instrument_depth_m": z_inst}
    return _adcp_field(times, bin_depth, speed, east, north, extra, corr, inst, bins, attrs,
                       repair)


def read_any(path, **kwargs) -> CurrentField:
    """Dispatch on the extension: ``.nc`` (CF or dolfyn), ``.csv``, ``.mat``, instrument files."""
    path = _require_file(path)
    ext = path.suffix.lower()
    if ext == ".nc":
        _check_magic(path, _NETCDF_MAGIC, "NetCDF")
        with xr.open_dataset(path, engine="netcdf4") as probe:
            is_dolfyn = "vel" in probe and "range" in probe.dims
        return read_dolfyn(path, **kwargs) if is_dolfyn else read_netcdf(path, **kwargs)
    if ext == ".csv":
        return read_csv(path, **kwargs)
    if ext == ".mat":
        return read_winadcp_mat(path, **kwargs)
    if ext in (".000", ".pd0", ".ad2cp", ".wpr", ".vec"):
        return read_dolfyn(path, **kwargs)
    raise ValueError(f"{path}: unknown extension {ext!r}; expected .nc, .csv, .mat or an ADCP "
                     "instrument file (.000, .pd0, .ad2cp)")
