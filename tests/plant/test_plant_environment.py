"""The plant in a current profile and a sea state: the compiled driver's water against NumPy,
the linear profile as a special case, a profile's load on the cable, bad sea states."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from mcttool.plant import Plant
from mcttool.plant.backends import manifest
from mcttool.plant.environment import (SEA_STATES, ProfileEnvironment, SeaState,
                                       wave_kinematics)
from mcttool.plant.simulator import IntegratorSettings, _ptr
from mcttool.plant.trim import trim_point

#: The driver leaves out a component below this velocity amplitude (mct_driver.c, WAVE_TOL).
WAVE_TOL = 1e-7


@pytest.fixture(scope="module")
def trim():
    return trim_point(1.6, depth=50.0)


@pytest.fixture(scope="module")
def lumped(trim):
    return Plant(trim.params, cable="lumped")


@pytest.fixture(scope="module")
def qs(trim):
    return Plant(trim.params, cable="quasi_static")


def _driver_waves(plant, env, t, points):
    packed = plant.pack_environment(env)
    n = len(points)
    pts = np.ascontiguousarray(points, dtype=float)
    vel, acc, grad = np.empty(3 * n), np.empty(3 * n), np.empty(3 * n)
    rc = plant.backend.lib.mct_env_waves(_ptr(packed), ctypes.c_double(t), _ptr(pts),
                                         ctypes.c_int(n), _ptr(vel), _ptr(acc), _ptr(grad))
    assert rc == 0
    return vel.reshape(n, 3), acc.reshape(n, 3), grad.reshape(n, 3)


def _left_out(sea, Z, g, h, deep):
    """Bound on what the driver leaves out at depths Z: the velocity amplitudes (the cosh
    factor bounds the sinh one) of the components below WAVE_TOL there."""
    c = sea.components(g, h, deep)
    k, om = c["k"][:, None, None], c["omega"][:, None, None]
    Zc = np.clip(Z, 0.0, h)[None, None, :]
    amp = c["amplitude"][:, :, None] * g * k / om * np.cosh(k * (h - Zc)) / np.cosh(k * h)
    return np.where(amp < WAVE_TOL, amp, 0.0).sum(axis=(0, 1))


@pytest.mark.parametrize("name, deep", [("low_current", True), ("irma", False)])
def test_driver_waves_equal_numpy(trim, name, deep):
    P = trim.params.replace(sw_wave_deep_water_k=float(deep))
    plant = Plant(P, cable="lumped")
    env = ProfileEnvironment.linear(trim.e_eq, 50.0, sea=SEA_STATES[name])
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(-500, 500, 40), rng.uniform(-500, 500, 40),
                           rng.uniform(0, 330, 40)])
    bound = _left_out(env.sea, pts[:, 2], P.g, P.h_wave, deep)[:, None]
    for t in rng.uniform(0, 5000, 3):
        vel, acc, grad = _driver_waves(plant, env, t, pts)
        ref = wave_kinematics(env.sea, pts, t, P.g, P.h_wave, deep)
        # exact (round-off) but for the components left out below WAVE_TOL each
        assert np.all(np.abs(vel - ref["velocity"]) <= bound + 1e-11)
        assert np.all(np.abs(acc - ref["acceleration"]) <= 2.0 * bound + 1e-11)
        assert np.all(np.abs(grad - ref["gradient"]) <= 0.5 * bound + 1e-11)
    assert np.abs(ref["velocity"]).max() > 0.1


def _driver_waves_line(plant, env, t, P0, dP, n):
    packed = plant.pack_environment(env)
    P0, dP = np.array(P0, dtype=float), np.array(dP, dtype=float)
    vel, acc = np.empty(3 * n), np.empty(3 * n)
    rc = plant.backend.lib.mct_env_waves_line(_ptr(packed), ctypes.c_double(t), _ptr(P0),
                                              _ptr(dP), ctypes.c_int(n), _ptr(vel), _ptr(acc))
    assert rc == 0
    return vel.reshape(n, 3), acc.reshape(n, 3)


class _Kept:
    """A sea state with only some of its components (the rest at zero amplitude)."""

    def __init__(self, sea, keep):
        self.sea, self.keep = sea, keep

    def components(self, g, h, deep):
        c = dict(self.sea.components(g, h, deep))
        c["amplitude"] = np.where(self.keep, c["amplitude"], 0.0)
        return c


def _kept_on_line(sea, Z0, Zl, g, h, deep):
    """The driver's components kept on a line from depth Z0 to Zl: a max(E + q/E) >= WAVE_TOL."""
    c = sea.components(g, h, deep)
    k, q = c["k"], np.exp(-2.0 * c["k"] * h)
    a = c["amplitude"] * (g * k / c["omega"] / (1.0 + q))[:, None]
    E0, El = np.exp(-k * Z0), np.exp(-k * Zl)
    return a * (np.maximum(E0, El) + q / np.minimum(E0, El))[:, None] >= WAVE_TOL


@pytest.mark.parametrize("deep", [True, False])
@pytest.mark.parametrize("P0, dP, n", [
    ((310.0, -40.0, 3.0), (-5.2, 2.2, 1.0), 28),     # steps up to 2.3 rad (k 0.41): reduced
    ((-75.0, 20.0, 40.0), (0.4, 0.05, -1.3), 11),    # small steps, rising, odd count
])
def test_driver_line_recurrence_equals_numpy(trim, deep, P0, dP, n):
    # the equally-spaced line (the stations): phases and depth factors by recurrence along the
    # line, over a sea of 990 components of which several hundred are kept (more than two
    # blocks of the driver's sums, and a partial one), against NumPy point by point with the
    # components the line keeps; a 120 m sea floor, so that the bottom's term q / E of the
    # depth factors matters
    P = trim.params.replace(sw_wave_deep_water_k=float(deep), h_wave=120.0)
    plant = Plant(P, cable="lumped")
    sea = SeaState(3.0, 75.0, seed=3, n_freq=110, n_dir=9)
    env = ProfileEnvironment.linear(trim.e_eq, 50.0, sea=sea)
    pts = np.asarray(P0) + np.arange(n)[:, None] * np.asarray(dP)
    keep = _kept_on_line(sea, pts[0, 2], pts[-1, 2], P.g, P.h_wave, deep)
    assert keep.sum() > 2 * 256 and not keep.all()
    for t in np.random.default_rng(5).uniform(0, 5000, 3):
        vel, acc = _driver_waves_line(plant, env, t, P0, dP, n)
        ref = wave_kinematics(_Kept(sea, keep), pts, t, P.g, P.h_wave, deep)
        np.testing.assert_allclose(vel, ref["velocity"], rtol=0, atol=1e-11)
        np.testing.assert_allclose(acc, ref["acceleration"], rtol=0, atol=1e-11)
    assert np.abs(ref["velocity"]).max() > 0.1


def test_driver_line_across_the_surface_is_point_by_point(lumped):
    # a line the depth clamp breaks (from 4 m up through the surface) is summed point by point
    env = ProfileEnvironment.linear(np.array([1.6, 0.0, 0.0]), 50.0, sea=SEA_STATES["irma"])
    P0, dP, n = (0.0, 0.0, 4.0), (1.0, 0.5, -0.9), 9
    pts = np.asarray(P0) + np.arange(n)[:, None] * np.asarray(dP)
    vel, acc = _driver_waves_line(lumped, env, 77.0, P0, dP, n)
    pv, pa, _ = _driver_waves(lumped, env, 77.0, pts)
    np.testing.assert_allclose(vel, pv, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(acc, pa, rtol=1e-14, atol=1e-15)
    assert np.abs(vel).max() > 0.5


def test_driver_water_at_the_load_points(lumped, trim):
    # the plant's water vector: profile + waves at the generated load points (the stations use
    # the equally-spaced-line recurrence), rotor gradient = profile slope + wave gradient
    env = ProfileEnvironment([0, 60, 120, 325], [1.9, 1.5, 1.7, 0.3], [0.2, 0.1, 0.0, -0.3],
                             sea=SEA_STATES["irma"])
    x = lumped.expand_state(trim.x_eq, trim.e_eq)
    x[9] = 30.0         # shallow, so the waves are large at the stations
    x[11] = 0.05
    t = 321.0
    w = lumped.water(x, env, t)
    lay = manifest()["variants"]["lumped"]["water"]
    pts = _load_points(lumped, x)
    ref = wave_kinematics(env.sea, pts, t, trim.params.g, trim.params.h_wave, True)
    hull = slice(0, lay["groups"]["cable"][0])
    vel = w[:3 * lay["n_points"]].reshape(-1, 3)
    expect = env.velocity_at(pts[:, 2])
    expect[hull] += ref["velocity"][hull]             # as coded: no waves on the cable
    np.testing.assert_allclose(vel, expect, rtol=0, atol=1e-5)
    assert np.abs(ref["velocity"][hull]).max() > 0.1  # the test has waves to see
    g = w[lay["gradient"]:lay["gradient"] + 3]
    np.testing.assert_allclose(g, env.gradient_at(pts[0, 2]) + ref["gradient"][0], atol=1e-6)
    np.testing.assert_array_equal(w[lay["acceleration"]:], 0.0)   # as coded: no inertia


@pytest.mark.parametrize("cable", ["lumped", "quasi_static"])
def test_point_turbulence_reaches_its_load_points_only(trim, cable, lumped, qs):
    # rows rotor, main body, chamber: each added at its own load points, none on the cable
    plant = {"lumped": lumped, "quasi_static": qs}[cable]
    base = ProfileEnvironment([0, 60, 120, 325], [1.9, 1.5, 1.7, 0.3], [0.2, 0.1, 0.0, -0.3],
                              sea=SEA_STATES["normal"])
    tp = np.array([[0.11, -0.07, 0.03], [-0.05, 0.13, -0.02], [0.08, 0.04, 0.09]])
    turbulent = ProfileEnvironment(base.depths, base.speed, base.direction, sea=base.sea,
                                   point_turbulence=tp)
    x = plant.expand_state(trim.x_eq, trim.e_eq) if cable == "lumped" else trim.x_eq
    lay = manifest()["variants"][cable]["water"]
    w0, w1 = plant.water(x, base, 40.0), plant.water(x, turbulent, 40.0)
    n = lay["n_points"]
    diff = (w1 - w0)[:3 * n].reshape(n, 3)
    groups = lay["groups"]
    expect = np.zeros((n, 3))
    expect[0] = tp[0]
    expect[groups["main"][0]:groups["main"][1]] = tp[1]
    expect[groups["vbc"][0]:groups["vbc"][1]] = tp[2]
    np.testing.assert_allclose(diff, expect, rtol=0, atol=1e-12)
    assert groups["cable"][1] > groups["cable"][0]          # there are cable points to check
    np.testing.assert_array_equal(w1[3 * n:], w0[3 * n:])  # gradient, accelerations unchanged
    # and it moves the plant: the same step with and without it differs
    u = trim.u_eq
    x1 = plant.step(x, u, base, 2.0, t=40.0)
    x2 = plant.step(x, u, turbulent, 2.0, t=40.0)
    assert np.abs(x1 - x2).max() > 1e-6


def test_point_turbulence_is_refused_with_the_wrong_shape():
    with pytest.raises(ValueError, match=r"point turbulence has shape \(3,\), expected \(3, 3\)"):
        ProfileEnvironment([0, 10], [1.0, 1.0], 0.0, point_turbulence=[0.1, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite NED velocities"):
        ProfileEnvironment([0, 10], [1.0, 1.0], 0.0, point_turbulence=np.full((3, 3), np.nan))


@pytest.fixture(scope="module")
def trim30():
    return trim_point(1.6, depth=30.0)


@pytest.mark.parametrize("coded", [1.0, 0.0])
def test_cable_tension_is_the_outputs_tension_bit_for_bit(trim30, coded):
    # the loop records cable_tension every sample: the compiled path leaves the hull's water at
    # rest and must still give outputs' value exactly, with the waves on the cable too
    # (sw_waves_as_coded = 0) and the turbine shallow enough for them to reach its top element
    plant = Plant(trim30.params.replace(sw_waves_as_coded=coded), cable="lumped")
    env = ProfileEnvironment([0, 60, 120, 325], [1.9, 1.5, 1.7, 0.3], [0.2, 0.1, 0.0, -0.3],
                             sea=SEA_STATES["irma"])
    x0 = plant.expand_state(trim30.x_eq, trim30.e_eq)
    u = trim30.u_eq + np.array([0.03, -0.02, 0.0])
    rng = np.random.default_rng(3)
    wave_part = []
    for t in (0.0, 321.0, 1234.5):
        x = x0 + np.r_[rng.normal(0.0, 0.05, 7), np.zeros(plant.nx - 7)]
        tension = plant.cable_tension(x, env, t)
        assert tension == plant.outputs(x, u, env, t)["cable_tension"]
        wave_part.append(abs(tension - plant.cable_tension(x, env.with_sea(None), t)))
    if coded:
        assert max(wave_part) == 0.0              # as coded: no waves on the cable
    else:
        # the cable's waves do enter: a few hundred N at some instant (the value at any one
        # instant depends on the sea's phases)
        assert max(wave_part) > 100.0


@pytest.mark.parametrize("cable", ["lumped", "quasi_static"])
def test_cable_tension_takes_no_input(trim30, cable):
    # cable_tension has no u: the outputs' tension is the same for any input, in the profile and
    # the 3-vector, while the rotor's outputs do change
    plant = Plant(trim30.params, cable=cable)
    x = plant.expand_state(trim30.x_eq, trim30.e_eq)
    env = ProfileEnvironment.linear(trim30.e_eq, x[9], sea=SEA_STATES["irma"])
    u_a, u_b = trim30.u_eq, np.array([0.9, 0.1, -2.0e5])
    for e in (env, trim30.e_eq):
        ya, yb = plant.outputs(x, u_a, e, 5.0), plant.outputs(x, u_b, e, 5.0)
        assert ya["cable_tension"] == yb["cable_tension"] == plant.cable_tension(x, e, 5.0)
        assert ya["generator_torque"] != yb["generator_torque"]


def _load_points(plant, x):
    out = np.empty(3 * manifest()["variants"]["lumped"]["water"]["n_points"])
    plant.backend.lib.mct_lumped_load_points(_ptr(x), _ptr(plant.p), _ptr(out))
    return out.reshape(-1, 3)


@pytest.mark.parametrize("cable", ["lumped", "quasi_static"])
def test_linear_profile_reproduces_the_three_vector(trim, cable):
    plant = Plant(trim.params, cable=cable)
    x = plant.expand_state(trim.x_eq, trim.e_eq)
    u = trim.u_eq + np.array([0.02, 0.02, 0.0])
    e = np.array([trim.e_eq[0], -0.004, 0.15])
    env = ProfileEnvironment.linear(e, x[9])
    np.testing.assert_allclose(plant.rhs(x, u, env), plant.rhs(x, u, e), rtol=1e-11, atol=1e-11)
    ya, yb = plant.outputs(x, u, e), plant.outputs(x, u, env)
    for k in ya:
        np.testing.assert_allclose(yb[k], ya[k], rtol=1e-10, atol=1e-9)
    # integrated: the e-path's profile is anchored at the turbine's depth as it moves, the table
    # is fixed in space, so the two coincide along a trajectory for a depth-uniform current
    uniform = np.array([e[0], 0.0, e[2]])
    env_u = ProfileEnvironment.linear(uniform, x[9])
    xa, xb = x.copy(), x.copy()
    for k in range(5):
        xa = plant.step(xa, u, uniform, 2.0, t=2.0 * k)
        xb = plant.step(xb, u, env_u, 2.0, t=2.0 * k)
    np.testing.assert_allclose(xb, xa, rtol=1e-9, atol=1e-9)


def test_subsurface_maximum_loads_the_cable_less_than_its_linear_fit(qs, trim):
    # a jet whose maximum (1.8 m/s) is at the turbine: the linear fit there (the 3-vector the
    # study builds, speed and local shear) is nearly uniform and puts the jet speed on the whole
    # cable; the real profile decays to 0.4 m/s below, so the cable's drag is smaller, its
    # nodes hang upstream of the fit's and the top tension is lower (computed: 507 vs 618 kN,
    # nodes 0.7-2.3 m upstream); the rotor sees the same flow in both
    x = trim.x_eq.copy()
    z = np.arange(0.0, 326.0, 5.0)
    jet = ProfileEnvironment(z, 0.4 + 1.4 * np.exp(-((z - x[9]) / 60.0) ** 2), 0.0)
    e = jet.equivalent_e(x[9])
    np.testing.assert_allclose(e[0], 1.8, rtol=1e-12)
    nodes_jet, nodes_fit = qs.node_positions(x, jet), qs.node_positions(x, e)
    dx = nodes_jet[1:-1, 0] - nodes_fit[1:-1, 0]
    assert np.all(dx < -0.5) and dx.min() < -2.0, dx
    y_jet, y_fit = qs.outputs(x, trim.u_eq, jet), qs.outputs(x, trim.u_eq, e)
    assert y_jet["cable_tension"] < 0.85 * y_fit["cable_tension"]
    np.testing.assert_allclose(y_jet["rotor_thrust"], y_fit["rotor_thrust"], rtol=1e-12)


@pytest.mark.parametrize("cable, method, fine_step", [("lumped", "ros2", 0.0125),
                                                       ("quasi_static", "rk4", 0.025)])
def test_waves_move_the_turbine_and_substeps_converge(trim, cable, method, fine_step):
    # the wave part is held over a sub-step at its mid-time: a 4x finer sub-step changes the
    # wave-driven surge and heave by under 2 % of themselves
    plant = Plant(trim.params, cable=cable)
    env = ProfileEnvironment.linear(trim.e_eq, trim.x_eq[9], sea=SeaState(2.0, 180.0, seed=2))
    x0 = plant.expand_state(trim.x_eq, trim.e_eq)
    fine = IntegratorSettings(method, fine_step)
    coarse, ref, calm = x0.copy(), x0.copy(), x0.copy()
    for k in range(4):
        coarse = plant.step(coarse, trim.u_eq, env, 2.0, t=2.0 * k)
        ref = plant.step(ref, trim.u_eq, env, 2.0, settings=fine, t=2.0 * k)
        calm = plant.step(calm, trim.u_eq, env.with_sea(None), 2.0, t=2.0 * k)
    for i in (0, 2):                                        # surge and heave velocity
        motion = abs(ref[i] - calm[i])
        assert motion > 1e-3
        assert abs(coarse[i] - ref[i]) < 0.02 * motion


def test_consistent_waves_add_inertia(trim):
    P = trim.params.replace(sw_waves_as_coded=0.0)
    plant = Plant(P, cable="lumped")
    coded = Plant(trim.params, cable="lumped")
    env = ProfileEnvironment.linear(trim.e_eq, 30.0, sea=SEA_STATES["irma"])
    x = coded.expand_state(trim.x_eq, trim.e_eq)
    x[9] = 30.0
    lay = manifest()["variants"]["lumped"]["water"]
    w = plant.water(x, env, 50.0)
    acc = w[lay["acceleration"]:].reshape(-1, 3)
    pts = _load_points(plant, x)
    ref = wave_kinematics(env.sea, pts[1:1 + len(acc)], 50.0, P.g, P.h_wave, False)
    np.testing.assert_allclose(acc, ref["acceleration"], atol=1e-5)
    assert np.abs(acc).max() > 0.05
    # Morison inertia on the heave equation: rho V C_M a_w summed, against the force difference
    u = trim.u_eq
    df = plant.rhs(x, u, env, t=50.0) - plant.rhs(x, u, env.with_sea(None), t=50.0)
    dc = coded.rhs(x, u, env, t=50.0) - coded.rhs(x, u, env.with_sea(None), t=50.0)
    assert np.abs(df[:3] - dc[:3]).max() > 1e-4          # the inertia changes the accelerations


@pytest.mark.parametrize("make, text", [
    (lambda: SeaState(-0.5, 10.0), r"H_s = -0.5 m is outside \[0, 20\] m"),
    (lambda: SeaState(1.0, 400.0), r"wave direction 400.0 deg is outside \[0, 360\) deg"),
    # the phases' stream refuses these only when the components are first asked for
    (lambda: SeaState(1.0, 10.0, seed=-1), r"wave phase seed -1 must be an integer >= 0"),
    (lambda: SeaState(1.0, 10.0, seed=2.5), r"wave phase seed 2.5 must be an integer >= 0"),
    (lambda: ProfileEnvironment([0, 100], [1.0, 5.0], 0.0), r"speed 5 m/s at 100 m is outside"),
    (lambda: ProfileEnvironment([0, 0], [1.0, 1.0], 0.0), "strictly increasing"),
    (lambda: ProfileEnvironment([-1, 10], [1.0, 1.0], 0.0), r"\[-1 .. 10\] m must be >= 0"),
    (lambda: ProfileEnvironment([0, np.nan], [1.0, 1.0], 0.0), "non-empty finite array"),
    (lambda: ProfileEnvironment([0, 10], [1.0, np.nan], 0.0), "speed has non-finite entries"),
    (lambda: ProfileEnvironment([0, 10], [1.0, 2.0, 3.0], 0.0), "3 entries, expected 2"),
    (lambda: ProfileEnvironment([0, 10], [1.0, 2.0], [0.0, np.inf]),
     "direction has non-finite entries"),
    (lambda: ProfileEnvironment([0, 10], [1.0, 2.0], [0.0, 1.0, 2.0]),
     r"direction has 3 entries, expected 2 \(one per depth\) or one"),
])
def test_bad_environment_values(make, text):
    with pytest.raises(ValueError, match=text):
        make()


def test_unresolvable_sea_state(lumped, trim):
    x = lumped.expand_state(trim.x_eq, trim.e_eq)
    short = ProfileEnvironment.linear(trim.e_eq, 50.0, sea=SeaState(1.0, 0.0, omega_max=30.0))
    with pytest.raises(ValueError, match=r"shortest wave period 0.209 s .* sub-steps <= 0.0209 s"):
        lumped.step(x, trim.u_eq, short, 2.0)
    coarse = IntegratorSettings("ros2", 0.5)
    env = ProfileEnvironment.linear(trim.e_eq, 50.0, sea=SEA_STATES["normal"])
    with pytest.raises(ValueError, match=r"needs integrator sub-steps <= 0.314 s \(period / 10\); the step uses 0.5 s"):
        lumped.step(x, trim.u_eq, env, 2.0, settings=coarse)


def test_profile_of_checked_depths_equals_the_constructor():
    z = np.arange(0.0, 330.0, 5.0)
    speed = np.linspace(2.1, -0.3, z.size)           # a deep reversal
    direction = np.linspace(0.4, -2.9, z.size)
    sea = SEA_STATES["irma"]
    full = ProfileEnvironment(z, speed, direction, sea=sea)
    fast = ProfileEnvironment.of_checked_depths(z.copy(), speed.copy(), direction.copy(), sea=sea)
    for name in ("depths", "speed", "direction", "velocity"):
        assert np.array_equal(getattr(fast, name), getattr(full, name)), name
        assert not getattr(fast, name).flags.writeable
    assert fast.sea is sea and fast.turbulence is None
    assert np.array_equal(fast.pack(), full.pack())
    # the closed loop's point turbulence stays on the fast path, packed as the constructor does
    tp = np.arange(9.0).reshape(3, 3) * 0.01
    full = ProfileEnvironment(z, speed, direction, sea=sea, point_turbulence=tp)
    fast = ProfileEnvironment.of_checked_depths(z.copy(), speed.copy(), direction.copy(), sea=sea,
                                                point_turbulence=tp.copy())
    assert np.array_equal(fast.point_turbulence, tp) and not fast.point_turbulence.flags.writeable
    assert np.array_equal(fast.pack(), full.pack())


@pytest.mark.parametrize("speed, direction, text", [
    ([1.0, 5.0], [0.0, 0.0], r"speed 5 m/s at 100 m is outside"),
    ([1.0, np.nan], [0.0, 0.0], "speed has non-finite entries"),
    ([1.0, 2.0], [0.0, np.inf], "direction has non-finite entries"),
])
def test_profile_of_checked_depths_still_names_bad_values(speed, direction, text):
    with pytest.raises(ValueError, match=text):
        ProfileEnvironment.of_checked_depths(np.array([0.0, 100.0]), np.array(speed),
                                             np.array(direction))


@pytest.mark.parametrize("tp", [np.zeros(3), np.full((3, 3), np.nan), [[0.0] * 3] * 3])
def test_profile_of_checked_depths_leaves_odd_point_turbulence_to_the_constructor(tp):
    z, u, d = np.array([0.0, 100.0]), np.array([1.0, 1.0]), np.array([0.0, 0.0])
    if np.shape(tp) == (3, 3) and np.isfinite(tp).all():          # a list: converted, kept
        env = ProfileEnvironment.of_checked_depths(z, u, d, point_turbulence=tp)
        assert isinstance(env.point_turbulence, np.ndarray)
        return
    with pytest.raises(ValueError, match="point turbulence has shape"):
        ProfileEnvironment.of_checked_depths(z, u, d, point_turbulence=tp)
