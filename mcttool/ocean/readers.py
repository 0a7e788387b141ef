"""Readers: CF NetCDF, CSV (long or wide), MHKiT/dolfyn ADCP datasets, RDI WinADCP .mat export.

Every reader returns a :class:`~mcttool.ocean.field.CurrentField` in SI units (m/s, m positive
down, UTC). A file whose content does not match its extension, a missing variable, depths given
as height, mm/s passed as m/s or disordered time stamps raise ``ValueError`` with the offending
value; the only repairs are explicit (``repair=True``) and warn with a count of what changed.
"""

from __future__ import annotations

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


#: Depth units of a NetCDF depth coordinate, m per unit (no ``units`` attribute: m).
_NETCDF_DEPTH_UNITS = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
                       "ft": 0.3048, "feet": 0.3048, "foot": 0.3048}


def _depth_scale(units, name: str, path) -> float:
    """m per unit of a depth coordinate's ``units`` attribute (None: m)."""
    if units is None:
        return 1.0
    scale = _NETCDF_DEPTH_UNITS.get(str(units).strip().lower())
    if scale is None:
        raise ValueError(f"{path}: depth coordinate {name!r} has units {units!r}; expected "
                         f"one of {sorted(_NETCDF_DEPTH_UNITS)}")
    return scale


def read_netcdf(path, repair: bool = False, site_latitude: float | None = None) -> CurrentField:
    """Read a CF-style NetCDF with dims (time, depth).

    Variables are found by name or CF ``standard_name`` (``sea_water_speed``, eastward/northward
    velocity). Speed is computed from east/north when absent. A ``depth`` coordinate with
    ``positive = "up"`` (height) is converted to depth positive down, one in ``ft`` to m.

    Parameters
    ----------
    path : str or Path
    repair : bool
        Sort and de-duplicate time stamps (with a warning) instead of raising.
    site_latitude : float, degrees north, optional
        Default the file's ``site_latitude`` (or ``latitude``/``lat``) attribute.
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
    depths = np.asarray(ds[zname].values, float) * _depth_scale(ds[zname].attrs.get("units"),
                                                                 zname, path)
    if ds[zname].attrs.get("positive", "down") == "up":
        warnings.warn(f"{path}: {zname!r} is height (positive up); converted {depths.size} "
                      "values to depth positive down", stacklevel=2)
        depths = -depths
    times, speed, east, north, qc = _orient(times, depths, speed, east, north, qc, repair)
    depths = np.sort(depths)
    attrs = {k: v for k, v in ds.attrs.items()}
    found = next((attrs[k] for k in ("site_latitude", "latitude", "lat") if k in attrs), None)
    attrs.update(site_attrs(site_latitude, None if found is None else float(found), str(path)))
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


# ------------------------------------------------------------------------------ site position
def site_attrs(latitude: float | None, found: float | None = None, where: str = "") -> dict:
    """``site_latitude`` for a field: the one given, else the record's, else NaN with a warning.

    A record that does not say where it was taken must not inherit another site's latitude:
    the GP's inertial period depends on it (:func:`mcttool.ocean.coverage.check_site_latitude`
    refuses NaN).
    """
    if latitude is not None:
        if not (np.isfinite(latitude) and -90 <= latitude <= 90):
            raise ValueError(f"site latitude {latitude}° must be within -90..90°")
        return {"site_latitude": float(latitude)}
    if found is not None and np.isfinite(found):
        return {"site_latitude": float(found)}
    warnings.warn(f"{where}: the record gives no site latitude; left unknown (NaN). Pass "
                  "site_latitude (--site-latitude DEG) before fitting the GP", stacklevel=3)
    return {"site_latitude": float("nan")}


# ------------------------------------------------------------------------------------------ CSV
_LENGTH_UNITS = {"m": 1.0, "ft": 0.3048, "feet": 0.3048, "foot": 0.3048}   # 1 ft = 0.3048 m
_VELOCITY_ALIASES = {"kn": ("kn", "knot", "knots", "kt", "kts"),
                     "ft/s": ("ft/s", "fts-1", "ft/sec")}


def _velocity_to_m_s(values: np.ndarray, units: str, name: str) -> np.ndarray:
    """m/s from m/s, cm/s, mm/s, knots (1852 m / 3600 s) or ft/s (0.3048 m/s)."""
    u = units.replace(" ", "").lower()
    if u in _VELOCITY_ALIASES["kn"]:
        return values * 1852.0 / 3600.0
    if u in _VELOCITY_ALIASES["ft/s"]:
        return values * 0.3048
    return _to_m_s(values, units, name)


def _header_unit(col: str) -> tuple[str, str | None]:
    """``"depth [ft]"``, ``"depth (ft)"`` -> ("depth", "ft"); no unit -> (name, None)."""
    c = col.strip()
    for a, b in (("[", "]"), ("(", ")")):
        if c.endswith(b) and a in c:
            return c[:c.rindex(a)].strip().lower(), c[c.rindex(a) + 1:-1].strip()
    return c.lower(), None


def _declared(arg: str | None, header: str | None, what: str, default: str) -> str:
    if arg is not None and header is not None and arg.lower() != header.lower():
        raise ValueError(f"{what} units {arg!r} contradict the column header's {header!r}")
    return arg or header or default


def _parse_times(series, path):
    import pandas as pd
    if pd.api.types.is_numeric_dtype(series.dtype):
        return series.to_numpy(float)
    t = pd.to_datetime(series, utc=True, errors="coerce")
    if t.isna().any():
        bad = series[t.isna()].iloc[0]
        raise ValueError(f"{path}: time {bad!r} is not a date/time "
                         f"({int(t.isna().sum())} unparsable)")
    return t.dt.tz_localize(None).to_numpy("datetime64[ns]")


def _csv_long(df, cols, units, path, tcol, zscale):
    """Long CSV: one row per (time, depth) cell -> times, depths, {speed, east, north}."""
    scol = next((cols[c] for c in ("speed", "sea_water_speed", "current_speed") if c in cols),
                None)
    ecol, ncol = cols.get("east"), cols.get("north")
    if scol is None and (ecol is None or ncol is None):
        raise ValueError(f"{path}: long CSV needs a speed column or east and north; columns "
                         f"{list(df.columns)}")
    df["_t"] = list(_parse_times(df[tcol], path))
    df["_z"] = zscale * df[cols["depth"]].astype(float)
    dup = df.duplicated(["_t", "_z"])
    if dup.any():
        r = df[dup].iloc[0]
        raise ValueError(f"{path}: {int(dup.sum())} duplicate (time, depth) rows, first "
                         f"({r[tcol]}, {r[cols['depth']]})")
    out = {key: df.pivot(index="_t", columns="_z", values=col).sort_index(axis=1)
           for key, col in (("speed", scol), ("east", ecol), ("north", ncol)) if col is not None}
    ref = next(iter(out.values()))
    arrays = {k: _velocity_to_m_s(v.to_numpy(float), units, k) for k, v in out.items()}
    return np.asarray(ref.index.values), np.asarray(ref.columns.values, float), arrays


def _csv_wide(df, units, path, tcol, zscale):
    """Wide CSV: a time column and one speed column per depth (header = the depth)."""
    zcols = [c for c in df.columns if c != tcol]
    try:
        depths = zscale * np.array([float(str(c).strip().rstrip("m")) for c in zcols])
    except ValueError:
        raise ValueError(f"{path}: wide CSV columns after time must be depths; got "
                         f"{zcols[:5]}") from None
    speed = _velocity_to_m_s(df[zcols].to_numpy(float), units, "speed")
    return _parse_times(df[tcol], path), depths, {"speed": speed}


def read_csv(path, units: str | None = None, repair: bool = False, attrs: dict | None = None,
             depth_positive: str = "down", depth_units: str | None = None,
             site_latitude: float | None = None) -> CurrentField:
    """Read a CSV of current speed, long or wide.

    * long: columns ``time, depth, speed`` (and optionally ``east, north``), one row per cell;
    * wide: a ``time`` column and one column per depth, headers the depth (``"50"``); values
      are speed.

    Units are declared, by argument or in the header (``depth [ft]``, ``speed (cm/s)``); a
    header and an argument that disagree raise. Times are ISO strings (UTC) or float seconds
    since 1970. Missing cells are NaN.

    Parameters
    ----------
    path : str or Path
    units : {"m/s", "cm/s", "mm/s", "kn", "ft/s"}, optional
        Velocity units (default the header's, else m/s).
    repair : bool
        Sort and de-duplicate time stamps with a warning (long format: duplicate
        ``(time, depth)`` rows always raise).
    attrs : dict, optional
        Global attributes for the field.
    depth_positive : {"down", "up"}
        "up" means the depth column is height (negative below the surface) and is negated.
    depth_units : {"m", "ft"}, optional
        Depth units (default the header's, else m).
    site_latitude : float, degrees north, optional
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
    parsed = {c: _header_unit(str(c)) for c in df.columns}
    cols = {name: c for c, (name, _) in parsed.items()}
    tcol = next((cols[c] for c in _TIME_NAMES if c in cols), None)
    if tcol is None:
        raise ValueError(f"{path}: no time column (one of {_TIME_NAMES}); columns "
                         f"{list(df.columns)}")
    vel_header = next((u for c, (n, u) in parsed.items() if n in ("speed", "east", "north")
                       and u), None)
    units = _declared(units, vel_header, "velocity", "m/s")
    z_header = parsed[cols["depth"]][1] if "depth" in cols else None
    depth_units = _declared(depth_units, z_header, "depth", "m")
    if depth_units.lower() not in _LENGTH_UNITS:
        raise ValueError(f"depth units {depth_units!r} must be one of {sorted(_LENGTH_UNITS)}")
    zscale = (-1.0 if depth_positive == "up" else 1.0) * _LENGTH_UNITS[depth_units.lower()]
    if "depth" in cols:
        times, depths, arrays = _csv_long(df, cols, units, path, tcol, zscale)
    else:
        times, depths, arrays = _csv_wide(df, units, path, tcol, zscale)
    speed, east, north = arrays.get("speed"), arrays.get("east"), arrays.get("north")
    if speed is None:
        speed = np.hypot(east, north)
    times, speed, east, north, _ = _orient(times, depths, speed, east, north, None, repair)
    idx = np.argsort(depths)
    pick = (lambda a: None if a is None else a[:, idx])
    meta = {"source": str(path), "velocity_units_read": units, "depth_units_read": depth_units,
            **site_attrs(site_latitude, (attrs or {}).get("site_latitude"), str(path)),
            **{k: v for k, v in (attrs or {}).items() if k != "site_latitude"}}
    return CurrentField.from_arrays(times, depths[idx], speed[:, idx], pick(east), pick(north),
                                    attrs=meta)


# ------------------------------------------------------------------------------ WinADCP export
WINADCP_UTC_OFFSET_H = 5.0   # fact sheet §9.4: the reference code adds 5 h to local time
_WINADCP_NEED = ["SerEmmpersec", "SerNmmpersec", "RDIBin1Mid", "RDIBinSize", "SerYear", "SerMon",
                 "SerDay", "SerHour", "SerMin"]


def _load_winadcp(path: Path) -> dict:
    from scipy.io import loadmat
    head = path.open("rb").read(128)
    if head.startswith(b"\x89HDF"):
        raise ValueError(f"{path} is a MATLAB v7.3 (HDF5) file; save the export with "
                         "-v7 or older")
    if not head.startswith(_MAT5_MAGIC[:6]):
        raise ValueError(f"{path} is not a MATLAB .mat file (first bytes {head[:8]!r})")
    m = loadmat(path, squeeze_me=False)
    missing = [k for k in _WINADCP_NEED if k not in m]
    if missing:
        raise ValueError(f"{path}: WinADCP export lacks {missing} (has "
                         f"{sorted(k for k in m if not k.startswith('__'))})")
    if "AnDepthmm" not in m:
        raise ValueError(f"{path}: WinADCP export lacks AnDepthmm, needed for bin depths "
                         "(depth = instrument depth - range)")
    return m


def _winadcp_times(m: dict, utc_offset_h: float) -> np.ndarray:
    def col(name):
        return np.asarray(m[name], float).reshape(-1)
    year = col("SerYear")
    year = np.where(year < 100, year + 2000, year)
    sec = col("SerSec") if "SerSec" in m else np.zeros(year.size)
    if "SerHund" in m:
        sec = sec + col("SerHund") / 100.0
    base = np.array([np.datetime64(f"{int(y):04d}-{int(mo):02d}-{int(d):02d}")
                     for y, mo, d in zip(year, col("SerMon"), col("SerDay"))], "datetime64[ns]")
    offs = (col("SerHour") * 3600 + col("SerMin") * 60 + sec + utc_offset_h * 3600) * 1e9
    return base + offs.astype("int64").astype("timedelta64[ns]")


def _winadcp_qc_inputs(m: dict) -> dict:
    extra = {}
    if "SerVmmpersec" in m:
        extra["up"] = np.asarray(m["SerVmmpersec"], float) / 1000.0
    if "SerErmmpersec" in m:
        extra["error_velocity"] = np.asarray(m["SerErmmpersec"], float) / 1000.0
    corr = [np.asarray(m[f"SerC{b}cnt"], float) for b in range(1, 5) if f"SerC{b}cnt" in m]
    if corr:
        extra["corr"] = np.stack(corr)
    if "SerPG4" in m:
        extra["percent_good"] = np.asarray(m["SerPG4"], float)
    if "SerEAAcnt" in m:
        extra["echo"] = np.asarray(m["SerEAAcnt"], float)
    return extra


def read_winadcp_mat(path, utc_offset_h: float = WINADCP_UTC_OFFSET_H, repair: bool = False,
                     site_latitude: float | None = None) -> CurrentField:
    """Read an RDI WinADCP MATLAB export (fact sheet §9.4), in mm/s, into SI units.

    Bin depth (positive down, bin 1 deepest for the up-looking bottom-mounted ADCP) is
    ``median(AnDepthmm) / 1000 - RDIBin1Mid - (k - 1) RDIBinSize``. Times ``SerYear`` (2-digit)
    ``SerMon SerDay SerHour SerMin [SerSec]`` are local; ``utc_offset_h`` is added.

    The raw QC inputs travel with the field for :func:`mcttool.ocean.qc.quality_control`:
    ``up`` (m/s, positive up), ``error_velocity`` (``SerErmmpersec``), ``corr`` (beam, time,
    depth; ``SerC1cnt..SerC4cnt``, RDI counts), ``percent_good`` (``SerPG4``), ``echo``
    (``SerEAAcnt``, counts), ``instrument_depth`` (time, m), ``bin`` (bin number per depth).

    Parameters
    ----------
    path : str or Path
    utc_offset_h : float, h
    repair : bool
        Sort and de-duplicate ensembles by time with a warning.
    site_latitude : float, degrees north, optional
        The export carries no position.
    """
    path = _require_file(path)
    m = _load_winadcp(path)
    east = np.asarray(m["SerEmmpersec"], float) / 1000.0
    north = np.asarray(m["SerNmmpersec"], float) / 1000.0
    n_bins = east.shape[1]
    for arr in (east, north):              # WinADCP writes -32768 for bad values
        arr[np.isclose(arr, -32.768)] = np.nan
    if "SerMagmmpersec" in m:
        speed = np.asarray(m["SerMagmmpersec"], float) / 1000.0
        speed[np.isclose(speed, -32.768)] = np.nan
    else:                                  # after the markers: no magnitude of a marker
        speed = np.hypot(east, north)
    inst_depth = np.asarray(m["AnDepthmm"], float).reshape(-1) / 1000.0
    k = np.arange(1, n_bins + 1)
    bin1 = float(np.asarray(m["RDIBin1Mid"]).reshape(-1)[0])
    cell = float(np.asarray(m["RDIBinSize"]).reshape(-1)[0])
    bin_depth = float(np.nanmedian(inst_depth)) - bin1 - (k - 1) * cell
    attrs = {"source": str(path), "instrument": "RDI ADCP (WinADCP export)",
             "inst_make": "trdi", "orientation": "up", "orientation_source": "WinADCP export "
             "(up-looking by the reference processing, fact sheet §9.4)",
             "utc_offset_added_h": float(utc_offset_h), "cell_size_m": cell,
             "corr_units": "counts", "echo_units": "counts", "coord_sys_recorded": "earth",
             "instrument_depth_m": float(np.nanmedian(inst_depth)),
             "instrument_depth_source": "AnDepthmm", "reader": "winadcp",
             **site_attrs(site_latitude, None, str(path))}
    return _adcp_field(_winadcp_times(m, utc_offset_h), bin_depth, speed, east, north,
                       _winadcp_qc_inputs(m), inst_depth, k, attrs, repair)


def _time_index(times: np.ndarray, repair: bool) -> np.ndarray:
    """Ensemble order: as recorded, or sorted and de-duplicated (with a warning) on repair."""
    if not repair:
        return np.arange(times.size)
    idx = np.argsort(times, kind="stable")
    t_sorted = times[idx]
    uniq = np.ones(idx.size, bool)
    uniq[1:] = t_sorted[1:] != t_sorted[:-1]
    if np.any(idx != np.arange(idx.size)) or not uniq.all():
        warnings.warn(f"repair: reordered {int(np.sum(idx != np.arange(idx.size)))} "
                      f"ensemble(s), dropped {int(np.sum(~uniq))} duplicate time stamp(s)",
                      stacklevel=4)
    return idx[uniq]


def _adcp_field(times, bin_depth, speed, east, north, extra, inst_depth, bins, attrs,
                repair):
    """Assemble a raw ADCP field (depth ascending) with its QC variables; drop bins in air.

    Speeds are not range-checked here: :func:`mcttool.ocean.qc.quality_control` checks
    plausibility after its rules, so one bad cell does not reject the record.
    """
    above = bin_depth < 0
    if np.all(above):
        raise ValueError(f"all {bin_depth.size} bins lie above the sea surface (transducer at "
                         f"{attrs.get('instrument_depth_m', float('nan')):.2f} m "
                         f"({attrs.get('instrument_depth_source', '?')}) looking "
                         f"{attrs.get('orientation')}, bins {-bin_depth.max():.1f}.."
                         f"{-bin_depth.min():.1f} m above the surface); pass --instrument-depth "
                         "if the depth is wrong")
    if np.any(above):
        warnings.warn(f"{int(above.sum())} bin(s) lie above the sea surface (depth "
                      f"{bin_depth[above].min():.1f}..{bin_depth[above].max():.1f} m) and are "
                      "left out", stacklevel=3)
    keep = np.flatnonzero(~above)
    order = keep[np.argsort(bin_depth[keep])]
    tidx = _time_index(times, repair)
    sel = np.ix_(tidx, order)
    n_neg = int(np.sum(speed[sel] < 0))
    if n_neg:
        warnings.warn(f"{n_neg} negative speed value(s) set to NaN (speed is a magnitude)",
                      stacklevel=3)
    field = CurrentField.from_arrays(times[tidx], bin_depth[order],
                                     np.where(speed[sel] < 0, np.nan, speed[sel]),
                                     east[sel], north[sel], attrs=attrs, check_speed=False)
    ds = field.ds
    for name, arr in extra.items():
        if arr.ndim == 3:
            ds[name] = (("beam", "time", "depth"), arr[(slice(None),) + sel])
        else:
            ds[name] = (("time", "depth"), arr[sel])
    if inst_depth is not None:
        ds["instrument_depth"] = (("time",), np.asarray(inst_depth, float)[tidx])
        ds["instrument_depth"].attrs.update({"units": "m", "positive": "down"})
    ds = ds.assign_coords(bin=("depth", np.asarray(bins)[order]))
    return CurrentField(ds, check_speed=False)


# ---------------------------------------------------------------------------- MHKiT / dolfyn
def read_dolfyn(source, instrument_depth: float | None = None, repair: bool = False,
                site_latitude: float | None = None, profile: str = "auto") -> CurrentField:
    """Read an ADCP record with MHKiT's dolfyn into a raw field for quality control.

    The instrument conventions (orientation, transducer depth, earth coordinates, bottom
    track, units of the QC inputs) are settled by :func:`mcttool.ocean.instruments.prepare`;
    what it did is in the field's ``ingest_notes`` attribute.

    Parameters
    ----------
    source : xarray.Dataset or path
        A dataset from ``mhkit.dolfyn.read``/``load``, a dolfyn NetCDF, or a raw instrument file
        (RDI ``.000``/``.pd0``, Nortek ``.ad2cp``/``.wpr``) read with ``mhkit.dolfyn.read``.
    instrument_depth : float, m, optional
        Transducer depth, positive down; default the record's depth (pressure) while deployed.
    repair : bool
        Sort and de-duplicate time stamps with a warning.
    site_latitude : float, degrees north, optional
        Default the record's position (dolfyn ``latlon``, e.g. from a ``.userdata.json``).
    profile : {"auto", "burst", "avg"}
        Which profile of a dual-profile Nortek record.

    Returns
    -------
    CurrentField
        ENU velocities, bin depth = transducer depth -/+ range looking up/down, with
        ``error_velocity``, ``corr``, ``percent_good`` or ``percent_good_beam``, ``echo`` and
        ``instrument_depth`` (NaN while not deployed) for QC when present.
    """
    from mcttool.ocean import instruments
    if isinstance(source, xr.Dataset):
        ds, where = source.copy(), "dataset"
    else:
        path = _require_file(source)
        if path.suffix.lower() == ".nc":
            _check_magic(path, _NETCDF_MAGIC, "NetCDF")
        ds, where = instruments.load_dataset(path), str(path)
    rec = instruments.prepare(ds, instrument_depth, profile)
    attrs = {k: v for k, v in rec.attrs.items() if k not in ("site_latitude", "site_longitude")}
    attrs.update(source="mhkit.dolfyn" if where == "dataset" else where, reader="dolfyn",
                 ingest_notes="; ".join(rec.notes),
                 **site_attrs(site_latitude, rec.attrs.get("site_latitude"), where))
    if np.isfinite(rec.attrs.get("site_longitude", np.nan)):
        attrs["site_longitude"] = rec.attrs["site_longitude"]
    for note in rec.notes:
        warnings.warn(f"{where}: {note}", stacklevel=2)
    extra = dict(rec.extra)
    if rec.up is not None:
        extra["up"] = rec.up
    speed = np.hypot(rec.east, rec.north)
    return _adcp_field(rec.times, rec.bin_depths, speed, rec.east, rec.north, extra,
                       rec.inst_depth, np.arange(1, rec.range_m.size + 1), attrs, repair)


# ---------------------------------------------------------------------- NOAA current station
def read_noaa_currents(path, bin_depth: float | None = None, repair: bool = False,
                       site_latitude: float | None = None) -> CurrentField:
    """Read a NOAA CO-OPS current-station record saved by MHKiT (``mhkit.tidal.io.noaa``).

    The file is the JSON ``request_noaa_data(..., write_json=...)`` writes, read with
    ``read_noaa_json``: speed ``s`` in cm/s (the request asks for metric units), direction
    ``d`` in degrees true toward which the current flows, bin number ``b``. One bin per file
    (a NOAA request is per bin); the bin's depth is not in the record and must be given.

    Parameters
    ----------
    path : str or Path
    bin_depth : float, m
        Depth of the record's bin, positive down (from the station's page).
    repair : bool
    site_latitude : float, degrees north, optional
        Default the station position in the metadata.
    """
    from mhkit.tidal.io.noaa import read_noaa_json
    path = _require_file(path)
    df, meta = read_noaa_json(str(path))
    meta = dict(meta or {})
    for c in ("s", "d"):
        if c not in df.columns:
            raise ValueError(f"{path}: NOAA current record lacks column {c!r} (speed s, "
                             f"direction d); has {list(df.columns)}")
    if "b" in df.columns and df["b"].nunique() > 1:
        raise ValueError(f"{path}: {df['b'].nunique()} bins in one record; read one bin per file")
    if bin_depth is None or not (np.isfinite(bin_depth) and bin_depth >= 0):
        raise ValueError(f"{path}: a NOAA current record does not give its bin depth; pass "
                         f"bin_depth (--bin-depth M), got {bin_depth}")
    speed = np.asarray(df["s"], float)[:, None] / 100.0
    theta = np.radians(np.asarray(df["d"], float))[:, None]
    times = np.asarray(df.index.values, "datetime64[ns]")
    times, speed, east, north, _ = _orient(times, np.array([bin_depth]), speed,
                                           speed * np.sin(theta), speed * np.cos(theta), None,
                                           repair)
    lat = float(meta["lat"]) if "lat" in meta else None
    attrs = {"source": str(path), "reader": "noaa", "station": str(meta.get("id", "")),
             "station_name": str(meta.get("name", "")),
             **site_attrs(site_latitude, lat, str(path))}
    if "lon" in meta:
        attrs["site_longitude"] = float(meta["lon"])
    return CurrentField.from_arrays(times, np.array([float(bin_depth)]), speed, east, north,
                                    attrs=attrs)


# ------------------------------------------------------------------------------- dispatch
_INSTRUMENT_EXT = (".000", ".pd0", ".ad2cp", ".wpr", ".vec")


def read_any(path, **kwargs) -> CurrentField:
    """Dispatch on the extension: ``.nc`` (CF or dolfyn), ``.csv``, ``.mat``, ``.json`` (NOAA),
    instrument files (``.000``, ``.pd0``, ``.ad2cp``, ``.wpr``).

    Keyword arguments a reader does not take are refused with the reader named.
    """
    import inspect
    path = _require_file(path)
    ext = path.suffix.lower()
    reader = {".csv": read_csv, ".mat": read_winadcp_mat, ".json": read_noaa_currents}.get(ext)
    if ext == ".nc":
        _check_magic(path, _NETCDF_MAGIC, "NetCDF")
        with xr.open_dataset(path, engine="netcdf4") as probe:
            is_dolfyn = ("vel" in probe and "range" in probe.dims) or "vel_avg" in probe
        reader = read_dolfyn if is_dolfyn else read_netcdf
    elif ext in _INSTRUMENT_EXT:
        reader = read_dolfyn
    if reader is None:
        raise ValueError(f"{path}: unknown extension {ext!r}; expected .nc, .csv, .mat, .json "
                         "(NOAA) or an ADCP instrument file (.000, .pd0, .ad2cp, .wpr)")
    allowed = set(inspect.signature(reader).parameters)
    extra = sorted(k for k, v in kwargs.items() if v is not None and k not in allowed)
    if extra:
        raise ValueError(f"{path}: {reader.__name__} does not take {extra} (it takes "
                         f"{sorted(allowed - {'path', 'source'})})")
    return reader(path, **{k: v for k, v in kwargs.items() if v is not None})
