"""Kronecker GP: exact against dense linear algebra, gradients, sampling, a small real fit."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from mcttool.ocean import CurrentField, synthetic_gulf_stream
from mcttool.ocean.gp import SpatioTemporalGP, gp_from_dict, gp_to_dict


@pytest.fixture(scope="module", params=["separable", "two_scale"])
def small(request):
    field = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=5)     # 96 x 9
    gp = SpatioTemporalGP(optimize=False, window_days=1, cg_tol_fit=1e-11,
                          kernel=request.param).fit(field)
    gp.log_theta = gp.log_theta + np.linspace(-0.2, 0.2, gp.log_theta.size)
    gp._sys_cache = {}
    return field, gp


def _dense(gp, t_a, t_b):
    """Dense joint covariance of f over (t_a x z) and (t_b x z), standardised units.

    Built from the kernels' definitions: the coherent term, plus for the two-scale kernel the
    local term with the turbulence's depth covariance.
    """
    import torch
    theta = torch.tensor(np.exp(gp.log_theta), dtype=torch.float64)
    lag = torch.tensor(np.abs(np.subtract.outer(t_a, t_b)))
    dz = torch.tensor(np.abs(np.subtract.outer(gp._z, gp._z)))
    with torch.no_grad():
        k = np.kron(gp._time_kernel(theta, lag).numpy(), gp._depth_kernel(theta, dz).numpy())
        if gp.settings.kernel == "two_scale":
            h = gp.hyperparameters()
            a = np.sqrt(3.0) * lag.numpy() / h["l_local_s"]
            k_loc = h["s_local"] ** 2 * (1 + a) * np.exp(-a)
            k = k + np.kron(k_loc, gp._noise_kernel(theta, dz).numpy())
    return k


def _noise(gp, n_t):
    """Dense covariance of eps (white in time, Omega in depth) over n_t times."""
    import torch
    theta = torch.tensor(np.exp(gp.log_theta), dtype=torch.float64)
    with torch.no_grad():
        om = gp._noise_kernel(theta, torch.tensor(np.abs(np.subtract.outer(gp._z, gp._z))))
    return np.kron(np.eye(n_t), om.numpy())


def test_likelihood_equals_dense_gaussian(small):
    field, gp = small
    ys = gp._train[1]
    nll, _ = gp._nll_and_grad(gp.log_theta, ys, [(0, 48), (48, 96)])
    t = np.arange(48) * gp._dt
    k = _dense(gp, t, t) + _noise(gp, 48)
    dense = -sum(multivariate_normal(np.zeros(k.shape[0]), k).logpdf(ys[a:b].reshape(-1))
                 for a, b in [(0, 48), (48, 96)])
    assert nll == pytest.approx(dense, rel=1e-10)


@pytest.mark.parametrize("missing", [0.0, 0.05])
def test_gradient_matches_finite_differences(small, missing):
    field, gp = small
    ys = gp._train[1].copy()
    ys[np.random.default_rng(1).random(ys.shape) < missing] = np.nan
    w = [(0, 48), (48, 96)]
    p = gp.log_theta
    _, g = gp._nll_and_grad(p, ys, w)
    fd = np.empty_like(p)
    for i in range(p.size):
        e = np.zeros_like(p)
        e[i] = 1e-6
        fd[i] = (gp._nll_and_grad(p + e, ys, w)[0] - gp._nll_and_grad(p - e, ys, w)[0]) / 2e-6
    np.testing.assert_allclose(g, fd, rtol=2e-3, atol=1e-3 * np.abs(fd).max())


def _dense_posterior(gp, t_win, yw, t_new):
    mask = np.isfinite(yw).reshape(-1)
    nv = gp._measurement_var()
    k_ww = (_dense(gp, t_win, t_win) + _noise(gp, t_win.size))[np.ix_(mask, mask)]
    k_sw = _dense(gp, t_new, t_win)[:, mask]
    k_ss = _dense(gp, t_new, t_new)
    mean = k_sw @ np.linalg.solve(k_ww, yw.reshape(-1)[mask])
    var = np.diag(k_ss - k_sw @ np.linalg.solve(k_ww, k_sw.T))
    shape = (t_new.size, gp._z.size)
    return mean.reshape(shape), var.reshape(shape), nv


def test_forecast_equals_dense_posterior_on_a_complete_window(small):
    field, gp = small
    t0 = field.times_s[70]
    fc = gp.forecast(t0, 6 * 3600.0, gp._z)
    t_win = field.times_s[71 - 48:71]
    yw = gp._train[1][71 - 48:71]
    mean, var, nv = _dense_posterior(gp, t_win, yw, fc.times_s)
    np.testing.assert_allclose(fc.mean, gp._mu + gp._sd * mean, atol=1e-9)
    np.testing.assert_allclose(fc.std, gp._sd * np.sqrt(var + nv), atol=1e-9)
    assert fc.std_exact and fc.times_s[0] == t0 and fc.times_s.size == 13


def test_missing_cells_are_conditioned_on_exactly_by_cg(small):
    field, gp = small
    sp = field.speed.copy()
    rng = np.random.default_rng(2)
    sp[rng.random(sp.shape) < 0.2] = np.nan
    obs = CurrentField.from_arrays(field.times, field.depths, sp)
    t0 = field.times_s[60]
    fc = gp.forecast(t0, 3 * 3600.0, gp._z, observed=obs)
    yw = gp._standardise(sp[61 - 48:61])
    mean, _, _ = _dense_posterior(gp, field.times_s[61 - 48:61], yw, fc.times_s)
    np.testing.assert_allclose(fc.mean, gp._mu + gp._sd * mean, atol=1e-6)
    assert not fc.std_exact and fc.n_conditioning == int(np.isfinite(yw).sum())


def test_samples_are_seeded_and_match_the_forecast(small):
    field, gp = small
    t0 = field.times_s[80]
    a = gp.sample_fields(t0, 4 * 3600.0, gp._z, n=300, seed=7)
    b = gp.sample_fields(t0, 4 * 3600.0, gp._z, n=300, seed=7)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (300, 9, 9)
    fc = gp.forecast(t0, 4 * 3600.0, gp._z, include_noise=False)
    se = fc.std / np.sqrt(300)
    assert np.all(np.abs(a.mean(0) - fc.mean) < 5 * se + 1e-9)
    np.testing.assert_allclose(a.std(0)[1:], fc.std[1:], rtol=0.25)


def test_save_load_roundtrip_gives_the_same_forecast(small):
    field, gp = small
    gp2 = gp_from_dict(gp_to_dict(gp), field)
    f1 = gp.forecast(field.times_s[50], 3600.0, [60.0, 120.0])
    f2 = gp2.forecast(field.times_s[50], 3600.0, [60.0, 120.0])
    np.testing.assert_allclose(f1.mean, f2.mean, atol=1e-12)
    np.testing.assert_allclose(f1.std, f2.std, atol=1e-12)


def test_errors_name_the_value(small):
    field, gp = small
    with pytest.raises(ValueError, match="depth 450 m is outside the modelled bins 0..400 m"):
        gp.forecast(field.times_s[50], 3600.0, [450.0])
    with pytest.raises(ValueError, match="t0_s .* outside"):
        gp.forecast(-10.0, 3600.0, [50.0])
    with pytest.raises(ValueError, match="horizon_s"):
        gp.forecast(field.times_s[50], 0.0, [50.0])
    with pytest.raises(RuntimeError, match="fit"):
        SpatioTemporalGP().forecast(0.0, 3600.0, [50.0])
    irregular = CurrentField.from_arrays(field.times[[0, 1, 3, 4, 5, 6, 7, 8, 9]], field.depths,
                                         field.speed[[0, 1, 3, 4, 5, 6, 7, 8, 9]])
    with pytest.raises(ValueError, match="regular grid"):
        SpatioTemporalGP().fit(irregular)


def test_fit_raises_likelihood_and_beats_persistence():
    field = synthetic_gulf_stream(days=8, dt=600, dz=50, seed=21)
    train = field.sel_time(0, 6 * 86400 - 1)
    gp0 = SpatioTemporalGP(optimize=False, window_days=2).fit(train)
    gp = SpatioTemporalGP(window_days=2, max_iter=40).fit(train)
    assert gp.fit_info["nll"] < gp0.fit_info["nll"] - 100
    err_gp, err_p, cover = [], [], []
    for h in range(0, 36, 6):
        t0 = 6 * 86400 + h * 3600.0
        fc = gp.forecast(t0, 12 * 3600.0, field.depths, observed=field)
        truth = np.stack([field.profile_at(t) for t in fc.times_s[1:]])
        err_gp.append(np.mean((truth - fc.mean[1:]) ** 2))
        err_p.append(np.mean((truth - field.profile_at(t0)) ** 2))
        cover.append(np.mean(np.abs(truth - fc.mean[1:]) <= 1.96 * fc.std[1:]))
    assert np.mean(err_gp) < np.mean(err_p)
    assert 0.85 < np.mean(cover) <= 1.0


def test_bins_without_data_are_left_out_and_named_in_errors():
    field = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=8)
    sp = field.speed.copy()
    sp[:, :2] = np.nan                       # 0 and 50 m: side-lobe contaminated everywhere
    sp[np.random.default_rng(3).random(sp.shape) < 0.03] = np.nan
    obs = CurrentField.from_arrays(field.times, field.depths, sp)
    gp = SpatioTemporalGP(window_days=1, max_iter=5).fit(obs)
    assert gp.fit_info["dropped_depths_m"] == [0.0, 50.0]
    assert gp.fit_info["n_missing"] > 0 and gp.fit_info["cg_iterations"] > 0
    fc = gp.forecast(obs.times_s[-1], 3600.0, [100.0, 400.0])
    assert np.all(np.isfinite(fc.mean)) and np.all(fc.std > 0)
    with pytest.raises(ValueError, match=r"depth 50 m is outside the modelled bins 100\.\.400 m "
                                         r"\(bins \[0\.0, 50\.0\] m had too little valid data\)"):
        gp.forecast(obs.times_s[-1], 3600.0, [50.0])


def test_missing_ensembles_are_removed_exactly(small):
    field, gp = small
    sp = field.speed.copy()
    gone = [40, 41, 55, 69]
    sp[gone] = np.nan                               # whole ensembles lost (e.g. instrument tilt)
    obs = CurrentField.from_arrays(field.times, field.depths, sp)
    t0 = field.times_s[70]
    fc = gp.forecast(t0, 3 * 3600.0, gp._z, observed=obs)
    rows = np.array([i for i in range(71 - 48, 71) if i not in gone])
    yw = gp._standardise(sp[rows])
    mean, var, nv = _dense_posterior(gp, field.times_s[rows], yw, fc.times_s)
    np.testing.assert_allclose(fc.mean, gp._mu + gp._sd * mean, atol=1e-9)
    np.testing.assert_allclose(fc.std, gp._sd * np.sqrt(var + nv), atol=1e-9)
    assert fc.std_exact                              # no scattered gaps left: exact std too
    ys = gp._standardise(sp)
    nll, _ = gp._nll_and_grad(gp.log_theta, ys, [(48, 96)])
    rows = np.array([i for i in range(48, 96) if i not in gone])
    t = field.times_s[rows]
    k = _dense(gp, t, t) + _noise(gp, rows.size)
    dense = -multivariate_normal(np.zeros(k.shape[0]), k).logpdf(ys[rows].reshape(-1))
    assert nll == pytest.approx(dense, rel=1e-10)


def test_forecast_refuses_a_gp_fitted_to_another_record_on_the_same_grid(small):
    field, gp = small
    other = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=6)    # same grid and dates
    t0 = field.times_s[50]
    with pytest.raises(ValueError, match="is not the record this GP was fitted on: .* of .* "
                                         "fingerprint cells differ by more than 0.001 m/s"):
        gp.forecast(t0, 3600.0, [60.0], observed=other)
    loaded = gp_from_dict(gp_to_dict(gp), other)              # what `ocean forecast` does
    with pytest.raises(ValueError, match="not the record this GP was fitted on"):
        loaded.forecast(t0, 3600.0, [60.0])
    with pytest.raises(ValueError, match="not the record this GP was fitted on"):
        gp.sample_fields(t0, 3600.0, [60.0], n=2, seed=0, observed=other)
    # The training record itself, its later part and a deliberate other record are accepted.
    gp_from_dict(gp_to_dict(gp), field).forecast(t0, 3600.0, [60.0])
    gp.forecast(t0 - 86400.0, 3600.0, [60.0], observed=field.sel_time(86400.0, 2 * 86400.0))
    fc = gp.forecast(t0, 3600.0, [60.0], observed=other, allow_other_field=True)
    assert np.all(np.isfinite(fc.mean))
    assert gp.fit_info["training_sha256"] == gp_to_dict(gp)["training_fingerprint"]["sha256"]


def test_fit_and_forecast_are_deterministic():
    field = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=9)
    runs = []
    for _ in range(2):
        gp = SpatioTemporalGP(window_days=1, max_iter=8, kernel="two_scale").fit(field)
        fc = gp.forecast(field.times_s[60], 6 * 3600.0, gp._z)
        runs.append((gp.log_theta, fc.mean, fc.std))
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)
