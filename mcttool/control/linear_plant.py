"""An exactly simulated linear plant, and a 13-state test model with the paper's modal structure.

:class:`LinearPlant` has the plant interface the closed-loop runner expects
(``step(x, u, e, dt) -> x_next``) and integrates ``dx/dt = A dx + B du + E de`` exactly under a
zero-order hold (matrix exponential), so a controller can be tested against a plant whose
discretisation error is zero, or against a *perturbed* copy of its own model.

:func:`paper_like_model` builds a continuous 13-state model (paper state order, inputs
``[B_f B_a tau_em]``, environment ``[U_c dU_dz chi_c]``) whose eigenvalues are exactly the 13
published in the paper (its section IV) and whose steady-state gains carry the MCT's orders of
magnitude (fact sheet sections 3, 4.6, 11.2). It is a *test* model, not the turbine: the
turbine's own linearisation comes from ``mcttool.plant.linearize``.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg

from mcttool import paper
from mcttool.states import ENV_NAMES, IDX, INPUT_NAMES, N_ENV, N_INPUTS, N_STATES, STATE_NAMES

# Which pair of states carries each mode of the paper's model (mcttool.paper) before the
# coupling transform (a physical reading), one eigenvalue per conjugate pair and the real one.
_MODE_OF_EIGENVALUE = {
    -0.2731 + 1.2585j: ("q", "theta"), -0.1121 + 0.1549j: ("u", "w"),
    -0.2588 + 0.9618j: ("p_b", "phi"), -0.0033 + 0.0021j: ("x", "z"),
    -0.2647 + 0.3564j: ("r", "psi"), -0.1754 + 0.3793j: ("v", "y"), -0.0483 + 0.0j: ("p_r",),
}
assert set(_MODE_OF_EIGENVALUE) == {complex(v) for v in paper.EIGENVALUES if v.imag >= 0}
PAPER_EIGENVALUES = tuple(_MODE_OF_EIGENVALUE)
_MODE_STATES = tuple(_MODE_OF_EIGENVALUE.values())

# Published operating point (paper eq. (10)); used as the test model's trim.
PAPER_X_EQ = tuple(float(v) for v in paper.X_EQ)
PAPER_U_EQ = tuple(float(v) for v in paper.U_EQ)
PAPER_E_EQ = tuple(float(v) for v in paper.E_EQ)

# Steady-state gains of the test model, per unit input (order-of-magnitude of the MCT):
#   dz/dB = -192 m per tank: -0.0026 fill/m for both tanks (fact sheet 11.2, zeta2 / E2);
#   dz/dU_c = +250 m per m/s: zeta1 / E2 = 0.65 fill per m/s at constant depth;
#   dp_r/dtau = 4e-6 rad/s per N m (K-law slope), dp_r/dU_c = p_r/U = 0.93 rad/s per m/s.
_DC_GAINS = {
    "B_f": {"z": -192.0, "x": 5.0, "theta": 0.05},
    "B_a": {"z": -192.0, "x": 5.0, "theta": -0.05},
    "tau_em": {"p_r": 4.0e-6, "phi": -1.0e-7, "z": 2.0e-5},
    "U_c": {"z": 250.0, "x": -8.0, "p_r": 0.93, "theta": 0.02},
}


@dataclass(frozen=True)
class LinearTestModel:
    """A continuous linear model with its operating point.

    Attributes
    ----------
    sys : control.StateSpace   continuous, inputs ``[B_f B_a tau_em]``, output ``z``.
    E : ndarray (nx, 3)        environment input matrix (per unit of ``[U_c dU_dz chi_c]``).
    x_eq, u_eq, e_eq : ndarray operating point (SI).
    """

    sys: control.StateSpace
    E: np.ndarray
    x_eq: np.ndarray
    u_eq: np.ndarray
    e_eq: np.ndarray


def paper_like_model(seed: int = 0, coupling: float = 0.15) -> LinearTestModel:
    """Return the 13-state test model with the paper's eigenvalues (see module docstring).

    Parameters
    ----------
    seed : int
        Seed of the random coupling transform.
    coupling : float
        Size of the off-diagonal part of the similarity transform ``T = I + coupling * N(0,1)``.

    Returns
    -------
    LinearTestModel
    """
    rng = np.random.default_rng(seed)
    Lam = np.zeros((N_STATES, N_STATES))
    for lam, names in zip(PAPER_EIGENVALUES, _MODE_STATES):
        if len(names) == 2:
            a, b = IDX[names[0]], IDX[names[1]]
            Lam[a, a] = Lam[b, b] = lam.real
            Lam[a, b], Lam[b, a] = lam.imag, -lam.imag
        else:
            Lam[IDX[names[0]], IDX[names[0]]] = lam.real
    T = np.eye(N_STATES) + coupling * rng.standard_normal((N_STATES, N_STATES))
    A = T @ Lam @ np.linalg.inv(T)

    def column(gains):
        g = np.zeros(N_STATES)
        for name, val in gains.items():
            g[IDX[name]] = val
        return -A @ g  # steady state of dx/dt = A x + b u is x = -A^-1 b u = g u

    B = np.column_stack([column(_DC_GAINS[n]) for n in INPUT_NAMES])
    E = np.zeros((N_STATES, N_ENV))
    E[:, 0] = column(_DC_GAINS["U_c"])
    C = np.zeros((1, N_STATES))
    C[0, IDX["z"]] = 1.0
    sys = control.ss(A, B, C, np.zeros((1, N_INPUTS)), states=list(STATE_NAMES),
                     inputs=list(INPUT_NAMES), outputs=["z"])
    return LinearTestModel(sys, E, np.array(PAPER_X_EQ), np.array(PAPER_U_EQ),
                           np.array(PAPER_E_EQ))


class LinearPlant:
    """Exact ZOH simulation of ``dx/dt = A (x - x_eq) + B (u - u_eq) + E (e - e_eq)``.

    Parameters
    ----------
    A, B, E : ndarray
        Continuous matrices (``E`` may be None: no environment input).
    x_eq, u_eq, e_eq : array_like
        Operating point; states, inputs and environment are absolute in ``step``.
    params : mcttool.params.Params, optional
        The turbine the closed loop's power bookkeeping reads (default ``Params()``).

    It has what the closed loop reads of a plant (``nx``, ``state_names``, ``n_nodes``,
    ``cable``, ``params``), so :func:`mcttool.sim.loop.run_loop` runs on it.
    """

    cable = "linear"
    n_nodes = 0

    def __init__(self, A, B, E=None, x_eq=None, u_eq=None, e_eq=None, params=None):
        self.A = np.asarray(A, float)
        self.B = np.asarray(B, float)
        nx, nu = self.B.shape
        self.E = np.zeros((nx, N_ENV)) if E is None else np.asarray(E, float)
        self.x_eq = np.zeros(nx) if x_eq is None else np.asarray(x_eq, float)
        self.u_eq = np.zeros(nu) if u_eq is None else np.asarray(u_eq, float)
        self.e_eq = np.zeros(self.E.shape[1]) if e_eq is None else np.asarray(e_eq, float)
        self.n_states = self.nx = nx
        self.state_names = STATE_NAMES[:nx]
        if params is None:
            from mcttool.params import Params

            params = Params()
        self.params = params
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    @classmethod
    def from_model(cls, m: LinearTestModel, *, scale_A: float = 1.0, scale_B=1.0,
                   scale_E: float = 1.0) -> "LinearPlant":
        """Plant of a :class:`LinearTestModel`, optionally with scaled (perturbed) matrices."""
        return cls(scale_A * np.asarray(m.sys.A), np.asarray(m.sys.B) * np.asarray(scale_B),
                   scale_E * m.E, m.x_eq, m.u_eq, m.e_eq)

    def _zoh(self, dt: float):
        if dt not in self._cache:
            nx = self.A.shape[0]
            BE = np.hstack([self.B, self.E])
            M = np.zeros((nx + BE.shape[1], nx + BE.shape[1]))
            M[:nx, :nx] = self.A
            M[:nx, nx:] = BE
            Phi = scipy.linalg.expm(M * dt)
            self._cache[dt] = (Phi[:nx, :nx], Phi[:nx, nx:])
        return self._cache[dt]

    def step(self, x, u, e, dt: float, t: float | None = None) -> np.ndarray:
        """Advance the absolute state ``x`` by ``dt`` s, inputs ``u`` and environment ``e`` held."""
        if dt <= 0:
            raise ValueError(f"dt = {dt} s; must be > 0")
        Ad, BEd = self._zoh(float(dt))
        du = np.concatenate([np.asarray(u, float) - self.u_eq, np.asarray(e, float) - self.e_eq])
        return self.x_eq + Ad @ (np.asarray(x, float) - self.x_eq) + BEd @ du


__all__ = ["LinearPlant", "LinearTestModel", "paper_like_model", "PAPER_EIGENVALUES",
           "PAPER_X_EQ", "PAPER_U_EQ", "PAPER_E_EQ", "ENV_NAMES"]
