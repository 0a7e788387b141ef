"""Net-power models: the paper's eqs. (12)-(15) and the pump-physics alternative (fact sheet §11)."""

import math

import numpy as np
import pytest

from mcttool.power import (
    E2_KWH,
    PaperPowerModel,
    PowerSettings,
    PumpPowerModel,
    PumpSettings,
    generated_power_kw,
    make_power_model,
    mean_generated_power_kw,
    path_energy_kwh,
)


def test_generated_power_matches_fact_sheet():
    # Fact sheet §11.2: 67.14 v^3 kW; 67.1 kW at 1 m/s, 275.0 kW at 1.6 m/s.
    assert generated_power_kw(1.0) == pytest.approx(0.5 * 1030 * 100 * math.pi * 0.415 / 1000)
    assert generated_power_kw(1.0) == pytest.approx(67.14, abs=0.01)
    assert generated_power_kw(1.6) == pytest.approx(275.0, abs=0.1)
    v = np.array([0.5, 1.0, 2.0])
    np.testing.assert_allclose(generated_power_kw(v) / generated_power_kw(1.0), v**3)


def test_paper_pump_terms_only_charge_current_rise_and_ascent():
    model = PaperPowerModel(PowerSettings(t_p_h=1.0))
    # eq. (14): zeta1 * dv over the hold interval; a current drop is free.
    e = model.step_energy(0.0, 1.5, 1.6, 50.0, 50.0)
    assert float(e.pump_kwh) == pytest.approx(9.113 * 0.1)
    assert float(model.step_energy(0.0, 1.6, 1.5, 50.0, 50.0).pump_kwh) == 0.0
    # eq. (15): zeta2 < 0 times dz < 0 (rising) costs; sinking is free.
    assert float(model.step_energy(0.0, 1.6, 1.6, 50.0, 40.0).pump_kwh) == pytest.approx(0.0365 * 10)
    assert float(model.step_energy(0.0, 1.6, 1.6, 50.0, 60.0).pump_kwh) == 0.0
    # Net = generated * T_p - pumping.
    e = model.step_energy(275.0, 1.5, 1.6, 50.0, 40.0)
    assert float(e.net_kwh) == pytest.approx(275.0 - 0.9113 - 0.365)


def test_paper_intervals_scale_the_pump_power():
    # P = zeta/dt: a hold interval of T_p / 4 charges four times the energy per step.
    base = PaperPowerModel(PowerSettings(t_p_h=1.0))
    quarter = PaperPowerModel(PowerSettings(t_p_h=1.0, dt1_h=0.25))
    a = float(base.step_energy(0.0, 1.5, 1.6, 50.0, 50.0).pump_kwh)
    b = float(quarter.step_energy(0.0, 1.5, 1.6, 50.0, 50.0).pump_kwh)
    assert b == pytest.approx(4 * a)
    # Power in kW is independent of T_p when dt1 = dt2 = T_p is not used: P_HD = zeta1 dv / dt1.
    two_h = PaperPowerModel(PowerSettings(t_p_h=2.0, dt1_h=1.0))
    assert float(two_h.pump_power_kw(1.5, 1.6, 50, 50)) == pytest.approx(0.9113)


def test_pump_physics_reproduces_e2_and_zeta_at_design_depth():
    pump = PumpSettings()
    # Emptying both 31.25 m^3 tanks at 50 m: (101 + 10.1*50) kPa * 62.5 m^3 / 0.75 = 14.03 kWh.
    assert float(pump.empty_energy_kwh_per_fill(50.0)) == pytest.approx(E2_KWH, rel=2e-3)
    model = PumpPowerModel(pump, t_p_h=1.0)
    paper = PaperPowerModel(PowerSettings(t_p_h=1.0))
    # A 10 m rise around 50 m costs what zeta2 says (the zeta's are E2 times the sensitivities).
    rise = float(model.step_energy(0.0, 1.6, 1.6, 55.0, 45.0).pump_kwh)
    assert rise == pytest.approx(float(paper.step_energy(0.0, 1.6, 1.6, 55.0, 45.0).pump_kwh), rel=2e-3)
    # Deeper pumping costs more (the pump works against P_atm + rho g z).
    deep = float(model.step_energy(0.0, 1.6, 1.6, 195.0, 185.0).pump_kwh)
    assert deep / rise == pytest.approx((101 + 10.1 * 190) / (101 + 10.1 * 50), rel=1e-9)
    # A current rise met by a descent needs less net air than the two charged separately.
    both = float(model.step_energy(0.0, 1.5, 1.6, 50.0, 60.0).pump_kwh)
    only_dv = float(model.step_energy(0.0, 1.5, 1.6, 50.0, 50.0).pump_kwh)
    assert 0.0 < both < only_dv
    # Pump time of a 10 m change: 0.026 fill at 7.45e-4 /s = 35 s.
    assert float(model.pump_time_s(1.6, 1.6, 50, 40)) == pytest.approx(10 * 0.0365 / 14.02 / 7.45e-4)


def test_both_models_share_the_interface_and_broadcast():
    gen = np.full((3, 4), 200.0)
    for kind in ("paper", "pump"):
        model = make_power_model(kind, 1.0)
        e = model.step_energy(gen, 1.6, np.full((3, 4), 1.7), 50.0, np.array([40.0, 50.0, 60.0, 70.0]))
        assert np.shape(e.net_kwh) == (3, 4)
        assert np.all(e.pump_kwh >= 0)
    with pytest.raises(ValueError, match="power model 'wind'"):
        make_power_model("wind")


def test_mean_generated_power_is_trapezoid_of_v_cubed():
    v = np.array([1.0, 1.0, 1.0])
    assert float(mean_generated_power_kw(v)) == pytest.approx(float(generated_power_kw(1.0)))
    ramp = np.linspace(1.0, 2.0, 2001)
    # Integral of v^3 over a linear ramp 1..2: (2^4 - 1) / 4 = 3.75.
    assert float(mean_generated_power_kw(ramp)) == pytest.approx(3.75 * float(generated_power_kw(1.0)), rel=1e-6)
    with pytest.raises(ValueError, match="need >= 2 samples"):
        mean_generated_power_kw(np.array([1.0]))


def test_path_energy_sums_steps_and_checks_the_path():
    model = PaperPowerModel()
    depths = np.array([40.0, 50.0, 60.0])
    gen = np.array([[300.0, 280.0, 260.0], [310.0, 290.0, 270.0]])
    v = np.array([[1.70, 1.65, 1.60], [1.70, 1.65, 1.60]])
    e = path_energy_kwh(model, gen, v, v, depths, np.array([1, 0, 0]))
    # Step 0: rise 10 m at 280 -> 300 kW, current at the turbine 1.65 -> 1.70 m/s.
    assert e.net_kwh[0] == pytest.approx(300.0 - 9.113 * 0.05 - 0.365)
    assert e.net_kwh[1] == pytest.approx(310.0)
    with pytest.raises(ValueError, match="expected"):
        path_energy_kwh(model, gen, v, v, depths, np.array([0, 0]))
    with pytest.raises(ValueError, match="outside the depth grid"):
        path_energy_kwh(model, gen, v, v, depths, np.array([0, 3, 0]))


@pytest.mark.parametrize("kwargs, match", [
    ({"cp": 0.7}, "Betz"),
    ({"zeta2": 0.0365}, "zeta2"),
    ({"zeta1": -1.0}, "zeta1"),
    ({"t_p_h": 0.0}, "t_p_h"),
    ({"dt1_h": -0.25}, "dt1_h"),
])
def test_bad_power_settings_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PowerSettings(**kwargs)


def test_bad_pump_settings_are_named():
    with pytest.raises(ValueError, match="eta_p"):
        PumpSettings(eta_p=1.5)
    with pytest.raises(ValueError, match="db_dz"):
        PumpSettings(db_dz=0.01)
    with pytest.raises(ValueError, match="t_p_h"):
        PumpPowerModel(t_p_h=float("nan"))


def test_the_change_depth_interval_scales_only_the_change_depth_term():
    # eq. (15) divides by dt2, eq. (14) by dt1: dt2 = T_p / 2 doubles the rise's power only
    base = PaperPowerModel(PowerSettings(t_p_h=1.0))
    half = PaperPowerModel(PowerSettings(t_p_h=1.0, dt2_h=0.5))
    rise, hold = (1.6, 1.6, 50.0, 40.0), (1.5, 1.6, 50.0, 50.0)
    assert float(half.pump_power_kw(*rise)) == pytest.approx(2 * 0.0365 * 10)
    assert float(half.pump_power_kw(*hold)) == pytest.approx(float(base.pump_power_kw(*hold)))


@pytest.mark.parametrize("t_p_h", [0.25, 2.0])
def test_step_energy_is_power_times_the_step(t_p_h):
    # with dt1 = dt2 = T_p the pumping energy of a step is zeta1 dv + |zeta2| |dz| kWh whatever
    # T_p (module docstring); the generated energy is P_G T_p
    model = PaperPowerModel(PowerSettings(t_p_h=t_p_h))
    e = model.step_energy(275.0, 1.5, 1.6, 50.0, 40.0)
    assert float(e.pump_kwh) == pytest.approx(9.113 * 0.1 + 0.0365 * 10)
    assert float(e.generated_kwh) == pytest.approx(275.0 * t_p_h)
    assert float(model.pump_power_kw(1.5, 1.6, 50.0, 40.0)) == pytest.approx(
        (9.113 * 0.1 + 0.0365 * 10) / t_p_h)


def test_pump_physics_charges_nothing_for_flooding_and_pumps_both_ways_alike():
    model = PumpPowerModel(PumpSettings(), t_p_h=1.0)
    # a descent at a constant current, a drop of the current at a constant depth: less air is
    # needed, the tanks flood, and flooding is free (fact sheet §11.1)
    assert float(model.step_energy(0.0, 1.6, 1.6, 50.0, 60.0).pump_kwh) == 0.0
    assert float(model.step_energy(0.0, 1.6, 1.5, 50.0, 50.0).pump_kwh) == 0.0
    # but the pumps take as long to move the water in as out: 10 m down as long as 10 m up
    up = float(model.pump_time_s(1.6, 1.6, 50.0, 40.0))
    assert float(model.pump_time_s(1.6, 1.6, 50.0, 60.0)) == pytest.approx(up)
    assert float(model.pump_time_s(1.6, 1.5, 50.0, 50.0)) == pytest.approx(
        0.1 * 9.113 / 14.02 / 7.45e-4)


@pytest.fixture(scope="module")
def design_trim():
    from mcttool.params import Params
    from mcttool.plant.trim import trim_point

    return trim_point(1.6, depth=50.0, params=Params().replace(generator_law=1.0))


def test_the_generator_law_is_the_one_in_the_equations_of_motion(design_trim):
    """The loop's P_gen (mcttool.sim.loop) is built from these two laws: the torque the trim
    solved with the generated equations of motion, and an electrical power that is positive
    while the generator brakes the spinning rotor, 98 % of the shaft power."""
    from mcttool.power import electrical_power_w, generator_torque
    from mcttool.states import IDX

    p = design_trim.params
    p_r = float(design_trim.x_eq[IDX["p_r"]])
    tau = float(generator_torque(p_r, design_trim.u_eq[2], p))
    assert tau == pytest.approx(design_trim.outputs["generator_torque"], rel=1e-9)
    assert tau < 0 < p_r
    assert float(generator_torque(p_r, -5.0e4, p.replace(generator_law=0.0))) == -5.0e4
    power = float(electrical_power_w(p_r, tau, p))
    assert power == pytest.approx(0.98 * abs(tau) * p_r)
    # the design point of a 700 kW turbine at 1.6 m/s: a few hundred kW
    assert 100e3 < power < 700e3
