"""Two-component (east, north) GP forecaster for reversing flows.

A reversing tide has its speed peak twice per M2 cycle (flood and ebb), a signal the speed GP's
M2 term cannot describe; each velocity component, by contrast, oscillates once per cycle.
:class:`ComponentGP` fits one :class:`~mcttool.ocean.gp.SpatioTemporalGP` per component through
that class's public ``fit``/``forecast`` and combines the two Gaussian forecasts into speed and
direction.

**Component as a GP input.** The speed GP models ``speed(t, z) = mu(z) + sigma(z) (f + eps)``
with ``mu``, ``sigma`` the per-bin mean and standard deviation of its training data, and a field
holds non-negative speeds only. Each component ``c`` is therefore passed as
``y = a (c - c_0)``, with ``c_0`` one training range below the smallest training value and
``a <= 1`` fixed at fit time so the training values fall within ``[0, 2]`` m/s and conditioning
data may leave the training range by a margin before the field's 5 m/s limit. The GP
standardises per bin, so the affine map changes nothing in the model:
``(y - mu_y) / sigma_y = (c - mu_c) / sigma_c``; forecasts are mapped back with ``c = y / a + c_0``,
``std_c = std_y / a``.

**Speed and direction from two Gaussians.** With ``u ~ N(m_u, s_u^2)`` and ``v ~ N(m_v, s_v^2)``
per cell, taken independent (the components are fitted separately, so their cross-covariance is
not modelled), the speed ``S = sqrt(u^2 + v^2)`` is Rice-distributed when ``s_u = s_v`` and has
no closed form otherwise. The linearisation ``E S ~ |m|`` fails exactly where a reversing flow
matters, at slack water (``|m| -> 0``, where the mean speed stays near ``s sqrt(pi/2)``).
:func:`combine_components` computes the speed's mean and std and the direction's circular
std ``sqrt(-2 ln R)``, ``R = |E[(u, v) / S]|``, deterministically; the direction itself is that
of the mean vector, in degrees clockwise from north, toward which the water flows.

* The second moment is exact: ``E S^2 = q = m_u^2 + s_u^2 + m_v^2 + s_v^2``.
* ``S = (4 pi)^(-1/2) int_0^inf (1 - exp(-t S^2)) t^(-3/2) dt`` and
  ``1 / S = pi^(-1/2) int_0^inf exp(-t S^2) t^(-1/2) dt``, with the Gaussian's
  ``E exp(-t u^2) = (1 + 2 t s_u^2)^(-1/2) exp(-t m_u^2 / (1 + 2 t s_u^2))`` and
  ``E u exp(-t u^2) = E exp(-t u^2) m_u / (1 + 2 t s_u^2)``, make ``E S`` and ``E[(u, v) / S]``
  one-dimensional integrals of smooth functions: the kink of ``|(u, v)|`` at the origin, which
  makes a product rule in ``(u, v)`` converge slowly at slack water, does not enter them.
* In ``tau = q t``, with ``a_u = s_u^2 / q``, ``b_u = m_u^2 / q`` (and ``a_v``, ``b_v``) and
  ``M(tau) = E exp(-tau S^2 / q)``, both need the one function
  ``exp(-tau) expm1(D)``, ``D = ln M + tau >= 0``:
  ``E S = sqrt(q) (1 - J)`` and ``var S = q J (2 - J)`` with
  ``J = (4 pi)^(-1/2) int exp(-tau) expm1(D) tau^(-3/2) d tau``, whose integrand is ``>= 0``,
  so a small speed std is not the difference of two nearly equal numbers; and
  ``E[u / S] = m_u q^(-1/2) (1 - K_u)`` with
  ``K_u = -pi^(-1/2) int exp(-tau) (expm1(D) - 2 tau a_u) / (1 + 2 tau a_u) tau^(-1/2) d tau``,
  and ``1 - R^2 = a_u + a_v + b_u K_u (2 - K_u) + b_v K_v (2 - K_v)``, so a small direction
  spread is not ``1 - R`` of an ``R`` near 1 either.
* The integrals use the trapezoidal rule under the double-exponential substitution
  ``tau = exp(1/2 + sinh(y))`` (:class:`_LaplaceRule`): 46 nodes, step 0.16 in ``y``, shared by
  all cells. The step is the largest of 0.24, 0.22, 0.2, 0.18, 0.16 and 0.14 that keeps the
  speed mean and std within 1e-6 of the speed std and the circular std within 1e-3 of itself
  for ``s_v / s_u`` down to 1/100 (the tighter of the two), on a grid of 900 cases
  (``s_v / s_u`` from 1 to 0, ``|m| / s_u`` from 0 to 10^4, five mean directions) against a
  converged rule (221 nodes, step 0.04), itself within 1e-10 of 40-digit mpmath values. Its
  worst errors there: 5.0e-8 of the speed std in the mean, 6.6e-8 in the std, and in the
  circular std 2.1e-5 of itself for ``s_v / s_u >= 1/20``, 5.4e-4 at 1/100 and 0.06 degrees
  anywhere (at slack water with one std zero, where the spread is ~200 degrees). The spread's
  error grows for a strong flow whose cross-flow std is much smaller than its along-flow std:
  the integrands of ``K`` carry the along-flow variance, which cancels only in the integral.
  ``tests/ocean/test_gp_components_combination.py`` checks all of this, the Rice distribution
  for ``s_u = s_v`` and 200 000 seeded draws at and away from slack water.

**Speed quantiles.** :func:`speed_quantiles` (and :meth:`ComponentForecast.speed_interval`)
inverts ``F(s) = P(S <= s)`` per cell, deterministically:

* Of the two components, the *outer* one ``x ~ N(m_o, s_o^2)`` is the one with the smaller
  ``s sqrt(m^2 + (2.5 s)^2)``; the other, ``y ~ N(m_i, s_i^2)``, enters through
  ``G(r) = P(|y| <= r)``, a difference of two normal CDFs, so that
  ``F(s) = E_x[G(sqrt(s^2 - x^2))]`` (``G = 0`` off the disc) and ``F'(s)``, ``F''(s)`` are
  one-dimensional integrals too. The choice keeps ``G`` smooth on the scale of the outer
  Gaussian: in a strong flow with equal stds the outer component is the cross-flow one, and
  where the cross-flow std is much larger than the along-flow one it is the along-flow one. A
  zero std is always outer, which makes ``F`` exact (one node); both zero give ``S = |m|``.
* Two rules, chosen per evaluation. Where the disc's edge ``|x| = s``, at which
  ``G(sqrt(s^2 - x^2))`` has a square-root kink, lies beyond 7 outer stds of ``m_o``, or
  beyond 2 with the point ``(s, 0)`` beyond 6 stds of ``(m_o, m_i)`` (``G`` is then ~0 at the
  kink), 14 Gauss-Hermite nodes of the outer Gaussian ("far"). Elsewhere ("near", at and
  around slack water) ``x = s sin(theta)``, ``r = s cos(theta)``, which removes the kink, and
  24 Gauss-Legendre nodes on the window of ``theta`` where ``|x - m_o| <= 5 s_o``.
* Start: the Jensen-Solomon normal approximation of ``(S^2)^h`` (from the first three
  cumulants of ``S^2``); then Halley steps, safeguarded by a bisection bracket (and a doubling
  reach while the bracket is open), until the Newton estimate of the distance to the root is
  below 1e-3 of the delta-method std ``sqrt(var(S^2) / (4 E S^2))`` (1e-13 where ``F`` is
  exact); the Halley step from there is the answer.
* Accuracy criterion, set before the study: the 2.5 %, 50 % and 97.5 % quantiles within 1e-4
  of the speed std over 952 cells (``s_v / s_u`` from 1 to 1/100, ``|m| / s_u`` from 0 to
  1000, seven mean directions) against a converged reference (200 nodes over +- 12 stds,
  unchanged to 2e-11 of the speed std with 320 over +- 14, its ``F`` within 4e-13 of 30-digit
  mpmath values). Worst errors of the shipped rules: 7.3e-6 (2.5 %), 4.6e-6 (50 %) and
  1.5e-5 (97.5 %) of the speed std; 8.2e-5 at 0.1 % and 3.8e-4 at 99.9 %, where the window's
  truncation at 5 stds shows. 10 or 12 Gauss-Hermite nodes give 1.4e-4 and 6.4e-5 at 97.5 %,
  20 Gauss-Legendre nodes 6.3e-4 (``benchmarks/speed_quantile_accuracy.py --sweep``).
* The kernel is C (``mcttool/_native/speed_quantiles.c``, compiled into the plant's cache
  folder like the MPC kernels, see :mod:`mcttool.control.kernels`), one root at a time;
  without a compiler, or with ``MCTTOOL_SPEED_KERNEL=numpy``, its numpy twin runs the same
  algorithm vectorised over the roots. ``tests/ocean/test_speed_quantiles.py`` checks both.
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass

import numpy as np

from mcttool.ocean.field import CurrentField
from mcttool.ocean.gp import GPSettings, SpatioTemporalGP, gp_from_dict, gp_to_dict
from mcttool.random_streams import derived_seed

COMPONENTS = ("east", "north")
# A component's training range is mapped onto at most [1, 2] m/s (scale min(1, 1 / range)),
# leaving room up to the field's 5 m/s plausibility limit for data outside the training range.
_SPAN_M_S = 1.0
FORMAT = "mcttool.ocean.gp_components/1"


@dataclass
class ComponentForecast:
    """Forecast of the two components and the speed and direction they imply.

    ``mean``/``std`` are the speed's (m/s), so the object reads like
    :class:`mcttool.ocean.gp.Forecast` where only speed is used.

    Attributes
    ----------
    times_s, depths : arrays, s and m
    mean, std : (n_t, n_z), m/s
        Speed mean and standard deviation (see the module docstring).
    east_mean, east_std, north_mean, north_std : (n_t, n_z), m/s
    direction_deg : (n_t, n_z), degrees clockwise from north (toward)
    direction_std_deg : (n_t, n_z), degrees
        Circular standard deviation ``sqrt(-2 ln R)`` of the direction, ``R`` the length of
        the mean unit vector.
    t0_s : float, s
    n_conditioning : int
        Observed cells conditioned on (both components).
    std_exact : bool
        Both component stds exact (see :class:`mcttool.ocean.gp.Forecast`).
    """

    times_s: np.ndarray
    depths: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    east_mean: np.ndarray
    east_std: np.ndarray
    north_mean: np.ndarray
    north_std: np.ndarray
    direction_deg: np.ndarray
    direction_std_deg: np.ndarray
    t0_s: float
    n_conditioning: int
    std_exact: bool

    def speed_interval(self, probs=(0.025, 0.975)) -> np.ndarray:
        """Quantiles of the speed under the two component Gaussians, per cell.

        Parameters
        ----------
        probs : sequence of float, each within (0, 1)

        Returns
        -------
        ndarray (len(probs), n_t, n_z), m/s
            See :func:`speed_quantiles`; ``lo, hi = fc.speed_interval()`` is the central 95 %
            interval.
        """
        return speed_quantiles(self.east_mean, self.east_std, self.north_mean,
                               self.north_std, probs)


@dataclass(frozen=True)
class _LaplaceRule:
    """A quadrature rule for the combination's integrals over ``tau`` in ``(0, inf)``.

    The trapezoidal rule in ``y`` under the double-exponential (exp-sinh) substitution
    ``tau = exp(shift + sinh(y))``, on ``y = y_min, y_min + step, ..., y_max``. An integrand
    analytic near the positive axis and decaying algebraically at both ends then decays
    double-exponentially in ``y``, and the rule's error falls like ``exp(-const / step)``
    (Takahasi and Mori) until the truncation at ``y_min``, ``y_max`` dominates. The
    integrands here fall like ``tau^(3/2)`` towards 0 and like ``tau^-1`` to ``tau^-2``
    towards infinity (in ``ln tau``), hence the asymmetric ends.
    """

    step: float
    y_min: float
    y_max: float
    shift: float = 0.5

    def nodes(self):
        """(tau, weight) with the substitution's Jacobian in the weight."""
        n = int(round((self.y_max - self.y_min) / self.step)) + 1
        y = self.y_min + self.step * np.arange(n)
        tau = np.exp(self.shift + np.sinh(y))
        return tau, self.step * np.cosh(y) * tau


# The combination's rule, chosen by the accuracy study of the module docstring.
_RULE = _LaplaceRule(step=0.16, y_min=-3.3, y_max=3.9)
_TAU_BIG = 700.0          # exp(-tau) > 1e-304 below it, and every exponent below stays finite
_CHUNK = 256              # cells per pass: (n, 256) temporaries stay in the CPU cache


def _combine_chunk(a_u, a_v, b_u, b_v, tau, w_speed, w_unit):
    """``(J, -K_u, -K_v)`` of 1-D arrays of cells (the notation of the module docstring), from
    the nodes ``tau`` (all ``<= 700`` or all ``> 700``) with the weights of ``J`` and ``K``."""
    t = tau[:, None]
    e = np.exp(-t)
    x_u, x_v = (2.0 * t) * a_u, (2.0 * t) * a_v
    l_sum = np.log1p(x_u + x_v + x_u * x_v)            # ln((1 + x_u) (1 + x_v))
    p_u, p_v = 1.0 / (1.0 + x_u), 1.0 / (1.0 + x_v)
    if tau[0] <= _TAU_BIG:
        # D = ln M + tau = tau (b_u x_u / (1 + x_u) + b_v x_v / (1 + x_v)) + (x_u + x_v
        # - l_sum) / 2, each term >= 0 and the sum <= tau <= 700
        d = t * (b_u * (x_u * p_u) + b_v * (x_v * p_v)) + 0.5 * ((x_u + x_v) - l_sum)
        em = e * np.expm1(d)
    else:
        # exp(-tau) < 1e-304, so the difference cancels nothing; ln M is formed directly (as
        # D - tau it would be lost in rounding against tau)
        em = np.exp(-0.5 * l_sum - t * (b_u * p_u + b_v * p_v)) - e
    # exp(-tau) expm1(D - ln(1 + x)) = exp(-tau) (expm1(D) - x) / (1 + x)
    return (w_speed @ em, w_unit @ ((em - e * x_u) * p_u), w_unit @ ((em - e * x_v) * p_v))


@functools.lru_cache(maxsize=8)
def _node_groups(rule: _LaplaceRule):
    """The rule's nodes split at ``tau = 700``, each group with the weights of ``J`` and
    ``K``."""
    tau, w = rule.nodes()
    return [(tau[sel], w[sel] * tau[sel] ** -1.5 / (2.0 * np.sqrt(np.pi)),
             w[sel] * tau[sel] ** -0.5 / np.sqrt(np.pi))
            for sel in (tau <= _TAU_BIG, tau > _TAU_BIG) if np.any(sel)]


def _combine(mu, su, mv, sv, rule: _LaplaceRule | None = None):
    """Speed mean, speed std and circular std (degrees) of 1-D arrays of cells (``rule``
    default ``_RULE``)."""
    groups = _node_groups(rule or _RULE)
    q = mu * mu + su * su + mv * mv + sv * sv
    still = q == 0.0                   # u = v = 0 surely: speed 0, the direction atan2(0, 0)
    q_safe = np.where(still, 1.0, q)
    a_u, a_v, b_u, b_v = (x * x / q_safe for x in (su, sv, mu, mv))
    j, k_u, k_v = (np.zeros(mu.size) for _ in range(3))
    for lo in range(0, mu.size, _CHUNK):
        part = slice(lo, lo + _CHUNK)
        for g in groups:
            dj, du, dv = _combine_chunk(a_u[part], a_v[part], b_u[part], b_v[part], *g)
            j[part] += dj
            k_u[part] -= du
            k_v[part] -= dv
    j = np.where(still, 0.0, j)
    speed = np.sqrt(q) * (1.0 - j)
    std = np.sqrt(q * np.clip(j * (2.0 - j), 0.0, None))
    # -2 ln R = -ln R^2, R^2 = b_u (1 - K_u)^2 + b_v (1 - K_v)^2; near R = 1 through
    # 1 - R^2 = a_u + a_v + b_u K_u (2 - K_u) + b_v K_v (2 - K_v), which does not form 1 - R
    r2 = b_u * (1.0 - k_u) ** 2 + b_v * (1.0 - k_v) ** 2
    one_minus_r2 = a_u + a_v + b_u * k_u * (2.0 - k_u) + b_v * k_v * (2.0 - k_v)
    near_one = one_minus_r2 < 0.5
    minus_log_r2 = np.where(near_one, -np.log1p(-np.where(near_one, one_minus_r2, 0.0)),
                            -np.log(np.maximum(r2, 1e-24)))
    circ = np.where(still, 0.0, np.degrees(np.sqrt(np.maximum(minus_log_r2, 0.0))))
    return speed, std, circ


def combine_components(east_mean, east_std, north_mean, north_std, n_samples: int = 400,
                       seed: int = 0):
    """Speed mean/std, direction and its circular std from independent Gaussian components.

    Deterministic: a quadrature of the exact integrals (module docstring), vectorised over
    cells in chunks so that its temporaries stay small.

    Parameters
    ----------
    east_mean, east_std, north_mean, north_std : arrays that broadcast together, m/s
    n_samples, seed : int
        Ignored (the combination does not sample); accepted for callers that pass them.

    Returns
    -------
    (speed_mean, speed_std, direction_deg, direction_std_deg)
        Arrays of the broadcast shape: the speed's mean and standard deviation (m/s), the
        direction of the mean vector (degrees clockwise from north, toward) and the circular
        standard deviation ``sqrt(-2 ln R)`` of the direction (degrees), ``R`` the length of
        the mean unit vector ``E[(u, v) / |(u, v)|]``, floored at 1e-12.
    """
    mu, su, mv, sv = (np.asarray(a, float) for a in np.broadcast_arrays(
        east_mean, east_std, north_mean, north_std))
    speed, std, circ = _combine(*(a.ravel() for a in (mu, su, mv, sv)))
    direction = np.degrees(np.arctan2(mu, mv)) % 360.0
    return speed.reshape(mu.shape), std.reshape(mu.shape), direction, circ.reshape(mu.shape)


# The speed quantiles' rules and iteration, chosen by the accuracy study of the module docstring.
_GH_NODES = 14            # Gauss-Hermite nodes of the "far" rule
_GL_NODES = 24            # Gauss-Legendre nodes of the "near" rule
_WINDOW = 5.0             # the near rule spans the outer mean +- _WINDOW outer stds
_FAR = 7.0                # the far rule when |x| = s lies >= _FAR outer stds beyond its mean,
_KINK = 2.0               # or >= _KINK with the point (s, 0) >= _POINT stds from the mean
_POINT = 6.0
_OUTER_C = 2.5            # outer component: the smaller std sqrt(mean^2 + (_OUTER_C std)^2)
_STEP_TOL = 1e-3          # stop when the root is within _STEP_TOL delta-method stds of the speed
_EXACT_TOL = 1e-13        # ... and where F is exact (a known outer component), to rounding
_MAX_EVALS = 60
_QUANTILE_SOURCE = "_native/speed_quantiles.c"


@functools.lru_cache(maxsize=4)
def _quantile_rules(n_gh: int, n_gl: int):
    """(Gauss-Hermite nodes, weights summing to 1) of the standard normal and Gauss-Legendre
    (nodes, weights) on [-1, 1], as contiguous float64 arrays."""
    t_h, w_h = np.polynomial.hermite_e.hermegauss(n_gh)
    t_l, w_l = np.polynomial.legendre.leggauss(n_gl)
    return tuple(np.ascontiguousarray(a, float)
                 for a in (t_h, w_h / w_h.sum(), t_l, w_l))


def quantile_library_file():
    """The compiled speed-quantile kernel's file (compiled if needed), or None when
    :func:`quantile_library` uses the numpy twin."""
    from mcttool.plant.backends import c_compiler, kernel_library_path
    if quantile_library() is None:
        return None
    return kernel_library_path(_QUANTILE_SOURCE, "speed_quantiles", c_compiler())[0]


@functools.lru_cache(maxsize=1)
def quantile_library():
    """The compiled speed-quantile kernel (ctypes library), or None when there is no C
    compiler, the compilation fails (with a warning) or ``MCTTOOL_SPEED_KERNEL=numpy`` asks for
    the numpy twin (:func:`speed_quantiles` then runs the same algorithm in numpy)."""
    from mcttool.plant.backends import load_kernel
    lib = load_kernel(_QUANTILE_SOURCE, "speed_quantiles", "the speed-quantile kernel",
                      "MCTTOOL_SPEED_KERNEL")
    if lib is None:
        return None
    d, i, ptr = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
    lib.speed_quantiles.argtypes = ([i] + [ptr] * 8 + [i, ptr, ptr, i, ptr, ptr]
                                    + [d] * 6 + [i])
    lib.speed_quantiles.restype = None
    return lib


def _quantile_setup(mu, su, mv, sv, z):
    """Per root: the outer/inner means (>= 0) and stds and the start (Jensen-Solomon) and
    scale (delta-method std) of the iteration, as the C kernel forms them."""
    au, av = np.abs(mu), np.abs(mv)
    ku, kv = su * np.hypot(au, _OUTER_C * su), sv * np.hypot(av, _OUTER_C * sv)
    u_out = ku <= kv
    mo, so = np.where(u_out, au, av), np.where(u_out, su, sv)
    mi, si = np.where(u_out, av, au), np.where(u_out, sv, su)
    # the first three cumulants of S^2 over 2^(j-1) (j-1)!
    u2, v2, mu2, mv2 = su * su, sv * sv, au * au, av * av
    th0 = u2 + mu2 + v2 + mv2
    th1 = u2 * (u2 + 2.0 * mu2) + v2 * (v2 + 2.0 * mv2)
    th2 = u2 * u2 * (u2 + 3.0 * mu2) + v2 * v2 * (v2 + 3.0 * mv2)
    h = np.clip(1.0 - 2.0 * th0 * th2 / (3.0 * th1 * th1), 0.1, 1.0)
    base = np.maximum(1.0 + th1 * h * (h - 1.0) / (th0 * th0)
                      + z * h * np.sqrt(2.0 * th1) / th0, 1e-3)
    scale = np.sqrt(th1 / (2.0 * th0))
    start = np.maximum(np.sqrt(th0 * base ** (1.0 / h)), 0.01 * scale)
    return mo, so, mi, si, start, scale


def _inner(r, mi, si):
    """``G(r) = P(|y| <= r)``, ``G'``, ``G''`` for ``y ~ N(mi, si^2)`` (numpy)."""
    from scipy.special import erfc
    a, b = (r - mi) / si, (r + mi) / si
    pa = np.exp(-0.5 * a * a) / np.sqrt(2.0 * np.pi)
    pb = np.exp(-0.5 * b * b) / np.sqrt(2.0 * np.pi)
    g = 0.5 * erfc(-a * np.sqrt(0.5)) - 0.5 * erfc(b * np.sqrt(0.5))
    return g, (pa + pb) / si, -(pa * a + pb * b) / (si * si)


def _eval_far(s, mo, so, mi, si, t, w):
    """(F, f, f') of the far rule (numpy twin of ``eval_far``), roots along the last axis."""
    x = mo + so * t[:, None]
    r2 = s * s - x * x
    inside = r2 > 0.0
    r = np.sqrt(np.where(inside, r2, 1.0))
    g, gp, gpp = _inner(r, mi, si)
    sr = s / r
    w = np.where(inside, w[:, None], 0.0)
    return (np.sum(w * g, 0), np.sum(w * gp * sr, 0),
            np.sum(w * (gpp * sr * sr - gp * x * x / (r * r * r)), 0))


def _eval_near(s, mo, so, mi, si, t, w):
    """(F, f, f') of the near rule (numpy twin of ``eval_near``)."""
    ta = np.arcsin(np.clip((mo - _WINDOW * so) / s, -1.0, 1.0))
    tb = np.arcsin(np.clip((mo + _WINDOW * so) / s, -1.0, 1.0))
    c, h = 0.5 * (ta + tb), 0.5 * (tb - ta)
    th = c + h * t[:, None]
    sn, cs = np.sin(th), np.cos(th)
    x, r = s * sn, s * cs
    zo = (x - mo) / so
    po = np.exp(-0.5 * zo * zo) / (np.sqrt(2.0 * np.pi) * so)
    g, gp, gpp = _inner(r, mi, si)
    wk = h * w[:, None]
    return (np.sum(wk * po * g * r, 0), np.sum(wk * po * gp * s, 0),
            np.sum(wk * po * ((-zo / so) * sn * gp * s + gpp * cs * s + gp), 0))


def _quantiles_numpy(mu, su, mv, sv, p, z, rules=None):
    """The numpy twin of the C kernel ``speed_quantiles``: 1-D arrays of roots in, (quantiles,
    evaluations per root) out."""
    gh_t, gh_w, gl_t, gl_w = rules or _quantile_rules(_GH_NODES, _GL_NODES)
    out = np.hypot(mu, mv)
    evals = np.zeros(mu.size, int)
    todo = np.flatnonzero((su != 0.0) | (sv != 0.0))
    mo, so, mi, si, s, scale = _quantile_setup(mu[todo], su[todo], mv[todo], sv[todo],
                                               np.broadcast_to(z, mu.shape)[todo])
    p = p[todo]
    tol = np.where(so == 0.0, _EXACT_TOL, _STEP_TOL) * scale
    lo, hi = np.zeros(todo.size), np.full(todo.size, np.inf)
    last, reach = np.full(todo.size, np.inf), scale.copy()
    act = np.arange(todo.size)
    for it in range(_MAX_EVALS):
        if act.size == 0:
            break
        ss = s[act]
        F, f, fp = (np.empty(act.size) for _ in range(3))
        # The far rule where the kink of G at |x| = s carries no weight (as in the C kernel).
        with np.errstate(divide="ignore", invalid="ignore"):
            lin = (ss - mo[act]) / so[act]
        far = ((so[act] == 0.0) | (lin >= _FAR)
               | ((lin >= _KINK) & (np.hypot(lin, mi[act] / si[act]) >= _POINT)))
        for sel, fun, t, w in ((far, _eval_far, gh_t, gh_w), (~far, _eval_near, gl_t, gl_w)):
            if np.any(sel):
                k = act[sel]
                F[sel], f[sel], fp[sel] = fun(ss[sel], mo[k], so[k], mi[k], si[k], t, w)
        evals[todo[act]] = it + 1
        g = F - p[act]
        below = g < 0.0
        lo[act] = np.where(below, ss, lo[act])
        hi[act] = np.where(below, hi[act], ss)
        den = 2.0 * f * f - g * fp
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(f > 0.0, np.where(den > 0.0, -2.0 * g * f / den, -g / f), np.nan)
        new = ss + step
        l, h, r = lo[act], hi[act], reach[act]
        inside = (new > l) & (new < h)
        # Converged when the Newton estimate of the distance to the root, or the bracket, is
        # below the tolerance: the Halley step from there is taken (a small Halley step alone
        # is not convergence: in a flat tail it is bounded by the curvature, not by the
        # distance).
        done = ((f > 0.0) & (np.abs(g) <= tol[act] * f)) | (h - l <= tol[act])
        # Outside the bracket, or not half the last step (a tail, where F is flat): widen by
        # a doubling reach while one side is open, else bisect.
        ok = inside & (done | (np.abs(step) <= 0.5 * last[act]))
        new = np.where(ok, new, np.where(np.isinf(h), ss + r, np.where(
            l == 0.0, np.maximum(0.5 * h, h - r), 0.5 * (l + h))))
        reach[act] = np.where(ok, r, 2.0 * r)
        last[act] = np.abs(new - ss)
        s[act] = new
        act = act[~(done & (inside | (h - l <= tol[act])))]
    out[todo] = s
    return out, evals


def _solve_quantiles(mu, su, mv, sv, p, z, n_gh=_GH_NODES, n_gl=_GL_NODES, native=True):
    """Quantiles and evaluations per root of contiguous 1-D float64 roots (``z`` the standard
    normal quantile of ``p``), in the C kernel when ``native`` and it is available."""
    rules = _quantile_rules(n_gh, n_gl)
    lib = quantile_library() if native else None
    if lib is None:
        return _quantiles_numpy(mu, su, mv, sv, p, z, rules)
    out = np.empty(p.size)
    evals = np.empty(p.size, np.intc)
    gh_t, gh_w, gl_t, gl_w = rules
    lib.speed_quantiles(p.size, *(a.ctypes.data for a in (mu, su, mv, sv, p, z, out, evals)),
                        n_gh, gh_t.ctypes.data, gh_w.ctypes.data, n_gl, gl_t.ctypes.data,
                        gl_w.ctypes.data, _WINDOW, _FAR, _KINK, _POINT, _OUTER_C, _STEP_TOL,
                        _MAX_EVALS)
    return out, evals


def speed_quantiles(east_mean, east_std, north_mean, north_std, probs=(0.025, 0.975)):
    """Quantiles of the speed ``|(u, v)|`` of independent Gaussian components, deterministic.

    ``P(S <= s)`` is a one-dimensional integral over one component with the other's normal
    CDF in closed form, solved for ``s`` by a safeguarded Halley iteration (module
    docstring). Runs in the compiled kernel ``mcttool/_native/speed_quantiles.c`` when a C
    compiler is available, else in its numpy twin (the same algorithm).

    Parameters
    ----------
    east_mean, east_std, north_mean, north_std : arrays that broadcast together, m/s
        Each cell's component Gaussians ``u ~ N(east_mean, east_std^2)``,
        ``v ~ N(north_mean, north_std^2)``; stds >= 0 (a zero std is a known component).
    probs : float or sequence of float, each within (0, 1)

    Returns
    -------
    ndarray (len(probs),) + broadcast shape, m/s
        The quantile for each probability (``lo, hi = speed_quantiles(...)`` for two); NaN
        where a mean is not finite.
    """
    from scipy.special import ndtri
    probs = np.atleast_1d(np.asarray(probs, float))
    if probs.ndim != 1 or probs.size == 0:
        raise ValueError(f"probs {probs.tolist()} must be a non-empty sequence of floats")
    bad = probs[~((probs > 0.0) & (probs < 1.0))]
    if bad.size:
        raise ValueError(f"probability {bad[0]:g} must be within (0, 1) exclusive")
    mu, su, mv, sv = (np.asarray(a, float) for a in np.broadcast_arrays(
        east_mean, east_std, north_mean, north_std))
    for name, a in (("east_std", su), ("north_std", sv)):
        wrong = ~(a >= 0.0) | ~np.isfinite(a)
        if np.any(wrong):
            raise ValueError(f"{name} {a[wrong].flat[0]:g} m/s must be finite and >= 0")
    shape, n = mu.shape, mu.size
    unknown = ~(np.isfinite(mu) & np.isfinite(mv))           # e.g. a cell without data
    if np.any(unknown):
        mu, mv = np.where(unknown, 0.0, mu), np.where(unknown, 0.0, mv)
    # One root per (probability, cell), probabilities outermost.
    roots = [np.ascontiguousarray(np.tile(a.ravel(), probs.size)) for a in (mu, su, mv, sv)]
    p = np.ascontiguousarray(np.repeat(probs, n))
    out = _solve_quantiles(*roots, p, np.ascontiguousarray(ndtri(p)))[0]
    out = out.reshape((probs.size,) + shape)
    out[:, unknown] = np.nan
    return out


def _component_field(field: CurrentField, name: str, offset: float, scale: float):
    """The component ``name`` as a CurrentField's speed, ``scale (c - offset)``."""
    if name not in field.ds:
        raise ValueError(f"field has no {name!r} component (has {sorted(field.ds.data_vars)}); "
                         "the two-component GP needs east and north")
    c = np.asarray(field.ds[name].values, float)
    y = scale * (c - offset)
    with np.errstate(invalid="ignore"):
        out = (y < 0) | (y > 5.0)
    if np.any(out):
        bad = c[out].flat[0]
        raise ValueError(f"{name} velocity {bad:.3g} m/s is outside the range the component GP "
                         f"was fitted for, {offset:.3g}..{offset + 5.0 / scale:.3g} m/s")
    return CurrentField.from_arrays(field.times, field.depths, y, attrs=field.ds.attrs)


def component_seed(seed: int, i: int) -> int:
    """The seed of component ``i``'s posterior draws under ``seed``:
    :func:`~mcttool.random_streams.derived_seed` of the two, distinct for every pair (``seed +
    i`` gave the north draws of seed 0 the east draws of seed 1)."""
    return derived_seed(seed, i)


class ComponentGP:
    """One :class:`SpatioTemporalGP` per velocity component, combined into speed and direction.

    Parameters
    ----------
    settings : GPSettings, optional
        Shared by both components.
    n_samples : int, 10..100000
        Draws per cell for a caller that samples each cell's speed from the forecast's
        component Gaussians (e.g. an empirical interval); the forecast itself does not sample.
        Saved with the model.
    seed : int
        Seed for such draws; saved with the model.
    **overrides
        Fields of :class:`GPSettings`.
    """

    def __init__(self, settings: GPSettings | None = None, n_samples: int = 400, seed: int = 0,
                 **overrides):
        if not (isinstance(n_samples, (int, np.integer)) and 10 <= n_samples <= 100000):
            raise ValueError(f"n_samples {n_samples} must be an integer within 10..100000")
        self.settings = settings
        self.overrides = overrides
        self.n_samples = int(n_samples)
        self.seed = int(seed)
        self.gps: dict = {}
        self.maps: dict = {}
        self.fit_info: dict = {}

    def fit(self, field: CurrentField) -> "ComponentGP":
        """Fit both components on ``field`` (regular time grid, ``east`` and ``north``)."""
        self._observed = {}                 # the maps below change what it holds
        for name in COMPONENTS:
            if name not in field.ds:
                raise ValueError(f"field has no {name!r} component (has "
                                 f"{sorted(field.ds.data_vars)}); the two-component GP needs "
                                 "east and north")
            c = np.asarray(field.ds[name].values, float)
            lo, hi = float(np.nanmin(c)), float(np.nanmax(c))
            span = max(hi - lo, 1e-3)
            scale = min(1.0, _SPAN_M_S / span)
            offset = lo - span          # training data map onto [scale span, 2 scale span]
            self.maps[name] = (offset, scale)
            gp = SpatioTemporalGP(self.settings, **self.overrides)
            self.gps[name] = gp.fit(_component_field(field, name, offset, scale))
            self.fit_info[name] = gp.fit_info
        return self

    def _require_fit(self):
        if set(self.gps) != set(COMPONENTS):
            raise RuntimeError("ComponentGP.fit(field) must run before forecasting")

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None,
                 include_noise=True, allow_other_field=False) -> ComponentForecast:
        """Forecast both components and combine them into speed and direction.

        Parameters
        ----------
        t0_s, horizon_s, depths, dt_s, include_noise
            As in :meth:`SpatioTemporalGP.forecast` (s, s, m, s).
        observed : CurrentField, optional
            Conditioning data with ``east`` and ``north`` (same bins and step as the training
            field); default the training field. Where it covers the training period each
            component must hold the training data (the fingerprint each component GP stored at
            fit), else ValueError.
        allow_other_field : bool
            Condition on a record other than the training one (e.g. an independent held-out
            realisation on the same grid and dates) without the fingerprint check; passed to
            both component GPs.

        Returns
        -------
        ComponentForecast
        """
        self._require_fit()
        parts = {}
        for name in COMPONENTS:
            offset, scale = self.maps[name]
            obs = self._observed_component(observed, name)
            fc = self.gps[name].forecast(t0_s, horizon_s, depths, dt_s=dt_s, observed=obs,
                                         include_noise=include_noise,
                                         allow_other_field=allow_other_field)
            parts[name] = (fc, fc.mean / scale + offset, fc.std / scale)
        (fe, me, se), (fn, mn, sn) = parts["east"], parts["north"]
        speed, speed_std, direction, dir_std = combine_components(me, se, mn, sn)
        return ComponentForecast(times_s=fe.times_s, depths=fe.depths, mean=speed, std=speed_std,
                                 east_mean=me, east_std=se, north_mean=mn, north_std=sn,
                                 direction_deg=direction, direction_std_deg=dir_std,
                                 t0_s=fe.t0_s, n_conditioning=fe.n_conditioning
                                 + fn.n_conditioning, std_exact=fe.std_exact and fn.std_exact)

    def sample_speeds(self, t0_s, horizon_s, depths, n, seed, dt_s=None,
                      observed=None, allow_other_field=False) -> np.ndarray:
        """``n`` posterior draws of the speed from ``t0_s``.

        One joint draw of each component (:meth:`SpatioTemporalGP.sample_fields`, Matheron's
        rule; component ``i`` seeded by :func:`component_seed`, so that no two seeds share a
        component's draws), combined as ``sqrt(east^2 + north^2)``. The
        components are independent in this model, so these are exact draws of its speed
        (measurement noise and turbulence excluded).

        Parameters
        ----------
        t0_s, horizon_s, depths, dt_s, observed, allow_other_field
            As in :meth:`forecast`.
        n : int, >= 1
        seed : int

        Returns
        -------
        ndarray (n, n_t, n_z), m/s
        """
        self._require_fit()
        parts = []
        for i, name in enumerate(COMPONENTS):
            offset, scale = self.maps[name]
            obs = self._observed_component(observed, name)
            y = self.gps[name].sample_fields(t0_s, horizon_s, depths, n, component_seed(seed, i),
                                             dt_s=dt_s, observed=obs,
                                             allow_other_field=allow_other_field)
            parts.append(y / scale + offset)
        return np.hypot(parts[0], parts[1])

    def _observed_component(self, observed: CurrentField | None, name: str):
        """The component ``name`` of ``observed`` as its GP's field, made once per observed
        field: a planner forecasts from the same record every hour."""
        if observed is None:
            return None
        offset, scale = self.maps[name]
        kept = self.__dict__.setdefault("_observed", {})
        hit = kept.get(name)
        if hit is None or hit[0] is not observed:
            hit = kept[name] = (observed, _component_field(observed, name, offset, scale))
        return hit[1]

    @property
    def step_s(self) -> float:
        """Time step of the record both components were fitted on, s."""
        self._require_fit()
        return self.gps["east"].step_s

    def hyperparameters(self) -> dict:
        """``{"east": {...}, "north": {...}}``."""
        self._require_fit()
        return {name: gp.hyperparameters() for name, gp in self.gps.items()}


def component_gp_to_dict(gp: ComponentGP) -> dict:
    """JSON-ready state: both component GPs (:func:`mcttool.ocean.gp.gp_to_dict`) and maps."""
    gp._require_fit()
    return {"format": FORMAT, "n_samples": gp.n_samples, "seed": gp.seed,
            "maps": {k: list(v) for k, v in gp.maps.items()},
            "components": {k: gp_to_dict(g) for k, g in gp.gps.items()}}


def component_gp_from_dict(state: dict, field: CurrentField | None = None) -> ComponentGP:
    """Rebuild a :class:`ComponentGP`; ``field`` (with east/north) becomes the conditioning data."""
    if state.get("format") != FORMAT:
        raise ValueError(f"not a saved two-component GP (format {state.get('format')!r}, "
                         f"expected {FORMAT!r})")
    gp = ComponentGP(n_samples=int(state["n_samples"]), seed=int(state["seed"]))
    for name in COMPONENTS:
        gp.maps[name] = tuple(float(x) for x in state["maps"][name])
        comp = None if field is None else _component_field(field, name, *gp.maps[name])
        gp.gps[name] = gp_from_dict(state["components"][name], comp)
        gp.fit_info[name] = gp.gps[name].fit_info
    return gp
