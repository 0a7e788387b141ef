"""The supervisory layer: it keeps the depth band where the controller alone leaves it, logs
what it did, and its actions move the turbine the way its docstring says."""

import json
import re

import numpy as np
import pytest

from mcttool.sim.supervisor import Supervisor, SupervisorSettings
from mcttool.states import IDX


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


# -- the decisions on a known state ------------------------------------------------------------
class _KnownState:
    """A controller that holds the trim's inputs and whose estimate of the depth and pitch is
    set by the test (the Controller protocol, :mod:`mcttool.sim.controller`): what the
    supervisor decides then depends on nothing but its rule."""

    Ts = 2.0

    def __init__(self, trim):
        from mcttool.control.mpc import InputLimits

        self.trim = trim
        self.z, self.theta = float(trim.x_eq[IDX["z"]]), 0.0
        rate = trim.params.fill_rate_max * self.Ts
        tau = abs(trim.outputs["generator_torque"])
        self.limits = InputLimits(np.array([0.0, 0.0, -0.2 * tau]), np.array([1.0, 1.0, 0.2 * tau]),
                                  np.array([rate, rate, 0.1 * tau]))

    def reset(self, trim):
        pass

    def step(self, measurement, t, reference):
        return np.array(self.trim.u_eq, dtype=float)

    def diagnostics(self):
        x = np.array(self.trim.x_eq, dtype=float)
        x[IDX["z"]], x[IDX["theta"]] = self.z, self.theta
        return {"step": {"x_hat": x}, "counters": {}}



@pytest.fixture(scope="module")
def design_trim():
    from mcttool.params import Params
    from mcttool.plant.trim import trim_point

    return trim_point(1.6, depth=50.0, params=Params().replace(generator_law=1.0))


def _supervised(trim):
    inner = _KnownState(trim)
    sup = Supervisor(inner)
    sup.reset(trim)
    return sup, inner


def _steps(sup, inner, states, t0=0.0):
    """Step through ``(z, theta_deg)`` pairs; the inputs and the mode after each."""
    out = []
    for k, (z, theta) in enumerate(states):
        inner.z, inner.theta = z, np.radians(theta)
        u = sup.step(None, t0 + inner.Ts * k, None)
        out.append((u, sup.diagnostics()["step"]["supervisor_mode"]))
    return out


def test_near_the_top_of_the_band_the_supervisor_floods_until_hysteresis_inside(design_trim):
    """z_min 35 m, guard 2 m, hysteresis 1 m: at 36.5 m (at rest) it descends, at 37.5 m it
    keeps descending (back inside the guard band, but not yet by the hysteresis), at 38.5 m it
    lets go; one intervention for the whole action."""
    sup, inner = _supervised(design_trim)
    u_eq = np.asarray(design_trim.u_eq, dtype=float)
    du = inner.limits.du_max[:2]
    tau = abs(design_trim.outputs["generator_torque"])
    (u0, m0), (u1, m1), (_u2, m2) = _steps(sup, inner, [(36.5, 0.0), (37.5, 0.0), (38.5, 0.0)])
    assert (m0, m1, m2) == (1.0, 1.0, 0.0)
    # both tanks flood at the slew limit; the torque offset goes to +0.5 |tau_eq| (less braking)
    np.testing.assert_allclose(u0[:2], u_eq[:2] - du)
    np.testing.assert_allclose(u1[:2], u_eq[:2] - 2 * du)
    assert u0[2] == pytest.approx(u_eq[2] + 0.5 * tau)
    assert sup.log == [(0.0, "descend")]
    # at rest inside the guard band nothing happens
    sup, inner = _supervised(design_trim)
    assert [m for _, m in _steps(sup, inner, [(37.5, 0.0)] * 3)] == [0.0] * 3
    assert sup.log == []


def test_a_rising_turbine_is_caught_by_the_lookahead(design_trim):
    """Rising at 0.5 m/s from 50 m: the filtered rate after k samples is -0.5 (1 - a^k) m/s
    (a = exp(-Ts / 60 s)), so z + 180 s * rate first falls below 37 m at k = 4 (z = 46 m), long
    before the depth itself reaches the guard band."""
    sup, inner = _supervised(design_trim)
    modes = [m for _, m in _steps(sup, inner, [(50.0 - k, 0.0) for k in range(8)])]
    assert modes[:4] == [0.0] * 4 and modes[4] == 1.0
    assert sup.log == [(8.0, "descend")]


def test_near_the_bottom_of_the_band_the_supervisor_blows(design_trim):
    sup, inner = _supervised(design_trim)
    u_eq = np.asarray(design_trim.u_eq, dtype=float)
    du = inner.limits.du_max[:2]
    tau = abs(design_trim.outputs["generator_torque"])
    (u0, m0), = _steps(sup, inner, [(203.5, 0.0)])        # below z_max - guard = 203 m
    assert m0 == 2.0 and sup.log == [(0.0, "ascend")]
    np.testing.assert_allclose(u0[:2], u_eq[:2] + du)
    assert u0[2] == pytest.approx(u_eq[2] - 0.5 * tau)    # more braking


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_pitch_near_its_limit_moves_the_tanks_apart(design_trim, sign):
    """Beyond 6 - 1.5 = 4.5 deg either way the tanks move apart at the slew limit (theta > 0:
    more air aft, which lowers the bow, test_action_directions_on_the_plant); the action ends
    0.5 deg inside where it started."""
    sup, inner = _supervised(design_trim)
    u_eq = np.asarray(design_trim.u_eq, dtype=float)
    du = inner.limits.du_max[:2]
    steps = _steps(sup, inner, [(50.0, sign * 5.0), (50.0, sign * 4.2), (50.0, sign * 3.9)])
    assert [m for _, m in steps] == [3.0, 3.0, 0.0]
    u0 = steps[0][0]
    np.testing.assert_allclose(u0[:2], u_eq[:2] + sign * np.array([-du[0], du[1]]))
    assert u0[2] == pytest.approx(u_eq[2])                # the torque stays the inner one's
    assert sup.log == [(0.0, "pitch")]
    sup, inner = _supervised(design_trim)
    assert _steps(sup, inner, [(50.0, sign * 4.2)])[0][1] == 0.0


@pytest.fixture(scope="module")
def fast_trim():
    """The trim holding 40 m in a 1.9 m/s current: 0.73 air fill, more to flood than to blow."""
    from mcttool.params import Params
    from mcttool.plant.trim import trim_point

    return trim_point(1.9, depth=40.0, params=Params().replace(generator_law=1.0))


@pytest.fixture(scope="module")
def design_gains(design_trim):
    from mcttool.sim.supervisor import DepthGains

    return DepthGains.from_trim(design_trim)


DROP_S = 1000.0


def _anticipating(trim, gains, speed, until_s):
    """The supervisor over a turbine estimated at 40 m, level, from t = 0 to ``until_s``, with
    the forecast ``speed(t)`` (m/s) given every 2 s and the depth gains ``gains`` (the rule's
    inputs, fixed here); times and modes of every sample."""
    t, _, modes, sup = _anticipating_along(trim, gains, speed, lambda t: 40.0, until_s)
    return t, modes, sup


def test_anticipation_starts_half_its_pumping_time_ahead_of_a_drop(fast_trim, design_gains):
    """A forecast drop 1.9 -> 1.4 m/s would lift the turbine from 40 m by dz/dU * 0.5 m: the
    fill that brings that depth hysteresis_m inside the guard band, at the pumps' rate,
    is the pumping time; the action starts half of it (anticipation_lead) before the drop.
    The fill needed (0.30) is within the 0.73 the tanks can flood (but beyond the 0.27 they
    could blow)."""
    t, modes, sup = _anticipating(fast_trim, design_gains,
                                  lambda t: np.where(t < DROP_S, 1.9, 1.4), DROP_S)
    s = sup.settings
    beyond = s.z_min_m + s.guard_m - (40.0 + design_gains.excursion(1.4 - 1.9))
    fill = (beyond + s.hysteresis_m) / abs(design_gains.dz_dfill.sum())
    assert 0.27 < fill < float(fast_trim.u_eq[0])
    pumping_s = fill / fast_trim.params.fill_rate_max
    start = t[np.argmax(modes == 4.0)]
    assert DROP_S - 0.5 * pumping_s <= start < DROP_S - 0.5 * pumping_s + 2.0
    assert (modes[t < start] == 0.0).all() and (modes[t >= start] == 4.0).all()
    assert sup.log == [(start, "anticipate")]


def test_anticipation_ends_a_lag_after_the_change_has_arrived(fast_trim, design_gains):
    """After the drop the forecast keeps falling, by 0.0025 m/s over the 30 min horizon: 0.6 m
    of depth, less than hysteresis_m, so the change has arrived at the drop and the action
    ends anticipation_lag_s (300 s) later."""
    def speed(t):
        return np.where(t < DROP_S, 1.9, 1.4 - 0.0025 * (t - DROP_S) / 1800.0)

    t, modes, _ = _anticipating(fast_trim, design_gains, speed, DROP_S + 400.0)
    assert modes[t == DROP_S + 298.0] == 4.0
    assert (modes[t >= DROP_S + 300.0] == 0.0).all()


def _anticipating_along(trim, gains, speed, depth, until_s, pitch_deg=lambda t: 0.0):
    """As :func:`_anticipating`, with the estimated depth ``depth(t)`` (m) and pitch
    ``pitch_deg(t)`` (deg); the inputs, modes and the supervisor."""
    inner = _KnownState(trim)
    sup = Supervisor(inner)
    sup.gains = gains

    def forecast(t_s, depth_m, horizon_s):
        times = t_s + np.arange(0.0, horizon_s + 2.0, 2.0)
        return times, speed(times)

    sup.use_forecast(forecast)
    sup.reset(trim)
    t = inner.Ts * np.arange(int(until_s / inner.Ts) + 1)
    steps = _steps(sup, inner, [(depth(tk), pitch_deg(tk)) for tk in t])
    return t, np.array([u for u, _ in steps]), np.array([m for _, m in steps]), sup


@pytest.mark.parametrize("bound", ["top", "bottom"])
def test_no_anticipation_starts_during_a_descent_or_an_ascent(fast_trim, design_gains, bound):
    """A forecast change of 0.05 m/s at DROP_S moves the quasi-static depth by dz/dU * 0.05
    = 12 m: from 40 m (a drop) or 200 m (a rise) beyond the guard band, due about 20 s
    before the change (half its pumping time). A descent (ascent) runs from 900 s: one sample
    beyond the guard band, then 0.5 m inside it, where the hysteresis keeps it on while the
    change becomes due; at 1100 s the depth is 20 m further inside, where the change no
    longer takes it beyond the band. No anticipation starts during the action (module
    docstring, docs/user_guide/seas.md), and after it the change is no reason for one: the
    log holds the one action, and the inputs after it are the inner controller's."""
    s = SupervisorSettings()
    sign = 1.0 if bound == "top" else -1.0           # top: a drop lifts; bottom: a rise sinks
    edge = s.z_min_m + s.guard_m if bound == "top" else s.z_max_m - s.guard_m
    start = 40.0 if bound == "top" else 200.0
    kind, code = ("descend", 1.0) if bound == "top" else ("ascend", 2.0)

    def speed(t):
        return np.where(t < DROP_S, 1.9, 1.9 - sign * 0.05)

    # Held at the start depth, the change is acted on shortly before it arrives.
    t, _, modes, sup = _anticipating_along(fast_trim, design_gains, speed, lambda tk: start,
                                           1100.0)
    started = t[np.argmax(modes == 4.0)]
    assert DROP_S - 60.0 < started < DROP_S and sup.log == [(started, "anticipate")]

    def depth(tk):
        if tk < 900.0:
            return start
        if tk < 902.0:
            return edge - sign * 0.5                 # beyond the guard band: the action starts
        if tk < 1100.0:
            return edge + sign * 0.5                 # inside, within hysteresis_m: it goes on
        return edge + sign * 20.0

    t, u, modes, sup = _anticipating_along(fast_trim, design_gains, speed, depth, 1400.0)
    during = (t >= 900.0) & (t < 1100.0)
    assert (modes[during] == code).all() and (modes[~during] == 0.0).all()
    assert sup.log == [(900.0, kind)]
    assert sup.diagnostics()["counters"]["supervisor_anticipate"] == 0
    # After the action the tanks return toward the trim's fill at the slew limit (the inner
    # controller's inputs), not held or moved on by an anticipation.
    du = fast_trim.params.fill_rate_max * 2.0
    after = t >= 1100.0
    back = np.abs(np.diff(u[after, 0]))
    moving = np.abs(u[after, 0][1:] - fast_trim.u_eq[0]) > 1e-12
    assert moving.sum() > 50
    np.testing.assert_allclose(back[moving], du, rtol=1e-9)


@pytest.mark.parametrize("interruption", ["descend", "pitch"])
def test_an_interrupted_anticipation_resumes_as_one_intervention(fast_trim, design_gains,
                                                                 interruption):
    """The forecast drop 1.9 -> 1.4 m/s of the start test: the action starts about 200 s
    before it. At 900 s the estimated depth is 36.5 m for one sample (beyond the guard band:
    a descent) or the pitch 5 deg (beyond 4.5 deg: the pitch action); the next sample is back
    at 40 m and level, the interrupting action ends and the anticipation takes the tanks back.
    The log shows the resumption, the intervention count holds one anticipation."""
    def speed(t):
        return np.where(t < DROP_S, 1.9, 1.4)

    def depth(tk):
        return 36.5 if interruption == "descend" and 900.0 <= tk < 902.0 else 40.0

    def pitch(tk):
        return 5.0 if interruption == "pitch" and 900.0 <= tk < 902.0 else 0.0

    t, _, modes, sup = _anticipating_along(fast_trim, design_gains, speed, depth,
                                           DROP_S + 100.0, pitch)
    started = t[np.argmax(modes == 4.0)]
    assert DROP_S - 250.0 < started < 900.0
    code = {"descend": 1.0, "pitch": 3.0}[interruption]
    assert (modes[(t >= started) & (t < 900.0)] == 4.0).all() and modes[t == 900.0] == code
    assert (modes[t >= 902.0] == 4.0).all()
    assert sup.log == [(started, "anticipate"), (900.0, interruption),
                       (902.0, "anticipate_resumed")]
    counters = sup.diagnostics()["counters"]
    assert counters["supervisor_interventions"] == 2
    assert counters["supervisor_anticipate"] == 1 and counters[f"supervisor_{interruption}"] == 1
    assert sup.describe()["supervisor_log"].split(";")[-1] == "902:anticipate_resumed"


def test_an_anticipation_may_start_during_the_pitch_action(fast_trim, design_gains):
    """The 0.05 m/s drop at DROP_S of the descent test: from 40 m the action is due about
    17 s before it. The pitch is 5 deg from 960 s to 990 s, so the pitch action is on when it
    becomes due. The anticipation starts then (the pitch action keeps the mean fill, which is
    what moves the depth, and outranks it): it takes the tanks when the pitch action ends.
    From 990 s the estimated depth is 60 m, where the change would not take the turbine
    beyond the guard band: an anticipation barred during the pitch would have had to start
    then, from 60 m, and would not; the one started at 40 m predicts from its start and goes
    on. It moves both tanks together, so the fore-aft difference the pitch action set is
    kept."""
    def speed(t):
        return np.where(t < DROP_S, 1.9, 1.85)

    def depth(tk):
        return 40.0 if tk < 990.0 else 60.0

    def pitch(tk):
        return 5.0 if 960.0 <= tk < 990.0 else 0.0

    t, u, modes, sup = _anticipating_along(fast_trim, design_gains, speed, depth, 1200.0,
                                           pitch)
    assert (modes[t < 960.0] == 0.0).all() and (modes[(t >= 960.0) & (t < 990.0)] == 3.0).all()
    assert (modes[(t >= 990.0) & (t <= 1200.0)] == 4.0).all()
    assert sup.log == [(960.0, "pitch"), (990.0, "anticipate")]
    assert sup.diagnostics()["counters"]["supervisor_interventions"] == 2
    after = t >= 990.0
    apart = u[after, 1] - u[after, 0]
    assert apart[0] > 0.02                     # the pitch action's 15 samples at the slew limit
    np.testing.assert_allclose(apart, apart[0], atol=1e-12)
    assert u[after, 0][-1] < u[after, 0][0]    # and the anticipation flooded both


class _DipBelowZero:
    """A forecaster (the ``forecast(t0_s, horizon_s, depths, dt_s)`` protocol) whose mean
    speed falls below zero 600 s ahead, or whose mean has no depth axis."""

    def __init__(self, flat_mean=False):
        self.flat_mean = flat_mean

    def forecast(self, t0_s, horizon_s, depths, dt_s=600.0):
        from mcttool.planning.forecast import Forecast

        times = t0_s + np.arange(0.0, horizon_s + dt_s, dt_s)
        mean = np.where(times < t0_s + 600.0, 1.6, -0.2)[:, None] * np.ones(len(depths))
        return Forecast(times, np.asarray(depths, dtype=float),
                        mean[:, 0] if self.flat_mean else mean, np.full(mean.shape, 0.1))


def _first_step(trim, gains, forecast, t0=3600.0):
    inner = _KnownState(trim)
    sup = Supervisor(inner, forecast=forecast)
    sup.gains = gains
    sup.reset(trim)
    inner.z = 40.0
    sup.step(None, t0, None)


@pytest.mark.parametrize("name, shown", [(None, "_DipBelowZero"), ("gp", "gp")])
def test_a_bad_forecast_names_the_forecaster_time_value_and_range(fast_trim, design_gains,
                                                                  name, shown):
    """The supervisor's check of the forecast it reads names the forecaster (its registry
    name, else its class), the time of the request, the bad value and the allowed range, in
    one line, as the loop's check of the planner's forecast does."""
    from mcttool.sim.supervisor import forecast_at_depth

    with pytest.raises(ValueError) as err:
        _first_step(fast_trim, design_gains, forecast_at_depth(_DipBelowZero(), name=name))
    msg = str(err.value)
    assert msg == (f"forecaster {shown!r} at t = 3600 s: forecast speed -0.2 m/s at 4200 s "
                   "is outside the allowed range [0, inf) m/s")
    # a forecast of the wrong shape (the 2400 s read, 1800 s horizon and 600 s period, at
    # 600 s steps): the planners' check, with the same naming
    with pytest.raises(ValueError, match=re.escape(
            f"forecaster {shown!r} at t = 3600 s: forecast.mean has shape (5,), expected "
            "(n_t, n_z) = (5, 1)")):
        _first_step(fast_trim, design_gains,
                    forecast_at_depth(_DipBelowZero(flat_mean=True), name=name))


@pytest.mark.parametrize("times, speed, fault", [
    ([3600.0, 3600.0, 4200.0], [1.6, 1.6, 1.5],
     "times must increase, got 3600 s after 3600 s (entries 0, 1)"),
    ([3700.0, 4200.0], [1.6, 1.5], "starts at 3700 s; it must start at or before t = 3600 s"),
    ([3600.0, 4200.0], [1.6, float("nan")],
     "speed nan m/s at 4200 s is outside the allowed range [0, inf) m/s"),
    ([3600.0, 4200.0], [1.6], "times have shape (2,) and speeds (1,); both must be 1-D"),
])
def test_a_bad_forecast_source_is_named_by_its_name(fast_trim, design_gains, times, speed,
                                                    fault):
    """A plain forecast source (a function) is named by its ``__name__``."""
    def scripted(t_s, depth_m, horizon_s):
        return np.array(times), np.array(speed)

    with pytest.raises(ValueError) as err:
        _first_step(fast_trim, design_gains, scripted)
    assert str(err.value).startswith("forecaster 'scripted' at t = 3600 s: forecast ")
    assert fault in str(err.value) and "\n" not in str(err.value)


def test_the_per_step_diagnostics_are_the_step_part_of_the_diagnostics(design_trim):
    """step_diagnostics (what the loop reads every sample) gives the values of
    diagnostics()["step"], for the paper's controller, a supervisor over it and a controller
    that has only diagnostics()."""
    from mcttool.sim.controller import TrackingController, step_diagnostics

    inner = TrackingController.from_params()
    sup = Supervisor(inner)
    sup.reset(inner.trim)
    y = inner.sensors.h(inner.trim.x_eq)
    for k in range(3):
        sup.step(y, inner.Ts * k, lambda t: np.full(np.shape(t), 50.0))
        for ctrl in (inner, sup):
            fast, full = step_diagnostics(ctrl), ctrl.diagnostics()["step"]
            assert fast.keys() == full.keys()
            for key in full:
                np.testing.assert_array_equal(fast[key], full[key])
    assert "supervisor_mode" in step_diagnostics(sup)
    plain = _KnownState(design_trim)
    plain.z = 41.0
    assert step_diagnostics(plain)["x_hat"][IDX["z"]] == 41.0
