"""Benchmark: mcttool's tracking MPC against the same MPC in do-mpc, on the same recorded states.

A closed-loop run (50 -> 40 m with the soft depth bound at z_min = 42 m, so that the output
constraint is active; the nonlinear lumped-cable plant as in ``bench_mpc.py``) records what
``make_step`` was given at every sample: the estimate, the previous input, the requested
reference and the estimator's disturbance. Every controller then replays that sequence,
interleaved (sample k on every controller, in an order rotated every sample, before sample
k + 1), so a change of machine load hits all alike:

* mcttool with its default back-end (proxsuite) and with DAQP (``MPCSettings(solver="daqp")``);
* do-mpc 5 (optional ``bench`` extra) on the same problem: the same scaled linear model
  (``x+ = A x + B u + w``), horizons (N, inputs held after Nc), weights (stage, terminal,
  move and input-deviation costs on the same steady target), input-level and move bounds,
  and the one soft-depth slack with the same quadratic + linear weight; the moves and the
  slack are do-mpc inputs, the last input and the slack are states. It is solved by IPOPT
  (``--ipopt-tol``) and, with ``--qpsol``, by CasADi QP solvers on do-mpc's NLP.

do-mpc gets the reference after mcttool's rate limit (the same shaped reference the QP sees).
Whole step = wall time of the controller call; solver = the solver's own time (mcttool:
``last.solve_time_s``, update + solve + certificate; do-mpc: CasADi's ``t_wall_total``).
"outside" is the median of (whole step - solver) per sample. The first-move difference is the
largest |u - u_default| over the run, relative to each
input's range ``u_max - u_min``.

    PYTHONPATH=. python benchmarks/bench_mpc_peers.py [--steps 600] [--json] [--only NAMES]
    PYTHONPATH=. python benchmarks/bench_mpc_peers.py --ipopt-sweep [--samples 0:260] [--json]
    PYTHONPATH=. python benchmarks/bench_mpc_peers.py --move-sensitivity 122

``--ipopt-sweep`` runs do-mpc + IPOPT with a list of IPOPT settings (``ipopt_sweep_settings``)
on the samples A:B, interleaved with mcttool's default, and prints per setting the largest and
median first-move difference relative to the input range, the samples above 1e-5 and IPOPT's
unsuccessful returns.

Exits 0 with a message (and without do-mpc rows) when do-mpc is not installed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import warnings

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def record_states(steps: int, z_min: float = 42.0):
    """Run the closed loop; return ``(mpc, calls, source)`` with ``calls`` the arguments of
    every ``make_step`` (x_hat, u_prev, reference, disturbance)."""
    from bench_mpc import record_sequence

    from mcttool.control.mpc import TrackingMPC

    calls = []
    orig = TrackingMPC.make_step

    def recording(self, x_hat, u_prev, reference, disturbance=None, y_offset=0.0):
        calls.append((np.array(x_hat, float), np.array(u_prev, float),
                      np.array(reference, float),
                      None if disturbance is None else np.array(disturbance, float)))
        return orig(self, x_hat, u_prev, reference, disturbance, y_offset)

    TrackingMPC.make_step = recording
    try:
        mpc, _, source = record_sequence(steps, z_min=z_min)
    finally:
        TrackingMPC.make_step = orig
    return mpc, calls, source


class McttoolController:
    """A fresh :class:`TrackingMPC` on the recorded MPC's model and settings."""

    def __init__(self, mpc, **changes):
        from mcttool.control.mpc import TrackingMPC

        self.mpc = TrackingMPC(mpc.model, replace(mpc.settings, **changes)).setup()

    def step(self, x_hat, u_prev, reference, shaped, w):
        u = self.mpc.make_step(x_hat, u_prev, reference, disturbance=w)
        last = self.mpc.last
        return u, last.solve_time_s, last.ok


class DoMPCController:
    """The same MPC in do-mpc (module docstring), in the scaled deviation variables of
    ``mpc`` (the recorded TrackingMPC)."""

    def __init__(self, mpc, solver="ipopt", ipopt_tol=1e-12, ipopt_options=None):
        import casadi as ca
        import do_mpc

        self.ref_mpc = mpc
        s, qp = mpc.settings, mpc.qp
        nx, nu, N = mpc.nx, 3, s.N
        sx, su, sz = mpc._sx, mpc._su, mpc._sz
        A = mpc.A / sx[:, None] * sx[None, :]
        B = mpc.B / sx[:, None] * su[None, :]
        Cz = (mpc.C[0] * sx / sz).reshape(1, -1)
        ms = mpc._move_to_input
        q_stage, q_term, r_delta, r_input = mpc._weights()
        iw, ir = nx + nu, 2 * nx + nu
        t_r = qp.Xs[:, ir + N - 1]              # steady target x_s = t_r r + T_w w (y_off = 0)
        T_w = qp.Xs[:, iw:iw + nx]
        n_du = nu * s.Nc

        model = do_mpc.model.Model("discrete")
        x = model.set_variable("_x", "x", (nx, 1))
        ul = model.set_variable("_x", "ul", (nu, 1))        # the input applied last
        e = model.set_variable("_x", "e")                   # the slack, set at stage 0
        v = model.set_variable("_u", "v", (nu, 1))          # moves / move scale
        de = model.set_variable("_u", "de")
        r = model.set_variable("_tvp", "r")
        w = model.set_variable("_tvp", "w", (nx, 1))
        hold = model.set_variable("_tvp", "hold")           # 1 inside the control horizon
        first = model.set_variable("_tvp", "first")         # 1 at stage 0
        u_now = ul + ca.DM(ms) * v
        x_next = ca.DM(A) @ x + ca.DM(B) @ u_now + w
        model.set_rhs("x", x_next)
        model.set_rhs("ul", u_now)
        model.set_rhs("e", e + de)
        model.setup()
        # the objective and constraints on the set-up model's symbols
        x, ul, e, v, de = (model.x["x"], model.x["ul"], model.x["e"], model.u["v"],
                           model.u["de"])
        r, w, hold, first = (model.tvp["r"], model.tvp["w"], model.tvp["hold"],
                             model.tvp["first"])
        u_now = ul + ca.DM(ms) * v
        x_next = ca.DM(A) @ x + ca.DM(B) @ u_now + w

        m = do_mpc.controller.MPC(model)
        m.settings.n_horizon = N
        m.settings.t_step = s.Ts
        m.settings.store_full_solution = False
        m.settings.supress_ipopt_output()
        if solver == "ipopt":
            # IPOPT on the same problem to the same accuracy: its "acceptable" exit (1e-6 by
            # default) no looser than its tol; the bounds as given (IPOPT relaxes every bound
            # by bound_relax_factor, 1e-8 by default, times max(1, |bound|)); and no
            # gradient-based scaling of its own: the NLP is in mcttool's scaled units already,
            # and IPOPT would divide the objective by max gradient / nlp_scaling_max_gradient
            # (the slack weight 1e3 / 100), loosening its stationarity test tenfold
            if ipopt_options is None:
                ipopt_options = {"tol": ipopt_tol, "acceptable_tol": ipopt_tol,
                                 "bound_relax_factor": 0.0, "nlp_scaling_method": "none"}
            m.settings.nlpsol_opts.update({f"ipopt.{k}": v for k, v in ipopt_options.items()})
        dx = x - (ca.DM(t_r) * r + ca.DM(T_w) @ w)
        quad = lambda q, y: 0.5 * ca.sum1(ca.DM(q) * y ** 2)          # noqa: E731
        lterm = quad(q_stage, dx) + hold * (quad(r_delta, v) + quad(r_input, u_now))
        mterm = quad(q_term, dx) + 0.5 * s.slack_quadratic * e ** 2 + s.slack_linear * e
        m.set_objective(mterm=mterm, lterm=lterm)
        m.set_nl_cons("u_hi", u_now, ub=qp.u0[:nu])
        m.set_nl_cons("u_lo", -u_now, ub=-qp.l0[:nu])
        m.set_nl_cons("held_p", (1 - hold) * v, ub=0.0)
        m.set_nl_cons("held_m", -(1 - hold) * v, ub=0.0)
        m.set_nl_cons("slack_once", (1 - first) * de, ub=0.0)
        z_next = ca.DM(Cz) @ x_next
        m.set_nl_cons("z_hi", z_next - (e + de), ub=float(qp.u0[n_du]))
        m.set_nl_cons("z_lo", -z_next - (e + de), ub=-float(qp.l0[n_du + N]))
        m.bounds["lower", "_u", "v"] = qp.lb[:nu]
        m.bounds["upper", "_u", "v"] = qp.ub[:nu]
        m.bounds["lower", "_u", "de"] = 0.0

        self.N, self.nx = N, nx
        self._tvp = m.get_tvp_template()
        self._shaped = np.zeros(N)
        self._w = np.zeros(nx)
        for k in range(N + 1):
            self._tvp["_tvp", k, "hold"] = 1.0 if k < s.Nc else 0.0
            self._tvp["_tvp", k, "first"] = 1.0 if k == 0 else 0.0
        m.set_tvp_fun(self._tvp_fun)
        m.setup()
        if solver != "ipopt":
            opts = {"qpoases": {"printLevel": "none"},
                    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9,
                                      "max_iter": 20000}}}.get(solver, {})
            m.S = ca.qpsol("S", solver, m.nlp, opts)
        m.S = _Timed(m.S)
        self.m = m
        self._initialised = False
        self.last_status = ""

    def _tvp_fun(self, t_now):
        for k in range(self.N + 1):
            self._tvp["_tvp", k, "r"] = self._shaped[max(k - 1, 0)]
            self._tvp["_tvp", k, "w"] = self._w
        return self._tvp

    def step(self, x_hat, u_prev, reference, shaped, w):
        mpc = self.ref_mpc
        self._shaped[:] = (shaped - mpc.z_eq) / mpc._sz
        self._w[:] = 0.0 if w is None else np.asarray(w)[:self.nx] / mpc._sx
        x0 = np.concatenate([(x_hat[:self.nx] - mpc.x_eq) / mpc._sx,
                             (u_prev - mpc.u_eq) / mpc._su, [0.0]]).reshape(-1, 1)
        if not self._initialised:
            self.m.x0 = x0
            self.m.set_initial_guess()
            self._initialised = True
        u0 = np.asarray(self.m.make_step(x0)).ravel()
        u = u_prev + (u0[:3] * mpc._move_to_input) * mpc._su
        self.last_status = str(self.m.solver_stats.get("return_status", ""))
        return u, self.m.S.last_s, bool(self.m.solver_stats.get("success", False))


class _Timed:
    """A CasADi solver that keeps the wall time of its last call (``last_s``)."""

    def __init__(self, solver):
        self.solver, self.last_s = solver, float("nan")

    def __call__(self, **kwargs):
        t0 = time.perf_counter()
        out = self.solver(**kwargs)
        self.last_s = time.perf_counter() - t0
        return out

    def stats(self):
        return self.solver.stats()


class Shaper:
    """mcttool's rate limit, run once per sample for do-mpc (its state is the same in every
    mcttool controller: it depends only on the recorded inputs)."""

    def __init__(self, mpc):
        from mcttool.control.mpc import TrackingMPC

        self.mpc = TrackingMPC(mpc.model, mpc.settings).setup()

    def __call__(self, reference, x_hat):
        return self.mpc.shape_reference(reference, x_hat)


def replay(controllers, calls, shaper):
    """Interleaved replay; returns ``{name: {"t": [...], "solve": [...], "u": [...], "ok"}}``."""
    names = list(controllers)
    rec = {n: {"t": [], "solve": [], "u": [], "fails": 0} for n in names}
    for k, (x_hat, u_prev, reference, w) in enumerate(calls):
        shaped = shaper(reference, x_hat)
        order = names[k % len(names):] + names[:k % len(names)]
        for name in order:
            t0 = time.perf_counter()
            u, solve, ok = controllers[name].step(x_hat, u_prev, reference, shaped, w)
            dt = time.perf_counter() - t0
            r = rec[name]
            r["t"].append(dt)
            r["solve"].append(solve)
            r["u"].append(u)
            r["fails"] += not ok
    return rec


def summarise(rec, default, u_range):
    base_u = np.array(rec[default]["u"])
    out = {}
    for name, r in rec.items():
        t = np.array(r["t"]) * 1e6
        so = np.array(r["solve"]) * 1e6
        du = np.abs(np.array(r["u"]) - base_u) / u_range
        out[name] = {"step_median_us": float(np.median(t)),
                     "step_p99_us": float(np.percentile(t, 99)),
                     "solver_median_us": float(np.median(so)),
                     "solver_p99_us": float(np.percentile(so, 99)),
                     "outside_solver_median_us": float(np.median(t - so)),
                     "max_first_move_diff_rel_range": float(np.max(du)),
                     "sample_of_max_diff": int(np.argmax(np.max(du, axis=1))),
                     "median_first_move_diff_rel_range": float(np.median(np.max(du, axis=1))),
                     "failures": int(r["fails"]), "steps": len(t)}
    base = out[default]["step_median_us"]
    for r in out.values():
        r["ratio_to_default"] = r["step_median_us"] / base
    return out


def build_controllers(mpc, args):
    ctrls = {"mcttool proxsuite (default)": McttoolController(mpc)}
    try:
        import daqp  # noqa: F401
        ctrls["mcttool daqp"] = McttoolController(mpc, solver="daqp")
    except ImportError:
        print("daqp is not installed: no DAQP row", file=sys.stderr)
    ctrls["do-mpc + IPOPT"] = DoMPCController(mpc, "ipopt", args.ipopt_tol)
    for name in filter(None, args.qpsol.split(",")):
        ctrls[f"do-mpc + {name} (CasADi qpsol)"] = DoMPCController(mpc, name)
    if args.only:
        wanted = [w.strip() for w in args.only.split(",")]
        keep = {k: v for k, v in ctrls.items() if any(w in k for w in wanted)}
        if not keep:
            raise SystemExit(f"--only {args.only!r} matches none of {sorted(ctrls)}")
        ctrls = keep
    return ctrls


def print_table(results, n_steps, n_rec, source):
    print(f"{n_steps} samples replayed (of {n_rec} recorded), source: {source}")
    print(f"{'controller':38s} {'step med us':>12s} {'step p99 us':>12s} {'solver med':>11s} "
          f"{'solver p99':>11s} {'outside':>8s} {'ratio':>8s} {'max du/range':>13s} "
          f"{'fails':>6s}")
    for name, r in results.items():
        print(f"{name:38s} {r['step_median_us']:12.1f} {r['step_p99_us']:12.1f} "
              f"{r['solver_median_us']:11.1f} {r['solver_p99_us']:11.1f} "
              f"{r['outside_solver_median_us']:8.1f} {r['ratio_to_default']:8.2f} {r['max_first_move_diff_rel_range']:13.2e} "
              f"{r['failures']:6d}")


def ipopt_sweep_settings():
    """``{label: IPOPT options}`` of ``--ipopt-sweep``; the acceptable exit is at ``tol`` in
    all (IPOPT's own ``acceptable_tol`` is 1e-6)."""
    rows = {}
    for tol in (1e-10, 1e-11, 1e-12):
        base = {"tol": tol, "acceptable_tol": tol}
        if tol == 1e-10:
            rows[f"tol {tol:g}, IPOPT's bound_relax_factor and scaling"] = dict(base)
        rows[f"tol {tol:g}, bound_relax_factor 0"] = {**base, "bound_relax_factor": 0.0}
    for tol in (1e-10, 1e-11, 1e-12):
        rows[f"tol {tol:g}, bound_relax_factor 0, no scaling"] = {
            "tol": tol, "acceptable_tol": tol, "bound_relax_factor": 0.0,
            "nlp_scaling_method": "none"}
    for tol, dual in ((1e-11, 1e-11), (1e-10, 1e-8), (1e-10, 1e-9)):
        rows[f"tol {tol:g}, bound_relax_factor 0, dual_inf_tol {dual:g}"] = {
            "tol": tol, "acceptable_tol": tol, "bound_relax_factor": 0.0, "dual_inf_tol": dual}
    return rows


def parse_samples(text: str, n: int) -> tuple[int, int]:
    """``"A:B"`` -> ``(A, B)`` with ``0 <= A < B <= n``."""
    try:
        a, b = (int(x) for x in text.split(":"))
    except ValueError:
        raise SystemExit(f"--samples {text!r} is not of the form A:B") from None
    if not 0 <= a < b <= n:
        raise SystemExit(f"--samples {text}: need 0 <= A < B <= {n} (the recorded samples)")
    return a, b


def ipopt_sweep(mpc, calls, a: int, b: int):
    """do-mpc + IPOPT with each of :func:`ipopt_sweep_settings` on samples ``a:b``, started
    there (do-mpc's initial guess at sample ``a``, then its own warm start), interleaved with
    mcttool's default (run from sample 0, so its reference shaping is the recorded run's);
    the first moves are compared with mcttool's."""
    from mcttool.states import INPUT_NAMES

    ref, shaper = McttoolController(mpc), Shaper(mpc)
    for x_hat, u_prev, reference, w in calls[:a]:
        ref.step(x_hat, u_prev, reference, shaper(reference, x_hat), w)
    ctrls = {"mcttool proxsuite (default)": ref}
    for label, opts in ipopt_sweep_settings().items():
        ctrls[label] = DoMPCController(mpc, "ipopt", ipopt_options=opts)
    names = list(ctrls)
    rec = {n: {"u": [], "solve": [], "bad": []} for n in names}
    for k, (x_hat, u_prev, reference, w) in enumerate(calls[a:b]):
        shaped = shaper(reference, x_hat)
        for name in names[k % len(names):] + names[:k % len(names)]:
            c = ctrls[name]
            u, solve, ok = c.step(x_hat, u_prev, reference, shaped, w)
            rec[name]["u"].append(u)
            rec[name]["solve"].append(solve)
            if not ok:
                rec[name]["bad"].append((a + k, getattr(c, "last_status", "")))
    lim = mpc.limits
    base_u = np.array(rec[names[0]]["u"])
    out = {}
    for name in names[1:]:
        r = rec[name]
        du_all = np.abs(np.array(r["u"]) - base_u) / (lim.u_max - lim.u_min)
        du = np.max(du_all, axis=1)
        statuses = sorted({st for _, st in r["bad"]})
        out[name] = {"options": ipopt_sweep_settings()[name],
                     "max_first_move_diff_rel_range": float(np.max(du)),
                     "sample_of_max_diff": a + int(np.argmax(du)),
                     "input_of_max_diff": INPUT_NAMES[int(np.argmax(du_all[np.argmax(du)]))],
                     "samples_gt_1e-5": int(np.sum(du > 1e-5)),
                     "median_first_move_diff_rel_range": float(np.median(du)),
                     "not_successful": len(r["bad"]), "statuses": statuses,
                     "first_unsuccessful_sample": r["bad"][0][0] if r["bad"] else None,
                     "solver_median_ms": float(np.median(r["solve"])) * 1e3}
    return out


def move_sensitivity(mpc, calls, k: int, rel: float = 1e-5):
    """How flat the QP of sample ``k`` is along each first move: the optimal objective with
    that input's first move fixed ``rel`` of its range away from the optimum (the other
    variables re-optimised, quadprog), minus the optimum. Returns ``{input: dJ}`` and J."""
    from mcttool.control.qp_solvers import QuadprogSolver
    from mcttool.states import INPUT_NAMES

    ref = McttoolController(mpc)
    for x_hat, u_prev, reference, w in calls[:k + 1]:
        ref.mpc.make_step(x_hat, u_prev, reference, disturbance=w)
    sv, qp = ref.mpc.solver, ref.mpc.qp
    g, l, u = sv.g.copy(), sv.l.copy(), sv.u.copy()
    v_opt = QuadprogSolver(qp.H, qp.C, qp.lb, qp.ub).update_solve(g, l, u)[0]
    J_opt = qp.objective(v_opt, g)
    lim = mpc.limits
    out = {}
    for i, name in enumerate(INPUT_NAMES):
        # QP move variable i -> input: u = u_prev + v_i * move_to_input_i * su_i
        vi = v_opt[i] + rel * (lim.u_max[i] - lim.u_min[i]) / (mpc._move_to_input[i]
                                                               * mpc._su[i])
        r = np.setdiff1d(np.arange(qp.n), [i])
        sub = QuadprogSolver(qp.H[np.ix_(r, r)], qp.C[:, r], qp.lb[r], qp.ub[r])
        w_r = sub.update_solve(g[r] + qp.H[r, i] * vi, l - qp.C[:, i] * vi,
                               u - qp.C[:, i] * vi)[0]
        v = np.empty(qp.n)
        v[r], v[i] = w_r, vi
        out[name] = qp.objective(v, g) - J_opt
    return out, J_opt


def print_ipopt_sweep(results, a, b, load0, load1):
    print(f"do-mpc + IPOPT against mcttool's default on samples {a}:{b} "
          f"(IPOPT started at sample {a})")
    print(f"{'IPOPT settings (acceptable exit at tol)':58s} {'max du/range':>12s} "
          f"{'(sample)':>8s} {'input':>7s} {'n > 1e-5':>8s} {'median':>9s} {'not ok':>6s} "
          f"{'IPOPT ms':>8s}  statuses")
    for label, r in results.items():
        print(f"{label:58s} {r['max_first_move_diff_rel_range']:12.2e} "
              f"{r['sample_of_max_diff']:8d} {r['input_of_max_diff']:>7s} "
              f"{r['samples_gt_1e-5']:8d} "
              f"{r['median_first_move_diff_rel_range']:9.1e} {r['not_successful']:6d} "
              f"{r['solver_median_ms']:8.1f}  {', '.join(r['statuses'])}"
              + (f" (first at {r['first_unsuccessful_sample']})"
                 if r["first_unsuccessful_sample"] is not None else ""))
    print(f"load average before {load0[0]:.2f}, after {load1[0]:.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600, help="closed-loop samples to record")
    ap.add_argument("--replay", type=int, default=None,
                    help="replay only the first REPLAY samples (default all)")
    ap.add_argument("--only", default=None,
                    help="comma-separated parts of controller names to replay (alone)")
    ap.add_argument("--qpsol", default="",
                    help="comma-separated CasADi QP plugins for do-mpc's NLP, e.g. qpoases,osqp")
    ap.add_argument("--ipopt-tol", type=float, default=1e-12, help="IPOPT's tol")
    ap.add_argument("--ipopt-sweep", action="store_true",
                    help="compare IPOPT settings (do-mpc) with mcttool's moves on --samples")
    ap.add_argument("--samples", default="0:260",
                    help="sample range A:B of --ipopt-sweep (IPOPT started at A)")
    ap.add_argument("--move-sensitivity", type=int, default=None, metavar="K",
                    help="print how much each first move moved by 1e-5 of its range raises "
                         "the optimal objective of sample K's QP, and exit")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = ap.parse_args(argv)
    if not 20 <= args.steps <= 20000:
        raise SystemExit(f"--steps {args.steps} is outside [20, 20000]")
    try:
        import do_mpc  # noqa: F401
    except ImportError:
        print("do-mpc is not installed (pip install 'mcttool[bench]'): skipping the peer "
              "comparison", file=sys.stderr)
        return 0
    warnings.filterwarnings("ignore", category=FutureWarning)   # do-mpc's numpy notices
    from mcttool.cli_util import json_text
    load0 = os.getloadavg()
    mpc, calls, source = record_states(args.steps)
    if args.move_sensitivity is not None:
        k = args.move_sensitivity
        if not 0 <= k < len(calls):
            raise SystemExit(f"--move-sensitivity {k} is outside [0, {len(calls) - 1}]")
        dJ, J = move_sensitivity(mpc, calls, k)
        print(f"sample {k}: optimal J = {J:.6g}; first move fixed 1e-5 of its range away, "
              "the rest re-optimised: " + ", ".join(f"{n} dJ = {d:.2e}" for n, d in dJ.items()))
        return 0
    if args.ipopt_sweep:
        a, b = parse_samples(args.samples, len(calls))
        results = ipopt_sweep(mpc, calls, a, b)
        load1 = os.getloadavg()
        if args.json:
            sys.stdout.write(json_text({"ipopt_sweep": results, "samples": [a, b], "source": source,
                                        "load_average_before": load0,
                                        "load_average_after": load1}, indent=None))
        else:
            print_ipopt_sweep(results, a, b, load0, load1)
        return 0
    ctrls = build_controllers(mpc, args)
    todo = calls if args.replay is None else calls[:args.replay]
    print(f"replaying {len(todo)} samples on {len(ctrls)} controllers, interleaved ...",
          file=sys.stderr)
    rec = replay(ctrls, todo, Shaper(mpc))
    lim = mpc.limits
    default = next(iter(ctrls))
    results = summarise(rec, default, lim.u_max - lim.u_min)
    out = {"controllers": results, "default": default, "n_samples": len(todo),
           "source": source, "load_average_before": load0, "load_average_after": os.getloadavg(),
           "ipopt_tol": args.ipopt_tol}
    if args.json:
        sys.stdout.write(json_text(out, indent=None))
    else:
        print_table(results, len(todo), len(calls), source)
        print(f"load average before {load0[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
