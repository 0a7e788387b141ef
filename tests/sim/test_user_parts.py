"""A planner and a controller written outside mcttool (examples/user_parts.py) run through the
study's scenario file and through a sweep, named as "package.module:attr"."""

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mcttool import registry
from mcttool.sim.study import load_config, run_study

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SCENARIO = EXAMPLES / "user_parts.toml"


@pytest.fixture
def user_parts(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))


def test_import_paths_resolve_and_bad_ones_are_named(user_parts):
    assert "user_parts:BestForecastPlanner" in registry.PLANNERS
    assert callable(registry.PLANNERS.get("user_parts:BestForecastPlanner"))
    with pytest.raises(ValueError, match="cannot import module 'no_such_module'"):
        registry.PLANNERS.get("no_such_module:Planner")
    with pytest.raises(ValueError, match="has no attribute 'Nope'"):
        registry.CONTROLLERS.get("user_parts:Nope")
    with pytest.raises(ValueError, match="planner 'sideways' is not one of"):
        load_config(planners=["sideways"])


@pytest.mark.slow
def test_user_planner_and_controller_run_in_the_study(user_parts, tmp_path):
    config = load_config(SCENARIO, hours=1)
    summary = run_study(config, tmp_path / "out")
    assert summary["failed_runs"] == 0
    rows = summary["profiles"]["high"]
    assert set(rows) >= {"user_parts:BestForecastPlanner", "fixed_50m"}
    ds = xr.open_dataset(tmp_path / "out" / "results.nc")
    run = ds.sel(profile="high", planner="fixed_50m")
    # the PI controller held the depth (it has no MPC: no QP figures, no estimates)
    assert np.abs(run["z"].values - 50.0).max() < 5.0
    assert np.isnan(run["qp_solve_time"].values).all()
    assert int(ds.attrs.get("pi_steps", run.attrs.get("pi_steps", 1800))) == 1800
    mine = ds.sel(profile="high", planner="user_parts:BestForecastPlanner")
    assert np.isfinite(mine["P_net"].values).all()


@pytest.mark.slow
def test_user_planner_and_controller_run_in_a_sweep(user_parts, tmp_path):
    from mcttool.sweep.runner import run_sweep
    from mcttool.sweep.spec import load_spec

    spec_path = tmp_path / "sweep.toml"
    spec_path.write_text(f"""
name = "user parts"
kind = "closed_loop"
scenario = "{SCENARIO}"
[base]
hours = 1
[grid]
planner = ["user_parts:BestForecastPlanner"]
seed = [0, 1]
""")
    summary = run_sweep(load_spec(spec_path), tmp_path / "sweep", serial=True)
    assert summary["n_failed"] == 0 and summary["n_done"] == 2
    energies = [r["metrics"]["energy_kwh"] for r in summary["runs"]]
    assert all(e > 0 for e in energies)
    saved = json.loads((tmp_path / "sweep" / "sweep_summary.json").read_text())
    assert saved["n_done"] == 2
