"""`mcttool ocean describe`: the planner-relevant statistics on fields with known answers."""

import json

import numpy as np
import pytest

from mcttool.cli import main
from mcttool.ocean.default_data import load_default_field
from mcttool.ocean.describe import describe_field, hourly_means, residual_depth_correlation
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


def test_hourly_means_are_of_the_finite_samples_of_complete_hours_only():
    """An hour's mean is the mean of its finite samples (a NaN is a missing sample, not a zero
    and not a reason to drop the hour), and the half hour the record ends with is no hour."""
    n = 27                                       # 4 complete hours of 10-minute samples + 3
    speed = np.column_stack([1.0 + 0.1 * np.arange(n), np.full(n, 2.0)])
    speed[[7, 9], 0] = np.nan                    # 2 of hour 1's 6 samples missing
    field = _field(speed, depths=np.array([50.0, 60.0]))
    means, hour = hourly_means(field, speed)
    assert means.shape == (4, 2)
    np.testing.assert_array_equal(hour, [0] * 6 + [1] * 6 + [2] * 6 + [3] * 6 + [-1] * 3)
    # hour 1 holds samples 6..11, of which 6, 8, 10, 11 are left: 1.0 + 0.1 * mean(6, 8, 10, 11)
    assert means[1, 0] == pytest.approx(1.0 + 0.1 * (6 + 8 + 10 + 11) / 4)
    assert means[0, 0] == pytest.approx(1.0 + 0.1 * 2.5)
    assert means[3, 0] == pytest.approx(1.0 + 0.1 * 20.5)
    np.testing.assert_allclose(means[:, 1], 2.0)


def test_an_hour_with_a_bin_left_empty_is_left_out_and_the_mean_speed_is_of_every_sample():
    """describe counts only hours whose every bin has a finite mean (an empty bin would pass
    for the best one); the half hour at the end is no hour, but ``mean_speed_m_s`` is the mean
    of all finite samples, the half hour's included."""
    n_h = 25
    p = 1.5 - 0.002 * Z                          # falls with depth: best at the shallowest
    q = 1.0 + 0.01 * Z                           # the last half hour rises: best at the deepest
    speed = np.vstack([np.tile(p, (6 * n_h, 1)), np.tile(q, (3, 1))])
    i100 = int(np.flatnonzero(Z == 100.0)[0])
    speed[18:24, i100] = np.nan                  # hour 3: nothing at 100 m
    speed[30:33, i100] = np.nan                  # hour 5: half its samples at 100 m missing,
    speed[33:36, i100] += 0.6                    # the rest 0.6 m/s faster: best at 100 m
    d = describe_field(_field(speed), "gaps")
    assert d["n_hours"] == 24
    assert d["fraction_hours_best_depth_not_shallowest"] == pytest.approx(1 / 24)
    inside = (Z >= 40) & (Z <= 200)
    expected = (6 * n_h * p + 3 * q) / (6 * n_h + 3)
    # at 100 m: 9 samples missing, 3 of the 144 left 0.6 m/s faster
    expected[i100] = (138 * p[i100] + 3 * (p[i100] + 0.6) + 3 * q[i100]) / 144
    np.testing.assert_allclose(d["mean_speed_m_s"], expected[inside], rtol=1e-12)


def test_percentiles_and_mean_of_the_best_depth_over_the_hours():
    """Best at 40 m for 12 hours, at 100 m for 24 and at 150 m for 12: numpy's linear
    percentiles of the 48 sorted best depths (p25 at rank 11.75 between 40 and 100: 85 m; p75 at
    35.25 between 100 and 150: 112.5 m) and their mean, 4680 / 48 = 97.5 m, not the median."""
    hourly = np.tile(1.8 - 0.004 * Z, (48, 1))   # best at 40 m unless bumped
    hourly[12:36] += 0.5 * np.exp(-0.5 * ((Z - 100.0) / 10.0) ** 2)
    hourly[36:] += 0.5 * np.exp(-0.5 * ((Z - 150.0) / 10.0) ** 2)
    d = describe_field(_field(np.repeat(hourly, 6, axis=0)), "three")["depth_of_max_speed_m"]
    assert d == pytest.approx({"p5": 40.0, "p25": 85.0, "p50": 100.0, "p75": 112.5,
                               "p95": 150.0, "mean": 97.5})


def test_a_profile_rising_by_no_more_than_the_tolerance_is_monotone():
    """A rise of 0.005 m/s from one bin to the next (half the default 0.01 m/s) leaves an hour
    monotone, one of 0.02 m/s does not; a rise equal to the tolerance is within it."""
    hourly = np.tile(1.8 - 0.004 * Z, (24, 1))
    i100 = int(np.flatnonzero(Z == 100.0)[0])
    hourly[:12, i100] = hourly[:12, i100 - 1] + 0.005
    hourly[12:18, i100] = hourly[12:18, i100 - 1] + 0.02
    d = describe_field(_field(np.repeat(hourly, 6, axis=0)), "rises")
    assert d["fraction_hours_profile_monotone"] == pytest.approx(18 / 24)
    # 1.0 to 1.25 m/s is a rise of exactly 0.25 (exact in binary, and so is the hourly mean)
    flat = np.ones((24, Z.size))
    flat[:, i100] = 1.25
    d = describe_field(_field(np.repeat(flat, 6, axis=0)), "flat", monotone_tolerance_m_s=0.25)
    assert d["fraction_hours_profile_monotone"] == 1.0


def test_turbulence_correlation_is_of_the_sub_hourly_fluctuation_not_the_hourly_changes():
    """The hourly mean swings by 1 m/s at every depth together from one hour to the next, while
    the 10-minute fluctuation about it is independent between bins: the depth correlation
    describe reports is that of the fluctuation, about 0, not the swing's 1."""
    rng = np.random.default_rng(3)
    n_h = 48
    hourly = np.tile(1.5 + 0.5 * (-1.0) ** np.arange(n_h)[:, None], (1, Z.size))
    speed = np.repeat(hourly, 6, axis=0) + 0.05 * rng.standard_normal((6 * n_h, Z.size))
    c = describe_field(_field(speed), "swing")["turbulence_depth_correlation"]
    # 29 pairs of 240 independent residuals each: the mean is within +-0.05 by far
    assert all(abs(v) < 0.05 for v in c.values())


def test_residual_correlation_pairs_bins_within_a_quarter_and_averages_the_pairs():
    """A 25 m correlation takes only bins 25 +- 6.25 m apart: bins 15 m apart give none (NaN);
    over pairs whose correlations are 1, 1 and 0 it is their mean, 2/3."""
    a = np.array([1.0, -1.0, 1.0, -1.0] * 5)
    b = np.array([1.0, 1.0, -1.0, -1.0] * 5)     # orthogonal to a, both of zero mean
    assert np.isnan(residual_depth_correlation(np.array([0.0, 15.0, 100.0]),
                                               np.column_stack([a, a, a]), 25.0))
    z = np.array([0.0, 25.0, 50.0, 75.0])
    assert residual_depth_correlation(z, np.column_stack([a, a, a, b]), 25.0) == \
        pytest.approx(2 / 3)


def test_a_day_of_half_hourly_samples_is_enough():
    """The limits are inclusive: 48 samples 1800 s apart span 24 h, the least describe takes,
    at the coarsest step it takes."""
    d = describe_field(_field(np.tile(1.8 - 0.004 * Z, (48, 1)), dt=1800.0), "day")
    assert d["n_hours"] == 24


def test_hours_still_at_the_shallowest_bin_are_counted_not_averaged():
    """An hour with no flow at 40 m has no finite power ratio (it read inf %): the gain is
    the mean over the other hours and the still hours are counted; with every hour still at
    40 m the gain is NaN (null in JSON)."""
    hourly = np.tile(1.8 - 0.004 * Z, (48, 1))     # best at 40 m: gain 0 in those hours
    hourly[:6] = np.where(Z <= 60.0, 0.0, 0.5)     # six hours: still at 40-60 m, 0.5 m/s below
    d = describe_field(_field(np.repeat(hourly, 6, axis=0)), "still")
    assert d["n_hours_still_at_shallowest"] == 6
    assert d["power_gain_best_over_shallowest_percent"] == pytest.approx(0.0, abs=1e-9)
    assert d["fraction_hours_best_depth_not_shallowest"] == pytest.approx(6 / 48)
    hourly[:] = np.where(Z <= 60.0, 0.0, 0.5)
    d = describe_field(_field(np.repeat(hourly, 6, axis=0)), "still")
    assert d["n_hours_still_at_shallowest"] == 48
    assert np.isnan(d["power_gain_best_over_shallowest_percent"])


def test_an_ingest_warning_is_one_line_on_stderr(tmp_path, capsys):
    """A record without a site latitude is read with a warning: one ``warning:`` line of the
    command, not Python's two-line form with the source line."""
    hourly = np.tile(1.8 - 0.004 * Z, (30, 1))
    field = _field(np.repeat(hourly, 6, axis=0))
    field.ds.attrs["site_latitude"] = float("nan")
    path = tmp_path / "nolat.nc"
    field.to_netcdf(path)
    assert main(["ocean", "describe", str(path), "--json"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: ") and "no site latitude" in err[0]
