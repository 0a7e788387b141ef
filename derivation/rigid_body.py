"""Newton-Euler equations of the two-body turbine, derived from the bodies' momenta.

The turbine is a main body (hull, nacelle, buoyancy chamber; angular velocity
``omega_b = (p_b, q, r)``) and a rotor section spinning about body x (``omega_r = (p_r, q, r)``).
For each body ``i`` with mass ``m_i``, CG ``r_gi`` and inertia ``I_i`` about the body origin O:

    P_i = m_i (v + omega_i x r_gi)                  (linear momentum)
    H_i = I_i omega_i + m_i r_gi x v                 (angular momentum about the moving origin)

and in the hull frame, which turns at ``omega_t`` for that body's transport terms,

    dP_i/dt + omega_t x P_i = F_i,        dH_i/dt + omega_t x H_i + v x P_i = M_i.

The seven equations are the total force (3), the main body's x-moment (hull roll, with the
generator reaction), the rotor's x-moment (spin, fact sheet §7.3) and the total y, z moments.
The generalised mass matrix is ``M = d(lhs)/d(nu_dot)`` and the transport terms ``c(nu)`` are what
remains, so ``M nu_dot = tau - c`` (fact sheet §7.1).

Switches (see :data:`mcttool.params.SWITCHES`): ``sw_rotor_transport_pr`` turns the rotor's
transport rate from ``p_b`` (a point mass on the shaft moves with the hull) into ``p_r`` (as
coded); ``sw_spin_inertia_undoubled`` uses the undoubled J in the spin equation but the doubled
rotor-section inertia in the gyroscopic terms (as coded) instead of J in both;
``sw_ballast_mass_ignored`` = 0 adds the ballast water to the main body's mass (fully baffled
point masses at the tank centres, no added mass on internal water).
"""

from __future__ import annotations

import sympy as sp

from .frames import Smtrx

#: Generalised velocities, paper order of the first seven states.
NU7 = ("u", "v", "w", "p_b", "p_r", "q", "r")


def _inertia_about_origin(Ixx, Iyy, Izz, Ixz_sum):
    """Inertia tensor from moments and the signed product sum(m x z) (enters with a minus)."""
    return sp.Matrix([[Ixx, 0, -Ixz_sum], [0, Iyy, 0], [-Ixz_sum, 0, Izz]])


def _point_mass_inertia(m, r):
    """Inertia about the origin of a point mass ``m`` at ``r``."""
    r = sp.Matrix(r)
    return m * ((r.T * r)[0, 0] * sp.eye(3) - r * r.T)


def body_list(S):
    """The bodies with their mass, CG, inertia, momentum angular velocity and transport rate."""
    P = S.P
    k = P["virtual_mass_factor"]
    u, v, w, p_b, p_r, q, r = (S[n] for n in NU7)
    B_f, B_a = S["B_f"], S["B_a"]

    # Main body (fact sheet §2.2), doubled (§2.3).
    m_main = k * P["m_b"]
    rg_main = sp.Matrix([P["xg_b"], 0, P["zg_b"]])
    I_main = k * _inertia_about_origin(P["Ixx_b"], P["Iyy_b"], P["Izz_b"], P["Ixz_b"])

    # Ballast water, added to the main body unless ignored as coded (§13.10).
    keep = 1 - P["sw_ballast_mass_ignored"]
    m_wf = keep * P["rho"] * P["V_tank"] * (1 - B_f)
    m_wa = keep * P["rho"] * P["V_tank"] * (1 - B_a)
    r_tf = sp.Matrix([P["x_tank_f"], 0, P["z_tank"]])
    r_ta = sp.Matrix([P["x_tank_a"], 0, P["z_tank"]])
    m_b_tot = m_main + m_wf + m_wa
    first_moment = m_main * rg_main + m_wf * r_tf + m_wa * r_ta
    I_b_tot = I_main + _point_mass_inertia(m_wf, r_tf) + _point_mass_inertia(m_wa, r_ta)

    # Rotor section: CG on the shaft axis, doubled inertia about the origin.
    m_rot = k * P["m_r"]
    rg_rot = sp.Matrix([P["xg_r"], 0, 0])
    s_J = P["sw_spin_inertia_undoubled"]
    # Spin angular momentum coefficient in the gyroscopic (transport) terms: the doubled section
    # inertia as coded, J otherwise; the spin equation's own coefficient is always J when s_J = 1.
    I_rx_transport = s_J * k * P["Ixx_r"] + (1 - s_J) * P["J_spin"]
    I_rot = sp.diag(I_rx_transport, k * P["Iyy_r"], k * P["Izz_r"])

    s_t = P["sw_rotor_transport_pr"]
    omega_b = sp.Matrix([p_b, q, r])
    omega_r = sp.Matrix([p_r, q, r])
    omega_t_rot = sp.Matrix([s_t * p_r + (1 - s_t) * p_b, q, r])
    return [
        dict(name="main", m=m_b_tot, first_moment=first_moment, I=I_b_tot,
             omega=omega_b, omega_t=omega_b),
        dict(name="rotor", m=m_rot, first_moment=m_rot * rg_rot, I=I_rot,
             omega=omega_r, omega_t=omega_t_rot),
    ]


def newton_euler(S):
    """Mass matrix and transport terms of the 7-DOF equations.

    Returns
    -------
    M : sympy.Matrix, 7x7
        Generalised mass, rows/columns in the order ``(u, v, w, p_b, p_r, q, r)``.
    c : sympy.Matrix, 7x1
        Transport (Coriolis, centripetal, gyroscopic) terms, so that ``M nu_dot = tau - c``.
    """
    u, v, w, p_b, p_r, q, r = (S[n] for n in NU7)
    nu = sp.Matrix([u, v, w, p_b, p_r, q, r])
    nu_dot = sp.Matrix(sp.symbols("du dv dw dp_b dp_r dq dr", real=True))
    vel = sp.Matrix([u, v, w])

    force = sp.zeros(3, 1)
    moment = sp.zeros(3, 1)
    mx_main = sp.Integer(0)
    mx_rot = sp.Integer(0)
    for body in body_list(S):
        mr_g = body["first_moment"]                      # m * r_g
        P_i = body["m"] * vel + body["omega"].cross(mr_g)
        H_i = body["I"] * body["omega"] + mr_g.cross(vel)
        # d/dt of P, H at fixed body geometry: the velocities change, the masses do not.
        # (The ballast mass changes with the fill, but slowly: dm/dt terms are neglected.)
        P_dot = P_i.jacobian(nu) * nu_dot
        H_dot = H_i.jacobian(nu) * nu_dot
        if body["name"] == "rotor":
            # The spin equation's inertia: J (undoubled) as coded; otherwise the transport one.
            s_J = S.P["sw_spin_inertia_undoubled"]
            J_eq = s_J * S.P["J_spin"] + (1 - s_J) * body["I"][0, 0]
            H_dot[0] = H_dot[0] + (J_eq - body["I"][0, 0]) * nu_dot[4]
        f_i = P_dot + body["omega_t"].cross(P_i)
        m_i = H_dot + body["omega_t"].cross(H_i) + vel.cross(P_i)
        force += f_i
        moment += m_i
        if body["name"] == "main":
            mx_main = m_i[0]
        else:
            mx_rot = m_i[0]
    lhs = sp.Matrix([force[0], force[1], force[2], mx_main, mx_rot, moment[1], moment[2]])
    lhs = lhs.applyfunc(sp.expand)
    M = lhs.jacobian(nu_dot)
    c = (lhs - M * nu_dot).applyfunc(sp.expand)
    assert not any(ci.has(nd) for ci in c for nd in nu_dot)   # lhs is linear in nu_dot
    return M, c


def kinetic_momenta_inertial(S, L_IB, pos):
    """Total linear momentum and angular momentum about the inertial origin, in NED.

    Used by the conservation tests (the inertial vertical component of the angular momentum is
    conserved under vertical gravity/buoyancy forces).
    """
    u, v, w = S["u"], S["v"], S["w"]
    vel = sp.Matrix([u, v, w])
    P_tot = sp.zeros(3, 1)
    H_tot = sp.zeros(3, 1)
    for body in body_list(S):
        mr_g = body["first_moment"]
        P_tot += body["m"] * vel + body["omega"].cross(mr_g)
        H_tot += body["I"] * body["omega"] + mr_g.cross(vel)
    P_I = L_IB * P_tot
    H_I = L_IB * H_tot + Smtrx(pos) * P_I
    return P_I, H_I
