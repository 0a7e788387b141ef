"""A planner and a controller written outside mcttool, run by ``mcttool study`` and ``mcttool sweep``.

mcttool looks parts up by name in its registries (:mod:`mcttool.registry`) or, for a name of
the form ``"package.module:attr"``, imports them; this file is such a module. Run the study
with both parts from the repository's top folder::

    PYTHONPATH=examples mcttool study paper --scenario examples/user_parts.toml --out out/user

* :class:`BestForecastPlanner` moves one step towards the depth where the forecast's current is
  fastest (a planner needs ``plan(t_s, depth_m, forecast) -> target depth``);
* :func:`pi_depth_controller` builds :class:`PIDepthController`, a proportional-integral depth
  loop on the two tanks (the generator law runs inside the plant), which implements mcttool's
  ``Controller`` protocol: ``Ts``, ``reset(trim)``, ``step(measurement, t, reference)``,
  ``diagnostics()``, plus ``trim`` and ``sensors`` for the study.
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
