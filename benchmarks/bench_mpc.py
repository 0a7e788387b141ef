"""Benchmark: the tracking MPC's QP sequence solved by proxsuite, OSQP, DAQP and quadprog.

A closed-loop run (nonlinear lumped-cable plant if it is available, otherwise the exact linear
test plant) records the sequence of QPs (g, l, u) the MPC solved; the soft depth bound is set so
that it is active (reference 40 m, z_min 42 m). Every solver then replays the same sequence,
built once and updated per step (interleaved: QP k on every solver before QP k + 1, so load
changes hit all alike), and each solution is compared with a tight reference (quadprog,
dual active set, exact up to round-off): objective difference relative to max(1, |J_ref|), and
KKT residuals of the solver's own multipliers where it returns them.

    python benchmarks/bench_mpc.py [--steps 600] [--json]
    python benchmarks/bench_mpc.py --source study --steps 1800 [--only proxsuite,daqp]
    python benchmarks/bench_mpc.py --sweep proxsuite-options [--json]
    python benchmarks/bench_mpc.py --sweep reformulations [--json]

``--source study`` records instead the QPs the default study's closed loop solves (one winter
hour at fixed 40 m: the depth bounds at 35 / 205 m, rarely active), the QPs that set the
study's MPC time.

``--sweep`` replays the same QPs on a named set of proxsuite variants (proxsuite's settings,
warm starts and initialisation; or reformulations of the QP, ``benchmarks/_mpc_variants.py``)
and prints one table: proxsuite's inner / outer iterations and mu updates of the main solve,
time, time per inner iteration, accuracy against quadprog, fallbacks and failures.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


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
    solved_by = []          # the MPC that made the last step (the study builds its own)
    orig = TrackingMPC.make_step

    def recording(self, *args, **kwargs):
        # the QP make_step really solved (after the reference shaping), from the solver's data
        u = orig(self, *args, **kwargs)
        seq.append((self.solver.g.copy(), self.solver.l.copy(), self.solver.u.copy()))
        solved_by[:] = [self]
        return u

    TrackingMPC.make_step = recording
    try:
        if source == "study":
            from mcttool.sim.run import run_one
            from mcttool.sim.study import StudyConfig

            # whole planning hours covering the samples asked for; the QPs past them dropped
            hours = max(1, int(np.ceil(steps * 2.0 / 3600.0)))
            config = StudyConfig(hours=hours, profiles=("winter",), planners=("fixed_40m",),
                                 forecaster="persistence")
            run_one(config, "winter", "fixed_40m")
            del seq[steps:]
            return solved_by[0], seq, ("study's closed loop (winter, fixed 40 m, persistence "
                                   "forecaster, the study's ocean)")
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


SWEEPS = ("proxsuite-options", "reformulations")


class _PolishCounter:
    """Wraps a solver's polisher: counts SOLVED points whose polished pair is rejected (the
    polish fails or its point fails the certificate), the solver then certifying the raw
    point or calling its fallback."""

    def __init__(self, solver):
        self._polish, self._solver = solver._polisher, solver
        self.z = self._polish.z
        self.rejected = 0

    def __call__(self):
        ok = self._polish()
        s = self._solver
        if not (ok and s.cert.check(*s.certificate_tol)):
            self.rejected += 1
        return ok


class SweepVariant:
    """One row of a sweep: ``solver`` (a ProxsuiteSolver or an object with ``update_solve``
    and ``qp``) on the condensed QP or on ``reform`` (:class:`_mpc_variants.Reformulation`)."""

    def __init__(self, solver, reform=None, note=""):
        self.solver, self.reform, self.note = solver, reform, note
        inner = getattr(solver, "solver", solver)
        self.polish_counter = None
        if hasattr(inner, "_polisher"):
            self.polish_counter = inner._polisher = _PolishCounter(inner)
        self.reference = None
        if reform is not None:
            from mcttool.control.qp_solvers import QuadprogSolver
            self.reference = QuadprogSolver(reform.H, reform.C, reform.lb, reform.ub)

    def solve(self, g, l, u):
        """``(v in the condensed QP's variables, v2, (g2, l2, u2), info, proxsuite info)``."""
        data = (g, l, u) if self.reform is None else self.reform.vectors(g, l, u)
        v2, _, _, info = self.solver.update_solve(*data)
        v = v2 if self.reform is None else self.reform.original(v2)
        guessed = info.status == "active-set guess"
        return v, v2, data, info, None if guessed else self.solver.qp.results.info


def proxsuite_option_variants(mpc, tuning):
    """The ``proxsuite-options`` sweep: ``{label: SweepVariant}`` (each with the default's
    polish, certificate and fallback unless the label says otherwise) and notes."""
    from proxsuite import proxqp

    from _mpc_variants import ProxsuiteVariant
    from mcttool.control.qp_solvers import ProxsuiteSolver

    qp, s = mpc.qp, mpc.settings
    base = {**tuning, "warm_start": s.warm_start}
    prox = lambda **kw: ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub, **{**base, **kw})  # noqa: E731
    IG = proxqp.InitialGuess
    rows = {"default": {}, "raw: no polish, no certificate, no fallback":
            {"verify_gap": None, "retry_cold": False, "polish": False},
            "PrimalLDLT back-end, native box": {"backend": "primal"}}
    for eps in (1e-8, 1e-7, 1e-6, 1e-5, 1e-4):
        rows[f"eps_abs {eps:g}, then the polish"] = {"eps_abs": eps}
    for mu in (1e-4, 1e-5, 1e-6):
        rows[f"mu_in {mu:g}"] = {"mu_in": mu}
    for ws in ("warm", "warm_shifted"):
        for mu in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
            rows[f"{ws} (box rows stacked), mu_in {mu:g}"] = {
                "warm_start": ws, "mu_in": mu}
    rows["cold_previous (COLD_START_WITH_PREVIOUS_RESULT)"] = {"warm_start": "cold_previous"}
    rows["equality-constrained initial guess"] = {
        "settings": {"initial_guess": IG.EQUALITY_CONSTRAINED_INITIAL_GUESS}}
    for label, st in (("merit function PDAL", {"merit_function_type":
                                               proxqp.MeritFunctionType.PDAL}),
                      ("alpha_bcl 0.5", {"alpha_bcl": 0.5}), ("beta_bcl 0.5", {"beta_bcl": 0.5}),
                      ("alpha_gpdal 0.5", {"alpha_gpdal": 0.5}),
                      ("bcl_update off", {"bcl_update": False}),
                      ("nb_iterative_refinement 1", {"nb_iterative_refinement": 1}),
                      ("nb_iterative_refinement 2", {"nb_iterative_refinement": 2}),
                      ("preconditioner_max_iter 50", {"preconditioner_max_iter": 50}),
                      ("frequence_infeasibility_check 1000",
                       {"frequence_infeasibility_check": 1000}),
                      ("mu_min_in 1e-5", {"mu_min_in": 1e-5}),
                      ("mu_min_in 1e-6", {"mu_min_in": 1e-6}),
                      ("mu_update_factor 0.01", {"mu_update_factor": 0.01})):
        rows[label] = {"settings": st}
    variants = {label: SweepVariant(prox(**kw)) for label, kw in rows.items()}
    variants["no Ruiz preconditioner (compute_preconditioner=False)"] = SweepVariant(
        ProxsuiteVariant(qp.H, qp.C, qp.lb, qp.ub, init_kwargs={"compute_preconditioner": False},
                         **base))
    return variants


def reformulation_variants(mpc, tuning):
    """The ``reformulations`` sweep: ``{label: SweepVariant}``."""
    import _mpc_variants as mv
    from mcttool.control.qp_solvers import ProxsuiteSolver

    qp, s = mpc.qp, mpc.settings
    n_du, N = 3 * s.Nc, s.N
    base = {**tuning, "warm_start": s.warm_start}
    chol = mv.cholesky_variables(qp.H, qp.C, qp.lb, qp.ub)
    out = {"default": SweepVariant(ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub, **base))}
    for be in ("primal_dual", "primal"):
        out[f"{chol.name}, HessianType.Diagonal, {be}"] = SweepVariant(
            mv.ProxsuiteVariant(chol.H, chol.C, chol.lb, chol.ub, hessian="diagonal", box=False,
                                **{**base, "backend": be}), chol)
    reforms = [mv.slack_per_side(qp.H, qp.C, qp.lb, qp.ub, n_du, N),
               mv.scaled_depth_rows(qp.H, qp.C, qp.lb, qp.ub, n_du, 1e3),
               mv.scaled_depth_rows(qp.H, qp.C, qp.lb, qp.ub, n_du, 1e-3),
               mv.without_rows(qp.H, qp.C, qp.lb, qp.ub, slice(n_du, n_du + 2 * N),
                               "without the depth rows (not the same QP)"),
               mv.without_rows(qp.H, qp.C, qp.lb, qp.ub, slice(n_du + N, n_du + 2 * N),
                               "without the lower depth rows (not the same QP)"),
               mv.without_rows(qp.H, qp.C, qp.lb, qp.ub, slice(n_du, n_du + N),
                               "without the upper depth rows (not the same QP)")]
    for rf in reforms:
        out[rf.name] = SweepVariant(ProxsuiteSolver(rf.H, rf.C, rf.lb, rf.ub, **base), rf)
    for label, shift in (("previous", None), ("previous shifted one sample", mpc.shift_solution)):
        out[f"certified active-set guess ({label}), else proxsuite"] = SweepVariant(
            mv.ActiveSetGuess(ProxsuiteSolver(qp.H, qp.C, qp.lb, qp.ub, **base), shift))
    return out


def replay_sweep(variants, qp, seq, ref_solutions):
    """Interleaved replay (as :func:`replay_interleaved`) of the ``SweepVariant`` s; returns
    ``{label: stats}``."""
    names = list(variants)
    keys = ("t", "it", "outer", "mu", "t_per_it", "od", "od_own", "ok", "active")
    rec = {name: {k: [] for k in keys} for name in names}
    for k, ((g, l, u), v_ref) in enumerate(zip(seq, ref_solutions)):
        J_ref = qp.objective(v_ref, g)
        order = names[k % len(names):] + names[:k % len(names)]
        for name in order:
            var = variants[name]
            v, v2, data, info, pinfo = var.solve(g, l, u)
            r = rec[name]
            r["t"].append(info.time_s)
            it = 0 if pinfo is None else int(pinfo.iter)
            r["it"].append(it)
            r["outer"].append(0 if pinfo is None else int(pinfo.iter_ext))
            r["mu"].append(0 if pinfo is None else int(pinfo.mu_updates))
            if it > 0:
                r["t_per_it"].append(info.time_s / max(1, info.iterations))
            r["ok"].append(bool(info.ok))
            r["od"].append(abs(qp.objective(v, g) - J_ref) / max(1.0, abs(J_ref)))
            if var.reference is not None:
                v2_ref = var.reference.update_solve(*data)[0]
                J2 = 0.5 * v2_ref @ var.reform.H @ v2_ref + data[0] @ v2_ref
                J2_v = 0.5 * v2 @ var.reform.H @ v2 + data[0] @ v2
                r["od_own"].append(abs(J2_v - J2) / max(1.0, abs(J2)))
    out = {}
    for name in names:
        r, var = rec[name], variants[name]
        t = np.array(r["t"]) * 1e6
        equivalent = var.reform is None or var.reform.equivalent
        inner = getattr(var.solver, "solver", var.solver)
        out[name] = {
            "median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99)),
            "median_iterations": float(np.median(r["it"])), "max_iterations": int(max(r["it"])),
            "median_outer_iterations": float(np.median(r["outer"])),
            "median_mu_updates": float(np.median(r["mu"])),
            "median_us_per_iteration": (float(np.median(r["t_per_it"])) * 1e6
                                        if r["t_per_it"] else None),
            "max_obj_diff": float(np.max(r["od"])) if equivalent else None,
            "max_obj_diff_own_qp": float(np.max(r["od_own"])) if r["od_own"] else None,
            "same_qp": equivalent,
            "fallbacks": int(getattr(var.solver, "n_retries", getattr(inner, "n_retries", 0))),
            "failures": int(len(r["ok"]) - sum(r["ok"])),
            "polish_rejected": (var.polish_counter.rejected if var.polish_counter else None),
            "guesses_accepted": getattr(var.solver, "n_right", None)}
    base = out[names[0]]["median_us"]
    for r in out.values():
        r["ratio_to_default"] = r["median_us"] / base
    return out


def run_sweep(name, mpc, seq, ref_solutions, tuning):
    """Build and replay the sweep ``name``; returns ``(results, extra)``."""
    import os

    from _mpc_variants import native_box_warm_start_error

    qp = mpc.qp
    if name == "proxsuite-options":
        variants = proxsuite_option_variants(mpc, tuning)
    else:
        variants = reformulation_variants(mpc, tuning)
    load0 = os.getloadavg()
    print(f"replaying {len(seq)} QPs on {len(variants)} variants, interleaved ...",
          file=sys.stderr)
    results = replay_sweep(variants, qp, seq, ref_solutions)
    extra = {"load_average_before": load0, "load_average_after": os.getloadavg()}
    if name == "proxsuite-options":
        g, l, u = seq[0]
        extra["native_box_WARM_START"] = native_box_warm_start_error(qp.H, qp.C, qp.lb, qp.ub,
                                                                     g, l, u)
    # rows active at the exact solution (quadprog's multipliers): what the polish solves on
    from mcttool.control.qp_solvers import QuadprogSolver
    ref = QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub)
    n_act = [int(np.count_nonzero(np.concatenate(ref.update_solve(g, l, u)[1:3])))
             for g, l, u in seq]
    extra["active_rows_median"] = float(np.median(n_act))
    extra["active_rows_max"] = int(max(n_act))
    return results, extra


def print_sweep(name, results, extra, n_qps):
    fmt = lambda x, f: "–" if x is None else format(x, f)  # noqa: E731
    print(f"sweep {name}: {n_qps} QPs; active rows at the solution median "
          f"{extra['active_rows_median']:g}, max {extra['active_rows_max']}")
    print(f"{'variant':72s} {'iter med/max':>12s} {'outer':>6s} {'mu upd':>6s} "
          f"{'median us':>10s} {'ratio':>6s} {'us/iter':>8s} {'max obj diff':>12s} "
          f"{'own QP':>8s} {'fallb':>5s} {'fails':>5s} {'pol rej':>7s} {'guess ok':>8s}")
    for label, r in results.items():
        print(f"{label[:72]:72s} {r['median_iterations']:5.1f}/{r['max_iterations']:<6d} "
              f"{r['median_outer_iterations']:6.1f} {r['median_mu_updates']:6.1f} "
              f"{r['median_us']:10.1f} {r['ratio_to_default']:6.2f} "
              f"{fmt(r['median_us_per_iteration'], '8.1f'):>8s} "
              f"{fmt(r['max_obj_diff'], '12.1e'):>12s} "
              f"{fmt(r['max_obj_diff_own_qp'], '8.1e'):>8s} {r['fallbacks']:5d} "
              f"{r['failures']:5d} {fmt(r['polish_rejected'], 'd'):>7s} "
              f"{fmt(r['guesses_accepted'], 'd'):>8s}")
    if "native_box_WARM_START" in extra:
        print(f"WARM_START with native box bounds, previous (x, z) passed: "
              f"{extra['native_box_WARM_START']}")
    la, lb = extra["load_average_before"], extra["load_average_after"]
    print(f"load average before {la[0]:.2f}, after {lb[0]:.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600, help="closed-loop samples to record")
    ap.add_argument("--source", choices=("auto", "nonlinear", "linear", "study"), default="auto",
                    help="where the QPs come from: the 50 -> 40 m step with the depth bound "
                         "active (auto: the nonlinear plant if built, else the linear test "
                         "plant), or 'study': the QPs of the default study's closed loop "
                         "(winter, fixed 40 m, its raw current, waves and supervisor)")
    ap.add_argument("--only", default=None,
                    help="comma-separated solver names to replay (alone), e.g. daqp")
    ap.add_argument("--sweep", choices=SWEEPS, default=None,
                    help="replay a named set of proxsuite variants instead of the solvers")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = ap.parse_args(argv)
    if not 20 <= args.steps <= 20000:
        raise SystemExit(f"--steps {args.steps} is outside [20, 20000]")

    from mcttool.cli_util import json_text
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
    if args.sweep:
        results, extra = run_sweep(args.sweep, mpc, seq, ref_solutions, tuning)
        out = {"sweep": args.sweep, "variants": results, "n_qps": len(seq),
               "n_with_output_constraint_active": n_active, "source": source, **extra}
        if args.json:
            sys.stdout.write(json_text(out, indent=None))
        else:
            print_sweep(args.sweep, results, extra, len(seq))
        return 0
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
        sys.stdout.write(json_text(out, indent=None))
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
