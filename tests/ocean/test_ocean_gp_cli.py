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
    assert len(err.strip().splitlines()) == 1
