"""The study's ocean for the plant: the field's profile in the mooring frame, the turbulence at
the rotor, main body and chamber, the sea state turned into that frame."""

import numpy as np
import pytest

from mcttool.plant.environment import ProfileEnvironment
from mcttool.sim.environment import OceanEnvironment, Turbulence, turbulence_points
from mcttool.sim.sea_states import sea_schedule
from mcttool.states import IDX, N_STATES


@pytest.fixture(scope="module")
def field():
    from mcttool import registry

    return registry.FIELDS.get("low")()


def _state(depth):
    x = np.zeros(N_STATES)
    x[IDX["z"]] = depth
    return x


def test_profile_is_the_field_in_the_mooring_frame(field):
    env = OceanEnvironment(field, 325.0)
    t = 21 * 86400.0 + 1234.0
    pe = env.at(t, _state(60.0))
    assert isinstance(pe, ProfileEnvironment)
    assert pe.depths[0] == 0.0 and pe.depths[-1] >= 325.0
    np.testing.assert_allclose(pe.speed, field.speed_at([t], pe.depths)[0])
    np.testing.assert_allclose(pe.direction, field.direction_at([t], pe.depths)[0] - env.axis)
    # the linear profile the loop records is the field's at the turbine
    np.testing.assert_allclose(env.mean_e(t, 60.0), env.linear.at_depth(t, 60.0))
    assert pe.turbulence is None and pe.sea is None


def test_turbulence_at_the_hull_points_and_sea_in_mooring_frame(field):
    sea = sea_schedule("irma")
    env = OceanEnvironment(field, 325.0, sea=sea, turbulence=Turbulence(1, 0.25))
    t = 21 * 86400.0
    pe = env.at(t, _state(100.0))
    # the profile is the field's alone; the turbulence rides on the three hull groups
    assert pe.turbulence is None
    i = int(np.argmin(np.abs(pe.depths - 100.0)))
    np.testing.assert_array_equal(pe.point_turbulence, turbulence_points(
        env.turbulence, t, pe.speed[i], pe.direction[i]))
    assert np.all(np.abs(pe.point_turbulence) > 0)
    assert pe.sea.hs == 5.0
    assert pe.sea.direction_deg == pytest.approx((90.0 - np.degrees(env.axis)) % 360.0)
    assert env.record()["H_s"][1].tolist() == [5.0]


class _PlainField:
    """The field protocol without ``rows_at``: the environment's generic path."""

    def __init__(self, f):
        self.f, self.depths, self.speed, self.direction = f, f.depths, f.speed, f.direction

    def speed_at(self, t, z):
        return self.f.speed_at(t, z)

    def direction_at(self, t, z):
        return self.f.direction_at(t, z)


def test_the_cached_time_rows_give_the_field_protocol_values_bit_for_bit():
    from mcttool import registry

    field = registry.FIELDS.get("winter")()
    fast, plain = OceanEnvironment(field, 340.0), OceanEnvironment(_PlainField(field), 340.0)
    rng = np.random.default_rng(3)
    for t in rng.uniform(field.times_s[0], field.times_s[-1], 50):
        depth = float(rng.uniform(0.0, 320.0))
        a, b = fast.at(t, _state(depth)), plain.at(t, _state(depth))
        assert np.array_equal(a.speed, b.speed) and np.array_equal(a.direction, b.direction)
        assert np.array_equal(fast.mean_e(t, depth), plain.mean_e(t, depth))
    with pytest.raises(ValueError, match="outside the field"):
        fast.at(field.times_s[-1] + 600.0, _state(50.0))
    with pytest.raises(ValueError, match="outside the field"):
        fast.mean_e(field.times_s[3], float(field.depths[-1]) + 10.0)


def test_the_sea_state_scenario_adds_the_studys_turbulence_at_the_hull_points():
    from mcttool.sim.scenarios import SeaStateEnvironment

    turb = Turbulence(seed=1, f_high_hz=0.25, intensity=0.135)
    env = SeaStateEnvironment([1.6, 0.0, 0.0], 50.0, sea_schedule("calm"), turbulence=turb)
    pe = env.at(300.0, _state(50.0))
    assert np.allclose(pe.speed, 1.6) and pe.turbulence is None
    # rows rotor, main body, chamber; the body takes the rotor centre's series
    np.testing.assert_allclose(pe.point_turbulence[1], turb.at(300.0) * 1.6, rtol=1e-12)
    hull, rotor, chamber = turb.at_points(300.0) * 1.6
    np.testing.assert_allclose(pe.point_turbulence[0], rotor, rtol=1e-12)
    np.testing.assert_allclose(pe.point_turbulence[2], chamber, rtol=1e-12)


def test_with_turbulence_the_record_holds_the_inflow_direction_at_the_turbine(field):
    from mcttool.sim.environment import inflow_direction

    turb = Turbulence(seed=2, f_high_hz=0.25, intensity=0.135)
    env = OceanEnvironment(field, 325.0, turbulence=turb)
    t = 21 * 86400.0
    pe = env.at(t, _state(60.0))
    rec = env.record()
    assert rec["H_s"][1].tolist() == [0.0]
    chi = rec["chi_inflow"][1][0]
    i = int(np.argmin(np.abs(pe.depths - 60.0)))
    assert chi == inflow_direction(pe.speed[i], pe.direction[i], pe.point_turbulence)
    v = pe.velocity[i] + pe.point_turbulence[1]          # mean flow + the body's turbulence, NED
    assert chi == pytest.approx(np.arctan2(v[1], v[0]), abs=1e-12)
    assert chi != pytest.approx(pe.direction[i], abs=1e-4)   # the turbulence turns it
    assert "chi_inflow" not in OceanEnvironment(field, 325.0).record()


def test_a_heading_that_follows_the_inflow_has_no_yaw_to_inflow():
    import xarray as xr

    from mcttool.sim.metrics import euler_deviation_deg, yaw_to_inflow_deg

    t = np.arange(100) * 2.0
    inflow = np.radians(5.0) * np.sin(2 * np.pi * t / 120.0)
    psi_eq = np.pi
    ds = xr.Dataset({"phi": ("time", np.zeros(100)), "theta": ("time", np.zeros(100)),
                     "psi": ("time", psi_eq + inflow), "chi_c": ("time", np.zeros(100)),
                     "chi_inflow": ("time", inflow)}, coords={"time": t},
                    attrs={"psi_eq": psi_eq})
    np.testing.assert_allclose(yaw_to_inflow_deg(ds), 0.0, atol=1e-12)
    assert euler_deviation_deg(ds)[2].max() == pytest.approx(5.0, rel=1e-3)


def test_the_scalar_bracket_is_the_array_bracket():
    """bracket_scalar (a bisection) brackets as _bracket (numpy's searchsorted) does: inside,
    on every grid point, at and beyond both ends, and NaN."""
    from mcttool.planning.problem import _bracket, bracket_scalar

    grid = np.array([0.0, 5.0, 10.0, 17.5, 20.0, 325.0])
    rng = np.random.default_rng(5)
    values = np.concatenate([rng.uniform(-10.0, 340.0, 200), grid, [np.nextafter(5.0, 0.0),
                             np.nextafter(5.0, 10.0), -np.inf, np.inf, np.nan]])
    for x in values:
        i, w = _bracket(grid, np.array([x]))
        j, v = bracket_scalar(grid, float(x))
        assert j == int(i[0]), x
        assert v == float(w[0]) or (np.isnan(v) and np.isnan(w[0])), x


def test_the_chord_speeds_are_the_profile_interpolated_on_and_between_its_depths():
    """chord_e's scalar velocity (a bisection for the segment) gives velocity_at's values on
    every tabulated depth, between them and beyond the table."""
    from mcttool.plant.environment import ProfileEnvironment

    z = np.array([0.0, 5.0, 10.0, 40.0, 325.0])
    env = ProfileEnvironment(z, np.array([2.0, 1.9, 1.7, 1.2, 0.3]),
                             np.array([0.1, 0.05, 0.0, -0.1, -0.3]))
    for depth in [*z, 2.5, 7.0, 39.999, 200.0, 400.0, -1.0]:
        np.testing.assert_allclose(env._velocity_scalar(float(depth)), env.velocity_at(depth),
                                   rtol=1e-14, atol=1e-15)
