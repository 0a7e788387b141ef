"""The nonlinear plant: the generated 7-DOF turbine model with a mooring cable, integrated.

>>> from mcttool.plant import Plant
>>> plant = Plant(cable="quasi_static")            # doctest: +SKIP
>>> x1 = plant.step(x0, u, e, dt=2.0)               # doctest: +SKIP

Two cable kinds share one derivation (:mod:`mcttool.derivation.model`); each is generated at the
reference's 5 elements, the quasi-static one also finer (``"quasi_static_n20"``, see
``mcttool.derivation.codegen.VARIANTS``):

``"lumped"``        the reference model's lumped-mass cable: 13 paper states + interior node
                    positions and velocities (``plant.state_names``). With the as-coded node mass
                    (18.4 kg) the node modes sit near 265 rad/s, so the default integrator is the
                    linearly implicit Rosenbrock-W method ROS2 (L-stable, compiled).
``"quasi_static"``  the 13 paper states; the interior nodes are in static equilibrium at every
                    instant (fact sheet §6.3), solved by Newton (warm-started from the previous
                    solution, which only speeds the solve up). Default integrator: RK4.

Inputs ``u = [B_f, B_a, tau_em]`` (air fill fractions in [0, 1]; torque on the rotor, N m) and
environment ``e = [U_c, dU_dz, chi_c]`` (:mod:`mcttool.states`), or, for :meth:`Plant.step`,
:meth:`Plant.simulate`, :meth:`Plant.rhs` and :meth:`Plant.outputs`, a
:class:`~mcttool.plant.environment.ProfileEnvironment` (current profile over depth, optionally
with a sea state), evaluated at every load point and integrator stage by the compiled driver
(``t`` is then the absolute time of the wave phases). Everything SI.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import xarray as xr

from mcttool.plant.backends import (CBackend, get_backend, manifest, variant_for, variant_info,
                                    variants)
from mcttool.plant.environment import SUBSTEPS_PER_PERIOD, ProfileEnvironment, is_environment
from mcttool.params import Params
from mcttool.states import (ENV_NAMES, ENV_UNITS, INPUT_NAMES, INPUT_UNITS, N_STATES,
                            STATE_LONG_NAMES, STATE_NAMES, STATE_UNITS)

#: Largest cable strain accepted before a geometry counts as "the cable cannot reach".
MAX_CABLE_STRAIN = 0.03
#: Node-balance tolerance of the quasi-static cable (N) and its iteration limit.
NODE_TOL_N = 1e-5
NODE_MAXIT = 50
#: Bounds beyond which an integration counts as diverged.
DIVERGED_PITCH_RAD = np.deg2rad(80.0)
DIVERGED_DEPTH_MARGIN_M = 50.0

OUTPUT_UNITS = {"cable_tension": "N", "rotor_torque": "N m", "rotor_thrust": "N",
                "tip_speed_ratio": "1", "rotor_power": "W", "C_P": "1", "C_T": "1",
                "axial_inflow": "m/s", "cable_fx": "N", "cable_fy": "N", "cable_fz": "N",
                "generator_torque": "N m"}


@dataclass(frozen=True)
class IntegratorSettings:
    """How :meth:`Plant.step` integrates.

    Attributes
    ----------
    method : {"ros2", "rk4", "radau", "bdf"}
        ``ros2`` (lumped default) and ``rk4`` (quasi-static default) are fixed-step and compiled;
        ``radau``/``bdf`` are scipy's adaptive implicit solvers with the generated Jacobian.
    max_substep : float
        Largest fixed sub-step, s.
    rtol, atol : float
        Tolerances of the adaptive methods.
    """

    method: str
    max_substep: float
    rtol: float = 1e-8
    atol: float = 1e-8


DEFAULT_INTEGRATOR = {
    "lumped": IntegratorSettings("ros2", 0.05),
    "quasi_static": IntegratorSettings("rk4", 0.1),
}


#: Most sub-steps of one step: the compiled drivers count them in a C int, which a larger count
#: would wrap (``ctypes.c_int`` keeps the low 32 bits: 2e300 sub-steps became 0, no step at all).
MAX_SUBSTEPS = 2**31 - 1


def _substeps(dt: float, max_substep: float) -> int:
    """Sub-steps of a step of ``dt`` s with sub-steps of at most ``max_substep`` s.

    Raises
    ------
    ValueError
        ``max_substep`` is not a finite number > 0, or the count exceeds :data:`MAX_SUBSTEPS`.
    """
    try:
        ok = math.isfinite(max_substep) and max_substep > 0
    except TypeError:
        ok = False
    if not ok:
        raise ValueError(f"IntegratorSettings.max_substep = {max_substep!r} s must be a finite "
                         "number > 0")
    n = max(1, math.ceil(dt / max_substep - 1e-9))
    if n > MAX_SUBSTEPS:
        raise ValueError(f"IntegratorSettings.max_substep = {max_substep:g} s cuts a {dt:g} s "
                         f"step into {n:.3g} sub-steps, more than the {MAX_SUBSTEPS} the compiled "
                         f"driver counts (allowed: >= {dt / MAX_SUBSTEPS:.3g} s)")
    return n


class Plant:
    """The nonlinear turbine plant.

    Parameters
    ----------
    params : Params, optional
        Parameter set (default: the as-coded preset, or ``physics``).
    cable : str
        A generated variant: ``"lumped"``, ``"quasi_static"`` or a finer one such as
        ``"quasi_static_n20"`` (:func:`mcttool.plant.backends.variants`). A preset (no
        ``params``) takes the variant's element count; ``params`` with another ``n_cable`` pick
        the variant of the same kind with that count.
    backend : {"auto", "c", "casadi", "lambdify"}
        ``auto``: compiled C, falling back to CasADi when no compiler is available.
    physics : {"as_coded", "consistent"}
        Preset used when ``params`` is not given.
    integrator : IntegratorSettings, optional
    """

    def __init__(self, params: Params | None = None, cable: str = "lumped",
                 backend: str = "auto", physics: str = "as_coded",
                 integrator: IntegratorSettings | None = None):
        self.params, cable = _params_for_variant(params, physics, cable)
        self.cable = cable
        info = variant_info(cable)
        self.kind = info["kind"]
        self.backend = get_backend(cable, backend)
        if info["n_strips"] != self.params.n_strips:
            raise ValueError(f"params.n_strips = {self.params.n_strips} differs from the "
                             f"generated code's {info['n_strips']} drag strips (set n_strips = "
                             f"{info['n_strips']}, or change the derivation and run "
                             "`mcttool regen`)")
        self.state_names: tuple[str, ...] = tuple(info["state_names"])
        self.nx = info["nx"]
        self.n_nodes = self.params.n_cable - 1
        self.p = self.params.to_vector()
        self.integrator = integrator or DEFAULT_INTEGRATOR[self.kind]
        self._nodes: np.ndarray | None = None      # warm start of the quasi-static node solve
        self._qs_backend = None                    # node solver for expand_state
        self._valid_state = None                   # (bytes, params) validate_state last passed

    # -----------------------------------------------------------------------------------------
    # validation
    # -----------------------------------------------------------------------------------------
    def validate_state(self, x) -> np.ndarray:
        """Check a state vector; returns it as float64. Raises ValueError naming the problem."""
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (self.nx,):
            raise ValueError(f"state has shape {x.shape}, expected ({self.nx},) for the "
                             f"{self.cable} plant ({', '.join(self.state_names[:13])}, ...)")
        # the loop records the cable tension and then steps the same state: checked once
        key = (x.tobytes(), self.params)
        last = self._valid_state
        if last is not None and last[0] == key[0] and last[1] is key[1]:
            return x
        bad = ~np.isfinite(x)
        if bad.any():
            names = [self.state_names[i] for i in np.flatnonzero(bad)]
            raise ValueError(f"state entries {names} are not finite")
        depth = x[STATE_NAMES.index("z")]
        if depth < 0.0:
            raise ValueError(f"depth z = {depth:g} m is above the surface (allowed 0 to "
                             f"{self.params.z_anchor:g} m)")
        if depth > self.params.z_anchor:
            raise ValueError(f"depth z = {depth:g} m is below the seabed at "
                             f"{self.params.z_anchor:g} m")
        self._check_cable_reach(x)
        self._valid_state = key
        return x

    def _check_cable_reach(self, x) -> None:
        P = self.params
        phi, theta, psi = (float(v) for v in x[10:13])
        # the attachment point r + Rzyx(phi, theta, psi) [x_cap, 0, z_cap]: the first and third
        # columns of the rotation (mcttool.kinematics.Rzyx), in scalars (once per sample)
        cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        xc, zc = P.x_cap, P.z_cap
        cap = (float(x[7]) + cpsi * cth * xc + (spsi * sphi + cpsi * cphi * sth) * zc,
               float(x[8]) + spsi * cth * xc + (-cpsi * sphi + sth * spsi * cphi) * zc,
               float(x[9]) - sth * xc + cth * cphi * zc)
        dist = math.hypot(cap[0], cap[1], cap[2] - P.z_anchor)
        reach = P.L_cable * (1 + MAX_CABLE_STRAIN)
        if dist > reach:
            raise ValueError(f"the cable ({P.L_cable:.1f} m, at most {MAX_CABLE_STRAIN:.0%} "
                             f"stretch: {reach:.1f} m) cannot reach the attachment point "
                             f"{dist:.1f} m from the anchor")

    @staticmethod
    def validate_input(u) -> np.ndarray:
        """Check ``u = [B_f, B_a, tau_em]``."""
        u = np.ascontiguousarray(u, dtype=float)
        if u.shape != (3,):
            raise ValueError(f"input has shape {u.shape}, expected (3,) = {INPUT_NAMES}")
        if not np.isfinite(u).all():
            raise ValueError(f"input {u.tolist()} is not finite")
        for k in range(2):
            if not 0.0 <= u[k] <= 1.0:
                raise ValueError(f"fill fraction {INPUT_NAMES[k]} = {u[k]:g} is outside [0, 1]")
        return u

    @staticmethod
    def validate_env(e) -> np.ndarray:
        """Check ``e = [U_c, dU_dz, chi_c]``."""
        e = np.ascontiguousarray(e, dtype=float)
        if e.shape != (3,):
            raise ValueError(f"environment has shape {e.shape}, expected (3,) = {ENV_NAMES}")
        if not np.isfinite(e).all():
            raise ValueError(f"environment {e.tolist()} is not finite")
        if not 0.0 <= e[0] <= 4.0:
            raise ValueError(f"current speed U_c = {e[0]:g} m/s is outside [0, 4] m/s")
        if abs(e[1]) > 0.1:
            raise ValueError(f"current shear dU_dz = {e[1]:g} 1/s is outside [-0.1, 0.1] 1/s")
        return e

    # -----------------------------------------------------------------------------------------
    # quasi-static node solve
    # -----------------------------------------------------------------------------------------
    def straight_cable_nodes(self, x) -> np.ndarray:
        """Interior node positions on the straight line anchor -> attachment point (m, NED)."""
        from mcttool.kinematics import Rzyx

        P = self.params
        phi, theta, psi = x[10:13]
        cap = x[7:10] + Rzyx(phi, theta, psi) @ np.array([P.x_cap, 0.0, P.z_cap])
        anchor = np.array([0.0, 0.0, P.z_anchor])
        k = np.arange(1, self.n_nodes + 1)[:, None] / P.n_cable
        return (anchor + k * (cap - anchor)).ravel()

    def catenary_cable_nodes(self, x, e=None) -> np.ndarray:
        """Interior node positions of the cable at rest in still water (m, NED).

        The discrete elastic catenary with seabed contact between the anchor and the attachment
        point (:mod:`mcttool.plant.catenary`), in the vertical plane through both; the starting
        guess of :meth:`solve_nodes`. The axial stiffness is the model's: ``K l_e`` with the
        element spring ``K`` (as coded ``EA/l``, so ``EA/N``).
        """
        from mcttool.kinematics import Rzyx
        from mcttool.plant.catenary import catenary_nodes

        P = self.params
        cap = x[7:10] + Rzyx(*x[10:13]) @ np.array([P.x_cap, 0.0, P.z_cap])
        s = P.sw_cable_as_coded
        EA = s * P.EA_cable / P.n_cable + (1 - s) * P.EA_cable
        w = (P.mu_cable - P.mud_cable) * P.g
        chi = 0.0 if e is None else float(e[2])
        nodes = catenary_nodes([0.0, 0.0, P.z_anchor], cap, P.L_cable, w, EA, P.n_cable,
                               current_dir=(np.cos(chi), np.sin(chi)))
        return nodes.ravel()

    def solve_nodes(self, x13, e, guess=None) -> np.ndarray:
        """Interior node positions in static equilibrium for a 13-state ``x13`` (Newton).

        Starts from ``guess``, else the previous solution, else the catenary; when
        plain Newton fails there, damped Newton from that start and then from the catenary.

        Raises
        ------
        RuntimeError
            Newton did not converge (with the residual).
        """
        if is_environment(e):
            return self._solve_nodes_env(x13, e, guess=guess)
        be = self._node_backend()
        x13 = np.ascontiguousarray(x13[:N_STATES], dtype=float)
        if self.params.load_cable == 0.0:
            return self.straight_cable_nodes(x13)   # cable switched off: nodes do not matter
        e = np.ascontiguousarray(e, dtype=float)
        if guess is None:
            guess = self._nodes if self._nodes is not None else self.catenary_cable_nodes(x13, e)
        n = np.array(guess, dtype=float)
        start = n.copy()
        converged = False
        if isinstance(be, CBackend):
            it = be.lib.mct_qs_solve_nodes(*(_ptr(a) for a in (x13, e, self.p, n)),
                                           ctypes.c_double(NODE_TOL_N), ctypes.c_int(NODE_MAXIT))
            converged = it >= 0
        if not converged:
            # Plain Newton failed (or no compiled backend): damped Newton with backtracking
            # from the warm start, then from the catenary.
            for begin in (start, self.catenary_cable_nodes(x13, e)):
                n, converged, rmax = self._damped_newton(be, x13, e, begin)
                if converged:
                    break
            if not converged:
                raise RuntimeError(f"cable node balance did not converge; max residual "
                                   f"{rmax:.3g} N at x = {np.round(x13, 4).tolist()}")
        if self.kind == "quasi_static":
            self._nodes = n.copy()
        return n

    def _solve_nodes_env(self, x13, env: ProfileEnvironment, guess=None, t: float = 0.0,
                         packed=None) -> np.ndarray:
        """Interior node positions in static equilibrium in a profile / sea at time ``t``:
        Newton in the compiled driver (water at the nodes refreshed every iteration), from the
        warm start, or from the equilibrium in the linear profile fitted at the turbine."""
        be = self._node_backend()
        if not isinstance(be, CBackend):
            raise ValueError("a ProfileEnvironment needs the compiled backend ('c')")
        x13 = np.ascontiguousarray(x13[:N_STATES], dtype=float)
        packed = self.pack_environment(env) if packed is None else packed
        maxit = NODE_MAXIT if self.params.load_cable else 0
        w = np.empty(manifest()["variants"]["quasi_static"]["water"]["nw"])
        starts = [] if guess is None else [np.asarray(guess, dtype=float)]
        if self.cable == "quasi_static" and self._nodes is not None:
            starts.append(self._nodes)
        for start in starts + [None]:
            if start is None:
                start = self.solve_nodes(x13, env.equivalent_e(float(x13[STATE_NAMES.index("z")])))
            n = np.array(start, dtype=float)
            rc = be.lib.mct_qs_water(_ptr(x13), _ptr(n), _ptr(packed), _ptr(self.p),
                                     ctypes.c_double(t), ctypes.c_double(NODE_TOL_N),
                                     ctypes.c_int(maxit), _ptr(w))
            if rc == 0:
                if self.cable == "quasi_static":
                    self._nodes = n.copy()
                return n
        raise RuntimeError(f"cable node balance in the profile did not converge (code {rc}) at "
                           f"x = {np.round(x13, 4).tolist()}")

    def pack_environment(self, env: ProfileEnvironment) -> np.ndarray:
        """The driver's flat environment array for this plant's parameters (wave switches)."""
        last = self.__dict__.get("_packed_last")
        P = self.params
        if last is not None and last[0] is env and last[1] is P:
            return last[2]       # the loop records and steps with the same environment
        coded = bool(P.sw_waves_as_coded)
        packed = env.pack(P.g, P.h_wave, bool(P.sw_wave_deep_water_k),
                          waves_on_cable=not coded, accelerations=not coded)
        packed.setflags(write=False)
        self._packed_last = (env, P, packed)
        return packed

    def _packed(self, env: ProfileEnvironment):
        """``(pack_environment(env), its address)``; the address is kept with the array."""
        packed = self.pack_environment(env)
        memo = self.__dict__.get("_packed_address")
        if memo is None or memo[0] is not packed:
            packed = np.ascontiguousarray(packed, dtype=float)
            memo = self._packed_address = (packed, ctypes.c_void_p(packed.ctypes.data))
        return memo

    def _buffers(self) -> "_NativeBuffers":
        buf = self.__dict__.get("_native_buffers")
        if buf is None or buf.p_source is not self.p:
            buf = self._native_buffers = _NativeBuffers(self.nx, len(manifest()["outputs"]),
                                                        self.p)
        return buf

    def check_sea(self, env: ProfileEnvironment, dt: float,
                  settings: IntegratorSettings | None = None) -> None:
        """Raise ValueError if the integrator's sub-step cannot resolve the sea's shortest wave."""
        s = settings or self.integrator
        sea = env.sea
        if sea is None or sea.calm:
            return
        h = dt / max(1, int(np.ceil(dt / s.max_substep - 1e-9)))
        limit = sea.shortest_period / SUBSTEPS_PER_PERIOD
        if h > limit * (1 + 1e-9):
            raise ValueError(f"the sea state's shortest wave period {sea.shortest_period:.3g} s "
                             f"(omega_max = {sea.omega_max:g} rad/s) needs integrator sub-steps "
                             f"<= {limit:.3g} s (period / {SUBSTEPS_PER_PERIOD}); the step uses "
                             f"{h:.3g} s (IntegratorSettings.max_substep)")

    def _damped_newton(self, be, x13, e, n):
        """Newton with a backtracking line search on the node balance; (n, converged, rmax)."""
        res = be.residual(x13, n, e, self.p)
        rmax = np.max(np.abs(res["r"]))
        for _ in range(4 * NODE_MAXIT):
            if rmax <= NODE_TOL_N:
                return n, True, rmax
            step = np.linalg.lstsq(res["r_n"], -res["r"], rcond=None)[0]
            t = 1.0
            while t > 1e-8:
                trial = n + t * step
                res_t = be.residual(x13, trial, e, self.p)
                r_t = np.max(np.abs(res_t["r"]))
                if np.isfinite(r_t) and r_t < (1 - 1e-4 * t) * rmax:
                    n, res, rmax = trial, res_t, r_t
                    break
                t *= 0.5
            else:
                return n, False, rmax
        return n, rmax <= NODE_TOL_N, rmax

    def _node_backend(self):
        if self.kind == "quasi_static":
            return self.backend
        if self._qs_backend is None:
            self._qs_backend = get_backend(variant_for("quasi_static", self.params.n_cable),
                                           self.backend.name)
        return self._qs_backend

    def expand_state(self, x13, e, node_velocities=None, nodes_guess=None) -> np.ndarray:
        """Full state of this plant from the 13 paper states.

        For the lumped cable the interior nodes are put at their static equilibrium (at rest,
        or with the given velocities), found by Newton from ``nodes_guess`` (e.g. a trim's
        nodes) or the catenary; for the quasi-static plant ``x13`` is returned.
        """
        x13 = np.asarray(x13, dtype=float)[:N_STATES]
        if self.kind == "quasi_static":
            return x13.copy()
        e = e if is_environment(e) else self.validate_env(e)
        n = self.solve_nodes(x13, e, guess=nodes_guess)
        vel = np.zeros(3 * self.n_nodes) if node_velocities is None else node_velocities
        return np.concatenate([x13, n, vel])

    # -----------------------------------------------------------------------------------------
    # evaluation
    # -----------------------------------------------------------------------------------------
    def rhs(self, x, u, e, t: float = 0.0) -> np.ndarray:
        """State derivative ``dx/dt`` (validated inputs; ``t`` matters for a sea state)."""
        if is_environment(e):
            return self._env_call("fw_env", x, u, e, t, self.nx)
        x, u, e = self.validate_state(x), self.validate_input(u), self.validate_env(e)
        n = self.solve_nodes(x, e) if self.kind == "quasi_static" else None
        return self.backend.f(x, u, e, self.p, n=n)

    def jacobians(self, x, u, e) -> dict[str, np.ndarray]:
        """``f_x``, ``f_u``, ``f_e`` at (x, u, e); for the quasi-static cable with the nodes
        condensed (implicit-function theorem)."""
        x, u, e = self.validate_state(x), self.validate_input(u), self.validate_env(e)
        if self.kind == "lumped":
            return self.backend.jac(x, u, e, self.p)
        n = self.solve_nodes(x, e)
        J = self.backend.jac(x, u, e, self.p, n=n)
        R = self.backend.residual(x, n, e, self.p)
        dn_dx = -np.linalg.solve(R["r_n"], R["r_x"])
        dn_de = -np.linalg.solve(R["r_n"], R["r_e"])
        return {"xdot": J["xdot"], "f_x": J["f_x"] + J["f_n"] @ dn_dx, "f_u": J["f_u"],
                "f_e": J["f_e"] + J["f_n"] @ dn_de, "nodes": n}

    def _env_call(self, what: str, x, u, env: ProfileEnvironment, t: float, n_out: int):
        """``fw_env`` / ``outputs_env`` of the compiled driver in an environment."""
        if not isinstance(self.backend, CBackend):
            raise ValueError("a ProfileEnvironment needs the compiled backend ('c')")
        x, u = self.validate_state(x), self.validate_input(u)
        packed, packed_ptr = self._packed(env)
        if self.cable == "lumped" and what == "outputs_env":
            b = self._buffers()
            b.x[:], b.u[:] = x, u
            rc = self.backend.lib.mct_lumped_outputs_env(b.x_ptr, b.u_ptr, packed_ptr, b.p_ptr,
                                                         ctypes.c_double(t), b.y_ptr)
            CBackend._ok(rc, what)
            return b.y.copy()
        out = np.empty(n_out)
        args = (_ptr(u), _ptr(packed), _ptr(self.p), ctypes.c_double(t))
        if self.cable == "lumped":
            rc = getattr(self.backend.lib, f"mct_lumped_{what}")(_ptr(x), *args, _ptr(out))
        else:
            n = self._solve_nodes_env(x, env, t=t, packed=packed)
            rc = getattr(self.backend.lib, f"mct_qs_{what}")(
                _ptr(x), _ptr(n), *args, ctypes.c_double(NODE_TOL_N), ctypes.c_int(NODE_MAXIT),
                _ptr(out))
        CBackend._ok(rc, what)
        return out

    def water(self, x, env: ProfileEnvironment, t: float = 0.0) -> np.ndarray:
        """The water vector ``w`` the driver gives the generated code at (x, t): NED velocity at
        every load point, ``dV/dZ`` at the rotor, station accelerations (manifest ``water``)."""
        x = self.validate_state(x)
        packed = self.pack_environment(env)
        nw = manifest()["variants"][self.cable]["water"]["nw"]
        w = np.empty(nw)
        if self.cable == "lumped":
            rc = self.backend.lib.mct_lumped_water(_ptr(x), _ptr(packed), _ptr(self.p),
                                                   ctypes.c_double(t), _ptr(w))
        else:
            n = self._solve_nodes_env(x, env, t=t, packed=packed)
            rc = self.backend.lib.mct_qs_water(_ptr(x), _ptr(n), _ptr(packed), _ptr(self.p),
                                               ctypes.c_double(t), ctypes.c_double(NODE_TOL_N),
                                               ctypes.c_int(NODE_MAXIT), _ptr(w))
        CBackend._ok(rc, "water")
        return w

    def outputs(self, x, u, e, t: float = 0.0) -> dict[str, float]:
        """Diagnostics: cable tension, rotor torque/thrust/power, tip-speed ratio, C_P, C_T."""
        if is_environment(e):
            y = self._env_call("outputs_env", x, u, e, t, len(manifest()["outputs"]))
            return dict(zip(manifest()["outputs"], map(float, y)))
        x, u, e = self.validate_state(x), self.validate_input(u), self.validate_env(e)
        n = self.solve_nodes(x, e) if self.kind == "quasi_static" else None
        y = self.backend.outputs(x, u, e, self.p, n=n)
        return dict(zip(manifest()["outputs"], map(float, y)))

    def cable_tension(self, x, e, t: float = 0.0) -> float:
        """The cable tension at the attachment point, N: ``outputs(x, u, e, t)["cable_tension"]``,
        which no input ``u`` changes (the cable's pull depends on the state and the water).

        The compiled lumped plant in a :class:`~mcttool.plant.environment.ProfileEnvironment`
        evaluates it with the water at the cable's load points only (the top element's force
        sees no other), which leaves out the wave sums over the hull that ``outputs`` does;
        every other plant takes it from ``outputs``.

        Parameters
        ----------
        x : array
            Full state.
        e : array (3,) or ProfileEnvironment
            The environment, as for :meth:`outputs`.
        t : float
            Absolute time of the wave phases, s.
        """
        if not (self.kind == "lumped" and is_environment(e) and isinstance(self.backend, CBackend)):
            return self.outputs(x, _NO_INPUT, e, t)["cable_tension"]
        x = self.validate_state(x)
        _, packed_ptr = self._packed(e)
        b = self._buffers()
        b.x[:] = x
        rc = self.backend.lib.mct_lumped_cable_outputs_env(b.x_ptr, b.u0_ptr, packed_ptr, b.p_ptr,
                                                           ctypes.c_double(t), b.y_ptr)
        CBackend._ok(rc, "cable_outputs_env")
        return float(b.y[manifest()["outputs"].index("cable_tension")])

    def node_positions(self, x, e, t: float = 0.0) -> np.ndarray:
        """All cable node positions, anchor to attachment point, shape (N+1, 3), m."""
        from mcttool.kinematics import Rzyx

        P = self.params
        if self.kind == "lumped":
            inner = np.asarray(x[N_STATES:N_STATES + 3 * self.n_nodes])
        elif is_environment(e):
            inner = self._solve_nodes_env(x, e, t=t)
        else:
            inner = self.solve_nodes(x, e)
        cap = x[7:10] + Rzyx(*x[10:13]) @ np.array([P.x_cap, 0.0, P.z_cap])
        return np.vstack([[0.0, 0.0, P.z_anchor], inner.reshape(-1, 3), cap])

    # -----------------------------------------------------------------------------------------
    # integration
    # -----------------------------------------------------------------------------------------
    def step(self, x, u, e, dt: float, settings: IntegratorSettings | None = None,
             t: float = 0.0) -> np.ndarray:
        """Integrate over ``dt`` seconds with constant ``u`` and ``e``.

        Raises
        ------
        RuntimeError
            The integration diverged (with the time and the state where it did).
        """
        s = settings or self.integrator
        if is_environment(e):
            return self._step_env(x, u, e, dt, s, t)
        x, u, e = self.validate_state(x), self.validate_input(u), self.validate_env(e)
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f"time step dt = {dt} s must be positive")
        nsub = _substeps(dt, s.max_substep)
        xn = np.array(x, dtype=float)
        if s.method in ("radau", "bdf"):
            xn = self._step_scipy(xn, u, e, dt, s, t)
        elif isinstance(self.backend, CBackend):
            rc = self._step_native(xn, u, e, dt, nsub, s.method)
            if rc != 0 and s.method == "ros2":
                # The Rosenbrock-W step reuses one Jacobian for the whole interval; when the
                # cable's loads change fast within it, redo the interval with a fresh Jacobian
                # for every sub-step.
                xn = np.array(x, dtype=float)
                for _ in range(nsub):
                    rc = self._step_native(xn, u, e, dt / nsub, 1, "ros2")
                    if rc != 0:
                        break
            if rc != 0:
                raise RuntimeError(f"integration diverged between t = {t:g} s and "
                                   f"t = {t + dt:g} s (code {rc}); state at the start: "
                                   f"{dict(zip(self.state_names, np.round(x, 6)))}")
        else:
            xn = self._step_python(xn, u, e, dt, nsub, s.method)
        self._check_diverged(xn, t + dt)
        return xn

    def _step_env(self, x, u, env: ProfileEnvironment, dt, s: IntegratorSettings, t) -> np.ndarray:
        """:meth:`step` in a profile / sea: the compiled driver's RK4 or ROS2 with the water
        evaluated at every stage."""
        x, u = self.validate_state(x), self.validate_input(u)
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f"time step dt = {dt} s must be positive")
        if not isinstance(self.backend, CBackend) or s.method not in ("ros2", "rk4"):
            raise ValueError(f"a ProfileEnvironment needs the compiled backend ('c') and method "
                             f"'ros2' or 'rk4' (got {self.backend.name!r}, {s.method!r})")
        self.check_sea(env, dt, s)
        nsub = _substeps(dt, s.max_substep)
        packed = self._packed(env)
        xn = np.array(x, dtype=float)
        rc = self._step_native_env(xn, u, env, packed, t, dt, nsub, s.method)
        if rc != 0 and s.method == "ros2":
            # as in step(): a fresh W for every sub-step when the loads change fast
            xn = np.array(x, dtype=float)
            h = dt / nsub
            for k in range(nsub):
                rc = self._step_native_env(xn, u, env, packed, t + k * h, h, 1, "ros2")
                if rc != 0:
                    break
        if rc != 0:
            raise RuntimeError(f"integration diverged between t = {t:g} s and t = {t + dt:g} s "
                               f"(code {rc}); state at the start: "
                               f"{dict(zip(self.state_names, np.round(x, 6)))}")
        self._check_diverged(xn, t + dt)
        return xn

    def _step_native_env(self, x, u, env, packed, t, dt, nsub, method) -> int:
        """One compiled step of ``x`` (in place) in the environment; ``packed`` is
        :meth:`_packed`'s (array, address). Returns the driver's code."""
        lib = self.backend.lib
        packed, packed_ptr = packed
        ct, cdt, cn = ctypes.c_double(t), ctypes.c_double(dt), ctypes.c_int(nsub)
        if self.cable == "lumped":
            b = self._buffers()
            b.x[:], b.u[:] = x, u
            if method == "rk4":
                rc = lib.mct_lumped_rk4_w(b.x_ptr, b.u_ptr, packed_ptr, b.p_ptr, ct, cdt, cn)
            else:
                b.e[:] = env.chord_e(float(x[STATE_NAMES.index("z")]), self.params.z_anchor)
                rc = lib.mct_lumped_ros2_w(b.x_ptr, b.u_ptr, packed_ptr, b.e_ptr, b.p_ptr,
                                           ct, cdt, cn)
            x[:] = b.x
            return rc
        if method != "rk4":
            raise ValueError(f"method {method!r} for the quasi-static plant must be 'rk4'")
        n = self._solve_nodes_env(x, env, t=t, packed=packed)
        maxit = NODE_MAXIT if self.params.load_cable else 0
        rc = lib.mct_qs_rk4_w(_ptr(x), _ptr(n), _ptr(u), _ptr(packed), _ptr(self.p), ct, cdt, cn,
                              ctypes.c_double(NODE_TOL_N), ctypes.c_int(maxit))
        if rc == 0:
            self._nodes = n
        return rc

    def _step_native(self, x, u, e, dt, nsub, method) -> int:
        lib = self.backend.lib
        ptrs = [_ptr(a) for a in (u, e, self.p)]
        if self.kind == "lumped":
            fn = {"ros2": lib.mct_lumped_ros2, "rk4": lib.mct_lumped_rk4}.get(method)
            if fn is None:
                raise ValueError(f"method {method!r} must be 'ros2', 'rk4', 'radau' or 'bdf'")
            return fn(_ptr(x), *ptrs, ctypes.c_double(dt), ctypes.c_int(nsub))
        if method != "rk4":
            raise ValueError(f"method {method!r} for the quasi-static plant must be 'rk4', "
                             "'radau' or 'bdf'")
        n = self.solve_nodes(x, e)
        maxit = NODE_MAXIT if self.params.load_cable else 0
        rc = lib.mct_qs_rk4(_ptr(x), _ptr(n), *ptrs, ctypes.c_double(dt), ctypes.c_int(nsub),
                            ctypes.c_double(NODE_TOL_N), ctypes.c_int(maxit))
        if rc == 0:
            self._nodes = n
        return rc

    def _f_for_python(self, x, u, e):
        n = self.solve_nodes(x, e) if self.kind == "quasi_static" else None
        return self.backend.f(x, u, e, self.p, n=n)

    def _step_python(self, x, u, e, dt, nsub, method):
        h = dt / nsub
        if method == "rk4":
            for _ in range(nsub):
                k1 = self._f_for_python(x, u, e)
                k2 = self._f_for_python(x + 0.5 * h * k1, u, e)
                k3 = self._f_for_python(x + 0.5 * h * k2, u, e)
                k4 = self._f_for_python(x + h * k3, u, e)
                x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            return x
        if method == "ros2":
            gamma = 1 + 1 / np.sqrt(2)
            J = self.backend.jac(x, u, e, self.p)["f_x"]
            W = np.eye(self.nx) - gamma * h * J
            import scipy.linalg as sla

            lu = sla.lu_factor(W)
            for _ in range(nsub):
                k1 = sla.lu_solve(lu, self._f_for_python(x, u, e))
                k2 = sla.lu_solve(lu, self._f_for_python(x + h * k1, u, e) - 2 * k1)
                x = x + h * (1.5 * k1 + 0.5 * k2)
            return x
        raise ValueError(f"method {method!r} must be 'ros2', 'rk4', 'radau' or 'bdf'")

    def _step_scipy(self, x, u, e, dt, s, t0):
        from scipy.integrate import solve_ivp

        def fun(_t, y):
            return self._f_for_python(y, u, e)

        def jac(_t, y):
            if self.kind == "lumped":
                return self.backend.jac(y, u, e, self.p)["f_x"]
            return self.jacobians(y, u, e)["f_x"]

        sol = solve_ivp(fun, (0.0, dt), x, method=s.method.upper() if s.method == "bdf" else "Radau",
                        jac=jac, rtol=s.rtol, atol=s.atol)
        if not sol.success:
            raise RuntimeError(f"{s.method} integration failed at t = {t0 + sol.t[-1]:g} s: "
                               f"{sol.message}")
        return sol.y[:, -1]

    def _check_diverged(self, x, t) -> None:
        depth, theta = x[STATE_NAMES.index("z")], x[STATE_NAMES.index("theta")]
        bad = (not np.isfinite(x).all() or abs(theta) > DIVERGED_PITCH_RAD
               or not -DIVERGED_DEPTH_MARGIN_M <= depth <= self.params.z_anchor + DIVERGED_DEPTH_MARGIN_M)
        if bad:
            raise RuntimeError(f"integration diverged at t = {t:g} s: state "
                               f"{dict(zip(self.state_names[:13], np.round(x[:13], 6)))}")

    def simulate(self, x0, t_final: float, dt: float = 2.0,
                 u: Callable | np.ndarray | None = None, e: Callable | np.ndarray | None = None,
                 outputs: bool = True) -> xr.Dataset:
        """Simulate from ``x0`` for ``t_final`` seconds, sampling every ``dt``.

        Parameters
        ----------
        x0 : array
            Full state, or the 13 paper states (lumped: nodes put at equilibrium).
        u, e : array (3,), array (n_samples, 3), or callable ``(t, x) -> array``
            Inputs and environment, held constant over each sample interval; ``e`` may also be
            a :class:`~mcttool.plant.environment.ProfileEnvironment` (or a callable returning
            one), recorded in the dataset as its linear fit at the turbine's depth.

        Returns
        -------
        xarray.Dataset
            One variable per state, input, environment entry and diagnostic output, on a
            ``time`` coordinate (s), with units in the attributes.
        """
        n_steps = int(round(t_final / dt))
        if n_steps < 1 or not np.isclose(n_steps * dt, t_final):
            raise ValueError(f"t_final = {t_final} s must be a positive multiple of dt = {dt} s")

        def schedule(arg, name, k, t, x):
            if callable(arg):
                val = arg(t, x)
                return val if is_environment(val) else np.asarray(val, dtype=float)
            if is_environment(arg):
                return arg
            arr = np.asarray(arg, dtype=float)
            if arr.ndim == 1:
                return arr
            if arr.shape[0] != n_steps:
                raise ValueError(f"{name} has {arr.shape[0]} rows, expected {n_steps}")
            return arr[k]

        if u is None or e is None:
            raise ValueError("simulate needs the inputs u and the environment e")
        e0 = schedule(e, "e", 0, 0.0, x0)
        x = np.asarray(x0, dtype=float)
        if x.shape == (N_STATES,) and self.nx != N_STATES:
            x = self.expand_state(x, e0)
        x = self.validate_state(x)
        X = np.empty((n_steps + 1, self.nx))
        U = np.full((n_steps + 1, 3), np.nan)
        E = np.full((n_steps + 1, 3), np.nan)
        envs = [None] * (n_steps + 1)
        X[0] = x
        t = 0.0
        for k in range(n_steps):
            uk, ek = schedule(u, "u", k, t, x), schedule(e, "e", k, t, x)
            # an environment object is recorded as its linear fit at the turbine
            U[k], envs[k] = uk, ek
            E[k] = ek.equivalent_e(float(x[STATE_NAMES.index("z")])) if is_environment(ek) else ek
            x = self.step(x, uk, ek, dt, t=t)
            t += dt
            X[k + 1] = x
        U[-1], E[-1], envs[-1] = U[-2], E[-2], envs[-2]
        return self._dataset(np.arange(n_steps + 1) * dt, X, U, E, outputs, envs)

    def _dataset(self, time, X, U, E, with_outputs: bool, envs=None) -> xr.Dataset:
        ds = xr.Dataset(coords={"time": ("time", time, {"units": "s", "long_name": "time"})})
        units = list(STATE_UNITS) + ["m"] * (3 * self.n_nodes) + ["m/s"] * (3 * self.n_nodes)
        longs = list(STATE_LONG_NAMES) + ["cable node state"] * (self.nx - N_STATES)
        for i, name in enumerate(self.state_names):
            ds[name] = ("time", X[:, i], {"units": units[i], "long_name": longs[i]})
        for i, name in enumerate(INPUT_NAMES):
            ds[name] = ("time", U[:, i], {"units": INPUT_UNITS[i]})
        for i, name in enumerate(ENV_NAMES):
            ds[name] = ("time", E[:, i], {"units": ENV_UNITS[i]})
        if with_outputs:
            env = [E[k] if envs is None or envs[k] is None else envs[k] for k in range(len(time))]
            Y = np.array([list(self.outputs(X[k], U[k], env[k], t=float(time[k])).values())
                          for k in range(len(time))])
            for i, name in enumerate(manifest()["outputs"]):
                ds[name] = ("time", Y[:, i], {"units": OUTPUT_UNITS.get(name, "")})
        ds.attrs.update(cable=self.cable, backend=self.backend.name,
                        integrator=self.integrator.method, conventions="CF-1.8",
                        state_order=" ".join(STATE_NAMES))
        return ds


def _params_for_variant(params: Params | None, physics: str, cable: str) -> tuple[Params, str]:
    """The parameter set and variant name of a plant (see :class:`Plant`'s ``cable``)."""
    if cable not in variants():
        raise ValueError(f"cable {cable!r} must be one of {variants()}")
    info = variant_info(cable)
    if params is None:
        return Params.preset(physics).replace(n_cable=info["n_cable"]), cable
    if params.n_cable == info["n_cable"]:
        return params, cable
    if cable == info["kind"]:
        return params, variant_for(info["kind"], params.n_cable)
    raise ValueError(f"params.n_cable = {params.n_cable} differs from cable {cable!r}'s "
                     f"{info['n_cable']} elements (use params.replace(n_cable="
                     f"{info['n_cable']}), or cable={info['kind']!r} to take the variant "
                     "with params.n_cable elements)")


#: The input :meth:`Plant.cable_tension` evaluates the outputs with (the tension ignores it).
_NO_INPUT = np.zeros(3)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


class _NativeBuffers:
    """Argument arrays of the lumped plant's per-sample driver calls, kept with their
    addresses: a ctypes pointer made per call costs microseconds, a fair part of a sample."""

    def __init__(self, nx: int, ny: int, p: np.ndarray):
        self.p_source = p
        self.p = np.ascontiguousarray(p, dtype=float)
        self.x, self.u, self.e, self.y = np.empty(nx), np.empty(3), np.empty(3), np.empty(ny)
        self.u0 = np.zeros(3)           # the input of the cable's outputs, which ignore it
        for name in ("p", "x", "u", "u0", "e", "y"):
            setattr(self, f"{name}_ptr", ctypes.c_void_p(getattr(self, name).ctypes.data))
