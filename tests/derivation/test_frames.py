"""Rotation matrix and Euler kinematics: orthonormal, the paper's eq. (1), invertible."""

import numpy as np
import sympy as sp

from mcttool.derivation.frames import Rzyx as Rzyx_sym
from mcttool.derivation.frames import Tzyx as Tzyx_sym
from mcttool.kinematics import Rzyx, Tzyx, paper_eq1_TBI


def _angles(rng, n=50):
    return rng.uniform([-np.pi, -1.4, -np.pi], [np.pi, 1.4, np.pi], size=(n, 3))


def test_rotation_is_orthonormal_and_proper():
    rng = np.random.default_rng(0)
    for phi, theta, psi in _angles(rng):
        R = Rzyx(phi, theta, psi)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
        assert np.isclose(np.linalg.det(R), 1.0)


def test_rotation_equals_paper_eq1_corrected():
    """L_BI = Rzyx^T is the paper's eq. (1) with the (3,1) entry + s_psi s_phi (fact sheet 1.3);
    the printed minus sign is not a rotation."""
    rng = np.random.default_rng(1)
    for phi, theta, psi in _angles(rng):
        np.testing.assert_allclose(Rzyx(phi, theta, psi).T, paper_eq1_TBI(phi, theta, psi),
                                   atol=1e-14)
    phi, theta, psi = 0.3, 0.2, 0.7
    printed = paper_eq1_TBI(phi, theta, psi)
    printed[2, 0] = (np.cos(psi) * np.sin(theta) * np.cos(phi) - np.sin(psi) * np.sin(phi))
    assert abs(np.linalg.det(printed) - 1.0) > 1e-3


def test_symbolic_and_numeric_kernels_agree():
    phi, theta, psi = sp.symbols("phi theta psi")
    R = sp.lambdify((phi, theta, psi), Rzyx_sym(phi, theta, psi))
    T = sp.lambdify((phi, theta), Tzyx_sym(phi, theta))
    rng = np.random.default_rng(2)
    for a in _angles(rng, 10):
        np.testing.assert_allclose(R(*a), Rzyx(*a), atol=1e-14)
        np.testing.assert_allclose(T(a[0], a[1]), Tzyx(a[0], a[1]), atol=1e-13)


def test_euler_kinematics_invert():
    """Tzyx maps body rates to Euler rates and its inverse maps back; a small rotation
    integrated through Tzyx matches composing the rotation matrices."""
    rng = np.random.default_rng(3)
    for phi, theta, _ in _angles(rng, 20):
        T = Tzyx(phi, theta)
        w = rng.normal(size=3)
        np.testing.assert_allclose(np.linalg.solve(T, T @ w), w, atol=1e-12)
    # d/dt Rzyx = Rzyx S(omega): check with a finite difference of the angles.
    a = np.array([0.2, -0.3, 1.1])
    w = np.array([0.05, -0.02, 0.03])
    h = 1e-6
    dR = (Rzyx(*(a + h * Tzyx(a[0], a[1]) @ w)) - Rzyx(*(a - h * Tzyx(a[0], a[1]) @ w))) / (2 * h)
    S = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    np.testing.assert_allclose(dR, Rzyx(*a) @ S, atol=1e-8)
