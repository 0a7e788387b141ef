"""``mcttool plan train|evaluate``: the JSON contract, reproducible files, errors with exit code 1."""

import json

import numpy as np
import pytest

from mcttool.cli import main

PLANNERS = ("dqn", "fixed_50m", "greedy", "oracle", "rh_dp_gp", "sample_dp", "fixed_40m")
FIELDS = ("energy_kwh", "gain_percent", "gain_over_fixed_40m_percent", "oracle_fraction", "pump_kwh")


def test_evaluate_json_has_the_contract_shape(capsys, tmp_path):
    rc = main(["plan", "evaluate", "--json", "--days", "40", "--forecaster", "noisy_truth",
               "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    res = json.loads(out)  # exactly one JSON object on stdout
    assert out.count("\n") == 1
    assert set(PLANNERS) <= set(res["planners"])
    for name in PLANNERS:
        assert set(FIELDS) <= set(res["planners"][name])
    assert isinstance(res["days"], list) and len(res["days"]) == 2  # one day, two profiles
    p = res["planners"]
    assert p["fixed_50m"]["gain_percent"] == 0.0
    assert p["oracle"]["oracle_fraction"] == pytest.approx(1.0)
    for name in PLANNERS:
        assert p[name]["energy_kwh"] <= p["oracle"]["energy_kwh"] + 1e-9
        assert p[name]["pump_kwh"] >= 0.0
    # One object per horizon; the top-level planners are the 24 h result.
    assert [h["horizon_h"] for h in res["horizons"]] == [24, 200]
    assert res["horizons"][0]["planners"] == p
    for horizon in res["horizons"]:
        hp = horizon["planners"]
        assert set(PLANNERS) <= set(hp)
        for name in PLANNERS:
            assert set(FIELDS) <= set(hp[name])
            assert hp[name]["energy_kwh"] <= hp["oracle"]["energy_kwh"] + 1e-9
        assert hp["fixed_40m"]["gain_over_fixed_40m_percent"] == 0.0
        assert set(horizon["by_profile"]) == {"summer", "winter"}
        pays = horizon["where_oracle_gains_over_fixed_40m"]
        assert pays["n_runs"] == 0 or pays["fraction"]["oracle"] == pytest.approx(1.0)
        for row in horizon["runs"]:
            # kWh: no more than the 700 kW rating over the run
            assert 0.0 < row["planners"]["oracle"]["energy_kwh"] < 700.0 * horizon["horizon_h"]
    assert len(res["horizons"][1]["runs"]) == 2  # one 200 h run per profile from day 40
    for f in ("evaluation.json", "paths.nc", "paths_summer.png", "paths_winter.png", "paths_200h.nc",
              "paths_200h_summer.png"):
        assert (tmp_path / f).exists()
    # One run per profile and horizon: a profile's summary is its own run's figures, not the
    # other profile's nor both runs' mean; paths.nc's per-step energies add up to the run's.
    import xarray as xr

    for horizon, nc in zip(res["horizons"], ("paths.nc", "paths_200h.nc")):
        for row in horizon["runs"]:
            mine = horizon["by_profile"][row["profile"]]
            for name in PLANNERS:
                assert mine[name]["energy_kwh"] == pytest.approx(row["planners"][name]["energy_kwh"])
                assert mine[name]["pump_kwh"] == pytest.approx(row["planners"][name]["pump_kwh"])
        with xr.open_dataset(tmp_path / nc) as ds:
            for i, row in enumerate(horizon["runs"]):
                for name in PLANNERS:
                    assert float(ds.net_energy.sel(run=i, planner=name).sum()) == pytest.approx(
                        row["planners"][name]["energy_kwh"])
                    assert float(ds.pump_energy.sel(run=i, planner=name).sum()) == pytest.approx(
                        row["planners"][name]["pump_kwh"])
    # noisy truth without --noise: the model's training noise is what the forecasts had
    from mcttool.planning.dqn import DEFAULT_MODEL

    meta = json.loads(DEFAULT_MODEL.with_suffix(".json").read_text())
    assert res["noise_fraction"] == meta["dqn_settings"]["noise_fraction"]


def test_train_writes_a_loadable_model_with_metadata(capsys, tmp_path):
    from mcttool.planning.dqn import DQNPlanner

    path = tmp_path / "small.zip"
    rc = main(["plan", "train", "--timesteps", "300", "--forecaster", "noisy_truth", "--seed", "4",
               "--out", str(path), "--no-progress", "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert res["model"] == str(path) and res["seed"] == 4
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["seed"] == 4 and meta["dqn_settings"]["total_timesteps"] == 300
    # the command that reproduces it spells out the noise of its noisy-truth forecaster
    assert meta["command"].startswith("mcttool plan train") and "--noise 0.05" in meta["command"]
    DQNPlanner.load(path)


@pytest.mark.parametrize("argv, message", [
    (["plan", "evaluate", "--days", "5"], "day 5 is not a held-out day"),
    (["plan", "evaluate", "--model", "/nonexistent/m.zip"], "does not exist"),
    (["plan", "train", "--timesteps", "0", "--out", "m.zip"], "--timesteps 0 must be >= 1"),
    (["plan", "evaluate", "--horizons", "200"], "must include 24"),
])
def test_bad_input_exits_1_with_a_message(argv, message, capsys):
    assert main(argv) == 1
    assert message in capsys.readouterr().err


def test_where_planning_pays_counts_only_runs_the_oracle_improves_by_1_percent():
    from mcttool.planning.report import where_planning_pays

    def run(oracle, top, dqn):
        return {"planners": {"oracle": {"energy_kwh": oracle}, "fixed_40m": {"energy_kwh": top},
                             "dqn": {"energy_kwh": dqn}}}

    res = where_planning_pays([run(103.0, 100.0, 101.5), run(100.5, 100.0, 90.0)])
    assert res["n_runs"] == 1  # the 0.5 % run does not count, however badly the DQN does on it
    assert res["fraction"] == {"oracle": 1.0, "fixed_40m": 0.0, "dqn": 0.5}


def _pays_run(oracle, top, dqn):
    return {"planners": {"oracle": {"energy_kwh": oracle}, "fixed_40m": {"energy_kwh": top},
                         "dqn": {"energy_kwh": dqn}}}


def test_where_planning_pays_measures_the_oracles_gain_in_percent_of_fixed_40m_from_the_threshold_on():
    """The qualifying gain is 100 (E_oracle / E_40m - 1): 101 vs 100 kWh is 1 % and counts
    (measured on the oracle's energy it would be 0.99 %), 100.75 vs 100 is 0.75 % and does not;
    a gain equal to the threshold counts; with no qualifying run every fraction is NaN."""
    import math

    from mcttool.planning.report import where_planning_pays

    res = where_planning_pays([_pays_run(101.0, 100.0, 100.5), _pays_run(100.75, 100.0, 100.75)])
    assert res["n_runs"] == 1 and res["threshold_percent"] == 1.0
    assert res["fraction"]["dqn"] == pytest.approx(0.5)
    res = where_planning_pays([_pays_run(150.0, 100.0, 125.0)], threshold_percent=50.0)
    assert res["n_runs"] == 1 and res["fraction"]["dqn"] == pytest.approx(0.5)
    res = where_planning_pays([_pays_run(100.2, 100.0, 100.2)])
    assert res["n_runs"] == 0 and all(math.isnan(v) for v in res["fraction"].values())


def _speed_field(days, held_out, start_time=None):
    """An hourly field of ``days`` days on two depths, with its held-out days stated."""
    from mcttool.planning.problem import SpeedField

    t = np.arange(0.0, days * 86400.0 + 1.0, 3600.0)
    attrs = {"train_days": [0.0, held_out[0]], "held_out_days": list(held_out)}
    if start_time:
        attrs["start_time"] = start_time
    return SpeedField(t, np.array([30.0, 210.0]), np.full((t.size, 2), 1.5), name="f", attrs=attrs)


def test_run_starts_keep_to_the_held_out_days_and_fit_the_run():
    """Runs start at 00:00 of the held-out days they fit in (a 6 h run fits on a day a 24 h one
    does not), and 200 h runs go back to back within the held-out days even where the field
    goes on after them."""
    from mcttool.planning.report import run_starts

    day = 86400.0
    f = _speed_field(20.0, (2.0, 12.0))                  # held out 2..12, data to day 20
    assert run_starts(f, 200) == [2 * day]               # 240 h held out: one 200 h run
    assert run_starts(f, 24) == [d * day for d in range(2, 12)]
    g = _speed_field(6.5, (2.0, 7.0))                    # the field ends at noon of day 6
    assert run_starts(g, 24) == [d * day for d in range(2, 6)]
    assert run_starts(g, 6) == [d * day for d in range(2, 7)]
    with pytest.raises(ValueError, match="holds 108 h from its first held-out day 2; a 200 h run "
                                         "needs 200 h"):
        run_starts(g, 200)


def test_held_out_runs_are_labelled_with_their_start_day_and_date():
    """Back-to-back 200 h runs from day 2 of a field that starts on 2017-09-07 start on day 2
    (2017-09-09) and 2 d + 200 h = day 10 and 8 h (2017-09-17)."""
    from types import SimpleNamespace

    from mcttool.planning.data import make_forecaster_factory
    from mcttool.planning.env import HistoricalEpisodes
    from mcttool.planning.problem import PlanningSettings
    from mcttool.planning.report import held_out_episodes

    f = _speed_field(20.0, (2.0, 20.0), start_time="2017-09-07T00:00:00")
    source = HistoricalEpisodes([f], PlanningSettings(episode_steps=24),
                                forecaster_factory=make_forecaster_factory("noisy_truth"))
    episodes, labels = held_out_episodes(SimpleNamespace(fields={"site": f}, source=source), 200, None)
    assert [ep.t0_s for ep in episodes] == [2 * 86400.0, 2 * 86400.0 + 200 * 3600.0]
    assert labels == [{"profile": "site", "day": 2, "date": "2017-09-09"},
                      {"profile": "site", "day": 10, "date": "2017-09-17"}]


def test_a_profiles_summary_is_over_its_own_runs():
    """Of three runs the summary of runs 0 and 2 is their mean energy and pumping (170 and 2
    kWh for the oracle), and their mean gain over fixed 50 m, (10 % + 15 %) / 2."""
    from mcttool.planning.report import _summary_of

    def row(base, oracle, pump):
        return {"planners": {"fixed_50m": {"energy_kwh": base, "pump_kwh": 0.0},
                             "oracle": {"energy_kwh": oracle, "pump_kwh": pump}}}

    days = [row(100.0, 110.0, 1.0), row(1000.0, 2000.0, 50.0), row(200.0, 230.0, 3.0)]
    s = _summary_of(days, [0, 2])
    assert s["oracle"]["energy_kwh"] == pytest.approx(170.0)
    assert s["oracle"]["pump_kwh"] == pytest.approx(2.0)
    assert s["oracle"]["gain_percent"] == pytest.approx(12.5)
    assert s["oracle"]["oracle_fraction"] == pytest.approx(1.0)
    assert s["fixed_50m"]["energy_kwh"] == pytest.approx(150.0)
