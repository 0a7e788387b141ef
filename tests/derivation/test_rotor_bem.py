"""Tests of the steady rotor BEM (mcttool.derivation.rotor_bem) and its fitted curves (rotor_curves.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.interpolate import CubicSpline

from mcttool.derivation import rotor_bem as rb

RAW_DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "reference" / "data"
RAW_NPZ = RAW_DATA / "rotor_fx83_20m.npz"
needs_raw = pytest.mark.skipif(not RAW_NPZ.is_file(), reason="raw rotor polars (/work/shared) absent")

# Fact sheet section 4.4: as-coded steady BEM, axial uniform flow 1.6 m/s, rho = 1025.18.
# Published to 3 decimals (C_P at lambda = 10 to 4).
FACT_TSR = np.array([7, 8, 9, 9.35, 10, 10.14, 10.5, 11, 12])
FACT_CP = np.array([0.494, 0.538, 0.560, 0.564, 0.5675, 0.568, 0.568, 0.567, 0.557])
FACT_CT = np.array([0.719, 0.836, 0.925, 0.952, 1.001, 1.012, 1.040, 1.079, 1.155])
CP_ROUNDING = np.where(FACT_TSR == 10, 0.5e-4, 0.5e-3)
CT_ROUNDING = np.full(FACT_TSR.shape, 0.5e-3)


@pytest.fixture(scope="module")
def blade():
    return rb.load_blade()


@pytest.fixture(scope="module")
def polars():
    return rb.load_fitted_polars()


@pytest.fixture(scope="module")
def curves_doc():
    with open(rb.CURVES_FILE, encoding="utf-8") as fh:
        return json.load(fh)


@pytest.fixture(scope="module")
def raw_polars():
    if not RAW_NPZ.is_file():
        pytest.skip("raw rotor polars absent")
    with np.load(RAW_NPZ) as d:
        return rb.Polars.from_degrees(d["angles_deg"], d["Cl_matrix"], d["Cd_matrix"])


# ---------------------------------------------------------------------------------- geometry
def test_blade_geometry_matches_fact_sheet(blade):
    assert blade.n_sections == 25 and blade.n_blades == 3
    assert blade.tip_radius_m == 10.0 and blade.hub_radius_m == 1.5
    assert blade.swept_area_m2 == pytest.approx(100 * math.pi)
    # Fact sheet 4.1: chord peak 1.645 m at r = 1.91..2.17 m, tip chord 0.246 m; twist 18.506..0.606 deg.
    i = int(np.argmax(blade.chord_m))
    assert blade.chord_m[i] == pytest.approx(1.645, abs=5e-4)
    assert 1.90 <= blade.radius_m[i] <= 2.17
    assert blade.chord_m[-1] == pytest.approx(0.246, abs=5e-4)
    assert np.rad2deg(blade.twist_rad[[0, -1]]) == pytest.approx([18.506, 0.606], abs=5e-4)
    # Coded widths sum to 8.4666 m (the last omits the half gap); consistent ones to R - r_hub.
    assert blade.radial_widths(True).sum() == pytest.approx(8.4666, abs=1e-4)
    assert blade.radial_widths(False).sum() == pytest.approx(8.5, abs=1e-12)


# ------------------------------------------------------------------------ published numbers
def test_as_coded_reproduces_fact_sheet_table(blade, polars, curves_doc):
    """Tolerance: the table's rounding plus the stated fitted-vs-raw polar BEM difference."""
    cp, ct = rb.bem_coefficients(FACT_TSR, polars=polars, blade=blade, variant="as_coded")
    fit = curves_doc["bem_vs_raw_tables"]
    assert fit["max_abs_dcp"] < 5e-4 and fit["max_abs_dct"] < 5e-4
    np.testing.assert_array_less(np.abs(cp - FACT_CP), CP_ROUNDING + fit["max_abs_dcp"] + 1e-6)
    np.testing.assert_array_less(np.abs(ct - FACT_CT), CT_ROUNDING + fit["max_abs_dct"] + 1e-6)


@needs_raw
def test_raw_tables_reproduce_fact_sheet_table(blade, raw_polars):
    """With the raw tables (the shipped linear lookup) only the table's rounding is left."""
    cp, ct = rb.bem_coefficients(FACT_TSR, polars=raw_polars, blade=blade, variant="as_coded")
    np.testing.assert_array_less(np.abs(cp - FACT_CP), CP_ROUNDING + 1e-4)
    np.testing.assert_array_less(np.abs(ct - FACT_CT), CT_ROUNDING + 1e-4)


@needs_raw
def test_fitted_polars_match_raw_tables(blade, polars, raw_polars, curves_doc):
    tsr = np.linspace(6.0, 15.0, 19)
    stated = curves_doc["bem_vs_raw_tables"]
    for variant in ("as_coded", "consistent"):
        cp_f, ct_f = rb.bem_coefficients(tsr, polars=polars, blade=blade, variant=variant)
        cp_r, ct_r = rb.bem_coefficients(tsr, polars=raw_polars, blade=blade, variant=variant)
        assert np.max(np.abs(cp_f - cp_r)) <= stated["max_abs_dcp"] + 1e-9
        assert np.max(np.abs(ct_f - ct_r)) <= stated["max_abs_dct"] + 1e-9


def test_textbook_variant_cp_max_near_051(blade, polars):
    """Fact sheet 4.4: a textbook BEM (Buhl, drag in the induction) gives C_P,max ~ 0.51."""
    tsr = np.linspace(6.0, 12.0, 25)
    cp, _ = rb.bem_coefficients(tsr, polars=polars, blade=blade, variant="textbook")
    cp_coded, _ = rb.bem_coefficients(tsr, polars=polars, blade=blade, variant="as_coded")
    assert cp.max() == pytest.approx(0.51, abs=0.01)
    assert cp.max() < cp_coded.max() - 0.04


@pytest.mark.parametrize("variant", ["as_coded", "consistent", "textbook"])
def test_design_point_below_betz_and_thrust_limit(blade, polars, variant):
    cp, ct = rb.bem_coefficients(10.2, polars=polars, blade=blade, variant=variant)
    assert 0.4 < cp < rb.BETZ_CP
    assert 0.8 < ct < 1.2


def test_consistent_last_width_adds_tip_area(blade, polars):
    tsr = np.array([8.0, 10.2, 12.0])
    cp_c, ct_c = rb.bem_coefficients(tsr, polars=polars, blade=blade, variant="as_coded")
    cp_k, ct_k = rb.bem_coefficients(tsr, polars=polars, blade=blade, variant="consistent")
    cp_o, ct_o = rb.bem_coefficients(tsr, polars=polars, blade=blade, variant="as_coded",
                                     last_dr_as_coded=False)
    np.testing.assert_allclose([cp_o, ct_o], [cp_k, ct_k], rtol=0, atol=1e-15)
    # The tip element is the only one that changes: 0.0168 -> 0.0502 m of loaded span.
    assert np.all(ct_k > ct_c) and np.all(ct_k - ct_c < 0.01)
    assert np.all(np.abs(cp_k - cp_c) < 0.003)


def test_solution_is_fixed_point_of_coded_induction_update(blade, polars):
    """Independent check of the steady limit, in the fact sheet's dimensional form (4.4 step 4).

    W_qs,n = B L' cos(phi) / (4 pi rho r F |u_w + f_g W_n|), L' = 1/2 rho c C_L (n^2 + t^2),
    W_qs,t = -B L' sin(phi) / (...), with n = u_w + W_n, t = -Omega r + W_t, u_w = -U.
    """
    rho, speed, lam = rb.RHO_DYNAMICS, 1.6, np.array([7.0, 10.2, 13.0])
    sol = rb.bem_solve(lam, polars=polars, blade=blade, variant="as_coded")
    omega = lam[:, None] * speed / blade.tip_radius_m
    r, c = blade.radius_m, blade.chord_m
    w_n = sol.a * speed
    w_t = -sol.a_prime * omega * r
    n = -speed + w_n
    t = -omega * r + w_t
    phi = np.arctan2(-n, -t)
    np.testing.assert_allclose(phi, sol.phi_rad, atol=1e-10)
    cl, _ = polars.lookup(phi - blade.twist_rad)
    f = 2 / np.pi * np.arccos(np.exp(-3 * (10 - r) / (2 * r * np.abs(np.sin(phi)))))
    a = w_n / speed
    fg = np.where(a <= 0.2, 1.0, (0.2 / a) * (2 - 0.2 / a))
    lift = 0.5 * rho * c * cl * (n**2 + t**2)
    denom = 4 * np.pi * rho * r * f * np.abs(-speed + fg * w_n)
    np.testing.assert_allclose(3 * lift * np.cos(phi) / denom, w_n, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(-3 * lift * np.sin(phi) / denom, w_t, rtol=1e-8, atol=1e-10)
    assert np.all(sol.n_roots == 1)


# ----------------------------------------------------------------------- actuator-disc limit
def _ideal_rotor(a: float, lam: float, a_c: float, *, n: int = 200, blades: int = 1000,
                 hub: float = 0.1, radius: float = 10.0, alpha_deg: float = 6.0):
    """A drag-free rotor designed for a uniform axial induction ``a`` at tip-speed ratio ``lam``.

    Each element: a' from the velocity triangle and the coded tangential relation, phi from the
    triangle, twist = phi - alpha, chord from the coded axial relation with Prandtl's F. Polars:
    C_L = pi sin(2 alpha) (thin aerofoil near 0), C_D = 0.
    """
    edges = np.linspace(hub, radius, n + 1)
    r = 0.5 * (edges[1:] + edges[:-1])
    lam_r = lam * r / radius
    if a <= a_c:
        k, fg = a / (1 - a), 1.0
    else:  # Spera: k (1-a)^2 = a_c^2 + (1 - 2 a_c) a
        k, fg = (a_c**2 + (1 - 2 * a_c) * a) / (1 - a) ** 2, (a_c / a) * (2 - a_c / a)
    q = k * (1 - a) ** 3 / ((1 - fg * a) * lam_r**2)  # a'(1 + a') = q
    a_prime = 0.5 * (-1 + np.sqrt(1 + 4 * q))
    phi = np.arctan2(1 - a, lam_r * (1 + a_prime))
    f = 2 / np.pi * np.arccos(np.exp(-blades * (radius - r) / (2 * r * np.sin(phi))))
    alpha = np.deg2rad(alpha_deg)
    sigma = 4 * f * np.sin(phi) ** 2 * k / (np.pi * np.sin(2 * alpha) * np.cos(phi))
    geometry = rb.BladeGeometry(r, 2 * np.pi * r * sigma / blades, phi - alpha, 0.1 * np.ones(n),
                                blades, radius, hub)
    grid = np.arange(-180.0, 180.001, 0.25)
    cl = np.tile(np.pi * np.sin(2 * np.deg2rad(grid))[:, None], (1, n))
    return geometry, rb.Polars.from_degrees(grid, cl, np.zeros_like(cl)), a_prime, f


def test_actuator_disc_limit_betz():
    """Uniform a = 1/3, momentum branch (a_c raised to 0.4), many blades: C_T -> 8/9, C_P -> 16/27."""
    a, hub = 1 / 3, 0.1
    variant = rb.BEMVariant("ideal", a_c=0.4, last_dr_as_coded=False)
    blade, polars, a_prime, f = _ideal_rotor(a, 40.0, 0.4, hub=hub)
    sol = rb.bem_solve(40.0, polars=polars, blade=blade, variant=variant)
    np.testing.assert_allclose(sol.a, a, atol=1e-10)
    np.testing.assert_allclose(sol.a_prime[0], a_prime, rtol=1e-8)
    assert f.min() > 0.9999
    annulus = 1 - (hub / 10.0) ** 2
    assert sol.ct[0] == pytest.approx(4 * a * (1 - a) * annulus, rel=1e-5)
    # Only the small wake-rotation loss separates C_P from Betz at lambda = 40.
    assert rb.BETZ_CP * 0.995 < sol.cp[0] < rb.BETZ_CP


def test_actuator_disc_with_wake_rotation_matches_quadrature():
    """At lambda = 8: C_P = (8/lambda^2) int x^3 a'(1-a) dx (momentum theory, F = 1, no drag)."""
    a, lam, hub = 1 / 3, 8.0, 0.1
    variant = rb.BEMVariant("ideal", a_c=0.4, last_dr_as_coded=False)
    blade, polars, _, _ = _ideal_rotor(a, lam, 0.4, hub=hub)
    cp, ct = rb.bem_coefficients(lam, polars=polars, blade=blade, variant=variant)
    a_p = lambda x: 0.5 * (-1 + math.sqrt(1 + 4 * a * (1 - a) / x**2))  # noqa: E731
    cp_exact = 8 / lam**2 * quad(lambda x: x**3 * a_p(x) * (1 - a), lam * hub / 10, lam)[0]
    assert cp == pytest.approx(cp_exact, rel=2e-4)  # midpoint rule with 200 elements
    assert cp < 4 * a * (1 - a) ** 2
    assert ct == pytest.approx(4 * a * (1 - a) * (1 - (hub / 10) ** 2), rel=1e-5)


def test_glauert_spera_branch_thrust():
    """Uniform a = 0.3 > a_c = 0.2 (as-coded correction): C_T = 4 (a_c^2 + (1 - 2 a_c) a)."""
    a, a_c, hub = 0.3, 0.2, 0.1
    variant = rb.BEMVariant("spera", a_c=a_c, last_dr_as_coded=False)
    blade, polars, _, _ = _ideal_rotor(a, 8.0, a_c, hub=hub)
    sol = rb.bem_solve(8.0, polars=polars, blade=blade, variant=variant)
    np.testing.assert_allclose(sol.a, a, atol=1e-10)
    expected = 4 * (a_c**2 + (1 - 2 * a_c) * a) * (1 - (hub / 10) ** 2)
    assert sol.ct[0] == pytest.approx(expected, rel=1e-5)
    assert sol.ct[0] > 4 * a * (1 - a) * (1 - (hub / 10) ** 2)  # Spera lifts C_T above momentum


# ---------------------------------------------------------------------------- fitted curves
def test_curves_file_interface(curves_doc):
    for key in ("_about", "generated_by", "source", "curve_form", "variants", "polars",
                "bem_vs_raw_tables", "helpers"):
        assert key in curves_doc
    assert curves_doc["generated_by"] == "derivation/fit_rotor_curves.py"
    assert curves_doc["curve_form"].startswith("C(lambda) = sum_k c_k * s**k")
    for name in ("as_coded", "consistent"):
        v = curves_doc["variants"][name]
        assert len(v["cp_coeffs"]) == 7 and len(v["ct_coeffs"]) == 7
        assert v["lambda_min"] <= 7.0 and v["lambda_max"] >= 13.0
        assert v["lambda_c"] == pytest.approx(0.5 * (v["lambda_min"] + v["lambda_max"]))
        assert len(v["table"]["tsr"]) == len(v["table"]["cp"]) == len(v["table"]["ct"])
        assert max(v["fit_max_abs_error"].values()) <= 0.003


@pytest.mark.parametrize("variant", ["as_coded", "consistent"])
def test_table_reproduced_by_in_repo_bem(blade, polars, variant):
    curves = rb.load_rotor_curves(variant)
    tsr = curves.table_tsr[::9]
    sol = rb.bem_solve(tsr, polars=polars, blade=blade, variant=variant)
    np.testing.assert_allclose(sol.cp, curves.table_cp[::9], atol=1e-10)
    np.testing.assert_allclose(sol.ct, curves.table_ct[::9], atol=1e-10)
    # One steady state per element over the whole range: no choice between branches was made.
    assert np.all(sol.n_roots == 1)
    # (a -> 1 only in the tip element at high lambda, where F is small and Spera keeps a < 1)
    assert np.all((sol.a > -0.05) & (sol.a < 1.0)) and np.all(sol.tip_loss > 0)


@pytest.mark.parametrize("variant", ["as_coded", "consistent"])
def test_curves_match_table_within_stated_error(variant):
    c = rb.load_rotor_curves(variant)
    assert np.max(np.abs(c.cp(c.table_tsr) - c.table_cp)) <= c.fit_max_abs_error_cp + 1e-12
    assert np.max(np.abs(c.ct(c.table_tsr) - c.table_ct)) <= c.fit_max_abs_error_ct + 1e-12
    # and the stated error is the real one, not a loose bound
    assert np.max(np.abs(c.cp(c.table_tsr) - c.table_cp)) > 0.5 * c.fit_max_abs_error_cp


@pytest.mark.parametrize("variant", ["as_coded", "consistent"])
def test_curves_smooth_between_table_points(variant):
    c = rb.load_rotor_curves(variant)
    fine = np.linspace(c.lambda_min, c.lambda_max, 20 * c.table_tsr.size)
    for curve, table, err in ((c.cp, c.table_cp, c.fit_max_abs_error_cp),
                              (c.ct, c.table_ct, c.fit_max_abs_error_ct)):
        # No wiggle between nodes: the curve stays as close to a spline of the table as at them.
        gap = np.abs(curve(fine) - CubicSpline(c.table_tsr, table)(fine))
        assert gap.max() <= err + 2e-4
    # C_P: a single maximum, at lambda 10..10.5; C_T: strictly increasing.
    dcp = c.dcp_dlambda(fine)
    assert np.count_nonzero(np.diff(np.sign(dcp))) == 1
    lam_peak = fine[np.argmax(c.cp(fine))]
    assert 10.0 <= lam_peak <= 10.5
    assert np.all(c.dct_dlambda(fine) > 0)


def test_curves_extrapolate_linearly_with_continuous_slope():
    c = rb.load_rotor_curves("as_coded")
    for end, step in ((c.lambda_min, -1.0), (c.lambda_max, 1.0)):
        for f, df in ((c.cp, c.dcp_dlambda), (c.ct, c.dct_dlambda)):
            assert f(end + step) == pytest.approx(f(end) + step * df(end), abs=1e-12)
            assert df(end + 1e-9 * step) == pytest.approx(df(end - 1e-9 * step), abs=1e-6)
    assert np.shape(c.cp(np.array([1.0, 10.0, 20.0]))) == (3,)


@pytest.mark.parametrize("variant", ["as_coded", "consistent"])
def test_equilibrium_tsr_of_generator_law(curves_doc, variant):
    """Fact sheet 4.6: C_P/lambda^3 = K/(1/2 rho pi R^5) = 5.275e-4 at lambda* ~ 10.2."""
    c = rb.load_rotor_curves(variant)
    lam_star = rb.equilibrium_tsr(c)
    assert lam_star == pytest.approx(10.2, abs=0.1)
    assert c.cp(lam_star) / lam_star**3 == pytest.approx(5.275e-4, rel=1e-3)
    # the committed value is reproduced from the constants the fit recorded beside it
    doc = curves_doc["helpers"]["equilibrium_tsr"]
    assert doc[variant] == pytest.approx(rb.equilibrium_tsr(c, k_gen=doc["K_N_m_s2"]), abs=1e-9)


# -------------------------------------------------------------------------------- bad input
def test_bad_input_is_rejected(blade, polars):
    for bad in (0.0, -3.0, np.nan, 80.0):
        with pytest.raises(ValueError, match="tip-speed ratio"):
            rb.bem_coefficients(bad, polars=polars, blade=blade)
    with pytest.raises(ValueError, match="variant"):
        rb.bem_coefficients(10.0, polars=polars, blade=blade, variant="glauert")
    with pytest.raises(ValueError, match="a_c"):
        rb.BEMVariant("x", a_c=1.2)
    with pytest.raises(ValueError, match="variant"):
        rb.load_rotor_curves("textbook")
    short = rb.BladeGeometry(blade.radius_m[:5], blade.chord_m[:5], blade.twist_rad[:5],
                             blade.thickness_m[:5], 3, 10.0, 1.5)
    with pytest.raises(ValueError, match="sections"):
        rb.bem_coefficients(10.0, polars=polars, blade=short)
    with pytest.raises(ValueError, match="radii"):
        rb.BladeGeometry(blade.radius_m[::-1], blade.chord_m, blade.twist_rad, blade.thickness_m,
                         3, 10.0, 1.5)


def test_wide_table_reproduced_and_outside_fitted_polars_reported(blade, polars, curves_doc):
    """The fitted polars cover lambda 3..16 (+ margin); far outside, the BEM must say so."""
    wide = curves_doc["bem_table_wide"]
    tsr = np.array(wide["tsr"][::13])
    for variant in ("as_coded", "textbook"):
        cp, ct = rb.bem_coefficients(tsr, polars=polars, blade=blade, variant=variant)
        np.testing.assert_allclose(cp, wide[variant]["cp"][::13], atol=1e-10)
        np.testing.assert_allclose(ct, wide[variant]["ct"][::13], atol=1e-10)
    with pytest.raises(RuntimeError, match="no steady BEM solution"):
        rb.bem_coefficients(1.0, polars=polars, blade=blade)
