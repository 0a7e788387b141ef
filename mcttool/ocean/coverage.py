"""Up-front checks that a current record covers what a consumer needs.

Each ``check_*`` function raises ``ValueError`` with one line naming what is missing (the depth
range, the days, the hours) instead of letting a fit or a run fail later with an unrelated
message; :func:`gp_time_scale_warnings` returns (and :func:`warn_gp_time_scales` issues) the
warnings for a record that is legal but too short for what the GP's kernel describes.

Times are seconds since the field's first sample, as everywhere in :mod:`mcttool.ocean`.
"""

from __future__ import annotations

import warnings

import numpy as np

from mcttool.ocean.field import CurrentField
from mcttool.ocean.synthetic import TIDES

_DAY = 86400.0
# The GP has one damped cosine per tidal constituent of mcttool.ocean.synthetic.TIDES. A record
# separates two constituents only when it is longer than 1 / |f1 - f2| (the Rayleigh
# criterion): 14.77 days for M2/S2, 13.66 days for K1/O1.
_RAYLEIGH_PAIRS = {(a, b): (TIDES[a][0], TIDES[b][0]) for a, b in (("M2", "S2"), ("K1", "O1"))}


def valid_depth_range(field: CurrentField, min_valid_fraction: float = 0.1):
    """Depths (m) of the bins with at least ``min_valid_fraction`` finite speed samples."""
    frac = np.mean(np.isfinite(field.speed), axis=0)
    return field.depths[frac >= min_valid_fraction]


def check_depth_coverage(field: CurrentField, zmin_m: float, zmax_m: float,
                         min_valid_fraction: float = 0.1, min_bins: int = 2) -> None:
    """Raise unless bins with enough valid data span ``zmin_m..zmax_m``.

    Parameters
    ----------
    field : CurrentField
    zmin_m, zmax_m : float, m, positive down
        The depth range the consumer reads (the turbine's planning range, 40..200 m by
        default in :class:`mcttool.planning.problem.PlanningSettings`).
    min_valid_fraction : float
        A bin counts when at least this share of its samples is finite (the GP's
        ``min_valid_fraction``).
    min_bins : int
        At least this many such bins inside the range.
    """
    if not zmax_m > zmin_m:
        raise ValueError(f"depth range {zmin_m:g}..{zmax_m:g} m must have zmax > zmin")
    z = valid_depth_range(field, min_valid_fraction)
    if z.size == 0:
        raise ValueError(f"no bin has >= {min_valid_fraction:.0%} valid samples; the depth "
                         f"range {zmin_m:g}..{zmax_m:g} m is not covered at all")
    missing = []
    if z[0] > zmin_m + 1e-6:
        missing.append(f"{zmin_m:g}..{z[0]:g} m")
    if z[-1] < zmax_m - 1e-6:
        missing.append(f"{z[-1]:g}..{zmax_m:g} m")
    inside = int(np.sum((z >= zmin_m - 1e-6) & (z <= zmax_m + 1e-6)))
    if missing or inside < min_bins:
        what = " and ".join(missing) if missing else f"only {inside} bin(s) inside it"
        raise ValueError(f"record's valid bins span {z[0]:g}..{z[-1]:g} m; the depth range "
                         f"{zmin_m:g}..{zmax_m:g} m is missing {what}")


def check_not_degenerate(field: CurrentField) -> None:
    """Raise on a field with no finite cell or with every finite speed exactly 0.

    An all-zero field is what the reference fill makes of a record QC removed entirely; fitting
    or driving a plant with it would succeed and mean nothing.
    """
    sp = field.speed
    ok = np.isfinite(sp)
    if not ok.any():
        raise ValueError(f"field has no valid speed cell ({sp.size} cells, all NaN)")
    if np.all(sp[ok] == 0.0):
        raise ValueError(f"every valid speed of the field is 0 m/s ({int(ok.sum())} cells): an "
                         "empty record filled with zeros, not a current")


def check_valid_bins(field: CurrentField, min_bins: int = 2,
                     min_valid_fraction: float = 0.1) -> None:
    """Raise unless at least ``min_bins`` bins have ``min_valid_fraction`` finite samples."""
    z = valid_depth_range(field, min_valid_fraction)
    if z.size < min_bins:
        raise ValueError(f"only {z.size} bin(s) of {field.depths.size} have >= "
                         f"{min_valid_fraction:.0%} valid samples; {min_bins} are needed")


def check_complete(field: CurrentField, zmin_m: float, zmax_m: float) -> None:
    """Raise unless every cell of the bins spanning ``zmin_m..zmax_m`` is finite.

    A consumer that drives a plant with the record (the study's true current) cannot skip a
    missing cell; this names the first one.
    """
    check_depth_coverage(field, zmin_m, zmax_m, min_valid_fraction=0.0)
    z = field.depths
    lo = int(np.searchsorted(z, zmin_m + 1e-6, side="right") - 1)
    hi = int(np.searchsorted(z, zmax_m - 1e-6, side="left"))
    sub = field.speed[:, max(lo, 0):hi + 1]
    miss = np.argwhere(~np.isfinite(sub))
    if miss.size:
        i, j = miss[0]
        raise ValueError(f"{miss.shape[0]} cell(s) missing in {zmin_m:g}..{zmax_m:g} m, first at "
                         f"{field.times_s[i] / 3600:.4g} h, {z[max(lo, 0) + j]:g} m; resample "
                         "with a longer max_gap_s or shorten the record")


def record_span_s(field: CurrentField) -> float:
    """How long the record is, s: its first sample to the end of its last sample's interval
    (a day of 144 ten-minute samples spans 86 400 s)."""
    return float(field.times_s[-1]) + (field.dt_s if np.isfinite(field.dt_s) else 0.0)


def check_training_days(field: CurrentField, start_day: float, stop_day: float) -> None:
    """Raise unless the record covers days ``start_day..stop_day`` (days since its start)."""
    if not stop_day > start_day >= 0:
        raise ValueError(f"training days {start_day:g}..{stop_day:g} must satisfy "
                         "0 <= start < stop")
    have = record_span_s(field) / _DAY
    if have + 1e-9 < stop_day:
        raise ValueError(f"record spans {have:.3g} days; training on days {start_day:g}.."
                         f"{stop_day:g} needs {stop_day - have:.3g} day(s) more")


def check_run_length(field: CurrentField, t0_s: float, hours: float,
                     lowpass_s: float | None = None) -> None:
    """Raise unless the record covers a run of ``hours`` from ``t0_s`` (and a smoothing window).

    Parameters
    ----------
    field : CurrentField
    t0_s : float, s since the field's start
    hours : float, h
    lowpass_s : float, s, optional
        Width of a centred running mean applied to the record first (the study's
        ``truth_lowpass_s``); the record must be at least this long.
    """
    ts = field.times_s
    end = t0_s + hours * 3600.0
    if t0_s < -1e-6 or end > ts[-1] + 1e-6:
        raise ValueError(f"record spans 0..{ts[-1] / 3600:.4g} h; a {hours:g} h run from "
                         f"{t0_s / 3600:.4g} h needs up to {end / 3600:.4g} h")
    if lowpass_s is not None:
        check_smoothing_window(field, lowpass_s)


def check_smoothing_window(field: CurrentField, window_s: float) -> None:
    """Raise unless the record is at least one smoothing window long."""
    length = record_span_s(field)
    if window_s > length + 1e-6:
        raise ValueError(f"record of {length / 3600:.4g} h is shorter than the "
                         f"{window_s / 3600:.4g} h smoothing window")


def check_site_latitude(field: CurrentField) -> None:
    """Raise when the record does not say where it was taken (the inertial period needs it)."""
    lat = field.latitude
    if not (np.isfinite(lat) and -90 <= lat <= 90):
        raise ValueError(f"site latitude is unknown ({lat}); pass --site-latitude DEG (the GP's "
                         "inertial period 2 pi / (2 Omega sin(lat)) depends on it)")


def gp_time_scale_warnings(field: CurrentField, window_days: float | None,
                           horizon_s: float | None = None) -> list[str]:
    """What a record is too short to teach the GP; empty when nothing is.

    With ``window_days`` (fitting):

    * shorter than one likelihood window;
    * shorter than the Rayleigh period of a tidal pair the kernel has separate terms for.

    With ``horizon_s`` (forecasting): a horizon longer than the record.
    """
    days = record_span_s(field) / _DAY
    out = []
    if window_days is not None and days < window_days:
        out.append(f"record of {days:.3g} days is shorter than the GP's {window_days:g}-day "
                   "window: the slow terms (meanders, sub-inertial) are not constrained")
    for (a, b), (pa, pb) in (_RAYLEIGH_PAIRS.items() if window_days is not None else ()):
        need = 1.0 / abs(1.0 / pa - 1.0 / pb) / 24.0
        if days < need:
            out.append(f"record of {days:.3g} days cannot separate the {a} and {b} tides "
                       f"(needs {need:.3g} days): their amplitudes are not identifiable")
    if horizon_s is not None and horizon_s > days * _DAY:
        out.append(f"forecast horizon {horizon_s / 3600:.4g} h is beyond the record's "
                   f"{days * 24:.4g} h")
    return out


def warn_gp_time_scales(field: CurrentField, window_days: float | None,
                        horizon_s: float | None = None) -> list[str]:
    """Issue :func:`gp_time_scale_warnings` as ``UserWarning`` and return them."""
    msgs = gp_time_scale_warnings(field, window_days, horizon_s)
    for msg in msgs:
        warnings.warn(msg, stacklevel=2)
    return msgs
