"""Kalman estimator: steady gain against the discrete Riccati equation, convergence on an exact
linear plant, missing/NaN samples, range and innovation rejection, observability check."""

import numpy as np
import pytest
import scipy.linalg

from mcttool.control.linear_plant import LinearPlant
from mcttool.estimation.kalman import (DisturbanceModel, EstimatorSettings, KalmanEstimator,
                                       mct_disturbance_model)
from mcttool.estimation.sensors import SensorSuite, mct_sensor_suite, state_sensor
from mcttool.states import IDX

TS = 2.0


def make_est(model, sysd, sensors=None, disturbance=None):
    est = KalmanEstimator(sysd, sensors or mct_sensor_suite(),
                          EstimatorSettings(tuple(model.x_eq), tuple(model.u_eq)), disturbance)
    return est.setup(model.x_eq)


def test_covariance_converges_to_the_riccati_solution(model, sysd):
    sensors = mct_sensor_suite(acoustic_period=1)         # time-invariant sensor set
    est = make_est(model, sysd, sensors)
    y_eq = sensors.h(model.x_eq)
    for _ in range(4000):
        est.make_step(y_eq, model.u_eq)
    kf = est.kf
    # prior covariance of the filter = DARE solution of the augmented model (filter form)
    P_dare = scipy.linalg.solve_discrete_are(kf.F.T, kf.H.T, kf.Q, kf.R)
    P_prior = kf.F @ kf.P @ kf.F.T + kf.Q
    np.testing.assert_allclose(P_prior, P_dare, rtol=1e-5, atol=1e-12)


def test_estimate_converges_on_an_exact_linear_plant(model, sysd):
    plant = LinearPlant.from_model(model)
    est = make_est(model, sysd)
    rng = np.random.default_rng(3)
    x = model.x_eq.copy()
    x[IDX["z"]] += 3.0                                     # the filter starts 3 m off
    u = model.u_eq + np.array([0.01, 0.01, 0.0])
    errs = []
    for k in range(300):
        y = est.sensors.measure(x, k, rng)
        x_hat = est.make_step(y, None if k == 0 else u)
        errs.append(x_hat[IDX["z"]] - x[IDX["z"]])
        x = plant.step(x, u, model.e_eq, TS)
    errs = np.abs(errs)
    assert errs[-100:].max() < 0.1                        # pressure gauge sigma 0.05 m
    assert est.counters.missing == 0 and est.counters.predict_only == 0


def test_unmodelled_buoyancy_is_taken_up_by_the_disturbance_state(model, sysd):
    plant = LinearPlant.from_model(model)
    est = make_est(model, sysd)
    rng = np.random.default_rng(4)
    x = model.x_eq.copy()
    bias = 0.02                                  # the plant's tanks hold 0.02 more air
    for k in range(1500):
        y = est.sensors.measure(x, k, rng)
        est.make_step(y, None if k == 0 else model.u_eq)
        x = plant.step(x, model.u_eq + np.array([bias, bias, 0.0]), model.e_eq, TS)
    assert est.d_hat[0] == pytest.approx(bias, abs=0.004)
    assert abs(est.x_hat[IDX["z"]] - x[IDX["z"]]) < 0.1


def test_nan_and_missing_samples_are_predict_only_and_counted(model, sysd):
    est = make_est(model, sysd)
    n = len(est.sensors)
    y = est.sensors.h(model.x_eq)
    est.make_step(y)
    x_pred = est.kf.F[:13, :13] @ (est.x_hat - model.x_eq) + model.x_eq
    est.make_step(np.full(n, np.nan), model.u_eq)
    assert est.counters.predict_only == 1
    np.testing.assert_allclose(est.x_hat, x_pred, atol=1e-12)
    y2 = y.copy()
    y2[est.sensors.names.index("pressure_depth")] = np.nan
    est.make_step(y2, model.u_eq)                          # sample 2: acoustic not scheduled
    # the all-NaN sample 1 misses the 8 every-sample channels (the acoustic fix is not due)
    assert est.counters.by_channel["pressure_depth"]["missing"] == 2
    assert est.counters.by_channel["acoustic_z"]["missing"] == 0
    assert est.counters.missing == 8 + 1 and est.counters.predict_only == 1
    with pytest.raises(ValueError, match="shape"):
        est.make_step(np.zeros(n + 1), model.u_eq)


def test_out_of_range_and_gated_measurements_are_rejected_and_counted(model, sysd):
    est = make_est(model, sysd)
    y = est.sensors.h(model.x_eq)
    est.make_step(y)
    i_p = est.sensors.names.index("pressure_depth")
    bad = y.copy()
    bad[i_p] = -5.0                                        # above the sea surface: impossible
    x_before = est.x_hat.copy()
    est.make_step(bad, model.u_eq)
    assert est.counters.out_of_range == 1
    spike = y.copy()
    spike[i_p] = y[i_p] + 40.0                             # 40 m jump in 2 s: gated
    est.make_step(spike, model.u_eq)
    assert est.counters.gated == 1
    assert abs(est.x_hat[IDX["z"]] - x_before[IDX["z"]]) < 0.05


def test_unobservable_disturbance_model_is_refused(model, sysd):
    sensors = SensorSuite([state_sensor("depth", "z", "m", 0.05)])
    dist = DisturbanceModel((tuple(np.zeros(13)),), (1e-3,), ("depth",), (1e-3,))
    with pytest.raises(ValueError, match="not observable"):
        make_est(model, sysd, sensors, dist)


def test_default_disturbance_model_is_square_on_the_steady_channels(model, sysd):
    d = mct_disturbance_model(np.asarray(sysd.B))
    assert d.n == 7
    assert "pressure_depth" not in d.output_channels


def test_schedule_repeats_over_the_periods_cycle():
    suite = SensorSuite([state_sensor("a", "z", "m", 1.0, period=1),
                         state_sensor("b", "z", "m", 1.0, period=3),
                         state_sensor("c", "z", "m", 1.0, period=5)])
    for k in range(0, 61):
        expected = np.array([True, k % 3 == 0, k % 5 == 0])
        mask = suite.scheduled(k)
        assert np.array_equal(mask, expected), k
        assert not mask.flags.writeable        # the kept pattern cannot be changed by a caller


def test_the_channel_screen_decides_as_the_array_rules(model, sysd):
    """The per-channel screen in scalars uses, misses, rejects and gates exactly the channels
    the array rules do: NaN and inf readings (scheduled or not), readings at and just beyond a
    valid range, innovations at and just beyond a gate, and NaN innovations (not gated)."""
    est = make_est(model, sysd)
    s = est.sensors
    n = len(s)
    rng = np.random.default_rng(7)
    y0 = s.h(model.x_eq)
    lo, hi, lim = s.lo, s.hi, s.innovation_limit
    seen = set()
    for k in range(600):
        y = y0 + s.sigma * rng.standard_normal(n)
        innov = 0.1 * lim * rng.standard_normal(n)
        for i in range(n):
            case = rng.integers(0, 9)
            if case == 1:
                y[i] = np.nan
            elif case == 2:
                y[i] = rng.choice([np.inf, -np.inf])
            elif case == 3 and np.isfinite(lo[i]):
                y[i] = lo[i] if rng.random() < 0.5 else np.nextafter(lo[i], -np.inf)
            elif case == 4 and np.isfinite(hi[i]):
                y[i] = hi[i] if rng.random() < 0.5 else np.nextafter(hi[i], np.inf)
            elif case == 5:
                innov[i] = rng.choice([-1, 1]) * lim[i]
            elif case == 6:
                innov[i] = rng.choice([-1, 1]) * np.nextafter(lim[i], np.inf)
            elif case == 7:
                innov[i] = np.nan
        due = s.scheduled(k)
        use, faults = est._screen(y, innov, due)
        present = np.isfinite(y)
        in_range = (y >= lo) & (y <= hi)
        gated = present & in_range & (np.abs(innov) > lim)
        expected = {(int(i), key) for mask, key in ((due & ~present, "missing"),
                                                    (present & ~in_range, "out_of_range"),
                                                    (gated, "gated"))
                    for i in np.flatnonzero(mask)}
        assert use == tuple((present & in_range & ~gated).tolist()), k
        assert sorted(faults) == sorted(expected), k
        seen.update(key for _, key in faults)
    assert seen == {"missing", "out_of_range", "gated"}     # every fault met


def test_a_pattern_of_channels_keeps_its_own_rows(model, sysd):
    """The rows kept per channel pattern are those of the pattern (two patterns, two blocks),
    and a new H or R gives new rows."""
    est = make_est(model, sysd)
    n = len(est.sensors)
    a = tuple(i % 2 == 0 for i in range(n))
    b = tuple(i % 3 != 0 for i in range(n))
    for use in (a, b, a):
        mask, H, R = est._rows_of(use)
        np.testing.assert_array_equal(mask, np.array(use))
        np.testing.assert_array_equal(H, est.kf.H[np.array(use)])
        np.testing.assert_array_equal(R, est.kf.R[np.ix_(np.array(use), np.array(use))])
    est.kf.H = 2.0 * est.kf.H
    _, H, _ = est._rows_of(a)
    np.testing.assert_array_equal(H, est.kf.H[np.array(a)])
