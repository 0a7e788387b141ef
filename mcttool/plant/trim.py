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

from mcttool.params import Params
from mcttool.plant import Plant
from mcttool.states import N_STATES, STATE_NAMES

#: Unknown hull/rotor states of a trim (body velocities are zero), in the paper's order.
TRIM_STATE_NAMES = ("p_r", "x", "y", "z", "phi", "theta", "psi")
_TRIM_IDX = [STATE_NAMES.index(n) for n in TRIM_STATE_NAMES]
RESIDUAL_TOL = 1e-9
MAX_ITER = 60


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
    params = params or Params.preset("as_coded")
    if (depth is None) == (fill is None) and fill_split is None:
        raise ValueError("give exactly one of depth= or fill=")
    if depth is not None and not 0.0 < depth < params.z_anchor:
        raise ValueError(f"depth {depth:g} m is outside the water column (0, "
                         f"{params.z_anchor:g}) m")
    if fill is not None and not 0.0 <= fill <= 1.0:
        raise ValueError(f"fill {fill:g} is outside [0, 1]")
    plant = Plant(params, cable="quasi_static")
    e = plant.validate_env([current, shear, direction])
    x, b0 = _guess(params, e, depth if depth is not None else 50.0, fill)
    if guess is not None:
        x = np.array(guess, dtype=float)
    by_depth = depth is not None
    dB = 0.0
    if fill_split is not None:
        dB = fill_split[0] - fill_split[1]
        if not by_depth:
            b0 = fill_split[1]
    z_idx = STATE_NAMES.index("z")
    # with params.generator_law the plant applies -K p_r^2 itself and u[2] is the offset (0)
    law_in_plant = bool(params.generator_law)

    def unpack(v):
        xs = x.copy()
        xs[:7] = 0.0
        xs[_TRIM_IDX] = v[:7]
        if by_depth:
            xs[z_idx] = depth
            b = v[3]       # the depth slot carries the fill
        else:
            b = b0
        u = np.array([b + dB, b, 0.0])
        if tau_em is not None:
            u[2] = tau_em
        elif not law_in_plant:
            u[2] = -params.K_gen * xs[4] ** 2
        return xs, u, v[7:]

    def pack(xs, b, n):
        v = np.concatenate([xs[_TRIM_IDX], n])
        if by_depth:
            v[3] = b
        return v

    tension_scale = 1e6
    n0 = plant.catenary_cable_nodes(x, e)
    v = pack(x, b0, n0)

    def residual_and_jacobian(v):
        xs, u, n = unpack(v)
        J = plant.backend.jac(xs, u, e, plant.p, n=n)
        R = plant.backend.residual(xs, n, e, plant.p)
        res = np.concatenate([J["xdot"][:7], R["r"] / tension_scale])
        cols_x = J["f_x"][:7][:, _TRIM_IDX]
        cols_rx = R["r_x"][:, _TRIM_IDX] / tension_scale
        # d/dp_r through the generator law
        if tau_em is None and not law_in_plant:
            dtau = -2 * params.K_gen * xs[4]
            cols_x[:, 0] += J["f_u"][:7, 2] * dtau
        if by_depth:   # the z column is replaced by d/dB (both fills move together)
            cols_x[:, 3] = J["f_u"][:7, 0] + J["f_u"][:7, 1]
            cols_rx[:, 3] = 0.0
        top = np.hstack([cols_x, J["f_n"][:7]])
        bottom = np.hstack([cols_rx, R["r_n"] / tension_scale])
        return res, np.vstack([top, bottom])

    res, Jac = residual_and_jacobian(v)
    norm = np.abs(res).max()
    it = 0
    for it in range(1, MAX_ITER + 1):
        step = np.linalg.lstsq(Jac, -res, rcond=None)[0]
        t = 1.0
        while True:
            v_try = v + t * step
            try:
                res_try, Jac_try = residual_and_jacobian(v_try)
                ok = np.isfinite(res_try).all()
            except (RuntimeError, ValueError):
                ok = False
            if ok and np.abs(res_try).max() < (1 - 1e-4 * t) * norm:
                break
            t *= 0.5
            if t < 1e-6:
                xs, u, _ = unpack(v)
                raise RuntimeError(f"trim did not converge: residual {norm:.3g} after {it} "
                                   f"iterations at x = {np.round(xs, 5).tolist()}, "
                                   f"u = {np.round(u, 5).tolist()}")
        v, res, Jac = v_try, res_try, Jac_try
        norm = np.abs(res).max()
        if norm < RESIDUAL_TOL:
            break
    else:
        xs, u, _ = unpack(v)
        raise RuntimeError(f"trim did not converge: residual {norm:.3g} after {MAX_ITER} "
                           f"iterations at x = {np.round(xs, 5).tolist()}")
    xs, u, n = unpack(v)
    if by_depth and not (0.0 <= u[0] <= 1.0 and 0.0 <= u[1] <= 1.0):
        raise ValueError(f"holding {depth:g} m at {current:g} m/s needs fills "
                         f"B_f = {u[0]:.4f}, B_a = {u[1]:.4f}, outside [0, 1]")
    if not 0.0 < xs[z_idx] < params.z_anchor:
        raise ValueError(f"with fills {u[:2].round(4).tolist()} the turbine would settle at "
                         f"depth {xs[z_idx]:.2f} m, outside the water column (0, "
                         f"{params.z_anchor:g}) m")
    plant._nodes = n
    outputs = plant.outputs(xs, u, e)
    nodes = plant.node_positions(xs, e)
    return TrimResult(x_eq=xs, u_eq=u, e_eq=e, nodes=nodes, residual=float(norm),
                      iterations=it, outputs=outputs, params=params)


#: The paper's published linearisation point (its Section II-A), paper state order.
PAPER_X_EQ = np.array([0, 0, 0, 0, 1.49, 0, 0, 554.50, 0.38, 50, 0.01, 0.00, 3.14])
PAPER_U_EQ = np.array([0.4677, 0.4677, -188280.0])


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

    params = params or Params.preset("as_coded")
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
