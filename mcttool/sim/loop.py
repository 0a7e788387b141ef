"""The closed loop: sensors -> controller -> plant every Ts, with a reference from a schedule or
a planner, in an environment (a current field or a scenario's function of time).

One loop serves the tracking scenarios (``mcttool track``) and the integrated study
(``mcttool study``, ``mcttool sweep``): :func:`run_loop` takes any plant with
``step(x, u, e, dt, t=...)``, any :class:`~mcttool.sim.controller.Controller`, an environment
and a reference source, and returns one ``xarray.Dataset`` with the same variables for both.

Sample k at time t_k: the sensors read the plant state x_k; the reference source is updated
(a planner plans every T_p from the depth the controller estimated at the previous sample,
snapped to its grid); the controller turns the readings into u_k; the environment gives the
current at the turbine; the plant integrates over [t_k, t_k + Ts] with u_k held. The sensor
noise is drawn from the :data:`~mcttool.random_streams.SENSOR_NOISE` stream of the run's seed,
not from a generator seeded with it: the sea state and the turbulence of a run take the same
seed, and the noise must not repeat their draws (:mod:`mcttool.random_streams`).

Power bookkeeping per sample (SI inside, :mod:`mcttool.power` holds each law):

* generated: the electrical power ``-tau_gen p_r eta_gen`` with ``tau_gen`` the generator law
  plus the torque input when the plant runs the law;
* pumped: emptying a tank (its air fill rising) costs ``(p_atm + rho g z_tank) V dB / eta_p``
  at the tank's own depth; flooding is free;
* net = generated - pumped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np
import xarray as xr

from mcttool.plant.environment import is_environment
from mcttool.power import electrical_power_w, generator_torque, pump_energy_j
from mcttool.random_streams import SENSOR_NOISE, stream_rng
from mcttool.sim.controller import checked_inputs, step_diagnostics
from mcttool.sim.metrics import count_violations
from mcttool.states import IDX, INPUT_NAMES, INPUT_UNITS, N_STATES, STATE_NAMES, STATE_UNITS

__all__ = ["Environment", "ReferenceSource", "ScheduleReference", "PlannerReference",
           "FunctionEnvironment", "run_loop"]


class Environment(Protocol):
    """The plant's environment input at a time and plant state."""

    def at(self, t: float, x: np.ndarray) -> np.ndarray:
        """``[U_c, dU_dz, chi_c]`` (m/s, 1/s, rad) at the turbine at time ``t`` (s), or a
        :class:`mcttool.plant.environment.ProfileEnvironment` (what ``Plant.step`` takes).
        Optional: ``mean_e(t, depth)``, the mean current recorded as ``U_c``, ``dU_dz``,
        ``chi_c``; ``record()``, variables for the run's dataset."""


class ReferenceSource(Protocol):
    """Where the depth reference comes from: a schedule or a planner."""

    def update(self, k: int, t: float, depth_m: float) -> None:
        """Sample ``k`` at time ``t``; ``depth_m`` is the controller's depth estimate, m."""

    def __call__(self, times: np.ndarray) -> np.ndarray:
        """Reference depth at ``times`` (s), m."""

    def now(self, t: float) -> float:
        """The reference at ``t`` (recorded as ``z_ref``), m."""

    def record(self) -> dict:
        """Variables of the source for the run's dataset (``{name: (dims, values, attrs)}``)."""


@dataclass
class FunctionEnvironment:
    """An environment given as ``environment(t) -> [U_c, dU_dz, chi_c]`` (tracking scenarios)."""

    environment: Callable[[float], np.ndarray]

    def at(self, t: float, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.environment(t), dtype=float)


@dataclass
class ScheduleReference:
    """A reference given as a function of time, ``reference(times) -> depths``."""

    reference: Callable[[np.ndarray], np.ndarray]

    def update(self, k: int, t: float, depth_m: float) -> None:
        pass

    def __call__(self, times):
        return np.asarray(self.reference(np.asarray(times, dtype=float)), dtype=float)

    def now(self, t: float) -> float:
        return float(self(np.array([t]))[0])

    def record(self) -> dict:
        return {}


class PlannerReference:
    """The depth a planner chose, re-planned every T_p (paper Fig. 2, online phase).

    At each planning instant the planner receives the depth the turbine is at on its grid and
    the forecaster's forecast conditioned on the data so far, and returns the target depth of
    the next step; the controller tracks it. The turbine is at its previous target while the
    estimated depth is less than half an action (``dz_m / 2``) from it: the turbulent
    swings about a held depth are not a move, and snapping them to the nearest grid depth
    would have a planner that holds 50 m on a 5 m grid with 10 m actions rise from 55 to 45.
    Beyond that the estimate snapped to the grid is passed on (a tracking error, the floor or
    the supervisor goes back to the planner).

    Parameters
    ----------
    planner : object with ``plan(t_s, depth_m, forecast)`` (optionally ``reset(episode)``)
    forecaster : object with ``forecast(t0_s, horizon_s, depths, dt_s)``
    planning : mcttool.planning.problem.PlanningSettings
    steps_per_plan : int
        Controller samples per planning step.
    start_depth_m : float
    depth_floor : callable, optional
        ``depth_floor(t) -> m``: the shallowest depth tracking can hold at ``t`` (e.g.
        :class:`mcttool.sim.response.DepthFloor`, from the response table and the sea state);
        a planned target above it is lowered to the first planning depth at or below it.
    names : tuple of str, optional
        Names of the planner and the forecaster in error messages (default: their classes).

    Raises
    ------
    ValueError
        From :meth:`update`: a forecast that is not finite, of the wrong shape, with a negative
        std or not covering the planning depths, or a planned depth that is not finite, outside
        the planning range, off its grid or more than one ``dz_m`` from the depth the planner
        was given; each named with the time of the plan.
    """

    def __init__(self, planner, forecaster, planning, steps_per_plan: int, start_depth_m: float,
                 depth_floor: Callable[[float], float] | None = None,
                 names: tuple[str, str] | None = None):
        self.names = names or (type(planner).__name__, type(forecaster).__name__)
        self.depth_floor = depth_floor
        self.planner = planner
        self.forecaster = forecaster
        self.planning = planning
        self.steps_per_plan = int(steps_per_plan)
        self.target = float(start_depth_m)
        self._rows: dict[str, list] = {k: [] for k in (
            "plan_time", "plan_from_m", "plan_target_m", "plan_forecast_speed",
            "plan_forecast_time", "plan_forecast_mean", "plan_forecast_std", "plan_floor_m")}

    def reset(self, field, t0_s: float) -> None:
        """Start an episode of the planner on ``field`` at ``t0_s``."""
        from mcttool.planning.env import Episode

        if hasattr(self.planner, "reset"):
            try:
                self.planner.reset(Episode(field, t0_s, self.forecaster, "online",
                                           self.depth_floor))
            except ValueError as exc:   # e.g. the oracle's episode beyond the field's end
                raise ValueError(f"planner {self.names[0]!r} reset at t = {t0_s:.0f} s: "
                                 f"{exc}") from exc

    def update(self, k: int, t: float, depth_m: float) -> None:
        if k % self.steps_per_plan:
            return
        from mcttool.planning.env import request_forecast

        grid = self.planning.depths
        from_depth = self._from_depth(grid, depth_m)
        raw = request_forecast(self.forecaster, t, self.planning)
        fc = self._checked_forecast(raw, t)
        # the planner gets the forecaster's own object (a user's may carry more than the four
        # arrays); the checked copy is what is recorded
        self.target = self._checked_target(self.planner.plan(float(t), from_depth, raw), t,
                                           from_depth)
        floor = float(self.planning.z_min_m)
        if self.depth_floor is not None:
            floor = float(self.depth_floor(float(t)))
            deeper = grid[grid >= floor - 1e-9]
            if self.target < floor:
                self.target = float(deeper[0]) if deeper.size else float(grid[-1])
        r = self._rows
        r["plan_floor_m"].append(floor)
        r["plan_time"].append(t)
        r["plan_from_m"].append(from_depth)
        r["plan_target_m"].append(self.target)
        r["plan_forecast_speed"].append(float(np.interp(self.target, fc.depths, fc.mean[0])))
        # the first forecast step on the planning grid (the forecast band of the figures)
        r["plan_forecast_time"].append(float(fc.times_s[0]))
        r["plan_forecast_mean"].append(np.interp(grid, fc.depths, fc.mean[0]))
        r["plan_forecast_std"].append(np.interp(grid, fc.depths, fc.std[0]))

    def _from_depth(self, grid: np.ndarray, depth_m: float) -> float:
        """The grid depth the turbine is at: its previous target while ``depth_m`` is less
        than ``dz_m / 2`` from it (and the target is on the grid), else the nearest."""
        prev = self.target
        if (abs(depth_m - prev) < 0.5 * self.planning.dz_m
                and np.min(np.abs(grid - prev)) < 1e-9):
            return float(prev)
        return float(grid[np.argmin(np.abs(grid - depth_m))])

    def _checked_forecast(self, fc, t: float):
        """The forecast as a validated :class:`~mcttool.planning.forecast.Forecast` covering the
        planning depths, or a ValueError naming the forecaster and the fault."""
        from mcttool.planning.forecast import validate_forecast

        what = f"forecaster {self.names[1]!r} at t = {t:.0f} s: forecast"
        fc = validate_forecast(fc, what)
        lo, hi = float(self.planning.z_min_m), float(self.planning.z_max_m)
        if fc.depths[0] > lo + 1e-6 or fc.depths[-1] < hi - 1e-6:
            raise ValueError(f"{what}.depths span {fc.depths[0]:g}..{fc.depths[-1]:g} m; the "
                             f"planners need {lo:g}..{hi:g} m")
        return fc

    def _checked_target(self, target, t: float, from_depth: float) -> float:
        """The planned depth as a float on the planning grid at most one ``dz_m`` from
        ``from_depth`` (the depth the planner was given), or a ValueError naming it.

        The step is measured from the depth handed to ``plan``, as the planner protocol
        states it (a target of ``depth - dz``, ``depth`` or ``depth + dz``), not from the
        previous plan: the depth floor, the supervisor or a lagging turbine can put the
        turbine a step or more from the previous target (and a start depth off the grid or
        above 40 m is snapped into it), and the shipped planners then move from where it is.
        """
        from mcttool.planning.problem import depth_index

        what = f"planner {self.names[0]!r} at t = {t:.0f} s: returned {target!r}"
        try:
            z = float(target)
        except (TypeError, ValueError):
            raise ValueError(f"{what}, not a depth in m") from None
        try:
            depth_index(z, self.planning)
        except ValueError as exc:
            raise ValueError(f"{what}; {exc}") from None
        dz = float(self.planning.dz_m)
        if abs(z - from_depth) > dz + 1e-6:
            lo = max(from_depth - dz, float(self.planning.z_min_m))
            hi = min(from_depth + dz, float(self.planning.z_max_m))
            raise ValueError(f"{what} m from {from_depth:g} m; a plan moves at most dz_m = "
                             f"{dz:g} m per planning step: allowed [{lo:g}, {hi:g}] m")
        return z

    def __call__(self, times):
        return np.full(np.shape(times), self.target)

    def now(self, t: float) -> float:
        return self.target

    def record(self) -> dict:
        r = {k: np.asarray(v) for k, v in self._rows.items()}
        plan = ("plan_time",)
        return {
            "plan_from_m": (plan, r["plan_from_m"], {"units": "m"}),
            "plan_target_m": (plan, r["plan_target_m"], {"units": "m"}),
            "plan_floor_m": (plan, r["plan_floor_m"],
                             {"units": "m", "long_name": "depth floor tracking can hold"}),
            "plan_forecast_speed": (plan, r["plan_forecast_speed"],
                                    {"units": "m/s", "long_name": "forecast speed at the target"}),
            "plan_forecast_time": (plan, r["plan_forecast_time"],
                                   {"units": "s", "long_name": "time of the first forecast step"}),
            "plan_forecast_mean": (("plan_time", "plan_depth"), r["plan_forecast_mean"],
                                   {"units": "m/s", "long_name": "forecast mean, first step"}),
            "plan_forecast_std": (("plan_time", "plan_depth"), r["plan_forecast_std"],
                                  {"units": "m/s", "long_name": "forecast std, first step"}),
            "_coords": {"plan_time": ("plan_time", r["plan_time"], {"units": "s"}),
                        "plan_depth": ("plan_depth", np.asarray(self.planning.depths, float),
                                       {"units": "m"})},
        }


#: Per-step diagnostics the loop records when a controller reports them, with units.
_DIAGNOSTIC_UNITS = {
    "qp_solve_time": ("s", "QP solve time"), "qp_iterations": ("1", "QP iterations"),
    "qp_ok": ("1", "QP solved and verified"), "slack": ("m", "depth-bound slack"),
    "z_ref_shaped": ("m", "rate-limited depth reference the MPC tracked, at k+1"),
    "step_time": ("s", "controller step time"),
    "frame_angle": ("rad", "controller frame: filtered bearing change of the turbine"),
    "supervisor_mode": ("1", "supervisor action (0 none; mcttool.sim.supervisor.MODES)"),
}

#: Diagnostics that time the computer, not the turbine (marked ``wall_clock = 1``).
WALL_CLOCK = ("qp_solve_time", "step_time")


class _Recorder:
    """Per-sample arrays of one run."""

    def __init__(self, n: int, nx: int):
        self.X = np.full((n, nx), np.nan)
        self.Xh = np.full((n, N_STATES), np.nan)
        self.U = np.full((n, 3), np.nan)
        self.E = np.full((n, 3), np.nan)
        self.series = {k: np.full(n, np.nan) for k in ("z_ref", "tau_gen", "P_gen", "P_pump",
                                                      "cable_tension", *_DIAGNOSTIC_UNITS)}

    def sample(self, k, x, u, e, diag, z_ref, tau_gen, p_gen, p_pump) -> None:
        self.X[k], self.U[k], self.E[k] = x, u, e
        xh = diag.get("x_hat")
        if xh is not None:
            self.Xh[k] = xh
        s = self.series
        s["z_ref"][k], s["tau_gen"][k], s["P_gen"][k], s["P_pump"][k] = z_ref, tau_gen, p_gen, p_pump
        for name in _DIAGNOSTIC_UNITS:
            if name in diag:
                s[name][k] = diag[name]


@dataclass(frozen=True)
class LoopRun:
    """What :func:`run_loop` runs: start, length and seed.

    Attributes
    ----------
    duration_s : float
        Length, s (a whole number of controller samples).
    t0_s : float
        Start time, s (field time for a field environment).
    seed : int
        Seed of the sensor noise (its :data:`~mcttool.random_streams.SENSOR_NOISE` stream), >= 0.
    label : str
        Name of the run (scenario or planner) in progress lines and attributes.
    """

    duration_s: float
    t0_s: float = 0.0
    seed: int = 0
    label: str = "run"


def run_loop(plant, controller, x0, trim, run: LoopRun, environment: Environment,
             reference: ReferenceSource, *, u0=None, sensors=None,
             on_step: Callable[[int, int], None] | None = None,
             progress: Callable[[str], None] | None = None) -> xr.Dataset:
    """One closed-loop run.

    Parameters
    ----------
    plant : object with ``step(x, u, e, dt, t=...)``, ``params``, ``nx``, ``state_names``
        The simulated plant (:class:`mcttool.plant.Plant`, lumped cable for the study); with
        ``cable_tension(x, e, t)`` (N) the tension is recorded every sample.
    controller : mcttool.sim.controller.Controller
        Reset with ``trim`` at the start.
    x0 : array_like
        Initial plant state (its full state, e.g. with cable nodes).
    trim : mcttool.plant.trim.TrimResult
        The equilibrium the controller is told the run starts at.
    run : LoopRun
    environment : Environment
    reference : ReferenceSource
    u0 : array_like (3,), optional
        Input before the start (default ``trim.u_eq``); the first slew is counted from it.
    sensors : mcttool.estimation.sensors.SensorSuite, optional
        Default: the controller's ``sensors``.
    on_step : callable, optional
        ``on_step(done, total)`` about a hundred times per run (progress bars).
    progress : callable, optional
        Receives about twenty progress lines per run.

    Returns
    -------
    xarray.Dataset
        Over ``time`` (s): every plant state, the controller's estimates (``*_hat``), inputs,
        reference, current, power terms and the controller's diagnostics; attributes with the
        limits and counters. Raises RuntimeError if the turbine leaves the water column.
    """
    Ts = float(controller.Ts)
    n = int(round(run.duration_s / Ts)) if np.isfinite(run.duration_s) else 0
    if n < 1 or abs(n * Ts - run.duration_s) > 1e-6 * max(1.0, run.duration_s):
        raise ValueError(f"duration {run.duration_s} s must be a positive multiple of the "
                         f"controller's sample time {Ts} s")
    sensors = sensors if sensors is not None else controller.sensors
    P = plant.params
    t = run.t0_s + Ts * np.arange(n)
    rec = _Recorder(n, plant.nx)
    controller.reset(trim)
    rng = stream_rng(run.seed, SENSOR_NOISE)   # its own stream: mcttool.random_streams
    x = np.array(x0, dtype=float)
    u_prev = np.asarray(trim.u_eq if u0 is None else u0, dtype=float)
    u_start = u_prev.copy()
    depth_estimate = float(x[IDX["z"]])
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for k in range(n):
        y = sensors.measure(x[:N_STATES], k, rng)
        reference.update(k, float(t[k]), depth_estimate)
        u = checked_inputs(controller.step(y, float(t[k]), reference), controller, float(t[k]))
        _check_in_water(x, float(t[k]), run, reference, P)
        e = environment.at(float(t[k]), x)
        diag = step_diagnostics(controller)
        _record(rec, k, plant, x, u, u_prev, e, environment, diag, reference, float(t[k]), Ts)
        if diag.get("x_hat") is not None:
            depth_estimate = float(diag["x_hat"][IDX["z"]])
        x = plant.step(x, u, e, Ts, t=float(t[k]))
        u_prev = u
        _report(k, n, t, x, reference, run, wall0, on_step, progress)
    ds = _dataset(plant, controller, t, rec, reference, trim, run, u_start,
                  time.perf_counter() - wall0, environment)
    ds.attrs["cpu_s"] = time.process_time() - cpu0    # CPU time: less load-dependent than wall
    return ds


def _check_in_water(x, t: float, run: LoopRun, reference, P) -> None:
    depth = float(x[IDX["z"]])
    if not 0.0 <= depth <= P.z_anchor:
        raise RuntimeError(f"the turbine left the water column at t = {t:.0f} s "
                           f"({(t - run.t0_s) / 3600:.2f} h into {run.label}): depth "
                           f"{depth:.2f} m (reference {reference.now(t):.0f} m)")


def _record(rec: _Recorder, k: int, plant, x, u, u_prev, e, environment, diag, reference,
            t: float, Ts: float) -> None:
    """Sample ``k``: state, inputs, current, power terms and the controller's diagnostics."""
    P = plant.params
    depth = float(x[IDX["z"]])
    # a profile is recorded as the linear profile of its mean current at the turbine (the
    # environment's ``mean_e``, without the turbulence the heading cannot and should not
    # follow), else as the linear profile touching it there
    if hasattr(environment, "mean_e"):
        e_rec = environment.mean_e(t, depth)
    else:
        e_rec = e.equivalent_e(depth) if is_environment(e) else e
    if hasattr(plant, "cable_tension"):     # a linear test plant has no cable to report
        rec.series["cable_tension"][k] = plant.cable_tension(x, e, t)
    tau = float(generator_torque(x[IDX["p_r"]], u[2], P))
    rec.sample(k, x, u, e_rec, diag, reference.now(t), tau,
               float(electrical_power_w(x[IDX["p_r"]], tau, P)),
               _pump_power_w(u_prev, u, depth + P.z_tank, P, Ts))


def _pump_power_w(u_prev, u, depth_tanks_m: float, params, Ts: float) -> float:
    """Mean pumping power of one sample, W: each tank's rise of air fill costs, flooding is free."""
    rise = max(float(u[0]) - float(u_prev[0]), 0.0) + max(float(u[1]) - float(u_prev[1]), 0.0)
    return float(pump_energy_j(rise, depth_tanks_m, params)) / Ts


def _report(k, n, t, x, reference, run, wall0, on_step, progress) -> None:
    if on_step and ((k + 1) % max(1, n // 100) == 0 or k + 1 == n):
        on_step(k + 1, n)
    if progress and (k + 1) % max(1, n // 20) == 0:
        Ts = t[1] - t[0] if n > 1 else 0.0
        progress(f"{run.label}: t = {(t[k] + Ts - run.t0_s) / 3600:.2f} / "
                 f"{run.duration_s / 3600:g} h, z = {x[IDX['z']]:.1f} m "
                 f"(reference {reference.now(float(t[k])):.1f}), "
                 f"{time.perf_counter() - wall0:.0f} s wall")


def _dataset(plant, controller, t, rec: _Recorder, reference, trim, run: LoopRun, u_start,
             wall_s: float, environment=None) -> xr.Dataset:
    units = list(STATE_UNITS) + ["m"] * (3 * plant.n_nodes) + ["m/s"] * (3 * plant.n_nodes)
    data = {name: ("time", rec.X[:, i], {"units": units[i]})
            for i, name in enumerate(plant.state_names)}
    for i, name in enumerate(STATE_NAMES):
        data[f"{name}_hat"] = ("time", rec.Xh[:, i], {"units": STATE_UNITS[i], "long_name":
                                                      f"controller's estimate of {name}"})
    for i, (name, unit) in enumerate(zip(INPUT_NAMES, INPUT_UNITS)):
        data[name] = ("time", rec.U[:, i], {"units": unit})
    env_meta = (("U_c", "m/s", "true current at the turbine"),
                ("dU_dz", "1/s", "true shear there"),
                ("chi_c", "rad", "current direction from the mooring axis (X)"))
    for i, (name, unit, long) in enumerate(env_meta):
        data[name] = ("time", rec.E[:, i], {"units": unit, "long_name": long})
    meta = {"z_ref": ("m", "reference depth (planned or scheduled)"),
            "tau_gen": ("N m", "generator torque on the rotor"),
            "P_gen": ("W", "electrical power, -tau_gen p_r eta_gen"),
            "P_pump": ("W", "ballast pumping power"),
            "cable_tension": ("N", "cable tension at the attachment point"), **_DIAGNOSTIC_UNITS}
    for name, (unit, long) in meta.items():
        attrs = {"units": unit, "long_name": long}
        if name in WALL_CLOCK:
            attrs["wall_clock"] = 1   # measures the machine: differs between identical runs
        data[name] = ("time", rec.series[name], attrs)
    data["P_net"] = ("time", rec.series["P_gen"] - rec.series["P_pump"],
                     {"units": "W", "long_name": "net power"})
    extra = reference.record()
    if hasattr(environment, "record"):
        extra.update(environment.record())
    coords = {"time": ("time", t, {"units": "s", "long_name": "time since the field's start"}),
              **extra.pop("_coords", {})}
    data.update(extra)
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(_run_attrs(plant, controller, t, rec, trim, run, u_start, wall_s))
    return ds


def _run_attrs(plant, controller, t, rec, trim, run, u_start, wall_s) -> dict:
    P = plant.params
    counters = controller.diagnostics().get("counters", {})
    limits = getattr(controller, "limits", None)
    attrs = {"label": run.label, "Ts": float(controller.Ts), "hours": run.duration_s / 3600.0,
             "duration_s": run.duration_s, "t0_s": run.t0_s, "seed": run.seed,
             "wall_s": float(wall_s), "cable": plant.cable,
             "psi_eq": float(trim.x_eq[IDX["psi"]]), "u_prev0": list(map(float, u_start)),
             "generator_law": float(P.generator_law),
             "generator_efficiency": P.generator_efficiency,
             "pump_efficiency": P.pump_efficiency, **counters}
    if hasattr(controller, "describe"):
        attrs.update(controller.describe())
    if limits is not None:
        attrs["constraint_violations"] = int(count_violations(rec.U, u_start, limits)["total"])
    return attrs
