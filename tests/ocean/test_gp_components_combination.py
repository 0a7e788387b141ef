"""The speed/direction combination of two independent Gaussian components
(mcttool.ocean.gp_components.combine_components): exact in the Rice case and in its second
moment, converged, and in agreement with many seeded draws at slack water and far from it."""

import numpy as np
import pytest
from scipy import stats
from scipy.special import ive

from mcttool.ocean.gp_components import _LaplaceRule, _combine, combine_components
from speed_cases import SLACK_TO_STRONG

# A rule with four times the shipped one's step density over a wider range (tau from 1e-18 to
# 1e18): converged to ~1e-10 of the speed std (checked against the 40-digit values below).
FINE = _LaplaceRule(step=0.04, y_min=-4.4, y_max=4.4)

# 40-digit values of E S, std S and the circular std (rad) for (m_u, s_u, m_v, s_v), made by
# _mpmath_values (test_mpmath_values_reproduce): near slack water with very unequal stds, a
# moderate and a strong flow along the better-known component, a strong flow along the less
# certain one (a small cross-flow std: the hardest direction spread) and a very strong flow.
MPMATH = {
    (0.0, 1.0, 0.01, 0.001): (0.7981199345569975, 0.602582417651506, 2.5114156493313318),
    (0.0, 1.0, 1.0, 0.05): (1.3548122713955548, 0.40863640228939196, 0.6880675359508386),
    (0.0, 1.0, 30.0, 0.05): (30.016652862238573, 0.05523538598546054, 0.03329658414933708),
    (30.0, 1.0, 0.0, 0.05): (30.00004171303076, 0.9999986082062579, 0.0016694529844724802),
    (0.0, 1.0, 1e4, 0.3): (10000.00005, 0.3000000068333594, 9.999999913500082e-05),
}


def _mpmath_values(mu, su, mv, sv):
    """E S, std S and the circular std (rad) with mpmath at 40 digits, from the Laplace
    integrals of S and 1/S in tau = q t (module docstring) taken as they stand: 1 - M in the
    speed's, M / (1 + 2 tau a) in the unit vector's, split where their scales change."""
    mp = pytest.importorskip("mpmath")
    with mp.workdps(40):
        mu, su, mv, sv = (mp.mpf(x) for x in (mu, su, mv, sv))
        q = mu * mu + su * su + mv * mv + sv * sv
        a_u, a_v, b_u, b_v = su * su / q, sv * sv / q, mu * mu / q, mv * mv / q

        def log_m(t):
            return (-(mp.log1p(2 * t * a_u) + mp.log1p(2 * t * a_v)) / 2
                    - t * (b_u / (1 + 2 * t * a_u) + b_v / (1 + 2 * t * a_v)))

        ends = [mp.mpf(0), mp.mpf(1)] + [1 / (2 * a) for a in (a_u, a_v) if a > 0] + [
            1 / b for b in (b_u, b_v) if b > 0]
        ends = sorted(set(ends)) + [mp.inf]
        mean = mp.sqrt(q) * mp.quad(lambda t: -mp.expm1(log_m(t)) * t ** mp.mpf(-1.5),
                                    ends) / (2 * mp.sqrt(mp.pi))
        unit = [m / mp.sqrt(q) * mp.quad(lambda t: mp.exp(log_m(t)) * t ** mp.mpf(-0.5)
                                         / (1 + 2 * t * a), ends) / mp.sqrt(mp.pi)
                for m, a in ((mu, a_u), (mv, a_v))]
        return (float(mean), float(mp.sqrt(q - mean * mean)),
                float(mp.sqrt(-mp.log(unit[0] ** 2 + unit[1] ** 2))))


def _grid():
    """(m_u, s_u, m_v, s_v): s_v / s_u from 1 to 0, |m| / s_u from 0 to 1e4, five directions."""
    rows = []
    for ratio in (1.0, 0.5, 0.3, 0.1, 0.05, 0.02, 0.01, 1e-3, 0.0):
        for k in (0.0, 1e-3, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0,
                  20.0, 30.0, 100.0, 1e3, 1e4):
            for angle in np.radians([0.0, 20.0, 45.0, 70.0, 90.0]):
                rows.append((k * np.sin(angle), 1.0, k * np.cos(angle), ratio))
    return np.array(rows).T


def test_equal_stds_give_the_rice_distribution_and_the_projected_normal_spread():
    sigma = 0.2
    nu = np.array([0.0, 0.002, 0.02, 0.1, 0.2, 0.5, 1.0, 2.0, 4.0])        # m/s, 0..20 sigma
    angle = np.radians([0.0, 10.0, 45.0, 80.0, 90.0, 135.0, 200.0, 300.0, 359.0])
    mean, std, direction, spread = combine_components(nu * np.sin(angle), sigma,
                                                      nu * np.cos(angle), sigma)
    rice = stats.rice(nu / sigma, scale=sigma)
    np.testing.assert_allclose(mean, rice.mean(), rtol=0.0, atol=1e-6 * sigma)
    np.testing.assert_allclose(std, rice.std(), rtol=1e-6)
    np.testing.assert_allclose(direction[1:], np.degrees(angle[1:]))
    # The projected normal with isotropic covariance: the mean unit vector has length
    # R = sqrt(pi / 8) rho exp(-rho^2 / 4) (I_0 + I_1)(rho^2 / 4), rho = |m| / sigma.
    rho = nu[1:] / sigma
    r = np.sqrt(np.pi / 8) * rho * (ive(0, rho ** 2 / 4) + ive(1, rho ** 2 / 4))
    np.testing.assert_allclose(spread[1:], np.degrees(np.sqrt(-2 * np.log(r))), rtol=1e-5)
    # at exact slack water R = 0: the spread is that of R at its floor 1e-12
    assert spread[0] == pytest.approx(np.degrees(np.sqrt(-2 * np.log(1e-12))))


def test_second_moment_is_exact():
    mu, su, mv, sv = _grid()
    mean, std, _, _ = combine_components(mu, su, mv, sv)
    np.testing.assert_allclose(mean ** 2 + std ** 2, mu ** 2 + su ** 2 + mv ** 2 + sv ** 2,
                               rtol=1e-13)
    assert np.all(mean >= np.hypot(mu, mv) - 1e-7 * std)          # E|X| >= |E X|


def test_fine_rule_matches_40_digit_values():
    cases = np.array(list(MPMATH)).T
    ref = np.array(list(MPMATH.values())).T
    mean, std, spread = _combine(*cases, FINE)
    assert np.max(np.abs(mean - ref[0]) / ref[1]) < 1e-10
    np.testing.assert_allclose(std, ref[1], rtol=1e-10)
    np.testing.assert_allclose(np.radians(spread), ref[2], rtol=1e-7)


@pytest.mark.slow   # mpmath quadratures at 40 digits, ~10 s
def test_mpmath_values_reproduce():
    for case, values in MPMATH.items():
        np.testing.assert_allclose(_mpmath_values(*case), values, rtol=1e-12)


def test_shipped_rule_is_converged_over_the_grid():
    """The accuracy the module docstring states, against the converged rule."""
    cases = _grid()
    mean, std, spread = _combine(*cases)
    f_mean, f_std, f_spread = _combine(*cases, FINE)
    assert np.max(np.abs(mean - f_mean) / f_std) < 1e-7
    assert np.max(np.abs(std - f_std) / f_std) < 1e-7
    # the spread relative to itself (down to 1e-5 degrees: double precision resolves 1 - R^2
    # to ~1e-16, a spread of ~1e-6 degrees) where s_v / s_u >= 0.01, and in degrees anywhere
    error = np.abs(spread - f_spread)
    ratio = cases[3] / cases[1]
    assert np.max((error / np.maximum(f_spread, 1e-5))[ratio >= 0.01]) < 1e-3
    assert np.max(error) < 0.1


@pytest.mark.parametrize("case", SLACK_TO_STRONG)
def test_agrees_with_many_seeded_draws(case):
    n = 200_000
    mu, su, mv, sv = case
    rng = np.random.default_rng(17)
    u = mu + su * rng.standard_normal(n)
    v = mv + sv * rng.standard_normal(n)
    speed = np.sqrt(u * u + v * v)
    e = np.stack([u, v]) / speed
    r_vec = e.mean(axis=1)
    r = np.hypot(*r_vec)
    mean, std, direction, spread = (float(x) for x in combine_components(*case))
    # within 5 standard errors of the sample's estimates (delta method for std and spread)
    assert abs(mean - speed.mean()) < 5 * speed.std() / np.sqrt(n)
    se_std = np.std((speed - speed.mean()) ** 2) / (2 * speed.std() * np.sqrt(n))
    assert abs(std - speed.std()) < 5 * se_std
    if mu == mv == 0.0:
        # R = 0: the sample's mean unit vector is noise of std 1 / sqrt(2 n) per component
        assert r < 5 / np.sqrt(n)
        assert spread == pytest.approx(np.degrees(np.sqrt(-2 * np.log(1e-12))))
        return
    se_r = np.std(r_vec @ e / r) / np.sqrt(n)
    spread_draws = np.degrees(np.sqrt(-2 * np.log(r)))
    assert abs(spread - spread_draws) < 5 * np.degrees(se_r / (r * np.radians(spread_draws)))
    assert direction == pytest.approx(np.degrees(np.arctan2(mu, mv)) % 360.0)


def test_degenerate_cells_broadcasting_and_chunks():
    # u = v = 0 surely; a component known exactly; NaN stays in its own cell
    mean, std, direction, spread = combine_components(
        np.array([0.0, 1.5, np.nan, 0.4]), np.array([0.0, 0.0, 0.1, 0.1]),
        np.array([0.0, -1.5, 0.3, 0.0]), np.array([0.0, 0.0, 0.1, 0.0]))
    np.testing.assert_allclose(mean[[0, 1]], [0.0, 1.5 * np.sqrt(2)])
    np.testing.assert_array_equal(std[[0, 1]], [0.0, 0.0])
    np.testing.assert_array_equal(spread[[0, 1]], [0.0, 0.0])
    assert direction[1] == pytest.approx(135.0)
    assert np.isnan(mean[2]) and np.isnan(std[2]) and np.isnan(spread[2])
    assert np.isfinite(mean[3]) and np.isfinite(spread[3])
    # scalars broadcast against arrays; cells spanning several chunks give the per-cell values
    rng = np.random.default_rng(3)
    mu, mv = rng.normal(0.0, 1.0, (2, 300, 7))
    su = np.abs(rng.normal(0.1, 0.05, (300, 7)))
    out = combine_components(mu, su, mv, 0.08)
    assert all(o.shape == (300, 7) for o in out)
    for i, j in [(0, 0), (150, 3), (299, 6)]:
        one = combine_components(mu[i, j], su[i, j], mv[i, j], 0.08)
        np.testing.assert_allclose([o[i, j] for o in out], [float(x) for x in one],
                                   rtol=1e-14)
