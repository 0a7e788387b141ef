"""The reformulated MPC QPs of benchmarks/_mpc_variants.py have the condensed QP's optimum:
on recorded closed-loop QPs with the soft depth bound active, quadprog on each reformulation,
mapped back, gives quadprog's solution of the condensed QP to 1e-8; the proxsuite variants
built on them return it too; a QP without the active depth rows does not."""

import sys
from pathlib import Path

import numpy as np
import pytest

from mcttool.control.linear_plant import LinearPlant
from mcttool.control.mpc import MPCSettings, TrackingMPC
from mcttool.control.qp_solvers import ProxsuiteSolver, QuadprogSolver

pytest.importorskip("quadprog")  # the tight reference solver (dev dependency)
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
mv = pytest.importorskip("_mpc_variants")

TS = 2.0


@pytest.fixture(scope="module")
def recorded(model, sysd):
    """``(mpc, [(g, l, u), ...])``: a step 50 -> 40 m against a soft bound at 46 m; the QPs of
    sample 5 (no depth row active) and of samples 41..90, where the lower depth rows bind."""
    mpc = TrackingMPC(sysd, MPCSettings(u_eq=tuple(model.u_eq), x_eq=tuple(model.x_eq),
                                        z_min=46.0, depth_rate_max=None)).setup()
    plant = LinearPlant.from_model(model)
    x, u = model.x_eq.copy(), model.u_eq.copy()
    seq = []
    for k in range(91):
        t = TS * (k + 1 + np.arange(mpc.settings.N))
        ref = np.where(t > 20, 40.0, 50.0)
        if k in (5, 41, 45, 50, 60, 70, 80, 90):
            seq.append(mpc.qp_vectors(x, u, ref))
        u = mpc.make_step(x, u, ref)
        x = plant.step(x, u, model.e_eq, TS)
    return mpc, seq


def _reformulations(mpc):
    qp, s = mpc.qp, mpc.settings
    n_du = 3 * s.Nc
    return [mv.cholesky_variables(qp.H, qp.C, qp.lb, qp.ub),
            mv.slack_per_side(qp.H, qp.C, qp.lb, qp.ub, n_du, s.N),
            mv.scaled_depth_rows(qp.H, qp.C, qp.lb, qp.ub, n_du, 1e3),
            mv.scaled_depth_rows(qp.H, qp.C, qp.lb, qp.ub, n_du, 1e-3)]


def _reference(mpc, seq):
    qp = mpc.qp
    ref = QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub)
    return [ref.update_solve(g, l, u)[0] for g, l, u in seq]


def test_the_recorded_qps_have_the_depth_bound_active(recorded):
    mpc, seq = recorded
    qp, n_lo = mpc.qp, 3 * mpc.settings.Nc + mpc.settings.N
    active = [np.any(np.isclose(qp.C[n_lo:] @ v, l[n_lo:], atol=1e-9))
              for v, (g, l, u) in zip(_reference(mpc, seq), seq)]
    assert sum(active) == len(seq) - 1


def test_reformulations_have_the_same_optimum(recorded):
    mpc, seq = recorded
    v_ref = _reference(mpc, seq)
    for rf in _reformulations(mpc):
        solver = QuadprogSolver(rf.H, rf.C, rf.lb, rf.ub)
        for (g, l, u), v0 in zip(seq, v_ref):
            v = rf.original(solver.update_solve(*rf.vectors(g, l, u))[0])
            np.testing.assert_allclose(v, v0, atol=1e-8, rtol=0, err_msg=rf.name)
            J, J0 = mpc.qp.objective(v, g), mpc.qp.objective(v0, g)
            assert abs(J - J0) <= 1e-10 * max(1.0, abs(J0)), rf.name


def test_proxsuite_on_the_reformulations_returns_the_exact_solution(recorded):
    mpc, seq = recorded
    v_ref = _reference(mpc, seq)
    chol = _reformulations(mpc)[0]
    solvers = [(chol, mv.ProxsuiteVariant(chol.H, chol.C, chol.lb, chol.ub, hessian="diagonal",
                                          box=False))]
    solvers += [(rf, ProxsuiteSolver(rf.H, rf.C, rf.lb, rf.ub)) for rf in _reformulations(mpc)[1:]]
    qp = mpc.qp
    solvers.append((None, mv.ProxsuiteVariant(qp.H, qp.C, qp.lb, qp.ub,
                                              init_kwargs={"compute_preconditioner": False})))
    for rf, solver in solvers:
        for (g, l, u), v0 in zip(seq, v_ref):
            data = (g, l, u) if rf is None else rf.vectors(g, l, u)
            v2, _, _, info = solver.update_solve(*data)
            v = v2 if rf is None else rf.original(v2)
            assert info.ok and info.certified
            np.testing.assert_allclose(v, v0, atol=1e-8, rtol=0)


def test_dropping_the_active_depth_rows_changes_the_solution(recorded):
    mpc, seq = recorded
    qp, s = mpc.qp, mpc.settings
    lo = slice(3 * s.Nc + s.N, 3 * s.Nc + 2 * s.N)
    rf = mv.without_rows(qp.H, qp.C, qp.lb, qp.ub, lo, "no lower depth rows")
    assert not rf.equivalent and rf.C.shape[0] == qp.C.shape[0] - s.N
    solver = QuadprogSolver(rf.H, rf.C, rf.lb, rf.ub)
    diffs = [np.max(np.abs(rf.original(solver.update_solve(*rf.vectors(g, l, u))[0]) - v0))
             for (g, l, u), v0 in zip(seq, _reference(mpc, seq))]
    assert max(diffs) > 1e-3


def test_active_set_guess_gives_the_exact_solution(recorded):
    mpc, seq = recorded
    qp = mpc.qp
    guess = mv.ActiveSetGuess(ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub))
    for (g, l, u), v0 in zip(seq, _reference(mpc, seq)):
        v, _, _, info = guess.update_solve(g, l, u)
        assert info.ok
        np.testing.assert_allclose(v, v0, atol=1e-8, rtol=0)


def test_bad_inputs_are_refused(recorded):
    mpc, _ = recorded
    qp = mpc.qp
    with pytest.raises(ValueError, match="factor"):
        mv.scaled_depth_rows(qp.H, qp.C, qp.lb, qp.ub, 60, 0.0)
    with pytest.raises(ValueError, match="box=False"):
        mv.ProxsuiteVariant(qp.H, qp.C, qp.lb, qp.ub, box=False)
