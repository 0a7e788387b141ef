"""Trim and linearization at the design point (the reference model's own trim, §10.3)."""

import numpy as np
import pytest

from mcttool.plant.linearize import discretize, eigen_report, linearize
from mcttool.plant import Plant
from mcttool.plant.trim import trim_point


@pytest.fixture(scope="module")
def design_trim():
    return trim_point(1.6, fill=0.5)


def test_reference_trim_reproduced(design_trim):
    """Fact sheet §10.3 (as-coded, uniform 1.6 m/s, fills 0.5)."""
    tr = design_trim
    assert tr.residual < 1e-8
    assert tr.x_eq[7] == pytest.approx(555.85, abs=0.5)
    assert tr.x_eq[8] == pytest.approx(1.7, abs=0.2)
    assert tr.x_eq[9] == pytest.approx(50.36, abs=0.1)
    assert tr.x_eq[11] == pytest.approx(0.0189, abs=0.001)
    assert tr.x_eq[12] == pytest.approx(3.1488, abs=0.001)
    assert tr.x_eq[4] == pytest.approx(1.634, rel=0.01)
    assert tr.u_eq[2] == pytest.approx(-226.9e3, rel=0.02)
    assert tr.cable_tension == pytest.approx(630.8e3, rel=0.01)
    ref_nodes = np.array([(0, 0, 325), (116.0, 0.3, 286.3), (229.1, 0.6, 240.0),
                          (338.8, 1.0, 186.0), (444.1, 1.3, 123.7), (543.9, 1.7, 53.1)])
    assert np.abs(tr.nodes - ref_nodes).max() < 0.3


def test_trim_is_an_equilibrium_of_the_lumped_plant(design_trim):
    tr = design_trim
    plant = Plant(tr.params, cable="lumped")
    x = plant.expand_state(tr.x_eq, tr.e_eq)
    x0 = x.copy()
    for _ in range(60):
        x = plant.step(x, tr.u_eq, tr.e_eq, 60.0)
    assert np.abs(x[7:10] - x0[7:10]).max() < 1e-3
    assert np.abs(x[10:13] - x0[10:13]).max() < 1e-6


def test_depth_and_fill_directions_agree(design_trim):
    tr = trim_point(1.6, depth=float(design_trim.x_eq[9]))
    np.testing.assert_allclose(tr.u_eq[:2], [0.5, 0.5], atol=1e-8)
    np.testing.assert_allclose(tr.x_eq, design_trim.x_eq, atol=1e-7)


def test_impossible_requests_name_the_limit():
    with pytest.raises(ValueError, match="outside the water column"):
        trim_point(1.6, depth=400.0)
    with pytest.raises(ValueError, match="outside \\[0, 1\\]"):
        trim_point(2.5, depth=1.0)
    # explicit fills are fills: a tank holds between no air and all air
    with pytest.raises(ValueError, match=r"fill_split \(1.2, 0.3\) \(B_f, B_a\) is outside"):
        trim_point(1.6, fill=0.5, fill_split=(1.2, 0.3))


def test_linear_model_has_the_papers_fastest_mode(design_trim):
    sys = linearize(trim_point(1.6, depth=50.0))
    rep = eigen_report(sys)
    assert all(v[0] < 0 for v in rep["eigenvalues"])          # stable about the trim
    assert rep["omega_n_max"] == pytest.approx(1.29, rel=0.05)
    assert len(rep["matching"]) == 13
    assert discretize(sys, 2.0).dt == 2.0


@pytest.mark.parametrize("switches, X, Z, theta_deg", [
    ({}, 555.9, 50.4, 1.08),
    ({"sw_hs_moment_about_cg": 0.0}, 561.4, 62.4, 5.24),
    ({"sw_body_drag_as_coded": 0.0}, 545.0, 32.2, 0.80),
    ({"sw_cable_as_coded": 0.0}, 533.1, 14.3, 1.08),
])
def test_quirk_switches_move_the_trim_as_the_fact_sheet_says(switches, X, Z, theta_deg):
    """Fact sheet §10.4: the effect of each flagged detail on the 1.6 m/s, B = 0.5 trim. Depth
    shifts of 12-36 m are compared relative to the as-coded trim (within 5 % + 0.1 m)."""
    from mcttool.params import Params

    tr = trim_point(1.6, fill=0.5, params=Params.preset("as_coded", **switches))
    coded = trim_point(1.6, fill=0.5)
    assert tr.x_eq[7] == pytest.approx(X, abs=0.5)
    dz_ours, dz_ref = tr.x_eq[9] - coded.x_eq[9], Z - 50.4
    assert abs(dz_ours - dz_ref) <= 0.05 * abs(dz_ref) + 0.1
    assert np.degrees(tr.x_eq[11]) == pytest.approx(theta_deg, abs=0.1)


def test_all_three_consistent_details_surface_the_turbine():
    """§10.4: with all three consistent the half-filled turbine surfaces (Z about -1 m)."""
    from mcttool.params import Params

    params = Params.preset("as_coded", sw_hs_moment_about_cg=0.0, sw_body_drag_as_coded=0.0,
                           sw_cable_as_coded=0.0)
    with pytest.raises(ValueError, match=r"settle at depth -\d"):
        trim_point(1.6, fill=0.5, params=params)


def test_non_convergence_raises_with_residual_and_iterate(monkeypatch):
    import mcttool.plant.trim as trim_module

    monkeypatch.setattr(trim_module, "MAX_ITER", 1)
    with pytest.raises(RuntimeError, match=r"did not converge: residual .* at x = \["):
        trim_module.trim_point(1.6, fill=0.5)
