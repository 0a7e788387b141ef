"""Reformulations and proxsuite set-ups of the tracking MPC's condensed QP (benchmark code).

The condensed QP of :func:`mcttool.control.condensed.build_condensed_qp` is

    min 1/2 v'Hv + g'v   s.t.   l <= C v <= u,   lb <= v <= ub,

``v = [moves (3 Nc), slack]``, rows of ``C``: ``3 Nc`` input levels, ``N`` depth upper rows
``z_k - eps <= z_hi``, ``N`` depth lower rows ``z_k + eps >= z_lo``. A :class:`Reformulation`
is another QP (``H2, C2, lb2, ub2`` fixed, ``g2, l2, u2`` from the per-sample ``g, l, u``)
whose solution maps back to ``v``; ``equivalent`` says whether the optimum is the same:

* :func:`cholesky_variables` -- ``w = L'v`` with ``H = LL'``: identity Hessian, the boxes become
  rows of ``C2``;
* :func:`slack_per_side` -- one slack per depth side (the same optimum whenever at most one
  side is violated over the horizon, as in a depth step);
* :func:`scaled_depth_rows` -- the depth rows and their bounds multiplied by a factor (their
  multipliers divided by it);
* :func:`without_rows` -- a QP with some rows dropped (not equivalent: the iteration count of
  the QP without its depth constraints).

:class:`ProxsuiteVariant` is :class:`~mcttool.control.qp_solvers.ProxsuiteSolver` with a chosen
proxsuite Hessian type, native box on or off and extra ``init`` arguments (e.g.
``compute_preconditioner=False``); :class:`ActiveSetGuess` tries the previous sample's active
set (polished and certified) before proxsuite.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Callable

import numpy as np
import scipy.linalg

from mcttool.control.kernels import Certificate, Polisher
from mcttool.control.qp_solvers import BIG, ProxsuiteSolver, SolveInfo

INF = 1.0e20            # "no bound" (magnitude >= BIG), as in mcttool.control.condensed


@dataclass(frozen=True)
class Reformulation:
    """A QP ``(H, C, lb, ub)`` equivalent (or not, ``equivalent``) to the condensed one.

    ``vectors(g, l, u) -> (g2, l2, u2)`` maps the per-sample data, ``original(v2) -> v`` the
    solution back to the condensed QP's variables.
    """

    name: str
    H: np.ndarray
    C: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    vectors: Callable
    original: Callable
    equivalent: bool = True


def _scale_bounds(b, d):
    """``d * b`` with the absent bounds (|b| >= BIG) kept absent."""
    return np.where(np.abs(b) >= BIG, b, d * b)


def cholesky_variables(H, C, lb, ub) -> Reformulation:
    """``w = L'v`` (``H = LL'``, ``L`` lower Cholesky): ``1/2 w'w + (L^-1 g)'w`` subject to
    ``[l; lb] <= [C T; T] w <= [u; ub]`` with ``T = L'^-1``, no boxes."""
    L = scipy.linalg.cholesky(H, lower=True)
    n = H.shape[0]
    T = scipy.linalg.solve_triangular(L.T, np.eye(n), lower=False)       # v = T w
    C2 = np.vstack([C @ T, T])
    none = np.full(n, INF)

    def vectors(g, l, u):
        return T.T @ g, np.concatenate([l, lb]), np.concatenate([u, ub])

    return Reformulation("w = L'v, identity Hessian, box rows in C", np.eye(n), C2, -none, none,
                         vectors, lambda w: T @ w)


def slack_per_side(H, C, lb, ub, n_du: int, N: int) -> Reformulation:
    """Slack ``eps_hi`` on the depth upper rows, ``eps_lo`` on the lower ones, each with the
    condensed slack's cost ``1/2 sq eps^2 + sl eps``; ``eps = max(eps_hi, eps_lo)`` maps back.

    The condensed QP's slack enters only its own cost (``H[:-1, -1] = 0``)."""
    n = H.shape[0]
    if np.any(H[:-1, -1] != 0.0):
        raise ValueError("the slack is coupled to the moves in H; slack_per_side needs it not")
    H2 = np.zeros((n + 1, n + 1))
    H2[:n - 1, :n - 1] = H[:n - 1, :n - 1]
    H2[n - 1, n - 1] = H2[n, n] = H[-1, -1]
    C2 = np.zeros((C.shape[0], n + 1))
    C2[:, :n - 1] = C[:, :n - 1]
    up, lo = slice(n_du, n_du + N), slice(n_du + N, n_du + 2 * N)
    C2[up, n - 1] = C[up, -1]
    C2[lo, n] = C[lo, -1]
    lb2 = np.concatenate([lb, lb[-1:]])
    ub2 = np.concatenate([ub, ub[-1:]])

    def vectors(g, l, u):
        return np.concatenate([g, g[-1:]]), l, u

    def original(v2):
        return np.concatenate([v2[:n - 1], [max(v2[n - 1], v2[n])]])

    return Reformulation("one slack per depth side", H2, C2, lb2, ub2, vectors, original)


def scaled_depth_rows(H, C, lb, ub, n_du: int, factor: float) -> Reformulation:
    """The depth rows ``n_du:`` of ``C`` and their bounds multiplied by ``factor`` (> 0)."""
    if not factor > 0:
        raise ValueError(f"factor = {factor}; must be > 0")
    d = np.ones(C.shape[0])
    d[n_du:] = factor

    def vectors(g, l, u):
        return g, _scale_bounds(l, d), _scale_bounds(u, d)

    return Reformulation(f"depth rows scaled by {factor:g}", H, d[:, None] * C, lb, ub, vectors,
                         lambda v: v)


def without_rows(H, C, lb, ub, drop, name: str) -> Reformulation:
    """The QP with the rows ``drop`` (index array or slice) of ``C`` removed (not equivalent)."""
    keep = np.setdiff1d(np.arange(C.shape[0]), np.arange(C.shape[0])[drop])

    def vectors(g, l, u):
        return g, l[keep], u[keep]

    return Reformulation(name, H, C[keep], lb, ub, vectors, lambda v: v, equivalent=False)


class ProxsuiteVariant(ProxsuiteSolver):
    """:class:`ProxsuiteSolver` (cold start) whose proxsuite QP has Hessian type ``hessian``
    (``"dense"`` or ``"diagonal"``), native box bounds only if ``box``, and is initialised with
    ``init_kwargs`` (proxsuite ``QP.init`` keywords). The polish, certificate and fallback are
    the parent's; with ``box=False`` the bounds ``lb, ub`` must be absent (|.| >= BIG)."""

    def __init__(self, H, C, lb, ub, *, hessian="dense", box=True, init_kwargs=None, **kw):
        if kw.get("warm_start", "cold") != "cold":
            raise ValueError("ProxsuiteVariant supports warm_start 'cold' only")
        if not box and (np.any(np.abs(lb) < BIG) or np.any(np.abs(ub) < BIG)):
            raise ValueError("box=False needs absent variable bounds (|lb|, |ub| >= 1e19)")
        super().__init__(H, C, lb, ub, **kw)
        proxqp = self._proxqp
        if hessian != "dense" or not box:
            h_type = {"dense": proxqp.dense.HessianType.Dense,
                      "diagonal": proxqp.dense.HessianType.Diagonal}[hessian]
            be = {"primal_dual": proxqp.dense.DenseBackend.PrimalDualLDLT,
                  "primal": proxqp.dense.DenseBackend.PrimalLDLT,
                  "automatic": proxqp.dense.DenseBackend.Automatic}[self.backend]
            qp = proxqp.dense.QP(self.n, 0, self.n_in, box, h_type, be)
            for key in dir(self.qp.settings):
                if not key.startswith("_"):
                    setattr(qp.settings, key, getattr(self.qp.settings, key))
            self.qp = qp
        self._box = box
        self._init_kwargs = dict(init_kwargs or {})

    def solve(self):
        """As :meth:`ProxsuiteSolver.solve`, the first call initialising proxsuite's QP with
        this variant's arguments."""
        if not self._initialised:
            box = (self.lb, self.ub) if self._box else ()
            self.qp.init(self.H, self.g, None, None, self.C, self.l, self.u, *box,
                         rho=self._rho, mu_in=self._mu_in, **self._init_kwargs)
            self._initialised = True
        return super().solve()

    def _accept(self, r):
        # without native box, proxsuite's z holds the n_in row multipliers only (the fallback,
        # built with box bounds, returns all n_in + n)
        if len(r.z) == self.n_in:
            r = SimpleNamespace(x=r.x, z=np.concatenate([r.z, np.zeros(self.n)]), info=r.info)
        return super()._accept(r)


class ActiveSetGuess:
    """The previous sample's polished active set (shifted one sample by ``shift`` if given),
    polished on this sample's data and certified; where the certificate fails, ``solver``
    (a :class:`ProxsuiteSolver`) solves the QP. ``n_right`` counts the accepted guesses."""

    def __init__(self, solver: ProxsuiteSolver, shift=None):
        self.solver = solver
        s = solver
        self.cert = Certificate(s.H, s.C, s.g, s.lo, s.hi)
        self.polisher = Polisher(s.H, s.C, s.g, s.lo, s.hi, self.cert.v, self.cert.z,
                                 s.polish_threshold)
        self._shift = shift
        self._v = self._z = None
        self.n_right = 0
        self.n_retries = 0

    @property
    def qp(self):
        return self.solver.qp

    def update_solve(self, g, l, u):
        """Solve for new ``g, l, u``; returns ``(v, z_in, z_box, info)``."""
        s = self.solver
        t0 = time.perf_counter()
        s.g[:], s.l[:], s.u[:] = g, l, u
        if self._z is not None:
            v, z = (self._v, self._z) if self._shift is None else self._shift(self._v, self._z)
            self.polisher.z[:] = z
            if self.polisher() and self.cert.check(*s.certificate_tol):
                self.n_right += 1
                self._v, self._z = self.cert.v.copy(), self.cert.z.copy()
                n = s.n
                info = SolveInfo(True, "active-set guess", 0, time.perf_counter() - t0, True)
                return self._v, self._z[n:], self._z[:n], info
        v, z_in, z_box, info = s.solve()
        self.n_retries = s.n_retries
        self._v, self._z = v, np.concatenate([z_box, z_in])
        info = SolveInfo(info.ok, info.status, info.iterations, time.perf_counter() - t0,
                         info.certified)
        return v, z_in, z_box, info


def native_box_warm_start_error(H, C, lb, ub, g, l, u) -> str:
    """proxsuite's answer to an explicit ``WARM_START`` with native box bounds, the previous
    (x, z) passed as ``solve(x, None, z)`` with all ``n_in + n`` multipliers of its result:
    the error text's last informative line, or "accepted"."""
    from proxsuite import proxqp

    n, n_in = H.shape[0], C.shape[0]
    qp = proxqp.dense.QP(n, 0, n_in, True, proxqp.dense.HessianType.Dense,
                         proxqp.dense.DenseBackend.PrimalDualLDLT)
    qp.init(H, g, None, None, C, l, u, lb, ub)
    qp.solve()
    qp.settings.initial_guess = proxqp.InitialGuess.WARM_START
    try:
        qp.solve(np.array(qp.results.x), None, np.array(qp.results.z))
    except ValueError as exc:
        lines = [ln.strip() for ln in str(exc).splitlines() if "expected" in ln]
        return lines[0] if lines else str(exc).splitlines()[-1]
    return "accepted"
