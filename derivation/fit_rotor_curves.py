"""Fit the smooth rotor curves C_P(lambda), C_T(lambda) that the plant derivation uses.

Run from the repository root (the package must be importable)::

    PYTHONPATH=. python derivation/fit_rotor_curves.py [--data DIR] [--out FILE] [--json]
    python -m mcttool.derivation.fit_rotor_curves      # installed package

Steps
-----
1. Read the raw section polars (229 angles x 25 sections) of the reference rotor from
   ``DIR/rotor_fx83_20m.npz`` (default ``../shared/reference/data`` next to the repository) and
   the blade geometry from ``mcttool/data/rotor_blade.toml``; check that the two agree.
2. Find the angle-of-attack range each section visits for lambda in the curve range (all BEM
   variants, raw tables), widen it by a margin, and fit each section's C_L(alpha), C_D(alpha) on
   it with a least-squares cubic B-spline (uniform knots) to the table's linear interpolation
   (the shipped lookup).
3. Solve the BEM on the fitted polars and on the raw tables and report the largest differences.
4. Tabulate C_P, C_T on the fitted polars (what the in-repo BEM reproduces) and fit the degree-6
   polynomial curves by minimax (linear programme), for the ``as_coded`` and ``consistent``
   variants.
5. Write ``mcttool/data/rotor_curves.json`` (the interface read by the plant derivation and by
   :func:`mcttool.derivation.rotor_bem.load_rotor_curves`).

The raw polars are not copied into the repository; only the fitted spline coefficients are.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import make_lsq_spline
from scipy.optimize import linprog

from mcttool.derivation import rotor_bem as rb

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = REPO_ROOT / ".." / "shared" / "reference" / "data"
RAW_FILE = "rotor_fx83_20m.npz"
CURVE_VARIANTS = ("as_coded", "consistent")
CURVE_FORM = (
    "C(lambda) = sum_k c_k * s**k, s = (lambda - lambda_c)/lambda_s, for lambda_min <= lambda "
    "<= lambda_max; outside, linear extrapolation with the value and slope at the nearer end"
)


@dataclass(frozen=True)
class FitSettings:
    """Settings of the curve fit.

    Attributes
    ----------
    lambda_min, lambda_max : float
        Tip-speed-ratio range of the curves [-]. 6..15 covers the operation (7..13, design
        point ~10.2) with margin; a degree-6 polynomial cannot follow the stall-driven bends of
        C_T below ~6 within 0.003 (3..15 gives 0.007 even with a minimax fit).
    lambda_step : float
        Spacing of the BEM table [-].
    polar_lambda_min, polar_lambda_max : float
        Tip-speed-ratio range whose visited angles of attack the fitted polars cover [-]; wider
        than the curve range so that the in-repo BEM also runs at start-up speeds (the
        ``bem_table_wide`` entry of the JSON).
    degree : int
        Polynomial degree of the curves (the interface fixes 6).
    alpha_margin_deg : float
        Margin added on both sides of the visited angle-of-attack range [deg].
    knot_spacing_deg : float
        Spacing of the interior knots of the polar splines [deg].
    sample_spacing_deg : float
        Spacing of the samples of the tabulated polar used in the spline least squares [deg].
    max_fit_error : float
        Largest acceptable |curve - table| [-]; exceeding it is an error.
    """

    lambda_min: float = 6.0
    lambda_max: float = 15.0
    lambda_step: float = 0.1
    polar_lambda_min: float = 3.0
    polar_lambda_max: float = 16.0
    degree: int = 6
    alpha_margin_deg: float = 3.0
    knot_spacing_deg: float = 0.5
    sample_spacing_deg: float = 0.01
    max_fit_error: float = 0.003


def load_raw(data_dir: Path) -> tuple[rb.Polars, dict]:
    """Read the raw polar tables and geometry from ``data_dir/rotor_fx83_20m.npz``."""
    path = data_dir / RAW_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found; pass --data DIR with {RAW_FILE}")
    with np.load(path) as npz:
        raw = {k: np.array(npz[k]) for k in npz.files}
    return rb.Polars.from_degrees(raw["angles_deg"], raw["Cl_matrix"], raw["Cd_matrix"]), raw


def check_geometry(blade: rb.BladeGeometry, raw: dict) -> None:
    """Fail if the committed blade file departs from the raw data."""
    pairs = {
        "radius_m": (blade.radius_m, raw["radius_m"]),
        "chord_m": (blade.chord_m, raw["chord_m"]),
        "twist_deg": (np.rad2deg(blade.twist_rad), raw["pre_twist_deg"]),
        "thickness_m": (blade.thickness_m, raw["thick_m"]),
        "coded widths": (blade.radial_widths(True), raw["derived_rad_width_m"]),
    }
    for name, (ours, theirs) in pairs.items():
        err = float(np.max(np.abs(ours - theirs)))
        if err > 1e-9:
            raise ValueError(f"rotor_blade.toml {name} differs from {RAW_FILE} by {err:.3g}")
    scalars = ((blade.n_blades, raw["N_blades"]), (blade.tip_radius_m, raw["R_tip_m"]),
               (blade.hub_radius_m, raw["r_hub_m"]))
    if any(abs(float(a) - float(b)) > 1e-12 for a, b in scalars):
        raise ValueError("rotor_blade.toml blade count or radii differ from the raw data")


def visited_alpha_range(tsr: np.ndarray, polars: rb.Polars, blade: rb.BladeGeometry,
                        margin_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-section [min, max] angle of attack over ``tsr`` and all variants, widened [deg]."""
    lo = np.full(blade.n_sections, np.inf)
    hi = np.full(blade.n_sections, -np.inf)
    for variant in rb.VARIANTS:
        alpha = np.rad2deg(rb.bem_solve(tsr, polars=polars, blade=blade, variant=variant).alpha_rad)
        lo, hi = np.minimum(lo, alpha.min(axis=0)), np.maximum(hi, alpha.max(axis=0))
    return np.floor(lo - margin_deg), np.ceil(hi + margin_deg)


def fit_polars(polars: rb.Polars, lo_deg: np.ndarray, hi_deg: np.ndarray,
               settings: FitSettings) -> rb.FittedPolars:
    """Least-squares cubic B-splines of each section's tabulated C_L, C_D on [lo, hi] [deg]."""
    alpha_tab = np.rad2deg(polars.alpha_rad)
    knots, cl_c, cd_c = [], [], []
    h = settings.knot_spacing_deg
    for j in range(polars.n_sections):
        inner = np.arange(lo_deg[j] + h, hi_deg[j] - 0.5 * h, h)
        t = np.r_[[lo_deg[j]] * 4, inner, [hi_deg[j]] * 4]
        n_samples = int(round((hi_deg[j] - lo_deg[j]) / settings.sample_spacing_deg)) + 1
        x = np.linspace(lo_deg[j], hi_deg[j], n_samples)
        knots.append(t)
        cl_c.append(make_lsq_spline(x, np.interp(x, alpha_tab, polars.cl[:, j]), t, k=3).c)
        cd_c.append(make_lsq_spline(x, np.interp(x, alpha_tab, polars.cd[:, j]), t, k=3).c)
    return rb.FittedPolars(lo_deg, hi_deg, tuple(knots), tuple(cl_c), tuple(cd_c), degree=3)


def minimax_poly(s: np.ndarray, y: np.ndarray, degree: int) -> tuple[np.ndarray, float]:
    """Coefficients (lowest order first) minimising max |sum c_k s^k - y|, by linear programming."""
    vander = np.vander(s, degree + 1, increasing=True)
    n, m = vander.shape[1], s.size
    ones = np.ones((m, 1))
    res = linprog(
        c=np.r_[np.zeros(n), 1.0],
        A_ub=np.block([[vander, -ones], [-vander, -ones]]),
        b_ub=np.r_[y, -y],
        bounds=[(None, None)] * n + [(0.0, None)],
        method="highs",
    )
    if res.status != 0:
        raise RuntimeError(f"minimax polynomial fit failed: {res.message}")
    coeffs = res.x[:n]
    return coeffs, float(np.max(np.abs(vander @ coeffs - y)))


def fit_variant(variant: str, tsr: np.ndarray, polars: rb.FittedPolars, blade: rb.BladeGeometry,
                settings: FitSettings) -> dict:
    """BEM table and degree-6 curves of one variant, as the JSON entry."""
    cp, ct = rb.bem_coefficients(tsr, polars=polars, blade=blade, variant=variant)
    lam_c = 0.5 * (settings.lambda_min + settings.lambda_max)
    lam_s = 0.5 * (settings.lambda_max - settings.lambda_min)
    s = (tsr - lam_c) / lam_s
    cp_coeffs, cp_err = minimax_poly(s, cp, settings.degree)
    ct_coeffs, ct_err = minimax_poly(s, ct, settings.degree)
    for name, err in (("C_P", cp_err), ("C_T", ct_err)):
        if err > settings.max_fit_error:
            raise RuntimeError(
                f"{variant}: degree-{settings.degree} fit of {name} misses the table by {err:.4f} "
                f"> {settings.max_fit_error} on lambda in [{settings.lambda_min}, {settings.lambda_max}]"
            )
    return {
        "lambda_c": lam_c,
        "lambda_s": lam_s,
        "lambda_min": settings.lambda_min,
        "lambda_max": settings.lambda_max,
        "cp_coeffs": [float(c) for c in cp_coeffs],
        "ct_coeffs": [float(c) for c in ct_coeffs],
        "table": {"tsr": [round(float(v), 10) for v in tsr], "cp": [float(v) for v in cp],
                  "ct": [float(v) for v in ct]},
        "fit_max_abs_error": {"cp": cp_err, "ct": ct_err},
    }


def curve_maximum(curves: rb.RotorCurves) -> tuple[float, float]:
    """(lambda, C_P) at the maximum of the fitted C_P curve."""
    p = np.polynomial.polynomial
    stationary = p.polyroots(p.polyder(curves.cp_coeffs))
    real = stationary[np.abs(stationary.imag) < 1e-12].real * curves.lambda_s + curves.lambda_c
    inside = real[(real >= curves.lambda_min) & (real <= curves.lambda_max)]
    maxima = [lam for lam in inside if curves.cp(lam) >= curves.cp(lam - 1e-3)
              and curves.cp(lam) >= curves.cp(lam + 1e-3)]
    if len(maxima) != 1:
        raise RuntimeError(f"{curves.variant}: C_P curve has {len(maxima)} maxima in its range")
    return float(maxima[0]), float(curves.cp(maxima[0]))


def build(data_dir: Path, settings: FitSettings, log=print) -> dict:
    """Run the whole fit and return the JSON document."""
    raw_polars, raw = load_raw(data_dir)
    blade = rb.load_blade()
    check_geometry(blade, raw)
    n = int(round((settings.lambda_max - settings.lambda_min) / settings.lambda_step))
    tsr = np.linspace(settings.lambda_min, settings.lambda_max, n + 1)

    n_wide = int(round((settings.polar_lambda_max - settings.polar_lambda_min) / 0.25))
    tsr_wide = np.linspace(settings.polar_lambda_min, settings.polar_lambda_max, n_wide + 1)
    lo, hi = visited_alpha_range(tsr_wide, raw_polars, blade, settings.alpha_margin_deg)
    fitted = fit_polars(raw_polars, lo, hi, settings)
    log(f"polars: {fitted.n_sections} sections, alpha ranges {lo.min():g}..{hi.max():g} deg, "
        f"{sum(len(c) for c in fitted.cl_coeffs)} C_L + {sum(len(c) for c in fitted.cd_coeffs)} "
        f"C_D spline coefficients")

    d_cp = d_ct = 0.0
    per_variant, wide = {}, {"tsr": [round(float(v), 10) for v in tsr_wide]}
    for variant in rb.VARIANTS:
        cp_raw, ct_raw = rb.bem_coefficients(tsr, polars=raw_polars, blade=blade, variant=variant)
        cp_fit, ct_fit = rb.bem_coefficients(tsr, polars=fitted, blade=blade, variant=variant)
        e_cp, e_ct = float(np.max(np.abs(cp_fit - cp_raw))), float(np.max(np.abs(ct_fit - ct_raw)))
        cp_w_raw, ct_w_raw = rb.bem_coefficients(tsr_wide, polars=raw_polars, blade=blade,
                                                  variant=variant)
        cp_w, ct_w = rb.bem_coefficients(tsr_wide, polars=fitted, blade=blade, variant=variant)
        wide[variant] = {"cp": [float(v) for v in cp_w], "ct": [float(v) for v in ct_w]}
        per_variant[variant] = {
            "max_abs_dcp": e_cp, "max_abs_dct": e_ct,
            "max_abs_dcp_wide": float(np.max(np.abs(cp_w - cp_w_raw))),
            "max_abs_dct_wide": float(np.max(np.abs(ct_w - ct_w_raw))),
        }
        log(f"BEM fitted vs raw polars, {variant:10s}: max|dC_P| = {e_cp:.2e}, max|dC_T| = {e_ct:.2e}")
        if variant in CURVE_VARIANTS:
            d_cp = max(d_cp, e_cp, per_variant[variant]["max_abs_dcp_wide"])
            d_ct = max(d_ct, e_ct, per_variant[variant]["max_abs_dct_wide"])

    variants = {v: fit_variant(v, tsr, fitted, blade, settings) for v in CURVE_VARIANTS}
    doc = {
        "_about": (
            "Smooth power and thrust coefficients C_P(lambda), C_T(lambda) of the reference 700 kW "
            "ocean-current-turbine rotor (3 blades, R = 10 m, FX-83-W sections) in steady, axial, "
            "uniform flow, from the blade-element-momentum model mcttool.derivation.rotor_bem: induction from "
            "lift only, Prandtl tip loss, no hub loss, Glauert-Spera correction a_c = 0.2 "
            "(quasi-steady limit of the shipped wake model). 'as_coded' uses the shipped radial "
            "widths (last width R - r_25); 'consistent' adds the half gap to the last width. "
            "lambda = Omega R / U; C_P = Q Omega / (1/2 rho A U^3); C_T = T / (1/2 rho A U^2). The "
            "coefficients do not depend on U or rho (no Reynolds dependence in the polars). Do not "
            "edit: regenerate with derivation/fit_rotor_curves.py."
        ),
        "generated_by": "derivation/fit_rotor_curves.py",
        "source": (
            "Blade geometry and 3D-corrected polars (rb struct of "
            "rotor_data_for_20m_fx83_varSp_varPi_P2F_GS.mat, GitHub "
            "Yufei-Tang/Buoyancy-Controlled-Ocean-Current-Turbine-Modeling commit "
            "9881be1271723257bb1e26f0b632179e229ceaac, Zenodo DOI 10.5281/zenodo.5035867); "
            "geometry quoted in mcttool/data/rotor_blade.toml, polars represented by the fitted "
            "splines under 'polars'. Tables computed on the fitted polars."
        ),
        "curve_form": CURVE_FORM,
        "constants": {"rho_kg_m3": rb.RHO_DYNAMICS, "tip_radius_m": blade.tip_radius_m,
                      "swept_area_m2": blade.swept_area_m2, "n_blades": blade.n_blades},
        "fit": {"method": "minimax (linear programme, scipy HiGHS) on the BEM table",
                "degree": settings.degree, "lambda_step": settings.lambda_step},
        "variants": variants,
        "polars": fitted.to_dict(),
        "bem_vs_raw_tables": {"max_abs_dcp": d_cp, "max_abs_dct": d_ct,
                              "over": f"lambda {settings.lambda_min}..{settings.lambda_max} "
                                      f"(step {settings.lambda_step}) and "
                                      f"{settings.polar_lambda_min}..{settings.polar_lambda_max} "
                                      f"(step 0.25), variants {list(CURVE_VARIANTS)}",
                              "per_variant": per_variant},
        "bem_table_wide": {
            "about": "BEM on the fitted polars over the range the polars cover (all variants, "
                     "textbook for documentation); the curves above are fitted on their own "
                     "range only",
            **wide,
        },
    }
    doc["helpers"] = helpers(doc)
    return doc


def helpers(doc: dict) -> dict:
    """Equilibrium tip-speed ratio of the K-omega^2 law and the C_P maximum per variant."""
    target = rb.K_GENERATOR / (0.5 * rb.RHO_DYNAMICS * math.pi * 10.0**5)
    out = {
        "equilibrium_tsr": {
            "about": "lambda* where C_P(lambda)/lambda^3 = K/(1/2 rho pi R^5), from the curves",
            "K_N_m_s2": rb.K_GENERATOR, "rho_kg_m3": rb.RHO_DYNAMICS, "tip_radius_m": 10.0,
            "cp_over_lambda3": target,
        },
        "cp_max": {},
    }
    for variant, entry in doc["variants"].items():
        curves = _curves_from_entry(variant, entry)
        out["equilibrium_tsr"][variant] = rb.equilibrium_tsr(curves)
        lam, cp = curve_maximum(curves)
        out["cp_max"][variant] = {"lambda": lam, "cp": cp}
    return out


def _curves_from_entry(variant: str, d: dict) -> rb.RotorCurves:
    return rb.RotorCurves(
        variant=variant, lambda_c=d["lambda_c"], lambda_s=d["lambda_s"],
        lambda_min=d["lambda_min"], lambda_max=d["lambda_max"],
        cp_coeffs=np.array(d["cp_coeffs"]), ct_coeffs=np.array(d["ct_coeffs"]),
        table_tsr=np.array(d["table"]["tsr"]), table_cp=np.array(d["table"]["cp"]),
        table_ct=np.array(d["table"]["ct"]),
        fit_max_abs_error_cp=d["fit_max_abs_error"]["cp"],
        fit_max_abs_error_ct=d["fit_max_abs_error"]["ct"],
    )


def summary(doc: dict) -> dict:
    """The figures worth printing (also the --json output)."""
    out = {"out_file": None, "bem_vs_raw_tables": {k: doc["bem_vs_raw_tables"][k]
                                                   for k in ("max_abs_dcp", "max_abs_dct")}}
    for v, e in doc["variants"].items():
        out[v] = {"lambda_range": [e["lambda_min"], e["lambda_max"]],
                  "fit_max_abs_error": e["fit_max_abs_error"],
                  "equilibrium_tsr": doc["helpers"]["equilibrium_tsr"][v],
                  "cp_max": doc["helpers"]["cp_max"][v]}
    return out


def to_json_text(doc: dict) -> str:
    """Indented JSON with every list of numbers on one line (readable, diff-friendly)."""
    text = json.dumps(doc, indent=1)
    # json.dumps puts each list element on its own line; join purely numeric lists back.
    flat = re.sub(r"\[\s+([-0-9eE.,\s]+?)\s+\]",
                  lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]", text)
    json.loads(flat)  # the rewrite must keep the document valid
    return flat + "\n"


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA,
                        help=f"folder holding {RAW_FILE} (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=rb.CURVES_FILE,
                        help="output JSON (default: %(default)s)")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object with the summary on stdout")
    args = parser.parse_args(argv)
    log = (lambda msg: print(msg, file=sys.stderr)) if args.json else print
    doc = build(args.data.resolve(), FitSettings(), log=log)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as fh:
        fh.write(to_json_text(doc))
    info = summary(doc)
    info["out_file"] = str(args.out)
    if args.json:
        print(json.dumps(info))
    else:
        for v in CURVE_VARIANTS:
            i = info[v]
            log(f"{v:10s}: lambda {i['lambda_range'][0]}..{i['lambda_range'][1]}, fit error "
                f"C_P {i['fit_max_abs_error']['cp']:.4f}, C_T {i['fit_max_abs_error']['ct']:.4f}; "
                f"C_P max {i['cp_max']['cp']:.4f} at lambda {i['cp_max']['lambda']:.3f}; "
                f"lambda* = {i['equilibrium_tsr']:.3f}")
        log(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
