"""Physical parameters of the reference turbine, as one frozen dataclass.

Every number comes from the reference model's fact sheet (``oct-model-facts.md``, sections cited
per field); the defaults reproduce the reference model *as coded*. The generated plant functions
take the parameters as a vector ``p`` (:meth:`Params.to_vector`, order :func:`param_names`), so a
calibration or a sweep never needs a regeneration.

Physics variants are switches inside the parameter set, never copies of code:
:meth:`Params.preset` gives ``"as_coded"`` (the default, every fact-sheet quirk of §13 on, which is
what reproduces the published design point) or ``"consistent"`` (every quirk replaced by the
physically consistent version of the fact sheet). Each switch is a float 0/1 so it can sit in
``p`` and blend two expressions in the derivation.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path

import numpy as np

#: Switch fields, with the fact-sheet item each one reproduces when set to 1 ("as coded").
SWITCHES: dict[str, str] = {
    "sw_hs_moment_about_cg": "§3.3 / §13.1: hydrostatic moments about the whole-turbine CG",
    "sw_body_drag_as_coded": "§5 / §13.2: main-body axial drag x10, VBC axial /11, strips DL/N",
    "sw_cable_as_coded": "§6.4 / §13.3: EA/l, full-length drag at the upper node, 2mu/N node mass,"
                         " mixed X/Y damping, odd seabed rule",
    "sw_rotor_transport_pr": "§7.1 / §13.4: rotor-section transport terms use the rotor spin p_r",
    "sw_rotor_last_dr_as_coded": "§4.1 / §13.5: short radial width of the last blade section"
                                 " (selects the C_P/C_T curve set)",
    "sw_ballast_mass_ignored": "§2.2 / §13.10: ballast water mass not in the dynamic mass",
    "sw_spin_inertia_undoubled": "§2.3: spin equation uses the undoubled rotor inertia J while the"
                                 " gyroscopic terms use the doubled rotor-section inertia",
    "sw_waves_as_coded": "§9.3: the wave velocity enters hull drag and rotor inflow only (no"
                         " Froude-Krylov / added-mass inertia, no waves on the cable)",
    "sw_wave_deep_water_k": "§9.3: deep-water wavenumber k = w^2/g inside the h = 320 m depth"
                            " functions (0: finite-depth dispersion w^2 = g k tanh kh)",
}

#: Load switches (1 = load on); the conservation tests switch drag, cable and rotor off.
LOAD_SWITCHES: tuple[str, ...] = ("load_drag", "load_cable", "load_rotor", "load_hydrostatics")

#: Control-structure switches (0/1) that are neither fact-sheet quirks nor loads.
CONTROL_SWITCHES: tuple[str, ...] = ("generator_law",)

_CURVE_DEGREE = 6  # C_P(lambda), C_T(lambda) polynomial degree (see mcttool/data/rotor_curves.json)


def _rotor_curves_json() -> dict:
    path = resources.files("mcttool").joinpath("data/rotor_curves.json")
    return json.loads(path.read_text())


def rotor_curve_params(variant: str) -> dict[str, object]:
    """Rotor-curve fields for :class:`Params` from the committed BEM fit.

    Parameters
    ----------
    variant : {"as_coded", "consistent"}
        Blade radial widths as coded (short last section) or consistent.
    """
    data = _rotor_curves_json()["variants"][variant]
    return {
        "lam_c": float(data["lambda_c"]), "lam_s": float(data["lambda_s"]),
        "lam_min": float(data["lambda_min"]), "lam_max": float(data["lambda_max"]),
        "cp_coeffs": tuple(float(c) for c in data["cp_coeffs"]),
        "ct_coeffs": tuple(float(c) for c in data["ct_coeffs"]),
    }


_AS_CODED_CURVES = rotor_curve_params("as_coded")


@dataclass(frozen=True)
class Params:
    """Parameters of the 20 m-rotor reference turbine, SI units, body frame of fact sheet §1.2.

    Body-frame origin on the shaft axis at the rotor hub's front face; x forward (nose), y
    starboard, z down. Inertias are about the body origin. Masses and inertias are physical
    values; the model multiplies them by ``virtual_mass_factor`` (§2.3).
    """

    # --- environment (§3.2, §1.1) -------------------------------------------------------------
    g: float = 9.81                      #: gravity, m/s^2
    rho: float = 1025.18                 #: sea-water density of the dynamics, kg/m^3
    z_anchor: float = 325.0              #: seabed / anchor depth, m (anchor at x = y = 0)

    # --- mass properties (§2.2), y offsets of 1e-4 m set to 0 as the fact sheet allows ----------
    m_b: float = 436230.2777029079       #: main-body mass, kg
    md_b: float = 459662.8647087694      #: main-body fixed displaced mass, kg
    xg_b: float = 7.940133542422276      #: main-body CG x, m
    zg_b: float = -2.4907136976348676    #: main-body CG z, m
    xb_b: float = 8.327856910532775      #: main-body CB x, m
    zb_b: float = -8.653973053566782     #: main-body CB z, m
    Ixx_b: float = 13022877.975588016    #: main-body roll inertia about the origin, kg m^2
    Iyy_b: float = 46229182.533554114    #: main-body pitch inertia, kg m^2
    Izz_b: float = 33403924.79842551     #: main-body yaw inertia, kg m^2
    Ixz_b: float = -9795793.963183962    #: main-body signed product sum(m x z), kg m^2
    m_r: float = 61573.053398179334      #: rotor-section mass, kg
    md_r: float = 47298.71555056741      #: rotor-section displaced mass, kg
    xg_r: float = -3.601359485879498     #: rotor-section CG x (on the shaft axis), m
    xb_r: float = -4.730415455764005     #: rotor-section CB x, m
    Ixx_r: float = 539492.81897919       #: rotor-section roll inertia, kg m^2
    Iyy_r: float = 1150355.8780920561    #: rotor-section pitch inertia about the origin, kg m^2
    Izz_r: float = 1150355.8780920561    #: rotor-section yaw inertia about the origin, kg m^2
    J_spin: float = 473649.19758001296   #: rotor spin inertia J (§2.4), kg m^2
    virtual_mass_factor: float = 2.0     #: "virtual" (added) mass factor on every entry (§2.3)

    # --- variable buoyancy (§3.1) -------------------------------------------------------------
    V_tank: float = 31.25                #: volume of each ballast tank, m^3
    x_tank_f: float = 14.579891795567997  #: forward tank centre x, m
    x_tank_a: float = 4.579891795567997   #: aft tank centre x, m
    z_tank: float = -15.34072            #: tank centre z (both tanks), m

    # --- rotor (§4) ---------------------------------------------------------------------------
    R_rotor: float = 10.0                #: tip radius, m
    x_rotor: float = -3.3358666666666656  #: rotor force point x (blade plane), m
    thrust_scale: float = 1.0            #: calibration factor on C_T
    torque_scale: float = 1.0            #: calibration factor on C_P
    # The C_P/C_T curves of the as-coded blades (mcttool/data/rotor_curves.json, fitted by
    # derivation/fit_rotor_curves.py): Params() is the as-coded turbine, like its preset.
    lam_c: float = _AS_CODED_CURVES["lam_c"]      #: curve centre, tip-speed ratio
    lam_s: float = _AS_CODED_CURVES["lam_s"]      #: curve scale
    lam_min: float = _AS_CODED_CURVES["lam_min"]  #: lower end of the fitted range
    lam_max: float = _AS_CODED_CURVES["lam_max"]  #: upper end of the fitted range
    cp_coeffs: tuple[float, ...] = _AS_CODED_CURVES["cp_coeffs"]  #: C_P(s) power-series coeffs
    ct_coeffs: tuple[float, ...] = _AS_CODED_CURVES["ct_coeffs"]  #: C_T(s) power-series coeffs
    K_gen: float = 84952.7220458971      #: generator law tau_em = -K p_r^2, N m s^2 (§4.6)
    # Cross-flow loads of the azimuth-averaged rotor (see mcttool.derivation.rotor): complex
    # coefficients identified from the reference rotor's loads at its own trim (fact sheet
    # §10.3) by derivation/identify_rotor_crossflow.py.
    rotor_nu_re: float = 0.00917185      #: in-plane force coefficient, real part
    rotor_nu_im: float = -0.0172141      #: in-plane force coefficient, imaginary part
    rotor_kappa_re: float = -0.0441421   #: moment coefficient, real part
    rotor_kappa_im: float = -0.0651417   #: moment coefficient, imaginary part

    # --- hull drag, strip theory (§5) -----------------------------------------------------------
    n_strips: int = 11                   #: stations per body (structural, not in p)
    L_body: float = 24.82511333333333    #: main-body length, m
    D_body: float = 3.9793333333333334   #: main-body diameter, m
    xc_body: float = 2.913803333333333   #: main-body station-line centre x, m
    zc_body: float = 0.0                 #: main-body station-line z, m
    Cdx_body: float = 0.4                #: main-body axial drag coefficient
    Cdn_body: float = 1.0                #: main-body cross-flow drag coefficient
    L_vbc: float = 20.0                  #: buoyancy-chamber length, m
    D_vbc: float = 4.4542728880847555    #: buoyancy-chamber diameter, m
    xc_vbc: float = 9.579891795567997    #: chamber centre x, m
    zc_vbc: float = -15.34072            #: chamber centre z, m
    Cdx_vbc: float = 0.2                 #: chamber axial drag coefficient
    Cdn_vbc: float = 1.0                 #: chamber cross-flow drag coefficient
    drag_scale: float = 1.0              #: calibration factor on hull drag

    # --- mooring cable (§6) ---------------------------------------------------------------------
    n_cable: int = 5                     #: lumped-mass elements (structural, not in p)
    L_cable: float = 606.6666666666666   #: unstretched length, m
    D_cable: float = 0.16                #: diameter, m
    mu_cable: float = 46.0               #: mass per metre, kg/m
    mud_cable: float = 20.6              #: displaced mass per metre, kg/m
    EA_cable: float = 391111111.1111111  #: axial stiffness, N
    Cd_cable: float = 1.5                #: drag coefficient
    Cid_cable: float = 1000.0            #: internal damping constant (as coded: /l), N s
    x_cap: float = 11.852053333333334    #: cable attachment point x, m
    z_cap: float = 3.0006666666666666    #: cable attachment point z, m
    k_seabed: float = 1.0e6              #: consistent seabed reaction stiffness, N/m

    # --- numerics ---------------------------------------------------------------------------
    eps_v: float = 1.0e-6                #: speed regularising |v| = sqrt(v.v + eps^2), m/s

    # --- switches (1 = as coded, see SWITCHES) and load switches (1 = on) ----------------------
    sw_hs_moment_about_cg: float = 1.0
    sw_body_drag_as_coded: float = 1.0
    sw_cable_as_coded: float = 1.0
    sw_rotor_transport_pr: float = 1.0
    sw_rotor_last_dr_as_coded: float = 1.0
    sw_ballast_mass_ignored: float = 1.0
    sw_spin_inertia_undoubled: float = 1.0
    load_drag: float = 1.0
    load_cable: float = 1.0
    load_rotor: float = 1.0
    load_hydrostatics: float = 1.0
    #: 1 = the generator law ``-K_gen p_r^2`` runs inside the plant and the torque input is an
    #: offset to it (inner loop of the tracking controller); 0 = the input is the whole torque.
    generator_law: float = 0.0

    # --- waves (§9.3; read by the sea-state synthesis and the water-velocity plant functions) --
    sw_waves_as_coded: float = 1.0
    sw_wave_deep_water_k: float = 1.0
    h_wave: float = 320.0                #: nominal water depth of the wave kinematics, m (§9.3)
    #: Morison inertia coefficients C_M = 1 + C_a of the wave acceleration on a hull strip
    #: (``consistent`` only): cross-flow C_a = 1, the potential-flow added mass of a circular
    #: cylinder (DNV-RP-C205 (2010) §6.9.1 / Table 6-1); axial C_a = 0, Froude-Krylov only (a
    #: choice: the slender-body axial added mass is small against the displaced mass).
    Cm_wave_n: float = 2.0
    Cm_wave_x: float = 1.0

    # --- operation: pumps, generator, clearances (not inputs of the generated code) ---------
    p_atm: float = 101.0e3               #: pressure the pumps work against at the surface, Pa (§11.1)
    pump_efficiency: float = 0.75        #: ballast-pump efficiency eta_p, 1 (§11.1)
    fill_rate_max: float = 7.45e-4       #: pump-rate limit of each tank's fill fraction, 1/s (§11.1)
    generator_efficiency: float = 0.98   #: electrical efficiency of the generator, 1 (P1, §4.6)
    seabed_clearance: float = 25.0       #: least height of the hull above the seabed, m (choice:
    #:                                      hull and VBC above the anchor, with margin)

    # ------------------------------------------------------------------------------------------
    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            for item in vals:
                if not math.isfinite(float(item)):
                    raise ValueError(f"parameter {f.name} = {item} is not finite")
        for name in (*SWITCHES, *LOAD_SWITCHES, *CONTROL_SWITCHES):
            if getattr(self, name) not in (0.0, 1.0):
                raise ValueError(f"switch {name} = {getattr(self, name)} must be 0 or 1")
        for name in ("cp_coeffs", "ct_coeffs"):
            if len(getattr(self, name)) != _CURVE_DEGREE + 1:
                raise ValueError(f"{name} needs {_CURVE_DEGREE + 1} coefficients, "
                                 f"got {len(getattr(self, name))}")
        positive = ("g", "rho", "m_b", "m_r", "J_spin", "virtual_mass_factor", "V_tank", "R_rotor",
                    "L_cable", "EA_cable", "D_cable", "mu_cable", "z_anchor", "lam_s", "eps_v", "h_wave")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"parameter {name} = {getattr(self, name)} must be > 0")
        for name in ("pump_efficiency", "generator_efficiency"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"parameter {name} = {getattr(self, name)} must be in (0, 1]")
        for name in ("p_atm", "fill_rate_max"):
            if getattr(self, name) <= 0:
                raise ValueError(f"parameter {name} = {getattr(self, name)} must be > 0")
        if not 0.0 <= self.seabed_clearance < self.z_anchor:
            raise ValueError(f"parameter seabed_clearance = {self.seabed_clearance} m must be in "
                             f"[0, z_anchor = {self.z_anchor}) m")
        if self.n_cable < 2:
            raise ValueError(f"n_cable = {self.n_cable} must be >= 2")
        if self.n_strips < 3 or self.n_strips % 2 == 0:
            raise ValueError(f"n_strips = {self.n_strips} must be odd and >= 3 (Simpson weights)")

    # ------------------------------------------------------------------------------------------
    @classmethod
    def preset(cls, physics: str = "as_coded", **overrides) -> "Params":
        """The shipped parameter set for a physics variant.

        Parameters
        ----------
        physics : {"as_coded", "consistent"}
            ``as_coded`` switches every fact-sheet quirk on (reproduces the published trim);
            ``consistent`` switches every one off.
        **overrides
            Field values replacing the preset's.
        """
        if physics not in ("as_coded", "consistent"):
            raise ValueError(f"physics {physics!r} must be 'as_coded' or 'consistent'")
        on = 1.0 if physics == "as_coded" else 0.0
        values: dict[str, object] = {name: on for name in SWITCHES}
        values.update(rotor_curve_params(physics))
        values.update(overrides)
        if "sw_rotor_last_dr_as_coded" in overrides and not any(
                k in overrides for k in ("cp_coeffs", "ct_coeffs")):
            variant = "as_coded" if overrides["sw_rotor_last_dr_as_coded"] else "consistent"
            values.update(rotor_curve_params(variant))
        return cls(**values)

    def replace(self, **changes) -> "Params":
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------------------------------
    def to_vector(self) -> np.ndarray:
        """The parameter vector ``p`` of the generated functions, in :func:`param_names` order."""
        out: list[float] = []
        for f in _vector_fields():
            v = getattr(self, f.name)
            out.extend(v if isinstance(v, tuple) else (v,))
        return np.asarray(out, dtype=float)

    def to_dict(self) -> dict[str, object]:
        """All fields as plain Python values (tuples as lists)."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in fields(self)}

    # ---- derived quantities used in several places -------------------------------------------
    @property
    def mass(self) -> float:
        """Physical mass of the whole turbine (tanks empty of water), kg."""
        return self.m_b + self.m_r

    @property
    def net_buoyancy_empty(self) -> float:
        """Net upward hydrostatic force with both tanks full of water (B = 0), N."""
        return (self.md_b + self.md_r - self.m_b - self.m_r) * self.g

    @property
    def tank_buoyancy_full(self) -> float:
        """Buoyancy of one tank full of air (B = 1), N."""
        return self.rho * self.V_tank * self.g

    @property
    def max_depth(self) -> float:
        """Deepest depth the turbine may be sent to: the seabed less the clearance, and no
        deeper than the cable reaches, m."""
        return min(self.z_anchor - self.seabed_clearance, self.L_cable)

    @property
    def cable_element_length(self) -> float:
        """Unstretched length of one cable element, m."""
        return self.L_cable / self.n_cable


def _vector_fields() -> list[dataclasses.Field]:
    return [f for f in fields(Params) if f.name not in STRUCTURAL_FIELDS + OPERATING_FIELDS]


#: Fields that set the *structure* of the model (array sizes) and so are baked into the
#: generated code rather than passed in ``p``.
STRUCTURAL_FIELDS: tuple[str, ...] = ("n_strips", "n_cable")

#: Fields the equations of motion do not contain (pumping cost, electrical efficiency, planning
#: clearances): read by :mod:`mcttool.energy` and the planner's limits, not passed in ``p``.
OPERATING_FIELDS: tuple[str, ...] = ("p_atm", "pump_efficiency", "fill_rate_max",
                                     "generator_efficiency", "seabed_clearance")


def param_names() -> tuple[str, ...]:
    """Names of the entries of ``p``; tuple fields expand to ``name_0, name_1, ...``."""
    names: list[str] = []
    defaults = Params.__dataclass_fields__
    for f in _vector_fields():
        default = defaults[f.name].default
        if isinstance(default, tuple):
            names.extend(f"{f.name}_{k}" for k in range(len(default)))
        else:
            names.append(f.name)
    return tuple(names)


def load_params(path: str | Path | None = None, physics: str = "as_coded") -> Params:
    """Parameters from a TOML file over the preset for ``physics``.

    The TOML holds top-level ``name = value`` pairs (or a ``[params]`` table) with field names of
    :class:`Params`; an optional ``physics = "consistent"`` key selects the preset. An unknown
    key is an error naming it.
    """
    if path is None:
        return Params.preset(physics)
    from mcttool.config_io import load_toml_table

    table = load_toml_table(path, "params", {f.name for f in fields(Params)}, "parameter file",
                            extra_allowed=("meta", "physics"))
    table.pop("meta", None)
    physics = str(table.pop("physics", physics))
    for k, v in table.items():
        if isinstance(v, list):
            table[k] = tuple(float(x) for x in v)
    return Params.preset(physics, **table)


def save_params(params: Params, path: str | Path, meta: dict | None = None) -> Path:
    """Write ``params`` as TOML (every field), with an optional ``[meta]`` table."""
    import tomli_w

    data: dict[str, object] = {"params": params.to_dict()}
    if meta:
        data["meta"] = meta
    path = Path(path)
    path.write_text(tomli_w.dumps(data))
    return path


__all__ = ["Params", "SWITCHES", "LOAD_SWITCHES", "CONTROL_SWITCHES", "param_names", "load_params", "save_params",
           "rotor_curve_params", "STRUCTURAL_FIELDS", "OPERATING_FIELDS"]
