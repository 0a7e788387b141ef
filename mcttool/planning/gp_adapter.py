"""The ocean GPs as planner forecasters: the speed GP (:class:`mcttool.ocean.gp.SpatioTemporalGP`,
registered as ``"gp"``) and the two-component GP (:class:`mcttool.ocean.gp_components.ComponentGP`,
``"gp_uv"``: one GP per velocity component, for a flow whose direction turns or reverses).

For each field the GP is fitted on the training days only (the field's split,
:func:`mcttool.planning.data.split_days`) and
then conditioned, at every forecast origin t0, on the field's data with t <= t0 (the current
measured so far; the GP's own conditioning window). The fit never sees a held-out day, and no
forecast sees data after its origin.
"""

from __future__ import annotations

import numpy as np

from mcttool.planning.forecast import CachedForecaster
from mcttool.planning.problem import SpeedField

SECONDS_PER_DAY = 86400.0
# The GP models these depths only: the planning range 40-200 m with a margin, which keeps the
# Kronecker factors small (the 0-400 m field has 81 bins; 0-250 m has 51).
GP_DEPTH_RANGE_M = (0.0, 250.0)


def current_field_of(speed_field: SpeedField, components: bool = False):
    """A :class:`mcttool.ocean.CurrentField` holding a SpeedField's speeds (and, with
    ``components``, its east and north velocities, m/s, from the speed and direction), at the
    SpeedField's site (its ``site_latitude`` sets the GP's inertial period)."""
    from mcttool.ocean import CurrentField

    start = np.datetime64(speed_field.attrs.get("start_time", "2017-09-07T00:00:00"), "s")
    times = start + (np.round(speed_field.times_s).astype("int64")).astype("timedelta64[s]")
    east = north = None
    if components:
        if speed_field.direction is None:
            raise ValueError(f"field {speed_field.name!r} has no direction; the two-component "
                             "GP forecaster ('gp_uv') needs the current's direction (use 'gp')")
        east = speed_field.speed * np.sin(speed_field.direction)
        north = speed_field.speed * np.cos(speed_field.direction)
    site = {k: speed_field.attrs[k] for k in ("site_latitude", "site_longitude")
            if k in speed_field.attrs}
    return CurrentField.from_arrays(times, speed_field.depths, speed_field.speed, east=east,
                                    north=north, attrs={"name": speed_field.name, **site})


class GPForecaster:
    """Forecasts of a fitted GP conditioned on one field's past.

    Parameters
    ----------
    gp : SpatioTemporalGP
        Fitted GP.
    observed : CurrentField
        The field whose data with t <= t0 condition each forecast.
    """

    name = "gp"

    def __init__(self, gp, observed):
        self.gp = gp
        self.observed = observed

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None):
        """GP predictive mean and std from ``t0_s`` (see ``SpatioTemporalGP.forecast``)."""
        return self.gp.forecast(t0_s, horizon_s, depths, dt_s=dt_s,
                                observed=self.observed if observed is None else observed)

    def sample(self, t0_s, horizon_s, depths, n, seed, dt_s=None):
        """``n`` GP posterior draws of the field from ``t0_s`` (Matheron's rule), (n, n_t, n_z) m/s.

        The draws are of the current the turbine meets (measurement noise and 10-min turbulence
        excluded), conditioned on the field's data with t <= t0.
        """
        return self.gp.sample_fields(t0_s, horizon_s, depths, int(n), int(seed), dt_s=dt_s,
                                     observed=self.observed)


class ComponentGPForecaster(GPForecaster):
    """Forecasts of a fitted two-component GP conditioned on one field's past: the speed's mean
    and std (and the components', in the returned
    :class:`mcttool.ocean.gp_components.ComponentForecast`) as :class:`GPForecaster` gives them
    (``ComponentGP.forecast``).

    Parameters
    ----------
    gp : mcttool.ocean.gp_components.ComponentGP
        Fitted on a field with ``east`` and ``north``.
    observed : CurrentField
        The field (with ``east`` and ``north``) whose data with t <= t0 condition each forecast.
    """

    name = "gp_uv"

    def sample(self, t0_s, horizon_s, depths, n, seed, dt_s=None):
        """``n`` posterior draws of the speed from ``t0_s`` (``ComponentGP.sample_speeds``),
        (n, n_t, n_z) m/s, conditioned on the field's data with t <= t0."""
        return self.gp.sample_speeds(t0_s, horizon_s, depths, int(n), int(seed), dt_s=dt_s,
                                     observed=self.observed)


def fit_gp(speed_field: SpeedField, train_days=(0, 21), fit_cache: bool = True):
    """Fit the ocean GP on the training days of a field; returns (gp, observed CurrentField).

    ``fit_cache`` reuses the hyperparameter search of an earlier fit on the same data from the
    per-machine cache (``GPSettings.fit_cache``): a study, a training and an evaluation on the
    embedded fields search once per machine.
    """
    from mcttool.ocean.gp import SpatioTemporalGP

    full = current_field_of(speed_field).sel_depth(*GP_DEPTH_RANGE_M)
    gp = SpatioTemporalGP(fit_cache=fit_cache)
    return gp.fit(_training_days(full, train_days)), full


def gp_forecaster_factory(seed: int = 0, train_days=None, fit_cache: bool = True):
    """Factory ``field -> cached GPForecaster`` (the GP fit is deterministic; ``seed`` is unused).

    ``train_days`` ([first, last) day) is the fit's span; None takes each field's training days.
    ``fit_cache`` as in :func:`fit_gp` (a study's ``[options.gp] fit_cache = false`` turns it
    off).
    """
    def make(speed_field: SpeedField):
        from mcttool.planning.data import split_days

        days = split_days(speed_field)[0] if train_days is None else train_days
        gp, observed = fit_gp(speed_field, days, fit_cache)
        return CachedForecaster(GPForecaster(gp, observed))
    return make


def fit_component_gp(speed_field: SpeedField, train_days=(0, 21), seed: int = 0,
                     fit_cache: bool = True):
    """Fit the two-component GP on the training days of a field with a direction; returns
    (gp, observed CurrentField with east and north). ``seed`` is the model's seed for a
    caller's draws of each cell's speed (:class:`mcttool.ocean.gp_components.ComponentGP`; the
    fit and the forecast do not depend on it); ``fit_cache`` as in :func:`fit_gp`."""
    from mcttool.ocean.gp import GPSettings
    from mcttool.ocean.gp_components import ComponentGP

    full = current_field_of(speed_field, components=True).sel_depth(*GP_DEPTH_RANGE_M)
    gp = ComponentGP(GPSettings(fit_cache=fit_cache), seed=seed)
    return gp.fit(_training_days(full, train_days)), full


def _training_days(full, train_days):
    """The days [first, last) of ``full`` (a CurrentField starting at day 0)."""
    a, b = train_days
    return full.sel_time(a * SECONDS_PER_DAY, b * SECONDS_PER_DAY - 1.0)


def component_gp_forecaster_factory(seed: int = 0, train_days=None, fit_cache: bool = True):
    """Factory ``field -> cached ComponentGPForecaster`` (as :func:`gp_forecaster_factory`)."""
    def make(speed_field: SpeedField):
        from mcttool.planning.data import split_days

        days = split_days(speed_field)[0] if train_days is None else train_days
        gp, observed = fit_component_gp(speed_field, days, seed, fit_cache)
        return CachedForecaster(ComponentGPForecaster(gp, observed))
    return make
