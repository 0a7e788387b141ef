"""Readers (CSV, CF NetCDF, WinADCP .mat, dolfyn layout) and the ADCP QC rules."""

import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.io import loadmat, savemat

from mcttool.ocean import CurrentField
from mcttool.ocean.qc import QCSettings, quality_control
from mcttool.ocean.readers import read_any, read_csv, read_dolfyn, read_netcdf, read_winadcp_mat

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "reference" / "data"
T0 = np.datetime64("2017-09-11T15:00:00", "ns")


# --------------------------------------------------------------------------------- CSV / NetCDF
def _small_field():
    times = T0 + np.arange(4).astype("timedelta64[h]")
    z = np.array([50.0, 55.0, 60.0])
    speed = 1.0 + 0.1 * np.arange(4)[:, None] - 0.01 * z[None, :] / 5
    return CurrentField.from_arrays(times, z, speed)


def test_csv_long_and_wide_roundtrip(tmp_path):
    f = _small_field()
    rows = ["time,depth,speed"] + [f"{np.datetime_as_string(t)},{z},{float(f.speed[i, j])!r}"
                                   for i, t in enumerate(f.times) for j, z in
                                   enumerate(f.depths)]
    (tmp_path / "long.csv").write_text("\n".join(rows))
    g = read_csv(tmp_path / "long.csv")
    np.testing.assert_allclose(g.speed, f.speed)
    np.testing.assert_array_equal(g.times, f.times)
    wide = ["time," + ",".join(f"{z:g}" for z in f.depths)]
    wide += [np.datetime_as_string(t) + "," + ",".join(repr(float(v)) for v in f.speed[i])
             for i, t in enumerate(f.times)]
    (tmp_path / "wide.csv").write_text("\n".join(wide))
    h = read_any(tmp_path / "wide.csv")
    np.testing.assert_allclose(h.speed, f.speed)
    np.testing.assert_allclose(h.depths, f.depths)


def test_csv_bad_inputs_are_clear_errors(tmp_path):
    p = tmp_path / "mm.csv"
    p.write_text("time,50,55\n2017-09-11T00:00,1500,1400\n2017-09-11T01:00,1510,1390\n")
    with pytest.raises(ValueError, match="looks like mm/s"):
        read_csv(p)
    g = read_csv(p, units="mm/s")
    assert g.speed[0, 0] == pytest.approx(1.5)
    q = tmp_path / "height.csv"
    q.write_text("time,-50,-55\n2017-09-11T00:00,1.5,1.4\n2017-09-11T01:00,1.5,1.4\n")
    with pytest.raises(ValueError, match="look like height"):
        read_csv(q)
    assert list(read_csv(q, depth_positive="up").depths) == [50.0, 55.0]
    r = tmp_path / "order.csv"
    r.write_text("time,50\n2017-09-11T02:00,1.5\n2017-09-11T01:00,1.4\n2017-09-11T01:00,1.4\n")
    with pytest.raises(ValueError, match="not monotonic"):
        read_csv(r)
    with pytest.warns(UserWarning, match="dropped 1 duplicate"):
        fixed = read_csv(r, repair=True)
    assert fixed.speed[:, 0].tolist() == [1.4, 1.5]
    b = tmp_path / "binary.csv"
    b.write_bytes(b"CDF\x01\x00\x00\x00\x00")
    with pytest.raises(ValueError, match="not a text CSV"):
        read_csv(b)
    d = tmp_path / "dup.csv"
    d.write_text("time,depth,speed\n2017-09-11T00:00,50,1.5\n2017-09-11T00:00,50,1.6\n")
    with pytest.raises(ValueError, match="duplicate \\(time, depth\\)"):
        read_csv(d)


def test_netcdf_height_is_converted_with_warning_and_fake_nc_rejected(tmp_path):
    f = _small_field()
    ds = f.ds.assign_coords(depth=-f.ds["depth"].values)
    ds["depth"].attrs = {"units": "m", "positive": "up"}
    ds = ds.rename({"speed": "current_speed"})
    ds["current_speed"].attrs = {"units": "cm/s"}
    ds["current_speed"] = ds["current_speed"] * 100
    ds["current_speed"].attrs = {"units": "cm/s"}
    ds.to_netcdf(tmp_path / "h.nc")
    with pytest.warns(UserWarning, match="height"):
        g = read_netcdf(tmp_path / "h.nc")
    np.testing.assert_allclose(g.depths, f.depths)
    np.testing.assert_allclose(g.speed, f.speed)
    (tmp_path / "fake.nc").write_text("time,depth,speed\n")
    with pytest.raises(ValueError, match="not a NetCDF"):
        read_netcdf(tmp_path / "fake.nc")
    with pytest.raises(ValueError, match="unknown extension"):
        (tmp_path / "x.txt").write_text("1")
        read_any(tmp_path / "x.txt")


def test_netcdf_depth_in_feet_is_converted_and_other_units_refused(tmp_path):
    f = _small_field()
    ds = f.ds.assign_coords(depth=f.ds["depth"].values / 0.3048)
    ds["depth"].attrs = {"units": "ft", "positive": "down"}
    ds.to_netcdf(tmp_path / "ft.nc")
    g = read_netcdf(tmp_path / "ft.nc")
    np.testing.assert_allclose(g.depths, f.depths)          # 164 ft read as 50 m, not 164 m
    ds["depth"].attrs = {"units": "fathoms", "positive": "down"}
    ds.to_netcdf(tmp_path / "fathoms.nc")
    with pytest.raises(ValueError, match="depth coordinate 'depth' has units 'fathoms'"):
        read_netcdf(tmp_path / "fathoms.nc")


# ------------------------------------------------------------------------------ WinADCP .mat
N_ENS, N_BINS = 40, 78


def _winadcp(tmp_path):
    """A WinADCP-style export of an up-looking ADCP at 400 m with known bad cells."""
    k = np.arange(N_ENS)
    depth = 400.0 - 8.0 - 5.0 * np.arange(N_BINS)             # bin 1 deepest
    speed = 1500 + 50 * np.sin(2 * np.pi * k / 80)[:, None] + (400 - depth)[None, :]
    heading = np.radians(10.0)
    e, n = speed * np.sin(heading), speed * np.cos(heading)
    corr = [np.full((N_ENS, N_BINS), 120.0) for _ in range(4)]
    pg = np.full((N_ENS, N_BINS), 100.0)
    err = np.zeros((N_ENS, N_BINS))
    echo = np.full((N_ENS, N_BINS), 60.0)
    an = np.full(N_ENS, 400000.0)
    an[5] = 250000.0                                        # instrument-depth rule: 1 ensemble
    for (i, j) in [(10, 10), (11, 20)]:                     # only 2 beams correlate
        corr[0][i, j] = corr[1][i, j] = 30.0
    pg[12, 15] = 20.0
    err[13, 25] = 300.0
    echo[20, 69:] += 40.0                                   # surface echo from bin 70
    speed[30, 18] += 800.0                                  # a spike at bin 19 (302 m)
    e[30, 18], n[30, 18] = speed[30, 18] * np.sin(heading), speed[30, 18] * np.cos(heading)
    minutes = 10 * k
    m = {"SerEmmpersec": e, "SerNmmpersec": n, "SerMagmmpersec": speed,
         "SerVmmpersec": np.zeros_like(e), "SerErmmpersec": err,
         "SerC1cnt": corr[0], "SerC2cnt": corr[1], "SerC3cnt": corr[2], "SerC4cnt": corr[3],
         "SerPG4": pg, "SerEAAcnt": echo, "AnDepthmm": an[:, None],
         "RDIBin1Mid": np.array([[8.0]]), "RDIBinSize": np.array([[5.0]]),
         "SerBins": np.arange(1, N_BINS + 1)[None, :],
         "SerYear": np.full((N_ENS, 1), 17), "SerMon": np.full((N_ENS, 1), 9),
         "SerDay": np.full((N_ENS, 1), 11), "SerHour": (10 + minutes // 60)[:, None],
         "SerMin": (minutes % 60)[:, None]}
    path = tmp_path / "adcp.mat"
    savemat(path, m)
    return path, depth


def test_winadcp_mat_units_depths_and_utc(tmp_path):
    path, depth = _winadcp(tmp_path)
    f = read_winadcp_mat(path)
    np.testing.assert_allclose(f.depths, np.sort(depth))    # median(AnDepth) - Bin1Mid - ...
    assert f.times[0] == np.datetime64("2017-09-11T15:00")  # local 10:00 + 5 h
    j = int(np.argmin(np.abs(f.depths - 392.0)))
    assert f.speed[0, j] == pytest.approx(1.508, abs=1e-9)  # mm/s -> m/s
    assert f.ds["bin"].values[j] == 1


def test_winadcp_bad_value_marker_is_missing_speed_without_a_magnitude_field(tmp_path):
    # an export without SerMagmmpersec: the speed is |(E, N)|, and a cell whose E or N is
    # WinADCP's -32768 mm/s marker has no speed (not |(-32.768, N)| ~ 33 m/s)
    path, depth = _winadcp(tmp_path)
    m = loadmat(path)
    m = {k: v for k, v in m.items() if not k.startswith("__") and k != "SerMagmmpersec"}
    m["SerEmmpersec"][3, 7] = -32768.0
    m["SerNmmpersec"][4, 9] = -32768.0
    savemat(path, m)
    f = read_winadcp_mat(path)
    for i, b in ((3, 7), (4, 9)):
        j = int(np.argmin(np.abs(f.depths - depth[b])))
        assert np.isnan(f.ds["east"].values[i, j]) or np.isnan(f.ds["north"].values[i, j])
        assert np.isnan(f.speed[i, j])
    assert np.nanmax(f.speed) < 3.0
    j = int(np.argmin(np.abs(f.depths - 392.0)))
    assert f.speed[0, j] == pytest.approx(1.508, abs=1e-9)   # the magnitude of (E, N)


def test_qc_rules_count_exactly_what_was_planted(tmp_path):
    path, _ = _winadcp(tmp_path)
    f = read_winadcp_mat(path)
    clean, rep = quality_control(f)
    r = rep.removed
    assert r["nonpositive_speed"] == 0
    assert r["instrument_depth"] == N_BINS
    assert r["near_surface"] == 3 * (N_ENS - 1)           # bins at 17, 12, 7 m
    assert r["side_lobe"] == 2 * (N_ENS - 1)              # 400 (1 - cos 20°) + 5 m = 29.1 m
    assert r["correlation"] == 2
    assert r["percent_good"] == 1
    assert r["error_velocity"] == 1
    assert r["surface_echo"] == 4                         # bins 70..73 of ensemble 20
    assert r["spike"] == 1
    assert rep.skipped == []
    assert rep.n_removed == int((clean.ds["qc_mask"].values == 0).sum())
    assert np.isnan(clean.speed_at(30 * 600.0, 302.0))


def test_reference_fill_takes_the_good_value_below_then_zero(tmp_path):
    path, _ = _winadcp(tmp_path)
    clean, rep = quality_control(read_winadcp_mat(path), QCSettings(fill="reference"))
    sp = clean.speed
    z = list(clean.depths)
    # Ensemble 0: bins above 32 m take the 32 m value (the shallowest good one).
    for d in (7.0, 12.0, 17.0, 22.0, 27.0):
        assert sp[0, z.index(d)] == sp[0, z.index(32.0)]
    assert np.all(sp[5] == 0.0)                           # no good value at all: set to 0
    assert rep.set_to_zero == N_BINS
    assert rep.filled_below == rep.n_removed - N_BINS
    assert np.all(np.isfinite(sp))


def test_mat_errors(tmp_path):
    with pytest.raises(ValueError, match="not a MATLAB"):
        (tmp_path / "x.mat").write_text("hello")
        read_winadcp_mat(tmp_path / "x.mat")
    savemat(tmp_path / "y.mat", {"foo": np.ones(3)})
    with pytest.raises(ValueError, match="lacks"):
        read_winadcp_mat(tmp_path / "y.mat")
    with pytest.raises(FileNotFoundError):
        read_winadcp_mat(tmp_path / "missing.mat")


# -------------------------------------------------------------------------------- dolfyn layout
def test_dolfyn_layout_up_looking_at_400m():
    rng_m = np.arange(10.0, 30.0, 5.0)
    times = T0 + (np.arange(6) * 600).astype("timedelta64[s]")
    vel = np.zeros((4, rng_m.size, times.size), np.float32)
    vel[0], vel[1], vel[3] = 0.3, 1.5, 0.01
    ds = xr.Dataset(
        {"vel": (("dir", "range", "time"), vel),
         "depth": (("time",), np.full(times.size, 400.0)),
         "corr": (("beam", "range", "time"), np.full((4, rng_m.size, times.size), 120.0)),
         "prcnt_gd": (("beam", "range", "time"), np.full((4, rng_m.size, times.size), 100.0)),
         "amp": (("beam", "range", "time"), np.full((4, rng_m.size, times.size), 80.0))},
        coords={"dir": ["E", "N", "U", "err"], "range": rng_m, "time": times,
                "beam": [1, 2, 3, 4]},
        attrs={"coord_sys": "earth", "orientation": "up", "inst_make": "TRDI"})
    f = read_dolfyn(ds)
    np.testing.assert_allclose(f.depths, 400.0 - rng_m[::-1])
    np.testing.assert_allclose(f.speed, np.hypot(0.3, 1.5), rtol=1e-6)
    np.testing.assert_allclose(f.ds["east"].values, 0.3, rtol=1e-6)
    clean, rep = quality_control(f)
    assert rep.n_removed == 0 and rep.skipped == []
    with pytest.raises(ValueError, match="dolfyn ADCP layout"):
        read_dolfyn(ds.drop_vars("vel"))


@pytest.mark.skipif(not (SHARED / "RDI_test01.000").exists(), reason="/work/shared not present")
def test_real_rdi_file_through_mhkit_dolfyn():
    pytest.importorskip("mhkit.dolfyn")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        raw = read_any(SHARED / "RDI_test01.000")
        nc = read_any(SHARED / "RDI_test01.dolfyn.nc")
    # Up-looking Workhorse at ~215 m: bins 2..19.5 m above the transducer.
    assert raw.depths[-1] == pytest.approx(float(np.median(raw.ds["instrument_depth"])) - 2.0,
                                           abs=1e-3)
    np.testing.assert_allclose(raw.speed, nc.speed, equal_nan=True, atol=1e-6)
    clean, rep = quality_control(raw, QCSettings(min_instrument_depth_m=100.0))
    assert rep.removed["instrument_depth"] == 0
    assert 0 < rep.n_removed < rep.n_cells
    assert rep.n_removed == int((clean.ds["qc_mask"].values == 0).sum())


def test_surface_rule_speed_drop_removes_the_bin_and_all_beyond(tmp_path):
    path, _ = _winadcp(tmp_path)
    f = read_winadcp_mat(path)
    sp = f.ds["speed"].values.copy()
    bins = f.ds["bin"].values
    j60 = int(np.flatnonzero(bins == 60)[0])       # 97 m, counted from the transducer
    sp[3, j60] -= 0.5                              # a 0.5 m/s drop from bin 59 to bin 60
    f.ds["speed"] = (("time", "depth"), sp)
    clean, rep = quality_control(f)
    beyond = (bins >= 60) & (f.depths > 29.1)      # bins 60.. not already near-surface/side-lobe
    assert rep.removed["surface_echo"] == 4 + int(beyond.sum())
    assert np.all(clean.ds["qc_mask"].values[3, bins >= 60] == 0)
    assert np.all(clean.ds["qc_mask"].values[3, (bins < 60) & (bins != 19)] == 1)
