"""Florida Current section generator: each part carries the published (or declared) statistics."""

import numpy as np
import pytest

from mcttool.ocean import florida_current as fc

DAY = 86400.0


def _p(name):
    return fc.PARAMETERS[name][0]


@pytest.fixture(scope="module")
def month():
    """30 days at 10-minute ensembles, 5 m bins (the shipped resolution)."""
    return fc.section_components(days=30.0, dt=600.0, dz=5.0, seed=7)


@pytest.fixture(scope="module")
def long_proc():
    """Four years of the random time series on the 6 h grid the transport is drawn on."""
    rng = np.random.default_rng(3)
    return fc.draw_processes(4 * 365.25, 6 * 3600.0, rng, start="2015-07-01")


def test_every_parameter_has_a_source():
    for name, (value, unit, source) in fc.PARAMETERS.items():
        assert np.isfinite(value), name
        assert len(source) > 5, name


def test_same_seed_same_field_and_different_seed_differs():
    a = fc.florida_current_section(days=2, dt=1800, dz=25, seed=11)
    b = fc.florida_current_section(days=2, dt=1800, dz=25, seed=11)
    c = fc.florida_current_section(days=2, dt=1800, dz=25, seed=12)
    np.testing.assert_array_equal(a.ds["east"].values, b.ds["east"].values)
    np.testing.assert_array_equal(a.speed, b.speed)
    assert np.max(np.abs(a.speed - c.speed)) > 0.05


def test_climatological_core_speed_at_the_mooring():
    # Beal et al. (2008): 1.70 m/s at 79.8° W near the surface; the site's 1.6 m/s at 50 m.
    means = []
    for seed in range(4):
        c = fc.section_components(days=365.25, dt=3600.0, dz=25.0, seed=seed, turbulence_ti=0)
        means.append(sum(c[k][0] for k in fc.PART_NAMES).mean(axis=0))
    mean = np.mean(means, axis=0)
    assert mean[0] == pytest.approx(1.70, abs=0.05)
    assert mean[2] == pytest.approx(1.60, abs=0.05)      # z = 50 m
    np.testing.assert_allclose(fc.mean_profile([0.0, 50.0]), [1.70, 1.60], atol=1e-12)


def test_transport_spectrum_slope_annual_cycle_and_std(long_proc):
    t = long_proc.t_s
    tr = long_proc.transport_sv
    # Harmonic fit of the annual line: 4.7 Sv peak to peak (Beal et al. 2008).
    w = 2 * np.pi / (fc.YEAR_DAYS * DAY)
    cols = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    coef, *_ = np.linalg.lstsq(cols, tr, rcond=None)
    assert 2 * np.hypot(coef[1], coef[2]) == pytest.approx(4.7, abs=0.1)
    assert coef[0] == pytest.approx(31.0, abs=0.5)
    assert np.std(tr) == pytest.approx(4.0, abs=0.3)
    # Continuum: log-log slope of the periodogram from 1 week to one season is -1.5.
    resid = tr - cols @ coef
    f = np.fft.rfftfreq(t.size, t[1] - t[0])
    pxx = np.abs(np.fft.rfft(resid)) ** 2
    band = (f > 1 / (120 * DAY)) & (f < 1 / (7 * DAY))
    slope = np.polyfit(np.log(f[band]), np.log(pxx[band]), 1)[0]
    assert slope == pytest.approx(-1.5, abs=0.1)
    # 1-3 week fluctuations carry a sizeable part of the continuum (Lee et al. 1985).
    wk = (f > 1 / (21 * DAY)) & (f < 1 / (7 * DAY))
    assert 0.05 < pxx[wk].sum() / pxx[f > 0].sum() < 0.5


def test_meander_std_and_several_day_band(long_proc):
    x = long_proc.core_km
    assert np.std(x) == pytest.approx(_p("meander_std"), rel=0.1)
    f = np.fft.rfftfreq(x.size, 6 * 3600.0)
    pxx = np.abs(np.fft.rfft(x - x.mean())) ** 2
    band = (f >= 1 / (10 * DAY)) & (f <= 1 / (3 * DAY))
    assert pxx[band].sum() / pxx.sum() > 0.98


def test_eddy_intervals_size_and_cyclonic_sense(month):
    ev = month["processes"].eddies
    gaps = np.diff(ev[:, 0]) / DAY
    assert gaps.min() >= 1.0 and gaps.max() <= 2.0           # Lee (1975): every 1-2 days
    assert np.mean(gaps) == pytest.approx(1.5, abs=0.15)
    # One eddy alone: east of its centre the flow is northward, west of it southward
    # (cyclonic), and the passage lasts about b / c.
    proc = month["processes"]
    one = fc.Processes(**{**proc.__dict__, "eddies": ev[5:6]})
    x_e = proc.core_km[np.searchsorted(proc.t_s, ev[5, 0])] - _p("width_inshore") + ev[5, 1]
    a = 0.5 * _p("eddy_size_ew")
    east, _ = fc.eddy_velocity(one, x_e + a, [0.0])
    west, _ = fc.eddy_velocity(one, x_e - a, [0.0])
    assert east.max() == pytest.approx(ev[5, 2], rel=1e-3)    # sampled every 10 minutes
    assert west.min() == pytest.approx(-ev[5, 2], rel=1e-3)
    above_half = proc.t_s[east[:, 0] > 0.5 * ev[5, 2]]
    b = _p("eddy_aspect_ns") * a * 1e3
    width = 2 * np.sqrt(2 * np.log(2)) * b / _p("eddy_translation")   # FWHM in time
    assert np.ptp(above_half) == pytest.approx(width, rel=0.05)
    # Confined to the upper layer.
    deep, _ = fc.eddy_velocity(one, x_e + a, [0.0, 200.0])
    assert np.abs(deep[:, 1]).max() < 0.02 * np.abs(deep[:, 0]).max()


def test_wind_variance_confined_above_100m(month):
    z = month["z"]
    var = month["wind"][0].var(axis=0)
    assert var[z >= 100].max() < 0.01 * var[0]
    np.testing.assert_allclose(var / var[0], fc.wind_shape(z) ** 2, rtol=1e-9)
    assert var[0] > 1e-3                                   # a few cm/s at the surface


@pytest.mark.parametrize("start, periods", [("2015-07-01", (10.0, 15.0)),
                                            ("2017-01-05", (5.0, 40.0))])
def test_wind_stress_peaks_at_the_coherence_periods(start, periods):
    proc = fc.draw_processes(400.0, 3600.0, np.random.default_rng(1), start=start)
    tau = proc.wind_stress
    assert np.std(tau) == pytest.approx(_p("wind_stress_std"), rel=0.15)
    f = np.fft.rfftfreq(tau.size, 3600.0)
    pxx = np.abs(np.fft.rfft(tau)) ** 2
    for p in periods:
        near = np.abs(f * p * DAY - 1) < 0.2
        assert pxx[near].sum() / pxx.sum() > 0.25
    # The slab current lags the stress and follows it: coherent at the peaks.
    u = proc.wind_u
    assert np.corrcoef(np.gradient(u), tau)[0, 1] > 0.3


def test_baroclinic_term_crosses_zero_at_150m(month):
    z = month["z"]
    b = month["baroclinic"][0]
    i150 = list(z).index(150.0)
    assert np.max(np.abs(b[:, i150])) < 1e-12
    sign = np.sign(b[:, 0])
    assert np.all(np.sign(b[:, z < 150]) == sign[:, None])
    assert np.all(np.sign(b[:, (z > 150) & (z < 300)]) == -sign[:, None])
    # Summer minus winter 0.15 m/s at the surface (Beal et al. 2008), just offshore of the core.
    lateral = np.exp(-0.5 * (_p("baroclinic_offset") / _p("width_offshore")) ** 2)
    ann = month["processes"].annual
    np.testing.assert_allclose(b[:, 0], 0.075 * lateral * ann, atol=1e-12)


def test_deep_southward_flow_is_intermittent_and_bounded():
    c = fc.section_components(days=365.25, dt=3600.0, dz=5.0, seed=2, turbulence_ti=0)
    z = c["z"]
    along = sum(c[k][0] for k in ("jet", "eddies", "wind", "baroclinic", "deep"))
    lower = z >= 0.5 * _p("water_depth")
    south = along[:, lower] < 0
    frac = np.mean(south.any(axis=1))
    assert 0.02 < frac < 0.5                                 # at times, not always
    # Düing and Johnson (1971): southward up to 0.30 m/s in the lower half.
    assert along[:, lower].min() >= -_p("deep_flow_max") - 1e-9
    assert along[:, lower].min() < -0.2
    assert np.all(c["deep"][0][:, ~lower] == 0.0)
    # No seasonal cycle (Soloviev et al. 2017): events in both halves of the year.
    starts = c["processes"].deep_events[:, 0] / DAY
    assert np.sum(starts < 182) > 3 and np.sum(starts >= 182) > 3


def test_turbulence_decorrelates_over_depth(month):
    z = month["z"]
    u = month["turbulence"][0]
    sel = (z >= 40) & (z <= 200)
    idx = np.flatnonzero(sel)

    def corr(lag_m):
        k = int(round(lag_m / 5.0))
        return np.mean([np.corrcoef(u[:, i], u[:, i + k])[0, 1] for i in idx[:-k]])

    c10, c25, c50 = corr(10), corr(25), corr(50)
    assert c25 < 0.7 and c25 == pytest.approx(np.exp(-25 / _p("turbulence_corr_length")),
                                              abs=0.1)
    assert c10 > c25 > c50


def test_direction_varies_with_time_and_depth():
    f = fc.florida_current_section(days=30, dt=600, dz=5, seed=4)
    z = list(f.depths)
    e, n = f.ds["east"].values, f.ds["north"].values
    heading = np.degrees(np.arctan2(e, n))
    j20, j75, j250 = z.index(20.0), z.index(75.0), z.index(250.0)
    assert np.std(heading[:, j75]) > 3.0
    diff = (heading[:, j20] - heading[:, j250] + 180) % 360 - 180
    assert np.std(diff) > 5.0
    # Mean heading at 75 m within the Oct 1 range 4.3°..14.2° (fact sheet §9.5).
    mean75 = np.degrees(np.arctan2(e[:, j75].mean(), n[:, j75].mean()))
    assert 4.3 < mean75 < 14.2


def test_best_depth_in_40_200m_is_not_always_the_shallowest(month):
    z = month["z"]
    along = sum(month[k][0] for k in fc.PART_NAMES)
    cross = sum(month[k][1] for k in fc.PART_NAMES)
    speed = np.hypot(along, cross)
    hourly = speed[: speed.shape[0] // 6 * 6].reshape(-1, 6, z.size).mean(axis=1)
    sel = (z >= 40) & (z <= 200)
    best = z[sel][np.argmax(hourly[:, sel], axis=1)]
    frac = np.mean(best > 40.0)
    print(f"fraction of hours with the best depth below 40 m: {frac:.3f}")
    assert frac > 0.0


def test_bad_arguments_name_the_value():
    with pytest.raises(ValueError, match="days 0 must be within"):
        fc.florida_current_section(days=0)
    with pytest.raises(ValueError, match="dt 0 s"):
        fc.florida_current_section(days=1, dt=0)
    with pytest.raises(ValueError, match="zmax 5 m"):
        fc.florida_current_section(days=1, zmax=5)


def test_cli_synth_section_writes_the_field(tmp_path, capsys):
    import json

    from mcttool.cli import main
    from mcttool.ocean.field import CurrentField
    out_nc = tmp_path / "sec.nc"
    rc = main(["ocean", "synth", "--kind", "section", "--days", "1", "--dz", "25", "--seed", "5",
               "--start", "2015-07-01", "--out", str(out_nc), "--json"])
    out, _ = capsys.readouterr()
    assert rc == 0
    res = json.loads(out)
    assert res["kind"] == "section" and res["stats"]["section"]["depth_max_m"] == 325.0
    f = CurrentField.from_netcdf(out_nc)
    g = fc.florida_current_section(days=1.0, dz=25.0, seed=5, start="2015-07-01")
    assert np.max(np.abs(f.speed - g.speed)) <= 0.0005 * np.sqrt(2) + 1e-9   # 1 mm/s east, north
    rc = main(["ocean", "synth", "--kind", "section", "--days", "1", "--zmax", "2", "--json"])
    _, err = capsys.readouterr()
    assert rc == 1 and "--zmax 2 m is outside the allowed range [10, 1000] m" in err


@pytest.mark.parametrize("name", ["summer", "winter"])
def test_shipped_section_defaults_are_what_their_command_writes(name, tmp_path, capsys):
    import shlex

    from mcttool.cli import main
    from mcttool.ocean.default_data import SECTION_DEFAULTS, load_default_field
    f = load_default_field(name)
    assert f.speed.shape == (8064, 66) and f.dt_s == 600.0
    assert list(f.ds.attrs["train_days"]) == [0.0, 40.0]
    assert list(f.ds.attrs["held_out_days"]) == [40.0, 56.0]
    assert str(f.times[0])[:10] == SECTION_DEFAULTS[name]["start"][:10]
    cmd = shlex.split(f.ds.attrs["regenerate_with"])
    assert cmd[:3] == ["mcttool", "ocean", "synth"]
    out = tmp_path / "again.nc"
    cmd[cmd.index("--out") + 1] = str(out)
    assert main(cmd[1:]) == 0
    capsys.readouterr()
    g = _read(out)
    np.testing.assert_array_equal(g.ds["east"].values, f.ds["east"].values)
    np.testing.assert_array_equal(g.ds["north"].values, f.ds["north"].values)


def _read(path):
    from mcttool.ocean.field import CurrentField
    return CurrentField.from_netcdf(path)


def test_turbulence_level_is_the_fact_sheet_spectrum(month):
    from mcttool.ocean import synthetic as syn
    n, dt = month["t_s"].size, 600.0
    f = np.fft.rfftfreq(n, dt)
    band = (f >= syn.TURBULENCE_BAND_HZ[0]) & (f < 0.5 / dt)
    var_unit = np.sum(syn.turbulence_psd(f[band], 1.0, _p("turbulence_ti"))
                      * np.sinc(f[band] * dt) ** 2) / (n * dt)
    realised = np.var(month["turbulence"][0], axis=0)
    mean = fc.mean_profile(month["z"])
    np.testing.assert_allclose(realised / (var_unit * mean ** 2), 1.0, atol=0.12)


def test_ensemble_turbulence_is_bounded_by_the_records_normal_day(month):
    """The record's normal day (fact sheet §9.5) keeps 13 h at 75 m within 0.28 m/s about
    1.19 m/s: the resolved turbulence alone, scaled to that mean, spans about that (median
    over 13 h windows), and P1's TI = 0.37 would span 2.7 times more."""
    j = int(np.argmin(np.abs(month["z"] - 75.0)))
    u = month["turbulence"][0][:, j] / fc.mean_profile(month["z"])[j] * 1.19
    n = 78
    windows = u[: u.size // n * n].reshape(-1, n)
    median_range = float(np.median(windows.max(1) - windows.min(1)))
    assert 0.15 < median_range < 0.28 * 1.15
    assert _p("turbulence_ti") == pytest.approx(0.37 / 2.74, abs=0.002)
    # the expected range of n normals: 2/sqrt(pi) for two samples (analytic), 4.83 for 78
    assert fc.expected_normal_range(2) == pytest.approx(2 / np.sqrt(np.pi), rel=1e-9)
    assert fc.expected_normal_range(78) == pytest.approx(4.835, abs=0.002)


def test_tides_are_barotropic_with_the_declared_constituents(month):
    from mcttool.ocean.synthetic import TIDES
    t = month["t_s"]
    along = month["tide"][0]
    cols = []
    for period_h, _ in TIDES.values():
        w = 2 * np.pi / (period_h * 3600)
        cols += [np.cos(w * t), np.sin(w * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), along[:, 0], rcond=None)
    np.testing.assert_allclose(np.hypot(coef[0::2], coef[1::2]), [a for _, a in TIDES.values()],
                               atol=1e-9)
    assert np.ptp(along, axis=1).max() == 0.0


def test_hourly_heading_and_speed_ranges_over_13h_match_the_normal_record(month):
    # Fact sheet §9.5, Oct 1 ("normal", 13 h at 75 m): direction 4.29°..14.20° (9.9° range),
    # speed 1.06..1.34 m/s (0.28 m/s range). Medians over the 13 h windows of a month.
    z = list(month["z"])
    j = z.index(75.0)
    along = sum(month[k][0] for k in fc.PART_NAMES)[:, j]
    cross = sum(month[k][1] for k in fc.PART_NAMES)[:, j]
    a, c = along.reshape(-1, 6).mean(1), cross.reshape(-1, 6).mean(1)
    heading = np.degrees(np.arctan2(c, a))
    speed = np.hypot(a, c)
    windows = range(0, a.size - 13, 13)
    h_range = np.median([np.ptp(heading[i:i + 13]) for i in windows])
    s_range = np.median([np.ptp(speed[i:i + 13]) for i in windows])
    assert 9.9 / 2 < h_range < 9.9 * 2
    assert 0.28 / 2 < s_range < 0.28 * 2
