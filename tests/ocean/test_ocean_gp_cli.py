"""`mcttool ocean forecast` refuses a saved GP fitted to another record on the same grid."""

import json

from mcttool.cli import main


def test_forecast_with_a_gp_of_another_record_exits_1(tmp_path, capsys):
    fields = {}
    for seed in (3, 4):
        fields[seed] = tmp_path / f"s{seed}.nc"
        assert main(["ocean", "synth", "--days", "2", "--dz", "50", "--seed", str(seed),
                     "--out", str(fields[seed]), "--json"]) == 0
    model = tmp_path / "gp.json"
    assert main(["ocean", "fit", str(fields[3]), "--window-days", "0.5", "--max-iter", "3",
                 "--kernel", "two_scale", "--save", str(model), "--json"]) == 0
    capsys.readouterr()
    assert json.loads(model.read_text())["settings"]["kernel"] == "two_scale"
    base = ["--model", str(model), "--t0-hours", "30", "--horizon-hours", "2", "--json"]
    assert main(["ocean", "forecast", str(fields[3]), *base, "--out", str(tmp_path / "a.nc")]) == 0
    capsys.readouterr()
    assert main(["ocean", "forecast", str(fields[4]), *base, "--out", str(tmp_path / "b.nc")]) == 1
    out, err = capsys.readouterr()
    assert out == "" and "is not the record this GP was fitted on" in err
    assert "--other-record" in err
    assert len(err.strip().splitlines()) == 1
    # asked for, the fitted hyperparameters condition on the other record: its own forecast
    assert main(["ocean", "forecast", str(fields[4]), *base, "--other-record",
                 "--out", str(tmp_path / "b.nc")]) == 0
    other = json.loads(capsys.readouterr().out)
    assert main(["ocean", "forecast", str(fields[3]), *base, "--out", str(tmp_path / "c.nc")]) == 0
    own = json.loads(capsys.readouterr().out)
    assert other["mean_speed_range_m_s"] != own["mean_speed_range_m_s"]


def test_forecast_resamples_the_record_to_the_step_the_fit_resampled_to(tmp_path, capsys):
    # `ocean fit FILE --dt 1800` then `ocean forecast FILE` (docs/user_guide/ocean.md): the
    # 10-minute record is put on the model's 30-minute grid before conditioning.
    field = tmp_path / "s.nc"
    assert main(["ocean", "synth", "--days", "2", "--dz", "50", "--seed", "3",
                 "--out", str(field), "--json"]) == 0
    model = tmp_path / "gp.json"
    assert main(["ocean", "fit", str(field), "--dt", "1800", "--window-days", "0.5",
                 "--max-iter", "3", "--save", str(model), "--json"]) == 0
    capsys.readouterr()
    assert main(["ocean", "forecast", str(field), "--model", str(model), "--t0-hours", "30",
                 "--horizon-hours", "2", "--out", str(tmp_path / "f.nc"), "--json"]) == 0
    out, err = capsys.readouterr()
    result = json.loads(out)
    assert result["t0_s"] == 30 * 3600.0
    assert result["n_times"] == 5   # t0 .. t0 + 2 h every 1800 s, the fitted step
    assert "from its 600 s step to the model's fitted step 1800 s" in err
