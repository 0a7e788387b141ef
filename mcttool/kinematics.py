"""Numeric rotation and kinematics kernels (Fossen's ``Rzyx``, ``Tzyx``, ``Smtrx``).

The symbolic versions live in :mod:`mcttool.derivation.frames`; these are for NumPy code at the
edges (cable geometry, scenes, checks). ``Rzyx`` maps body to inertial (NED) components.
"""

from __future__ import annotations

import numpy as np


def Rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body-to-inertial rotation ``Rz(psi) Ry(theta) Rx(phi)`` (angles in rad)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    return np.array([
        [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
        [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
        [-sth, cth * sphi, cth * cphi],
    ])


def Tzyx(phi: float, theta: float) -> np.ndarray:
    """Euler-angle rate matrix: ``[phi', theta', psi'] = Tzyx @ [p, q, r]``."""
    cphi, sphi, cth, tth = np.cos(phi), np.sin(phi), np.cos(theta), np.tan(theta)
    if abs(cth) < 1e-9:
        raise ValueError(f"Tzyx is singular at pitch theta = {theta:g} rad (+-90 deg)")
    return np.array([[1.0, sphi * tth, cphi * tth], [0.0, cphi, -sphi], [0.0, sphi / cth, cphi / cth]])


def Smtrx(a) -> np.ndarray:
    """Skew-symmetric matrix with ``Smtrx(a) @ b == np.cross(a, b)``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def paper_eq1_TBI(phi: float, theta: float, psi: float) -> np.ndarray:
    """The paper's eq. (1) inertial-to-body matrix, with its (3,1) entry corrected.

    The paper prints ``c_psi s_theta c_phi - s_psi s_phi``; the transpose of ``Rzyx`` needs
    ``+ s_psi s_phi`` (fact sheet §1.3).
    """
    c, s = np.cos, np.sin
    return np.array([
        [c(psi) * c(theta), s(psi) * c(theta), -s(theta)],
        [c(psi) * s(theta) * s(phi) - s(psi) * c(phi), c(psi) * c(phi) + s(psi) * s(theta) * s(phi),
         c(theta) * s(phi)],
        [c(psi) * s(theta) * c(phi) + s(psi) * s(phi), -c(psi) * s(phi) + s(psi) * s(theta) * c(phi),
         c(theta) * c(phi)],
    ])
