"""Closed loop: plant -> sensors -> Kalman estimator -> tracking MPC -> plant, every Ts.

:func:`run_closed_loop` takes any plant with ``step(x, u, e, dt) -> x_next`` (the nonlinear
:class:`mcttool.plant.Plant` with its lumped cable, or a :class:`~mcttool.control.linear_plant.
LinearPlant`) and a measurement function, and returns an ``xarray.Dataset`` (units in the
attributes). :func:`tracking_metrics` checks every sample of a result: input, fill and slew
limits (violations counted), Euler angles, steady depth error and settling time.

Sample k: read the sensors at x_k, estimate x_hat_k (predicting with u_{k-1}), compute u_k with
the reference r(t_{k+1}..t_{k+N}), hold u_k over [t_k, t_k + Ts] on the plant.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
import xarray as xr

from mcttool.control.mpc import InputLimits, TrackingMPC
from mcttool.estimation.kalman import KalmanEstimator
from mcttool.states import IDX, INPUT_NAMES, INPUT_UNITS

# Relative tolerance of the limit checks: a solution within 1e-6 of a bound's size counts as on
# it (the QP is solved to 1e-9 in scaled units, i.e. ~1e-12 fill).
LIMIT_RTOL = 1e-6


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


def run_closed_loop(plant, x0, mpc: TrackingMPC, estimator: KalmanEstimator,
                    measure: Callable[[np.ndarray, int, np.random.Generator], np.ndarray],
                    scenario: Scenario, u0, *, seed: int = 0,
                    progress: Callable[[str], None] | None = None) -> xr.Dataset:
    """Simulate one scenario in closed loop.

    Parameters
    ----------
    plant : object with ``step(x, u, e, dt)``
    x0 : array_like
        Initial plant state (its full state, e.g. with cable nodes).
    mpc : TrackingMPC
        Set up (``setup()`` called); reset at the start.
    estimator : KalmanEstimator
        Set up.
    measure : callable
        ``measure(x, k, rng) -> y`` readings of plant state ``x`` at sample ``k`` (NaN = none).
    scenario : Scenario
    u0 : array_like (3,)
        Input applied before the start.
    seed : int
        Seed of the measurement noise.
    progress : callable, optional
        Receives a progress line now and then (e.g. print to stderr).

    Returns
    -------
    xarray.Dataset
        Variables over ``time`` (s): ``z``, ``z_ref``, ``z_hat``, ``phi``, ``theta``, ``psi``,
        the inputs, ``qp_solve_time``, ``qp_iterations``, ``qp_ok``, ``slack``; attributes with
        the limits, counters and scenario.
    """
    mpc.reset()          # a new run: no shaped reference, plan or warm state from a previous one
    Ts = mpc.settings.Ts
    N = mpc.settings.N
    n_steps = int(round(scenario.duration_s / Ts))
    rng = np.random.default_rng(seed)
    x = np.array(x0, dtype=float)
    u_prev = np.asarray(u0, dtype=float)
    t = np.arange(n_steps) * Ts
    rec = {k: np.full(n_steps, np.nan) for k in
           ("z", "z_ref", "z_ref_shaped", "z_hat", "phi", "theta", "psi", "x", "p_r", "qp_solve_time",
            "qp_iterations", "qp_ok", "slack", "step_time", "U_c")}
    U = np.full((n_steps, 3), np.nan)
    wall0 = time.perf_counter()
    for k in range(n_steps):
        tk = t[k]
        y = measure(x, k, rng)
        x_hat = estimator.make_step(y, None if k == 0 else u_prev)
        ref = np.asarray(scenario.reference(tk + Ts * np.arange(1, N + 1)), dtype=float)
        u = mpc.make_step(x_hat, u_prev, ref, disturbance=estimator.state_disturbance())
        e = np.asarray(scenario.environment(tk), dtype=float)
        for name in ("z", "phi", "theta", "psi", "x", "p_r"):
            rec[name][k] = x[IDX[name]]
        rec["z_ref"][k] = float(scenario.reference(np.array([tk]))[0])
        rec["z_hat"][k] = x_hat[IDX["z"]]
        rec["U_c"][k] = e[0]
        last = mpc.last
        rec["qp_solve_time"][k] = last.solve_time_s
        rec["qp_iterations"][k] = last.iterations
        rec["qp_ok"][k] = float(last.ok)
        rec["slack"][k] = last.slack_m
        rec["z_ref_shaped"][k] = last.reference_m
        rec["step_time"][k] = last.step_time_s
        U[k] = u
        x = plant.step(x, u, e, Ts)
        u_prev = u
        if progress and (k + 1) % max(1, n_steps // 10) == 0:
            progress(f"{scenario.name}: t = {tk + Ts:.0f} / {scenario.duration_s:.0f} s, "
                     f"z = {x[IDX['z']]:.2f} m (ref {rec['z_ref'][k]:.2f}), "
                     f"{time.perf_counter() - wall0:.1f} s wall")
    lim = mpc.limits
    c = estimator.counters
    units = {"z": "m", "z_ref": "m", "z_ref_shaped": "m", "z_hat": "m", "phi": "rad", "theta": "rad", "psi": "rad",
             "x": "m", "p_r": "rad/s", "qp_solve_time": "s", "qp_iterations": "1",
             "qp_ok": "1", "slack": "m", "step_time": "s", "U_c": "m/s"}
    data = {k: ("time", v, {"units": units[k]}) for k, v in rec.items()}
    for j, (name, unit) in enumerate(zip(INPUT_NAMES, INPUT_UNITS)):
        data[name] = ("time", U[:, j], {"units": unit})
    ds = xr.Dataset(data, coords={"time": ("time", t, {"units": "s"})})
    ds.attrs.update({
        "scenario": scenario.name, "Ts": Ts, "change_time_s": scenario.change_time_s,
        "u_min": lim.u_min.tolist(), "u_max": lim.u_max.tolist(), "du_max": lim.du_max.tolist(),
        "u_prev0": list(map(float, np.asarray(u0, float))),
        "x_eq": mpc.x_eq.tolist(), "u_eq": mpc.u_eq.tolist(), "qp_failures": mpc.n_failures,
        "inputs_clipped": mpc.n_clipped,
        "qp_cold_retries": mpc.solver.n_retries,
        "est_predict_only": c.predict_only, "est_missing": c.missing,
        "est_out_of_range": c.out_of_range, "est_gated": c.gated, "seed": seed,
        "warm_start": mpc.settings.warm_start,
    })
    return ds


def count_violations(U: np.ndarray, u_prev0, lim: InputLimits) -> dict[str, int]:
    """Count samples breaking an input level, fill range or slew limit (per channel and sample).

    Parameters
    ----------
    U : ndarray (n, 3)
        Applied inputs.
    u_prev0 : array_like (3,)
        Input before the first sample (for the first slew).
    lim : InputLimits
    """
    U = np.asarray(U, dtype=float)
    tol = LIMIT_RTOL * np.maximum(np.abs(lim.u_max - lim.u_min), lim.du_max)
    level = (U < lim.u_min - tol) | (U > lim.u_max + tol)
    fill = (U[:, :2] < -1e-12) | (U[:, :2] > 1.0 + 1e-12)
    dU = np.diff(np.vstack([np.asarray(u_prev0, float), U]), axis=0)
    slew = np.abs(dU[:, :2]) > lim.du_max[:2] * (1 + LIMIT_RTOL)
    nonfinite = ~np.isfinite(U)
    return {"level": int(level.sum()), "fill": int(fill.sum()), "slew": int(slew.sum()),
            "nonfinite": int(nonfinite.sum()),
            "total": int(level.sum() + fill.sum() + slew.sum() + nonfinite.sum())}


def settling_time(t, z, ref, t_change, band) -> float:
    """Time after ``t_change`` until ``|z - ref| <= band`` for the rest of the run, s.

    NaN if the run ends outside the band.
    """
    err = np.abs(np.asarray(z) - np.asarray(ref))
    after = np.asarray(t) >= t_change
    if not np.any(after):
        return float("nan")  # the run ended before the change was complete
    outside = np.flatnonzero(after & (err > band))
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == len(t) - 1:
        return float("nan")
    return float(t[last + 1] - t_change)


def tracking_metrics(ds: xr.Dataset, *, band_m: float = 0.5, steady_window_s: float = 200.0,
                     euler_limit_deg: float = 6.0) -> dict:
    """The ``mcttool track --json`` fields of a closed-loop result.

    ``max_abs_euler_deg`` is the largest of |phi|, |theta| and |psi - psi_eq| (heading relative
    to the trim heading, since psi itself sits near pi). ``steady_error_m`` is the mean absolute
    depth error over the last ``steady_window_s``; ``settling_s`` is measured from the change
    with a ``band_m`` band.
    """
    t = ds["time"].values
    z = ds["z"].values
    ref = ds["z_ref"].values
    U = np.column_stack([ds[n].values for n in INPUT_NAMES])
    lim = InputLimits(np.array(ds.attrs["u_min"]), np.array(ds.attrs["u_max"]),
                      np.array(ds.attrs["du_max"]))
    viol = count_violations(U, ds.attrs["u_prev0"], lim)
    psi_eq = ds.attrs["x_eq"][IDX["psi"]]
    euler = np.rad2deg(np.vstack([np.abs(ds["phi"].values), np.abs(ds["theta"].values),
                                  np.abs(ds["psi"].values - psi_eq)]))
    steady = t >= t[-1] - steady_window_s
    solve = ds["qp_solve_time"].values * 1e6
    return {
        "scenario": ds.attrs["scenario"],
        "violations": viol["total"],
        "violations_by_kind": viol,
        "max_abs_euler_deg": float(np.max(euler)),
        "euler_within_limit": bool(np.max(euler) <= euler_limit_deg),
        "max_abs_roll_pitch_deg": float(np.max(euler[:2])),
        "max_abs_yaw_dev_deg": float(np.max(euler[2])),
        "steady_error_m": float(np.mean(np.abs(z[steady] - ref[steady]))),
        "settling_s": settling_time(t, z, ref, ds.attrs["change_time_s"], band_m),
        "qp_failures": int(ds.attrs["qp_failures"]),
        "qp_cold_retries": int(ds.attrs.get("qp_cold_retries", 0)),
        "max_depth_error_m": float(np.max(np.abs(z - ref))),
        "qp_solve_median_us": float(np.median(solve)),
        "qp_solve_p99_us": float(np.percentile(solve, 99)),
        "estimator": {k: int(ds.attrs[f"est_{k}"])
                      for k in ("predict_only", "missing", "out_of_range", "gated")},
        "duration_s": float(t[-1] + ds.attrs["Ts"]),
    }
