"""``mcttool plan train|evaluate``: the JSON contract, reproducible files, errors with exit code 1."""

import json

import pytest

from mcttool.cli import main

PLANNERS = ("dqn", "fixed_50m", "greedy", "oracle", "rh_dp_gp")
FIELDS = ("energy_kwh", "gain_percent", "oracle_fraction", "pump_kwh")


def test_evaluate_json_has_the_contract_shape(capsys, tmp_path):
    rc = main(["plan", "evaluate", "--json", "--days", "21", "--forecaster", "noisy_truth",
               "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    res = json.loads(out)  # exactly one JSON object on stdout
    assert out.count("\n") == 1
    assert set(PLANNERS) <= set(res["planners"])
    for name in PLANNERS:
        assert set(FIELDS) <= set(res["planners"][name])
    assert isinstance(res["days"], list) and len(res["days"]) == 2  # one day, two shears
    p = res["planners"]
    assert p["fixed_50m"]["gain_percent"] == 0.0
    assert p["oracle"]["oracle_fraction"] == pytest.approx(1.0)
    for name in PLANNERS:
        assert p[name]["energy_kwh"] <= p["oracle"]["energy_kwh"] + 1e-9
        assert p[name]["pump_kwh"] >= 0.0
    for f in ("evaluation.json", "paths.nc", "paths_low_shear.png", "paths_high_shear.png"):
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
    assert meta["command"].startswith("mcttool plan train")
    DQNPlanner.load(path)


@pytest.mark.parametrize("argv, message", [
    (["plan", "evaluate", "--days", "5"], "day 5 is not a held-out day"),
    (["plan", "evaluate", "--model", "/nonexistent/m.zip"], "does not exist"),
    (["plan", "train", "--timesteps", "0", "--out", "m.zip"], "--timesteps 0 must be >= 1"),
])
def test_bad_input_exits_1_with_a_message(argv, message, capsys):
    assert main(argv) == 1
    assert message in capsys.readouterr().err
