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
not modelled), the speed ``sqrt(u^2 + v^2)`` is Rice-distributed when ``s_u = s_v`` and has no
closed form otherwise. The linearisation ``E|U| ~ |m|`` fails exactly where a reversing flow
matters, at slack water (``|m| -> 0``, where the mean speed stays near ``s sqrt(pi/2)``). So the
combination is sampled: ``n_samples`` seeded draws per cell give the speed mean and std and the
circular spread of the direction; the direction itself is that of the mean vector, in degrees
clockwise from north, toward which the water flows. With 400 draws the Monte Carlo error of
the mean speed is ``std / 20``.
"""

from __future__ import annotations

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
        Speed mean and standard deviation (sampled, see the module docstring).
    east_mean, east_std, north_mean, north_std : (n_t, n_z), m/s
    direction_deg : (n_t, n_z), degrees clockwise from north (toward)
    direction_std_deg : (n_t, n_z), degrees
        Circular standard deviation ``sqrt(-2 ln R)`` of the sampled directions.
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


def combine_components(east_mean, east_std, north_mean, north_std, n_samples: int = 400,
                       seed: int = 0):
    """Speed mean/std, direction and its circular std from independent Gaussian components.

    Parameters
    ----------
    east_mean, east_std, north_mean, north_std : arrays of one shape, m/s
    n_samples : int
    seed : int

    Returns
    -------
    (speed_mean, speed_std, direction_deg, direction_std_deg)
    """
    rng = np.random.default_rng(seed)
    shape = np.shape(east_mean)
    draws = rng.standard_normal((2, n_samples) + shape)
    u = np.asarray(east_mean) + np.asarray(east_std) * draws[0]
    v = np.asarray(north_mean) + np.asarray(north_std) * draws[1]
    speed = np.sqrt(u * u + v * v)       # hypot's overflow guard is not needed for m/s
    # the unit vector of each draw's direction theta = atan2(u, v): (sin, cos) = (u, v) / speed,
    # without the trigonometry (theta = 0 for a draw of zero speed, as atan2(0, 0))
    with np.errstate(invalid="ignore", divide="ignore"):
        zero = speed == 0.0
        sin_t = np.where(zero, 0.0, u / speed)
        cos_t = np.where(zero, 1.0, v / speed)
    r = np.hypot(np.mean(sin_t, axis=0), np.mean(cos_t, axis=0))
    circ = np.degrees(np.sqrt(-2.0 * np.log(np.clip(r, 1e-12, 1.0))))
    direction = np.degrees(np.arctan2(east_mean, north_mean)) % 360.0
    return speed.mean(axis=0), speed.std(axis=0), direction, circ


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
    n_samples : int
        Draws per cell of the speed/direction combination.
    seed : int
        Seed of those draws (forecasts are deterministic).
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
        speed, speed_std, direction, dir_std = combine_components(me, se, mn, sn,
                                                                  self.n_samples, self.seed)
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
