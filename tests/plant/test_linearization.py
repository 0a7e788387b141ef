"""The linear model against the nonlinear plant and the paper; trim sensitivities; calibration."""

import numpy as np
import pytest

from mcttool.plant.calibrate import UNCERTAIN, calibrate
from mcttool.plant.linearize import PAPER_EIGENVALUES, discretize, eigen_report, linearize
from mcttool.params import load_params, save_params
from mcttool.plant import Plant
from mcttool.plant.trim import paper_point, trim_point


@pytest.fixture(scope="module")
def design():
    tr = trim_point(1.6, depth=50.0)
    return tr, linearize(tr)


def test_linear_and_nonlinear_responses_match_for_200_s(design):
    """A small fill step: the discrete linear model and the nonlinear plant agree over 200 s.

    The nonlinear counterpart of the condensed linear model is the quasi-static-cable plant
    (the lumped one adds the node-velocity drag the condensation drops; see test_plant.py).
    The step moves the turbine by metres."""
    tr, sys = design
    sysd = discretize(sys, 2.0)
    du = np.array([0.03, 0.02, 0.0])
    plant = Plant(tr.params, cable="quasi_static")
    x = plant.expand_state(tr.x_eq, tr.e_eq)
    dx = np.zeros(13)
    err, peak = 0.0, 0.0
    for _ in range(100):
        x = plant.step(x, tr.u_eq + du, tr.e_eq, 2.0)
        dx = sysd.A @ dx + sysd.B @ du
        nonlin = x[:13] - tr.x_eq
        err = max(err, abs(nonlin[9] - dx[9]))
        peak = max(peak, abs(nonlin[9]))
    assert peak > 0.5
    assert err < 0.02 * peak
    np.testing.assert_allclose(x[10:13] - tr.x_eq[10:13], dx[10:13], atol=5e-4)


#: Relative distance reached per paper eigenvalue (upper half-plane representative), with a
#: small margin: (design point 1.6 m/s, 50 m), (the paper's operating point, trim --paper).
REACHED = {
    complex(-0.2731, 1.2585): (0.03, 0.015),    # roll
    complex(-0.2588, 0.9618): (0.13, 0.10),     # pitch
    complex(-0.2647, 0.3564): (0.31, 0.20),     # rotor-surge
    complex(-0.1754, 0.3793): (0.10, 0.045),    # yaw
    complex(-0.1121, 0.1549): (0.08, 0.045),    # yaw
    complex(-0.0033, 0.0021): (0.43, 0.38),     # slow sway on the cable
    complex(-0.0483, 0.0): (0.14, 0.23),        # sway/yaw, real
}


def _matched(rep):
    return {complex(*m["paper"]): m for m in rep["matching"] if m["paper"][1] >= 0}


def test_eigenvalue_matching_regression(design):
    """The shipped as-coded model against the paper's 13 eigenvalues at the design point, with
    the tolerances reached (so a change of physics that moves them shows)."""
    _, sys = design
    rep = eigen_report(sys)
    assert rep["omega_n_max"] == pytest.approx(1.29, rel=0.02)
    assert 2.3 < rep["Ts_max_shannon"] < 2.6 and rep["Ts"] == 2.0
    got = _matched(rep)
    for lam, (limit, _) in REACHED.items():
        assert got[lam]["rel_dist"] < limit, (lam, got[lam])
    assert {m["mode"] for m in rep["matching"]} >= {"roll", "pitch", "rotor", "yaw", "sway"}


def test_paper_point_reproduces_the_papers_inputs():
    res = paper_point()
    tr = res["trim"]
    assert tr.x_eq[4] == pytest.approx(1.49, abs=1e-6)
    np.testing.assert_allclose(tr.u_eq[:2], [0.4677, 0.4677], atol=1e-6)
    assert tr.u_eq[2] == pytest.approx(-188280.0, rel=0.005)      # the same K law
    assert abs(res["differences"]["x"]) < 5.0
    assert abs(res["differences"]["theta"]) < 0.02
    rep = eigen_report(linearize(tr))
    assert rep["omega_n_max"] == pytest.approx(1.29, rel=0.01)
    got = _matched(rep)
    for lam, (_, limit) in REACHED.items():
        assert got[lam]["rel_dist"] < limit, (lam, got[lam])


def test_trim_sensitivities_have_the_physical_sign():
    """More tank water -> deeper trim; more current -> deeper trim and more thrust."""
    base = trim_point(1.6, fill=0.5)
    wetter = trim_point(1.6, fill=0.45)
    faster = trim_point(1.8, fill=0.5)
    assert wetter.x_eq[9] > base.x_eq[9] + 1.0
    assert faster.x_eq[9] > base.x_eq[9] + 1.0
    assert faster.outputs["rotor_thrust"] > 1.2 * base.outputs["rotor_thrust"]
    # holding a depth in a faster current needs more air (the paper's P_HD cost, eq. (14))
    assert trim_point(1.8, depth=50.0).u_eq[0] > trim_point(1.6, depth=50.0).u_eq[0]


def test_calibration_improves_the_fit_within_bounds(tmp_path):
    res = calibrate(names=["virtual_mass_factor", "J_spin", "Cdn_body"], max_nfev=15)
    assert res["cost"]["after"] <= res["cost"]["before"]
    for row in res["table"]:
        assert row["lower"] <= row["after"] <= row["upper"]
    path = save_params(res["params"], tmp_path / "calibrated.toml", meta={"cost": 1.0})
    again = load_params(path)
    assert again == res["params"]
    assert len(UNCERTAIN) >= 8
    with pytest.raises(ValueError, match="cannot calibrate"):
        calibrate(names=["g"])
    assert PAPER_EIGENVALUES.size == 13
