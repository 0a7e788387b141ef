"""Deterministic quantiles of the speed |(u, v)| of two independent Gaussian components
(mcttool.ocean.gp_components.speed_quantiles): exact cases (Rice, one std zero, no std), the
normal limit far from slack water, many seeded draws, the accuracy study's criterion, and the C
kernel against its numpy twin."""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from scipy.optimize import brentq
from scipy.special import ndtri

from mcttool.ocean import gp_components as gc
from mcttool.ocean.gp_components import ComponentForecast, combine_components, speed_quantiles
from speed_cases import SLACK_TO_STRONG

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import speed_quantile_accuracy as study  # noqa: E402

PROBS = (0.025, 0.5, 0.975)


def test_equal_stds_give_the_rice_quantiles():
    sigma = 0.2
    nu = np.array([0.0, 0.002, 0.02, 0.1, 0.2, 0.5, 1.0, 2.0, 4.0, 20.0])   # 0..100 sigma
    angle = np.radians([0.0, 10.0, 45.0, 80.0, 90.0, 135.0, 200.0, 300.0, 359.0, 30.0])
    q = speed_quantiles(nu * np.sin(angle), sigma, nu * np.cos(angle), sigma, PROBS)
    rice = stats.rice(nu / sigma, scale=sigma)
    _, std, _, _ = combine_components(nu, sigma, 0.0, sigma)   # scipy's rice.std() is nan at 100
    for k, p in enumerate(PROBS):
        assert np.max(np.abs(q[k] - rice.ppf(p)) / std) < 1e-4


def test_far_from_slack_the_quantiles_are_those_of_the_along_flow_normal():
    # |m| = 1000 along-flow stds: S = sqrt((m + a)^2 + c^2) ~ m + a + c^2 / (2 m), whose shift
    # c^2 / (2 m) is ~1e-4 of the along-flow std a here: 1e-3 of it is the tolerance.
    along, m = 0.1, 100.0
    cases = [(m, along, 0.0, 0.05),                 # east flow, a smaller cross-flow std
             (0.0, 0.05, -m, along),                # south flow
             (m * np.sin(0.6), along, m * np.cos(0.6), along),      # isotropic, any direction
             (-m * np.sin(2.1), along, m * np.cos(2.1), along)]
    for case in cases:
        q = speed_quantiles(*case, (0.025, 0.975))
        np.testing.assert_allclose(q, [m - 1.959964 * along, m + 1.959964 * along],
                                   rtol=0.0, atol=1e-3 * along)


@pytest.mark.parametrize("m, sigma, c", [(0.0, 0.3, 0.5), (0.2, 0.3, 0.0), (1.0, 0.1, 0.3),
                                         (-0.4, 0.25, 1.2), (0.05, 0.3, 0.01)])
def test_one_known_component_gives_the_folded_normal_exactly(m, sigma, c):
    # v = c surely: S^2 = u^2 + c^2 with |u| folded normal, so s_p = sqrt(c^2 + t_p^2) with
    # t_p the folded normal's quantile, P(|u| <= t_p) = p, solved here to 1e-15.
    t = np.array([brentq(lambda x, p=p: stats.norm.cdf(x, m, sigma) - stats.norm.cdf(-x, m, sigma) - p,
                0.0, abs(m) + 10 * sigma, xtol=1e-15, rtol=1e-15) for p in PROBS])
    expected = np.sqrt(c * c + t * t)
    np.testing.assert_allclose(speed_quantiles(m, sigma, c, 0.0, PROBS), expected, rtol=1e-12)
    # the same with the roles of east and north exchanged
    np.testing.assert_allclose(speed_quantiles(c, 0.0, m, sigma, PROBS), expected, rtol=1e-12)


def test_a_cell_without_a_mean_gives_nan_and_leaves_the_others_alone():
    q = speed_quantiles([0.0, np.nan, 1.0], 0.2, [0.0, 0.0, np.inf], 0.2)
    assert np.all(np.isnan(q[:, 1:])) and np.all(np.isfinite(q[:, 0]))
    np.testing.assert_array_equal(q[:, 0], speed_quantiles(0.0, 0.2, 0.0, 0.2))


def test_known_velocity_gives_its_speed():
    q = speed_quantiles([0.0, 3.0, -0.5], 0.0, [0.0, 4.0, 0.0], 0.0, (0.001, 0.5, 0.999))
    np.testing.assert_array_equal(q, [[0.0, 5.0, 0.5]] * 3)


@pytest.mark.parametrize("case", [
    *SLACK_TO_STRONG,
    (0.0, 0.3, 1.0, 0.01),          # the along-flow std 1/30 of the cross-flow one
])
def test_agrees_with_many_seeded_draws(case):
    # Distribution-free: the p-quantile lies between the draws' order statistics
    # n p -+ 4 sqrt(n p (1 - p)) but for a ~6e-5 chance each.
    n = 200_000
    mu, su, mv, sv = case
    rng = np.random.default_rng(23)
    speed = np.sort(np.hypot(mu + su * rng.standard_normal(n), mv + sv * rng.standard_normal(n)))
    q = speed_quantiles(*case, PROBS)
    for k, p in enumerate(PROBS):
        half = 4.0 * np.sqrt(n * p * (1 - p))
        lo, hi = speed[int(n * p - half)], speed[int(n * p + half)]
        assert lo <= q[k] <= hi, (p, lo, q[k], hi)


def test_quantiles_increase_with_the_probability():
    probs = np.linspace(0.001, 0.999, 41)
    mu, su, mv, sv = (np.array(x) for x in ([0.0, 0.05, 1.0, 0.3, 20.0],
                                             [0.3, 0.3, 0.1, 1.0, 1.0],
                                             [0.0, 0.0, 0.5, 0.0, 0.0],
                                             [0.3, 0.01, 0.1, 0.01, 0.05]))
    q = speed_quantiles(mu, su, mv, sv, probs)
    assert q.shape == (41, 5)
    assert np.all(np.diff(q, axis=0) > 0.0)
    assert np.all(q > 0.0)


def test_shapes_broadcast():
    q = speed_quantiles(np.zeros((3, 1)), 0.1, np.linspace(0.0, 1.0, 4), np.full((1, 4), 0.2))
    assert q.shape == (2, 3, 4)
    assert np.all(q[0] < q[1])
    # a scalar cell and one probability; each root is solved on its own
    one = speed_quantiles(0.0, 0.1, 1.0, 0.2, 0.975)
    assert one.shape == (1,)
    assert one[0] == q[1, 0, 3]


@pytest.mark.parametrize("kwargs, message", [
    ({"probs": (0.025, 1.0)}, "probability 1 must be within"),
    ({"probs": (0.0,)}, "probability 0 must be within"),
    ({"probs": ()}, "must be a non-empty sequence"),
    ({"east_std": -0.1}, "east_std -0.1 m/s must be finite and >= 0"),
    ({"north_std": np.nan}, "north_std nan m/s must be finite and >= 0"),
])
def test_bad_input_is_refused_with_the_value(kwargs, message):
    args = {"east_mean": 0.0, "east_std": 0.1, "north_mean": 1.0, "north_std": 0.1}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        speed_quantiles(**args)


def test_meets_the_studys_criterion_on_part_of_its_grid():
    """The module docstring's criterion (1e-4 of the speed std) on every third cell of the
    study's grid, against its converged reference."""
    mu, su, mv, sv = (a[::3] for a in study.grid())
    _, sd, _, _ = combine_components(mu, su, mv, sv)
    for p in (0.025, 0.975):
        ref = study.reference_quantiles(mu, su, mv, sv, p)
        q = speed_quantiles(mu, su, mv, sv, p)[0]
        assert np.max(np.abs(q - ref) / sd) < 1e-4


def test_reference_matches_mpmath():
    pytest.importorskip("mpmath")
    case = (0.3, 1.0, 0.8, 0.05)
    for p in (0.025, 0.975):
        s = study.reference_quantiles(*(np.array([x]) for x in case), p)[0]
        assert study.mpmath_cdf(*case, s) == pytest.approx(p, abs=1e-12)


def test_the_c_kernel_and_its_numpy_twin_agree():
    if gc.quantile_library() is None:
        pytest.skip("no C compiler: only the numpy twin runs")
    mu, su, mv, sv = study.grid()
    mu, su, mv, sv = (np.concatenate([a, b]) for a, b in zip(
        (mu, su, mv, sv), ([0.0, 0.4, 0.0], [0.0, 0.2, 0.3], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0])))
    roots = [np.ascontiguousarray(np.tile(a, 2)) for a in (mu, su, mv, sv)]
    p = np.repeat([0.025, 0.975], mu.size)
    native, n_evals = gc._solve_quantiles(*roots, p, ndtri(p))
    twin, t_evals = gc._solve_quantiles(*roots, p, ndtri(p), native=False)
    scale = np.hypot(roots[1], roots[3]) + 1e-300
    assert np.max(np.abs(native - twin) / scale) < 1e-10
    np.testing.assert_array_equal(n_evals, t_evals)


def test_numpy_twin_runs_when_asked(monkeypatch):
    monkeypatch.setenv("MCTTOOL_SPEED_KERNEL", "numpy")
    gc.quantile_library.cache_clear()
    try:
        assert gc.quantile_library() is None
        q = speed_quantiles(0.0, 0.2, 0.0, 0.2, PROBS)
    finally:
        gc.quantile_library.cache_clear()
    np.testing.assert_allclose(q, stats.rayleigh.ppf(PROBS, scale=0.2), rtol=1e-6)


def test_forecast_interval_is_the_cells_quantiles():
    shape = (4, 3)
    rng = np.random.default_rng(5)
    em, nm = rng.normal(0.0, 1.0, shape), rng.normal(0.0, 1.0, shape)
    es, ns = rng.uniform(0.05, 0.3, shape), rng.uniform(0.05, 0.3, shape)
    speed, std, direction, spread = combine_components(em, es, nm, ns)
    fc = ComponentForecast(times_s=np.arange(4.0), depths=np.arange(3.0), mean=speed, std=std,
                           east_mean=em, east_std=es, north_mean=nm, north_std=ns,
                           direction_deg=direction, direction_std_deg=spread, t0_s=0.0,
                           n_conditioning=0, std_exact=True)
    lo, hi = fc.speed_interval()
    np.testing.assert_array_equal(np.stack([lo, hi]), speed_quantiles(em, es, nm, ns))
    assert lo.shape == shape and np.all(lo < speed) and np.all(speed < hi)
