"""One test per ingest/QC/field failure a new user met with real instrument files.

Synthetic records here are dolfyn-layout datasets or files in the instrument's documented
format with known content; the shared real files are exercised in test_adcp_shared_files.py.
"""

import json
import warnings

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from mcttool.cli import main
from mcttool.ocean import CurrentField, coverage
from mcttool.ocean.qc import QCRefused, QCSettings, auto_preset, preset_settings, quality_control
from mcttool.ocean.readers import read_any, read_csv, read_dolfyn, read_noaa_currents

T0 = np.datetime64("2021-06-01T00:00:00", "ns")


def _dolfyn_ds(n_t=48, rng_m=None, depth=30.0, orientation="up", coord_sys="earth",
               make="TRDI", model="Workhorse", east=0.3, north=0.8, dt_s=600, beam_angle=20):
    """A dolfyn-layout ADCP dataset: constant flow, good beams, a depth series."""
    rng_m = np.arange(2.0, 22.0, 1.0) if rng_m is None else rng_m
    times = T0 + (np.arange(n_t) * dt_s).astype("timedelta64[s]")
    vel = np.zeros((4, rng_m.size, n_t))
    vel[0], vel[1] = east, north
    shape = (4, rng_m.size, n_t)
    attrs = {"coord_sys": coord_sys, "inst_make": make, "inst_model": model,
             "beam_angle": beam_angle, "blank_dist": 1.0, "cell_size": 1.0}
    if orientation is not None:
        attrs["orientation"] = orientation
    return xr.Dataset(
        {"vel": (("dir", "range", "time"), vel),
         "depth": (("time",), np.full(n_t, depth)),
         "corr": (("beam", "range", "time"), np.full(shape, 120.0), {"units": "1"}),
         "amp": (("beam", "range", "time"), np.full(shape, 80.0))},
        coords={"dir": ["E", "N", "U", "err"], "range": rng_m, "time": times,
                "beam": [1, 2, 3, 4]}, attrs=attrs)


def _quiet(func, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return func(*args, **kwargs)


# --------------------------------------------------------------------- defaults and presets
def test_gulf_stream_defaults_not_applied_silently_to_a_shallow_record():
    f = _quiet(read_dolfyn, _dolfyn_ds(depth=30.0))
    assert auto_preset(f) == "generic"
    clean, rep = quality_control(f, preset_settings("generic"))
    assert rep.good_fraction > 0.5 and rep.removed["instrument_depth"] == 0
    with pytest.raises(QCRefused, match="rule 'instrument_depth' removed most"):
        quality_control(f, preset_settings("gulfstream"))


def test_qc_to_zero_cells_does_not_exit_0(tmp_path, capsys):
    path = tmp_path / "shallow.nc"
    _dolfyn_ds(depth=30.0).to_netcdf(path)
    rc = main(["ocean", "qc", str(path), "--preset", "gulfstream", "--out",
               str(tmp_path / "q.nc")])
    err = capsys.readouterr().err
    assert rc == 1 and "instrument_depth" in err and not (tmp_path / "q.nc").exists()


def test_raw_instrument_record_is_not_fitted_before_qc(tmp_path, capsys):
    path = tmp_path / "raw.nc"
    _dolfyn_ds(depth=30.0).to_netcdf(path)
    rc = main(["ocean", "fit", str(path), "--site-latitude", "40", "--save",
               str(tmp_path / "gp.json")])
    assert rc == 1 and "clean it first with `mcttool ocean qc`" in capsys.readouterr().err


def test_fill_reference_all_zero_field_is_not_fitted(tmp_path, capsys):
    f = _quiet(read_dolfyn, _dolfyn_ds(depth=30.0))
    settings = preset_settings("gulfstream", fill="reference", min_kept_fraction=0.0)
    clean, rep = quality_control(f, settings)
    assert np.all(clean.speed == 0.0)                 # the reference fill of nothing
    clean.ds.attrs["site_latitude"] = 40.0
    path = clean.to_netcdf(tmp_path / "zero.nc")
    rc = main(["ocean", "fit", str(path), "--save", str(tmp_path / "gp.json")])
    err = capsys.readouterr().err
    assert rc == 1 and "every valid speed of the field is 0 m/s" in err
    assert not (tmp_path / "gp.json").exists()


# ------------------------------------------------------------------------------ orientation
def test_orientation_ahrs_uses_the_orientation_matrix():
    ds = _dolfyn_ds(orientation="AHRS", make="Nortek", model="Signature1000", depth=30.0)
    omat = np.zeros((3, 3, ds.sizes["time"]))
    omat[0, 0], omat[1, 1], omat[2, 2] = 1.0, -1.0, -1.0    # Nortek z axis pointing down
    ds["orientmat"] = (("earth", "inst", "time"), omat)
    f = _quiet(read_dolfyn, ds)
    assert f.ds.attrs["orientation"] == "down"
    np.testing.assert_allclose(f.depths, 30.0 + ds["range"].values)
    omat[2, 2] = 1.0                                          # and up
    ds["orientmat"] = (("earth", "inst", "time"), omat)
    up = _quiet(read_dolfyn, ds)
    assert up.ds.attrs["orientation"] == "up"
    assert up.ds.attrs["orientation_source"] == "orientation matrix (AHRS)"
    np.testing.assert_allclose(up.depths, np.sort(30.0 - ds["range"].values))
    assert "side_lobe" in quality_control(up, preset_settings("generic"))[1].removed


def test_missing_orientation_is_not_defaulted_to_up():
    ds = _dolfyn_ds(orientation=None)
    with pytest.raises(ValueError, match="cannot tell whether the instrument looks up or down"):
        read_dolfyn(ds)


def test_instrument_depth_is_not_the_median_of_a_record_mostly_in_air():
    ds = _dolfyn_ds(n_t=40, depth=0.0)
    z = np.zeros(40)
    z[25:] = 35.0                     # 25 ensembles in air (0 m), 15 deployed at 35 m
    ds["depth"] = (("time",), z)
    f = _quiet(read_dolfyn, ds)
    assert f.ds.attrs["instrument_depth_m"] == pytest.approx(35.0)
    np.testing.assert_allclose(f.depths, np.sort(35.0 - ds["range"].values))
    clean, rep = quality_control(f, preset_settings("generic"))
    assert rep.removed["instrument_depth"] == 25 * f.depths.size
    assert np.all(np.isnan(clean.speed[:25])) and np.isfinite(clean.speed[30]).any()


# ------------------------------------------------------------------------- moving platform
def test_bottom_track_is_subtracted_on_a_moving_platform():
    ds = _dolfyn_ds(orientation="down", depth=0.5)
    boat = np.array([1.2, -0.4])
    water = np.array([0.3, 0.8])
    ds["vel"].values[0] = water[0] - boat[0]         # measured relative to the boat
    ds["vel"].values[1] = water[1] - boat[1]
    bt = np.zeros((4, ds.sizes["time"]))
    bt[0], bt[1] = -boat[0], -boat[1]                # the seabed moves at -boat
    ds["vel_bt"] = (("dir", "time"), bt)
    f = _quiet(read_dolfyn, ds)
    np.testing.assert_allclose(f.ds["east"].values, water[0], atol=1e-12)
    np.testing.assert_allclose(f.ds["north"].values, water[1], atol=1e-12)
    assert "subtracted bottom-track velocity" in f.ds.attrs["ingest_notes"]


def test_moving_platform_without_bottom_track_is_refused():
    ds = _dolfyn_ds(orientation="down", depth=0.5)
    ds["speed_over_grnd_gps"] = (("time",), np.full(ds.sizes["time"], 1.5))
    with pytest.raises(ValueError, match="moving platform .* without bottom track"):
        read_dolfyn(ds)


# --------------------------------------------------------------------- per-instrument units
def test_correlation_threshold_in_the_instruments_units():
    nortek = _dolfyn_ds(make="Nortek", model="Signature500", depth=40.0)
    nortek["corr"] = nortek["corr"] * 0 + 60.0
    nortek["corr"].attrs["units"] = "%"
    f = _quiet(read_dolfyn, nortek)
    assert f.ds.attrs["corr_units"] == "%"
    rep = quality_control(f, preset_settings("generic"))[1]
    assert rep.removed["correlation"] == 0            # 60 % > 50 %, not "60 counts < 64"
    rdi = _dolfyn_ds(depth=40.0)
    rdi["corr"] = rdi["corr"] * 0 + 60.0
    with pytest.raises(QCRefused, match="rule 'correlation' removed most"):
        quality_control(_quiet(read_dolfyn, rdi), preset_settings("generic"))  # 60 < 64 counts


def test_percent_good_slot_4_is_not_pg4_in_beam_coordinates():
    ds = _dolfyn_ds(depth=40.0)
    pg = np.full((4, ds.sizes["range"], ds.sizes["time"]), 100.0)
    pg[3] = 0.0                                       # beam 4 poor, beams 1-3 good
    ds["prcnt_gd"] = (("beam", "range", "time"), pg)
    earth = _quiet(read_dolfyn, ds)                   # recorded in earth: slot 4 is PG4
    with pytest.raises(QCRefused, match="rule 'percent_good' removed most"):
        quality_control(earth, preset_settings("generic"))
    f = _quiet(read_dolfyn, ds)
    f.ds.attrs["coord_sys_recorded"] = "beam"
    ds_beam = f.ds.rename({"percent_good": "percent_good_beam"})
    ds_beam["percent_good_beam"] = (("beam", "time", "depth"), np.stack(
        [np.full(f.speed.shape, 100.0)] * 3 + [np.zeros(f.speed.shape)]))
    rep = quality_control(CurrentField(ds_beam, check_speed=False),
                          preset_settings("generic"))[1]
    assert rep.removed["percent_good"] == 0           # 3 good beams of 4


def test_surface_echo_rule_counts_from_the_surface_not_the_transducer():
    rng_m = 2.0 + 0.5 * np.arange(40)                 # 0.5 m bins of an instrument at 215 m
    ds = _dolfyn_ds(rng_m=rng_m, depth=215.0, dt_s=600)
    ds["vel"].values[1, 35:, :] -= 0.4                # a 0.4 m/s drop at bin 36, 195 m deep
    f = _quiet(read_dolfyn, ds)
    rep = quality_control(f, preset_settings("generic"))[1]
    assert rep.removed["surface_echo"] == 0
    ref = quality_control(f, preset_settings("gulfstream", min_instrument_depth_m=100.0))[1]
    assert ref.removed["surface_echo"] > 0           # the reference's bin-30 rule fires


# ------------------------------------------------------------------------- order of checks
def test_plausibility_runs_after_qc_not_before():
    ds = _dolfyn_ds(depth=40.0)
    ds["vel"].values[1, 5, 7] = 9.0                  # one bad cell of 960
    f = _quiet(read_dolfyn, ds)
    clean, rep = quality_control(f, preset_settings("generic"))
    assert rep.removed["implausible_speed"] + rep.removed["spike"] >= 1
    assert np.nanmax(clean.speed) < 5.0
    assert rep.good_fraction > 0.9


def test_despiking_a_smooth_tidal_record_keeps_its_samples():
    n_t = 6 * 48                                      # 6 days of 30-minute averages
    t = np.arange(n_t) * 1800.0
    speed = 1.2 + 0.5 * np.sin(2 * np.pi * t / (12.4206 * 3600))
    # A scale from the residuals' MAD alone collapses here (residuals exactly 0 on the
    # monotone flanks) and removes 46 of 288 samples, a third of those above 1.6 m/s.
    ds = _dolfyn_ds(n_t=n_t, depth=40.0, dt_s=1800)
    ds["vel"].values[1] = np.round(speed, 3)[None, :]   # mm quantised, as instruments write
    ds["vel"].values[0] = 0.0
    f = _quiet(read_dolfyn, ds)
    rep = quality_control(f, preset_settings("generic"))[1]
    assert rep.removed["spike"] == 0
    ds["vel"].values[1, 10, 200] += 0.8               # one real spike
    rep = quality_control(_quiet(read_dolfyn, ds), preset_settings("generic"))[1]
    assert rep.removed["spike"] == 1


# ---------------------------------------------------------------------------------- readers
def test_dual_profile_vel_avg_is_read():
    ds = _dolfyn_ds(make="Nortek", model="Signature100", depth=300.0)
    avg = ds.rename({"vel": "vel_avg", "range": "range_avg", "time": "time_avg",
                     "depth": "depth_avg", "corr": "corr_avg", "amp": "amp_avg"})
    avg.attrs.update(cell_size_avg=4.0, blank_dist_avg=2.0)
    f = _quiet(read_dolfyn, avg)
    assert f.ds.attrs["profile"] == "avg"
    np.testing.assert_allclose(f.depths, np.sort(300.0 - ds["range"].values))


def test_noaa_current_station_record_is_read(tmp_path):
    t = pd.date_range("2021-06-01", periods=48, freq="6min")
    df = pd.DataFrame({"s": 50.0 + 10 * np.arange(48) % 30, "d": 90.0, "b": 3}, index=t)
    payload = json.loads(df.to_json())                # MHKiT's original write_json layout
    payload["metadata"] = {"id": "s08010", "name": "Southampton Shoal", "lat": "37.9162",
                           "lon": "-122.4223"}
    path = tmp_path / "s08010.json"
    path.write_text(json.dumps(payload))
    with pytest.raises(ValueError, match="does not give its bin depth"):
        read_noaa_currents(path)
    f = read_any(path, bin_depth=6.5)
    assert f.depths.tolist() == [6.5]
    assert f.latitude == pytest.approx(37.9162)
    np.testing.assert_allclose(f.ds["east"].values[:, 0], df["s"].to_numpy() / 100, atol=1e-12)
    np.testing.assert_allclose(f.ds["north"].values, 0.0, atol=1e-12)


def test_cli_has_instrument_depth_units_and_site_latitude(tmp_path, capsys):
    path = tmp_path / "up.nc"
    _dolfyn_ds(depth=0.0).to_netcdf(path)             # depth sensor reads 0: no usable depth
    assert main(["ocean", "qc", str(path), "--out", str(tmp_path / "a.nc")]) == 1
    assert "all 20 bins lie above the sea surface" in capsys.readouterr().err
    rc = main(["ocean", "qc", str(path), "--instrument-depth", "45", "--site-latitude", "48.5",
               "--out", str(tmp_path / "b.nc"), "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0 and rep["instrument"]["instrument_depth_source"] == "given"
    assert rep["depth_max_m"] == pytest.approx(43.0)
    assert CurrentField.from_netcdf(tmp_path / "b.nc").latitude == 48.5
    csv = tmp_path / "c.csv"
    csv.write_text("time,depth,speed\n2021-06-01T00:00,164,100\n2021-06-01T00:10,164,110\n")
    rc = main(["ocean", "qc", str(csv), "--units", "cm/s", "--depth-units", "ft",
               "--site-latitude", "10", "--min-kept-fraction", "0", "--json",
               "--out", str(tmp_path / "c.nc")])
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0 and rep["depth_min_m"] == pytest.approx(164 * 0.3048)
    assert np.nanmax(CurrentField.from_netcdf(tmp_path / "c.nc").speed) == pytest.approx(1.1)


def test_latitude_is_not_set_to_the_gulf_stream_site(tmp_path, capsys):
    csv = tmp_path / "w.csv"
    csv.write_text("time,50,55\n2021-06-01T00:00,1.5,1.4\n2021-06-01T01:00,1.5,1.4\n")
    with pytest.warns(UserWarning, match="no site latitude"):
        f = read_csv(csv)
    assert np.isnan(f.latitude)
    with pytest.raises(ValueError, match="site latitude is unknown"):
        coverage.check_site_latitude(f)
    assert read_csv(csv, site_latitude=-33.9).latitude == -33.9


def test_depths_in_feet_are_not_read_as_metres(tmp_path):
    csv = tmp_path / "ft.csv"
    csv.write_text("time,depth [ft],speed [kn]\n2021-06-01T00:00,100,2\n2021-06-01T00:10,100,2\n")
    f = read_csv(csv, site_latitude=20.0)
    assert f.depths[0] == pytest.approx(30.48)
    assert f.speed[0, 0] == pytest.approx(2 * 1852 / 3600)
    with pytest.raises(ValueError, match="contradict the column header"):
        read_csv(csv, depth_units="m", site_latitude=20.0)


# ---------------------------------------------------------------------------------- fields
def test_resampling_does_not_interpolate_across_a_49_day_gap():
    times = np.concatenate([T0 + (np.arange(10) * 600).astype("timedelta64[s]"),
                            T0 + np.timedelta64(49, "D")
                            + (np.arange(10) * 600).astype("timedelta64[s]")])
    speed = np.ones((20, 2))
    f = CurrentField.from_arrays(times, [50.0, 55.0], speed, attrs={"site_latitude": 20.0})
    r = f.resample(600.0)
    mid = (r.times_s > 2 * 3600) & (r.times_s < 48 * 86400)
    assert np.all(np.isnan(r.speed[mid]))
    assert np.all(r.speed[:10] == 1.0) and np.all(r.speed[-10:] == 1.0)
    bridged = f.resample(600.0, max_gap_s=50 * 86400.0)
    assert np.all(np.isfinite(bridged.speed))


def test_gp_warns_when_the_record_is_shorter_than_its_time_scales():
    times = T0 + (np.arange(2 * 144) * 600).astype("timedelta64[s]")
    f = CurrentField.from_arrays(times, [50.0, 55.0], np.ones((times.size, 2)))
    msgs = coverage.gp_time_scale_warnings(f, window_days=4.0, horizon_s=5 * 86400.0)
    assert any("shorter than the GP's 4-day window" in m for m in msgs)
    assert any("cannot separate the M2 and S2 tides (needs 14.8 days)" in m for m in msgs)
    assert any("forecast horizon 120 h is beyond" in m for m in msgs)
    with pytest.warns(UserWarning, match="4-day window"):
        coverage.warn_gp_time_scales(f, 4.0)


def test_record_shorter_than_the_smoothing_window_is_refused_up_front():
    times = T0 + (np.arange(4) * 600).astype("timedelta64[s]")
    f = CurrentField.from_arrays(times, [50.0, 55.0], np.ones((4, 2)))
    with pytest.raises(ValueError, match="shorter than the 1 h smoothing window"):
        coverage.check_smoothing_window(f, 3600.0)
    with pytest.raises(ValueError, match="a 1 h run from 0 h needs up to 1 h"):
        coverage.check_run_length(f, 0.0, 1.0)
    with pytest.raises(ValueError, match="missing 40..50 m and 55..200 m"):
        coverage.check_depth_coverage(f, 40.0, 200.0)
    with pytest.raises(ValueError, match="training on days 0..2 needs"):
        coverage.check_training_days(f, 0.0, 2.0)


def test_qc_settings_reject_out_of_range_values():
    with pytest.raises(ValueError, match="min_kept_fraction 2 must be within 0..1"):
        QCSettings(min_kept_fraction=2)
    with pytest.raises(ValueError, match="preset 'x' must be one of"):
        preset_settings("x")
