"""A user's parts that break their protocol are refused in one line naming the part, the value
and what is allowed; a user's field that has only the field protocol runs in a study.

The parts below are written as a user would write them (named by the import path
``"<this module>:attr"``); the bad ones return what the docs forbid.
"""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from mcttool import registry
from mcttool.planning.forecast import Forecast
from mcttool.planning.problem import PlanningSettings, SpeedField
from mcttool.sim.loop import PlannerReference
from mcttool.sim.run import RunParts, as_speed_field
from mcttool.sim.study import load_config, run_study

HERE = __name__
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


class HoldPlanner:
    """Returns ``depth`` whatever the forecast (a user's planner)."""

    def __init__(self, settings=None, depth=50.0, **_):
        self.depth = depth

    def plan(self, t_s, depth_m, forecast):
        return self.depth


class NoPlanPlanner:
    def __init__(self, settings, **_):
        pass


class FlatForecaster:
    """A user's forecaster: 1.5 m/s everywhere; ``spoil`` breaks the forecast on purpose."""

    def __init__(self, field=None, *, seed=0, day=None, spoil=None, **_):
        self.spoil = spoil

    def forecast(self, t0_s, horizon_s, depths, dt_s=None, observed=None):
        t = t0_s + np.arange(0.0, horizon_s + 1e-9, dt_s)
        z = np.asarray(depths, dtype=float)
        mean, std = np.full((t.size, z.size), 1.5), np.full((t.size, z.size), 0.1)
        if self.spoil == "shape":
            mean = mean[:, :-1]
        elif self.spoil == "negative_std":
            std = -std
        elif self.spoil == "nan":
            mean[0, 2] = np.nan
        elif self.spoil == "shallow":
            z, mean, std = z[:5], mean[:, :5], std[:, :5]
        return Forecast(t, z, mean, std)


class SheetField:
    """A user's field with the field protocol only: ``times_s``, ``depths``, ``speed_at``,
    ``direction_at`` (speed falling with depth, flowing north)."""

    def __init__(self, days=3.0, z_max=300.0):
        self.times_s = np.arange(0.0, days * 86400.0 + 1.0, 600.0)
        self.depths = np.arange(0.0, z_max + 1.0, 10.0)

    def speed_at(self, t, z):
        t, z = np.atleast_1d(t), np.atleast_1d(z)
        return np.broadcast_to(1.8 - 0.002 * z[None, :], (t.size, z.size)).copy()

    def direction_at(self, t, z):
        return np.zeros((np.atleast_1d(t).size, np.atleast_1d(z).size))


def shallow_field(**options):
    return SheetField(z_max=100.0)


def short_field(**options):
    return SheetField(days=1.0)


@pytest.fixture
def settings():
    from mcttool.params import Params

    return PlanningSettings.from_params(Params())


def _plan_once(planner, forecaster, settings, t=86400.0):
    ref = PlannerReference(planner, forecaster, settings, 1, 50.0, names=("mine", "my_fc"))
    ref.update(0, t, 50.0)
    return ref


def test_a_registered_name_is_never_silently_replaced():
    with pytest.raises(ValueError, match="planner name 'fixed_50m' is already registered"):
        registry.PLANNERS.register("fixed_50m", HoldPlanner)
    assert registry.PLANNERS.get("fixed_50m") is not HoldPlanner
    mine = registry.Registry("planner")
    mine.register("hold", HoldPlanner)
    mine.register("hold", NoPlanPlanner, replace=True)
    assert mine.get("hold") is NoPlanPlanner


@pytest.mark.parametrize("kind, name, args, missing", [
    (registry.PLANNERS, "NoPlanPlanner", (None,), r"without plan; a planner needs plan\(t_s"),
    (registry.FORECASTERS, "HoldPlanner", (None,), "without forecast; a forecaster needs"),
    (registry.CONTROLLERS, "HoldPlanner", (None,), "without Ts, reset, step, diagnostics, trim"),
    (registry.FIELDS, "HoldPlanner", (), "without times_s, depths, speed_at, direction_at"),
])
def test_a_part_without_its_protocol_is_refused_when_built(kind, name, args, missing):
    with pytest.raises(ValueError, match=rf"{kind.kind} '{HERE}:{name}' made a \w+ {missing}"):
        kind.build(f"{HERE}:{name}", *args)


@pytest.mark.parametrize("depth, message", [
    (250.0, r"returned 250.0; depth 250.0 m is outside the depth limits \[40.0, 200.0\] m"),
    (float("nan"), r"returned nan; depth nan m is outside the depth limits"),
    (52.3, r"returned 52.3; depth 52.3 m is not on the 5.0 m planning grid"),
    ("deep", r"returned 'deep', not a depth in m"),
])
def test_a_planned_depth_outside_the_range_or_grid_is_refused(settings, depth, message):
    with pytest.raises(ValueError, match=r"planner 'mine' at t = 86400 s: " + message):
        _plan_once(HoldPlanner(depth=depth), FlatForecaster(), settings)


class TwoSteps:
    """A user's planner that sinks two ``dz_m`` steps at once (the protocol allows one)."""

    def __init__(self, settings, **_):
        self.settings = settings

    def plan(self, t_s, depth_m, forecast):
        return depth_m + 2 * self.settings.dz_m


@pytest.mark.parametrize("start, estimate, message", [
    (50.0, 50.0, r"returned 70.0 m from 50 m; a plan moves at most dz_m = 10 m per planning "
                 r"step: allowed \[40, 60\] m$"),
    # at the top of the range the allowed interval stops at the limit
    (40.0, 41.0, r"returned 60.0 m from 40 m; .* allowed \[40, 50\] m$"),
])
def test_a_plan_of_more_than_one_step_is_refused(settings, start, estimate, message):
    ref = PlannerReference(TwoSteps(settings), FlatForecaster(), settings, 1, start,
                           names=("mine", "my_fc"))
    with pytest.raises(ValueError, match=r"^planner 'mine' at t = 86400 s: " + message):
        ref.update(0, 86400.0, estimate)


def test_a_step_is_counted_from_the_depth_the_planner_was_given(settings):
    """Not from the previous plan or the start depth: a 30 m start is given to the planner as
    40 m (the grid's top), and the shipped fixed planner's one step down to 50 m is kept; a
    turbine still 10 m short of its target is planned from where it is."""
    from mcttool.planning.planners import FixedDepthPlanner

    ref = PlannerReference(FixedDepthPlanner(50.0, settings), FlatForecaster(), settings, 1,
                           30.0, names=("fixed_50m", "my_fc"))
    ref.update(0, 86400.0, 30.0)
    assert ref.now(86400.0) == 50.0
    deep = PlannerReference(FixedDepthPlanner(40.0, settings), FlatForecaster(), settings, 1,
                            70.0, names=("fixed_40m", "my_fc"))
    deep.update(0, 86400.0, 70.0)          # planned 60 m
    deep.update(1, 90000.0, 69.0)          # still at 70 m: one step up from there is 60 m
    deep.update(2, 93600.0, 61.0)          # at 60 m: 50 m
    assert deep.record()["plan_target_m"][1].tolist() == [60.0, 60.0, 50.0]


def test_a_swing_about_the_held_depth_is_not_a_move(settings):
    """Less than half an action (5 m) from its target the turbine is at it: the fixed 50 m
    planner holds 50 m through a swing to 53 or 46 m instead of rising from a snapped 55 m to
    45 m; 6 m away it is planned from where it is (55 m, one action up to 45 m)."""
    from mcttool.planning.planners import FixedDepthPlanner

    ref = PlannerReference(FixedDepthPlanner(50.0, settings), FlatForecaster(), settings, 1,
                           50.0, names=("fixed_50m", "my_fc"))
    for k, depth in enumerate((53.0, 46.0, 54.9, 56.0)):
        ref.update(k, 86400.0 + 3600.0 * k, depth)
    rec = ref.record()
    assert rec["plan_from_m"][1].tolist() == [50.0, 50.0, 50.0, 55.0]
    assert rec["plan_target_m"][1].tolist() == [50.0, 50.0, 50.0, 45.0]


def test_a_good_plan_is_kept(settings):
    ref = _plan_once(HoldPlanner(depth=55.0), FlatForecaster(), settings)
    assert ref.now(86400.0) == 55.0
    assert ref.record()["plan_forecast_std"][1].min() == pytest.approx(0.1)


@pytest.mark.parametrize("spoil, message", [
    ("shape", r"forecast.mean has shape \(\d+, 32\), expected \(n_t, n_z\) = \(\d+, 33\)"),
    ("negative_std", r"forecast.std has negative values \(min -0.1 m/s at 86400 s, 40 m; "
                     r"allowed \[0, inf\) m/s\)"),
    ("nan", r"forecast.mean has 1 NaN/inf values, the first nan at 86400 s, 50 m "
            r"\(finite m/s needed\)"),
    ("shallow", r"forecast.depths span 40..60 m; the planners need 40..200 m"),
])
def test_a_broken_forecast_is_refused_before_the_planner_sees_it(settings, spoil, message):
    with pytest.raises(ValueError, match=r"forecaster 'my_fc' at t = 86400 s: " + message):
        _plan_once(HoldPlanner(), FlatForecaster(spoil=spoil), settings)


def test_the_supervisors_forecast_names_the_forecaster_by_its_scenario_name():
    """The study's supervisor reads the run's forecaster at the turbine's depth; a broken
    forecast there is named as the scenario names the forecaster, not by its class."""
    name = f"{HERE}:FlatForecaster"
    config = load_config(profiles=["low"], planners=["fixed_50m"], forecaster=name,
                         options={name: {"spoil": "negative_std"}}, hours=1, jobs=1)
    source = RunParts(config).anticipation_forecast("low")
    t0 = config.day * 86400.0
    with pytest.raises(ValueError, match=rf"^forecaster '{name}' at t = {t0:.0f} s: forecast"
                                         r"\.std has negative values"):
        source(t0, 50.0, 1800.0)


def test_a_protocol_field_is_sampled_into_a_speed_field():
    user = SheetField()
    field = as_speed_field(user, "sheet")
    assert isinstance(field, SpeedField)
    np.testing.assert_allclose(field.speed_at([3600.0], [50.0, 150.0]), [[1.7, 1.5]])
    assert as_speed_field(field, "again") is field


@pytest.mark.parametrize("factory, message", [
    ("shallow_field", r"covers depths 0..100 m; a run needs 35..205 m"),
    ("short_field", r"covers 0..24 h; a 1 h run from day 1 hour 0 needs 24..25 h"),
])
def test_a_field_without_the_depths_or_hours_of_the_run_is_refused(factory, message):
    config = load_config(profiles=[f"{HERE}:{factory}"], planners=["fixed_50m"],
                         forecaster="noisy_truth", hours=1, jobs=1)
    with pytest.raises(ValueError, match=rf"field '{HERE}:{factory}' " + message):
        RunParts(config).field(config.profiles[0])


@pytest.mark.slow
def test_the_examples_field_and_forecaster_run_in_a_study(tmp_path, monkeypatch):
    """examples/user_parts.py's protocol-only field and forecaster, as docs/user_guide/study.md
    names them, with the shipped planners and controller."""
    monkeypatch.syspath_prepend(str(EXAMPLES))
    profile = "user_parts:tidal_field"
    config = load_config(profiles=[profile], planners=["fixed_50m", "greedy"],
                         forecaster="user_parts:LastProfileForecaster", hours=1, jobs=1)
    summary = run_study(config, tmp_path / "out")
    assert summary["failed_runs"] == 0
    ds = xr.open_dataset(tmp_path / "out" / "results.nc")
    run = ds.sel(profile=profile, planner="greedy")
    import user_parts

    field = user_parts.TidalField()
    # the plant met the user's field at the turbine, and the planner saw the user's forecast
    truth = np.array([field.speed_at([t], [z])[0, 0]
                      for t, z in zip(run["time"].values, run["z"].values)])
    np.testing.assert_allclose(run["U_c"].values, truth, atol=0.02)
    t0 = float(run["plan_time"].values[0])
    np.testing.assert_allclose(run["plan_forecast_mean"].values[0],
                               field.speed_at([t0], run["plan_depth"].values)[0], rtol=1e-9)


def test_editing_a_user_part_gives_its_runs_a_new_hash(tmp_path, monkeypatch):
    from mcttool.sim.outdir import run_config_hash
    from mcttool.sweep.spec import input_files

    module = tmp_path / "edited_parts.py"
    module.write_text("class Deep:\n    def __init__(self, settings, **_): pass\n"
                      "    def plan(self, t, z, fc): return 60.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    config = load_config(profiles=["low"], planners=["edited_parts:Deep", "fixed_50m"],
                         forecaster="noisy_truth", hours=1)
    before = run_config_hash(config, "low", "edited_parts:Deep")
    builtin = run_config_hash(config, "low", "fixed_50m")
    sweep_before = input_files({"profile": "low", "planner": "edited_parts:Deep"})
    module.write_text(module.read_text().replace("60.0", "70.0"))
    assert run_config_hash(config, "low", "edited_parts:Deep") != before
    assert run_config_hash(config, "low", "fixed_50m") == builtin
    sweep_after = input_files({"profile": "low", "planner": "edited_parts:Deep"})
    assert set(sweep_after) == {"part edited_parts:Deep"}
    assert sweep_after != sweep_before


def test_a_bad_field_fails_its_profile_runs_with_its_own_message():
    from mcttool.sim.study import run_profile

    config = load_config(profiles=[f"{HERE}:shallow_field"], planners=["fixed_50m", "greedy"],
                         forecaster="noisy_truth", hours=1, jobs=1)
    out = run_profile(config, config.profiles[0])
    for name in ("fixed_50m", "greedy"):
        assert out[name]["error"].startswith(f"field '{HERE}:shallow_field' covers depths")


def test_the_summary_table_lines_up_long_part_names():
    from mcttool.sim.report import summary_table_text

    row = {"energy_kwh": 310.7, "rms_tracking_error_m": 0.04, "max_abs_euler_deg": 1.49,
           "constraint_violations": 0, "qp_failures": 0}
    text = summary_table_text({"profiles": {"myparts:uniform_field": {
        "fixed_50m": row, "myparts:Deep60Planner": row}}})
    head, *rows = text.splitlines()
    end = head.index("net kWh") + len("net kWh")
    assert all(r[:end].endswith("310.7") for r in rows)
    assert all(r.split()[0] == "myparts:uniform_field" for r in rows)


class NaNAfterAMinute:
    """The example's PI controller (examples/user_parts.py), returning NaN after 60 s."""

    def __init__(self, inner):
        self.inner = inner
        self.Ts, self.trim, self.sensors = inner.Ts, inner.trim, inner.sensors
        self.t0 = None

    def reset(self, trim):
        self.inner.reset(trim)
        self.t0 = None

    def step(self, measurement, t, reference):
        self.t0 = t if self.t0 is None else self.t0
        u = self.inner.step(measurement, t, reference)
        return u * np.nan if t - self.t0 > 60.0 else u

    def diagnostics(self):
        return self.inner.diagnostics()


def nan_controller(params, *, mpc=None):
    import user_parts

    return NaNAfterAMinute(user_parts.pi_depth_controller(params))


@pytest.mark.parametrize("supervisor", [True, False])
def test_a_controller_returning_nan_stops_the_run_naming_it(monkeypatch, supervisor):
    from mcttool.sim.run import run_one

    monkeypatch.syspath_prepend(str(EXAMPLES))
    config = load_config(profiles=["low"], planners=["fixed_50m"], forecaster="noisy_truth",
                         controller=f"{HERE}:nan_controller", hours=1, supervisor=supervisor)
    with pytest.raises(ValueError, match=r"controller NaNAfterAMinute at t = \d+ s returned "
                                         r"\[nan, nan, nan\]; it must return 3 finite inputs "
                                         r"\[B_f, B_a, tau_em\]"):
        run_one(config, "low", "fixed_50m")


@pytest.mark.parametrize("u", [[0.5, 0.5], [0.5, 0.5, np.inf], "full", None,
                               np.array([0.5, np.nan, -1e5]), np.array([0.5, 0.5, -np.inf]),
                               np.zeros(4), np.zeros((1, 3)), np.array([0.5, 0.5, np.nan],
                                                                       dtype=np.float32)])
def test_controller_inputs_must_be_three_finite_numbers(u):
    from mcttool.sim.controller import checked_inputs

    with pytest.raises(ValueError, match=r"controller HoldPlanner at t = 12 s returned .*; it "
                                         r"must return 3 finite inputs"):
        checked_inputs(u, HoldPlanner(), 12.0)
    assert checked_inputs((0.5, 0.5, -1e5), HoldPlanner(), 12.0).tolist() == [0.5, 0.5, -1e5]
    good = np.array([0.5, 0.5, -1e5])
    assert checked_inputs(good, HoldPlanner(), 12.0) is good     # a float array as it is
    single = checked_inputs(good.astype(np.float32), HoldPlanner(), 12.0)
    assert single.dtype == np.float64 and single.tolist() == [0.5, 0.5, -1e5]


def test_the_examples_controller_runs_a_tracking_scenario(monkeypatch):
    """run_scenario(name, controller=...) with a controller that states no input limits: the
    violations are not counted (None), the rest of the metrics are the run's."""
    from mcttool.params import Params
    from mcttool.sim.scenarios import run_scenario

    monkeypatch.syspath_prepend(str(EXAMPLES))
    import user_parts

    ds, metrics = run_scenario("step-down", controller=user_parts.pi_depth_controller(Params()),
                               duration_s=120.0)
    assert metrics["violations"] is None and metrics["violations_by_kind"] is None
    assert metrics["min_depth_m"] == pytest.approx(float(ds["z"].min()))
    assert metrics["duration_s"] == pytest.approx(120.0)


def test_track_runs_the_controller_it_is_named(monkeypatch, capsys):
    """``mcttool track --controller`` with the examples' PI controller: the run is that
    controller's (the same metrics as run_scenario with it), and --json has the fields of the
    default controller's run."""
    import json

    from mcttool.cli import main
    from mcttool.params import Params
    from mcttool.sim.scenarios import run_scenario

    monkeypatch.syspath_prepend(str(EXAMPLES))
    import user_parts

    argv = ["track", "--scenario", "step-down", "--duration", "200", "--json"]
    assert main([*argv, "--controller", "user_parts:pi_depth_controller"]) == 0
    mine = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    default = json.loads(capsys.readouterr().out)
    assert set(mine) == set(default)
    assert (mine["controller"], default["controller"]) == ("user_parts:pi_depth_controller",
                                                          "tracking")
    _, direct = run_scenario("step-down", controller=user_parts.pi_depth_controller(Params()),
                             duration_s=200.0)
    assert mine["max_depth_error_m"] == pytest.approx(direct["max_depth_error_m"], rel=1e-12)
    # the PI loop solves no QP and states no input limits; the MPC does both
    assert mine["qp_solve_median_us"] is None and mine["violations"] is None
    assert default["qp_solve_median_us"] > 0 and default["violations"] == 0


@pytest.mark.parametrize("source, message", [
    ("class P:\n    def plan(self, t, z, f) return 50.0\n",
     r"importing module 'broken_part' raised SyntaxError: expected ':'"),
    ("raise RuntimeError('no licence')\n",
     r"importing module 'broken_part' raised RuntimeError: no licence"),
])
def test_a_user_module_that_fails_to_import_is_named_as_the_users(tmp_path, monkeypatch, source,
                                                                  message):
    (tmp_path / "broken_part.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ValueError, match=r"planner 'broken_part:P': " + message):
        load_config(planners=["broken_part:P"])


def test_a_registered_planner_runs_in_this_process(monkeypatch):
    """The Python route: a name given to PLANNERS.register reaches run_one (jobs = 1)."""
    from mcttool.sim.run import run_one

    # monkeypatch removes the name again after the test (the registry is process-wide)
    monkeypatch.setitem(registry.PLANNERS._factories, "hold_55", None)
    registry.PLANNERS.register("hold_55", lambda settings, **o: HoldPlanner(settings, 55.0),
                               replace=True)
    config = load_config(profiles=["low"], planners=["hold_55"], forecaster="noisy_truth",
                         hours=1, jobs=1)
    ds = run_one(config, "low", "hold_55")
    assert ds["plan_target_m"].values.tolist() == [55.0]


def test_a_factory_that_cannot_take_the_call_is_named():
    with pytest.raises(ValueError, match=rf"planner '{HERE}:NoOptions': its factory raised "
                                         r"TypeError: .*'depth'.* \(a planner factory is called "
                                         r"as factory\(settings, \*\*options\)\)"):
        registry.PLANNERS.build(f"{HERE}:NoOptions", None, depth=60.0)


class NoOptions:
    def __init__(self, settings):
        self.settings = settings

    def plan(self, t_s, depth_m, forecast):
        return depth_m


def test_a_planner_reset_beyond_the_field_names_the_planner(settings):
    from mcttool.planning.planners import OraclePlanner

    field = as_speed_field(SheetField(days=1.0), "sheet")
    ref = PlannerReference(OraclePlanner(settings), FlatForecaster(), settings, 1, 50.0,
                           names=("oracle", "my_fc"))
    with pytest.raises(ValueError, match=r"^planner 'oracle' reset at t = 3600 s: field "
                                         r"'sheet' covers 0..24 h; the oracle's episode of 24 "
                                         r"steps of 1 h from 1 h needs 1..25 h$"):
        ref.reset(field, 3600.0)


def test_the_oracle_takes_a_field_that_just_covers_its_episode(settings):
    """The check is the episode's end, not a margin: 0..25 h holds a 24 h episode from 1 h,
    one field sample less does not (and the DP is never solved on the shorter one)."""
    from mcttool.planning.env import Episode
    from mcttool.planning.planners import OraclePlanner

    exact = as_speed_field(SheetField(days=25.0 / 24.0), "sheet")
    oracle = OraclePlanner(settings)
    oracle.reset(Episode(exact, 3600.0, FlatForecaster()))
    assert oracle.plan(3600.0 + 23 * 3600.0, 50.0, None) in (40.0, 50.0, 60.0)
    short = SpeedField(exact.times_s[:-1], exact.depths, exact.speed[:-1], name="short")
    with pytest.raises(ValueError, match=r"field 'short' covers 0..24.83 h; the oracle's "
                                         r"episode of 24 steps of 1 h from 1 h needs 1..25 h"):
        OraclePlanner(settings).reset(Episode(short, 3600.0, FlatForecaster()))


def test_the_planner_gets_the_forecasters_own_forecast(settings):
    """A user's forecast may carry more than times_s, depths, mean and std."""
    class Rich(FlatForecaster):
        def forecast(self, *args, **kwargs):
            fc = super().forecast(*args, **kwargs)
            return type("RichForecast", (), {**vars(fc), "hint": 55.0})()

    class UsesHint:
        def plan(self, t_s, depth_m, forecast):
            return forecast.hint

    assert _plan_once(UsesHint(), Rich(), settings).now(86400.0) == 55.0


def test_a_name_registered_here_is_refused_for_dask_workers(monkeypatch, tmp_path):
    """Worker processes import mcttool afresh: a name registered here would fail in each run."""
    from mcttool.sweep.runner import run_sweep
    from mcttool.sweep.spec import load_spec

    monkeypatch.setitem(registry.PLANNERS._factories, "hold_55", None)
    registry.PLANNERS.register("hold_55", HoldPlanner, replace=True)
    config = load_config(profiles=["low", "high"], planners=["hold_55"], hours=1, jobs=2)
    with pytest.raises(ValueError, match=r"planner 'hold_55' was registered in this Python "
                                         r"process; Dask workers \(jobs = 2\) do not know it"):
        run_study(config, tmp_path / "study")
    assert not (tmp_path / "study").exists() and not (tmp_path / "study.partial").exists()
    spec = tmp_path / "sweep.toml"
    spec.write_text('name = "x"\nkind = "closed_loop"\n[base]\nhours = 1\n'
                    'profiles = ["low"]\n[grid]\nplanner = ["hold_55"]\n')
    with pytest.raises(ValueError, match=r"the sweep's Dask workers do not know it"):
        run_sweep(load_spec(spec), tmp_path / "sweep")
    assert not (tmp_path / "sweep").exists()
    assert not registry.PLANNERS.process_local("fixed_50m")


class StrictPlanner:
    """A user's planner whose options are named (no ``**kwargs``)."""

    def __init__(self, settings, depth_m=50.0):
        self.depth_m = depth_m

    def plan(self, t_s, depth_m, forecast):
        return self.depth_m


class CheckedPlanner(StrictPlanner):
    """A user's planner that states the range of its option in ``check_values``."""

    def __init__(self, settings, depth_m=50.0):
        self.check_values(depth_m)
        super().__init__(settings, depth_m)

    @staticmethod
    def check_values(depth_m=50.0):
        if not 40.0 <= depth_m <= 200.0:
            raise ValueError(f"depth_m = {depth_m} m is outside [40, 200] m")


def test_an_options_value_is_checked_by_the_parts_own_check_values():
    """A value the part would refuse when built is refused when the study is configured, in
    the part's own words, for a user's part and a shipped one."""
    from mcttool.sim.study import StudyConfig

    checked = f"{HERE}:CheckedPlanner"
    StudyConfig(hours=1.0, profiles=("winter",), planners=(checked,),
                options={checked: {"depth_m": 45.0}})
    with pytest.raises(ValueError, match=r"\[options\..*CheckedPlanner\]: depth_m = 20.0 m "
                                         r"is outside \[40, 200\]"):
        StudyConfig(hours=1.0, profiles=("winter",), planners=(checked,),
                    options={checked: {"depth_m": 20.0}})
    with pytest.raises(ValueError, match=r"\[options.sample_dp\]: sampler = 'gp'"):
        StudyConfig(hours=1.0, profiles=("winter",), planners=("sample_dp",),
                    options={"sample_dp": {"sampler": "gp"}})


class WrongCheckPlanner(StrictPlanner):
    """A user's planner whose check_values needs an instance (not callable on the class)."""

    def check_values(self, depth_m=50.0):
        pass


def test_a_check_values_that_cannot_take_the_options_is_named():
    from mcttool.sim.study import StudyConfig

    wrong = f"{HERE}:WrongCheckPlanner"
    with pytest.raises(ValueError, match=r"its check_values must be callable as "
                                         r"check_values\(\*\*options\)"):
        StudyConfig(hours=1.0, profiles=("winter",), planners=(wrong,),
                    options={wrong: {"depth_m": 45.0}})


@pytest.mark.parametrize("cls, options", [
    ("RecedingHorizonDPPlanner", {"horizon_steps": 0}),
    ("SampledDPPlanner", {"n_samples": 0}),
    ("SampledDPPlanner", {"depth_corr_m": -5.0}),
])
def test_a_planner_refuses_when_built_what_its_check_refuses(cls, options):
    """The constructor runs the same check (a horizon of 0 used to fall back to the settings'
    horizon silently)."""
    from mcttool.planning import planners

    with pytest.raises(ValueError, match=next(iter(options))):
        getattr(planners, cls)(PlanningSettings(), **options)
    with pytest.raises(ValueError, match=next(iter(options))):
        getattr(planners, cls).check_values(**options)


def test_the_shipped_parts_state_their_options():
    """What an ``[options.NAME]`` table may hold is read from each factory's signature; the
    arguments a run sets itself are not among them."""
    assert registry.FORECASTERS.option_names("gp") == ("fit_cache",)
    assert registry.FORECASTERS.option_names("persistence") == ("min_history_s", "min_std",
                                                                "smooth_s")
    assert registry.PLANNERS.option_names("dqn") == ("model",)
    assert registry.PLANNERS.option_names("fixed_50m") == ()
    assert "horizon_steps" in registry.PLANNERS.option_names("rh_dp")
    assert "design_depth" in registry.CONTROLLERS.option_names("tracking")
    assert registry.FIELDS.option_names("winter") == ()
    # a factory that takes **options states nothing to check against
    assert registry.PLANNERS.option_names(f"{HERE}:HoldPlanner") is None


def test_an_options_table_is_checked_against_the_part_that_uses_it():
    """A misspelt key of a shipped or a user's part is refused before any run; a user's
    factory that takes ``**options`` gets whatever its table holds."""
    from mcttool.sim.study import StudyConfig

    strict = f"{HERE}:StrictPlanner"
    StudyConfig(hours=1.0, profiles=("winter",), planners=(strict,),
                options={strict: {"depth_m": 45.0}})
    with pytest.raises(ValueError, match=r"\['dpeth_m'\]: the planner '.*StrictPlanner' takes "
                                         r"\['depth_m'\]"):
        StudyConfig(hours=1.0, profiles=("winter",), planners=(strict,),
                    options={strict: {"dpeth_m": 45.0}})
    loose = f"{HERE}:HoldPlanner"
    StudyConfig(hours=1.0, profiles=("winter",), planners=(loose,),
                options={loose: {"anything": 1}})
    with pytest.raises(ValueError, match=r"\[options.tracking\] key\(s\) \['mpc'\]"):
        StudyConfig(hours=1.0, profiles=("winter",), options={"tracking": {"mpc": {}}})


def test_a_shipped_field_is_read_once_per_process_and_cannot_be_changed():
    """Every run of a sweep asks for its field: the shipped ones are read once, and their
    arrays are read-only, so that a run that wrote into them could not change the next run's
    ocean."""
    a = registry.FIELDS.build("low")
    assert registry.FIELDS.build("low") is a
    with pytest.raises(ValueError, match="read-only"):
        a.speed[0, 0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        registry.FIELDS.build("winter").direction[0, 0] = 0.0
