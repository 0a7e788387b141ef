"""Two-component GP for a reversing tide: the combination, the fit, the saved model, the CLI."""

import json

import numpy as np
import pytest

from mcttool.cli import main
from mcttool.ocean import CurrentField
from mcttool.ocean.gp_components import (ComponentGP, combine_components, component_gp_from_dict,
                                         component_gp_to_dict)

M2_S = 12.4206012 * 3600.0


def test_combination_matches_the_rayleigh_and_far_from_zero_limits():
    sigma = np.full(4, 0.2)
    # n_samples and seed are accepted and ignored: the combination does not sample
    mean, std, _, _ = combine_components(np.zeros(4), sigma, np.zeros(4), sigma,
                                         n_samples=20000, seed=1)
    # |N(0, s^2 I_2)| is Rayleigh: mean s sqrt(pi/2), std s sqrt(2 - pi/2).
    np.testing.assert_allclose(mean, 0.2 * np.sqrt(np.pi / 2), rtol=1e-7)
    np.testing.assert_allclose(std, 0.2 * np.sqrt(2 - np.pi / 2), rtol=1e-7)
    mean, std, direction, spread = combine_components(np.array([2.0]), np.array([0.05]),
                                                      np.array([0.0]), np.array([0.05]),
                                                      n_samples=20000, seed=1)
    assert mean[0] == pytest.approx(2.0, abs=0.002) and std[0] == pytest.approx(0.05, rel=0.03)
    assert direction[0] == pytest.approx(90.0)          # toward east
    assert spread[0] == pytest.approx(np.degrees(0.05 / 2.0), rel=0.05)


def _reversing_tide(days=4.0, dt=1800.0, seed=0):
    """Flood/ebb along 20° true: the speed peaks twice per M2 cycle."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, days * 86400.0, dt)
    z = np.array([40.0, 50.0, 60.0, 70.0])
    amp = 1.6 * (1 - 0.002 * (z - 40.0))
    along = amp[None, :] * np.cos(2 * np.pi * t / M2_S)[:, None] + 0.1
    along = along + 0.03 * rng.standard_normal(along.shape)
    heading = np.radians(20.0)
    east, north = along * np.sin(heading), along * np.cos(heading)
    times = np.datetime64("2021-06-01T00:00", "ns") + (t * 1e9).astype("int64").astype(
        "timedelta64[ns]")
    return CurrentField.from_arrays(times, z, np.hypot(east, north), east, north,
                                    attrs={"site_latitude": 48.0})


def test_component_gp_forecasts_a_reversing_tide_and_round_trips():
    field = _reversing_tide()
    train = field.sel_time(0.0, 3 * 86400.0)
    gp = ComponentGP(window_days=2.0, max_iter=40).fit(train)
    fc = gp.forecast(3 * 86400.0, 12 * 3600.0, field.depths, observed=field)
    truth = np.stack([field.speed_at(fc.times_s, np.full(fc.times_s.shape, z))
                      for z in field.depths], axis=1)
    assert np.sqrt(np.mean((fc.mean - truth) ** 2)) < 0.15
    # the forecast turns with the tide: flood toward ~20°, ebb toward ~200°
    d = fc.direction_deg[:, 1]
    assert np.any(np.abs(d - 20.0) < 15.0) and np.any(np.abs(d - 200.0) < 15.0)
    again = component_gp_from_dict(json.loads(json.dumps(component_gp_to_dict(gp))), field)
    fc2 = again.forecast(3 * 86400.0, 12 * 3600.0, field.depths)
    np.testing.assert_allclose(fc2.mean, fc.mean, atol=1e-9)
    np.testing.assert_allclose(fc2.east_std, fc.east_std, atol=1e-9)


def test_component_gp_forecast_is_the_speed_its_component_forecasts_imply():
    field = _reversing_tide()
    gp = ComponentGP(window_days=1.0, max_iter=30).fit(field.sel_time(0.0, 3 * 86400.0))
    fc = gp.forecast(3 * 86400.0, 12 * 3600.0, field.depths, dt_s=600.0, observed=field)
    me, se, mn, sn = fc.east_mean, fc.east_std, fc.north_mean, fc.north_std
    # the tide turns within the 12 h: some cells are at slack water, |E (u, v)| < std
    assert np.any(np.hypot(me, mn) < np.hypot(se, sn)) and np.any(np.hypot(me, mn) > 1.0)
    # the exact second moment E S^2 = m_u^2 + s_u^2 + m_v^2 + s_v^2, cell by cell
    np.testing.assert_allclose(fc.mean ** 2 + fc.std ** 2, me ** 2 + se ** 2 + mn ** 2 + sn ** 2,
                               rtol=1e-12)
    # and the speed of draws from the two predictive Gaussians, cell by cell
    n = 10_000
    rng = np.random.default_rng(11)
    u = me + se * rng.standard_normal((n,) + me.shape)
    v = mn + sn * rng.standard_normal((n,) + me.shape)
    speed = np.sqrt(u * u + v * v)
    assert np.all(np.abs(fc.mean - speed.mean(axis=0)) < 5 * speed.std(axis=0) / np.sqrt(n))
    se_std = np.std((speed - speed.mean(axis=0)) ** 2, axis=0) / (2 * speed.std(axis=0)
                                                                  * np.sqrt(n))
    assert np.all(np.abs(fc.std - speed.std(axis=0)) < 5 * se_std)
    r = np.hypot((u / speed).mean(axis=0), (v / speed).mean(axis=0))
    spread = np.degrees(np.sqrt(-2 * np.log(r)))
    np.testing.assert_allclose(fc.direction_std_deg, spread, rtol=0.05)
    np.testing.assert_allclose(fc.direction_deg, np.degrees(np.arctan2(me, mn)) % 360.0)


def test_component_gp_needs_both_components():
    f = CurrentField.from_arrays(_reversing_tide().times, [50.0, 55.0],
                                 np.ones((_reversing_tide().times.size, 2)))
    with pytest.raises(ValueError, match="two-component GP needs east and north"):
        ComponentGP().fit(f)


def test_cli_fit_model_uv_and_forecast_direction(tmp_path, capsys):
    path = _reversing_tide(days=3.0).to_netcdf(tmp_path / "tide.nc")
    rc = main(["ocean", "fit", str(path), "--model", "uv", "--window-days", "1",
               "--max-iter", "15", "--save", str(tmp_path / "uv.json"), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert rc == 0 and info["model_kind"] == "uv" and set(info["components"]) == {"east",
                                                                                  "north"}
    rc = main(["ocean", "forecast", str(path), "--model", str(tmp_path / "uv.json"),
               "--t0-hours", "60", "--horizon-hours", "6", "--out", str(tmp_path / "f.nc"),
               "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["n_depths"] == 4
    import xarray as xr
    ds = xr.open_dataset(tmp_path / "f.nc")
    assert {"direction", "east_mean", "north_std"} <= set(ds.data_vars)
    # the speed's 95 % interval brackets its mean and is the forecast's own computed one
    assert np.all(ds.speed_q025 <= ds["mean"]) and np.all(ds["mean"] <= ds.speed_q975)
    from mcttool.ocean.gp_components import speed_quantiles
    lo, hi = speed_quantiles(ds.east_mean, ds.east_std, ds.north_mean, ds.north_std)
    np.testing.assert_allclose(ds.speed_q025, lo, rtol=1e-12)
    np.testing.assert_allclose(ds.speed_q975, hi, rtol=1e-12)


def test_synthetic_instrument_file_reads_back_with_its_geometry(tmp_path):
    pytest.importorskip("mhkit.dolfyn")
    import warnings

    from mcttool.ocean.qc import auto_preset, preset_settings, quality_control
    from mcttool.ocean.readers import read_any
    from mcttool.ocean.synthetic_adcp import synthetic_adcp_dataset, write_synthetic_adcp
    kwargs = dict(days=0.5, depth_m=120.0, cell_m=4.0, blank_m=2.0, n_spikes=5, seed=2)
    path = write_synthetic_adcp(tmp_path / "m.nc", **kwargs)
    ds = synthetic_adcp_dataset(**kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f = read_any(path)
    z_inst = f.ds.attrs["instrument_depth_m"]
    assert z_inst == pytest.approx(120.0, abs=0.05)                # depth sensor noise 5 cm
    z = np.sort(z_inst - ds["range"].values)
    np.testing.assert_allclose(f.depths, z[z >= 0], atol=1e-4)
    assert f.latitude == pytest.approx(26.094)
    clean, rep = quality_control(f, preset_settings(auto_preset(f)))
    assert rep.preset == "generic"
    assert rep.removed["instrument_depth"] == 3 * f.depths.size      # the deck ensembles
    assert rep.removed["side_lobe"] > 0 and rep.removed["spike"] >= 4


def test_component_gp_refuses_another_record_unless_allowed():
    field = _reversing_tide()
    train = field.sel_time(0.0, 3 * 86400.0)
    gp = ComponentGP(window_days=1.0, max_iter=40).fit(train)
    # Another realisation on the same grid and dates: a weaker tide, other noise.
    rng = np.random.default_rng(7)
    east = 0.6 * field.ds["east"].values + 0.03 * rng.standard_normal(field.speed.shape)
    north = 0.6 * field.ds["north"].values + 0.03 * rng.standard_normal(field.speed.shape)
    other = CurrentField.from_arrays(field.times, field.depths, np.hypot(east, north), east,
                                     north, attrs=field.ds.attrs)
    t0, horizon = 2.5 * 86400.0, 6 * 3600.0
    refusal = ("is not the record this GP was fitted on: .* of .* fingerprint cells differ by "
               "more than 0.001 m/s")
    with pytest.raises(ValueError, match=refusal):
        gp.forecast(t0, horizon, field.depths, observed=other)
    with pytest.raises(ValueError, match=refusal):
        gp.sample_speeds(t0, horizon, field.depths, 3, seed=0, observed=other)
    own = gp.forecast(t0, horizon, field.depths, observed=field)
    fc = gp.forecast(t0, horizon, field.depths, observed=other, allow_other_field=True)
    assert np.all(np.isfinite(fc.mean)) and np.all(fc.std > 0)
    # Conditioned on the weaker tide, the forecast follows it, not the training record: at the
    # origin the component means are those of each record's last measured profile.
    np.testing.assert_allclose(fc.north_mean[0], other.ds["north"].values[120], atol=0.1)
    assert np.max(np.abs(fc.north_mean[0] - own.north_mean[0])) > 0.2
    draws = gp.sample_speeds(t0, horizon, field.depths, 3, seed=0, observed=other,
                             allow_other_field=True)
    own_draws = gp.sample_speeds(t0, horizon, field.depths, 3, seed=0, observed=field)
    assert draws.shape == own_draws.shape == (3, fc.times_s.size, field.depths.size)
    assert np.max(np.abs(draws - own_draws)) > 0.1


def test_component_seeds_differ_for_every_seed_and_component():
    # seed + i gave component 1 (north) of seed 0 the draws of component 0 (east) of seed 1
    from mcttool.ocean.gp_components import component_seed

    seeds = {(s, i): component_seed(s, i) for s in range(50) for i in range(2)}
    assert len(set(seeds.values())) == len(seeds)
    assert component_seed(0, 1) == component_seed(0, 1)
