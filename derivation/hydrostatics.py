"""Gravity and buoyancy, with the two variable-fill ballast tanks (fact sheet §3).

Each item is a vertical force (NED z, down positive) at a body-frame point: the weights of the main
body and the rotor section at their CGs, their fixed buoyancy at their centres of buoyancy, and the
variable buoyancy of each tank, ``-rho V_tank B_k g`` at the tank centre (B is the *air* fill
fraction). Forces are rotated to the body frame with ``L_BI``. Moments are taken about the body
origin, or, as coded (``sw_hs_moment_about_cg``), about the whole-turbine CG (§3.3). The x-moment
of the rotor-section items drives the rotor spin (§7.3); all other x-moments roll the hull.
"""

from __future__ import annotations

import sympy as sp


def hydrostatic_items(S):
    """The hydrostatic force items: list of (group, body-frame point, NED z-force)."""
    P = S.P
    g, rho = P["g"], P["rho"]
    B_f, B_a = S["B_f"], S["B_a"]
    return [
        ("main", sp.Matrix([P["xg_b"], 0, P["zg_b"]]), P["m_b"] * g),
        ("main", sp.Matrix([P["xb_b"], 0, P["zb_b"]]), -P["md_b"] * g),
        ("rotor", sp.Matrix([P["xg_r"], 0, 0]), P["m_r"] * g),
        ("rotor", sp.Matrix([P["xb_r"], 0, 0]), -P["md_r"] * g),
        ("main", sp.Matrix([P["x_tank_f"], 0, P["z_tank"]]), -rho * P["V_tank"] * B_f * g),
        ("main", sp.Matrix([P["x_tank_a"], 0, P["z_tank"]]), -rho * P["V_tank"] * B_a * g),
    ]


def whole_turbine_cg(S):
    """Whole-turbine CG (tanks empty of water), body frame, m."""
    P = S.P
    m = P["m_b"] + P["m_r"]
    return sp.Matrix([(P["m_b"] * P["xg_b"] + P["m_r"] * P["xg_r"]) / m, 0, P["m_b"] * P["zg_b"] / m])


def hydrostatic_loads(S, L_BI):
    """Body-frame hydrostatic force and moments.

    Returns
    -------
    dict with ``F`` (3x1, N), ``M`` (3x1, N m, y/z used by the hull), ``Mx_main`` and
    ``Mx_rotor`` (N m).
    """
    s = S.P["sw_hs_moment_about_cg"]
    r_ref = s * whole_turbine_cg(S)       # moment reference: origin, or the CG as coded
    F = sp.zeros(3, 1)
    M = sp.zeros(3, 1)
    mx = {"main": sp.Integer(0), "rotor": sp.Integer(0)}
    for group, r_k, fz in hydrostatic_items(S):
        f_k = L_BI * sp.Matrix([0, 0, fz])
        m_k = (r_k - r_ref).cross(f_k)
        F += f_k
        M += m_k
        mx[group] += m_k[0]
    return {"F": F, "M": M, "Mx_main": mx["main"], "Mx_rotor": mx["rotor"]}


def potential_energy(S, L_IB, pos):
    """Gravity/buoyancy potential (J) for the conservation tests: sum of force x depth."""
    V = sp.Integer(0)
    for _group, r_k, fz in hydrostatic_items(S):
        depth = pos[2] + (L_IB * r_k)[2]
        V += -fz * depth
    return V
