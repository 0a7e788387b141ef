"""What a current field offers a depth planner: ``mcttool ocean describe FILE``.

A planner that may operate between 40 and 200 m gains from moving only if the best depth is
not always the same. :func:`describe_field` measures that on hourly means of the speed (the
planners' step is an hour) and, from the sub-hourly residual, how the turbulence is correlated
over depth. Definitions (``z`` the bins within the planner's range, ``h`` the complete hours):

``hourly mean``
    mean of the finite speed samples with ``k * 3600 <= t < (k + 1) * 3600`` s since the
    field's first sample, for every hour ``k`` the record covers completely.
``depth_of_max_speed_m``
    per hour the bin ``z`` of the largest hourly-mean speed; its 5th, 25th, 50th, 75th and 95th
    percentiles over the hours (and the mean), m.
``fraction_hours_best_depth_not_shallowest``
    share of hours whose best bin is not the shallowest bin of the range.
``fraction_hours_profile_monotone``
    share of hours whose hourly-mean profile never rises with depth by more than
    ``monotone_tolerance_m_s`` (0.01 m/s, a choice: 10 storage steps of the shipped fields)
    from one bin to the next: the shallowest depth is then always at least as good.
``turbulence_depth_correlation_25m``
    the residual ``s - hourly mean`` (sub-hourly fluctuation) correlated (Pearson, over all
    samples of complete hours) between bins 25 m apart, averaged over the pairs within the
    range; ``turbulence_depth_correlation`` gives the same at 10, 25 and 50 m.
``power_gain_best_over_shallowest_percent``
    mean over the hours of ``100 (s_best^3 / s_shallowest^3 - 1)``: the hydrodynamic power the
    best bin offers over the shallowest (before any pumping cost), %. An hour whose shallowest
    mean speed is 0 has no finite ratio: it is left out of the mean and counted in
    ``n_hours_still_at_shallowest`` (NaN, null in JSON, if every hour is such an hour).
``mean_speed_m_s``
    mean of all finite speed samples per bin of the range, with ``depths_m``.
"""

from __future__ import annotations

import numpy as np

from mcttool.ocean.field import CurrentField

PLANNER_DEPTH_RANGE_M = (40.0, 200.0)   # the planners' allowed depths
HOUR_S = 3600.0
MIN_HOURS = 24                          # choice: a day of hourly profiles for percentiles
MAX_DT_S = 1800.0                       # at least two samples per hour for the residual
MONOTONE_TOLERANCE_M_S = 0.01
CORRELATION_SEPARATIONS_M = (10.0, 25.0, 50.0)


def _check_coverage(field: CurrentField, name: str, depth_range) -> None:
    z = field.depths
    lo, hi = depth_range
    if z[0] > lo or z[-1] < hi:
        raise ValueError(f"field {name} has depths {z[0]:g}..{z[-1]:g} m; describe needs "
                         f"{lo:g}..{hi:g} m")
    if not np.any((z >= lo) & (z <= hi)):      # spanned, but no bin inside: nothing to describe
        raise ValueError(f"field {name} has no depth bin within {lo:g}..{hi:g} m (the nearest "
                         f"are at {z[z < lo].max():g} and {z[z > hi].min():g} m); describe "
                         "needs at least one")
    if field.times_s.size < 2:     # no time step, no span
        raise ValueError(f"field {name} has {field.times_s.size} time sample(s); describe "
                         f"needs >= {MIN_HOURS} h of samples <= {MAX_DT_S:g} s apart")
    span_h = (field.times_s[-1] - field.times_s[0] + field.dt_s) / HOUR_S if z.size else 0.0
    if not span_h >= MIN_HOURS:
        raise ValueError(f"field {name} spans {span_h:.3g} h; describe needs >= {MIN_HOURS} h")
    if not field.dt_s <= MAX_DT_S:
        raise ValueError(f"field {name} has a time step of {field.dt_s:g} s; describe needs "
                         f"<= {MAX_DT_S:g} s (sub-hourly samples for the turbulence)")


def hourly_means(field: CurrentField, speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hourly means of ``speed`` (n_t, n_z) over the complete hours.

    Returns
    -------
    means : (n_h, n_z), m/s
    hour : (n_t,) int
        Index of each sample's hour in ``means``, -1 for samples of incomplete hours.
    """
    ts = field.times_s
    k = np.floor((ts + 1e-6) / HOUR_S).astype(int)
    n_exp = int(round(HOUR_S / field.dt_s))
    counts = np.bincount(k)
    complete = np.flatnonzero(counts >= n_exp)
    lookup = -np.ones(counts.size, int)
    lookup[complete] = np.arange(complete.size)
    hour = lookup[k]
    ok = np.isfinite(speed) & (hour >= 0)[:, None]
    sums = np.zeros((complete.size, speed.shape[1]))
    cnt = np.zeros_like(sums)
    np.add.at(sums, hour[hour >= 0], np.where(ok, speed, 0.0)[hour >= 0])
    np.add.at(cnt, hour[hour >= 0], ok[hour >= 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, sums / np.maximum(cnt, 1), np.nan), hour


def residual_depth_correlation(z, residual, separation_m) -> float:
    """Mean Pearson correlation of ``residual`` (n_t, n_z) between bins ``separation_m`` apart.

    Pairs are bins ``z_i`` and the bin nearest ``z_i + separation_m`` within a quarter of the
    separation; NaN when there is no such pair.
    """
    corrs = []
    for i, zi in enumerate(z):
        j = int(np.argmin(np.abs(z - zi - separation_m)))
        if j <= i or abs(z[j] - zi - separation_m) > 0.25 * separation_m:
            continue
        a, b = residual[:, i], residual[:, j]
        ok = np.isfinite(a) & np.isfinite(b)
        if ok.sum() > 2 and np.std(a[ok]) > 0 and np.std(b[ok]) > 0:
            corrs.append(np.corrcoef(a[ok], b[ok])[0, 1])
    return float(np.mean(corrs)) if corrs else float("nan")


def describe_field(field: CurrentField, name: str = "field",
                   depth_range=PLANNER_DEPTH_RANGE_M,
                   monotone_tolerance_m_s: float = MONOTONE_TOLERANCE_M_S) -> dict:
    """The planner-relevant statistics of a field (module docstring for the definitions).

    Parameters
    ----------
    field : CurrentField
    name : str
        Named in error messages (e.g. the file path).
    depth_range : (float, float), m
        The planner's allowed depths.
    monotone_tolerance_m_s : float, m/s

    Returns
    -------
    dict
        JSON-ready; keys as in the module docstring plus ``n_hours`` and ``depth_range_m``.

    Raises
    ------
    ValueError
        If the field lacks the depths, the hours or the sub-hourly samples needed.
    """
    _check_coverage(field, name, depth_range)
    from mcttool.ocean.coverage import check_not_degenerate
    try:    # all zeros (what the reference fill makes of an empty record): every ratio 0 / 0
        check_not_degenerate(field)
    except ValueError as exc:
        raise ValueError(f"field {name}: {exc}") from None
    sel = (field.depths >= depth_range[0]) & (field.depths <= depth_range[1])
    z = field.depths[sel]
    speed = np.asarray(field.speed, float)[:, sel]
    hourly_all, hour = hourly_means(field, speed)
    in_hours = hour >= 0
    resid = speed[in_hours] - hourly_all[hour[in_hours]]
    hourly = hourly_all[np.all(np.isfinite(hourly_all), axis=1)]
    if hourly.shape[0] == 0:       # every statistic below is over hours with a full profile
        empty = z[np.all(~np.isfinite(hourly_all), axis=0)]
        raise ValueError(f"field {name}: no complete hour has a mean speed at every depth of "
                         f"{z[0]:g}..{z[-1]:g} m" + (f" (no valid sample at {empty.tolist()} m)"
                                                   if empty.size else "")
                         + "; describe needs complete hourly profiles")
    best = z[np.argmax(hourly, axis=1)]
    rises = np.diff(hourly, axis=1) > monotone_tolerance_m_s
    corr = {f"{s:g}": residual_depth_correlation(z, resid, s) for s in CORRELATION_SEPARATIONS_M}
    pct = (5, 25, 50, 75, 95)
    return {
        "n_hours": int(hourly.shape[0]),
        "depth_range_m": [float(z[0]), float(z[-1])],
        "depth_of_max_speed_m": {**{f"p{p}": float(np.percentile(best, p)) for p in pct},
                                 "mean": float(np.mean(best))},
        "fraction_hours_best_depth_not_shallowest": float(np.mean(best > z[0])),
        "power_gain_best_over_shallowest_percent": _power_gain_percent(hourly),
        "n_hours_still_at_shallowest": int(np.sum(hourly[:, 0] <= 0.0)),
        "fraction_hours_profile_monotone": float(np.mean(~np.any(rises, axis=1))),
        "monotone_tolerance_m_s": float(monotone_tolerance_m_s),
        "turbulence_depth_correlation_25m": corr["25"],
        "turbulence_depth_correlation": corr,
        "depths_m": z.tolist(),
        "mean_speed_m_s": np.nanmean(speed, axis=0).tolist(),
    }


def _power_gain_percent(hourly: np.ndarray) -> float:
    """Mean over the hours with flow at the shallowest bin of ``100 (s_best^3 / s_0^3 - 1)``."""
    moving = hourly[:, 0] > 0.0
    if not np.any(moving):
        return float("nan")
    h = hourly[moving]
    return float(100.0 * np.mean((h.max(axis=1) / h[:, 0]) ** 3 - 1.0))


# ---------------------------------------------------------------- command line
def _cmd_describe(args) -> int:
    from mcttool.cli_util import emit_json
    from mcttool.ocean.cli import _read_field   # a folder or unreadable file named in one line
    if args.default and args.input:
        raise ValueError(f"give a field file ({args.input}) or --default {args.default}, not both")
    if args.default:
        from mcttool.ocean.default_data import default_path
        path = default_path(args.default)
    elif args.input:
        path = args.input
    else:
        raise ValueError("give a field file or --default NAME")
    result = {"input": str(path), **describe_field(_read_field(path), name=str(path))}
    if args.json:
        emit_json(result)
        return 0
    d = result["depth_of_max_speed_m"]
    print(f"{path}: {result['n_hours']} h, depths {result['depth_range_m'][0]:g}.."
          f"{result['depth_range_m'][1]:g} m")
    print(f"  depth of max speed p5/p50/p95  {d['p5']:g} / {d['p50']:g} / {d['p95']:g} m")
    print(f"  best depth not shallowest      {result['fraction_hours_best_depth_not_shallowest']:.3f}")
    still = result["n_hours_still_at_shallowest"]
    print(f"  power gain best vs shallowest  "
          f"{result['power_gain_best_over_shallowest_percent']:.2f} %"
          + (f" (over the hours with flow there; {still} h still)" if still else ""))
    print(f"  profile monotone               {result['fraction_hours_profile_monotone']:.3f}")
    print(f"  turbulence corr. at 25 m       {result['turbulence_depth_correlation_25m']:.3f}")
    return 0


def register_describe(sub) -> None:
    """Add ``ocean describe`` to the ``ocean`` sub-command parser ``sub``."""
    from mcttool.cli_util import add_json_flag
    from mcttool.ocean.default_data import DEFAULT_NAMES
    p = sub.add_parser("describe", help="what a field offers a depth planner (40-200 m)")
    p.add_argument("input", nargs="?", help="field file (.nc, .csv, .mat, ADCP instrument file)")
    p.add_argument("--default", choices=DEFAULT_NAMES, default=None,
                   help="describe a shipped default field instead of a file")
    add_json_flag(p)
    p.set_defaults(func=_cmd_describe)
