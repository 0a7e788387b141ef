"""The tracking scenarios and the assembly that runs them on the nonlinear plant.

Scenarios (design point: 1.6 m/s uniform current, 50 m):

``step-down``       reference 50 -> 40 m at t = 100 s (the depth number steps down: shallower)
``step-up``         reference 50 -> 70 m at t = 100 s (deeper)
``ramp``            reference 50 -> 70 m at 1 m/min from t = 100 s
``current-change``  reference 50 m, current 1.6 -> 1.9 m/s at t = 100 s
``sea-state``       hold a depth (default 50 m) in 1.6 m/s under a sea state: a named one of
                    :mod:`mcttool.sim.sea_states` or an H_s (:func:`run_sea_state`), with the
                    :class:`~mcttool.sim.supervisor.Supervisor` over the controller

:func:`run_scenario` builds the paper's controller at the design point
(:meth:`mcttool.sim.controller.TrackingController.from_params`, or a controller a registry names)
and closes the loop (:func:`mcttool.sim.loop.run_loop`) on the nonlinear plant with the
lumped-mass cable. ``plant_params`` lets the plant differ from the model the controller was
built on (robustness runs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from mcttool.config_io import check_real
from mcttool.plant.environment import HS_MAX
from mcttool.sim.environment import SampleLog, inflow_direction, turbulence_points
from mcttool.sim.loop import FunctionEnvironment, LoopRun, ScheduleReference, run_loop
from mcttool.sim.metrics import tracking_metrics

__all__ = ["Scenario", "SCENARIO_NAMES", "SeaStateEnvironment", "run_sea_state", "make_scenario", "run_scenario", "run_tracking",
           "perturbed_params", "initial_state", "DESIGN_CURRENT", "DESIGN_DEPTH"]

DESIGN_CURRENT = 1.6   # m/s
DESIGN_DEPTH = 50.0    # m
CHANGE_TIME = 100.0    # s
SCENARIO_NAMES = ("step-down", "step-up", "ramp", "current-change", "sea-state")
SEA_STATE_DURATION = 1200.0   # s: 20 min, about 100 peak periods of the 5 m sea


@dataclass(frozen=True)
class Scenario:
    """A tracking scenario.

    Attributes
    ----------
    name : str
    duration_s : float
    reference : callable   ``reference(t) -> depth`` (m, positive down), vectorised in t.
    environment : callable ``environment(t) -> [U_c, dU_dz, chi_c]``.
    change_time_s : float  when the reference or the environment changes (settling is from here).
    """

    name: str
    duration_s: float
    reference: Callable[[np.ndarray], np.ndarray]
    environment: Callable[[float], np.ndarray]
    change_time_s: float


def _length(duration_s: float | None, default: float) -> float:
    """``duration_s``, or ``default`` when it is None (a 0 s run is refused by the loop, not
    read as the default)."""
    return default if duration_s is None else duration_s


def make_scenario(name: str, duration_s: float | None = None) -> Scenario:
    """Return the scenario ``name`` (one of :data:`SCENARIO_NAMES`)."""
    env0 = np.array([DESIGN_CURRENT, 0.0, 0.0])

    def step_ref(target):
        return lambda t: np.where(np.asarray(t) >= CHANGE_TIME, target, DESIGN_DEPTH)

    def const_env(t):
        return env0

    if name == "step-down":
        return Scenario(name, _length(duration_s, 2400.0), step_ref(40.0), const_env, CHANGE_TIME)
    if name == "step-up":
        return Scenario(name, _length(duration_s, 2400.0), step_ref(70.0), const_env, CHANGE_TIME)
    if name == "ramp":
        rate = 1.0 / 60.0  # m/s

        def ramp(t):
            return DESIGN_DEPTH + np.clip((np.asarray(t) - CHANGE_TIME) * rate, 0.0, 20.0)
        return Scenario(name, _length(duration_s, 3000.0), ramp, const_env,
                        CHANGE_TIME + 20.0 / rate)
    if name == "current-change":
        def env(t):
            return np.array([1.9 if t >= CHANGE_TIME else DESIGN_CURRENT, 0.0, 0.0])
        return Scenario(name, _length(duration_s, 3000.0), step_ref(DESIGN_DEPTH), env, CHANGE_TIME)
    if name == "sea-state":
        raise ValueError("scenario 'sea-state' runs through run_sea_state (it needs a sea state)")
    raise ValueError(f"scenario {name!r} is not one of {SCENARIO_NAMES}")


class SeaStateEnvironment:
    """A uniform current along the mooring axis under a sea state (loop environment),
    optionally with turbulence at the turbine.

    Parameters
    ----------
    e : array_like (3,)
        ``[U_c, dU_dz, chi_c]`` about ``depth_m``.
    depth_m : float
    sea : mcttool.sim.sea_states.SeaSchedule
    z_max : float
        Deepest depth of the profile table, m (the anchor's or below).
    turbulence : mcttool.sim.environment.Turbulence or a tuple of them, optional
        Added at the rotor, main body and chamber as in the study
        (:func:`~mcttool.sim.environment.turbulence_points`, scaled by the current at the
        turbine).
    """

    def __init__(self, e, depth_m: float, sea, z_max: float = 330.0, turbulence=None):
        self.e = np.asarray(e, dtype=float)
        self.depth_m = float(depth_m)
        self.sea = sea
        self.z_max = float(z_max)
        self.turbulence = turbulence
        self._log = SampleLog()

    def at(self, t: float, x):
        from mcttool.plant.environment import ProfileEnvironment
        from mcttool.states import IDX

        sea = self.sea.at(t)
        sea = None if sea.calm else sea
        turb = None
        if self.turbulence is not None:
            U_c, dU_dz, chi = (float(v) for v in self.e)
            speed = U_c + dU_dz * (float(x[IDX["z"]]) - self.depth_m)     # at the turbine
            turb = turbulence_points(self.turbulence, t, speed, chi)
            self._log.add(sea, inflow_direction(speed, chi, turb))
        else:
            self._log.add(sea)
        return ProfileEnvironment.linear(self.e, self.depth_m, self.z_max, sea=sea,
                                         point_turbulence=turb)

    def record(self) -> dict:
        """Per sample: H_s and, with turbulence, the inflow direction at the turbine."""
        return self._log.record()


def run_sea_state(sea: str | None = None, *, hs: float | None = None,
                  direction_deg: float | None = None, depth_m: float = DESIGN_DEPTH,
                  duration_s: float | None = None, seed: int = 0, params=None,
                  supervisor: bool = True, turbulence_ti: float | None = None, progress=None,
                  speed_m_s: float = DESIGN_CURRENT):
    """Hold ``depth_m`` in a uniform current under a sea state; returns ``(dataset, metrics)``.

    Parameters
    ----------
    sea : str, optional
        A named sea state (``calm``, ``normal``, ``low_current``, ``irma``); or give ``hs``.
    hs : float, optional
        Significant wave height, m, in [0, 20]; the direction defaults to the record's
        interpolation in H_s (:func:`mcttool.sim.sea_states.direction_for_hs`).
    direction_deg : float, optional
        From-direction relative to the mooring axis, deg in [0, 360).
    depth_m : float
        Depth held, m, in [35, 205]; the controller is linearised there.
    duration_s : float, optional
        Default :data:`SEA_STATE_DURATION`.
    seed : int
        Seed of the sensor noise, the wave phases and the turbulence (each its own stream of
        it, :mod:`mcttool.random_streams`).
    supervisor : bool
        Wrap the controller in :class:`mcttool.sim.supervisor.Supervisor`.
    turbulence_ti : float, optional
        Add turbulence of this total intensity (over 1/3600-10 Hz, in [0, 1]) at the turbine,
        seeded with ``seed``: the :class:`~mcttool.sim.environment.Turbulence` of what
        10-minute ensembles average out (the study's plant also gets what its record's
        interpolation between samples loses), and the band a field's 10-minute ensembles would
        hold (:func:`~mcttool.sim.environment.ensemble_turbulence`), which the steady current
        lacks.
    speed_m_s : float
        Current speed, m/s, in (0, 4] (default the design 1.6 m/s); the controller is trimmed
        and linearised at it and ``depth_m``. No fill holding the depth in it raises
        :class:`mcttool.plant.trim.TrimInfeasible`.
    """
    from mcttool.plant import Plant
    from mcttool.plant.environment import SeaState
    from mcttool.sim.controller import TrackingController
    from mcttool.sim.sea_states import (SeaSchedule, check_resolvable, direction_for_hs,
                                        named_sea_state)

    if (sea is None) == (hs is None):
        raise ValueError(f"give a named sea state or hs, one of them (got sea = {sea!r}, hs = "
                         f"{hs!r})")
    check_real(depth_m, "sea-state scenario depth_m")
    check_real(speed_m_s, "sea-state scenario speed_m_s")
    for what, value in (("hs", hs), ("direction_deg", direction_deg)):
        if value is not None:
            check_real(value, f"sea-state scenario {what}")
    if not (np.isfinite(depth_m) and 35.0 <= depth_m <= 205.0):
        raise ValueError(f"depth {depth_m} m is outside [35, 205] m")
    if sea is not None:
        state = named_sea_state(sea, seed)
    else:
        if not np.isfinite(hs):
            raise ValueError(f"significant wave height H_s = {hs} m is outside [0, {HS_MAX:g}] m")
        d = float(direction_for_hs(hs)) if direction_deg is None else float(direction_deg)
        state = SeaState(float(hs), d, seed=seed)
    if not (np.isfinite(speed_m_s) and 0.0 < speed_m_s <= 4.0):
        raise ValueError(f"current speed {speed_m_s} m/s is outside (0, 4] m/s")
    controller = TrackingController.from_params(params, design_current=float(speed_m_s),
                                                design_depth=depth_m)
    if supervisor:
        from mcttool.sim.supervisor import Supervisor
        controller = Supervisor(controller)
    trim = controller.trim
    plant = Plant(trim.params, cable="lumped")
    check_resolvable(state, plant.integrator.max_substep)
    turb = None
    if turbulence_ti is not None:
        from mcttool.sim.environment import (TURBULENCE_BAND_HZ, Turbulence,
                                             ensemble_turbulence)

        # the steady current carries none of the band a field's 10-minute ensembles hold, so
        # the scenario adds it to the turbulence the study's plant gets, both at the points of
        # this turbine's rotor disc and chamber (a --params file may move them)
        at = {"rotor_radius_m": trim.params.R_rotor, "chamber_offset_m": -trim.params.zc_vbc}
        f_high = min(0.5 / controller.Ts, TURBULENCE_BAND_HZ[1])      # nor above the spectrum
        turb = (Turbulence(seed, f_high, intensity=turbulence_ti, **at),
                ensemble_turbulence(seed, turbulence_ti, **at))
    env = SeaStateEnvironment(trim.e_eq, depth_m, SeaSchedule((state,), name=sea or "hs"),
                              z_max=trim.params.z_anchor + 5.0, turbulence=turb)
    name = f"sea-state {sea or f'H_s {hs:g} m'} at {depth_m:g} m"
    ds = run_loop(plant, controller, initial_state(plant, trim), trim,
                  LoopRun(_length(duration_s, SEA_STATE_DURATION), seed=seed, label=name), env,
                  ScheduleReference(lambda t: np.full(np.shape(t), depth_m)), progress=progress)
    ds.attrs.update({"scenario": "sea-state", "change_time_s": 0.0, "H_s": state.hs,
                     "wave_direction_deg": state.direction_deg, "depth_m": depth_m,
                     "current_m_s": float(speed_m_s)})
    if turbulence_ti is not None:
        ds.attrs["turbulence_ti"] = float(turbulence_ti)
    m = tracking_metrics(ds)
    m.update({"sea_state": sea or "custom", "H_s_m": state.hs,
              "wave_direction_deg": state.direction_deg, "depth_m": depth_m,
              "turbulence_ti": turbulence_ti, "current_m_s": float(speed_m_s)})
    return ds, m


def run_scenario(name: str, *, params=None, plant_params=None, seed: int = 0,
                 duration_s: float | None = None, mpc_settings: dict | None = None,
                 controller=None, progress=None):
    """Run one scenario on the nonlinear lumped-cable plant; returns ``(dataset, metrics)``.

    Parameters
    ----------
    name : str
        One of :data:`SCENARIO_NAMES`.
    params : mcttool.params.Params, optional
        Parameters of the controller's model (default ``Params()``).
    plant_params : mcttool.params.Params, optional
        Parameters of the simulated plant (default: those of the controller's model).
    seed : int
        Seed of the sensor noise.
    duration_s : float, optional
        Override of the scenario length, s.
    mpc_settings : dict, optional
        Overrides of the MPC's settings (the paper's controller).
    controller : Controller, optional
        A controller to run instead of the paper's (it must expose ``trim``, the equilibrium
        its model is built at, and ``sensors``).
    """
    from mcttool.sim.controller import TrackingController

    if controller is None:
        controller = TrackingController.from_params(params, mpc=mpc_settings)
    return run_tracking(make_scenario(name, duration_s), controller, plant_params=plant_params,
                        seed=seed, progress=progress)


def run_tracking(scenario: Scenario, controller, *, plant=None, x0=None, start=None,
                 plant_params=None, seed: int = 0, progress=None):
    """Close ``controller`` on a plant for ``scenario``; returns ``(dataset, metrics)``.

    By default the plant is the lumped-cable turbine of ``controller.trim.params``, or of
    ``plant_params`` (same control structure); a perturbed plant starts at its own equilibrium
    at the design depth (its own fill and torque), unknown to the controller: the disturbance
    states must find the difference. ``plant``, ``x0`` and ``start`` (an object with ``x_eq``
    and ``u_eq``: the equilibrium the run starts at) replace those, e.g. for a linear plant.
    """
    if plant is None:
        from mcttool.plant import Plant
        from mcttool.plant.trim import trim_point

        trim = controller.trim
        if plant_params is not None:   # same control structure as the controller's model
            plant_params = plant_params.replace(generator_law=trim.params.generator_law)
        plant = Plant(plant_params if plant_params is not None else trim.params, cable="lumped")
        start = trim if plant_params is None else trim_point(
            DESIGN_CURRENT, depth=DESIGN_DEPTH, params=plant_params)
        x0 = initial_state(plant, start)
    ds = run_loop(plant, controller, x0, start,
                  LoopRun(scenario.duration_s, seed=seed, label=scenario.name),
                  FunctionEnvironment(scenario.environment),
                  ScheduleReference(scenario.reference), progress=progress)
    ds.attrs.update({"scenario": scenario.name, "change_time_s": scenario.change_time_s})
    return ds, tracking_metrics(ds)


def initial_state(plant, trim) -> np.ndarray:
    """Full lumped-cable state at a trim: 13 states, the trim's interior cable nodes, at rest."""
    nodes = np.asarray(trim.nodes, dtype=float)[1:-1].ravel()  # drop anchor and attachment
    x0 = np.concatenate([trim.x_eq, nodes, np.zeros(nodes.size)])
    if x0.size != plant.nx:
        raise ValueError(f"trim has {nodes.size // 3} interior cable nodes; the plant expects "
                         f"{plant.n_nodes}")
    return x0


def perturbed_params(base=None, factor: float = 1.2):
    """Plant parameters with drag, thrust scale and mass scaled by ``factor`` (robustness).

    "Mass" is the inertia of the dynamics (the virtual-mass factor on every mass and inertia
    entry, fact sheet section 2.3), not the weight: 20 % more dry weight (87 t) would exceed the
    628 kN the two tanks can lift, and no controller could hold any depth.
    """
    from mcttool.params import Params

    p = base if base is not None else Params()
    if not 0.5 <= factor <= 1.5:
        raise ValueError(f"perturbation factor {factor} is outside [0.5, 1.5]")
    return p.replace(drag_scale=p.drag_scale * factor, thrust_scale=p.thrust_scale * factor,
                     virtual_mass_factor=p.virtual_mass_factor * factor)
