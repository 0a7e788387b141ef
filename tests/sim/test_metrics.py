"""The figures of merit of a run (mcttool.sim.metrics) on small hand-made records whose values
are known: the Euler and yaw references, the depth band, the energy sums, the shaped
reference's one-sample lag, the violation counts, the settling time and the tracking figures."""

import numpy as np
import pytest
import xarray as xr

from mcttool.sim.metrics import (DEPTH_BAND_M, count_violations, energy_metrics,
                                 euler_deviation_deg, safety_metrics, settling_time,
                                 tracking_metrics, yaw_to_inflow_deg)

TS = 2.0


def _record(n=50, **series):
    """A run's dataset with level attitude, the trim's heading and the given series."""
    psi_eq = np.pi
    base = {"phi": np.zeros(n), "theta": np.zeros(n), "psi": np.full(n, psi_eq),
            "z": np.full(n, 50.0)}
    base.update(series)
    return xr.Dataset({k: ("time", np.asarray(v, dtype=float)) for k, v in base.items()},
                      coords={"time": TS * np.arange(n)},
                      attrs={"psi_eq": psi_eq, "Ts": TS, "wall_s": 1.0})


def test_a_heading_that_follows_a_turning_current_has_no_yaw_deviation():
    # the current already points 0.3 rad off the mooring axis at the start (the trim's heading
    # faces it) and turns by another 0.2 rad; the turbine follows exactly
    n = 50
    chi = 0.3 + 0.2 * np.linspace(0.0, 1.0, n)
    ds = _record(n, chi_c=chi, psi=np.pi + chi - chi[0])
    np.testing.assert_allclose(euler_deviation_deg(ds), 0.0, atol=1e-12)
    # a heading that stays put is off by the turn since the start, not by the absolute angle
    still = _record(n, chi_c=chi)
    assert euler_deviation_deg(still)[2, -1] == pytest.approx(np.degrees(0.2))
    assert euler_deviation_deg(still)[2, 0] == pytest.approx(0.0, abs=1e-12)


def test_a_heading_that_wraps_through_pi_is_measured_by_how_far_it_turned():
    # psi swings +-3 deg about pi (starting just below it), stored wrapped to (-pi, pi]: the
    # deviation is 3 deg, not 357
    n = 40
    swing = -np.radians(3.0) * np.sin(np.linspace(0.2, 0.2 + 2 * np.pi, n))
    wrapped = np.angle(np.exp(1j * (np.pi + swing)))
    assert (wrapped < 0).any() and (wrapped > 0).any()
    ds = _record(n, psi=wrapped, phi=np.radians(1.0) * np.ones(n),
                 theta=-np.radians(2.0) * np.ones(n))
    dev = euler_deviation_deg(ds)
    assert dev[2].max() == pytest.approx(3.0, rel=1e-3)
    np.testing.assert_allclose(dev[0], 1.0)
    np.testing.assert_allclose(dev[1], 2.0)


def test_yaw_to_inflow_is_measured_from_the_start_direction_and_unwrapped():
    # the inflow at the turbine is the mean current (0.4 rad at the start) plus turbulence, and
    # crosses +-pi on the way; a heading that follows it has no yaw to the inflow
    n = 60
    t = np.arange(n)
    chi_c = np.full(n, 0.4)
    inflow_true = 0.4 + np.radians(5.0) * np.sin(2 * np.pi * t / 20.0)
    psi = np.pi + inflow_true - 0.4
    ds = _record(n, chi_c=chi_c, chi_inflow=inflow_true, psi=psi)
    np.testing.assert_allclose(yaw_to_inflow_deg(ds), 0.0, atol=1e-12)
    assert safety_metrics(ds)["max_abs_yaw_to_inflow_deg"] == pytest.approx(0.0, abs=1e-12)
    # the same inflow stored wrapped, turned so that it starts just below pi and crosses +-pi
    shift = np.pi - 0.45
    wrapped = np.angle(np.exp(1j * (inflow_true + shift)))
    assert (np.abs(np.diff(wrapped)) > np.pi).any()
    ds2 = _record(n, chi_c=chi_c + shift, chi_inflow=wrapped, psi=psi)
    np.testing.assert_allclose(yaw_to_inflow_deg(ds2), 0.0, atol=1e-9)


def test_safety_metrics_count_both_sides_of_the_band_in_seconds_and_tension_in_kn():
    lo, hi = DEPTH_BAND_M
    z = np.full(20, 100.0)
    z[2:5] = lo - 1.0             # 3 samples above the band (too shallow)
    z[10:12] = hi + 0.5           # 2 samples below it (too deep)
    z[15] = lo                    # on the bound is inside
    tension = np.full(20, 2.0e5)
    tension[7] = 3.5e5
    ds = _record(20, z=z, cable_tension=tension)
    ds.attrs["supervisor_interventions"] = 4
    m = safety_metrics(ds)
    assert m["time_outside_band_s"] == pytest.approx(5 * TS)
    assert m["max_cable_tension_kN"] == pytest.approx(350.0)
    assert m["supervisor_interventions"] == 4


def test_energy_metrics_integrate_the_power_series_and_lag_the_shaped_reference():
    n = 1800                                   # 1 h at Ts = 2 s
    p_gen = np.full(n, 500e3)                  # 500 kW for an hour: 500 kWh
    p_pump = np.zeros(n)
    p_pump[:90] = 40e3                         # 40 kW for 180 s: 2 kWh
    shaped = 50.0 + 0.01 * np.arange(n)        # a ramp the turbine follows one sample late
    z = np.concatenate([[50.0], shaped[:-1]])
    ds = _record(n, P_gen=p_gen, P_pump=p_pump, z=z, z_ref=np.full(n, 50.0), z_ref_shaped=shaped)
    m = energy_metrics(ds)
    assert m["generated_kwh"] == pytest.approx(500.0)
    assert m["pump_kwh"] == pytest.approx(2.0)
    assert m["energy_kwh"] == pytest.approx(498.0)
    # z_{k+1} is the target the controller was given at k: no error to the shaped reference
    assert m["rms_error_to_shaped_reference_m"] == pytest.approx(0.0, abs=1e-12)
    err = z - 50.0
    assert m["rms_tracking_error_m"] == pytest.approx(np.sqrt(np.mean(err**2)))
    assert m["min_depth_m"] == 50.0 and m["max_depth_m"] == pytest.approx(shaped[-2])


def _limits():
    from mcttool.control.mpc import InputLimits

    # tanks 0-1 with a slew of 0.1 per sample, torque -2 .. -1 (units of the test)
    return InputLimits(np.array([0.0, 0.0, -2.0]), np.array([1.0, 1.0, -1.0]),
                       np.array([0.1, 0.1, 1.0]))


def test_a_falling_slew_and_the_first_step_from_the_input_before_are_violations():
    U = np.array([[0.3, 0.5, -1.5],     # B_f 0.2 below the input before the run: a slew
                  [0.3, 0.35, -1.5],    # B_a falls by 0.15: a slew
                  [0.3, 0.35, -2.0],    # the torque on its lower bound: inside
                  [0.0, 0.35, -2.0]])   # B_f falls 0.3 to its range's bottom: a slew, no fill
    v = count_violations(U, [0.5, 0.5, -1.5], _limits())
    assert v == {"level": 0, "fill": 0, "slew": 3, "nonfinite": 0, "total": 3}
    # the same path from where it starts: the first sample is no slew
    assert count_violations(U, U[0], _limits())["slew"] == 2
    below = U.copy()
    below[2, 2] = -2.1
    assert count_violations(below, U[0], _limits())["level"] == 1
    # a NaN torque breaks no comparison, but it is a violation of its own and in the total
    broken = U.copy()
    broken[1, 2] = np.nan
    assert count_violations(broken, U[0], _limits()) == {"level": 0, "fill": 0, "slew": 2,
                                                         "nonfinite": 1, "total": 3}


def test_settling_counts_an_error_on_the_band_as_inside():
    # |z - ref| <= band is settled: the sample 0.5 m off with a 0.5 m band is inside
    t = np.arange(8.0)
    z = np.array([0.0, 0.0, 5.0, 9.0, 10.5, 10.25, 10.0, 10.0])
    assert settling_time(t, z, np.full(8, 10.0), 2.0, 0.5) == 2.0
    assert settling_time(t, z, np.full(8, 10.0), 2.0, 0.4) == 3.0


def _tracking_record(n=400):
    """A step of the reference at 100 s, followed within 20 s, then +-0.2 m about it."""
    t = TS * np.arange(n)
    ref = np.where(t >= 100.0, 44.0, 50.0)
    z = np.where(t >= 120.0, 44.0, 50.0) + np.where(t >= 120.0, 0.2, 0.0) * (-1.0) ** np.arange(n)
    ds = _record(n, z=z, z_ref=ref, B_f=np.full(n, 0.5), B_a=np.full(n, 0.5),
                 tau_em=np.full(n, -1.5), qp_solve_time=np.full(n, 1e-3),
                 psi=np.pi + np.radians(4.0) * np.ones(n), phi=np.radians(1.0) * np.ones(n))
    ds.attrs.update(u_prev0=[0.5, 0.5, -1.5], u_min=[0.0, 0.0, -2.0], u_max=[1.0, 1.0, -1.0],
                    du_max=[0.1, 0.1, 1.0], change_time_s=100.0)
    return ds


def test_tracking_metrics_of_a_step_followed_with_a_small_oscillation():
    ds = _tracking_record()
    m = tracking_metrics(ds, band_m=0.5, steady_window_s=200.0)
    # the last 200 s are +-0.2 m about the reference: the mean *absolute* error, not the mean
    assert m["steady_error_m"] == pytest.approx(0.2)
    assert m["max_depth_error_m"] == pytest.approx(6.0)
    assert m["settling_s"] == pytest.approx(20.0)          # inside the band from t = 120 s
    assert m["duration_s"] == pytest.approx(400 * TS)      # n samples of Ts each
    # the yaw (4 deg) is the largest angle; roll and pitch report roll's 1 deg alone
    assert m["max_abs_euler_deg"] == pytest.approx(4.0)
    assert m["max_abs_roll_pitch_deg"] == pytest.approx(1.0)
    assert m["max_abs_yaw_dev_deg"] == pytest.approx(4.0)
    assert m["violations"] == 0 and m["qp_solve_median_us"] == pytest.approx(1000.0)


def test_energy_metrics_keep_the_yaw_out_of_roll_and_pitch():
    n = 30
    ds = _record(n, P_gen=np.zeros(n), P_pump=np.zeros(n), z_ref=np.full(n, 50.0),
                 z_ref_shaped=np.full(n, 50.0), psi=np.pi + np.radians(5.0) * np.ones(n),
                 theta=np.radians(-2.0) * np.ones(n))
    m = energy_metrics(ds)
    assert m["max_abs_euler_deg"] == pytest.approx(5.0)
    assert m["max_abs_yaw_dev_deg"] == pytest.approx(5.0)
    assert m["max_abs_roll_pitch_deg"] == pytest.approx(2.0)


def test_a_run_without_a_shaped_reference_has_nan_error_to_it_and_no_warning():
    # a controller that records no shaped reference (examples/user_parts.py's PI): the figure is
    # NaN, and the study's stderr gets no "Mean of empty slice" RuntimeWarning
    import warnings

    n = 30
    ds = _record(n, P_gen=np.zeros(n), P_pump=np.zeros(n), z_ref=np.full(n, 50.0),
                 z_ref_shaped=np.full(n, np.nan))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = energy_metrics(ds)
    assert np.isnan(m["rms_error_to_shaped_reference_m"])
    assert m["rms_tracking_error_m"] == 0.0


def test_an_input_on_its_upper_level_or_within_the_tolerance_is_inside_and_fill_is_its_own():
    """An input on its upper level bound, or within 1e-6 of the bound's range above it (the QP's
    solution on a bound), breaks no level; a tank outside 0..1 breaks the fill range on either
    tank and either side, and a tank inside it but below a narrower level breaks the level only."""
    from mcttool.control.mpc import InputLimits

    # B_f's level 0.1-0.9 is narrower than its fill range; its tolerance is 1e-6 * 0.8 = 8e-7
    lim = InputLimits(np.array([0.1, 0.0, -2.0]), np.array([0.9, 1.0, -1.0]),
                      np.array([0.1, 0.1, 1.0]))

    def counts(u):
        U = np.array([u], dtype=float)
        return count_violations(U, U[0], lim)     # one sample, no slew

    assert counts([0.9, 0.5, -1.5])["level"] == 0             # on the upper bound
    assert counts([0.9 + 5e-7, 0.5, -1.5])["level"] == 0      # within the 8e-7 tolerance
    assert counts([0.9 + 2e-6, 0.5, -1.5])["level"] == 1      # past it
    assert counts([0.05, 0.5, -1.5]) == {"level": 1, "fill": 0, "slew": 0, "nonfinite": 0,
                                         "total": 1}
    # B_a below empty and above full: each one level and one fill violation
    assert counts([0.5, -0.05, -1.5]) == {"level": 1, "fill": 1, "slew": 0, "nonfinite": 0,
                                          "total": 2}
    assert counts([0.5, 1.05, -1.5]) == {"level": 1, "fill": 1, "slew": 0, "nonfinite": 0,
                                         "total": 2}


def test_settling_starts_at_the_change_and_a_run_that_never_leaves_the_band_is_settled_at_once():
    """A turbine off the new reference at the very sample of the change has not settled until
    the next sample it is back (1 s later here); one that never leaves the band settles in 0 s,
    a figure, not NaN (NaN is for a run that ends outside)."""
    t = np.arange(8.0)
    ref = np.full(8, 10.0)
    z = np.full(8, 10.0)
    z[2] = 0.0                                    # off by 10 m at the change, t = 2 s, only
    assert settling_time(t, z, ref, 2.0, 0.5) == 1.0
    assert settling_time(t, ref, ref, 2.0, 0.5) == 0.0


def test_tracking_metrics_of_a_descent_with_pitch_and_a_few_slow_or_missing_solves():
    """A 6 m descent the turbine starts 20 s late (it is 6 m *shallower* than the reference then)
    with a 3 deg pitch and a -1 deg roll; 8 of 398 QPs take 5 ms, the rest 1 ms, and 2 samples
    record no QP time: the median is 1 ms, the 99th percentile 5 ms (ranked 393.03 of 0..397
    among the finite times, all 5 ms from 390 on), both over the finite times only."""
    n = 400
    t = TS * np.arange(n)
    ref = np.where(t >= 100.0, 56.0, 50.0)
    z = np.where(t >= 120.0, 56.0, 50.0)
    solve = np.full(n, 1e-3)
    solve[[30, 60, 90, 150, 200, 250, 300, 350]] = 5e-3
    solve[[0, 399]] = np.nan
    ds = _record(n, z=z, z_ref=ref, B_f=np.full(n, 0.5), B_a=np.full(n, 0.5),
                 tau_em=np.full(n, -1.5), qp_solve_time=solve,
                 theta=np.radians(3.0) * np.ones(n), phi=-np.radians(1.0) * np.ones(n))
    ds.attrs.update(u_prev0=[0.5, 0.5, -1.5], u_min=[0.0, 0.0, -2.0], u_max=[1.0, 1.0, -1.0],
                    du_max=[0.1, 0.1, 1.0], change_time_s=100.0)
    m = tracking_metrics(ds, band_m=0.5, euler_limit_deg=6.0)
    assert m["max_depth_error_m"] == pytest.approx(6.0)    # |z - ref|, the error is negative
    assert m["min_depth_m"] == 50.0 and m["max_depth_m"] == 56.0
    assert m["settling_s"] == pytest.approx(20.0)
    assert m["max_abs_roll_pitch_deg"] == pytest.approx(3.0)   # the pitch, larger than the roll
    assert m["max_abs_euler_deg"] == pytest.approx(3.0) and m["euler_within_limit"]
    assert not tracking_metrics(ds, euler_limit_deg=2.9)["euler_within_limit"]
    # a largest angle on the limit is within it
    assert tracking_metrics(ds, euler_limit_deg=m["max_abs_euler_deg"])["euler_within_limit"]
    assert m["qp_solve_median_us"] == pytest.approx(1000.0)
    assert m["qp_solve_p99_us"] == pytest.approx(5000.0)


def test_yaw_to_inflow_of_a_heading_stored_wrapped_through_pi_is_how_far_it_turned():
    """The heading is stored wrapped to (-pi, pi]: a turbine swinging +-5 deg about pi with the
    turbulent inflow that it follows has no yaw to the inflow, not 360 deg at every crossing."""
    n = 60
    inflow = 0.4 + np.radians(5.0) * np.sin(2 * np.pi * np.arange(n) / 20.0)
    psi = np.angle(np.exp(1j * (np.pi + inflow - 0.4)))
    assert (psi < 0).any() and (psi > 0).any()
    ds = _record(n, chi_c=np.full(n, 0.4), chi_inflow=inflow, psi=psi)
    np.testing.assert_allclose(yaw_to_inflow_deg(ds), 0.0, atol=1e-9)


def test_a_current_and_a_heading_turning_through_pi_are_measured_by_how_far_they_turned():
    """``chi_c`` is stored wrapped to (-pi, pi] (FieldEnvironment): a current turning from
    170 deg to 190 deg off the mooring axis, followed exactly by the turbine, is no yaw
    deviation, not 360 deg after the crossing; nor is a heading whose first stored sample
    is wrapped to the other side of pi from the trim's."""
    n = 40
    turn = np.radians(170.0 + 20.0 * np.linspace(0.0, 1.0, n))
    chi = np.angle(np.exp(1j * turn))
    assert chi[0] > 0 > chi[-1]
    psi = np.angle(np.exp(1j * (np.pi + turn - turn[0])))
    ds = _record(n, chi_c=chi, psi=psi)
    np.testing.assert_allclose(euler_deviation_deg(ds)[2], 0.0, atol=1e-9)
    # a heading 2 deg past pi, stored as -178 deg, is 2 deg off the trim's pi
    start_wrapped = _record(n, psi=np.full(n, np.radians(-178.0)))
    np.testing.assert_allclose(euler_deviation_deg(start_wrapped)[2], 2.0, atol=1e-9)


def _lagged_heading(tau_s: float, n: int = 43200, seed: int = 3):
    """A run whose heading follows a random inflow direction through a first-order lag of
    ``tau_s`` (exact discrete filter at Ts), about a current 0.3 rad off the mooring axis."""
    from scipy import signal

    rng = np.random.default_rng(seed)
    # a red inflow (AR(1), 1000 s correlation) whose spectrum is flat below the lowest band,
    # so the segments' leakage does not bias it
    b = np.exp(-TS / 1000.0)
    chi = 0.3 + signal.lfilter([1 - b], [1, -b], rng.standard_normal(n)) * 0.5
    a = np.exp(-TS / tau_s)
    lagged = signal.lfilter([1 - a], [1, -a], chi - chi[0]) + chi[0]
    ds = _record(n, chi_c=np.full(n, 0.3), chi_inflow=chi, psi=np.pi + lagged - 0.3)
    return ds, a


def test_heading_response_recovers_a_first_order_lag():
    # H(f) = (1 - a) / (1 - a e^{-i w Ts}): averaged over each band with the input spectrum
    # as weight (what sum P_xy / sum P_xx estimates); coherence near 1 (no other input)
    from mcttool.sim.metrics import heading_response

    tau = 300.0
    ds, a = _lagged_heading(tau)
    rows = heading_response(ds)
    assert [r["period_s"] for r in rows] == [[2048.0, 4096.0], [1024.0, 2048.0], [512.0, 1024.0],
                                             [256.0, 512.0], [128.0, 256.0], [64.0, 128.0]]
    gains = [r["gain"] for r in rows]
    from scipy import signal
    f, pxx = signal.welch(ds["chi_inflow"].values, fs=1 / TS, nperseg=4096, detrend="linear")
    h = (1 - a) / (1 - a * np.exp(-2j * np.pi * f * TS))
    for r in rows:
        lo, hi = r["period_s"]
        band = (f >= 1 / hi) & (f < 1 / lo)
        expected = np.sum(h[band] * pxx[band]) / np.sum(pxx[band])
        assert r["gain"] == pytest.approx(abs(expected), rel=0.05), r
        assert r["phase_deg"] == pytest.approx(np.degrees(np.angle(expected)), abs=2.0), r
        assert r["coherence"] > 0.98, r
    assert gains == sorted(gains, reverse=True)                # a lag passes the slow turns
    # a turbine that faces the flow at once: gain 1, phase 0
    follow = ds.assign(psi=("time", np.pi + ds["chi_inflow"].values - 0.3))
    for r in heading_response(follow):
        assert r["gain"] == pytest.approx(1.0, abs=1e-9) and abs(r["phase_deg"]) < 1e-6


def test_heading_response_refuses_a_segment_longer_than_the_run():
    from mcttool.sim.metrics import heading_response

    ds, _ = _lagged_heading(300.0, n=1000)
    with pytest.raises(ValueError, match=r"segment_s = 8192.0 s must span 2..1000 samples"):
        heading_response(ds)
