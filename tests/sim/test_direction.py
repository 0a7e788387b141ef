"""The current's direction reaches the plant: a field that turns makes the moored turbine yaw
with it and swing round its anchor, and the controller, in the frame of the turbine's bearing,
keeps the depth."""

import numpy as np
import pytest

from mcttool.planning.problem import SpeedField
from mcttool.sim.controller import TrackingController
from mcttool.sim.environment import FieldEnvironment
from mcttool.sim.loop import LoopRun, ScheduleReference, run_loop
from mcttool.sim.metrics import euler_deviation_deg
from mcttool.sim.scenarios import initial_state
from mcttool.states import IDX

TURN_DEG = 15.0


def _turning_field(turn_deg: float) -> SpeedField:
    t = np.arange(0.0, 3601.0, 60.0)
    depths = np.arange(0.0, 401.0, 5.0)
    speed = np.full((t.size, depths.size), 1.6)
    # the current turns by turn_deg over 10 min from t = 300 s, at every depth
    ramp = np.clip((t - 300.0) / 600.0, 0.0, 1.0)
    direction = np.deg2rad(turn_deg) * ramp[:, None] * np.ones(depths.size)
    return SpeedField(t, depths, speed, name="turning", direction=direction)



pytestmark = pytest.mark.slow   # integration runs of the nonlinear closed loop

@pytest.fixture(scope="module")
def turned():
    from mcttool.plant import Plant

    ctrl = TrackingController.from_params(mpc={"solver": "daqp"})
    plant = Plant(ctrl.trim.params, cable="lumped")
    field = _turning_field(TURN_DEG)
    env = FieldEnvironment(field, plant.params.z_anchor, axis=0.0)
    ds = run_loop(plant, ctrl, initial_state(plant, ctrl.trim), ctrl.trim,
                  LoopRun(3000.0, label="turning current"), env,
                  ScheduleReference(lambda t: np.full(np.shape(t), 50.0)))
    return ds, ctrl


def test_a_turning_current_yaws_and_swings_the_turbine(turned):
    ds, ctrl = turned
    psi0 = ctrl.trim.x_eq[IDX["psi"]]
    end = slice(-100, None)
    heading_change = np.rad2deg(np.unwrap(ds["psi"].values)[end] - psi0).mean()
    bearing = np.rad2deg(np.arctan2(ds["y"].values[end], ds["x"].values[end])).mean()
    bearing0 = np.rad2deg(np.arctan2(ctrl.trim.x_eq[IDX["y"]], ctrl.trim.x_eq[IDX["x"]]))
    assert ds["chi_c"].values[-1] == pytest.approx(np.deg2rad(TURN_DEG))
    # the hull faces the new current, and the turbine lies downstream of the anchor again
    assert heading_change == pytest.approx(TURN_DEG, abs=1.0)
    assert bearing - bearing0 == pytest.approx(TURN_DEG, abs=1.5)


def test_the_controller_holds_the_depth_in_the_frame_of_the_bearing(turned):
    ds, _ = turned
    assert np.abs(ds["z"].values - 50.0).max() < 2.0
    # the controller's frame follows the turn (low-pass of the bearing, 600 s)
    assert np.rad2deg(ds["frame_angle"].values[-1]) == pytest.approx(TURN_DEG, abs=3.0)
    # Euler angles relative to facing the current stay small
    assert euler_deviation_deg(ds)[:, -100:].max() < 3.0
    assert int(ds.attrs["qp_failures"]) == 0
