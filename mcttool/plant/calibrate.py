"""Calibration of uncertain parameters to the paper's eigenvalues.

The paper's eigenvalues come from a linearization whose exact inputs are unknown (fact sheet
§10.2, §14). :func:`calibrate` fits a declared subset of uncertain parameters, each inside
declared physical bounds, so that the linear model about the paper's operating point (the 50 m
trim in the current profile that comes closest to the paper's equilibrium,
:func:`mcttool.plant.trim.paper_point`) has the paper's eigenvalues: weighted least squares on the
relative distances of the one-to-one matched eigenvalues (scipy ``least_squares``, bounded).

The shipped default stays the as-coded reference set; a calibrated set is written as TOML and
used with ``--params calibrated.toml``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from mcttool.plant.linearize import PAPER_EIGENVALUES, eigen_report, linearize
from mcttool.params import Params
from mcttool.plant.trim import paper_point, trim_point


@dataclass(frozen=True)
class Uncertain:
    """A parameter the calibration may move, with its physical bounds and why."""

    name: str
    lower: float
    upper: float
    reason: str


#: The declared calibration set: what is uncertain in the reference model and how far.
UNCERTAIN: tuple[Uncertain, ...] = (
    Uncertain("virtual_mass_factor", 1.5, 2.5, "added mass of a slender body: 1.5-2.5x"),
    Uncertain("J_spin", 3.8e5, 5.7e5, "rotor spin inertia from a hub/blade mass split: +-20 %"),
    Uncertain("Cdx_body", 0.2, 0.8, "axial drag of a blunt-nosed cylinder"),
    Uncertain("Cdn_body", 0.6, 1.4, "cross-flow drag of a cylinder, Re ~ 1e7"),
    Uncertain("Cdn_vbc", 0.6, 1.4, "cross-flow drag of the buoyancy chamber"),
    Uncertain("Cd_cable", 1.0, 2.0, "normal drag of a stranded cable"),
    Uncertain("thrust_scale", 0.9, 1.1, "BEM thrust uncertainty (+-10 %)"),
    Uncertain("torque_scale", 0.9, 1.1, "BEM torque uncertainty (+-10 %)"),
    Uncertain("x_cap", 10.85, 12.85, "attachment point x (+-1 m, chosen in design)"),
    Uncertain("z_cap", 2.5, 3.5, "attachment point z (+-0.5 m)"),
)

#: One representative of each conjugate pair plus the real eigenvalue.
_TARGETS = PAPER_EIGENVALUES[PAPER_EIGENVALUES.imag >= 0]


def _report(params: Params, current: float, shear: float, depth: float):
    tr = trim_point(current, depth=depth, shear=shear, params=params)
    return tr, eigen_report(linearize(tr))


def _distances(report: dict) -> np.ndarray:
    """Relative distance per target eigenvalue (upper half-plane representatives)."""
    out = []
    for m in report["matching"]:
        paper = complex(*m["paper"])
        if paper.imag >= 0:
            out.append(m["rel_dist"])
    return np.array(out)


def calibrate(params: Params | None = None, names: list[str] | None = None,
              max_nfev: int = 200) -> dict:
    """Fit the uncertain parameters to the paper's eigenvalues.

    Parameters
    ----------
    params : Params, optional
        Starting set (default: the as-coded reference).
    names : list of str, optional
        Subset of :data:`UNCERTAIN` to fit (default: all).
    max_nfev : int
        Function-evaluation budget of the least-squares solver.

    Returns
    -------
    dict with ``params`` (the calibrated Params), ``before``/``after`` eigen reports and trims,
    ``table`` (per parameter: before, after, bounds, moved fraction of the range), ``cost``.
    """
    params = params or Params()
    chosen = [u for u in UNCERTAIN if names is None or u.name in names]
    if names:
        unknown = sorted(set(names) - {u.name for u in UNCERTAIN})
        if unknown:
            raise ValueError(f"cannot calibrate {unknown}; allowed: {[u.name for u in UNCERTAIN]}")
    pp = paper_point(params)
    U, S = pp["current_m_s"], pp["shear_1_s"]
    depth = float(pp["trim"].x_eq[9])
    x0 = np.array([getattr(params, u.name) for u in chosen])
    lo = np.array([u.lower for u in chosen])
    hi = np.array([u.upper for u in chosen])
    for u, v in zip(chosen, x0):
        if not u.lower <= v <= u.upper:
            raise ValueError(f"starting value {u.name} = {v} is outside its bounds "
                             f"[{u.lower}, {u.upper}]")

    def make(z):
        return params.replace(**{u.name: float(v) for u, v in zip(chosen, z)})

    def residual(z):
        try:
            _, rep = _report(make(z), U, S, depth)
        except (RuntimeError, ValueError):
            return np.full(_TARGETS.size, 10.0)      # no trim there: a large, finite penalty
        return _distances(rep)

    tr0, rep0 = _report(params, U, S, depth)
    sol = least_squares(residual, x0, bounds=(lo, hi), x_scale=hi - lo, diff_step=1e-3,
                        max_nfev=max_nfev)
    best = make(sol.x)
    tr1, rep1 = _report(best, U, S, depth)
    table = [{"name": u.name, "before": float(a), "after": float(b), "lower": u.lower,
              "upper": u.upper, "moved_fraction_of_range": float((b - a) / (u.upper - u.lower)),
              "reason": u.reason} for u, a, b in zip(chosen, x0, sol.x)]
    trims = {}
    for key, tr in (("before", tr0), ("after", tr1)):
        trims[key] = {"x": float(tr.x_eq[7]), "y": float(tr.x_eq[8]), "z": float(tr.x_eq[9]),
                      "theta": float(tr.x_eq[11]), "psi": float(tr.x_eq[12]),
                      "p_r": float(tr.x_eq[4]), "fill": float(tr.u_eq[0]),
                      "tension_N": float(tr.cable_tension)}
    return {"params": best, "current_m_s": U, "shear_1_s": S, "depth_m": depth,
            "before": rep0, "after": rep1, "trim": trims, "table": table,
            "cost": {"before": float(np.sum(_distances(rep0) ** 2)),
                     "after": float(np.sum(_distances(rep1) ** 2))},
            "success": bool(sol.success), "message": str(sol.message), "nfev": int(sol.nfev)}
