"""Steady blade-element-momentum (BEM) model of the reference rotor and its smooth C_P, C_T curves.

The reference rotor (3 blades, R = 10 m, FX-83-W sections, 25 blade elements) is modelled in the
quasi-steady limit of the shipped model's wake model: axial, uniform inflow, azimuth-averaged
(in axial flow all blades and azimuths see the same state, so the average is exact), induced
velocities equal to their quasi-steady values :math:`W = W_{qs}`.

Variants (:data:`VARIANTS`)
---------------------------
``"as_coded"``
    The shipped model's steady limit: induction from lift only (drag is left out of the
    momentum balance), Prandtl tip loss, no hub loss, Glauert-Spera correction with
    :math:`a_c = 0.2`, the coded radial widths (the last width is :math:`R - r_{25}`).
``"consistent"``
    The same induction with the consistent width of the last section,
    :math:`\\Delta r_{25} = (r_{25} - r_{24})/2 + R - r_{25}` (so that
    :math:`\\sum \\Delta r = R - r_{hub}`).
``"textbook"``
    A textbook BEM for documentation: normal and tangential force coefficients including drag
    in the induction, Prandtl tip and hub loss, Buhl's empirical high-induction correction,
    consistent widths.

The steady, axial coefficients depend on the tip-speed ratio only: the polars carry no Reynolds
dependence, so the free-stream speed and the density cancel.

Equations (per blade element at radius r, local speed ratio :math:`\\lambda_r = \\lambda r/R`,
local solidity :math:`\\sigma = B c / (2\\pi r)`, inflow angle :math:`\\varphi`):

* :math:`\\tan\\varphi = (1 - a) / (\\lambda_r (1 + a'))` (velocity triangle);
* axial: :math:`a\\,(1 - f_g a) = k (1 - a)^2`, :math:`k = \\sigma C_n / (4 F \\sin^2\\varphi)`;
  with :math:`f_g = 1` for :math:`a \\le a_c` and :math:`f_g = (a_c/a)(2 - a_c/a)` above, which
  is Spera's :math:`C_T = 4F(a_c^2 + (1 - 2a_c)a)`;
* tangential: :math:`a'/(1 + a') = \\sigma C_L (1 - a) / (4 F (1 - f_g a) \\cos\\varphi)`
  (as coded) or :math:`\\sigma C_t / (4 F \\sin\\varphi\\cos\\varphi)` (textbook);
* loads: :math:`dA = \\tfrac12\\rho W^2 c (C_L\\cos\\varphi + C_D\\sin\\varphi)\\,\\Delta r`,
  :math:`dT = \\tfrac12\\rho W^2 c (C_L\\sin\\varphi - C_D\\cos\\varphi)\\,\\Delta r`, always
  with drag.

Each element is solved for :math:`\\varphi` alone with the residual of Ning (2014, Wind Energy
17:1327), :math:`R(\\varphi) = \\sin\\varphi/(1-a) - \\cos\\varphi\\,(1-\\kappa')/\\lambda_r`,
which has no singularity at :math:`a' \\to \\infty`; the root nearest the zero-induction angle
:math:`\\varphi_0 = \\arctan(1/\\lambda_r)` is bracketed on a grid and refined by bisection.

The fitted smooth curves used by the plant model are read with :func:`load_rotor_curves`.
"""

from __future__ import annotations

import json
import math
import tomllib
from importlib import resources
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import brentq

from mcttool.params import Params

__all__ = [
    "RHO_DYNAMICS",
    "K_GENERATOR",
    "BETZ_CP",
    "BladeGeometry",
    "Polars",
    "FittedPolars",
    "BEMVariant",
    "VARIANTS",
    "BEMSolution",
    "RotorCurves",
    "load_blade",
    "load_fitted_polars",
    "bem_solve",
    "bem_coefficients",
    "load_rotor_curves",
    "equilibrium_tsr",
    "BLADE_FILE",
    "CURVES_FILE",
]

DATA_DIR = Path(str(resources.files("mcttool"))) / "data"
#: The blade geometry parameter file (package data).
BLADE_FILE = DATA_DIR / "rotor_blade.toml"
#: The fitted curves and polars written by ``derivation/fit_rotor_curves.py`` (package data).
CURVES_FILE = DATA_DIR / "rotor_curves.json"

#: Water density of the dynamics [kg/m^3] (fact sheet, section 4.4): the turbine's, Params.rho.
RHO_DYNAMICS = Params.rho
#: Generator gain of the K-omega^2 law [N m s^2] (fact sheet, section 4.6): Params.K_gen.
K_GENERATOR = Params.K_gen
#: Betz limit 16/27 of the power coefficient [-].
BETZ_CP = 16.0 / 27.0

# Number of grid intervals used to bracket the root of the inflow-angle residual, and bisection
# steps after it (pi/2 / 360 / 2**36 < 1e-13 rad, far below what changes C_P or C_T).
_N_BRACKET = 360
_N_BISECT = 36
_PHI_EPS = 1.0e-6  # rad; keeps sin(phi) > 0 in the tip-loss exponent


# --------------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BladeGeometry:
    """Blade-element geometry of a rotor.

    Parameters
    ----------
    radius_m : ndarray, shape (n,), m
        Radius of each section centre, strictly increasing, in (hub_radius_m, tip_radius_m).
    chord_m : ndarray, shape (n,), m
        Chord length, positive.
    twist_rad : ndarray, shape (n,), rad
        Section pitch relative to the rotor plane (pre-twist plus blade pitch).
    thickness_m : ndarray, shape (n,), m
        Absolute section thickness (not used by the loads; kept for the mass distribution).
    n_blades : int
        Number of blades B.
    tip_radius_m : float, m
        Tip radius R.
    hub_radius_m : float, m
        Hub radius r_hub (start of the first section's width).
    """

    radius_m: np.ndarray
    chord_m: np.ndarray
    twist_rad: np.ndarray
    thickness_m: np.ndarray
    n_blades: int
    tip_radius_m: float
    hub_radius_m: float

    def __post_init__(self) -> None:
        r = np.asarray(self.radius_m, dtype=float)
        n = r.size
        if n < 2:
            raise ValueError(f"a blade needs at least 2 sections, got {n}")
        for name in ("chord_m", "twist_rad", "thickness_m"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (n,):
                raise ValueError(f"{name} has shape {value.shape}; it must match radius_m, ({n},)")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "radius_m", r)
        if not (0.0 <= self.hub_radius_m < self.tip_radius_m):
            raise ValueError(
                f"hub radius {self.hub_radius_m} m must lie in [0, tip radius {self.tip_radius_m} m)"
            )
        if np.any(np.diff(r) <= 0) or r[0] <= self.hub_radius_m or r[-1] >= self.tip_radius_m:
            raise ValueError(
                f"section radii {r[0]:.4g}..{r[-1]:.4g} m must increase strictly inside "
                f"({self.hub_radius_m}, {self.tip_radius_m}) m"
            )
        if np.any(self.chord_m <= 0):
            raise ValueError(f"chords must be > 0 m, smallest is {self.chord_m.min():.4g} m")
        if int(self.n_blades) != self.n_blades or self.n_blades < 1:
            raise ValueError(f"number of blades {self.n_blades} must be an integer >= 1")

    @property
    def n_sections(self) -> int:
        """Number of blade elements."""
        return self.radius_m.size

    def radial_widths(self, last_dr_as_coded: bool = True) -> np.ndarray:
        """Radial width of each blade element [m].

        Parameters
        ----------
        last_dr_as_coded : bool
            True: the shipped code's widths, whose last entry is ``R - r_n`` (it omits the half
            gap to the previous section, so the widths sum to less than ``R - r_hub``).
            False: the consistent last width ``(r_n - r_{n-1})/2 + R - r_n``.

        Returns
        -------
        ndarray, shape (n,), m
            ``dr_1 = (r_2 - r_1)/2 + (r_1 - r_hub)``, ``dr_i = (r_{i+1} - r_{i-1})/2``, and the
            last width as selected (fact sheet section 4.1).
        """
        r = self.radius_m
        dr = np.empty_like(r)
        dr[0] = 0.5 * (r[1] - r[0]) + (r[0] - self.hub_radius_m)
        dr[1:-1] = 0.5 * (r[2:] - r[:-2])
        dr[-1] = self.tip_radius_m - r[-1]
        if not last_dr_as_coded:
            dr[-1] += 0.5 * (r[-1] - r[-2])
        return dr

    @property
    def swept_area_m2(self) -> float:
        """Rotor swept area pi R^2 [m^2]."""
        return math.pi * self.tip_radius_m**2


def load_blade(path: str | Path | None = None) -> BladeGeometry:
    """Read a blade geometry TOML file (default: the reference rotor, ``data/rotor_blade.toml``).

    Parameters
    ----------
    path : str or Path, optional
        TOML file with ``n_blades``, ``tip_radius_m``, ``hub_radius_m`` and the arrays
        ``radius_m``, ``chord_m``, ``twist_deg``, ``thickness_m``.

    Returns
    -------
    BladeGeometry
    """
    with open(BLADE_FILE if path is None else path, "rb") as fh:
        data = tomllib.load(fh)
    return BladeGeometry(
        radius_m=np.array(data["radius_m"], dtype=float),
        chord_m=np.array(data["chord_m"], dtype=float),
        twist_rad=np.deg2rad(np.array(data["twist_deg"], dtype=float)),
        thickness_m=np.array(data["thickness_m"], dtype=float),
        n_blades=int(data["n_blades"]),
        tip_radius_m=float(data["tip_radius_m"]),
        hub_radius_m=float(data["hub_radius_m"]),
    )


# --------------------------------------------------------------------------------------------
# Polars
# --------------------------------------------------------------------------------------------
class SectionPolars(Protocol):
    """What the BEM needs from a set of section polars."""

    @property
    def n_sections(self) -> int: ...

    @property
    def alpha_range_rad(self) -> np.ndarray:
        """(n_sections, 2) interval of angle of attack on which the polars are valid [rad]."""

    def lookup(self, alpha_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """C_L, C_D at angles of attack of shape (..., n_sections) [rad]."""


def _wrap_pi(angle: np.ndarray) -> np.ndarray:
    """Wrap angles to (-pi, pi] [rad] (fact sheet section 4.2)."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


@dataclass(frozen=True, eq=False)
class Polars:
    """Tabulated section polars, looked up by linear interpolation in alpha within each section.

    This is the shipped model's lookup (no interpolation across sections).

    Parameters
    ----------
    alpha_rad : ndarray, shape (m,), rad
        Strictly increasing angle-of-attack grid covering [-pi, pi].
    cl, cd : ndarray, shape (m, n_sections)
        Lift and drag coefficients; row = angle, column = section.
    """

    alpha_rad: np.ndarray
    cl: np.ndarray
    cd: np.ndarray

    def __post_init__(self) -> None:
        alpha = np.asarray(self.alpha_rad, dtype=float)
        cl, cd = np.asarray(self.cl, dtype=float), np.asarray(self.cd, dtype=float)
        if alpha.ndim != 1 or np.any(np.diff(alpha) <= 0):
            raise ValueError("alpha_rad must be a strictly increasing 1-D grid")
        if cl.ndim != 2 or cl.shape[0] != alpha.size or cd.shape != cl.shape:
            raise ValueError(
                f"cl {cl.shape} and cd {cd.shape} must both have shape ({alpha.size}, n_sections)"
            )
        if not (np.isfinite(cl).all() and np.isfinite(cd).all()):
            raise ValueError("polar tables contain non-finite values")
        for name, value in (("alpha_rad", alpha), ("cl", cl), ("cd", cd)):
            object.__setattr__(self, name, value)

    @classmethod
    def from_degrees(cls, alpha_deg: np.ndarray, cl: np.ndarray, cd: np.ndarray) -> "Polars":
        """Build from an angle grid in degrees."""
        return cls(np.deg2rad(np.asarray(alpha_deg, dtype=float)), cl, cd)

    @property
    def n_sections(self) -> int:
        """Number of sections (table columns)."""
        return self.cl.shape[1]

    @property
    def alpha_range_rad(self) -> np.ndarray:
        """Validity interval per section [rad]: the whole table grid."""
        lo, hi = self.alpha_rad[0], self.alpha_rad[-1]
        return np.tile([lo, hi], (self.n_sections, 1))

    def lookup(self, alpha_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interpolate C_L, C_D [-] at ``alpha_rad`` of shape (..., n_sections) [rad]."""
        alpha = _wrap_pi(np.asarray(alpha_rad, dtype=float))
        cl = np.empty_like(alpha)
        cd = np.empty_like(alpha)
        for j in range(self.n_sections):
            cl[..., j] = np.interp(alpha[..., j], self.alpha_rad, self.cl[:, j])
            cd[..., j] = np.interp(alpha[..., j], self.alpha_rad, self.cd[:, j])
        return cl, cd


@dataclass(frozen=True, eq=False)
class FittedPolars:
    """Smooth section polars: one cubic B-spline in alpha per section and coefficient.

    Each spline is valid on its own interval [alpha_min, alpha_max] (the range the BEM visits
    plus a margin); outside it :meth:`lookup` returns NaN, and the BEM never searches there.

    Parameters
    ----------
    alpha_min_deg, alpha_max_deg : ndarray, shape (n_sections,), deg
        Validity interval of each section's fit.
    knots_deg : tuple of ndarray, deg
        Full (clamped) knot vector of each section's splines.
    cl_coeffs, cd_coeffs : tuple of ndarray
        B-spline coefficients of C_L and C_D per section.
    degree : int
        Spline degree (3).
    """

    alpha_min_deg: np.ndarray
    alpha_max_deg: np.ndarray
    knots_deg: tuple
    cl_coeffs: tuple
    cd_coeffs: tuple
    degree: int = 3
    _splines: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.knots_deg)
        lo = np.asarray(self.alpha_min_deg, dtype=float)
        hi = np.asarray(self.alpha_max_deg, dtype=float)
        if lo.shape != (n,) or hi.shape != (n,) or len(self.cl_coeffs) != n or len(self.cd_coeffs) != n:
            raise ValueError(f"fitted polars: every per-section entry must have {n} sections")
        if np.any(hi <= lo):
            raise ValueError("fitted polars: alpha_max_deg must exceed alpha_min_deg per section")
        splines = []
        for j in range(n):
            t = np.asarray(self.knots_deg[j], dtype=float)
            if t[self.degree] > lo[j] + 1e-9 or t[-self.degree - 1] < hi[j] - 1e-9:
                raise ValueError(
                    f"section {j + 1}: knots {t[self.degree]}..{t[-self.degree - 1]} deg do not "
                    f"span the validity interval {lo[j]}..{hi[j]} deg"
                )
            splines.append(
                tuple(
                    BSpline(t, np.asarray(c, dtype=float), self.degree, extrapolate=False)
                    for c in (self.cl_coeffs[j], self.cd_coeffs[j])
                )
            )
        object.__setattr__(self, "alpha_min_deg", lo)
        object.__setattr__(self, "alpha_max_deg", hi)
        object.__setattr__(self, "_splines", tuple(splines))

    @property
    def n_sections(self) -> int:
        """Number of sections."""
        return len(self._splines)

    @property
    def alpha_range_rad(self) -> np.ndarray:
        """Validity interval per section [rad], shape (n_sections, 2)."""
        return np.deg2rad(np.column_stack([self.alpha_min_deg, self.alpha_max_deg]))

    def lookup(self, alpha_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """C_L, C_D [-] at ``alpha_rad`` of shape (..., n_sections) [rad]; NaN outside the fit."""
        alpha_deg = np.rad2deg(_wrap_pi(np.asarray(alpha_rad, dtype=float)))
        cl = np.full_like(alpha_deg, np.nan)
        cd = np.full_like(alpha_deg, np.nan)
        for j, (s_cl, s_cd) in enumerate(self._splines):
            a = alpha_deg[..., j]
            inside = (a >= self.alpha_min_deg[j]) & (a <= self.alpha_max_deg[j])
            cl[..., j] = np.where(inside, s_cl(a), np.nan)
            cd[..., j] = np.where(inside, s_cd(a), np.nan)
        return cl, cd

    def to_dict(self) -> dict:
        """JSON-ready representation (the ``polars`` entry of ``rotor_curves.json``)."""
        return {
            "form": (
                "per section j: C(alpha) = scipy.interpolate.BSpline(knots_deg[j], coeffs[j], "
                "degree)(alpha in deg), valid for alpha_min_deg[j] <= alpha <= alpha_max_deg[j]"
            ),
            "degree": int(self.degree),
            "alpha_min_deg": [float(v) for v in self.alpha_min_deg],
            "alpha_max_deg": [float(v) for v in self.alpha_max_deg],
            "knots_deg": [[float(v) for v in t] for t in self.knots_deg],
            "cl_coeffs": [[float(v) for v in c] for c in self.cl_coeffs],
            "cd_coeffs": [[float(v) for v in c] for c in self.cd_coeffs],
        }

    @classmethod
    def from_dict(cls, data: dict) -> "FittedPolars":
        """Inverse of :meth:`to_dict`."""
        return cls(
            alpha_min_deg=np.array(data["alpha_min_deg"], dtype=float),
            alpha_max_deg=np.array(data["alpha_max_deg"], dtype=float),
            knots_deg=tuple(np.array(t, dtype=float) for t in data["knots_deg"]),
            cl_coeffs=tuple(np.array(c, dtype=float) for c in data["cl_coeffs"]),
            cd_coeffs=tuple(np.array(c, dtype=float) for c in data["cd_coeffs"]),
            degree=int(data["degree"]),
        )


def _read_curves_file(path: str | Path | None) -> dict:
    path = CURVES_FILE if path is None else Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} not found; run `python derivation/fit_rotor_curves.py` to generate it"
        )
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def load_fitted_polars(path: str | Path | None = None) -> FittedPolars:
    """Read the committed fitted polars (the ``polars`` entry of ``data/rotor_curves.json``)."""
    return FittedPolars.from_dict(_read_curves_file(path)["polars"])


# --------------------------------------------------------------------------------------------
# BEM
# --------------------------------------------------------------------------------------------
_HIGH_INDUCTION = ("glauert_spera", "buhl")


@dataclass(frozen=True)
class BEMVariant:
    """Settings of the steady BEM.

    Parameters
    ----------
    name : str
        Label used in reports.
    high_induction : {"glauert_spera", "buhl"}
        Empirical correction of the momentum balance at high axial induction:
        the shipped Glauert-Spera form (critical induction ``a_c``) or Buhl's (2005) form.
    a_c : float
        Critical axial induction of the Glauert-Spera correction, in (0, 1).
    drag_in_induction : bool
        Include drag in the force coefficients of the momentum balance (textbook) or not
        (as coded: lift only).
    hub_loss : bool
        Apply Prandtl's hub-loss factor in addition to the tip loss.
    last_dr_as_coded : bool
        Radial width of the last section as coded (``R - r_n``) or consistent.
    """

    name: str
    high_induction: str = "glauert_spera"
    a_c: float = 0.2
    drag_in_induction: bool = False
    hub_loss: bool = False
    last_dr_as_coded: bool = True

    def __post_init__(self) -> None:
        if self.high_induction not in _HIGH_INDUCTION:
            raise ValueError(
                f"high_induction {self.high_induction!r} is not one of {_HIGH_INDUCTION}"
            )
        if not (0.0 < self.a_c < 1.0):
            raise ValueError(f"critical induction a_c = {self.a_c} is outside (0, 1)")


#: Named variants: the shipped steady limit, its consistent last width, a textbook BEM.
VARIANTS: dict[str, BEMVariant] = {
    "as_coded": BEMVariant("as_coded"),
    "consistent": BEMVariant("consistent", last_dr_as_coded=False),
    "textbook": BEMVariant(
        "textbook", high_induction="buhl", drag_in_induction=True, hub_loss=True,
        last_dr_as_coded=False,
    ),
}


def _resolve_variant(variant: str | BEMVariant) -> BEMVariant:
    if isinstance(variant, BEMVariant):
        return variant
    if variant not in VARIANTS:
        raise ValueError(f"BEM variant {variant!r} is not one of {tuple(VARIANTS)}")
    return VARIANTS[variant]


@dataclass(frozen=True, eq=False)
class BEMSolution:
    """Steady BEM state per tip-speed ratio and blade element.

    Arrays of per-element quantities have shape (n_tsr, n_sections).

    Attributes
    ----------
    tsr : ndarray, shape (n_tsr,)
        Tip-speed ratio lambda = Omega R / U [-].
    phi_rad, alpha_rad : ndarray
        Inflow angle and angle of attack [rad].
    a, a_prime : ndarray
        Axial and tangential induction factors [-].
    tip_loss : ndarray
        Prandtl loss factor F (tip, times hub if enabled) [-].
    cl, cd : ndarray
        Section lift and drag coefficients at the solution [-].
    n_roots : ndarray of int
        Number of sign changes of the residual found in the search interval; > 1 flags
        multiple steady states (the one nearest zero induction is returned).
    cp, ct : ndarray, shape (n_tsr,)
        Rotor power and thrust coefficients [-].
    """

    tsr: np.ndarray
    phi_rad: np.ndarray
    alpha_rad: np.ndarray
    a: np.ndarray
    a_prime: np.ndarray
    tip_loss: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    n_roots: np.ndarray
    cp: np.ndarray
    ct: np.ndarray


class _Elements:
    """Pre-computed per-element constants and the residual of one BEM problem."""

    def __init__(self, tsr: np.ndarray, polars: SectionPolars, blade: BladeGeometry,
                 variant: BEMVariant) -> None:
        if polars.n_sections != blade.n_sections:
            raise ValueError(
                f"polars have {polars.n_sections} sections but the blade has {blade.n_sections}"
            )
        self.polars, self.blade, self.v = polars, blade, variant
        r = blade.radius_m
        self.r = r
        self.lam_r = tsr[:, None] * r[None, :] / blade.tip_radius_m
        self.sigma = blade.n_blades * blade.chord_m / (2.0 * np.pi * r)
        self.beta = blade.twist_rad

    def loss(self, phi: np.ndarray) -> np.ndarray:
        """Prandtl tip (and optionally hub) loss factor F [-] (fact sheet section 4.4, step 1)."""
        b, big_r, r = self.blade.n_blades, self.blade.tip_radius_m, self.r
        s = np.abs(np.sin(phi))
        f = 2.0 / np.pi * np.arccos(np.exp(-b * (big_r - r) / (2.0 * r * s)))
        if self.v.hub_loss and self.blade.hub_radius_m > 0:
            r_h = self.blade.hub_radius_m
            f = f * 2.0 / np.pi * np.arccos(np.exp(-b * (r - r_h) / (2.0 * r_h * s)))
        return f

    def induction(self, phi: np.ndarray, cl: np.ndarray, cd: np.ndarray, f: np.ndarray):
        """Return 1/(1-a), a, and kappa' = a'/(1+a') at inflow angle ``phi``."""
        sphi, cphi = np.sin(phi), np.cos(phi)
        v = self.v
        cn = cl * cphi + (cd * sphi if v.drag_in_induction else 0.0)
        k = self.sigma * cn / (4.0 * f * sphi**2)
        if v.high_induction == "glauert_spera":
            a_c = v.a_c
            low = k <= a_c / (1.0 - a_c)  # a <= a_c, f_g = 1
            # Spera branch: k (1-a)^2 = a_c^2 + (1-2a_c) a, solved for b = 1 - a (stable root).
            k_hi = np.where(low, 1.0, k)
            b_hi = 2.0 * (1.0 - a_c) ** 2 / (
                (1.0 - 2.0 * a_c) + np.sqrt((1.0 - 2.0 * a_c) ** 2 + 4.0 * k_hi * (1.0 - a_c) ** 2)
            )
            inv_1ma = np.where(low, 1.0 + k, 1.0 / b_hi)
            a = np.where(low, k / (1.0 + k), 1.0 - b_hi)
            # (1 - a)/(1 - f_g a): 1 below a_c; above, 1 - f_g a = 1 - 2a_c + a_c^2/a.
            a_safe = np.where(low, 1.0, a)
            ratio = np.where(low, 1.0, b_hi / (1.0 - 2.0 * a_c + a_c**2 / a_safe))
        else:
            # Buhl (2005) with tip loss, in the form of Ning (2014) eq. (18)-(19).
            low = k <= 2.0 / 3.0
            g1 = 2.0 * f * k - (10.0 / 9.0 - f)
            g2 = np.maximum(2.0 * f * k - f * (4.0 / 3.0 - f), 0.0)
            g3 = 2.0 * f * k - (25.0 / 9.0 - 2.0 * f)
            small = np.abs(g3) < 1e-6
            g3_safe = np.where(small, 1.0, g3)
            a_hi = np.where(small, 1.0 - 1.0 / (2.0 * np.sqrt(np.maximum(g2, 1e-300))),
                            (g1 - np.sqrt(g2)) / g3_safe)
            a = np.where(low, k / (1.0 + k), a_hi)
            inv_1ma = np.where(low, 1.0 + k, 1.0 / np.where(low, 0.5, 1.0 - a_hi))
            ratio = 1.0
        if v.drag_in_induction:
            ct_coef = cl * sphi - cd * cphi
            kappa = self.sigma * ct_coef / (4.0 * f * sphi * cphi)
        else:
            kappa = self.sigma * cl * ratio / (4.0 * f * cphi)
        return inv_1ma, a, kappa

    def residual(self, phi: np.ndarray, lam_r: np.ndarray) -> np.ndarray:
        """Ning's residual of the velocity triangle at ``phi`` [rad]."""
        cl, cd = self.polars.lookup(phi - self.beta)
        f = self.loss(phi)
        inv_1ma, _, kappa = self.induction(phi, cl, cd, f)
        return np.sin(phi) * inv_1ma - np.cos(phi) * (1.0 - kappa) / lam_r


def _validated_tsr(tsr) -> tuple[np.ndarray, bool]:
    arr = np.asarray(tsr, dtype=float)
    scalar = arr.ndim == 0
    arr = np.atleast_1d(arr)
    if arr.ndim != 1:
        raise ValueError(f"tsr must be a scalar or 1-D array, got shape {arr.shape}")
    bad = ~np.isfinite(arr) | (arr <= 0.0) | (arr > 50.0)
    if bad.any():
        raise ValueError(f"tip-speed ratio {arr[bad][0]} is outside the allowed range (0, 50]")
    return arr, scalar


def bem_solve(tsr, *, polars: SectionPolars, blade: BladeGeometry,
              variant: str | BEMVariant = "as_coded",
              last_dr_as_coded: bool | None = None) -> BEMSolution:
    """Solve the steady axial BEM for every tip-speed ratio and blade element.

    Parameters
    ----------
    tsr : float or array_like, shape (n,)
        Tip-speed ratio lambda = Omega R / U [-], in (0, 50].
    polars : Polars or FittedPolars
        Section polars (tabulated or fitted).
    blade : BladeGeometry
        Blade geometry.
    variant : str or BEMVariant
        ``"as_coded"``, ``"consistent"``, ``"textbook"`` or explicit settings.
    last_dr_as_coded : bool, optional
        Override the variant's choice of the last section's radial width.

    Returns
    -------
    BEMSolution

    Raises
    ------
    RuntimeError
        If an element's residual has no sign change where the polars are valid (no steady
        solution found); the message names the section and the tip-speed ratio.
    """
    v = _resolve_variant(variant)
    if last_dr_as_coded is not None:
        v = BEMVariant(v.name, v.high_induction, v.a_c, v.drag_in_induction, v.hub_loss,
                       bool(last_dr_as_coded))
    lam, _ = _validated_tsr(tsr)
    el = _Elements(lam, polars, blade, v)
    n_t, n_s = el.lam_r.shape

    # Search interval per element: phi in (0, pi/2] where alpha = phi - beta is inside the polars.
    a_rng = polars.alpha_range_rad
    # (shrunk by 1e-9 rad so that rounding never steps outside a fitted polar's interval)
    lo = np.maximum(_PHI_EPS, el.beta + a_rng[:, 0] + 1e-9)
    hi = np.minimum(0.5 * np.pi, el.beta + a_rng[:, 1] - 1e-9)
    if np.any(hi <= lo):
        j = int(np.argmax(hi <= lo))
        raise RuntimeError(f"section {j + 1}: the polars' alpha range gives no inflow angle in (0, pi/2]")
    s = np.linspace(0.0, 1.0, _N_BRACKET + 1)
    grid = lo[None, :] + (hi - lo)[None, :] * s[:, None]  # (n_grid, n_s)
    grid = np.broadcast_to(grid[:, None, :], (s.size, n_t, n_s))
    res = el.residual(grid, el.lam_r[None])
    if np.isnan(res).any():
        raise RuntimeError("BEM residual is NaN inside the polars' validity range")
    change = np.signbit(res[:-1]) != np.signbit(res[1:])  # (n_grid-1, n_t, n_s)
    n_roots = change.sum(axis=0)
    if np.any(n_roots == 0):
        i, j = np.argwhere(n_roots == 0)[0]
        raise RuntimeError(
            f"no steady BEM solution for section {j + 1} at tip-speed ratio {lam[i]:g}: the "
            f"residual has no sign change for alpha in "
            f"[{np.rad2deg(lo[j] - el.beta[j]):.2f}, {np.rad2deg(hi[j] - el.beta[j]):.2f}] deg"
        )
    # The bracket nearest the zero-induction inflow angle (the state the wake relaxes to).
    phi0 = np.arctan2(1.0, el.lam_r)
    mid = 0.5 * (grid[:-1] + grid[1:])
    dist = np.where(change, np.abs(mid - phi0[None]), np.inf)
    k = np.argmin(dist, axis=0)
    take = lambda arr, off: np.take_along_axis(arr, (k + off)[None], axis=0)[0]  # noqa: E731
    a_lo, a_hi = take(grid, 0).copy(), take(grid, 1).copy()
    r_lo = take(res, 0)
    for _ in range(_N_BISECT):
        m = 0.5 * (a_lo + a_hi)
        r_m = el.residual(m, el.lam_r)
        same = np.signbit(r_m) == np.signbit(r_lo)
        a_lo = np.where(same, m, a_lo)
        r_lo = np.where(same, r_m, r_lo)
        a_hi = np.where(same, a_hi, m)
    phi = 0.5 * (a_lo + a_hi)
    return _loads(el, lam, phi, n_roots)


def _loads(el: _Elements, lam: np.ndarray, phi: np.ndarray, n_roots: np.ndarray) -> BEMSolution:
    """Element loads and rotor coefficients at the solved inflow angles (fact sheet 4.3)."""
    blade, v = el.blade, el.v
    alpha = phi - el.beta
    cl, cd = el.polars.lookup(alpha)
    f = el.loss(phi)
    _, a, kappa = el.induction(phi, cl, cd, f)
    a_prime = kappa / (1.0 - kappa)
    # Relative speed over the free-stream speed, from the velocity triangle.
    w2 = (1.0 - a) ** 2 + (el.lam_r * (1.0 + a_prime)) ** 2
    sphi, cphi = np.sin(phi), np.cos(phi)
    c_axial = cl * cphi + cd * sphi
    c_tang = cl * sphi - cd * cphi
    dr = blade.radial_widths(v.last_dr_as_coded)
    big_r = blade.tip_radius_m
    # C_T = B sum(c W^2 c_n dr) / (pi R^2 U^2);  C_P = B sum(c W^2 c_t r dr) Omega / (pi R^2 U^3).
    common = blade.n_blades * blade.chord_m * dr * w2 / (np.pi * big_r**2)
    ct = np.sum(common * c_axial, axis=1)
    cp = np.sum(common * c_tang * blade.radius_m, axis=1) * lam / big_r
    bad = ~(np.isfinite(cp) & np.isfinite(ct))
    if bad.any():
        raise RuntimeError(f"BEM produced non-finite coefficients at tip-speed ratio {lam[bad][0]:g}")
    return BEMSolution(tsr=lam, phi_rad=phi, alpha_rad=_wrap_pi(alpha), a=a, a_prime=a_prime,
                       tip_loss=f, cl=cl, cd=cd, n_roots=n_roots, cp=cp, ct=ct)


def bem_coefficients(tsr, *, polars: SectionPolars, blade: BladeGeometry,
                     variant: str | BEMVariant = "as_coded",
                     last_dr_as_coded: bool | None = None):
    """Power and thrust coefficients of the rotor in steady axial flow.

    Parameters
    ----------
    tsr : float or array_like, shape (n,)
        Tip-speed ratio lambda = Omega R / U [-], in (0, 50].
    polars, blade, variant, last_dr_as_coded
        As in :func:`bem_solve`.

    Returns
    -------
    C_P, C_T : float or ndarray, shape (n,)
        C_P = Q Omega / (1/2 rho A U^3), C_T = thrust / (1/2 rho A U^2) [-]; scalars for a
        scalar ``tsr``.
    """
    _, scalar = _validated_tsr(tsr)
    sol = bem_solve(tsr, polars=polars, blade=blade, variant=variant,
                    last_dr_as_coded=last_dr_as_coded)
    if scalar:
        return float(sol.cp[0]), float(sol.ct[0])
    return sol.cp, sol.ct


# --------------------------------------------------------------------------------------------
# Fitted curves (the interface to the plant derivation)
# --------------------------------------------------------------------------------------------
def _poly_and_slope(coeffs: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Value and d/ds of sum_k c_k s^k."""
    p = np.polynomial.polynomial
    return p.polyval(s, coeffs), p.polyval(s, p.polyder(coeffs))


@dataclass(frozen=True, eq=False)
class RotorCurves:
    """Smooth C_P(lambda), C_T(lambda) of one BEM variant (``data/rotor_curves.json``).

    ``C(lambda) = sum_k c_k s^k`` with ``s = (lambda - lambda_c)/lambda_s`` on
    [lambda_min, lambda_max]; outside, linear extrapolation with the value and slope at the
    nearer end.

    Attributes
    ----------
    variant : str
    lambda_c, lambda_s, lambda_min, lambda_max : float
        Centre, scale and fit range of the tip-speed ratio [-].
    cp_coeffs, ct_coeffs : ndarray, shape (7,)
        Polynomial coefficients in s, lowest order first.
    table_tsr, table_cp, table_ct : ndarray
        The BEM table the curves were fitted to.
    fit_max_abs_error_cp, fit_max_abs_error_ct : float
        Largest |fit - table| [-].
    """

    variant: str
    lambda_c: float
    lambda_s: float
    lambda_min: float
    lambda_max: float
    cp_coeffs: np.ndarray
    ct_coeffs: np.ndarray
    table_tsr: np.ndarray
    table_cp: np.ndarray
    table_ct: np.ndarray
    fit_max_abs_error_cp: float
    fit_max_abs_error_ct: float

    def _evaluate(self, coeffs: np.ndarray, lam, derivative: bool = False):
        if isinstance(lam, (float, int)) and math.isfinite(lam):
            return self._evaluate_scalar(coeffs, float(lam), derivative)
        lam_arr = np.asarray(lam, dtype=float)
        if not np.isfinite(lam_arr).all():
            raise ValueError("tip-speed ratio must be finite")
        lam_cl = np.clip(lam_arr, self.lambda_min, self.lambda_max)
        val, dval_ds = _poly_and_slope(coeffs, (lam_cl - self.lambda_c) / self.lambda_s)
        slope = dval_ds / self.lambda_s
        out = slope if derivative else val + slope * (lam_arr - lam_cl)
        return float(out) if out.ndim == 0 else out

    def _evaluate_scalar(self, coeffs: np.ndarray, lam: float, derivative: bool) -> float:
        # Horner in plain floats: the scalar path is called inside time-stepping loops.
        lam_cl = min(max(lam, self.lambda_min), self.lambda_max)
        s = (lam_cl - self.lambda_c) / self.lambda_s
        val = dval = 0.0
        for c in reversed(coeffs.tolist()):
            dval = dval * s + val
            val = val * s + c
        slope = dval / self.lambda_s
        return slope if derivative else val + slope * (lam - lam_cl)

    def cp(self, lam):
        """Power coefficient C_P [-] at tip-speed ratio ``lam`` [-] (scalar or array)."""
        return self._evaluate(self.cp_coeffs, lam)

    def ct(self, lam):
        """Thrust coefficient C_T [-] at tip-speed ratio ``lam`` [-] (scalar or array)."""
        return self._evaluate(self.ct_coeffs, lam)

    def dcp_dlambda(self, lam):
        """dC_P/dlambda [-], continuous across the ends of the fit range."""
        return self._evaluate(self.cp_coeffs, lam, derivative=True)

    def dct_dlambda(self, lam):
        """dC_T/dlambda [-], continuous across the ends of the fit range."""
        return self._evaluate(self.ct_coeffs, lam, derivative=True)


def load_rotor_curves(variant: str = "as_coded", path: str | Path | None = None) -> RotorCurves:
    """Read the smooth rotor curves of one variant from ``data/rotor_curves.json``.

    Parameters
    ----------
    variant : {"as_coded", "consistent"}
        Which BEM variant's curves.
    path : str or Path, optional
        Another curves file of the same layout.

    Returns
    -------
    RotorCurves
    """
    data = _read_curves_file(path)
    variants = data["variants"]
    if variant not in variants:
        raise ValueError(f"rotor-curve variant {variant!r} is not one of {tuple(variants)}")
    d = variants[variant]
    return RotorCurves(
        variant=variant,
        lambda_c=float(d["lambda_c"]),
        lambda_s=float(d["lambda_s"]),
        lambda_min=float(d["lambda_min"]),
        lambda_max=float(d["lambda_max"]),
        cp_coeffs=np.array(d["cp_coeffs"], dtype=float),
        ct_coeffs=np.array(d["ct_coeffs"], dtype=float),
        table_tsr=np.array(d["table"]["tsr"], dtype=float),
        table_cp=np.array(d["table"]["cp"], dtype=float),
        table_ct=np.array(d["table"]["ct"], dtype=float),
        fit_max_abs_error_cp=float(d["fit_max_abs_error"]["cp"]),
        fit_max_abs_error_ct=float(d["fit_max_abs_error"]["ct"]),
    )


def equilibrium_tsr(curves: RotorCurves, *, k_gen: float = K_GENERATOR,
                    rho: float = RHO_DYNAMICS, tip_radius_m: float = 10.0) -> float:
    """Tip-speed ratio at which the K-omega^2 generator law balances the rotor torque.

    Solves ``C_P(lambda) / lambda^3 = K / (1/2 rho pi R^5)`` (fact sheet section 4.6), which is
    independent of the current speed.

    Parameters
    ----------
    curves : RotorCurves
    k_gen : float, N m s^2
        Generator gain K > 0.
    rho : float, kg/m^3
        Water density > 0.
    tip_radius_m : float, m
        Rotor radius R > 0.

    Returns
    -------
    float
        lambda* [-] inside the curves' fit range.
    """
    for name, value in (("k_gen", k_gen), ("rho", rho), ("tip_radius_m", tip_radius_m)):
        if not (value > 0 and math.isfinite(value)):
            raise ValueError(f"{name} = {value} must be a finite positive number")
    target = k_gen / (0.5 * rho * math.pi * tip_radius_m**5)
    g = lambda lam: curves.cp(lam) / lam**3 - target  # noqa: E731
    lo, hi = curves.lambda_min, curves.lambda_max
    if g(lo) * g(hi) > 0:
        raise ValueError(
            f"C_P/lambda^3 = {target:.4g} has no solution for lambda in [{lo}, {hi}] "
            f"(K = {k_gen} N m s^2)"
        )
    return float(brentq(g, lo, hi, xtol=1e-12))
