"""Params is the one source of the turbine's numbers: a sweep of a Params field reaches the
planner's depth limits and the pumping cost, not only the plant."""

import numpy as np
import pytest

from mcttool.params import Params
from mcttool.planning.problem import PlanningSettings
from mcttool.sweep.runner import run_sweep
from mcttool.sweep.spec import load_spec


def test_planning_limits_follow_the_seabed_and_the_cable():
    assert PlanningSettings.from_params(Params()).z_max_m == 200.0
    assert PlanningSettings.from_params(Params(z_anchor=200.0)).z_max_m == 175.0
    assert PlanningSettings.from_params(Params(L_cable=150.0)).z_max_m == 150.0
    with pytest.raises(ValueError, match="z_max <= 175.0 m"):
        PlanningSettings(z_max_m=200.0, params=Params(z_anchor=200.0))


def _field(path, speed_of):
    from mcttool.ocean.field import CurrentField

    depths = np.arange(0.0, 321.0, 5.0)
    times = np.datetime64("2017-09-07") + np.arange(0, 3 * 144) * np.timedelta64(10, "m")
    hours = np.arange(times.size) / 6.0
    speed = speed_of(hours[:, None], depths[None, :]) * np.ones((times.size, depths.size))
    CurrentField.from_arrays(times, depths, speed).to_netcdf(path)
    return path


@pytest.fixture(scope="module")
def deep_fast_field(tmp_path_factory):
    """Three days of a current that is fastest at depth (a planner should go down)."""
    return _field(tmp_path_factory.mktemp("field") / "deep_fast.nc",
                  lambda h, z: 0.8 + 0.004 * z)


@pytest.fixture(scope="module")
def rising_field(tmp_path_factory):
    """A current uniform in depth that rises and falls with a 12 h period (re-trim costs)."""
    return _field(tmp_path_factory.mktemp("field") / "rising.nc",
                  lambda h, z: 1.5 + 0.2 * np.sin(2 * np.pi * h / 12.0))


def _sweep(tmp_path, field, grid: str, planner: str, power_model: str = "paper"):
    scenario = tmp_path / "scenario.toml"
    scenario.write_text(f'hours = 24\nday = 1\nprofiles = ["site"]\nforecaster = "noisy_truth"\n'
                        f'data = {{ site = "{field}" }}\n')
    spec = tmp_path / "sweep.toml"
    spec.write_text(f'kind = "planner"\nscenario = "{scenario}"\n[base]\nplanner = "{planner}"\n'
                    f'"planning.power_model" = "{power_model}"\n[grid]\n{grid}\n')
    return run_sweep(load_spec(spec), tmp_path / "out", serial=True)


@pytest.mark.slow
def test_a_sweep_of_the_anchor_depth_moves_the_planners_depth_range(tmp_path, deep_fast_field):
    s = _sweep(tmp_path, deep_fast_field, '"params.z_anchor" = [325.0, 200.0]', "oracle")
    assert s["n_failed"] == 0
    deepest = {r["coords"]["params.z_anchor"]: r["metrics"]["mean_depth_m"] for r in s["runs"]}
    assert deepest[200.0] < deepest[325.0]
    import xarray as xr
    for r in s["runs"]:
        with xr.open_dataset(tmp_path / "out" / "runs" / f"{r['run_id']}.nc") as ds:
            limit = 175.0 if r["coords"]["params.z_anchor"] == 200.0 else 200.0
            assert ds["depth_m"].max() == limit      # the oracle goes as deep as it may


def test_a_sweep_of_the_pump_data_changes_the_pumping_cost(tmp_path, rising_field):
    """The pump model charges (p_atm + rho g z) V dB / eta_p: halving the efficiency doubles
    the cost; a twice larger tank moves half the fill for the same water, so costs the same."""
    s = _sweep(tmp_path, rising_field,
               '"params.pump_efficiency" = [0.75, 0.375]\n"params.V_tank" = [31.25, 62.5]',
               "fixed_50m", power_model="pump")
    assert s["n_failed"] == 0
    pump = {(r["coords"]["params.pump_efficiency"], r["coords"]["params.V_tank"]):
            r["metrics"]["pump_kwh"] for r in s["runs"]}
    assert pump[(0.75, 31.25)] > 0
    assert pump[(0.375, 31.25)] == pytest.approx(2.0 * pump[(0.75, 31.25)], rel=1e-12)
    assert pump[(0.75, 62.5)] == pytest.approx(pump[(0.75, 31.25)], rel=1e-12)
