"""Identify the rotor's cross-flow coefficients from the reference model's own trim.

The azimuth-averaged rotor of :mod:`mcttool.derivation.rotor` carries, besides thrust and torque,
an in-plane force and a moment linear in the cross-flow at the disc, ``F = nu q_A U_n c`` and
``M = kappa q_A R U_n c`` (complex notation, ``c = v_rel,y + i v_rel,z``). Their coefficients
cannot come from our axial BEM: the reference model gets them from its full blade-element loads
with a skewed-wake correction (fact sheet §4.4). They are identified here from the reference's
published trim (fact sheet §10.3): at that state every other load of our model (hydrostatics, hull
drag, cable) matches the published load table, so the rotor must carry what closes the force and
moment balance in y and z. The published rotor loads there (F_y = -0.10 kN, F_z = -0.15 kN,
M_y = -6.3 kN m; M_z is not given) check the identification.

    python -m mcttool.derivation.identify_rotor_crossflow [--json]

prints the coefficients for ``mcttool/params.py`` (``rotor_nu_re/im``, ``rotor_kappa_re/im``).
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import sympy as sp

from .cable import lumped_cable
from .drag import drag_loads
from .frames import Rzyx
from .hydrostatics import hydrostatic_loads
from .rotor import rotor_inflow
from .symbols import make_symbols

#: The reference model's trim (fact sheet §10.3): uniform 1.6 m/s, fills 0.5, K-law torque.
REFERENCE_TRIM = {"p_r": 1.6343, "x": 555.85, "y": 1.77, "z": 50.363, "phi": 0.00731,
                  "theta": 0.01890, "psi": 3.14876}
#: Its published rotor loads (body frame): F_y, F_z in N, M_y in N m.
PUBLISHED_ROTOR = {"F_y": -0.10e3, "F_z": -0.15e3, "M_y": -6.3e3}


def identify(params=None) -> dict:
    """The cross-flow coefficients that make the reference trim an equilibrium of our model."""
    from mcttool.params import Params
    from mcttool.plant import Plant
    from mcttool.states import STATE_NAMES

    params = params or Params.preset("as_coded")
    S = make_symbols()
    L = Rzyx(S["phi"], S["theta"], S["psi"])
    loads = [hydrostatic_loads(S, L.T), drag_loads(S, L, L.T), lumped_cable(S, L, L.T, True)]
    total = sp.Matrix.vstack(sum((ld["F"] for ld in loads), sp.zeros(3, 1)),
                             sum((ld["M"] for ld in loads), sp.zeros(3, 1)))
    args = [S.x, sp.Matrix(S.nodes[:3 * (S.n_cable - 1)]), S.u, S.e, S.p]
    other = sp.lambdify(args, total)
    inflow = sp.lambdify(args, sp.Matrix(rotor_inflow(S, L, L.T)))

    x = np.zeros(13)
    for name, value in REFERENCE_TRIM.items():
        x[STATE_NAMES.index(name)] = value
    u = np.array([0.5, 0.5, -params.K_gen * REFERENCE_TRIM["p_r"] ** 2])
    e = np.array([1.6, 0.0, 0.0])
    p = params.to_vector()
    nodes = Plant(params, cable="quasi_static").solve_nodes(x, e)
    rest = other(x, nodes, u, e, p)[:, 0]
    U_n, _sigma, _lam, c_y, c_z = inflow(x, nodes, u, e, p)[:, 0]
    need = -rest                       # what the rotor must carry: F_y, F_z, M_y, M_z
    q_a = 0.5 * params.rho * np.pi * params.R_rotor**2 * U_n
    c = complex(c_y, c_z)
    nu = complex(need[1], need[2]) / (q_a * c)
    kappa = complex(need[4], need[5]) / (q_a * params.R_rotor * c)
    return {"rotor_nu_re": nu.real, "rotor_nu_im": nu.imag,
            "rotor_kappa_re": kappa.real, "rotor_kappa_im": kappa.imag,
            "required_rotor_loads": {"F_y": need[1], "F_z": need[2], "M_y": need[4],
                                     "M_z": need[5]},
            "published_rotor_loads": PUBLISHED_ROTOR,
            "cross_flow_m_s": [c_y, c_z], "axial_inflow_m_s": U_n}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    res = identify()
    if args.json:
        print(json.dumps(res))
        return 0
    req, pub = res["required_rotor_loads"], res["published_rotor_loads"]
    print("rotor loads closing the reference trim's balance (published in brackets):")
    for k in ("F_y", "F_z", "M_y", "M_z"):
        print(f"  {k}: {req[k] / 1e3:+8.3f} kN{'' if k[0] == 'F' else ' m'}"
              f"  [{pub[k] / 1e3:+.2f}]" if k in pub else f"  {k}: {req[k] / 1e3:+8.3f} kN m")
    for k in ("rotor_nu_re", "rotor_nu_im", "rotor_kappa_re", "rotor_kappa_im"):
        print(f"{k}: float = {res[k]:.6g}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
