"""`mcttool ocean describe`: the planner-relevant statistics on fields with known answers."""

import json

import numpy as np
import pytest

from mcttool.cli import main
from mcttool.ocean.default_data import load_default_field
from mcttool.ocean.describe import describe_field, residual_depth_correlation
from mcttool.ocean.field import CurrentField

Z = np.arange(0.0, 251.0, 5.0)


def _field(speed, dt=600.0, depths=Z):
    t = np.datetime64("2017-09-07T00:00:00", "ns") + (
        np.arange(speed.shape[0]) * dt * 1e9).astype("int64").astype("timedelta64[ns]")
    return CurrentField.from_arrays(t, depths, speed)


def test_known_best_depths_and_monotone_fraction():
    n_h = 48
    hourly = np.tile(1.8 - 0.004 * Z, (n_h, 1))            # falls with depth: best at 40 m
    bump = np.exp(-0.5 * ((Z - 100.0) / 10.0) ** 2)
    hourly[::2] += 0.5 * bump                               # every other hour: max at 100 m
    speed = np.repeat(hourly, 6, axis=0)                    # 10-minute samples, constant
    d = describe_field(_field(speed), "known")
    assert d["n_hours"] == n_h
    assert d["fraction_hours_best_depth_not_shallowest"] == pytest.approx(0.5)
    assert d["fraction_hours_profile_monotone"] == pytest.approx(0.5)
    assert d["depth_of_max_speed_m"]["p5"] == 40.0 and d["depth_of_max_speed_m"]["p95"] == 100.0
    s40, s100 = 1.8 - 0.16, 1.8 - 0.4 + 0.5
    gain = 0.5 * 100 * ((s100 / s40) ** 3 - 1)
    assert d["power_gain_best_over_shallowest_percent"] == pytest.approx(gain, rel=1e-6)
    np.testing.assert_allclose(d["depths_m"], Z[(Z >= 40) & (Z <= 200)])
    np.testing.assert_allclose(d["mean_speed_m_s"], speed.mean(0)[(Z >= 40) & (Z <= 200)])


def test_residual_correlation_recovers_an_exponential_depth_correlation():
    rng = np.random.default_rng(0)
    z = np.arange(40.0, 201.0, 5.0)
    corr = np.exp(-np.abs(z[:, None] - z[None, :]) / 20.0)
    x = rng.standard_normal((20000, z.size)) @ np.linalg.cholesky(corr).T
    assert residual_depth_correlation(z, x, 25.0) == pytest.approx(np.exp(-25 / 20), abs=0.02)
    assert residual_depth_correlation(z, x, 50.0) == pytest.approx(np.exp(-50 / 20), abs=0.02)


def test_new_defaults_decorrelate_over_depth_and_old_ones_do_not():
    new = describe_field(load_default_field("summer"), "summer")
    old = describe_field(load_default_field("low"), "low")
    c = new["turbulence_depth_correlation"]
    assert c["10"] > c["25"] > c["50"]
    assert new["turbulence_depth_correlation_25m"] < 0.6 < old["turbulence_depth_correlation_25m"]
    assert new["fraction_hours_best_depth_not_shallowest"] > 0.0


@pytest.mark.parametrize("speed, dt, depths, msg", [
    (np.ones((300, 7)), 600.0, np.arange(0.0, 31.0, 5.0),
     "field bad.nc has depths 0..30 m; describe needs 40..200 m"),
    (np.ones((60, Z.size)), 600.0, Z, "field bad.nc spans 10 h; describe needs >= 24 h"),
    (np.ones((48, Z.size)), 3600.0, Z,
     "field bad.nc has a time step of 3600 s; describe needs <= 1800 s"),
])
def test_bad_fields_name_the_range_they_have_and_need(speed, dt, depths, msg):
    with pytest.raises(ValueError, match=msg):
        describe_field(_field(speed, dt, depths), "bad.nc")


def test_cli_describe_json_and_bad_input(tmp_path, capsys):
    rng = np.random.default_rng(1)
    good = tmp_path / "good.nc"
    _field(1.5 + 0.05 * rng.standard_normal((288, Z.size))).to_netcdf(good)
    assert main(["ocean", "describe", str(good), "--json"]) == 0
    out, _ = capsys.readouterr()
    res = json.loads(out)
    assert res["n_hours"] == 48 and len(res["mean_speed_m_s"]) == 33
    bad = tmp_path / "shallow.nc"
    _field(np.ones((288, 4)), depths=np.array([0.0, 10.0, 20.0, 30.0])).to_netcdf(bad)
    assert main(["ocean", "describe", str(bad), "--json"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and f"field {bad} has depths 0..30 m; describe needs 40..200 m" in err
