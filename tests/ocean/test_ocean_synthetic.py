"""Synthetic Gulf Stream: determinism and the published/declared statistics it must carry."""

import numpy as np
import pytest

from mcttool.ocean import load_default_field, synthetic_gulf_stream
from mcttool.ocean import synthetic as syn
from mcttool.ocean.default_data import DEFAULT_SEEDS


@pytest.fixture(scope="module")
def comps():
    return syn.synthetic_components(days=30, dt=600, dz=20, shear="low", seed=3)


def test_same_seed_same_field_and_different_seed_differs():
    a = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=11)
    b = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=11)
    c = synthetic_gulf_stream(days=2, dt=1800, dz=50, seed=12)
    np.testing.assert_array_equal(a.speed, b.speed)
    assert np.max(np.abs(a.speed - c.speed)) > 0.05


@pytest.mark.parametrize("shear", ["low", "high"])
def test_mean_profile_meets_the_site_statistics(shear):
    prof = syn.SHEAR_PROFILES[shear]
    # Fact sheet §9.5: mean flow ~1.6 m/s, the design speed at the 50 m design depth.
    assert prof.speed(50.0) == pytest.approx(1.6, abs=1e-12)
    # Core ~1.7 m/s or more near the surface, decaying monotonically with depth.
    assert 1.69 <= prof.speed(0.0) <= 2.0
    z = np.arange(0, 401, 5.0)
    assert np.all(np.diff(prof.speed(z)) < 0)


def test_high_shear_has_more_shear_than_low():
    lo, hi = syn.SHEAR_PROFILES["low"], syn.SHEAR_PROFILES["high"]
    assert hi.shear(50.0) > 2 * lo.shear(50.0)
    assert hi.speed(300.0) < lo.speed(300.0) - 0.3


def test_inertial_period_at_the_site():
    # f = 2 Omega sin(26.094°): 27.2 h at the site.
    assert syn.inertial_period_s() / 3600 == pytest.approx(27.2, abs=0.1)


def test_band_variances_are_the_declared_ones(comps):
    z = comps["z"]
    mean = comps["mean"]
    # Meanders modulate the jet by exactly MEANDER_REL_STD over the record.
    m = comps["meander"][0][:, 0] / mean[0]
    assert np.std(m) == pytest.approx(syn.MEANDER_REL_STD, rel=1e-9)
    # Inertial: mean squared speed of the rotating part equals 2 sigma^2 at the surface.
    a, c = comps["inertial"][0][:, 0], comps["inertial"][1][:, 0]
    assert np.mean(a ** 2 + c ** 2) == pytest.approx(2 * syn.INERTIAL_STD_M_S ** 2, rel=1e-9)
    # Turbulence: realised along-stream variance matches the §9.2 spectrum integrated over the
    # resolved band with the 10-minute boxcar weight (random coefficients: ~3 % scatter).
    n, dt = comps["t_s"].size, 600.0
    f = np.fft.rfftfreq(n, dt)
    band = (f >= syn.TURBULENCE_BAND_HZ[0]) & (f < 0.5 / dt)
    var_unit = np.sum(syn.turbulence_psd(f[band], 1.0) * np.sinc(f[band] * dt) ** 2) / (n * dt)
    realised = np.var(comps["turbulence"][0], axis=0)
    np.testing.assert_allclose(realised / (var_unit * mean ** 2), 1.0, atol=0.12)
    # Turbulence std from the fact-sheet spectrum is a sizeable part of the 10-minute variance.
    assert 0.1 < np.sqrt(var_unit) * 1.6 < 0.3


def test_tidal_constituents_are_recovered_by_harmonic_analysis(comps):
    t = comps["t_s"]
    along = comps["tide"][0][:, 0]
    cols = []
    for period_h, _ in syn.TIDES.values():
        w = 2 * np.pi / (period_h * 3600)
        cols += [np.cos(w * t), np.sin(w * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), along, rcond=None)
    amps = np.hypot(coef[0::2], coef[1::2])
    np.testing.assert_allclose(amps, [a for _, a in syn.TIDES.values()], atol=1e-9)
    # Barotropic: the same at every depth.
    assert np.ptp(comps["tide"][0], axis=1).max() == 0.0


def test_inertial_oscillation_turns_clockwise_at_the_inertial_frequency(comps):
    w = comps["inertial"][0][:, 0] + 1j * comps["inertial"][1][:, 0]
    spec = np.abs(np.fft.fft(w)) ** 2
    freq = np.fft.fftfreq(w.size, 600.0)
    assert spec[freq < 0].sum() / spec.sum() > 0.95       # clockwise (northern hemisphere)
    neg = freq < 0
    # Power-weighted centre of the clockwise band: the envelope (periods > 4 days) spreads the
    # line symmetrically about the inertial frequency.
    f_centre = -np.sum(freq[neg] * spec[neg]) / spec[neg].sum()
    env_halfwidth = 1 / (syn.INERTIAL_ENVELOPE_MIN_PERIOD_DAYS * 86400)
    assert f_centre == pytest.approx(1 / syn.inertial_period_s(), abs=0.3 * env_halfwidth)
    # Surface-intensified.
    assert np.std(comps["inertial"][0][:, -1]) < 0.01 * np.std(comps["inertial"][0][:, 0])


@pytest.mark.parametrize("shear", ["low", "high"])
def test_shipped_field_statistics_against_site(shear):
    f = load_default_field(shear)
    j50, j75 = list(f.depths).index(50.0), list(f.depths).index(75.0)
    s50, s75 = f.speed[:, j50], f.speed[:, j75]
    assert s50.mean() == pytest.approx(1.6, abs=0.06)
    # Time-averaged power density at 50 m "reaches ~3.0 kW/m^2" off SE Florida (§9.5).
    p50 = 0.5 * 1030 * np.mean(s50 ** 3) / 1e3
    assert 2.0 < p50 < 3.2
    # The published 75 m extremes (Irma 2.09 m/s, low event 0.87 m/s) are plausible, not routine.
    lo, hi = np.percentile(s75, [1, 99])
    assert lo < 0.87 + 0.3 and hi > 2.09 - 0.3
    assert 0.87 < np.median(s75) < 2.09
    # Mean heading within the Oct 1 direction range 4.29°..14.20° at 75 m.
    heading = np.degrees(np.arctan2(f.ds["east"].values[:, j75].mean(),
                                    f.ds["north"].values[:, j75].mean()))
    assert 4.29 < heading < 14.20


def test_shipped_default_is_what_the_generator_writes():
    f = load_default_field("low")
    g = synthetic_gulf_stream(30.0, 600.0, 5.0, "low", DEFAULT_SEEDS["low"])
    # Stored as int16 at 1 mm/s: at most half a step apart.
    assert np.max(np.abs(f.speed - g.speed)) <= 0.0005 + 1e-9


def test_bad_arguments_name_the_value():
    with pytest.raises(ValueError, match="shear 'mid'"):
        synthetic_gulf_stream(days=1, shear="mid")
    with pytest.raises(ValueError, match="dt 0 s"):
        synthetic_gulf_stream(days=1, dt=0)
