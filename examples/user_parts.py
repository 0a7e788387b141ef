"""A planner, a controller, a forecaster and a current field written outside mcttool, run by
``mcttool study`` and ``mcttool sweep``.

mcttool looks parts up by name in its registries (:mod:`mcttool.registry`) or, for a name of
the form ``"package.module:attr"``, imports them; this file is such a module. Run the study
with both parts from the repository's top folder::

    PYTHONPATH=examples mcttool study paper --scenario examples/user_parts.toml --out out/user

* :class:`BestForecastPlanner` moves one step towards the depth where the forecast's current is
  fastest (a planner needs ``plan(t_s, depth_m, forecast) -> target depth``);
* :func:`pi_depth_controller` builds :class:`PIDepthController`, a proportional-integral depth
  loop on the two tanks (the generator law runs inside the plant), which implements mcttool's
  ``Controller`` protocol: ``Ts``, ``reset(trim)``, ``step(measurement, t, reference)``,
  ``diagnostics()``, plus ``trim`` and ``sensors`` for the study;
* :class:`LastProfileForecaster` forecasts the profile measured at the planning instant for
  every lead, its std growing with the square root of the lead (a forecaster needs
  ``forecast(t0_s, horizon_s, depths, dt_s=...)`` returning ``times_s``, ``depths``, ``mean``
  and ``std``);
* :func:`tidal_field` builds :class:`TidalField`, a current with a semidiurnal tide and a
  linear shear that has only the field protocol: ``times_s``, ``depths``, ``speed_at(t, z)``,
  ``direction_at(t, z)``. It is named as a profile::

    profiles = ["user_parts:tidal_field"]
    forecaster = "user_parts:LastProfileForecaster"
"""

from __future__ import annotations

import numpy as np


class BestForecastPlanner:
    """Step towards the depth of the fastest forecast current (first forecast step).

    Parameters
    ----------
    settings : mcttool.planning.problem.PlanningSettings
        Depth grid, limits and the depth change of one step.
    """

    def __init__(self, settings, **options):
        self.settings = settings

    def plan(self, t_s: float, depth_m: float, forecast) -> float:
        s = self.settings
        best = float(forecast.depths[np.argmax(forecast.mean[0])])
        step = float(np.clip(best - depth_m, -s.dz_m, s.dz_m))
        return float(np.clip(depth_m + step, s.z_min_m, s.z_max_m))


class PIDepthController:
    """Depth by the tanks' air fill: ``B = B_eq + kp (z - z_ref) + ki int (z - z_ref) dt``.

    Deeper than the reference means too little buoyancy, so the fill rises. The command moves
    at most the pumps' rate per sample and stays in [0, 1]; the torque offset is 0 (the plant's
    generator law sets the torque).

    Parameters
    ----------
    trim : mcttool.plant.trim.TrimResult
        Design point (fills and the sensor set's depth channel).
    sensors : mcttool.estimation.sensors.SensorSuite
    kp : float
        Proportional gain, 1/m (choice: 0.002, a 10 m error moves the fill by 0.02).
    ki : float
        Integral gain, 1/(m s) (choice: 5e-6, integral time 400 s, longer than the turbine's
        slow depth mode of about 300 s).
    Ts : float
        Sample time, s.
    """

    def __init__(self, trim, sensors, kp: float = 0.002, ki: float = 5e-6, Ts: float = 2.0):
        self.trim, self.sensors = trim, sensors
        self.kp, self.ki, self.Ts = kp, ki, Ts
        self._depth = sensors.names.index("pressure_depth")
        self._rate = trim.params.fill_rate_max * Ts
        self.reset(trim)

    def reset(self, trim) -> None:
        self._u = np.asarray(trim.u_eq, dtype=float).copy()
        self._integral = 0.0
        self._b0 = float(np.mean(trim.u_eq[:2]))
        self._n_steps = 0

    def step(self, measurement, t, reference):
        z = measurement[self._depth]
        if np.isfinite(z):
            err = z - float(reference(np.array([t + self.Ts]))[0])
            self._integral += err * self.Ts
            target = self._b0 + self.kp * err + self.ki * self._integral
            b = np.clip(target, self._u[0] - self._rate, self._u[0] + self._rate)
            self._u[:2] = np.clip(b, 0.0, 1.0)
        self._u[2] = 0.0
        self._n_steps += 1
        return self._u.copy()

    def diagnostics(self) -> dict:
        return {"step": {}, "counters": {"pi_steps": self._n_steps}}


def pi_depth_controller(params, *, mpc=None, kp: float = 0.002, ki: float = 5e-6):
    """Factory named in a scenario file (``controller = "user_parts:pi_depth_controller"``)."""
    from mcttool.estimation.sensors import mct_sensor_suite
    from mcttool.plant.trim import trim_point

    trim = trim_point(1.6, depth=50.0, params=params.replace(generator_law=1.0))
    return PIDepthController(trim, mct_sensor_suite(), kp=kp, ki=ki)


class LastProfileForecaster:
    """The profile measured at ``t0_s`` persists; std ``sigma sqrt(lead / 1 h)``.

    Parameters
    ----------
    field : field protocol
        The raw field the forecaster may see (it reads only the time ``t0_s`` of a forecast).
    seed, day : int
        The study's seed and day (unused: nothing is random, nothing trained).
    sigma_m_s : float
        Std of the one-hour-ahead forecast, m/s (choice: 0.1, about the hourly change of the
        Florida Current sections' speed at one depth).
    """

    def __init__(self, field, *, seed: int = 0, day: int | None = None,
                 sigma_m_s: float = 0.1):
        self.field, self.sigma = field, sigma_m_s

    def forecast(self, t0_s, horizon_s, depths, dt_s=3600.0, observed=None):
        times = t0_s + np.arange(0.0, horizon_s + 1e-9, dt_s)
        now = self.field.speed_at(np.array([t0_s]), np.asarray(depths, dtype=float))
        mean = np.repeat(now, times.size, axis=0)
        lead_h = (times - t0_s)[:, None] / 3600.0
        std = self.sigma * np.sqrt(lead_h) * np.ones_like(mean)
        from mcttool.planning.forecast import Forecast

        return Forecast(times, np.asarray(depths, dtype=float), mean, std)


class TidalField:
    """``U(t, z) = (U_0 + A sin(2 pi t / T_M2)) (1 - s z)``, flowing north at every depth.

    Parameters
    ----------
    days : float
        Length of the record, days (from t = 0).
    mean_m_s, tide_m_s : float
        Mean speed ``U_0`` and tidal amplitude ``A`` at the surface, m/s.
    shear_per_m : float
        Relative decrease of the speed with depth ``s``, 1/m.
    """

    M2_S = 12.4206 * 3600.0

    def __init__(self, days: float = 3.0, mean_m_s: float = 1.6, tide_m_s: float = 0.3,
                 shear_per_m: float = 0.002):
        self.times_s = np.arange(0.0, days * 86400.0 + 1.0, 600.0)
        self.depths = np.arange(0.0, 301.0, 5.0)
        self.mean, self.tide, self.shear = mean_m_s, tide_m_s, shear_per_m

    def speed_at(self, t_s, depths_m):
        t = np.atleast_1d(np.asarray(t_s, dtype=float))[:, None]
        z = np.atleast_1d(np.asarray(depths_m, dtype=float))[None, :]
        return (self.mean + self.tide * np.sin(2 * np.pi * t / self.M2_S)) * (1 - self.shear * z)

    def direction_at(self, t_s, depths_m):
        return np.zeros((np.atleast_1d(t_s).size, np.atleast_1d(depths_m).size))


def tidal_field(**options):
    """Field factory named as a profile (``profiles = ["user_parts:tidal_field"]``)."""
    return TidalField(**options)
