"""The compiled per-sample kernels of the MPC give the numbers of their numpy twins and of the
condensed QP's own ``vectors``; the certificate accepts exact solutions and rejects wrong ones
(wrong sign, not stationary, infeasible, NaN); the compiled polish gives quadprog's solution
from its active set, as its numpy twin does, and refuses dependent rows; a step with the numpy twins gives the inputs of a
step with the compiled kernels."""

import numpy as np
import pytest

from mcttool.control import kernels
from mcttool.control.kernels import (Certificate, Polisher, QPDataKernel, StepKernels,
                                     accepted, certify_residuals, native_library)
from mcttool.control.mpc import MPCSettings, TrackingMPC
from mcttool.control.qp_solvers import QuadprogSolver

needs_cc = pytest.mark.skipif(native_library() is None, reason="no C compiler")


def make_mpc(model, sysd, **kw):
    return TrackingMPC(sysd, MPCSettings(u_eq=tuple(model.u_eq), x_eq=tuple(model.x_eq),
                                         **kw)).setup()


def numpy_twin(obj):
    """The same kernel object switched to its numpy path."""
    obj._lib = None
    if isinstance(obj, Certificate):
        obj._A = np.vstack([np.eye(obj.n), obj.C])
    return obj


@needs_cc
def test_prepare_and_qp_data_match_numpy_and_condensed_vectors(model, sysd):
    mpc = make_mpc(model, sysd)
    qp, rng = mpc.qp, np.random.default_rng(3)
    args = (mpc.nx, 3, mpc.settings.N, mpc.x_eq, mpc.u_eq, mpc._sx, mpc._su, mpc.z_eq,
            mpc._sz, mpc._move_to_input, mpc.limits.u_min, mpc.limits.u_max)
    fast, slow = StepKernels(*args), numpy_twin(StepKernels(*args))
    bufs = [(np.zeros(qp.n), np.zeros(qp.n_in), np.zeros(qp.n_in)) for _ in range(2)]
    data_fast = QPDataKernel(qp, fast.p, *bufs[0])
    data_slow = numpy_twin(QPDataKernel(qp, slow.p, *bufs[1]))
    for trial in range(20):
        x = mpc.x_eq + mpc._sx * rng.standard_normal(mpc.nx)
        u = mpc.u_eq + 0.1 * mpc._su * rng.standard_normal(3)
        w = 0.01 * mpc._sx * rng.standard_normal(mpc.nx)
        target = 50.0 + 10.0 * rng.standard_normal(mpc.settings.N)
        step = None if trial % 4 == 0 else 0.1
        for k in (fast, slow):
            k.x[:], k.u[:], k.w[:], k.target[:] = x, u, w, target
        r_fast = fast.prepare(49.0, step, 0.3)
        r_slow = slow.prepare(49.0, step, 0.3)
        assert r_fast == r_slow
        np.testing.assert_array_equal(fast.ref, slow.ref)
        np.testing.assert_array_equal(fast.p, slow.p)
        if step is not None:                 # the rate limit holds from r_now on
            assert np.all(np.abs(np.diff(np.r_[49.0, fast.ref])) <= step + 1e-12)
        data_fast()
        data_slow()
        for a, b in zip(bufs[0], bufs[1]):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    # NaN anywhere: refused, nothing shaped
    fast.x[0] = np.nan
    assert fast.prepare(49.0, 0.1, 0.0) is None


def _certificate_pairs(model, sysd):
    mpc = make_mpc(model, sysd, z_min=46.0, depth_rate_max=None)
    qp = mpc.qp
    ref = QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub)
    x, u = model.x_eq.copy(), model.u_eq.copy()
    out = []
    for k in range(30):
        g, l, uu = mpc.qp_vectors(x, u, 40.0 if k > 2 else 50.0)
        v, z_in, z_box, _ = ref.update_solve(g, l, uu)
        out.append((g, np.r_[qp.lb, l], np.r_[qp.ub, uu], v, np.r_[z_box, z_in]))
        u = mpc.make_step(x, u, 40.0)
        x = sysd.A @ (x - model.x_eq) + sysd.B @ (u - model.u_eq) + model.x_eq
    return qp, out


@needs_cc
def test_certificate_compiled_equals_numpy_and_rejects_wrong_points(model, sysd):
    qp, pairs = _certificate_pairs(model, sysd)
    g, lo, hi = np.zeros(qp.n), np.zeros(qp.n + qp.n_in), np.zeros(qp.n + qp.n_in)
    fast = Certificate(qp.H, qp.C, g, lo, hi)
    slow = numpy_twin(Certificate(qp.H, qp.C, g, lo, hi))
    n_active = 0

    def both(v, z):
        verdict = []
        for c in (fast, slow):
            c.v[:], c.z[:] = v, z
            verdict.append(c.check(1e-6, 1e-6))
        # equal up to round-off (the residuals are judged against 1e-6)
        np.testing.assert_allclose(fast.residuals, slow.residuals, rtol=1e-9, atol=1e-10)
        assert verdict[0] == verdict[1]
        return verdict[0]

    for gk, lok, hik, v, z in pairs:
        g[:], lo[:], hi[:] = gk, lok, hik
        assert both(v, z)
        k = int(np.argmax(np.abs(z)))
        if abs(z[k]) > 1e-3:
            n_active += 1
            z_bad = z.copy()
            z_bad[k] = -z_bad[k]                 # wrong sign on an active side
            assert not both(v, z_bad)
        assert not both(v + 1e-4, z)             # not stationary
        v_out = v.copy()
        v_out[0] = hi[0] + 1e-3                  # outside a move box
        assert not both(v_out, z)
        v_nan = v.copy()
        v_nan[3] = np.nan
        assert not both(v_nan, z)
    assert n_active > 3


@needs_cc
def test_polish_from_the_active_set_gives_the_exact_solution(model, sysd):
    """Given only quadprog's active set (the signs of its multipliers, perturbed in size), the
    compiled polish and its numpy twin return quadprog's solution and multipliers, which pass
    the certificate; a row given twice (dependent active rows) is refused."""
    qp, pairs = _certificate_pairs(model, sysd)
    n, m = qp.n, qp.n_in
    g, lo, hi = np.zeros(n), np.zeros(n + m), np.zeros(n + m)
    bufs = [(np.zeros(n), np.zeros(n + m)) for _ in range(2)]
    fast = Polisher(qp.H, qp.C, g, lo, hi, *bufs[0], 1e-9)
    slow = numpy_twin(Polisher(qp.H, qp.C, g, lo, hi, *bufs[1], 1e-9))
    cert = Certificate(qp.H, qp.C, g, lo, hi)
    rng = np.random.default_rng(5)
    n_active = 0
    for gk, lok, hik, v, z in pairs:
        g[:], lo[:], hi[:] = gk, lok, hik
        z_guess = z * rng.uniform(0.5, 2.0, z.size)     # only the active set and signs
        for p in (fast, slow):
            p.z[:] = z_guess
            assert p()
            np.testing.assert_allclose(p.v_out, v, rtol=0, atol=1e-9)
            np.testing.assert_allclose(p.z_out, z, rtol=1e-7, atol=1e-7 * max(1, abs(z).max()))
        np.testing.assert_allclose(bufs[0][0], bufs[1][0], rtol=0, atol=1e-10)
        cert.v[:], cert.z[:] = bufs[0]
        assert cert.check(1e-6, 1e-6)
        n_active += int(np.sum(np.abs(z) > 1e-9))
    assert n_active > 30
    # two bounds of the same variable active at once: S is singular
    H2 = np.eye(2)
    C2 = np.array([[1.0, 0.0]])
    g2, lo2, hi2 = np.zeros(2), np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    for lib in (True, False):
        p = Polisher(H2, C2, g2, lo2, hi2, np.zeros(2), np.zeros(3), 1e-9)
        if not lib:
            numpy_twin(p)
        p.z[:] = [1.0, 0.0, 1.0]                  # box row 0 and C's row (the same row)
        assert not p()


def test_certificate_agrees_with_the_generic_stacked_form(model, sysd):
    """The structured certificate (rows [I; C]) and the generic one (any stacking) agree."""
    qp, pairs = _certificate_pairs(model, sysd)
    A = np.vstack([np.eye(qp.n), qp.C])
    for g, lo, hi, v, z in pairs[::5]:
        res = certify_residuals(qp.H, A, g, lo, hi, v, z)
        perm = np.r_[np.arange(qp.n, qp.n + qp.n_in), np.arange(qp.n)]   # [C; I]
        res2 = certify_residuals(qp.H, A[perm], g, lo[perm], hi[perm], v, z[perm])
        np.testing.assert_allclose(res, res2, rtol=1e-12, atol=1e-14)
        assert accepted(res, 1e-6, 1e-6)


@needs_cc
def test_make_step_with_numpy_kernels_gives_the_same_inputs(model, sysd, monkeypatch):
    def run(mpc):
        x, u, U = model.x_eq.copy(), model.u_eq.copy(), []
        for k in range(40):
            u = mpc.make_step(x, u, 40.0 if k > 2 else 50.0)
            U.append(u)
            x = sysd.A @ (x - model.x_eq) + sysd.B @ (u - model.u_eq) + model.x_eq
        return np.array(U)

    for solver in ("proxsuite", "daqp"):
        if solver == "daqp":
            pytest.importorskip("daqp")
        U_fast = run(make_mpc(model, sysd, z_min=46.0, solver=solver))
        monkeypatch.setattr(kernels, "native_library", lambda: None)
        U_slow = run(make_mpc(model, sysd, z_min=46.0, solver=solver))
        monkeypatch.undo()
        scale = np.array([1.0, 1.0, abs(model.u_eq[2])])
        assert np.max(np.abs(U_fast - U_slow) / scale) < 1e-9
