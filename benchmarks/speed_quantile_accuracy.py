"""Accuracy study of :func:`mcttool.ocean.gp_components.speed_quantiles`.

The criterion, set before measuring: over the grid below, the 2.5 %, 50 % and 97.5 %
quantiles within 1e-4 of the speed's standard deviation (from
:func:`~mcttool.ocean.gp_components.combine_components`) of a converged reference. The 0.1 %
and 99.9 % quantiles are reported too.

* Grid: ``s_u = 1``, ``s_v / s_u`` in 1 ... 1/100 (8 values), ``|m| / s_u`` in 0 ... 1000
  (17 values), mean directions 0, 10, 30, 45, 60, 80 and 90 degrees from the ``u`` axis (the
  larger std): 952 cells.
* Reference: ``P(S <= s)`` on the near rule's substitution ``x = s sin(theta)`` with 200
  Gauss-Legendre nodes over the outer mean +- 12 outer stds, solved by Newton steps kept
  inside a bisection bracket (60 steps); it moves by < 1e-10 of the speed std with 320
  nodes over +- 14 stds (``--check``). Its ``P(S <= s)`` at its quantiles is checked against
  30-digit mpmath quadratures (the integral over ``x`` split at ``|x| = s``) at a few cells.
* ``--sweep`` repeats the study for other node counts of the two rules (the shipped ones are
  ``_GH_NODES``, ``_GL_NODES``).

Run: ``PYTHONPATH=. .venv/bin/python benchmarks/speed_quantile_accuracy.py [--sweep]
[--check] [--numpy]`` (about a minute; ``--check`` adds one more).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.special import ndtr, ndtri

from mcttool.ocean import gp_components as gc

PROBS = (0.025, 0.5, 0.975, 0.001, 0.999)
CRITERION = 1e-4                     # of the speed std, for the first three of PROBS


def grid():
    """(m_u, s_u, m_v, s_v) of the study's cells."""
    ratios = [1, 0.7, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01]
    mags = [0, 0.03, 0.1, 0.3, 0.6, 1, 1.5, 2, 3, 5, 7, 10, 20, 30, 100, 300, 1000]
    dirs = np.radians([0, 10, 30, 45, 60, 80, 90])
    r, m, d = (a.ravel() for a in np.meshgrid(ratios, mags, dirs, indexing="ij"))
    return m * np.cos(d), np.ones(r.size), m * np.sin(d), r.astype(float)


def _reference_cdf(s, mo, so, mi, si, n, window):
    """``P(S <= s)`` and the speed's pdf with x = s sin(theta), n Gauss-Legendre nodes."""
    t, w = np.polynomial.legendre.leggauss(n)
    ta = np.arcsin(np.clip((mo - window * so) / s, -1, 1))
    tb = np.arcsin(np.clip((mo + window * so) / s, -1, 1))
    c, h = 0.5 * (ta + tb), 0.5 * (tb - ta)
    th = c + h * t[:, None]
    x, r = s * np.sin(th), s * np.cos(th)
    po = np.exp(-0.5 * ((x - mo) / so) ** 2) / (np.sqrt(2 * np.pi) * so)
    g = ndtr((r - mi) / si) - ndtr((-r - mi) / si)
    gp = (np.exp(-0.5 * ((r - mi) / si) ** 2) + np.exp(-0.5 * ((r + mi) / si) ** 2)) / (
        np.sqrt(2 * np.pi) * si)
    return h * np.sum(w[:, None] * po * g * r, 0), h * s * np.sum(w[:, None] * po * gp, 0)


def reference_quantiles(mu, su, mv, sv, p, n=200, window=12.0, steps=60):
    """Converged quantiles (module docstring), with the kernel's choice of the outer
    component (all the grid's stds are > 0)."""
    c = gc._OUTER_C
    u_out = su * np.hypot(mu, c * su) <= sv * np.hypot(mv, c * sv)
    mo, so = np.where(u_out, np.abs(mu), np.abs(mv)), np.where(u_out, su, sv)
    mi, si = np.where(u_out, np.abs(mv), np.abs(mu)), np.where(u_out, sv, su)
    lo = np.zeros(mu.size)
    hi = np.hypot(mu, mv) + 40.0 * np.hypot(su, sv)
    s = 0.5 * (lo + hi)
    for _ in range(steps):
        F, f = _reference_cdf(s, mo, so, mi, si, n, window)
        below = F < p
        lo, hi = np.where(below, s, lo), np.where(below, hi, s)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            new = s - (F - p) / f
        s = np.where((new > lo) & (new < hi), new, 0.5 * (lo + hi))
    return s


def mpmath_cdf(mu, su, mv, sv, s, digits=30):
    """``P(|(u, v)| <= s)`` by mpmath: the integral over u of N(u) P(|v| <= sqrt(s^2 - u^2)),
    split at the disc's edge and at the Gaussian's centre."""
    import mpmath as mp
    with mp.workdps(digits):
        mu, su, mv, sv, s = (mp.mpf(float(x)) for x in (mu, su, mv, sv, s))

        def integrand(u):
            r = mp.sqrt(max(s * s - u * u, 0))
            return (mp.npdf(u, mu, su) * (mp.ncdf(r, mv, sv) - mp.ncdf(-r, mv, sv)))

        pts = sorted({-s, s} | {x for x in (mu - 8 * su, mu, mu + 8 * su) if -s < x < s})
        return float(mp.quad(integrand, pts))


def study(n_gh=gc._GH_NODES, n_gl=gc._GL_NODES, native=True, reference=None):
    """Worst errors (of the speed std) per probability, the worst cell, and evaluations."""
    mu, su, mv, sv = grid()
    _, sd, _, _ = gc.combine_components(mu, su, mv, sv)
    rows = {}
    for p in PROBS:
        ref = reference[p]
        pp = np.full(mu.size, p)
        q, evals = gc._solve_quantiles(mu, su, mv, sv, pp, ndtri(pp), n_gh, n_gl, native)
        err = np.abs(q - ref) / sd
        k = int(np.argmax(err))
        rows[p] = (float(err.max()), (mu[k], su[k], mv[k], sv[k]), float(evals.mean()),
                   int(evals.max()))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", action="store_true", help="other node counts of the rules")
    ap.add_argument("--check", action="store_true",
                    help="the reference against a finer one and against mpmath")
    ap.add_argument("--numpy", action="store_true", help="the numpy twin, not the C kernel")
    args = ap.parse_args(argv)
    mu, su, mv, sv = grid()
    reference = {p: reference_quantiles(mu, su, mv, sv, p) for p in PROBS}
    if args.check:
        _, sd, _, _ = gc.combine_components(mu, su, mv, sv)
        for p in (0.025, 0.975):
            fine = reference_quantiles(mu, su, mv, sv, p, n=320, window=14.0)
            print(f"reference vs 320 nodes, p {p}: {np.max(np.abs(fine - reference[p]) / sd):.1e}"
                  " of the speed std")
        for k in (0, 200, 466, 700, 951):
            for p in (0.025, 0.975):
                F = mpmath_cdf(mu[k], su[k], mv[k], sv[k], reference[p][k])
                print(f"mpmath P(S <= reference) - p at cell {k} "
                      f"({mu[k]:.3g}, 1, {mv[k]:.3g}, {sv[k]:g}), p {p}: {F - p:.1e}")
    configs = [(gc._GH_NODES, gc._GL_NODES)]
    if args.sweep:
        configs += [(10, 24), (12, 24), (16, 24), (14, 16), (14, 20), (14, 28)]
    ok = True
    for n_gh, n_gl in configs:
        rows = study(n_gh, n_gl, not args.numpy, reference)
        print(f"Gauss-Hermite {n_gh}, Gauss-Legendre {n_gl}:")
        for p, (err, cell, ev_mean, ev_max) in rows.items():
            print(f"  p {p:5.3f}: worst error {err:.1e} of the speed std at (m_u, s_u, m_v, s_v)"
                  f" = ({cell[0]:.3g}, {cell[1]:g}, {cell[2]:.3g}, {cell[3]:g}); evaluations"
                  f" mean {ev_mean:.2f}, max {ev_max}")
        if (n_gh, n_gl) == configs[0]:
            ok = all(rows[p][0] <= CRITERION for p in PROBS[:3])
    print("criterion (<= 1e-4 of the speed std at p = 0.025, 0.5, 0.975):",
          "met" if ok else "NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
