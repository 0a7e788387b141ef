"""Sensors of the turbine: what is measured, how often, how noisy, and its physical range.

Each :class:`Sensor` maps the absolute 13-state vector (paper order, SI) to one reading. The
estimator uses its Jacobian at the operating point (the linear measurement row); the simulated
measurement uses the nonlinear map plus seeded Gaussian noise.

The suite of :func:`mct_sensor_suite` follows the sensor classes of the reference model (fact
sheet section 12, P1 Table I: IMU at 100 Hz, rotor speed, pitch; P1 gives a gyro bias of
[0.0027, 0.0041, 0.0054] rad/s) plus a pressure depth gauge and an acoustic (USBL) position
fix at a lower rate. P1's noise powers are not restated in the fact sheet, so the standard
deviations below are ASSUMED typical values of such instruments, per 2 s sample (after
averaging the 100 Hz IMU stream over the sample):

===================  ==============================  ===========  =========================
sensor               reading                         sigma        period
===================  ==============================  ===========  =========================
gyro p, q, r         body rates                      2e-4 rad/s   every sample
accelerometer x, y   specific force (quasi-static)   0.01 m/s^2   every sample
compass              heading psi                     0.5 deg      every sample
pressure depth       z                               0.05 m       every sample
rotor speed          p_r (shaft encoder)             1e-3 rad/s   every sample
acoustic fix x,y,z   position (USBL, 0.2 % range)    1.0 m        every 5th sample (10 s)
===================  ==============================  ===========  =========================

The accelerometer reads the quasi-static specific force ``g sin(theta)``, ``-g sin(phi) cos(theta)``
and neglects the linear acceleration of the hull (of order 1e-3 m/s^2 for the
slow depth changes, well below its noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from mcttool.states import IDX

G = 9.81  # m/s^2, as in the plant (fact sheet section 3.2)


@dataclass(frozen=True)
class Sensor:
    """One measured channel.

    Attributes
    ----------
    name : str
    unit : str
    h : callable
        ``h(x) -> float``: the reading of the absolute state ``x`` (SI), without noise.
    sigma : float
        Noise standard deviation, in ``unit``.
    period : int
        Delivered every ``period`` samples (1 = every sample).
    valid_range : tuple of float
        Physical range of the reading; values outside are rejected by the estimator.
    innovation_limit : float
        Largest credible |measurement - prediction|, in ``unit``; larger is rejected (gate).
    """

    name: str
    unit: str
    h: Callable[[np.ndarray], float]
    sigma: float
    period: int = 1
    valid_range: tuple[float, float] = (-np.inf, np.inf)
    innovation_limit: float = np.inf

    def __post_init__(self):
        if self.sigma <= 0:
            raise ValueError(f"sensor {self.name}: sigma = {self.sigma}; must be > 0")
        if self.period < 1:
            raise ValueError(f"sensor {self.name}: period = {self.period}; must be >= 1")


def state_sensor(name: str, state: str | int, unit: str, sigma: float, **kw) -> Sensor:
    """A sensor that reads one state directly (by name in paper order, or by index)."""
    i = IDX[state] if isinstance(state, str) else int(state)
    return Sensor(name, unit, lambda x, i=i: float(x[i]), sigma, **kw)


class SensorSuite:
    """An ordered set of sensors with their schedule and seeded noise.

    Parameters
    ----------
    sensors : sequence of Sensor
    """

    def __init__(self, sensors):
        self.sensors = tuple(sensors)
        if not self.sensors:
            raise ValueError("a sensor suite needs at least one sensor")
        self.names = tuple(s.name for s in self.sensors)
        self.sigma = np.array([s.sigma for s in self.sensors])
        self.lo = np.array([s.valid_range[0] for s in self.sensors], dtype=float)
        self.hi = np.array([s.valid_range[1] for s in self.sensors], dtype=float)
        self.innovation_limit = np.array([s.innovation_limit for s in self.sensors], dtype=float)
        self._cycle = math.lcm(*(int(s.period) for s in self.sensors))

    def __len__(self) -> int:
        return len(self.sensors)

    def scheduled(self, k: int) -> np.ndarray:
        """Boolean mask of the channels delivered at sample ``k`` (read-only: the pattern
        repeats with the periods' least common multiple and is kept per phase)."""
        masks = self.__dict__.setdefault("_scheduled", {})
        phase = k % self._cycle
        mask = masks.get(phase)
        if mask is None:
            mask = masks[phase] = np.array([phase % s.period == 0 for s in self.sensors])
            mask.setflags(write=False)
        return mask

    def h(self, x) -> np.ndarray:
        """Noise-free readings of absolute state ``x`` (all channels)."""
        x = np.asarray(x, dtype=float)
        return np.array([s.h(x) for s in self.sensors])

    def jacobian(self, x_eq, step: float = 1e-6) -> np.ndarray:
        """Central-difference Jacobian of the readings at ``x_eq`` (the KF measurement matrix)."""
        x_eq = np.asarray(x_eq, dtype=float)
        H = np.zeros((len(self), x_eq.size))
        for j in range(x_eq.size):
            d = np.zeros_like(x_eq)
            d[j] = step * max(1.0, abs(x_eq[j]))
            H[:, j] = (self.h(x_eq + d) - self.h(x_eq - d)) / (2 * d[j])
        return H

    def measure(self, x, k: int, rng: np.random.Generator) -> np.ndarray:
        """Noisy readings at sample ``k``; channels not delivered at ``k`` are NaN."""
        y = self.h(np.asarray(x, dtype=float)[:13] if np.size(x) > 13 else x)
        y = y + self.sigma * rng.standard_normal(len(self))
        y[~self.scheduled(k)] = np.nan
        return y


def mct_sensor_suite(acoustic_period: int = 5) -> SensorSuite:
    """The turbine's sensor set (see the module docstring for the values and their origin).

    Parameters
    ----------
    acoustic_period : int
        The acoustic position fix arrives every this many samples.
    """
    def acc_x(x):
        return G * np.sin(x[IDX["theta"]])

    def acc_y(x):
        return -G * np.sin(x[IDX["phi"]]) * np.cos(x[IDX["theta"]])

    rate_range = (-0.5, 0.5)
    return SensorSuite([
        state_sensor("gyro_p", "p_b", "rad/s", 2e-4, valid_range=rate_range, innovation_limit=0.05),
        state_sensor("gyro_q", "q", "rad/s", 2e-4, valid_range=rate_range, innovation_limit=0.05),
        state_sensor("gyro_r", "r", "rad/s", 2e-4, valid_range=rate_range, innovation_limit=0.05),
        Sensor("acc_x", "m/s2", acc_x, 0.01, valid_range=(-G, G), innovation_limit=1.0),
        Sensor("acc_y", "m/s2", acc_y, 0.01, valid_range=(-G, G), innovation_limit=1.0),
        state_sensor("compass", "psi", "rad", np.deg2rad(0.5), valid_range=(-2 * np.pi, 4 * np.pi),
                     innovation_limit=np.deg2rad(20.0)),
        state_sensor("pressure_depth", "z", "m", 0.05, valid_range=(0.0, 325.0),
                     innovation_limit=10.0),
        state_sensor("rotor_speed", "p_r", "rad/s", 1e-3, valid_range=(0.0, 5.0),
                     innovation_limit=0.5),
        state_sensor("acoustic_x", "x", "m", 1.0, period=acoustic_period,
                     valid_range=(-700.0, 700.0), innovation_limit=30.0),
        state_sensor("acoustic_y", "y", "m", 1.0, period=acoustic_period,
                     valid_range=(-700.0, 700.0), innovation_limit=30.0),
        state_sensor("acoustic_z", "z", "m", 1.0, period=acoustic_period,
                     valid_range=(0.0, 325.0), innovation_limit=30.0),
    ])
