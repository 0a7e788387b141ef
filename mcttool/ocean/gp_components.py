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
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from mcttool.ocean.field import CurrentField
from mcttool.ocean.gp import GPSettings, SpatioTemporalGP, gp_from_dict, gp_to_dict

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
        rule; seeds ``seed`` and ``seed + 1``), combined as ``sqrt(east^2 + north^2)``. The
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
            y = self.gps[name].sample_fields(t0_s, horizon_s, depths, n, int(seed) + i,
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
