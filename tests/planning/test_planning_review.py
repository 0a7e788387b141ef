"""Review of the planners' figures: energy accounting against a hand computation of the paper's
eqs. (12)-(15), the DP against brute force with its own pricing, and the turbine's rotor area
in every table the planners and the evaluation price."""

import itertools
import math

import numpy as np
import pytest

from mcttool.params import Params
from mcttool.planning.env import Episode
from mcttool.planning.evaluate import run_planner
from mcttool.planning.forecast import Forecast
from mcttool.planning.planners import (
    FixedDepthPlanner,
    OraclePlanner,
    RecedingHorizonDPPlanner,
    SampledDPPlanner,
    expected_transition_energy,
    forecast_tables,
    solve_dp,
)
from mcttool.planning.problem import HOLD, PlanningSettings, SpeedField, step_tables

RHO, CP, ZETA1, ZETA2 = 1030.0, 0.415, 9.113, -0.0365   # paper §IV


def p_g_kw(v, radius_m=10.0):
    """Paper eq. (13), kW, written out here rather than taken from mcttool.power."""
    return 0.5 * RHO * math.pi * radius_m**2 * CP * np.asarray(v, float) ** 3 / 1000.0


def pump_kwh(v_from, v_to, z_from, z_to):
    """Paper eqs. (14)-(15) over one 1 h step with dt1 = dt2 = T_p, kWh."""
    return ZETA1 * max(v_to - v_from, 0.0) + ZETA2 * min(z_to - z_from, 0.0)


class Scripted:
    """A planner that asks for given depths in turn, ignoring the forecast."""

    name = "scripted"

    def __init__(self, targets):
        self.targets = list(targets)
        self.k = 0

    def plan(self, t_s, depth_m, forecast):
        self.k += 1
        return self.targets[self.k - 1]


class Exact:
    """A forecaster that answers with the true speed at the lead times (std 0)."""

    def __init__(self, speed_field):
        self.field = speed_field

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None):
        times = t0_s + dt_s * np.arange(int(round(horizon_s / dt_s)) + 1)
        v = self.field.speed_at(times, depths)
        return Forecast(times, np.asarray(depths, float), v, np.zeros_like(v))


# A field linear in time and depth: c(z) + d t. Its hour means are the values at the hours'
# midpoints exactly, so an hour taken one step early or late shows as d * 3600 = 0.036 m/s.
D_PER_S = 1e-5


def c_of_z(z):
    return 2.0 - 0.005 * np.asarray(z, float)   # 1.8 m/s at 40 m, 1.75 m/s at 50 m


def linear_field(hours=12.0):
    t = np.arange(0.0, hours * 3600.0 + 1.0, 600.0)
    z = np.arange(0.0, 201.0, 5.0)
    return SpeedField(t, z, c_of_z(z)[None, :] + D_PER_S * t[:, None], name="linear")


def hour_mean_p_g_kw(z, t_start):
    """Exact time mean of P_G over [t_start, t_start + 1 h] on the linear field, kW."""
    a, b = c_of_z(z) + D_PER_S * t_start, c_of_z(z) + D_PER_S * (t_start + 3600.0)
    return float(p_g_kw(1.0) * (b**4 - a**4) / (4.0 * (b - a)))


def test_a_runs_energy_is_the_papers_eqs_12_to_15_by_hand():
    """50 -> 40 -> 40 -> 50 m from t0 = 2 h on c(z) + d t: step k generates over
    [t_k, t_k + 1 h] at the new depth, and its hold term charges the rise from the mean current
    of the hour before t_k at the old depth to the mean of step k at the new depth."""
    s = PlanningSettings(episode_steps=3)
    t0 = 7200.0
    f = linear_field()
    run = run_planner(Scripted([40.0, 40.0, 50.0]), Episode(f, t0, Exact(f)), s)
    np.testing.assert_array_equal(run.depths_m, [50.0, 40.0, 40.0, 50.0])
    np.testing.assert_array_equal(run.times_s, t0 + 3600.0 * np.arange(4))

    def v_mean(z, t_mid):    # hour mean = value at the hour's midpoint (linear in t)
        return float(c_of_z(z) + D_PER_S * t_mid)

    # the tables themselves: the trim current before step k is the mean of [t_k - 1 h, t_k],
    # after it the mean of [t_k, t_k + 1 h] (a shift of both by half an hour would leave the
    # pumping of a linear field unchanged, so the values are checked here)
    tab = step_tables(f, t0, 3, s)
    t_k = t0 + 3600.0 * np.arange(3)
    np.testing.assert_allclose(tab.v_start, c_of_z(s.depths)[None] + D_PER_S * (t_k - 1800.0)[:, None],
                               rtol=1e-12)
    np.testing.assert_allclose(tab.v_end, c_of_z(s.depths)[None] + D_PER_S * (t_k + 1800.0)[:, None],
                               rtol=1e-12)
    path = [50.0, 40.0, 40.0, 50.0]
    gen, pump = [], []
    for k in range(3):
        t_k = t0 + 3600.0 * k
        z_from, z_to = path[k], path[k + 1]
        gen.append(hour_mean_p_g_kw(z_to, t_k) * 1.0)   # kW times T_p = 1 h: kWh
        pump.append(pump_kwh(v_mean(z_from, t_k - 1800.0), v_mean(z_to, t_k + 1800.0), z_from, z_to))
    # the hand numbers: rise of 0.05 + 0.036 m/s and 10 m; then 0.036 m/s; then a free descent
    assert pump == pytest.approx([9.113 * 0.086 + 0.365, 9.113 * 0.036, 0.0], abs=1e-12)
    np.testing.assert_allclose(run.pump_kwh, pump, rtol=1e-9, atol=1e-12)
    # the trapezoid on the 10-min samples is within 5e-5 of the exact mean of v^3
    np.testing.assert_allclose(run.generated_kwh, gen, rtol=5e-5)
    np.testing.assert_allclose(run.net_kwh, np.array(gen) - np.array(pump), rtol=5e-5)


def _tiny_settings(steps=3):
    """Three planning depths, 40, 50, 60 m, a 10 m grid and a 3 h run."""
    return PlanningSettings(z_min_m=40.0, z_max_m=60.0, grid_m=10.0, dz_m=10.0,
                            episode_steps=steps)


def _random_field(seed: int, z_max_m: float, name: str) -> SpeedField:
    """8 h of hour-scale random speeds per depth (1.2-1.7 m/s), interpolated to 10-min samples,
    on 0..z_max_m every 5 m."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 8 * 3600.0 + 1.0, 600.0)
    z = np.arange(0.0, z_max_m + 1.0, 5.0)
    knots = 1.2 + 0.5 * rng.random((9, z.size))
    v = np.stack([np.interp(t, 3600.0 * np.arange(9), knots[:, j]) for j in range(z.size)], axis=1)
    return SpeedField(t, z, v, name=name)


def _by_hand_value(tab, path):
    """Net energy of a path on step tables, priced with this module's eqs. (12)-(15), kWh."""
    total = 0.0
    for k in range(len(path) - 1):
        i, j = path[k], path[k + 1]
        total += tab.gen_kw[k, j] - pump_kwh(tab.v_start[k, i], tab.v_end[k, j],
                                             tab.depths[i], tab.depths[j])
    return total


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_oracle_is_the_brute_force_optimum_of_a_3_hour_3_depth_run(seed):
    """All 27 action sequences from 50 m (clipped at 40 and 60 m), each priced by hand: the DP's
    value is the largest, the oracle's run through run_planner earns it, and no scripted
    sequence earns more."""
    s = _tiny_settings()
    f = _random_field(seed, 100.0, f"tiny {seed}")
    t0 = 3600.0
    tab = step_tables(f, t0, 3, s)
    start = 1   # 50 m
    best, best_path = -np.inf, None
    for actions in itertools.product((-1, 0, 1), repeat=3):
        path = [start]
        for a in actions:
            path.append(min(max(path[-1] + a, 0), 2))
        value = _by_hand_value(tab, path)
        if value > best:
            best, best_path = value, path
    sol = solve_dp(tab, s.power(), s)
    assert sol.value[0, start] == pytest.approx(best, rel=1e-12)
    assert _by_hand_value(tab, sol.path(start, s)) == pytest.approx(best, rel=1e-12)
    ep = Episode(f, t0, Exact(f))
    oracle = run_planner(OraclePlanner(s), ep, s)
    assert float(oracle.net_kwh.sum()) == pytest.approx(best, rel=1e-12)
    best_run = run_planner(Scripted([float(s.depths[i]) for i in best_path[1:]]), ep, s)
    assert float(best_run.net_kwh.sum()) == pytest.approx(best, rel=1e-12)
    for depth in (40.0, 50.0, 60.0):
        fixed = run_planner(FixedDepthPlanner(depth, s), ep, s)
        assert float(fixed.net_kwh.sum()) <= best + 1e-9


def test_a_larger_rotor_is_priced_with_its_own_area_everywhere():
    """A 12 m rotor sweeps 1.44 times the 10 m rotor's area: the true step tables (oracle and
    evaluation), the forecast tables (greedy, RH-DP) and the sampled DP's expected energies all
    generate 1.44 times as much on the same current."""
    ref = PlanningSettings.from_params(Params(), episode_steps=3)
    big = PlanningSettings.from_params(Params(R_rotor=12.0), episode_steps=3)
    f = linear_field()
    t0 = 7200.0
    for s, radius in ((ref, 10.0), (big, 12.0)):
        tab = step_tables(f, t0, 3, s)
        expected = [hour_mean_p_g_kw(z, t0 + 3600.0 * k) * (radius / 10.0) ** 2
                    for k in range(3) for z in s.depths]
        np.testing.assert_allclose(tab.gen_kw.ravel(), expected, rtol=5e-5)
        fc = Exact(f).forecast(t0, 3 * 3600.0, s.depths, dt_s=3600.0)
        ftab = forecast_tables(t0, fc, s, 3)
        p_ends = p_g_kw(fc.mean, radius)
        np.testing.assert_allclose(ftab.gen_kw, 0.5 * (p_ends[:-1] + p_ends[1:]), rtol=1e-12)
        q = expected_transition_energy(fc.mean[None], s.power(), s, t0)
        # holding: the current rises in time, so eq. (14) charges zeta1 dv and eq. (15) nothing
        v = fc.mean
        pump_hold = ZETA1 * np.maximum(v[1:] - v[:-1], 0.0)
        np.testing.assert_allclose(q[:, :, HOLD], 0.5 * (p_ends[:-1] + p_ends[1:]) - pump_hold,
                                   rtol=1e-12)
    # and the fixed-depth run's generated energy, through the evaluation
    run = run_planner(FixedDepthPlanner(50.0, big), Episode(f, t0, Exact(f)), big)
    hand = [hour_mean_p_g_kw(50.0, t0 + 3600.0 * k) * 1.44 for k in range(3)]
    np.testing.assert_allclose(run.generated_kwh, hand, rtol=5e-5)


@pytest.mark.parametrize("cls", [RecedingHorizonDPPlanner, SampledDPPlanner])
def test_a_horizon_of_zero_steps_is_refused_not_replaced_by_the_settings(cls):
    """horizon_steps = 0 is bad input (a DP over no step plans nothing): it is named, not
    silently taken as the settings' 2 steps; None still means the settings' horizon."""
    s = PlanningSettings()
    with pytest.raises(ValueError, match="horizon_steps = 0 must be an integer >= 1"):
        cls(s, horizon_steps=0)
    assert cls(s).horizon_steps == s.horizon_steps == 2
    assert cls(s, horizon_steps=5).horizon_steps == 5


def _floored_run(planner, f, t0, s, floor_m):
    """The closed loop's planning rule by hand: plan from the depth reached, then lower a
    target above the floor to the first grid depth at or below it; the path's indices."""
    grid = s.depths
    planner.reset(Episode(f, t0, Exact(f), depth_floor=lambda t: floor_m[int(round(
        (t - t0) / s.t_p_s))]))
    path, depth = [int(np.argmin(np.abs(grid - s.start_depth_m)))], s.start_depth_m
    for k in range(s.episode_steps):
        target = planner.plan(t0 + k * s.t_p_s, depth, None)
        depth = max(target, float(grid[grid >= floor_m[k] - 1e-9][0]))
        path.append(int(np.argmin(np.abs(grid - depth))))
    return path


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_oracle_under_a_depth_floor_is_the_brute_force_optimum_with_that_floor(seed):
    """With a floor that moves from 40 to 62 m and back (the loop lowers a target above it
    to the next grid depth below: 70 m), every action sequence from 50 m priced by hand under
    that rule: the floor-aware DP's value is the largest, and the oracle's run earns it."""
    s = PlanningSettings(z_min_m=40.0, z_max_m=80.0, grid_m=10.0, dz_m=10.0, episode_steps=4)
    floor_m = [40.0, 62.0, 62.0, 45.0]
    floor_idx = np.array([0, 3, 3, 1])
    f = _random_field(seed, 120.0, f"floored {seed}")
    t0 = 3600.0
    tab = step_tables(f, t0, 4, s)
    best = -np.inf
    for actions in itertools.product((-1, 0, 1), repeat=4):
        path = [1]
        for k, a in enumerate(actions):
            path.append(max(min(max(path[-1] + a, 0), 4), int(floor_idx[k])))
        best = max(best, _by_hand_value(tab, path))
    sol = solve_dp(tab, s.power(), s, floor_idx)
    assert sol.value[0, 1] == pytest.approx(best, rel=1e-12)
    path = _floored_run(OraclePlanner(s), f, t0, s, floor_m)
    assert _by_hand_value(tab, path) == pytest.approx(best, rel=1e-12)
    np.testing.assert_array_equal(path, sol.path(1, s, floor_idx))


def test_an_oracle_that_knows_the_floor_earns_more_than_one_whose_targets_are_lowered():
    """Best at 40 m, a second maximum at 80 m, the floor at 60 m all day: the oracle that
    ignores the floor keeps asking for 50 m and is held at 60 m; the one that knows it goes to
    80 m."""
    s = PlanningSettings(z_min_m=40.0, z_max_m=80.0, grid_m=10.0, dz_m=10.0, episode_steps=6)
    t = np.arange(0.0, 10 * 3600.0 + 1.0, 600.0)
    z = np.arange(0.0, 121.0, 5.0)
    profile = 2.0 - 0.01 * (z - 40.0) + 0.3 * np.exp(-0.5 * ((z - 80.0) / 8.0) ** 2)
    f = SpeedField(t, z, np.tile(profile, (t.size, 1)), name="two maxima")
    floor_m = [60.0] * 6
    tab = step_tables(f, 0.0, 6, s)
    aware = _floored_run(OraclePlanner(s), f, 0.0, s, floor_m)

    class Unaware(OraclePlanner):
        def reset(self, episode):
            super().reset(Episode(episode.field, episode.t0_s, episode.forecaster))

    unaware = _floored_run(Unaware(s), f, 0.0, s, floor_m)
    assert s.depths[unaware].tolist() == [50.0] + [60.0] * 6
    assert s.depths[aware][-1] == 80.0
    assert _by_hand_value(tab, aware) > _by_hand_value(tab, unaware) + 1.0


def test_the_closed_loop_gives_its_planner_the_depth_floor_it_lowers_targets_to():
    """PlannerReference hands the planner's reset the floor it applies after each plan."""
    from mcttool.sim.loop import PlannerReference

    class Keeps(FixedDepthPlanner):
        def reset(self, episode):
            self.episode = episode

    s = _tiny_settings()
    f = linear_field()
    floor = lambda t: 55.0   # noqa: E731
    planner = Keeps(60.0, s)
    ref = PlannerReference(planner, Exact(f), s, steps_per_plan=1800, start_depth_m=50.0,
                           depth_floor=floor)
    ref.reset(f, 0.0)
    assert planner.episode.depth_floor is floor and planner.episode.t0_s == 0.0


def test_a_forecast_mean_below_zero_is_priced_as_still_water():
    """A speed forecast dipping below 0 at one depth: its generation is 0 there, not the
    negative v^3, and its hold-depth cost is that of a rise from 0 m/s."""
    s = _tiny_settings(steps=2)
    t = np.array([0.0, 3600.0, 7200.0])
    z = s.depths
    mean = np.tile(np.array([1.5, 1.2, -0.3]), (3, 1))
    tab = forecast_tables(0.0, Forecast(t, z, mean, np.full_like(mean, 0.1)), s, 2)
    assert tab.gen_kw[0, 2] == 0.0 and tab.v_start[0, 2] == 0.0
    assert tab.gen_kw[0, 0] == pytest.approx(p_g_kw(1.5), rel=1e-9)
