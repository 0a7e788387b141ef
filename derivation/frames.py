"""Frames: the inertial-to-body rotation, Euler-angle kinematics and the cross-product matrix.

Fossen's notation: ``Rzyx`` maps body to inertial (NED) components, ``L_IB = Rz(psi) Ry(theta)
Rx(phi)`` (fact sheet §1.3); its transpose is the paper's eq. (1) ``T_B^I`` (with the (3,1) entry
corrected, §1.3). ``Tzyx`` maps body rates to Euler-angle rates (§7.2).
"""

from __future__ import annotations

import sympy as sp


def Rx(a):
    """Rotation about x by ``a`` (body to inertial sense)."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    """Rotation about y by ``a``."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(a):
    """Rotation about z by ``a``."""
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def Rzyx(phi, theta, psi):
    """Body-to-inertial rotation ``L_IB = Rz(psi) Ry(theta) Rx(phi)`` (z-y-x Euler angles)."""
    return Rz(psi) * Ry(theta) * Rx(phi)


def Tzyx(phi, theta):
    """Euler-angle rate matrix: ``[phi', theta', psi'] = Tzyx @ [p, q, r]`` (Fossen; §7.2)."""
    return sp.Matrix([
        [1, sp.sin(phi) * sp.tan(theta), sp.cos(phi) * sp.tan(theta)],
        [0, sp.cos(phi), -sp.sin(phi)],
        [0, sp.sin(phi) / sp.cos(theta), sp.cos(phi) / sp.cos(theta)],
    ])


def Smtrx(a):
    """Skew-symmetric matrix with ``Smtrx(a) @ b == a x b``."""
    return sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def norm_eps(v, eps):
    """Regularised Euclidean norm ``sqrt(v.v + eps^2)``: smooth, and finite derivatives at 0."""
    return sp.sqrt(sum(c**2 for c in v) + eps**2)
