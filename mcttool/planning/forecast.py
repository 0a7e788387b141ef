"""Forecasts of the current the planners see, behind one small protocol.

Any object with ``forecast(t0_s, horizon_s, depths, dt_s=None, observed=None)`` returning something
with ``times_s`` (n_t,), ``depths`` (n_z,), ``mean`` and ``std`` (n_t, n_z) is a forecaster:
:class:`mcttool.ocean.gp.SpatioTemporalGP` is one. This module adds two honest baselines that
need no fitted model:

* :class:`PersistenceForecaster`: the last observed profile persists; its std is the empirical
  std of the change over the same lag in the field's own past (before t0, nothing later).
* :class:`NoisyTruthForecaster`: the true future plus seeded noise of a given fraction of the
  speed, growing with the square root of the lead time (a standard baseline in the planning
  literature: "perfect forecast degraded by x % error").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mcttool.config_io import is_finite_number, is_seed
from mcttool.planning.problem import SpeedField


@dataclass(frozen=True)
class Forecast:
    """A forecast of the current speed on a (time, depth) grid.

    Attributes
    ----------
    times_s : ndarray, shape (n_t,)
        Forecast times, s (field time).
    depths : ndarray, shape (n_z,)
        Depths, m.
    mean, std : ndarray, shape (n_t, n_z)
        Mean and standard deviation of the speed, m/s.
    """

    times_s: np.ndarray
    depths: np.ndarray
    mean: np.ndarray
    std: np.ndarray


class Forecaster(Protocol):
    """Protocol of a current forecaster (see the module docstring)."""

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None):  # pragma: no cover
        ...


def validate_forecast(forecast, name: str = "forecast") -> Forecast:
    """Check a forecast-like object and return it as a :class:`Forecast` of float arrays.

    Raises
    ------
    ValueError
        Missing attributes, wrong shapes, NaN/inf, negative std, or non-increasing axes, each named.
    """
    for attr in ("times_s", "depths", "mean", "std"):
        if not hasattr(forecast, attr):
            raise ValueError(f"{name} has no attribute {attr!r} (need times_s, depths, mean, std)")
    t = np.asarray(forecast.times_s, dtype=float)
    z = np.asarray(forecast.depths, dtype=float)
    mean = np.asarray(forecast.mean, dtype=float)
    std = np.asarray(forecast.std, dtype=float)
    if t.ndim != 1 or t.size < 1 or np.any(np.diff(t) <= 0):
        raise ValueError(f"{name}.times_s must be 1-D, non-empty and strictly increasing, got shape {t.shape}")
    if z.ndim != 1 or z.size < 1 or np.any(np.diff(z) <= 0):
        raise ValueError(f"{name}.depths must be 1-D, non-empty and strictly increasing, got shape {z.shape}")
    for label, arr in (("mean", mean), ("std", std)):
        if arr.shape != (t.size, z.size):
            raise ValueError(f"{name}.{label} has shape {arr.shape}, expected (n_t, n_z) = {(t.size, z.size)}")
        bad = ~np.isfinite(arr)
        if bad.any():
            i, j = np.unravel_index(int(np.argmax(bad)), bad.shape)
            raise ValueError(f"{name}.{label} has {int(bad.sum())} NaN/inf values, the first "
                             f"{arr[i, j]} at {t[i]:.0f} s, {z[j]:g} m (finite m/s needed)")
    if (std < 0).any():
        i, j = np.unravel_index(int(np.argmin(std)), std.shape)
        raise ValueError(f"{name}.std has negative values (min {std[i, j]:.3g} m/s at "
                         f"{t[i]:.0f} s, {z[j]:g} m; allowed [0, inf) m/s)")
    return Forecast(t, z, mean, std)


def forecast_on(forecast, times_s, depths) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std of a (validated) forecast interpolated to ``times_s`` x ``depths``.

    Times must lie within the forecast's times (1 s tolerance); depths are clipped to its range
    only when they lie within half a grid cell of it, otherwise ValueError.
    """
    fc = validate_forecast(forecast)
    t = np.asarray(times_s, dtype=float)
    z = np.asarray(depths, dtype=float)
    if t.min() < fc.times_s[0] - 1.0 or t.max() > fc.times_s[-1] + 1.0:
        raise ValueError(
            f"forecast covers {fc.times_s[0]:.0f}..{fc.times_s[-1]:.0f} s, "
            f"the planner needs {t.min():.0f}..{t.max():.0f} s"
        )
    if z.min() < fc.depths[0] - 1e-6 or z.max() > fc.depths[-1] + 1e-6:
        raise ValueError(
            f"forecast covers depths {fc.depths[0]}..{fc.depths[-1]} m, "
            f"the planner needs {z.min()}..{z.max()} m"
        )
    out = []
    for arr in (fc.mean, fc.std):
        if fc.times_s.size == 1:
            by_t = np.repeat(arr, t.size, axis=0)
        else:
            by_t = np.stack([np.interp(t, fc.times_s, arr[:, j]) for j in range(fc.depths.size)], axis=1)
        if fc.depths.size == 1:
            out.append(np.repeat(by_t, z.size, axis=1))
        else:
            out.append(np.stack([np.interp(z, fc.depths, row) for row in by_t]))
    return out[0], out[1]


def _lead_times(t0_s: float, horizon_s: float, dt_s: float | None, default_dt: float) -> np.ndarray:
    if not (math.isfinite(horizon_s) and horizon_s > 0):
        raise ValueError(f"forecast horizon {horizon_s!r} s must be finite and > 0")
    step = default_dt if dt_s is None else float(dt_s)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"forecast dt_s {dt_s!r} must be finite and > 0")
    n = int(math.floor(horizon_s / step + 1e-9))
    return t0_s + step * np.arange(0, n + 1)


def _check_positive(name: str, value, unit: str, allow_zero: bool = False) -> None:
    """Raise ValueError unless ``value`` is a finite number > 0 (>= 0 with ``allow_zero``)."""
    if not (is_finite_number(value) and (value >= 0 if allow_zero else value > 0)):
        raise ValueError(f"{name} = {value!r} {unit} must be finite and "
                         f"{'>= 0' if allow_zero else '> 0'}")


class PersistenceForecaster:
    """Persistence: the profile observed at t0 holds over the horizon.

    The std at lead L is the std of ``v(t + L) - v(t)`` over the field's samples before t0 (at
    least ``min_history_s`` of them; if there is less past, the whole past available, and a floor
    of ``min_std``), so the forecaster never looks into the future.

    The persisted profile is the mean over the last ``smooth_s`` (an ADCP ensemble average: the
    10-min samples carry turbulence that no forecast can predict).

    Parameters
    ----------
    speed_field : SpeedField
        The true field (only its past is used).
    min_history_s : float
        History used for the error statistics, s (1 day).
    min_std : float
        Floor of the std, m/s.
    smooth_s : float
        Averaging window of the observed profile, s (1 h).
    """

    name = "persistence"

    def __init__(self, speed_field: SpeedField, min_history_s: float = 86400.0, min_std: float = 0.01,
                 smooth_s: float = 3600.0):
        self.check_values(min_history_s=min_history_s, min_std=min_std, smooth_s=smooth_s)
        self.field = speed_field
        self.smooth_s = float(smooth_s)
        self.min_history_s = float(min_history_s)
        self.min_std = float(min_std)
        self._dt = float(np.median(np.diff(speed_field.times_s)))

    @staticmethod
    def check_values(min_history_s: float = 86400.0, min_std: float = 0.01,
                     smooth_s: float = 3600.0) -> None:
        """Raise ValueError for an option the constructor refuses (before any run)."""
        _check_positive("min_history_s", min_history_s, "s", allow_zero=True)
        _check_positive("min_std", min_std, "m/s", allow_zero=True)
        _check_positive("smooth_s", smooth_s, "s")

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None) -> Forecast:
        """Forecast from ``t0_s`` over ``horizon_s`` at ``depths`` (see the class docstring)."""
        z = np.asarray(depths, dtype=float)
        times = _lead_times(float(t0_s), float(horizon_s), dt_s, self._dt)
        now = self.field.mean_speed([t0_s], z, self.smooth_s, centred=False)[0]
        mean = np.repeat(now[None, :], times.size, axis=0)
        std = np.full_like(mean, self.min_std)
        t_past = self.field.times_s[self.field.times_s <= t0_s + 1e-6]
        t_past = t_past[t_past >= t0_s - self.min_history_s - 1e-6]
        for i, lead in enumerate(times - t0_s):
            if lead <= 0:
                continue
            starts = t_past[t_past + lead <= t0_s + 1e-6]
            if starts.size >= 2:
                diff = (self.field.mean_speed(starts + lead, z, self.smooth_s, centred=False)
                        - self.field.mean_speed(starts, z, self.smooth_s, centred=False))
                std[i] = np.maximum(np.sqrt(np.mean(diff**2, axis=0)), self.min_std)
        return Forecast(times, z, mean, std)


class NoisyTruthForecaster:
    """The true future plus seeded multiplicative noise: ``v (1 + f sqrt(L / T_ref) e)``.

    ``v`` is the true speed averaged over ``smooth_s`` (centred for the leads > 0; the value at
    lead 0 is the mean over the past ``smooth_s``, what the turbine has measured): the 10-min
    samples carry turbulence (std ~0.23 m/s in the default fields) that no forecast predicts.

    ``e`` is standard normal, drawn from a generator seeded by (seed, t0) so the same question
    always gets the same answer. It is one draw per forecast, constant along the lead times and
    correlated in depth with a Gaussian correlation of length ``depth_corr_m`` (forecast errors of
    a current profile are smooth in depth and persist over the horizon, as the jet's meanders
    that cause them do). The reported std is ``f sqrt(L / T_ref) v``.

    Parameters
    ----------
    speed_field : SpeedField
        The true field.
    noise_fraction : float
        f, the relative error at lead T_ref (e.g. 0.05 for 5 %).
    seed : int
        Seed of the noise.
    t_ref_s : float
        Reference lead time, s (1 h).
    depth_corr_m : float
        Correlation length of the error in depth, m (50).
    smooth_s : float
        Averaging window of the truth, s (1 h).
    """

    name = "noisy_truth"

    def __init__(self, speed_field: SpeedField, noise_fraction: float = 0.05, seed: int = 0,
                 t_ref_s: float = 3600.0, depth_corr_m: float = 50.0, smooth_s: float = 3600.0):
        self.check_values(noise_fraction=noise_fraction, seed=seed, t_ref_s=t_ref_s,
                          depth_corr_m=depth_corr_m, smooth_s=smooth_s)
        self.depth_corr_m = float(depth_corr_m)
        self.smooth_s = float(smooth_s)
        self.field = speed_field
        self.noise_fraction = float(noise_fraction)
        self.seed = int(seed)
        self.t_ref_s = float(t_ref_s)
        self._dt = float(np.median(np.diff(speed_field.times_s)))

    @staticmethod
    def check_values(noise_fraction: float = 0.05, seed: int = 0, t_ref_s: float = 3600.0,
                     depth_corr_m: float = 50.0, smooth_s: float = 3600.0) -> None:
        """Raise ValueError for an option the constructor refuses (before any run)."""
        if not (is_finite_number(noise_fraction) and 0 <= noise_fraction < 1):
            raise ValueError(f"noise_fraction = {noise_fraction!r} must be in [0, 1)")
        if not is_seed(seed):
            raise ValueError(f"seed = {seed!r} must be an integer >= 0")
        _check_positive("t_ref_s", t_ref_s, "s")
        _check_positive("depth_corr_m", depth_corr_m, "m")
        _check_positive("smooth_s", smooth_s, "s")

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None) -> Forecast:
        """Forecast from ``t0_s`` over ``horizon_s`` at ``depths`` (see the class docstring)."""
        z = np.asarray(depths, dtype=float)
        times = _lead_times(float(t0_s), float(horizon_s), dt_s, self._dt)
        times_in = np.minimum(times, self.field.times_s[-1])  # last sample persists past the end
        truth = self.field.mean_speed(times_in, z, self.smooth_s, centred=True)
        truth[0] = self.field.mean_speed(times_in[:1], z, self.smooth_s, centred=False)[0]
        scale = self.noise_fraction * np.sqrt(np.maximum(times - t0_s, 0.0) / self.t_ref_s)
        rng = np.random.default_rng([self.seed, time_key(t0_s)])
        dz = z[:, None] - z[None, :]
        corr = np.exp(-0.5 * (dz / self.depth_corr_m) ** 2) + 1e-9 * np.eye(z.size)
        eps = np.linalg.cholesky(corr) @ rng.standard_normal(z.size)
        mean = np.maximum(truth * (1.0 + scale[:, None] * eps[None, :]), 0.0)
        std = scale[:, None] * truth
        return Forecast(times, z, mean, std)


class CachedForecaster:
    """Memoise a forecaster's answers by (t0, horizon, depths, dt): historical episodes repeat."""

    def __init__(self, inner, max_items: int = 20000):
        self.inner = inner
        self.name = getattr(inner, "name", type(inner).__name__)
        self.max_items = int(max_items)
        self._cache: dict = {}

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None):
        """Forecast, from the cache when the same question was asked before (no ``observed``)."""
        if observed is not None:
            return self.inner.forecast(t0_s, horizon_s, depths, dt_s=dt_s, observed=observed)
        key = (round(float(t0_s), 3), round(float(horizon_s), 3),
               np.asarray(depths, float).tobytes(), None if dt_s is None else round(float(dt_s), 3))
        hit = self._cache.get(key)
        if hit is None:
            hit = validate_forecast(self.inner.forecast(t0_s, horizon_s, depths, dt_s=dt_s))
            if len(self._cache) >= self.max_items:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = hit
        return hit


#: Third word of the seed of :func:`sample_forecast`'s draws. A noisy-truth forecast draws its
#: error from ``[seed, time_key(t0)]``; the planner's draws from the same seed at the same
#: instant must not repeat it (the first draw would be the truth pushed twice the error away).
SAMPLE_DRAWS_WORD = 1


def time_key(t_s: float) -> int:
    """An integer key of a time (s, to the millisecond) that, with a seed, picks the draws asked
    at that time: ``[seed, time_key(t)]`` keeps the seed and the time apart, where ``seed + t``
    would give seed 0 at 3600 s the draws of seed 3600 at 0 s.

    The key is the time in whole milliseconds folded onto the non-negative integers (0, -1, 1,
    -2, ... to 0, 1, 2, 3, ...; numpy's ``SeedSequence`` takes no negative word), so distinct
    milliseconds never share a key and times within half a millisecond always do.

    Raises
    ------
    ValueError
        For a time that is not finite.
    """
    t = float(t_s)
    if not np.isfinite(t):
        raise ValueError(f"t_s = {t_s!r} s: a planning time must be finite")
    ms = int(round(t * 1000.0))
    return 2 * ms if ms >= 0 else -2 * ms - 1


def instant_seed(seed: int, t_s: float) -> int:
    """One integer seed for the draws of planning instant ``t_s`` (s) under ``seed`` (>= 0), for
    a sampler that takes an ``int`` (numpy's ``default_rng`` takes any non-negative one):
    ``seed`` and :func:`time_key` side by side in one integer, ``seed * 2**64 + time_key``, so
    no two (seed, instant) pairs share it for instants within 2**63 ms (2.9e8 years) of 0."""
    key = time_key(t_s)
    if key >= 2**64:
        raise ValueError(f"t_s = {t_s!r} s is outside the +-9.2e15 s a planning instant may take")
    return (int(seed) << 64) | key


def sample_forecast(forecast, times_s, depths, n: int, seed: int, depth_corr_m: float = 50.0) -> np.ndarray:
    """``n`` joint draws of the speed on ``times_s`` x ``depths`` from a forecast's mean and std.

    A forecast carries only the marginal mean and std of each (time, depth); the joint law is a
    stated choice: the standardised error of a draw is one standard-normal profile, constant over
    the lead times and Gaussian-correlated in depth with length ``depth_corr_m`` (the error model
    of :class:`NoisyTruthForecaster`: a meander of the jet shifts the whole profile and persists
    for hours). Speeds are clipped at 0.

    Parameters
    ----------
    forecast : Forecast-like
        Mean and std, m/s.
    times_s, depths : array
        Where to draw, s and m (inside the forecast, as :func:`forecast_on`).
    n : int
        Number of draws, >= 1.
    seed : int
        Seed; the draws depend on (seed, first time) only, so the same question gets the same
        answer whatever was asked before, and never repeat a noisy-truth forecast's error drawn
        with the same seed at the same time (:data:`SAMPLE_DRAWS_WORD`).
    depth_corr_m : float
        Correlation length in depth, m.

    Returns
    -------
    ndarray, shape (n, n_t, n_z), m/s
    """
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"number of samples {n!r} must be an integer >= 1")
    if not (math.isfinite(depth_corr_m) and depth_corr_m > 0):
        raise ValueError(f"depth_corr_m {depth_corr_m!r} m must be finite and > 0")
    mean, std = forecast_on(forecast, times_s, depths)
    z = np.asarray(depths, dtype=float)
    dz = z[:, None] - z[None, :]
    corr = np.exp(-0.5 * (dz / depth_corr_m) ** 2) + 1e-9 * np.eye(z.size)
    rng = np.random.default_rng([int(seed), time_key(np.min(times_s)), SAMPLE_DRAWS_WORD])
    eps = rng.standard_normal((int(n), z.size)) @ np.linalg.cholesky(corr).T
    return np.maximum(mean[None] + std[None] * eps[:, None, :], 0.0)
