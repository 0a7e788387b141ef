"""A supervisory layer over any controller: the depth band and the Euler band in every run.

Beyond the paper. The tracking MPC keeps the depth within soft bounds (35-205 m, the planner's
40-200 m widened by 5 m) with the tanks and a generator torque within +-20 % of the design
torque; a drop of the raw current within minutes lifts the turbine faster than a tank can empty
(22 min). :class:`Supervisor` wraps any :class:`~mcttool.sim.controller.Controller` and, when
the depth predicted a short time ahead leaves a guard band inside the bounds (or the pitch
approaches its limit), overrides the inner controller's inputs with what the hardware can do:

``descend``  the predicted depth is above ``z_min + guard``: both tanks flood at the pump's
             slew limit and the generator torque offset goes to ``+torque_fraction |tau_eq|``
             (less braking: the rotor speeds up, its thrust rises and the mooring pulls the
             turbine down -- the controlled descent);
``ascend``   the predicted depth is below ``z_max - guard``: both tanks blow at the slew limit
             and the torque offset goes to ``-torque_fraction |tau_eq|``;
``pitch``    ``|theta|`` beyond ``euler_limit - euler_guard``: the tanks move apart at the
             slew limit (more air aft lowers the bow: a fill of the aft tank turns theta
             negative, ``tests/sim/test_supervisor.py``), the mean fill kept.
``anticipate`` (with a forecast of the current) a change of the current speed forecast
             within ``anticipation_horizon_s`` would move the quasi-static depth outside the
             guard band: both tanks move at the slew limit in the compensating direction
             (flood ahead of a drop, blow ahead of a rise) whenever a predicted depth beyond
             the band is due (below), else hold their fill, until the change has arrived and
             the depth has had ``anticipation_lag_s`` to follow it. The generator torque
             stays the inner controller's.

The depth and pitch actions last until the prediction is back inside the guard band by
``hysteresis_m``; the priority is descend/ascend, then pitch, then anticipate.

The anticipation's prediction is quasi-static and linear: with ``g_U`` the steady-state gain
of depth to current speed and ``g_B`` that of depth to each tank's fill
(:func:`mcttool.plant.linearize.steady_state_gains` at the inner controller's trim), the depth
at a forecast time ``tau`` is ``z + g_U (U(tau) - U_f)`` before an action and
``z_0 + g_U (U(tau) - U_0) + g_B . (B - B_0)`` during one (``z_0``, ``U_0``, ``B_0`` at its
start). The depth follows the net force through the slow surge-heave mode, so ``U_f`` is the
forecast speed at the present time low-passed over ``anticipation_lag_s``: the speed the
depth has followed (a revision of the forecast of the present moves it by the revision: it is
no change of the current). A predicted depth is due when it lies beyond the guard band
(for a start; during an action, less than ``hysteresis_m`` inside it) at a lead of at most
``anticipation_lead`` times the pumping time that brings it ``hysteresis_m`` inside (within
the fill the tanks have left): the fill ramp keeps pace with the forecast. Buoyancy and drag
act on the hull at once, so a ramp centred on a step of the current (lead 0.5) keeps the net
vertical force, and the depth's excursion, smallest. An action starts only while the present
depth is inside the guard band (beyond it is the descent's or ascent's to act on), and not
during a descent or an ascent: they already move both tanks at the slew limit, and the depth,
lagging the fill they have moved, is no quasi-static start for the prediction. It may start
during the pitch action: that action moves the tanks apart and keeps their mean fill (the
depth changes by ``|g_B[1] - g_B[0]|`` per unit fill moved apart, a small part of the
``|g_B[0] + g_B[1]|`` of both tanks together), and it outranks the anticipation sample by
sample, so the two never set the tanks at once. The started action waits, counting the fill
moved from its start, then moves both tanks alike, keeping the difference the pitch action
set. The current's change with depth is left out (the Gulf Stream is faster near the surface,
so a rising turbine meets a faster current: the prediction overstates a rise).

Each start of an action is an intervention, logged with its time and kind (``log``,
``diagnostics()["counters"]["supervisor_interventions"]``). An anticipation that a descent,
ascent or pitch action interrupted is the same action when it takes the tanks back: it is
logged as :data:`RESUMED` (``anticipate_resumed``), no new intervention. The inputs the inner
controller is told were applied are those it could have chosen (clipped to its limits), so
its estimator and MPC stay consistent with their model. Roll and yaw have no actuator beyond
the inner controller's (the tanks lie on the hull's axis); they are reported, not supervised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from mcttool.states import IDX

__all__ = ["SupervisorSettings", "Supervisor", "MODES", "RESUMED", "DepthGains",
           "forecast_at_depth"]

#: Action codes recorded per sample (``supervisor_mode``).
MODES = {"none": 0, "descend": 1, "ascend": 2, "pitch": 3, "anticipate": 4}

#: Log kind of an anticipation taking the tanks back after a descent, ascent or pitch action
#: interrupted it: the same action (``supervisor_mode`` 4 again), no new intervention.
RESUMED = "anticipate_resumed"

#: ``forecast(t_s, depth_m, horizon_s) -> (times_s, speed_m_s)``: the current speed forecast at
#: a depth from ``t_s`` over ``horizon_s`` (times increasing, the first at or before ``t_s``).
#: Its ``name`` attribute, else its ``__name__``, names it in the supervisor's errors.
ForecastSource = Callable[[float, float, float], tuple]


@dataclass(frozen=True)
class SupervisorSettings:
    """Bands and authority of the :class:`Supervisor` (all choices unless cited).

    Attributes
    ----------
    z_min_m, z_max_m : float
        Depth band kept, m (the planner's 40-200 m, fact sheet §11.3, widened by 5 m).
    guard_m : float
        The action starts when the predicted depth is within this of a bound, m (inside the
        5 m between the band and the planner's 40-200 m, so that holding 40 m is no action).
    hysteresis_m : float
        It ends when the prediction is this far back inside the guard, m.
    lookahead_s : float
        The prediction is ``z + dz/dt * lookahead_s`` (dz/dt from the estimated depth, low-pass
        filtered over ``rate_tau_s``): about the time the tanks need to reverse a 0.1 m/s
        vertical motion at their slew limit.
    rate_tau_s : float
        Time constant of the depth-rate filter, s (longer than the wave periods, 3-30 s).
    euler_limit_deg, euler_guard_deg : float
        The pitch band (the paper's +-6 deg) and the margin the pitch action starts at, deg.
    torque_fraction : float
        Torque offset the supervisor may command, times the design |tau_eq| (the MPC's 0.2
        widened to 0.5: at +0.4 the rotor speeds up by 12 % at the design point).
    anticipate : bool
        Act ahead of a forecast change of the current when the supervisor is given a forecast.
    anticipation_horizon_s : float
        How far ahead the forecast is read, s: a full tank stroke at the pumps' limit
        (1 / ``fill_rate_max`` = 1342 s, fact sheet §11.1) plus ``anticipation_lag_s``,
        rounded up to 30 min (a full-stroke action starts at most a stroke ahead).
    anticipation_lag_s : float
        How long the fill is held after the change has arrived, s: the depth follows a force
        change with the slow surge-heave mode of the linear model (paper eigenvalue
        -0.0033 +- 0.0021j: 1 / 0.0033 = 300 s).
    anticipation_lead : float
        The action starts this fraction of its pumping time before the change, in [0, 1]
        (0.5: the fill ramp centred on the change, module docstring).
    forecast_period_s : float
        The forecast is asked again every this many seconds, s (the record's 10-minute
        ensembles: the forecast changes with new data only that often).
    """

    z_min_m: float = 35.0
    z_max_m: float = 205.0
    guard_m: float = 2.0
    hysteresis_m: float = 1.0
    lookahead_s: float = 180.0
    rate_tau_s: float = 60.0
    euler_limit_deg: float = 6.0
    euler_guard_deg: float = 1.5
    torque_fraction: float = 0.5
    anticipate: bool = True
    anticipation_horizon_s: float = 1800.0
    anticipation_lag_s: float = 300.0
    anticipation_lead: float = 0.5
    forecast_period_s: float = 600.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.z_min_m) and np.isfinite(self.z_max_m)
                and 0 <= self.z_min_m < self.z_max_m):
            raise ValueError(f"supervisor depth band [{self.z_min_m}, {self.z_max_m}] m must "
                             "satisfy 0 <= z_min < z_max")
        for name in ("guard_m", "hysteresis_m", "lookahead_s", "rate_tau_s", "euler_guard_deg",
                     "anticipation_lag_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"supervisor {name} = {v} must be >= 0")
        if 2 * self.guard_m >= self.z_max_m - self.z_min_m:
            raise ValueError(f"supervisor guard {self.guard_m} m leaves no band inside "
                             f"[{self.z_min_m}, {self.z_max_m}] m")
        if not 0 < self.euler_guard_deg < self.euler_limit_deg <= 90:
            raise ValueError(f"euler guard {self.euler_guard_deg} deg must be in (0, limit "
                             f"{self.euler_limit_deg} deg), limit <= 90 deg")
        if not 0 < self.torque_fraction <= 1:
            raise ValueError(f"supervisor torque_fraction = {self.torque_fraction} is outside "
                             "(0, 1]")
        if not 0 <= self.anticipation_lead <= 1:
            raise ValueError(f"supervisor anticipation_lead = {self.anticipation_lead} is "
                             "outside [0, 1]")
        for name in ("anticipation_horizon_s", "forecast_period_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0 < v <= 86400.0):
                raise ValueError(f"supervisor {name} = {v} s is outside (0, 86400] s")


@dataclass(frozen=True)
class DepthGains:
    """Steady-state gains of the depth, from the linear model at a trim.

    Attributes
    ----------
    dz_dU : float
        Depth per current speed at fixed fills, m per m/s (positive: more drag, deeper).
    dz_dfill : ndarray, shape (2,)
        Depth per air fill of the fore and aft tank, m per unit fill (negative: more air,
        shallower).
    """

    dz_dU: float
    dz_dfill: np.ndarray

    @classmethod
    def from_trim(cls, trim) -> "DepthGains":
        """The gains of :func:`mcttool.plant.linearize.steady_state_gains` at ``trim``."""
        from mcttool.plant.linearize import steady_state_gains

        G = steady_state_gains(trim)
        row = IDX["z"]
        return cls(float(G["environment"][row, 0]), np.array(G["inputs"][row, :2], dtype=float))

    def excursion(self, dU, dfill=(0.0, 0.0)):
        """Quasi-static depth change for a speed change ``dU`` (m/s) and fill change ``dfill``
        (per tank), m (positive down)."""
        return self.dz_dU * np.asarray(dU, dtype=float) + float(self.dz_dfill @ np.asarray(dfill))


@dataclass
class _Anticipation:
    """An anticipation action under way: its direction (+1 flood, -1 blow) and its start;
    ``logged`` once it has taken the tanks (a later log entry of it is a resumption)."""

    direction: int
    z0: float
    speed0: float
    fill0: np.ndarray
    arrived_s: float | None = None
    logged: bool = False


def forecast_at_depth(forecaster, dt_s: float = 600.0,
                      depth_range: tuple[float, float] | None = None,
                      name: str | None = None) -> ForecastSource:
    """A :data:`ForecastSource` from a forecaster's ``forecast(t0_s, horizon_s, depths, dt_s)``:
    its mean speed at the turbine's depth (clipped to ``depth_range``, m), every ``dt_s`` s
    (default: the record's 10-minute ensembles). ``name`` (its registry name; default its
    class) names the forecaster in the errors of its forecasts."""
    if not (np.isfinite(dt_s) and dt_s > 0):
        raise ValueError(f"forecast dt_s = {dt_s} s must be finite and > 0")
    return _AtDepth(forecaster, float(dt_s), depth_range,
                    name if name is not None else type(forecaster).__name__)


@dataclass(frozen=True, eq=False)
class _AtDepth:
    """A forecaster read at one depth (:func:`forecast_at_depth`)."""

    forecaster: object
    dt_s: float
    depth_range: tuple[float, float] | None
    name: str

    def __call__(self, t_s: float, depth_m: float, horizon_s: float):
        from mcttool.planning.forecast import validate_forecast

        z = float(depth_m if self.depth_range is None else np.clip(depth_m, *self.depth_range))
        fc = self.forecaster.forecast(float(t_s), float(horizon_s), np.array([z]),
                                      dt_s=self.dt_s)
        # the planners' check of a forecast, with the loop's naming of the forecaster
        fc = validate_forecast(fc, f"forecaster {self.name!r} at t = {float(t_s):.0f} s: "
                                   "forecast")
        return fc.times_s, fc.mean[:, 0]


def _source_name(source) -> str:
    """How a :data:`ForecastSource` is named in errors."""
    return str(getattr(source, "name", None) or getattr(source, "__name__", None)
               or type(source).__name__)


def _checked_window(out, t: float, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The forecast source's answer at ``t`` (s) as two float arrays, or a one-line
    ValueError naming the source ``name``, the time, the bad value and what is allowed."""
    what = f"forecaster {name!r} at t = {t:.0f} s: forecast"
    try:
        times, speed = (np.asarray(a, dtype=float) for a in out)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} is not a pair (times_s, speed_m_s) of float arrays: "
                         f"{exc}") from None
    if times.ndim != 1 or times.shape != speed.shape or times.size < 1:
        raise ValueError(f"{what} times have shape {times.shape} and speeds {speed.shape}; "
                         "both must be 1-D of one length >= 1")
    bad = ~np.isfinite(times)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{what} time {times[i]} s (entry {i}) is not finite")
    bad = ~(np.isfinite(speed) & (speed >= 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{what} speed {speed[i]:g} m/s at {times[i]:.0f} s is outside the "
                         "allowed range [0, inf) m/s")
    step = np.diff(times) <= 0
    if step.any():
        i = int(np.argmax(step))
        raise ValueError(f"{what} times must increase, got {times[i + 1]:.0f} s after "
                         f"{times[i]:.0f} s (entries {i}, {i + 1})")
    if times[0] > t + 1.0:
        raise ValueError(f"{what} starts at {times[0]:.0f} s; it must start at or before "
                         f"t = {t:.0f} s (1 s tolerance)")
    return times, speed


@dataclass(frozen=True)
class _Slew:
    """Slew limits only (a controller that declares no input limits)."""

    du_max: np.ndarray


class _Limits:
    """Input limits of the supervised turbine: the tanks' range and slew, the wider torque."""

    def __init__(self, inner_limits, tau_ref: float, fraction: float, u_eq):
        tau_dev = fraction * tau_ref
        self.u_min = np.array([0.0, 0.0, u_eq[2] - tau_dev])
        self.u_max = np.array([1.0, 1.0, u_eq[2] + tau_dev])
        self.du_max = np.array([inner_limits.du_max[0], inner_limits.du_max[1], 2.0 * tau_dev])


class Supervisor:
    """Wraps a controller and keeps the depth and pitch bands (module docstring).

    Parameters
    ----------
    inner : mcttool.sim.controller.Controller
        Must expose ``limits`` (its ``du_max`` gives the tank slew per sample); its ``trim``,
        ``sensors`` and ``describe()`` are passed through.
    settings : SupervisorSettings, optional
    forecast : ForecastSource, optional
        The current speed forecast the ``anticipate`` action reads (:func:`forecast_at_depth`
        turns a forecaster into one); without it the supervisor acts on the depth and pitch
        only. The gains come from the inner controller's ``trim``.

    Raises
    ------
    ValueError
        From :meth:`step`: a forecast that is not a pair of 1-D arrays of one length, with a
        time that is not finite, a speed that is negative or not finite, times that do not
        increase or start after the request; one line naming the source, the time of the
        request, the value and what is allowed.
    """

    def __init__(self, inner, settings: SupervisorSettings | None = None,
                 forecast: ForecastSource | None = None):
        self.inner = inner
        self.settings = settings or SupervisorSettings()
        self.forecast = forecast
        self.gains: DepthGains | None = None
        self._ant: _Anticipation | None = None
        self._window = None
        self._ahead = None
        self._speed_followed = None
        self.Ts = float(inner.Ts)
        self.trim = getattr(inner, "trim", None)
        self.sensors = getattr(inner, "sensors", None)
        self.log: list[tuple[float, str]] = []
        self._mode = "none"
        self._z_prev = None
        self._rate = 0.0
        self._u_prev = None
        self._tau_ref = None
        self._u_eq = None
        self._hold_limits = None

    # -- the protocol ------------------------------------------------------------------------
    def reset(self, trim) -> None:
        """Reset the inner controller and the supervisor's state at ``trim``."""
        self.inner.reset(trim)
        self._hold_limits = None
        self.log = []
        self._mode = "none"
        self._z_prev, self._rate = None, 0.0
        self._u_prev = np.asarray(trim.u_eq, dtype=float)
        self._u_eq = np.asarray(getattr(self.inner, "trim", trim).u_eq, dtype=float)
        outputs = getattr(getattr(self.inner, "trim", None), "outputs", None) or trim.outputs
        self._tau_ref = abs(float(outputs["generator_torque"]))
        self._ant, self._window, self._ahead = None, None, None
        self._speed_followed = None
        if self._anticipating() and self.gains is None:
            if getattr(self.inner, "trim", None) is None:
                raise ValueError("the anticipate action needs the inner controller's trim "
                                 "(its linear model's gains); give no forecast otherwise")
            self.gains = DepthGains.from_trim(self.inner.trim)

    def use_forecast(self, forecast: ForecastSource | None) -> None:
        """Set (or with None remove) the forecast the ``anticipate`` action reads."""
        self.forecast = forecast

    def step(self, measurement, t: float, reference) -> np.ndarray:
        """The inner controller's inputs, overridden while an action is on."""
        from mcttool.sim.controller import checked_inputs, step_diagnostics

        u = checked_inputs(self.inner.step(measurement, t, reference), self.inner, t)
        x_hat = step_diagnostics(self.inner).get("x_hat")
        if x_hat is None:
            return self._hold(u)
        self._update_mode(float(x_hat[IDX["z"]]), float(x_hat[IDX["theta"]]), t)
        if self._mode != "none":
            u = self._action(u, float(x_hat[IDX["theta"]]))
            if hasattr(self.inner, "applied"):
                self.inner.applied(np.clip(u, self.inner.limits.u_min, self.inner.limits.u_max))
        return self._hold(u)

    def step_diagnostics(self) -> dict:
        """The inner controller's per-step values
        (:func:`mcttool.sim.controller.step_diagnostics`) and ``supervisor_mode``."""
        from mcttool.sim.controller import step_diagnostics

        step = dict(step_diagnostics(self.inner))
        step["supervisor_mode"] = float(MODES[self._mode])
        return step

    def diagnostics(self) -> dict:
        d = self.inner.diagnostics()
        step = self.step_diagnostics()
        counters = dict(d.get("counters", {}))
        counters["supervisor_interventions"] = sum(k != RESUMED for _, k in self.log)
        for kind in ("descend", "ascend", "pitch", "anticipate"):
            counters[f"supervisor_{kind}"] = sum(k == kind for _, k in self.log)
        return {"step": step, "counters": counters}

    @property
    def limits(self):
        """The supervised turbine's input limits (tanks 0-1, torque within ``torque_fraction``);
        the tanks' slew is the inner controller's, else the pumps' rate (``fill_rate_max``)."""
        inner = getattr(self.inner, "limits", None)
        if inner is None:
            rate = self.inner.trim.params.fill_rate_max * self.inner.Ts
            inner = _Slew(np.array([rate, rate, np.inf]))
        return _Limits(inner, self._tau_ref or _design_torque(self.inner),
                       self.settings.torque_fraction,
                       self._u_eq if self._u_eq is not None else self.inner.trim.u_eq)

    def describe(self) -> dict:
        out = dict(self.inner.describe()) if hasattr(self.inner, "describe") else {}
        lim = self.limits
        out.update({"u_min": lim.u_min.tolist(), "u_max": lim.u_max.tolist(),
                    "du_max": lim.du_max.tolist(), "supervisor": 1,
                    "supervisor_forecast": int(self._anticipating()),
                    "supervisor_log": ";".join(f"{t:.0f}:{k}" for t, k in self.log)})
        return out

    # -- the supervisor ----------------------------------------------------------------------
    def _update_mode(self, z: float, theta: float, t: float) -> None:
        s = self.settings
        if self._z_prev is not None:
            a = math.exp(-self.Ts / s.rate_tau_s) if s.rate_tau_s > 0 else 0.0
            self._rate = a * self._rate + (1 - a) * (z - self._z_prev) / self.Ts
        self._z_prev = z
        z_pred = z + self._rate * s.lookahead_s
        lo, hi = s.z_min_m + s.guard_m, s.z_max_m - s.guard_m
        mode = self._mode if self._mode in ("descend", "ascend") else "none"
        if min(z, z_pred) < lo:
            mode = "descend"
        elif max(z, z_pred) > hi:
            mode = "ascend"
        elif mode == "descend" and min(z, z_pred) > lo + s.hysteresis_m:
            mode = "none"
        elif mode == "ascend" and max(z, z_pred) < hi - s.hysteresis_m:
            mode = "none"
        if mode == "none":
            start = s.euler_limit_deg - s.euler_guard_deg
            # hysteresis of 0.5 deg: the action ends half a degree inside where it started
            if math.degrees(abs(theta)) > (start - 0.5 if self._mode == "pitch" else start):
                mode = "pitch"
        if self._anticipating():
            # a descent or ascent already moves both tanks at the slew limit: no new action;
            # the pitch action keeps their mean fill and outranks it (module docstring)
            self._anticipation_update(z, t, may_start=mode not in ("descend", "ascend"))
            if mode == "none" and self._ant is not None:
                mode = "anticipate"
        if mode != self._mode and mode != "none":
            kind = mode
            if mode == "anticipate":
                # the same action after an interruption: logged, but not a new intervention
                kind = RESUMED if self._ant.logged else mode
                self._ant.logged = True
            self.log.append((float(t), kind))
        self._mode = mode

    def _action(self, u: np.ndarray, theta: float) -> np.ndarray:
        s = self.settings
        du = self.inner.limits.du_max[:2]
        prev = self._u_prev
        out = u.copy()
        tau = s.torque_fraction * self._tau_ref
        if self._mode == "descend":
            out[:2] = prev[:2] - du
            out[2] = self._u_eq[2] + tau
        elif self._mode == "ascend":
            out[:2] = prev[:2] + du
            out[2] = self._u_eq[2] - tau
        elif self._mode == "pitch":
            sign = np.sign(theta)           # theta > 0: more air aft, less fore
            out[0] = prev[0] - sign * du[0]
            out[1] = prev[1] + sign * du[1]
        elif self._mode == "anticipate":
            # flooding (direction +1) lowers the air fill; a covered excursion holds the fill
            move = self._anticipation_moving()
            out[:2] = prev[:2] - self._ant.direction * du * float(move)
        out[:2] = np.clip(out[:2], 0.0, 1.0)
        return out

    # -- the anticipation -------------------------------------------------------------------
    def _anticipating(self) -> bool:
        return self.forecast is not None and self.settings.anticipate

    def _forecast_now(self, t: float, z: float) -> float:
        """The forecast speed now, m/s (the forecast asked again every ``forecast_period_s``);
        updates what the depth has followed (:meth:`_follow`)."""
        s = self.settings
        if self._window is None or t - self._window[0] >= s.forecast_period_s - 1e-9:
            old = self._window
            out = self.forecast(t, z, s.anticipation_horizon_s + s.forecast_period_s)
            self._window = (t, *_checked_window(out, t, _source_name(self.forecast)))
            self._window_range = (float(self._window[2].min()), float(self._window[2].max()))
            if old is not None:
                # a revised forecast of the present is no change of the current: the
                # followed speed moves with the revision
                self._speed_followed += (np.interp(t, *self._window[1:])
                                         - np.interp(t, *old[1:]))
        now = float(np.interp(t, *self._window[1:]))
        self._follow(now)
        return now

    def _forecast_ahead(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The samples in ``(t, t + horizon]`` (s) and the forecast speed at them, m/s
        (linear between the forecast's times, held after its last)."""
        ahead = t + self.Ts * np.arange(1, int(self.settings.anticipation_horizon_s / self.Ts) + 1)
        return ahead, np.interp(ahead, *self._window[1:])

    def _may_leave_band(self, z: float) -> bool:
        """Whether any speed of the forecast window could take the predicted depth beyond the
        guard band (a bound that spares the per-sample prediction on most samples)."""
        s = self.settings
        lo, hi = self._window_range
        # the excursion is linear in the speed: its extremes lie at the window's extremes
        dz = (self.gains.dz_dU * (lo - self._speed_followed),
              self.gains.dz_dU * (hi - self._speed_followed))
        return bool(z + min(dz) < s.z_min_m + s.guard_m or z + max(dz) > s.z_max_m - s.guard_m)

    def _follow(self, speed_now: float) -> None:
        """Low-pass the forecast speed of the present over the surge-heave lag (first order):
        the speed the depth has followed so far."""
        if self._speed_followed is None:
            self._speed_followed = speed_now
        lag = self.settings.anticipation_lag_s
        a = math.exp(-self.Ts / lag) if lag > 0 else 0.0
        self._speed_followed = a * self._speed_followed + (1.0 - a) * speed_now

    def _predicted_depths(self, z: float, speed_from: float, speed: np.ndarray) -> np.ndarray:
        """Quasi-static depths at the forecast ``speed`` (m/s): from the depth ``z`` (m) and
        the speed it has followed, or during an action from its start and the fill moved."""
        a = self._ant
        if a is None:
            return z + self.gains.excursion(speed - speed_from)
        return (a.z0 + self.gains.excursion(speed - a.speed0)
                + self.gains.excursion(0.0, self._u_prev[:2] - a.fill0))

    def _beyond(self, z_pred: np.ndarray, direction: int) -> np.ndarray:
        """How far each predicted depth lies beyond the guard band, m (above its top for
        direction +1, below its bottom for -1; <= 0: inside)."""
        s = self.settings
        if direction > 0:
            return s.z_min_m + s.guard_m - z_pred
        return z_pred - (s.z_max_m - s.guard_m)

    def _tank_left(self, direction: int) -> float:
        """The fill both tanks can still move in a direction (+1 flood, -1 blow)."""
        fill = self._u_prev[:2]
        return float(np.min(fill if direction > 0 else 1.0 - fill))

    def _pumping_time_s(self, depth_m: np.ndarray, direction: int) -> np.ndarray:
        """Time both tanks need at the slew limit to move the depth by ``depth_m``, within
        what they have left in that direction, s."""
        per_fill = abs(float(np.sum(self.gains.dz_dfill)))      # m per unit fill of both
        rate = float(np.min(self.inner.limits.du_max[:2])) / self.Ts
        fill = np.minimum(np.maximum(depth_m, 0.0) / per_fill, self._tank_left(direction))
        return fill / rate

    def _anticipation_update(self, z: float, t: float, may_start: bool) -> None:
        """Start (if ``may_start``), keep or end the anticipation action (module docstring)."""
        s = self.settings
        speed_now = self._forecast_now(t, z)
        if self._ant is None and not (may_start and self._may_leave_band(z)):
            return
        times, speed = self._forecast_ahead(t)
        self._ahead = (t, times, speed)
        if self._ant is None:
            for direction in (+1, -1):
                # a depth beyond the band now is the descent's or ascent's to act on
                if self._beyond(np.array([z]), direction)[0] <= 0 and self._due(
                        self._predicted_depths(z, self._speed_followed, speed), times, t,
                        direction, 0.0):
                    self._ant = _Anticipation(direction, z, self._speed_followed,
                                              self._u_prev[:2].copy())
                    return
            return
        # the change has arrived when no more than hysteresis_m of it lies ahead
        ahead = self._ant.direction * self.gains.dz_dU * (speed_now - speed)
        if ahead.size and float(np.max(ahead)) > s.hysteresis_m:
            self._ant.arrived_s = None
        elif self._ant.arrived_s is None:
            self._ant.arrived_s = t
        elif t - self._ant.arrived_s >= s.anticipation_lag_s:
            # the depth has followed the change: its speed is the present one
            self._ant, self._speed_followed = None, speed_now

    def _due(self, z_pred: np.ndarray, times: np.ndarray, t: float, direction: int,
             inside_m: float) -> bool:
        """Whether a predicted depth lies beyond the guard band (or less than ``inside_m``
        inside it) at a lead of at most ``anticipation_lead`` times the pumping time that
        brings it ``hysteresis_m`` inside (within the fill the tanks have left)."""
        s = self.settings
        beyond = self._beyond(z_pred, direction) + inside_m
        pumping = self._pumping_time_s(beyond - inside_m + s.hysteresis_m, direction)
        return bool(np.any((beyond > 0) & (times - t <= s.anticipation_lead * pumping)))

    def _anticipation_moving(self) -> bool:
        """Whether the tanks must move now: a depth predicted with the present fill is still
        short of ``hysteresis_m`` inside the guard band at a lead that is due (the fill ramp
        keeps pace with the forecast), and the tanks have fill left to move."""
        a = self._ant
        t, times, speed = self._ahead
        z_pred = self._predicted_depths(a.z0, a.speed0, speed)
        return (self._tank_left(a.direction) > 0
                and self._due(z_pred, times, t, a.direction, self.settings.hysteresis_m))

    def _hold(self, u: np.ndarray) -> np.ndarray:
        lim = self._hold_limits
        if lim is None:            # fixed from the reset on (the trim's torque and inputs)
            lim = self._hold_limits = self.limits
        du = lim.du_max
        # np.clip's arithmetic (bounds in order) without its dispatch, twice per sample
        u = np.minimum(np.maximum(u, self._u_prev - du), self._u_prev + du)
        u = np.minimum(np.maximum(u, lim.u_min), lim.u_max)
        self._u_prev = u
        return u


def _design_torque(inner) -> float:
    return abs(float(inner.trim.outputs["generator_torque"]))
