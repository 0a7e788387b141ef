"""The current seen by the derivation: a linear profile about the turbine's depth.

``V_w(Z) = (U_c + dU_dz (Z - z)) * (cos chi_c, sin chi_c, 0)`` in NED, with ``z`` the depth of the
body origin (a state) and ``(U_c, dU_dz, chi_c)`` the environment input ``e``.
"""

from __future__ import annotations

import sympy as sp


def current_direction(S):
    """Unit vector (NED) of the current direction."""
    chi = S["chi_c"]
    return sp.Matrix([sp.cos(chi), sp.sin(chi), 0])


def current_at(S, depth):
    """Current velocity (NED, m/s) at ``depth`` (m)."""
    speed = S["U_c"] + S["dU_dz"] * (depth - S["z"])
    return speed * current_direction(S)
