"""``mcttool plan train|evaluate``: the JSON contract, reproducible files, errors with exit code 1."""

import json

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
