"""A study run plans over its own hours: the oracle's DP covers the run, however long, and
reads no field beyond its end."""

import json

import numpy as np
import pytest
import xarray as xr

from mcttool.params import Params
from mcttool.planning.problem import PlanningSettings, run_steps
from mcttool.sim.run import check_fields, run_one
from mcttool.sim.study import load_config

HERE = __name__


def test_the_settings_of_a_run_have_its_steps():
    base = PlanningSettings.from_params(Params())
    assert base.episode_steps == 24
    assert base.for_hours(26).episode_steps == 26
    assert base.for_hours(2.0).episode_steps == 2
    assert base.for_hours(26) == PlanningSettings.from_params(Params(), episode_steps=26)
    assert run_steps(3, 1800.0) == 6
    for hours in (1.5, 0.0, -1.0):
        with pytest.raises(ValueError, match=rf"hours = {hours:g} must be a positive whole "
                                             r"number of planning steps of 1 h"):
            base.for_hours(hours)


def test_the_oracle_of_a_26_h_run_plans_at_hour_25():
    from mcttool import registry
    from mcttool.planning.env import Episode

    field = registry.FIELDS.build("low")
    settings = PlanningSettings.from_params(Params()).for_hours(26)
    oracle = registry.PLANNERS.build("oracle", settings)
    t0_s = 21 * 86400.0
    oracle.reset(Episode(field, t0_s, None, "low"))
    z = oracle.plan(t0_s + 25 * 3600.0, 50.0, None)
    assert abs(z - 50.0) <= settings.dz_m
    with pytest.raises(ValueError, match=r"outside the oracle's run \(step 26\)"):
        oracle.plan(t0_s + 26 * 3600.0, 50.0, None)


class TwoHourField:
    """A user's field of day 1's first two hours (and the day before, as a record would
    hold): 1.8 m/s at the surface falling with depth, flowing north."""

    def __init__(self):
        self.times_s = np.arange(0.0, 26 * 3600.0 + 1.0, 600.0)
        self.depths = np.arange(0.0, 301.0, 10.0)

    def speed_at(self, t, z):
        t, z = np.atleast_1d(t), np.atleast_1d(z)
        return np.broadcast_to(1.8 - 0.002 * z[None, :], (t.size, z.size)).copy()

    def direction_at(self, t, z):
        return np.zeros((np.atleast_1d(t).size, np.atleast_1d(z).size))


def two_hour_field(**options):
    return TwoHourField()


def test_a_two_hour_oracle_run_needs_two_hours_of_field():
    """The oracle of a 2 h run solves over the run's 2 steps, not the 24 of a default episode:
    a field that ends with the run passes the up-front check and runs."""
    profile = f"{HERE}:two_hour_field"
    config = load_config(profiles=[profile], planners=["oracle"], forecaster="persistence",
                         solver="daqp", sea_state="calm", hours=2, day=1, jobs=1)
    check_fields(config)
    ds = run_one(config, profile, "oracle")
    assert ds["plan_time"].values.tolist() == [86400.0, 86400.0 + 3600.0]
    assert np.isfinite(ds["P_net"].values).all()


def test_hours_that_are_not_whole_planning_steps_are_refused_up_front():
    config = load_config(profiles=["low"], planners=["oracle"], forecaster="persistence",
                         hours=1.5, jobs=1)
    with pytest.raises(ValueError, match=r"hours = 1.5 must be a positive whole number of "
                                         r"planning steps of 1 h"):
        check_fields(config)


@pytest.mark.slow
def test_a_26_h_study_runs_the_oracle_past_hour_24(tmp_path, capsys):
    from mcttool.cli import main

    spec = tmp_path / "long.toml"
    spec.write_text('profiles = ["low"]\nplanners = ["oracle"]\nforecaster = "persistence"\n'
                    'solver = "daqp"\nsea_state = "calm"\njobs = 1\n')
    rc = main(["study", "paper", "--hours", "26", "--scenario", str(spec), "--quiet",
               "--json", "--out", str(tmp_path / "out")])
    summary = json.loads(capsys.readouterr().out)
    assert rc == 0 and summary["failed_runs"] == 0
    ds = xr.open_dataset(tmp_path / "out" / "results.nc").sel(profile="low", planner="oracle")
    plans = ds["plan_time"].values
    assert plans.size == 26 and plans[-1] - plans[0] == 25 * 3600.0
    assert ds["time"].values[-1] - ds["time"].values[0] == pytest.approx(26 * 3600.0, abs=10.0)
