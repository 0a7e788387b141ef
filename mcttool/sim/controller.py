"""The controller protocol of the closed loop, and the Kalman + MPC tracking controller.

A controller follows do-mpc's lifecycle: it is built once (from a model and frozen settings),
``reset(trim)`` starts a run at an equilibrium, ``step(measurement, t, reference)`` turns one
sample of sensor readings into the plant inputs, and ``diagnostics()`` reports what the last
step did and what happened so far. :func:`mcttool.sim.loop.run_loop` runs any object with this
shape, so a user's controller runs in ``mcttool study`` and ``mcttool sweep`` (named in a
scenario file as ``"package.module:attr"``, see :mod:`mcttool.registry`) and in the tracking
scenarios through :func:`mcttool.sim.scenarios.run_scenario` ``(name, controller=...)`` or
``mcttool track --controller NAME`` (the sea-state scenario runs the paper's controller only).

:class:`TrackingController` is the paper's: a filterpy Kalman filter with disturbance states
(:class:`mcttool.estimation.kalman.KalmanEstimator`) feeding the condensed tracking MPC
(:class:`mcttool.control.mpc.TrackingMPC`), both on the 13-state model discretised at the
MPC's sample time.

The current's direction changes, and a moored turbine weathervanes with it: its heading and its
position on the mooring circle follow the current while the linear model is written for a
current along X. The controller therefore works in a frame that follows the turbine's bearing
from the anchor: a first-order low-pass (time constant
:attr:`TrackingSettings.frame_tau_s`) of the bearing of the acoustic position fix,
relative to the trim's, is taken as the change of the current's direction, and the compass and
the position fix are rotated by it (about the anchor) before the estimator sees them. The
bearing, not the compass, defines the frame: a yaw transient turns the hull for seconds to
minutes while the turbine's place on the mooring circle moves only when the current turns.
Body-frame readings (rates, accelerations, depth, rotor speed) do not depend on the frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from mcttool.states import IDX, INPUT_NAMES

__all__ = ["Controller", "TrackingSettings", "TrackingController", "checked_inputs",
           "step_diagnostics"]

#: ``reference(times) -> depths``: the depth the controller should hold at future times, m.
Reference = Callable[[np.ndarray], np.ndarray]


@runtime_checkable
class Controller(Protocol):
    """What the closed loop needs of a controller.

    Attributes
    ----------
    Ts : float
        Sample time, s: ``step`` is called every ``Ts`` and its inputs are held for ``Ts``.
    """

    Ts: float

    def reset(self, trim) -> None:
        """Start a run at the equilibrium ``trim`` (``x_eq``, ``u_eq``, optionally ``e_eq``)."""

    def step(self, measurement: np.ndarray, t: float, reference: Reference) -> np.ndarray:
        """Plant inputs ``[B_f, B_a, tau_em]`` for the readings of the sensor suite at time t."""

    def diagnostics(self) -> dict:
        """``{"step": {...}, "counters": {...}}``: per-step values of the last step (recorded
        every sample when their names are known to the loop, e.g. ``x_hat``, ``qp_solve_time``)
        and run totals (integers, stored with the run: ``qp_failures``, ...). A controller may
        also have ``step_diagnostics()``, the ``"step"`` part alone (:func:`step_diagnostics`)."""


def step_diagnostics(controller) -> dict:
    """``controller.diagnostics()["step"]``, from its ``step_diagnostics()`` where it has one.

    The loop (and a supervisor) read the per-step values every sample and the run totals only
    at the end; the totals cost a fair part of a sample's Python when built every time."""
    own = getattr(controller, "step_diagnostics", None)
    return own() if own is not None else controller.diagnostics()["step"]


def checked_inputs(u, controller, t: float) -> np.ndarray:
    """A controller's ``step`` output as 3 finite floats, or a ValueError naming the
    controller, the time and the value (a NaN input must stop the run, not reach the plant)."""
    if (type(u) is np.ndarray and u.dtype == np.float64 and u.shape == (len(INPUT_NAMES),)
            and math.isfinite(u[0]) and math.isfinite(u[1]) and math.isfinite(u[2])):
        return u        # what np.asarray returns for it; the checks below in scalars
    try:
        arr = np.asarray(u, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (len(INPUT_NAMES),) or not np.isfinite(arr).all():
        shown = arr.tolist() if arr is not None else repr(u)
        raise ValueError(f"controller {type(controller).__name__} at t = {t:.0f} s returned "
                         f"{shown}; it must return {len(INPUT_NAMES)} finite inputs "
                         f"[{', '.join(INPUT_NAMES)}]")
    return arr


@dataclass(frozen=True)
class TrackingSettings:
    """Settings of :class:`TrackingController` that are neither MPC nor estimator settings.

    Attributes
    ----------
    frame_tau_s : float
        Time constant of the low-pass of the turbine's bearing from the anchor that defines the
        controller's frame, s (choice: 600 s, slower than the yaw and sway modes of the linear
        model, whose time constants are below 10 s, and faster than the current's direction
        changes, which take hours; 0 keeps the frame fixed at the trim's bearing).
    """

    frame_tau_s: float = 600.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.frame_tau_s) and self.frame_tau_s >= 0):
            raise ValueError(f"frame_tau_s = {self.frame_tau_s} s must be >= 0")


@dataclass(frozen=True)
class _Start:
    """An equilibrium known only by its state (a current along X)."""

    x_eq: np.ndarray


def _bearing(x13) -> float:
    """Bearing of the turbine from the anchor, rad from X towards Y."""
    return float(np.arctan2(x13[IDX["y"]], x13[IDX["x"]]))


def _rotate_xy(x, y, angle):
    """Coordinates of (x, y) in a frame turned by ``angle`` about the anchor."""
    c, s = np.cos(angle), np.sin(angle)
    return c * x + s * y, -s * x + c * y


@dataclass
class _BearingFrame:
    """The controller's frame: the readings rotated by the filtered change of the bearing."""

    bearing_eq: float
    tau_s: float
    Ts: float
    i_compass: int | None
    i_xy: tuple[int, int] | None
    angle: float = 0.0
    _since: int = field(default=0)

    def state_to_model_frame(self, x13) -> np.ndarray:
        """A 13-state vector seen in this frame (position about the anchor, heading)."""
        out = np.array(x13[:13], dtype=float)
        out[IDX["x"]], out[IDX["y"]] = _rotate_xy(x13[IDX["x"]], x13[IDX["y"]], self.angle)
        out[IDX["psi"]] = x13[IDX["psi"]] - self.angle
        return out

    def to_model_frame(self, y: np.ndarray) -> np.ndarray:
        """Readings in the frame whose X axis is the filtered bearing of the turbine."""
        if self.i_xy is None:
            return y
        ix, iy = self.i_xy
        self._since += 1
        if self.tau_s > 0 and np.isfinite(y[ix]) and np.isfinite(y[iy]):
            # first-order low-pass of the bearing change, exact for the time since the last fix
            a = np.exp(-self._since * self.Ts / self.tau_s)
            change = np.arctan2(y[iy], y[ix]) - self.bearing_eq
            self.angle = a * self.angle + (1.0 - a) * change
            self._since = 0
        if self.angle == 0.0:
            return y
        out = np.array(y, dtype=float)
        out[ix], out[iy] = _rotate_xy(y[ix], y[iy], self.angle)
        if self.i_compass is not None:
            out[self.i_compass] = y[self.i_compass] - self.angle
        return out


class TrackingController:
    """Kalman estimator + tracking MPC on a discrete 13-state model (the paper's controller).

    Parameters
    ----------
    model : control.StateSpace
        The discrete linear model (sample time ``mpc_settings.Ts``), e.g.
        ``discretize(linearize(trim), Ts)``; :meth:`from_trim` and :meth:`from_params` build it.
    mpc_settings : mcttool.control.mpc.MPCSettings
        Settings of the MPC (its ``x_eq``, ``u_eq`` are the model's operating point); its
        ``Ts`` is the controller's sample time.
    sensors : mcttool.estimation.sensors.SensorSuite, optional
        What the turbine measures (default :func:`~mcttool.estimation.sensors.mct_sensor_suite`).
    estimator_settings : mcttool.estimation.kalman.EstimatorSettings, optional
    settings : TrackingSettings, optional
    trim : mcttool.plant.trim.TrimResult, optional
        The equilibrium the model was linearised at (what a study or a tracking run needs to
        know about the controller's turbine).
    """

    def __init__(self, model, mpc_settings, sensors=None, estimator_settings=None,
                 settings: TrackingSettings | None = None, trim=None):
        from mcttool.control.mpc import TrackingMPC
        from mcttool.estimation.kalman import EstimatorSettings, KalmanEstimator
        from mcttool.estimation.sensors import mct_sensor_suite

        self.model = model
        self.trim = trim
        self.settings = settings or TrackingSettings()
        self.mpc = TrackingMPC(model, mpc_settings).setup()
        self.sensors = sensors if sensors is not None else mct_sensor_suite()
        x_eq, u_eq = tuple(mpc_settings.x_eq), tuple(mpc_settings.u_eq)
        self.estimator = KalmanEstimator(model, self.sensors,
                                         estimator_settings or EstimatorSettings(x_eq, u_eq))
        self.estimator.setup(np.asarray(x_eq))
        self.Ts = float(mpc_settings.Ts)
        self._x_eq = np.asarray(x_eq, dtype=float)
        self._u_prev = np.asarray(u_eq, dtype=float)
        self._first = True
        self._frame = self._bearing_frame(_Start(self._x_eq))
        self._horizon = self.Ts * np.arange(1, self.mpc.settings.N + 1)

    @classmethod
    def from_trim(cls, trim, mpc_settings, **kwargs) -> "TrackingController":
        """The controller on ``discretize(linearize(trim), mpc_settings.Ts)``."""
        from mcttool.plant.linearize import discretize, linearize

        return cls(discretize(linearize(trim), mpc_settings.Ts), mpc_settings, trim=trim,
                   **kwargs)

    @classmethod
    def from_params(cls, params=None, mpc: dict | None = None, generator_law: bool = True,
                    design_current: float = 1.6, design_depth: float = 50.0,
                    frame_tau_s: float = TrackingSettings.frame_tau_s) -> "TrackingController":
        """The paper's controller for the turbine ``params`` at a design point.

        Parameters
        ----------
        params : mcttool.params.Params, optional
            The turbine the model is built from (default ``Params()``).
        mpc : dict, optional
            Overrides of :class:`mcttool.control.mpc.MPCSettings` fields (``Ts`` included).
        generator_law : bool
            Control structure. True (default): the generator law ``tau_em = -K p_r^2`` is an
            inner loop of the plant (it runs every 0.05 s in the reference model) and the MPC's
            torque input is the offset to it, within ``0.2 |tau_eq|``. False: the MPC sets the
            whole torque within ``0.2 |tau_eq|`` of the design point's -- the rotor then stalls
            when the current drops by more than about 10 %, because the torque cannot follow
            ``tau_eq ~ U^2``. The plant simulated must be the one ``controller.trim.params``
            describes.
        design_current, design_depth : float
            Design point, m/s and m (the paper's 1.6 m/s at 50 m).
        frame_tau_s : float
            :attr:`TrackingSettings.frame_tau_s`, s.
        """
        from mcttool.control.mpc import MPCSettings
        from mcttool.params import Params
        from mcttool.plant.trim import trim_point

        cls.check_values(generator_law, design_current, design_depth, frame_tau_s, params)
        p = (params if params is not None else Params()).replace(
            generator_law=1.0 if generator_law else 0.0)
        trim = trim_point(design_current, depth=design_depth, params=p)
        tau_ref = abs(float(trim.outputs["generator_torque"]))
        s = MPCSettings(u_eq=tuple(trim.u_eq), x_eq=tuple(trim.x_eq), tau_reference=tau_ref,
                        **(mpc or {}))
        return cls.from_trim(trim, s, settings=TrackingSettings(frame_tau_s))

    @staticmethod
    def check_values(generator_law: bool = True, design_current: float = 1.6,
                     design_depth: float = 50.0, frame_tau_s: float = TrackingSettings.frame_tau_s,
                     params=None) -> None:
        """Raise ValueError for a :meth:`from_params` option it refuses, before any trim: a
        design current that is not a positive speed, a design depth outside the water column
        (of ``params``, default the reference turbine's), a negative ``frame_tau_s``."""
        from mcttool.config_io import is_finite_number
        from mcttool.params import Params

        if not isinstance(generator_law, bool):
            raise ValueError(f"generator_law = {generator_law!r} must be true or false")
        if not (is_finite_number(design_current) and design_current > 0):
            raise ValueError(f"design_current = {design_current!r} m/s must be finite and > 0")
        z_anchor = (params if params is not None else Params()).z_anchor
        if not (is_finite_number(design_depth) and 0 < design_depth < z_anchor):
            raise ValueError(f"design_depth = {design_depth!r} m is outside the water column "
                             f"(0, {z_anchor:g}) m")
        if not is_finite_number(frame_tau_s):
            raise ValueError(f"frame_tau_s = {frame_tau_s!r} s must be a finite number >= 0")
        TrackingSettings(frame_tau_s)

    # -- the protocol ------------------------------------------------------------------------
    def reset(self, trim) -> None:
        """Start a run at the equilibrium ``trim`` (``x_eq``, ``u_eq``, optionally ``e_eq``):
        the frame at its current's direction, the estimator at its state seen in that frame
        with its counters at zero, the MPC without shaped reference or warm start."""
        self._frame = self._bearing_frame(trim)
        self.estimator.setup(self._frame.state_to_model_frame(trim.x_eq))
        self.mpc.reset()
        self._u_prev = np.asarray(trim.u_eq, dtype=float)
        self._first = True

    def step(self, measurement: np.ndarray, t: float, reference: Reference) -> np.ndarray:
        """Estimate, then solve the MPC for the reference over the horizon after ``t``."""
        y = self._frame.to_model_frame(np.asarray(measurement, dtype=float))
        x_hat = self.estimator.make_step(y, None if self._first else self._u_prev)
        ref = np.asarray(reference(t + self._horizon), dtype=float)
        u = self.mpc.make_step(x_hat, self._u_prev, ref,
                               disturbance=self.estimator.state_disturbance())
        self._u_prev, self._first = u, False
        return u

    def applied(self, u) -> None:
        """The inputs actually applied at the last step (a supervisor overrode them): the
        estimator's next prediction and the MPC's slew limits start from them."""
        self._u_prev = np.asarray(u, dtype=float)

    def step_diagnostics(self) -> dict:
        """Per-step: ``x_hat`` (13 states, model frame), ``frame_angle`` (rad) and the QP
        figures."""
        last = self.mpc.last
        return {"x_hat": self.estimator.x_hat, "qp_solve_time": last.solve_time_s,
                "qp_iterations": last.iterations, "qp_ok": float(last.ok),
                "slack": last.slack_m, "z_ref_shaped": last.reference_m,
                "step_time": last.step_time_s, "frame_angle": self._frame.angle}

    def diagnostics(self) -> dict:
        """``step``: :meth:`step_diagnostics`; counters: QP failures, clipped inputs, cold
        retries and the estimator's."""
        c = self.estimator.counters
        return {
            "step": self.step_diagnostics(),
            "counters": {"qp_failures": int(self.mpc.n_failures),
                         "inputs_clipped": int(self.mpc.n_clipped),
                         "qp_cold_retries": int(self.mpc.solver.n_retries),
                         "est_predict_only": int(c.predict_only), "est_missing": int(c.missing),
                         "est_out_of_range": int(c.out_of_range), "est_gated": int(c.gated)},
        }

    # -- what the loop reports about the controller ------------------------------------------
    @property
    def limits(self):
        """Input limits the controller keeps (:class:`mcttool.control.mpc.InputLimits`)."""
        return self.mpc.limits

    def describe(self) -> dict:
        """Attributes stored with a run: limits, design point, solver settings."""
        lim = self.mpc.limits
        return {"u_min": lim.u_min.tolist(), "u_max": lim.u_max.tolist(),
                "du_max": lim.du_max.tolist(), "x_eq": self.mpc.x_eq.tolist(),
                "u_eq": self.mpc.u_eq.tolist(), "warm_start": self.mpc.settings.warm_start,
                "solver": self.mpc.settings.solver}

    def _bearing_frame(self, start) -> "_BearingFrame":
        """The frame of a run starting at the equilibrium ``start``: turned from the model's
        operating point by the start's current direction (its ``e_eq[2]``, 0 if it has none);
        the bearing the turbine would have in a current along X is the reference of the
        filter."""
        names = self.sensors.names
        i_c = names.index("compass") if "compass" in names else None
        i_xy = ((names.index("acoustic_x"), names.index("acoustic_y"))
                if {"acoustic_x", "acoustic_y"} <= set(names) else None)
        e_eq = getattr(start, "e_eq", None)
        angle = 0.0 if e_eq is None else float(e_eq[2])
        return _BearingFrame(_bearing(start.x_eq) - angle, self.settings.frame_tau_s, self.Ts,
                             i_c, i_xy, angle=angle)
