"""Cost of the compiled driver's linear-wave kinematics, and its results against another build.

    python benchmarks/bench_wave_kernel.py [--reps N] [--study] [--reference-rev REV |
                                            --reference-lib PATH] [--json]

The study's sea (50 frequencies x 7 directions, a ``series`` state) on the lumped-cable plant
near its 50 m trim, after 200 s of motion in that sea (``--study``: instead the state, sea and
time a ``run_one`` of the study captures at its step after t = 1000 s, ~1 min). Per call, in us
(the fastest of 7 rounds of ``--reps`` calls through ctypes, ``points_28`` a tenth and the steps
a twentieth of them; with a reference the two builds take turns round by round):

``line_11``        ``mct_env_waves_line`` along the main body's 11 drag stations (velocities and
                   accelerations);
``points_28``      ``mct_env_waves`` at the 28 load points (velocities, accelerations, gradients);
``call``           ``mct_env_waves_line`` in calm water: the ctypes overhead in the two above;
``ros2_waves``     one 2 s ``mct_lumped_ros2_w`` step (20 sub-steps of 0.1 s) in the sea;
``ros2_calm``      the same step in the same current without the sea;
``ros2_waves_consistent``  the step with the ``consistent`` physics' wave switches (waves on
                   the cable nodes, station accelerations).

With a reference build (``--reference-rev REV``: ``mct_driver.c`` of the git revision REV,
compiled with the generated code and the ``CFLAGS`` of REV's ``backends.py``, the baseline
instruction set, into a temporary folder: ``--reference-rev HEAD`` is this build without
AVX2; or ``--reference-lib``: a compiled lumped library) the same table for it, and the
largest differences of the results: wave velocities, accelerations and gradients at the load
points at 200 times (relative to the largest magnitude), and the state after the 2 s steps
(relative per state, against max(|x|, 1e-3)).
"""

from __future__ import annotations

import argparse
import ast
import ctypes
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parents[1]
_d = ctypes.POINTER(ctypes.c_double)


def _ptr(a):
    return a.ctypes.data_as(_d)


def _setup_direct():
    """Plant, state, input, packed sea, packed calm, chord e, time: 200 s in the study's sea."""
    from mcttool.plant import Plant
    from mcttool.plant.environment import ProfileEnvironment
    from mcttool.plant.trim import trim_point
    from mcttool.sim.sea_states import sea_schedule

    trim = trim_point(1.6, depth=50.0)
    plant = Plant(trim.params, cable="lumped")
    sea = sea_schedule("series", seed=0).at(0.0)
    env = ProfileEnvironment.linear(trim.e_eq, 50.0, sea=sea)
    x = plant.expand_state(trim.x_eq, trim.e_eq)
    t = 0.0
    for _ in range(100):
        x = plant.step(x, trim.u_eq, env, 2.0, t=t)
        t += 2.0
    return plant, x, trim.u_eq.copy(), env, t


def _setup_study():
    """The same from a study run (``run_one``), captured at its first step after t = 1000 s."""
    from mcttool.plant import simulator
    from mcttool.sim.run import run_one
    from mcttool.sim.study import StudyConfig

    got = {}
    orig = simulator.Plant._step_native_env

    def spy(self, x, u, env, packed, t, dt, nsub, method):
        if t > 1000.0 and "x" not in got and env.sea is not None and not env.sea.calm:
            got.update(plant=self, x=np.array(x), u=np.array(u), env=env, t=float(t))
        return orig(self, x, u, env, packed, t, dt, nsub, method)

    simulator.Plant._step_native_env = spy
    try:
        config = StudyConfig(hours=1.0, profiles=("winter",), planners=("fixed_50m",),
                             forecaster="persistence")
        run_one(config, "winter", "fixed_50m")
    finally:
        simulator.Plant._step_native_env = orig
    return got["plant"], got["x"], got["u"], got["env"], got["t"]


def _reference_lib(rev: str, plant, tmp: Path) -> Path:
    """Compile REV's driver with this checkout's generated lumped code and REV's CFLAGS."""
    from mcttool.plant.backends import c_compiler, generated_dir, variant_info

    drv = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:mcttool/_native/mct_driver.c"],
                         capture_output=True, text=True, check=True).stdout
    be = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:mcttool/plant/backends.py"],
                        capture_output=True, text=True, check=True).stdout
    cflags = next(ast.literal_eval(n.value) for n in ast.parse(be).body
                  if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "CFLAGS")
    (tmp / "mct_driver.c").write_text(drv)
    src = generated_dir() / variant_info(plant.cable)["sources"]["c"]
    lib = tmp / "libref.so"
    subprocess.run([c_compiler(), *cflags, "-DMCT_LUMPED", f"-I{src.parent}", str(src),
                    str(tmp / "mct_driver.c"), "-o", str(lib), "-lm"], check=True)
    return lib


class Kernel:
    """One compiled lumped library and the calls of the table on fixed inputs."""

    def __init__(self, lib, plant, x, u, env, t):
        self.lib, self.plant = lib, plant
        for name in ("mct_env_waves", "mct_env_waves_line", "mct_lumped_ros2_w"):
            getattr(lib, name).restype = ctypes.c_int
        P = plant.params
        self.x, self.u, self.t = np.array(x, dtype=float), np.array(u, dtype=float), float(t)
        self.packed = env.pack(P.g, P.h_wave, bool(P.sw_wave_deep_water_k))
        self.packed_consistent = env.pack(P.g, P.h_wave, bool(P.sw_wave_deep_water_k),
                                          waves_on_cable=True, accelerations=True)
        self.calm = env.with_sea(None).pack(P.g, P.h_wave)
        self.e_jac = env.chord_e(float(x[9]), P.z_anchor)
        self.p = plant.p
        self.P = np.empty(3 * 28)
        lib.mct_lumped_load_points(_ptr(self.x), _ptr(self.p), _ptr(self.P))
        self.npts = self.P.size // 3
        self.P0 = self.P[3:6].copy()
        self.dP = self.P[6:9] - self.P[3:6]
        self.vel, self.acc, self.grad = (np.empty(3 * self.npts) for _ in range(3))
        self.xs = np.empty_like(self.x)

    def line(self, packed, t, npts=11):
        rc = self.lib.mct_env_waves_line(_ptr(packed), ctypes.c_double(t), _ptr(self.P0),
                                         _ptr(self.dP), ctypes.c_int(npts), _ptr(self.vel),
                                         _ptr(self.acc))
        assert rc == 0
        return self.vel[:3 * npts].copy(), self.acc[:3 * npts].copy()

    def points(self, t):
        rc = self.lib.mct_env_waves(_ptr(self.packed), ctypes.c_double(t), _ptr(self.P),
                                    ctypes.c_int(self.npts), _ptr(self.vel), _ptr(self.acc),
                                    _ptr(self.grad))
        assert rc == 0
        return self.vel.copy(), self.acc.copy(), self.grad.copy()

    def ros2(self, packed, t):
        self.xs[:] = self.x
        rc = self.lib.mct_lumped_ros2_w(_ptr(self.xs), _ptr(self.u), _ptr(packed),
                                        _ptr(self.e_jac), _ptr(self.p), ctypes.c_double(t),
                                        ctypes.c_double(2.0), ctypes.c_int(20))
        assert rc == 0
        return self.xs.copy()

    def cases(self, reps: int) -> dict:
        """name: (call, calls per round) of the table's timings."""
        lib, t = self.lib, ctypes.c_double(self.t)
        pk, cons, calm = _ptr(self.packed), _ptr(self.packed_consistent), _ptr(self.calm)
        P0, dP, P, ej, p, u = map(_ptr, (self.P0, self.dP, self.P, self.e_jac, self.p, self.u))
        vel, acc, grad, xs = map(_ptr, (self.vel, self.acc, self.grad, self.xs))
        n11, npt, dt, nsub = ctypes.c_int(11), ctypes.c_int(self.npts), ctypes.c_double(2.0), \
            ctypes.c_int(20)
        fl, fp, fr = lib.mct_env_waves_line, lib.mct_env_waves, lib.mct_lumped_ros2_w
        x0 = self.x

        def ros2(env):
            def call():
                self.xs[:] = x0
                fr(xs, u, env, ej, p, t, dt, nsub)
            return call

        return {"line_11": (lambda: fl(pk, t, P0, dP, n11, vel, acc), reps),
                "points_28": (lambda: fp(pk, t, P, npt, vel, acc, grad), max(1, reps // 10)),
                "call": (lambda: fl(calm, t, P0, dP, n11, vel, acc), reps),
                "ros2_waves": (ros2(pk), max(1, reps // 20)),
                "ros2_calm": (ros2(calm), max(1, reps // 20)),
                "ros2_waves_consistent": (ros2(cons), max(1, reps // 20))}


def timings(kernels: dict, reps: int, rounds: int = 7) -> dict:
    """Per kernel and case the fastest round's time per call, us; the kernels take turns
    round by round, so that a change of the machine's load reaches all of them alike."""
    cases = {name: k.cases(reps) for name, k in kernels.items()}
    best = {name: dict.fromkeys(c, np.inf) for name, c in cases.items()}
    for _ in range(rounds):
        for name, c in cases.items():
            for case, (fn, n) in c.items():
                t0 = time.perf_counter()
                for _ in range(n):
                    fn()
                best[name][case] = min(best[name][case], (time.perf_counter() - t0) / n * 1e6)
    return best


def differences(a: Kernel, b: Kernel) -> dict:
    """Largest differences of b's results from a's."""
    rng = np.random.default_rng(1)
    times = a.t + rng.uniform(-600.0, 600.0, 200)
    worst = {"points_velocity": 0.0, "points_acceleration": 0.0, "points_gradient": 0.0,
             "line_velocity": 0.0, "line_acceleration": 0.0}
    for t in times:
        for name, ra, rb in zip(("points_velocity", "points_acceleration", "points_gradient"),
                                a.points(t), b.points(t)):
            worst[name] = max(worst[name], np.abs(ra - rb).max() / np.abs(ra).max())
        for name, ra, rb in zip(("line_velocity", "line_acceleration"), a.line(a.packed, t),
                                b.line(b.packed, t)):
            worst[name] = max(worst[name], np.abs(ra - rb).max() / np.abs(ra).max())
    for name, pa, pb in (("ros2_state_waves", a.packed, b.packed),
                         ("ros2_state_consistent", a.packed_consistent, b.packed_consistent),
                         ("ros2_state_calm", a.calm, b.calm)):
        xa, xb = a.ros2(pa, a.t), b.ros2(pb, b.t)
        worst[name] = float(np.max(np.abs(xa - xb) / np.maximum(np.abs(xa), 1e-3)))
    return {k: float(v) for k, v in worst.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=4000, help="calls per round (ROS2: / 20)")
    ap.add_argument("--study", action="store_true", help="capture the state from run_one")
    ref = ap.add_mutually_exclusive_group()
    ref.add_argument("--reference-rev", help="git revision whose driver to compare against")
    ref.add_argument("--reference-lib", help="a compiled lumped library to compare against")
    ap.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    args = ap.parse_args(argv)

    plant, x, u, env, t = _setup_study() if args.study else _setup_direct()
    kernels = {"this": Kernel(plant.backend.lib, plant, x, u, env, t)}
    with tempfile.TemporaryDirectory() as tmp:
        lib = (_reference_lib(args.reference_rev, plant, Path(tmp)) if args.reference_rev
               else args.reference_lib)
        if lib:
            kernels["reference"] = Kernel(ctypes.CDLL(str(lib)), plant, x, u, env, t)
        res = {"load_avg_1min": os.getloadavg()[0], "t_s": t,
               "components": int(kernels["this"].packed[1] * kernels["this"].packed[2]),
               "us_per_call": timings(kernels, args.reps)}
        if lib:
            res["reference"] = args.reference_rev or str(lib)
            res["max_relative_difference"] = differences(kernels["reference"], kernels["this"])
    if args.json:
        from mcttool.cli_util import json_text
        sys.stdout.write(json_text(res, indent=1))
        return 0
    print(f"load average {res['load_avg_1min']:.2f}; sea of {res['components']} components, "
          f"t = {t:.0f} s")
    names = list(res["us_per_call"]["this"])
    cols = list(kernels)
    print(f"{'us per call':<24}" + "".join(f"{c:>12}" for c in cols))
    for n in names:
        print(f"{n:<24}" + "".join(f"{res['us_per_call'][c][n]:>12.2f}" for c in cols))
    if lib:
        print(f"\nlargest relative differences from the reference ({res['reference']}):")
        for k, v in res["max_relative_difference"].items():
            print(f"  {k:<26}{v:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
