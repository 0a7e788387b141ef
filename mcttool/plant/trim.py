"""Trim: the turbine's equilibrium in a steady current, solved in either direction.

* given a target **depth**, the (equal, by default) tank fills that hold it there;
* given the **fills**, the depth and position where the turbine settles.

Unknowns: the rotor speed, position and attitude of the 13 paper states (the body velocities are
zero at rest), the free input (the fill, in the depth direction), and the cable's interior node
positions; equations: the seven hull/rotor accelerations and the nodes' force balance. The
generator torque follows the reference law ``tau_em = -K p_r^2`` (fact sheet §4.6) unless given.
Newton's method on the generated Jacobians (with a backtracking line search) from a
static-balance guess; the lumped and quasi-static cables share these statics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mcttool.paper import U_EQ as PAPER_U_EQ
from mcttool.paper import X_EQ as PAPER_X_EQ
from mcttool.params import Params
from mcttool.plant.newton import damped_newton
from mcttool.plant.simulator import Plant
from mcttool.states import N_STATES, STATE_NAMES

#: Unknown hull/rotor states of a trim (body velocities are zero), in the paper's order.
TRIM_STATE_NAMES = ("p_r", "x", "y", "z", "phi", "theta", "psi")
_TRIM_IDX = [STATE_NAMES.index(n) for n in TRIM_STATE_NAMES]
RESIDUAL_TOL = 1e-9
MAX_ITER = 60


class TrimInfeasible(ValueError):
    """No fill of the tanks in [0, 1] holds the depth asked for in that current."""


@dataclass
class TrimResult:
    """An equilibrium of the plant.

    Attributes
    ----------
    x_eq : ndarray (13,)
        Paper-order state at the equilibrium.
    u_eq : ndarray (3,)
        ``[B_f, B_a, tau_em]``.
    e_eq : ndarray (3,)
        ``[U_c, dU_dz, chi_c]``.
    nodes : ndarray (N+1, 3)
        Cable node positions, anchor to attachment point, NED m.
    residual : float
        Max-norm of the state derivative at the equilibrium (m/s^2, rad/s^2; for the nodes the
        force balance divided by the tension scale, 1/s^2 per unit tension).
    iterations : int
    outputs : dict
        Diagnostics at the trim (cable tension, rotor torque/thrust/power, C_P, C_T, ...).
    params : Params
    """

    x_eq: np.ndarray
    u_eq: np.ndarray
    e_eq: np.ndarray
    nodes: np.ndarray
    residual: float
    iterations: int
    outputs: dict
    params: Params = field(repr=False)

    @property
    def cable_tension(self) -> float:
        """Cable tension at the attachment point, N."""
        return self.outputs["cable_tension"]

    def to_dict(self) -> dict:
        """The ``mcttool trim --json`` fields."""
        return {"x_eq": self.x_eq.tolist(), "u_eq": self.u_eq.tolist(),
                "e_eq": self.e_eq.tolist(), "residual": float(self.residual),
                "iterations": self.iterations, "cable_tension_N": float(self.cable_tension),
                "cable_nodes": self.nodes.tolist(), "state_names": list(STATE_NAMES),
                "outputs": self.outputs}


def _guess(params: Params, e: np.ndarray, depth: float, fill: float | None):
    """Static-balance starting point: facing into the current, cable nearly straight."""
    U, _, chi = e
    lam_star = 10.2
    p_r = lam_star * max(U, 0.2) / params.R_rotor
    rise = params.z_anchor - depth
    reach = np.sqrt(max((params.L_cable * 1.005) ** 2 - rise**2, 1.0))
    horiz = reach + params.x_cap       # the attachment point is forward, i.e. upstream
    x = np.zeros(N_STATES)
    x[STATE_NAMES.index("p_r")] = p_r
    x[7:10] = [horiz * np.cos(chi), horiz * np.sin(chi), depth]
    x[STATE_NAMES.index("psi")] = chi + np.pi
    return x, (0.5 if fill is None else fill)


def trim_point(current: float = 1.6, depth: float | None = None, fill: float | None = None,
               shear: float = 0.0, direction: float = 0.0, params: Params | None = None,
               fill_split: tuple[float, float] | None = None, tau_em: float | None = None,
               guess: np.ndarray | None = None) -> TrimResult:
    """Solve for the equilibrium of the turbine.

    Parameters
    ----------
    current : float
        Current speed at the body origin's depth, m/s.
    depth : float, optional
        Target depth of the body origin, m (positive down); the fills are solved for.
    fill : float, optional
        Air fill fraction of both tanks (or see ``fill_split``); the depth is solved for.
    shear : float
        Vertical shear of the current dU/dz at the turbine, 1/s.
    direction : float
        Direction the current flows toward, rad clockwise from north.
    params : Params, optional
    fill_split : (float, float), optional
        With ``fill``: explicit ``(B_f, B_a)``; with ``depth``: a fixed difference
        ``B_f - B_a`` is ``fill_split[0] - fill_split[1]``.
    tau_em : float, optional
        Fixed generator torque, N m (default: the reference law -K p_r^2). With
        ``params.generator_law = 1`` the plant applies the law itself and this is the offset to
        it (default 0).
    guess : ndarray (13,), optional
        Starting state.

    Raises
    ------
    ValueError
        The request is physically impossible (depth outside the water column, fills that would
        have to leave [0, 1]).
    RuntimeError
        Newton did not converge (with the residual and the iterate).
    """
    params = params or Params()
    if (depth is None) == (fill is None) and fill_split is None:
        raise ValueError("give exactly one of depth= or fill=")
    if depth is not None and not 0.0 < depth < params.z_anchor:
        raise ValueError(f"depth {depth:g} m is outside the water column (0, "
                         f"{params.z_anchor:g}) m")
    if fill is not None and not 0.0 <= fill <= 1.0:
        raise ValueError(f"fill {fill:g} is outside [0, 1]")
    if fill is not None and fill_split is not None and not all(
            0.0 <= float(b) <= 1.0 for b in fill_split):
        raise ValueError(f"fill_split {tuple(float(b) for b in fill_split)} (B_f, B_a) is "
                         "outside [0, 1]")
    plant = Plant(params, cable="quasi_static")
    e = plant.validate_env([current, shear, direction])
    x, b0 = _guess(params, e, depth if depth is not None else 50.0, fill)
    if guess is not None:
        x = np.array(guess, dtype=float)
    problem = _TrimProblem(plant, params, e, x, depth, fill, fill_split, tau_em, b0)
    sol = damped_newton(problem.residual_and_jacobian, problem.start(), tol=RESIDUAL_TOL,
                        max_iter=MAX_ITER)
    xs, u, n = problem.unpack(sol.v)
    fills_out = not (0.0 <= u[0] <= 1.0 and 0.0 <= u[1] <= 1.0)
    if not sol.converged and depth is not None and fills_out:
        # too weak a current to pull the turbine down to the depth: Newton heads for fills
        # below 0 (more water than the tanks hold) and stalls there
        raise TrimInfeasible(f"holding {depth:g} m at {current:g} m/s needs fills outside "
                             f"[0, 1]: the trim did not converge (residual {sol.residual:.3g}) "
                             f"and its last iterate has B_f = {u[0]:.4f}, B_a = {u[1]:.4f}")
    if not sol.converged:
        raise RuntimeError(f"trim did not converge: residual {sol.residual:.3g} after "
                           f"{sol.iterations} iterations at x = {np.round(xs, 5).tolist()}, "
                           f"u = {np.round(u, 5).tolist()}")
    if depth is not None and fills_out:
        raise TrimInfeasible(f"holding {depth:g} m at {current:g} m/s needs fills "
                             f"B_f = {u[0]:.4f}, B_a = {u[1]:.4f}, outside [0, 1]")
    z = xs[STATE_NAMES.index("z")]
    if not 0.0 < z < params.z_anchor:
        raise ValueError(f"with fills {u[:2].round(4).tolist()} the turbine would settle at "
                         f"depth {z:.2f} m, outside the water column (0, "
                         f"{params.z_anchor:g}) m")
    plant._nodes = n
    outputs = plant.outputs(xs, u, e)
    nodes = plant.node_positions(xs, e)
    return TrimResult(x_eq=xs, u_eq=u, e_eq=e, nodes=nodes, residual=sol.residual,
                      iterations=sol.iterations, outputs=outputs, params=params)


class _TrimProblem:
    """The trim's unknowns and residual: the 7 force/moment balances of the hull and the
    cable's node balance (scaled), in the 7 states that are not fixed by the trim plus the
    interior nodes; with a target depth, the depth slot carries the fill instead."""

    TENSION_SCALE = 1e6   # N: brings the node balance to the size of the hull's residuals

    def __init__(self, plant, params, e, x, depth, fill, fill_split, tau_em, b0):
        self.plant, self.params, self.e, self.x = plant, params, e, x
        self.depth, self.by_depth = depth, depth is not None
        self.tau_em = tau_em
        self.dB = 0.0 if fill_split is None else fill_split[0] - fill_split[1]
        self.b0 = fill_split[1] if (fill_split is not None and not self.by_depth) else b0
        # with params.generator_law the plant applies -K p_r^2 itself and u[2] is the offset
        self.law_in_plant = bool(params.generator_law)
        self.z_idx = STATE_NAMES.index("z")

    def unpack(self, v):
        xs = self.x.copy()
        xs[:7] = 0.0
        xs[_TRIM_IDX] = v[:7]
        if self.by_depth:
            xs[self.z_idx] = self.depth
            b = v[3]       # the depth slot carries the fill
        else:
            b = self.b0
        u = np.array([b + self.dB, b, 0.0])
        if self.tau_em is not None:
            u[2] = self.tau_em
        elif not self.law_in_plant:
            u[2] = -self.params.K_gen * xs[4] ** 2
        return xs, u, v[7:]

    def start(self):
        # the cable starts on the lumped catenary between anchor and attachment point
        v = np.concatenate([self.x[_TRIM_IDX], self.plant.catenary_cable_nodes(self.x, self.e)])
        if self.by_depth:
            v[3] = self.b0
        return v

    def residual_and_jacobian(self, v):
        xs, u, n = self.unpack(v)
        be, p, e = self.plant.backend, self.plant.p, self.e
        J = be.jac(xs, u, e, p, n=n)
        R = be.residual(xs, n, e, p)
        k = self.TENSION_SCALE
        res = np.concatenate([J["xdot"][:7], R["r"] / k])
        cols_x = J["f_x"][:7][:, _TRIM_IDX]
        cols_rx = R["r_x"][:, _TRIM_IDX] / k
        if self.tau_em is None and not self.law_in_plant:   # d/dp_r through the generator law
            cols_x[:, 0] += J["f_u"][:7, 2] * (-2 * self.params.K_gen * xs[4])
        if self.by_depth:   # the z column is replaced by d/dB (both fills move together)
            cols_x[:, 3] = J["f_u"][:7, 0] + J["f_u"][:7, 1]
            cols_rx[:, 3] = 0.0
        top = np.hstack([cols_x, J["f_n"][:7]])
        bottom = np.hstack([cols_rx, R["r_n"] / k])
        return res, np.vstack([top, bottom])


#: The paper's published linearisation point (its Section II-A), paper state order.


def paper_point(params: Params | None = None) -> dict:
    """The current profile under which our model comes closest to the paper's equilibrium.

    The paper's ``x_eq``/``u_eq`` is not one trim of the reference model (fact sheet §10.2). Its
    rotor speed 1.49 rad/s fixes the inflow at the rotor (the generator law holds the rotor near
    lambda* ~ 10.2), and its fill 0.4677 at 50 m then fixes how much hull and cable load the
    ballast must balance. So: find the speed ``U`` (at the turbine's depth) and vertical shear
    ``S`` for which the 50 m trim needs fills 0.4677 and spins the rotor at 1.49 rad/s
    (least squares on those two conditions), and report that trim beside the paper's.

    Returns
    -------
    dict with ``current_m_s``, ``shear_1_s``, ``trim`` (TrimResult), ``paper`` and ``ours``
    (x_eq, u_eq), and ``differences`` (ours - paper, per state and input).
    """
    from scipy.optimize import least_squares

    params = params or Params()
    depth = float(PAPER_X_EQ[STATE_NAMES.index("z")])

    def conditions(z):
        tr = trim_point(z[0], depth=depth, shear=z[1], params=params)
        return [(tr.x_eq[4] - PAPER_X_EQ[4]) / 0.01, (tr.u_eq[0] - PAPER_U_EQ[0]) / 0.001]

    sol = least_squares(conditions, x0=[1.45, 0.0], bounds=([0.5, -0.02], [2.5, 0.02]),
                        xtol=1e-12, ftol=1e-12)
    U, S = map(float, sol.x)
    tr = trim_point(U, depth=depth, shear=S, params=params)
    diffs = {n: float(a - b) for n, a, b in zip(STATE_NAMES, tr.x_eq, PAPER_X_EQ)}
    diffs.update({n: float(a - b) for n, a, b in zip(("B_f", "B_a", "tau_em"), tr.u_eq,
                                                     PAPER_U_EQ)})
    return {"current_m_s": U, "shear_1_s": S, "conditions_residual": list(map(float, sol.fun)),
            "trim": tr, "paper": {"x_eq": PAPER_X_EQ.tolist(), "u_eq": PAPER_U_EQ.tolist()},
            "ours": {"x_eq": tr.x_eq.tolist(), "u_eq": tr.u_eq.tolist()},
            "differences": diffs}


#: Finite-difference steps of the profile trim's Jacobian, per unknown (p_r, x, y, fill, phi,
#: theta, psi): far above the node solve's noise (1e-5 N on ~1e6 kg), far below the scales.
_PROFILE_FD_STEPS = np.array([1e-6, 1e-4, 1e-4, 1e-7, 1e-7, 1e-7, 1e-7])


def trim_in_profile(env, depth: float, params: Params | None = None) -> TrimResult:
    """Equilibrium at ``depth`` (m) in a current profile (a
    :class:`~mcttool.plant.environment.ProfileEnvironment` without waves): the fills (equal)
    that hold the depth, with the cable nodes in the profile's quasi-static balance.

    Newton with a finite-difference Jacobian on the quasi-static plant's seven accelerations,
    from the trim in a uniform current of the profile's speed and direction at ``depth``
    (``e_eq`` of the result is the linear profile touching the table there,
    :meth:`~mcttool.plant.environment.ProfileEnvironment.equivalent_e`). The generator torque
    follows the reference law ``-K p_r^2``.

    Raises
    ------
    ValueError
        A sea state in ``env`` (a trim is steady), or fills outside [0, 1].
    RuntimeError
        Newton did not converge.
    """
    if env.sea is not None and not env.sea.calm:
        raise ValueError(f"a trim needs a calm sea; the environment has H_s = {env.sea.hs} m")
    params = params or Params.preset("as_coded")
    e_fit = env.equivalent_e(depth)
    start = trim_point(float(e_fit[0]), depth=depth, direction=float(e_fit[2]), params=params)
    plant = Plant(params, cable="quasi_static")
    law_in_plant = bool(params.generator_law)
    z_idx = STATE_NAMES.index("z")

    def unpack(v):
        xs = start.x_eq.copy()
        xs[:7] = 0.0
        xs[_TRIM_IDX] = v
        xs[z_idx] = depth
        tau = 0.0 if law_in_plant else -params.K_gen * xs[4] ** 2
        return xs, np.array([v[3], v[3], tau])

    def residual(v):
        xs, u = unpack(v)
        return plant.rhs(xs, u, env)[:7]

    v = start.x_eq[_TRIM_IDX].copy()
    v[3] = start.u_eq[1]
    res = residual(v)
    it = 0
    for it in range(1, MAX_ITER + 1):
        J = np.column_stack([(residual(v + np.eye(7)[j] * _PROFILE_FD_STEPS[j]) - res)
                             / _PROFILE_FD_STEPS[j] for j in range(7)])
        v = v + np.linalg.solve(J, -res)
        res = residual(v)
        if np.abs(res).max() < 1e-8:
            break
    else:
        raise RuntimeError(f"profile trim did not converge: residual {np.abs(res).max():.3g}")
    xs, u = unpack(v)
    if not (0.0 <= u[0] <= 1.0):
        raise ValueError(f"holding {depth:g} m in this profile needs fills {u[0]:.4f}, "
                         "outside [0, 1]")
    return TrimResult(x_eq=xs, u_eq=u, e_eq=e_fit, nodes=plant.node_positions(xs, env),
                      residual=float(np.abs(res).max()), iterations=it,
                      outputs=plant.outputs(xs, u, env), params=params)
