"""The supervisor's anticipation: tanks moved ahead of a forecast change of the current.

A step of the current at a known time is both the plant's current and the forecast (a perfect
forecast), so what the test measures is the action's rule, not a forecaster's skill.
"""

import re

import numpy as np
import pytest

from mcttool.sim.supervisor import DepthGains, Supervisor, SupervisorSettings

DROP_AT_S = 1500.0        # the current steps from 1.6 to 1.3 m/s here
RUN_S = 2400.0            # 900 s after the drop: the depth has settled (surge-heave mode 300 s)


def _speed(t, before=1.6, after=1.3):
    return np.where(np.asarray(t, dtype=float) < DROP_AT_S, before, after)


def _truth_forecast(t_s, depth_m, horizon_s):
    times = t_s + np.arange(0.0, horizon_s + 1.0, 60.0)
    return times, _speed(times)


def _scenario(duration_s=RUN_S, before=1.6, after=1.3, depth=40.0):
    from mcttool.sim.scenarios import Scenario

    return Scenario("forecast-drop", duration_s, lambda t: np.full(np.shape(t), depth),
                    lambda t: np.array([float(_speed(t, before, after)), 0.0, 0.0]),
                    DROP_AT_S)


def _run(forecast, settings=None, scenario=None, depth=40.0):
    from mcttool.sim.controller import TrackingController
    from mcttool.sim.scenarios import run_tracking

    sup = Supervisor(TrackingController.from_params(design_depth=depth), settings,
                     forecast=forecast)
    return run_tracking(scenario or _scenario(depth=depth), sup)


def _log(ds):
    entries = [e.split(":") for e in ds.attrs["supervisor_log"].split(";") if e]
    return [(float(t), kind) for t, kind in entries]


def test_anticipation_floods_before_the_drop_and_keeps_the_turbine_deeper():
    """Holding 40 m, a 0.3 m/s drop lifts the turbine ~70 m quasi-statically (dz/dU ~ 240 m
    per m/s): reacting to the depth alone leaves the band; flooding ahead of it does not."""
    ds_plain, m_plain = _run(None)
    ds_ant, m_ant = _run(_truth_forecast)
    n = int(RUN_S / 2.0)
    assert ds_plain.sizes["time"] == n and ds_ant.sizes["time"] == n      # both finished
    first = [t for t, kind in _log(ds_ant) if kind == "anticipate"]
    assert first, ds_ant.attrs["supervisor_log"]
    # it acts before the drop, and not before a full tank stroke (1 / fill_rate_max) ahead
    assert DROP_AT_S - 1342.0 < first[0] < DROP_AT_S
    assert ds_ant.attrs["supervisor_anticipate"] >= 1
    # the forecast's 60 s grid spreads the step over 60 s, so a short descent still starts
    # and interrupts the action, which then resumes: one anticipation, one intervention
    kinds = [kind for _, kind in _log(ds_ant)]
    assert kinds.count("anticipate") == 1 and "anticipate_resumed" in kinds, kinds
    assert m_ant["supervisor_interventions"] == len(kinds) - kinds.count("anticipate_resumed")
    assert m_ant["min_depth_m"] > m_plain["min_depth_m"]
    assert m_ant["min_depth_m"] >= 35.0 > m_plain["min_depth_m"]
    for m in (m_plain, m_ant):
        assert m["violations"] == 0 and m["qp_failures"] == 0
    # the fill went down (flooded) ahead of the drop
    t = ds_ant["time"].values
    fill = ds_ant["B_f"].values
    assert fill[np.searchsorted(t, DROP_AT_S)] < fill[0] - 0.05


def test_anticipation_blows_before_a_forecast_rise():
    """Holding 100 m with the band's bottom set 10 m below (z_max 110 m), a rise from 1.6 to
    1.9 m/s pushes the turbine ~66 m deeper quasi-statically: the tanks blow before it."""
    from mcttool.sim.scenarios import Scenario

    def speed(t):
        return _speed(t, 1.6, 1.9)

    def forecast(t_s, depth_m, horizon_s):
        times = t_s + np.arange(0.0, horizon_s + 1.0, 60.0)
        return times, speed(times)

    scenario = Scenario("forecast-rise", RUN_S, lambda t: np.full(np.shape(t), 100.0),
                        lambda t: np.array([float(speed(t)), 0.0, 0.0]), DROP_AT_S)
    settings = SupervisorSettings(z_max_m=110.0)
    ds_plain, m_plain = _run(None, settings, scenario, depth=100.0)
    ds_ant, m_ant = _run(forecast, settings, scenario, depth=100.0)
    first = [t for t, kind in _log(ds_ant) if kind == "anticipate"]
    assert first and DROP_AT_S - 1342.0 < first[0] < DROP_AT_S
    assert m_ant["max_depth_m"] < m_plain["max_depth_m"]
    t = ds_ant["time"].values
    fill = ds_ant["B_f"].values
    assert fill[np.searchsorted(t, DROP_AT_S)] > fill[0] + 0.02          # blown ahead


@pytest.mark.parametrize("depth, speed_after, tol", [
    (50.0, 1.5, 0.15), (100.0, 1.3, 0.15), (50.0, 1.8, 0.15)])
def test_predicted_excursion_agrees_with_trims(depth, speed_after, tol):
    """The linear gain at the design point (1.6 m/s, 50 m) against the quasi-static depth
    change of two trims at the same fills: sign and size within 15 % over +-0.3 m/s (the
    gain falls as the speed rises: the drag grows as U^2 and the cable turns towards the
    horizontal)."""
    from mcttool.params import Params
    from mcttool.plant.trim import trim_point
    from mcttool.states import IDX

    p = Params().replace(generator_law=1.0)
    gains = DepthGains.from_trim(trim_point(1.6, depth=50.0, params=p))
    hold = trim_point(1.6, depth=depth, params=p)
    moved = trim_point(speed_after, fill=float(hold.u_eq[0]), params=p)
    dz_trim = moved.x_eq[IDX["z"]] - depth
    dz_pred = gains.excursion(speed_after - 1.6)
    assert np.sign(dz_pred) == np.sign(dz_trim) == np.sign(speed_after - 1.6)
    assert abs(dz_pred - dz_trim) <= tol * abs(dz_trim)


def test_fill_gain_agrees_with_trims():
    """Both tanks 0.02 less air: the trims' depth change against the linear model's gain."""
    from mcttool.params import Params
    from mcttool.plant.trim import trim_point
    from mcttool.states import IDX

    p = Params().replace(generator_law=1.0)
    design = trim_point(1.6, depth=50.0, params=p)
    gains = DepthGains.from_trim(design)
    f = float(design.u_eq[0])
    dz_trim = trim_point(1.6, fill=f - 0.02, params=p).x_eq[IDX["z"]] - 50.0
    dz_pred = gains.excursion(0.0, (-0.02, -0.02))
    assert dz_pred > 0 and abs(dz_pred - dz_trim) <= 0.05 * dz_trim


def test_without_a_forecast_the_supervisor_is_unchanged():
    """No forecast, the switch off, or a forecast that predicts no change: the same run, bit
    for bit (a 0.2 m/s drop at 100 s, the reactive descent acting)."""
    from mcttool.sim.scenarios import Scenario

    scenario = Scenario("drop", 400.0, lambda t: np.full(np.shape(t), 40.0),
                        lambda t: np.array([1.6 if t < 100.0 else 1.4, 0.0, 0.0]), 100.0)

    def steady(t_s, depth_m, horizon_s):
        times = t_s + np.arange(0.0, horizon_s + 1.0, 600.0)
        return times, np.full(times.shape, 1.5)

    runs = [_run(None, scenario=scenario)[0],
            _run(_truth_forecast, SupervisorSettings(anticipate=False), scenario=scenario)[0],
            _run(steady, scenario=scenario)[0]]
    assert "descend" in runs[0].attrs["supervisor_log"]
    for ds in runs[1:]:
        assert ds.attrs["supervisor_log"] == runs[0].attrs["supervisor_log"]
        for name in ("z", "theta", "B_f", "B_a", "tau_em", "supervisor_mode"):
            np.testing.assert_array_equal(ds[name].values, runs[0][name].values, err_msg=name)


@pytest.mark.parametrize("kwargs, msg", [
    ({"anticipation_lead": 1.5}, "anticipation_lead = 1.5 is outside [0, 1]"),
    ({"anticipation_horizon_s": 0.0}, "anticipation_horizon_s = 0.0 s is outside (0, 86400] s"),
    ({"forecast_period_s": float("nan")}, "forecast_period_s = nan s is outside (0, 86400] s"),
    ({"anticipation_lag_s": -1.0}, "anticipation_lag_s = -1.0 must be >= 0"),
])
def test_bad_anticipation_settings(kwargs, msg):
    with pytest.raises(ValueError, match=re.escape(msg)):
        SupervisorSettings(**kwargs)


def test_a_bad_forecast_is_named():
    def backwards(t_s, depth_m, horizon_s):
        return np.array([t_s, t_s - 600.0]), np.array([1.6, 1.5])

    with pytest.raises(ValueError, match="forecast times must increase"):
        _run(backwards, scenario=_scenario(duration_s=10.0))


def test_the_run_forecast_is_the_forecaster_at_the_turbine_depth():
    """The study's wiring: the supervisor reads the run's forecaster at the turbine's depth,
    clipped to the depths the record covers (35-205 m)."""
    from mcttool.sim.run import RunParts
    from mcttool.sim.study import StudyConfig

    config = StudyConfig(hours=1.0, profiles=("winter",), planners=("fixed_50m",),
                         forecaster="persistence")
    parts = RunParts(config)
    source = parts.anticipation_forecast("winter")
    assert source.name == "persistence"     # the registry's name, in its errors
    t0 = config.day * 86400.0
    times, speed = source(t0, 60.0, 1800.0)
    fc = parts.forecaster("winter").forecast(t0, 1800.0, np.array([60.0]), dt_s=600.0)
    np.testing.assert_array_equal(times, fc.times_s)
    np.testing.assert_array_equal(speed, fc.mean[:, 0])
    assert times[0] == t0 and times[-1] == t0 + 1800.0
    np.testing.assert_array_equal(source(t0, 10.0, 1800.0)[1], source(t0, 35.0, 1800.0)[1])


@pytest.mark.slow
def test_run_one_gives_the_supervisor_the_run_forecast():
    """A study run with ``anticipate`` (the default) hands the supervisor its forecaster; the
    switch off takes it away again from the shared controller."""
    from mcttool.sim.run import RunParts, run_one
    from mcttool.sim.study import StudyConfig

    config = StudyConfig(hours=1.0, profiles=("winter",), planners=("fixed_50m",),
                         forecaster="persistence", sea_state="calm")
    parts = RunParts(config)
    ds = run_one(config, "winter", "fixed_50m", parts=parts)
    assert ds.attrs["supervisor_forecast"] == 1
    assert ds.attrs["supervisor_anticipate"] >= 0
    assert ds.attrs["constraint_violations"] == 0
    off = StudyConfig(hours=1.0, profiles=("winter",), planners=("fixed_50m",),
                      forecaster="persistence", sea_state="calm", anticipate=False)
    run_one(off, "winter", "fixed_50m", parts=parts, progress=None)
    assert parts.controller().forecast is None
