"""Text the documentation prints from the code itself, at build time.

Every function here returns MyST Markdown. The equations come from the SymPy derivation
(:mod:`mcttool.derivation`) through :func:`sympy.latex`, the eigenvalue table from
:func:`mcttool.plant.linearize.eigen_report`, the command reference from
:func:`mcttool.cli.build_parser`. Nothing is typed in by hand, so the pages cannot drift from
the code. The directive ``{mct-generated} NAME`` in :mod:`mct_docs` calls ``SECTIONS[NAME]``.

Large expressions are never printed whole: the switches of a physics variant are substituted
first (they are exact 0/1 parameters), and loads are shown on small symbolic pieces (e.g. the
rotor loads with the inflow, the tip-speed ratio and the curves as symbols).
"""

from __future__ import annotations

import argparse
import re
from functools import lru_cache
from unittest import mock

import sympy as sp

# Readable LaTeX for the parameter symbols whose name is not already one (name -> LaTeX).
_LATEX_NAMES = {
    "virtual_mass_factor": r"k_{\mathrm{vm}}", "V_tank": r"V_{\mathrm{tank}}",
    "x_tank_f": r"x_{\mathrm{tf}}", "x_tank_a": r"x_{\mathrm{ta}}", "z_tank": r"z_{\mathrm{t}}",
    "J_spin": "J", "R_rotor": "R", "x_rotor": "x_R", "eps_v": r"\varepsilon_v",
    "thrust_scale": r"s_T", "torque_scale": r"s_Q", "drag_scale": r"s_D",
    "EA_cable": r"EA", "Cid_cable": r"c_{\mathrm{id}}", "L_cable": r"\ell",
    "D_cable": r"D_c", "Cd_cable": r"C_{d,c}", "mu_cable": r"\mu", "mud_cable": r"\mu_d",
    "z_anchor": r"Z_a", "k_seabed": r"k_{\mathrm{sb}}", "x_cap": r"x_{\mathrm{cap}}",
    "z_cap": r"z_{\mathrm{cap}}", "U_c": "U_c", "dU_dz": r"U_z", "chi_c": r"\chi_c",
    "tau_em": r"\tau_{em}", "p_b": "p_b", "p_r": "p_r", "B_f": "B_f", "B_a": "B_a",
    "lam_c": r"\lambda_c", "lam_s": r"\lambda_s", "lam_min": r"\lambda_{\min}",
    "lam_max": r"\lambda_{\max}", "rotor_nu_re": r"\nu_{re}", "rotor_nu_im": r"\nu_{im}",
    "rotor_kappa_re": r"\kappa_{re}", "rotor_kappa_im": r"\kappa_{im}",
}
_GREEK = {"rho", "phi", "theta", "psi", "chi", "lambda", "mu", "sigma", "tau", "beta"}


def latex_name(name: str) -> str:
    """LaTeX for a symbol name: the table above, else ``base_{rest}`` (``Ixx_b`` -> ``I_{xx,b}``)."""
    if name in _LATEX_NAMES:
        return _LATEX_NAMES[name]
    m = re.fullmatch(r"(cp|ct)_coeffs_(\d+)", name)
    if m:
        return f"c_{{{m.group(1)[1].upper()},{m.group(2)}}}"
    if name.startswith("sw_"):
        return r"s_{\mathrm{" + name[3:].replace("_", r"\_") + "}}"
    parts = name.split("_")
    base, rest = parts[0], parts[1:]
    if base in _GREEK:
        base = "\\" + base
    elif len(base) > 1 and base[0].isalpha() and not base[1:].isupper():
        # xg_b -> x_{g,b}, Ixx_b -> I_{xx,b}, Cdx_body -> C_{dx,body}
        rest = [base[1:], *rest]
        base = base[0]
    if not rest:
        return base
    return base + "_{" + ",".join(r"\mathrm{" + r + "}" if len(r) > 2 else r for r in rest) + "}"


def tex(expr) -> str:
    """``sympy.latex`` with the project's symbol names."""
    names = {s: latex_name(s.name) for s in getattr(expr, "free_symbols", ())}
    return sp.latex(expr, symbol_names=names)


def math_block(*lines: str) -> str:
    """A MyST ``{math}`` block (one equation per line, aligned)."""
    body = " \\\\\n".join(lines)
    if len(lines) == 1:
        body = body.replace("&=", "=")
    else:
        body = "\\begin{aligned}\n" + body + "\n\\end{aligned}"
    return "```{math}\n" + body + "\n```\n"


# ---------------------------------------------------------------------------------------------
# The symbolic model (built once per build)
# ---------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _model():
    from mcttool.derivation.model import build_model

    return build_model("quasi_static")


def _switch_subs(S, value: int) -> dict:
    from mcttool.params import SWITCHES

    return {S.P[name]: value for name in SWITCHES}


VARIANTS = (("as_coded", 1), ("consistent", 0))


def _simplify_entry(e):
    """Cheap tidying of one entry: collect over the parameters, no full simplify."""
    return sp.factor_terms(sp.expand(e))


# ---------------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------------
def rotation() -> str:
    """Rotation matrix and Euler kinematics from :mod:`mcttool.derivation.frames`."""
    from mcttool.derivation.frames import Rzyx, Tzyx

    phi, theta, psi = sp.symbols("phi theta psi", real=True)
    S = _model().S
    L = Rzyx(phi, theta, psi)
    T = Tzyx(phi, theta)
    vel = sp.Matrix([S["u"], S["v"], S["w"]])
    rates = sp.Matrix([S["p_b"], S["q"], S["r"]])
    out = ["Body-to-inertial rotation, `derivation.frames.Rzyx` "
           "(its transpose is the paper's eq. (1) $T_B^I$):", "",
           math_block(r"L_{IB}(\phi,\theta,\psi) = " + tex(L)),
           "Euler-angle kinematics, `derivation.frames.Tzyx` (singular at "
           r"$\theta = \pm\pi/2$, far from the turbine's operating range):", "",
           math_block(r"\begin{bmatrix}\dot x\\ \dot y\\ \dot z\end{bmatrix} = L_{IB}"
                      + tex(vel),
                      r"\begin{bmatrix}\dot\phi\\ \dot\theta\\ \dot\psi\end{bmatrix} = "
                      + tex(T) + tex(rates))]
    return "\n".join(out)


def mass_matrix() -> str:
    """Non-zero entries of the 7x7 generalised mass matrix, per physics variant."""
    from mcttool.derivation.rigid_body import NU7

    m = _model()
    idx = [tex(sp.Symbol(n)) for n in NU7]
    out = ["Rows and columns in the order $(" + ", ".join(idx) + ")$. "
           "The matrix is built by `derivation.rigid_body.newton_euler` as "
           r"$M = \partial(\text{lhs})/\partial\dot\nu$; the entries below are printed from it "
           "with the switches of each variant substituted.", ""]
    for variant, value in VARIANTS:
        M = m.M.subs(_switch_subs(m.S, value))
        lines = []
        for i in range(7):
            for j in range(i, 7):
                e = _simplify_entry(M[i, j])
                if e == 0:
                    continue
                sym = "" if sp.expand(M[j, i] - M[i, j]) == 0 else r"\;(\neq M_{%d%d})" % (j + 1, i + 1)
                lines.append(f"M_{{{i + 1}{j + 1}}} &= " + tex(e) + sym)
        out += [f"**`{variant}`** (upper triangle; the matrix is symmetric unless marked):", "",
                math_block(*lines)]
    return "\n".join(out)


def transport_terms() -> str:
    """Transport terms c(nu): the right-hand side b with every load switched off."""
    from mcttool.derivation.rigid_body import NU7, newton_euler

    S = _model().S
    # b = tau - c (derivation.model); with every load off and no generator torque tau = 0, so
    # b = -c. newton_euler returns c directly, which avoids substituting into the full b.
    _M, c = newton_euler(S)
    out = ["With every load switch off and no generator torque the right-hand side of "
           r"$M\dot\nu = b$ is $b = -c(\nu)$: the Coriolis, centripetal and gyroscopic terms "
           "returned by `derivation.rigid_body.newton_euler`.", ""]
    for variant, value in VARIANTS:
        cv = c.subs(_switch_subs(S, value))
        lines = [f"b_{{{tex(sp.Symbol(n))}}} &= " + tex(_simplify_entry(-cv[i]))
                 for i, n in enumerate(NU7)]
        out += [f"**`{variant}`**:", "", math_block(*lines)]
    return "\n".join(out)


def _collect_trig(expr, trig):
    """``expr`` as a sum of lever-arm factors times the attitude terms in ``trig``."""
    parts = sp.collect(sp.expand(expr), trig, evaluate=False)
    return sum((sp.factor_terms(v) * k for k, v in parts.items()), sp.Integer(0))


def hydrostatics() -> str:
    """Hydrostatic force and moments (body frame), the CG kept as a symbol."""
    from mcttool.derivation import hydrostatics as hs_mod
    from mcttool.derivation.frames import Rzyx

    S = _model().S
    phi, theta, psi = S["phi"], S["theta"], S["psi"]
    L_BI = Rzyx(phi, theta, psi).T
    items = ["| group | body-frame point | NED vertical force |", "|---|---|---|"]
    for group, r_k, fz in hs_mod.hydrostatic_items(S):
        items.append(f"| {group} | ${tex(r_k.T)}$ | ${tex(fz)}$ |")
    cg = hs_mod.whole_turbine_cg(S)
    x_cg, z_cg = sp.symbols("x_cg z_cg", real=True)
    # The as-coded moment reference, the whole-turbine CG, is kept as the symbols (x_cg, z_cg)
    # so the moments read as lever arms; its definition is printed from the derivation.
    with mock.patch.object(hs_mod, "whole_turbine_cg", lambda _S: sp.Matrix([x_cg, 0, z_cg])):
        h = hs_mod.hydrostatic_loads(S, L_BI)
    trig = [sp.sin(theta), sp.sin(phi) * sp.cos(theta), sp.cos(phi) * sp.cos(theta)]
    out = ["The items of `derivation.hydrostatics.hydrostatic_items` (B is the *air* fill "
           "fraction of a tank):", "", *items, "",
           "The whole-turbine CG (`derivation.hydrostatics.whole_turbine_cg`), the moment "
           "reference as coded:", "",
           math_block(r"x_{cg} &= " + tex(cg[0]), r"z_{cg} &= " + tex(cg[2])),
           "The resultant force is the same in both variants:", "",
           math_block(r"F_{hs} &= " + tex(h["F"].applyfunc(lambda e: _collect_trig(e, trig))))]
    for variant, value in VARIANTS:
        subs = _switch_subs(S, value)
        lines = [r"M_{x,\mathrm{main}} &= " + tex(_collect_trig(h["Mx_main"].subs(subs), trig)),
                 r"M_{x,\mathrm{rotor}} &= " + tex(_collect_trig(h["Mx_rotor"].subs(subs), trig)),
                 r"M_{y} &= " + tex(_collect_trig(h["M"][1].subs(subs), trig)),
                 r"M_{z} &= " + tex(_collect_trig(h["M"][2].subs(subs), trig))]
        out += [f"**`{variant}`** (moments about "
                + ("the whole-turbine CG" if value else "the body origin") + "):", "",
                math_block(*lines)]
    return "\n".join(out)


def rotor() -> str:
    """Rotor thrust, torque and shear moments on symbolic inflow pieces."""
    from mcttool.derivation import rotor as rotor_mod

    S = _model().S
    P = S.P
    U_n, sigma, lam = sp.symbols("U_n sigma lambda", real=True)
    L = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"L_{i + 1}{j + 1}", real=True))
    C_T, C_P = sp.Function("C_T"), sp.Function("C_P")

    def curve(coeffs, lam_, P_):
        return (C_T if coeffs is P_["ct_coeffs"] else C_P)(lam_)

    # The loads of derivation.rotor.rotor_loads, with the inflow pieces and the curves as
    # symbols. rotor_inflow's return tuple is (U_n, sigma, lambda[, v_rel_y, v_rel_z]).
    from mcttool.derivation.frames import Rzyx

    L0 = Rzyx(S["phi"], S["theta"], S["psi"])
    inflow = rotor_mod.rotor_inflow(S, L0, L0.T)
    pieces = (U_n, sigma, lam, *sp.symbols("c_y c_z", real=True))[:len(inflow)]
    with mock.patch.object(rotor_mod, "rotor_inflow", lambda *a: pieces), \
            mock.patch.object(rotor_mod, "curve", curve):
        ro = rotor_mod.rotor_loads(S, L, L.T)
    thrust = -ro["F"][0]
    # The inflow itself, at zero attitude and hull velocity, for a current along +x:
    zero = {S[n]: 0 for n in ("u", "v", "w", "p_b", "q", "r", "phi", "theta", "psi", "chi_c")}
    Un0, sig0, lam0 = (sp.simplify(v.subs(zero)) for v in inflow[:3])
    lam_s = sp.Symbol("lambda", real=True)
    # The last branch of the Piecewise is the polynomial inside the fitted range.
    cp = rotor_mod.curve(P["cp_coeffs"], lam_s, P).args[-1][0]
    out = ["`derivation.rotor.rotor_loads` with the axial inflow $U_n$, the disc shear "
           r"$\sigma$, the tip-speed ratio $\lambda$ and the curves $C_T(\lambda)$, "
           r"$C_P(\lambda)$ kept as symbols; $L_{ij}$ are the entries of $L_{IB}$:", "",
           math_block(r"T = -F_x &= " + tex(thrust),
                      *(f"F_{k} &= " + tex(ro["F"][i]) for i, k in ((1, "y"), (2, "z"))
                        if ro["F"][i] != 0),
                      r"Q &= " + tex(ro["Q"]),
                      r"M_y &= " + tex(ro["M"][1]), r"M_z &= " + tex(ro["M"][2])),
           "The inflow pieces of `derivation.rotor.rotor_inflow` at zero attitude and zero hull "
           "velocity in a current along $+x$. With $\\psi = 0$ the nose points downstream, hence "
           r"$U_n = -U_c$; at the trim $\psi \approx \pi$ the nose faces the current and "
           r"$U_n \approx U_c$:", "",
           math_block(r"U_n &= " + tex(Un0), r"\sigma &= " + tex(sig0),
                      r"\lambda &= " + tex(lam0)),
           "The fitted curve (`derivation.rotor.curve`) inside the fitted range "
           r"$[\lambda_{\min}, \lambda_{\max}]$, a degree-6 polynomial (continued linearly "
           "outside), e.g. $C_P$:", "",
           math_block(r"C_P(\lambda) &= " + tex(cp))]
    return "\n".join(out)


def drag() -> str:
    """Strip-theory stations: areas per variant and the load of one station."""
    from mcttool.derivation.drag import body_stations, simpson_weights

    S = _model().S
    n = S.n_strips
    rows = ["| body | station | $a_x$ as coded | $a_x$ consistent | $a_n$ as coded | "
            "$a_n$ consistent |", "|---|---|---|---|---|---|"]
    for which in ("main", "vbc"):
        stations, _cdx, _cdn = body_stations(S, which)
        for i in (0, 1, 2):
            _r, a_x, a_n, _volume = stations[i]
            cells = [tex(sp.simplify(a.subs(_switch_subs(S, v))))
                     for a in (a_x, a_n) for _name, v in VARIANTS]
            rows.append(f"| {which} | {i} | " + " | ".join(f"${c}$" for c in cells) + " |")
    w = simpson_weights(n)
    out = [f"`derivation.drag.body_stations` with N = {n} stations per body "
           f"(Simpson weights $[{', '.join(tex(x) for x in w[:4])}, \\dots]$). "
           "The first three stations of each body:", "", *rows, ""]
    return "\n".join(out)


def cable() -> str:
    """Loading functions, element constants and the element tension law."""
    from mcttool.derivation.cable import cable_constants, loading_functions, node_forces
    from mcttool.derivation.symbols import make_symbols

    cb, sb = sp.symbols("cos_beta sin_beta", positive=True)
    f_n, f_t = loading_functions(cb, sb)
    names = {cb: r"\cos\beta", sb: r"\sin\beta"}
    S = _model().S
    C = cable_constants(S)
    rows = ["| quantity | as coded | consistent |", "|---|---|---|"]
    for key, label in (("K", "element stiffness $K$"), ("c_d", "internal damping $c_d$"),
                       ("m_node", "node mass"), ("W_el", "element submerged weight"),
                       ("Dn_full", "normal drag constant, full length"),
                       ("Dn_el", "normal drag constant, per element")):
        cells = [tex(sp.simplify(sp.sympify(C[key]).subs(_switch_subs(S, v))))
                 for _n, v in VARIANTS]
        rows.append(f"| {label} | ${cells[0]}$ | ${cells[1]}$ |")

    # One element between two free points, no velocity, no current: the force on the lower
    # end is the element tension alone (node_forces adds weight to the upper end only).
    S1 = make_symbols(n_cable=1)
    a = sp.Matrix(sp.symbols("X_0 Y_0 Z_0", real=True))
    b = sp.Matrix(sp.symbols("X_1 Y_1 Z_1", real=True))
    zero = sp.zeros(3, 1)
    still = {S1["U_c"]: 0, S1["dU_dz"]: 0}
    F = node_forces(S1, [a, b], [zero, zero])
    F_lo = F[0].subs(still).subs(S1.P["sw_cable_as_coded"], 0)
    d = b - a
    length = sp.sqrt((d.T * d)[0, 0])
    l_d = sp.Symbol("l_d", positive=True)
    F_lo = F_lo.xreplace({length: l_d, 1 / length: 1 / l_d})
    out = ["Loading functions of the element drag (`derivation.cable.loading_functions`), "
           r"$\beta$ the angle between the relative flow and the element:", "",
           math_block(r"f_n(\beta) &= " + sp.latex(f_n, symbol_names=names),
                      r"f_t(\beta) &= " + sp.latex(f_t, symbol_names=names)),
           "Element constants (`derivation.cable.cable_constants`), "
           f"N = {S.n_cable} elements:", "", *rows, "",
           "Tension of one element between nodes $P_0$ and $P_1$ (the force "
           "`derivation.cable.node_forces` puts on the lower node of a single element at rest "
           "in still water, consistent variant): a tension-only spring along the element",
           "", math_block(r"F_0 &= " + tex(F_lo.T)),
           "with $l_d = |P_1 - P_0|$ the stretched length."]
    return "\n".join(out)


# ---------------------------------------------------------------------------------------------
# Numbers from the code
# ---------------------------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _design_trim():
    from mcttool.plant.trim import trim_point

    return trim_point(1.6, depth=50.0)


def eigen_table() -> str:
    """The 13 eigenvalues at the design trim against the paper's (Section IV)."""
    from mcttool.plant.linearize import eigen_report, linearize

    rep = eigen_report(linearize(_design_trim()))
    rows = ["| mode | paper | mcttool | relative distance |", "|---|---|---|---|"]
    for mt in rep["matching"]:
        pr, pi_ = mt["paper"]
        orr, oi = mt["ours"]
        rows.append(f"| {mt['mode']} | {pr:.4f} {pi_:+.4f}j | {orr:.4f} {oi:+.4f}j "
                    f"| {mt['rel_dist']:.3f} |")
    worst = max(mt["rel_dist"] for mt in rep["matching"])
    stable = all(re_ < 0 for re_, _ in rep["eigenvalues"])
    text = [
        "Computed while this page was built: "
        "`eigen_report(linearize(trim_point(1.6, depth=50.0)))` (as coded, uniform 1.6 m/s, "
        "depth 50 m). Matching is one-to-one (Hungarian assignment on "
        r"$|\lambda - \lambda_{\mathrm{paper}}|$); the mode is the degree of freedom that "
        "dominates the eigenvector.", "", *rows, "",
        f"Largest natural frequency {rep['omega_n_max']:.4f} rad/s "
        f"(paper {rep['paper_omega_n_max']} rad/s); Shannon bound on the sampling time "
        rf"$\pi/\omega_{{n,\max}}$ = {rep['Ts_max_shannon']:.3f} s, the paper samples at "
        f"{rep['Ts']:g} s. All eigenvalues {'have' if stable else 'do NOT all have'} negative "
        f"real parts; the largest relative distance to the paper is {worst:.3f}.",
    ]
    return "\n".join(text)


def trim_table() -> str:
    """The design trim (1.6 m/s, 50 m) as the code computes it."""
    from mcttool.states import INPUT_NAMES, INPUT_UNITS, STATE_NAMES, STATE_UNITS

    tr = _design_trim()
    rows = ["| quantity | value | unit |", "|---|---|---|"]
    for name, unit, val in zip(STATE_NAMES, STATE_UNITS, tr.x_eq):
        if name in ("u", "v", "w", "p_b", "q", "r"):
            continue
        rows.append(f"| `{name}` | {val:.4f} | {unit} |")
    for name, unit, val in zip(INPUT_NAMES, INPUT_UNITS, tr.u_eq):
        rows.append(f"| `{name}` | {val:.4f} | {unit} |")
    rows.append(f"| cable tension | {tr.outputs['cable_tension'] / 1e3:.1f} | kN |")
    rows.append(f"| rotor power | {tr.outputs['rotor_power'] / 1e3:.1f} | kW |")
    rows.append(f"| residual (max-norm) | {tr.residual:.1e} | |")
    return "\n".join(["`trim_point(1.6, depth=50.0)`, computed while this page was built "
                      f"({tr.iterations} Newton iterations):", "", *rows])


# ---------------------------------------------------------------------------------------------
# CLI reference
# ---------------------------------------------------------------------------------------------
def _esc(s: str) -> str:
    return s.replace("|", r"\|").replace("<", "&lt;").replace(">", "&gt;")


def _option_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| option | default | description |", "|---|---|---|"]
    for act in parser._actions:
        if isinstance(act, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        flags = ", ".join(act.option_strings) or act.dest
        if act.choices and not isinstance(act.choices, dict):
            flags += " {" + ",".join(map(str, act.choices)) + "}"
        elif act.metavar and act.option_strings:
            flags += f" {act.metavar}"
        elif act.nargs != 0 and act.option_strings:
            flags += f" {act.dest.upper()}"
        skip = act.default is None or act.default is False or act.default == argparse.SUPPRESS
        default = "" if skip else f"`{act.default}`"
        help_ = (act.help or "") % {"default": act.default} if act.help else ""
        rows.append(f"| `{_esc(flags)}` | {default} | {_esc(help_)} |")
    return rows if len(rows) > 2 else []


def _walk(parser, prog: str, depth: int, out: list[str]) -> None:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    help_of = {}
    for s in subs:
        for ca in s._choices_actions:
            help_of[ca.dest] = ca.help
    for s in subs:
        for name, sp_ in s.choices.items():
            full = f"{prog} {name}"
            out += [f"{'#' * depth} `{full}`", ""]
            if help_of.get(name):
                out += [help_of[name][0].upper() + help_of[name][1:] + ".", ""]
            if sp_.description:
                out += [sp_.description, ""]
            usage = re.sub(r"\s+", " ", sp_.format_usage().replace("usage: ", "")).strip()
            out += ["```text", usage, "```", ""]
            rows = _option_rows(sp_)
            if rows:
                out += [*rows, ""]
            _walk(sp_, full, min(depth + 1, 4), out)


def cli_reference() -> str:
    """One section per sub-command, from ``mcttool.cli.build_parser()``."""
    from mcttool.cli import build_parser

    parser = build_parser()
    out = ["```text", parser.format_help().strip(), "```", ""]
    _walk(parser, "mcttool", 2, out)
    return "\n".join(out)


# ---------------------------------------------------------------------------------------------
# Settings dataclasses and the power model
# ---------------------------------------------------------------------------------------------
def settings_table(path: str) -> str:
    """Fields, defaults and documented meaning of a frozen settings dataclass.

    Parameters
    ----------
    path : str
        Dotted path ``package.module.ClassName``.
    """
    import dataclasses
    import importlib

    from numpydoc.docscrape import NumpyDocString

    module, _, name = path.rpartition(".")
    cls = getattr(importlib.import_module(module), name)
    if not dataclasses.is_dataclass(cls):
        raise ValueError(f"{path} is not a dataclass")
    doc = NumpyDocString(cls.__doc__ or "")
    meaning = {}
    for par in doc["Attributes"]:
        for field_name in (n.strip() for n in par.name.split(",")):
            # reST roles (:class:`X`) written the MyST way ({class}`X`).
            meaning[field_name] = re.sub(r":(\w+):`", r"{\1}`", " ".join(par.desc))
    rows = ["| field | default | meaning |", "|---|---|---|"]
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            default = f"`{f.default!r}`"
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = f"`{f.default_factory()!r}`"  # type: ignore[misc]
        else:
            default = "required"
        rows.append(f"| `{f.name}` | {_esc(default)} | {_esc(meaning.get(f.name, ''))} |")
    return "\n".join([f"Fields of {{class}}`{path}` (read from the class while this page was "
                      "built):", "", *rows])


def power_table() -> str:
    """Generated power of the paper's model at a few current speeds."""
    from mcttool.power import PowerSettings, generated_power_kw

    st = PowerSettings()
    rows = ["| current speed, m/s | $P_G$, kW |", "|---|---|"]
    for v in (1.0, 1.2, 1.4, 1.6, 1.8, 2.0):
        rows.append(f"| {v:.1f} | {float(generated_power_kw(v, st)):.1f} |")
    return "\n".join(["`mcttool.power.generated_power_kw(v)` with the default "
                      f"`PowerSettings` ($\\rho$ = {st.rho:g} kg/m³, $A$ = {st.area:.1f} m², "
                      f"$c_p$ = {st.cp:g}):", "", *rows])


SECTIONS = {
    "rotation": rotation, "mass_matrix": mass_matrix, "transport_terms": transport_terms,
    "hydrostatics": hydrostatics, "rotor": rotor, "drag": drag, "cable": cable,
    "eigen_table": eigen_table, "trim_table": trim_table, "cli_reference": cli_reference,
    "power_table": power_table,
}


def section(name: str) -> str:
    """Markdown of a section: a name of ``SECTIONS``, ``settings:package.module.Class`` or
    ``markdown:package.module.function`` (a function of the package that returns Markdown)."""
    if name.startswith("settings:"):
        return settings_table(name.split(":", 1)[1])
    if name.startswith("markdown:"):
        import importlib
        module, func = name.split(":", 1)[1].rsplit(".", 1)
        return getattr(importlib.import_module(module), func)()
    if name not in SECTIONS:
        raise ValueError(f"unknown section {name!r}; known: {', '.join(sorted(SECTIONS))} "
                         "or settings:<dotted class path>")
    return SECTIONS[name]()
