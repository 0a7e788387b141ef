"""The sea-state synthesis against linear wave theory (fact sheet §9.3)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from mcttool.plant.environment import (SEA_STATES, SeaState, pm_spectrum, spreading_density,
                                       spreading_weights, wave_kinematics, wavenumber)

G, H = 9.81, 320.0


def test_dispersion_relation_finite_depth():
    omega = np.linspace(0.2, 2.0, 50)
    k = wavenumber(omega, G, H, deep_water=False)
    np.testing.assert_allclose(G * k * np.tanh(k * H), omega**2, rtol=1e-12)
    deep = wavenumber(omega, G, H, deep_water=True)
    np.testing.assert_allclose(deep, omega**2 / G, rtol=0)
    # finite depth lengthens the low-frequency waves (kh = 1.3 at 0.2 rad/s) and not the short
    assert k[0] > 1.05 * deep[0]
    assert abs(k[-1] / deep[-1] - 1) < 1e-12


@pytest.mark.parametrize("deep", [True, False])
def test_depth_decay(deep):
    # long-crested sea of two components: the amplitude of each in the time series of the
    # along-wave and vertical velocity (least squares on sin/cos of its frequency) decays with
    # depth as cosh k(h-Z)/cosh kh and sinh k(h-Z)/cosh kh (finite-depth linear theory)
    sea = SeaState(2.0, 30.0, n_freq=2, omega_min=0.4, omega_max=0.9, n_dir=1)
    c = sea.components(G, H, deep)
    k, om, A = c["k"], c["omega"], c["amplitude"][:, 0]
    theta = c["theta"][0]
    t = np.linspace(0.0, 600.0, 3001)
    basis = np.column_stack([np.sin(om[0] * t), np.cos(om[0] * t),
                             np.sin(om[1] * t), np.cos(om[1] * t)])
    for Z in (0.0, 35.0, 150.0, 300.0):
        v = np.array([wave_kinematics(sea, [[0.0, 0.0, Z]], ti, G, H, deep)["velocity"][0]
                      for ti in t])
        along = v[:, 0] * np.cos(theta) + v[:, 1] * np.sin(theta)
        for series, fn in ((along, np.cosh), (v[:, 2], np.sinh)):
            coef = np.linalg.lstsq(basis, series, rcond=None)[0]
            amp = np.hypot(coef[0::2], coef[1::2])
            np.testing.assert_allclose(amp, A * G * k / om * fn(k * (H - Z)) / np.cosh(k * H),
                                       rtol=1e-9, atol=1e-14)


def test_kinematics_are_a_potential_flow_with_the_surface_condition():
    sea = SEA_STATES["low_current"]
    rng = np.random.default_rng(3)
    d = 1e-3
    for _ in range(5):
        X, Y, Z, t = rng.uniform(-300, 300), rng.uniform(-300, 300), rng.uniform(5, 200), \
            rng.uniform(0, 1000)
        pts = np.array([[X, Y, Z], [X + d, Y, Z], [X, Y + d, Z], [X, Y, Z + d],
                        [X - d, Y, Z], [X, Y - d, Z], [X, Y, Z - d]])
        v = wave_kinematics(sea, pts, t, G, H, False)["velocity"]
        div = ((v[1, 0] - v[4, 0]) + (v[2, 1] - v[5, 1]) + (v[3, 2] - v[6, 2])) / (2 * d)
        curl_y = (v[3, 0] - v[6, 0]) / (2 * d) - (v[1, 2] - v[4, 2]) / (2 * d)
        scale = np.abs(v[0]).max() * 0.1
        assert abs(div) < 1e-6 * scale and abs(curl_y) < 1e-6 * scale
        # the analytic d/dZ and d/dt against finite differences
        kin = wave_kinematics(sea, pts[:1], t, G, H, False)
        np.testing.assert_allclose(kin["gradient"][0], (v[3] - v[6]) / (2 * d), atol=1e-8)
        dt = 1e-4
        vt = [wave_kinematics(sea, pts[:1], t + s, G, H, False)["velocity"][0] for s in (dt, -dt)]
        np.testing.assert_allclose(kin["acceleration"][0], (vt[0] - vt[1]) / (2 * dt), atol=1e-7)
    # kinematic surface condition: d eta/dt = upward velocity at Z = 0
    t = 123.4
    deta = (sea.elevation(t + 1e-4, 10.0, 20.0, G, H, False)
            - sea.elevation(t - 1e-4, 10.0, 20.0, G, H, False)) / 2e-4
    w_up = -wave_kinematics(sea, [[10.0, 20.0, 0.0]], t, G, H, False)["velocity"][0, 2]
    np.testing.assert_allclose(deta, w_up, rtol=1e-6)


@pytest.mark.parametrize("name", ["normal", "low_current", "irma"])
def test_spectral_moment_gives_hs(name):
    sea = SEA_STATES[name]
    c = sea.components(G, H, True)
    m0 = float(np.sum(c["amplitude"] ** 2) / 2)
    # the discrete sum is the Riemann sum of the spectrum on the 50 frequencies
    omega, d_omega = sea.frequencies()
    np.testing.assert_allclose(m0, np.sum(pm_spectrum(omega, sea.hs, G)) * d_omega, rtol=1e-12)
    # ... which approximates the band integral within its error (|S''| d_omega^2 (b-a) / 12 with
    # end corrections: bounded here by comparing with the trapezoid rule's difference)
    band = quad(lambda w: pm_spectrum(w, sea.hs, G), sea.omega_min, sea.omega_max)[0]
    ends = 0.5 * d_omega * (pm_spectrum(sea.omega_min, sea.hs, G) + pm_spectrum(sea.omega_max, sea.hs, G))
    assert abs(m0 - ends - band) < 2e-3 * band
    # the full spectrum has m0 = H_s^2 / 16 (the PM constants): 4 sqrt(m0) = H_s up to the tail
    # outside [0.2, 2] rad/s, which is computed, not assumed
    full = quad(lambda w: pm_spectrum(w, sea.hs, G), 1e-3, np.inf)[0]
    np.testing.assert_allclose(4 * np.sqrt(full), sea.hs, rtol=3e-3)
    tail = full - band
    # the sea's H_s is the spectrum's minus the band's truncation (Riemann end terms included):
    # 0.692 m for 0.8 m (the 2 rad/s cut-off), 1.956 m for 2.0 m, 4.988 m for 5.0 m
    np.testing.assert_allclose(4 * np.sqrt(m0), 4 * np.sqrt(full - tail + ends), rtol=1e-3)
    assert 4 * np.sqrt(m0) <= sea.hs


def test_spreading_weights():
    s = 25
    # the continuous density is normalised on [-pi, pi]
    np.testing.assert_allclose(quad(lambda th: spreading_density(th, s), -np.pi, np.pi)[0], 1.0,
                               rtol=1e-10)
    sea = SEA_STATES["irma"]
    rel = sea.directions() - np.deg2rad(sea.direction_deg + 180)
    w = spreading_weights(rel, s)
    np.testing.assert_allclose(w.sum(), 1.0, rtol=1e-14)
    np.testing.assert_allclose(w, w[::-1], rtol=1e-12)         # symmetric about the mean
    assert w.argmax() == 3
    # the reference's N_s D d_theta on the 30-degree grid sums to a little more than 1
    raw = spreading_density(rel, s).sum() * np.deg2rad(30.0)
    assert 1.0 < raw < 1.1
    # m0 over directions: the weights keep the variance exactly
    c = sea.components(G, H, True)
    np.testing.assert_allclose((c["amplitude"] ** 2).sum(axis=1) / 2,
                               pm_spectrum(c["omega"], sea.hs, G) * c["d_omega"], rtol=1e-12)


def test_phases_are_seeded():
    a = SeaState(2.0, 80.0, seed=4).components(G, H, True)["phase"]
    b = SeaState(2.0, 80.0, seed=4).components(G, H, True)["phase"]
    c = SeaState(2.0, 80.0, seed=5).components(G, H, True)["phase"]
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1.0


@pytest.mark.parametrize("kwargs, text", [
    (dict(hs=-1.0), "H_s = -1.0 m is outside [0, 20] m"),
    (dict(hs=float("nan")), "H_s = nan m is outside"),
    (dict(hs=1.0, direction_deg=360.0), "wave direction 360.0 deg is outside [0, 360) deg"),
    (dict(hs=1.0, direction_deg=-5.0), "outside [0, 360) deg"),
])
def test_bad_sea_states(kwargs, text):
    with pytest.raises(ValueError, match=text.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[")):
        SeaState(**kwargs)
