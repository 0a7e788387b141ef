"""Assembly of the plant: loads + Newton-Euler + kinematics, for both cable variants.

The hull/rotor velocities obey ``M(u, p) nu_dot = b(x, u, e, p)`` with ``b = tau - c`` (generalised
forces minus transport terms), ``tau = [f; M_x,b - tau_em; M_x,r + tau_em; M_y; M_z]`` (fact sheet
§7.1, §7.3; the generator torque acts on the rotor and its reaction on the hull). The remaining rows
are explicit: kinematics (§7.2) and, for the lumped cable, the interior node dynamics
``P_i'' = F_i / m_node``.

Two variants:

``lumped``
    state = 13 paper states + interior node positions and velocities.
``quasi_static``
    state = the 13 paper states; the interior node positions ``n`` are extra inputs that must
    satisfy ``r(x, n, e, p) = 0`` (the nodes' force balance, §6.3). The plant solves it by Newton;
    Jacobians of the 13-state model follow from the implicit-function theorem.

Two environment forms (:mod:`.current`): ``water=False`` takes the linear profile ``e``;
``water=True`` takes the water velocities ``w`` at the load points, whose NED positions are
``points`` (rotor force point, hull stations, cable nodes 1..N).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp

from .cable import cap_kinematics, interior_positions, lumped_cable
from .drag import body_stations, drag_loads
from .frames import Rzyx, Tzyx
from .hydrostatics import hydrostatic_loads, potential_energy
from .rigid_body import kinetic_momenta_inertial, newton_euler
from .rotor import rotor_loads
from .symbols import Symbols, make_symbols

CABLE_VARIANTS = ("lumped", "quasi_static")

#: Names of the diagnostic outputs (generated function ``outputs``).
OUTPUT_NAMES = ("cable_tension", "rotor_torque", "rotor_thrust", "tip_speed_ratio",
                "rotor_power", "C_P", "C_T", "axial_inflow", "cable_fx", "cable_fy", "cable_fz",
                "generator_torque")


@dataclass
class PlantModel:
    """Symbolic plant of one cable variant: the pieces the code generator prints."""

    cable: str
    S: Symbols
    x: sp.Matrix                 # state vector of this variant
    M: sp.Matrix                 # 7x7 generalised mass
    b: sp.Matrix                 # 7x1 generalised forces minus transport terms
    rest: sp.Matrix              # the remaining state derivatives (kinematics, cable nodes)
    n: sp.Matrix                 # quasi-static node unknowns (empty for lumped)
    residual: sp.Matrix          # quasi-static node force balance (empty for lumped)
    outputs: sp.Matrix           # diagnostics, OUTPUT_NAMES order
    energy: dict = field(default_factory=dict)  # symbolic energy/momentum (tests)
    points: sp.Matrix = field(default_factory=lambda: sp.zeros(0, 1))  # load points, NED
    water: bool = False          # environment is ``w`` (water at the load points), not ``e``

    @property
    def nx(self) -> int:
        return self.x.shape[0]

    def inputs(self) -> dict[str, sp.Matrix]:
        """The argument vectors of the generated functions, in call order."""
        args = {"x": self.x}
        if self.cable == "quasi_static":
            args["n"] = self.n
        if self.water:
            args.update(u=self.S.u, w=self.S.w, p=self.S.p)
        else:
            args.update(u=self.S.u, e=self.S.e, p=self.S.p)
        return args


def load_points(S, L_IB) -> sp.Matrix:
    """NED positions of the load points (m), stacked: rotor force point, main-body and chamber
    drag stations, cable nodes 1..N (interior nodes, then the attachment point)."""
    pos = sp.Matrix([S["x"], S["y"], S["z"]])
    pts = [pos + L_IB * sp.Matrix([S.P["x_rotor"], 0, 0])]
    for which in ("main", "vbc"):
        pts += [pos + L_IB * r_i for r_i, *_ in body_stations(S, which)[0]]
    pts += interior_positions(S)
    pts.append(cap_kinematics(S, L_IB)[0])
    return sp.Matrix.vstack(*pts)


def generator_torque(S) -> sp.Expr:
    """Generator torque on the rotor: the input, plus the reference law ``-K p_r^2`` when the
    ``generator_law`` switch is 1 (fact sheet §4.6: the law runs at 0.05 s in the reference, an
    inner loop far faster than the 2 s MPC, so it is part of the plant; the input is then the
    MPC's offset to the law)."""
    P = S.P
    return S["tau_em"] - P["generator_law"] * P["K_gen"] * S["p_r"] ** 2


def _loads(S, L_IB, L_BI, static_cable: bool):
    P = S.P
    hs = hydrostatic_loads(S, L_IB.T)
    dr = drag_loads(S, L_IB, L_BI)
    ro = rotor_loads(S, L_IB, L_BI)
    cb = lumped_cable(S, L_IB, L_BI, static=static_cable)
    on = {k: P[f"load_{k}"] for k in ("hydrostatics", "drag", "rotor", "cable")}
    F = on["hydrostatics"] * hs["F"] + on["drag"] * dr["F"] + on["rotor"] * ro["F"] \
        + on["cable"] * cb["F"]
    M = on["hydrostatics"] * hs["M"] + on["drag"] * dr["M"] + on["rotor"] * ro["M"] \
        + on["cable"] * cb["M"]
    Mx_main = on["hydrostatics"] * hs["Mx_main"] + on["drag"] * dr["M"][0] \
        + on["cable"] * cb["M"][0]
    Mx_rotor = on["hydrostatics"] * hs["Mx_rotor"] + on["rotor"] * ro["Q"]
    tau_em = generator_torque(S)
    tau = sp.Matrix([F[0], F[1], F[2], Mx_main - tau_em, Mx_rotor + tau_em, M[1], M[2]])
    return tau, ro, cb


@lru_cache(maxsize=None)
def build_model(cable: str = "lumped", n_cable: int | None = None,
                n_strips: int | None = None, water: bool = False) -> PlantModel:
    """Derive the symbolic plant for a cable variant (cached); ``water`` selects the
    environment form (:mod:`.current`)."""
    if cable not in CABLE_VARIANTS:
        raise ValueError(f"cable {cable!r} must be one of {CABLE_VARIANTS}")
    S = make_symbols(n_cable, n_strips, water=water)
    phi, theta, psi = S["phi"], S["theta"], S["psi"]
    L_IB = Rzyx(phi, theta, psi)
    L_BI = L_IB.T
    static = cable == "quasi_static"
    tau, ro, cb = _loads(S, L_IB, L_BI, static_cable=static)
    M, c = newton_euler(S)
    b = tau - c

    vel = sp.Matrix([S["u"], S["v"], S["w"]])
    rates = sp.Matrix([S["p_b"], S["q"], S["r"]])
    kin = sp.Matrix.vstack(L_IB * vel, Tzyx(phi, theta) * rates)
    n_int = S.n_cable - 1
    if static:
        x = S.x
        n = sp.Matrix(S.nodes[:3 * n_int])
        residual = sp.Matrix.vstack(*cb["node_force"])
        rest = kin
    else:
        x = sp.Matrix.vstack(S.x, S.nodes)
        n = sp.zeros(0, 1)
        residual = sp.zeros(0, 1)
        node_vel = sp.Matrix(S.nodes[3 * n_int:])
        node_acc = sp.Matrix.vstack(*cb["node_force"]) / cb["m_node"]
        rest = sp.Matrix.vstack(kin, node_vel, node_acc)

    F_top = cb["F_top_ned"]
    tension = sp.sqrt((F_top.T * F_top)[0, 0])
    outputs = sp.Matrix([tension, ro["Q"], -ro["F"][0], ro["lambda"], ro["Q"] * S["p_r"],
                         ro["C_P"], ro["C_T"], ro["U_n"], F_top[0], F_top[1], F_top[2],
                         generator_torque(S)])

    pos = sp.Matrix([S["x"], S["y"], S["z"]])
    P_I, H_I = kinetic_momenta_inertial(S, L_IB, pos)
    energy = {"potential": potential_energy(S, L_IB, pos), "P_I": P_I, "H_I": H_I}
    return PlantModel(cable=cable, S=S, x=x, M=M, b=b, rest=rest, n=n, residual=residual,
                      outputs=outputs, energy=energy, points=load_points(S, L_IB), water=water)

