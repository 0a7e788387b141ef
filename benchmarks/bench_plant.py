"""Plant benchmark: cost of one RHS evaluation per backend and wall time per simulated hour.

    python benchmarks/bench_plant.py [--json] [--hours H]

``rhs_us`` is the 13-state model's right-hand side (quasi-static cable) per call, from Python:
``lambdify`` and ``casadi`` through their backends, ``c`` the compiled function through ctypes with
prepared pointers, including the warm-started Newton solve of the cable nodes
(``c_given_nodes``: the generated function alone). ``wall_s_per_sim_hour`` integrates one hour
from the design trim at 2 s control steps (quasi-static: RK4, 0.1 s; lumped: ROS2, 0.05 s).
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import time

import numpy as np

from mcttool.cli_util import json_text
from mcttool.plant.backends import get_backend
from mcttool.plant import Plant
from mcttool.plant.simulator import NODE_MAXIT, NODE_TOL_N
from mcttool.plant.trim import trim_point


def _per_call_us(fn, n_min=200, t_min=0.5):
    fn()
    n, t0 = 0, time.perf_counter()
    while n < n_min or time.perf_counter() - t0 < t_min:
        fn()
        n += 1
    return (time.perf_counter() - t0) / n * 1e6


def bench_rhs(trim) -> dict:
    plant = Plant(trim.params, cable="quasi_static")
    x, u, e, p = trim.x_eq.copy(), trim.u_eq.copy(), trim.e_eq.copy(), plant.p
    n = plant.solve_nodes(x, e)
    out = {}
    lam = get_backend("quasi_static", "lambdify")
    out["lambdify"] = _per_call_us(lambda: lam.f(x, u, e, p, n=n), n_min=20)
    cas = get_backend("quasi_static", "casadi")
    out["casadi"] = _per_call_us(lambda: cas.f(x, u, e, p, n=n))
    c = get_backend("quasi_static", "c")
    P = ctypes.POINTER(ctypes.c_double)
    ptr = [a.ctypes.data_as(P) for a in (x, n, u, e, p)]
    xdot = np.empty(13)
    pout = xdot.ctypes.data_as(P)
    fq, fn = c.lib.mct_qs_f, c.lib.mct_quasi_static_f
    tol, maxit = ctypes.c_double(NODE_TOL_N), ctypes.c_int(NODE_MAXIT)
    out["c"] = _per_call_us(lambda: fq(*ptr, tol, maxit, pout), n_min=20000)
    out["c_given_nodes"] = _per_call_us(lambda: fn(*ptr, pout), n_min=20000)
    return out


def bench_sim(trim, hours: float) -> dict:
    out = {}
    u = trim.u_eq.copy()
    u[:2] += 0.02
    for cable in ("quasi_static", "lumped"):
        plant = Plant(trim.params, cable=cable)
        x = plant.expand_state(trim.x_eq, trim.e_eq)
        steps = int(round(hours * 3600 / 2.0))
        t0 = time.perf_counter()
        for k in range(steps):
            x = plant.step(x, u, trim.e_eq, 2.0, t=2.0 * k)
        out[cable] = (time.perf_counter() - t0) / hours
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--hours", type=float, default=1.0, help="simulated hours per cable")
    args = ap.parse_args(argv)
    trim = trim_point(1.6, depth=50.0)
    res = {"rhs_us": bench_rhs(trim), "wall_s_per_sim_hour": bench_sim(trim, args.hours)}
    if args.json:
        sys.stdout.write(json_text(res, indent=None))
        return 0
    print(f"{'RHS (13-state)':<28}{'us/call':>10}")
    for k, v in res["rhs_us"].items():
        print(f"  {k:<26}{v:>10.2f}")
    print(f"{'plant, 1 h simulated':<28}{'wall s':>10}")
    for k, v in res["wall_s_per_sim_hour"].items():
        print(f"  {k:<26}{v:>10.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
