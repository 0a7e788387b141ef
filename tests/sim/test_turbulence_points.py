"""The turbulence at the rotor centre, over the rotor disc and at the chamber (fact sheet §9.2):
the coherence of the points against closed forms and an independent quadrature, the seeded
series' second moments against the coherence they are built from."""

import numpy as np
import pytest

from mcttool.sim.environment import (TURBULENCE_COHERENCE_C, TURBULENCE_COHERENCE_SPEED,
                                     Turbulence, point_coherence, turbulence_points)

R, H = 10.0, 15.34072          # the shipped rotor radius and chamber height, m


def test_low_frequency_coherence_falls_with_the_mean_distances_of_a_uniform_disc():
    # 1 - exp(-a r) ~ a r: the slope at f -> 0 is the mean distance. Two uniform points of a
    # disc are 128 R / (45 pi) apart on average, a uniform point and the centre 2 R / 3.
    f = np.array([1e-7])
    a = TURBULENCE_COHERENCE_C * f[0] / TURBULENCE_COHERENCE_SPEED
    coh = point_coherence(f, R, H)[0]
    assert (1.0 - coh[1, 1]) / a == pytest.approx(128.0 * R / (45.0 * np.pi), rel=5e-3)
    assert (1.0 - coh[0, 1]) / a == pytest.approx(2.0 * R / 3.0, rel=5e-3)
    assert (1.0 - coh[0, 2]) / a == pytest.approx(H, rel=1e-4)     # (a H)^2 / 2 is 1.3e-5
    np.testing.assert_allclose(np.diag(coh)[[0, 2]], 1.0)


def test_disc_coherence_matches_a_monte_carlo_quadrature():
    rng = np.random.default_rng(11)
    n = 4000
    r, th = R * np.sqrt(rng.uniform(size=(2, n))), rng.uniform(0, 2 * np.pi, size=(2, n))
    p, q = (np.column_stack([r[i] * np.cos(th[i]), r[i] * np.sin(th[i])]) for i in (0, 1))
    f = np.array([0.003, 0.02, 0.1])
    a = TURBULENCE_COHERENCE_C * f / TURBULENCE_COHERENCE_SPEED
    coh = point_coherence(f, R, H)
    mc_dd = np.exp(-np.outer(a, np.linalg.norm(p - q, axis=1))).mean(axis=1)
    mc_dv = np.exp(-np.outer(a, np.hypot(p[:, 0], p[:, 1] + H))).mean(axis=1)
    np.testing.assert_allclose(coh[:, 1, 1], mc_dd, rtol=0.03, atol=2e-3)
    np.testing.assert_allclose(coh[:, 1, 2], mc_dv, rtol=0.03, atol=2e-3)
    # positive semi-definite at every frequency, as covariances of averages must be
    full = Turbulence(0, 0.25).coherence
    assert np.linalg.eigvalsh(full).min() > -1e-9


def test_the_rotor_centre_keeps_the_single_point_series():
    T = Turbulence(3, 0.25, intensity=0.135)
    for t in (0.0, 517.0, 86400.0 + 3.0):
        np.testing.assert_allclose(T.at_points(t)[0], T.at(t), rtol=1e-12, atol=1e-15)


def test_seeded_point_series_have_the_coherence_they_are_built_from():
    # over seeds (independent phases), at one time: E[u_i u_j] / E[u_0^2] is the share-weighted
    # coherence; the disc mean's variance ratio and the hull-chamber correlation are checked
    f_high = 0.25
    seeds = range(600)
    X = np.array([Turbulence(s, f_high, intensity=0.135).at_points(1000.0) for s in seeds])
    T = Turbulence(0, f_high, intensity=0.135)
    w = T.amplitude[0] ** 2
    expect_dd = np.sum(w * T.coherence[:, 1, 1]) / w.sum()
    expect_cv = np.sum(w * T.coherence[:, 0, 2]) / w.sum()
    hull, rotor, chamber = X[:, 0, :].ravel(), X[:, 1, :].ravel(), X[:, 2, :].ravel()
    n = hull.size                       # 3 components with the same spectrum and coherence
    var_ratio = np.mean(rotor**2) / np.mean(hull**2)
    assert var_ratio == pytest.approx(expect_dd, abs=4 * np.sqrt(2.0 / n) * expect_dd + 0.02)
    rho = np.mean(hull * chamber) / np.sqrt(np.mean(hull**2) * np.mean(chamber**2))
    assert rho == pytest.approx(expect_cv, abs=4 * (1 - expect_cv**2) / np.sqrt(n) + 0.01)
    assert expect_dd < 0.7 and expect_cv < 0.6         # the points are far from coherent
    np.testing.assert_allclose(T.std_points[1] ** 2 / T.std**2, expect_dd, rtol=1e-12)


def test_turbulence_points_turn_into_the_flow_and_scale_with_it():
    T = Turbulence(5, 0.25, intensity=0.135)
    t, speed, d = 777.0, 1.8, np.radians(30.0)
    out = turbulence_points(T, t, speed, d)
    hull, rotor, chamber = T.at_points(t) * speed
    for row, u in zip(out, (rotor, hull, chamber)):
        # the along-flow and across-flow parts back out of the NED row
        along = row[0] * np.cos(d) + row[1] * np.sin(d)
        across = -row[0] * np.sin(d) + row[1] * np.cos(d)
        np.testing.assert_allclose([along, across, row[2]], u, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("kwargs, text", [
    ({"rotor_radius_m": 0.0}, r"rotor radius 0.0 m is outside \(0, 100\] m"),
    ({"chamber_offset_m": np.nan}, r"chamber offset nan m is outside \(0, 100\] m"),
])
def test_bad_geometry_is_refused(kwargs, text):
    with pytest.raises(ValueError, match=text):
        Turbulence(0, 0.25, **kwargs)


def test_the_ensemble_band_has_the_level_a_sections_10_minute_record_holds():
    # the section generator's ensemble turbulence (rfft synthesis, its own code path) and the
    # steady current's stand-in for it carry the same variance per horizontal component
    from mcttool.ocean import florida_current as fc
    from mcttool.sim.environment import ensemble_turbulence

    rng = np.random.default_rng(4)
    n = 6 * 24 * 400                                   # 400 days of 10-minute ensembles
    rec = fc.turbulence(rng, n, 600.0, np.array([50.0]), np.array([1.0]), ti=0.135,
                        corr_length=0.0)
    band = ensemble_turbulence(0, 0.135)
    for comp in (0, 1):
        assert band.std[comp] == pytest.approx(np.std(rec[comp][:, 0]), rel=0.05)
    assert band.std[2] == 0.0                            # the ensembles are horizontal
    assert band.f_hz.max() < 1.0 / 1200.0 and band.f_hz.min() >= 1.0 / 3600.0
    # its own stream: not the phases of the plant's turbulence for the same seed
    assert not np.allclose(band.phase, Turbulence(0, 0.25).phase[:, :band.phase.shape[1]])


def test_a_runs_turbulence_is_correlated_over_its_own_turbines_disc_and_chamber():
    """A turbine with another rotor radius and chamber height (a --params file) gets the
    coherence of its own points in a study run's ocean."""
    import dataclasses

    from mcttool.params import Params
    from mcttool.plant import Plant
    from mcttool.sim.run import RunParts, ocean_environment
    from mcttool.sim.study import load_config

    config = load_config(profiles=["low"], planners=["fixed_50m"], forecaster="persistence",
                         sea_state="calm", supervisor=False, depth_floor=False,
                         anticipate=False, turbulence=True, hours=1, day=21, jobs=1)
    plant = Plant(dataclasses.replace(Params(), R_rotor=7.0, zc_vbc=-11.0), cable="lumped")
    env = ocean_environment(config, RunParts(config).truth("low"), 325.0, 21 * 86400.0,
                            3600.0, 2.0, plant)
    turb = env.turbulence
    np.testing.assert_allclose(turb.coherence, point_coherence(turb.f_hz, 7.0, 11.0),
                               rtol=0, atol=1e-12)
    assert np.abs(turb.coherence - point_coherence(turb.f_hz, R, H)).max() > 0.05
    # the truth's 10-minute ensembles, interpolated between their samples: the plant's
    # turbulence is what the interpolated average leaves
    from mcttool.sim.run import turbulence_options

    mine = Turbulence(config.seed, 0.25, rotor_radius_m=7.0, chamber_offset_m=11.0,
                      ensemble_s=600.0, interval_s=600.0, **turbulence_options(config))
    np.testing.assert_allclose(turb.amplitude, mine.amplitude, rtol=1e-12)


@pytest.mark.parametrize("dt, lowpass, window", [(600.0, None, 600.0), (600.0, 3600.0, 3600.0),
                                                 (600.0, 21600.0, 3600.0), (1.0, None, 2.0),
                                                 (1200.0, 0.0, 1200.0), (600.0, 900.0, 1200.0),
                                                 (600.0, 1700.0, 1800.0), (600.0, 200.0, 600.0)])
def test_the_window_a_truth_holds_is_its_interval_or_its_running_mean(dt, lowpass, window):
    from mcttool.sim.run import held_window_s

    assert held_window_s(dt * np.arange(10), lowpass) == window
    if lowpass and lowpass < 3600.0:    # the width the field's own running mean averages
        from mcttool.planning.problem import SpeedField

        step = np.zeros((40, 2))
        step[20:] = 1.0                 # a step: the running mean ramps over its width
        f = SpeedField(dt * np.arange(40), np.array([0.0, 1.0]), step).lowpassed(lowpass)
        assert np.count_nonzero((f.speed[:, 0] > 0) & (f.speed[:, 0] < 1)) * dt == window - dt
