"""Condensed (dense) QP of the tracking MPC, paper eqs. (22)-(25).

The decision vector is ``v = [du_0, ..., du_{Nc-1}, eps]``: the input moves over the control horizon
(divided by ``move_scale``)
(inputs held after ``Nc``, as in the paper) and one slack ``eps >= 0`` that softens the depth bounds
so that the QP is always feasible. All quantities here are *scaled deviations* (see
:mod:`mcttool.control.scaling`). Per sample only the linear term and the constraint bounds change;
both are affine in the parameter vector

    p = [x0 (nx), u_prev (nu), w (nx), r (N), y_off (1)]

(``w`` a constant additive state disturbance, ``r`` the depth reference at ``k+1..k+N``, ``y_off``
a constant offset of the depth output), so they are computed as ``g = g0 + G p``, ``l = l0 + Lp p``,
``u = u0 + Up p`` with matrices built once.

The QP solved is ``min 1/2 v'Hv + g'v  s.t.  l <= C v <= u,  lb <= v <= ub``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Stand-in for an absent bound; proxsuite, OSQP and daqp all treat 1e20 as "no bound".
INF = 1.0e20


@dataclass(frozen=True)
class CondensedQP:
    """Matrices of the condensed QP, built once (see module docstring).

    Attributes
    ----------
    H : ndarray (n, n)        Hessian.
    g0 : ndarray (n,)         constant linear term (the slack's linear weight).
    G : ndarray (n, n_p)      linear term map, ``g = g0 + G p``.
    C : ndarray (n_in, n)     inequality matrix (input-level rows, then depth upper, depth lower).
    l0, u0 : ndarray (n_in,)  constant parts of the bounds.
    Lp, Up : ndarray (n_in, n_p)  parameter maps of the bounds.
    lb, ub : ndarray (n,)     box bounds of the variables (moves and slack).
    Fz : ndarray (N, n_p)     free depth response (scaled), ``z_free = Fz p``.
    Ez : ndarray (N, n)       forced depth response, ``z = Ez v + Fz p``.
    Xs : ndarray (nx, n_p)    steady-state target of the terminal reference, ``x_s = Xs p``.
    nx, nu, N, Nc : int
    """

    H: np.ndarray
    g0: np.ndarray
    G: np.ndarray
    C: np.ndarray
    l0: np.ndarray
    u0: np.ndarray
    Lp: np.ndarray
    Up: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    Fz: np.ndarray
    Ez: np.ndarray
    Xs: np.ndarray
    nx: int
    nu: int
    N: int
    Nc: int

    @property
    def n(self) -> int:
        """Number of decision variables (``nu*Nc + 1``)."""
        return self.H.shape[0]

    @property
    def n_in(self) -> int:
        """Number of inequality rows (``nu*Nc + 2*N``)."""
        return self.C.shape[0]

    @property
    def n_p(self) -> int:
        """Length of the parameter vector."""
        return self.G.shape[1]

    def pack(self, x0, u_prev, w, r, y_off) -> np.ndarray:
        """Return the parameter vector ``p`` (all scaled deviations)."""
        r = np.broadcast_to(np.asarray(r, dtype=float), (self.N,))
        return np.concatenate([np.asarray(x0, float), np.asarray(u_prev, float),
                               np.asarray(w, float), r, [float(y_off)]])

    def vectors(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(g, l, u)`` for parameter vector ``p``."""
        return self.g0 + self.G @ p, self.l0 + self.Lp @ p, self.u0 + self.Up @ p

    def sample_maps(self) -> dict:
        """The pieces of ``vectors`` that change per sample, for a compiled evaluation
        (:class:`mcttool.control.kernels.QPDataKernel`): ``Gc = [G, g0]``, the depth map ``Fz``
        (both depth sides share it: ``Up = Lp = -Fz`` on their rows), the input-level bounds
        (``Lp = Up = -1`` on ``u_prev``), the depth bounds and the column of ``u_prev`` in p."""
        n_du = self.nu * self.Nc
        iu = self.nx
        return {"Gc": np.ascontiguousarray(np.hstack([self.G, self.g0[:, None]])),
                "Fz": np.ascontiguousarray(self.Fz), "lev_lo": self.l0[:n_du].copy(),
                "lev_hi": self.u0[:n_du].copy(), "z_hi": float(self.u0[n_du]),
                "z_lo": float(self.l0[n_du + self.N]), "iu": iu, "n_du": n_du}

    def objective(self, v: np.ndarray, g: np.ndarray) -> float:
        """QP objective ``1/2 v'Hv + g'v`` (without the constant term)."""
        return float(0.5 * v @ self.H @ v + g @ v)


def _steady_target(A, B, Cz, steady_inputs=None):
    """Minimum-input-norm steady state with depth ``r - y_off`` under disturbance ``w``.

    Solves ``x_s = A x_s + B u_s + w``, ``Cz x_s + y_off = r`` with the smallest ``|u_s|``
    (scaled) over the inputs that ``steady_inputs`` (0/1 per input, default all) lets carry the
    steady state, giving ``x_s = t_r (r - y_off) + T_w w``.
    """
    nx = A.shape[0]
    if steady_inputs is not None:
        mask = np.asarray(steady_inputs, dtype=float)
        if mask.shape != (B.shape[1],) or not np.all(np.isin(mask, (0.0, 1.0))) \
                or not mask.any():
            raise ValueError(f"steady_inputs must be {B.shape[1]} zeros/ones, not all 0; "
                             f"got {steady_inputs}")
        B = B * mask[None, :]
    I_A = np.eye(nx) - A
    cond = np.linalg.cond(I_A)
    if not np.isfinite(cond) or cond > 1e12:
        raise ValueError(f"I - A is singular (condition {cond:.3g}, allowed <= 1e12): the model "
                         "has a pole at z = 1, so the steady-state depth target is undefined")
    inv = np.linalg.inv(I_A)
    g_dc = (Cz @ inv @ B).ravel()  # DC gain of depth to each scaled input
    norm2 = float(g_dc @ g_dc)
    if norm2 < 1e-24:
        raise ValueError("the depth output has zero DC gain to every input; it cannot be tracked")
    g_pinv = g_dc / norm2
    t_r = inv @ B @ g_pinv
    T_w = inv @ (np.eye(nx) - np.outer(B @ g_pinv, Cz @ inv))
    return t_r, T_w


def build_condensed_qp(A, B, Cz, *, N: int, Nc: int, q_stage: np.ndarray, q_term: np.ndarray,
                       r_delta: np.ndarray, r_input: np.ndarray, u_lo: np.ndarray,
                       u_hi: np.ndarray, du_max: np.ndarray, z_lo: float, z_hi: float,
                       slack_quadratic: float, slack_linear: float,
                       move_scale: np.ndarray | None = None,
                       steady_inputs: np.ndarray | None = None) -> CondensedQP:
    """Build the condensed QP of paper eq. (22) with constraints (23)-(25).

    Parameters
    ----------
    A, B : ndarray (nx, nx), (nx, nu)
        Scaled discrete model ``x+ = A x + B u + w``.
    Cz : ndarray (1, nx)
        Scaled depth output row, ``z = Cz x + y_off``.
    N, Nc : int
        Prediction and control horizons (samples), ``1 <= Nc <= N``.
    q_stage, q_term : ndarray (nx,)
        Diagonals of ``Q_part`` (stages ``k+1..k+N-1``) and ``Q_term`` (stage ``k+N``), on the
        deviation of the predicted state from the steady target of the reference.
    r_delta, r_input : ndarray (nu,)
        Diagonals of ``R_delta`` (input moves) and ``R`` (input deviation from ``u_eq``).
    u_lo, u_hi : ndarray (nu,)
        Scaled input deviation bounds (the fill limits [0, 1] already intersected).
    du_max : ndarray (nu,)
        Scaled move bound per sample (slew limit times ``Ts`` for the tanks).
    z_lo, z_hi : float
        Scaled depth deviation bounds (soft).
    slack_quadratic, slack_linear : float
        Weights of the slack, ``1/2 sq eps^2 + sl eps`` (scaled depth units).
    move_scale : ndarray (nu,), optional
        The decision variables are the moves divided by this (in scaled input units), so that
        ``r_delta`` weighs moves of one ``move_scale``; default ones.
    steady_inputs : ndarray (nu,) of 0/1, optional
        Inputs allowed to differ from ``u_eq`` in the steady-state target (default all).

    Returns
    -------
    CondensedQP
    """
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    Cz = np.asarray(Cz, float).reshape(1, -1)
    nx, nu = B.shape
    ms = np.ones(nu) if move_scale is None else np.asarray(move_scale, float)
    if ms.shape != (nu,) or np.any(ms <= 0):
        raise ValueError(f"move_scale must be {nu} positive numbers, got {ms}")
    Bm = B * ms[None, :]  # input effect per unit decision variable
    if not (1 <= Nc <= N):
        raise ValueError(f"horizons N={N}, Nc={Nc}: need 1 <= Nc <= N")
    n_du = nu * Nc
    n = n_du + 1
    n_p = nx + nu + nx + N + 1
    ix0, iu, iw, ir, iy = 0, nx, nx + nu, 2 * nx + nu, 2 * nx + nu + N

    Theta, F, Fref = _predictions(A, B, Bm, Cz, N, Nc, n, n_p, steady_inputs,
                                  (ix0, iu, iw, ir, iy))

    H, G = _state_cost(Theta, F, Fref, q_stage, q_term, n, n_p)

    # Input levels u_j = u_prev + sum_{l<=j} du_l (j < Nc): lower-triangular block of ones.
    Lsum = np.kron(np.tril(np.ones((Nc, Nc))), np.diag(ms))
    H[:n_du, :n_du] += np.kron(np.eye(Nc), np.diag(r_delta))
    if np.any(r_input):
        Rbar = np.kron(np.eye(Nc), np.diag(r_input))
        H[:n_du, :n_du] += Lsum.T @ Rbar @ Lsum
        G[:n_du, iu:iu + nu] += Lsum.T @ Rbar @ np.kron(np.ones((Nc, 1)), np.eye(nu))
    H[-1, -1] = slack_quadratic
    g0 = np.zeros(n)
    g0[-1] = slack_linear  # exact-penalty part of the slack cost
    H = 0.5 * (H + H.T)

    # Depth over the horizon: z_i = Cz x_i + y_off.
    Ez = np.stack([Cz[0] @ Theta[i] for i in range(N)])
    Fz = np.stack([Cz[0] @ F[i] for i in range(N)])
    Fz[:, iy] += 1.0

    C, l0, u0, Lp, Up = _inequalities(Lsum, Ez, Fz, u_lo, u_hi, z_lo, z_hi, N, Nc, nu, n,
                                      n_p, iu)

    lb = np.concatenate([np.tile(-du_max / ms, Nc), [0.0]])
    ub = np.concatenate([np.tile(du_max / ms, Nc), [INF]])

    Xs = Fref[-1]
    return CondensedQP(H=H, g0=g0, G=G, C=C, l0=l0, u0=u0, Lp=Lp, Up=Up, lb=lb, ub=ub, Fz=Fz, Ez=Ez,
                       Xs=Xs, nx=nx, nu=nu, N=N, Nc=Nc)


def _predictions(A, B, Bm, Cz, N: int, Nc: int, n: int, n_p: int, steady_inputs, idx):
    """Stacked state predictions ``x_i = Theta_i v + F_i p`` (i = 1..N) and their steady
    targets ``Fref_i p`` (Theta, F, Fref with shapes (N, nx, n), (N, nx, n_p), (N, nx, n_p))."""
    ix0, iu, iw, ir, iy = idx
    nx, nu = B.shape
    # S[k] = sum_{m<k} A^m, Apow[k] = A^k.
    Apow = [np.eye(nx)]
    S = [np.zeros((nx, nx))]
    for _ in range(N):
        S.append(S[-1] + Apow[-1])
        Apow.append(A @ Apow[-1])

    t_r, T_w = _steady_target(A, B, Cz, steady_inputs)

    Theta = np.zeros((N, nx, n))
    F = np.zeros((N, nx, n_p))       # free response
    Fref = np.zeros((N, nx, n_p))    # steady target x_s(r_i)
    for i in range(1, N + 1):
        for l_ in range(min(i, Nc)):
            Theta[i - 1, :, l_ * nu:(l_ + 1) * nu] = S[i - l_] @ Bm
        F[i - 1, :, ix0:ix0 + nx] = Apow[i]
        F[i - 1, :, iu:iu + nu] = S[i] @ B
        F[i - 1, :, iw:iw + nx] = S[i]
        Fref[i - 1, :, ir + i - 1] = t_r
        Fref[i - 1, :, iy] = -t_r
        Fref[i - 1, :, iw:iw + nx] = T_w
    return Theta, F, Fref


def _inequalities(Lsum, Ez, Fz, u_lo, u_hi, z_lo: float, z_hi: float, N: int, Nc: int, nu: int,
                  n: int, n_p: int, iu: int):
    """Rows ``l0 + Lp p <= C v <= u0 + Up p``: input levels (two-sided), then the depth
    upper bound ``z - eps <= z_hi`` and lower bound ``z + eps >= z_lo`` per stage."""
    n_du = nu * Nc
    n_in = n_du + 2 * N
    C = np.zeros((n_in, n))
    l0 = np.full(n_in, -INF)
    u0 = np.full(n_in, INF)
    Lp = np.zeros((n_in, n_p))
    Up = np.zeros((n_in, n_p))
    C[:n_du, :n_du] = Lsum
    l0[:n_du] = np.tile(u_lo, Nc)
    u0[:n_du] = np.tile(u_hi, Nc)
    rep_u = np.kron(np.ones((Nc, 1)), np.eye(nu))
    Lp[:n_du, iu:iu + nu] = -rep_u
    Up[:n_du, iu:iu + nu] = -rep_u
    up = slice(n_du, n_du + N)
    lo = slice(n_du + N, n_in)
    C[up, :] = Ez
    C[up, -1] = -1.0
    u0[up] = z_hi
    Up[up] = -Fz
    C[lo, :] = Ez
    C[lo, -1] = 1.0
    l0[lo] = z_lo
    Lp[lo] = -Fz
    return C, l0, u0, Lp, Up


def _state_cost(Theta, F, Fref, q_stage, q_term, n: int, n_p: int):
    """Hessian and parameter gradient of paper eq. (22)'s state terms: stage and terminal
    weights on the predicted deviation ``x_i - x_s(r_i)``."""
    N = Theta.shape[0]
    H = np.zeros((n, n))
    G = np.zeros((n, n_p))
    for i in range(1, N + 1):
        q = q_term if i == N else q_stage
        if not np.any(q):
            continue
        Th = Theta[i - 1]
        E = F[i - 1] - Fref[i - 1]
        H += Th.T @ (q[:, None] * Th)
        G += Th.T @ (q[:, None] * E)
    return H, G
