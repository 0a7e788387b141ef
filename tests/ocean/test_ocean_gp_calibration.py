"""The GP's predictive std on data drawn from a known Gaussian process.

Data drawn from the model's own prior must fall inside the 95 % intervals 95 % of the time
(the predictive variance holds every term the model has), and the window estimate of the
signal's variance factor must recover a known factor.
"""

import numpy as np
import pytest
import torch

from mcttool.ocean import CurrentField, synthetic_gulf_stream
from mcttool.ocean.gp import SpatioTemporalGP

N_WINDOW = 48          # samples in the 1-day conditioning window at 30-min steps
N_LEAD = 12            # 6 h of leads
N_DRAWS = 300


@pytest.fixture(scope="module")
def base():
    sg = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=5)     # 96 x 9
    # Halved and lifted (m/s) so that draws with 4 times the signal variance stay within the
    # plausible 0..5 m/s.
    field = CurrentField.from_arrays(sg.times, sg.depths, 0.5 * sg.speed + 1.5)
    return field, SpatioTemporalGP(optimize=False, window_days=1).fit(field)


def _joint_cov(gp, signal_factor):
    """Dense prior covariance (standardised) of the window and the leads, signal scaled."""
    t = np.arange(N_WINDOW + N_LEAD) * gp._dt
    theta = torch.tensor(np.exp(gp.log_theta), dtype=torch.float64)
    dz = torch.tensor(np.abs(np.subtract.outer(gp._z, gp._z)))
    with torch.no_grad():
        kt = gp._time_kernel(theta, torch.tensor(np.abs(np.subtract.outer(t, t)))).numpy()
        kz = gp._depth_kernel(theta, dz).numpy()
        omega = gp._noise_kernel(theta, dz).numpy()
    return signal_factor * np.kron(kt, kz) + np.kron(np.eye(t.size), omega)


def _draws(gp, signal_factor, seed):
    low = np.linalg.cholesky(_joint_cov(gp, signal_factor))
    g = np.random.default_rng(seed).standard_normal((N_DRAWS, low.shape[0]))
    return (g @ low.T).reshape(N_DRAWS, N_WINDOW + N_LEAD, gp._z.size)


def _score(gp, field, ys):
    """Coverage of the 95 % intervals over all draws and leads, and the median signal scale."""
    times = field.times[:N_WINDOW + N_LEAD]
    t0 = float(field.times_s[N_WINDOW - 1])
    inside, scales = [], []
    for y in ys:
        speed = gp._mu + gp._sd * y
        obs = CurrentField.from_arrays(times, gp._z, speed)
        fc = gp.forecast(t0, N_LEAD * gp._dt, gp._z, observed=obs, allow_other_field=True)
        truth = speed[N_WINDOW:]
        inside.append(np.abs(truth - fc.mean[1:]) <= 1.96 * fc.std[1:])
        scales.append(gp.signal_scale(t0, observed=obs, allow_other_field=True))
    return float(np.mean(inside)), float(np.median(scales))


def test_intervals_cover_95_percent_of_draws_from_the_model(base):
    field, gp = base
    coverage, scale = _score(gp, field, _draws(gp, 1.0, seed=11))
    assert 0.935 <= coverage <= 0.965
    assert 0.8 <= scale <= 1.25


def test_window_scale_recovers_a_known_signal_variance_and_restores_coverage(base):
    field, gp = base
    ys = _draws(gp, 4.0, seed=12)
    coverage, scale = _score(gp, field, ys)
    assert 3.2 <= scale <= 5.0
    assert coverage < 0.92                      # the fitted (stationary) variance is too small
    adaptive = SpatioTemporalGP(optimize=False, window_days=1, adapt_signal_scale=True)
    adaptive = adaptive.fit(field)
    np.testing.assert_allclose(adaptive.log_theta, gp.log_theta)
    coverage_adaptive, _ = _score(adaptive, field, ys)
    assert 0.93 <= coverage_adaptive <= 0.97


@pytest.mark.parametrize("kernel", ["separable", "two_scale"])
def test_adaptive_forecast_is_the_dense_posterior_with_the_scaled_signal(kernel):
    field = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=5)     # 96 x 9
    gp = SpatioTemporalGP(optimize=False, window_days=1, kernel=kernel,
                          adapt_signal_scale=True).fit(field)
    t0 = field.times_s[70]
    a = gp.signal_scale(t0)
    assert a != pytest.approx(1.0, abs=0.05)     # the test exercises a real scaling
    fc = gp.forecast(t0, 6 * 3600.0, gp._z)
    theta = torch.tensor(np.exp(gp.log_theta), dtype=torch.float64)
    t_win, t_new = field.times_s[71 - N_WINDOW:71], fc.times_s
    dz = torch.tensor(np.abs(np.subtract.outer(gp._z, gp._z)))

    def signal(t_a, t_b):
        lag = torch.tensor(np.abs(np.subtract.outer(t_a, t_b)))
        with torch.no_grad():
            k = a * np.kron(gp._time_kernel(theta, lag).numpy(),
                            gp._depth_kernel(theta, dz).numpy())
            if kernel == "two_scale":
                k = k + np.kron(gp._local_kernel(theta, lag).numpy(),
                                gp._noise_kernel(theta, dz).numpy())
        return k

    with torch.no_grad():
        omega = gp._noise_kernel(theta, dz).numpy()
    k_ww = signal(t_win, t_win) + np.kron(np.eye(t_win.size), omega)
    k_sw = signal(t_new, t_win)
    y = gp._train[1][71 - N_WINDOW:71].reshape(-1)
    mean = (k_sw @ np.linalg.solve(k_ww, y)).reshape(t_new.size, -1)
    var = np.diag(signal(t_new, t_new) - k_sw @ np.linalg.solve(k_ww, k_sw.T))
    var = var.reshape(t_new.size, -1) + gp._measurement_var()
    np.testing.assert_allclose(fc.mean, gp._mu + gp._sd * mean, atol=1e-9)
    np.testing.assert_allclose(fc.std, gp._sd * np.sqrt(var), atol=1e-9)
