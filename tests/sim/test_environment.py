"""The study's parts that need no closed-loop run: the true field, the pump law, the plant's
environment from a field (speed, shear, direction), configuration errors."""

import numpy as np
import pytest

from mcttool.power import pump_energy_j
from mcttool.sim.environment import FieldEnvironment
from mcttool.sim.study import load_config


def test_truth_field_is_the_running_mean():
    from mcttool.planning.problem import SpeedField

    t = np.arange(0.0, 86400.0, 600.0)
    depths = np.array([0.0, 50.0, 100.0])
    rng = np.random.default_rng(0)
    speed = 1.5 + 0.2 * rng.standard_normal((t.size, depths.size))
    f = SpeedField(t, depths, np.abs(speed))
    lp = f.lowpassed(3600.0)
    # a 1 h running mean of 10-min samples: 6 samples, std down by about sqrt(6)
    assert lp.speed[10:-10].std() < 0.55 * f.speed[10:-10].std()
    assert lp.speed.mean() == pytest.approx(f.speed.mean(), rel=0.01)
    k = 50
    assert lp.speed[k, 1] == pytest.approx(f.speed[k - 3:k + 3, 1].mean())


def test_pumping_costs_only_when_emptying():
    from mcttool.params import Params

    p = Params()
    assert pump_energy_j(-0.15, 35.0, p) == 0.0      # flooding is free
    e = pump_energy_j(0.1, 35.0, p)
    # (p_atm + rho g z) V dB / eta_p: fact sheet §11.1
    assert e == pytest.approx((101e3 + p.rho * p.g * 35.0) * 31.25 * 0.1 / 0.75)
    # the pump data are the turbine's: a larger tank, a lower efficiency cost more per fill
    assert pump_energy_j(0.1, 35.0, p.replace(V_tank=40.0)) == pytest.approx(e * 40.0 / 31.25)
    assert pump_energy_j(0.1, 35.0, p.replace(pump_efficiency=0.5)) == pytest.approx(e * 1.5)


def test_environment_keeps_the_deep_cable_in_moving_water():
    from mcttool.planning.problem import SpeedField

    depths = np.arange(0.0, 401.0, 5.0)
    speed = np.tile(np.clip(2.0 - 0.02 * depths, 0.0, None), (3, 1))     # 0 below 100 m
    field = SpeedField(np.array([0.0, 600.0, 1200.0]), depths, speed)
    env = FieldEnvironment(field, 325.0)
    u_c, shear, chi = env.at_depth(300.0, 50.0)
    assert u_c == pytest.approx(1.0)
    assert u_c + shear * (325.0 - 50.0) == pytest.approx(0.2 * u_c)
    with pytest.raises(ValueError, match="outside the field"):
        env.at_depth(5000.0, 50.0)
    assert chi == 0.0


def test_environment_gives_the_direction_from_the_mooring_axis():
    from mcttool.planning.problem import SpeedField

    depths = np.arange(0.0, 401.0, 5.0)
    t = np.array([0.0, 600.0, 1200.0])
    speed = np.full((3, depths.size), 1.5)
    direction = np.deg2rad(np.array([[10.0], [10.0], [30.0]])) * np.ones(depths.size)
    field = SpeedField(t, depths, speed, direction=direction)
    env = FieldEnvironment(field, 325.0, axis=np.deg2rad(10.0))
    assert env.at_depth(0.0, 50.0)[2] == pytest.approx(0.0, abs=1e-12)
    assert env.at_depth(1200.0, 50.0)[2] == pytest.approx(np.deg2rad(20.0))
    # halfway in time the interpolated velocity turns by about half the angle
    assert np.rad2deg(env.at_depth(900.0, 50.0)[2]) == pytest.approx(10.0, abs=0.2)


def test_bad_study_configuration_is_named(tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text("hours = 2\nplanerz = ['dqn']\n")
    with pytest.raises(ValueError, match="unknown key.*planerz"):
        load_config(bad)
    with pytest.raises(ValueError, match="planner 'sideways' is not one of"):
        load_config(planners=["sideways"])
    with pytest.raises(ValueError, match="held-out day"):
        load_config(day=3)
    with pytest.raises(ValueError, match="jobs = 0"):
        load_config(jobs=0)
    with pytest.raises(ValueError, match="truth_lowpass_s"):
        load_config(truth_lowpass_s=-5.0)
    with pytest.raises(ValueError, match="solver 'cplex'"):
        load_config(solver="cplex")


def test_scenario_errors_name_the_key(tmp_path):
    with pytest.raises(ValueError, match="mpc setting 'horizon'"):
        load_config(mpc={"horizon": 10})
    with pytest.raises(ValueError, match="Nc"):
        load_config(mpc={"N": 5, "Nc": 10})
    with pytest.raises(ValueError, match="does not exist"):
        load_config(data={"site": str(tmp_path / "missing.nc")}, profiles=["site"])
    with pytest.raises(ValueError, match="profile 'site' is not one of"):
        load_config(profiles=["site"])
    with pytest.raises(ValueError, match="start_hour"):
        load_config(start_hour=24.0)
    bad = tmp_path / "s.toml"
    bad.write_text("mpc = 3\n")
    with pytest.raises(ValueError, match="'mpc' must be a table"):
        load_config(bad)


def test_a_users_record_is_checked_before_any_run(tmp_path):
    """A record that does not reach the turbine's depths, or is shorter than the run, is refused
    when the study loads it, naming what is missing."""
    from mcttool.ocean.field import CurrentField
    from mcttool.sim.run import RunParts

    times = np.datetime64("2017-09-07") + np.arange(3 * 144) * np.timedelta64(10, "m")
    shallow = tmp_path / "shallow.nc"
    depths = np.arange(0.0, 101.0, 5.0)
    CurrentField.from_arrays(times, depths, np.full((times.size, depths.size), 1.5)).to_netcdf(
        shallow)
    config = load_config(hours=1, day=2, profiles=["site"], data={"site": str(shallow)},
                         forecaster="noisy_truth")
    with pytest.raises(ValueError, match="205"):
        RunParts(config).field("site")
    deep = tmp_path / "deep.nc"
    depths = np.arange(0.0, 301.0, 5.0)
    CurrentField.from_arrays(times, depths, np.full((times.size, depths.size), 1.5)).to_netcdf(
        deep)
    with pytest.raises(ValueError, match="deep.nc of profile 'site': record spans 0..71.83 h; "
                                         "a 30 h run from 48 h needs up to 78 h"):
        load_config(hours=30, day=2, profiles=["site"], data={"site": str(deep)},
                    forecaster="noisy_truth")
    ok = load_config(hours=1, day=2, profiles=["site"], data={"site": str(deep)},
                     forecaster="noisy_truth")
    assert RunParts(ok).field("site").depths[-1] == 300.0
