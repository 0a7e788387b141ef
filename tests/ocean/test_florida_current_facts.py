"""Florida Current section against the published facts it is built from.

Each test states the fact (``florida-current-facts.md`` sections 1-5, or the oct-model fact
sheet section 9) as a literal number, never through ``PARAMETERS``, so that a constant changed
away from its source fails here. Where the statistic is random, the tolerance is derived from
the record's sample size in the test; where it is deterministic, from the grid step.

A test marked ``xfail(strict=True)`` checks a fact the generator does not meet. It fails as
long as the discrepancy stands and turns into an error (XPASS) once it is fixed.
"""

import dataclasses

import numpy as np
import pytest

from mcttool.ocean import florida_current as fc

DAY = 86400.0
YEAR = 365.25 * DAY

# Lee (1975): east-west size ~10 km, north-south 2-3x longer, translation ~0.25 m/s northward.
EDDY_SIZE_EW_M = 10.0e3
EDDY_ASPECT_RANGE = (2.0, 3.0)
EDDY_TRANSLATION_M_S = 0.25
# Duing and Johnson (1971): southward flow up to 0.30 m/s in the lower half.
DEEP_SOUTHWARD_MAX_M_S = 0.30
# oct-model facts section 9.1: P1's shear U_Z = -U/325 is zero at the seabed, 325 m.
SEABED_M = 325.0


def _annual_fit(t_s, y):
    """Least-squares ``y = c0 + c1 cos(w t) + c2 sin(w t)`` with the 365.25-day period;
    returns the coefficients (columns for 2-D ``y``) and the residual."""
    w = 2 * np.pi / YEAR
    cols = np.column_stack([np.ones_like(t_s), np.cos(w * t_s), np.sin(w * t_s)])
    coef, *_ = np.linalg.lstsq(cols, y, rcond=None)
    return coef, y - cols @ coef


@pytest.fixture(scope="module")
def four_years():
    """Four years of the time series, 6 h steps, from 1 January 2015."""
    return fc.draw_processes(4 * 365.25, 6 * 3600.0, np.random.default_rng(21), start="2015-01-01")


def _transport_extreme_dates(proc):
    """Dates (numpy datetime64) of the fitted annual transport maximum and minimum in the
    first year of a record that starts on 1 January 2015."""
    coef, _ = _annual_fit(proc.t_s, proc.transport_sv)
    w = 2 * np.pi / YEAR
    t_max = (np.arctan2(coef[2], coef[1]) / w) % YEAR           # peak of c1 cos + c2 sin
    t0 = np.datetime64("2015-01-01T00:00:00")
    return (t0 + np.timedelta64(int(t_max), "s"),
            t0 + np.timedelta64(int(t_max + 0.5 * YEAR), "s"))


def test_annual_transport_maximum_falls_in_may_june_july(four_years):
    # Beal et al. (2008): "a maximum in May-June-July". The four-year record spans whole
    # periods of the annual line and the continuum (7-180 days) has no power at its frequency,
    # so the fitted date is exact to the 6 h step.
    t_max, _ = _transport_extreme_dates(four_years)
    assert np.datetime64("2015-05-01") <= t_max < np.datetime64("2015-08-01"), t_max


def test_annual_transport_minimum_falls_in_january(four_years):
    _, t_min = _transport_extreme_dates(four_years)
    assert np.datetime64("2016-01-01") <= t_min < np.datetime64("2016-02-01"), t_min


def test_summer_minus_winter_structure_at_the_mooring_is_the_first_baroclinic_mode():
    # Beal et al. (2008): "The difference between the summer and winter current structure
    # appears as a first baroclinic mode with zero crossing at 150 m. The maximum difference is
    # about 15 cm/s at the surface and is centered just offshore of the mean current core";
    # the mooring sits at the mean core. Summer and winter: the annual harmonic's values at the
    # middle of the transport maximum's May-June-July (16 June) and half a year later, so the
    # phase comes from the calendar, not from the generator.
    c = fc.section_components(days=4 * 365.25, dt=3600.0, dz=10.0, seed=22, zmax=320.0,
                              start="2015-01-01", turbulence_ti=0)
    t, z = c["t_s"], c["z"]
    along = sum(c[k][0] for k in fc.PART_NAMES)
    w = 2 * np.pi / YEAR
    summer_s = (np.datetime64("2015-06-16") - np.datetime64("2015-01-01")) / np.timedelta64(1, "s")
    phase = w * summer_s
    coef, resid = _annual_fit(t, along)
    diff = 2 * (coef[1] * np.cos(phase) + coef[2] * np.sin(phase))       # per depth, m/s
    # Standard error of the difference: the residual's variance over the effective number of
    # independent samples, taken as one per 3 days (the slowest non-annual parts left in the
    # residual, meanders and deep events, decorrelate within a few days).
    n_eff = t[-1] / (3 * DAY)
    se = 2 * np.sqrt(2 * resid.var(axis=0) / n_eff)
    # "About 15 cm/s": read as 0.15 +- 0.05 m/s (the quoted precision), plus 3 standard errors.
    assert abs(diff[0] - 0.15) < 0.05 + 3 * se[0], (diff[0], se[0])
    # Zero crossing at 150 m: read as +- 25 m, plus the crossing's standard error.
    k = int(np.flatnonzero((diff[:-1] > 0) & (diff[1:] <= 0))[0])
    z0 = z[k] + diff[k] / (diff[k] - diff[k + 1]) * (z[k + 1] - z[k])
    slope = abs(diff[k + 1] - diff[k]) / (z[k + 1] - z[k])
    assert abs(z0 - 150.0) < 25.0 + 3 * se[k] / slope, (z0, se[k] / slope)


def _one_eddy(proc, t_c, swirl):
    """``proc`` with the core held at the mooring and one eddy whose centre line passes it."""
    offset_km = fc.PARAMETERS["width_inshore"][0]            # places the centre at x = 0
    return dataclasses.replace(proc, core_km=np.zeros_like(proc.core_km),
                               eddies=np.array([[t_c, offset_km, swirl]]))


def test_eddy_east_west_size_north_south_passage_and_northward_translation():
    # Lee (1975), kinematic model: size ~10 km east-west (here the distance between the two
    # swirl maxima), north-south 2-3 times longer, carried north at ~0.25 m/s. At a fixed
    # mooring on the centre line the cross-stream extrema (at +-b along the track) are 2 b / c
    # apart in time, so the passage fixes b / c; with the east-west size this gives the range
    # 2 * (2..3) * 5 km / 0.25 m/s = 80 000..120 000 s.
    step = 60.0
    proc = fc.draw_processes(3.0, step, np.random.default_rng(23))
    t_c = 1.5 * DAY
    swirl = 0.5
    one = _one_eddy(proc, t_c, swirl)
    # East-west: along-stream velocity across the section at the passage time, 50 m grid.
    at_tc = dataclasses.replace(one, t_s=np.array([t_c]), core_km=np.zeros(1))
    x_km = np.arange(-15.0, 15.0 + 1e-9, 0.05)
    along = np.array([fc.eddy_velocity(at_tc, x, [0.0])[0][0, 0] for x in x_km])
    x_north, x_south = x_km[np.argmax(along)], x_km[np.argmin(along)]
    assert x_north > x_south                                      # cyclonic: north on the east
    assert (x_north - x_south) * 1e3 == pytest.approx(EDDY_SIZE_EW_M, abs=2 * 50.0)
    # North-south passage at the centre line: westward (inshore) flow first, then eastward, for
    # a cyclone moving north past the mooring.
    _, cross = fc.eddy_velocity(one, 0.0, [0.0])
    t_west, t_east = proc.t_s[np.argmin(cross[:, 0])], proc.t_s[np.argmax(cross[:, 0])]
    assert t_west < t_c < t_east
    a = 0.5 * EDDY_SIZE_EW_M
    lo, hi = (2 * r * a / EDDY_TRANSLATION_M_S for r in EDDY_ASPECT_RANGE)
    assert lo - step <= t_east - t_west <= hi + step, t_east - t_west


def test_meanders_turn_the_jet_at_the_eddies_translation_speed():
    # The jet's streamline angle is -(dx_c/dt) / c with c Lee's (1975) 0.25 m/s; the core
    # moves (its rate is not zero), so the check constrains c.
    c = fc.section_components(days=5.0, dt=600.0, dz=50.0, seed=24, turbulence_ti=0)
    along, cross = c["jet"]
    rate = c["processes"].core_rate
    assert np.std(rate) > 0.01                                   # m/s
    np.testing.assert_allclose(cross, -along * rate[:, None] / EDDY_TRANSLATION_M_S,
                               rtol=1e-12, atol=1e-15)


@pytest.fixture(scope="module")
def two_years():
    return fc.section_components(days=2 * 365.25, dt=3600.0, dz=5.0, seed=25, turbulence_ti=0)


def test_deep_southward_flow_reaches_but_never_exceeds_030(two_years):
    c = two_years
    z = c["z"]
    along = sum(c[k][0] for k in ("jet", "eddies", "wind", "baroclinic", "deep"))
    lower = z >= 0.5 * SEABED_M
    # Only the lower half turns (Duing and Johnson 1971).
    assert np.all(c["deep"][0][:, ~lower] == 0.0)
    assert np.any(c["deep"][0][:, lower] != 0.0)
    deepest_south = -along[:, lower].min()
    assert deepest_south <= DEEP_SOUTHWARD_MAX_M_S + 1e-9
    # Reached: with the declared event speeds uniform on 0.10..0.30 m/s, the largest of the
    # record's n events stays below 0.30 - d with probability ((0.20 - d) / 0.20)^n; d is set
    # for 1e-3. A 1-day event's peak is sampled within 30 min, so its weight is at least
    # cos^2(pi / 48): at most 0.5 % of (u + S) < 0.8 m/s is left.
    n = c["processes"].deep_events.shape[0]
    d = 0.20 * (1.0 - 1e-3 ** (1.0 / n))
    sampling = (1.0 - np.cos(np.pi / 48.0) ** 2) * 0.8
    assert deepest_south >= DEEP_SOUTHWARD_MAX_M_S - d - sampling, (deepest_south, d)


def test_deep_events_follow_the_declared_choices():
    # Intermittent, no seasonal cycle (Soloviev et al. 2017); the numbers are choices stated
    # in PARAMETERS, written out here: Poisson starts every 10 days on average, durations
    # uniform 1..3 days, speeds uniform 0.10..0.30 m/s. The share of time inside an event is
    # then 1 - exp(-E[D] / 10 d) = 1 - exp(-0.2) (Boolean model on a line).
    proc = fc.draw_processes(3652.5, 3600.0, np.random.default_rng(26))
    ev = proc.deep_events
    n = ev.shape[0]
    expected_n = 3652.5 / 10.0
    assert abs(n - expected_n) < 4 * np.sqrt(expected_n), n
    assert ev[:, 1].min() >= 1.0 * DAY and ev[:, 1].max() <= 3.0 * DAY
    assert abs(ev[:, 1].mean() / DAY - 2.0) < 4 * (2.0 / np.sqrt(12)) / np.sqrt(n)
    assert ev[:, 2].min() >= 0.10 and ev[:, 2].max() <= 0.30
    assert abs(ev[:, 2].mean() - 0.20) < 4 * (0.20 / np.sqrt(12)) / np.sqrt(n)
    # Sampling error of the covered share: the covered time is a Poisson sum of durations,
    # variance lambda T E[D^2] with E[D^2] = 13/3 day^2.
    share = np.mean(proc.deep_weight > 0)
    sigma = np.sqrt(expected_n * 13.0 / 3.0) / 3652.5
    assert abs(share - (1 - np.exp(-0.2))) < 4 * sigma, share


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "the column maximum is always in the top 200 m (deepest 165 m in 60-day records from "
    "three starts): the mean profile (florida_current.py, mean_profile) falls from 1.70 m/s at the "
    "surface to 0.70 m/s at 200 m, more than the upper parts' variability undoes (fact: "
    "maximum currents 'nearly always', not always, in the top 200 m)"))
def test_column_maximum_is_not_always_in_the_top_200m():
    # Facts section 4: the planning paper's week (Aug 10-16, 2015), 0.2-2 m/s over 0-350 m,
    # "maximum currents nearly always occur in the top 200 m" -- nearly, not always. A month of
    # 10-minute ensembles from 1 August 2015 should have some with the maximum deeper.
    c = fc.section_components(days=30.0, dt=600.0, dz=5.0, seed=27, start="2015-08-01")
    z = c["z"]
    speed = np.hypot(sum(c[k][0] for k in fc.PART_NAMES), sum(c[k][1] for k in fc.PART_NAMES))
    best = z[np.argmax(speed, axis=1)]
    assert np.any(best > 200.0)
