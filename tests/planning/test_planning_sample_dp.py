"""Sampled DP: uses the forecast's uncertainty, beats mean-only RH-DP in expectation where it matters."""

import numpy as np
import pytest

from mcttool.planning.env import Episode
from mcttool.planning.evaluate import run_planner
from mcttool.planning.forecast import Forecast, sample_forecast
from mcttool.planning.planners import PLANNERS, RecedingHorizonDPPlanner, SampledDPPlanner
from mcttool.planning.problem import PlanningSettings, SpeedField, depth_index

S = PlanningSettings(z_min_m=40.0, z_max_m=100.0, episode_steps=6, start_depth_m=50.0)


class FixedLaw:
    """A forecaster whose answer is the same law at every origin: mean m(z), std s(z) (lead > 0)."""

    def __init__(self, mean, std):
        self.mean, self.std = np.asarray(mean, float), np.asarray(std, float)

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None):
        times = t0_s + np.arange(0.0, horizon_s + 1e-9, dt_s)
        sd = np.tile(self.std, (times.size, 1))
        sd[0] = 0.0  # the current now is measured
        return Forecast(times, np.asarray(depths, float), np.tile(self.mean, (times.size, 1)), sd)


def risky_law(depths):
    """Certain 1.60 m/s down to 60 m; below, 1.56 m/s on average but uncertain (std 0.35 m/s).

    The mean says "stay shallow"; E[v^3] = m^3 + 3 m s^2 says "go deep" (4.37 against 4.10 m^3/s^3).
    """
    deep = depths >= 70.0
    return np.where(deep, 1.56, 1.60), np.where(deep, 0.35, 0.02)


def expected_path_energy(path_idx, mean, std, n=20000, seed=1):
    """Mean net energy of a fixed depth path over truths drawn from the law, kWh.

    The truths are steady in time and independent between depth bins: not the planner's own
    correlation model, so the result does not rest on the planner sampling its own truth.
    """
    rng = np.random.default_rng(seed)
    v = np.maximum(mean + std * rng.standard_normal((n, mean.size)), 0.0)
    power = S.power()
    from mcttool.power import generated_power_kw

    gen = generated_power_kw(v)
    total = np.zeros(n)
    for a, b in zip(path_idx[:-1], path_idx[1:]):
        total += power.step_energy(gen[:, b], v[:, a], v[:, b], S.depths[a], S.depths[b]).net_kwh
    return total.mean(), total.std() / np.sqrt(n)


def _path(planner, law):
    mean, _ = law
    f = SpeedField(np.arange(0.0, 2 * 86400.0 + 1, 600.0), S.depths,
                   np.tile(mean, (int(2 * 86400 / 600) + 1, 1)))
    run = run_planner(planner, Episode(f, 3600.0, FixedLaw(*law)), S)
    return np.array([depth_index(z, S) for z in run.depths_m])


def test_sampled_dp_beats_mean_only_rh_dp_in_expectation():
    law = risky_law(S.depths)
    mean_only = _path(RecedingHorizonDPPlanner(S, horizon_steps=4), law)
    sampled = _path(SampledDPPlanner(S, horizon_steps=4, n_samples=256, seed=0), law)
    assert S.depths[mean_only].max() <= 60.0  # the mean keeps it shallow
    assert S.depths[sampled].max() >= 70.0  # the expectation takes it into the uncertain water
    e_mean, se_mean = expected_path_energy(mean_only, *law)
    e_samp, se_samp = expected_path_energy(sampled, *law)
    assert e_samp - e_mean > 5.0 * np.hypot(se_mean, se_samp)


def test_sampled_dp_equals_rh_dp_when_the_forecast_is_certain():
    mean = 1.5 + 0.3 * np.sin(S.depths / 25.0)
    law = (mean, np.zeros_like(mean))
    np.testing.assert_array_equal(_path(SampledDPPlanner(S, horizon_steps=3, n_samples=8), law),
                                  _path(RecedingHorizonDPPlanner(S, horizon_steps=3), law))


def test_sampled_dp_is_deterministic():
    law = risky_law(S.depths)
    a = _path(SampledDPPlanner(S, horizon_steps=4, n_samples=32, seed=5), law)
    b = _path(SampledDPPlanner(S, horizon_steps=4, n_samples=32, seed=5), law)
    np.testing.assert_array_equal(a, b)
    p = SampledDPPlanner(S, horizon_steps=2, n_samples=16, seed=5)
    fc = FixedLaw(*law).forecast(7200.0, 7200.0, S.depths, dt_s=3600.0)
    np.testing.assert_array_equal(p.draws(7200.0, fc), p.draws(7200.0, fc))


def test_sample_forecast_has_the_forecast_marginals_and_depth_correlation():
    t = np.array([0.0, 3600.0])
    z = np.arange(40.0, 101.0, 10.0)
    mean = np.tile(np.linspace(1.2, 1.8, z.size), (2, 1))
    std = np.tile(np.linspace(0.05, 0.2, z.size), (2, 1))
    draws = sample_forecast(Forecast(t, z, mean, std), t, z, 20000, seed=2, depth_corr_m=50.0)
    assert draws.shape == (20000, 2, z.size)
    np.testing.assert_allclose(draws.mean(axis=0), mean, atol=4 * 0.2 / np.sqrt(20000))
    np.testing.assert_allclose(draws.std(axis=0), std, rtol=0.03)
    e = (draws[:, 1] - mean[1]) / std[1]
    # Gaussian correlation exp(-dz^2 / (2 L^2)): 0.98 at 10 m, 0.61 at 50 m.
    assert np.corrcoef(e[:, 0], e[:, 1])[0, 1] == pytest.approx(np.exp(-0.5 * 0.2**2), abs=0.01)
    assert np.corrcoef(e[:, 0], e[:, 5])[0, 1] == pytest.approx(np.exp(-0.5), abs=0.02)
    with pytest.raises(ValueError, match="number of samples 0"):
        sample_forecast(Forecast(t, z, mean, std), t, z, 0, seed=0)


def test_registry_builds_every_planner_from_settings():
    for name, make in PLANNERS.items():
        planner = make(S)
        assert hasattr(planner, "plan"), name
    assert PLANNERS["fixed"](S, depth_m=70.0).depth_m == 70.0
    with pytest.raises(ValueError, match="sampler = 'magic'"):
        SampledDPPlanner(S, sampler="magic")


def test_sampled_dp_draws_from_the_gp_posterior_when_asked():
    pytest.importorskip("mcttool.ocean.gp")
    from mcttool.planning.forecast import CachedForecaster
    from mcttool.planning.gp_adapter import GPForecaster, fit_gp

    t = np.arange(0.0, 3 * 86400.0 + 1.0, 600.0)
    z = np.arange(0.0, 151.0, 5.0)
    rng = np.random.default_rng(6)
    v = (1.9 - 0.004 * z)[None, :] * (1 + 0.1 * np.sin(2 * np.pi * t / 86400.0))[:, None]
    f = SpeedField(t, z, np.maximum(v + 0.03 * rng.standard_normal(v.shape), 0.05))
    gp, observed = fit_gp(f, train_days=(0, 2))
    fc = CachedForecaster(GPForecaster(gp, observed))
    planner = SampledDPPlanner(S, horizon_steps=2, n_samples=4, seed=1, sampler="forecaster")
    planner.reset(Episode(f, 2.2 * 86400.0, fc))
    t0 = 2.25 * 86400.0
    forecast = fc.forecast(t0, 7200.0, S.depths, dt_s=3600.0)
    draws = planner.draws(t0, forecast)
    assert draws.shape == (4, 3, S.depths.size)
    np.testing.assert_array_equal(draws, planner.draws(t0, forecast))  # seeded
    # Posterior draws scatter about the forecast mean by about its std (noise excluded, so less).
    assert np.all(np.abs(draws.mean(axis=0) - forecast.mean) < 4.0 * forecast.std + 1e-6)
    assert planner.plan(t0, 60.0, forecast) in (50.0, 60.0, 70.0)


def test_instant_seeds_differ_for_every_seed_and_time_pair():
    # seed + t (the sum) gave seed 0 at 3600 s the draws of seed 3600 at 0 s, and seed 1 at
    # 0 s those of seed 0 at 1 s; each (seed, instant) pair must pick its own draws.
    from mcttool.planning.forecast import instant_seed

    pairs = [(0, 3600.0), (3600, 0.0), (1, 0.0), (0, 1.0), (0, 0.0), (7, 86400.0),
             (86407, 0.0)]
    seeds = [instant_seed(s, t) for s, t in pairs]
    assert len(set(seeds)) == len(pairs), seeds
    assert instant_seed(0, 3600.0) == instant_seed(0, 3600.0)      # the same question
    # a time given to within a millisecond is the same instant (planning times are floats)
    assert instant_seed(2, 7200.0) == instant_seed(2, 7200.0 + 1e-7)
    assert all(s >= 0 for s in seeds)
    assert len({instant_seed(0, t) for t in (-0.001, 0.0, 0.001)}) == 3   # negative times fold


def test_sampled_dp_draws_do_not_repeat_the_noisy_truth_forecast_error():
    from mcttool.planning.forecast import NoisyTruthForecaster

    # A field whose speed varies in time and depth, so the truth and the error are not trivial.
    t = np.arange(0.0, 2 * 86400.0 + 1, 600.0)
    speed = 1.2 + 0.3 * np.sin(2 * np.pi * t[:, None] / 86400.0) * np.exp(-S.depths[None, :] / 80.0)
    field = SpeedField(t, S.depths, speed)
    forecaster = NoisyTruthForecaster(field, 0.05, seed=0)
    planner = SampledDPPlanner(S, horizon_steps=4, n_samples=16, seed=0)
    t0 = 6 * 3600.0
    forecast = forecaster.forecast(t0, 4 * S.t_p_s, S.depths, dt_s=S.t_p_s)
    draws = planner.draws(t0, forecast)
    lead = 2
    truth = field.mean_speed(forecast.times_s[lead:lead + 1], S.depths, forecaster.smooth_s,
                             centred=True)[0]
    error = (forecast.mean[lead] - truth) / forecast.std[lead]          # the forecast's own
    drawn = (draws[:, lead] - forecast.mean[lead]) / forecast.std[lead]  # each draw's
    # Independent standard-normal profiles (n_z = 13 bins) never agree to 1e-6 in every bin.
    repeats = [i for i in range(drawn.shape[0]) if np.allclose(drawn[i], error, atol=1e-6)]
    assert repeats == [], repeats


@pytest.mark.parametrize("bad", [-1, 2.5, True])
def test_sampled_dp_refuses_a_seed_its_draws_cannot_take_before_any_run(bad):
    # A negative seed reached numpy's SeedSequence only at the first planning instant (after a
    # study had fitted its forecaster); a float was truncated. The registry checks a scenario's
    # [options.sample_dp] through check_values, so both must refuse it.
    with pytest.raises(ValueError, match=f"seed = {bad!r} must be an integer >= 0"):
        SampledDPPlanner.check_values(seed=bad)
    with pytest.raises(ValueError, match=f"seed = {bad!r} must be an integer >= 0"):
        SampledDPPlanner(S, seed=bad)
    SampledDPPlanner.check_values(seed=np.int64(3))               # numpy integers are integers
    from mcttool.sim.study import StudyConfig
    with pytest.raises(ValueError, match=rf"\[options.sample_dp\]: seed = {bad!r} must be an integer"):
        StudyConfig(hours=1.0, profiles=("winter",), planners=("sample_dp",),
                    options={"sample_dp": {"seed": bad}})


def test_distinct_planning_instants_never_share_draws():
    from mcttool.planning.forecast import instant_seed, time_key

    # the CRC-32 key gave these two instants (found by a birthday search) the same draws
    a, b = 40887523.539, 115156344.373
    assert time_key(a) != time_key(b)
    assert instant_seed(0, a) != instant_seed(0, b)
    # one millisecond apart is another instant, and every seed its own draws at it
    assert time_key(a) != time_key(a + 1e-3)
    assert instant_seed(1, 0.0) != instant_seed(0, 0.0)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 1e17])
def test_time_key_refuses_a_time_it_cannot_key(bad):
    from mcttool.planning.forecast import instant_seed

    with pytest.raises(ValueError, match="t_s = "):
        instant_seed(0, bad)


def test_planning_grids_have_distinct_time_keys():
    # The planners' instants lie on such grids: no two whole-minute times in 56 days, nor
    # whole-hour times in ten years, may share a key.
    from mcttool.planning.forecast import time_key

    for step, days in ((60.0, 56), (3600.0, 3650)):
        t = np.arange(0.0, days * 86400.0, step)
        assert len({time_key(x) for x in t}) == t.size, (step, days)


@pytest.mark.parametrize("bad", [-1, 2.5, True, "0"])
def test_noisy_truth_refuses_a_seed_its_errors_cannot_take(bad):
    # check_values took the seed but did not check it: a negative one failed in numpy at the
    # first forecast, a float was truncated
    from mcttool.planning.forecast import NoisyTruthForecaster

    with pytest.raises(ValueError, match=f"seed = {bad!r} must be an integer >= 0"):
        NoisyTruthForecaster.check_values(seed=bad)
    t = np.arange(0.0, 86400.0 + 1, 600.0)
    field = SpeedField(t, S.depths, np.full((t.size, S.depths.size), 1.5))
    with pytest.raises(ValueError, match=f"seed = {bad!r} must be an integer >= 0"):
        NoisyTruthForecaster(field, 0.05, seed=bad)
    NoisyTruthForecaster(field, 0.05, seed=np.int64(3))          # numpy's integers are seeds
