"""benchmarks/bench_gp.py --kernel components: the two-component GP ('gp_uv') scored on the
speed GP's held-out origins, cells and truth, with a speed interval from the deterministic
quantiles or from per-cell draws."""

import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import bench_gp  # noqa: E402


def test_speed_interval_matches_the_rayleigh_quantiles():
    # Zero-mean components of equal std sigma: the speed is Rayleigh(sigma), whose quantile
    # p is sigma sqrt(-2 ln(1 - p)).
    sigma = 0.3
    shape = (3, 2)
    fc = SimpleNamespace(east_mean=np.zeros(shape), north_mean=np.zeros(shape),
                         east_std=np.full(shape, sigma), north_std=np.full(shape, sigma))
    lo, hi = bench_gp._speed_interval(fc, 40000, seed=3)
    assert lo.shape == hi.shape == shape
    np.testing.assert_allclose(lo, sigma * math.sqrt(-2 * math.log(0.975)), rtol=0.05)
    np.testing.assert_allclose(hi, sigma * math.sqrt(-2 * math.log(0.025)), rtol=0.02)


def test_speed_interval_is_far_from_zero_for_a_strong_flow():
    # A 2 m/s flow with 0.1 m/s component stds: the speed is close to N(2, 0.1^2).
    shape = (1, 1)
    fc = SimpleNamespace(east_mean=np.full(shape, 2.0), north_mean=np.zeros(shape),
                         east_std=np.full(shape, 0.1), north_std=np.full(shape, 0.1))
    lo, hi = bench_gp._speed_interval(fc, 40000, seed=0)
    np.testing.assert_allclose([lo[0, 0], hi[0, 0]], [2.0 - 0.196, 2.0 + 0.196], atol=0.01)


def _forecast(em, es, nm, ns):
    from mcttool.ocean.gp_components import ComponentForecast, combine_components
    speed, std, direction, spread = combine_components(em, es, nm, ns)
    return ComponentForecast(times_s=np.arange(em.shape[0], dtype=float),
                             depths=np.arange(em.shape[1], dtype=float), mean=speed, std=std,
                             east_mean=em, east_std=es, north_mean=nm, north_std=ns,
                             direction_deg=direction, direction_std_deg=spread, t0_s=0.0,
                             n_conditioning=0, std_exact=True)


def test_deterministic_interval_is_the_rayleigh_quantiles_and_close_to_the_draws():
    sigma = 0.3
    shape = (3, 2)
    fc = _forecast(np.zeros(shape), np.full(shape, sigma), np.zeros(shape),
                   np.full(shape, sigma))
    gp = SimpleNamespace(n_samples=40000, seed=3)
    lo, hi = bench_gp._interval(fc, "quantiles", gp)
    assert lo.shape == hi.shape == shape
    np.testing.assert_allclose(lo, sigma * math.sqrt(-2 * math.log(0.975)), rtol=1e-6)
    np.testing.assert_allclose(hi, sigma * math.sqrt(-2 * math.log(0.025)), rtol=1e-6)
    d_lo, d_hi = bench_gp._interval(fc, "draws", gp)
    np.testing.assert_allclose(d_lo, lo, rtol=0.05)
    np.testing.assert_allclose(d_hi, hi, rtol=0.02)


def test_components_refuse_an_unknown_interval_method():
    with pytest.raises(ValueError, match="interval 'bootstrap' is not one of quantiles, draws"):
        bench_gp.run_components("summer", quick=True, interval="bootstrap")


def test_components_refuse_an_unknown_field():
    with pytest.raises(ValueError, match="field 'spring' is not one of low, high, summer, winter"):
        bench_gp.run_components("spring", quick=True)


@pytest.mark.slow   # two quick benchmark runs with their scikit-learn sizing: minutes
def test_quick_components_run_on_a_separable_field_conditions_on_the_heldout_realisation():
    # The held-out realisation (seed 4242) covers the training dates with other data: the
    # component GPs forecast from it, as the speed GP does, instead of refusing it.
    speed = bench_gp.run("low", quick=True)
    comp = bench_gp.run_components("low", quick=True)
    assert comp["kind"] == speed["kind"] == "separable" and comp["heldout_seed"] == 4242
    assert comp["n_origins"] == speed["n_origins"] and comp["gp_bins"] == speed["gp_bins"]
    assert comp["scored_cells"] == speed["n_origins"] * 144 * speed["gp_bins"]
    # The same held-out truth and conditioning record: persistence scores the same.
    assert comp["rmse"]["persistence"] == speed["rmse"]["persistence"]
    assert all(np.isfinite(v) and v > 0 for v in comp["rmse"].values())
    assert 0.0 < comp["coverage95"] <= 1.0


@pytest.mark.slow   # two quick benchmark runs with their scikit-learn sizing: minutes
def test_quick_components_run_scores_the_speed_gps_cells():
    speed = bench_gp.run("summer", quick=True)
    comp = bench_gp.run_components("summer", quick=True)
    assert comp["kernel"] == "components" and comp["n_origins"] == speed["n_origins"]
    assert comp["gp_bins"] == speed["gp_bins"]
    # Every origin scores 24 h at the 10-min step (144 leads) at every bin, as the speed GP.
    assert comp["scored_cells"] == speed["n_origins"] * 144 * speed["gp_bins"]
    for key in ("coverage95", "coverage95_mean_std"):
        assert 0.0 <= comp[key] <= 1.0
    assert all(np.isfinite(v) and v > 0 for v in comp["rmse"].values())
    # Persistence does not depend on the model: the same held-out truth gives the same RMSE.
    assert comp["rmse"]["persistence"] == speed["rmse"]["persistence"]
