"""The trim in a current profile against an independent quasi-static cable solution."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import root

from mcttool.kinematics import Rzyx
from mcttool.plant.environment import ProfileEnvironment, SeaState
from mcttool.plant.trim import trim_in_profile, trim_point


def _cable_statics(P, anchor, cap, current):
    """The as-coded lumped cable of fact sheet §6.1-6.2 at rest, written from the fact sheet in
    NumPy (not the derivation): interior node force balance and the force on the top node.

    ``current(Z)`` is the NED water velocity at depth Z."""
    N = P.n_cable
    l_e = P.L_cable / N
    K = P.EA_cable / P.L_cable                              # K_c = EA / l
    Dn = P.rho * P.D_cable * P.L_cable * P.Cd_cable / 4     # full length, upper node only
    Dt = P.rho * np.pi * P.D_cable * P.L_cable * P.Cd_cable / 4
    W = (P.mu_cable - P.mud_cable) * P.g * P.L_cable / N

    def forces(inner):
        pos = np.vstack([anchor, inner.reshape(-1, 3), cap])
        F = np.zeros_like(pos)
        for e in range(1, N + 1):
            d = pos[e] - pos[e - 1]
            L = np.linalg.norm(d)
            ze = d / L
            T = max(K * (L - l_e), 0.0)
            F[e - 1] += T * ze
            F[e] -= T * ze
            v = -current(pos[e, 2])                           # node at rest
            vz = v @ ze
            vp = v - vz * ze
            sp, spp = np.linalg.norm(v), np.linalg.norm(vp)
            cb, sb = abs(vz) / sp, spp / sp
            fn = 0.5 - 0.1 * cb + 0.1 * sb - 0.4 * (cb**2 - sb**2) - 0.011 * 2 * sb * cb
            ft = -0.1945 + 0.203 * cb + 0.1945 * sb - 0.0681 * 2 * sb * cb
            F[e] += -Dn * fn * sp**2 * vp / spp - Dt * ft * sp**2 * np.sign(vz) * ze
            F[e, 2] += W if e < N else W / 2                   # nodes above the seabed
        return F

    guess = anchor + np.arange(1, N)[:, None] / N * (cap - anchor)
    sol = root(lambda n: forces(n)[1:-1].ravel() / 1e5, guess.ravel(), method="hybr",
               options={"xtol": 1e-13})
    assert sol.success, sol.message
    return sol.x.reshape(-1, 3), forces(sol.x)[-1]


@pytest.fixture(scope="module")
def jet_trim():
    z = np.arange(0.0, 326.0, 5.0)
    env = ProfileEnvironment(z, 0.4 + 1.4 * np.exp(-((z - 80.0) / 60.0) ** 2), 0.05)
    return env, trim_in_profile(env, 50.0)


def test_trim_in_profile_matches_independent_cable_statics(jet_trim):
    env, tr = jet_trim
    P = tr.params
    assert tr.residual < 1e-8
    x = tr.x_eq
    cap = x[7:10] + Rzyx(*x[10:13]) @ np.array([P.x_cap, 0.0, P.z_cap])
    anchor = np.array([0.0, 0.0, P.z_anchor])
    nodes, f_top = _cable_statics(P, anchor, cap, env.velocity_at)
    np.testing.assert_allclose(tr.nodes[1:-1], nodes, atol=1e-4)       # m
    f_plant = np.array([tr.outputs[k] for k in ("cable_fx", "cable_fy", "cable_fz")])
    np.testing.assert_allclose(f_plant, f_top, rtol=1e-7, atol=1e-2)   # N
    # the cable's pull balances what holds the turbine: the vertical force of the hydrostatics
    # (fact sheet §3.2: net buoyancy (m_d - m) g + rho V_tank g (B_f + B_a), up) against the
    # cable's downward pull and the small vertical components of thrust and drag
    buoy = P.net_buoyancy_empty + P.tank_buoyancy_full * (tr.u_eq[0] + tr.u_eq[1])
    assert abs(f_top[2] - buoy) < 0.05 * buoy


def test_trim_in_profile_differs_from_the_uniform_current(jet_trim):
    # the jet (maximum 1.8 m/s at 80 m) against a uniform current of the turbine's speed
    # (1.49 m/s): the jet's faster flow stays above 150 m and the deep cable sits in 0.4 m/s, so
    # the cable carries less drag, hangs upstream and higher, and the turbine needs less air
    # (computed: fills 0.400 against 0.437, tension 541 against 556 kN, the middle nodes 2.4 m
    # upstream and 6.3 m higher)
    env, tr = jet_trim
    e = env.equivalent_e(50.0)
    uni = trim_point(float(e[0]), depth=50.0, direction=float(e[2]))
    assert tr.u_eq[0] < uni.u_eq[0] - 0.02
    assert tr.cable_tension < 0.99 * uni.cable_tension
    d = tr.nodes[1:-1] - uni.nodes[1:-1]
    assert np.all(d[:, 0] < -0.5) and np.all(d[:, 2] < -3.0), d


def test_uniform_profile_trim_is_the_three_vector_trim():
    a = trim_in_profile(ProfileEnvironment.linear([1.6, 0.0, 0.0], 50.0), 50.0)
    b = trim_point(1.6, depth=50.0)
    np.testing.assert_allclose(a.x_eq, b.x_eq, atol=1e-8)
    np.testing.assert_allclose(a.u_eq, b.u_eq, rtol=1e-9)


def test_trim_refuses_a_sea_state():
    env = ProfileEnvironment([0.0, 325.0], [1.6, 1.6], 0.0, sea=SeaState(2.0, 80.0))
    with pytest.raises(ValueError, match=r"a trim needs a calm sea; the environment has H_s = 2.0 m"):
        trim_in_profile(env, 50.0)
