"""The supervisory layer: it keeps the depth band where the controller alone leaves it, logs
what it did, and its actions move the turbine the way its docstring says."""

import json

import numpy as np
import pytest

from mcttool.sim.supervisor import Supervisor, SupervisorSettings


def _drop_scenario(drop_to: float):
    from mcttool.sim.scenarios import Scenario

    # holding 40 m (the planner's upper limit), the current drops 1.6 -> drop_to m/s at 100 s:
    # the drag falls and the mooring lets the turbine rise faster than a tank can empty
    return Scenario("drop", 1200.0, lambda t: np.full(np.shape(t), 40.0),
                    lambda t: np.array([1.6 if t < 100.0 else drop_to, 0.0, 0.0]), 100.0)


@pytest.mark.slow
def test_supervisor_keeps_the_band_the_controller_alone_leaves():
    from mcttool.sim.controller import TrackingController
    from mcttool.sim.scenarios import run_tracking

    scenario = _drop_scenario(1.4)
    plain = TrackingController.from_params(design_depth=40.0)
    _, m_plain = run_tracking(scenario, plain)
    assert m_plain["min_depth_m"] < 35.0             # the controller alone leaves the band
    supervised = Supervisor(TrackingController.from_params(design_depth=40.0))
    ds, m = run_tracking(scenario, supervised)
    assert m["min_depth_m"] >= 35.0
    assert m["supervisor_interventions"] >= 1
    assert m["violations"] == 0 and m["qp_failures"] == 0
    kinds = [entry.split(":")[1] for entry in ds.attrs["supervisor_log"].split(";")]
    assert kinds[0] == "descend"
    first = float(ds.attrs["supervisor_log"].split(";")[0].split(":")[0])
    assert 100.0 <= first <= 300.0                   # it acted on the drop, not before
    assert np.nanmax(ds["supervisor_mode"].values) >= 1


def test_action_directions_on_the_plant():
    """Flooding deepens, less braking torque deepens, air aft turns the pitch negative."""
    from mcttool.params import Params
    from mcttool.plant import Plant
    from mcttool.plant.trim import trim_point
    from mcttool.sim.scenarios import initial_state
    from mcttool.states import IDX

    p = Params().replace(generator_law=1.0)
    trim = trim_point(1.6, depth=50.0, params=p)
    tau = abs(trim.outputs["generator_torque"])
    plant = Plant(p, cable="lumped")

    def after(du):
        x = initial_state(plant, trim)
        u = np.asarray(trim.u_eq) + np.asarray(du)
        for k in range(30):
            x = plant.step(x, u, np.array([1.6, 0.0, 0.0]), 2.0, t=2.0 * k)
        return x[IDX["z"]] - trim.x_eq[IDX["z"]], x[IDX["theta"]] - trim.x_eq[IDX["theta"]]

    assert after([-0.1, -0.1, 0.0])[0] > 0.5
    assert after([0.0, 0.0, 0.4 * tau])[0] > 0.3
    assert after([0.0, 0.1, 0.0])[1] < 0.0


@pytest.mark.parametrize("kwargs, msg", [
    ({"z_min_m": 100.0, "z_max_m": 50.0}, "must satisfy 0 <= z_min < z_max"),
    ({"torque_fraction": 2.0}, "torque_fraction = 2.0 is outside"),
    ({"guard_m": float("nan")}, "guard_m = nan must be >= 0"),
])
def test_bad_settings(kwargs, msg):
    with pytest.raises(ValueError, match=msg):
        SupervisorSettings(**kwargs)


def _track(capsys, *args):
    from mcttool.cli import main

    rc = main(["track", *args])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.slow
def test_track_sea_state_json_contract(capsys):
    rc, stdout, stderr = _track(capsys, "--scenario", "sea-state", "--hs", "5", "--depth", "40",
                                "--duration", "200", "--json")
    assert rc == 0, stderr
    out = json.loads(stdout)
    for key in ("max_abs_euler_deg", "min_depth_m", "steady_error_m", "qp_failures",
                "supervisor_interventions", "max_cable_tension_kN"):
        assert isinstance(out[key], (int, float)), key
    assert out["H_s_m"] == 5.0 and out["depth_m"] == 40.0
    assert 300.0 < out["max_cable_tension_kN"] < 3000.0


@pytest.mark.parametrize("args, msg", [
    (["--hs", "-1"], "--hs -1 m is outside the allowed range [0, 20] m"),
    (["--hs", "2", "--wave-dir", "400"],
     "--wave-dir 400 deg is outside the allowed range [0, 360) deg"),
    (["--sea", "storm"], "sea state 'storm' is not one of"),
    (["--hs", "2", "--depth", "20"], "depth 20.0 m is outside [35, 205] m"),
])
def test_track_sea_state_bad_input(capsys, args, msg):
    rc, _out, err = _track(capsys, "--scenario", "sea-state", *args)
    assert rc == 1
    assert msg in err
