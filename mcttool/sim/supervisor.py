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

An action lasts until the prediction is back inside the guard band by ``hysteresis_m``.
Each start of an action is an intervention, logged with its time and kind (``log``,
``diagnostics()["counters"]["supervisor_interventions"]``). The inputs the inner controller is
told were applied are those it could have chosen (clipped to its limits), so its estimator and
MPC stay consistent with their model. Roll and yaw have no actuator beyond the inner
controller's (the tanks lie on the hull's axis); they are reported, not supervised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcttool.states import IDX

__all__ = ["SupervisorSettings", "Supervisor", "MODES"]

#: Action codes recorded per sample (``supervisor_mode``).
MODES = {"none": 0, "descend": 1, "ascend": 2, "pitch": 3}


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

    def __post_init__(self) -> None:
        if not (np.isfinite(self.z_min_m) and np.isfinite(self.z_max_m)
                and 0 <= self.z_min_m < self.z_max_m):
            raise ValueError(f"supervisor depth band [{self.z_min_m}, {self.z_max_m}] m must "
                             "satisfy 0 <= z_min < z_max")
        for name in ("guard_m", "hysteresis_m", "lookahead_s", "rate_tau_s", "euler_guard_deg"):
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
    """

    def __init__(self, inner, settings: SupervisorSettings | None = None):
        self.inner = inner
        self.settings = settings or SupervisorSettings()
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

    # -- the protocol ------------------------------------------------------------------------
    def reset(self, trim) -> None:
        """Reset the inner controller and the supervisor's state at ``trim``."""
        self.inner.reset(trim)
        self.log = []
        self._mode = "none"
        self._z_prev, self._rate = None, 0.0
        self._u_prev = np.asarray(trim.u_eq, dtype=float)
        self._u_eq = np.asarray(getattr(self.inner, "trim", trim).u_eq, dtype=float)
        outputs = getattr(getattr(self.inner, "trim", None), "outputs", None) or trim.outputs
        self._tau_ref = abs(float(outputs["generator_torque"]))

    def step(self, measurement, t: float, reference) -> np.ndarray:
        """The inner controller's inputs, overridden while an action is on."""
        u = np.asarray(self.inner.step(measurement, t, reference), dtype=float)
        x_hat = self.inner.diagnostics()["step"].get("x_hat")
        if x_hat is None:
            return self._hold(u)
        self._update_mode(float(x_hat[IDX["z"]]), float(x_hat[IDX["theta"]]), t)
        if self._mode != "none":
            u = self._action(u, float(x_hat[IDX["theta"]]))
            if hasattr(self.inner, "applied"):
                self.inner.applied(np.clip(u, self.inner.limits.u_min, self.inner.limits.u_max))
        return self._hold(u)

    def diagnostics(self) -> dict:
        d = self.inner.diagnostics()
        step = dict(d.get("step", {}))
        step["supervisor_mode"] = float(MODES[self._mode])
        counters = dict(d.get("counters", {}))
        counters["supervisor_interventions"] = len(self.log)
        for kind in ("descend", "ascend", "pitch"):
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
                    "supervisor_log": ";".join(f"{t:.0f}:{k}" for t, k in self.log)})
        return out

    # -- the supervisor ----------------------------------------------------------------------
    def _update_mode(self, z: float, theta: float, t: float) -> None:
        s = self.settings
        if self._z_prev is not None:
            a = np.exp(-self.Ts / s.rate_tau_s) if s.rate_tau_s > 0 else 0.0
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
            if np.degrees(abs(theta)) > (start - 0.5 if self._mode == "pitch" else start):
                mode = "pitch"
        if mode != self._mode and mode != "none":
            self.log.append((float(t), mode))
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
        out[:2] = np.clip(out[:2], 0.0, 1.0)
        return out

    def _hold(self, u: np.ndarray) -> np.ndarray:
        lim = self.limits
        du = lim.du_max
        u = np.clip(u, self._u_prev - du, self._u_prev + du)
        u = np.clip(u, lim.u_min, lim.u_max)
        self._u_prev = u
        return u


def _design_torque(inner) -> float:
    return abs(float(inner.trim.outputs["generator_torque"]))
