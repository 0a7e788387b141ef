"""Compiled per-sample kernels of the tracking MPC, with numpy twins.

``make_step`` does small pieces of scalar work around the QP solve: the rate-limited
reference and the scaled parameter vector (:func:`prepare`), the polish of a returned point on
its active set (:class:`Polisher`), its optimality certificate (:class:`Certificate`) and the
new input clipped to its level bounds (:func:`finish`). Written in numpy, they are some forty calls of about a microsecond each;
``mcttool/_native/mpc_kernels.c`` does each in one call on buffers allocated once. The library
is compiled with the system C compiler into the cache folder the plant uses
(``$MCTTOOL_CACHE`` or ``~/.cache/mcttool``), named by a hash of its source; without a compiler
the numpy twins run instead (same conditions, same order of operations, tested to agree).
"""

from __future__ import annotations

import ctypes
from functools import lru_cache
from pathlib import Path

import numpy as np

from mcttool.control.condensed import INF as INF_BOUND
from mcttool.plant.backends import c_compiler, kernel_library_path, load_kernel

# A bound of this magnitude or more is absent (the QP's 1e20 stand-in for infinity).
ABSENT = 1.0e18
# A side whose gap exceeds this is inactive: a multiplier on it has the wrong sign.
INACTIVE_GAP = 1.0e-6

_SOURCE = "_native/mpc_kernels.c"
_d = ctypes.c_double
_i = ctypes.c_int
_p = ctypes.c_void_p


def library_file() -> Path | None:
    """The compiled kernels' file (compiled if needed), or None when :func:`native_library`
    uses the numpy twins."""
    if native_library() is None:
        return None
    return kernel_library_path(_SOURCE, "mpc_kernels", c_compiler())[0]


@lru_cache(maxsize=1)
def native_library():
    """The compiled kernels (ctypes library with argument types set), or None when there is no
    C compiler, the compilation fails (with a warning) or ``MCTTOOL_MPC_KERNELS=numpy`` asks
    for the numpy twins."""
    lib = load_kernel(_SOURCE, "mpc_kernels", "the MPC kernels", "MCTTOOL_MPC_KERNELS")
    if lib is None:
        return None
    lib.mpc_prepare.argtypes = [_i, _i, _i] + [_p] * 9 + [_d, _d, _d, _d, _p, _p]
    lib.mpc_prepare.restype = _i
    lib.mpc_qp_data.argtypes = [_i] * 6 + [_p] * 5 + [_d, _d, _d, _p, _p, _p]
    lib.mpc_qp_data.restype = None
    lib.mpc_certify.argtypes = [_i, _i] + [_p] * 7 + [_d, _d, _p, _p]
    lib.mpc_certify.restype = _i
    lib.mpc_polish.argtypes = [_i, _i] + [_p] * 7 + [_d] + [_p] * 5
    lib.mpc_polish.restype = _i
    lib.mpc_finish.argtypes = [_i] + [_p] * 6 + [_d, _p]
    lib.mpc_finish.restype = _i
    return lib


def _addr(a: np.ndarray) -> int:
    if not (a.flags.c_contiguous and a.dtype == np.float64):
        raise ValueError("kernel buffers must be C-contiguous float64 arrays")
    return a.ctypes.data


def shape_reference(target: np.ndarray, r_now: float, step: float | None) -> np.ndarray:
    """Rate-limited reference (numpy twin of the shaping kernel).

    ``r_i = r_{i-1} + clip(target_i - r_{i-1}, -step, step)`` from
    ``r_{-1} = r_now`` (``step`` None: the target itself). Plain floats (numpy per element is
    slower for N = 40)."""
    out = np.asarray(target, dtype=float).tolist()
    if step is not None:
        r = r_now
        for i, t in enumerate(out):
            r += min(max(t - r, -step), step)
            out[i] = r
    return np.asarray(out)


def certify_residuals(H, A, g, lo, hi, v, z) -> np.ndarray:
    """Optimality residuals of a primal-dual pair (numpy twin of ``mpc_certify``).

    ``[primal, stationarity, sign, gap sum, J]`` of a pair
    ``(v, z)`` of ``min 1/2 v'Hv + g'v  s.t.  lo <= A v <= hi`` (rows stacked in any order,
    ``z`` in the same order; NaN residuals if ``v`` or ``z`` is not finite)."""
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(z))):
        return np.full(5, np.nan)
    Hv = H @ v
    val = A @ v
    stat = Hv + g + z @ A
    gap_hi, gap_lo = hi - val, val - lo
    zp, zm = np.maximum(z, 0.0), np.maximum(-z, 0.0)
    has_hi, has_lo = hi < ABSENT, lo > -ABSENT
    sign = max(float(np.max(np.where(~has_hi | (gap_hi > INACTIVE_GAP), zp, 0.0))),
               float(np.max(np.where(~has_lo | (gap_lo > INACTIVE_GAP), zm, 0.0))))
    gap = float(np.sum(np.abs(np.where(has_hi, zp * gap_hi, 0.0)))
                + np.sum(np.abs(np.where(has_lo, zm * gap_lo, 0.0))))
    primal = max(0.0, float(-gap_hi.min()), float(-gap_lo.min()))
    return np.array([primal, float(np.max(np.abs(stat))), sign, gap,
                     0.5 * float(v @ Hv) + float(g @ v)])


def accepted(res: np.ndarray, tol: float, gap_tol: float) -> bool:
    """The certificate's verdict on residuals from :func:`certify_residuals`."""
    return bool(res[0] <= tol and res[1] <= tol and res[2] <= tol
                and res[3] <= gap_tol * max(1.0, abs(res[4])))


class QPDataKernel:
    """The condensed QP's vectors, written in place by one compiled call.

    ``(g, l, u)`` of the condensed QP from the parameter vector ``p`` (with its trailing 1),
    written into the solver's buffers: ``qp.vectors(p)`` in one compiled call.

    Parameters
    ----------
    qp : mcttool.control.condensed.CondensedQP
    p : ndarray (n_p + 1,)
        Parameter buffer (filled by :meth:`StepKernels.prepare`).
    g, l, u : ndarray (n,), (n_in,), (n_in,)
        Output buffers (C-contiguous views into the solver's data).
    """

    def __init__(self, qp, p, g, l, u):
        self.qp, self.p, self.g, self.l, self.u = qp, p, g, l, u
        m = qp.sample_maps()
        self._maps = m
        self._lib = native_library()
        if self._lib is not None:
            a = _addr
            self._args = (qp.n, qp.n_p, m["n_du"], qp.nu, qp.N, m["iu"], a(m["Gc"]), a(m["Fz"]),
                          a(p), a(m["lev_lo"]), a(m["lev_hi"]), m["z_lo"], m["z_hi"], INF_BOUND,
                          a(g), a(l), a(u))

    def __call__(self) -> None:
        """Write ``g, l, u`` for the current ``p``."""
        if self._lib is not None:
            self._lib.mpc_qp_data(*self._args)
            return
        g, l, u = self.qp.vectors(self.p[:-1])
        self.g[:], self.l[:], self.u[:] = g, l, u


class Certificate:
    """Optimality certificate of the condensed QP, one compiled call per check.

    Certificate of ``min 1/2 v'Hv + g'v  s.t.  lo <= [I; C] v <= hi`` bound to
    fixed data buffers ``g, lo, hi`` (rows: the n boxes, then C's), so that a check costs one
    compiled call.

    Parameters
    ----------
    H : ndarray (n, n)
    C : ndarray (m, n)
    g, lo, hi : ndarray (n,), (n + m,), (n + m,)
        Buffers the caller fills before each check (C-contiguous float64).
    """

    def __init__(self, H, C, g, lo, hi):
        self.H = np.ascontiguousarray(H, dtype=float)
        self.C = np.ascontiguousarray(C, dtype=float)
        self.n, self.m = self.C.shape[1], self.C.shape[0]
        self.g, self.lo, self.hi = g, lo, hi
        self.v = np.zeros(self.n)
        self.z = np.zeros(self.n + self.m)      # [z_box; z_in]
        self.residuals = np.zeros(5)            # [primal, stationarity, sign, gap sum, J]
        self._work = np.zeros(self.n)
        self._lib = native_library()
        if self._lib is None:
            self._A = np.vstack([np.eye(self.n), self.C])
        else:
            ptrs = [_addr(a) for a in (self.H, self.C, g, lo, hi, self.v, self.z)]
            self._args = (self.n, self.m, *ptrs)
            self._tail = (_addr(self._work), _addr(self.residuals))

    def check(self, tol: float, gap_tol: float) -> bool:
        """Certify the pair written into ``self.v`` and ``self.z``; residuals in
        ``self.residuals``."""
        if self._lib is not None:
            return bool(self._lib.mpc_certify(*self._args, tol, gap_tol, *self._tail))
        self.residuals[:] = certify_residuals(self.H, self._A, self.g, self.lo, self.hi,
                                              self.v, self.z)
        return accepted(self.residuals, tol, gap_tol)

    def as_dict(self) -> dict[str, float]:
        """The last residuals by name (scaled units; ``complementarity`` is the gap sum)."""
        r = self.residuals
        return {"primal": float(r[0]), "dual": float(r[1]), "sign": float(r[2]),
                "complementarity": float(r[3]), "objective": float(r[4])}


class Polisher:
    """Exact solution of the condensed QP on the active set of a primal-dual pair, one compiled
    call (``mpc_polish``; numpy twin below).

    The rows ``i`` of ``A = [I; C]`` with ``|z_i| > threshold max(1, max|z|)`` are held at the
    bound of ``z_i``'s sign and the equality-constrained QP is solved through the Schur
    complement ``S = A_a H^-1 A_a'`` (``H^-1`` precomputed): ``S lam = -(b_a + A_a H^-1 g)``,
    ``v = -H^-1 g - (A_a H^-1)' lam``. The result is a deterministic function of the active set
    and the data, exact to round-off.

    Parameters
    ----------
    H : ndarray (n, n)
    C : ndarray (m, n)
    g, lo, hi : ndarray (n,), (n + m,), (n + m,)
        The solver's data buffers (rows ``[I; C]``), filled by the caller.
    v_out, z_out : ndarray (n,), (n + m,)
        Where the polished pair is written (e.g. a :class:`Certificate`'s ``v`` and ``z``).
    threshold : float
        Relative multiplier size that makes a row active.
    """

    def __init__(self, H, C, g, lo, hi, v_out, z_out, threshold):
        n, m = H.shape[0], C.shape[0]
        self.n, self.m, self.threshold = n, m, float(threshold)
        Hinv = np.linalg.inv(np.asarray(H, dtype=float))
        self.Hinv = np.ascontiguousarray(0.5 * (Hinv + Hinv.T))
        self.A = np.ascontiguousarray(np.vstack([np.eye(n), C]))
        self.AHinv = np.ascontiguousarray(self.A @ self.Hinv)
        self.g, self.lo, self.hi = g, lo, hi
        self.z = np.zeros(n + m)                # the multipliers that name the active set
        self.v_out, self.z_out = v_out, z_out
        self._lib = native_library()
        if self._lib is not None:
            self._idx = np.zeros(n + m, dtype=np.int32)
            self._S = np.zeros((n + m) ** 2)
            self._rhs = np.zeros(n + m)
            a = _addr
            self._args = (n, m, a(self.Hinv), a(self.A), a(self.AHinv), a(g), a(lo), a(hi),
                          a(self.z), self.threshold, self._idx.ctypes.data, a(self._S),
                          a(self._rhs), a(v_out), a(z_out))

    def __call__(self) -> bool:
        """Polish on the active set of ``self.z``; False if its rows are dependent (the
        outputs are then not a solution)."""
        if self._lib is not None:
            return self._lib.mpc_polish(*self._args) >= 0
        z = self.z
        act = np.flatnonzero(np.abs(z) > self.threshold * max(1.0, float(np.max(np.abs(z)))))
        self.z_out[:] = 0.0
        if act.size == 0:
            self.v_out[:] = -(self.Hinv @ self.g)
            return True
        Ma = self.AHinv[act]
        b = np.where(z[act] > 0, self.hi[act], self.lo[act])
        try:
            lam = np.linalg.solve(Ma @ self.A[act].T, -(b + Ma @ self.g))
        except np.linalg.LinAlgError:
            return False
        self.z_out[act] = lam
        self.v_out[:] = -(self.Hinv @ self.g) - lam @ Ma
        return bool(np.all(np.isfinite(self.v_out)))


class StepKernels:
    """The prepare and finish kernels of one MPC, bound to its buffers.

    Buffers (filled by the caller before :meth:`prepare`): ``x, u, w`` (nx, nu, nx) and
    ``target`` (N); outputs ``ref`` (N, the shaped reference) and ``p`` (the scaled parameter
    vector with a trailing 1). :meth:`finish` reads the move from ``move`` (nu) and writes the
    input into ``u_out``.
    """

    def __init__(self, nx, nu, N, x_eq, u_eq, sx, su, z_eq, sz, move_to_input, u_min, u_max):
        self.nx, self.nu, self.N = nx, nu, N
        f = lambda a: np.ascontiguousarray(a, dtype=float).copy()     # noqa: E731
        self.x_eq, self.u_eq, self.sx, self.su = f(x_eq), f(u_eq), f(sx), f(su)
        self.move_to_input, self.u_min, self.u_max = f(move_to_input), f(u_min), f(u_max)
        self.z_eq, self.sz = float(z_eq), float(sz)
        self.x, self.w, self.u = np.zeros(nx), np.zeros(nx), np.zeros(nu)
        self.target, self.ref = np.zeros(N), np.zeros(N)
        self.p = np.zeros(2 * nx + nu + N + 2)
        self.move, self.u_out = np.zeros(nu), np.zeros(nu)
        self._r_now = np.zeros(1)
        self._lib = native_library()
        if self._lib is not None:
            a = _addr
            self._prep = (nx, nu, N, a(self.x), a(self.x_eq), a(self.sx), a(self.u),
                          a(self.u_eq), a(self.su), a(self.w), a(self.target), a(self._r_now))
            self._prep_tail = (a(self.ref), a(self.p))
            self._fin = (nu, a(self.u), a(self.move), a(self.move_to_input), a(self.su),
                         a(self.u_min), a(self.u_max))
            self._fin_tail = a(self.u_out)

    def prepare(self, r_now: float, step: float | None, y_off: float) -> float | None:
        """Shape the reference from ``r_now`` and pack ``p``; returns the new ``r_now`` (the
        shaped reference at k+1), or None if an input is not finite."""
        if self._lib is not None:
            self._r_now[0] = r_now
            rc = self._lib.mpc_prepare(*self._prep, -1.0 if step is None else step, self.z_eq,
                                       self.sz, y_off, *self._prep_tail)
            return None if rc != 0 else float(self._r_now[0])
        if not (np.all(np.isfinite(self.x)) and np.all(np.isfinite(self.u))
                and np.all(np.isfinite(self.w)) and np.all(np.isfinite(self.target))
                and np.isfinite(y_off)):
            return None
        self.ref[:] = shape_reference(self.target, r_now, step)
        nx, nu, N = self.nx, self.nu, self.N
        p = self.p
        p[:nx] = (self.x - self.x_eq) / self.sx
        p[nx:nx + nu] = (self.u - self.u_eq) / self.su
        p[nx + nu:2 * nx + nu] = self.w / self.sx
        p[2 * nx + nu:2 * nx + nu + N] = (self.ref - self.z_eq) / self.sz
        p[-2] = y_off / self.sz
        p[-1] = 1.0
        return float(self.ref[0])

    def finish(self, clip_tol: float) -> bool:
        """``u_out = clip(u + (move * move_to_input) * su)``; True if more than ``clip_tol`` of
        an input's range was clipped."""
        if self._lib is not None:
            return bool(self._lib.mpc_finish(*self._fin, clip_tol, self._fin_tail))
        un = self.u + (self.move * self.move_to_input) * self.su
        c = np.clip(un, self.u_min, self.u_max)
        self.u_out[:] = c
        return bool(np.max(np.abs(c - un) / (self.u_max - self.u_min)) > clip_tol)
