"""DepthPlanningEnv: checkers, seeded determinism, rewards, forecasts and bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from mcttool.planning.env import (
    ENV_ID,
    DepthPlanningEnv,
    HistoricalEpisodes,
    build_observation,
    noisy_truth_factory,
    observation_names,
)
from mcttool.planning.forecast import (
    Forecast,
    NoisyTruthForecaster,
    PersistenceForecaster,
    validate_forecast,
)
from mcttool.planning.problem import PlanningSettings, SpeedField, step_tables
from mcttool.power import generated_power_kw


def shear_field(days=3.0, seed=0, noise=0.03, name="test"):
    """Speed decreasing with depth, a diurnal swing and seeded noise: 10-min samples, 5 m bins."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, days * 86400.0 + 1.0, 600.0)
    z = np.arange(0.0, 251.0, 5.0)
    v = (1.9 - 0.004 * z)[None, :] * (1 + 0.1 * np.sin(2 * np.pi * t / 86400.0))[:, None]
    v = np.maximum(v + noise * rng.standard_normal(v.shape), 0.05)
    return SpeedField(t, z, v, name=name)


SMALL = PlanningSettings(episode_steps=6, z_min_m=40.0, z_max_m=100.0)


def small_env(**kw):
    episodes = HistoricalEpisodes([shear_field()], SMALL, forecaster_factory=noisy_truth_factory(0.05, 1))
    return DepthPlanningEnv(episodes, SMALL, **kw)


def test_env_passes_gymnasium_and_sb3_checkers():
    env = small_env()
    gym_check_env(env, skip_render_check=True)
    sb3_check_env(small_env(), warn=True)
    assert env.action_space.n == 3
    assert env.observation_space.shape == (len(observation_names(SMALL)),)


def test_env_is_registered():
    env = gym.make(ENV_ID, episodes=small_env().episodes, settings=SMALL)
    obs, info = env.reset(seed=3)
    assert obs.shape == env.observation_space.shape
    env.close()


def _rollout(seed):
    env = small_env(reward_mode="energy")
    rng = np.random.default_rng(42)
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    rewards, actions = [], []
    done = False
    while not done:
        a = int(rng.integers(3))
        obs, r, term, trunc, info = env.step(a)
        trace.append(obs)
        rewards.append(r)
        actions.append(a)
        done = term or trunc
    return np.array(trace), np.array(rewards), actions, env.episode.t0_s


def test_same_seed_same_episode_actions_and_rewards():
    a = _rollout(7)
    b = _rollout(7)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[2] == b[2] and a[3] == b[3]
    c = _rollout(8)
    assert c[3] != a[3] or not np.array_equal(c[0], a[0])


def test_energy_reward_is_the_step_net_energy():
    env = small_env(reward_mode="energy", reward_scale_kwh=1.0, random_start_depth=False)
    env.reset(seed=0, options={"t0_s": 86400.0, "depth_m": 50.0})
    tab = step_tables(env.episode.field, 86400.0, SMALL.episode_steps, SMALL)
    _, r, _, _, info = env.step(0)  # rise 50 -> 40 m (grid index 2 -> 0)
    expected = tab.gen_kw[0, 0] - 9.113 * max(tab.v_end[0, 0] - tab.v_start[0, 2], 0.0) - 0.0365 * 10
    assert r == pytest.approx(expected)
    assert info["depth_m"] == 40.0
    assert info["net_kwh"] == pytest.approx(expected)


def test_regret_reward_is_the_energy_reward_less_one_baseline_per_step():
    """The regret's baseline is the best hold of the step: the same for every depth and action
    (so the optimal policy is the energy reward's); holding the best depth has regret 0."""
    opts = {"t0_s": 86400.0}
    energy = small_env(reward_mode="energy", reward_scale_kwh=1.0, random_start_depth=False)
    regret = small_env(reward_mode="regret", reward_scale_kwh=1.0, random_start_depth=False)
    tab = step_tables(regret.episodes.episode(0, 86400.0).field, 86400.0, SMALL.episode_steps,
                      SMALL)
    power = SMALL.power()
    hold = power.step_energy(tab.gen_kw, tab.v_start, tab.v_end, tab.depths, tab.depths).net_kwh
    best = int(np.argmax(hold[0]))
    baselines = []
    for depth in (40.0, 60.0, 100.0):
        for action in (0, 1, 2):
            energy.reset(seed=0, options={**opts, "depth_m": depth})
            regret.reset(seed=0, options={**opts, "depth_m": depth})
            r_e = energy.step(action)[1]
            r_r = regret.step(action)[1]
            baselines.append(r_e - r_r)
    np.testing.assert_allclose(baselines, hold[0].max(), rtol=1e-12)
    regret.reset(seed=0, options={**opts, "depth_m": float(tab.depths[best])})
    assert regret.step(1)[1] == pytest.approx(0.0, abs=1e-9)   # holding the best depth: no regret
    # over an episode the two rewards' returns differ by the same sum whatever the actions
    totals = []
    for actions in ([1] * 6, [2, 2, 0, 1, 2, 0]):
        energy.reset(seed=0, options={**opts, "depth_m": 60.0})
        regret.reset(seed=0, options={**opts, "depth_m": 60.0})
        totals.append(sum(energy.step(a)[1] - regret.step(a)[1] for a in actions))
    assert totals[0] == pytest.approx(totals[1], rel=1e-12)
    assert totals[0] == pytest.approx(hold.max(axis=1).sum(), rel=1e-12)


def test_paper_reward_is_one_only_when_the_move_beats_holding():
    env = small_env(reward_mode="paper", random_start_depth=False)
    env.reset(seed=0, options={"t0_s": 86400.0, "depth_m": 60.0})
    assert env.step(1)[1] == 0.0  # holding never beats holding
    env.reset(seed=0, options={"t0_s": 86400.0, "depth_m": 60.0})
    up = env.step(0)[1]
    env.reset(seed=0, options={"t0_s": 86400.0, "depth_m": 60.0})
    down = env.step(2)[1]
    # Speed falls by 0.04 m/s per 10 m: rising pays (~5 % more P_G vs 0.4 kWh), sinking never.
    assert (up, down) == (1.0, 0.0)


def test_actions_are_clipped_at_the_limits_and_bad_actions_rejected():
    env = small_env(random_start_depth=False)
    env.reset(seed=0, options={"t0_s": 0.0, "depth_m": 40.0})
    assert env.step(0)[4]["depth_m"] == 40.0
    with pytest.raises(ValueError, match="action 3"):
        env.step(3)
    with pytest.raises(ValueError, match="depth 35.0 m is outside the depth limits"):
        env.reset(options={"t0_s": 0.0, "depth_m": 35.0})


def test_observation_layout_and_normalisation():
    f = shear_field(noise=0.0)
    fc = NoisyTruthForecaster(f, 0.0).forecast(86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    obs = build_observation(86400.0, 40.0, fc, SMALL)
    names = observation_names(SMALL)
    assert obs.shape == (len(names),)
    assert obs[names.index("depth")] == pytest.approx(-1.0)
    assert obs[names.index("sin_time_of_day")] == pytest.approx(0.0, abs=1e-9)
    # Forecast deeper than now is slower on a field whose speed falls with depth.
    assert obs[names.index("dmean_lead1_off+1")] < obs[names.index("dmean_lead1_off+0")]
    assert np.all(obs[[i for i, n in enumerate(names) if n.startswith("std")]] == 0.0)


def test_forecast_validation_names_the_problem():
    t = np.array([0.0, 3600.0])
    z = np.array([40.0, 50.0])
    good = Forecast(t, z, np.ones((2, 2)), np.zeros((2, 2)))
    validate_forecast(good)
    with pytest.raises(ValueError, match=r"mean has 1 NaN"):
        validate_forecast(Forecast(t, z, np.array([[1.0, np.nan], [1.0, 1.0]]), np.zeros((2, 2))))
    with pytest.raises(ValueError, match=r"std has shape \(3, 2\)"):
        validate_forecast(Forecast(t, z, np.ones((2, 2)), np.zeros((3, 2))))
    with pytest.raises(ValueError, match="no attribute 'std'"):
        validate_forecast(type("F", (), {"times_s": t, "depths": z, "mean": np.ones((2, 2))})())
    with pytest.raises(ValueError, match="needs"):
        build_observation(0.0, 40.0, good, SMALL)  # covers 1 h of a 2 h horizon


def test_persistence_uses_only_the_past():
    f = shear_field(seed=1)
    changed = f.speed.copy()
    changed[f.times_s > 86400.0] += 0.5  # a different future
    g = SpeedField(f.times_s, f.depths, changed)
    a = PersistenceForecaster(f).forecast(86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    b = PersistenceForecaster(g).forecast(86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.std, b.std)
    assert np.all(a.std[1:] > a.std[0])


def test_noisy_truth_is_seeded_and_exact_without_noise():
    f = shear_field(seed=2)
    a = NoisyTruthForecaster(f, 0.1, seed=5).forecast(86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    b = NoisyTruthForecaster(f, 0.1, seed=5).forecast(86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    c = NoisyTruthForecaster(f, 0.1, seed=6).forecast(86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    np.testing.assert_array_equal(a.mean, b.mean)
    assert not np.array_equal(a.mean, c.mean)
    exact = NoisyTruthForecaster(f, 0.0).forecast(86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    np.testing.assert_allclose(exact.mean[1:], f.mean_speed(exact.times_s[1:], SMALL.depths, 3600.0))
    # std = f sqrt(lead / 1 h) v: the error grows with the square root of the lead time.
    np.testing.assert_allclose(a.std[1:], 0.1 * np.sqrt([[1.0], [2.0]]) * exact.mean[1:])


def test_step_tables_generation_is_the_mean_of_p_g():
    f = shear_field(noise=0.0)
    tab = step_tables(f, 0.0, 2, SMALL)
    t = np.arange(0.0, 3601.0, 600.0)
    p = generated_power_kw(f.speed_at(t, [40.0])[:, 0])
    assert tab.gen_kw[0, 0] == pytest.approx(np.trapezoid(p, t) / 3600.0)
    np.testing.assert_allclose(tab.v_end[0], tab.v_start[1])


def test_bad_fields_and_settings_are_named():
    t = np.arange(0.0, 7200.0, 600.0)
    z = np.array([0.0, 100.0])
    with pytest.raises(ValueError, match="1 non-finite"):
        v = np.ones((t.size, 2))
        v[3, 1] = np.nan
        SpeedField(t, z, v)
    with pytest.raises(ValueError, match="shape"):
        SpeedField(t, z, np.ones((t.size, 3)))
    with pytest.raises(ValueError, match="multiple of grid_m"):
        PlanningSettings(dz_m=7.0)
    with pytest.raises(ValueError, match="seabed"):
        PlanningSettings(z_max_m=320.0)
    with pytest.raises(ValueError, match="reward_mode"):
        small_env(reward_mode="fun")
    with pytest.raises(ValueError, match="shorter than one episode"):
        HistoricalEpisodes([SpeedField(t, z, np.ones((t.size, 2)))], SMALL)


def test_gp_sample_episodes_are_seeded_and_pass_the_checker():
    gp_mod = pytest.importorskip("mcttool.ocean.gp")
    from mcttool.ocean import CurrentField

    from mcttool.planning.env import GPSampleEpisodes

    f = shear_field(days=3.0, seed=4)
    keep = (f.depths >= 30) & (f.depths <= 110)
    times = np.datetime64("2017-09-07") + f.times_s.astype("int64").astype("timedelta64[s]")
    cf = CurrentField.from_arrays(times, f.depths[keep], f.speed[:, keep])
    gp = gp_mod.SpatioTemporalGP(gp_mod.GPSettings(window_days=1.0, max_iter=10)).fit(cf)
    src = GPSampleEpisodes(gp, (86400.0, 2 * 86400.0), SMALL)
    env = DepthPlanningEnv(src, SMALL)
    gym_check_env(env, skip_render_check=True)
    a, _ = env.reset(seed=11)
    field_a = env.episode.field.speed.copy()
    b, _ = DepthPlanningEnv(src, SMALL).reset(seed=11)
    np.testing.assert_array_equal(a, b)
    env.reset(seed=12)
    assert not np.array_equal(env.episode.field.speed, field_a)
    assert env.episode.field.speed.shape[1] == SMALL.depths.size


def test_the_gp_forecasters_field_is_at_the_records_site():
    # a record's site latitude sets the GP's inertial period: the field the GP forecasters fit
    # keeps it (was: the Florida mooring's 26.094 N for every record)
    from mcttool.planning.gp_adapter import current_field_of

    f = shear_field(days=1.0, seed=2)
    at_45n = SpeedField(f.times_s, f.depths, f.speed, attrs={"site_latitude": 45.0,
                                                              "site_longitude": -60.0},
                        direction=np.full(f.speed.shape, 0.3))
    for components in (False, True):
        cf = current_field_of(at_45n, components=components)
        assert cf.latitude == 45.0
        assert cf.ds.attrs["site_longitude"] == -60.0


def test_gp_forecaster_is_fitted_on_training_days_and_causal():
    pytest.importorskip("mcttool.ocean.gp")
    from mcttool.planning.gp_adapter import fit_gp, GPForecaster, current_field_of

    f = shear_field(days=3.0, seed=6)
    gp, observed = fit_gp(f, train_days=(0, 2))
    assert gp.fit_info["n_obs"] == 2 * 144 * observed.depths.size  # days 0-1 only, never day 2
    fc = GPForecaster(gp, observed).forecast(2.2 * 86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    validate_forecast(fc)
    # A different future leaves the forecast unchanged: it conditions on t <= t0 only.
    later = f.speed.copy()
    later[f.times_s > 2.2 * 86400.0] += 0.4
    other = current_field_of(SpeedField(f.times_s, f.depths, later)).sel_depth(*observed.depths[[0, -1]])
    fc2 = GPForecaster(gp, other).forecast(2.2 * 86400.0, 7200.0, SMALL.depths, dt_s=3600.0)
    np.testing.assert_allclose(fc.mean, fc2.mean)
    # The training metadata records the fitted hyperparameters and the GP code it came from.
    from mcttool.planning.data import describe_forecasters
    from mcttool.planning.forecast import CachedForecaster

    source = type("Episodes", (), {"fields": [f], "forecasters": [CachedForecaster(GPForecaster(gp, observed))]})
    (entry,) = describe_forecasters(source)
    assert entry["kind"] == "gp" and len(entry["gp_source_sha256"]) == 64
    assert entry["hyperparameters"] == pytest.approx(gp.fit_info["hyperparameters"])
