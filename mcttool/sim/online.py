"""The integrated online loop: planner every T_p, Kalman estimator + MPC every Ts on the plant.

The paper's Fig. 2 / Algorithm 2, online phase. Every planning step ``T_p`` the planner takes the
estimated depth (snapped to its grid: the tracking error goes back to the planner) and the
forecast from the forecaster (conditioned on the current measured so far) and emits the target
depth of the next step. Every ``Ts`` the Kalman filter reads the sensors and the MPC tracks the
target on the nonlinear plant (lumped-mass cable), which is driven by the *true* current field at
the turbine's depth, with its vertical shear.

Power bookkeeping, per sample (SI inside, kWh in the summary):

* generated: the electrical power ``P_G = -tau_gen p_r eta_gen`` (the generator torque on the
  rotor times its speed, ``eta_gen`` = 0.98, P1); with the generator law in the plant
  (``Params.generator_law``) ``tau_gen = -K p_r^2 + tau_em``, the law plus the MPC's offset;
* pumped: emptying a tank (its air fill rising) costs ``(p_atm + rho g z_tank) V dB / eta_p``
  (fact sheet §11.1, eta_p = 0.75, the tank's own depth); filling is free;
* net = generated - pumped. The planning model's power (paper eqs. (12)-(15)) is reported beside.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import xarray as xr

from mcttool.control.closed_loop import count_violations
from mcttool.states import IDX, INPUT_NAMES, INPUT_UNITS, N_STATES, STATE_NAMES, STATE_UNITS

P_ATM_PA = 101.0e3          # fact sheet §11.1
PUMP_EFFICIENCY = 0.75      # fact sheet §11.1
GENERATOR_EFFICIENCY = 0.98  # P1 generator model (fact sheet §4.6)
SHEAR_STEP_M = 2.5          # half-width of the central difference for dU/dz, m


@dataclass(frozen=True)
class OnlineSettings:
    """Settings of one integrated run.

    Attributes
    ----------
    hours : float
        Length of the run, h (a multiple of the planning step).
    t0_s : float
        Start, s since the field's first sample.
    start_depth_m : float
        Depth at the start (the turbine starts trimmed there in the current at t0), m.
    seed : int
        Seed of the sensor noise.
    """

    hours: float = 24.0
    t0_s: float = 0.0
    start_depth_m: float = 50.0
    seed: int = 0


def environment_at(field, t_s: float, depth_m: float, z_anchor: float) -> np.ndarray:
    """``[U_c, dU_dz, chi_c]`` of a speed field at the turbine's depth.

    The shear is a central difference over ±2.5 m, limited so that the plant's linear profile
    about the turbine (:mod:`mcttool.derivation.current`) keeps at least 20 % of the turbine's
    current down at the anchor (the lower cable sits in the slow deep flow, not in still or
    reversed water, which the linear extrapolation of a strong near-surface shear would give).
    """
    z_lo = max(depth_m - SHEAR_STEP_M, float(field.depths[0]))
    z_hi = min(depth_m + SHEAR_STEP_M, float(field.depths[-1]))
    speeds = field.speed_at([t_s], [z_lo, depth_m, z_hi])[0]
    u_c = float(speeds[1])
    shear = float((speeds[2] - speeds[0]) / (z_hi - z_lo))
    shear = max(shear, -0.8 * u_c / max(z_anchor - depth_m, 1.0))
    return np.array([u_c, shear, 0.0])


def generator_torque(x, u, params) -> float:
    """Generator torque on the rotor, N m: the input, plus the law ``-K p_r^2`` when the plant
    runs it (:func:`mcttool.derivation.model.generator_torque`)."""
    return float(u[2] - params.generator_law * params.K_gen * x[IDX["p_r"]] ** 2)


def pump_energy_j(u_prev, u, depth_tanks_m: float, params) -> float:
    """Pumping energy of one sample, J: emptying water (air fill rising) costs, filling is free."""
    d_air = np.clip(np.asarray(u[:2]) - np.asarray(u_prev[:2]), 0.0, None)
    pressure = P_ATM_PA + params.rho * params.g * max(depth_tanks_m, 0.0)
    return float(pressure * params.V_tank * d_air.sum() / PUMP_EFFICIENCY)


def run_online(plant, controller, planner, forecaster, field, planning, settings: OnlineSettings,
               progress=None, on_step=None) -> xr.Dataset:
    """One integrated run.

    Parameters
    ----------
    plant : mcttool.plant.Plant
        The simulated plant (lumped cable for the study).
    controller : tuple
        ``(trim, model, mpc, estimator)`` from :func:`mcttool.control.scenarios.build_controller`.
    planner : object with ``plan(t_s, depth_m, forecast)`` (and optionally ``reset(episode)``)
    forecaster : object with ``forecast(t0_s, horizon_s, depths, dt_s)``
    field : mcttool.planning.problem.SpeedField
        The true current field.
    planning : mcttool.planning.problem.PlanningSettings
    settings : OnlineSettings
    progress : callable, optional
        Receives progress lines.
    on_step : callable, optional
        ``on_step(done, total)`` about a hundred times per run (progress bars).

    Returns
    -------
    xarray.Dataset
        On ``time`` (s since the field's start): every plant state, inputs, reference, estimates,
        current, power terms, QP status and solve time, planner decisions; units in attributes.
    """
    from mcttool.planning.env import Episode, request_forecast
    from mcttool.plant.trim import trim_point

    trim, _model, mpc, est = controller
    P = plant.params
    Ts = mpc.settings.Ts
    N = mpc.settings.N
    steps_per_plan = int(round(planning.t_p_s / Ts))
    n_plans = int(round(settings.hours * 3600.0 / planning.t_p_s))
    if n_plans < 1 or abs(n_plans * planning.t_p_s - settings.hours * 3600.0) > 1e-6:
        raise ValueError(f"hours = {settings.hours} must be a positive multiple of the planning "
                         f"step {planning.t_p_h} h")
    n_steps = n_plans * steps_per_plan
    t = settings.t0_s + Ts * np.arange(n_steps)

    # start trimmed at the start depth in the current there
    e0 = environment_at(field, settings.t0_s, settings.start_depth_m, P.z_anchor)
    tr0 = trim_point(e0[0], depth=settings.start_depth_m, shear=e0[1], params=P)
    x = plant.expand_state(tr0.x_eq, tr0.e_eq, nodes_guess=tr0.nodes[1:-1].ravel())
    u_prev = tr0.u_eq.copy()
    est.setup(tr0.x_eq)
    mpc.reset()
    if hasattr(planner, "reset"):
        planner.reset(Episode(field, settings.t0_s, forecaster, "online"))
    rng = np.random.default_rng(settings.seed)

    X = np.empty((n_steps, plant.nx))
    Xh = np.empty((n_steps, N_STATES))
    U = np.empty((n_steps, 3))
    rec = {k: np.empty(n_steps) for k in ("z_ref", "z_ref_shaped", "U_c", "dU_dz", "P_gen",
                                           "P_pump", "tau_gen", "qp_solve_time", "qp_ok",
                                           "slack")}
    plan_t, plan_from, plan_target, plan_power = [], [], [], []
    plan_fc_time, plan_fc_mean, plan_fc_std = [], [], []
    target = settings.start_depth_m
    wall0 = time.perf_counter()
    for k in range(n_steps):
        y = est.sensors.measure(x[:N_STATES], k, rng)
        x_hat = est.make_step(y, None if k == 0 else u_prev)
        if k % steps_per_plan == 0:
            grid = planning.depths
            grid_depth = float(grid[np.argmin(np.abs(grid - x_hat[IDX["z"]]))])   # nearest
            fc = request_forecast(forecaster, t[k], planning)
            target = float(planner.plan(float(t[k]), grid_depth, fc))
            plan_t.append(t[k])
            plan_from.append(grid_depth)
            plan_target.append(target)
            plan_power.append(float(np.interp(target, fc.depths, fc.mean[0])))
            # the first forecast step on the planning grid (the GP band of the figures)
            plan_fc_time.append(float(fc.times_s[0]))
            plan_fc_mean.append(np.interp(grid, fc.depths, fc.mean[0]))
            plan_fc_std.append(np.interp(grid, fc.depths, fc.std[0]))
        ref = np.full(N, target)
        u = mpc.make_step(x_hat, u_prev, ref, disturbance=est.state_disturbance())
        depth = float(x[IDX["z"]])
        if not 0.0 <= depth <= P.z_anchor:
            raise RuntimeError(f"the turbine left the water column at t = {t[k]:.0f} s "
                               f"({(t[k] - settings.t0_s) / 3600:.2f} h into the run): depth "
                               f"{depth:.2f} m (planned {target:.0f} m)")
        e = environment_at(field, t[k], depth, P.z_anchor)
        X[k], Xh[k], U[k] = x, x_hat, u
        rec["z_ref"][k] = target
        rec["U_c"][k], rec["dU_dz"][k] = e[0], e[1]
        rec["tau_gen"][k] = generator_torque(x, u, P)
        rec["P_gen"][k] = -rec["tau_gen"][k] * x[IDX["p_r"]] * GENERATOR_EFFICIENCY
        rec["P_pump"][k] = pump_energy_j(u_prev, u, depth + P.z_tank, P) / Ts
        last = mpc.last
        rec["qp_solve_time"][k] = last.solve_time_s
        rec["qp_ok"][k] = float(last.ok)
        rec["slack"][k] = last.slack_m
        rec["z_ref_shaped"][k] = last.reference_m
        x = plant.step(x, u, e, Ts, t=float(t[k]))
        u_prev = u
        if on_step and ((k + 1) % max(1, n_steps // 100) == 0 or k + 1 == n_steps):
            on_step(k + 1, n_steps)
        if progress and (k + 1) % max(1, n_steps // 20) == 0:
            progress(f"t = {(t[k] + Ts - settings.t0_s) / 3600:.1f} / {settings.hours:g} h, "
                     f"z = {x[IDX['z']]:.1f} m (target {target:.0f}), "
                     f"{time.perf_counter() - wall0:.0f} s wall")
    ds = _dataset(plant, t, X, Xh, U, rec, (plan_t, plan_from, plan_target, plan_power),
                  mpc, tr0, settings, time.perf_counter() - wall0)
    ds["plan_depth"] = ("plan_depth", np.asarray(planning.depths, dtype=float), {"units": "m"})
    ds["plan_forecast_time"] = ("plan_time", np.asarray(plan_fc_time),
                                {"units": "s", "long_name": "time of the first forecast step"})
    ds["plan_forecast_mean"] = (("plan_time", "plan_depth"), np.asarray(plan_fc_mean),
                                {"units": "m/s", "long_name": "forecast mean, first step"})
    ds["plan_forecast_std"] = (("plan_time", "plan_depth"), np.asarray(plan_fc_std),
                               {"units": "m/s", "long_name": "forecast std, first step"})
    return ds


def _dataset(plant, t, X, Xh, U, rec, plans, mpc, tr0, settings, wall_s) -> xr.Dataset:
    units = list(STATE_UNITS) + ["m"] * (3 * plant.n_nodes) + ["m/s"] * (3 * plant.n_nodes)
    data = {}
    for i, name in enumerate(plant.state_names):
        data[name] = ("time", X[:, i], {"units": units[i]})
    for i, name in enumerate(STATE_NAMES):
        data[f"{name}_hat"] = ("time", Xh[:, i], {"units": STATE_UNITS[i], "long_name":
                                                  f"Kalman estimate of {name}"})
    for i, (name, unit) in enumerate(zip(INPUT_NAMES, INPUT_UNITS)):
        data[name] = ("time", U[:, i], {"units": unit})
    meta = {"z_ref": ("m", "planned depth (MPC reference)"),
            "z_ref_shaped": ("m", "rate-limited depth reference the MPC tracked, at k+1"),
            "tau_gen": ("N m", "generator torque on the rotor (law + offset)"),
            "U_c": ("m/s", "true current at the turbine"), "dU_dz": ("1/s", "true shear there"),
            "P_gen": ("W", "electrical power, -tau_gen p_r eta_gen"),
            "P_pump": ("W", "ballast pumping power"), "qp_solve_time": ("s", "QP solve time"),
            "qp_ok": ("1", "QP solved and verified"), "slack": ("m", "depth-bound slack")}
    for name, (unit, long) in meta.items():
        data[name] = ("time", rec[name], {"units": unit, "long_name": long})
    data["P_net"] = ("time", rec["P_gen"] - rec["P_pump"], {"units": "W",
                                                            "long_name": "net power"})
    plan_t, plan_from, plan_target, plan_power = map(np.asarray, plans)
    coords = {"time": ("time", t, {"units": "s", "long_name": "time since the field's start"}),
              "plan_time": ("plan_time", plan_t, {"units": "s"})}
    data["plan_from_m"] = ("plan_time", plan_from, {"units": "m"})
    data["plan_target_m"] = ("plan_time", plan_target, {"units": "m"})
    data["plan_forecast_speed"] = ("plan_time", plan_power,
                                   {"units": "m/s", "long_name": "forecast speed at the target"})
    ds = xr.Dataset(data, coords=coords)
    lim = mpc.limits
    viol = count_violations(U, tr0.u_eq, lim)
    Ts = float(t[1] - t[0]) if len(t) > 1 else mpc.settings.Ts
    ds.attrs.update({
        "Ts": Ts, "hours": settings.hours, "t0_s": settings.t0_s, "seed": settings.seed,
        "qp_failures": int(mpc.n_failures), "constraint_violations": int(viol["total"]),
        "inputs_clipped": int(mpc.n_clipped),
        "wall_s": float(wall_s), "generator_efficiency": GENERATOR_EFFICIENCY,
        "pump_efficiency": PUMP_EFFICIENCY, "cable": plant.cable,
        "psi_eq": float(tr0.x_eq[IDX["psi"]]),
        "u_min": lim.u_min.tolist(), "u_max": lim.u_max.tolist(), "du_max": lim.du_max.tolist(),
        "generator_law": float(plant.params.generator_law),
    })
    return ds


def summarize(ds: xr.Dataset) -> dict:
    """Energy and tracking figures of one run (kWh, m, deg)."""
    Ts = ds.attrs["Ts"]
    gen = float(ds["P_gen"].sum()) * Ts / 3.6e6
    pump = float(ds["P_pump"].sum()) * Ts / 3.6e6
    err = (ds["z"] - ds["z_ref"]).values
    # the shaped reference of sample k is the target of k+1: compare z_{k+1} with it
    err_shaped = ds["z"].values[1:] - ds["z_ref_shaped"].values[:-1]
    # heading: the deviation from the trimmed heading at the start (it faces the current)
    euler = np.degrees(np.abs(np.stack([ds["phi"].values, ds["theta"].values,
                                        np.unwrap(ds["psi"].values) - ds.attrs["psi_eq"]])))
    return {"energy_kwh": gen - pump, "generated_kwh": gen, "pump_kwh": pump,
            "rms_tracking_error_m": float(np.sqrt(np.mean(err**2))),
            "rms_error_to_shaped_reference_m": float(np.sqrt(np.mean(err_shaped**2))),
            "max_abs_euler_deg": float(euler.max()),
            "constraint_violations": int(ds.attrs["constraint_violations"]),
            "qp_failures": int(ds.attrs["qp_failures"]),
            "inputs_clipped": int(ds.attrs.get("inputs_clipped", 0)),
            "wall_s": float(ds.attrs["wall_s"])}
