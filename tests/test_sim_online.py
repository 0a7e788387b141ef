"""The integrated online loop: a 1 h run of the study on the nonlinear plant."""

import json

import numpy as np
import pytest
import xarray as xr

from mcttool.sim.online import environment_at, pump_energy_j
from mcttool.sim.study import load_config, run_study


@pytest.fixture(scope="module")
def one_hour(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    config = load_config(hours=1, profiles=["low"], planners=["fixed_50m", "oracle"],
                         forecaster="noisy_truth")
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
                "max_abs_euler_deg", "constraint_violations", "qp_failures", "wall_s"):
        assert key in row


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


def test_pumping_costs_only_when_emptying():
    from mcttool.params import Params

    p = Params.preset("as_coded")
    assert pump_energy_j([0.5, 0.5], [0.4, 0.45], 35.0, p) == 0.0      # filling is free
    e = pump_energy_j([0.5, 0.5], [0.6, 0.5], 35.0, p)
    # (p_atm + rho g z) V dB / eta_p: fact sheet §11.1
    assert e == pytest.approx((101e3 + p.rho * p.g * 35.0) * 31.25 * 0.1 / 0.75)


def test_environment_keeps_the_deep_cable_in_moving_water():
    from mcttool.planning.problem import SpeedField

    depths = np.arange(0.0, 401.0, 5.0)
    speed = np.tile(np.clip(2.0 - 0.02 * depths, 0.0, None), (3, 1))     # 0 below 100 m
    field = SpeedField(np.array([0.0, 600.0, 1200.0]), depths, speed)
    u_c, shear, chi = environment_at(field, 300.0, 50.0, 325.0)
    assert u_c == pytest.approx(1.0)
    assert u_c + shear * (325.0 - 50.0) == pytest.approx(0.2 * u_c)
    with pytest.raises(ValueError, match="outside the field"):
        environment_at(field, 5000.0, 50.0, 325.0)
    assert chi == 0.0


def test_bad_study_configuration_is_named(tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text("hours = 2\nplanerz = ['dqn']\n")
    with pytest.raises(ValueError, match="unknown key.*planerz"):
        load_config(bad)
    with pytest.raises(ValueError, match="planner 'greedy'"):
        load_config(planners=["greedy"])
    with pytest.raises(ValueError, match="held-out day"):
        load_config(day=3)
