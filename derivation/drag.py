"""Hull and buoyancy-chamber drag by strip theory (fact sheet §5).

Each slender body has ``N`` equally spaced stations on its station line. At station ``i`` (body
point ``r_i``) the water-relative velocity is ``v_r = v + omega_b x r_i - L_BI V_w(Z_i)``, with the
current taken at the station's own depth. Station loads are quadratic drag,
``f = -1/2 rho Cd a v_r |v_r|`` per component with an axial area ``a_x`` and a cross-flow area
``a_n``, summed with Simpson weights ``S = 1/3 [1 4 2 ... 4 1]``.

Areas, as coded (``sw_body_drag_as_coded``): ``a_x = S_i pi D^2/(4 kappa)`` (kappa = 1 for the main
body, N for the chamber) and ``a_n = S_i D L / N``; consistent: the frontal area once,
``a_x = S_i/sum(S) pi D^2/4``, and Simpson's rule with ``h = L/(N-1)``: ``a_n = S_i h D``.

Wave inertia (water-input models, ``sw_waves_as_coded`` = 0 only): each station also carries the
Morison inertia force of the water acceleration ``a_w`` (NED, at the station),
``f = rho V_i [C_Mx a_x, C_Mn a_y, C_Mn a_z]`` with ``a = L_BI a_w`` and the strip volume
``V_i = S_i/sum(S) pi D^2/4 L``: the Froude-Krylov force of the wave's pressure gradient (the 1
in ``C_M = 1 + C_a``) plus the added mass accelerated with the water (``C_a``). The added mass of
the hull's own acceleration is the ``virtual_mass_factor`` of the mass matrix, as in the reference.
"""

from __future__ import annotations

import sympy as sp

from .current import current_at, load_point, water_acceleration
from .frames import norm_eps


def simpson_weights(n: int):
    """Composite Simpson weights 1/3 [1, 4, 2, ..., 4, 1] for ``n`` (odd) stations."""
    w = [sp.Integer(2 if k % 2 == 0 else 4) for k in range(n)]
    w[0] = w[-1] = sp.Integer(1)
    return [wk / 3 for wk in w]


def body_stations(S, which: str):
    """Station points, axial and cross-flow areas, drag coefficients for one body."""
    P = S.P
    n = S.n_strips
    key = {"main": "body", "vbc": "vbc"}[which]
    L, D = P[f"L_{key}"], P[f"D_{key}"]
    xc, zc = P[f"xc_{key}"], P[f"zc_{key}"]
    kappa = 1 if which == "main" else n
    w = simpson_weights(n)
    s = P["sw_body_drag_as_coded"]
    stations = []
    for i in range(n):
        x_i = xc - L / 2 + L * sp.Integer(i) / (n - 1)
        a_x = s * w[i] * sp.pi * D**2 / (4 * kappa) + (1 - s) * w[i] / sum(w) * sp.pi * D**2 / 4
        a_n = s * w[i] * D * L / n + (1 - s) * w[i] * (L / (n - 1)) * D
        volume = w[i] / sum(w) * sp.pi * D**2 / 4 * L
        stations.append((sp.Matrix([x_i, 0, zc]), a_x, a_n, volume))
    return stations, P[f"Cdx_{key}"], P[f"Cdn_{key}"]


def wave_inertia(S, L_BI, station: int, volume):
    """Body-frame Morison inertia force of the water acceleration on one strip (N)."""
    P = S.P
    a_w = water_acceleration(S, station)
    if S.w is None:
        return sp.zeros(3, 1)
    a_b = L_BI * a_w
    on = (1 - P["sw_waves_as_coded"]) * P["rho"] * volume
    return on * sp.Matrix([P["Cm_wave_x"] * a_b[0], P["Cm_wave_n"] * a_b[1],
                           P["Cm_wave_n"] * a_b[2]])


def drag_loads(S, L_IB, L_BI):
    """Body-frame drag force and moment about the origin of both slender bodies."""
    P = S.P
    omega = sp.Matrix([S["p_b"], S["q"], S["r"]])
    vel = sp.Matrix([S["u"], S["v"], S["w"]])
    half_rho = P["rho"] / 2 * P["drag_scale"]
    F = sp.zeros(3, 1)
    M = sp.zeros(3, 1)
    for offset, which in ((0, "main"), (S.n_strips, "vbc")):
        stations, cdx, cdn = body_stations(S, which)
        for i, (r_i, a_x, a_n, volume) in enumerate(stations):
            depth = S["z"] + (L_IB * r_i)[2]
            v_w = current_at(S, depth, load_point(S, which, i))
            v_r = vel + omega.cross(r_i) - L_BI * v_w
            speed = norm_eps(v_r, P["eps_v"])
            f_i = -half_rho * speed * sp.Matrix([cdx * a_x * v_r[0], cdn * a_n * v_r[1],
                                                 cdn * a_n * v_r[2]])
            f_i += wave_inertia(S, L_BI, offset + i, volume)
            F += f_i
            M += r_i.cross(f_i)
    return {"F": F, "M": M}
