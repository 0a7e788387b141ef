"""Figures of merit of a closed-loop run: limit violations, Euler angles, tracking, energy.

Every function reads a run's dataset (:func:`mcttool.sim.loop.run_loop`), so a metric can be
recomputed from ``results.nc`` without rerunning anything. One Euler metric serves the tracking
scenarios and the study: :func:`euler_deviation_deg`.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from mcttool.states import INPUT_NAMES

__all__ = ["LIMIT_RTOL", "DEPTH_BAND_M", "count_violations", "euler_deviation_deg",
           "settling_time", "tracking_metrics", "energy_metrics", "safety_metrics",
           "yaw_to_inflow_deg", "inflow_turn", "heading_response", "transfer_bands",
           "HEADING_BANDS_S", "HEADING_SEGMENT_S"]

# Relative tolerance of the limit checks: a solution within 1e-6 of a bound's size counts as on
# it (the QP is solved to 1e-9 in scaled units, i.e. ~1e-12 fill).
LIMIT_RTOL = 1e-6


def count_violations(U: np.ndarray, u_prev0, lim) -> dict[str, int]:
    """Count samples breaking an input level, fill range or slew limit (per channel and sample).

    The slew limits counted are the tanks' (the paper's slew-rate constraints are on the two
    fills only); the torque's ``du_max`` is not a constraint of the paper and is not counted.

    Parameters
    ----------
    U : ndarray (n, 3)
        Applied inputs.
    u_prev0 : array_like (3,)
        Input before the first sample (for the first slew).
    lim : mcttool.control.mpc.InputLimits
        ``u_min``, ``u_max``, ``du_max``.
    """
    U = np.asarray(U, dtype=float)
    u_min, u_max, du_max = (np.asarray(v, dtype=float) for v in (lim.u_min, lim.u_max, lim.du_max))
    tol = LIMIT_RTOL * np.maximum(np.abs(u_max - u_min), du_max)
    level = (U < u_min - tol) | (U > u_max + tol)
    fill = (U[:, :2] < -1e-12) | (U[:, :2] > 1.0 + 1e-12)
    dU = np.diff(np.vstack([np.asarray(u_prev0, float), U]), axis=0)
    slew = np.abs(dU[:, :2]) > du_max[:2] * (1 + LIMIT_RTOL)
    nonfinite = ~np.isfinite(U)
    return {"level": int(level.sum()), "fill": int(fill.sum()), "slew": int(slew.sum()),
            "nonfinite": int(nonfinite.sum()),
            "total": int(level.sum() + fill.sum() + slew.sum() + nonfinite.sum())}


def euler_deviation_deg(ds: xr.Dataset) -> np.ndarray:
    """``|phi|``, ``|theta|`` and the heading's deviation from facing the current, deg, (3, n).

    The heading that faces the current is the trim's (``psi_eq``, near pi) turned by the change
    of the current's direction since the start (``chi_c``). Both angles are stored wrapped to
    (-pi, pi]; both are unwrapped first, the heading about ``psi_eq``, so a turbine (or a
    current) that turns through +-pi is measured by how far it turned.
    """
    chi = ds["chi_c"].values if "chi_c" in ds else np.zeros(ds.sizes["time"])
    chi = np.unwrap(np.nan_to_num(chi))
    psi_ref = ds.attrs["psi_eq"] + chi - chi[0]
    psi = unwrapped_about(ds["psi"].values, psi_ref[0])
    return np.degrees(np.abs(np.stack([ds["phi"].values, ds["theta"].values, psi - psi_ref])))


def unwrapped_about(angle, start: float) -> np.ndarray:
    """``angle`` (rad) unwrapped, shifted by whole turns so that its first sample lies within
    pi of ``start`` (rad): a series stored wrapped read as the turning it records."""
    a = np.unwrap(np.asarray(angle, dtype=float))
    return a + 2.0 * np.pi * np.round((start - a[0]) / (2.0 * np.pi))


def _limits(ds: xr.Dataset):
    from mcttool.control.mpc import InputLimits

    return InputLimits(np.array(ds.attrs["u_min"]), np.array(ds.attrs["u_max"]),
                       np.array(ds.attrs["du_max"]))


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


def _nan_stat(stat, values, *args) -> float:
    """``stat`` over the finite values, NaN (without numpy's all-NaN warning) when there are
    none, e.g. the QP times of a controller that solves no QP."""
    return float(stat(values, *args)) if np.isfinite(values).any() else float("nan")


def tracking_metrics(ds: xr.Dataset, *, band_m: float = 0.5, steady_window_s: float = 200.0,
                     euler_limit_deg: float = 6.0) -> dict:
    """The ``mcttool track --json`` fields of a closed-loop result.

    ``max_abs_euler_deg`` is the largest of :func:`euler_deviation_deg`. ``steady_error_m`` is
    the mean absolute depth error over the last ``steady_window_s``; ``settling_s`` is measured
    from the change (attribute ``change_time_s``) with a ``band_m`` band. ``violations`` and
    ``violations_by_kind`` are None for a controller that states no input limits (attributes
    ``u_min``, ``u_max``, ``du_max`` from its ``describe()``, as a user's controller may not).
    """
    t = ds["time"].values
    z = ds["z"].values
    ref = ds["z_ref"].values
    U = np.column_stack([ds[n].values for n in INPUT_NAMES])
    viol = None
    if all(k in ds.attrs for k in ("u_min", "u_max", "du_max")):
        viol = count_violations(U, ds.attrs["u_prev0"], _limits(ds))
    euler = euler_deviation_deg(ds)
    steady = t >= t[-1] - steady_window_s
    solve = ds["qp_solve_time"].values * 1e6
    return {
        "scenario": ds.attrs.get("scenario", ds.attrs.get("label")),
        "violations": None if viol is None else viol["total"],
        "violations_by_kind": viol,
        "max_abs_euler_deg": float(np.max(euler)),
        "euler_within_limit": bool(np.max(euler) <= euler_limit_deg),
        "max_abs_roll_pitch_deg": float(np.max(euler[:2])),
        "max_abs_yaw_dev_deg": float(np.max(euler[2])),
        "steady_error_m": float(np.mean(np.abs(z[steady] - ref[steady]))),
        "settling_s": settling_time(t, z, ref, ds.attrs.get("change_time_s", t[0]), band_m),
        "qp_failures": int(ds.attrs.get("qp_failures", 0)),
        "qp_cold_retries": int(ds.attrs.get("qp_cold_retries", 0)),
        "max_depth_error_m": float(np.max(np.abs(z - ref))),
        "min_depth_m": float(np.min(z)),
        "max_depth_m": float(np.max(z)),
        "qp_solve_median_us": _nan_stat(np.nanmedian, solve),
        "qp_solve_p99_us": _nan_stat(np.nanpercentile, solve, 99),
        "estimator": {k: int(ds.attrs.get(f"est_{k}", 0))
                      for k in ("predict_only", "missing", "out_of_range", "gated")},
        "duration_s": float(t[-1] - t[0] + ds.attrs["Ts"]),
        **safety_metrics(ds),
    }


#: The depth band every run must keep, m (the planner's 40-200 m widened by 5 m, as the MPC's
#: soft bounds and the supervisor's).
DEPTH_BAND_M = (35.0, 205.0)


def safety_metrics(ds: xr.Dataset, band_m=DEPTH_BAND_M) -> dict:
    """Depth band, cable and supervisor figures of a run: ``time_outside_band_s`` (samples
    outside ``band_m`` times Ts), ``max_cable_tension_kN``, ``supervisor_interventions``; with
    turbulence also ``max_abs_yaw_to_inflow_deg`` (:func:`yaw_to_inflow_deg`). The first two
    are NaN when a sample lacks its depth or tension (a plant without a cable: always)."""
    z = ds["z"].values
    outside = (z < band_m[0]) | (z > band_m[1])
    # a sample without a depth (NaN) is not known to be inside: the time is NaN, as the
    # depth extremes are; a tension missing at a sample (or everywhere: a plant without a
    # cable) makes the maximum NaN rather than the maximum of the samples left
    tension = ds["cable_tension"].values if "cable_tension" in ds else np.array([np.nan])
    out = {"time_outside_band_s": (float(np.count_nonzero(outside) * ds.attrs["Ts"])
                                   if np.isfinite(z).all() else float("nan")),
           "max_cable_tension_kN": float(np.max(tension) / 1e3),
           "supervisor_interventions": int(ds.attrs.get("supervisor_interventions", 0))}
    if "chi_inflow" in ds:
        out["max_abs_yaw_to_inflow_deg"] = float(np.max(yaw_to_inflow_deg(ds)))
    return out


def inflow_turn(ds: xr.Dataset) -> tuple[np.ndarray, float]:
    """``(inflow, chi0)``: the flow's direction at the turbine with its turbulence
    (``chi_inflow``) unwrapped about the mean current's at the start (``chi0``, 0 without
    ``chi_c``), rad."""
    chi0 = float(np.nan_to_num(ds["chi_c"].values[0])) if "chi_c" in ds else 0.0
    return unwrapped_about(ds["chi_inflow"].values, chi0), chi0


def yaw_to_inflow_deg(ds: xr.Dataset) -> np.ndarray:
    """The heading's deviation from facing the flow at the turbine *with* its turbulence
    (``chi_inflow``), deg: what is left of the yaw deviation of :func:`euler_deviation_deg`
    once the flow's own turning is taken out (the turbine weathervanes, with a lag)."""
    inflow, chi0 = inflow_turn(ds)
    psi_ref = ds.attrs["psi_eq"] + inflow - chi0
    return np.degrees(np.abs(unwrapped_about(ds["psi"].values, psi_ref[0]) - psi_ref))


#: Period bands of :func:`heading_response`, s: octaves from 64 s to about 68 min. Its Welch
#: segments span twice the longest period: the bin of one cycle per segment is biased by the
#: window, the next ones are not.
HEADING_BANDS_S = ((2048.0, 4096.0), (1024.0, 2048.0), (512.0, 1024.0), (256.0, 512.0),
                   (128.0, 256.0), (64.0, 128.0))
#: Welch segment of :func:`heading_response` and :func:`transfer_bands`, s: twice the longest
#: period of :data:`HEADING_BANDS_S`.
HEADING_SEGMENT_S = 8192.0


def heading_response(ds: xr.Dataset, bands_s=HEADING_BANDS_S,
                     segment_s: float = HEADING_SEGMENT_S) -> list[dict]:
    """How the heading follows the flow's direction at the turbine, per period band.

    The transfer function from the inflow direction (``chi_inflow``: the current with its
    turbulence at the rotor centre) to the heading, ``H = sum P_xy / sum P_xx`` over the Welch
    cross- and auto-spectra (Hann segments of ``segment_s``, half overlapping) inside each
    band, and the mean over the band of the coherence ``|P_xy|^2 / (P_xx P_yy)``: how much of
    the heading's swing at those periods the inflow's explains. A turbine that faced the flow
    at once would show gain 1, phase 0 and coherence 1 in every band.

    Parameters
    ----------
    ds : xarray.Dataset
        A run with ``psi``, ``chi_inflow`` (rad) and the attributes ``Ts`` (s) and ``psi_eq``.
    bands_s : sequence of (float, float)
        Period bands (shortest, longest), s.
    segment_s : float
        Welch segment length, s; at most the run's length.

    Returns
    -------
    list of dict
        Per band: ``period_s`` (the band's bounds), ``gain``, ``phase_deg`` (negative: the
        heading lags), ``coherence``.
    """
    inflow, _ = inflow_turn(ds)
    heading = unwrapped_about(ds["psi"].values, ds.attrs["psi_eq"])
    return transfer_bands(inflow, heading, float(ds.attrs["Ts"]), bands_s, segment_s)


def transfer_bands(x, y, Ts: float, bands_s=HEADING_BANDS_S,
                   segment_s: float = HEADING_SEGMENT_S) -> list[dict]:
    """Gain, phase (deg) and mean coherence from series ``x`` to ``y`` (sampled every ``Ts``
    s) in each period band of ``bands_s`` (s), as :func:`heading_response` describes."""
    from scipy import signal

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = int(round(segment_s / Ts))
    if not 2 <= n <= x.size:
        raise ValueError(f"segment_s = {segment_s!r} s must span 2..{x.size} samples of "
                         f"{Ts:g} s (the run)")
    kw = {"fs": 1.0 / Ts, "nperseg": n, "detrend": "linear"}
    f, pxy = signal.csd(x, y, **kw)
    _, pxx = signal.welch(x, **kw)
    _, pyy = signal.welch(y, **kw)
    rows = []
    for lo, hi in bands_s:
        band = (f >= 1.0 / hi) & (f < 1.0 / lo)
        h = pxy[band].sum() / pxx[band].sum()
        coherence = np.abs(pxy[band]) ** 2 / (pxx[band] * pyy[band])
        rows.append({"period_s": [float(lo), float(hi)], "gain": float(abs(h)),
                     "phase_deg": float(np.degrees(np.angle(h))),
                     "coherence": float(np.mean(coherence))})
    return rows


def energy_metrics(ds: xr.Dataset) -> dict:
    """Energy and tracking figures of one run of the study (kWh, m, deg); a NaN power sample
    makes the energies NaN."""
    Ts = ds.attrs["Ts"]
    # numpy's sum, not xarray's (which skips NaN): a sample without its power makes the energy
    # NaN instead of leaving that sample out
    gen = float(np.sum(ds["P_gen"].values)) * Ts / 3.6e6
    pump = float(np.sum(ds["P_pump"].values)) * Ts / 3.6e6
    err = (ds["z"] - ds["z_ref"]).values
    # the shaped reference of sample k is the target of k+1: compare z_{k+1} with it
    err_shaped = ds["z"].values[1:] - ds["z_ref_shaped"].values[:-1]
    # a controller without a shaped reference (a user's PI) records it as NaN: NaN, no warning
    err_shaped = err_shaped[np.isfinite(err_shaped)]
    z = ds["z"].values
    euler = euler_deviation_deg(ds)
    return {"energy_kwh": gen - pump, "generated_kwh": gen, "pump_kwh": pump,
            "rms_tracking_error_m": float(np.sqrt(np.mean(err**2))),
            "rms_error_to_shaped_reference_m": (float(np.sqrt(np.mean(err_shaped**2)))
                                                if err_shaped.size else float("nan")),
            "max_abs_euler_deg": float(euler.max()),
            "max_abs_roll_pitch_deg": float(euler[:2].max()),
            "max_abs_yaw_dev_deg": float(euler[2].max()),
            "min_depth_m": float(z.min()), "max_depth_m": float(z.max()),
            "constraint_violations": int(ds.attrs.get("constraint_violations", 0)),
            "qp_failures": int(ds.attrs.get("qp_failures", 0)),
            "inputs_clipped": int(ds.attrs.get("inputs_clipped", 0)),
            **safety_metrics(ds),
            "wall_s": float(ds.attrs["wall_s"]),
            "cpu_s": float(ds.attrs.get("cpu_s", np.nan))}
