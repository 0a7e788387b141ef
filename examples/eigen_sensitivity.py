"""Which physics moves which eigenvalue: sensitivity of the matched eigenvalues to the uncertain
parameters, about the operating point closest to the paper's equilibrium.

    python examples/eigen_sensitivity.py [--json]

Each row scales one parameter and prints the relative distance of every matched paper
eigenvalue (upper half-plane representatives). It is the evidence behind the statement, in
docs and in the issue notes, that the rotor-surge pair and the slow sway modes cannot be brought
within 15 % of the paper's by parameters inside their physical bounds.
"""

from __future__ import annotations

import argparse
import json

from mcttool.plant.linearize import eigen_report, linearize
from mcttool.params import Params
from mcttool.plant.trim import paper_point, trim_point

SCALINGS = [("J_spin", 1.2), ("virtual_mass_factor", 1.1), ("K_gen", 1.1),
            ("torque_scale", 1.05), ("thrust_scale", 1.05), ("EA_cable", 2.0), ("Cdx_body", 1.5),
            ("Cdn_body", 1.3), ("Cd_cable", 1.3), ("rotor_kappa_im", 2.0)]


def distances(params: Params, current: float, shear: float) -> dict[str, float]:
    """Relative distance per paper eigenvalue (as text) for the 50 m trim."""
    rep = eigen_report(linearize(trim_point(current, depth=50.0, shear=shear, params=params)))
    return {f"{m['paper'][0]:+.4f}{m['paper'][1]:+.4f}j": m["rel_dist"]
            for m in rep["matching"] if m["paper"][1] >= 0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    base = Params.preset("as_coded")
    pp = paper_point(base)
    U, S = pp["current_m_s"], pp["shear_1_s"]
    rows = {"base": distances(base, U, S)}
    for name, factor in SCALINGS:
        rows[f"{name} x{factor}"] = distances(base.replace(**{name: getattr(base, name) * factor}),
                                              U, S)
    if args.json:
        print(json.dumps({"current_m_s": U, "shear_1_s": S, "rows": rows}))
        return 0
    keys = list(rows["base"])
    print(f"operating point: 50 m, U = {U:.4f} m/s, dU/dz = {S:+.5f} 1/s")
    print(f"{'':<26}" + "".join(f"{k:>18}" for k in keys))
    for label, row in rows.items():
        print(f"{label:<26}" + "".join(f"{row[k]:>18.1%}" for k in keys))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
