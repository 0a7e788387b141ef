"""Instrument conventions of ADCP records read with MHKiT's dolfyn.

dolfyn (``mhkit.dolfyn``) reads the raw files and does the coordinate work: rotation to earth
coordinates (``rotate2``), the orientation matrix (``orientmat``), depth from pressure
(``water_depth_from_pressure``). This module decides, per record, what the numbers mean before
they become a :class:`~mcttool.ocean.field.CurrentField`:

* **which profile**: the burst profile (``vel``, ``range``, ``time``) or a Nortek Signature's
  averaged profile (``vel_avg``, ``range_avg``, ``time_avg``), renamed to the plain names;
* **orientation**: the instrument's own up/down attribute (RDI's tilt-sensor switch, Nortek's
  configuration); where it says ``"AHRS"`` or is missing, the sign of the vertical component of
  the transducer axis in ``orientmat``;
* **transducer depth**: a depth the user gives, else the record's ``depth`` (RDI) or depth from
  pressure (dolfyn's equation of state), using only the samples taken while the instrument was
  deployed; sensor sentinels (``0xFFFFFFFF`` / 1000 dbar) are not depths;
* **earth coordinates**: rotated with ``dolfyn.rotate2`` when recorded in beam or instrument
  coordinates (reported in the notes);
* **moving platforms**: the bottom-track velocity ``vel_bt`` (the seabed's velocity relative to
  the instrument, i.e. minus the platform's) is subtracted, ``water = vel - vel_bt``; a platform
  that moves (GPS records) without bottom track is refused;
* **units of the QC inputs**: correlation in RDI counts (0-255) or Nortek percent, echo
  amplitude in RDI counts or Nortek dB, percent good as 4-beam solutions (recorded in earth
  coordinates) or per beam (recorded in beam coordinates).
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

# Deepest ocean trench, m: a larger "depth" is a sensor sentinel, not a depth.
MAX_OCEAN_DEPTH_M = 11000.0
# A moored instrument reads its deployment depth most of the record; a reading below this
# fraction of that depth is the instrument in air or being lowered or raised (a choice: any
# value between the surface and the mooring depth separates the two clusters of a real record).
DEPLOYED_DEPTH_FRACTION = 0.5
# Deployment depth below which the deployed/not-deployed split is not attempted (a boat or
# surface buoy sits within a metre of the surface the whole record).
MIN_MOORED_DEPTH_M = 2.0
# |vertical component| of the transducer axis below this: the instrument lies on its side.
MIN_VERTICAL_AXIS = 0.5


@dataclass
class InstrumentRecord:
    """An ADCP record in earth coordinates with its geometry, ready to become a field.

    Attributes
    ----------
    times : datetime64[ns] (n_t,)
    range_m : (n_r,), m
        Distance from the transducer to each bin centre, along the instrument axis.
    east, north, up : (n_t, n_r), m/s
        Water velocity (platform motion removed).
    z_inst : float, m
        Transducer depth (positive down) the bin depths are measured from.
    inst_depth : (n_t,), m
        Per-ensemble transducer depth; NaN while the instrument was not deployed.
    orientation : {"up", "down"}
    extra : dict
        QC inputs on (n_t, n_r): ``error_velocity``, ``percent_good`` (PG4), ``echo``;
        on (beam, n_t, n_r): ``corr``, ``percent_good_beam``.
    attrs : dict
        Instrument description (make, model, beam angle, cell size, blank, units of the QC
        inputs, where orientation and depth came from, site position).
    notes : list of str
        What was done to the record (rotation, bottom-track subtraction, ...).
    """

    times: np.ndarray
    range_m: np.ndarray
    east: np.ndarray
    north: np.ndarray
    up: np.ndarray | None
    z_inst: float
    inst_depth: np.ndarray
    orientation: str
    extra: dict = field(default_factory=dict)
    attrs: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    @property
    def bin_depths(self) -> np.ndarray:
        """Bin depths, m, positive down: ``z_inst - range`` looking up, ``+ range`` looking down."""
        sign = -1.0 if self.orientation == "up" else 1.0
        return self.z_inst + sign * self.range_m


def import_dolfyn():
    """``mhkit.dolfyn`` (or a standalone ``dolfyn``), with an install hint when absent."""
    try:
        import mhkit.dolfyn as dolfyn
    except ImportError:
        try:
            import dolfyn  # type: ignore[no-redef]
        except ImportError:
            raise ImportError("reading ADCP instrument files needs MHKiT's dolfyn: "
                              "pip install 'mcttool[adcp]'") from None
    return dolfyn


def load_dataset(path) -> xr.Dataset:
    """Read a raw instrument file or a dolfyn NetCDF with dolfyn (its progress goes to stderr)."""
    dolfyn = import_dolfyn()
    # dolfyn prints progress on stdout (kept for results) and warns per ensemble on casts of
    # missing values; neither is the user's business.
    with contextlib.redirect_stdout(sys.stderr), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", ResourceWarning)
        if str(path).lower().endswith(".nc"):
            return dolfyn.load(str(path))
        return dolfyn.read(str(path))


def select_profile(ds: xr.Dataset, profile: str = "auto") -> xr.Dataset:
    """The burst or the averaged profile of a record, under dolfyn's plain names.

    Parameters
    ----------
    ds : xarray.Dataset
    profile : {"auto", "burst", "avg"}
        "auto" takes the burst profile (``vel``) when present, else the averaged one
        (``vel_avg``, a Nortek Signature's dual-profile output).
    """
    if profile not in ("auto", "burst", "avg"):
        raise ValueError(f"profile {profile!r} must be 'auto', 'burst' or 'avg'")
    has_burst, has_avg = "vel" in ds, "vel_avg" in ds
    if profile == "burst" and not has_burst or profile == "avg" and not has_avg:
        raise ValueError(f"record has no {profile} profile (velocity variables "
                         f"{[v for v in ds.data_vars if v.startswith('vel')]})")
    if profile == "burst" or (profile == "auto" and has_burst):
        return ds
    if not has_avg:
        raise ValueError("dataset is not in dolfyn ADCP layout: needs vel(dir, range, time) or "
                         f"vel_avg; has {sorted(ds.data_vars)}")
    keep = {v for v in ds.data_vars if v.endswith("_avg")}
    keep |= {v for v in ds.data_vars if not any(str(d).endswith(("_avg", "_b5")) or d == "time"
                                                  for d in ds[v].dims)}
    out = ds[sorted(keep)].drop_dims([d for d in ds.dims if d in ("time", "range")
                                      and d + "_avg" in ds.dims], errors="ignore")
    out = out.rename({v: v[:-4] for v in out.data_vars if v.endswith("_avg")
                      and v[:-4] not in out.variables})
    out = out.rename({d: d[:-4] for d in list(out.dims) if str(d).endswith("_avg")})
    for key in ("cell_size", "blank_dist", "n_cells"):
        if out.attrs.get(key) is None and out.attrs.get(key + "_avg") is not None:
            out.attrs[key] = out.attrs[key + "_avg"]
    out.attrs["profile"] = "avg"
    return out


def make_of(ds: xr.Dataset) -> str:
    """``"nortek"``, ``"trdi"`` or the make attribute in lower case."""
    make = str(ds.attrs.get("inst_make", "")).lower()
    return "trdi" if make in ("trdi", "rdi", "teledyne rdi") else make


def orientation(ds: xr.Dataset) -> tuple[str, str]:
    """Up or down, and where it came from.

    The instrument's own ``orientation`` attribute when it is "up" or "down". Otherwise
    ("AHRS", or no attribute) the sign of the vertical component of the transducer axis,
    row *up*, column *z* of ``orientmat`` (median over the record). dolfyn's Nortek frames put
    the instrument z axis out of the transducer head; its RDI frame adds 180° of roll for an
    up-looking instrument, so there the sign is reversed.
    """
    attr = ds.attrs.get("orientation")
    if isinstance(attr, str) and attr.lower() in ("up", "down"):
        return attr.lower(), "instrument attribute"
    if "orientmat" not in ds:
        raise ValueError(f"orientation attribute is {attr!r} and the record has no orientation "
                         "matrix: cannot tell whether the instrument looks up or down")
    zz = float(np.nanmedian(np.asarray(ds["orientmat"].values, float)[2, 2]))
    if not abs(zz) >= MIN_VERTICAL_AXIS:
        raise ValueError(f"transducer axis is {np.degrees(np.arccos(min(abs(zz), 1))):.0f}° "
                         "from the vertical (orientation matrix): the instrument is not "
                         "looking up or down")
    looks_up = zz > 0 if make_of(ds) != "trdi" else zz < 0
    source = "orientation matrix (AHRS)" if attr is not None else \
        "orientation matrix (no orientation attribute)"
    return ("up" if looks_up else "down"), source


def to_earth(ds: xr.Dataset, notes: list) -> xr.Dataset:
    """The record in earth (ENU) coordinates, rotated with ``dolfyn.rotate2`` when needed."""
    cs = str(ds.attrs.get("coord_sys", "earth")).lower()
    if cs == "earth":
        return ds
    dolfyn = import_dolfyn()
    ds = ds.copy(deep=True)
    with contextlib.redirect_stdout(sys.stderr), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        dolfyn.rotate2(ds, "earth", inplace=True)
    notes.append(f"rotated {cs} -> earth coordinates with dolfyn.rotate2")
    return ds


def _depth_series(ds: xr.Dataset) -> tuple[np.ndarray | None, str]:
    """Transducer depth per ensemble from the record: ``depth``, else from pressure."""
    if "depth" in ds and ds["depth"].dims == ("time",):
        return np.asarray(ds["depth"].values, float), "depth sensor"
    if "pressure" in ds and "temp" in ds:
        dolfyn = import_dolfyn()
        tmp = ds[["pressure", "temp"]].copy()
        tmp.attrs = {}
        p = np.asarray(tmp["pressure"].values, float)
        tmp["pressure"].values = np.where((p >= 0) & (p < MAX_OCEAN_DEPTH_M), p, np.nan)
        dolfyn.adp.clean.water_depth_from_pressure(tmp)
        return np.asarray(tmp["depth"].values, float), "pressure (dolfyn equation of state)"
    return None, "none"


def instrument_depth(ds: xr.Dataset, given: float | None = None):
    """Per-ensemble transducer depth (NaN while not deployed), its median and its source.

    Parameters
    ----------
    ds : xarray.Dataset
    given : float, m, optional
        Transducer depth positive down; overrides the record.

    Returns
    -------
    (ndarray (n_t,), float, str)
        Depth series, the deployed median (NaN when the record has no usable depth), source.
    """
    n_t = ds.sizes["time"]
    if given is not None:
        if not (np.isfinite(given) and 0 <= given <= MAX_OCEAN_DEPTH_M):
            raise ValueError(f"instrument_depth {given} m must be within "
                             f"0..{MAX_OCEAN_DEPTH_M:g} m")
        return np.full(n_t, float(given)), float(given), "given"
    z, source = _depth_series(ds)
    if z is None:
        return np.full(n_t, np.nan), float("nan"), source
    z = np.where(np.isfinite(z) & (z >= 0) & (z <= MAX_OCEAN_DEPTH_M), z, np.nan)
    if np.mean(np.isfinite(z)) < 0.5:
        return np.full(n_t, np.nan), float("nan"), f"{source} (mostly invalid readings)"
    deployed_depth = float(np.nanpercentile(z, 95))
    if deployed_depth > MIN_MOORED_DEPTH_M:
        z = np.where(z >= DEPLOYED_DEPTH_FRACTION * deployed_depth, z, np.nan)
    return z, float(np.nanmedian(z)), source


def _bottom_track(ds: xr.Dataset, dirs: list, vel: np.ndarray, notes: list) -> np.ndarray:
    """Subtract the bottom-track velocity (earth); refuse a moving platform without it."""
    moving = any(v.endswith("_gps") for v in ds.data_vars) or "speed_over_grnd_gps" in ds
    if "vel_bt" not in ds:
        if moving:
            raise ValueError("moving platform (GPS records) without bottom track: the water "
                             "velocity cannot be separated from the platform's")
        return vel
    bt = np.asarray(ds["vel_bt"].transpose("dir", "time").values, float)
    bt_dirs = [str(d) for d in ds["dir"].values]
    out = vel.copy()
    lost = np.zeros(bt.shape[1], bool)
    for k, name in enumerate(dirs):
        if name in ("E", "N") or name.startswith("U"):
            b = bt[bt_dirs.index(name)] if name in bt_dirs else np.zeros(bt.shape[1])
            lost |= ~np.isfinite(b)
            out[k] = vel[k] - np.where(np.isfinite(b), b, np.nan)[:, None]
    speed = np.hypot(bt[bt_dirs.index("E")], bt[bt_dirs.index("N")])
    notes.append(f"subtracted bottom-track velocity (platform speed median "
                 f"{np.nanmedian(speed):.3f} m/s; {int(lost.sum())} ensemble(s) without bottom "
                 "lock left out)")
    return out


def _qc_inputs(ds: xr.Dataset, dirs: list, vel: np.ndarray, recorded_cs: str) -> dict:
    """QC variables (time, range) / (beam, time, range) with their units."""
    extra = {}
    if "err" in dirs:
        extra["error_velocity"] = vel[dirs.index("err")]
    if "corr" in ds:
        extra["corr"] = ds["corr"].transpose("beam", "time", "range").values.astype(float)
    if "prcnt_gd" in ds:
        pg = ds["prcnt_gd"].transpose("beam", "time", "range").values.astype(float)
        if recorded_cs == "earth":
            # RDI percent good in earth coordinates: slot 4 is the 4-beam solutions (PG4).
            extra["percent_good"] = pg[-1]
        else:
            # In beam coordinates every slot is one beam's percentage of good pings.
            extra["percent_good_beam"] = pg
    if "amp" in ds:
        extra["echo"] = ds["amp"].transpose("beam", "time", "range").values.astype(float).mean(0)
    return extra


def _site_position(ds: xr.Dataset) -> tuple[float, float]:
    latlon = ds.attrs.get("latlon")
    if latlon is not None and np.size(latlon) == 2:
        return float(np.asarray(latlon)[0]), float(np.asarray(latlon)[1])
    lat, lon = ds.attrs.get("latitude"), ds.attrs.get("longitude")
    return (float(lat) if lat is not None else np.nan, float(lon) if lon is not None else np.nan)


# Beam angles dolfyn does not report: Nortek AWAC, three beams slanted 25° (Nortek AWAC
# user guide, "beam geometry").
_BEAM_ANGLE_BY_MODEL = {"awac": 25.0}


def _beam_angle(ds: xr.Dataset) -> float:
    angle = ds.attrs.get("beam_angle")
    if angle is not None:
        return float(angle)
    return _BEAM_ANGLE_BY_MODEL.get(str(ds.attrs.get("inst_model", "")).lower(), float("nan"))


def _describe(ds: xr.Dataset, recorded_cs: str) -> dict:
    make = make_of(ds)
    corr_units = str(ds["corr"].attrs.get("units", "")) if "corr" in ds else ""
    lat, lon = _site_position(ds)
    return {
        "instrument": f"{ds.attrs.get('inst_make', '')} {ds.attrs.get('inst_model', '')}".strip(),
        "inst_make": make, "coord_sys_recorded": recorded_cs,
        "beam_angle_deg": _beam_angle(ds),
        "cell_size_m": float(ds.attrs.get("cell_size") or np.nan),
        "blank_dist_m": float(ds.attrs.get("blank_dist") or np.nan),
        "corr_units": "%" if corr_units == "%" or make == "nortek" else "counts",
        "echo_units": "dB" if make == "nortek" and "signature" in
        str(ds.attrs.get("inst_model", "")).lower() else "counts",
        "profile": ds.attrs.get("profile", "burst"),
        "site_latitude": lat, "site_longitude": lon,
    }


def prepare(ds: xr.Dataset, instrument_depth_m: float | None = None,
            profile: str = "auto") -> InstrumentRecord:
    """Turn a dolfyn dataset into an :class:`InstrumentRecord` (see the module docstring).

    Raises
    ------
    ValueError
        One line naming what the record lacks: no profile, no orientation, an up-looking
        instrument without a usable depth, a moving platform without bottom track.
    """
    ds = select_profile(ds, profile)
    if "vel" not in ds or "range" not in ds.dims:
        raise ValueError(f"dataset is not in dolfyn ADCP layout: needs vel(dir, range, time); "
                         f"has {sorted(ds.data_vars)}")
    notes: list = []
    recorded_cs = str(ds.attrs.get("coord_sys", "earth")).lower()
    orient, orient_source = orientation(ds)
    ds = to_earth(ds, notes)
    dirs = [str(d) for d in ds["dir"].values]
    if "E" not in dirs or "N" not in dirs:
        raise ValueError(f"velocity directions {dirs} lack E and N after rotation to earth")
    vel = ds["vel"].transpose("dir", "time", "range").values.astype(float)
    vel = _bottom_track(ds, dirs, vel, notes)
    inst, z_inst, depth_source = instrument_depth(ds, instrument_depth_m)
    if not np.isfinite(z_inst):
        if orient == "up":
            raise ValueError(f"up-looking instrument without a usable depth ({depth_source}); "
                             "pass instrument_depth (--instrument-depth M)")
        z_inst, inst = 0.0, np.zeros(ds.sizes["time"])
        depth_source = "assumed at the surface (no usable depth record)"
    if orient == "down" and depth_source != "given":
        notes.append(f"down-looking transducer at {z_inst:.2f} m ({depth_source}); pass "
                     "--instrument-depth for the draft if that is not it")
    attrs = _describe(ds, recorded_cs)
    attrs.update(orientation=orient, orientation_source=orient_source,
                 instrument_depth_m=z_inst, instrument_depth_source=depth_source)
    up = next((vel[dirs.index(d)] for d in dirs if d.startswith("U")), None)
    times = np.asarray(ds["time"].values)
    if not np.issubdtype(times.dtype, np.datetime64):
        raise ValueError(f"dolfyn time has dtype {times.dtype}; expected datetime64")
    return InstrumentRecord(times=times, range_m=np.asarray(ds["range"].values, float),
                            east=vel[dirs.index("E")], north=vel[dirs.index("N")], up=up,
                            z_inst=float(z_inst), inst_depth=inst, orientation=orient,
                            extra=_qc_inputs(ds, dirs, vel, recorded_cs), attrs=attrs,
                            notes=notes)
