"""The water velocity seen by the derivation, in one of two forms.

*Linear profile* (the environment input ``e``): ``V_w(Z) = (U_c + dU_dz (Z - z)) (cos chi_c,
sin chi_c, 0)`` in NED, with ``z`` the depth of the body origin (a state) and ``(U_c, dU_dz,
chi_c) = e``. Trim, linearization and the MPC's model use this form.

*Water inputs* (the vector ``w`` of :class:`~mcttool.derivation.symbols.Symbols`): the NED water
velocity at every load point, filled by the compiled driver from a depth profile and the wave
kinematics (``mcttool/_native/mct_driver.c``). Load points, in order (:func:`water_layout`): the
rotor force point, the main-body drag stations, the chamber drag stations, the cable nodes
``1..N`` (node ``N`` is the attachment point). After the velocities come the vertical gradient
``dV_w/dZ`` at the rotor (the disc's shear terms, :mod:`.rotor`) and the NED water acceleration at
the hull stations (the inertia terms of :mod:`.drag`). The linear profile is the special case
``w = V_w(Z_k)`` at the load points' depths ``Z_k``, ``dV_w/dZ = dU_dz (cos chi_c, sin chi_c, 0)``
and zero acceleration.
"""

from __future__ import annotations

import sympy as sp


def water_layout(n_strips: int, n_cable: int) -> dict:
    """Index layout of the water-input vector ``w``.

    Returns
    -------
    dict with ``groups`` (name -> [first, end) load-point indices), ``n_points``,
    ``gradient`` (offset of ``dV/dZ`` at the rotor), ``acceleration`` (offset of the station
    accelerations, stations in load-point order) and ``nw`` (length of ``w``).
    """
    groups = {"rotor": [0, 1], "main": [1, 1 + n_strips], "vbc": [1 + n_strips, 1 + 2 * n_strips],
              "cable": [1 + 2 * n_strips, 1 + 2 * n_strips + n_cable]}
    n_points = groups["cable"][1]
    grad = 3 * n_points
    acc = grad + 3
    return {"groups": groups, "n_points": n_points, "gradient": grad, "acceleration": acc,
            "nw": acc + 3 * 2 * n_strips}


def load_point(S, group: str, k: int) -> int:
    """Index of the ``k``-th load point of a group (cable: node ``k``, 1..N)."""
    first = water_layout(S.n_strips, S.n_cable)["groups"][group][0]
    return first + (k - 1 if group == "cable" else k)


def current_direction(S):
    """Unit vector (NED) of the current direction of the linear profile."""
    chi = S["chi_c"]
    return sp.Matrix([sp.cos(chi), sp.sin(chi), 0])


def current_at(S, depth, point: int):
    """Water velocity (NED, m/s) at load point ``point``, whose depth is ``depth`` (m)."""
    if S.w is not None:
        return sp.Matrix(S.w[3 * point:3 * point + 3])
    speed = S["U_c"] + S["dU_dz"] * (depth - S["z"])
    return speed * current_direction(S)


def current_gradient(S):
    """Vertical gradient ``dV_w/dZ`` (NED, 1/s) at the rotor."""
    if S.w is not None:
        off = water_layout(S.n_strips, S.n_cable)["gradient"]
        return sp.Matrix(S.w[off:off + 3])
    return S["dU_dz"] * current_direction(S)


def axial_shear(S, L_BI):
    """Body-x component of ``dV_w/dZ`` at the rotor (1/s)."""
    if S.w is not None:
        return (L_BI * current_gradient(S))[0]
    return S["dU_dz"] * (L_BI * current_direction(S))[0]


def water_acceleration(S, station: int):
    """NED water acceleration (m/s^2) at hull station ``station`` (0 .. 2 n_strips - 1, main
    body first); zero for the linear profile, which is steady."""
    if S.w is None:
        return sp.zeros(3, 1)
    off = water_layout(S.n_strips, S.n_cable)["acceleration"] + 3 * station
    return sp.Matrix(S.w[off:off + 3])
