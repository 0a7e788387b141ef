"""The plant's stepping, its agreement across cable variants and integrators, and bad input."""

import numpy as np
import pytest

from mcttool.params import Params
from mcttool.plant import IntegratorSettings, Plant

# The reference model's own trim (fact sheet §10.3): uniform 1.6 m/s, fills 0.5.
X_REF = np.array([0, 0, 0, 0, 1.6343, 0, 0, 555.85, 1.77, 50.363, 0.00731, 0.01890, 3.14876])
K = 84952.7220458971
U_REF = np.array([0.5, 0.5, -K * 1.6343**2])
E_REF = np.array([1.6, 0.0, 0.0])


@pytest.fixture(scope="module")
def plants():
    return {c: Plant(cable=c) for c in ("quasi_static", "lumped")}


def test_reference_trim_is_nearly_an_equilibrium(plants):
    """At the fact sheet's re-computed trim (§10.3) the generated plant is at rest to within
    the rounding of the published numbers, and the loads match the published table."""
    for plant in plants.values():
        x = plant.expand_state(X_REF, E_REF)
        xdot = plant.rhs(x, U_REF, E_REF)
        assert np.abs(xdot[:3]).max() < 2e-3 and np.abs(xdot[3:7]).max() < 1e-3
        out = plant.outputs(x, U_REF, E_REF)
        assert out["cable_tension"] == pytest.approx(630.8e3, rel=0.002)
        assert out["rotor_thrust"] == pytest.approx(419.42e3, rel=0.005)
        assert out["C_P"] == pytest.approx(0.568, abs=0.002)
        assert out["tip_speed_ratio"] == pytest.approx(10.21, abs=0.02)
        np.testing.assert_allclose([out["cable_fx"], out["cable_fz"]], [-488.40e3, 399.28e3],
                                   rtol=0.002)


def test_integrators_agree_on_the_lumped_plant(plants):
    """The compiled ROS2 (0.05 s steps) and scipy's adaptive Radau give the same 60 s response
    to a fill step on the stiff lumped plant."""
    u = U_REF + np.array([0.05, 0.05, 0.0])
    lumped = plants["lumped"]
    x0 = lumped.expand_state(X_REF, E_REF)
    x = x0.copy()
    for _ in range(30):
        x = lumped.step(x, u, E_REF, 2.0)
    radau = lumped.step(x0, u, E_REF, 60.0,
                        settings=IntegratorSettings("radau", 1.0, rtol=1e-7, atol=1e-7))
    moved = abs(x[9] - X_REF[9])
    assert moved > 0.5                                       # the fill step lifts it
    assert abs(radau[9] - x[9]) < 1e-3 * moved
    np.testing.assert_allclose(radau[10:13], x[10:13], atol=1e-5)


def test_cable_variants_share_statics_and_settle_alike(plants):
    """Lumped and quasi-static cables have the same statics: after a fill step both settle to
    the same new equilibrium (the lumped nodes' velocities add cable damping in the transient,
    which the quasi-static cable lacks, so only the settled states are compared)."""
    u = U_REF + np.array([0.05, 0.05, 0.0])
    final = {}
    for name, plant in plants.items():
        x = plant.expand_state(X_REF, E_REF)
        for _ in range(100):          # the sway/yaw mode settles over ~1.5 h
            x = plant.step(x, u, E_REF, 60.0)
        assert np.abs(plant.rhs(x, u, E_REF)[:7]).max() < 1e-4
        final[name] = x[:13]
    assert abs(final["quasi_static"][9] - X_REF[9]) > 2.0
    np.testing.assert_allclose(final["quasi_static"][7:10], final["lumped"][7:10], atol=0.02)
    np.testing.assert_allclose(final["quasi_static"][10:13], final["lumped"][10:13], atol=2e-5)


@pytest.mark.parametrize("bad, message", [
    (lambda x: np.r_[x[:-1], np.nan], "not finite"),
    (lambda x: np.r_[x[:9], -3.0, x[10:]], "above the surface"),
    (lambda x: np.r_[x[:9], 330.0, x[10:]], "below the seabed"),
    (lambda x: np.r_[x[:7], 900.0, x[8:]], "cannot reach"),
    (lambda x: x[:12], "shape"),
])
def test_bad_state_raises(plants, bad, message):
    plant = plants["quasi_static"]
    with pytest.raises(ValueError, match=message):
        plant.rhs(bad(X_REF.copy()), U_REF, E_REF)


def test_a_checked_state_changed_in_place_is_checked_again(plants):
    # validate_state passes the state it checked last without checking it again (the loop
    # records the tension and steps the same state); a change in place is a new state
    plant = plants["quasi_static"]
    x = X_REF.copy()
    plant.validate_state(x)
    plant.validate_state(x)
    x[9] = -3.0
    with pytest.raises(ValueError, match="above the surface"):
        plant.validate_state(x)
    x[9], x[12] = X_REF[9], np.nan
    with pytest.raises(ValueError, match=r"\['psi'\] are not finite"):
        plant.validate_state(x)


@pytest.mark.parametrize("u, message", [
    ([1.2, 0.5, -2e5], "B_f = 1.2 is outside \\[0, 1\\]"),
    ([0.5, -0.1, -2e5], "B_a = -0.1 is outside"),
    ([0.5, 0.5, np.inf], "not finite"),
    ([0.5, 0.5], "shape"),
])
def test_bad_input_raises(plants, u, message):
    with pytest.raises(ValueError, match=message):
        plants["quasi_static"].step(X_REF, u, E_REF, 2.0)


def test_bad_environment_raises(plants):
    with pytest.raises(ValueError, match="current speed"):
        plants["quasi_static"].rhs(X_REF, U_REF, [7.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="shear"):
        plants["quasi_static"].rhs(X_REF, U_REF, [1.6, 0.5, 0.0])


def test_divergence_is_reported_with_time_and_state(plants):
    """Explicit RK4 with 0.5 s steps on the as-coded lumped cable (node modes near 265 rad/s)
    is unstable: the plant raises, naming the time and the state, instead of returning junk."""
    plant = plants["lumped"]
    x = plant.expand_state(X_REF, E_REF)
    with pytest.raises(RuntimeError, match=r"diverged .*t = "):
        for k in range(20):
            x = plant.step(x, U_REF, E_REF, 2.0, settings=IntegratorSettings("rk4", 0.5),
                           t=2.0 * k)


def test_simulate_returns_unit_tagged_dataset(plants):
    plant = plants["quasi_static"]
    ds = plant.simulate(X_REF, 20.0, 2.0, u=U_REF, e=E_REF)
    assert ds.sizes["time"] == 11
    assert ds["z"].attrs["units"] == "m" and ds["tau_em"].attrs["units"] == "N m"
    assert ds["cable_tension"].attrs["units"] == "N"
    assert np.isfinite(ds["z"]).all()
    with pytest.raises(ValueError, match="multiple of dt"):
        plant.simulate(X_REF, 3.0, 2.0, u=U_REF, e=E_REF)


def test_consistent_physics_gives_its_own_trim_direction():
    """Hydrostatic moments about the origin (consistent §3.3) pitch the trim nose up (fact sheet
    §10.4: 5.24 deg instead of 1.08 deg): started at the as-coded trim, pitch rises."""
    plant = Plant(Params.preset("as_coded", sw_hs_moment_about_cg=0.0), cable="quasi_static")
    x = X_REF.copy()
    for _ in range(30):
        x = plant.step(x, U_REF, E_REF, 2.0)
    assert x[11] > X_REF[11] + np.deg2rad(1.0)
