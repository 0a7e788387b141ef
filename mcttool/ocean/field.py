"""The current field: horizontal current over (time, depth) as a CF-style ``xarray.Dataset``.

A :class:`CurrentField` is the one data model every ocean reader returns and every consumer
(planner, simulator, GP) reads. It wraps an ``xarray.Dataset`` with

* dims ``time`` (``datetime64[ns]``, strictly increasing) and ``depth`` (m, positive down,
  strictly increasing);
* variable ``speed`` (m/s) and, where known, ``east``/``north`` (m/s) and ``qc_mask``
  (1 = good sample, 0 = removed by quality control);
* CF attributes (units, standard names) and the site position (``site_latitude``,
  ``site_longitude`` in degrees).

Times inside the public methods are float seconds since the field's first time stamp, so a
consumer never handles calendar types.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import xarray as xr

# Fact sheet §9.5: the 75 kHz ADCP of the paper's data source.
SITE_LATITUDE_DEG = 26.094
SITE_LONGITUDE_DEG = -79.800

# The Florida Current rarely exceeds 2.5 m/s; 5 m/s is far above anything physical at the site, and
# mm/s data passed as m/s lands at hundreds to thousands. Speeds above this limit are rejected.
MAX_PLAUSIBLE_SPEED_M_S = 5.0

_VAR_ATTRS = {
    "speed": {"units": "m s-1", "standard_name": "sea_water_speed", "long_name": "current speed"},
    "east": {"units": "m s-1", "standard_name": "eastward_sea_water_velocity",
             "long_name": "eastward current velocity"},
    "north": {"units": "m s-1", "standard_name": "northward_sea_water_velocity",
              "long_name": "northward current velocity"},
    "qc_mask": {"long_name": "quality-control mask", "flag_values": np.array([0, 1], dtype=np.int8),
                "flag_meanings": "removed good"},
}
_DEPTH_ATTRS = {"units": "m", "standard_name": "depth", "positive": "down",
                "long_name": "depth below the sea surface"}


def _as_datetime64(times) -> np.ndarray:
    """Return ``times`` as ``datetime64[ns]``; floats are seconds since 1970-01-01 UTC."""
    arr = np.asarray(times)
    if np.issubdtype(arr.dtype, np.datetime64):
        return arr.astype("datetime64[ns]")
    if np.issubdtype(arr.dtype, np.number):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{int(np.sum(~np.isfinite(arr)))} time stamps are NaN/inf; "
                             "every time stamp must be finite")
        return (np.round(arr.astype(float) * 1e9)).astype("int64").astype("datetime64[ns]")
    raise ValueError(f"times of dtype {arr.dtype} are neither datetime64 nor seconds since 1970")


def _check_strictly_increasing(values: np.ndarray, name: str) -> None:
    d = np.diff(values.astype("int64") if np.issubdtype(values.dtype, np.datetime64) else values)
    if np.any(d < 0):
        i = int(np.flatnonzero(d < 0)[0])
        raise ValueError(f"{name} is not monotonic: {values[i + 1]!s} at index {i + 1} comes after "
                         f"{values[i]!s}; {name} must be strictly increasing "
                         "(see mcttool.ocean.field.repair_time_order)")
    if np.any(d == 0):
        i = int(np.flatnonzero(d == 0)[0])
        raise ValueError(f"{name} has {int(np.sum(d == 0))} duplicate value(s), first {values[i]!s} "
                         f"at index {i + 1}; {name} must be strictly increasing "
                         "(see mcttool.ocean.field.repair_time_order)")


def check_plausible_speed(values: np.ndarray, name: str = "speed") -> None:
    """Raise ValueError if ``values`` (m/s) hold magnitudes no ocean current reaches.

    Parameters
    ----------
    values : array, m/s
    name : str
        Variable name used in the message.
    """
    vmax = float(np.nanmax(np.abs(values))) if np.any(np.isfinite(values)) else 0.0
    if vmax > MAX_PLAUSIBLE_SPEED_M_S:
        hint = " (looks like mm/s; divide by 1000)" if vmax > 100 else ""
        raise ValueError(f"{name} reaches {vmax:.4g} m/s; plausible ocean currents are within "
                         f"0..{MAX_PLAUSIBLE_SPEED_M_S} m/s{hint}")


def repair_time_order(times, *arrays):
    """Sort by time and drop repeated time stamps (first kept), warning with the counts.

    This is the documented repair for non-monotonic or duplicate time stamps; readers call it only
    when asked (``repair=True``), :meth:`CurrentField.from_arrays` itself rejects such times.

    Parameters
    ----------
    times : array (n_t,)
        datetime64 or float seconds.
    *arrays : arrays with time as the first axis

    Returns
    -------
    tuple
        ``(times, *arrays)`` sorted and de-duplicated.
    """
    t = np.asarray(times)
    order = np.argsort(t, kind="stable")
    n_moved = int(np.sum(order != np.arange(t.size)))
    t_sorted = t[order]
    keep = np.ones(t.size, bool)
    keep[1:] = t_sorted[1:] != t_sorted[:-1]
    n_dup = int(np.sum(~keep))
    if n_moved or n_dup:
        warnings.warn(f"repair_time_order: reordered {n_moved} sample(s) and dropped {n_dup} "
                      "duplicate time stamp(s) (first occurrence kept)", stacklevel=2)
    idx = order[keep]
    return (t[idx],) + tuple(np.asarray(a)[idx] for a in arrays)


class CurrentField:
    """Horizontal ocean current over time and depth.

    Parameters
    ----------
    ds : xarray.Dataset
        Dims ``time`` (datetime64[ns]) and ``depth`` (m, positive down), variable ``speed``
        (m/s) with dims ``(time, depth)``; optional ``east``, ``north`` (m/s), ``qc_mask``.
        Validated on construction.
    check_speed : bool
        Reject speeds above :data:`MAX_PLAUSIBLE_SPEED_M_S`. The ADCP readers pass False for
        the raw instrument field: one bad cell must not reject a record that quality control
        would clean, so :func:`mcttool.ocean.qc.quality_control` checks plausibility after
        its rules.
    """

    def __init__(self, ds: xr.Dataset, check_speed: bool = True):
        self.ds = self._validate(ds, check_speed)

    # ---------------------------------------------------------------- construction
    @staticmethod
    def _validate(ds: xr.Dataset, check_speed: bool = True) -> xr.Dataset:
        if "speed" not in ds:
            raise ValueError(f"dataset has no 'speed' variable (variables: {sorted(ds.data_vars)})")
        for dim in ("time", "depth"):
            if dim not in ds.dims:
                raise ValueError(f"dataset lacks the '{dim}' dimension (dims: {sorted(ds.dims)})")
        if ds.sizes["time"] < 1 or ds.sizes["depth"] < 1:
            raise ValueError(f"empty field: {ds.sizes['time']} times x {ds.sizes['depth']} depths")
        ds = ds.transpose("time", "depth", ...)
        times = ds["time"].values
        if not np.issubdtype(times.dtype, np.datetime64):
            raise ValueError(f"time coordinate has dtype {times.dtype}; datetime64 required")
        _check_strictly_increasing(times, "time")
        depths = np.asarray(ds["depth"].values, float)
        if not np.all(np.isfinite(depths)):
            raise ValueError("depth coordinate holds NaN/inf")
        if np.any(depths < 0):
            raise ValueError(f"depths range {depths.min():.4g}..{depths.max():.4g} m but must be "
                             ">= 0 m, positive down (negative values look like height above the "
                             "surface: pass -z)")
        _check_strictly_increasing(depths, "depth")
        for name in ("speed", "east", "north"):
            if name in ds and check_speed:
                check_plausible_speed(ds[name].values, name)
        if np.any(ds["speed"].values < 0):
            raise ValueError(f"speed has {int(np.sum(ds['speed'].values < 0))} negative values; "
                             "speed is a magnitude >= 0 m/s")
        for name, attrs in _VAR_ATTRS.items():
            if name in ds:
                ds[name].attrs.update({k: v for k, v in attrs.items() if k not in ds[name].attrs})
        ds["depth"].attrs.update(_DEPTH_ATTRS)
        ds["time"].attrs.update({"standard_name": "time", "long_name": "time (UTC)"})
        ds.attrs.setdefault("Conventions", "CF-1.8")
        ds.attrs.setdefault("site_latitude", SITE_LATITUDE_DEG)
        ds.attrs.setdefault("site_longitude", SITE_LONGITUDE_DEG)
        return ds

    @classmethod
    def from_arrays(cls, times, depths, speed, east=None, north=None, attrs=None, qc_mask=None,
                    check_speed: bool = True):
        """Build a field from plain arrays.

        Parameters
        ----------
        times : array (n_t,)
            ``datetime64`` values, or float seconds since 1970-01-01 UTC. Strictly increasing.
        depths : array (n_z,), m
            Depth below the surface, positive down, strictly increasing.
        speed : array (n_t, n_z), m/s
            Current speed; NaN marks a missing cell.
        east, north : array (n_t, n_z), m/s, optional
            Velocity components.
        attrs : dict, optional
            Global attributes (e.g. ``site_latitude``, ``site_longitude``, ``source``).
        qc_mask : array (n_t, n_z) of bool/int, optional
            1 where the sample passed quality control.
        check_speed : bool
            See :class:`CurrentField`.

        Returns
        -------
        CurrentField
        """
        t = _as_datetime64(times)
        z = np.asarray(depths, float)
        if t.ndim != 1 or z.ndim != 1:
            raise ValueError(f"times and depths must be 1-D, got shapes {t.shape} and {z.shape}")
        data = {}
        for name, arr in (("speed", speed), ("east", east), ("north", north), ("qc_mask", qc_mask)):
            if arr is None:
                continue
            a = np.asarray(arr, np.int8 if name == "qc_mask" else float)
            if a.shape != (t.size, z.size):
                raise ValueError(f"{name} has shape {a.shape}; expected (n_t, n_z) = "
                                 f"({t.size}, {z.size})")
            data[name] = (("time", "depth"), a)
        ds = xr.Dataset(data, coords={"time": t, "depth": z}, attrs=dict(attrs or {}))
        return cls(ds, check_speed=check_speed)

    @classmethod
    def from_netcdf(cls, path) -> "CurrentField":
        """Read a field written by :meth:`to_netcdf` (or any CF file with the same layout).

        Parameters
        ----------
        path : str or Path
        """
        from mcttool.ocean.readers import read_netcdf  # readers handle CF name variants
        return read_netcdf(path)

    def to_netcdf(self, path, complevel: int = 4, speed_resolution: float | None = None) -> Path:
        """Write the field as compressed NetCDF-4.

        Parameters
        ----------
        path : str or Path
        complevel : int
            zlib level 1..9.
        speed_resolution : float, m/s, optional
            If given, velocities are stored as int16 scaled by this step (CF ``scale_factor``);
            keeps files small, error at most half the step.

        Returns
        -------
        Path
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        enc = {}
        for name in self.ds.data_vars:
            e = {"zlib": True, "complevel": int(complevel)}
            if speed_resolution and name in ("speed", "east", "north"):
                e.update({"dtype": "int16", "scale_factor": float(speed_resolution),
                          "_FillValue": np.int16(-32768)})
            enc[name] = e
        ns = self.ds["time"].values.astype("int64")
        # Whole seconds for ensembles on the second; an instrument's sub-second stamps keep
        # their microseconds.
        unit = "seconds" if np.all(ns % 1_000_000_000 == 0) else "microseconds"
        enc["time"] = {"units": f"{unit} since 1970-01-01 00:00:00", "dtype": "int64"}
        self.ds.to_netcdf(path, engine="netcdf4", encoding=enc)
        return path

    # ---------------------------------------------------------------- accessors
    @property
    def times(self) -> np.ndarray:
        """Time stamps, ``datetime64[ns]`` (n_t,)."""
        return self.ds["time"].values

    @property
    def times_s(self) -> np.ndarray:
        """Float seconds since the field's first time stamp (n_t,)."""
        t = self.ds["time"].values.astype("int64")
        return (t - t[0]) / 1e9

    @property
    def t0(self) -> np.datetime64:
        """The first time stamp (origin of :attr:`times_s`)."""
        return self.ds["time"].values[0]

    @property
    def depths(self) -> np.ndarray:
        """Bin depths, m, positive down (n_z,)."""
        return np.asarray(self.ds["depth"].values, float)

    @property
    def speed(self) -> np.ndarray:
        """Speed array (n_t, n_z), m/s."""
        return np.asarray(self.ds["speed"].values, float)

    @property
    def dt_s(self) -> float:
        """Median time step, s."""
        ts = self.times_s
        return float(np.median(np.diff(ts))) if ts.size > 1 else float("nan")

    @property
    def latitude(self) -> float:
        """Site latitude, degrees north (NaN when the record does not say where it was taken)."""
        return float(self.ds.attrs.get("site_latitude", SITE_LATITUDE_DEG))

    def __repr__(self) -> str:
        return (f"CurrentField({self.ds.sizes['time']} times x {self.ds.sizes['depth']} depths, "
                f"{self.times[0]!s} .. {self.times[-1]!s}, depth {self.depths[0]:g}.."
                f"{self.depths[-1]:g} m, vars {sorted(self.ds.data_vars)})")

    # ---------------------------------------------------------------- interpolation
    def _bracket(self, x: np.ndarray, grid: np.ndarray, name: str, unit: str):
        lo, hi = grid[0], grid[-1]
        bad = ~np.isfinite(x) | (x < lo - 1e-9) | (x > hi + 1e-9)
        if np.any(bad):
            v = x[bad].flat[0]
            raise ValueError(f"{name} {v:.6g} {unit} is outside the data range "
                             f"{lo:.6g}..{hi:.6g} {unit}")
        if grid.size == 1:
            return np.zeros(x.shape, int), np.zeros(x.shape, int), np.zeros(x.shape)
        i = np.clip(np.searchsorted(grid, x, side="right") - 1, 0, grid.size - 2)
        w = np.clip((x - grid[i]) / (grid[i + 1] - grid[i]), 0.0, 1.0)
        return i, i + 1, w

    def speed_at(self, t_s, z, var: str = "speed") -> np.ndarray:
        """Bilinear interpolation in (time, depth).

        Parameters
        ----------
        t_s : float or array, s since the field's first time
        z : float or array, m, positive down
            Broadcast against ``t_s``.
        var : str
            Variable to interpolate (``speed``, ``east``, ``north``).

        Returns
        -------
        ndarray, m/s
            Same broadcast shape; NaN where a neighbouring cell is missing.

        Raises
        ------
        ValueError
            If a time or depth lies outside the data.
        """
        if var not in self.ds:
            raise ValueError(f"variable {var!r} not in field (has {sorted(self.ds.data_vars)})")
        t, zz = np.broadcast_arrays(np.asarray(t_s, float), np.asarray(z, float))
        it0, it1, wt = self._bracket(t, self.times_s, "time", "s")
        iz0, iz1, wz = self._bracket(zz, self.depths, "depth", "m")
        v = np.asarray(self.ds[var].values, float)
        out = ((1 - wt) * (1 - wz) * v[it0, iz0] + (1 - wt) * wz * v[it0, iz1]
               + wt * (1 - wz) * v[it1, iz0] + wt * wz * v[it1, iz1])
        return out if out.ndim else float(out)

    def profile_at(self, t_s: float, var: str = "speed") -> np.ndarray:
        """Profile at one time, linear in time, on :attr:`depths` (n_z,), m/s."""
        t = np.full(self.depths.shape, float(t_s))
        return np.asarray(self.speed_at(t, self.depths, var=var))

    # ---------------------------------------------------------------- slicing
    def sel_time(self, start_s: float, stop_s: float) -> "CurrentField":
        """Samples with ``start_s <= t <= stop_s`` (s since the first time), as a new field."""
        ts = self.times_s
        if not stop_s >= start_s:
            raise ValueError(f"stop_s {stop_s} s must be >= start_s {start_s} s")
        keep = (ts >= start_s - 1e-6) & (ts <= stop_s + 1e-6)
        if not np.any(keep):
            raise ValueError(f"no samples in {start_s:g}..{stop_s:g} s; data span "
                             f"0..{ts[-1]:g} s")
        return CurrentField(self.ds.isel(time=np.flatnonzero(keep)))

    def sel_depth(self, zmin: float, zmax: float) -> "CurrentField":
        """Bins with ``zmin <= depth <= zmax`` (m), as a new field."""
        keep = (self.depths >= zmin) & (self.depths <= zmax)
        if not np.any(keep):
            raise ValueError(f"no bins in {zmin:g}..{zmax:g} m; bins span "
                             f"{self.depths[0]:g}..{self.depths[-1]:g} m")
        return CurrentField(self.ds.isel(depth=np.flatnonzero(keep)))

    def resample(self, dt_s: float, max_gap_s: float | None = None) -> "CurrentField":
        """Put the field on a regular time grid of step ``dt_s``; gaps stay gaps.

        Only ``speed``, ``east`` and ``north`` are carried over (QC and raw instrument
        variables refer to the original samples). Coarser than the data: mean over each bin
        ``[t_k, t_k + dt_s)`` (NaN-aware, a cell with no valid sample stays NaN). Finer or
        equal: linear interpolation in time between the valid samples of each bin, but only
        across intervals no longer than ``max_gap_s``; a grid time inside a longer gap stays NaN.

        Parameters
        ----------
        dt_s : float, s, > 0
        max_gap_s : float, s, optional
            Longest interval between two valid samples that is bridged by interpolation.
            Default ``2 * max(dt_s, data step)``: one missing sample is bridged, a longer
            outage is not.
        """
        if not (np.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s {dt_s} s must be > 0")
        ts = self.times_s
        data_dt = self.dt_s if np.isfinite(self.dt_s) else dt_s
        gap = 2.0 * max(dt_s, data_dt) if max_gap_s is None else float(max_gap_s)
        if not (np.isfinite(gap) and gap > 0):
            raise ValueError(f"max_gap_s {max_gap_s} s must be > 0")
        new_ts = np.arange(0.0, ts[-1] + 1e-9, dt_s)
        new_times = self.t0 + (new_ts * 1e9).astype("int64").astype("timedelta64[ns]")
        values = {name: np.asarray(self.ds[name].values, float)
                  for name in self.ds.data_vars if name in ("speed", "east", "north")}
        if dt_s > data_dt * (1 + 1e-9):
            out = {name: _bin_mean(ts, v, new_ts.size, dt_s) for name, v in values.items()}
        else:
            out = {name: _interp_within_gaps(ts, v, new_ts, gap) for name, v in values.items()}
        return CurrentField.from_arrays(new_times, self.depths, out["speed"], out.get("east"),
                                        out.get("north"), attrs=self.ds.attrs)

    def good_fraction(self) -> float:
        """Fraction of finite speed cells (0..1)."""
        return float(np.mean(np.isfinite(self.speed)))


def _bin_mean(ts: np.ndarray, v: np.ndarray, n_new: int, dt_s: float) -> np.ndarray:
    """NaN-aware mean of ``v`` (n_t, n_z) over bins ``[k dt, (k + 1) dt)``; empty bins NaN."""
    k = np.floor((ts + 1e-9) / dt_s).astype(int)
    s = np.zeros((n_new, v.shape[1]))
    c = np.zeros_like(s)
    ok = np.isfinite(v)
    np.add.at(s, k, np.where(ok, v, 0.0))
    np.add.at(c, k, ok)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(c > 0, s / np.maximum(c, 1), np.nan)


def _interp_within_gaps(ts: np.ndarray, v: np.ndarray, new_ts: np.ndarray,
                        max_gap_s: float) -> np.ndarray:
    """Per column, linear interpolation between valid samples no more than ``max_gap_s`` apart."""
    out = np.full((new_ts.size, v.shape[1]), np.nan)
    for j in range(v.shape[1]):
        ok = np.isfinite(v[:, j])
        if ok.sum() == 0:
            continue
        t_ok, v_ok = ts[ok], v[ok, j]
        col = np.interp(new_ts, t_ok, v_ok, left=np.nan, right=np.nan)
        i = np.clip(np.searchsorted(t_ok, new_ts, side="right") - 1, 0, t_ok.size - 1)
        nxt = np.clip(i + 1, 0, t_ok.size - 1)
        exact = np.isclose(new_ts, t_ok[i], atol=1e-6)
        bridged = (t_ok[nxt] - t_ok[i]) <= max_gap_s + 1e-9
        out[:, j] = np.where(exact | bridged, col, np.nan)
    return out
