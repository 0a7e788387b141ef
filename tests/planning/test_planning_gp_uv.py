"""The two-component GP as a planner forecaster ("gp_uv"): a reversing flow's speed, the
registry, posterior draws for the sampled DP, and a field without a direction."""

import numpy as np
import pytest

from mcttool.planning.env import Episode
from mcttool.planning.planners import SampledDPPlanner
from mcttool.planning.problem import PlanningSettings, SpeedField
from mcttool.registry import FORECASTERS

S = PlanningSettings(z_min_m=40.0, z_max_m=80.0, episode_steps=6, start_depth_m=50.0)
M2_S = 12.4206012 * 3600.0


def _reversing_flow(days=3.0, dt=600.0, seed=3):
    """Flood/ebb along 20° true with a 0.1 m/s residual: the speed peaks twice per M2 cycle
    and falls to ~0.1 m/s at slack water."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, days * 86400.0 + 1.0, dt)
    z = np.arange(30.0, 91.0, 10.0)
    along = (1.5 * np.cos(2 * np.pi * t / M2_S))[:, None] + 0.1 + 0.0 * z[None, :]
    along = along + 0.03 * rng.standard_normal(along.shape)
    direction = np.where(along >= 0, np.radians(20.0), np.radians(200.0))
    return SpeedField(t, z, np.abs(along), name="tide",
                      attrs={"train_days": [0.0, 2.0], "held_out_days": [2.0, 3.0]},
                      direction=np.broadcast_to(direction, along.shape).copy())


@pytest.fixture(scope="module")
def tide_forecaster():
    field = _reversing_flow()
    return field, FORECASTERS.get("gp_uv")(field, seed=0)


def test_gp_uv_forecasts_the_speed_of_a_reversing_flow(tide_forecaster):
    field, fc = tide_forecaster
    t0 = 2.0 * 86400.0
    out = fc.forecast(t0, 6 * 3600.0, S.depths, dt_s=1800.0)
    truth = 1.5 * np.cos(2 * np.pi * out.times_s / M2_S) + 0.1
    # the speed GP of one non-negative quantity cannot follow |cos| through slack water; the
    # components turn through zero and their speed does
    rmse = np.sqrt(np.mean((out.mean[:, 1] - np.abs(truth)) ** 2))
    assert rmse < 0.1, rmse
    slack = np.argmin(np.abs(truth))
    assert out.mean[slack, 1] < 0.5 * out.mean.max()
    assert np.all(out.std > 0)
    assert fc.name == "gp_uv"


def test_gp_uv_draws_feed_the_sampled_dp(tide_forecaster):
    field, fc = tide_forecaster
    planner = SampledDPPlanner(S, horizon_steps=2, n_samples=32, seed=1, sampler="forecaster")
    planner.reset(Episode(field, 2.0 * 86400.0, fc))
    t0 = 2.0 * 86400.0 + 3 * 3600.0
    forecast = fc.forecast(t0, 7200.0, S.depths, dt_s=3600.0)
    draws = planner.draws(t0, forecast)
    assert draws.shape == (32, 3, S.depths.size) and np.all(draws >= 0)
    np.testing.assert_array_equal(draws, planner.draws(t0, forecast))       # seeded
    # exact draws of the model's speed scatter about its forecast by about its std
    assert np.all(np.abs(draws.mean(axis=0) - forecast.mean) < 4.0 * forecast.std + 1e-6)
    assert planner.plan(t0, 60.0, forecast) in S.depths


def test_gp_uv_refuses_a_field_without_a_direction():
    field = _reversing_flow()
    bare = SpeedField(field.times_s, field.depths, field.speed, name="bare",
                      attrs=dict(field.attrs))
    with pytest.raises(ValueError, match="field 'bare' has no direction.*'gp_uv'"):
        FORECASTERS.get("gp_uv")(bare, seed=0)
