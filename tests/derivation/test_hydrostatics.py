"""Gravity and buoyancy against the fact sheet's hand-computed values (§3.2)."""

import numpy as np
import pytest
import sympy as sp

from mcttool.derivation.frames import Rzyx
from mcttool.derivation.hydrostatics import hydrostatic_loads
from mcttool.derivation.symbols import make_symbols
from mcttool.params import Params


@pytest.fixture(scope="module")
def hydro():
    S = make_symbols()
    L_IB = Rzyx(S["phi"], S["theta"], S["psi"])
    loads = hydrostatic_loads(S, L_IB.T)
    args = [S.x, S.u, S.p]
    F = sp.lambdify(args, loads["F"])
    M = sp.lambdify(args, loads["M"])
    return F, M


@pytest.mark.parametrize("fill, kn", [(0.0, 89.84), (0.4677, 383.82), (0.5, 404.12),
                                      (1.0, 718.41)])
def test_net_vertical_force_matches_fact_sheet(hydro, fill, kn):
    F, _ = hydro
    x = np.zeros(13)
    p = Params.preset("as_coded").to_vector()
    fz = F(x, [fill, fill, 0.0], p)[2, 0]
    assert -fz / 1e3 == pytest.approx(kn, abs=0.01)   # upward = negative NED z


def test_moving_water_forward_pitches_nose_down(hydro):
    """Water from the aft to the forward tank: the forward tank loses air (B_f down), the aft
    gains it; the pitch moment M_y (positive nose up) decreases, for both physics variants."""
    _, M = hydro
    x = np.zeros(13)
    for physics in ("as_coded", "consistent"):
        p = Params.preset(physics).to_vector()
        base = M(x, [0.5, 0.5, 0.0], p)[1, 0]
        moved = M(x, [0.4, 0.6, 0.0], p)[1, 0]
        # the moment change is the tank couple: rho g V dB (x_f - x_a)
        P = Params.preset(physics)
        couple = P.rho * P.g * P.V_tank * 0.1 * (P.x_tank_f - P.x_tank_a)
        assert moved < base
        assert base - moved == pytest.approx(couple, rel=1e-9)


def test_as_coded_moment_reference_is_the_cg(hydro):
    """As coded the moments are about the whole-turbine CG (§3.3): the difference to the
    origin-referenced moments is r_CG x F, about +2.6 MN m in pitch at B = 0.5."""
    F, M = hydro
    x = np.zeros(13)
    u = [0.5, 0.5, 0.0]
    coded = M(x, u, Params.preset("as_coded").to_vector())[:, 0]
    origin = M(x, u, Params.preset("as_coded", sw_hs_moment_about_cg=0.0).to_vector())[:, 0]
    P = Params.preset("as_coded")
    r_cg = np.array([(P.m_b * P.xg_b + P.m_r * P.xg_r) / P.mass, 0.0, P.m_b * P.zg_b / P.mass])
    np.testing.assert_allclose(origin - coded, np.cross(r_cg, F(x, u, P.to_vector())[:, 0]),
                               rtol=1e-9)
    assert (origin - coded)[1] == pytest.approx(2.6e6, rel=0.05)
