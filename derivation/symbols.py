"""The symbol vectors of the derivation: state, inputs, environment, parameters.

The parameter symbols are named after :func:`mcttool.params.param_names`, so ``p`` in the
generated code is exactly :meth:`mcttool.params.Params.to_vector`.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from mcttool.params import OPERATING_FIELDS, STRUCTURAL_FIELDS, Params, param_names
from mcttool.states import ENV_NAMES, INPUT_NAMES, STATE_NAMES, cable_node_names


@dataclass(frozen=True)
class Symbols:
    """All symbols, grouped. ``P`` maps a parameter field name to its symbol (tuples to lists)."""

    x: sp.Matrix        # the 13 paper states
    u: sp.Matrix        # [B_f, B_a, tau_em]
    e: sp.Matrix        # [U_c, dU_dz, chi_c]
    p: sp.Matrix        # the parameter vector
    P: dict             # field name -> symbol (or list of symbols for tuple fields)
    nodes: sp.Matrix    # lumped-cable interior node positions then velocities (may be empty)
    n_cable: int
    n_strips: int
    w: sp.Matrix | None = None   # water kinematics at the load points (water-input models only)

    def __getitem__(self, name: str):
        """A state, input, environment or parameter symbol by name."""
        for vec, names in ((self.x, STATE_NAMES), (self.u, INPUT_NAMES), (self.e, ENV_NAMES)):
            if name in names:
                return vec[names.index(name)]
        return self.P[name]


def make_symbols(n_cable: int | None = None, n_strips: int | None = None,
                 water: bool = False) -> Symbols:
    """Create the symbols for a model with ``n_cable`` elements and ``n_strips`` drag stations.

    ``water=True`` adds the vector ``w`` of water velocities (and accelerations) at the load
    points (layout: :func:`mcttool.derivation.current.water_layout`)."""
    defaults = Params.__dataclass_fields__
    n_cable = int(defaults["n_cable"].default if n_cable is None else n_cable)
    n_strips = int(defaults["n_strips"].default if n_strips is None else n_strips)
    x = sp.Matrix(sp.symbols(STATE_NAMES, real=True))
    u = sp.Matrix(sp.symbols(INPUT_NAMES, real=True))
    e = sp.Matrix(sp.symbols(ENV_NAMES, real=True))
    names = param_names()
    p = sp.Matrix(sp.symbols(names, real=True))
    by_name = dict(zip(names, p))
    P: dict = {}
    for fname, fdef in defaults.items():
        if fname in STRUCTURAL_FIELDS + OPERATING_FIELDS:   # not inputs of the generated code
            continue
        if isinstance(fdef.default, tuple):
            P[fname] = [by_name[f"{fname}_{k}"] for k in range(len(fdef.default))]
        else:
            P[fname] = by_name[fname]
    nodes = sp.Matrix(sp.symbols(cable_node_names(n_cable - 1), real=True))
    w = None
    if water:
        from .current import water_layout

        nw = water_layout(n_strips, n_cable)["nw"]
        w = sp.Matrix(sp.symbols([f"water{i}" for i in range(nw)], real=True))
    return Symbols(x=x, u=u, e=e, p=p, P=P, nodes=nodes, n_cable=n_cable, n_strips=n_strips, w=w)
