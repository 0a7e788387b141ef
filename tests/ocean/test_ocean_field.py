"""CurrentField: construction checks, bilinear interpolation, slicing, resampling, NetCDF."""


import numpy as np
import pytest

from mcttool.ocean import CurrentField, load_default_field
from mcttool.ocean.field import repair_time_order

T0 = np.datetime64("2017-09-07T00:00:00", "ns")


def _linear_field(n_t=7, n_z=5, dt=600.0, dz=10.0):
    ts = np.arange(n_t) * dt
    z = 20.0 + np.arange(n_z) * dz
    # speed = a + b t + c z is reproduced exactly by bilinear interpolation.
    speed = 1.0 + 1e-5 * ts[:, None] - 2e-3 * z[None, :]
    times = T0 + (ts * 1e9).astype("int64").astype("timedelta64[ns]")
    return CurrentField.from_arrays(times, z, speed), ts, z


def test_bilinear_reproduces_a_plane_and_grid_values():
    f, ts, z = _linear_field()
    t = np.array([0.0, 123.4, 3599.0, ts[-1]])
    zz = np.array([20.0, 33.3, 58.1, 60.0])
    expect = 1.0 + 1e-5 * t - 2e-3 * zz
    np.testing.assert_allclose(f.speed_at(t, zz), expect, rtol=0, atol=1e-12)
    np.testing.assert_allclose(f.speed_at(ts[3], z), f.speed[3], atol=1e-12)
    np.testing.assert_allclose(f.profile_at(1800.0), f.speed[3], atol=1e-12)
    assert f.times_s[0] == 0.0 and f.dt_s == 600.0


def test_float_seconds_since_1970_are_accepted():
    secs = np.datetime64("2017-09-07T00:00:00", "s").astype("int64") + np.arange(3) * 600.0
    f = CurrentField.from_arrays(secs, [5.0, 10.0], np.ones((3, 2)))
    assert f.times[0] == T0
    np.testing.assert_allclose(f.times_s, [0, 600, 1200])


def test_outside_range_names_value_and_range():
    f, ts, z = _linear_field()
    with pytest.raises(ValueError, match=r"depth 61 m is outside the data range 20\.\.60 m"):
        f.speed_at(0.0, 61.0)
    with pytest.raises(ValueError, match="time -1 s is outside"):
        f.speed_at(-1.0, 30.0)


@pytest.mark.parametrize("times, msg", [
    (T0 + np.array([0, 600, 600], "timedelta64[s]"), "duplicate"),
    (T0 + np.array([0, 1200, 600], "timedelta64[s]"), "not monotonic"),
])
def test_bad_time_order_is_an_error(times, msg):
    with pytest.raises(ValueError, match=msg):
        CurrentField.from_arrays(times, [5.0, 10.0], np.ones((3, 2)))


def test_repair_time_order_counts_what_it_changed():
    t = np.array([0.0, 1200.0, 600.0, 600.0])
    v = np.arange(4.0)
    with pytest.warns(UserWarning, match=r"reordered \d+ sample\(s\) and dropped 1 duplicate"):
        t2, v2 = repair_time_order(t, v)
    np.testing.assert_array_equal(t2, [0.0, 600.0, 1200.0])
    np.testing.assert_array_equal(v2, [0.0, 2.0, 1.0])


def test_negative_depth_mm_per_s_and_missing_speed_are_errors():
    t = T0 + np.array([0, 600], "timedelta64[s]")
    with pytest.raises(ValueError, match="negative values look like height"):
        CurrentField.from_arrays(t, [-10.0, -5.0], np.ones((2, 2)))
    with pytest.raises(ValueError, match="looks like mm/s"):
        CurrentField.from_arrays(t, [5.0, 10.0], np.full((2, 2), 1600.0))
    with pytest.raises(ValueError, match="shape"):
        CurrentField.from_arrays(t, [5.0, 10.0], np.ones((3, 2)))
    import xarray as xr
    with pytest.raises(ValueError, match="no 'speed' variable"):
        CurrentField(xr.Dataset({"u": (("time", "depth"), np.ones((2, 2)))},
                                coords={"time": t, "depth": [5.0, 10.0]}))


def test_nan_cells_propagate_not_dropped():
    f, ts, z = _linear_field()
    sp = f.speed.copy()
    sp[2, 1] = np.nan
    g = CurrentField.from_arrays(f.times, z, sp)
    assert np.isnan(g.speed_at(ts[2], z[1]))
    assert np.isfinite(g.speed_at(ts[4], z[1]))
    assert g.good_fraction() == pytest.approx(1 - 1 / sp.size)


def test_sel_time_resample_and_netcdf_roundtrip(tmp_path):
    f, ts, z = _linear_field(n_t=12)
    part = f.sel_time(1200.0, 3000.0)
    assert part.times_s.size == 4 and part.times[0] == f.times[2]
    hourly = f.resample(3600.0)
    np.testing.assert_allclose(hourly.speed[0], f.speed[:6].mean(axis=0), atol=1e-12)
    fine = f.resample(300.0)
    np.testing.assert_allclose(fine.speed[1], 0.5 * (f.speed[0] + f.speed[1]), atol=1e-12)
    path = f.to_netcdf(tmp_path / "f.nc")
    g = CurrentField.from_netcdf(path)
    np.testing.assert_allclose(g.speed, f.speed)
    np.testing.assert_array_equal(g.times, f.times)
    assert g.ds["depth"].attrs["positive"] == "down"
    assert g.ds["speed"].attrs["standard_name"] == "sea_water_speed"
    assert g.ds.attrs["site_latitude"] == pytest.approx(26.094)


def test_shipped_default_fields_have_the_documented_grid():
    for shear in ("low", "high"):
        f = load_default_field(shear)
        assert f.speed.shape == (4320, 81)
        np.testing.assert_allclose(f.depths, np.arange(0, 401, 5.0))
        assert f.dt_s == 600.0
        assert np.all(np.isfinite(f.speed))
        assert {"east", "north"} <= set(f.ds.data_vars)
    with pytest.raises(ValueError, match="default field 'medium' must be one of"):
        load_default_field("medium")
