"""Linearization about a trim: the paper's 13-state model, and its zero-order-hold discretization.

The lumped cable's node states are removed by *static condensation*: the nodes are taken to be in
force balance at every instant (their 18.4 kg as-coded mass puts their modes near 265 rad/s,
two orders above the hull's), so ``n = n*(x, e)`` solves the node balance and, by the
implicit-function theorem, ``dn/dx = -r_n^-1 r_x``. This is exactly the quasi-static cable's
Jacobian, and both cables share their statics, so the linear model is the same whichever cable
the plant carries. Dropping the node velocities also drops the damping their drag adds in
transients (see ``tests/plant/test_plant.py``): the condensed model is the one the paper
describes ("cable node states removed").

The rotor loads are azimuth-averaged by construction (:mod:`mcttool.derivation.rotor`).
"""

from __future__ import annotations

import control
import numpy as np
from scipy.optimize import linear_sum_assignment

from mcttool.paper import EIGENVALUES as PAPER_EIGENVALUES
from mcttool.paper import OMEGA_N_MAX as PAPER_OMEGA_N_MAX
from mcttool.plant.simulator import Plant
from mcttool.states import INPUT_NAMES, N_STATES, STATE_NAMES
from mcttool.plant.trim import TrimResult

#: Typical magnitudes used to compare eigenvector entries of different units (mode naming).
_STATE_SCALE = np.array([0.1, 0.1, 0.1, 0.01, 0.1, 0.01, 0.01, 1.0, 1.0, 1.0, 0.01, 0.01, 0.01])
_MODE_OF_STATE = {"u": "surge", "v": "sway", "w": "heave", "p_b": "roll", "p_r": "rotor",
                  "q": "pitch", "r": "yaw", "x": "surge", "y": "sway", "z": "heave",
                  "phi": "roll", "theta": "pitch", "psi": "yaw"}


def linearize(trim: TrimResult) -> control.StateSpace:
    """Continuous linear model ``dx' = A dx + B du``, ``y = C dx`` (y = depth z) about a trim.

    Returns
    -------
    control.StateSpace
        13 states (paper order), inputs ``B_f, B_a, tau_em``, output ``z``, with names.
    """
    plant = Plant(trim.params, cable="quasi_static")
    plant.solve_nodes(trim.x_eq, trim.e_eq, guess=trim.nodes[1:-1].ravel())   # warm start
    J = plant.jacobians(trim.x_eq, trim.u_eq, trim.e_eq)
    A, B = J["f_x"], J["f_u"]
    C = np.zeros((1, N_STATES))
    C[0, STATE_NAMES.index("z")] = 1.0
    return control.ss(A, B, C, np.zeros((1, 3)), states=list(STATE_NAMES),
                      inputs=list(INPUT_NAMES), outputs=["z"], name="mct_linear")


def steady_state_gains(trim: TrimResult) -> dict[str, np.ndarray]:
    """Steady-state response of the 13 states to constant input and environment steps at a trim.

    The linear model ``dx' = A dx + B du + E de`` (cable condensed, as :func:`linearize`) settles
    at ``dx = -A^-1 (B du + E de)``.

    Returns
    -------
    dict
        ``"inputs"``: (13, 3), per unit of ``[B_f, B_a, tau_em]`` (fill fraction, N m);
        ``"environment"``: (13, 3), per unit of ``[U_c, dU_dz, chi_c]`` (m/s, 1/s, rad).
        Rows in the paper's state order (``z`` row in m).
    """
    plant = Plant(trim.params, cable="quasi_static")
    plant.solve_nodes(trim.x_eq, trim.e_eq, guess=trim.nodes[1:-1].ravel())   # warm start
    J = plant.jacobians(trim.x_eq, trim.u_eq, trim.e_eq)
    G = -np.linalg.solve(J["f_x"], np.hstack([J["f_u"], J["f_e"]]))
    return {"inputs": G[:, :3], "environment": G[:, 3:]}


def discretize(sys: control.StateSpace, Ts: float = 2.0) -> control.StateSpace:
    """Zero-order-hold discretization with sampling time ``Ts`` (s)."""
    if not Ts > 0:
        raise ValueError(f"sampling time Ts = {Ts} s must be positive")
    return control.c2d(sys, Ts, method="zoh")


def mode_name(vec: np.ndarray) -> str:
    """The degree of freedom that dominates an eigenvector (entries scaled by typical sizes)."""
    w = np.abs(vec) / _STATE_SCALE
    return _MODE_OF_STATE[STATE_NAMES[int(np.argmax(w))]]


def eigen_table(report: dict) -> str:
    """:func:`eigen_report` as text: each mode beside the paper's, the largest natural
    frequency and the Shannon sampling bound."""
    lines = [f"{'paper':>22}  {'ours':>22}  {'rel. dist':>9}  mode"]
    for m in report["matching"]:
        pa, ou = complex(*m["paper"]), complex(*m["ours"])
        lines.append(f"{pa.real:>10.4f}{pa.imag:+10.4f}i  {ou.real:>10.4f}{ou.imag:+10.4f}i  "
                     f"{m['rel_dist']:>9.1%}  {m['mode']}")
    lines.append(f"omega_n,max = {report['omega_n_max']:.4f} rad/s (paper "
                 f"{report['paper_omega_n_max']}); Shannon bound Ts <= "
                 f"{report['Ts_max_shannon']:.3f} s; Ts = {report['Ts']} s")
    return "\n".join(lines)


def eigen_report(sys: control.StateSpace) -> dict:
    """Eigenvalues, one-to-one matching with the paper's (Hungarian on |lambda - lambda_paper|),
    the dominant mode of each, the largest natural frequency and the Shannon sampling time.

    ``Ts`` is the paper's rule: sample at least twice as fast as the fastest mode,
    ``Ts <= pi / omega_n,max``; reported as that bound and the paper's choice, 2 s.
    """
    lam, vecs = np.linalg.eig(sys.A)
    cost = np.abs(lam[:, None] - PAPER_EIGENVALUES[None, :])
    rows, cols = linear_sum_assignment(cost)
    matching = []
    for i, j in sorted(zip(rows, cols), key=lambda rc: rc[1]):
        ref = PAPER_EIGENVALUES[j]
        matching.append({"paper": [ref.real, ref.imag], "ours": [lam[i].real, lam[i].imag],
                         "rel_dist": float(abs(lam[i] - ref) / abs(ref)),
                         "mode": mode_name(vecs[:, i])})
    omega_max = float(np.max(np.abs(lam)))
    return {"eigenvalues": [[float(v.real), float(v.imag)] for v in lam],
            "matching": matching, "omega_n_max": omega_max,
            "Ts_max_shannon": float(np.pi / omega_max), "Ts": 2.0,
            "paper_omega_n_max": PAPER_OMEGA_N_MAX}
