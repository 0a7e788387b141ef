"""Benchmark of the spatio-temporal GP: fit and forecast time, coverage and RMSE against baselines.

1. Fit with hyperparameter optimisation on a shipped default field (target <= 60 s):
   ``--field low|high`` the 30-day x 81-bin separable fields, ``--field summer|winter`` (or
   ``--kind section``) the training days 0-40 of the 56-day x 66-bin Florida Current sections.
2. Forecast 24 h at all bins (target <= 100 ms), timed over many origins.
3. Held-out days. Separable fields: an independent realisation (another seed, same shear).
   Sections: the record's held-out days 40-56, each forecast conditioned on the record up to
   its origin. 24 h forecasts every 6 h are scored:
   * coverage of the 95 % intervals (target 90–98 %);
   * RMSE of the GP, of persistence (the last profile held), and of scikit-learn's
     ``GaussianProcessRegressor``. The sklearn model (ARD RBF + white noise on time and depth,
     the same per-bin mean and scale) gets the same wall time for its fit as our GP. It fits on
     the largest random subsample of the training field it can take in that time (grown by
     1.4x, then bisected twice). It is then
     conditioned, without re-fitting, on the same number of cells from the last 4 days before
     each origin.

``--gaps`` applies the paper's data loss to training and held-out data (top 50 m lost to side
lobes, 3 % of ensembles lost); the truth stays complete. ``--kernel`` picks the GP kernel,
``--adapt-signal-scale`` turns on ``GPSettings.adapt_signal_scale``.

``--kernel components`` scores the two-component GP instead, the planner forecaster
``"gp_uv"`` (:class:`mcttool.ocean.gp_components.ComponentGP`, default settings, one
:class:`~mcttool.ocean.gp.SpatioTemporalGP` per velocity component, each with the default
kernel) fitted on the training field's ``east`` and ``north``, on the same origins, depths and
speed truth as the speed GP. On a separable field it is conditioned on the same independent
realisation (``--heldout-seed``), deliberately another record (``allow_other_field=True``):

* its speed forecast is the forecast's ``mean``, the mean speed under the two components'
  predictive Gaussians, noise included, as the forecaster returns it (computed, not sampled:
  :func:`mcttool.ocean.gp_components.combine_components`);
* its 95 % speed interval (``--interval``, JSON ``interval_method``) is by default the
  deterministic 2.5 % and 97.5 % quantiles of the speed under those Gaussians
  (``ComponentForecast.speed_interval``,
  :func:`mcttool.ocean.gp_components.speed_quantiles`); ``--interval draws`` takes instead the
  empirical quantiles of ``ComponentGP.n_samples`` (400) seeded draws (seed
  ``ComponentGP.seed``, 0) per cell from those Gaussians. Both read the speed's exact
  predictive marginal under the model (components independent), and the score is per cell;
  ``coverage95_by_method`` reports the coverage of both (the other one computed outside the
  timing). ``ComponentGP.sample_speeds`` is not used: its joint draws exclude the measurement
  noise and turbulence that the measured truth contains. ``coverage95_mean_std`` also reports
  the Gaussian reading, mean +- 1.96 std;
* ``forecast_ms`` times the forecast and the interval together; ``forecast_only_ms`` and
  ``interval_ms`` split it. ``combine_ms`` (and ``combine_cpu_ms``) times the forecast's
  speed/direction combination alone, ``combine_components`` rerun on the forecast's component
  means and stds after the timed forecast (it is part of ``forecast_only_ms``);
* ``fit_s`` is both components' fits, and scikit-learn (on speed, as above) gets that wall time.

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/bench_gp.py [--field low|high|summer|winter]
[--kernel separable|two_scale|components] [--interval quantiles|draws] [--adapt-signal-scale]
[--gaps] [--json]``. With
``--json`` one JSON object is printed on stdout; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import numpy as np
from threadpoolctl import threadpool_limits


def _log(msg):
    print(msg, file=sys.stderr, flush=True)


def _sklearn_fit(train, mu, sd, n, seed, budget_s):
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    rng = np.random.default_rng(seed)
    ts, z = train.times_s, train.depths
    valid = np.flatnonzero(np.isfinite(train.speed).ravel())
    idx = rng.choice(valid, size=min(n, valid.size), replace=False)
    it, iz = np.unravel_index(idx, (ts.size, z.size))
    x = np.column_stack([ts[it] / 86400.0, z[iz] / 100.0])
    y = (train.speed[it, iz] - mu[iz]) / sd[iz]
    kernel = (ConstantKernel(1.0) * RBF(length_scale=[1.0, 1.0], length_scale_bounds=(1e-3, 1e3))
              + WhiteKernel(0.1, noise_level_bounds=(1e-5, 10.0)))
    gpr = GaussianProcessRegressor(kernel=kernel, normalize_y=False, random_state=seed)
    start = time.perf_counter()
    # One BLAS thread, like the GP (GPSettings.blas_threads): on this shared 2-core machine
    # two spinning OpenBLAS threads slow small dense algebra down many times over.
    with warnings.catch_warnings(), threadpool_limits(limits=1):
        warnings.simplefilter("ignore")
        gpr.fit(x, y)
    return gpr, time.perf_counter() - start


def _largest_sklearn(train, mu, sd, budget_s, seed, refinements=2):
    """Largest subsample whose sklearn fit fits in ``budget_s``.

    Grow by 1.4x while the fit stays within budget (stop early when the next size, ~2.7x the
    cost, clearly would not fit). Then bisect between the last size within budget and the first
    one over it (or predicted over it), ``refinements`` times.
    """
    best, n, n_over = None, 200, None
    while True:
        gpr, fit_s = _sklearn_fit(train, mu, sd, n, seed, budget_s)
        _log(f"  sklearn: {n} points fitted in {fit_s:.1f} s (budget {budget_s:.1f} s)")
        if fit_s > budget_s:
            n_over = n
            break
        best = (gpr, fit_s, n)
        n_next = int(n * 1.4)
        if fit_s > budget_s / 2.5:
            n_over = n_next
            break
        n = n_next
    if best is None:
        raise RuntimeError(f"sklearn could not fit even {n} points in {budget_s:.1f} s")
    for _ in range(refinements):
        n_mid = (best[2] + n_over) // 2
        if n_mid <= best[2]:
            break
        gpr, fit_s = _sklearn_fit(train, mu, sd, n_mid, seed, budget_s)
        _log(f"  sklearn: {n_mid} points fitted in {fit_s:.1f} s (budget {budget_s:.1f} s)")
        if fit_s <= budget_s:
            best = (gpr, fit_s, n_mid)
        else:
            n_over = n_mid
    return best


def _sklearn_forecast(kernel, field, mu, sd, t0, t_new, n, seed):
    from sklearn.gaussian_process import GaussianProcessRegressor
    rng = np.random.default_rng(seed)
    ts, z = field.times_s, field.depths
    win = np.flatnonzero((ts <= t0 + 1e-6) & (ts > t0 - 4 * 86400.0))
    valid = np.flatnonzero(np.isfinite(field.speed[win]).ravel())
    idx = rng.choice(valid, size=min(n, valid.size), replace=False)
    it, iz = np.unravel_index(idx, (win.size, z.size))
    it = win[it]
    x = np.column_stack([ts[it] / 86400.0, z[iz] / 100.0])
    y = (field.speed[it, iz] - mu[iz]) / sd[iz]
    tt, zz = np.meshgrid(t_new, z, indexing="ij")
    with threadpool_limits(limits=1):
        gpr = GaussianProcessRegressor(kernel=kernel, optimizer=None).fit(x, y)
        pred = gpr.predict(np.column_stack([tt.ravel() / 86400.0, zz.ravel() / 100.0]))
    return mu + sd * pred.reshape(tt.shape)


def _with_adcp_gaps(field, seed, components=False):
    """The paper's data-loss pattern: the top 50 m lost to side lobes, 3 % of ensembles lost.

    With ``components`` the ``east`` and ``north`` velocities lose the same cells.
    """
    from mcttool.ocean import CurrentField
    rng = np.random.default_rng(seed)
    sp = field.speed.copy()
    sp[:, field.depths <= 50.0] = np.nan
    sp[rng.random(sp.shape[0]) < 0.03] = np.nan
    if not components:
        return CurrentField.from_arrays(field.times, field.depths, sp, attrs=field.ds.attrs)
    lost = np.isnan(sp)
    east, north = (np.where(lost, np.nan, field.ds[c].values) for c in ("east", "north"))
    return CurrentField.from_arrays(field.times, field.depths, sp, east=east, north=north,
                                    attrs=field.ds.attrs)


SEPARABLE_FIELDS = ("low", "high")
SECTION_FIELDS = ("summer", "winter")


def _fields(name, heldout_seed, heldout_days, quick):
    """Training field, conditioning field and truth for the held-out days, and the origins.

    Separable fields (``low``, ``high``): the shipped 30-day field trains; an independent
    realisation of ``heldout_days`` (seed ``heldout_seed``) is conditioned on and scored, origins
    from its 4th day. Section fields (``summer``, ``winter``): the shipped 56-day record's
    training days (0-40) train; its held-out days (40-56) are scored, each forecast conditioned
    on the record up to its origin.
    """
    from mcttool.ocean import load_default_field, synthetic_gulf_stream
    from mcttool.ocean.default_data import SECTION_HELD_OUT_DAYS, SECTION_TRAIN_DAYS
    day = 86400.0
    if name in SEPARABLE_FIELDS:
        train = load_default_field(name)
        held = synthetic_gulf_stream(6.0 if quick else heldout_days, train.dt_s,
                                     float(np.diff(train.depths)[0]), name, heldout_seed)
        if quick:
            train = train.sel_time(0, 8 * day - 1)
        return train, held, 4 * day, held.times_s[-1] - day, True
    full = load_default_field(name)
    a, b = SECTION_TRAIN_DAYS
    train = full.sel_time((b - 8 if quick else a) * day, b * day - 1)
    first, last = SECTION_HELD_OUT_DAYS
    last_s = min((first + 6 if quick else last) * day, full.times_s[-1])
    return train, full, first * day, last_s - day, False


def run(field="low", heldout_seed=4242, heldout_days=12.0, quick=False, gaps=False,
        kernel=None, shear=None, adapt_signal_scale=False):
    from mcttool.ocean.gp import SpatioTemporalGP

    name = shear if shear is not None else field
    train, held, first_s, last_s, other_record = _fields(name, heldout_seed, heldout_days,
                                                         quick)
    truth_field = held
    if gaps:
        if other_record:
            train = _with_adcp_gaps(train, seed=1)
            held = _with_adcp_gaps(held, seed=2)
        else:                     # the training days are part of the record: the same gaps
            offset_s = float((train.t0 - held.t0) / np.timedelta64(1, "s"))
            held = _with_adcp_gaps(held, seed=2)
            train = held.sel_time(offset_s, offset_s + float(train.times_s[-1]))
    _log(f"fitting the GP on {train} ...")
    options = {"adapt_signal_scale": bool(adapt_signal_scale)}
    gp = SpatioTemporalGP(**options) if kernel is None else SpatioTemporalGP(kernel=kernel,
                                                                              **options)
    start, cpu0 = time.perf_counter(), time.process_time()
    gp.fit(train)
    fit_s = time.perf_counter() - start
    fit_cpu_s = time.process_time() - cpu0        # the fit's own work, whatever else runs
    _log(f"  fit {fit_s:.1f} s, {gp.fit_info['iterations']} iterations, "
         f"{gp.fit_info['evaluations']} likelihood evaluations")
    if gaps:
        held = held.sel_depth(float(gp._z[0]), float(held.depths[-1]))
        truth_field = truth_field.sel_depth(float(gp._z[0]), float(truth_field.depths[-1]))
        train = train.sel_depth(float(gp._z[0]), float(train.depths[-1]))
    origins = np.arange(first_s, last_s + 1e-6, 6 * 3600.0)
    _log(f"held-out: {held}, {origins.size} origins")

    mu, sd = gp._mu, gp._sd
    _log("sizing scikit-learn to the same fit wall time ...")
    gpr, sk_fit_s, sk_n = _largest_sklearn(train, mu, sd, fit_s, seed=1)
    kernel = gpr.kernel_

    # An independent realisation on the training dates is another record by design.
    gp.forecast(origins[0], 86400.0, held.depths, observed=held,
                allow_other_field=other_record)             # builds the cached system
    times_ms, cpu_ms, sq_gp, sq_p, sq_sk, inside, count = [], [], 0.0, 0.0, 0.0, 0, 0
    sum_std = 0.0
    for k, t0 in enumerate(origins):
        t, c = time.perf_counter(), time.process_time()
        fc = gp.forecast(t0, 86400.0, held.depths, observed=held,
                         allow_other_field=other_record)
        times_ms.append((time.perf_counter() - t) * 1e3)
        cpu_ms.append((time.process_time() - c) * 1e3)
        t_new = fc.times_s[1:]
        truth = np.stack([truth_field.profile_at(tt) for tt in t_new])
        mean, std = fc.mean[1:], fc.std[1:]
        sq_gp += np.sum((truth - mean) ** 2)
        last = held.speed[np.flatnonzero(np.isfinite(held.speed[:, 0])
                                         & (held.times_s <= t0 + 1e-6))[-1]]
        sq_p += np.sum((truth - last) ** 2)
        sk = _sklearn_forecast(kernel, held, mu, sd, t0, t_new, sk_n, seed=100 + k)
        sq_sk += np.sum((truth - sk) ** 2)
        inside += int(np.sum(np.abs(truth - mean) <= 1.96 * std))
        sum_std += float(np.sum(std))
        count += truth.size
    rmse = {"gp": float(np.sqrt(sq_gp / count)), "persistence": float(np.sqrt(sq_p / count)),
            "sklearn": float(np.sqrt(sq_sk / count))}
    return {
        "fit_s": fit_s, "forecast_ms": float(np.median(times_ms)),
        "mean_std_m_s": sum_std / count, "adapt_signal_scale": bool(adapt_signal_scale),
        "forecast_ms_max": float(np.max(times_ms)), "coverage95": inside / count, "rmse": rmse,
        "sklearn_points": int(sk_n), "sklearn_fit_s": sk_fit_s,
        "sklearn_time_ratio": sk_fit_s / fit_s, "gp_cells": int(np.isfinite(train.speed).sum()),
        "n_origins": int(origins.size), "horizon_s": 86400.0,
        "shear": name if name in SEPARABLE_FIELDS else None, "field": name,
        "kind": "separable" if name in SEPARABLE_FIELDS else "section",
        "kernel": gp.settings.kernel, "gp_hyperparameters": gp.hyperparameters(),
        "gp_train_days": float(train.times_s[-1] + train.dt_s) / 86400.0,
        "heldout_seed": heldout_seed, "gp_iterations": gp.fit_info["iterations"],
        "gp_evaluations": gp.fit_info["evaluations"], "gp_status": gp.fit_info["status"],
        "gp_nll_per_obs": gp.fit_info["nll_per_obs"],
        "quick": bool(quick), "gaps": bool(gaps), "gp_missing_cells": gp.fit_info["n_missing"],
        "gp_bins": int(gp._z.size), "fit_cpu_s": fit_cpu_s,
        "forecast_cpu_ms": float(np.median(cpu_ms)), "load_average_1min": os.getloadavg()[0],
    }


INTERVAL_METHODS = ("quantiles", "draws")


def _speed_interval(fc, n_draws, seed):
    """2.5 % and 97.5 % quantiles of ``n_draws`` per-cell speed draws, (n_t, n_z) m/s each
    (``--interval draws``).

    The draws are seeded (``seed``) draws of ``|(u, v)|`` with ``u``, ``v`` from each cell's
    two component Gaussians (``fc.east_mean``, ``fc.east_std``, ``fc.north_mean``,
    ``fc.north_std``).
    """
    rng = np.random.default_rng(seed)
    draws = rng.standard_normal((2, n_draws) + fc.east_mean.shape)
    u = fc.east_mean + fc.east_std * draws[0]
    v = fc.north_mean + fc.north_std * draws[1]
    speed = np.sqrt(u * u + v * v)
    # Quantiles along the last axis, one cell's draws per row: about twice as fast as axis 0.
    lo, hi = np.quantile(speed.reshape(n_draws, -1).T, [0.025, 0.975], axis=1)
    return lo.reshape(fc.east_mean.shape), hi.reshape(fc.east_mean.shape)


def _interval(fc, method, gp):
    """The 95 % speed interval ``(lo, hi)`` of a ComponentForecast by ``method``."""
    if method == "draws":
        return _speed_interval(fc, gp.n_samples, gp.seed)
    return tuple(fc.speed_interval((0.025, 0.975)))


def run_components(field="summer", heldout_seed=4242, heldout_days=12.0, quick=False,
                   gaps=False, adapt_signal_scale=False, interval="quantiles"):
    """The two-component GP's speed forecasts, scored as :func:`run` scores the speed GP's;
    ``interval`` is how the timed 95 % speed interval is made (one of
    :data:`INTERVAL_METHODS`)."""
    from mcttool.ocean.gp_components import COMPONENTS, ComponentGP, combine_components

    if field not in SEPARABLE_FIELDS + SECTION_FIELDS:
        raise ValueError(f"field {field!r} is not one of "
                         f"{', '.join(SEPARABLE_FIELDS + SECTION_FIELDS)}")
    if interval not in INTERVAL_METHODS:
        raise ValueError(f"interval {interval!r} is not one of {', '.join(INTERVAL_METHODS)}")
    other = INTERVAL_METHODS[1 - INTERVAL_METHODS.index(interval)]
    train, held, first_s, last_s, other_record = _fields(field, heldout_seed, heldout_days,
                                                         quick)
    truth_field = held
    if gaps:
        if other_record:
            train = _with_adcp_gaps(train, seed=1, components=True)
            held = _with_adcp_gaps(held, seed=2, components=True)
        else:                     # the training days are part of the record: the same gaps
            offset_s = float((train.t0 - held.t0) / np.timedelta64(1, "s"))
            held = _with_adcp_gaps(held, seed=2, components=True)
            train = held.sel_time(offset_s, offset_s + float(train.times_s[-1]))
    _log(f"fitting the two-component GP on {train} ...")
    gp = ComponentGP(adapt_signal_scale=bool(adapt_signal_scale))
    start, cpu0 = time.perf_counter(), time.process_time()
    gp.fit(train)
    fit_s = time.perf_counter() - start
    fit_cpu_s = time.process_time() - cpu0
    info = gp.fit_info
    _log(f"  fit {fit_s:.1f} s, iterations " + ", ".join(
        f"{c} {info[c]['iterations']}" for c in COMPONENTS))
    z0 = float(gp.gps["east"]._z[0])
    if gaps:
        held = held.sel_depth(z0, float(held.depths[-1]))
        truth_field = truth_field.sel_depth(z0, float(truth_field.depths[-1]))
        train = train.sel_depth(z0, float(train.depths[-1]))
    origins = np.arange(first_s, last_s + 1e-6, 6 * 3600.0)
    _log(f"held-out: {held}, {origins.size} origins")

    # scikit-learn models the speed, standardised per bin as the speed GP would (its mu, sd).
    mu = np.nanmean(train.speed, axis=0)
    sd = np.nanstd(train.speed, axis=0)
    sd = np.where(sd > 1e-6, sd, 1e-6)
    _log("sizing scikit-learn to the same fit wall time ...")
    gpr, sk_fit_s, sk_n = _largest_sklearn(train, mu, sd, fit_s, seed=1)
    kernel = gpr.kernel_

    # An independent realisation on the training dates is another record by design.
    first = gp.forecast(origins[0], 86400.0, held.depths, observed=held,
                        allow_other_field=other_record)         # builds the cached systems
    _interval(first, interval, gp)            # compiles (once per machine) and loads a kernel
    times_ms, fc_ms, int_ms, cpu_ms, comb_ms, comb_cpu_ms = [], [], [], [], [], []
    sq_gp = sq_vec = sq_p = sq_sk = 0.0
    inside = inside_other = inside_gauss = count = 0
    sum_std = sum_width = 0.0
    comp = {c: {"sq": 0.0, "inside": 0} for c in COMPONENTS}
    for k, t0 in enumerate(origins):
        t, c = time.perf_counter(), time.process_time()
        fc = gp.forecast(t0, 86400.0, held.depths, observed=held,
                         allow_other_field=other_record)
        t_mid = time.perf_counter()
        lo, hi = _interval(fc, interval, gp)
        t_end = time.perf_counter()
        times_ms.append((t_end - t) * 1e3)
        fc_ms.append((t_mid - t) * 1e3)
        int_ms.append((t_end - t_mid) * 1e3)
        cpu_ms.append((time.process_time() - c) * 1e3)
        t, c = time.perf_counter(), time.process_time()
        combine_components(fc.east_mean, fc.east_std, fc.north_mean, fc.north_std)
        comb_ms.append((time.perf_counter() - t) * 1e3)
        comb_cpu_ms.append((time.process_time() - c) * 1e3)
        lo_other, hi_other = (a[1:] for a in _interval(fc, other, gp))       # not timed
        t_new = fc.times_s[1:]
        truth = np.stack([truth_field.profile_at(tt) for tt in t_new])
        mean, std, lo, hi = fc.mean[1:], fc.std[1:], lo[1:], hi[1:]
        sq_gp += np.sum((truth - mean) ** 2)
        sq_vec += np.sum((truth - np.hypot(fc.east_mean[1:], fc.north_mean[1:])) ** 2)
        last = held.speed[np.flatnonzero(np.isfinite(held.speed[:, 0])
                                         & (held.times_s <= t0 + 1e-6))[-1]]
        sq_p += np.sum((truth - last) ** 2)
        sk = _sklearn_forecast(kernel, held, mu, sd, t0, t_new, sk_n, seed=100 + k)
        sq_sk += np.sum((truth - sk) ** 2)
        inside += int(np.sum((truth >= lo) & (truth <= hi)))
        inside_other += int(np.sum((truth >= lo_other) & (truth <= hi_other)))
        inside_gauss += int(np.sum(np.abs(truth - mean) <= 1.96 * std))
        sum_std += float(np.sum(std))
        sum_width += float(np.sum(hi - lo))
        for name in COMPONENTS:
            c_truth = np.stack([truth_field.profile_at(tt, var=name) for tt in t_new])
            c_mean, c_std = getattr(fc, name + "_mean")[1:], getattr(fc, name + "_std")[1:]
            comp[name]["sq"] += np.sum((c_truth - c_mean) ** 2)
            comp[name]["inside"] += int(np.sum(np.abs(c_truth - c_mean) <= 1.96 * c_std))
        count += truth.size
    rmse = {"gp": float(np.sqrt(sq_gp / count)), "persistence": float(np.sqrt(sq_p / count)),
            "sklearn": float(np.sqrt(sq_sk / count))}
    return {
        "fit_s": fit_s, "forecast_ms": float(np.median(times_ms)),
        "forecast_only_ms": float(np.median(fc_ms)), "interval_ms": float(np.median(int_ms)),
        "combine_ms": float(np.median(comb_ms)), "combine_cpu_ms": float(np.median(comb_cpu_ms)),
        "mean_std_m_s": sum_std / count, "mean_interval_width_m_s": sum_width / count,
        "adapt_signal_scale": bool(adapt_signal_scale),
        "forecast_ms_max": float(np.max(times_ms)), "coverage95": inside / count,
        "coverage95_mean_std": inside_gauss / count, "rmse": rmse, "interval_method": interval,
        "coverage95_by_method": {interval: inside / count, other: inside_other / count},
        "rmse_mean_vector_speed": float(np.sqrt(sq_vec / count)),
        "components": {name: {"rmse": float(np.sqrt(v["sq"] / count)),
                              "coverage95": v["inside"] / count} for name, v in comp.items()},
        "speed_draws": gp.n_samples, "draw_seed": gp.seed, "scored_cells": int(count),
        "sklearn_points": int(sk_n), "sklearn_fit_s": sk_fit_s,
        "sklearn_time_ratio": sk_fit_s / fit_s, "gp_cells": int(np.isfinite(train.speed).sum()),
        "n_origins": int(origins.size), "horizon_s": 86400.0,
        "shear": field if field in SEPARABLE_FIELDS else None, "field": field,
        "kind": "separable" if field in SEPARABLE_FIELDS else "section", "kernel": "components",
        "component_kernel": gp.gps["east"].settings.kernel,
        "gp_hyperparameters": gp.hyperparameters(),
        "gp_train_days": float(train.times_s[-1] + train.dt_s) / 86400.0,
        "heldout_seed": heldout_seed if other_record else None,
        "gp_iterations": {c: info[c]["iterations"] for c in COMPONENTS},
        "gp_evaluations": {c: info[c]["evaluations"] for c in COMPONENTS},
        "gp_status": {c: info[c]["status"] for c in COMPONENTS},
        "gp_nll_per_obs": {c: info[c]["nll_per_obs"] for c in COMPONENTS},
        "quick": bool(quick), "gaps": bool(gaps),
        "gp_missing_cells": {c: info[c]["n_missing"] for c in COMPONENTS},
        "gp_bins": int(gp.gps["east"]._z.size), "fit_cpu_s": fit_cpu_s,
        "forecast_cpu_ms": float(np.median(cpu_ms)), "load_average_1min": os.getloadavg()[0],
    }


def _print_components(res):
    size = f"{res['gp_train_days']:.0f} d x {res['gp_bins']} bins"
    print(f"{'quantity (field ' + res['field'] + ', two-component GP)':40s} {'value':>10s}  target")
    print(f"{'fit, both components (' + size + ') s':40s} {res['fit_s']:10.1f}  <= 60")
    print(f"{'24 h forecast + interval, median ms':40s} {res['forecast_ms']:10.1f}  <= 100")
    print(f"{'  of which forecast / interval, ms':40s} {res['forecast_only_ms']:10.1f} "
          f"/ {res['interval_ms']:.1f}")
    print(f"{'  speed/direction combination, ms':40s} {res['combine_ms']:10.1f} "
          f"(CPU {res['combine_cpu_ms']:.1f})")
    print(f"{'24 h forecast + interval, max ms':40s} {res['forecast_ms_max']:10.1f}")
    print(f"{'fit / forecast CPU time, s / ms':40s} {res['fit_cpu_s']:10.1f} "
          f"/ {res['forecast_cpu_ms']:.1f}  (load average {res['load_average_1min']:.1f})")
    label = f"95 % interval coverage ({res['interval_method']})"
    print(f"{label:40s} {res['coverage95']:10.3f}  0.90..0.98")
    for method, cov in res["coverage95_by_method"].items():
        if method != res["interval_method"]:
            print(f"{'  with the ' + method + ' interval (untimed)':40s} {cov:10.3f}")
    print(f"{'95 % coverage, mean +- 1.96 std':40s} {res['coverage95_mean_std']:10.3f}")
    print(f"{'mean predicted std m/s':40s} {res['mean_std_m_s']:10.4f}")
    for k, v in res["rmse"].items():
        print(f"{'RMSE ' + k + ' m/s':40s} {v:10.4f}")
    print(f"{'sklearn points (same fit time)':40s} {res['sklearn_points']:10d}")
    its = ", ".join(f"{c} {n}" for c, n in res["gp_iterations"].items())
    print(f"GP optimiser iterations: {its}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--field", choices=SEPARABLE_FIELDS + SECTION_FIELDS, default=None,
                    help="shipped default field (default: low, or summer with --kind section)")
    ap.add_argument("--kind", choices=("separable", "section"), default="separable",
                    help="old separable fields or the Florida Current sections")
    ap.add_argument("--shear", choices=SEPARABLE_FIELDS, default=None,
                    help="separable field by its shear (same as --field low|high)")
    ap.add_argument("--kernel", choices=("separable", "two_scale", "components"), default=None,
                    help="GP kernel (default: GPSettings' default); components: the "
                         "two-component GP ('gp_uv')")
    ap.add_argument("--interval", choices=INTERVAL_METHODS, default="quantiles",
                    help="components: the timed 95 %% speed interval from the deterministic "
                         "quantiles (default) or from 400 seeded draws per cell")
    ap.add_argument("--adapt-signal-scale", action="store_true",
                    help="scale the signal variance per forecast window (GPSettings)")
    ap.add_argument("--heldout-seed", type=int, default=4242,
                    help="seed of the held-out realisation (separable fields, both GPs)")
    ap.add_argument("--quick", action="store_true", help="8 training days (smoke run)")
    ap.add_argument("--gaps", action="store_true",
                    help="ADCP-like data loss: top 50 m and 3 %% of ensembles missing")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from mcttool.cli_util import json_text

    name = args.field or args.shear or ("summer" if args.kind == "section" else "low")
    if args.kernel == "components":
        res = run_components(name, args.heldout_seed, quick=args.quick, gaps=args.gaps,
                             adapt_signal_scale=args.adapt_signal_scale, interval=args.interval)
        if args.json:
            sys.stdout.write(json_text(res, indent=None))
        else:
            _print_components(res)
        return 0
    res = run(name, args.heldout_seed, quick=args.quick, gaps=args.gaps, kernel=args.kernel,
              adapt_signal_scale=args.adapt_signal_scale)
    if args.json:
        sys.stdout.write(json_text(res, indent=None))
        return 0
    size = f"{res['gp_train_days']:.0f} d x {res['gp_bins']} bins"
    print(f"{'quantity (field ' + res['field'] + ', kernel ' + res['kernel'] + ')':40s} "
          f"{'value':>10s}  target")
    print(f"{'fit (' + size + ', hyperopt) s':40s} {res['fit_s']:10.1f}  <= 60")
    print(f"{'24 h forecast, all bins, median ms':40s} {res['forecast_ms']:10.1f}  <= 100")
    print(f"{'24 h forecast, max ms':40s} {res['forecast_ms_max']:10.1f}")
    print(f"{'fit / forecast CPU time, s / ms':40s} {res['fit_cpu_s']:10.1f} "
          f"/ {res['forecast_cpu_ms']:.1f}  (load average {res['load_average_1min']:.1f})")
    print(f"{'95 % interval coverage':40s} {res['coverage95']:10.3f}  0.90..0.98")
    print(f"{'mean predicted std m/s':40s} {res['mean_std_m_s']:10.4f}")
    for k, v in res["rmse"].items():
        print(f"{'RMSE ' + k + ' m/s':40s} {v:10.4f}")
    print(f"{'sklearn points (same fit time)':40s} {res['sklearn_points']:10d}  vs "
          f"{res['gp_cells']} cells for the GP")
    print(f"{'sklearn fit s / GP fit s':40s} {res['sklearn_time_ratio']:10.2f}")
    print(f"GP optimiser: {res['gp_iterations']} iterations, {res['gp_status']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
