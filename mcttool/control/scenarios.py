"""The tracking scenarios of issue 5 and the assembly that runs them on the nonlinear plant.

Scenarios (design point: 1.6 m/s uniform current, 50 m):

``step-down``       reference 50 -> 40 m at t = 100 s (the depth number steps down: shallower)
``step-up``         reference 50 -> 70 m at t = 100 s (deeper)
``ramp``            reference 50 -> 70 m at 1 m/min from t = 100 s
``current-change``  reference 50 m, current 1.6 -> 1.9 m/s at t = 100 s

:func:`run_scenario` trims the plant at the design point, linearises and discretises it
(``mcttool.plant.trim``, ``mcttool.plant.linearize``), builds the MPC and the Kalman estimator on that model
and closes the loop on the nonlinear plant with the lumped-mass cable. ``plant_params`` lets the
plant differ from the model the controller was built on (robustness runs).
"""

from __future__ import annotations

import numpy as np

from mcttool.control.closed_loop import Scenario, run_closed_loop, tracking_metrics
from mcttool.control.mpc import MPCSettings, TrackingMPC
from mcttool.estimation.kalman import EstimatorSettings, KalmanEstimator
from mcttool.estimation.sensors import mct_sensor_suite

DESIGN_CURRENT = 1.6   # m/s
DESIGN_DEPTH = 50.0    # m
CHANGE_TIME = 100.0    # s
SCENARIO_NAMES = ("step-down", "step-up", "ramp", "current-change")


def make_scenario(name: str, duration_s: float | None = None) -> Scenario:
    """Return the scenario ``name`` (one of :data:`SCENARIO_NAMES`)."""
    env0 = np.array([DESIGN_CURRENT, 0.0, 0.0])

    def step_ref(target):
        return lambda t: np.where(np.asarray(t) >= CHANGE_TIME, target, DESIGN_DEPTH)

    def const_env(t):
        return env0

    if name == "step-down":
        return Scenario(name, duration_s or 2400.0, step_ref(40.0), const_env, CHANGE_TIME)
    if name == "step-up":
        return Scenario(name, duration_s or 2400.0, step_ref(70.0), const_env, CHANGE_TIME)
    if name == "ramp":
        rate = 1.0 / 60.0  # m/s

        def ramp(t):
            return DESIGN_DEPTH + np.clip((np.asarray(t) - CHANGE_TIME) * rate, 0.0, 20.0)
        return Scenario(name, duration_s or 3000.0, ramp, const_env, CHANGE_TIME + 20.0 / rate)
    if name == "current-change":
        def env(t):
            return np.array([1.9 if t >= CHANGE_TIME else DESIGN_CURRENT, 0.0, 0.0])
        return Scenario(name, duration_s or 3000.0, step_ref(DESIGN_DEPTH), env, CHANGE_TIME)
    raise ValueError(f"scenario {name!r} is not one of {SCENARIO_NAMES}")


def with_generator_law(params=None, on: bool = True):
    """``params`` (default preset) with the generator law inside the plant switched on/off."""
    from mcttool.params import Params

    p = params if params is not None else Params.preset("as_coded")
    return p.replace(generator_law=1.0 if on else 0.0)


def build_controller(params=None, mpc_settings: dict | None = None,
                     generator_law: bool = True):
    """Trim, linearise and discretise at the design point; return ``(trim, model, mpc, est)``.

    Parameters
    ----------
    params : mcttool.params.Params, optional
        The parameters the controller's model is built from (default preset).
    mpc_settings : dict, optional
        Overrides of :class:`MPCSettings` fields.
    generator_law : bool
        Control structure. True (default): the generator law ``tau_em = -K p_r^2`` is an inner
        loop of the plant (it runs every 0.05 s in the reference model) and the MPC's torque
        input is the offset to it, within ``0.2 |tau_eq|``; the model the MPC and the estimator
        use includes the law. False: the MPC sets the whole torque within ``0.2 |tau_eq|`` of
        the design point's -- the rotor then stalls when the current drops by more than about
        10 %, because the torque cannot follow ``tau_eq ~ U^2``. This argument, not
        ``params.generator_law``, decides the structure. The plant that the returned
        ``trim.params`` describe must be the one simulated.
    """
    from mcttool.plant.linearize import discretize, linearize
    from mcttool.plant.trim import trim_point

    params = with_generator_law(params, generator_law)
    trim = trim_point(DESIGN_CURRENT, depth=DESIGN_DEPTH, params=params)
    model = discretize(linearize(trim), 2.0)
    tau_ref = abs(float(trim.outputs["generator_torque"]))
    s = MPCSettings(u_eq=tuple(trim.u_eq), x_eq=tuple(trim.x_eq), tau_reference=tau_ref,
                    **(mpc_settings or {}))
    mpc = TrackingMPC(model, s).setup()
    sensors = mct_sensor_suite()
    est = KalmanEstimator(model, sensors, EstimatorSettings(tuple(trim.x_eq), tuple(trim.u_eq)))
    est.setup(trim.x_eq)
    return trim, model, mpc, est


def run_scenario(name: str, *, params=None, plant_params=None, seed: int = 0,
                 duration_s: float | None = None, mpc_settings: dict | None = None,
                 progress=None):
    """Run one scenario on the nonlinear lumped-cable plant; returns ``(dataset, metrics)``.

    Parameters
    ----------
    name : str
        One of :data:`SCENARIO_NAMES`.
    params : mcttool.params.Params, optional
        Parameters of the controller's model (default: the as-coded preset).
    plant_params : mcttool.params.Params, optional
        Parameters of the simulated plant (default: those of the controller's model).
    seed : int
        Seed of the sensor noise.
    duration_s : float, optional
        Override of the scenario length, s.
    """
    from mcttool.plant import Plant

    scenario = make_scenario(name, duration_s)
    trim, _, mpc, est = build_controller(params, mpc_settings=mpc_settings)
    if plant_params is not None:   # same control structure as the controller's model
        plant_params = plant_params.replace(generator_law=trim.params.generator_law)
    plant = Plant(plant_params if plant_params is not None else trim.params, cable="lumped")
    x0, u0 = _initial_state(plant, trim), trim.u_eq
    if plant_params is not None:
        # the perturbed plant starts at its own equilibrium at the design depth (its own fill and
        # torque), unknown to the controller: the disturbance states must find the difference
        from mcttool.plant.trim import trim_point
        t_p = trim_point(DESIGN_CURRENT, depth=DESIGN_DEPTH, params=plant_params)
        x0, u0 = _initial_state(plant, t_p), t_p.u_eq
    sensors = est.sensors
    ds = run_closed_loop(plant, x0, mpc, est, sensors.measure, scenario, u0, seed=seed,
                         progress=progress)
    return ds, tracking_metrics(ds)


def _initial_state(plant, trim) -> np.ndarray:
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

    p = base if base is not None else Params.preset("as_coded")
    if not 0.5 <= factor <= 1.5:
        raise ValueError(f"perturbation factor {factor} is outside [0.5, 1.5]")
    return p.replace(drag_scale=p.drag_scale * factor, thrust_scale=p.thrust_scale * factor,
                     virtual_mass_factor=p.virtual_mass_factor * factor)
