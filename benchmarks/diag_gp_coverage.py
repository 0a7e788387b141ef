"""Where the GP's 95 % intervals miss on a Florida Current section, and why.

For a shipped section (``--field summer|winter``) the GP is fitted on the training days 0-40
and 24 h forecasts are scored every 6 h over the held-out days 40-56, as in
``benchmarks/bench_gp.py``. Printed (and with ``--json`` one JSON object on stdout):

1. coverage of the 95 % intervals by lead time, by depth band and by held-out day, and the
   standardised error ``(truth - mean) / std`` (its std is 1 for calibrated intervals);
2. the squared forecast error split by the generator's parts. The field is re-drawn in memory
   from its generator and seed (:func:`mcttool.ocean.florida_current.section_components`; the
   shipped file is only read, and the re-drawn speed must match it to its storage resolution).
   The forecast mean is linear in the data, so the error is the sum of each part's error, and
   ``sum(e_part * e)`` over cells splits the mean squared error (standardised units). Each part
   is taken about its training-days mean; the speed minus the along-stream sum is its own part
   (``nonlinear``: reversals and the cross-stream flow);
3. the variance of each period relative to the training days (per bin, then averaged), and the
   ML factor of the signal variance on each forecast's conditioning window
   (:meth:`SpatioTemporalGP.signal_scale`);
4. ``--validate``: a split inside the training days (fit on days 0-30, score days 30-40) of the
   fitted (stationary) signal variance against ``adapt_signal_scale``: coverage, RMSE and the
   mean negative log predictive density per cell (a proper score, lower is better);
5. ``--seeds S1,S2,...``: the held-out scores, stationary and adaptive, on independent
   realisations of the same section generator and season (the sampling spread of a 16-day
   coverage).

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/diag_gp_coverage.py --field winter [--validate]
[--seeds 1,2,3] [--json]``. Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

DAY_S = 86400.0
LEAD_BUCKETS_H = ((0, 1), (1, 3), (3, 6), (6, 12), (12, 24))
DEPTH_BANDS_M = ((0, 50), (50, 100), (100, 150), (150, 200), (200, 250), (250, 330))


def _log(msg):
    print(msg, file=sys.stderr, flush=True)


def score(gp, full, first_day, last_day, observed_other=False):
    """Standardised errors, means, stds and truths of 24 h forecasts every 6 h."""
    last_s = min(last_day * DAY_S, float(full.times_s[-1])) - DAY_S
    origins = np.arange(first_day * DAY_S, last_s + 1e-6, 6 * 3600.0)
    out = {"origins_s": origins, "z": [], "mean": [], "std": [], "truth": []}
    for t0 in origins:
        fc = gp.forecast(t0, DAY_S, full.depths, observed=full, allow_other_field=observed_other)
        rows = np.searchsorted(full.times_s, fc.times_s[1:] - 1e-6)
        truth = full.speed[rows]
        out["z"].append((truth - fc.mean[1:]) / fc.std[1:])
        out["mean"].append(fc.mean[1:])
        out["std"].append(fc.std[1:])
        out["truth"].append(truth)
    return {k: np.asarray(v) for k, v in out.items()}


def summary(s):
    """Coverage, RMSE, mean predicted std and NLPD (per cell, nats) of a :func:`score` result."""
    z, err = s["z"], s["truth"] - s["mean"]
    nlpd = np.mean(0.5 * z ** 2 + np.log(s["std"]) + 0.5 * np.log(2 * np.pi))
    return {"coverage95": float(np.mean(np.abs(z) <= 1.96)),
            "rmse_m_s": float(np.sqrt(np.mean(err ** 2))),
            "mean_std_m_s": float(np.mean(s["std"])), "z_std": float(np.std(z)),
            "nlpd": float(nlpd)}


def breakdown(s, depths, dt_s):
    """Coverage and the std of the standardised error by lead, depth band and origin day."""
    z = s["z"]
    inside = np.abs(z) <= 1.96
    lead_h = np.arange(1, z.shape[1] + 1) * dt_s / 3600.0
    by_lead = {f"{a}-{b} h": [float(inside[:, k].mean()), float(z[:, k].std())]
               for a, b in LEAD_BUCKETS_H for k in [(lead_h > a) & (lead_h <= b)]}
    by_depth = {f"{a}-{b} m": [float(inside[:, :, k].mean()), float(z[:, :, k].std())]
                for a, b in DEPTH_BANDS_M for k in [(depths >= a) & (depths < b)]}
    day = np.floor(s["origins_s"] / DAY_S).astype(int)
    by_day = {f"day {d}": [float(inside[day == d].mean()), float(z[day == d].std()),
                           float(z[day == d].mean())] for d in np.unique(day)}
    return {"by_lead": by_lead, "by_depth": by_depth, "by_day": by_day}


def _regenerated_parts(full, name, train_end_s, sd):
    """The generator's parts (along-stream, standardised by ``sd``, about their training mean)."""
    from mcttool.ocean.default_data import SECTION_DAYS, SECTION_DEFAULTS, SECTION_ZMAX_M
    from mcttool.ocean.florida_current import PART_NAMES, section_components
    spec = SECTION_DEFAULTS[name]
    dt, dz = float(full.dt_s), float(np.diff(full.depths)[0])
    comp = section_components(SECTION_DAYS, dt, dz, spec["seed"], SECTION_ZMAX_M, spec["start"])
    along = sum(comp[k][0] for k in PART_NAMES)
    speed = np.hypot(along, sum(comp[k][1] for k in PART_NAMES))
    mismatch = float(np.max(np.abs(speed - full.speed)))
    raw = {k: comp[k][0] for k in PART_NAMES}
    raw["nonlinear"] = full.speed - along
    train = full.times_s <= train_end_s
    return {k: (v - v[train].mean(0)) / sd for k, v in raw.items()}, mismatch


def attribution(gp, full, name, s, train_end_s):
    """Split the forecasts' mean squared error (standardised) by generator part."""
    parts, mismatch = _regenerated_parts(full, name, train_end_s, gp._sd)
    ys = gp._standardise(full.speed)
    share = {k: 0.0 for k in parts}
    total, n = 0.0, 0
    for t0 in s["origins_s"]:
        i1 = int(np.searchsorted(full.times_s, t0 + 1e-6, side="right"))
        i0 = max(0, i1 - gp._n_window)
        sys_ = gp._system(full.times_s[i0:i1])
        fut = np.arange(i1, i1 + int(round(DAY_S / gp._dt)))
        terms, _ = gp._cross_kernels(full.times_s[i0:i1], full.times_s[fut], full.depths)
        k_t, k_z = terms[0]                  # the separable kernel has one signal term
        e = ys[fut] - k_t @ sys_.full_solve(ys[i0:i1]) @ k_z.T
        for k, x in parts.items():
            e_k = x[fut] - k_t @ sys_.full_solve(np.ascontiguousarray(x[i0:i1])) @ k_z.T
            share[k] += float(np.sum(e_k * e))
        total += float(np.sum(e ** 2))
        n += e.size
    return {"regenerated_max_diff_m_s": mismatch, "mse_standardised": total / n,
            "mean_predictive_var_standardised": float(np.mean((s["std"] / gp._sd) ** 2)),
            "share": {k: v / n for k, v in share.items()}}


def period_variance(full, train_end_s, periods_days):
    """Per-bin variance of each period over that of the training days, averaged over bins."""
    var_train = np.var(full.speed[full.times_s <= train_end_s], axis=0)
    out = {}
    for a, b in periods_days:
        rows = (full.times_s >= a * DAY_S) & (full.times_s < b * DAY_S)
        out[f"days {a:g}-{b:g}"] = float(np.mean(np.var(full.speed[rows], axis=0) / var_train))
    return out


def validate(full, train_end_day=30.0, score_end_day=40.0):
    """Fit on days 0..train_end, score days train_end..score_end: stationary vs adaptive."""
    from mcttool.ocean.gp import SpatioTemporalGP
    train = full.sel_time(0.0, train_end_day * DAY_S - 1.0)
    gp = SpatioTemporalGP().fit(train)
    adaptive = SpatioTemporalGP(optimize=False, adapt_signal_scale=True).fit(train)
    adaptive.log_theta = gp.log_theta.copy()          # the same fitted hyperparameters
    adaptive._sys_cache = {}
    return {"fit_days": [0.0, train_end_day], "score_days": [train_end_day, score_end_day],
            "stationary": summary(score(gp, full, train_end_day, score_end_day)),
            "adaptive": summary(score(adaptive, full, train_end_day, score_end_day))}


def realisations(name, seeds):
    """Held-out coverage and RMSE of the default GP on other seeds of the same section."""
    from mcttool.ocean.default_data import SECTION_DAYS, SECTION_DEFAULTS, SECTION_ZMAX_M
    from mcttool.ocean.florida_current import florida_current_section
    from mcttool.ocean.gp import SpatioTemporalGP
    rows = []
    for seed in seeds:
        full = florida_current_section(SECTION_DAYS, 600.0, 5.0, seed, zmax=SECTION_ZMAX_M,
                                       start=SECTION_DEFAULTS[name]["start"])
        train = full.sel_time(0.0, 40 * DAY_S - 1.0)
        gp = SpatioTemporalGP().fit(train)
        res = summary(score(gp, full, 40.0, 56.0, observed_other=True))
        adaptive = SpatioTemporalGP(optimize=False, adapt_signal_scale=True).fit(train)
        adaptive.log_theta = gp.log_theta.copy()          # the same fitted hyperparameters
        adaptive._sys_cache = {}
        res_a = summary(score(adaptive, full, 40.0, 56.0, observed_other=True))
        _log(f"  seed {seed}: coverage {res['coverage95']:.3f} (adaptive "
             f"{res_a['coverage95']:.3f}), RMSE {res['rmse_m_s']:.4f}")
        rows.append({"seed": int(seed), **res, "adaptive": res_a})
    return rows


def run(name, do_validate=False, seeds=()):
    from mcttool.ocean import load_default_field
    from mcttool.ocean.gp import SpatioTemporalGP
    full = load_default_field(name)
    train_end_s = 40 * DAY_S - 1.0
    _log(f"fitting the GP on days 0-40 of {name} ...")
    gp = SpatioTemporalGP().fit(full.sel_time(0.0, train_end_s))
    s = score(gp, full, 40.0, 56.0)
    scales = [gp.signal_scale(t0, observed=full) for t0 in s["origins_s"]]
    out = {"field": name, "heldout": summary(s), **breakdown(s, full.depths, full.dt_s),
           "hyperparameters": gp.hyperparameters(),
           "attribution_heldout": attribution(gp, full, name, s, train_end_s),
           "attribution_train_days": attribution(
               gp, full, name, score(gp, full, 4.0, 40.0), train_end_s),
           "variance_ratio": period_variance(full, train_end_s, ((0, 16), (16, 32), (24, 40),
                                                                 (40, 56))),
           "signal_scale_by_origin_day": {f"{t0 / DAY_S:.2f}": float(a) for t0, a in
                                          zip(s["origins_s"], scales)}}
    if do_validate:
        _log("validation split inside the training days ...")
        out["validation"] = validate(full)
    if seeds:
        _log(f"independent realisations {list(seeds)} ...")
        out["realisations"] = realisations(name, seeds)
    return out


def _print_table(res):
    h = res["heldout"]
    print(f"field {res['field']}: held-out coverage {h['coverage95']:.3f}, RMSE "
          f"{h['rmse_m_s']:.4f} m/s, mean std {h['mean_std_m_s']:.4f} m/s, z std {h['z_std']:.2f}")
    for key in ("by_lead", "by_depth", "by_day"):
        print(f"{key}: " + ", ".join(f"{k} {v[0]:.3f} (z std {v[1]:.2f})"
                                     for k, v in res[key].items()))
    for key in ("attribution_train_days", "attribution_heldout"):
        a = res[key]
        print(f"{key}: mse {a['mse_standardised']:.3f} (mean predictive variance "
              f"{a['mean_predictive_var_standardised']:.3f}) = " + " + ".join(
            f"{k} {v:.3f}" for k, v in a["share"].items()))
    print("variance ratio to the training days: " + ", ".join(
        f"{k} {v:.2f}" for k, v in res["variance_ratio"].items()))
    if "validation" in res:
        for k in ("stationary", "adaptive"):
            v = res["validation"][k]
            print(f"validation (fit 0-30, score 30-40) {k}: coverage {v['coverage95']:.3f}, "
                  f"RMSE {v['rmse_m_s']:.4f}, NLPD {v['nlpd']:.4f}")
    for r in res.get("realisations", []):
        a = r["adaptive"]
        print(f"seed {r['seed']}: held-out coverage {r['coverage95']:.3f}, RMSE "
              f"{r['rmse_m_s']:.4f}, NLPD {r['nlpd']:.4f}; adaptive {a['coverage95']:.3f}, "
              f"{a['rmse_m_s']:.4f}, {a['nlpd']:.4f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--field", choices=("summer", "winter"), default="winter")
    ap.add_argument("--validate", action="store_true",
                    help="fit on days 0-30 and score days 30-40 (inside the training days)")
    ap.add_argument("--seeds", default="", help="comma-separated seeds of other realisations")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    seeds = [int(x) for x in args.seeds.split(",") if x.strip()]
    res = run(args.field, args.validate, seeds)
    if args.json:
        from mcttool.cli_util import json_text
        sys.stdout.write(json_text(res, indent=None))
    else:
        _print_table(res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
