"""The integrated online loop: a 1 h run of the study on the nonlinear plant, every output file,
parallel workers against serial, the scene in a headless browser."""

import json

import numpy as np
import pytest
import xarray as xr

from mcttool.power import pump_energy_j
from mcttool.sim.environment import FieldEnvironment
from mcttool.sim.study import load_config, run_study


@pytest.fixture(scope="module")
def one_hour(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    config = load_config(hours=1, profiles=["low"], planners=["fixed_50m", "oracle"],
                         forecaster="noisy_truth", jobs=1)
    summary = run_study(config, out)
    return out, summary


def test_outputs_written_and_readable(one_hour):
    out, summary = one_hour
    ds = xr.open_dataset(out / "results.nc")
    assert set(ds.sizes) >= {"profile", "planner", "time"}
    assert ds.sizes["time"] == 1800
    assert ds["z"].attrs["units"] == "m" and ds["P_gen"].attrs["units"] == "W"
    loaded = json.loads((out / "summary.json").read_text())
    row = loaded["profiles"]["low"]["fixed_50m"]
    for key in ("energy_kwh", "energy_gain_percent", "oracle_fraction", "rms_tracking_error_m",
                "max_abs_euler_deg", "constraint_violations", "qp_failures", "wall_s",
                "planning_model_kwh", "planning_model_gain_percent"):
        assert key in row
    assert row["planning_model_gain_percent"] == 0.0
    # the planner-only price of the path is the planning model's: same order as the plant's
    assert 0.7 < row["planning_model_kwh"] / row["energy_kwh"] < 1.3
    assert not (out / "runs").exists()            # every run is in results.nc
    for name in ("depth.png", "euler.png", "inputs.png", "current_map.png", "energy.png"):
        assert (out / name).stat().st_size > 20_000, name
    assert loaded["figures"] == ["depth.png", "euler.png", "inputs.png", "current_map.png",
                                 "energy.png"]
    report = (out / "report.html").read_text()
    assert report.count("data:image/png;base64,") == 5
    assert "<td>oracle</td>" in report and "<td>fixed_50m</td>" in report
    assert 'href="scene.html"' in report
    scene = (out / "scene.html").read_text()
    assert scene.startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in scene
    # the truth field and the forecasts the figures are drawn from
    assert ds["field_speed"].dims[-2:] == ("field_time", "field_depth")
    assert np.isfinite(ds["plan_forecast_mean"]).all() and (ds["plan_forecast_std"] >= 0).all()


def test_invariants_of_the_run(one_hour):
    out, summary = one_hour
    ds = xr.open_dataset(out / "results.nc")
    for name in ("z", "B_f", "B_a", "tau_em", "P_gen", "P_net", "z_hat"):
        assert np.isfinite(ds[name]).all(), name
    for planner, row in summary["profiles"]["low"].items():
        assert row["constraint_violations"] == 0
        # bookkeeping: generated - pumped = net, from the stored power series
        Ts = ds.attrs["Ts"]
        run = ds.sel(profile="low", planner=planner)
        net = float(run["P_net"].sum()) * Ts / 3.6e6
        assert row["energy_kwh"] == pytest.approx(row["generated_kwh"] - row["pump_kwh"])
        assert row["energy_kwh"] == pytest.approx(net, rel=1e-9)
        assert 0.5 * 3 * 50 < row["generated_kwh"] < 700          # 1 h of a 700 kW turbine
    assert summary["profiles"]["low"]["fixed_50m"]["energy_gain_percent"] == 0.0


def test_study_scene_draws_in_headless_chromium(one_hour, tmp_path):
    import re

    from _browser import _chromium, _rgb, _screenshot

    browser = _chromium()
    if browser is None:
        pytest.skip("no Chromium binary (chromium-headless-shell)")
    out, _ = one_hour
    console = _screenshot(browser, out / "scene.html", tmp_path / "s.png", 1500, tmp_path)
    assert not [ln for ln in console if re.search(r"uncaught|error|THREE\.", ln, re.I)]
    assert _rgb(tmp_path / "s.png").std() > 0.05        # a canvas with content


def test_parallel_workers_give_the_serial_numbers(tmp_path):
    """Each profile is a pure function of the configuration: 2 worker processes = 1 process."""
    kw = dict(hours=1, profiles=["low", "high"], planners=["fixed_50m"],
              forecaster="noisy_truth", solver="daqp")
    serial = run_study(load_config(jobs=1, **kw), tmp_path / "serial")
    parallel = run_study(load_config(jobs=2, **kw), tmp_path / "parallel")
    for profile in ("low", "high"):
        a = serial["profiles"][profile]["fixed_50m"]
        b = parallel["profiles"][profile]["fixed_50m"]
        assert a["energy_kwh"] == b["energy_kwh"]
        assert a["rms_tracking_error_m"] == b["rms_tracking_error_m"]
    xs = xr.open_dataset(tmp_path / "serial" / "results.nc")
    xp = xr.open_dataset(tmp_path / "parallel" / "results.nc")
    np.testing.assert_array_equal(xs["z"].values, xp["z"].values)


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


def test_scenario_file_replaces_data_start_and_mpc_weights(tmp_path):
    """A scenario file can bring its own current record (any profile label), start hour and MPC
    settings; every one of them reaches the run."""
    from mcttool.ocean.synthetic import synthetic_gulf_stream

    data = synthetic_gulf_stream(days=3.0, shear="high", seed=4)
    path = data.to_netcdf(tmp_path / "my_adcp.nc")
    spec = tmp_path / "scenario.toml"
    spec.write_text(f"""
hours = 1
day = 2
start_hour = 6.5
profiles = ["site_a"]
planners = ["fixed_50m"]
start_depth_m = 45.0
forecaster = "noisy_truth"
solver = "daqp"
jobs = 1
data = {{ site_a = "{path}" }}
truth_lowpass_s = 3600
mpc = {{ depth_rate_max = 0.02, r_delta = [2.0, 2.0, 1.0] }}
""")
    config = load_config(spec)
    summary = run_study(config, tmp_path / "out")
    assert summary["failed_runs"] == 0
    ds = xr.open_dataset(tmp_path / "out" / "results.nc")
    assert list(ds["profile"].values) == ["site_a"]
    assert ds["time"].values[0] == pytest.approx(2 * 86400 + 6.5 * 3600)
    # the true current at the turbine is the file's (1 h running mean) at that time and depth
    from mcttool.sim.run import RunParts
    truth = RunParts(config).truth("site_a")
    k = 900
    z = float(ds["z"].values[0, 0, k])
    t = float(ds["time"].values[k])
    expected = truth.speed_at([t], [z])[0, 0]
    assert float(ds["U_c"].values[0, 0, k]) == pytest.approx(expected, rel=1e-6)
    # the MPC override: the reference from the 45 m start to the planned 50 m ramps at 0.02 m/s
    steps = np.diff(ds["z_ref_shaped"].values[0, 0])
    assert steps.max() == pytest.approx(0.02 * 2.0, rel=1e-9)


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


def test_study_command_prints_the_table_and_json(tmp_path, capsys):
    from mcttool.cli import main

    spec = tmp_path / "quick.toml"
    spec.write_text('profiles = ["low"]\nplanners = ["fixed_50m"]\nforecaster = "noisy_truth"\n'
                    'solver = "daqp"\njobs = 1\n')
    args = ["study", "paper", "--hours", "1", "--scenario", str(spec), "--quiet"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "fixed_50m" in out and "net kWh" in out
    assert main([*args, "--out", str(tmp_path / "b"), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["failed_runs"] == 0
    assert rec["profiles"]["low"]["fixed_50m"]["constraint_violations"] == 0
    assert (tmp_path / "b" / "report.html").is_file()


def test_a_run_does_not_depend_on_the_runs_before_it(tmp_path):
    """The controller is shared by a profile's runs: the oracle's run after the fixed-depth one
    equals the oracle's run alone, sample for sample."""
    kw = dict(hours=1, profiles=["low"], forecaster="noisy_truth", solver="daqp", jobs=1)
    run_study(load_config(planners=["fixed_50m", "oracle"], **kw), tmp_path / "both")
    run_study(load_config(planners=["oracle"], **kw), tmp_path / "alone")
    both = xr.open_dataset(tmp_path / "both" / "results.nc").sel(profile="low", planner="oracle")
    alone = xr.open_dataset(tmp_path / "alone" / "results.nc").sel(profile="low",
                                                                   planner="oracle")
    for name in ("z", "B_f", "tau_em", "z_hat", "P_net", "z_ref_shaped"):
        np.testing.assert_array_equal(both[name].values, alone[name].values, err_msg=name)
