"""Planners: the DP oracle is the exact optimum (brute force), baselines behave, bad input is named."""

import itertools

import numpy as np
import pytest

from mcttool.planning.env import Episode, noisy_truth_factory
from mcttool.planning.evaluate import evaluate, run_planner
from mcttool.planning.forecast import Forecast, NoisyTruthForecaster
from mcttool.planning.planners import (
    FixedDepthPlanner,
    GreedyPlanner,
    OraclePlanner,
    RecedingHorizonDPPlanner,
    solve_dp,
)
from mcttool.planning.problem import PlanningSettings, SpeedField, next_index, step_tables
from mcttool.power import path_energy_kwh


def random_field(seed, days=2.0, amplitude=0.15):
    """A field with a random, depth-varying structure: the optimum is not just 'go shallow'."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, days * 86400.0 + 1.0, 600.0)
    z = np.arange(0.0, 201.0, 5.0)
    modes = rng.standard_normal((4, 3))
    v = np.full((t.size, z.size), 1.5)
    for k in range(3):
        v += amplitude * np.outer(np.sin(2 * np.pi * (k + 1) * t / 86400.0 + modes[0, k]),
                                  np.cos(np.pi * (k + 1) * z / 200.0 + modes[1, k]))
    return SpeedField(t, z, np.maximum(v, 0.1), name=f"random {seed}")


def brute_force_best(tables, settings, start_idx):
    power = settings.power()
    best = -np.inf
    for actions in itertools.product(range(3), repeat=tables.n_steps):
        idx = [start_idx]
        for a in actions:
            idx.append(int(next_index(idx[-1], a, settings)))
        e = path_energy_kwh(power, tables.gen_kw, tables.v_start, tables.v_end, tables.depths, np.array(idx))
        best = max(best, float(np.sum(e.net_kwh)))
    return best


@pytest.mark.parametrize("power_model", ["paper", "pump"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dp_oracle_is_optimal_by_brute_force(seed, power_model):
    s = PlanningSettings(z_min_m=40.0, z_max_m=90.0, dz_m=10.0, episode_steps=6, power_model=power_model)
    tab = step_tables(random_field(seed), 3600.0 * seed, s.episode_steps, s)
    sol = solve_dp(tab, s.power(), s)
    for start in (0, 2, len(s.depths) - 1):
        path = sol.path(start, s)
        e = path_energy_kwh(s.power(), tab.gen_kw, tab.v_start, tab.v_end, tab.depths, path)
        assert float(np.sum(e.net_kwh)) == pytest.approx(sol.value[0, start], rel=1e-12)
        assert sol.value[0, start] == pytest.approx(brute_force_best(tab, s, start), rel=1e-12)


def _episodes(settings, seeds=(3, 4), noise=0.03):
    factory = noisy_truth_factory(noise, 0)
    out = []
    for seed in seeds:
        f = random_field(seed)
        out.append(Episode(f, 6 * 3600.0, factory(f), label=f.name))
    return out


def test_oracle_bounds_every_planner_and_fixed_stays():
    s = PlanningSettings(episode_steps=24)
    planners = {
        "fixed_50m": FixedDepthPlanner(50.0, s),
        "oracle": OraclePlanner(s),
        "greedy": GreedyPlanner(s),
        "rh_dp": RecedingHorizonDPPlanner(s, horizon_steps=4),
    }
    res = evaluate(planners, _episodes(s), s)
    for name, run_list in res["runs"].items():
        for i, run in enumerate(run_list):
            oracle = res["runs"]["oracle"][i].net_kwh.sum()
            assert run.net_kwh.sum() <= oracle + 1e-9, name
    assert np.all(np.concatenate([r.depths_m for r in res["runs"]["fixed_50m"]]) == 50.0)
    assert res["planners"]["oracle"]["oracle_fraction"] == pytest.approx(1.0)
    assert res["planners"]["fixed_50m"]["gain_percent"] == 0.0
    assert res["planners"]["oracle"]["gain_percent"] > 0.0
    # Forecast-based planners on a 3 % forecast capture a real part of the oracle's gain.
    assert res["planners"]["rh_dp"]["oracle_fraction"] > 0.3


def test_summary_gains_are_per_run_means_and_fractions_are_ratios_of_summed_gains():
    """Over fixed 50 m runs of 100, 200 and 400 kWh, the oracle's 110, 230, 420 and a planner's
    110, 200, 410: its mean energy is 240 kWh (the mean, not the median 200), its gain the mean
    of 10, 0 and 2.5 %, and its share of the oracle's gain 20 / 60 kWh = 1/3 (not the mean of
    the per-run shares, 1/2); over fixed 40 m (104, 206, 400) the share is 10 / 50 = 0.2."""
    from mcttool.planning.evaluate import summarise

    e = {"fixed_50m": np.array([100.0, 200.0, 400.0]), "oracle": np.array([110.0, 230.0, 420.0]),
         "fixed_40m": np.array([104.0, 206.0, 400.0]), "dqn": np.array([110.0, 200.0, 410.0])}
    s = summarise(e, {n: np.zeros(3) for n in e})
    d = s["dqn"]
    assert d["energy_kwh"] == pytest.approx(240.0)
    assert d["gain_percent"] == pytest.approx((10.0 + 0.0 + 2.5) / 3)
    assert d["oracle_fraction"] == pytest.approx(1 / 3)
    assert d["gain_over_fixed_40m_percent"] == pytest.approx(
        100.0 * (6.0 / 104.0 - 6.0 / 206.0 + 10.0 / 400.0) / 3)
    assert d["oracle_fraction_over_fixed_40m"] == pytest.approx(0.2)
    assert s["fixed_40m"]["oracle_fraction_over_fixed_40m"] == 0.0
    assert s["oracle"]["oracle_fraction"] == pytest.approx(1.0)


def test_each_runs_gain_is_over_fixed_50m_and_the_summary_is_their_mean():
    """A run's ``gain_percent`` is 100 (E - E_50m) / E_50m of that run, and the summary's is the
    mean of the runs'."""
    s = PlanningSettings(episode_steps=12)
    planners = {"fixed_50m": FixedDepthPlanner(50.0, s), "oracle": OraclePlanner(s),
                "fixed_40m": FixedDepthPlanner(40.0, s)}
    res = evaluate(planners, _episodes(s), s)
    for name in planners:
        gains = []
        for day in res["days"]:
            e, e50 = day["planners"][name]["energy_kwh"], day["planners"]["fixed_50m"]["energy_kwh"]
            assert day["planners"][name]["gain_percent"] == pytest.approx(100.0 * (e - e50) / e50)
            gains.append(100.0 * (e - e50) / e50)
        assert res["planners"][name]["gain_percent"] == pytest.approx(np.mean(gains))
    assert res["planners"]["oracle"]["gain_percent"] > 0.0     # the runs do reward planning


def test_greedy_with_exact_forecast_climbs_a_steady_shear():
    # Steady profile falling 0.02 m/s per 10 m: the best step is always up; greedy reaches 40 m.
    t = np.arange(0.0, 2 * 86400.0 + 1.0, 600.0)
    z = np.arange(0.0, 201.0, 5.0)
    f = SpeedField(t, z, np.tile(1.8 - 0.002 * z, (t.size, 1)))
    s = PlanningSettings(episode_steps=8, start_depth_m=100.0)
    ep = Episode(f, 0.0, NoisyTruthForecaster(f, 0.0))
    run = run_planner(GreedyPlanner(s), ep, s)
    np.testing.assert_array_equal(run.depths_m, [100, 90, 80, 70, 60, 50, 40, 40, 40])
    oracle = run_planner(OraclePlanner(s), ep, s)
    np.testing.assert_array_equal(oracle.depths_m, run.depths_m)
    # Each 10 m rise pays |zeta2| * 10 m (eq. (15)) plus zeta1 times the 0.02 m/s more current the
    # turbine meets (eq. (14) compares the current at the new and the old depth); holding is free.
    np.testing.assert_allclose(run.pump_kwh[:6], 0.0365 * 10 + 9.113 * 0.02)
    np.testing.assert_allclose(run.pump_kwh[6:], 0.0, atol=1e-12)


def test_fixed_planner_walks_to_its_depth():
    s = PlanningSettings()
    p = FixedDepthPlanner(50.0, s)
    assert p.plan(0.0, 70.0, None) == 60.0
    assert p.plan(0.0, 40.0, None) == 50.0
    assert p.plan(0.0, 50.0, None) == 50.0


def test_planners_reject_bad_depths_and_forecasts():
    s = PlanningSettings()
    t = np.array([0.0, 3600.0, 7200.0])
    fc = Forecast(t, s.depths, np.ones((3, s.depths.size)), np.zeros((3, s.depths.size)))
    with pytest.raises(ValueError, match="depth 250.0 m is outside the depth limits"):
        GreedyPlanner(s).plan(0.0, 250.0, fc)
    with pytest.raises(ValueError, match="not on the 5.0 m planning grid"):
        GreedyPlanner(s).plan(0.0, 42.0, fc)
    bad = Forecast(t, s.depths, np.full((3, s.depths.size), np.nan), np.zeros((3, s.depths.size)))
    with pytest.raises(ValueError, match="NaN"):
        RecedingHorizonDPPlanner(s).plan(0.0, 50.0, bad)
    with pytest.raises(RuntimeError, match="before reset"):
        OraclePlanner(s).plan(0.0, 50.0, fc)


def test_run_planner_rejects_unreachable_targets():
    s = PlanningSettings(episode_steps=2)

    class Jumper:
        name = "jumper"

        def plan(self, t_s, depth_m, forecast):
            return 100.0

    with pytest.raises(ValueError, match="asked for 100.0 m from 50.0 m"):
        run_planner(Jumper(), _episodes(s, seeds=(5,))[0], s)
