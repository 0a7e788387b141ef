"""The proxsuite settings chosen for speed (issue 5) still give exact answers: on a recorded
closed-loop QP sequence with the soft depth bound active, every solution passes the MPC's KKT
acceptance test and matches quadprog's objective; the settings are really applied; the result
is bit-reproducible."""

import numpy as np
import pytest

from mcttool.control.linear_plant import LinearPlant
from mcttool.control.mpc import MPCSettings, TrackingMPC
from mcttool.control.qp_solvers import (BACKENDS, WARM_STARTS, ProxsuiteSolver, QuadprogSolver,
                                        certify, kkt_residuals)

pytest.importorskip("quadprog")  # the tight reference solver (dev dependency)

TS = 2.0


def make_mpc(model, sysd, **kw):
    return TrackingMPC(sysd, MPCSettings(u_eq=tuple(model.u_eq), x_eq=tuple(model.x_eq),
                                         **kw)).setup()


@pytest.fixture(scope="module")
def recorded(model, sysd):
    """QPs ``(g, l, u)`` of a closed loop: step 50 -> 40 m against a soft bound at 46 m, then a
    current change (the case that made proxsuite report false infeasibility). The reference is
    not rate-limited here, so the recorded QPs are exactly the ones make_step solves."""
    mpc = make_mpc(model, sysd, z_min=46.0, depth_rate_max=None)
    plant = LinearPlant.from_model(model)
    x, u = model.x_eq.copy(), model.u_eq.copy()
    e_hi = np.array(model.e_eq, dtype=float).copy()
    e_hi[0] *= 1.15
    seq = []
    for k in range(150):
        t = TS * (k + 1 + np.arange(mpc.settings.N))
        ref = np.where(t > 20, 40.0, 50.0)
        seq.append(mpc.qp_vectors(x, u, ref))
        u = mpc.make_step(x, u, ref)
        x = plant.step(x, u, model.e_eq if k < 90 else e_hi, TS)
    assert mpc.n_failures == 0
    return mpc, seq


def _replay(mpc, seq, solver):
    qp = mpc.qp
    ref = QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub)
    out, n_active = [], 0
    for g, l, u in seq:
        v, zi, zb, info = solver.update_solve(g, l, u)
        v_ref, *_ = ref.update_solve(g, l, u)
        assert info.ok, info
        kkt = kkt_residuals(qp.H, g, qp.C, l, u, qp.lb, qp.ub, v, zi, zb)
        tol = mpc.settings.kkt_tol
        assert max(kkt["primal"], kkt["dual"], kkt["sign"]) <= tol, kkt
        A = np.vstack([qp.C, np.eye(qp.n)])     # the MPC's acceptance test
        assert certify(qp.H, A, g, np.r_[l, qp.lb], np.r_[u, qp.ub], v, np.r_[zi, zb],
                       tol=tol, gap_tol=tol)
        J, J_ref = qp.objective(v, g), qp.objective(v_ref, g)
        assert abs(J - J_ref) <= 1e-6 * max(1.0, abs(J_ref)), (J, J_ref)
        assert np.max(np.abs(v - v_ref)) < 1e-5
        n_active += bool(np.any(np.abs(zi[3 * mpc.settings.Nc:]) > 1e-8))
        out.append(v)
    assert n_active > 10                    # the depth constraints were really active
    return np.array(out)


def test_default_settings_are_applied(model, sysd):
    from proxsuite import proxqp

    mpc = make_mpc(model, sysd)
    s = mpc.settings
    assert (s.warm_start, s.qp_backend, s.mu_in, s.eps_abs, s.verify_gap) == \
        ("cold", "primal_dual", 1e-3, 1e-9, 1e-6)
    solver = mpc.solver
    assert isinstance(solver, ProxsuiteSolver) and solver.backend == "primal_dual"
    assert (solver.verify_gap, solver.verify_tol) == (s.verify_gap, s.kkt_tol)
    ps = solver.qp.settings
    assert ps.initial_guess == proxqp.InitialGuess.NO_INITIAL_GUESS
    assert not ps.check_duality_gap        # not bit-reproducible with PrimalDualLDLT
    assert ps.eps_rel == 0.0
    assert ps.default_mu_in == pytest.approx(1e-3)
    assert ps.eps_primal_inf == pytest.approx(1e-9)
    assert ps.eps_abs == pytest.approx(1e-9)
    assert not solver._stacked             # native box bounds


def test_default_proxsuite_is_exact_on_recorded_sequence(recorded):
    mpc, seq = recorded
    qp, s = mpc.qp, mpc.settings
    solver = ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub, warm_start=s.warm_start,
                             eps_abs=s.eps_abs, rho=s.rho, max_iter=s.max_iter,
                             backend=s.qp_backend, mu_in=s.mu_in, verify_gap=s.verify_gap,
                             verify_tol=s.kkt_tol)
    _replay(mpc, seq, solver)
    assert solver.n_retries <= 2           # the fallback is rare (0 of 600 in the benchmark)


def test_certificate_rejects_wrong_points_and_fallback_repairs_them(recorded):
    mpc, seq = recorded
    qp = mpc.qp
    n = qp.n
    A = np.vstack([qp.C, np.eye(n)])
    ref = QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub)
    n_checked = 0
    for g, l, u in seq[::10]:
        v, zi, zb, _ = ref.update_solve(g, l, u)
        lo, hi, z = np.concatenate([l, qp.lb]), np.concatenate([u, qp.ub]), np.r_[zi, zb]
        assert certify(qp.H, A, g, lo, hi, v, z)
        k = int(np.argmax(np.abs(z)))
        if abs(z[k]) > 1e-3:               # an active constraint: flip its multiplier's sign
            z_bad = z.copy()
            z_bad[k] = -z_bad[k]
            assert not certify(qp.H, A, g, lo, hi, v, z_bad)
            n_checked += 1
        assert not certify(qp.H, A, g, lo, hi, v + 1e-4, z)      # not stationary
        assert not certify(qp.H, A, g, lo, hi, v, np.zeros_like(z)) or np.all(z == 0)
    assert n_checked > 3

    class Wrong(ProxsuiteSolver):
        """Main solve replaced by a SOLVED but wrong point (zero multipliers)."""

        def _solve_main(self, g, l, u):
            r = super()._solve_main(g, l, u)
            r.z = np.zeros_like(np.array(r.z))
            return r

    solver = Wrong(qp.H, qp.C, qp.lb, qp.ub)
    for g, l, u in seq[:40]:
        v, zi, zb, info = solver.update_solve(g, l, u)
        v_ref, *_ = ref.update_solve(g, l, u)
        assert info.ok
        assert qp.objective(v, g) == pytest.approx(qp.objective(v_ref, g), rel=1e-6, abs=1e-6)
    assert solver.n_retries > 0


@pytest.mark.parametrize("warm_start", ["cold_previous", "warm"])
def test_warm_variants_are_exact_behind_the_certificate(recorded, warm_start):
    """Every warm start, with the default polish + certificate (verify_gap) and fallback,
    gives quadprog's solutions (the certificate's gap bound is the check, not proxsuite's)."""
    mpc, seq = recorded
    qp = mpc.qp
    solver = ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub, warm_start=warm_start,
                             shift=mpc.shift_solution)
    _replay(mpc, seq, solver)


def test_default_solver_is_bit_reproducible(recorded):
    mpc, seq = recorded
    qp = mpc.qp
    runs = []
    for _ in range(2):
        solver = ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub)
        runs.append(np.array([solver.update_solve(g, l, u)[0] for g, l, u in seq[:60]]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_bad_solver_settings_rejected(recorded):
    mpc, _ = recorded
    qp = mpc.qp
    assert "cold" in WARM_STARTS and "primal_dual" in BACKENDS
    for kw, match in ((dict(backend="sparse"), "backend"), (dict(eps_gap=0.0), "eps_gap"),
                      (dict(mu_in=-1.0), "mu_in"), (dict(warm_start="hot"), "warm_start")):
        with pytest.raises(ValueError, match=match):
            ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub, **kw)
    with pytest.raises(ValueError, match="backend"):
        make_mpc_bad = TrackingMPC(mpc.model, MPCSettings(u_eq=tuple(mpc.u_eq),
                                                          qp_backend="sparse"))
        make_mpc_bad.setup()
