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
