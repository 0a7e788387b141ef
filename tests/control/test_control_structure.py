"""Control structure of the tracking loop: the generator law as the plant's inner loop, the
torque-free steady target, the depth-rate shaping of the reference, and the tracking
requirements (limits, Euler angles within +-6 deg, steady error) on all four scenarios."""

import numpy as np
import pytest

from mcttool.params import Params
from mcttool.plant.linearize import linearize
from mcttool.plant.trim import trim_point
from mcttool.sim.controller import TrackingController
from mcttool.sim.scenarios import SCENARIO_NAMES, Scenario, run_scenario, run_tracking
from mcttool.states import IDX


@pytest.fixture(scope="module")
def trims():
    plain = trim_point(1.6, depth=50.0)
    law = trim_point(1.6, depth=50.0, params=Params(generator_law=1.0))
    return plain, law


def test_generator_law_in_plant_has_the_same_equilibrium(trims):
    plain, law = trims
    np.testing.assert_allclose(law.x_eq, plain.x_eq, atol=1e-9)
    assert law.u_eq[2] == 0.0                          # the input is the offset to the law
    K = plain.params.K_gen
    p_r = plain.x_eq[IDX["p_r"]]
    assert law.outputs["generator_torque"] == pytest.approx(-K * p_r**2, rel=1e-12)
    assert plain.outputs["generator_torque"] == pytest.approx(plain.u_eq[2], rel=1e-12)


def test_generator_law_linearization_is_the_closed_inner_loop(trims):
    plain, law = trims
    A0, B0 = np.asarray(linearize(plain).A), np.asarray(linearize(plain).B)
    A1, B1 = np.asarray(linearize(law).A), np.asarray(linearize(law).B)
    i = IDX["p_r"]
    expected = A0.copy()
    expected[:, i] += B0[:, 2] * (-2.0 * plain.params.K_gen * plain.x_eq[i])
    np.testing.assert_allclose(A1, expected, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(B1, B0, rtol=1e-9, atol=1e-15)
    # the law speeds the rotor's own mode up (faster than the fixed-torque rotor)
    assert A1[i, i] < A0[i, i] < 0


def _current_drop(generator_law):
    ctrl = TrackingController.from_params(generator_law=generator_law, mpc={"solver": "daqp"})
    sc = Scenario("drop", 900.0, lambda t: np.full(np.shape(t), 50.0),
                  lambda t: np.array([1.2 if t >= 100.0 else 1.6, 0.0, 0.0]), 100.0)
    ds, _ = run_tracking(sc, ctrl)
    return ds, ctrl.trim


@pytest.mark.slow
def test_generator_law_keeps_the_rotor_turning_when_the_current_drops():
    """1.6 -> 1.2 m/s: with the law the rotor settles near its design tip-speed ratio
    (lambda ~ 10.2 whatever the current, fact sheet §4.6); with the whole torque limited to
    +-20 % of the design torque it cannot follow tau_eq ~ U^2 (0.56 tau_eq) and stalls."""
    with_law, trim = _current_drop(True)
    R = trim.params.R_rotor
    lam_end = with_law["p_r"].values[-1] * R / 1.2
    lam_0 = trim.x_eq[IDX["p_r"]] * R / 1.6
    assert abs(lam_end / lam_0 - 1.0) < 0.1
    without, _ = _current_drop(False)
    assert without["p_r"].values[-1] < 0.5 * with_law["p_r"].values[-1]


def test_reference_shaping_limits_the_rate_and_reaches_the_target():
    mpc = TrackingController.from_params(mpc={"solver": "daqp", "depth_rate_max": 0.05}).mpc
    x = np.array(mpc.x_eq)
    ref = mpc.shape_reference(np.full(mpc.settings.N, 70.0), x)
    steps = np.diff(np.concatenate([[50.0], ref]))
    assert np.all(steps <= 0.05 * 2.0 + 1e-12) and steps[0] > 0
    for _ in range(400):      # 800 s: 20 m at 3 m/min takes 400 s
        ref = mpc.shape_reference(np.full(mpc.settings.N, 70.0), x)
    assert ref[0] == pytest.approx(70.0)
    raw = TrackingController.from_params(mpc={"solver": "daqp", "depth_rate_max": None}).mpc
    np.testing.assert_array_equal(raw.shape_reference(np.full(40, 70.0), x), 70.0)


def test_steady_target_leaves_the_torque_at_the_law():
    ctrl = TrackingController.from_params(mpc={"solver": "daqp"})
    model, mpc = ctrl.model, ctrl.mpc
    qp = mpc.qp
    p = qp.pack(np.zeros(mpc.nx), np.zeros(3), np.zeros(mpc.nx), np.full(40, 1.0), 0.0)
    xs = qp.Xs @ p
    A, B = (np.asarray(m) for m in (model.A, model.B))
    # x_s = A x_s + B u_s has a solution with the torque entry of u_s equal to 0
    sx = mpc._sx
    r = (xs * sx) - A @ (xs * sx)
    u_s = np.linalg.lstsq(B[:, :2], r, rcond=None)[0]
    np.testing.assert_allclose(B[:, :2] @ u_s, r, atol=1e-9 * np.abs(r).max())
    assert xs[IDX["z"]] * sx[IDX["z"]] == pytest.approx(1.0 * mpc._sz, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in SCENARIO_NAMES if n != "sea-state"])
def test_scenarios_meet_the_tracking_requirements(name):
    """No limit violated, Euler angles within +-6 deg, steady error < 0.5 m, with the default
    controller (proxsuite) on the nonlinear lumped-cable plant."""
    _, m = run_scenario(name)
    assert m["violations"] == 0
    assert m["qp_failures"] == 0
    assert m["max_abs_euler_deg"] < 6.0
    assert m["steady_error_m"] < 0.5
    assert np.isfinite(m["settling_s"])


@pytest.mark.slow
def test_unshaped_step_leaves_the_euler_band_and_shaping_keeps_it():
    """The reason for the rate limit: the 20 m step without it descends at up to 6 m/min and the
    rotor's cross-flow loads yaw the turbine past 6 deg; with the 3 m/min shaping it stays in."""
    _, raw = run_scenario("step-up", mpc_settings={"solver": "daqp", "depth_rate_max": None},
                          duration_s=900.0)
    _, shaped = run_scenario("step-up", mpc_settings={"solver": "daqp"}, duration_s=900.0)
    assert raw["max_abs_yaw_dev_deg"] > 6.0
    assert shaped["max_abs_yaw_dev_deg"] < 5.0
    assert raw["violations"] == shaped["violations"] == 0
