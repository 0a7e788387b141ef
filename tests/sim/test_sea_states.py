"""Sea states of a run: the seeded H_s series' statistics, the named states, the turbulence
level, and the errors bad input gets."""

import numpy as np
import pytest

from mcttool.plant.environment import SeaState
from mcttool.sim import sea_states as ss
from mcttool.sim.environment import (TURBULENCE_BAND_HZ, TURBULENCE_TI,
                                     Turbulence)


def test_series_statistics_match_the_stated_process():
    # unclipped, a long series: log-normal with the stated median and sigma, AR(1) in ln H_s
    hs = ss.hs_series(40000, seed=3, bounds=(0.0, np.inf))
    g = np.log(hs)
    assert np.median(hs) == pytest.approx(ss.SERIES_MEDIAN_HS_M, rel=0.03)
    assert np.std(g) == pytest.approx(ss.SERIES_SIGMA_LN, rel=0.05)
    for lag in (1, 6, 12):
        r = np.corrcoef(g[:-lag], g[lag:])[0, 1]
        assert r == pytest.approx(np.exp(-lag * ss.SERIES_BLOCK_S / ss.SERIES_TAU_S), abs=0.03)


def test_series_is_seeded_and_within_the_record_range():
    a = ss.hs_series(48, seed=1)
    assert np.array_equal(a, ss.hs_series(48, seed=1))
    assert not np.array_equal(a, ss.hs_series(48, seed=2))
    lo, hi = ss.SERIES_BOUNDS_M
    assert a.min() >= lo and a.max() <= hi


def test_schedule_blocks_and_directions():
    sched = ss.sea_schedule("series", seed=0, t0_s=1000.0, duration_s=86400.0)
    assert len(sched.states) == 48
    assert sched.state_at(1000.0) is sched.states[0]
    assert sched.state_at(1000.0 + 1800.0) is sched.states[1]
    assert sched.state_at(1e9) is sched.states[-1]
    # direction through the record's three states
    assert ss.direction_for_hs([0.8, 2.0, 5.0]).tolist() == [60.0, 80.0, 90.0]
    for s in sched.states:
        assert s.direction_deg == pytest.approx(float(ss.direction_for_hs(s.hs)))


def test_named_states_are_the_record_values():
    assert ss.named_sea_state("irma").hs == 5.0 and ss.named_sea_state("irma").direction_deg == 90
    assert ss.named_sea_state("low_current").hs == 2.0
    assert ss.named_sea_state("normal").direction_deg == 60.0
    assert ss.named_sea_state("calm").calm


def test_mooring_frame_turns_the_direction():
    sched = ss.sea_schedule("irma")
    rel = sched.at(0.0, axis_rad=np.radians(10.0))
    assert rel.direction_deg == pytest.approx(80.0)
    assert sched.at(0.0, axis_rad=np.radians(100.0)).direction_deg == pytest.approx(350.0)


def test_mooring_frame_keeps_the_spectrum_and_spreading_of_the_state():
    state = SeaState(2.0, 80.0, seed=7, n_freq=20, omega_min=0.3, omega_max=1.5, n_dir=3,
                     spread_deg=45.0, s=10.0)
    rel = ss.SeaSchedule((state,)).at(0.0, axis_rad=np.radians(30.0))
    assert rel.direction_deg == pytest.approx(50.0)
    for name in ("hs", "seed", "n_freq", "omega_min", "omega_max", "n_dir", "spread_deg", "s"):
        assert getattr(rel, name) == getattr(state, name), name


def _band_integral(weight, f_lo, f_hi, n=400001):
    """Integral of f^(-5/3) weight(f) over [f_lo, f_hi] (trapezoid on a log grid), over the
    same integral of the whole 1/3600-10 Hz band without weight."""
    f = np.geomspace(f_lo, f_hi, n)
    lo, hi = TURBULENCE_BAND_HZ
    return np.trapezoid(f ** (-5 / 3) * weight(f), f) / (1.5 * (lo ** (-2 / 3) - hi ** (-2 / 3)))


def test_turbulence_level_is_the_reference_spectrum_in_the_band():
    # P1: 37 % over 1 h - 0.1 s "equals 20 % over 10 min - 0.1 s": the sharp band from 1/600 Hz
    sharp = Turbulence(seed=4, f_high_hz=0.25, f_low_hz=1.0 / 600.0, ensemble_s=None)
    lo, hi = TURBULENCE_BAND_HZ
    share = (600.0 ** (2 / 3) - 0.25 ** (-2 / 3)) / (lo ** (-2 / 3) - hi ** (-2 / 3))
    assert sharp.std == pytest.approx(np.full(3, TURBULENCE_TI / np.sqrt(3.0) * np.sqrt(share)),
                                      rel=1e-9)
    assert np.sqrt(np.sum(sharp.std**2)) == pytest.approx(0.20, abs=0.01)
    # the default: what the 10-minute ensembles' boxcar average leaves, 1 - sinc^2(f 600 s)
    # below their Nyquist frequency and all above it, against a quadrature with that weight
    turb = Turbulence(seed=4, f_high_hz=0.25)
    expected = _band_integral(lambda f: np.where(f < 1.0 / 1200.0,
                                                 1.0 - np.sinc(600.0 * f) ** 2, 1.0), lo, 0.25)
    assert np.sum(turb.std**2) / TURBULENCE_TI**2 == pytest.approx(expected, rel=0.02)
    t = np.arange(0.0, 48 * 3600.0, 4.0)
    series = np.array([turb.at(tk) for tk in t])
    assert np.std(series, axis=0) == pytest.approx(turb.std, rel=0.15)


def test_the_ensembles_and_the_plants_turbulence_carry_the_whole_spectrum():
    """A section's 10-minute ensembles hold S sinc^2 up to their Nyquist frequency, the plant's
    turbulence the rest, S (1 - sinc^2) below it and S above: together the spectrum up to the
    loop's 0.25 Hz (the sea-state scenario's steady current, which gets the ensembles' band as
    a continuous flow). Without the weight (a sharp cut at 1/600 Hz) a third went missing."""
    from mcttool.sim.environment import ensemble_turbulence

    lo = TURBULENCE_BAND_HZ[0]
    ti = 0.135
    total = (np.sum(ensemble_turbulence(0, ti).std**2)
             + np.sum(Turbulence(0, 0.25, intensity=ti).std**2)) / ti**2
    whole = _band_integral(np.ones_like, lo, 0.25)
    # the ensembles' band is horizontal: its vertical third is the plant's turbulence's alone
    vertical_ens = _band_integral(lambda f: np.sinc(600.0 * f) ** 2, lo, 1.0 / 1200.0) / 3.0
    assert total == pytest.approx(whole - vertical_ens, rel=0.02)
    sharp = (np.sum(ensemble_turbulence(0, ti).std**2) + np.sum(
        Turbulence(0, 0.25, intensity=ti, f_low_hz=1.0 / 600.0, ensemble_s=None).std**2)) / ti**2
    assert sharp < 0.8 * total


def test_a_studys_plant_meets_the_whole_spectrum_from_its_interpolated_record():
    """A study's plant meets a section's 10-minute record interpolated linearly between its
    samples, which keeps sinc^4(f 600 s) of what the samples hold (about two thirds of their
    turbulence's variance): the record's turbulence (the section generator's own, sampled as
    the plant's ocean samples the truth) and the run's turbulence together carry the along-
    stream spectrum up to 0.25 Hz (plus the interpolation's images above the record's Nyquist
    frequency, about 1 % of it); without ``interval_s`` a sixth of it went missing."""
    from mcttool.ocean.florida_current import turbulence
    from mcttool.planning.problem import SpeedField

    dt, n, ti = 600.0, 200 * 144, 0.135
    depths = np.array([40.0, 60.0])
    u = turbulence(np.random.default_rng(3), n, dt, depths, np.ones(2), ti=ti)[0]
    record = SpeedField(dt * np.arange(n), depths, 1.0 + u)
    # the plant's ocean reads rows_at, the same arithmetic as speed_at
    met = record.speed_at(np.arange(0.0, (n - 1) * dt, 47.0), [40.0])[:, 0]
    lo, hi = TURBULENCE_BAND_HZ
    whole = (ti**2 / 3.0) * (lo ** (-2 / 3) - 0.25 ** (-2 / 3)) / (lo ** (-2 / 3) - hi ** (-2 / 3))
    turb = Turbulence(0, 0.25, intensity=ti, interval_s=dt)
    assert (np.var(met) + turb.std[0] ** 2) / whole == pytest.approx(1.01, abs=0.04)
    assert (np.var(met) + Turbulence(0, 0.25, intensity=ti).std[0] ** 2) / whole < 0.86
    # above the record's Nyquist frequency the run's turbulence is the whole spectrum
    above = turb.f_hz >= 0.5 / dt
    np.testing.assert_allclose(turb.amplitude[:, above], Turbulence(
        0, 0.25, intensity=ti, ensemble_s=None).amplitude[:, above], rtol=1e-12)


@pytest.mark.parametrize("kwargs, msg", [
    ({"interval_s": 1.0}, r"sample interval 1.0 s is outside \[2, 3600\] s"),
    ({"interval_s": np.nan}, r"sample interval nan s is outside \[2, 3600\] s"),
    ({"interval_s": 600.0, "ensemble_s": None}, r"sample interval 600.0 s needs an ensemble_s"),
    ({"ensemble_s": 7200.0}, r"ensemble length 7200.0 s is outside \[2, 3600\] s")])
def test_bad_turbulence_windows(kwargs, msg):
    with pytest.raises(ValueError, match=msg):
        Turbulence(0, 0.25, **kwargs)


@pytest.mark.parametrize("hs, msg", [(-1.0, "-1.0 m is outside"), (np.nan, "nan m is outside")])
def test_bad_wave_height(hs, msg):
    with pytest.raises(ValueError, match=msg):
        SeaState(hs, 80.0)


@pytest.mark.parametrize("direction", [-5.0, 360.0, np.nan])
def test_bad_wave_direction(direction):
    with pytest.raises(ValueError, match=r"outside \[0, 360\)"):
        SeaState(2.0, direction)


def test_unresolvable_wave_period():
    sea = SeaState(2.0, 80.0, omega_max=2.0)
    ss.check_resolvable(sea, 0.05)
    with pytest.raises(ValueError, match=r"wave period 3.14 s .* needs integrator sub-steps"):
        ss.check_resolvable(sea, 0.5)


def test_unknown_sea_state_names_the_choices():
    from mcttool.sim.study import StudyConfig

    with pytest.raises(ValueError, match="sea_state 'storm' is not one of calm, normal"):
        StudyConfig(sea_state="storm")
    with pytest.raises(ValueError, match="not one of"):
        ss.named_sea_state("series")
