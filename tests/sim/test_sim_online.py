"""The integrated online loop: a 1 h run of the study on the nonlinear plant, every output file,
parallel workers against serial, the scene in a headless browser."""

import json

import numpy as np
import pytest
import xarray as xr

from mcttool.sim.study import load_config, run_study



pytestmark = pytest.mark.slow   # integration runs of the nonlinear closed loop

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
    manifest = json.loads((out / "mcttool-study.json").read_text())
    assert manifest["state"] == "complete"
    for key in ("low/fixed_50m", "low/oracle"):    # each run kept with its configuration hash
        assert (out / manifest["runs"][key]["file"]).is_file()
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


@pytest.mark.browser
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
