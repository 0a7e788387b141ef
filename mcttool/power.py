"""Net power of the turbine along a depth path: the paper's model and a pump-physics alternative.

The paper (its eqs. (12)-(15); P2 eqs. 10-26; fact sheet §11.2) writes the net power of one
planning step as

    P = P_G - P_HD - P_CD,
    P_G  = 1/2 rho A c_p v^3                                  (generation at the new depth)
    P_HD = zeta1 / dt1 * max(v(z_{k+1}) - v(z_k), 0)           (re-ballast when the current rises)
    P_CD = zeta2 / dt2 * min(z_{k+1} - z_k, 0)                 (pump air in to rise; zeta2 < 0)

with P in kW, v in m/s, z in m (positive down) and the dt's in **hours** (fact sheet §11.2). The
step energy is P * T_p (kWh). With the default ``dt1 = dt2 = T_p`` the pumping energy of a step is
exactly ``zeta1 * dv + |zeta2| * |dz|`` kWh, i.e. what the zeta's mean physically (kWh per m/s of
current rise, kWh per metre of rise).

The pump-physics alternative (:class:`PumpPowerModel`) computes the same two ballast changes from
the trim sensitivities behind the zeta's (dB/dv = zeta1 / E2, dB/dz = zeta2 / E2, E2 = 14.02 kWh the
energy to empty both tanks at 50 m) but charges them with the pump law of fact sheet §11.1,
``P_empty = (P_atm + rho g z) Q_B / eta_p``, at the depth where the pumping happens, and lets a
rise of the current and a descent offset each other (only the *net* air added costs energy).

Both models share one interface, :class:`NetPowerModel`: arrays in, arrays out, broadcast, so the
DP planners evaluate every transition of a depth grid at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mcttool import paper

# Fact sheet §11.1: both tanks emptied at 50 m cost E2 = 14.02 kWh; this constant turns the zeta's
# (kWh per unit change) back into the trim sensitivities of the fill fraction.
E2_KWH = paper.E2_KWH
SECONDS_PER_HOUR = 3600.0
#: Tank volume of the reference turbine behind the paper's trim sensitivities, m^3 (§3.1).
REFERENCE_TANK_VOLUME_M3 = 31.25


# ---------------------------------------------------------------------------------------------
# The physical laws (SI): generator law, electrical power, pumping. Each is written only here.
# ---------------------------------------------------------------------------------------------
def generator_torque(p_r, tau_input, params):
    """Generator torque on the rotor, N m.

    With the generator law in the plant (``params.generator_law`` = 1) the torque input is an
    offset to the law, ``tau_gen = -K_gen p_r^2 + tau_input`` (fact sheet §4.6); otherwise the
    input is the whole torque. :func:`mcttool.derivation.model.generator_torque` is the same
    expression in the equations of motion.

    Parameters
    ----------
    p_r : float or ndarray
        Rotor speed, rad/s.
    tau_input : float or ndarray
        Torque input ``tau_em``, N m.
    params : mcttool.params.Params
    """
    return np.asarray(tau_input, dtype=float) - params.generator_law * params.K_gen * np.square(p_r)


def electrical_power_w(p_r, tau_gen, params):
    """Electrical power ``P_G = -tau_gen p_r eta_gen``, W (P1's generator model, §4.6)."""
    return -np.asarray(tau_gen, dtype=float) * np.asarray(p_r, dtype=float) \
        * params.generator_efficiency


def pump_pressure_pa(depth_m, params):
    """Pressure the pumps work against at a depth, ``p_atm + rho g z``, Pa (fact sheet §11.1)."""
    return params.p_atm + params.rho * params.g * np.maximum(np.asarray(depth_m, dtype=float), 0.0)


def pump_energy_j(fill_rise, depth_m, params):
    """Energy to raise the air fill of the tanks by ``fill_rise`` at a tank depth, J.

    Emptying water costs ``(p_atm + rho g z) V_tank dB / eta_p`` (fact sheet §11.1); flooding
    (a negative rise) is free.

    Parameters
    ----------
    fill_rise : float or ndarray
        Fill-fraction change of each tank, summed over the tanks (negative parts cost nothing).
    depth_m : float or ndarray
        Depth of the tanks, m, positive down.
    params : mcttool.params.Params
    """
    rise = np.maximum(np.asarray(fill_rise, dtype=float), 0.0)
    return pump_pressure_pa(depth_m, params) * params.V_tank * rise / params.pump_efficiency


@dataclass(frozen=True)
class PowerSettings:
    """Coefficients of the paper's net-power model (eqs. (12)-(15)).

    Attributes
    ----------
    rho : float
        Water density of the power model, kg/m^3 (1030, paper §IV; the dynamics use 1025.18).
    area : float
        Rotor swept area, m^2 (100 pi: rotor radius 10 m).
    cp : float
        Average power coefficient, 1 (0.415).
    zeta1 : float
        Hold-depth coefficient, kWh/(m/s) (9.113): pumping energy per m/s of current rise.
    zeta2 : float
        Change-depth coefficient, kWh/m (-0.0365): negative, so a rise (dz < 0) costs energy.
    t_p_h : float
        Planning step T_p, h. Step energy = P * T_p.
    dt1_h : float or None
        Hold-depth interval of eq. (14), h; None means T_p.
    dt2_h : float or None
        Change-depth interval of eq. (15), h; None means T_p.
    """

    rho: float = paper.POWER_RHO
    area: float = 100.0 * math.pi
    cp: float = paper.POWER_CP
    zeta1: float = paper.ZETA1_KWH_PER_M_S
    zeta2: float = paper.ZETA2_KWH_PER_M
    t_p_h: float = 1.0
    dt1_h: float | None = None
    dt2_h: float | None = None

    def __post_init__(self) -> None:
        for name in ("rho", "area", "cp", "t_p_h"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"PowerSettings.{name} = {value!r} must be finite and > 0")
        if not self.cp <= 16.0 / 27.0:
            raise ValueError(f"PowerSettings.cp = {self.cp} exceeds the Betz limit 16/27 = 0.593")
        if not (math.isfinite(self.zeta1) and self.zeta1 >= 0):
            raise ValueError(f"PowerSettings.zeta1 = {self.zeta1} kWh/(m/s) must be >= 0")
        if not (math.isfinite(self.zeta2) and self.zeta2 <= 0):
            raise ValueError(f"PowerSettings.zeta2 = {self.zeta2} kWh/m must be <= 0 (rising costs)")
        for name in ("dt1_h", "dt2_h"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"PowerSettings.{name} = {value!r} h must be None or > 0")

    @classmethod
    def from_params(cls, params, t_p_h: float = 1.0) -> "PowerSettings":
        """The paper's coefficients with the rotor area of ``params`` (pi R^2)."""
        return cls(area=math.pi * params.R_rotor**2, t_p_h=t_p_h)

    @property
    def hold_interval_h(self) -> float:
        """Hold-depth interval dt1, h."""
        return self.t_p_h if self.dt1_h is None else self.dt1_h

    @property
    def change_interval_h(self) -> float:
        """Change-depth interval dt2, h."""
        return self.t_p_h if self.dt2_h is None else self.dt2_h


@dataclass(frozen=True)
class PumpSettings:
    """Ballast-pump data of fact sheet §11.1 for :class:`PumpPowerModel`.

    Attributes
    ----------
    p_atm_kpa : float
        Pressure inside the (vacuum-backed) tank the pump works against at the surface, kPa (101).
    rho_g_kpa_per_m : float
        Hydrostatic pressure gradient, kPa/m (10.1).
    eta_p : float
        Pump efficiency, 1 (0.75).
    tank_volume_m3 : float
        Volume of one of the two tanks, m^3 (31.25).
    n_tanks : int
        Number of tanks moved together (2: forward and aft get the same command).
    db_dv : float
        Fill-fraction change per m/s of current rise that holds the depth, 1/(m/s)
        (zeta1 / E2 = 0.650).
    db_dz : float
        Fill-fraction change per metre of descent at constant current, 1/m
        (zeta2 / E2 = -0.0026).
    max_fill_rate_per_s : float
        Pump-rate limit of the fill fraction, 1/s (7.45e-4).
    """

    p_atm_kpa: float = 101.0
    rho_g_kpa_per_m: float = 10.1
    eta_p: float = 0.75
    tank_volume_m3: float = 31.25
    n_tanks: int = 2
    db_dv: float = paper.ZETA1_KWH_PER_M_S / E2_KWH
    db_dz: float = paper.ZETA2_KWH_PER_M / E2_KWH
    max_fill_rate_per_s: float = 7.45e-4

    def __post_init__(self) -> None:
        for name in ("p_atm_kpa", "rho_g_kpa_per_m", "tank_volume_m3", "max_fill_rate_per_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"PumpSettings.{name} = {value!r} must be finite and > 0")
        if not 0 < self.eta_p <= 1:
            raise ValueError(f"PumpSettings.eta_p = {self.eta_p} must be in (0, 1]")
        if self.n_tanks < 1:
            raise ValueError(f"PumpSettings.n_tanks = {self.n_tanks} must be >= 1")
        if not (math.isfinite(self.db_dv) and self.db_dv >= 0):
            raise ValueError(f"PumpSettings.db_dv = {self.db_dv} 1/(m/s) must be >= 0")
        if not (math.isfinite(self.db_dz) and self.db_dz <= 0):
            raise ValueError(f"PumpSettings.db_dz = {self.db_dz} 1/m must be <= 0")

    @classmethod
    def from_params(cls, params) -> "PumpSettings":
        """Pump data of ``params`` (pressure, efficiency, tank volume, rate limit).

        The trim sensitivities are the paper's (zeta / E2) for the reference's 31.25 m^3 tanks,
        scaled by ``31.25 / V_tank``: the water volume that re-trims the turbine is the same
        whatever the tank size, so a larger tank moves its fill fraction less.
        """
        scale = REFERENCE_TANK_VOLUME_M3 / params.V_tank
        return cls(p_atm_kpa=params.p_atm / 1e3, rho_g_kpa_per_m=params.rho * params.g / 1e3,
                   eta_p=params.pump_efficiency, tank_volume_m3=params.V_tank,
                   db_dv=paper.ZETA1_KWH_PER_M_S / E2_KWH * scale,
                   db_dz=paper.ZETA2_KWH_PER_M / E2_KWH * scale,
                   max_fill_rate_per_s=params.fill_rate_max)

    def empty_energy_kwh_per_fill(self, depth_m):
        """Energy to raise the fill fraction of all tanks by 1 at a depth, kWh (fact sheet §11.1).

        Parameters
        ----------
        depth_m : float or ndarray
            Depth where the water is pumped out, m, positive down.
        """
        pressure_kpa = self.p_atm_kpa + self.rho_g_kpa_per_m * np.asarray(depth_m, dtype=float)
        volume = self.n_tanks * self.tank_volume_m3
        return pressure_kpa * volume / self.eta_p / SECONDS_PER_HOUR  # kPa m^3 = kJ -> kWh


def generated_power_kw(speed, settings: PowerSettings = PowerSettings()):
    """Generated power P_G = 1/2 rho A c_p v^3 (paper eq. (13)), kW.

    Parameters
    ----------
    speed : float or ndarray
        Current speed at the operating depth, m/s (>= 0).
    settings : PowerSettings
        Coefficients.

    Returns
    -------
    float or ndarray
        Power, kW (67.14 kW at 1 m/s with the paper's numbers).
    """
    v = np.asarray(speed, dtype=float)
    return 0.5 * settings.rho * settings.area * settings.cp * v**3 / 1000.0


@dataclass(frozen=True)
class StepEnergy:
    """Energy terms of one (or an array of) planning step(s), kWh.

    Attributes
    ----------
    generated_kwh, pump_kwh : float or ndarray
        Generated energy and pumping energy spent (>= 0), kWh.
    """

    generated_kwh: np.ndarray
    pump_kwh: np.ndarray

    @property
    def net_kwh(self):
        """Net energy generated minus pumped, kWh."""
        return self.generated_kwh - self.pump_kwh


class NetPowerModel(Protocol):
    """Anything that prices a planning step.

    ``step_energy(gen_kw, v_from, v_to, z_from, z_to)`` takes the mean generated power over the step
    at the new depth (kW), the current at the old depth at the step start and at the new depth at
    the step end (m/s) and the two depths (m); every argument broadcasts. ``t_p_h`` is the step, h.
    """

    t_p_h: float

    def step_energy(self, gen_kw, v_from, v_to, z_from, z_to) -> StepEnergy:  # pragma: no cover
        ...


class PaperPowerModel:
    """The paper's net-power model, eqs. (12)-(15), priced over one planning step.

    Parameters
    ----------
    settings : PowerSettings
        Coefficients and the intervals T_p, dt1, dt2 (h).
    """

    name = "paper"

    def __init__(self, settings: PowerSettings = PowerSettings()):
        self.settings = settings
        self.t_p_h = settings.t_p_h

    def pump_power_kw(self, v_from, v_to, z_from, z_to):
        """P_HD + P_CD of eqs. (14)-(15), kW (>= 0)."""
        s = self.settings
        dv = np.asarray(v_to, dtype=float) - np.asarray(v_from, dtype=float)
        dz = np.asarray(z_to, dtype=float) - np.asarray(z_from, dtype=float)
        p_hd = s.zeta1 / s.hold_interval_h * np.maximum(dv, 0.0)  # eq. (14)
        p_cd = s.zeta2 / s.change_interval_h * np.minimum(dz, 0.0)  # eq. (15); zeta2<0, dz<0
        return p_hd + p_cd

    def net_power_kw(self, gen_kw, v_from, v_to, z_from, z_to):
        """Net power P = P_G - P_HD - P_CD of eq. (12), kW."""
        return np.asarray(gen_kw, dtype=float) - self.pump_power_kw(v_from, v_to, z_from, z_to)

    def step_energy(self, gen_kw, v_from, v_to, z_from, z_to) -> StepEnergy:
        """Energy of a planning step (P * T_p), kWh; see :class:`NetPowerModel`."""
        t = self.t_p_h
        return StepEnergy(
            generated_kwh=np.asarray(gen_kw, dtype=float) * t,
            pump_kwh=self.pump_power_kw(v_from, v_to, z_from, z_to) * t,
        )


class PumpPowerModel:
    """Pump-physics pricing of the ballast changes (fact sheet §11.1) behind the same interface.

    The fill change of a step is ``dB = db_dv * (v_to - v_from) + db_dz * (z_to - z_from)`` (the
    chain rule of fact sheet §11.2); air is added (water pumped out against
    ``P_atm + rho g z``) only when dB > 0, at the mean of the two depths; flooding is free.

    Parameters
    ----------
    pump : PumpSettings
        Pump and tank data.
    t_p_h : float
        Planning step, h.
    """

    name = "pump"

    def __init__(self, pump: PumpSettings = PumpSettings(), t_p_h: float = 1.0):
        if not (math.isfinite(t_p_h) and t_p_h > 0):
            raise ValueError(f"t_p_h = {t_p_h!r} h must be finite and > 0")
        self.pump = pump
        self.t_p_h = float(t_p_h)

    def fill_change(self, v_from, v_to, z_from, z_to):
        """Fill-fraction change of both tanks that trims the turbine at the new (v, z), 1."""
        dv = np.asarray(v_to, dtype=float) - np.asarray(v_from, dtype=float)
        dz = np.asarray(z_to, dtype=float) - np.asarray(z_from, dtype=float)
        return self.pump.db_dv * dv + self.pump.db_dz * dz

    def step_energy(self, gen_kw, v_from, v_to, z_from, z_to) -> StepEnergy:
        """Energy of a planning step, kWh; see :class:`NetPowerModel`."""
        d_fill = self.fill_change(v_from, v_to, z_from, z_to)
        z_pump = 0.5 * (np.asarray(z_from, dtype=float) + np.asarray(z_to, dtype=float))
        pump = np.maximum(d_fill, 0.0) * self.pump.empty_energy_kwh_per_fill(z_pump)
        return StepEnergy(generated_kwh=np.asarray(gen_kw, dtype=float) * self.t_p_h, pump_kwh=pump)

    def pump_time_s(self, v_from, v_to, z_from, z_to):
        """Time the pumps need for the step's fill change at the rate limit, s."""
        return np.abs(self.fill_change(v_from, v_to, z_from, z_to)) / self.pump.max_fill_rate_per_s


def make_power_model(kind: str = "paper", t_p_h: float = 1.0, params=None) -> NetPowerModel:
    """Return the net-power model called ``kind`` (``"paper"`` or ``"pump"``) for a step T_p (h).

    ``params`` (a :class:`mcttool.params.Params`, default the reference turbine) sets the rotor
    area and the pump data.
    """
    if params is None:
        from mcttool.params import Params

        params = Params()
    if kind == "paper":
        return PaperPowerModel(PowerSettings.from_params(params, t_p_h=t_p_h))
    if kind == "pump":
        return PumpPowerModel(PumpSettings.from_params(params), t_p_h=t_p_h)
    raise ValueError(f"power model {kind!r} is not one of 'paper', 'pump'")


def mean_generated_power_kw(speed_samples, settings: PowerSettings = PowerSettings(), axis=0):
    """Time-mean of P_G over samples taken uniformly across a step (trapezoid rule), kW.

    Parameters
    ----------
    speed_samples : ndarray
        Speeds at the sub-sample instants of a step, including both ends, m/s; time along ``axis``.
    settings : PowerSettings
        Coefficients.
    axis : int
        Time axis.
    """
    p = generated_power_kw(speed_samples, settings)
    n = p.shape[axis]
    if n < 2:
        raise ValueError(f"need >= 2 samples per step (both ends) to integrate P_G, got {n}")
    # Trapezoid on a uniform grid: mean = (sum - (first + last)/2) / (n - 1).
    first = np.take(p, 0, axis=axis)
    last = np.take(p, -1, axis=axis)
    return (p.sum(axis=axis) - 0.5 * (first + last)) / (n - 1)


def path_energy_kwh(model: NetPowerModel, gen_kw, v_start, v_end, depths_m, path_idx):
    """Net, generated and pumping energy of a depth path over a run, kWh.

    Parameters
    ----------
    model : NetPowerModel
        Step pricing.
    gen_kw : ndarray, shape (n_steps, n_z)
        Mean generated power during step k if the turbine sits at depth j, kW.
    v_start, v_end : ndarray, shape (n_steps, n_z)
        Current at depth j the ballast is trimmed for at the start and at the end of step k, m/s.
    depths_m : ndarray, shape (n_z,)
        Depth grid, m.
    path_idx : ndarray of int, shape (n_steps + 1,)
        Depth index at every planning instant (the first is the start depth).

    Returns
    -------
    StepEnergy
        Arrays of shape (n_steps,) with the energy of every step.
    """
    path_idx = np.asarray(path_idx, dtype=int)
    n_steps = gen_kw.shape[0]
    if path_idx.shape != (n_steps + 1,):
        raise ValueError(f"path has {path_idx.shape} indices, expected ({n_steps + 1},)")
    if path_idx.min() < 0 or path_idx.max() >= len(depths_m):
        raise ValueError(f"path index outside the depth grid 0..{len(depths_m) - 1}")
    k = np.arange(n_steps)
    i_from, i_to = path_idx[:-1], path_idx[1:]
    return model.step_energy(
        gen_kw[k, i_to], v_start[k, i_from], v_end[k, i_to], depths_m[i_from], depths_m[i_to]
    )
