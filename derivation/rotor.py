"""Rotor loads: azimuth-averaged thrust and torque from smooth BEM curves (fact sheet §4).

The blade-element-momentum model of the reference blades (:mod:`mcttool.derivation.rotor_bem`, fitted by
``derivation/fit_rotor_curves.py``) is reduced to smooth curves ``C_T(lambda)``, ``C_P(lambda)``
(degree-6 polynomials in ``s = (lambda - lambda_c)/lambda_s`` on ``[lambda_min, lambda_max]``,
continued linearly outside), whose coefficients are parameters.

Relative flow: the water velocity at the rotor force point ``r_R = (x_R, 0, 0)`` in the body frame,
minus the velocity of that point (hull translation and rotation), gives the axial inflow ``U_n``
(positive from nose to tail, as in operation). The current's vertical shear makes the axial inflow
vary across the disc by ``sigma * dZ`` with ``dZ = L_32 y' + L_33 z'`` the depth offset of a disc
point; averaging the local momentum loads over the disc (``<dZ^2> = R^2/4 (L_32^2 + L_33^2)``):

    T  = 1/2 rho A C_T(lambda) (U_n^2 + sigma^2 <dZ^2>)                 (along -x)
    Q  = 1/2 rho A R C_P(lambda)/lambda (U_n^2 + 3 sigma^2 <dZ^2>)      (about +x, drives p_r)
    My = -1/2 rho A C_T 2 U_n sigma L_33 R^2/4,   Mz = +1/2 rho A C_T 2 U_n sigma L_32 R^2/4

with ``lambda = p_r R / U_n``. ``Q`` uses ``C_P/lambda`` written as ``C_P lambda/(lambda^2 +
lambda_eps^2)`` so it stays finite when the rotor stops.

Cross-flow. The water velocity across the disc, ``c = v_rel,y + i v_rel,z`` (body frame, complex
notation), makes the azimuth-averaged blade loads unequal around the disc (advancing and retreating
blades, the skewed wake): an in-plane force and a moment about the origin. Rotational symmetry of
the rotor about its shaft (it has a sense of rotation, so not a mirror symmetry) leaves exactly
one complex coefficient for each, linear in ``c``:

    F_y + i F_z = nu    * 1/2 rho A   U_n * c
    M_y + i M_z = kappa * 1/2 rho A R U_n * c      (about the body origin)

``nu`` and ``kappa`` are parameters (``rotor_nu_re/im``, ``rotor_kappa_re/im``).
"""

from __future__ import annotations

import sympy as sp

from .current import axial_shear, current_at, load_point

LAMBDA_EPS = sp.Rational(1, 10)


def curve(coeffs, lam, P):
    """``C(lambda)``: the polynomial inside the fitted range, linear continuation outside."""
    lam_c, lam_s, lo, hi = P["lam_c"], P["lam_s"], P["lam_min"], P["lam_max"]

    def poly(s):
        return sum(c * s**k for k, c in enumerate(coeffs))

    def dpoly(s):
        return sum(k * c * s**(k - 1) for k, c in enumerate(coeffs) if k > 0)

    s = (lam - lam_c) / lam_s
    s_lo, s_hi = (lo - lam_c) / lam_s, (hi - lam_c) / lam_s
    return sp.Piecewise(
        (poly(s_lo) + dpoly(s_lo) * (s - s_lo), lam < lo),
        (poly(s_hi) + dpoly(s_hi) * (s - s_hi), lam > hi),
        (poly(s), True),
    )


def rotor_inflow(S, L_IB, L_BI):
    """Axial inflow ``U_n`` (m/s), its shear across the disc ``sigma`` (1/s), the tip-speed
    ratio, and the cross-flow components ``v_rel,y``, ``v_rel,z`` at the rotor (m/s)."""
    P = S.P
    r_R = sp.Matrix([P["x_rotor"], 0, 0])
    depth_R = S["z"] + (L_IB * r_R)[2]
    v_water = L_BI * current_at(S, depth_R, load_point(S, "rotor", 0))
    omega = sp.Matrix([S["p_b"], S["q"], S["r"]])
    v_point = sp.Matrix([S["u"], S["v"], S["w"]]) + omega.cross(r_R)
    v_rel = v_water - v_point
    U_n = -v_rel[0]
    sigma = -axial_shear(S, L_BI)
    eps = P["eps_v"]
    lam = S["p_r"] * P["R_rotor"] * U_n / (U_n**2 + eps**2)
    return U_n, sigma, lam, v_rel[1], v_rel[2]


def rotor_loads(S, L_IB, L_BI):
    """Body-frame rotor force and moments, and the shaft torque ``Q`` on the rotor."""
    P = S.P
    U_n, sigma, lam, c_y, c_z = rotor_inflow(S, L_IB, L_BI)
    R = P["R_rotor"]
    A = sp.pi * R**2
    dz2 = R**2 / 4 * (L_IB[2, 1]**2 + L_IB[2, 2]**2)
    q_dyn = sp.Rational(1, 2) * P["rho"] * A
    C_T = P["thrust_scale"] * curve(P["ct_coeffs"], lam, P)
    C_P = P["torque_scale"] * curve(P["cp_coeffs"], lam, P)
    eps = P["eps_v"]
    U_abs = sp.sqrt(U_n**2 + eps**2)
    thrust = q_dyn * C_T * (U_n * U_abs + sigma**2 * dz2)
    Q = q_dyn * R * C_P * lam / (lam**2 + LAMBDA_EPS**2) * (U_n**2 + 3 * sigma**2 * dz2)
    shear_moment = q_dyn * C_T * 2 * U_n * sigma * R**2 / 4
    # cross-flow loads (complex products written out)
    nu_re, nu_im = P["rotor_nu_re"], P["rotor_nu_im"]
    ka_re, ka_im = P["rotor_kappa_re"], P["rotor_kappa_im"]
    q_f = q_dyn * U_n
    q_m = q_dyn * R * U_n
    F = sp.Matrix([-thrust, q_f * (nu_re * c_y - nu_im * c_z), q_f * (nu_im * c_y + nu_re * c_z)])
    M = sp.Matrix([0, -shear_moment * L_IB[2, 2] + q_m * (ka_re * c_y - ka_im * c_z),
                   shear_moment * L_IB[2, 1] + q_m * (ka_im * c_y + ka_re * c_z)])
    return {"F": F, "M": M, "Q": Q, "lambda": lam, "U_n": U_n, "C_T": C_T, "C_P": C_P}
