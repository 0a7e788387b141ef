"""Kalman estimator of the turbine's state with disturbance states (offset-free tracking).

A filterpy :class:`~filterpy.kalman.KalmanFilter` runs on the discrete linear model augmented
with constant (random-walk) disturbances ``d``:

    dx+ = A dx + B du + Bd d,      y - y_eq = H dx + Hd d + noise,      d+ = d.

Default disturbance model of the turbine (:func:`mct_disturbance_model`):

* one *input* disturbance along the common-mode buoyancy direction (``B[:,B_f] + B[:,B_a]``,
  in fill-fraction units): a current change alters drag and thrust, which the depth loop sees
  as a change of net buoyancy;
* *output* disturbances on the steady channels the linear model cannot match after a change of
  the environment (rotor speed, acoustic x and y, the two accelerometer tilts, compass).

With one disturbance per independent steady channel (depth, pitch, roll, heading, rotor speed,
x, y) the augmented model matches every steady measurement, so the predicted depth equals the
measured depth in steady state and the MPC tracks without offset (Pannocchia & Rawlings 2003).
The depth channels carry no output disturbance: their steady offset must come out of the
buoyancy disturbance, which the MPC then counteracts.

Each sample (``make_step``): predict with the input applied over the last interval, then update
with the channels that are (i) delivered (not NaN), (ii) inside their physical range and
(iii) within their innovation limit. (ii) and (iii) are counted as rejections; a sample with
no usable channel is predict-only, counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from filterpy.kalman import KalmanFilter

from mcttool.control.scaling import default_state_scale
from mcttool.estimation.sensors import SensorSuite
from mcttool.states import INPUT_NAMES, STATE_NAMES


@dataclass(frozen=True)
class DisturbanceModel:
    """Where the disturbance states enter.

    Attributes
    ----------
    input_directions : tuple of tuple of float
        Columns of ``Bd`` (each of length nx, SI per unit disturbance), one per input
        disturbance.
    input_std : tuple of float
        Random-walk standard deviation of each input disturbance per sample.
    output_channels : tuple of str
        Sensor names that get an additive output disturbance.
    output_std : tuple of float
        Random-walk standard deviation of each output disturbance per sample (sensor units).
    """

    input_directions: tuple[tuple[float, ...], ...] = ()
    input_std: tuple[float, ...] = ()
    output_channels: tuple[str, ...] = ()
    output_std: tuple[float, ...] = ()

    def __post_init__(self):
        if len(self.input_directions) != len(self.input_std):
            raise ValueError("input_directions and input_std must have the same length")
        if len(self.output_channels) != len(self.output_std):
            raise ValueError("output_channels and output_std must have the same length")
        if any(s <= 0 for s in self.input_std + self.output_std):
            raise ValueError("disturbance standard deviations must be > 0")

    @property
    def n(self) -> int:
        """Number of disturbance states."""
        return len(self.input_directions) + len(self.output_channels)


def mct_disturbance_model(B: np.ndarray, buoyancy_std: float = 5e-4) -> DisturbanceModel:
    """Default disturbance model of the turbine (see the module docstring).

    Parameters
    ----------
    B : ndarray (nx, 3)
        Discrete input matrix (per fill fraction, per N m).
    buoyancy_std : float
        Random walk of the buoyancy-equivalent disturbance, fill fraction per sample.
    """
    B = np.asarray(B, dtype=float)
    i_f, i_a = INPUT_NAMES.index("B_f"), INPUT_NAMES.index("B_a")
    common = B[:, i_f] + B[:, i_a]
    channels = ("rotor_speed", "acoustic_x", "acoustic_y", "acc_x", "acc_y", "compass")
    stds = (2e-3, 0.05, 0.05, 1e-4, 1e-4, 1e-4)
    return DisturbanceModel((tuple(common),), (buoyancy_std,), channels, stds)


@dataclass(frozen=True)
class EstimatorSettings:
    """Settings of :class:`KalmanEstimator`.

    Attributes
    ----------
    x_eq, u_eq : tuple of float
        Operating point (SI); the filter works on deviations from it.
    process_noise_fraction : float
        State process noise std per sample as a fraction of the state scale of
        :func:`mcttool.control.scaling.default_state_scale`.
    initial_std_fraction : float
        Initial state std as a fraction of the state scale.
    initial_disturbance_std : float
        Initial std of every disturbance state (its own units).
    """

    x_eq: tuple[float, ...]
    u_eq: tuple[float, ...]
    process_noise_fraction: float = 0.02
    initial_std_fraction: float = 1.0
    initial_disturbance_std: float = 0.05

    def __post_init__(self):
        if self.process_noise_fraction <= 0 or self.initial_std_fraction <= 0:
            raise ValueError("process_noise_fraction and initial_std_fraction must be > 0")


@dataclass
class EstimatorCounters:
    """Counts of the data problems met so far (never hidden)."""

    samples: int = 0
    predict_only: int = 0
    missing: int = 0
    out_of_range: int = 0
    gated: int = 0
    by_channel: dict = field(default_factory=dict)


class KalmanEstimator:
    """Linear Kalman filter with disturbance states on a discrete model (filterpy).

    Parameters
    ----------
    model : control.StateSpace
        Discrete model in deviation variables (its A, B are used; its output is ignored).
    sensors : SensorSuite
    settings : EstimatorSettings
    disturbance : DisturbanceModel, optional
        Default: :func:`mct_disturbance_model` on the model's B.
    """

    def __init__(self, model, sensors: SensorSuite, settings: EstimatorSettings,
                 disturbance: DisturbanceModel | None = None):
        self.A = np.asarray(model.A, dtype=float)
        self.B = np.asarray(model.B, dtype=float)
        self.nx = self.A.shape[0]
        self.sensors = sensors
        self.settings = settings
        self.dist = mct_disturbance_model(self.B) if disturbance is None else disturbance
        self.x_eq = np.asarray(settings.x_eq, dtype=float)
        self.u_eq = np.asarray(settings.u_eq, dtype=float)
        if self.x_eq.shape != (self.nx,):
            raise ValueError(f"x_eq has {self.x_eq.size} entries; the model has {self.nx} states")
        names = STATE_NAMES if self.nx == len(STATE_NAMES) else tuple(
            f"x{i}" for i in range(self.nx))
        self.state_scale = default_state_scale(names)
        self.kf: KalmanFilter | None = None
        self.counters = self._new_counters()
        self._k = 0

    def _new_counters(self) -> EstimatorCounters:
        return EstimatorCounters(by_channel={n: {"missing": 0, "out_of_range": 0, "gated": 0}
                                             for n in self.sensors.names})

    def setup(self, x0=None) -> "KalmanEstimator":
        """Build the augmented filter; ``x0`` is the initial absolute state (default ``x_eq``).
        The counters start again: a run's counts are its own."""
        nx, dist, s = self.nx, self.dist, self.settings
        nd = dist.n
        n_in = len(dist.input_directions)
        F = np.eye(nx + nd)
        F[:nx, :nx] = self.A
        for j, col in enumerate(dist.input_directions):
            col = np.asarray(col, dtype=float)
            if col.shape != (nx,):
                raise ValueError(f"input disturbance direction {j} has {col.size} entries; "
                                 f"expected {nx}")
            F[:nx, nx + j] = col
        self.y_eq = self.sensors.h(self.x_eq)
        H = np.zeros((len(self.sensors), nx + nd))
        H[:, :nx] = self.sensors.jacobian(self.x_eq)
        for j, name in enumerate(dist.output_channels):
            if name not in self.sensors.names:
                raise ValueError(f"output disturbance on {name!r}: no such sensor; sensors are "
                                 f"{self.sensors.names}")
            H[self.sensors.names.index(name), nx + n_in + j] = 1.0
        self._check_observable(F, H)
        kf = KalmanFilter(dim_x=nx + nd, dim_z=len(self.sensors), dim_u=self.B.shape[1])
        kf.F = F
        kf.B = np.vstack([self.B, np.zeros((nd, self.B.shape[1]))])
        kf.H = H
        kf.R = np.diag(self.sensors.sigma ** 2)
        q = np.concatenate([(s.process_noise_fraction * self.state_scale) ** 2,
                            np.asarray(dist.input_std + dist.output_std) ** 2])
        kf.Q = np.diag(q)
        p0 = np.concatenate([(s.initial_std_fraction * self.state_scale) ** 2,
                             np.full(nd, s.initial_disturbance_std ** 2)])
        kf.P = np.diag(p0)
        x0 = self.x_eq if x0 is None else np.asarray(x0, dtype=float)[:nx]
        kf.x = np.concatenate([x0 - self.x_eq, np.zeros(nd)])
        self.kf = kf
        self._k = 0
        self.counters = self._new_counters()
        sn = self.sensors
        self._screens = tuple(zip(sn.lo.tolist(), sn.hi.tolist(), sn.innovation_limit.tolist()))
        return self

    @staticmethod
    def _check_observable(F, H):
        n = F.shape[0]
        O = [H]
        for _ in range(n - 1):
            O.append(O[-1] @ F)
        rank = np.linalg.matrix_rank(np.vstack(O), tol=1e-9 * np.abs(H).max())
        if rank < n:
            raise ValueError(f"the augmented model (states + disturbances) is not observable "
                             f"from these sensors: rank {rank} < {n}; use fewer disturbances")

    # -- per sample ------------------------------------------------------------------------
    def make_step(self, y, u_applied=None) -> np.ndarray:
        """Process the readings of one sample; returns the absolute state estimate.

        Parameters
        ----------
        y : array_like (n_sensors,)
            Readings in the suite's order and units; NaN = not delivered.
        u_applied : array_like (3,), optional
            Absolute input applied since the previous sample; None on the first sample
            (no prediction then).
        """
        if self.kf is None:
            raise RuntimeError("KalmanEstimator.setup() must be called before make_step()")
        y = np.asarray(y, dtype=float)
        if y.shape != (len(self.sensors),):
            raise ValueError(f"measurement vector has shape {y.shape}; expected "
                             f"({len(self.sensors)},) for sensors {self.sensors.names}")
        if u_applied is not None:
            self.kf.predict(u=np.asarray(u_applied, dtype=float) - self.u_eq)
        c = self.counters
        c.samples += 1
        scheduled = self.sensors.scheduled(self._k)
        self._k += 1
        innov = (y - self.y_eq) - self.kf.H @ self.kf.x
        use, faults = self._screen(y, innov, scheduled)
        if all(use):                    # every reading delivered and used: nothing to count
            self.kf.update(y - self.y_eq)
            return self.x_hat
        for i, key in faults:
            c.by_channel[self.sensors.names[i]][key] += 1
            setattr(c, key, getattr(c, key) + 1)
        if not any(use):
            c.predict_only += 1
            self.kf.update(None)
        else:
            mask, H, R = self._rows_of(use)
            self.kf.update((y - self.y_eq)[mask], R=R, H=H)
        return self.x_hat

    def _screen(self, y: np.ndarray, innov: np.ndarray, scheduled: np.ndarray):
        """``(use, faults)``: per channel whether its reading is used (delivered, finite,
        within the sensor's range, innovation within its limit), and ``(channel, reason)`` of
        each one not used for a reason counted: ``missing`` (scheduled, not finite),
        ``out_of_range`` or ``gated``. In scalars: on a dozen channels numpy's cost per call
        would be most of the estimator's own work (the same comparisons, the same decisions)."""
        use, faults = [], []
        for i, (value, dev, due, (lo, hi, limit)) in enumerate(zip(
                y.tolist(), innov.tolist(), scheduled.tolist(), self._screens)):
            if not math.isfinite(value):
                use.append(False)
                if due:
                    faults.append((i, "missing"))
            elif not lo <= value <= hi:
                use.append(False)
                faults.append((i, "out_of_range"))
            elif abs(dev) > limit:          # a NaN innovation is not gated, as in numpy
                use.append(False)
                faults.append((i, "gated"))
            else:
                use.append(True)
        return tuple(use), faults

    def _rows_of(self, use: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The channel mask of ``use`` (a bool per channel), the filter's H rows and R block
        of those channels (kept per channel pattern and per H, R: a slower sensor repeats a few
        patterns)."""
        kf = self.kf
        key = (use, id(kf.H), id(kf.R))
        cache = self.__dict__.setdefault("_row_cache", {})
        hit = cache.get(key)
        if hit is None or hit[0] is not kf.H or hit[1] is not kf.R:
            mask = np.array(use, dtype=bool)
            hit = cache[key] = (kf.H, kf.R, mask, kf.H[mask], kf.R[np.ix_(mask, mask)])
        return hit[2], hit[3], hit[4]

    # -- outputs ---------------------------------------------------------------------------
    @property
    def x_hat(self) -> np.ndarray:
        """Absolute state estimate (SI, paper order)."""
        return self.x_eq + self.kf.x[:self.nx]

    @property
    def d_hat(self) -> np.ndarray:
        """Disturbance estimates (input ones first, in the model's units)."""
        return self.kf.x[self.nx:].copy()

    def state_disturbance(self) -> np.ndarray:
        """Additive state disturbance ``w = Bd d`` for the MPC's prediction (SI)."""
        return self.kf.F[:self.nx, self.nx:] @ self.kf.x[self.nx:]

    def state_std(self) -> np.ndarray:
        """Standard deviation of the state estimate (SI)."""
        return np.sqrt(np.diag(self.kf.P)[:self.nx])
