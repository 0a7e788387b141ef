"""Tracking MPC: the condensed QP against a direct evaluation of paper eq. (22), proxsuite against
a tight active-set reference (quadprog) with KKT checks, constraints in closed loop, fallback."""

import numpy as np
import pytest

from mcttool.control.linear_plant import LinearPlant
from mcttool.control.mpc import MPCSettings, TrackingMPC
from mcttool.control.qp_solvers import QuadprogSolver, kkt_residuals
from mcttool.sim.metrics import count_violations

pytest.importorskip("quadprog")  # the tight reference solver (dev dependency)

TS = 2.0


def make_mpc(model, sysd, **kw):
    s = MPCSettings(u_eq=tuple(model.u_eq), x_eq=tuple(model.x_eq), **kw)
    return TrackingMPC(sysd, s).setup()


def direct_cost(mpc, v, x0, u_prev, ref):
    """Paper eq. (22) (scaled units) evaluated by simulating the model move by move."""
    s, qp = mpc.settings, mpc.qp
    sx, su, sz = mpc._sx, mpc._su, mpc._sz
    ms = mpc._move_si
    A, B = mpc.A, mpc.B
    x = x0 - mpc.x_eq
    u = u_prev - mpc.u_eq
    moves = v[:-1].reshape(s.Nc, 3) * ms
    q_stage, q_term, r_delta, r_input = mpc._weights()
    p = qp.pack(x / sx, u / su, np.zeros(mpc.nx), (ref - mpc.z_eq) / sz, 0.0)
    J = 0.5 * np.sum(r_delta * (moves / ms) ** 2) + 0.5 * s.slack_quadratic * v[-1] ** 2 \
        + s.slack_linear * v[-1]
    for i in range(1, s.N + 1):
        if i - 1 < s.Nc:
            u = u + moves[i - 1]
            J += 0.5 * np.sum(r_input * (u / su) ** 2)   # R on the inputs over the control horizon
        x = A @ x + B @ u
        xs = qp.Xs @ p if i == s.N else None
        if i < s.N:
            # stage target: steady state for r_i (only z is weighted by default)
            pi = qp.pack(x / sx * 0, u / su * 0, np.zeros(mpc.nx),
                         np.full(s.N, (ref[i - 1] - mpc.z_eq) / sz), 0.0)
            xs = qp.Xs @ pi
        q = q_term if i == s.N else q_stage
        J += 0.5 * np.sum(q * (x / sx - xs) ** 2)
    return J


def test_condensed_qp_matches_direct_evaluation_of_eq22(model, sysd):
    mpc = make_mpc(model, sysd)
    rng = np.random.default_rng(1)
    x0 = model.x_eq + 0.1 * mpc._sx * rng.standard_normal(mpc.nx)
    u_prev = model.u_eq + np.array([0.01, -0.02, 5e3])
    ref = np.linspace(50.0, 45.0, mpc.settings.N)
    g, _, _ = mpc.qp_vectors(x0, u_prev, ref)
    v0 = np.zeros(mpc.qp.n)
    J0 = direct_cost(mpc, v0, x0, u_prev, ref)
    for _ in range(3):
        v = rng.uniform(-1, 1, mpc.qp.n)
        v[-1] = abs(v[-1])
        dJ = direct_cost(mpc, v, x0, u_prev, ref) - J0
        assert mpc.qp.objective(v, g) == pytest.approx(dJ, rel=1e-8, abs=1e-8)


def test_depth_prediction_matches_simulation(model, sysd):
    mpc = make_mpc(model, sysd)
    rng = np.random.default_rng(2)
    x0 = model.x_eq + 0.05 * mpc._sx * rng.standard_normal(mpc.nx)
    u_prev = model.u_eq + np.array([0.02, 0.0, -1e4])
    p = mpc.qp_parameters(x0, u_prev, 50.0)
    v = rng.uniform(-1, 1, mpc.qp.n)
    z_pred = mpc.z_eq + mpc._sz * (mpc.qp.Ez @ v + mpc.qp.Fz @ p)
    x, u = x0 - mpc.x_eq, u_prev - mpc.u_eq
    moves = v[:-1].reshape(mpc.settings.Nc, 3) * mpc._move_si
    for i in range(mpc.settings.N):
        if i < mpc.settings.Nc:
            u = u + moves[i]
        x = mpc.A @ x + mpc.B @ u
        assert z_pred[i] == pytest.approx(mpc.z_eq + mpc.C[0] @ x, abs=1e-9)


def run_linear_loop(model, sysd, mpc, ref_fn, n, e_fn=None, plant=None, record=None):
    plant = plant or LinearPlant.from_model(model)
    x, u = model.x_eq.copy(), model.u_eq.copy()
    U, Z = [], []
    for k in range(n):
        ref = ref_fn(TS * (k + 1 + np.arange(mpc.settings.N)))
        if record is not None:
            record.append(mpc.qp_vectors(x, u, ref))
        u = mpc.make_step(x, u, ref)
        x = plant.step(x, u, model.e_eq if e_fn is None else e_fn(k * TS), TS)
        U.append(u)
        Z.append(x[9])
    return np.array(U), np.array(Z)


def test_proxsuite_solutions_match_quadprog_and_satisfy_kkt(model, sysd):
    mpc = make_mpc(model, sysd, z_min=46.0)       # reference 40 m: the soft bound binds
    seq = []
    run_linear_loop(model, sysd, mpc, lambda t: np.where(t > 20, 40.0, 50.0), 120, record=seq)
    ref = QuadprogSolver(mpc.qp.H, mpc.qp.C, mpc.qp.lb, mpc.qp.ub)
    check = make_mpc(model, sysd, z_min=46.0)
    n_active_output = 0
    for g, l, u in seq:
        v, zi, zb, info = check.solver.update_solve(g, l, u)
        v_ref, *_ = ref.update_solve(g, l, u)
        assert info.ok
        kkt = kkt_residuals(check.qp.H, g, check.qp.C, l, u, check.qp.lb, check.qp.ub, v, zi, zb)
        assert max(kkt.values()) < 1e-6, kkt
        assert np.max(np.abs(v - v_ref)) < 1e-5
        assert check.qp.objective(v, g) == pytest.approx(check.qp.objective(v_ref, g),
                                                         rel=1e-7, abs=1e-7)
        n_active_output += np.any(np.abs(zi[60:]) > 1e-8)
    assert n_active_output > 10          # the depth constraints were really active
    assert mpc.n_failures == 0


def test_closed_loop_respects_limits_and_tracks_without_offset(model, sysd):
    mpc = make_mpc(model, sysd)
    U, Z = run_linear_loop(model, sysd, mpc, lambda t: np.where(t > 20, 40.0, 50.0), 600)
    viol = count_violations(U, model.u_eq, mpc.limits)
    assert viol["total"] == 0, viol
    assert np.all(np.abs(np.diff(U[:, :2], axis=0)) <= 7.45e-4 * TS * (1 + 1e-6))
    assert np.all((U[:, :2] >= 0) & (U[:, :2] <= 1))
    assert abs(Z[-1] - 40.0) < 0.5
    assert mpc.n_failures == 0


def test_soft_depth_bound_holds_when_reference_is_outside(model, sysd):
    mpc = make_mpc(model, sysd, z_min=45.0)
    _, Z = run_linear_loop(model, sysd, mpc, lambda t: np.full_like(t, 40.0), 400)
    assert Z.min() > 45.0 - 0.5                  # soft: slack small, never the 40 m reference
    assert abs(Z[-1] - 45.0) < 0.5


def test_solver_failure_applies_shifted_plan_and_is_counted(model, sysd):
    mpc = make_mpc(model, sysd)
    x, u = model.x_eq.copy(), model.u_eq.copy()
    u1 = mpc.make_step(x, u, 40.0)
    plan = mpc._plan.copy()
    mpc.solver.qp.settings.max_iter = 1          # force the next solve to fail
    u2 = mpc.make_step(x, u1, 40.0)
    assert mpc.n_failures == 1 and mpc.last.fallback
    np.testing.assert_allclose(u2 - u1, plan[1] * mpc._su, rtol=1e-9, atol=1e-6)


def test_unconstrained_solution_is_the_least_squares_optimum(model, sysd):
    big = dict(z_min=-1e4, z_max=1e4)
    mpc = make_mpc(model, sysd, **big)
    x0 = model.x_eq.copy()
    x0[9] += 0.01
    u_prev = model.u_eq.copy()
    g, l, u = mpc.qp_vectors(x0, u_prev, 50.0)
    v, _, _, info = mpc.solver.update_solve(g, l, u)
    assert info.ok
    n = mpc.qp.n - 1
    v_ls = -np.linalg.solve(mpc.qp.H[:n, :n], g[:n])
    assert np.all(np.abs(v_ls) < 1.0)           # inside the move boxes: truly unconstrained
    np.testing.assert_allclose(v[:n], v_ls, atol=1e-7)


@pytest.mark.parametrize("kw, word", [
    (dict(N=10, Nc=20), "Nc"), (dict(z_min=80.0, z_max=60.0), "z_min"),
    (dict(warm_start="hot"), "warm_start"), (dict(Ts=-1.0), "Ts"),
])
def test_bad_settings_raise_value_error_naming_the_value(model, kw, word):
    with pytest.raises(ValueError, match=word):
        MPCSettings(u_eq=tuple(model.u_eq), **kw)


def test_bad_fill_and_model_rejected(model, sysd):
    with pytest.raises(ValueError, match="fill range"):
        MPCSettings(u_eq=(1.2, 0.5, -1e5))
    with pytest.raises(ValueError, match="dt"):
        TrackingMPC(model.sys, MPCSettings(u_eq=tuple(model.u_eq)))
    mpc = make_mpc(model, sysd)
    with pytest.raises(ValueError, match="finite"):
        mpc.make_step(np.full(13, np.nan), model.u_eq, 50.0)


def test_same_inputs_same_outputs(model, sysd):
    a = run_linear_loop(model, sysd, make_mpc(model, sysd), lambda t: np.full_like(t, 45.0), 50)
    b = run_linear_loop(model, sysd, make_mpc(model, sysd), lambda t: np.full_like(t, 45.0), 50)
    np.testing.assert_array_equal(a[0], b[0])


def test_daqp_back_end_gives_the_same_inputs(model, sysd):
    pytest.importorskip("daqp")
    a = make_mpc(model, sysd, z_min=46.0)
    b = make_mpc(model, sysd, z_min=46.0, solver="daqp")
    Ua, _ = run_linear_loop(model, sysd, a, lambda t: np.where(t > 20, 40.0, 50.0), 80)
    Ub, _ = run_linear_loop(model, sysd, b, lambda t: np.where(t > 20, 40.0, 50.0), 80)
    scale = np.array([1.0, 1.0, abs(model.u_eq[2])])
    assert np.max(np.abs(Ua - Ub) / scale) < 1e-6
    assert a.n_failures == 0 and b.n_failures == 0


def test_persistent_daqp_workspace_matches_the_reference(model, sysd):
    """The persistent daqp.Model (H factored once, f and bounds updated) gives the quadprog
    reference's solutions on a closed-loop QP sequence, and those of per-call daqp.solve."""
    daqp = pytest.importorskip("daqp")
    if not hasattr(daqp, "Model"):
        pytest.skip("daqp without a persistent Model")
    from mcttool.control.qp_solvers import DaqpSolver

    mpc = make_mpc(model, sysd, z_min=46.0)
    seq = []
    solve = mpc.solver.update_solve

    def recording(g, l, u):        # the QPs the MPC really solved
        seq.append((g.copy(), l.copy(), u.copy()))
        return solve(g, l, u)

    mpc.solver.update_solve = recording
    run_linear_loop(model, sysd, mpc, lambda t: np.where(t > 20, 40.0, 50.0), 60)
    qp = mpc.qp
    ref = QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub)
    fast = DaqpSolver(qp.H, qp.C, qp.lb, qp.ub)
    per_call = DaqpSolver(qp.H, qp.C, qp.lb, qp.ub, persistent=False)
    assert fast.name == "daqp" and per_call.name == "daqp[solve]"
    for g, l, u in seq:
        v_ref = ref.update_solve(g, l, u)[0]
        v, z_in, z_box, info = fast.update_solve(g, l, u)
        assert info.ok
        J, J_ref = qp.objective(v, g), qp.objective(v_ref, g)
        assert abs(J - J_ref) <= 1e-6 * max(1.0, abs(J_ref))
        kkt = kkt_residuals(qp.H, g, qp.C, l, u, qp.lb, qp.ub, v, z_in, z_box)
        assert kkt["primal"] < 1e-6 and kkt["dual"] < 1e-6
        np.testing.assert_allclose(v, per_call.update_solve(g, l, u)[0], atol=1e-6)
