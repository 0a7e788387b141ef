"""Closed loop: estimator + MPC on an exact linear plant (offset-free under a current change) and
on the nonlinear lumped-cable plant (limits, Euler angles, steady error), figures from the file."""

import control
import numpy as np
import pytest

from types import SimpleNamespace

from mcttool.control.linear_plant import LinearPlant, paper_like_model
from mcttool.control.mpc import MPCSettings
from mcttool.sim.controller import TrackingController, TrackingSettings
from mcttool.sim.metrics import count_violations, settling_time, tracking_metrics
from mcttool.sim.scenarios import Scenario, run_tracking

TS = 2.0


def linear_controller(m):
    """The paper's controller on the test model (fixed frame: the current never turns here)."""
    sysd = control.c2d(m.sys, TS, "zoh")
    return TrackingController(sysd, MPCSettings(u_eq=tuple(m.u_eq), x_eq=tuple(m.x_eq)),
                              settings=TrackingSettings(frame_tau_s=0.0))


def linear_loop(scenario, seed=0, plant_scale=1.0, controller=None):
    m = paper_like_model(seed=0)
    ctrl = controller or linear_controller(m)
    plant = LinearPlant.from_model(m, scale_B=plant_scale)
    ds, _ = run_tracking(scenario, ctrl, plant=plant, x0=m.x_eq,
                         start=SimpleNamespace(x_eq=m.x_eq, u_eq=m.u_eq), seed=seed)
    return ds


def test_current_change_is_rejected_without_offset_on_linear_plant():
    env = lambda t: np.array([1.9 if t >= 100 else 1.6, 0.0, 0.0])  # noqa: E731
    sc = Scenario("current-change", 2400.0, lambda t: np.full(np.shape(t), 50.0), env, 100.0)
    ds = linear_loop(sc)
    m = tracking_metrics(ds)
    assert m["violations"] == 0
    assert m["qp_failures"] == 0
    assert m["max_depth_error_m"] > 2.0           # the disturbance really pushed the turbine
    assert m["steady_error_m"] < 0.5
    assert np.isfinite(m["settling_s"])


def test_plant_with_weaker_actuators_still_tracks():
    ref = lambda t: np.where(np.asarray(t) >= 100, 44.0, 50.0)  # noqa: E731
    sc = Scenario("step", 1600.0, ref, lambda t: np.array([1.6, 0.0, 0.0]), 100.0)
    m = tracking_metrics(linear_loop(sc, plant_scale=0.8))
    assert m["violations"] == 0 and m["steady_error_m"] < 0.5


def test_settling_time_and_violation_counting():
    t = np.arange(10.0)
    z = np.array([0, 0, 5, 9, 11, 10.2, 10.1, 10, 10, 10.0])
    assert settling_time(t, z, np.full(10, 10.0), 2.0, 0.5) == 3.0
    assert np.isnan(settling_time(t, z * 0, np.full(10, 10.0), 2.0, 0.5))
    assert np.isnan(settling_time(t, z, np.full(10, 10.0), 20.0, 0.5))  # change after the end
    from mcttool.control.mpc import InputLimits
    lim = InputLimits(np.array([0.0, 0.0, -2.0]), np.array([1.0, 1.0, -1.0]),
                      np.array([0.1, 0.1, 1.0]))
    U = np.array([[0.5, 0.5, -1.5], [0.65, 0.5, -1.5], [0.65, 1.2, -0.5]])
    v = count_violations(U, [0.5, 0.5, -1.5], lim)
    assert v == {"level": 2, "fill": 1, "slew": 2, "nonfinite": 0, "total": 5}


@pytest.fixture(scope="module")
def nonlinear():
    try:
        from mcttool.sim.scenarios import run_scenario
        from mcttool.plant import Plant
        Plant(cable="lumped")
    except (ImportError, FileNotFoundError, OSError, RuntimeError) as exc:
        pytest.skip(f"nonlinear plant not available: {exc}")
    return run_scenario


@pytest.mark.slow
def test_step_down_on_nonlinear_lumped_cable_plant(nonlinear, tmp_path):
    ds, m = nonlinear("step-down", duration_s=600.0, seed=1)
    assert m["violations"] == 0
    assert m["qp_failures"] == 0
    assert m["max_abs_roll_pitch_deg"] < 6.0
    assert m["steady_error_m"] < 0.5
    assert m["settling_s"] < 400.0
    ds.to_netcdf(tmp_path / "results.nc")
    from mcttool.viz.tracking_figures import tracking_figures
    paths = tracking_figures(tmp_path / "results.nc", tmp_path)
    assert [p.name for p in paths] == ["depth.png", "euler.png", "inputs.png", "qp_time.png"]
    assert all(p.stat().st_size > 5000 for p in paths)


@pytest.mark.slow
def test_nonlinear_run_is_deterministic(nonlinear):
    a, _ = nonlinear("step-up", duration_s=200.0, seed=7)
    b, _ = nonlinear("step-up", duration_s=200.0, seed=7)
    np.testing.assert_array_equal(a["z"].values, b["z"].values)
    np.testing.assert_array_equal(a["B_f"].values, b["B_f"].values)


@pytest.mark.slow
def test_track_command_prints_one_json_object(nonlinear, capsys):
    import json

    from mcttool.cli import main
    assert main(["track", "--scenario", "ramp", "--duration", "200", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1
    rec = json.loads(out[0])
    for key in ("violations", "max_abs_euler_deg", "steady_error_m", "settling_s",
                "qp_failures"):
        assert key in rec
    assert rec["violations"] == 0
    assert main(["track", "--scenario", "sideways"]) == 1
    assert "step-down" in capsys.readouterr().err


def test_a_controller_reused_for_a_second_run_starts_afresh():
    """The loop resets the controller: the shaped reference, plan, counters and solver state of
    a first run do not leak into a second one (same seed, same result)."""
    m = paper_like_model(seed=0)
    ctrl = linear_controller(m)
    sc = Scenario("s", 200.0, lambda t: np.where(np.asarray(t) >= 20.0, 45.0, 50.0),
                  lambda t: m.e_eq, 20.0)
    runs = [linear_loop(sc, seed=3, controller=ctrl) for _ in range(2)]
    np.testing.assert_array_equal(runs[0]["z_ref_shaped"].values, runs[1]["z_ref_shaped"].values)
    np.testing.assert_array_equal(runs[0]["B_f"].values, runs[1]["B_f"].values)
    assert runs[1]["z_ref_shaped"].values[0] == pytest.approx(50.0, abs=0.2)
    assert ctrl.mpc.n_steps == 100


def test_track_seed_help_names_every_process_it_seeds(capsys):
    # In the sea-state scenario --seed seeds the waves and the turbulence as well as the sensor
    # noise (mcttool.sim.scenarios.run_sea_state); the help must not say the noise alone.
    from mcttool.cli import main
    with pytest.raises(SystemExit):
        main(["track", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    seed_help = text[text.rindex("--seed SEED"):]            # the option list, not the usage
    assert "wave phases" in seed_help[:200] and "turbulence" in seed_help[:200], seed_help[:200]
