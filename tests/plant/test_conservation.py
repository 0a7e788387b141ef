"""With drag, cable and rotor switched off, the integrator conserves energy and momentum.

Consistent physics (every quirk off; the as-coded transport terms are not energy-neutral), a
neutrally buoyant variant (the fixed displacement set so that weight and buoyancy cancel at the
fills used) so the turbine stays in the water, started with motion in every degree of freedom.
Conserved: total mechanical energy ``1/2 nu^T M nu + V`` (M the generalised mass, V the
gravity/buoyancy potential), the horizontal linear momentum and the vertical component of the
angular momentum about the inertial origin (gravity and buoyancy are vertical).
"""

import numpy as np
import pytest
import sympy as sp

from mcttool.derivation.model import build_model
from mcttool.params import Params
from mcttool.plant import IntegratorSettings, Plant

FILLS = (0.45, 0.55)


def neutral_params() -> Params:
    base = Params.preset("consistent", load_drag=0.0, load_cable=0.0, load_rotor=0.0)
    water = base.rho * base.V_tank * (FILLS[0] + FILLS[1])
    return base.replace(md_b=base.m_b + base.m_r - base.md_r - water)


@pytest.fixture(scope="module")
def invariants():
    model = build_model("quasi_static")
    S = model.S
    nu = sp.Matrix(S.x[:7])
    T = (nu.T * model.M * nu)[0, 0] / 2
    E = sp.lambdify([S.x, S.u, S.p], T + model.energy["potential"])
    P = sp.lambdify([S.x, S.u, S.p], model.energy["P_I"])
    H = sp.lambdify([S.x, S.u, S.p], model.energy["H_I"])
    return E, P, H


def test_energy_and_momentum_conserved_over_100_s(invariants):
    E, P, H = invariants
    params = neutral_params()
    plant = Plant(params, cable="quasi_static",
                  integrator=IntegratorSettings("rk4", max_substep=0.01))
    x = np.array([0.3, 0.1, -0.05, 0.01, 1.2, 0.004, -0.006, 400.0, 5.0, 120.0, 0.05, 0.04, 2.8])
    u = np.array([*FILLS, 0.0])
    e = np.zeros(3)
    p = params.to_vector()
    E0, P0, H0 = E(x, u, p), P(x, u, p)[:, 0], H(x, u, p)[:, 0]
    for _ in range(50):
        x = plant.step(x, u, e, 2.0)
    E1, P1, H1 = E(x, u, p), P(x, u, p)[:, 0], H(x, u, p)[:, 0]
    # the motion is real: the hull has turned and moved
    assert abs(x[12] - 2.8) > 0.05 and abs(x[7] - 400.0) > 5.0
    assert abs(E1 - E0) <= 1e-6 * abs(E0)
    np.testing.assert_allclose(P1[:2], P0[:2], rtol=1e-6, atol=1e-6 * np.linalg.norm(P0))
    assert abs(H1[2] - H0[2]) <= 1e-6 * np.linalg.norm(H0)


def test_transport_terms_do_no_work():
    """nu^T c = 0: the transport terms are workless in both rotor-transport conventions (p_b,
    consistent; p_r, as coded: the rotor's own rate, which is also workless), while the two
    conventions do give different terms."""
    model = build_model("quasi_static")
    from mcttool.derivation.rigid_body import newton_euler

    S = model.S
    M, c = newton_euler(S)
    power = sp.lambdify([S.x, S.u, S.p], (sp.Matrix(S.x[:7]).T * c)[0, 0])
    terms = sp.lambdify([S.x, S.u, S.p], c)
    rng = np.random.default_rng(0)
    x = rng.normal(size=13)
    u = [0.5, 0.5, 0.0]
    consistent = Params.preset("consistent").to_vector()
    coded = Params.preset("consistent", sw_rotor_transport_pr=1.0).to_vector()
    scale = np.abs(terms(x, u, consistent)).max() * np.abs(x[:7]).max()
    assert abs(power(x, u, consistent)) < 1e-12 * scale
    assert abs(power(x, u, coded)) < 1e-12 * scale
    assert np.abs(terms(x, u, consistent) - terms(x, u, coded)).max() > 1e-3 * scale
