"""`mcttool ocean synth|qc|fit|forecast`: one JSON object on stdout, files written, errors -> 1."""

import json

import numpy as np
import pytest
import xarray as xr
from scipy.io import savemat

from mcttool.cli import main


def _run(capsys, argv):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_synth_fit_forecast_pipeline(tmp_path, capsys):
    nc = tmp_path / "s.nc"
    rc, out, _ = _run(capsys, ["ocean", "synth", "--days", "2", "--dz", "50", "--seed", "3",
                               "--out", str(nc), "--plot-dir", str(tmp_path / "p"), "--json"])
    assert rc == 0
    res = json.loads(out)                     # exactly one JSON object
    st = res["stats"]["low"]
    assert st["n_times"] == 288 and st["n_depths"] == 9
    assert 1.3 < st["mean_speed_50m"] < 1.9
    assert (tmp_path / "p" / "profile.png").stat().st_size > 1000
    model = tmp_path / "gp.json"
    rc, out, _ = _run(capsys, ["ocean", "fit", str(nc), "--window-days", "0.5", "--max-iter",
                               "3", "--save", str(model), "--json"])
    assert rc == 0
    fit = json.loads(out)
    assert fit["n_obs"] == 288 * 9 and model.exists()
    fc_path = tmp_path / "fc.nc"
    rc, out, _ = _run(capsys, ["ocean", "forecast", str(nc), "--model", str(model),
                               "--t0-hours", "30", "--horizon-hours", "3", "--out",
                               str(fc_path), "--plot-dir", str(tmp_path / "p"), "--json"])
    assert rc == 0
    fc = json.loads(out)
    assert fc["n_times"] == 19 and fc["n_depths"] == 9
    ds = xr.open_dataset(fc_path)
    assert ds["mean"].shape == (19, 9) and float(ds["std"].min()) > 0
    ds.close()
    assert (tmp_path / "p" / "forecast.png").exists()


def test_qc_command_reports_rules(tmp_path, capsys):
    n_ens, n_bins = 12, 20
    depth = 400.0 - 8.0 - 20.0 * np.arange(n_bins)
    speed = np.full((n_ens, n_bins), 1500.0)
    corr = np.full((n_ens, n_bins), 120.0)
    k = np.arange(n_ens)
    m = {"SerEmmpersec": 0.2 * speed, "SerNmmpersec": 0.98 * speed, "SerMagmmpersec": speed,
         "SerC1cnt": corr, "SerC2cnt": corr, "SerC3cnt": corr, "SerC4cnt": corr,
         "AnDepthmm": np.full((n_ens, 1), 400000.0), "RDIBin1Mid": [[8.0]],
         "RDIBinSize": [[20.0]], "SerYear": np.full((n_ens, 1), 17),
         "SerMon": np.full((n_ens, 1), 10), "SerDay": np.full((n_ens, 1), 1),
         "SerHour": np.full((n_ens, 1), 0), "SerMin": (5 * k)[:, None]}
    savemat(tmp_path / "a.mat", m)
    rc, out, _ = _run(capsys, ["ocean", "qc", str(tmp_path / "a.mat"), "--out",
                               str(tmp_path / "q.nc"), "--json"])
    assert rc == 0
    rep = json.loads(out)
    assert rep["removed"]["near_surface"] == n_ens * int(np.sum(depth <= 20.0))
    assert "percent_good" in rep["skipped"]
    q = xr.open_dataset(tmp_path / "q.nc")
    assert int((q["qc_mask"] == 0).sum()) == rep["n_removed"]
    q.close()


@pytest.mark.parametrize("argv, msg", [
    (["ocean", "synth", "--days", "-1", "--json"], "--days -1 days is outside the allowed range"),
    (["ocean", "forecast", "--default", "low", "--model", "/nonexistent/gp.json"],
     "no such GP model file"),
    (["ocean", "qc", "/nonexistent.mat"], "/nonexistent.mat does not exist"),
])
def test_bad_input_exits_1_with_a_message(capsys, argv, msg):
    rc, out, err = _run(capsys, argv)
    assert rc == 1 and out == ""
    assert msg in err
