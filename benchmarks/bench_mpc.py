"""Benchmark: the tracking MPC's QP sequence solved by proxsuite, OSQP, DAQP and quadprog.

A closed-loop run (nonlinear lumped-cable plant if it is available, otherwise the exact linear
test plant) records the sequence of QPs (g, l, u) the MPC solved; the soft depth bound is set so
that it is active (reference 40 m, z_min 42 m). Every solver then replays the same sequence,
built once and updated per step (interleaved: QP k on every solver before QP k + 1, so load
changes hit all alike), and each solution is compared with a tight reference (quadprog,
dual active set, exact up to round-off): objective difference relative to max(1, |J_ref|), and
KKT residuals of the solver's own multipliers where it returns them.

    python benchmarks/bench_mpc.py [--steps 600] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def record_sequence(steps: int, z_min: float = 42.0, source: str = "auto"):
    """Run the closed loop and return ``(mpc, [(g, l, u), ...], source)``."""
    from types import SimpleNamespace

    from mcttool.control.mpc import MPCSettings, TrackingMPC
    from mcttool.sim.controller import TrackingController, TrackingSettings
    from mcttool.sim.scenarios import Scenario, run_tracking

    env0 = np.array([1.6, 0.0, 0.0])
    sc = Scenario("bench", steps * 2.0, lambda t: np.where(np.asarray(t) >= 40.0, 40.0, 50.0),
                  lambda t: env0, 40.0)
    seq = []
    orig = TrackingMPC.make_step

    def recording(self, *args, **kwargs):
        # the QP make_step really solved (after the reference shaping), from the solver's data
        u = orig(self, *args, **kwargs)
        seq.append((self.solver.g.copy(), self.solver.l.copy(), self.solver.u.copy()))
        return u

    TrackingMPC.make_step = recording
    try:
        if source in ("auto", "nonlinear"):
            try:
                ctrl = TrackingController.from_params(mpc={"z_min": z_min})
                run_tracking(sc, ctrl)
                return ctrl.mpc, seq, "nonlinear lumped-cable plant"
            except (ImportError, FileNotFoundError, OSError) as exc:
                if source == "nonlinear":
                    raise
                print(f"nonlinear plant unavailable ({exc}); using the linear test plant",
                      file=sys.stderr)
        import control

        from mcttool.control.linear_plant import LinearPlant, paper_like_model
        m = paper_like_model(0)
        sysd = control.c2d(m.sys, 2.0, "zoh")
        ctrl = TrackingController(sysd, MPCSettings(u_eq=tuple(m.u_eq), x_eq=tuple(m.x_eq),
                                                    z_min=z_min),
                                  settings=TrackingSettings(frame_tau_s=0.0))
        run_tracking(sc, ctrl, plant=LinearPlant.from_model(m), x0=m.x_eq,
                     start=SimpleNamespace(x_eq=m.x_eq, u_eq=m.u_eq))
        return ctrl.mpc, seq, "linear test plant (paper eigenvalues)"
    finally:
        TrackingMPC.make_step = orig


def replay_interleaved(solvers, qp, seq, ref_solutions):
    """Replay the sequence on all ``solvers`` step by step (QP k on every solver, in an order
    rotated every step, before QP k + 1), so that a change of machine load during the run hits
    every solver alike; return ``{name: stats}`` as :func:`replay`."""
    from mcttool.control.qp_solvers import kkt_residuals

    names = list(solvers)
    rec = {name: {"t": [], "od": [], "kkt": [], "it": [], "fails": 0} for name in names}
    for k, ((g, l, u), v_ref) in enumerate(zip(seq, ref_solutions)):
        J_ref = qp.objective(v_ref, g)
        order = names[k % len(names):] + names[:k % len(names)]
        for name in order:
            v, zi, zb, info = solvers[name].update_solve(g, l, u)
            r = rec[name]
            r["t"].append(info.time_s)
            r["it"].append(info.iterations)
            r["fails"] += not info.ok
            r["od"].append(abs(qp.objective(v, g) - J_ref) / max(1.0, abs(J_ref)))
            r["kkt"].append(max(kkt_residuals(qp.H, g, qp.C, l, u, qp.lb, qp.ub, v, zi,
                                              zb).values()))
    out = {}
    for name in names:
        r = rec[name]
        t = np.array(r["t"]) * 1e6
        od = np.array(r["od"])
        out[name] = {"median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99)),
                     "max_us": float(np.max(t)), "max_obj_diff": float(np.max(od)),
                     "n_obj_diff_gt_1e-6": int(np.sum(od > 1e-6)),
                     "max_kkt_residual": float(np.max(r["kkt"])),
                     "failures_reported": int(r["fails"]),
                     "cold_retries": int(getattr(solvers[name], "n_retries", 0)),
                     "median_iterations": float(np.median(r["it"])),
                     "max_iterations": int(np.max(r["it"]))}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600, help="closed-loop samples to record")
    ap.add_argument("--source", choices=("auto", "nonlinear", "linear"), default="auto")
    ap.add_argument("--only", default=None,
                    help="comma-separated solver names to replay (alone), e.g. daqp")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = ap.parse_args(argv)
    if not 20 <= args.steps <= 20000:
        raise SystemExit(f"--steps {args.steps} is outside [20, 20000]")

    from mcttool.control.qp_solvers import (DaqpSolver, OSQPSolver, ProxsuiteSolver,
                                            QuadprogSolver)

    t0 = time.perf_counter()
    mpc, seq, source = record_sequence(args.steps, source=args.source)
    qp = mpc.qp
    print(f"recorded {len(seq)} QPs from the {source} in {time.perf_counter() - t0:.1f} s "
          f"(n = {qp.n}, n_in = {qp.n_in})", file=sys.stderr)
    reference = QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub)
    ref_solutions = [reference.update_solve(g, l, u)[0] for g, l, u in seq]
    n_active = 0
    for (g, l, u), v in zip(seq, ref_solutions):
        cz = qp.C[3 * mpc.settings.Nc:] @ v
        n_active += bool(np.any(np.isclose(cz, u[3 * mpc.settings.Nc:], atol=1e-7)
                                | np.isclose(cz, l[3 * mpc.settings.Nc:], atol=1e-7)))
    s = mpc.settings
    tuning = dict(eps_abs=s.eps_abs, rho=s.rho, max_iter=s.max_iter, backend=s.qp_backend,
                  mu_in=s.mu_in, verify_gap=s.verify_gap, verify_tol=s.kkt_tol,
                  shift=mpc.shift_solution)
    solvers = {
        "proxsuite": ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub, warm_start=s.warm_start, **tuning),
        "osqp": OSQPSolver(qp.H, qp.C, qp.lb, qp.ub),
        "daqp": DaqpSolver(qp.H, qp.C, qp.lb, qp.ub),
        "daqp[solve]": DaqpSolver(qp.H, qp.C, qp.lb, qp.ub, persistent=False),
        "quadprog": QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub),
    }
    for ws in ("cold", "cold_previous", "previous", "warm", "warm_shifted"):
        if ws != s.warm_start:
            solvers[f"proxsuite[{ws}]"] = ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub,
                                                          warm_start=ws, **tuning)
    # the same solve without the polish, without the certificate and fallback (what proxsuite
    # itself returns), with proxsuite's own duality-gap check instead, and the settings before
    # issue 5 (PrimalLDLT, proxsuite's mu_in 0.1 and eps_primal_inf 1e-4, explicit warm start,
    # a second solve only when not SOLVED)
    raw = {"verify_gap": None, "retry_cold": False, "polish": False}
    solvers["proxsuite[no polish]"] = ProxsuiteSolver(
        qp.H, qp.C, qp.lb, qp.ub, warm_start=s.warm_start, **{**tuning, "polish": False})
    solvers["proxsuite[raw]"] = ProxsuiteSolver(
        qp.H, qp.C, qp.lb, qp.ub, warm_start=s.warm_start, **{**tuning, **raw})
    solvers["proxsuite[raw, gap check]"] = ProxsuiteSolver(
        qp.H, qp.C, qp.lb, qp.ub, warm_start=s.warm_start, **{**tuning, **raw, "eps_gap": 1e-7})
    solvers["proxsuite[old: warm,primal]"] = ProxsuiteSolver(
        qp.H, qp.C, qp.lb, qp.ub, warm_start="warm",
        **{**tuning, **raw, "retry_cold": True, "backend": "primal", "mu_in": 0.1,
           "eps_primal_inf": 1e-4})
    # proxsuite's own knobs on the default solve (each with the polish + certificate + fallback)
    from proxsuite import proxqp
    for label, kw in (("PrimalLDLT back-end", {"backend": "primal"}),
                      ("eps_abs 1e-7", {"eps_abs": 1e-7}),
                      ("eps_abs 1e-6", {"eps_abs": 1e-6}),
                      ("PDAL merit function",
                       {"settings": {"merit_function_type": proxqp.MeritFunctionType.PDAL}}),
                      ("alpha_bcl 0.5", {"settings": {"alpha_bcl": 0.5}}),
                      ("equality-constrained initial guess", {"settings": {
                          "initial_guess": proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS}}),
                      ("mu_in 1e-4", {"mu_in": 1e-4}),
                      ("warm_shifted + mu_in 1e-4", {"mu_in": 1e-4, "warm_start": "warm_shifted"}),
                      ("iterative refinement 1", {"settings": {"nb_iterative_refinement": 1}}),
                      ("infeasibility check every 1000",
                       {"settings": {"frequence_infeasibility_check": 1000}})):
        solvers[f"proxsuite[{label}]"] = ProxsuiteSolver(
            qp.H, qp.C, qp.lb, qp.ub, **{**tuning, "warm_start": s.warm_start, **kw})
    if args.only:
        wanted = args.only.split(",")
        unknown = sorted(set(wanted) - set(solvers))
        if unknown:
            raise SystemExit(f"--only: unknown solver(s) {unknown}; choose from {sorted(solvers)}")
        solvers = {k: v for k, v in solvers.items() if k in wanted}
    print(f"replaying {len(seq)} QPs on {len(solvers)} solvers, interleaved ...", file=sys.stderr)
    results = replay_interleaved(solvers, qp, seq, ref_solutions)
    base = results["proxsuite"]["median_us"] if "proxsuite" in results else None
    for r in results.values():
        r["ratio_to_proxsuite"] = r["median_us"] / base if base else None
    out = {"solvers": results, "n_qps": len(seq), "n_with_output_constraint_active": n_active,
           "source": source, "n": qp.n, "n_in": qp.n_in, "proxsuite_warm_start": s.warm_start,
           "proxsuite_backend": s.qp_backend, "mu_in": s.mu_in, "eps_abs": s.eps_abs,
           "verify_gap": s.verify_gap,
           "rho": s.rho}
    if args.json:
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(f"{len(seq)} QPs ({n_active} with the depth constraint active), source: {source}")
        print(f"{'solver':30s} {'median us':>10s} {'p99 us':>10s} {'ratio':>7s} "
              f"{'max obj diff':>13s} {'max KKT':>10s} {'fails':>6s} {'retries':>8s} "
              f"{'iter med/max':>13s}")
        for name, r in results.items():
            print(f"{name:30s} {r['median_us']:10.1f} {r['p99_us']:10.1f} "
                  f"{r['ratio_to_proxsuite'] or float('nan'):7.2f} {r['max_obj_diff']:13.2e} "
                  f"{r['max_kkt_residual']:10.2e} {r['failures_reported']:6d} "
                  f"{r['cold_retries']:8d} {r['median_iterations']:6.1f}/{r['max_iterations']:<6d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
