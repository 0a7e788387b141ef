"""The mooring cable as lumped-mass finite elements (fact sheet §6).

Nodes ``0..N``: node 0 is the anchor (fixed at ``(0, 0, z_anchor)``), nodes ``1..N-1`` are the
interior nodes (states of the lumped plant), node ``N`` is the cable attachment point (CAP) on the
turbine, ``P_N = (x, y, z) + L_IB r_CAP``. Element ``e`` runs from node ``e-1`` (lower) to node ``e``
(upper). Per element: a tension-only spring along the unit vector ``z_e = d/|d|``; internal axial
damping; normal and tangential drag with the loading functions of the angle ``beta`` between the
relative flow and the element; the submerged weight lumped at the nodes.

The element frame of §6.2 only serves to split the relative velocity into its components along
and across the element; its third column is exactly ``z_e``, so the split is computed directly
(``v_z = v . z_e``, ``v_perp = v - v_z z_e``, ``cos beta = |v_z|/|v|``, ``sin beta = |v_perp|/|v|``),
which removes the angles (atan2, arcsin) from the generated code without changing the loads.

``sw_cable_as_coded`` = 1 reproduces §6.2 (stiffness EA/l with the full length, drag constants
with the full length on the upper node only, node mass 2 mu/N, X/Y-mixed damping, the seabed
weight rule); 0 gives §6.4's consistent cable (EA/l_e, drag per element at both end nodes with
their own velocities, node mass (mu + mu_a) l_e, axial damping, full weight plus a seabed spring).

Two uses: the *lumped* plant integrates the interior nodes (``node_accelerations``); the
*quasi-static* cable (§6.3) solves ``sum F_i = 0`` for the interior node positions with their
velocities zero (``quasi_static_residual``) and applies the resulting top force.
"""

from __future__ import annotations

import sympy as sp

from .current import current_at, load_point
from .frames import norm_eps


def anchor(S):
    """Anchor position (NED, m)."""
    return sp.Matrix([0, 0, S.P["z_anchor"]])


def cap_kinematics(S, L_IB):
    """Position and velocity (NED) of the cable attachment point."""
    P = S.P
    r_cap = sp.Matrix([P["x_cap"], 0, P["z_cap"]])
    pos = sp.Matrix([S["x"], S["y"], S["z"]])
    vel_b = sp.Matrix([S["u"], S["v"], S["w"]]) + sp.Matrix([S["p_b"], S["q"], S["r"]]).cross(r_cap)
    return pos + L_IB * r_cap, L_IB * vel_b, r_cap


def loading_functions(cos_b, sin_b):
    """Normal and tangential loading functions f_n(beta), f_t(beta) of §6.2."""
    cos2 = cos_b**2 - sin_b**2
    sin2 = 2 * sin_b * cos_b
    f_n = sp.Rational(1, 2) - sp.Rational(1, 10) * cos_b + sp.Rational(1, 10) * sin_b \
        - sp.Rational(2, 5) * cos2 - sp.Rational(11, 1000) * sin2
    f_t = sp.Rational(-1945, 10000) + sp.Rational(203, 1000) * cos_b \
        + sp.Rational(1945, 10000) * sin_b - sp.Rational(681, 10000) * sin2
    return f_n, f_t


def _drag(S, z_e, v_rel, D_n, D_t):
    """Drag force (NED) on a node with water-relative velocity ``v_rel`` next to element z_e."""
    eps = S.P["eps_v"]
    v_z = (v_rel.T * z_e)[0, 0]
    v_perp = v_rel - v_z * z_e
    speed = norm_eps(v_rel, eps)
    perp = norm_eps(v_perp, eps)
    axial = sp.sqrt(v_z**2 + eps**2)
    f_n, f_t = loading_functions(axial / speed, perp / speed)
    return -D_n * f_n * speed**2 * v_perp / perp - D_t * f_t * speed**2 * (v_z / axial) * z_e


def cable_constants(S):
    """Stiffness, drag constants, damping, node mass and element weight, blended by the switch."""
    P = S.P
    s = P["sw_cable_as_coded"]
    N = S.n_cable
    l, l_e = P["L_cable"], P["L_cable"] / N
    rho, D, Cd = P["rho"], P["D_cable"], P["Cd_cable"]
    mu_a = rho * sp.pi * D**2 / 4
    return dict(
        K=s * P["EA_cable"] / l + (1 - s) * P["EA_cable"] / l_e,
        c_d=s * P["Cid_cable"] / l + (1 - s) * P["Cid_cable"] / l_e,
        Dn_full=rho * D * l * Cd / 4, Dt_full=rho * sp.pi * D * l * Cd / 4,
        Dn_el=rho * D * l_e * Cd / 4, Dt_el=rho * sp.pi * D * l_e * Cd / 4,
        m_node=s * 2 * P["mu_cable"] / N + (1 - s) * (P["mu_cable"] + mu_a) * l_e,
        W_el=(P["mu_cable"] - P["mud_cable"]) * P["g"] * l / N,
        l_e=l_e, s=s,
    )


def node_forces(S, positions, velocities):
    """Forces (NED, N) on every node ``0..N`` from tension, damping, drag and weight.

    Parameters
    ----------
    positions, velocities : list of sympy 3x1 matrices, length N+1 (anchor first, CAP last)
    """
    P = S.P
    N = S.n_cable
    C = cable_constants(S)
    s = C["s"]
    Z_a = P["z_anchor"]
    F = [sp.zeros(3, 1) for _ in range(N + 1)]
    for e in range(1, N + 1):
        lo, up = e - 1, e
        d = positions[up] - positions[lo]
        length = sp.sqrt((d.T * d)[0, 0])
        z_e = d / length
        stretch = length - C["l_e"]
        T = sp.Piecewise((C["K"] * stretch, stretch > 0), (0, True))
        F[lo] += T * z_e
        F[up] -= T * z_e
        # Internal damping: as coded Y-difference on the lower node and X-difference on the upper.
        dv = velocities[up] - velocities[lo]
        axial_rate = (dv.T * z_e)[0, 0]
        F[lo] += (s * C["c_d"] * dv[1] + (1 - s) * C["c_d"] * axial_rate) * z_e
        F[up] += (-s * C["c_d"] * dv[0] - (1 - s) * C["c_d"] * axial_rate) * z_e
        # Drag: full-length constants at the upper node only (as coded), or per element at both.
        v_up = velocities[up] - current_at(S, positions[up][2], load_point(S, "cable", up))
        Dn_up = s * C["Dn_full"] + (1 - s) * C["Dn_el"]
        Dt_up = s * C["Dt_full"] + (1 - s) * C["Dt_el"]
        F[up] += _drag(S, z_e, v_up, Dn_up, Dt_up)
        if lo > 0:  # the anchor takes its drag itself
            v_lo = velocities[lo] - current_at(S, positions[lo][2], load_point(S, "cable", lo))
            F[lo] += (1 - s) * _drag(S, z_e, v_lo, C["Dn_el"], C["Dt_el"])
        # Weight (NED z down).
        W = C["W_el"]
        if up < N:
            z_lo = positions[lo][2]
            coded = sp.Piecewise((W, z_lo <= Z_a), (W * (1 - (z_lo - Z_a) / 2), z_lo <= Z_a + 4),
                                 (-W, True))
            z_up = positions[up][2]
            seabed = sp.Piecewise((-P["k_seabed"] * (z_up - Z_a), z_up > Z_a), (0, True))
            F[up] += sp.Matrix([0, 0, s * coded + (1 - s) * (W + seabed)])
        else:
            F[up] += sp.Matrix([0, 0, W / 2])
    return F


def interior_positions(S):
    """Interior node positions from the node-state symbols (positions come first)."""
    n_int = S.n_cable - 1
    return [sp.Matrix(S.nodes[3 * k:3 * k + 3]) for k in range(n_int)]


def interior_velocities(S):
    """Interior node velocities from the node-state symbols."""
    n_int = S.n_cable - 1
    off = 3 * n_int
    return [sp.Matrix(S.nodes[off + 3 * k:off + 3 * k + 3]) for k in range(n_int)]


def lumped_cable(S, L_IB, L_BI, static: bool = False):
    """Cable loads on the turbine and the interior nodes' force balance.

    Parameters
    ----------
    static : bool
        True for the quasi-static cable: interior node velocities are zero.

    Returns
    -------
    dict with ``F`` / ``M`` (body-frame force and moment about the origin on the turbine),
    ``F_top_ned``, ``node_force`` (list of interior NED forces), ``m_node``.
    """
    top, top_vel, r_cap = cap_kinematics(S, L_IB)
    pos = [anchor(S), *interior_positions(S), top]
    zero = sp.zeros(3, 1)
    vel_int = [zero] * (S.n_cable - 1) if static else interior_velocities(S)
    vel = [zero, *vel_int, top_vel]
    forces = node_forces(S, pos, vel)
    f_body = L_BI * forces[-1]
    return {
        "F": f_body,
        "M": r_cap.cross(f_body),
        "F_top_ned": forces[-1],
        "node_force": forces[1:-1],
        "m_node": cable_constants(S)["m_node"],
    }
