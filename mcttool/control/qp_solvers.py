"""QP solver back-ends for the condensed MPC QP, and the checks that keep them honest.

Every back-end solves the same problem

    min 1/2 v'Hv + g'v   s.t.   l <= C v <= u,   lb <= v <= ub

with ``H, C, lb, ub`` fixed at construction and ``g, l, u`` given per call (``update_solve``).
Bounds of magnitude >= 1e19 mean "none".

* :class:`ProxsuiteSolver` -- ``proxsuite.proxqp.dense``, built once, updated per step, with an
  explicit warm-start choice (see ``WARM_STARTS``) and dense KKT back-end (see ``BACKENDS``).
* :class:`OSQPSolver` -- OSQP 1.x, built once, ``update(q, l, u)`` per step, warm-started.
* :class:`DaqpSolver` -- DAQP (dual active set), warm-started from the previous active set.
* :class:`QuadprogSolver` -- Goldfarb-Idnani dual active set, cold; the tight reference.

:func:`kkt_residuals` checks a primal-dual pair against the optimality conditions, solver-free.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from mcttool.control.kernels import Certificate, Polisher, accepted, certify_residuals

BIG = 1.0e19

# Warm starts of ProxsuiteSolver: name -> (proxsuite InitialGuess, bounds stacked into C?).
#   cold             : NO_INITIAL_GUESS, native box bounds (the default)
#   cold_previous    : COLD_START_WITH_PREVIOUS_RESULT (starts from the previous x, y, z with
#                      mu and rho reset to their defaults), native box bounds; ~15 % faster
#                      on the MPC QP, but with the duality-gap check it is not deterministic
#                      (two identical runs differ by up to 1e-7 after a few samples)
#   previous         : WARM_START_WITH_PREVIOUS_RESULT, native box bounds (reports SOLVED
#                      with large KKT residuals here; the certificate catches them)
#   warm             : WARM_START with the previous (x, z) passed explicitly, box stacked into C
#   warm_shifted     : as "warm" but with the previous solution shifted by one sample
WARM_STARTS = ("cold", "cold_previous", "previous", "warm", "warm_shifted")

# Dense KKT back-ends of proxsuite (proxqp.dense.DenseBackend):
#   primal_dual : PrimalDualLDLT, LDLT of the (n + n_active) primal-dual KKT matrix, updated by
#                 rank-one insertions; about half the cost per iteration on the MPC QP
#   primal      : PrimalLDLT, LDLT of H + rho I + C_J' C_J / mu_in (n x n), re-formed when the
#                 active set or mu changes (what Automatic picks for this QP: n_in > n)
#   automatic   : proxsuite's choice
BACKENDS = ("primal_dual", "primal", "automatic")

@dataclass(frozen=True)
class SolveInfo:
    """Outcome of one QP solve.

    Attributes
    ----------
    ok : bool             the solver reported an optimal solution.
    status : str          solver-specific status text.
    iterations : int      solver iterations.
    time_s : float        wall time of update + solve, s.
    certified : bool      the returned point passed :class:`~mcttool.control.kernels.Certificate`
                          in the solver, at the tolerances ``certificate_tol`` of the solver.
    """

    ok: bool
    status: str
    iterations: int
    time_s: float
    certified: bool = False


class _DataBuffers:
    """One contiguous buffer ``data = [g | lb, l | ub, u]`` holding the per-sample QP data, so
    that a caller can write ``g, l, u`` in place (views ``g``, ``l``, ``u``; ``lo = [lb; l]``
    and ``hi = [ub; u]`` are the bounds of the rows ``[I; C]``) and call :meth:`solve`."""

    def _allocate(self, lb, ub):
        n, n_in = self.n, self.n_in
        self.data = np.zeros(3 * n + 2 * n_in)
        self.g = self.data[:n]
        self.lo = self.data[n:2 * n + n_in]
        self.hi = self.data[2 * n + n_in:]
        self.l, self.u = self.lo[n:], self.hi[n:]
        self.lo[:n] = lb
        self.hi[:n] = ub

    def update_solve(self, g, l, u) -> tuple[np.ndarray, np.ndarray, np.ndarray, SolveInfo]:
        """Solve for new ``g, l, u``; returns ``(v, z_in, z_box, info)``."""
        self.g[:] = g
        self.l[:] = l
        self.u[:] = u
        return self.solve()


def kkt_residuals(H, g, C, l, u, lb, ub, v, z_in, z_box) -> dict[str, float]:
    """Infinity-norm KKT residuals of a primal-dual pair.

    Sign convention (proxsuite's): a positive multiplier belongs to an active upper bound, a
    negative one to an active lower bound. Stationarity ``Hv + g + C'z_in + z_box = 0``.

    Returns
    -------
    dict with ``primal`` (bound violation), ``dual`` (stationarity), ``complementarity``
    (largest ``|multiplier * slack|`` with the multiplier's side), ``sign`` (largest multiplier
    on a bound that is inactive by more than 1e-6), all in the QP's (scaled) units.
    """
    Cv = C @ v
    primal = max(_viol(Cv, l, u), _viol(v, lb, ub))
    dual = float(np.max(np.abs(H @ v + g + C.T @ z_in + z_box)))
    comp = 0.0
    sign = 0.0
    for val, lo, hi, z in ((Cv, l, u, z_in), (v, lb, ub, z_box)):
        zp = np.maximum(z, 0.0)
        zm = np.maximum(-z, 0.0)
        fin_hi = hi < BIG
        fin_lo = lo > -BIG
        gap_hi = np.where(fin_hi, hi - val, np.inf)
        gap_lo = np.where(fin_lo, val - lo, np.inf)
        comp = max(comp, float(np.max(np.abs(zp * np.where(fin_hi, gap_hi, 0.0)), initial=0.0)),
                   float(np.max(np.abs(zm * np.where(fin_lo, gap_lo, 0.0)), initial=0.0)))
        # a multiplier on a side that is absent or clearly inactive has the wrong sign
        sign = max(sign, float(np.max(np.where(gap_hi > 1e-6, zp, 0.0), initial=0.0)),
                   float(np.max(np.where(gap_lo > 1e-6, zm, 0.0), initial=0.0)))
    return {"primal": primal, "dual": dual, "complementarity": comp, "sign": sign}


def _viol(val, lo, hi) -> float:
    return float(max(np.max(val - hi, initial=0.0), np.max(lo - val, initial=0.0), 0.0))


class ProxsuiteSolver(_DataBuffers):
    """Dense proxsuite QP, built once; per call only ``g, l, u`` are updated.

    The Ruiz preconditioner is computed once in ``init`` and kept (``update`` is called with
    ``update_preconditioner=False``, proxsuite's default): ``H`` and ``C`` never change.

    A SOLVED point is polished (the equality-constrained QP on its active set solved exactly,
    ``polish``; :class:`~mcttool.control.kernels.Polisher`) and certified (the compiled
    :class:`~mcttool.control.kernels.Certificate`, numpy reference :func:`certify`;
    deterministic) unless ``verify_gap`` is None; a solve that is not SOLVED or fails the certificate is repeated once
    by a robust fallback (PrimalLDLT back-end, no initial guess, proxsuite's duality-gap check)
    and counted in ``n_retries``. The per-sample data live in one buffer (``data``, see
    :class:`_DataBuffers`): ``solve()`` after writing ``g, l, u`` in place, or
    ``update_solve(g, l, u)``; ``info.certified`` says the point passed the certificate at
    ``certificate_tol = (verify_tol, verify_gap)``.

    Parameters
    ----------
    H, C, lb, ub : ndarray
        Fixed QP data.
    warm_start : str
        One of :data:`WARM_STARTS`.
    eps_abs : float
        Absolute stopping tolerance (scaled units). The depth rows carry multipliers ~1e3
        (the linear slack weight), so a primal violation of ``eps`` moves the objective by
        ~1e3 eps: 1e-9 is needed for objective agreement ~1e-6 (docs/performance.md, MPC).
    rho : float
        Proximal parameter; small values suit MPC (proxsuite's recommendation).
    max_iter : int
        proxsuite iteration limit.
    backend : str
        One of :data:`BACKENDS`.
    mu_in : float
        Initial (and default) inequality penalty ``mu_in`` of proxsuite's augmented Lagrangian
        (proxsuite's default 0.1); each solve starts from it.
    eps_primal_inf : float
        proxsuite's primal-infeasibility tolerance (its default 1e-4). The MPC QP is feasible
        by construction (soft depth bounds); at 1e-4 proxsuite declared it PRIMAL_INFEASIBLE
        21 times in the linear current-change scenario (cold start, primal-dual back-end),
        at 1e-9 never.
    eps_gap : float or None
        If set, proxsuite itself also requires ``|duality gap| <= eps_gap`` (absolute) before
        it reports SOLVED (``check_duality_gap``). With the primal-dual back-end that check
        makes the results depend on memory layout (two identical runs differ by ~1e-14), so
        it is off by default and the Python certificate does the job.
    verify_gap : float or None
        Certificate tolerance: the sum of |multiplier x bound gap| (which bounds the objective
        error) must be <= ``verify_gap * max(1, |J|)``; None switches the certificate off.
    verify_tol : float
        Certificate tolerance on primal violation, stationarity and multiplier sign (the
        MPC's ``kkt_tol``).
    polish : bool
        Replace a SOLVED point by the exact solution on its active set (multipliers above
        ``polish_threshold`` times the largest), if that passes the certificate; this makes the
        result exact to round-off and bit-reproducible.
    polish_threshold : float
        Relative multiplier size that counts a row as active for the polish.
    shift : callable, optional
        ``shift(v, z_in) -> (v, z_in)`` shifting a solution by one sample (for ``warm_shifted``).
    retry_cold : bool
        Use the fallback solve (counted in ``n_retries``) when a solve is not SOLVED or fails
        the certificate.
    settings : dict, optional
        Further ``proxqp.Settings`` attributes for the main solve (e.g.
        ``{"nb_iterative_refinement": 1}``), set after the ones above.
    """

    def __init__(self, H, C, lb, ub, *, warm_start="cold", eps_abs=1e-9, rho=1e-7,
                 max_iter=1000, backend="primal_dual", mu_in=1e-3, eps_gap=None,
                 eps_primal_inf=1e-9, verify_gap=1e-6, verify_tol=1e-6, polish=True,
                 polish_threshold=1e-9, shift=None, retry_cold=True, settings=None):
        from proxsuite import proxqp

        if warm_start not in WARM_STARTS:
            raise ValueError(f"warm_start {warm_start!r} is not one of {WARM_STARTS}")
        if backend not in BACKENDS:
            raise ValueError(f"backend {backend!r} is not one of {BACKENDS}")
        if warm_start == "warm_shifted" and shift is None:
            raise ValueError("warm_start 'warm_shifted' needs a shift function")
        if not (eps_abs > 0 and rho > 0 and mu_in > 0 and eps_primal_inf > 0
                and verify_tol > 0 and max_iter >= 1):
            raise ValueError(f"need eps_abs, rho, mu_in, eps_primal_inf, verify_tol > 0 and "
                             f"max_iter >= 1 (got {eps_abs}, {rho}, {mu_in}, {eps_primal_inf}, "
                             f"{verify_tol}, {max_iter})")
        for name, val in (("eps_gap", eps_gap), ("verify_gap", verify_gap)):
            if val is not None and not val > 0:
                raise ValueError(f"{name} = {val}; must be > 0 or None")
        self.name = f"proxsuite[{warm_start}]"
        self.retry_cold = retry_cold
        self.n_retries = 0
        self.warm_start = warm_start
        self.backend = backend
        self.verify_gap, self.verify_tol = verify_gap, verify_tol
        self.polish, self.polish_threshold = polish, polish_threshold
        self._shift = shift
        self.H, self.C, self.lb, self.ub = H, C, lb, ub
        n, n_in = H.shape[0], C.shape[0]
        self.n, self.n_in = n, n_in
        self._stacked = warm_start in ("warm", "warm_shifted")
        guess = {"cold": proxqp.InitialGuess.NO_INITIAL_GUESS,
                 "cold_previous": proxqp.InitialGuess.COLD_START_WITH_PREVIOUS_RESULT,
                 "previous": proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT,
                 "warm": proxqp.InitialGuess.WARM_START,
                 "warm_shifted": proxqp.InitialGuess.WARM_START}[warm_start]
        self._proxqp = proxqp
        self._solved = proxqp.PROXQP_SOLVED
        self.qp = self._make_qp(backend, guess, eps_abs, max_iter, mu_in, eps_gap,
                                eps_primal_inf)
        for key, value in (settings or {}).items():
            if not hasattr(self.qp.settings, key):
                raise ValueError(f"proxsuite has no setting {key!r}")
            setattr(self.qp.settings, key, value)
        self._allocate(lb, ub)
        # rows [I; C]: the variable boxes first, as in the data buffer (lo = [lb; l], ...);
        # multipliers z = [z_box; z_in] in that order everywhere in this class
        self._A_cert = np.vstack([np.eye(n), C])
        self._C_solver = self._A_cert if self._stacked else C
        self.cert = Certificate(H, C, self.g, self.lo, self.hi)
        self.certificate_tol = (verify_tol, verify_gap if verify_gap is not None else 1e-6)
        # the polished pair is written straight into the certificate's buffers
        self._polisher = Polisher(H, C, self.g, self.lo, self.hi, self.cert.v, self.cert.z,
                                  polish_threshold)
        # the robust fallback, initialised at its first use
        self._fallback = self._make_qp("primal", proxqp.InitialGuess.NO_INITIAL_GUESS, eps_abs,
                                       max_iter, mu_in, 1e-7, eps_primal_inf, stacked=False)
        self._fallback_ready = False
        self._rho = rho
        self._mu_in = mu_in
        self._initialised = False
        self._x = np.zeros(n)
        self._z = np.zeros(n + n_in)

    def _make_qp(self, backend, guess, eps_abs, max_iter, mu_in, eps_gap, eps_primal_inf,
                 stacked=None):
        proxqp = self._proxqp
        stacked = self._stacked if stacked is None else stacked
        dense_backend = {"primal_dual": proxqp.dense.DenseBackend.PrimalDualLDLT,
                         "primal": proxqp.dense.DenseBackend.PrimalLDLT,
                         "automatic": proxqp.dense.DenseBackend.Automatic}[backend]
        dense_h = proxqp.dense.HessianType.Dense
        if stacked:
            qp = proxqp.dense.QP(self.n, 0, self.n_in + self.n, False, dense_h, dense_backend)
        else:
            qp = proxqp.dense.QP(self.n, 0, self.n_in, True, dense_h, dense_backend)
        s = qp.settings
        s.eps_abs = eps_abs
        s.eps_rel = 0.0
        s.max_iter = max_iter
        s.verbose = False
        s.initial_guess = guess
        s.default_mu_in = mu_in
        s.eps_primal_inf = eps_primal_inf
        s.check_duality_gap = eps_gap is not None
        if eps_gap is not None:
            s.eps_duality_gap_abs = eps_gap
            s.eps_duality_gap_rel = 0.0
        return qp

    def _bounds(self, l, u):
        # stacked rows [I; C]: the bounds are the buffer's lo, hi (l, u are views into them)
        return (self.lo, self.hi) if self._stacked else (l, u)

    def _solve_main(self, g, l, u):
        proxqp = self._proxqp
        l_s, u_s = self._bounds(l, u)
        if not self._initialised:
            if self._stacked:
                self.qp.init(self.H, g, None, None, self._C_solver, l_s, u_s, rho=self._rho,
                             mu_in=self._mu_in)
            else:
                self.qp.init(self.H, g, None, None, self._C_solver, l_s, u_s, self.lb, self.ub,
                             rho=self._rho, mu_in=self._mu_in)
            self._initialised = True
            if self.warm_start != "cold":
                # no previous result yet: the first solve starts from no initial guess
                guess = self.qp.settings.initial_guess
                self.qp.settings.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
                self.qp.solve()
                self.qp.settings.initial_guess = guess
                return self.qp.results
        else:
            self.qp.update(g=g, l=l_s, u=u_s)
        if self._stacked:
            x0, z0 = self._x, self._z
            if self.warm_start == "warm_shifted":
                x0, z0 = self._shift(x0, z0)
            self.qp.solve(x0, None, z0)
        else:
            self.qp.solve()
        return self.qp.results

    def _solve_fallback(self, g, l, u):
        # the iteration limit is the solver's as a whole (a limit set on ``qp`` holds here too)
        self._fallback.settings.max_iter = self.qp.settings.max_iter
        if not self._fallback_ready:
            self._fallback.init(self.H, g, None, None, self.C, l, u, self.lb, self.ub,
                                rho=self._rho, mu_in=self._mu_in)
            self._fallback_ready = True
        else:
            self._fallback.update(g=g, l=l, u=u)
        self._fallback.solve()
        return self._fallback.results

    def _certified(self, v, z) -> bool:
        self.cert.v[:] = v
        self.cert.z[:] = z
        return self.cert.check(*self.certificate_tol)

    def _accept(self, r):
        """``(ok, certified, v, z)`` of a proxsuite result (polished if ``polish``), with
        ``z = [z_box; z_in]``."""
        v = np.array(r.x)
        rz = np.asarray(r.z)
        n, n_in = self.n, self.n_in
        if self._stacked:
            z = np.array(rz[:n + n_in])
        else:                                       # proxsuite's order is [z_in; z_box]
            z = np.concatenate([rz[n_in:n_in + n], rz[:n_in]])
        ok = r.info.status == self._solved
        if ok and self.polish:
            # the exact solution on the active set z names (kernels.Polisher: a deterministic
            # function of the active set, where proxsuite's PrimalDualLDLT points differ by
            # ~1e-12 between instances), written into the certificate's buffers, checked there
            self._polisher.z[:] = z
            if self._polisher() and self.cert.check(*self.certificate_tol):
                return True, True, self.cert.v.copy(), self.cert.z.copy()
        if ok and self.verify_gap is not None:
            ok = self._certified(v, z)
            return ok, ok, v, z
        return ok, False, v, z

    def solve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, SolveInfo]:
        """Solve on the data in the buffers; returns ``(v, z_in, z_box, info)``."""
        t0 = time.perf_counter()
        g, l, u = self.g, self.l, self.u
        r = self._solve_main(g, l, u)
        iters = int(r.info.iter)
        ok, certified, v, z = self._accept(r)
        if not ok and self.retry_cold:
            # proxsuite can report false PRIMAL_INFEASIBLE, or SOLVED with a wrong active set;
            # one robust solve decides, and the retry is counted
            self.n_retries += 1
            r = self._solve_fallback(g, l, u)
            iters += int(r.info.iter)
            ok, certified, v, z = self._accept(r)
        dt = time.perf_counter() - t0
        self._x, self._z = v, z
        status = str(r.info.status).split(".")[-1]
        n = self.n
        return v, z[n:], z[:n], SolveInfo(bool(ok), status, iters, dt, certified)


def certify(H, A, g, lo, hi, v, z, *, tol=1e-6, gap_tol=1e-6) -> bool:
    """Optimality certificate of a primal-dual pair (proxsuite's signs) on stacked rows ``A``
    (any order, e.g. ``[C; I]`` with ``lo = [l; lb]``, ``hi = [u; ub]``, ``z = [z_in; z_box]``).

    True if the bound violation, the stationarity residual ``|Hv + g + A'z|`` and every
    multiplier on a side that is inactive by more than 1e-6 (or absent) are <= ``tol`` -- the
    conditions of :func:`kkt_residuals` -- and the sum of ``|multiplier x bound gap|`` over the
    present sides, which with stationarity bounds the objective error, is
    <= ``gap_tol * max(1, |J|)``. The numpy reference of the compiled
    :class:`~mcttool.control.kernels.Certificate`.
    """
    return accepted(certify_residuals(H, A, g, lo, hi, v, z), tol, gap_tol)


class OSQPSolver:
    """OSQP 1.x on the same QP (box bounds stacked into the constraint matrix), warm-started."""

    def __init__(self, H, C, lb, ub, *, eps=1e-7, polishing=True, max_iter=20000):
        import osqp
        from scipy import sparse

        self.name = "osqp"
        self.n, self.n_in = H.shape[0], C.shape[0]
        self.lb, self.ub = lb, ub
        self._solver = osqp.OSQP()
        A = sparse.csc_matrix(np.vstack([C, np.eye(self.n)]))
        self._A = A
        self._P = sparse.triu(sparse.csc_matrix(H), format="csc")
        self._settings = dict(eps_abs=eps, eps_rel=eps, polishing=polishing, verbose=False,
                              max_iter=max_iter, warm_starting=True)
        self._initialised = False

    def update_solve(self, g, l, u):
        """Solve for new ``g, l, u``; returns ``(v, z_in, z_box, info)``."""
        t0 = time.perf_counter()
        l_s = np.clip(np.concatenate([l, self.lb]), -np.inf, np.inf)
        u_s = np.concatenate([u, self.ub])
        l_s = np.where(l_s <= -BIG, -np.inf, l_s)
        u_s = np.where(u_s >= BIG, np.inf, u_s)
        if not self._initialised:
            self._solver.setup(self._P, g, self._A, l_s, u_s, **self._settings)
            self._initialised = True
        else:
            self._solver.update(q=g, l=l_s, u=u_s)
        res = self._solver.solve()
        dt = time.perf_counter() - t0
        status = str(res.info.status)
        ok = res.info.status_val == 1  # OSQP_SOLVED
        y = np.asarray(res.y)
        return (np.asarray(res.x).copy(), y[:self.n_in].copy(), y[self.n_in:].copy(),
                SolveInfo(ok, status, int(res.info.iter), dt))


class DaqpSolver(_DataBuffers):
    """DAQP dual active-set solver.

    By default one persistent ``daqp.Model`` workspace is set up at the first call (``H`` and
    ``C`` factored once) on the data buffer (:class:`_DataBuffers`; DAQP keeps pointers into
    it), and only ``f`` and the bounds are refreshed per step; DAQP then starts from the
    previous working set. ``persistent=False`` calls ``daqp.solve`` every step (a new
    workspace and factorisation each time), warm-started from the previous active set if
    ``warm``. DAQP's multipliers come in the buffer's row order ``[box; C]``.
    """

    def __init__(self, H, C, lb, ub, *, warm=True, persistent=True):
        import daqp  # (fail at construction, not at the first solve)

        self._daqp = daqp
        self.H = np.ascontiguousarray(H)
        self.C = np.ascontiguousarray(C)
        self.n, self.n_in = H.shape[0], C.shape[0]
        self.lb, self.ub = lb, ub
        self.n_retries = 0
        self._allocate(lb, ub)
        self._warm = warm
        self._persistent = persistent and hasattr(daqp, "Model")   # daqp >= 0.7
        self.name = "daqp" if self._persistent else "daqp[solve]"
        self._model = None
        self._sense = np.zeros(self.n + self.n_in, dtype=np.int32)

    def solve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, SolveInfo]:
        """Solve on the data in the buffers; returns ``(v, z_in, z_box, info)``."""
        t0 = time.perf_counter()
        if self._persistent:
            if self._model is None:
                self._model = self._daqp.Model()
                self._model.setup(self.H, self.g, self.C, self.hi, self.lo, self._sense.copy())
            else:
                self._model.update(f=self.g, bupper=self.hi, blower=self.lo)
            x, _, flag, info = self._model.solve()
        else:
            sense = self._sense.copy() if self._warm else np.zeros_like(self._sense)
            x, _, flag, info = self._daqp.solve(self.H, self.g, self.C, self.hi, self.lo, sense)
        dt = time.perf_counter() - t0
        lam = info["lam"]
        if self._warm and not self._persistent:
            self._sense = np.where(np.abs(lam) > 0, 1, 0).astype(np.int32)
        n = self.n
        return x, lam[n:], lam[:n], SolveInfo(flag == 1, f"exitflag {flag}",
                                              int(info.get("iterations", -1)), dt)


class QuadprogSolver:
    """Goldfarb-Idnani (quadprog), cold every call: the tight reference solution."""

    def __init__(self, H, C, lb, ub):
        import scipy.linalg

        self.name = "quadprog"
        self.n, self.n_in = H.shape[0], C.shape[0]
        self.H, self.C, self.lb, self.ub = H, C, lb, ub
        R = scipy.linalg.cholesky(H, lower=False)     # H = R'R
        self._Rinv = scipy.linalg.solve_triangular(R, np.eye(self.n), lower=False)
        self._rows = np.vstack([C, np.eye(self.n)])

    def update_solve(self, g, l, u):
        """Solve for new ``g, l, u``; returns ``(v, z_in, z_box, info)``."""
        import quadprog

        t0 = time.perf_counter()
        lo = np.concatenate([l, self.lb])
        hi = np.concatenate([u, self.ub])
        has_hi = hi < BIG
        has_lo = lo > -BIG
        # quadprog wants C'x >= b: upper rows negated.
        Cq = np.vstack([-self._rows[has_hi], self._rows[has_lo]]).T
        bq = np.concatenate([-hi[has_hi], lo[has_lo]])
        try:
            x, _, _, it, lag, _ = quadprog.solve_qp(self._Rinv, -g, Cq, bq, 0, factorized=True)
            ok, status = True, "solved"
        except ValueError as exc:  # quadprog raises on infeasibility
            return (np.full(self.n, np.nan), np.full(self.n_in, np.nan), np.full(self.n, np.nan),
                    SolveInfo(False, str(exc), 0, time.perf_counter() - t0))
        dt = time.perf_counter() - t0
        z = np.zeros(self.n_in + self.n)
        n_hi = int(has_hi.sum())
        z[np.flatnonzero(has_hi)] += lag[:n_hi]
        z[np.flatnonzero(has_lo)] -= lag[n_hi:]
        return (np.asarray(x), z[:self.n_in], z[self.n_in:],
                SolveInfo(ok, status, int(it[0]), dt))


def make_solver(name: str, H, C, lb, ub, **kwargs):
    """Return a back-end by name: ``proxsuite``, ``osqp``, ``daqp`` or ``quadprog``."""
    table = {"proxsuite": ProxsuiteSolver, "osqp": OSQPSolver, "daqp": DaqpSolver,
             "quadprog": QuadprogSolver}
    if name not in table:
        raise ValueError(f"QP solver {name!r} is not one of {sorted(table)}")
    return table[name](H, C, lb, ub, **kwargs)
