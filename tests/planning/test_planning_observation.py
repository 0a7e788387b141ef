"""DQN observation kinds: the paper's [depth, v_now], the local block, the whole forecast profile."""

import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from mcttool.planning import dqn as dqn_module
from mcttool.planning.env import (OBSERVATIONS, DSPEED_SCALE, SPEED_SCALE, DepthPlanningEnv, HistoricalEpisodes,
                                  build_observation, noisy_truth_factory, observation_names)
from mcttool.planning.forecast import Forecast
from mcttool.planning.problem import PlanningSettings, SpeedField

S = PlanningSettings(z_min_m=40.0, z_max_m=100.0, episode_steps=6, horizon_steps=2)


def forecast_with_a_core(t0=0.0):
    """Mean peaks at 80 m (1.9 m/s) and grows 0.1 m/s per lead; std 0.01 m/s per lead and 10 m."""
    times = t0 + 3600.0 * np.arange(3)
    z = S.depths
    mean = (1.9 - 1e-4 * (z - 80.0) ** 2)[None, :] + 0.1 * np.arange(3)[:, None]
    std = 0.01 * np.arange(3)[:, None] * (1.0 + (z - 40.0) / 10.0)[None, :]
    return Forecast(times, z, mean, std)


def test_kinds_agree_between_settings_and_env():
    assert dqn_module.OBSERVATIONS == OBSERVATIONS
    with pytest.raises(ValueError, match="observation 'eyes'"):
        dqn_module.DQNSettings(observation="eyes")
    with pytest.raises(ValueError, match="observation 'eyes'"):
        observation_names(S, "eyes")


def test_paper_observation_is_depth_and_current_now():
    fc = forecast_with_a_core()
    obs = build_observation(0.0, 60.0, fc, S, kind="paper")
    assert observation_names(S, "paper") == ["depth", "speed_now"]
    v_now = 1.9 - 1e-4 * 20.0**2
    np.testing.assert_allclose(obs, [2.0 * 20.0 / 60.0 - 1.0, v_now / SPEED_SCALE], rtol=1e-6)


def test_profile_observation_covers_every_planning_depth_from_any_depth():
    fc = forecast_with_a_core()
    names = observation_names(S, "profile")
    reach = 6  # (100 - 40) / 10
    assert len(names) == 4 + 2 * 3 * (2 * reach + 1)
    for depth in (40.0, 70.0, 100.0):
        obs = build_observation(0.0, depth, fc, S, kind="profile")
        assert obs.shape == (len(names),)
        v_now = 1.9 - 1e-4 * (depth - 80.0) ** 2
        for j in range(-reach, reach + 1):
            z = min(max(depth + 10.0 * j, 40.0), 100.0)  # offsets past a limit repeat the limit
            for h in range(3):
                m = 1.9 - 1e-4 * (z - 80.0) ** 2 + 0.1 * h
                sd = 0.01 * h * (1.0 + (z - 40.0) / 10.0)
                assert obs[names.index(f"dmean_lead{h}_off{j:+d}")] == pytest.approx((m - v_now) / DSPEED_SCALE, abs=1e-5)
                assert obs[names.index(f"std_lead{h}_off{j:+d}")] == pytest.approx(sd / DSPEED_SCALE, abs=1e-6)
        # The core at 80 m is the largest entry of the lead-0 mean profile, wherever the turbine is.
        lead0 = [obs[names.index(f"dmean_lead0_off{j:+d}")] for j in range(-reach, reach + 1)]
        assert depth + 10.0 * (int(np.argmax(lead0)) - reach) == 80.0


def test_local_observation_is_the_profile_block_near_the_turbine():
    fc = forecast_with_a_core()
    local = dict(zip(observation_names(S, "local"), build_observation(0.0, 70.0, fc, S, kind="local")))
    profile = dict(zip(observation_names(S, "profile"), build_observation(0.0, 70.0, fc, S, kind="profile")))
    assert local and all(profile[k] == pytest.approx(v) for k, v in local.items())


@pytest.mark.parametrize("kind", OBSERVATIONS)
def test_env_of_every_kind_passes_the_sb3_checker(kind):
    t = np.arange(0.0, 2 * 86400.0 + 1, 600.0)
    z = np.arange(0.0, 151.0, 5.0)
    f = SpeedField(t, z, np.tile(1.8 - 0.003 * z, (t.size, 1)))
    env = DepthPlanningEnv(HistoricalEpisodes([f], S, forecaster_factory=noisy_truth_factory(0.05, 0)), S,
                           observation=kind)
    sb3_check_env(env, warn=True)
    assert env.observation_space.shape == (len(observation_names(S, kind)),)
