"""QP solver back-ends for the condensed MPC QP, and the checks that keep them honest.

Every back-end solves the same problem

    min 1/2 v'Hv + g'v   s.t.   l <= C v <= u,   lb <= v <= ub

with ``H, C, lb, ub`` fixed at construction and ``g, l, u`` given per call (``update_solve``).
Bounds of magnitude >= 1e19 mean "none".

* :class:`ProxsuiteSolver` -- ``proxsuite.proxqp.dense``, built once, updated per step, with an
  explicit warm-start choice (see ``WARM_STARTS``).
* :class:`OSQPSolver` -- OSQP 1.x, built once, ``update(q, l, u)`` per step, warm-started.
* :class:`DaqpSolver` -- DAQP (dual active set), warm-started from the previous active set.
* :class:`QuadprogSolver` -- Goldfarb-Idnani dual active set, cold; the tight reference.

:func:`kkt_residuals` checks a primal-dual pair against the optimality conditions, solver-free.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

BIG = 1.0e19

# Warm starts of ProxsuiteSolver: name -> (proxsuite InitialGuess, bounds stacked into C?).
#   cold             : NO_INITIAL_GUESS, native box bounds
#   previous         : WARM_START_WITH_PREVIOUS_RESULT, native box bounds (the STACK.md pitfall)
#   warm             : WARM_START with the previous (x, z) passed explicitly, box stacked into C
#   warm_shifted     : as "warm" but with the previous solution shifted by one sample
WARM_STARTS = ("cold", "previous", "warm", "warm_shifted")


@dataclass(frozen=True)
class SolveInfo:
    """Outcome of one QP solve.

    Attributes
    ----------
    ok : bool             the solver reported an optimal solution.
    status : str          solver-specific status text.
    iterations : int      solver iterations.
    time_s : float        wall time of update + solve, s.
    """

    ok: bool
    status: str
    iterations: int
    time_s: float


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


class ProxsuiteSolver:
    """Dense proxsuite QP, built once; per call only ``g, l, u`` are updated.

    Parameters
    ----------
    H, C, lb, ub : ndarray
        Fixed QP data.
    warm_start : str
        One of :data:`WARM_STARTS`.
    eps_abs : float
        Absolute stopping tolerance (scaled units).
    rho : float
        Proximal parameter; small values suit MPC (proxsuite's recommendation).
    shift : callable, optional
        ``shift(v, z_in) -> (v, z_in)`` shifting a solution by one sample (for ``warm_shifted``).
    retry_cold : bool
        If a warm-started solve does not report SOLVED, solve once more from no initial guess
        (counted in ``n_retries``).
    """

    def __init__(self, H, C, lb, ub, *, warm_start="warm", eps_abs=1e-9, rho=1e-7,
                 max_iter=1000, shift=None, retry_cold=True):
        from proxsuite import proxqp

        if warm_start not in WARM_STARTS:
            raise ValueError(f"warm_start {warm_start!r} is not one of {WARM_STARTS}")
        if warm_start == "warm_shifted" and shift is None:
            raise ValueError("warm_start 'warm_shifted' needs a shift function")
        self.name = f"proxsuite[{warm_start}]"
        self.retry_cold = retry_cold
        self.n_retries = 0
        self.warm_start = warm_start
        self._shift = shift
        self.H, self.C, self.lb, self.ub = H, C, lb, ub
        n, n_in = H.shape[0], C.shape[0]
        self.n, self.n_in = n, n_in
        self._stacked = warm_start in ("warm", "warm_shifted")
        guess = {"cold": proxqp.InitialGuess.NO_INITIAL_GUESS,
                 "previous": proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT,
                 "warm": proxqp.InitialGuess.WARM_START,
                 "warm_shifted": proxqp.InitialGuess.WARM_START}[warm_start]
        if self._stacked:
            self._C_solver = np.vstack([C, np.eye(n)])
            self.qp = proxqp.dense.QP(n, 0, n_in + n, False)
        else:
            self._C_solver = C
            self.qp = proxqp.dense.QP(n, 0, n_in, True)
        s = self.qp.settings
        s.eps_abs = eps_abs
        s.eps_rel = 0.0
        s.max_iter = max_iter
        s.verbose = False
        s.initial_guess = guess
        self._rho = rho
        self._initialised = False
        self._x = np.zeros(n)
        self._z = np.zeros(n_in + n if self._stacked else n_in)

    def _bounds(self, l, u):
        if self._stacked:
            return np.concatenate([l, self.lb]), np.concatenate([u, self.ub])
        return l, u

    def update_solve(self, g, l, u) -> tuple[np.ndarray, np.ndarray, np.ndarray, SolveInfo]:
        """Solve for new ``g, l, u``; returns ``(v, z_in, z_box, info)``."""
        from proxsuite import proxqp

        t0 = time.perf_counter()
        l_s, u_s = self._bounds(l, u)
        if not self._initialised:
            if self._stacked:
                self.qp.init(self.H, g, None, None, self._C_solver, l_s, u_s, rho=self._rho)
            else:
                self.qp.init(self.H, g, None, None, self._C_solver, l_s, u_s, self.lb, self.ub,
                             rho=self._rho)
            self._initialised = True
            first = True
        else:
            self.qp.update(g=g, l=l_s, u=u_s)
            first = False
        if self._stacked and not first:
            x0, z0 = self._x, self._z
            if self.warm_start == "warm_shifted":
                x0, z0 = self._shift(x0, z0)
            self.qp.solve(x0, None, z0)
        else:
            self.qp.solve()
        if self.retry_cold and self.qp.results.info.status != proxqp.PROXQP_SOLVED:
            # a warm start can mislead proxsuite (seen: false PRIMAL_INFEASIBLE on feasible QPs);
            # one cold solve decides, and the retry is counted
            self.n_retries += 1
            guess = self.qp.settings.initial_guess
            self.qp.settings.initial_guess = proxqp.InitialGuess.NO_INITIAL_GUESS
            self.qp.solve()
            self.qp.settings.initial_guess = guess
        dt = time.perf_counter() - t0
        r = self.qp.results
        self._x = np.array(r.x)
        self._z = np.array(r.z)
        z_in = self._z[:self.n_in]
        z_box = self._z[self.n_in:self.n_in + self.n]
        status = r.info.status
        ok = status == proxqp.PROXQP_SOLVED
        return self._x.copy(), z_in.copy(), z_box.copy(), SolveInfo(ok, str(status).split(".")[-1],
                                                                  int(r.info.iter), dt)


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


class DaqpSolver:
    """DAQP dual active-set solver, warm-started with the previous active set."""

    def __init__(self, H, C, lb, ub, *, warm=True):
        import daqp  # noqa: F401 (fail at construction, not at the first solve)

        self.name = "daqp"
        self.H = np.ascontiguousarray(H)
        self.C = np.ascontiguousarray(C)
        self.n, self.n_in = H.shape[0], C.shape[0]
        self.lb, self.ub = lb, ub
        self._warm = warm
        self._sense = np.zeros(self.n + self.n_in, dtype=np.int32)

    def update_solve(self, g, l, u):
        """Solve for new ``g, l, u``; returns ``(v, z_in, z_box, info)``."""
        import daqp

        t0 = time.perf_counter()
        bu = np.concatenate([self.ub, u])
        bl = np.concatenate([self.lb, l])
        sense = self._sense.copy() if self._warm else np.zeros_like(self._sense)
        x, _, flag, info = daqp.solve(self.H, g, self.C, bu, bl, sense)
        dt = time.perf_counter() - t0
        lam = np.asarray(info["lam"])
        if self._warm:
            self._sense = np.where(np.abs(lam) > 0, 1, 0).astype(np.int32)
        ok = flag == 1
        return (np.asarray(x).copy(), lam[self.n:].copy(), lam[:self.n].copy(),
                SolveInfo(ok, f"exitflag {flag}", int(info.get("iterations", -1)), dt))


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
